//! The smoke image loop: a renderer's camera view through [`crate::image::pixel_loop_rows`].

use super::renderer::Renderer;
use crate::camera::Camera;
use crate::image::{pixel_loop_rows, Image, Preview, Progress};
use glam::DVec3;

/// Renders `renderer`'s camera view with `n`×`n` stratified samples per pixel (tone-mapped
/// preview), calling `progress` once per finished image row ([`Progress`]). The image does not
/// depend on it.
pub fn render(renderer: &dyn Renderer, n: u32, progress: Progress<'_>) -> Image {
    render_rows(renderer, n, None, progress)
}

/// [`render`] of the image rows `rows` only (all rows for `None`; rows beyond the camera's
/// height clamped away): the camera's width by `rows.len()` pixels, those of [`render`] bit for
/// bit.
pub fn render_rows(
    renderer: &dyn Renderer,
    n: u32,
    rows: Option<std::ops::Range<usize>>,
    progress: Progress<'_>,
) -> Image {
    pixels_rows(&renderer.setup().camera, n, rows, progress, |o, d| {
        renderer.radiance(o, d)
    })
}

/// The smoke pixel: `radiance(o, d)` for each camera ray, `n`×`n` stratified samples averaged
/// per pixel, through [`crate::image::pixel_loop`] (rows in parallel, `progress` after each).
pub(crate) fn pixels(
    cam: &Camera,
    n: u32,
    progress: Progress<'_>,
    radiance: impl Fn(DVec3, DVec3) -> [f64; 3] + Sync,
) -> Image {
    pixels_rows(cam, n, None, progress, radiance)
}

/// [`pixels`] of the rows `rows` only (all for `None`).
fn pixels_rows(
    cam: &Camera,
    n: u32,
    rows: Option<std::ops::Range<usize>>,
    progress: Progress<'_>,
    radiance: impl Fn(DVec3, DVec3) -> [f64; 3] + Sync,
) -> Image {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let rows = rows.map_or(0..h, |r| r.start.min(h)..r.end.min(h));
    let nrows = rows.len();
    let offs = Camera::stratified_offsets(n);
    let pixel = |x: u32, y: u32| -> [f64; 3] {
        let mut acc = [0.0; 3];
        for &(ox, oy) in &offs {
            let d = cam.direction(x, y, ox, oy);
            let r = radiance(cam.position, d);
            for c in 0..3 {
                acc[c] += r[c];
            }
        }
        let k = offs.len() as f64;
        [acc[0] / k, acc[1] / k, acc[2] / k]
    };
    let rgb = pixel_loop_rows(w, rows, progress, |x, y| {
        DVec3::from_array(pixel(x as u32, y as u32))
    });
    Image::new(w, nrows, rgb, Preview::ToneMapped)
}
