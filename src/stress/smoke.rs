//! Stress cases of the smoke medium model ([`crate::smoke::model::Rbf`]): densities and line
//! integrals from very narrow to very wide Gaussians, peak densities across the exponent range,
//! points at, near and far from the centre; and the volume resolutions at their limits.
//!
//! Reference: `fixtures/stress/rbf.txt`, computed offline by mpmath at 60 digits from the exact
//! binary values of the inputs (`fixtures/stress/rbf.py`), rounded once to f64.
//!
//! Bounds (relative, of [`Rbf::eval`] and [`Rbf::line_integral`]'s documentation):
//! `ε·(8 + 3·a²q + |ln c|)` for a density, `1e−14 + ε·(3·a²d² + |ln c|)` for a line integral,
//! plus two subnormal ulps (`2·2⁻¹⁰⁷⁴`) absolute where the exact value is below the normal range.

use super::case::{Case, Extent};
use crate::smoke::model::Rbf;
use glam::DVec3;

const TABLE: &str = include_str!("../../fixtures/stress/rbf.txt");

fn nums(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// `|got − want|` against `want·rel + 2·2⁻¹⁰⁷⁴`: the error as a fraction of that allowance
/// (≤ 1 passes), NaN for a non-finite result.
fn scaled_err(got: f64, want: f64, rel: f64) -> f64 {
    if !got.is_finite() {
        return f64::NAN;
    }
    let allow = want.abs() * rel + 2.0 * 5e-324;
    (got - want).abs() / allow
}

fn eval_cases(out: &mut Vec<Case>, extent: Extent) {
    let _ = extent; // every line: microseconds
    for line in TABLE.lines().filter(|l| l.starts_with("eval")) {
        let v = nums(line);
        if v.len() != 6 {
            continue;
        }
        let (c, a, d, want) = (v[0], v[1], DVec3::new(v[2], v[3], v[4]), v[5]);
        let g = Rbf {
            center: DVec3::ZERO,
            density: c,
            inverse_width: a,
        };
        let got = g.eval(d);
        let aq = (a * d.length()).powi(2).min(1e300);
        let rel = f64::EPSILON * (8.0 + 3.0 * aq + libm::log(c).abs());
        out.push(Case::measured(
            "smoke rbf",
            format!("ρ: c = {c:.1e}, a = {a:.0e}, |x − b| = {:.2e}", d.length()),
            scaled_err(got, want, rel),
            1.0,
            format!("mpmath 60 digits ({want:.3e}); error in units of the bound ε(8 + 3a²q + |ln c|)·ρ + 2 subnormal ulps"),
        ));
    }
}

fn line_cases(out: &mut Vec<Case>) {
    for line in TABLE.lines().filter(|l| l.starts_with("line")) {
        let v = nums(line);
        if v.len() != 12 {
            continue;
        }
        let g = Rbf {
            center: DVec3::new(v[2], v[3], v[4]),
            density: v[0],
            inverse_width: v[1],
        };
        let (p0, p1, want) = (
            DVec3::new(v[5], v[6], v[7]),
            DVec3::new(v[8], v[9], v[10]),
            v[11],
        );
        let got = g.line_integral(p0, p1);
        if !want.is_finite() {
            // the exact value exceeds the double range: +∞ is the documented result (callers
            // refuse a non-finite optical depth)
            out.push(Case::measured(
                "smoke rbf",
                format!(
                    "∫ρ ds: c = {:.1e}, a = {:.0e} (exact value beyond 1.8e308)",
                    g.density, g.inverse_width
                ),
                if got == f64::INFINITY { 0.0 } else { f64::NAN },
                0.0,
                "mpmath: beyond the double range; +∞ expected",
            ));
            continue;
        }
        let d = (p0.y - g.center.y).hypot(p0.z - g.center.z);
        let ad2 = (g.inverse_width * d).powi(2);
        let rel = 1e-14 + f64::EPSILON * (3.0 * ad2 + libm::log(g.density).abs());
        out.push(Case::measured(
            "smoke rbf",
            format!(
                "∫ρ ds: c = {:.1e}, a = {:.0e}, distance {d:.2}",
                g.density, g.inverse_width
            ),
            scaled_err(got, want, rel),
            1.0,
            format!("mpmath 60 digits, erf closed form ({want:.3e}); error in units of the bound"),
        ));
    }
}

fn resolution_cases(out: &mut Vec<Case>) {
    use crate::smoke::scene::{check_resolution, MAX_CELLS, MAX_SIDE};
    let p = std::path::Path::new("stress.toml");
    let key = "volume.occlusion_resolution";
    out.push(Case::refusal(
        "smoke volume",
        format!("resolution [{}, 1, 1]", MAX_SIDE + 1),
        check_resolution(p, key, [MAX_SIDE as i64 + 1, 1, 1]),
        &[key, "4096"],
    ));
    out.push(Case::refusal(
        "smoke volume",
        "resolution [4096, 4096, 17] (above 2^28 cells)",
        check_resolution(p, key, [4096, 4096, 17]),
        &[key, &MAX_CELLS.to_string()],
    ));
    out.push(Case::refusal(
        "smoke volume",
        "resolution [0, 8, 8]",
        check_resolution(p, key, [0, 8, 8]),
        &[key],
    ));
    out.push(Case::refusal(
        "smoke volume",
        "resolution [−1, 8, 8]",
        check_resolution(p, key, [-1, 8, 8]),
        &[key],
    ));
    let at_limit = check_resolution(p, key, [4096, 4096, 16]);
    out.push(Case::measured(
        "smoke volume",
        "resolution [4096, 4096, 16] (exactly 2^28 cells) accepted",
        if at_limit
            .as_ref()
            .map(|r| *r == [4096, 4096, 16])
            .unwrap_or(false)
        {
            0.0
        } else {
            f64::NAN
        },
        0.0,
        "the documented limit: accepted unchanged",
    ));
}

/// Every smoke case.
pub fn cases(extent: Extent) -> Vec<Case> {
    let mut out = Vec::new();
    eval_cases(&mut out, extent);
    line_cases(&mut out);
    resolution_cases(&mut out);
    out
}
