//! The smoke renderer's image: linear radiance, its EXR writer and the tone-mapped 8-bit sRGB
//! preview.

use crate::error::Result;

/// A linear-radiance image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// `rgb[y * width + x]`.
    pub rgb: Vec<[f64; 3]>,
}

impl Image {
    /// Writes the linear radiance as an f32 EXR (channels R, G, B; row 0 at the top) and, when
    /// `png` is given, the 8-bit sRGB preview of [`preview_srgb`]; both atomically.
    ///
    /// # Errors
    /// An I/O error naming the file that could not be written.
    pub fn write(&self, exr: &std::path::Path, png: Option<&std::path::Path>) -> Result<()> {
        let ch = |c: usize| -> Vec<f32> { self.rgb.iter().map(|p| p[c] as f32).collect() };
        let (r, g, b) = (ch(0), ch(1), ch(2));
        crate::io::write_exr(
            exr,
            self.width,
            self.height,
            &[("R", &r), ("G", &g), ("B", &b)],
        )?;
        if let Some(png) = png {
            crate::io::write_png_rgb8(png, self.width, self.height, preview_srgb(self))?;
        }
        Ok(())
    }
}

/// An 8-bit sRGB preview: each channel tone-mapped by v/(1 + v) after scaling the image's 99th
/// luminance percentile to 1, then sRGB-encoded.
pub fn preview_srgb(img: &Image) -> Vec<u8> {
    let mut lum: Vec<f64> = img
        .rgb
        .iter()
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .filter(|v| v.is_finite())
        .collect();
    lum.sort_by(f64::total_cmp);
    let p99 = lum.get(lum.len() * 99 / 100).copied().unwrap_or(1.0);
    let scale = if p99 > 0.0 { 1.0 / p99 } else { 1.0 };
    let enc = |v: f64| {
        let v = v * scale;
        let v = if v.is_finite() {
            (v / (1.0 + v)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let s = if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * libm::pow(v, 1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    img.rgb
        .iter()
        .flat_map(|p| [enc(p[0]), enc(p[1]), enc(p[2])])
        .collect()
}
