//! The rendered image shared by the fog and smoke renderers: linear RGB radiance plus named
//! scalar channels, the one row-parallel pixel loop that fills it, and its writers (an f32 EXR
//! and an 8-bit sRGB PNG preview).
//!
//! Determinism: [`pixel_loop`] computes every pixel independently and writes it to its own slot
//! of a row-major buffer, so an image is bit-identical whatever the number of rayon threads; the
//! progress hook only observes.

use glam::DVec3;

/// Version of the layout of the JSON sidecar beside an image written as `.npy`
/// ([`Image::write_as`]).
pub const NPY_LAYOUT_SCHEMA_VERSION: u32 = 1;
use rayon::prelude::*;
use std::path::Path;

/// A per-row progress hook: called once per finished image row, from any worker thread, in no
/// particular order (a front end's progress bar). `None`: no reporting. Results never depend on
/// it.
pub type Progress<'a> = Option<&'a (dyn Fn() + Sync)>;

/// How [`Image::preview`] maps linear radiance to the 8-bit sRGB preview.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preview {
    /// Each channel clamped to [0, 1], then sRGB-encoded ([`srgb8`]); the fog renders' preview
    /// (their radiance is a blend of surface and fog colours).
    Clamp,
    /// Each channel scaled so that the image's 99th luminance percentile (Rec. 709 weights,
    /// finite values only) is 1, tone-mapped by v/(1 + v) (non-finite values to 1), then
    /// sRGB-encoded; the smoke renders' preview (high dynamic range).
    ToneMapped,
}

/// The channel name under which `+∞` is a valid value ([`Image::check_finite`]).
pub const OPTICAL_DEPTH_CHANNEL: &str = "optical_depth";

/// A named scalar channel of an [`Image`] (written to the EXR after R, G, B).
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub name: &'static str,
    /// One value per pixel, row-major.
    pub data: Vec<f64>,
}

/// A rendered image, row 0 at the top: linear RGB radiance per pixel and any number of named
/// scalar channels (the fog's optical depth and transmittance, for instance).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Linear RGB radiance, `radiance[y * width + x]`.
    pub radiance: Vec<DVec3>,
    /// Extra channels, in the order they are written.
    pub channels: Vec<Channel>,
    /// The preview [`Image::write`] writes.
    pub preview: Preview,
}

impl Image {
    /// An image of `width × height` radiance values, no extra channel.
    ///
    /// # Panics
    /// If `radiance.len() != width * height`.
    pub fn new(width: usize, height: usize, radiance: Vec<DVec3>, preview: Preview) -> Image {
        assert_eq!(radiance.len(), width * height, "one radiance per pixel");
        Image {
            width,
            height,
            radiance,
            channels: Vec::new(),
            preview,
        }
    }

    /// The image with the channel `name` appended.
    ///
    /// # Panics
    /// If `data` does not hold one value per pixel or the image already has a channel `name`.
    pub fn with_channel(mut self, name: &'static str, data: Vec<f64>) -> Image {
        assert_eq!(data.len(), self.width * self.height, "one value per pixel");
        assert!(self.channel(name).is_none(), "channel {name} twice");
        self.channels.push(Channel { name, data });
        self
    }

    /// The channel `name`, if the image has it.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.channels
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.data.as_slice())
    }

    /// Checks that every radiance value is finite and within the f32 range the EXR file stores,
    /// and every channel value likewise, except `+∞` in [`OPTICAL_DEPTH_CHANNEL`] (an optical
    /// depth that diverges along an infinite ray, a documented result).
    ///
    /// # Errors
    /// [`crate::Error::NonFinite`] naming the radiance or channel and the pixel `[row, column]`.
    pub fn check_finite(&self) -> crate::Result<()> {
        let limit = f32::MAX as f64;
        let bad = |v: f64| !(v.abs() <= limit);
        let at = |i: usize| vec![i / self.width.max(1), i % self.width.max(1)];
        for (i, l) in self.radiance.iter().enumerate() {
            for (c, v) in ["red", "green", "blue"].iter().zip(l.to_array()) {
                if bad(v) {
                    return Err(crate::Error::NonFinite {
                        what: format!(
                            "image radiance ({c}; beyond ±{limit:e}, the f32 range of the EXR output, or NaN)"
                        ),
                        index: at(i),
                        value: v,
                    });
                }
            }
        }
        for ch in &self.channels {
            for (i, &v) in ch.data.iter().enumerate() {
                let divergent = ch.name == OPTICAL_DEPTH_CHANNEL && v == f64::INFINITY;
                if bad(v) && !divergent {
                    return Err(crate::Error::NonFinite {
                        what: format!(
                            "image channel {} (beyond ±{limit:e}, the f32 range of the EXR output, or NaN)",
                            ch.name
                        ),
                        index: at(i),
                        value: v,
                    });
                }
            }
        }
        Ok(())
    }

    /// Writes the image as an f32 EXR (channels R, G, B, then [`Image::channels`] in order) and,
    /// when `png` is given, the 8-bit sRGB preview of [`Image::preview`] by the image's
    /// [`Preview`]; both atomically.
    ///
    /// # Errors
    /// Those of [`Image::check_finite`] (nothing is written then); if a file cannot be written.
    pub fn write(&self, exr: &Path, png: Option<&Path>) -> crate::Result<()> {
        self.write_exr(exr, &crate::io::provenance::Provenance::new::<&str>(&[]))?;
        if let Some(png) = png {
            crate::io::write_png_rgb8(png, self.width, self.height, self.preview(self.preview))?;
        }
        Ok(())
    }

    /// Names of the image's channels in file order: R, G, B, then [`Image::channels`].
    pub fn channel_names(&self) -> Vec<&str> {
        let mut v = vec!["R", "G", "B"];
        v.extend(self.channels.iter().map(|c| c.name));
        v
    }

    /// The image as one C-order `[height, width, channels]` array, channels in the order of
    /// [`Image::channel_names`].
    pub fn to_hwc(&self) -> Vec<f64> {
        let nc = 3 + self.channels.len();
        let mut v = Vec::with_capacity(self.width * self.height * nc);
        for (i, l) in self.radiance.iter().enumerate() {
            v.extend_from_slice(&[l.x, l.y, l.z]);
            v.extend(self.channels.iter().map(|c| c.data[i]));
        }
        v
    }

    /// Writes the image by the extension of `out`, with `provenance` in the header or sidecar,
    /// and, when `png` is given, the preview ([`Image::write`]'s):
    /// - `.npy`: one `[height, width, channels]` C-order array ([`Image::to_hwc`]) stored as
    ///   `dtype`, row 0 the top row, and beside it the JSON sidecar `out` with the extension
    ///   `.json` ([`NPY_LAYOUT_SCHEMA_VERSION`]): `schema_version`, `provenance`, and `layout`
    ///   with the keys `shape`, `axes` (`["y", "x", "channel"]`), `channels` (names in order),
    ///   `dtype` (`"f16"`, `"f32"` or `"f64"`), `order` (`"C"`), `row0` (`"top"`) and `radiance`
    ///   (`"linear"`);
    /// - anything else: the f32 EXR of [`Image::write`], with the provenance header attribute.
    ///
    /// # Errors
    /// Those of [`Image::check_finite`] (nothing is written then); if a file cannot be written.
    pub fn write_as(
        &self,
        out: &Path,
        png: Option<&Path>,
        dtype: crate::io::Dtype,
        provenance: &crate::io::provenance::Provenance,
    ) -> crate::Result<()> {
        self.check_finite()?;
        let is_npy = out
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("npy"));
        if is_npy {
            let names = self.channel_names();
            let shape = [self.height, self.width, names.len()];
            crate::io::write_npy(out, &shape, &self.to_hwc(), dtype)?;
            let sidecar = serde_json::json!({
                "schema_version": NPY_LAYOUT_SCHEMA_VERSION,
                "provenance": provenance,
                "layout": {
                    "shape": shape,
                    "axes": ["y", "x", "channel"],
                    "channels": names,
                    "dtype": match dtype {
                        crate::io::Dtype::F16 => "f16",
                        crate::io::Dtype::F32 => "f32",
                        crate::io::Dtype::F64 => "f64",
                    },
                    "order": "C",
                    "row0": "top",
                    "radiance": "linear",
                },
            });
            crate::io::write_json(&out.with_extension("json"), &sidecar)?;
        } else {
            self.write_exr(out, provenance)?;
        }
        if let Some(png) = png {
            crate::io::write_png_rgb8(png, self.width, self.height, self.preview(self.preview))?;
        }
        Ok(())
    }

    fn write_exr(
        &self,
        exr: &Path,
        provenance: &crate::io::provenance::Provenance,
    ) -> crate::Result<()> {
        self.check_finite()?;
        let rgb = |f: fn(&DVec3) -> f64| -> Vec<f32> {
            self.radiance.iter().map(|l| f(l) as f32).collect()
        };
        let (r, g, b) = (rgb(|l| l.x), rgb(|l| l.y), rgb(|l| l.z));
        let extra: Vec<Vec<f32>> = self
            .channels
            .iter()
            .map(|c| c.data.iter().map(|&v| v as f32).collect())
            .collect();
        let mut channels: Vec<(&str, &[f32])> = vec![("R", &r), ("G", &g), ("B", &b)];
        for (c, data) in self.channels.iter().zip(&extra) {
            channels.push((c.name, data));
        }
        crate::io::write_exr_with(exr, self.width, self.height, &channels, provenance)
    }

    /// The 8-bit sRGB preview (R, G, B per pixel, row-major) by `mode`.
    pub fn preview(&self, mode: Preview) -> Vec<u8> {
        self.preview_scaled(mode, self.tone_scale(mode))
    }

    /// The exposure [`Preview::ToneMapped`] applies to this image: 1 / its 99th luminance
    /// percentile (Rec. 709 weights, finite values only; 1 when that is not > 0); 1 for
    /// [`Preview::Clamp`].
    pub fn tone_scale(&self, mode: Preview) -> f64 {
        match mode {
            Preview::Clamp => 1.0,
            Preview::ToneMapped => {
                let mut lum: Vec<f64> = self
                    .radiance
                    .iter()
                    .map(|p| 0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z)
                    .filter(|v| v.is_finite())
                    .collect();
                lum.sort_by(f64::total_cmp);
                let p99 = lum.get(lum.len() * 99 / 100).copied().unwrap_or(1.0);
                if p99 > 0.0 {
                    1.0 / p99
                } else {
                    1.0
                }
            }
        }
    }

    /// The preview of `mode` with the tone-mapping exposure `scale` given (ignored by
    /// [`Preview::Clamp`]), so that two images can be shown at one exposure (a comparison
    /// panel shows an approximation at its reference's [`Image::tone_scale`]).
    pub fn preview_scaled(&self, mode: Preview, scale: f64) -> Vec<u8> {
        let enc = |v: f64| match mode {
            Preview::Clamp => srgb8(v.clamp(0.0, 1.0)),
            Preview::ToneMapped => {
                let v = v * scale;
                srgb8(if v.is_finite() {
                    (v / (1.0 + v)).clamp(0.0, 1.0)
                } else {
                    1.0
                })
            }
        };
        self.radiance
            .iter()
            .flat_map(|p| [enc(p.x), enc(p.y), enc(p.z)])
            .collect()
    }
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1], quantised to 8 bits
/// (`round(255·s)`). For valid results `v` is in [0, 1] (a NaN gives 0).
pub fn srgb8(v: f64) -> u8 {
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * libm::pow(v, 1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// The pixel loop of every renderer: `pixel(x, y)` for each pixel of a `width × height` image,
/// rows in parallel, returned row-major (row 0 first); `progress` is called after each row.
/// Bit-identical whatever the thread count (each pixel is written to its own slot).
pub fn pixel_loop<P: Clone + Default + Send>(
    width: usize,
    height: usize,
    progress: Progress<'_>,
    pixel: impl Fn(usize, usize) -> P + Sync,
) -> Vec<P> {
    pixel_loop_rows(width, 0..height, progress, pixel)
}

/// [`pixel_loop`] over the image rows `rows` only (a shard's band of the image): `pixel(x, y)`
/// with `y` the row's index in the whole image, returned row-major from `rows.start`. Each
/// pixel is the one [`pixel_loop`] computes, bit for bit.
pub fn pixel_loop_rows<P: Clone + Default + Send>(
    width: usize,
    rows: std::ops::Range<usize>,
    progress: Progress<'_>,
    pixel: impl Fn(usize, usize) -> P + Sync,
) -> Vec<P> {
    let mut out = vec![P::default(); width * rows.len()];
    if width == 0 {
        return out;
    }
    out.par_chunks_mut(width).enumerate().for_each(|(r, row)| {
        let y = rows.start + r;
        for (x, px) in row.iter_mut().enumerate() {
            *px = pixel(x, y);
        }
        if let Some(on_row) = progress {
            on_row();
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn srgb8_matches_the_transfer_function_at_known_points() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        // the linear segment: 12.92 · 0.002 · 255 = 6.59
        assert_eq!(srgb8(0.002), 7);
        // mid grey 0.5 → 1.055 · 0.5^(1/2.4) − 0.055 = 0.7354 → 187.5 → 188
        assert_eq!(srgb8(0.5), 188);
        assert_eq!(srgb8(f64::NAN), 0);
        // monotone over [0, 1]
        let v: Vec<u8> = (0..=1000).map(|i| srgb8(i as f64 / 1000.0)).collect();
        assert!(v.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn pixel_loop_is_row_major_and_reports_every_row() {
        let rows = AtomicUsize::new(0);
        let tick = || {
            rows.fetch_add(1, Ordering::Relaxed);
        };
        let v = pixel_loop(3, 4, Some(&tick), |x, y| (x, y));
        assert_eq!(rows.load(Ordering::Relaxed), 4);
        for (i, &(x, y)) in v.iter().enumerate() {
            assert_eq!((x, y), (i % 3, i / 3));
        }
        assert_eq!(pixel_loop(3, 4, None, |x, y| x + 10 * y), {
            (0..12).map(|i| i % 3 + 10 * (i / 3)).collect::<Vec<_>>()
        });
        // a band of rows: the same pixels, row indices of the whole image
        assert_eq!(pixel_loop_rows(3, 1..3, None, |x, y| x + 10 * y), {
            (3..9).map(|i| i % 3 + 10 * (i / 3)).collect::<Vec<_>>()
        });
        assert!(pixel_loop_rows(3, 2..2, None, |x, y| x + y).is_empty());
    }

    #[test]
    fn previews_clamp_or_tone_map() {
        let img = Image::new(
            2,
            1,
            vec![
                DVec3::new(-1.0, 0.5, 2.0),
                DVec3::new(f64::INFINITY, 0.0, 1.0),
            ],
            Preview::Clamp,
        )
        .with_channel("t", vec![1.0, 2.0]);
        assert_eq!(img.channel("t"), Some(&[1.0, 2.0][..]));
        assert_eq!(img.channel("u"), None);
        assert_eq!(img.preview(Preview::Clamp), vec![0, 188, 255, 255, 0, 255]);
        // luminances 0.2126·(−1) + 0.7152·0.5 + 0.0722·2 = 0.291, and +∞ (dropped): p99 = 0.291;
        // −1 maps to −3.43/(1 − 3.43) > 1, clamped to 1
        let s = 1.0 / (0.2126 * -1.0 + 0.7152 * 0.5 + 0.0722 * 2.0);
        let tm = |v: f64| srgb8((v * s / (1.0 + v * s)).clamp(0.0, 1.0));
        assert_eq!(tm(-1.0), 255);
        assert_eq!(
            img.preview(Preview::ToneMapped),
            vec![tm(-1.0), tm(0.5), tm(2.0), 255, 0, tm(1.0)]
        );
    }
}
