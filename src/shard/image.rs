//! Images as shard items: a band of rows of a camera image (item = one row, `[width, channels]`)
//! or a range of the pixels of a K×1 image of given rays (item = one pixel, `[channels]`), and
//! the merged image rebuilt from them.

use super::fingerprint::Fingerprint;
use super::merge::Merged;
use crate::error::{Error, Result};
use crate::image::{Image, Preview};
use glam::DVec3;
use std::path::PathBuf;

/// The channel names an image part may carry beyond R, G, B (those of the fog renders).
const CHANNELS: [&str; 2] = [
    crate::fog::render::OPTICAL_DEPTH,
    crate::fog::render::TRANSMITTANCE,
];

/// `keys` with the form of the image `img` (a band or range of the whole image): its width
/// (camera images), channel names and preview.
pub fn image_keys(keys: Fingerprint, img: &Image, rows: bool) -> Fingerprint {
    let keys = keys
        .with("image.channels", img.channel_names().join(","))
        .with(
            "image.preview",
            match img.preview {
                Preview::Clamp => "clamp",
                Preview::ToneMapped => "tone-mapped",
            },
        )
        .with("image.items", if rows { "rows" } else { "pixels" });
    if rows {
        keys.with("image.width", img.width)
    } else {
        keys
    }
}

/// The item shape of `img`'s part: `[width, channels]` for a band of rows, `[channels]` for a
/// range of pixels; the data are [`Image::to_hwc`] either way.
pub fn image_item_shape(img: &Image, rows: bool) -> Vec<usize> {
    let c = 3 + img.channels.len();
    if rows {
        vec![img.width, c]
    } else {
        vec![c]
    }
}

/// The whole image from merged image parts (keys of [`image_keys`]).
///
/// # Errors
/// [`Error::Key`] naming shard 0's sidecar for an image key that is absent or holds an unknown
/// value, or a payload shape that does not match the channels.
pub fn merged_image(m: &Merged) -> Result<Image> {
    let bad = |key: &str, expected: String| Error::Key {
        path: PathBuf::from(m.meta.sidecar_name()),
        key: format!("keys.{key}"),
        expected,
    };
    let names: Vec<&str> = m.key("image.channels")?.split(',').collect();
    if names.len() < 3 || names[..3] != ["R", "G", "B"] {
        return Err(bad("image.channels", "R,G,B first".into()));
    }
    let mut extra = Vec::new();
    for n in &names[3..] {
        let Some(s) = CHANNELS.iter().find(|c| *c == n) else {
            return Err(bad(
                "image.channels",
                format!("channels among R, G, B, {}, got `{n}`", CHANNELS.join(", ")),
            ));
        };
        if extra.contains(s) {
            return Err(bad(
                "image.channels",
                format!("each channel once, got `{n}` twice"),
            ));
        }
        extra.push(*s);
    }
    let preview = match m.key("image.preview")? {
        "clamp" => Preview::Clamp,
        "tone-mapped" => Preview::ToneMapped,
        v => {
            return Err(bad(
                "image.preview",
                format!("clamp or tone-mapped, got `{v}`"),
            ))
        }
    };
    let nc = names.len();
    let (w, h) = match (m.key("image.items")?, m.shape.as_slice()) {
        ("rows", &[h, w, c]) if c == nc => (w, h),
        ("pixels", &[k, c]) if c == nc => (k, 1),
        (v, s) => {
            return Err(bad(
                "image.items",
                format!("rows with data [H, W, {nc}] or pixels with [K, {nc}], got {v} with {s:?}"),
            ))
        }
    };
    let px = |i: usize| &m.data[i * nc..(i + 1) * nc];
    let radiance = (0..w * h)
        .map(|i| DVec3::new(px(i)[0], px(i)[1], px(i)[2]))
        .collect();
    let mut img = Image::new(w, h, radiance, preview);
    for (c, name) in extra.into_iter().enumerate() {
        img = img.with_channel(name, (0..w * h).map(|i| px(i)[3 + c]).collect());
    }
    Ok(img)
}
