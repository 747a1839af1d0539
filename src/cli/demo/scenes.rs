//! The scenes `brume demo` runs, embedded in the binary: its fog scene, written here, and the
//! smoke fixtures of thesis figures 12.4 and 12.6 and the teapot box (with the mesh that box
//! reads), with the camera resolution lines the demo replaces in its copies.

/// The fog scene: a 64×64 Julia fogmap as linear-B-spline fog over a ground plane.
pub const FOG_SCENE: &str = r#"# brume demo: a 64×64 Julia fogmap (thesis ch. 10) as linear-B-spline fog, 3 decomposition
# levels, over a ground plane, seen from above as in the thesis' fig. 8.7 (A) and 10.1.
background = [0.55, 0.65, 0.8]

[fog]
fogmap = "julia64.npy"
basis = "linear"
levels = 3
boundary = "zero"
origin = [0.0, 0.0]
cell_size = 0.25
gamma = 0.3
fog_y = 0.25
beta = 1.2
color = [0.85, 0.88, 0.92]

[camera]
position = [8.0, 13.0, 23.0]
target = [8.0, 0.0, 7.5]
up = [0.0, 1.0, 0.0]
fov = 50.0
resolution = [480, 300]

[ground]
y = 0.0
color = [0.1, 0.16, 0.09]

[[boxes]]
min = [6.5, 0.0, 6.5]
max = [8.0, 1.5, 8.0]
color = [0.7, 0.3, 0.2]
"#;

/// The resolution of the fog figure's camera, and of the camera whose rays the fog rows of the
/// report time (the same view, fewer rays).
pub const FOG_FIGURE_RESOLUTION: &str = "resolution = [480, 300]";
pub const FOG_TABLE_RESOLUTION: &str = "resolution = [160, 100]";

/// Thesis figure 12.4: particles lit by four sources.
pub const SMOKE_SCENE: &str = include_str!("../../../fixtures/smoke/fig12_4_particles.toml");

/// The fixture scenes' camera resolution line, replaced in the demo's copies (fig. 12.4; fig.
/// 12.6 and the teapot box).
pub const SMOKE_FIXTURE_RESOLUTION: &str = "resolution = [64, 48]";
pub const SMOKE_SQUARE_RESOLUTION: &str = "resolution = [48, 48]";
/// Thesis figure 12.6: glow around a light in a thin fog.
pub const GLOW_SCENE: &str = include_str!("../../../fixtures/smoke/fig12_6_glow.toml");
/// The teapot in a box with smoke (thesis figures 12.7–12.9).
pub const TEAPOT_SCENE: &str = include_str!("../../../fixtures/smoke/teapot_box.toml");
/// The box's mesh, which the teapot scene reads beside it.
pub const CORNELL_BOX_OBJ: &str = include_str!("../../../fixtures/smoke/cornell_box.obj");
