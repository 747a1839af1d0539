//! The thesis' sampled integral patches (8.3.2.2) packed into one texture, with the lookup a
//! shader performs (8.3.3, eq. 8.17–8.18). The layout is a contract, stated in the module docs
//! of [`crate::patch`]; this file implements it.

use super::exact::{check_segment, closed_cell_integral, AxisFunction, Product};
use crate::bspline::BSpline;
use crate::error::{Error, Result};
use crate::io::Dtype;
use glam::DVec2;
use rayon::prelude::*;
use std::path::Path;

/// Largest texture side [`PatchTable::build`] accepts (a common `GL_MAX_TEXTURE_SIZE`).
pub const MAX_SIDE: usize = 16384;

/// One patch: the unit cell `[i, i+1) × [j, j+1)` of the support of `product` (x is the first
/// factor's variable).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Patch {
    pub product: Product,
    pub i: usize,
    pub j: usize,
}

impl Patch {
    /// A patch, checked against the basis: `i < s_x`, `j < s_y` (see [`Product::support`]).
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the patch cell when `i` or `j` lies outside the product's
    /// support.
    pub fn new(bs: &BSpline, product: Product, i: usize, j: usize) -> Result<Patch> {
        let (sx, sy) = product.support(bs);
        if i >= sx || j >= sy {
            return Err(Error::param(
                "patch cell (i, j)",
                format!(
                    "0 ≤ i < {sx}, 0 ≤ j < {sy} for {product} of order {}",
                    bs.order()
                ),
                format!("({i}, {j})"),
            ));
        }
        Ok(Patch { product, i, j })
    }

    /// Every patch of the basis: `s1² + s1·s2 + s2·s1 + s2²` of them, in the order φφ, φψ, ψφ,
    /// ψψ, then `j`, then `i`.
    pub fn all(bs: &BSpline) -> Vec<Patch> {
        let mut out = Vec::new();
        for product in Product::ALL {
            let (sx, sy) = product.support(bs);
            for j in 0..sy {
                for i in 0..sx {
                    out.push(Patch { product, i, j });
                }
            }
        }
        out
    }
}

/// Sample position `a/(n − 1)` of index `a` along one axis of a unit cell (`n ≥ 2`).
#[inline]
pub fn sample_position(n: usize, a: usize) -> f64 {
    a as f64 / (n - 1) as f64
}

/// The snapping rule: the sample index nearest to the cell-local coordinate `u`,
/// `clamp(floor(u·(n − 1) + ½), 0, n − 1)` (ties go up; `u` outside [0, 1] clamps).
#[inline]
pub fn snap(n: usize, u: f64) -> usize {
    let k = libm::floor(u * (n - 1) as f64 + 0.5);
    if k.is_nan() || k <= 0.0 {
        0
    } else {
        (k as usize).min(n - 1)
    }
}

/// The sampled patch table of one basis (thesis 8.3.2.2), as the f32 texture a GPU reads.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchTable {
    order: usize,
    n: usize,
    s1: usize,
    s2: usize,
    side: usize,
    texels: Vec<f32>,
}

impl PatchTable {
    /// Texture side `(s1 + s2)·n²` for order `m` and `n` samples per axis, or an error naming
    /// the limit.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `n` when `n < 2` or the table would exceed [`MAX_SIDE`] texels
    /// per side.
    pub fn side_for(bs: &BSpline, n: usize) -> Result<usize> {
        if n < 2 {
            return Err(Error::param("n (samples per cell axis)", "n ≥ 2", n));
        }
        let blocks = bs.phi_support() + bs.psi_support();
        let side = n
            .checked_mul(n)
            .and_then(|n2| n2.checked_mul(blocks))
            .filter(|&s| s <= MAX_SIDE)
            .ok_or_else(|| {
                Error::param(
                    "n (samples per cell axis)",
                    format!(
                        "(s1 + s2)·n² ≤ {MAX_SIDE} texels per side; s1 + s2 = {blocks} for {}",
                        bs.name()
                    ),
                    n,
                )
            })?;
        Ok(side)
    }

    /// Computes every entry exactly ([`super::segment_integral`] between the two samples,
    /// restricted to the patch's cell) and rounds it to f32. Parallel over texture rows;
    /// bit-identical whatever the number of threads.
    ///
    /// # Errors
    /// Those of [`PatchTable::side_for`].
    pub fn build(bs: &BSpline, n: usize) -> Result<PatchTable> {
        let side = Self::side_for(bs, n)?;
        let (s1, s2) = (bs.phi_support(), bs.psi_support());
        let mut texels = vec![0.0f32; side * side];
        let n2 = n * n;
        texels
            .par_chunks_mut(side)
            .enumerate()
            .for_each(|(row, out)| {
                let (by, cd) = (row / n2, row % n2);
                let (c, d) = (cd / n, cd % n);
                for (col, v) in out.iter_mut().enumerate() {
                    let (bx, ab) = (col / n2, col % n2);
                    let (a, b) = (ab / n, ab % n);
                    let patch = patch_of_block(s1, bx, by);
                    *v = sample_integral(bs, patch, n, [a, b, c, d]) as f32;
                }
            });
        Ok(PatchTable {
            order: bs.order(),
            n,
            s1,
            s2,
            side,
            texels,
        })
    }

    /// The table as a GPU holding it at lower precision sees it: every texel rounded to `dtype`
    /// (`F16`: round to nearest even from the f32 texel, as a GPU's f32 → R16F conversion does;
    /// `F32`, `F64`: unchanged). The texels stay f32 in memory and in the EXR (f16 values are
    /// exact in f32).
    pub fn rounded(&self, dtype: Dtype) -> PatchTable {
        let mut t = self.clone();
        if dtype == Dtype::F16 {
            for v in &mut t.texels {
                *v = half::f16::from_f32(*v).to_f32();
            }
        }
        t
    }

    /// Samples per cell axis.
    pub fn n(&self) -> usize {
        self.n
    }

    /// B-spline order m the table was built for.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Texture side in texels, `(s1 + s2)·n²`.
    pub fn side(&self) -> usize {
        self.side
    }

    /// The texels, row-major: `texels()[row·side + col]`, row 0 first (the EXR's first line).
    pub fn texels(&self) -> &[f32] {
        &self.texels
    }

    /// Block `(bx, by)` of a patch: `bx = i` (φ in x) or `s1 + i` (ψ in x), `by = j` (φ in y) or
    /// `s1 + j` (ψ in y).
    ///
    /// # Errors
    /// [`Error::Parameter`] when the patch lies outside this table's basis.
    pub fn block(&self, patch: Patch) -> Result<(usize, usize)> {
        self.check_patch(patch)?;
        let (fx, fy) = patch.product.factors();
        let off = |f: AxisFunction| if f == AxisFunction::Phi { 0 } else { self.s1 };
        Ok((off(fx) + patch.i, off(fy) + patch.j))
    }

    /// Texel `(col, row)` holding the integral of `patch` from sample `(a, b)` to sample
    /// `(c, d)` (`a, c` along x, `b, d` along y): `col = bx·n² + a·n + b`,
    /// `row = by·n² + c·n + d`.
    ///
    /// # Errors
    /// Those of [`PatchTable::block`]; [`Error::Parameter`] for a sample index ≥ n.
    pub fn texel(
        &self,
        patch: Patch,
        a: usize,
        b: usize,
        c: usize,
        d: usize,
    ) -> Result<(usize, usize)> {
        let (bx, by) = self.block(patch)?;
        let n = self.n;
        if a.max(b).max(c).max(d) >= n {
            return Err(Error::param(
                "sample index",
                format!("0 ≤ a, b, c, d < n = {n}"),
                format!("({a}, {b}, {c}, {d})"),
            ));
        }
        let n2 = n * n;
        Ok((bx * n2 + a * n + b, by * n2 + c * n + d))
    }

    /// The thesis' lookup: `entry` and `exit` in the cell's local coordinates (`[0, 1]²`,
    /// (0, 0) the cell's lower corner, x the first factor's axis) are snapped to the nearest
    /// samples by [`snap`] and the texel between them is returned (as f64, exactly the f32
    /// stored), in cell units: multiply by the level's cell size for world units.
    ///
    /// Coordinates outside [0, 1] are clamped (as a GPU clamps texture coordinates).
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite coordinate ([`check_segment`]); those of
    /// [`PatchTable::texel`].
    pub fn lookup(&self, patch: Patch, entry: DVec2, exit: DVec2) -> Result<f64> {
        if !(entry.is_finite() && exit.is_finite()) {
            return check_segment(entry, exit).map(|_| f64::NAN);
        }
        let n = self.n;
        let (col, row) = self.texel(
            patch,
            snap(n, entry.x),
            snap(n, entry.y),
            snap(n, exit.x),
            snap(n, exit.y),
        )?;
        Ok(self.texels[row * self.side + col] as f64)
    }

    /// Writes the table as a single-channel (`R`) f32 EXR of `side × side`, row 0 the first
    /// line of the file (see the module contract for the GPU's t axis).
    ///
    /// # Errors
    /// Those of [`crate::io::write_exr`].
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        crate::io::write_exr(path, self.side, self.side, &[("R", &self.texels)])
    }

    /// Reads a table written by [`PatchTable::write_exr`] (or by a GPU pipeline following the
    /// same contract) for basis `bs`; `n` is deduced from the side. Errors name the file and
    /// what was expected.
    ///
    /// # Errors
    /// Those of [`crate::io::read_exr`]; [`Error::Format`] naming the file when it is not a
    /// single-channel square table of a side valid for `bs`.
    pub fn read_exr(path: &Path, bs: &BSpline) -> Result<PatchTable> {
        let img = crate::io::read_exr(path)?;
        let blocks = bs.phi_support() + bs.psi_support();
        if img.channels.len() != 1 {
            let names: Vec<_> = img.channels.iter().map(|c| c.0.as_str()).collect();
            return Err(Error::format(
                path,
                format!("expected a single-channel (R) patch table, found channels {names:?}"),
            ));
        }
        let side = img.width;
        let n = (2..=MAX_SIDE)
            .take_while(|n| n * n * blocks <= side)
            .find(|n| n * n * blocks == side);
        let n = match n {
            Some(n) if img.height == side => n,
            _ => {
                return Err(Error::format(
                    path,
                    format!(
                        "a {}x{} image is not a patch table of {}: expected a square of side \
                         (s1 + s2)·n² = {blocks}·n², n ≥ 2",
                        img.width,
                        img.height,
                        bs.name()
                    ),
                ))
            }
        };
        let texels = img
            .channels
            .into_iter()
            .next()
            .map(|c| c.1)
            .unwrap_or_default();
        if let Some(k) = texels.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: format!("{}: patch table", path.display()),
                index: vec![k / side, k % side],
                value: texels[k] as f64,
            });
        }
        Ok(PatchTable {
            order: bs.order(),
            n,
            s1: bs.phi_support(),
            s2: bs.psi_support(),
            side,
            texels,
        })
    }

    fn check_patch(&self, patch: Patch) -> Result<()> {
        let (fx, fy) = patch.product.factors();
        let size = |f: AxisFunction| {
            if f == AxisFunction::Phi {
                self.s1
            } else {
                self.s2
            }
        };
        let (sx, sy) = (size(fx), size(fy));
        if patch.i >= sx || patch.j >= sy {
            return Err(Error::param(
                "patch cell (i, j)",
                format!(
                    "0 ≤ i < {sx}, 0 ≤ j < {sy} for {} of order {}",
                    patch.product, self.order
                ),
                format!("({}, {})", patch.i, patch.j),
            ));
        }
        Ok(())
    }
}

/// The patch stored in block `(bx, by)`.
fn patch_of_block(s1: usize, bx: usize, by: usize) -> Patch {
    let (fx, i) = if bx < s1 {
        (AxisFunction::Phi, bx)
    } else {
        (AxisFunction::Psi, bx - s1)
    };
    let (fy, j) = if by < s1 {
        (AxisFunction::Phi, by)
    } else {
        (AxisFunction::Psi, by - s1)
    };
    Patch {
        product: Product::from_factors(fx, fy),
        i,
        j,
    }
}

/// The exact (f64) integral of `patch` between samples `(a, b)` and `(c, d)` on the patch's
/// closed cell ([`super::closed_cell_integral`]): the value the table stores before rounding
/// to f32.
fn sample_integral(bs: &BSpline, patch: Patch, n: usize, [a, b, c, d]: [usize; 4]) -> f64 {
    if (a, b) == (c, d) {
        return 0.0;
    }
    let (i, j) = (patch.i as f64, patch.j as f64);
    let p0 = DVec2::new(i + sample_position(n, a), j + sample_position(n, b));
    let p1 = DVec2::new(i + sample_position(n, c), j + sample_position(n, d));
    // the sample points are finite by construction, so this never fails
    closed_cell_integral(bs, patch.product, p0, p1, (patch.i as i64, patch.j as i64))
        .unwrap_or(f64::NAN)
}

/// The exact counterpart of [`PatchTable::lookup`] (for Algorithm 9 with exact patches,
/// "ExactPatch"): the integral of `patch` from `entry` to `exit`, both in the cell's local
/// coordinates `[0, 1]²`, on the closed cell with the table's edge rule (contract rule 3), in
/// cell units. No snapping, no f32 rounding; error bound of [`super::segment_integral`].
/// Points outside the closed cell contribute nothing beyond it (the segment is clipped).
///
/// # Errors
/// Those of [`check_segment`] and [`Patch::new`].
pub fn exact_patch(bs: &BSpline, patch: Patch, entry: DVec2, exit: DVec2) -> Result<f64> {
    check_segment(entry, exit)?;
    let p = Patch::new(bs, patch.product, patch.i, patch.j)?;
    let off = DVec2::new(p.i as f64, p.j as f64);
    closed_cell_integral(
        bs,
        p.product,
        off + entry,
        off + exit,
        (p.i as i64, p.j as i64),
    )
}

/// What [`PatchTable::lookup`] returns for `n` samples, computed without building the table
/// (the exact integral between the snapped samples, rounded to f32). Used to measure the
/// table's error for sizes too large to build; tests check it equals the table's lookup.
///
/// # Errors
/// Those of [`check_segment`] and [`Patch::new`]; [`Error::Parameter`] for `n < 2`.
pub fn snapped_value(
    bs: &BSpline,
    n: usize,
    patch: Patch,
    entry: DVec2,
    exit: DVec2,
) -> Result<f64> {
    check_segment(entry, exit)?;
    let p = Patch::new(bs, patch.product, patch.i, patch.j)?;
    if n < 2 {
        return Err(Error::param("n (samples per cell axis)", "n ≥ 2", n));
    }
    let idx = [
        snap(n, entry.x),
        snap(n, entry.y),
        snap(n, exit.x),
        snap(n, exit.y),
    ];
    Ok(sample_integral(bs, p, n, idx) as f32 as f64)
}

/// Error statistics of the sampled table against the exact integral (see [`table_error`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TableError {
    pub basis: String,
    pub n: usize,
    /// `border` (entry and exit on the cell's border: a ray crossing the cell) or `interior`
    /// (entry inside the cell, exit on the border: a camera or surface inside the cell).
    pub case: String,
    pub segments: usize,
    /// RMS(table − exact) / RMS(exact) over all segments.
    pub rel_rms: f64,
    /// max |table − exact| (cell units: a unit cell, unit coefficient).
    pub max_abs: f64,
    /// RMS of the exact values (the scale the errors compare to).
    pub rms_exact: f64,
    /// Same as `rel_rms` for the length-corrected variant `table · |exit − entry| / |snapped|`
    /// (not the thesis' method; shown for comparison; snapped length 0 → 0).
    pub rel_rms_length_corrected: f64,
    /// The segment with the largest error: `[patch name, i, j]`, entry, exit (cell-local),
    /// exact value, table value.
    pub worst: (String, usize, usize, [f64; 2], [f64; 2], f64, f64),
}

/// Where the ray `q + s·dir` leaves the unit square (`q` inside it, `dir ≠ 0`).
fn exit_point(q: DVec2, dir: DVec2) -> DVec2 {
    let mut s = f64::INFINITY;
    for (c, dc) in [(q.x, dir.x), (q.y, dir.y)] {
        if dc > 0.0 {
            s = s.min((1.0 - c) / dc);
        } else if dc < 0.0 {
            s = s.min(-c / dc);
        }
    }
    (q + s * dir).clamp(DVec2::ZERO, DVec2::ONE)
}

/// Measures the sampled table's error for `n` samples per axis on `count` random segments
/// (seeded, deterministic): each picks a patch uniformly among [`Patch::all`], a point uniform in
/// the cell and a direction uniform on the circle; `border` segments join the two points where
/// that line meets the cell's border, `interior` segments join the point to the border. The
/// table value is [`snapped_value`] (equal to [`PatchTable::lookup`]); the exact value is
/// [`exact_patch`].
///
/// # Errors
/// As [`table_error_at`].
pub fn table_error(
    bs: &BSpline,
    n: usize,
    count: usize,
    interior: bool,
    seed: u64,
) -> Result<TableError> {
    table_error_at(bs, n, count, interior, seed, Dtype::F32)
}

/// [`table_error`] for a table stored at `precision` (see [`PatchTable::rounded`]).
///
/// # Errors
/// [`Error::Parameter`] for `n < 2`.
pub fn table_error_at(
    bs: &BSpline,
    n: usize,
    count: usize,
    interior: bool,
    seed: u64,
    precision: Dtype,
) -> Result<TableError> {
    if n < 2 {
        return Err(Error::param("n (samples per cell axis)", "n ≥ 2", n));
    }
    let patches = Patch::all(bs);
    let mut rng = crate::num::rng::SplitMix64(seed);
    let (mut se, mut sx, mut sc, mut max_abs) = (0.0, 0.0, 0.0, 0.0f64);
    let mut worst = (String::new(), 0, 0, [0.0; 2], [0.0; 2], 0.0, 0.0);
    for _ in 0..count {
        let patch = patches[((rng.f() * patches.len() as f64) as usize).min(patches.len() - 1)];
        let q = DVec2::new(rng.f(), rng.f());
        let ang = 2.0 * std::f64::consts::PI * rng.f();
        let dir = DVec2::new(libm::cos(ang), libm::sin(ang));
        let exit = exit_point(q, dir);
        let entry = if interior { q } else { exit_point(q, -dir) };
        let exact = exact_patch(bs, patch, entry, exit)?;
        let mut table = snapped_value(bs, n, patch, entry, exit)?;
        if precision == Dtype::F16 {
            table = Dtype::F16.round(table);
        }
        let snapped_len = {
            let s = |u: f64| sample_position(n, snap(n, u));
            let d = DVec2::new(s(exit.x) - s(entry.x), s(exit.y) - s(entry.y));
            d.length()
        };
        let corrected = if snapped_len > 0.0 {
            table * (exit - entry).length() / snapped_len
        } else {
            0.0
        };
        se += (table - exact) * (table - exact);
        sc += (corrected - exact) * (corrected - exact);
        sx += exact * exact;
        if (table - exact).abs() > max_abs || worst.0.is_empty() {
            max_abs = (table - exact).abs();
            worst = (
                patch.product.name().to_string(),
                patch.i,
                patch.j,
                entry.to_array(),
                exit.to_array(),
                exact,
                table,
            );
        }
    }
    let rms_exact = (sx / count.max(1) as f64).sqrt();
    let rel = |s: f64| if sx > 0.0 { (s / sx).sqrt() } else { 0.0 };
    Ok(TableError {
        basis: bs.name(),
        n,
        case: if interior { "interior" } else { "border" }.into(),
        segments: count,
        rel_rms: rel(se),
        max_abs,
        rms_exact,
        rel_rms_length_corrected: rel(sc),
        worst,
    })
}
