#!/usr/bin/env python3
"""Peer timing for benches/wavelet.rs: PyWavelets wavedec2 + waverec2('haar',
mode='periodization') on 4096x4096 f64, all levels; prints the median and, if given brume's
median in seconds (argv[1]), the ratio brume / PyWavelets. Skips cleanly without pywt."""
import sys, time
try:
    import numpy as np
    import pywt
except ImportError:
    print("pywt_peer: numpy/pywt not installed; skipped")
    sys.exit(0)
x = np.random.default_rng(1).random((4096, 4096))
ts = []
for _ in range(7):
    t = time.perf_counter()
    c = pywt.wavedec2(x, 'haar', mode='periodization')
    y = pywt.waverec2(c, 'haar', mode='periodization')
    ts.append(time.perf_counter() - t)
ts.sort()
med = ts[len(ts) // 2]
print(f"pywt {pywt.__version__} haar periodization 4096^2 wavedec2+waverec2: median {med:.3f} s "
      f"(min {ts[0]:.3f}), levels {len(c) - 1}, max err {np.abs(y - x).max():.1e}")
if len(sys.argv) > 1:
    b = float(sys.argv[1])
    print(f"brume / pywt = {b / med:.3f}")
