//! Occlusion propagation (12.3.4, eq. 12.8–12.9, Algorithms 11–12): the optical depth τ(X, S)
//! from a light S to every cell X of the occlusion propagation volume (OPV).
//!
//! Every method gathers, at cell X with centre x, from the six face neighbours N = X − dᵢ, with
//! weights Wᵢ = max(⟨x − S, dᵢ⟩, 0) (eq. 12.9 without its factor (1 − K_t(X)), which cancels in
//! the normalised ratio of 12.8). Directions are taken in the fixed order +x, −x, +y, −y, +z,
//! −z, so every implementation performs the same floating-point operations in the same order.
//!
//! Methods ([`Propagation`]):
//! - **as stated, literal** ([`Propagation::StatedLiteral`]): Algorithm 12 as written. A cell is computed once, when first reached
//!   (some positive-weight neighbour already visited), from *all* positive-weight neighbours;
//!   an unreached neighbour reads 0 but keeps its weight (a neighbour outside the grid is read
//!   through clamp-to-edge, i.e. the unvisited cell itself: 0, weight kept);
//! - **as stated, flag-aware** ([`Propagation::Stated`]): only neighbours visited at an earlier wavefront step contribute
//!   (value and weight);
//!   both: τ(X) = K(X)·h + Σ Wᵢ τ(Nᵢ)/Σ Wᵢ, the light's cell starting at K(L)·h. Algorithm 12
//!   reads the neighbours' *densities* and adds K(X) without a length; brume reads their optical
//!   depths and multiplies by the cell length, the evident intent (notes/errata.md). In a
//!   homogeneous medium this gives (Manhattan distance + 1)·K·h;
//! - **corrected** ([`Propagation::Corrected`], beyond the thesis, same cost): flag-aware gathering, the step length taken
//!   as |x − S| − Σ Wᵢ|nᵢ − S|/Σ Wᵢ, the extinction over the step the trapezoid mean
//!   ½(K(X) + Σ Wᵢ K(Nᵢ)/Σ Wᵢ), and the light's cell starting at K(L)·|c_L − S|: exact (to
//!   rounding) in a homogeneous medium, and equal to the exact DDA along the axes through a
//!   light at its cell's centre in any piecewise-constant medium (each axis step crosses half of
//!   each cell).
//!
//! Cell length h: for cubic cells the common length; for non-cubic cells the mean of the axis
//! lengths weighted by the gather weights (Σ Wᵢ h_{axis(i)}/Σ Wᵢ; the light's cell takes the
//! mean of the three).
//!
//! Every cell is first reached at the step equal to its Manhattan distance from the light's
//! cell (a positive-weight neighbour one step closer always exists), so the ping-pong passes of
//! Algorithm 11 ([`propagate_pingpong`]) and a single sweep in order of Manhattan distance
//! ([`propagate`]) compute the same values, bit for bit (tests).

use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::real::Real;
use glam::DVec3;
use rayon::prelude::*;

/// Propagation method, named by the project's Stated / Corrected / Exact rule (the exact
/// reference is the DDA through the EV, [`crate::smoke::optical_depth::dda`]). CLI and
/// manifest names: `opv-literal`, `opv`, `corrected` (serialised as `literal`, `flag-aware`,
/// `corrected`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Propagation {
    /// Algorithm 12 as written, literally (unreached neighbours read 0, keep their weight).
    #[serde(rename = "literal")]
    StatedLiteral,
    /// As stated, gathering only from neighbours reached at an earlier step (the "flag-aware"
    /// reading of Algorithm 12; what the stated renderer reads).
    #[serde(rename = "flag-aware")]
    Stated,
    /// Flag-aware with the corrected step length: exact in a homogeneous medium.
    #[serde(rename = "corrected")]
    Corrected,
}

impl Propagation {
    /// Parses a CLI name: `opv` (Stated), `opv-literal` (StatedLiteral) or `corrected`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "opv" => Ok(Propagation::Stated),
            "opv-literal" => Ok(Propagation::StatedLiteral),
            "corrected" => Ok(Propagation::Corrected),
            _ => Err(Error::param("method", "opv, opv-literal or corrected", s)),
        }
    }

    /// The CLI name [`Propagation::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Propagation::Stated => "opv",
            Propagation::StatedLiteral => "opv-literal",
            Propagation::Corrected => "corrected",
        }
    }
}

impl std::str::FromStr for Propagation {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Propagation::parse(s)
    }
}

/// The EV read at the OPV's cells when the resolutions differ (12.3.6): each OPV cell takes the
/// value of the EV cell containing its centre (a nearest-texel fetch at the OPV texel centre).
/// Identical resolutions return the EV unchanged.
pub fn extinction_at(ev: &Grid3<f64>, dims: [usize; 3]) -> Grid3<f64> {
    if dims == ev.dims {
        return ev.clone();
    }
    let mut g = Grid3::filled(dims, ev.min, ev.max, 0.0);
    let [_, ny, nz] = dims;
    g.data = (0..g.data.len())
        .map(|f| {
            let c = g.cell_center(f / (ny * nz), (f / nz) % ny, f % nz);
            match ev.cell_of(c) {
                Some([i, j, k]) => ev.data[ev.index(i, j, k)],
                None => 0.0,
            }
        })
        .collect();
    g
}

/// The light's cell, or a refusal saying why propagation cannot start.
pub fn light_cell(k: &Grid3<f64>, light: DVec3) -> Result<[usize; 3]> {
    k.cell_of(light).ok_or_else(|| {
        Error::Unsupported(format!(
            "light at {light} is outside the occlusion volume [{}, {}): propagation starts from \
             the light's cell (Algorithm 11); use the exact methods (dda, exact) for lights \
             outside the box",
            k.min, k.max
        ))
    })
}

struct Ctx<'a> {
    k: &'a Grid3<f64>,
    s: DVec3,
    h: DVec3,
    cubic: bool,
    method: Propagation,
    /// Cell-centre coordinates per axis, computed as `Grid3::cell_center` does (same bits).
    cen: [Vec<f64>; 3],
}

const DIRS: [(usize, i64); 6] = [(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)];

impl Ctx<'_> {
    fn new(k: &Grid3<f64>, s: DVec3, method: Propagation) -> Ctx<'_> {
        let h = k.cell_size();
        let cen = [0, 1, 2].map(|a| {
            (0..k.dims[a])
                .map(|i| k.min[a] + (i as f64 + 0.5) * h[a])
                .collect()
        });
        Ctx {
            k,
            s,
            h,
            cubic: h.x == h.y && h.y == h.z,
            method,
            cen,
        }
    }

    #[inline]
    fn centre(&self, c: [usize; 3]) -> DVec3 {
        DVec3::new(self.cen[0][c[0]], self.cen[1][c[1]], self.cen[2][c[2]])
    }

    fn start(&self, c: [usize; 3]) -> f64 {
        let kk = self.k.data[self.k.index(c[0], c[1], c[2])];
        match self.method {
            Propagation::Corrected => kk * (self.centre(c) - self.s).length(),
            _ => {
                let h = if self.cubic {
                    self.h.x
                } else {
                    (self.h.x + self.h.y + self.h.z) / 3.0
                };
                kk * h
            }
        }
    }

    /// The gather of eq. 12.8 at cell `c`. `visited(n)` says whether neighbour `n` has been
    /// reached before this step; `tau(n)` reads its current value (0 if unreached).
    #[inline]
    fn gather(
        &self,
        c: [usize; 3],
        visited: impl Fn([usize; 3]) -> bool,
        tau: impl Fn([usize; 3]) -> f64,
    ) -> f64 {
        let x = self.centre(c);
        let sx = x - self.s;
        let (mut wsum, mut tsum, mut hsum, mut dsum, mut ksum) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(a, sign) in &DIRS {
            // incoming direction dᵢ = sign·e_a; neighbour at X − dᵢ
            let w = (sign as f64 * sx[a]).max(0.0);
            if !(w > 0.0) {
                continue;
            }
            let ni = c[a] as i64 - sign;
            let inside = ni >= 0 && (ni as usize) < self.k.dims[a];
            let mut n = c;
            if inside {
                n[a] = ni as usize;
            }
            let seen = inside && visited(n);
            if !seen && self.method != Propagation::StatedLiteral {
                continue;
            }
            wsum += w;
            if seen {
                tsum += w * tau(n);
            }
            match self.method {
                Propagation::Corrected => {
                    let nx = self.centre(n);
                    dsum += w * (nx - self.s).length();
                    ksum += w * self.k.data[self.k.index(n[0], n[1], n[2])];
                }
                _ => {
                    if !self.cubic {
                        hsum += w * self.h[a];
                    }
                }
            }
        }
        let mut kk = self.k.data[self.k.index(c[0], c[1], c[2])];
        let step = match self.method {
            Propagation::Corrected => {
                // trapezoid: the step runs from the neighbours' centres (mean extinction
                // ksum/wsum) to this cell's centre
                kk = 0.5 * (kk + ksum / wsum);
                sx.length() - dsum / wsum
            }
            _ => {
                if self.cubic {
                    self.h.x
                } else {
                    hsum / wsum
                }
            }
        };
        kk * step + tsum / wsum
    }

    /// Whether cell `c` has a positive-weight neighbour inside the grid for which `visited`.
    #[inline]
    fn reached(&self, c: [usize; 3], visited: impl Fn([usize; 3]) -> bool) -> bool {
        let x = self.centre(c);
        let sx = x - self.s;
        for &(a, sign) in &DIRS {
            let w = (sign as f64 * sx[a]).max(0.0);
            if !(w > 0.0) {
                continue;
            }
            let ni = c[a] as i64 - sign;
            if ni >= 0 && (ni as usize) < self.k.dims[a] {
                let mut n = c;
                n[a] = ni as usize;
                if visited(n) {
                    return true;
                }
            }
        }
        false
    }
}

fn manhattan(a: [usize; 3], b: [usize; 3]) -> usize {
    (0..3).map(|i| a[i].abs_diff(b[i])).sum()
}

/// The gather of eq. 12.8 in arithmetic `R` ([`Real`]): what a shader computes. Geometry (cell
/// centres from the box and the cell length, the light's position, weights, lengths) and values
/// are all `R`; the extinction is read from `k` and rounded to `R` at each fetch (a texture
/// read). Every `a·b + c` is written as [`Real::mad`] (what a shader compiler contracts to a
/// fused multiply-add when the hardware has one), and every sum is ordered so that with
/// `R = f64` each operation is the one [`Ctx`] performs, on the same operands: the f64
/// instantiation is bit-identical to [`Ctx`] (IEEE `+` and `×` are commutative; tests compare
/// [`propagate`] with [`propagate_pingpong`] and [`propagate_manhattan`], which use [`Ctx`]).
/// [`Ctx`] stays as written, in `DVec3` f64, as the independent reference for that proof.
struct CtxR<'a, R: Real> {
    k: &'a Grid3<f64>,
    s: [R; 3],
    h: [R; 3],
    cubic: bool,
    method: Propagation,
    cen: [Vec<R>; 3],
}

impl<R: Real> CtxR<'_, R> {
    fn new(k: &Grid3<f64>, s: DVec3, method: Propagation) -> CtxR<'_, R> {
        let min = [0, 1, 2].map(|a| R::from_f64(k.min[a]));
        // Grid3::cell_size: (max − min)/n, in R
        let h = [0, 1, 2].map(|a| (R::from_f64(k.max[a]) - min[a]) / R::from_f64(k.dims[a] as f64));
        let cen = [0, 1, 2].map(|a| {
            (0..k.dims[a])
                .map(|i| R::from_f64(i as f64 + 0.5).mad(h[a], min[a]))
                .collect()
        });
        CtxR {
            k,
            s: [0, 1, 2].map(|a| R::from_f64(s[a])),
            h,
            cubic: h[0] == h[1] && h[1] == h[2],
            method,
            cen,
        }
    }

    #[inline]
    fn ext(&self, c: [usize; 3]) -> R {
        R::from_f64(self.k.data[self.k.index(c[0], c[1], c[2])])
    }

    /// `centre(c) − S`.
    #[inline]
    fn to_light(&self, c: [usize; 3]) -> [R; 3] {
        [0, 1, 2].map(|a| self.cen[a][c[a]] - self.s[a])
    }

    /// |v| as `sqrt(z·z + (y·y + x·x))` (in f64 the bits of glam's `length`).
    #[inline]
    fn length(v: [R; 3]) -> R {
        v[2].mad(v[2], v[1].mad(v[1], v[0] * v[0])).sqrt()
    }

    fn start(&self, c: [usize; 3]) -> R {
        let kk = self.ext(c);
        match self.method {
            Propagation::Corrected => kk * Self::length(self.to_light(c)),
            _ => {
                let h = if self.cubic {
                    self.h[0]
                } else {
                    (self.h[0] + self.h[1] + self.h[2]) / R::from_f64(3.0)
                };
                kk * h
            }
        }
    }

    /// [`Ctx::gather`] in `R`.
    #[inline]
    fn gather(
        &self,
        c: [usize; 3],
        visited: impl Fn([usize; 3]) -> bool,
        tau: impl Fn([usize; 3]) -> R,
    ) -> R {
        let sx = self.to_light(c);
        let zero = R::zero();
        let (mut wsum, mut tsum, mut hsum, mut dsum, mut ksum) = (zero, zero, zero, zero, zero);
        for &(a, sign) in &DIRS {
            let w = if sign > 0 { sx[a] } else { -sx[a] };
            if !(w > zero) {
                continue;
            }
            let ni = c[a] as i64 - sign;
            let inside = ni >= 0 && (ni as usize) < self.k.dims[a];
            let mut n = c;
            if inside {
                n[a] = ni as usize;
            }
            let seen = inside && visited(n);
            if !seen && self.method != Propagation::StatedLiteral {
                continue;
            }
            wsum += w;
            if seen {
                tsum = w.mad(tau(n), tsum);
            }
            match self.method {
                Propagation::Corrected => {
                    dsum = w.mad(Self::length(self.to_light(n)), dsum);
                    ksum = w.mad(self.ext(n), ksum);
                }
                _ => {
                    if !self.cubic {
                        hsum = w.mad(self.h[a], hsum);
                    }
                }
            }
        }
        let mut kk = self.ext(c);
        let step = match self.method {
            Propagation::Corrected => {
                kk = R::from_f64(0.5) * (kk + ksum / wsum);
                Self::length(sx) - dsum / wsum
            }
            _ => {
                if self.cubic {
                    self.h[0]
                } else {
                    hsum / wsum
                }
            }
        };
        kk.mad(step, tsum / wsum)
    }
}

/// Occupancy of a volume for skipping empty regions in the sweep ([`propagate_sweep`]): a 3D
/// summed-area table of the cells whose value is not ±0 (a NaN counts as occupied), so the
/// number of occupied cells in any axis-aligned box of cells is read in O(1) (8 table reads,
/// inclusion–exclusion). Counts are held modulo 2³², exact for boxes of fewer than 2³² cells;
/// [`Occupancy::of`] declines volumes with 2³² cells or more.
#[derive(Clone, Debug)]
pub struct Occupancy {
    dims: [usize; 3],
    /// `(nx + 1)·(ny + 1)·(nz + 1)` prefix counts, C-order, a zero plane before each axis.
    sat: Vec<u32>,
}

impl Occupancy {
    /// The table of `k`'s non-zero cells (`None` for 2³² cells or more, or no cells).
    pub fn of(k: &Grid3<f64>) -> Option<Occupancy> {
        let [nx, ny, nz] = k.dims;
        if k.data.is_empty() || k.data.len() as u64 >= 1 << 32 {
            return None;
        }
        let (sy, sz) = (ny + 1, nz + 1);
        let mut sat = vec![0u32; (nx + 1) * sy * sz];
        let at = |i: usize, j: usize, kk: usize| (i * sy + j) * sz + kk;
        for i in 0..nx {
            for j in 0..ny {
                let base = k.index(i, j, 0);
                let mut run = 0u32;
                for kk in 0..nz {
                    run += (k.data[base + kk] != 0.0) as u32;
                    sat[at(i + 1, j + 1, kk + 1)] = run;
                }
            }
        }
        // prefix along y, then x (wrapping: counts modulo 2³²)
        for i in 1..=nx {
            for j in 2..=ny {
                for kk in 1..=nz {
                    sat[at(i, j, kk)] = sat[at(i, j, kk)].wrapping_add(sat[at(i, j - 1, kk)]);
                }
            }
        }
        for i in 2..=nx {
            for j in 1..=ny {
                for kk in 1..=nz {
                    sat[at(i, j, kk)] = sat[at(i, j, kk)].wrapping_add(sat[at(i - 1, j, kk)]);
                }
            }
        }
        Some(Occupancy { dims: k.dims, sat })
    }

    /// The grid dimensions the table was built for.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of occupied cells in the box of cells `lo ..= hi` (inclusive on every axis;
    /// `lo ≤ hi < dims` required).
    pub fn count(&self, lo: [usize; 3], hi: [usize; 3]) -> u32 {
        let (sy, sz) = (self.dims[1] + 1, self.dims[2] + 1);
        let s = |i: usize, j: usize, kk: usize| self.sat[(i * sy + j) * sz + kk];
        let (a, b) = (lo, [hi[0] + 1, hi[1] + 1, hi[2] + 1]);
        s(b[0], b[1], b[2])
            .wrapping_sub(s(a[0], b[1], b[2]))
            .wrapping_sub(s(b[0], a[1], b[2]))
            .wrapping_sub(s(b[0], b[1], a[2]))
            .wrapping_add(s(a[0], a[1], b[2]))
            .wrapping_add(s(a[0], b[1], a[2]))
            .wrapping_add(s(b[0], a[1], a[2]))
            .wrapping_sub(s(a[0], a[1], a[2]))
    }

    /// Whether the box of cells spanned by cells `a` and `b` (in any order) holds no medium.
    #[inline]
    pub fn box_empty(&self, a: [usize; 3], b: [usize; 3]) -> bool {
        let lo = [0, 1, 2].map(|i| a[i].min(b[i]));
        let hi = [0, 1, 2].map(|i| a[i].max(b[i]));
        self.count(lo, hi) == 0
    }
}

/// The result of [`propagate_sweep`].
#[derive(Clone, Debug)]
pub struct Sweep {
    /// τ(X, S) per cell.
    pub tau: Grid3<f64>,
    /// Cells whose gather was skipped because their predecessor box holds no medium.
    pub skipped: u64,
}

/// τ(X, S) for every cell of `k` (the extinction at the OPV's resolution, see
/// [`extinction_at`]) by a single sweep: O(cells), sequential within a light (so trivially
/// thread-independent). `propagate(k, light, method)` is [`propagate_in::<f64>`](propagate_in).
///
/// Order: the eight octants around the light's cell (+ before − on each axis, the light's
/// planes in the + octants), each scanned outwards from the light, z fastest (contiguous in
/// memory). Each cell's gather reads only neighbours of smaller Manhattan distance (the
/// wavefront's "visited at an earlier step"), which lie towards the light on their axis and so
/// are already final: the order is equivalent to the Manhattan-distance order
/// ([`propagate_manhattan`]) and the values equal [`propagate_pingpong`]'s bit for bit (tests).
/// Empty regions are not swept (see [`propagate_sweep`]).
///
/// Error against the exact τ: the corrected method is exact to ~(Manhattan distance)·4ε
/// relative in a homogeneous medium and equals the DDA on the axes through a light at a cell
/// centre; the as-stated methods overestimate by up to √3 far from the light along body
/// diagonals, and by 2× next to it (tabulated in notes/benchmarks.md).
pub fn propagate(k: &Grid3<f64>, light: DVec3, method: Propagation) -> Result<Grid3<f64>> {
    propagate_in::<f64>(k, light, method)
}

/// [`propagate`] computed in arithmetic `R` (see [`crate::real`]): with `R = f64` it *is*
/// [`propagate`]; with [`crate::real::Gpu32`] it is what a shader running the sweep in f32
/// computes (the extinction read from `k` rounded to f32 at each fetch; box, light and cell
/// lengths rounded to f32 once), with or without fused multiply-add and fast division. The
/// results are converted back to f64 exactly. Storage rounding of the EV and OPV is separate
/// ([`crate::io::Dtype::round`]).
///
/// Error of the f32 runs against the f64 one: each gather rounds a handful of times, so the
/// relative error grows at most linearly with the Manhattan distance M from the light's cell;
/// in a homogeneous medium (closed form (M + 1)·K·h) it stays within (M + 2)·8·2⁻²⁴ relative
/// for the as-stated methods (tested, tests/smoke_propagate_real.rs).
pub fn propagate_in<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
) -> Result<Grid3<f64>> {
    let occ = Occupancy::of(k);
    Ok(propagate_sweep::<R>(k, light, method, occ.as_ref())?.tau)
}

/// Whether a gather in `R` over `k` whose inputs are all ±0 is guaranteed to give +0: the
/// box, the light and the cell lengths are finite in `R`, four times the squared box diagonal
/// is finite (so every centre-to-light length and step is finite), and 0 divided by a quarter
/// of the smallest cell length is +0 (every weight sum is at least about half a cell length,
/// so no 0/0 and no 0·∞ from an approximate reciprocal).
fn zero_gathers_are_zero<R: Real>(k: &Grid3<f64>, light: DVec3) -> bool {
    let fin = |v: R| v.to_f64().is_finite();
    let mut diag2 = R::zero();
    let mut hmin = f64::INFINITY;
    for a in 0..3 {
        let (lo, hi, s) = (
            R::from_f64(k.min[a]),
            R::from_f64(k.max[a]),
            R::from_f64(light[a]),
        );
        let h = (hi - lo) / R::from_f64(k.dims[a] as f64);
        if !(fin(lo) && fin(hi) && fin(s) && fin(h)) {
            return false;
        }
        hmin = hmin.min(h.to_f64());
        diag2 = (hi - lo).mad(hi - lo, diag2);
    }
    let q = R::from_f64(hmin) * R::from_f64(0.25);
    fin(R::from_f64(4.0) * diag2) && (R::zero() / q).to_f64() == 0.0
}

/// The sweep of [`propagate_in`] with empty-region skipping made explicit: with `occupancy`
/// (built by [`Occupancy::of`] on `k`, shareable between lights) every cell X whose
/// *predecessor box* — the box of cells spanned by the light's cell L and X — holds no medium
/// is left at +0 without computing its gather; with `None` every cell is computed (the
/// unskipped baseline).
///
/// Why the skip changes no bit: a cell's gather reads only itself and neighbours of smaller
/// Manhattan distance, each one step towards L on its axis, hence inside X's predecessor box,
/// whose own predecessor boxes are inside X's. By induction over the sweep order, if X's box
/// holds only ±0 extinction then every value the gather reads is +0 (a skipped or computed
/// +0; L's own start K(L)·h may be −0, which reaches the sums as w·(−0) + (+0) = +0), and
/// `K·step + Σ w·τ / Σ w` is ±0·finite + (+0)/positive = +0 — provided the arithmetic keeps
/// those factors finite and non-zero, which [`zero_gathers_are_zero`] checks once per call
/// (skipping is off where it fails). L's cell is always computed. In each octant row (z
/// outwards from L) the empty boxes form a prefix, found by binary search on the table, so
/// skipped rows cost O(log n).
pub fn propagate_sweep<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    occupancy: Option<&Occupancy>,
) -> Result<Sweep> {
    let l = light_cell(k, light)?;
    if let Some(o) = occupancy {
        if o.dims != k.dims {
            return Err(Error::Unsupported(format!(
                "occupancy table built for a {:?} grid, the extinction is {:?}",
                o.dims, k.dims
            )));
        }
    }
    let occ = occupancy.filter(|_| zero_gathers_are_zero::<R>(k, light));
    let ctx = CtxR::<R>::new(k, light, method);
    let dims = k.dims;
    let mut tau = vec![R::zero(); k.data.len()];
    let li = k.index(l[0], l[1], l[2]);
    tau[li] = ctx.start(l);
    let mut skipped = 0u64;
    // per axis: the + range (light plane included) then the − range, both outwards
    let ranges =
        |a: usize| -> [Vec<usize>; 2] { [(l[a]..dims[a]).collect(), (0..l[a]).rev().collect()] };
    let (rx, ry, rz) = (ranges(0), ranges(1), ranges(2));
    for xs in &rx {
        for ys in &ry {
            for zs in &rz {
                for &i in xs {
                    for &j in ys {
                        // the prefix of this row whose predecessor boxes are empty
                        let first = match occ {
                            Some(o) if zs.first().is_some_and(|&z| o.box_empty(l, [i, j, z])) => {
                                zs.partition_point(|&kk| o.box_empty(l, [i, j, kk]))
                            }
                            Some(_) => 0,
                            None => 0,
                        };
                        let light_row = i == l[0] && j == l[1] && zs.first() == Some(&l[2]);
                        skipped += first as u64 - (light_row && first > 0) as u64;
                        for &kk in &zs[first..] {
                            let c = [i, j, kk];
                            let d = manhattan(c, l);
                            if d == 0 {
                                continue;
                            }
                            let data = &tau;
                            let v = ctx.gather(
                                c,
                                |n| manhattan(n, l) < d,
                                |n| data[k.index(n[0], n[1], n[2])],
                            );
                            tau[k.index(i, j, kk)] = v;
                        }
                    }
                }
            }
        }
    }
    // exact widening; for f64 the collect reuses the allocation (same layout)
    Ok(Sweep {
        tau: Grid3 {
            dims: k.dims,
            min: k.min,
            max: k.max,
            data: tau.into_iter().map(Real::to_f64).collect(),
        },
        skipped,
    })
}

/// The single sweep literally in order of Manhattan distance from the light's cell, shell by
/// shell. Same values, bit for bit, as [`propagate`] and [`propagate_pingpong`] (its shells
/// jump through memory, so [`propagate`] is the faster equivalent).
pub fn propagate_manhattan(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
) -> Result<Grid3<f64>> {
    let l = light_cell(k, light)?;
    let ctx = Ctx::new(k, light, method);
    let [nx, ny, nz] = k.dims;
    let mut tau = Grid3::filled(k.dims, k.min, k.max, 0.0);
    tau.data[k.index(l[0], l[1], l[2])] = ctx.start(l);
    let dmax = [0, nx - 1]
        .iter()
        .flat_map(|&i| [0, ny - 1].map(move |j| (i, j)))
        .flat_map(|(i, j)| [0, nz - 1].map(move |kk| manhattan([i, j, kk], l)))
        .max()
        .unwrap_or(0);
    for d in 1..=dmax {
        let ilo = l[0].saturating_sub(d);
        let ihi = (l[0] + d).min(nx - 1);
        for i in ilo..=ihi {
            let di = i.abs_diff(l[0]);
            let r = d - di;
            let jlo = l[1].saturating_sub(r);
            let jhi = (l[1] + r).min(ny - 1);
            for j in jlo..=jhi {
                let rem = r - j.abs_diff(l[1]);
                let ks: [Option<usize>; 2] = if rem == 0 {
                    [Some(l[2]), None]
                } else {
                    [
                        l[2].checked_sub(rem),
                        if l[2] + rem < nz {
                            Some(l[2] + rem)
                        } else {
                            None
                        },
                    ]
                };
                for kk in ks.into_iter().flatten() {
                    let c = [i, j, kk];
                    let data = &tau.data;
                    let v = ctx.gather(
                        c,
                        |n| manhattan(n, l) < d,
                        |n| data[k.index(n[0], n[1], n[2])],
                    );
                    tau.data[k.index(i, j, kk)] = v;
                }
            }
        }
    }
    Ok(tau)
}

/// [`propagate`] for several lights, the lights in parallel (each light's sweep sequential),
/// results in light order.
pub fn propagate_all(
    k: &Grid3<f64>,
    lights: &[DVec3],
    method: Propagation,
) -> Result<Vec<Grid3<f64>>> {
    for &l in lights {
        light_cell(k, l)?;
    }
    let occ = Occupancy::of(k);
    lights
        .par_iter()
        .map(|&l| Ok(propagate_sweep::<f64>(k, l, method, occ.as_ref())?.tau))
        .collect()
}

/// [`propagate`] for many lights with f32 storage of the results, for large volumes: lights
/// are processed `concurrent` at a time (each sweep sequential, in parallel with the others),
/// each f64 result narrowed to f32 (round to nearest) as soon as it is done, so the peak
/// memory is about `concurrent` × 8 + lights × 4 + 4 (the shared [`Occupancy`] table) bytes per
/// cell on top of `k`. Results in
/// light order, bit-identical whatever the thread count.
pub fn propagate_lights_f32(
    k: &Grid3<f64>,
    lights: &[DVec3],
    method: Propagation,
    concurrent: usize,
) -> Result<Vec<Vec<f32>>> {
    for &l in lights {
        light_cell(k, l)?;
    }
    let occ = Occupancy::of(k);
    let mut out = Vec::with_capacity(lights.len());
    for group in lights.chunks(concurrent.max(1)) {
        let part: Result<Vec<Vec<f32>>> = group
            .par_iter()
            .map(|&l| {
                Ok(propagate_sweep::<f64>(k, l, method, occ.as_ref())?
                    .tau
                    .data
                    .iter()
                    .map(|&v| v as f32)
                    .collect())
            })
            .collect();
        out.extend(part?);
    }
    Ok(out)
}

/// Algorithm 11 run as a GPU runs it: ping-pong passes over *every* cell, with per-light
/// visited flags, until a pass reaches no new cell. `method` is [`Propagation::StatedLiteral`],
/// [`Propagation::Stated`] or [`Propagation::Corrected`]. Returns the volume and the number of passes
/// (the largest Manhattan distance from the light's cell). Cost O(cells × passes); each pass is
/// parallel over x-slabs (disjoint outputs, so thread-independent).
pub fn propagate_pingpong(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
) -> Result<(Grid3<f64>, usize)> {
    let l = light_cell(k, light)?;
    let ctx = Ctx::new(k, light, method);
    let [_, ny, nz] = k.dims;
    let n = k.data.len();
    let mut read = vec![0.0; n];
    let mut read_flag = vec![false; n];
    let li = k.index(l[0], l[1], l[2]);
    read[li] = ctx.start(l);
    read_flag[li] = true;
    let mut write = vec![0.0; n];
    let mut write_flag = vec![false; n];
    let mut passes = 0;
    loop {
        let changed: usize = write
            .par_chunks_mut(ny * nz)
            .zip(write_flag.par_chunks_mut(ny * nz))
            .enumerate()
            .map(|(i, (wv, wf))| {
                let mut changed = 0;
                for j in 0..ny {
                    for kk in 0..nz {
                        let f = k.index(i, j, kk);
                        let o = j * nz + kk;
                        if read_flag[f] {
                            wv[o] = read[f];
                            wf[o] = true;
                            continue;
                        }
                        let c = [i, j, kk];
                        let vis = |m: [usize; 3]| read_flag[k.index(m[0], m[1], m[2])];
                        if ctx.reached(c, vis) {
                            wv[o] = ctx.gather(c, vis, |m| read[k.index(m[0], m[1], m[2])]);
                            wf[o] = true;
                            changed += 1;
                        } else {
                            wv[o] = 0.0;
                            wf[o] = false;
                        }
                    }
                }
                changed
            })
            .sum();
        std::mem::swap(&mut read, &mut write);
        std::mem::swap(&mut read_flag, &mut write_flag);
        if changed == 0 {
            break;
        }
        passes += 1;
    }
    let mut g = Grid3::filled(k.dims, k.min, k.max, 0.0);
    g.data = read;
    Ok((g, passes))
}

/// The OPV value at the cell containing `p` (the `opv` read of `smoke optical-depth`), or
/// `None` outside the box.
pub fn read_cell(opv: &Grid3<f64>, p: DVec3) -> Option<f64> {
    opv.cell_of(p).map(|[i, j, k]| opv.data[opv.index(i, j, k)])
}
