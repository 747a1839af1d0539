#!/usr/bin/env python3
"""Voxelisation peer timing (notes/benchmarks.md): `brume smoke voxelize` (exact conservative
SAT) of a bumpy sphere of 99 500 triangles at 128^3 against trimesh's approximate subdivide
voxeliser `mesh.voxelized(pitch)` at the same pitch, alternating runs, medians.

The mesh is made here (a latitude-longitude sphere of 200 x 250 segments whose radius is
modulated, so triangles have all orientations and sizes): WORK/bumpy.obj and WORK/bumpy.toml.

usage: voxelise_peer.py BRUME_BINARY [--repeats N] [--work DIR] [--baseline OTHER_BINARY]
"""
import argparse, math, os, subprocess, sys, time

ap = argparse.ArgumentParser()
ap.add_argument("brume")
ap.add_argument("--repeats", type=int, default=3)
ap.add_argument("--work", default="target/voxelise-peer")
ap.add_argument("--baseline", default=None)
ap.add_argument("--res", type=int, default=128)
a = ap.parse_args()
os.makedirs(a.work, exist_ok=True)

NT, NP = 200, 250  # rings (theta) and segments (phi)


def radius(t, p):
    return 0.8 + 0.08 * math.sin(7 * t) * math.cos(5 * p) + 0.03 * math.sin(23 * p + 3 * t)


verts = [(0.0, radius(0, 0), 0.0)]
for i in range(1, NT):
    t = math.pi * i / NT
    for j in range(NP):
        p = 2 * math.pi * j / NP
        r = radius(t, p)
        verts.append((r * math.sin(t) * math.cos(p), r * math.cos(t), r * math.sin(t) * math.sin(p)))
verts.append((0.0, -radius(math.pi, 0), 0.0))
south = len(verts)  # 1-based index of the south pole
faces = []
ring = lambda i, j: 2 + (i - 1) * NP + (j % NP)  # 1-based
for j in range(NP):
    faces.append((1, ring(1, j + 1), ring(1, j)))
for i in range(1, NT - 1):
    for j in range(NP):
        a0, a1, b0, b1 = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
        faces.append((a0, a1, b1))
        faces.append((a0, b1, b0))
for j in range(NP):
    faces.append((south, ring(NT - 1, j), ring(NT - 1, j + 1)))
obj = os.path.join(a.work, "bumpy.obj")
with open(obj, "w") as f:
    for v in verts:
        f.write("v %.9f %.9f %.9f\n" % v)
    for t in faces:
        f.write("f %d %d %d\n" % t)
toml = os.path.join(a.work, "bumpy.toml")
with open(toml, "w") as f:
    f.write(f"""[volume]
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
extinction_resolution = [{a.res}, {a.res}, {a.res}]
occlusion_resolution = [16, 16, 16]

[[light]]
position = [0.0, 2.0, 0.0]
intensity = 1.0

[[mesh]]
obj = "bumpy.obj"
extinction = 100.0
diffuse = [0.7, 0.6, 0.5]

[camera]
position = [0.0, 0.3, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 45.0
resolution = [8, 8]
""")

import trimesh  # noqa: E402

pitch = 2.0 / a.res


def peer():
    t = time.perf_counter()
    m = trimesh.load(obj, force="mesh", process=False)
    v = m.voxelized(pitch)
    n = int(v.filled_count)
    return time.perf_counter() - t, n


def brume(binary, tag):
    out = os.path.join(a.work, f"out_{tag}")
    t = time.perf_counter()
    subprocess.run([binary, "--quiet", "smoke", "voxelize", toml, "--out", out], check=True,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


rows = {}
ntri = len(faces)
for _ in range(a.repeats):
    rows.setdefault("brume", []).append(brume(a.brume, "new"))
    if a.baseline:
        rows.setdefault("baseline", []).append(brume(a.baseline, "base"))
    dt, n = peer()
    rows.setdefault("trimesh", []).append(dt)


def med(v):
    v = sorted(v)
    return v[len(v) // 2]


print(f"{ntri} triangles, {a.res}^3, pitch {pitch}; trimesh {trimesh.__version__} "
      f"voxelized -> {n} voxels; {a.repeats} alternating repeats")
pm = med(rows["trimesh"])
for k, v in rows.items():
    print(f"{k:9} median {med(v):.3f} s (all {[round(x, 3) for x in v]}); / trimesh = {med(v) / pm:.3f}")
