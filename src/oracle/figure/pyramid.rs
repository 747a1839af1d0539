//! The figure of a wavelet pyramid (thesis ch. 4, 9.1.2): the input field and the
//! approximation, then per level (coarsest first) the three detail layers, each layer a grey
//! tile magnified to about 160 pixels.

use super::{panel, stack, Picture};
use crate::error::Result;
use crate::wavelet::Pyramid;

/// The side, in pixels, that [`pyramid_figure`] magnifies every tile to (at least; whole factors).
const TILE_SIDE: usize = 160;

/// A signed `rows × cols` layer as a grey picture: 50 % grey = 0, black and white = ∓ its
/// largest |value|, magnified by the whole factor that makes it at least `side` pixels wide.
///
/// # Errors
/// [`crate::Error::Shape`] when `data.len()` is not `rows·cols`.
pub fn grey_tile(rows: usize, cols: usize, data: &[f64], side: usize) -> Result<Picture> {
    let m = data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rgb = data
        .iter()
        .flat_map(|&x| {
            let g = if m > 0.0 { 0.5 + 0.5 * x / m } else { 0.5 };
            [(g.clamp(0.0, 1.0) * 255.0).round() as u8; 3]
        })
        .collect();
    let k = side.div_ceil(cols.max(1)).max(1);
    Ok(Picture::from_rgb(cols, rows, rgb)?.magnified(k))
}

/// The pyramid `p` of the 2D field `input` (`shape = [rows, cols]`) as one picture: a first
/// row titled `title` with the input (labelled `input_label`) and the approximation, one row
/// per level (coarsest first) with its detail layers, each labelled with its level, kind and
/// shape, and the `caption` lines beneath. Every layer is a [`grey_tile`].
///
/// # Errors
/// [`crate::Error::Shape`] when a layer's data does not match its shape.
pub fn pyramid_figure(
    title: &str,
    input_label: &str,
    input: &[f64],
    shape: [usize; 2],
    p: &Pyramid<f64>,
    caption: &[String],
) -> Result<Picture> {
    let field = grey_tile(shape[0], shape[1], input, TILE_SIDE)?;
    let approx = &p.approx;
    let a = grey_tile(approx.shape[0], approx.shape[1], &approx.data, TILE_SIDE)?;
    let mut rows = vec![panel(
        title,
        &[
            (input_label, &field),
            (
                &format!("approximation {}×{}", approx.shape[0], approx.shape[1]),
                &a,
            ),
        ],
        &[],
    )];
    let mut levels: Vec<usize> = p.details.iter().map(|d| d.level).collect();
    levels.dedup();
    for level in levels {
        let tiles: Vec<(String, Picture)> = p
            .details
            .iter()
            .filter(|d| d.level == level)
            .map(|d| {
                let t = grey_tile(d.shape[0], d.shape[1], &d.data, TILE_SIDE)?;
                Ok((
                    format!(
                        "level {level} {} {}×{}",
                        d.kind.name(),
                        d.shape[0],
                        d.shape[1]
                    ),
                    t,
                ))
            })
            .collect::<Result<_>>()?;
        let refs: Vec<(&str, &Picture)> = tiles.iter().map(|(n, t)| (n.as_str(), t)).collect();
        rows.push(panel("", &refs, &[]));
    }
    rows.push(panel("", &[], caption));
    Ok(stack(&rows))
}
