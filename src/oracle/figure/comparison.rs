//! The comparison panel of a render against its exact reference: exact | approximation |
//! heatmap of their largest per-channel radiance difference with its colour bar, titled, with
//! the errors in the caption; and its two uses, the fog's (Algorithm 9 against the exact
//! integrator, with the optical depths' error) and the smoke's (Algorithm 13 against single
//! scattering in closed form, eq. 12.6, with the consistent variant's error).

use super::{legend_below, panel, Picture};
use crate::error::{Error, Result};
use crate::image::{Image, Preview};
use crate::oracle::heatmap::heatmap_scaled;
use crate::oracle::{compare, rel_rms, Tolerance};

/// Largest |a − b| over R, G, B of each pixel (NaN where any channel's is).
pub fn radiance_difference(a: &Image, b: &Image) -> Vec<f64> {
    a.radiance
        .iter()
        .zip(&b.radiance)
        .map(|(p, q)| {
            let d = (*p - *q).abs();
            if d.is_nan() {
                f64::NAN
            } else {
                d.max_element()
            }
        })
        .collect()
}

/// RGB radiance of an image as one flat vector (R, G, B per pixel): what the panels' errors
/// (`RMS(L − L*) / RMS(L*)`) are measured on.
pub fn rgb_values(img: &Image) -> Vec<f64> {
    img.radiance.iter().flat_map(|p| p.to_array()).collect()
}

/// The comparison panel of a reference and an approximation: exact | as stated | heatmap of
/// their largest per-channel radiance difference with its colour bar, each tile magnified by
/// the same whole factor to at least 400 pixels wide; `preview` is how both radiances are
/// shown, at the reference's exposure. The heatmap's white is the 99th percentile of the
/// differences (a point light's few pixels would otherwise leave the rest black). The caption
/// is `caption`, then the errors of `stated` against `exact` (relative RMS, largest difference
/// and its pixel, PSNR) and the heatmap's scale, then `after`.
///
/// # Errors
/// [`Error::Shape`] when the images' sizes disagree with their radiance.
pub fn comparison(
    title: &str,
    exact: &Image,
    stated: &Image,
    stated_name: &str,
    preview: Preview,
    mut caption: Vec<String>,
    after: Vec<String>,
) -> Result<Picture> {
    let (w, h) = (exact.width, exact.height);
    let k = 400usize.div_ceil(w.max(1)).max(1);
    let scale = exact.tone_scale(preview);
    let a = Picture::from_rgb(w, h, exact.preview_scaled(preview, scale))?.magnified(k);
    let b = Picture::from_rgb(w, h, stated.preview_scaled(preview, scale))?.magnified(k);
    let d = radiance_difference(stated, exact);
    let mut sorted: Vec<f64> = d.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let p99 = sorted.get(sorted.len() * 99 / 100).copied().unwrap_or(0.0);
    let max = sorted.last().copied().unwrap_or(0.0);
    let white = if p99 > 0.0 { p99 } else { max };
    let (hw, hh, rgb, white) =
        heatmap_scaled(&d, &[h, w], Some(white)).ok_or_else(|| Error::Shape {
            what: "image".into(),
            got: vec![h, w],
            expected: "a 2D field".into(),
        })?;
    let heat = legend_below(
        &Picture::from_rgb(hw, hh, rgb)?.magnified(k),
        white,
        "|L − L*|, largest of R, G, B",
    );
    let m = compare(
        &rgb_values(stated),
        &rgb_values(exact),
        &[h, w, 3],
        &Tolerance::default(),
        None,
    );
    caption.push(format!(
        "{stated_name} against exact: RMS(L − L*) / RMS(L*) = {:.3e}, max |L − L*| = {:.3e} at pixel (x {}, y {}), PSNR {} dB.",
        rel_rms(&rgb_values(stated), &rgb_values(exact)),
        m.max_abs.unwrap_or(0.0),
        m.max_abs_index.get(1).copied().unwrap_or(0),
        m.max_abs_index.first().copied().unwrap_or(0),
        m.psnr.map_or("∞".to_string(), |p| format!("{p:.1}")),
    ));
    caption.push(format!(
        "Heatmap: white = the 99th percentile of |L − L*| = {white:.3e} (larger differences saturate); {w}×{h} pixels shown {k}× magnified."
    ));
    caption.extend(after);
    Ok(panel(
        title,
        &[
            ("exact (reference)", &a),
            (stated_name, &b),
            ("difference heatmap", &heat),
        ],
        &caption,
    ))
}

/// The fog's comparison panel ([`comparison`], radiances clamped): a fog render by the exact
/// integrator against one by an as-stated integrator (named `stated_name`), the caption
/// opening with `about` (what the scene is) and the error of the as-stated optical depths
/// against the exact ones over the camera rays (the images' optical-depth channels, `—` when
/// either lacks it).
///
/// # Errors
/// Those of [`comparison`].
pub fn fog_comparison(
    title: &str,
    exact: &Image,
    stated: &Image,
    stated_name: &str,
    about: String,
) -> Result<Picture> {
    use crate::fog::render::OPTICAL_DEPTH;
    let tau = |i: &Image| i.channel(OPTICAL_DEPTH).map(<[f64]>::to_vec);
    let tau_err = match (tau(stated), tau(exact)) {
        (Some(t), Some(r)) => format!("{:.3e}", rel_rms(&t, &r)),
        _ => "—".into(),
    };
    comparison(
        title,
        exact,
        stated,
        stated_name,
        Preview::Clamp,
        vec![
            about,
            format!(
                "Optical depth of the as-stated integrator against exact: RMS(τ − τ*) / RMS(τ*) = {tau_err} over the {}×{} camera rays.",
                exact.width, exact.height
            ),
        ],
        vec![],
    )
}

/// The smoke's comparison panel ([`comparison`], tone-mapped): the exact render of `scene`
/// (single scattering of eq. 12.6 in closed form) against Algorithm 13 as stated, titled
/// `"{title}: exact | Algorithm 13 as stated | difference"`, the caption giving the scene's
/// RBFs, lights, volume resolutions and march step, and closing with the error of the
/// consistent variant (`corrected`, not shown).
///
/// # Errors
/// Those of [`comparison`].
pub fn smoke_comparison(
    title: &str,
    scene: &crate::smoke::Scene,
    exact: &Image,
    stated: &Image,
    corrected: &Image,
) -> Result<Picture> {
    let v = &scene.volume;
    let [ex, ey, ez] = v.extinction_resolution;
    let [ox, oy, oz] = v.occlusion_resolution;
    comparison(
        &format!("{title}: exact | Algorithm 13 as stated | difference"),
        exact,
        stated,
        "Algorithm 13 (as stated)",
        Preview::ToneMapped,
        vec![
            format!(
                "{} RBFs, {} light(s); EV {ex}×{ey}×{ez}, OPV {ox}×{oy}×{oz}, march step {}; exact = single scattering of eq. 12.6 in closed form.",
                scene.rbfs.len(),
                scene.lights.len(),
                scene.step
            ),
            "Both tone-mapped alike: v/(1 + v) at the exact image's 99th-percentile exposure.".into(),
        ],
        vec![format!(
            "The consistent variant (corrected OPV step, not shown) against exact: RMS(L − L*) / RMS(L*) = {:.3e}.",
            rel_rms(&rgb_values(corrected), &rgb_values(exact))
        )],
    )
}
