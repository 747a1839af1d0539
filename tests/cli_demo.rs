//! `brume demo` end to end: its figures exist at a legible size and show something.

mod support;

use brume::io::read_field;
use support::run_ok;

/// Standard deviation of the luma of a picture's pixels in `[x0, x1) × [y0, y1)`.
fn luma_spread(f: &brume::io::Field, x0: usize, x1: usize, y0: usize, y1: usize) -> f64 {
    let w = f.shape[1];
    let luma: Vec<f64> = (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| y * w + x))
        .map(|i| {
            0.2126 * f.channels[0].1[i] + 0.7152 * f.channels[1].1[i] + 0.0722 * f.channels[2].1[i]
        })
        .collect();
    let mean = luma.iter().sum::<f64>() / luma.len() as f64;
    (luma.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / luma.len() as f64).sqrt()
}

#[test]
fn demo_writes_legible_comparison_panels() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let report = run_ok(&[&"demo", &"--out", &out]);
    let text = String::from_utf8_lossy(&report.stdout);
    assert!(text.contains("render: Algorithm 13 as stated"), "{text}");
    for name in [
        "fog_julia",
        "smoke_fig12_4_particles",
        "smoke_fig12_6_glow",
        "smoke_teapot_box",
        "wavelet_haar",
        "wavelet_linear",
        "wavelet_quadratic",
    ] {
        let f = read_field(&out.join("figures").join(format!("{name}.png"))).unwrap();
        assert!(f.shape[1] >= 480, "{name}: {:?}", f.shape);
        assert_eq!(f.names(), vec!["R", "G", "B"]);
    }
    // the fog render itself is 480 wide, and the fogmap's structure shows in it: the luma of
    // the region below the horizon varies (a uniform sheet of fog would not)
    let exact = read_field(&out.join("fog").join("exact.png")).unwrap();
    assert_eq!(exact.shape, vec![300, 480]);
    let spread = luma_spread(&exact, 100, 380, 100, 280);
    assert!(spread > 0.08, "luma spread {spread}");
    // the panel's heatmap tile is not blank
    let panel = read_field(&out.join("figures").join("fog_julia.png")).unwrap();
    let w = panel.shape[1];
    let heat_x0 = w - 16 - 480;
    assert!(luma_spread(&panel, heat_x0, heat_x0 + 480, 60, 360) > 0.05);
}
