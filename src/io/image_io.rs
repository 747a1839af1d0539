//! EXR and PNG images. Row 0 is the top row of the picture and array row 0; column 0 the left.

use super::provenance::Provenance;
use super::{atomic_write, read_npy, Array, Dtype, MAX_ELEMENTS};
use crate::error::{Error, Result};
use std::path::Path;

/// Reads a PNG (8 or 16 bit; gray, gray + alpha, RGB or RGBA) as a `[height, width]` field with
/// channels `Y` / `Y, A` / `R, G, B` / `R, G, B, A` and values `v / (2^bits − 1)`, no gamma
/// decoding. The header's size is checked against [`MAX_ELEMENTS`] and the memory budget
/// ([`super::limits`]: the decoded pixels plus one f64 per sample) before any pixel is decoded.
pub(super) fn read_png(path: &Path) -> Result<super::Field> {
    let before = super::stamp(path)?;
    let open = || {
        let file = std::io::BufReader::new(super::open_regular(path)?);
        let mut r = image::ImageReader::new(file);
        // the format the extension names unless the content says otherwise (as
        // `ImageReader::open` does)
        if let Ok(f) = image::ImageFormat::from_path(path) {
            r.set_format(f);
        }
        let mut r = r.with_guessed_format().map_err(|e| Error::io(path, e))?;
        // the memory budget below replaces the decoder's own fixed limits, so the refusal says
        // what the image would need
        r.no_limits();
        Ok::<_, Error>(r)
    };
    let bad = |e: image::ImageError| Error::format(path, format!("not a readable PNG: {e}"));
    let decoder = open()?.into_decoder().map_err(bad)?;
    super::note_input(path);
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    let color = image::ImageDecoder::color_type(&decoder);
    let pixels = (w as u64) * (h as u64);
    let samples = pixels * color.channel_count() as u64;
    if samples > MAX_ELEMENTS {
        return Err(Error::format(
            path,
            format!("{w}x{h} image is too large ({samples} samples > {MAX_ELEMENTS})"),
        ));
    }
    let bytes = pixels
        .checked_mul(color.bytes_per_pixel() as u64)
        .and_then(|b| b.checked_add(samples.checked_mul(8)?));
    super::check_allocation(
        &format!("{}: decoding a {w}x{h} PNG", path.display()),
        bytes,
    )?;
    let img = image::DynamicImage::from_decoder(decoder).map_err(bad)?;
    let (w, h) = (w as usize, h as usize);
    let color = img.color();
    let names: &[&str] = match color.channel_count() {
        1 => &["Y"],
        2 => &["Y", "A"],
        3 => &["R", "G", "B"],
        _ => &["R", "G", "B", "A"],
    };
    let nc = names.len();
    let channels = if color.bytes_per_pixel() / color.channel_count() == 1 {
        let raw = img.into_bytes();
        names
            .iter()
            .enumerate()
            .map(|(c, n)| {
                (
                    n.to_string(),
                    raw.iter()
                        .skip(c)
                        .step_by(nc)
                        .map(|&v| f64::from(v) / 255.0)
                        .collect(),
                )
            })
            .collect()
    } else {
        let v = match color.channel_count() {
            1 => img.into_luma16().into_raw(),
            2 => img.into_luma_alpha16().into_raw(),
            3 => img.into_rgb16().into_raw(),
            _ => img.into_rgba16().into_raw(),
        };
        names
            .iter()
            .enumerate()
            .map(|(c, n)| {
                (
                    n.to_string(),
                    v.iter()
                        .skip(c)
                        .step_by(nc)
                        .map(|&x| f64::from(x) / 65535.0)
                        .collect(),
                )
            })
            .collect()
    };
    super::unchanged_since(path, before)?;
    Ok(super::Field {
        shape: vec![h, w],
        channels,
    })
}

/// Reads a grayscale PNG (8 or 16 bit) as a `[height, width]` array with value `v / (2^bits − 1)`;
/// no gamma decoding. Colour PNGs (and gray + alpha) are refused.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::Format`] when it is not a PNG, or is colour
/// or has alpha.
pub fn read_png_gray(path: &Path) -> Result<Array> {
    let mut f = read_png(path)?;
    if f.channels.len() != 1 {
        return Err(Error::format(
            path,
            format!(
                "expected a grayscale PNG (8 or 16 bit), got channels {:?}",
                f.names()
            ),
        ));
    }
    Ok(Array {
        shape: f.shape,
        data: f.channels.remove(0).1,
        dtype: Dtype::F32,
    })
}

/// An EXR image's channels, each `width × height` values in row order (row 0 at the top).
#[derive(Clone, Debug)]
pub struct ExrImage {
    pub width: usize,
    pub height: usize,
    pub channels: Vec<(String, Vec<f32>)>,
}

impl ExrImage {
    /// The channel called `name`, if any.
    pub fn channel(&self, name: &str) -> Option<&[f32]> {
        self.channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// Reads the first layer of an EXR file, all channels, as f32. Every layer's data window is
/// checked against [`MAX_ELEMENTS`] and the memory budget ([`super::limits`]: the file's samples
/// plus their f32 copy) before any pixel is read. The file must not change while it is read.
///
/// # Errors
/// [`Error::Io`] when the file cannot be opened; [`Error::Format`] when it is not a readable EXR,
/// its data window is too large or it changed while it was read; [`Error::Unsupported`] when its
/// pixels would exceed the memory budget.
pub fn read_exr(path: &Path) -> Result<ExrImage> {
    let before = super::stamp(path)?;
    let bad = |e: exr::error::Error| Error::format(path, format!("not a readable EXR: {e}"));
    // only a regular file: a FIFO would block the read below
    drop(super::open_regular(path)?);
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(bad)?;
    super::note_input(path);
    if meta.headers.is_empty() {
        return Err(Error::format(path, "EXR has no layer"));
    }
    let mut total = 0u64;
    for header in meta.headers.iter() {
        let size = header.layer_size;
        let samples = (size.0 as u64)
            .checked_mul(size.1 as u64)
            .and_then(|p| p.checked_mul(header.channels.list.len() as u64));
        match samples.and_then(|n| total.checked_add(n)) {
            Some(t) if t <= MAX_ELEMENTS => total = t,
            _ => {
                return Err(Error::format(
                    path,
                    format!(
                    "EXR of {}x{} with {} channels is too large (more than {MAX_ELEMENTS} samples)",
                    size.0,
                    size.1,
                    header.channels.list.len()
                ),
                ))
            }
        }
    }
    let size = meta.headers[0].layer_size;
    super::check_allocation(
        &format!("{}: decoding a {}x{} EXR", path.display(), size.0, size.1),
        total.checked_mul(8),
    )?;
    use exr::prelude::ReadChannels as _;
    use exr::prelude::ReadLayers as _;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(bad)?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.0, layer.size.1);
    let channels = layer
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
        .collect();
    super::unchanged_since(path, before)?;
    Ok(ExrImage {
        width,
        height,
        channels,
    })
}

/// Reads a scalar map: a `.npy` (any rank, f16/f32/f64), a grayscale PNG, or a single-channel
/// EXR (`[height, width]`). Non-finite values are refused with their index.
///
/// # Errors
/// Those of [`crate::io::read_npy`], [`read_png_gray`] and [`read_exr`]; [`Error::Format`] for
/// another extension or a multi-channel EXR; [`Error::NonFinite`] naming the first non-finite
/// value.
pub fn read_map(path: &Path) -> Result<Array> {
    let array = match super::extension(path).as_str() {
        "npy" => read_npy(path)?,
        "png" => read_png_gray(path)?,
        "exr" => {
            let img = read_exr(path)?;
            if img.channels.len() != 1 {
                let names: Vec<_> = img.channels.iter().map(|c| c.0.as_str()).collect();
                return Err(Error::format(
                    path,
                    format!("expected a single-channel EXR, found channels {names:?}"),
                ));
            }
            Array {
                shape: vec![img.height, img.width],
                data: img.channels[0].1.iter().map(|&v| v as f64).collect(),
                dtype: Dtype::F32,
            }
        }
        _ => {
            return Err(Error::format(
                path,
                "unknown file type; expected .npy, .png (grayscale) or .exr (single channel)",
            ))
        }
    };
    super::check_finite(&path.display().to_string(), &array.shape, &array.data)?;
    Ok(array)
}

/// Writes a `width × height` EXR with the given f32 channels (row 0 at the top), atomically.
/// Channel names are sorted alphabetically in the file, as EXR requires. The header carries the
/// provenance of this process with no input file named ([`Provenance::new`]); see
/// [`write_exr_with`] to name them.
///
/// # Errors
/// [`Error::Io`] / [`Error::Format`] when the file cannot be written; nothing is left at `path`
/// then ([`crate::io::atomic_write`]).
pub fn write_exr(
    path: &Path,
    width: usize,
    height: usize,
    channels: &[(&str, &[f32])],
) -> Result<()> {
    write_exr_with(path, width, height, channels, &Provenance::new::<&str>(&[]))
}

/// [`write_exr`] with the given provenance in the header: one string attribute named
/// [`super::provenance::EXR_ATTRIBUTE`] holding the block as ASCII JSON
/// ([`Provenance::exr_attribute`]).
///
/// # Errors
/// Those of [`write_exr`].
pub fn write_exr_with(
    path: &Path,
    width: usize,
    height: usize,
    channels: &[(&str, &[f32])],
    provenance: &Provenance,
) -> Result<()> {
    use exr::prelude::{
        AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer,
        LayerAttributes, SmallVec, Text, WritableImage,
    };
    for (name, data) in channels {
        if data.len() != width * height {
            return Err(Error::Shape {
                what: format!("{}: channel {name}", path.display()),
                got: vec![data.len()],
                expected: format!("{width}x{height} = {} values", width * height),
            });
        }
    }
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = channels
        .iter()
        .map(|(name, data)| AnyChannel::new(*name, FlatSamples::F32(data.to_vec())))
        .collect();
    let mut attributes = LayerAttributes::named("brume");
    let (name, text) = provenance.exr_attribute();
    // both are ASCII by construction, so the conversion to EXR's 8-bit text cannot fail
    if let (Some(n), Some(t)) = (Text::new_or_none(name), Text::new_or_none(text)) {
        attributes.other.insert(n, AttributeValue::Text(t));
    }
    let layer = Layer::new(
        (width, height),
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let image = Image::from_layer(layer);
    let mut buf = std::io::Cursor::new(Vec::new());
    image
        .write()
        .non_parallel()
        .to_buffered(&mut buf)
        .map_err(|e| Error::format(path, format!("cannot encode EXR: {e}")))?;
    super::write_bytes(path, buf.get_ref())
}

fn write_png(
    path: &Path,
    encode: impl FnOnce(&mut std::io::Cursor<Vec<u8>>) -> image::ImageResult<()>,
) -> Result<()> {
    let mut buf = std::io::Cursor::new(Vec::new());
    encode(&mut buf).map_err(|e| Error::format(path, format!("cannot encode PNG: {e}")))?;
    atomic_write(path, |w| {
        std::io::Write::write_all(w, buf.get_ref()).map_err(|e| Error::io(path, e))
    })
}

/// Writes a 16-bit grayscale PNG of `[height, width]` values in [0, 1] (clamped), atomically.
///
/// # Errors
/// [`Error::Format`] when `values.len()` is not `width·height` or the PNG cannot be encoded;
/// [`Error::Io`] when the file cannot be written.
pub fn write_png_gray16(path: &Path, width: usize, height: usize, values: &[f64]) -> Result<()> {
    let px: Vec<u16> = values
        .iter()
        .map(|&v| (v.clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect();
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(width as u32, height as u32, px)
        .ok_or_else(|| Error::format(path, "pixel count does not match the size"))?;
    write_png(path, |b| img.write_to(b, image::ImageFormat::Png))
}

/// Writes an 8-bit RGB PNG from `[height, width, 3]` bytes, atomically.
///
/// # Errors
/// [`Error::Format`] when `rgb.len()` is not `3·width·height` or the PNG cannot be encoded;
/// [`Error::Io`] when the file cannot be written.
pub fn write_png_rgb8(path: &Path, width: usize, height: usize, rgb: Vec<u8>) -> Result<()> {
    let img = image::RgbImage::from_raw(width as u32, height as u32, rgb)
        .ok_or_else(|| Error::format(path, "pixel count does not match the size"))?;
    write_png(path, |b| img.write_to(b, image::ImageFormat::Png))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_keeps_rows_and_channels() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let r: Vec<f32> = (0..12).map(|i| i as f32).collect();
        let g: Vec<f32> = (0..12).map(|i| -(i as f32)).collect();
        write_exr(&p, 4, 3, &[("R", &r), ("G", &g)]).unwrap();
        let img = read_exr(&p).unwrap();
        assert_eq!((img.width, img.height), (4, 3));
        assert_eq!(img.channel("R").unwrap(), r.as_slice());
        assert_eq!(img.channel("G").unwrap(), g.as_slice());
        let single = dir.path().join("s.exr");
        write_exr(&single, 4, 3, &[("Y", &r)]).unwrap();
        let m = read_map(&single).unwrap();
        assert_eq!(m.shape, vec![3, 4]);
        assert_eq!(m.data[5], 5.0); // row 1, column 1
        assert!(read_map(&p)
            .unwrap_err()
            .to_string()
            .contains("single-channel"));
    }

    /// Reference: the header as the exr crate's own metadata reader parses it.
    #[test]
    fn exr_header_carries_the_provenance() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let prov = Provenance::new(&["scene.toml"]);
        write_exr_with(&p, 1, 1, &[("Y", &[1.0])], &prov).unwrap();
        let meta = exr::meta::MetaData::read_from_file(&p, false).unwrap();
        let attrs = &meta.headers[0].own_attributes.other;
        let (_, v) = attrs
            .iter()
            .find(|(k, _)| k.to_string() == "brume:provenance")
            .expect("the provenance attribute");
        let exr::meta::attribute::AttributeValue::Text(t) = v else {
            panic!("not a text attribute: {v:?}")
        };
        let back: serde_json::Value = serde_json::from_str(&t.to_string()).unwrap();
        assert_eq!(back["brume_version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(back["inputs"], serde_json::json!(["scene.toml"]));
        assert!(back["command_line"]
            .as_array()
            .is_some_and(|a| !a.is_empty()));
    }

    #[test]
    fn png_gray16_reads_back_scaled() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        let v = [0.0, 1.0, 0.5, 0.25, 1.0, 0.0];
        write_png_gray16(&p, 3, 2, &v).unwrap();
        let a = read_map(&p).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        for (x, y) in a.data.iter().zip(v) {
            assert!((x - y).abs() <= 0.5 / 65535.0);
        }
        let c = dir.path().join("c.png");
        write_png_rgb8(&c, 1, 1, vec![1, 2, 3]).unwrap();
        assert!(read_map(&c).unwrap_err().to_string().contains("grayscale"));
    }
}
