"""A test written the way a GPU harness writes one: the harness ports an algorithm (here the
fixed-step fog integrator, in float32 numpy as a shader would run it), runs brume as the oracle
on the same rays, and diffs the two with `brume.compare` under a per-ray budget the harness
derives from its own arithmetic.

The port follows the scene contract, not brume's code: the fogmap `C` (rows = world z, columns =
world x) is the linear B-spline Σ C[i][k]·N2(x/h − k)·N2(z/h − i) (N2 the hat on [0, 2], peak at
1), zero outside [0, n + 1]·h on each axis; ρ = ρ^XZ · γ^|y − fog_y| (eq. 8.7–8.8); the ray is
clipped to that box and to the slab |y − fog_y| ≤ ln(1e-9)/ln γ, then sampled at the midpoints of
n = ⌈length/step⌉ equal steps.
"""

import math

import numpy as np

import brume
from conftest import FIXTURES

SCENE = FIXTURES / "fog" / "scene16.toml"
STEP = 0.25
GAMMA, FOG_Y, H = 0.5, 0.5, 1.0  # scene16.toml's [fog]


def fixed_step_f32(rays, fogmap, midpoint=True):
    """The harness' port: every quantity in float32, one ray per 'thread' (vectorised)."""
    f = np.float32
    r = rays.astype(f)
    o, d, tmax = r[:, 0:3], r[:, 3:6], r[:, 6]
    n0, n1 = fogmap.shape
    slab = f(math.log(1e-9) / math.log(GAMMA))
    lo_b = np.array([0, FOG_Y - slab, 0], f)
    hi_b = np.array([(n1 + 1) * H, FOG_Y + slab, (n0 + 1) * H], f)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo_b - o) / d, (hi_b - o) / d
    near, far = np.minimum(t0, t1), np.maximum(t0, t1)
    inside = (o >= lo_b) & (o <= hi_b)
    near = np.where(d == 0, np.where(inside, -np.inf, np.inf), near)
    far = np.where(d == 0, np.where(inside, np.inf, -np.inf), far)
    a = np.maximum(f(0), near.max(axis=1))
    b = np.minimum(tmax, far.min(axis=1))
    hit = a < b
    length = np.where(hit, b - a, f(0))
    n = np.maximum(np.ceil(length / f(STEP)), 1).astype(np.int64)
    dt = (length / n.astype(f)).astype(f)
    C = np.pad(fogmap.astype(f), 1)  # C[i][k] peaks at u = k + 1: padded index k + 1
    lam = f(-math.log(GAMMA))
    tau = np.zeros(len(r), f)
    for k in range(int(n.max())):
        live = hit & (k < n)
        t = a + (f(k) + f(0.5 if midpoint else 0.0)) * dt
        p = o + t[:, None] * d
        ux, uz = p[:, 0] / f(H), p[:, 2] / f(H)
        fx, fz = np.floor(ux), np.floor(uz)
        ax, az = ux - fx, uz - fz
        ix = np.clip(fx.astype(np.int64), 0, n1)
        iz = np.clip(fz.astype(np.int64), 0, n0)
        ok = (fx >= 0) & (fx <= n1) & (fz >= 0) & (fz <= n0)
        # bilinear in the padded grid: padded [iz][ix] and [iz+1][ix+1] bracket the point
        rho_xz = ((f(1) - az) * ((f(1) - ax) * C[iz, ix] + ax * C[iz, ix + 1])
                  + az * ((f(1) - ax) * C[iz + 1, ix] + ax * C[iz + 1, ix + 1]))
        rho = np.where(ok, rho_xz, f(0)) * np.exp(-lam * np.abs(p[:, 1] - f(FOG_Y)))
        tau += np.where(live, rho, f(0))
    return (tau * dt).astype(f), n, length, np.maximum(np.abs(a), np.abs(b))


def harness_budget(tau32, n, length, t_abs):
    """Float32 error of the port per ray, relative to τ: summing n non-negative terms (≤ n·u),
    each term's own few roundings and the sample positions' rounding (|p| ≲ 32, |∇ρ| ≲ 1:
    ≤ 64·u per sample), and the interval length b − a rounded from endpoints of size |t| (the
    cancellation 2·u·|t|/length of short, grazing intervals); u = 2^-24, times 2 for safety."""
    u = 2.0 ** -24
    length = np.maximum(length.astype(np.float64), 1e-30)
    rel = (n + 64) * u + 2.0 * u * t_abs.astype(np.float64) / length
    return 2.0 * rel * np.abs(tau32.astype(np.float64)) + 1e-30


def test_numpy_port_is_within_its_budget():
    scene = brume.FogScene(SCENE)
    rays = brume.fog_rays(scene)
    fogmap = np.load(FIXTURES / "fog" / "fogmap16.npy")
    oracle = brume.fog_optical_depth(scene, rays, integrator="fixed-step", step=STEP)
    port, *info = fixed_step_f32(rays, fogmap)
    assert (oracle > 0).sum() > len(rays) // 4  # the fog is seen by many rays
    rep = brume.compare(port.astype(np.float64), oracle, budget=harness_budget(port, *info))
    assert rep["within_tolerance"], rep
    assert rep["max_abs"] > 0  # float32 did round somewhere: the budget is what passes it
    # a port with a bug (left-endpoint samples instead of midpoints) is caught
    bad, *info = fixed_step_f32(rays, fogmap, midpoint=False)
    rep = brume.compare(bad.astype(np.float64), oracle, budget=harness_budget(bad, *info))
    assert not rep["within_tolerance"]
    assert rep["over_tolerance_count"] > 0
