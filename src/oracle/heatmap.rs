//! Magnified difference images (thesis fig. 8.6, 9.3): |a − b| scaled so the largest difference
//! is white, through a black → red → yellow → white ramp.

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

fn ramp(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * 3.0;
    let c = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [c(t), c(t - 1.0), c(t - 2.0)]
}

/// RGB bytes of the heatmap of per-element differences `diff` (non-finite = magenta), each
/// scaled by `1 / max`. Returns `None` for ranks it cannot lay out.
pub fn heatmap(diff: &[f64], shape: &[usize]) -> Option<(usize, usize, Vec<u8>)> {
    let (w, h, px) = layout(shape)?;
    let max = diff
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, &v| m.max(v.abs()));
    let mut rgb = Vec::with_capacity(w * h * 3);
    for p in px {
        let c = match p {
            None => [40, 40, 40],
            Some(i) if !diff[i].is_finite() => [255, 0, 255],
            Some(i) => ramp(if max > 0.0 { diff[i].abs() / max } else { 0.0 }),
        };
        rgb.extend_from_slice(&c);
    }
    Some((w, h, rgb))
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
}
