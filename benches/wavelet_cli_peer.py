#!/usr/bin/env python3
"""End-to-end peer timing of the wavelet command line against PyWavelets (notes/benchmarks.md).

brume side: `brume wavelet decompose MAP --basis B --levels 12 --boundary periodic --out DIR`
then `brume wavelet reconstruct DIR --out OUT.npy` (two processes, .npy I/O included).
PyWavelets side, the same work and I/O: np.load, wavedec2(..., 'haar', 'periodization'), one
np.save per layer, load them back, waverec2, np.save.

Runs alternate (brume, pywt, brume, pywt, ...); prints medians, the ratio brume / pywt, and the
peak RSS of every decompose (/usr/bin/time's %M) against the input's size.

usage: wavelet_cli_peer.py BRUME_BINARY [--repeats N] [--n 4096] [--basis haar ...] [--work DIR]
       [--baseline OTHER_BRUME_BINARY]   (an A/B of two builds, alternating too)
"""
import argparse, os, shutil, subprocess, sys, time

import numpy as np
import pywt

ap = argparse.ArgumentParser()
ap.add_argument("brume")
ap.add_argument("--repeats", type=int, default=3)
ap.add_argument("--n", type=int, default=4096)
ap.add_argument("--levels", type=int, default=12)
ap.add_argument("--basis", nargs="+", default=["haar"])
ap.add_argument("--work", default="target/wavelet-cli-peer")
ap.add_argument("--baseline", default=None)
ap.add_argument("--no-pywt", action="store_true")
a = ap.parse_args()

os.makedirs(a.work, exist_ok=True)
src = os.path.join(a.work, "map.npy")
x = np.random.default_rng(1).random((a.n, a.n))
np.save(src, x)
in_bytes = os.path.getsize(src)


def run(cmd):
    """Runs cmd under /usr/bin/time, returns (wall seconds, peak RSS bytes of cmd itself)."""
    rss_file = os.path.join(a.work, "rss.txt")
    t = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-f", "%M", "-o", rss_file] + cmd,
                       stdout=subprocess.DEVNULL)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        sys.exit(f"{cmd} failed: {p.returncode}")
    with open(rss_file) as f:
        rss = int(f.read().split()[-1]) * 1024
    return dt, rss


def brume(binary, basis, tag):
    out = os.path.join(a.work, f"pyr_{tag}_{basis}")
    rec = os.path.join(a.work, f"rec_{tag}_{basis}.npy")
    d, rss = run([binary, "--quiet", "wavelet", "decompose", src, "--basis", basis, "--levels",
                  str(a.levels), "--boundary", "periodic", "--out", out])
    r, _ = run([binary, "--quiet", "wavelet", "reconstruct", out, "--out", rec])
    y = np.load(rec)
    err = float(np.abs(y - x).max())
    return d, r, rss, err


def peer():
    out = os.path.join(a.work, "pywt")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    t = time.perf_counter()
    m = np.load(src)
    c = pywt.wavedec2(m, "haar", mode="periodization", level=a.levels)
    np.save(os.path.join(out, "approx.npy"), c[0])
    for j, (h, v, dd) in enumerate(c[1:]):
        for k, arr in zip(("h", "v", "d"), (h, v, dd)):
            np.save(os.path.join(out, f"detail_{j}_{k}.npy"), arr)
    c2 = [np.load(os.path.join(out, "approx.npy"))]
    for j in range(len(c) - 1):
        c2.append(tuple(np.load(os.path.join(out, f"detail_{j}_{k}.npy")) for k in "hvd"))
    y = pywt.waverec2(c2, "haar", mode="periodization")
    np.save(os.path.join(a.work, "rec_pywt.npy"), y)
    dt = time.perf_counter() - t
    return dt, float(np.abs(y - x).max())


rows = {}
for rep in range(a.repeats):
    for basis in a.basis:
        for tag, binary in [("new", a.brume)] + ([("base", a.baseline)] if a.baseline else []):
            d, r, rss, err = brume(binary, basis, tag)
            rows.setdefault((tag, basis), []).append((d + r, d, r, rss, err))
    if not a.no_pywt:
        dt, err = peer()
        rows.setdefault(("pywt", "haar"), []).append((dt, dt, 0.0, 0, err))


def med(v):
    v = sorted(v)
    return v[len(v) // 2]


print(f"{a.n}x{a.n} f64, {a.levels} levels, periodic; input {in_bytes / 1e6:.1f} MB; "
      f"{a.repeats} alternating repeats; pywt {pywt.__version__}, numpy {np.__version__}")
peer_med = med([t[0] for t in rows.get(("pywt", "haar"), [(float("nan"),)])])
haar_med = med([t[0] for t in rows[("new", "haar")]]) if ("new", "haar") in rows else None
for (tag, basis), v in rows.items():
    total = med([t[0] for t in v])
    line = f"{tag:5} {basis:10} total median {total:.3f} s (all {[round(t[0], 3) for t in v]})"
    if tag != "pywt":
        line += (f"; decompose {med([t[1] for t in v]):.3f} s, reconstruct "
                 f"{med([t[2] for t in v]):.3f} s; peak RSS of decompose "
                 f"{max(t[3] for t in v) / 1e6:.0f} MB = {max(t[3] for t in v) / in_bytes:.2f}x input")
    line += f"; max err {max(t[4] for t in v):.1e}"
    if tag != "pywt" and peer_med == peer_med:
        line += f"; / pywt = {total / peer_med:.3f}"
    if tag == "new" and haar_med and basis != "haar":
        line += f"; / brume haar = {total / haar_med:.2f}"
    print(line)
