//! Named-channel fields: what `brume diff` compares. An array is a field with one unnamed
//! channel; an image is a `[height, width]` field with one channel per image channel.

use super::{read_exr, read_npy};
use crate::error::{Error, Result};
use std::path::Path;

/// A field of `shape` with one or more channels of `shape.iter().product()` values each.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub shape: Vec<usize>,
    /// `(name, values)`; arrays have a single channel named `""`.
    pub channels: Vec<(String, Vec<f64>)>,
}

impl Field {
    /// Channel names, in file order.
    pub fn names(&self) -> Vec<&str> {
        self.channels.iter().map(|c| c.0.as_str()).collect()
    }

    /// Keeps only the named channels, in the order given; errors name a missing channel.
    ///
    /// # Errors
    /// [`Error::Format`] naming `path` and the first channel of `names` the field lacks.
    pub fn select(self, names: &[String], path: &Path) -> Result<Field> {
        let mut out = Vec::with_capacity(names.len());
        for n in names {
            match self.channels.iter().find(|c| &c.0 == n) {
                Some(c) => out.push(c.clone()),
                None => {
                    return Err(Error::format(
                        path,
                        format!("no channel `{n}`; channels are {:?}", self.names()),
                    ))
                }
            }
        }
        Ok(Field {
            shape: self.shape,
            channels: out,
        })
    }
}

/// Reads a `.npy` (f16/f32/f64, rank 1–4), an EXR (any channels) or a PNG (8/16-bit gray, gray +
/// alpha, RGB or RGBA, as `v / (2^bits − 1)` without gamma decoding) as a [`Field`].
///
/// # Errors
/// Those of the format's reader; [`Error::Format`] for an unsupported extension, rank or PNG colour
/// type.
pub fn read_field(path: &Path) -> Result<Field> {
    match super::extension(path).as_str() {
        "npy" => {
            let a = read_npy(path)?;
            if a.shape.is_empty() || a.shape.len() > 4 {
                return Err(Error::format(
                    path,
                    format!("expected an array of rank 1 to 4, got shape {:?}", a.shape),
                ));
            }
            Ok(Field {
                shape: a.shape,
                channels: vec![(String::new(), a.data)],
            })
        }
        "exr" => {
            let img = read_exr(path)?;
            Ok(Field {
                shape: vec![img.height, img.width],
                channels: img
                    .channels
                    .into_iter()
                    .map(|(n, v)| (n, v.into_iter().map(f64::from).collect()))
                    .collect(),
            })
        }
        "png" => super::image_io::read_png(path),
        _ => Err(Error::format(
            path,
            "unknown file type; expected .npy, .exr or .png",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_rgb_channels_are_split_and_scaled() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.png");
        super::super::write_png_rgb8(&p, 2, 1, vec![255, 0, 51, 0, 255, 102]).unwrap();
        let f = read_field(&p).unwrap();
        assert_eq!(f.shape, vec![1, 2]);
        assert_eq!(f.names(), vec!["R", "G", "B"]);
        assert_eq!(f.channels[0].1, vec![1.0, 0.0]);
        assert_eq!(f.channels[2].1, vec![0.2, 0.4]);
        let g = f.select(&["B".into()], &p).unwrap();
        assert_eq!(g.channels.len(), 1);
        let e = read_field(&p)
            .unwrap()
            .select(&["Z".into()], &p)
            .unwrap_err();
        assert!(e.to_string().contains("no channel `Z`"));
    }
}
