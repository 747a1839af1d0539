//! The gather of eq. 12.8 at one cell, from its six face neighbours (weights eq. 12.9, fixed
//! direction order +x, −x, +y, −y, +z, −z): [`Gather`] in f64 for the references, [`GatherIn`] in any
//! [`Real`] for the wavefront pass, bit-identical for `R = f64`.

use super::method::Propagation;
use crate::grid::Grid3;
use crate::real::Real;
use glam::DVec3;

/// The gather of eq. 12.8 in f64 (`DVec3`), the independent reference the ping-pong and
/// Manhattan propagations use ([`GatherIn`] is the wavefront pass's gather in any arithmetic).
pub(super) struct Gather<'a> {
    k: &'a Grid3<f64>,
    s: DVec3,
    h: DVec3,
    cubic: bool,
    method: Propagation,
    /// Cell-centre coordinates per axis, computed as `Grid3::cell_center` does (same bits).
    cen: [Vec<f64>; 3],
}

pub(super) const DIRS: [(usize, i64); 6] = [(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)];

impl Gather<'_> {
    pub(super) fn new(k: &Grid3<f64>, s: DVec3, method: Propagation) -> Gather<'_> {
        let h = k.cell_size();
        let cen = [0, 1, 2].map(|a| {
            (0..k.dims[a])
                .map(|i| k.min[a] + (i as f64 + 0.5) * h[a])
                .collect()
        });
        Gather {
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

    pub(super) fn start(&self, c: [usize; 3]) -> f64 {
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
    pub(super) fn gather(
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
    pub(super) fn reached(&self, c: [usize; 3], visited: impl Fn([usize; 3]) -> bool) -> bool {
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

/// The Manhattan distance between two cells.
pub(super) fn manhattan(a: [usize; 3], b: [usize; 3]) -> usize {
    (0..3).map(|i| a[i].abs_diff(b[i])).sum()
}

/// The gather of eq. 12.8 in arithmetic `R` ([`Real`]): what a shader computes. Geometry (cell
/// centres from the box and the cell length, the light's position, weights, lengths) and values
/// are all `R`; the extinction is read from `k` and rounded to `R` at each fetch (a texture
/// read). Every `a·b + c` is written as [`Real::mad`] (what a shader compiler contracts to a
/// fused multiply-add when the hardware has one), and every sum is ordered so that with
/// `R = f64` each operation is the one [`Gather`] performs, on the same operands: the f64
/// instantiation is bit-identical to [`Gather`] (IEEE `+` and `×` are commutative; tests compare
/// [`Propagator::run`](super::Propagator::run) with
/// [`propagate_pingpong`](super::propagate_pingpong) and
/// [`propagate_manhattan`](super::propagate_manhattan), which use [`Gather`]).
/// [`Gather`] stays as written, in `DVec3` f64, as the independent reference for that proof.
pub(super) struct GatherIn<'a, R: Real> {
    k: &'a Grid3<f64>,
    s: [R; 3],
    h: [R; 3],
    cubic: bool,
    method: Propagation,
    cen: [Vec<R>; 3],
}

impl<R: Real> GatherIn<'_, R> {
    pub(super) fn new(k: &Grid3<f64>, s: DVec3, method: Propagation) -> GatherIn<'_, R> {
        let min = [0, 1, 2].map(|a| R::from_f64(k.min[a]));
        // Grid3::cell_size: (max − min)/n, in R
        let h = [0, 1, 2].map(|a| (R::from_f64(k.max[a]) - min[a]) / R::from_f64(k.dims[a] as f64));
        let cen = [0, 1, 2].map(|a| {
            (0..k.dims[a])
                .map(|i| R::from_f64(i as f64 + 0.5).mad(h[a], min[a]))
                .collect()
        });
        GatherIn {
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

    pub(super) fn start(&self, c: [usize; 3]) -> R {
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

    /// [`Gather::gather`] in `R`.
    #[inline]
    pub(super) fn gather(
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
