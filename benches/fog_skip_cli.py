#!/usr/bin/env python3
"""End-to-end cost per ray of `brume fog optical-depth` for rays that never meet non-zero density
(notes/benchmarks.md, the fog skip re-measured).

Builds a 4096² quadratic fogmap with 16 non-zero coefficients at random cells (levels 0, zero
boundary, cell 1, γ = 0.9, fog_y = 0), 600 000 rays at y = 0.5 crossing the map along x
(|dz/dx| ≤ 0.2), keeps those whose exact optical depth is +0 (they meet no density), and times
the command on 2 000 and on 500 000 of them, alternating, one thread. The per-ray cost is the
difference of the median wall (and user) times over the difference in ray count: the fixed cost
(reading the 134 MB map, building the integrator and its occupancy) cancels.

With several binaries (an A/B of builds) the runs alternate between them, in the same rounds.

usage: fog_skip_cli.py BRUME_BINARY... [--integrator exact|thesis ...] [--repeats N] [--work DIR]
"""
import argparse, os, subprocess, statistics

import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("brume", nargs="+")
ap.add_argument("--integrator", nargs="+", default=["exact", "thesis"])
ap.add_argument("--repeats", type=int, default=5)
ap.add_argument("--work", default="target/fog-skip-cli")
a = ap.parse_args()
os.makedirs(a.work, exist_ok=True)
w = lambda f: os.path.join(a.work, f)

n = 4096
rng = np.random.default_rng(7)
m = np.zeros((n, n))
m.flat[rng.integers(0, n * n, 16)] = rng.uniform(0.5, 1.0, 16)
np.save(w("map.npy"), m)
with open(w("scene.toml"), "w") as f:
    f.write("""background = [0.2, 0.3, 0.6]
[fog]
fogmap = "map.npy"
basis = "quadratic"
levels = 0
boundary = "zero"
origin = [0.0, 0.0]
cell_size = 1.0
gamma = 0.9
fog_y = 0.0
beta = 1.0
color = [0.8, 0.85, 0.9]
[camera]
position = [8.0, 3.0, 24.0]
target = [8.0, 0.0, 8.0]
up = [0.0, 1.0, 0.0]
fov = 50.0
resolution = [8, 8]
""")
k = 600_000
r = np.zeros((k, 7))
r[:, 0], r[:, 1], r[:, 2] = -1.0, 0.5, rng.uniform(0, n, k)
r[:, 3], r[:, 4], r[:, 5], r[:, 6] = 1.0, rng.uniform(-1e-3, 1e-3, k), rng.uniform(-0.2, 0.2, k), n + 2.0
np.save(w("all.npy"), r)


def run(rays, integrator, out, brume=a.brume[0]):
    t = w("time.txt")
    subprocess.run(["/usr/bin/time", "-o", t, "-f", "%e %U", brume, "fog", "optical-depth",
                    w("scene.toml"), "--rays", rays, "--out", out, "--integrator", integrator,
                    "--threads", "1", "--quiet"], check=True)
    wall, user = open(t).read().split()[-2:]
    return float(wall), float(user)


run(w("all.npy"), "exact", w("tau.npy"))
miss = r[np.load(w("tau.npy")) == 0.0]
sizes = {"small": 2_000, "big": 500_000}
for name, s in sizes.items():
    np.save(w(f"miss_{name}.npy"), miss[:s])
print(f"{n}² sparse16: {len(miss)} of {k} rays meet no density; timing {sizes} of them")
for integ in a.integrator:
    times = {(b, name): [] for b in a.brume for name in sizes}
    for _ in range(a.repeats):
        for b in a.brume:
            for name in sizes:
                times[b, name].append(run(w(f"miss_{name}.npy"), integ, w(f"out_{name}.npy"), b))
    dn = sizes["big"] - sizes["small"]
    for b in a.brume:
        med = {name: [statistics.median(x[i] for x in times[b, name]) for i in (0, 1)]
               for name in sizes}
        per_wall = (med["big"][0] - med["small"][0]) / dn * 1e9
        per_user = (med["big"][1] - med["small"][1]) / dn * 1e9
        print(f"{integ:<7} {b}: median wall small {med['small'][0]:.2f} s, big {med['big'][0]:.2f} s; "
              f"per ray {per_wall:.0f} ns wall, {per_user:.0f} ns user")
