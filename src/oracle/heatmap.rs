//! Magnified difference images (thesis fig. 8.6, 9.3): |a − b| scaled so the largest difference
//! (or a fixed scale) is white, through a black → red → yellow → white ramp ([`ramp`]).

/// Lays a field of `shape` (rank 1–3) out as a 2D image: rank 1 is one row, rank 2 is
/// `[rows, cols]`, rank 3 `[n0, n1, n2]` becomes the `n0` slices `[n1, n2]` side by side with a
/// one-pixel gap. Returns (width, height, and for each pixel the source index or `None`).
pub fn layout(shape: &[usize]) -> Option<(usize, usize, Vec<Option<usize>>)> {
    match *shape {
        [n] => Some((n, 1, (0..n).map(Some).collect())),
        [h, w] => Some((w, h, (0..w * h).map(Some).collect())),
        [s, h, w] => {
            let width = s * w + s.saturating_sub(1);
            let mut px = vec![None; width * h];
            for k in 0..s {
                for y in 0..h {
                    for x in 0..w {
                        px[y * width + k * (w + 1) + x] = Some((k * h + y) * w + x);
                    }
                }
            }
            Some((width, h, px))
        }
        _ => None,
    }
}

/// The heatmap's colour of `t` in [0, 1] (clamped; NaN is black): black → red (1/3) → yellow
/// (2/3) → white (1), each channel linear in `t` over its third.
pub fn ramp(t: f64) -> [u8; 3] {
    let t = if t.is_nan() {
        0.0
    } else {
        t.clamp(0.0, 1.0) * 3.0
    };
    let c = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [c(t), c(t - 1.0), c(t - 2.0)]
}

/// RGB bytes of the heatmap of per-element differences `diff` (non-finite = magenta), each
/// scaled by `1 / max` with `max` the largest finite |diff|. Returns `None` for ranks it cannot
/// lay out.
pub fn heatmap(diff: &[f64], shape: &[usize]) -> Option<(usize, usize, Vec<u8>)> {
    heatmap_scaled(diff, shape, None).map(|(w, h, rgb, _)| (w, h, rgb))
}

/// [`heatmap`] with the value shown white fixed at `max` (larger differences saturate to white)
/// when given; `None`: the largest finite |diff|. Returns (width, height, RGB bytes, the scale
/// used); the scale is 0 when every difference is 0 (then every pixel is black). A `max` that is
/// not finite and > 0 is replaced by the automatic scale.
pub fn heatmap_scaled(
    diff: &[f64],
    shape: &[usize],
    max: Option<f64>,
) -> Option<(usize, usize, Vec<u8>, f64)> {
    let (w, h, px) = layout(shape)?;
    let auto = diff
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, &v| m.max(v.abs()));
    let max = max.filter(|m| m.is_finite() && *m > 0.0).unwrap_or(auto);
    let mut rgb = Vec::with_capacity(w * h * 3);
    for p in px {
        let c = match p {
            None => [40, 40, 40],
            Some(i) if !diff[i].is_finite() => [255, 0, 255],
            Some(i) => ramp(if max > 0.0 { diff[i].abs() / max } else { 0.0 }),
        };
        rgb.extend_from_slice(&c);
    }
    Some((w, h, rgb, max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_places_slices_side_by_side() {
        let (w, h, px) = layout(&[2, 2, 3]).unwrap();
        assert_eq!((w, h), (7, 2));
        assert_eq!(px[0], Some(0));
        assert_eq!(px[3], None);
        assert_eq!(px[4], Some(6));
        assert_eq!(px[7 + 6], Some(11));
        assert!(layout(&[1, 1, 1, 1]).is_none());
        let (_, _, rgb) = heatmap(&[0.0, 2.0, f64::NAN], &[3]).unwrap();
        assert_eq!(&rgb[0..3], &[0, 0, 0]);
        assert_eq!(&rgb[3..6], &[255, 255, 255]);
        assert_eq!(&rgb[6..9], &[255, 0, 255]);
    }

    /// Reference: the ramp's breakpoints by its definition (1/3 red, 2/3 yellow, 1 white).
    #[test]
    fn a_fixed_scale_saturates_and_keeps_the_ramp() {
        let (_, _, rgb, m) = heatmap_scaled(&[0.5, 1.0, 4.0], &[3], Some(1.5)).unwrap();
        assert_eq!(m, 1.5);
        assert_eq!(&rgb[0..3], &ramp(1.0 / 3.0));
        assert_eq!(ramp(1.0 / 3.0), [255, 0, 0]);
        assert_eq!(&rgb[3..6], &[255, 255, 0]); // 1 / 1.5 = 2/3: yellow
        assert_eq!(&rgb[6..9], &[255, 255, 255]); // above the scale: white
        let (_, _, _, auto) = heatmap_scaled(&[0.5, -2.0], &[2], None).unwrap();
        assert_eq!(auto, 2.0);
        let (_, _, rgb, zero) = heatmap_scaled(&[0.0, 0.0], &[2], None).unwrap();
        assert_eq!((zero, rgb), (0.0, vec![0; 6]));
    }
}
