// tau in 3D textures (world axes = texture axes), read by textureLoad, written by textureStore
// to a FORMAT storage texture; the EV's medium in a texture of the same format
@group(0) @binding(3) var tau_in: texture_3d<f32>;
@group(0) @binding(4) var tau_out: texture_storage_3d<FORMAT, write>;
@group(0) @binding(5) var medium: texture_3d<f32>;
fn load_tau(c: vec3<i32>) -> f32 { return textureLoad(tau_in, c, 0).x; }
fn store_tau(c: vec3<i32>, v: f32) { textureStore(tau_out, c, vec4<f32>(v, 0.0, 0.0, 1.0)); }
fn load_medium(c: vec3<i32>) -> f32 { return textureLoad(medium, c, 0).x; }
