//! Decomposing a whole map the way `wavelet::store` records it: the pyramid in the requested
//! precision, the zero mode's margin widened until a residual tolerance is met, and the round
//! trip's relative residual `r` measured against the map as that precision holds it.
//!
//! One driver for every front end (command line, Python), so the stored `r` and the layers are
//! the same bits whichever calls it.

use super::grid2::Coeffs;
use super::store::{self};
use super::{
    decompose_1d, decompose_2d, rel_residual, rows_first, Extension, Packed, Pyramid, Scalar,
    Transform,
};
use crate::error::{Error, Result};
use crate::io::Dtype;
use std::path::Path;

/// The pyramid of a map, in one of the two orderings (4.5.2).
#[derive(Clone, Debug, PartialEq)]
pub enum MapPyramid<T> {
    /// Per-level φφ/φψ/ψφ/ψψ layers ([`decompose_1d`], [`decompose_2d`]).
    Alternating(Pyramid<T>),
    /// Rows fully decomposed, then columns ([`rows_first()`]), one packed array.
    RowsFirst(Packed<T>),
}

/// A decomposed map with the residual recorded beside it.
#[derive(Clone, Debug, PartialEq)]
pub struct MapDecomposition<T> {
    pub pyramid: MapPyramid<T>,
    /// The transform finally used (the margin may have been widened for `tolerance`).
    pub transform: Transform,
    /// `max|C − reconstruction| / max|C|` over the reconstruction's full support, `C` the map
    /// rounded to `T` (0 for an all-zero map). Periodic mode: the rounding of the round trip.
    pub r: f64,
    /// The same maximum over the map's own samples only.
    pub r_inside: f64,
}

/// The map rounded to `T`, reusing `x`'s memory when `T` is f64.
fn rounded<T: Scalar>(x: Vec<f64>) -> Vec<T> {
    let any: Box<dyn std::any::Any> = Box::new(x);
    match any.downcast::<Vec<T>>() {
        Ok(same) => *same,
        Err(any) => match any.downcast::<Vec<f64>>() {
            Ok(x) => x.iter().map(|&v| T::from_f64(v)).collect(),
            Err(_) => unreachable!("the box holds the Vec<f64> it was made of"),
        },
    }
}

/// Decomposes the map `x` of shape `[n]` or `[n0, n1]` in the arithmetic `T`.
///
/// `rows_first` selects the packed ordering (2D only). `tolerance` (zero mode, alternating
/// ordering only): the margin is widened, doubling from `t.margin` (or 1), until the
/// decomposition's residual is at most `tolerance`, up to [`super::MAX_MARGIN`]. The values are
/// first rounded to `T`; `r` is measured against those rounded values.
///
/// # Errors
/// [`Error::Parameter`] naming `shape`, `tolerance` or `ordering` for a combination outside the
/// above, or when no margin up to the limit reaches the tolerance; those of [`decompose_1d`],
/// [`decompose_2d`] and [`rows_first()`] (sizes, levels, non-finite values).
pub fn decompose_map<T: Scalar>(
    t: &Transform,
    x: &[f64],
    shape: &[usize],
    rows_first_ordering: bool,
    tolerance: Option<f64>,
) -> Result<MapDecomposition<T>> {
    decompose_map_owned(t, x.to_vec(), shape, rows_first_ordering, tolerance)
}

/// [`decompose_map`] of a map the caller gives away: its memory holds the rounded map (no copy
/// when `T` is f64). The same results, bit for bit.
///
/// # Errors
/// As [`decompose_map`].
pub fn decompose_map_owned<T: Scalar>(
    t: &Transform,
    x: Vec<f64>,
    shape: &[usize],
    rows_first_ordering: bool,
    tolerance: Option<f64>,
) -> Result<MapDecomposition<T>> {
    if shape.is_empty() || shape.len() > 2 {
        return Err(Error::param(
            "shape",
            "a 1D or 2D map",
            format!("{shape:?}"),
        ));
    }
    let xt: Vec<T> = rounded(x);
    let (n0, n1) = if shape.len() == 1 {
        (1, shape[0])
    } else {
        (shape[0], shape[1])
    };
    if rows_first_ordering {
        if shape.len() != 2 {
            return Err(Error::param(
                "ordering",
                "alternating for a 1D map (rows-first needs a 2D map)",
                format!("rows-first with shape {shape:?}"),
            ));
        }
        if let Some(tol) = tolerance {
            return Err(Error::param(
                "tolerance",
                "none with the rows-first ordering (alternating only)",
                tol,
            ));
        }
        let p = rows_first(t, &xt, [shape[0], shape[1]])?;
        let (r, r_inside) = rel_residual(&xt, &p.reconstruct_full(), n0, n1);
        return Ok(MapDecomposition {
            pyramid: MapPyramid::RowsFirst(p),
            transform: t.clone(),
            r,
            r_inside,
        });
    }
    let (mut p, t, xt) = alternating::<T>(t, xt, shape, tolerance)?;
    let (r, r_inside) = rel_residual(&xt, &p.reconstruct_full(), n0, n1);
    p.residual_inside = Some(r_inside);
    Ok(MapDecomposition {
        pyramid: MapPyramid::Alternating(p),
        transform: t,
        r,
        r_inside,
    })
}

/// The alternating decomposition of the rounded map `xt` (the tolerance loop of
/// [`decompose_map`]); returns the pyramid, the transform finally used and `xt`.
fn alternating<T: Scalar>(
    t: &Transform,
    xt: Vec<T>,
    shape: &[usize],
    tolerance: Option<f64>,
) -> Result<(Pyramid<T>, Transform, Vec<T>)> {
    let mut t = t.clone();
    let decompose = |t: &Transform| -> Result<Pyramid<T>> {
        if shape.len() == 1 {
            decompose_1d(t, &xt)
        } else {
            decompose_2d(t, &xt, [shape[0], shape[1]])
        }
    };
    let mut p = decompose(&t)?;
    if let Some(tol) = tolerance {
        if t.boundary != Extension::Zero {
            return Err(Error::param(
                "tolerance",
                "none in periodic mode (zero mode only)",
                tol,
            ));
        }
        if !(tol > 0.0 && tol.is_finite()) {
            return Err(Error::param("tolerance", "a positive number", tol));
        }
        // r includes the round trip's rounding, a few ε of the precision: no margin reaches a
        // tolerance below 4ε
        let floor = 4.0 * T::EPSILON;
        if tol < floor {
            return Err(Error::param(
                "tolerance",
                format!(
                    "at least {floor:e} (4 ε of the precision: r includes the round trip's rounding, so no margin reaches less)"
                ),
                format!("{tol:e}"),
            ));
        }
        let mut k = t.margin.0.max(1);
        while p.residual.unwrap_or(0.0) > tol {
            if k > super::MAX_MARGIN {
                return Err(Error::param(
                    "tolerance",
                    format!(
                        "a residual reached with a margin up to {} (last r = {:e})",
                        super::MAX_MARGIN,
                        p.residual.unwrap_or(0.0)
                    ),
                    tol,
                ));
            }
            t = t.clone().with_margin(k);
            p = decompose(&t)?;
            k *= 2;
        }
    }
    Ok((p, t, xt))
}

/// The shape check and rounding of [`decompose_map`] for the alternating ordering.
fn decompose_alternating<T: Scalar>(
    t: &Transform,
    x: Vec<f64>,
    shape: &[usize],
    tolerance: Option<f64>,
) -> Result<(Pyramid<T>, Vec<T>)> {
    if shape.is_empty() || shape.len() > 2 {
        return Err(Error::param(
            "shape",
            "a 1D or 2D map",
            format!("{shape:?}"),
        ));
    }
    let (p, _, xt) = alternating::<T>(t, rounded(x), shape, tolerance)?;
    Ok((p, xt))
}

/// [`Pyramid::reconstruct_full`] of a pyramid given away: the same operations in the same order
/// (so the same bits, tested), but each level's layers are dropped as soon as they are used, so
/// the reconstruction never holds the whole pyramid beside its finest level.
pub fn reconstruct_full_owned<T: Scalar>(p: Pyramid<T>) -> Coeffs<T> {
    use super::grid2;
    let dims = p.input_shape.len();
    let b = p.transform.basis.clone();
    let periodic = p.transform.boundary == Extension::Periodic;
    let levels = p.transform.levels;
    let per = if dims == 1 { 1 } else { 3 };
    let approx = p.approx;
    let mut details = p.details.into_iter();
    let mut a: Option<Coeffs<T>> = None;
    for _ in 0..levels {
        let ls: Vec<_> = details.by_ref().take(per).collect();
        let next = {
            let av = a.as_ref().map(|c| c.view()).unwrap_or(approx.view());
            if dims == 1 {
                grid2::synthesize_axis(av, ls[0].view(), 1, &b, periodic)
            } else {
                let (lo, hi) = super::synthesize_level_axis0(
                    av,
                    [ls[0].view(), ls[1].view(), ls[2].view()],
                    &b,
                    periodic,
                );
                // the level's inputs are not needed any more
                drop(ls);
                drop(a.take());
                super::synthesize_level_axis1(lo, hi, &b, periodic)
            }
        };
        a = Some(next);
    }
    a.unwrap_or_else(|| Coeffs {
        spans: approx.spans(),
        data: approx.data,
    })
}

/// What [`decompose_map_to_dir`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The transform finally used (as [`MapDecomposition::transform`]).
    pub transform: Transform,
    /// As [`MapDecomposition::r`].
    pub r: f64,
    /// As [`MapDecomposition::r_inside`].
    pub r_inside: f64,
    /// Alternating ordering: the number of layers; rows-first: 1.
    pub layers: usize,
    /// Rows-first ordering: the packed array's shape.
    pub packed_shape: Option<Vec<usize>>,
}

/// [`decompose_map_owned`] then [`MapDecomposition::write`], in less memory: the layers are
/// written first, then the round trip that measures `r` consumes the pyramid
/// ([`reconstruct_full_owned`]), then the manifest is written. The same files, bit for bit, as
/// the two calls (tested); the folder is still replaced as a whole or not at all.
///
/// `reload` (alternating ordering), a way to read the map again (its file): then the map is not
/// held during the round trip but read again for `r`, and refused if its values' fingerprint
/// changed; without it the map is kept in memory.
///
/// # Errors
/// Those of [`decompose_map`] and [`store::write_pyramid`]; those of `reload`;
/// [`Error::Parameter`] naming `map` when the map read again differs from the one decomposed.
pub fn decompose_map_to_dir<T: Scalar>(
    t: &Transform,
    x: Vec<f64>,
    shape: &[usize],
    rows_first_ordering: bool,
    tolerance: Option<f64>,
    dir: &Path,
    precision: Dtype,
    reload: Option<&dyn Fn() -> Result<Vec<f64>>>,
) -> Result<Written> {
    if rows_first_ordering {
        // one packed array: no layer to drop early
        let d = decompose_map_owned::<T>(t, x, shape, true, tolerance)?;
        d.write(dir, precision)?;
        let MapPyramid::RowsFirst(p) = &d.pyramid else {
            unreachable!("rows-first ordering gives a packed decomposition")
        };
        return Ok(Written {
            transform: d.transform.clone(),
            r: d.r,
            r_inside: d.r_inside,
            layers: 1,
            packed_shape: Some(p.shape.clone()),
        });
    }
    // with a way to read the map again, it is not held beside the pyramid and the round trip:
    // only its fingerprint, checked when it is read back for r; without a tolerance loop the
    // map is given to the decomposition, which releases it as soon as it has read it
    let (p, kept, print) = match reload {
        Some(_) if tolerance.is_none() && (1..=2).contains(&shape.len()) => {
            let xt = rounded::<T>(x);
            let print = fingerprint(&xt);
            (super::decompose_owned(t, xt, shape)?, None, print)
        }
        Some(_) => {
            let (p, xt) = decompose_alternating::<T>(t, x, shape, tolerance)?;
            let print = fingerprint(&xt);
            drop(xt);
            (p, None, print)
        }
        None => {
            let (p, xt) = decompose_alternating::<T>(t, x, shape, tolerance)?;
            (p, Some(xt), 0)
        }
    };
    let (n0, n1) = if shape.len() == 1 {
        (1, shape[0])
    } else {
        (shape[0], shape[1])
    };
    let transform = p.transform.clone();
    let layers = p.layers().count();
    let (r, r_inside) = store::write_pyramid_then_residual(dir, p, precision, |p| {
        let full = reconstruct_full_owned(p);
        let again;
        let x = match (&kept, reload) {
            (Some(x), _) => x,
            (None, Some(reload)) => {
                again = rounded::<T>(reload()?);
                if again.len() != n0 * n1 || fingerprint(&again) != print {
                    return Err(Error::param(
                        "map",
                        "the same map when it is read again to measure r",
                        "a map that changed while it was decomposed",
                    ));
                }
                &again
            }
            (None, None) => unreachable!("the map is kept when it cannot be read again"),
        };
        Ok(rel_residual(x, &full, n0, n1))
    })?;
    Ok(Written {
        transform,
        r,
        r_inside,
        layers,
        packed_shape: None,
    })
}

/// A 64-bit fingerprint of the values' bits (blocks mixed in parallel, combined in order).
fn fingerprint<T: Scalar>(x: &[T]) -> u64 {
    use crate::num::rng::splitmix64_mix;
    use rayon::prelude::*;
    let blocks: Vec<u64> = x
        .par_chunks(1 << 16)
        .map(|c| {
            c.iter()
                .fold(0u64, |h, v| splitmix64_mix(h ^ v.to_f64().to_bits()))
        })
        .collect();
    blocks
        .iter()
        .fold(x.len() as u64, |h, &b| splitmix64_mix(h ^ b))
}

impl<T: Scalar> MapDecomposition<T> {
    /// Writes the decomposition to `dir` ([`store::write_pyramid`] or [`store::write_packed`]),
    /// the arrays in `precision`.
    ///
    /// # Errors
    /// Those of the two writers.
    pub fn write(&self, dir: &Path, precision: Dtype) -> Result<()> {
        match &self.pyramid {
            MapPyramid::Alternating(p) => store::write_pyramid(dir, p, self.r, precision),
            MapPyramid::RowsFirst(p) => store::write_packed(dir, p, self.r, precision),
        }
    }

    /// The manifest [`MapDecomposition::write`] writes ([`store::pyramid_manifest`] or
    /// [`store::packed_manifest`]), built in memory.
    pub fn manifest(&self, precision: Dtype) -> store::Manifest {
        match &self.pyramid {
            MapPyramid::Alternating(p) => store::pyramid_manifest(p, self.r, precision),
            MapPyramid::RowsFirst(p) => store::packed_manifest(p, self.r, precision),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bspline::BSpline;

    /// Reference: the residual by its definition on a hand-made full-support grid.
    #[test]
    fn rel_residual_is_max_error_over_max_value() {
        use super::super::Span;
        // map 1×2 = [2, -4]; reconstruction on span [-1, 2] = [0.5, 2, -3, 0.25]
        let full = Coeffs {
            spans: [Span { lo: 0, len: 1 }, Span { lo: -1, len: 4 }],
            data: vec![0.5, 2.0, -3.0, 0.25],
        };
        let (all, inside) = rel_residual(&[2.0f64, -4.0], &full, 1, 2);
        assert_eq!(all, 1.0 / 4.0); // |-3 - -4| = 1 over max 4
        assert_eq!(inside, 1.0 / 4.0);
        let full2 = Coeffs {
            data: vec![2.0, 2.0, -4.0, 0.0],
            ..full
        };
        let (all, inside) = rel_residual(&[2.0f64, -4.0], &full2, 1, 2);
        assert_eq!((all, inside), (0.5, 0.0)); // outside element 2 over max 4
                                               // a reconstruction on the map's own span (periodic mode's one-pass branch)
        let own = Coeffs {
            spans: [Span { lo: 0, len: 1 }, Span { lo: 0, len: 2 }],
            data: vec![2.5, -4.0],
        };
        let (all, inside) = rel_residual(&[2.0f64, -4.0], &own, 1, 2);
        assert_eq!((all, inside), (0.125, 0.125)); // |2.5 - 2| over max 4
    }

    #[test]
    fn periodic_haar_round_trip_and_refusals() {
        let t = Transform::new(BSpline::parse("haar").unwrap(), 2, Extension::Periodic);
        let x: Vec<f64> = (0..16).map(|i| (i * i) as f64 / 7.0).collect();
        let d = decompose_map::<f64>(&t, &x, &[4, 4], false, None).unwrap();
        assert!(d.r < 1e-15, "{}", d.r);
        let e = decompose_map::<f64>(&t, &x, &[4, 4], false, Some(1e-3)).unwrap_err();
        assert!(e.to_string().contains("tolerance"), "{e}");
        let e = decompose_map::<f64>(&t, &x, &[16], true, None).unwrap_err();
        assert!(e.to_string().contains("ordering"), "{e}");
        let e = decompose_map::<f64>(&t, &x, &[2, 2, 4], false, None).unwrap_err();
        assert!(e.to_string().contains("shape"), "{e}");
    }

    fn test_map(n0: usize, n1: usize) -> Vec<f64> {
        let mut g = crate::num::rng::Lcg(5);
        (0..n0 * n1).map(|_| g.range(-3.0, 3.0)).collect()
    }

    /// Reference: the borrowing [`Pyramid::reconstruct_full`]; the consuming one must give the
    /// same spans and bits, every basis, both boundaries, 1D and 2D, f32 and f64.
    #[test]
    fn owned_reconstruction_is_bit_identical() {
        for basis in ["haar", "linear", "quadratic"] {
            for boundary in [Extension::Periodic, Extension::Zero] {
                let t = Transform::new(BSpline::parse(basis).unwrap(), 3, boundary);
                let x = test_map(16, 24);
                let p = decompose_2d(&t, &x, [16, 24]).unwrap();
                let want = p.reconstruct_full();
                let got = reconstruct_full_owned(p);
                assert_eq!(got.spans, want.spans, "{basis} {boundary:?}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got.data), bits(&want.data), "{basis} {boundary:?}");
                let x1 = test_map(1, 40);
                let p = decompose_1d(&t, &x1).unwrap();
                let want = p.reconstruct_full();
                let got = reconstruct_full_owned(p);
                assert_eq!(bits(&got.data), bits(&want.data), "1D {basis} {boundary:?}");
                let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
                let p = decompose_2d(&t, &x32, [16, 24]).unwrap();
                let want = p.reconstruct_full();
                assert_eq!(reconstruct_full_owned(p).data, want.data, "f32 {basis}");
            }
        }
    }

    /// Reference: the borrowing [`decompose_2d`] / [`decompose_1d`]; the map given away must
    /// give the same layers, bit for bit, every basis, both boundaries, near the ends of the
    /// normal range too (the scaled copy is the one released), and the same refusals.
    #[test]
    fn owned_decomposition_is_bit_identical() {
        let bits = |p: &Pyramid<f64>| {
            p.layers()
                .flat_map(|l| l.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        for basis in ["haar", "linear", "quadratic"] {
            for boundary in [Extension::Periodic, Extension::Zero] {
                for scale in [1.0, 1e-305, 1e305] {
                    let t = Transform::new(BSpline::parse(basis).unwrap(), 3, boundary);
                    let x: Vec<f64> = test_map(16, 24).iter().map(|v| v * scale).collect();
                    let want = decompose_2d(&t, &x, [16, 24]).unwrap();
                    let got = super::super::decompose_owned(&t, x.clone(), &[16, 24]).unwrap();
                    assert_eq!(bits(&got), bits(&want), "{basis} {boundary:?} {scale:e}");
                    assert_eq!(got.residual, want.residual);
                    let x1: Vec<f64> = test_map(1, 40).iter().map(|v| v * scale).collect();
                    let want = decompose_1d(&t, &x1).unwrap();
                    let got = super::super::decompose_owned(&t, x1, &[40]).unwrap();
                    assert_eq!(bits(&got), bits(&want), "1D {basis} {boundary:?} {scale:e}");
                }
            }
        }
        let t = Transform::new(BSpline::parse("haar").unwrap(), 3, Extension::Periodic);
        let e = super::super::decompose_owned(&t, test_map(1, 12), &[12]).unwrap_err();
        let want = decompose_1d(&t, &test_map(1, 12)).unwrap_err();
        assert_eq!(e.to_string(), want.to_string());
        let mut x = test_map(8, 8);
        x[9] = f64::NAN;
        let e = super::super::decompose_owned(&t, x.clone(), &[8, 8]).unwrap_err();
        assert_eq!(
            e.to_string(),
            decompose_2d(&t, &x, [8, 8]).unwrap_err().to_string()
        );
    }

    /// Reference: [`decompose_map`] then [`MapDecomposition::write`] (the two-step path); the
    /// one-step writer must leave the same files, the same bytes (manifest included, but for
    /// its provenance block, which records the process).
    #[test]
    fn writing_while_reconstructing_gives_the_same_files() {
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, Extension, Option<f64>, bool, Vec<usize>); 5] = [
            ("haar", Extension::Periodic, None, false, vec![16, 32]),
            ("quadratic", Extension::Periodic, None, false, vec![16, 32]),
            ("linear", Extension::Zero, Some(1e-6), false, vec![16, 32]),
            ("quadratic", Extension::Zero, None, false, vec![48]),
            ("linear", Extension::Periodic, None, true, vec![16, 32]),
        ];
        for (c, (basis, boundary, tol, rows_first, shape)) in cases.iter().enumerate() {
            let t = Transform::new(BSpline::parse(basis).unwrap(), 2, *boundary);
            let x = test_map(1, shape.iter().product());
            for precision in [Dtype::F64, Dtype::F32] {
                let (a, b) = (
                    dir.path().join(format!("a{c}")),
                    dir.path().join(format!("b{c}")),
                );
                let written = if precision == Dtype::F64 {
                    let d = decompose_map::<f64>(&t, &x, shape, *rows_first, *tol).unwrap();
                    d.write(&a, precision).unwrap();
                    let w = decompose_map_to_dir::<f64>(
                        &t,
                        x.clone(),
                        shape,
                        *rows_first,
                        *tol,
                        &b,
                        precision,
                        None,
                    )
                    .unwrap();
                    assert_eq!(
                        (w.r, w.r_inside, &w.transform),
                        (d.r, d.r_inside, &d.transform)
                    );
                    w
                } else {
                    let d = decompose_map::<f32>(&t, &x, shape, *rows_first, *tol).unwrap();
                    d.write(&a, precision).unwrap();
                    let w = decompose_map_to_dir::<f32>(
                        &t,
                        x.clone(),
                        shape,
                        *rows_first,
                        *tol,
                        &b,
                        precision,
                        Some(&|| Ok(x.clone())),
                    )
                    .unwrap();
                    assert_eq!(
                        (w.r, w.r_inside, &w.transform),
                        (d.r, d.r_inside, &d.transform)
                    );
                    w
                };
                if precision == Dtype::F64 {
                    // the map read again: the same r; a changed map is refused
                    let c2 = dir.path().join(format!("c{c}"));
                    let w = decompose_map_to_dir::<f64>(
                        &t,
                        x.clone(),
                        shape,
                        *rows_first,
                        *tol,
                        &c2,
                        precision,
                        Some(&|| Ok(x.clone())),
                    )
                    .unwrap();
                    assert_eq!((w.r, w.r_inside), (written.r, written.r_inside));
                    if !*rows_first {
                        let mut y = x.clone();
                        y[3] = f64::from_bits(y[3].to_bits() ^ 1);
                        let e = decompose_map_to_dir::<f64>(
                            &t,
                            x.clone(),
                            shape,
                            false,
                            *tol,
                            &c2,
                            precision,
                            Some(&|| Ok(y.clone())),
                        )
                        .unwrap_err();
                        assert!(e.to_string().contains("map"), "{e}");
                    }
                }
                let mut names: Vec<_> = std::fs::read_dir(&a)
                    .unwrap()
                    .map(|e| e.unwrap().file_name())
                    .collect();
                names.sort();
                let mut names_b: Vec<_> = std::fs::read_dir(&b)
                    .unwrap()
                    .map(|e| e.unwrap().file_name())
                    .collect();
                names_b.sort();
                assert_eq!(names, names_b, "case {c}");
                let layers = if *rows_first { 1 } else { names.len() - 1 };
                assert_eq!(written.layers, layers);
                for n in &names {
                    let (fa, fb) = (
                        std::fs::read(a.join(n)).unwrap(),
                        std::fs::read(b.join(n)).unwrap(),
                    );
                    if n == "manifest.json" {
                        let strip = |bytes: &[u8]| {
                            let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                            v.as_object_mut().unwrap().remove("provenance");
                            v
                        };
                        assert_eq!(strip(&fa), strip(&fb), "case {c} manifest");
                    } else {
                        assert_eq!(fa, fb, "case {c} {n:?}");
                    }
                }
            }
        }
    }

    /// The manifest built in memory is the file written, byte for byte, and the pyramid
    /// validated from parts in memory is the one read from the folder.
    #[test]
    fn in_memory_manifest_and_parts_are_the_stored_ones() {
        let dir = tempfile::tempdir().unwrap();
        let x: Vec<f64> = (0..16 * 32).map(|i| ((i * 7) % 11) as f64 * 0.25).collect();
        let cases = [
            ("quadratic", Extension::Zero, false),
            ("linear", Extension::Periodic, false),
            ("haar", Extension::Periodic, true),
        ];
        for (c, (basis, boundary, rows_first)) in cases.into_iter().enumerate() {
            let t = Transform::new(BSpline::parse(basis).unwrap(), 2, boundary);
            for precision in [Dtype::F64, Dtype::F32] {
                let d = decompose_map::<f64>(&t, &x, &[16, 32], rows_first, None).unwrap();
                let out = dir.path().join(format!("p{c}{precision:?}"));
                d.write(&out, precision).unwrap();
                let text = std::fs::read_to_string(out.join("manifest.json")).unwrap();
                assert_eq!(d.manifest(precision).to_json().unwrap(), text);
                let (from_dir, man) = store::read_pyramid(&out).unwrap();
                let rounded = |v: &[f64]| v.iter().map(|&v| precision.round(v)).collect();
                let mut arrays: std::collections::HashMap<String, crate::io::Array> =
                    match &d.pyramid {
                        MapPyramid::Alternating(p) => p
                            .layers()
                            .map(|l| {
                                let a = crate::io::Array::new(l.shape.clone(), rounded(&l.data))
                                    .unwrap();
                                (format!("{}.npy", l.file_stem()), a)
                            })
                            .collect(),
                        MapPyramid::RowsFirst(p) => [(
                            "packed.npy".to_string(),
                            crate::io::Array::new(p.shape.clone(), rounded(&p.data)).unwrap(),
                        )]
                        .into(),
                    };
                let value: serde_json::Value = serde_json::from_str(&text).unwrap();
                let (from_parts, man2) =
                    store::pyramid_from_parts(value.clone(), Path::new("memory"), |f| {
                        Ok(arrays.remove(f).unwrap())
                    })
                    .unwrap();
                assert_eq!(man, man2);
                match (from_dir, from_parts) {
                    (store::Stored::Alternating(a), store::Stored::Alternating(b)) => {
                        assert_eq!(a, b)
                    }
                    (store::Stored::RowsFirst(a), store::Stored::RowsFirst(b)) => assert_eq!(a, b),
                    _ => panic!("{basis}: the orderings differ"),
                }
                // a part that disagrees with the manifest is refused, named as a file of `origin`
                let e = store::pyramid_from_parts(value, Path::new("memory"), |_| {
                    crate::io::Array::new(vec![1], vec![0.0])
                })
                .unwrap_err()
                .to_string();
                assert!(e.starts_with("memory/"), "{e}");
            }
        }
    }
}
