#!/usr/bin/env python3
"""The time of a 1920×1080 exact single-scattering frame (notes/benchmarks.md, "exact smoke
frames at 1920×1080").

Scenes: `fixtures/smoke/fig12_4_particles.toml` at 1920×1080 (rendered whole), and a 10 000-RBF
scene like the bench's `BRUME_SMOKE_BIG=exact10k` (10 000 Gaussians a = 20, c = 0.5, centres
uniform in [−0.8, 0.8]³ from numpy's generator, one light at (0.3, 0.5, 0.2), tolerance 1e-4) at
1920×1080, of which only `--bands` shards of `--of` (`brume smoke render --shard I/N`: bands of
rows spread evenly over the frame) are rendered, the frame's time extrapolated from their cost
per pixel. Each command is timed with /usr/bin/time (wall, user).

usage: smoke_frame.py BRUME_BINARY [--threads T] [--bands B] [--of N] [--skip-fig12] [--work DIR]
"""
import argparse, os, subprocess

import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("brume")
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--bands", type=int, default=4)
ap.add_argument("--of", type=int, default=256)
ap.add_argument("--skip-fig12", action="store_true")
ap.add_argument("--work", default="target/smoke-frame")
a = ap.parse_args()
os.makedirs(a.work, exist_ok=True)
w = lambda f: os.path.join(a.work, f)
W, H = 1920, 1080


def timed(args):
    t = w("time.txt")
    subprocess.run(["/usr/bin/time", "-o", t, "-f", "%e %U"] + args, check=True)
    wall, user = open(t).read().split()[-2:]
    return float(wall), float(user)


def render(scene, out, extra=()):
    return timed([a.brume, "smoke", "render", scene, "--method", "exact", "--threads",
                  str(a.threads), "--quiet", "--out", out, *extra])


if not a.skip_fig12:
    src = open("fixtures/smoke/fig12_4_particles.toml").read()
    lines = [f"resolution = [{W}, {H}]" if l.startswith("resolution") else l
             for l in src.splitlines()]
    open(w("fig12_4_1080.toml"), "w").write("\n".join(lines) + "\n")
    wall, user = render(w("fig12_4_1080.toml"), w("fig12_4_1080.exr"))
    print(f"fig12_4_particles 1920×1080 exact, whole frame, {a.threads} threads: "
          f"{wall:.1f} s wall, {user:.1f} s user ({user / (W * H) * 1e6:.1f} µs CPU per pixel)")

rng = np.random.default_rng(10_000)
t = ["[volume]", "min = [-1, -1, -1]", "max = [1, 1, 1]", "extinction_resolution = [8, 8, 8]",
     "occlusion_resolution = [8, 8, 8]", "[camera]", "position = [0, 0, 3]",
     "target = [0, 0, 0]", "up = [0, 1, 0]", "fov = 40", f"resolution = [{W}, {H}]",
     "[render]", "tolerance = 1e-4", "[[light]]", "position = [0.3, 0.5, 0.2]", "intensity = 1"]
for x, y, z in rng.uniform(-0.8, 0.8, (10_000, 3)):
    t += ["[[rbf]]", f"center = [{float(x)!r}, {float(y)!r}, {float(z)!r}]", "density = 0.5",
          "inverse_width = 20"]
open(w("r10k_1080.toml"), "w").write("\n".join(t) + "\n")
pixels, user_sum, wall_sum = 0, 0.0, 0.0
for b in range(a.bands):
    i = (2 * b + 1) * a.of // (2 * a.bands)
    rows = (i + 1) * H // a.of - i * H // a.of
    wall, user = render(w("r10k_1080.toml"), w("r10k_1080.npy"), ["--shard", f"{i}/{a.of}"])
    print(f"r10k 1920×1080 exact, shard {i}/{a.of} ({rows} rows): {wall:.1f} s wall, "
          f"{user:.1f} s user")
    pixels += rows * W
    user_sum += user
    wall_sum += wall
per = user_sum / pixels
print(f"r10k: {pixels} pixels in {a.bands} bands, {per * 1e3:.2f} ms CPU per pixel (setup "
      f"included) → 1920×1080 ≈ {per * W * H / 3600:.1f} CPU-hours, ≈ "
      f"{wall_sum / pixels * W * H / 3600:.1f} h wall on {a.threads} threads")
