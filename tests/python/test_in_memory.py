"""Results the bindings hold in memory never go through the disk: a decomposition's manifest is
built in memory and a pyramid dict is validated in memory. Run with the working directory
read-only and the temporary directory ($TMPDIR, Python's tempfile.tempdir) pointing at a path
that does not exist, so any temporary folder fails to be created (also as root, where a
read-only mode does not stop writes), and no entry may appear in the working directory."""

import contextlib
import os
import tempfile

import numpy as np
import pytest

import brume
from conftest import FIXTURES, assert_bits, assert_same_report

FOGMAP16 = FIXTURES / "fog" / "fogmap16.npy"

CASES = [
    ("linear", 2, "periodic", {}),
    ("quadratic", 2, "zero", {"margin": 2}),
    ("haar", 3, "periodic", {"precision": "f32"}),
    ("linear", 1, "zero", {"tolerance": 1e-6}),
    ("linear", 2, "periodic", {"ordering": "rows-first"}),
]


@contextlib.contextmanager
def no_disk(tmp_path, monkeypatch):
    """A read-only working directory, and a temporary directory that does not exist."""
    ro = tmp_path / "read-only"
    ro.mkdir()
    missing = tmp_path / "no-such-tmp"
    os.chmod(ro, 0o555)
    try:
        with monkeypatch.context() as m:
            m.chdir(ro)
            m.setenv("TMPDIR", str(missing))
            m.setattr(tempfile, "tempdir", str(missing))
            yield
    finally:
        os.chmod(ro, 0o755)
    assert os.listdir(ro) == []
    assert not missing.exists()


@pytest.mark.parametrize("basis,levels,boundary,kw", CASES)
def test_decompose_touches_no_disk(basis, levels, boundary, kw, tmp_path, monkeypatch):
    x = np.load(FOGMAP16)
    reference = brume.wavelet_decompose(x, basis, levels, boundary, **kw)
    with no_disk(tmp_path, monkeypatch):
        d = brume.wavelet_decompose(x, basis, levels, boundary, **kw)
    assert_same_report(d["manifest"], reference["manifest"])
    arrays = d.get("layers", {"packed": d.get("packed")})
    for k, v in arrays.items():
        assert_bits(v, reference.get("layers", {"packed": reference.get("packed")})[k])


@pytest.mark.parametrize("basis,levels,boundary,kw", CASES)
def test_reconstruct_of_a_dict_touches_no_disk(basis, levels, boundary, kw, tmp_path, monkeypatch):
    x = np.load(FOGMAP16)
    d = brume.wavelet_decompose(x, basis, levels, boundary, **kw)
    reference = brume.wavelet_reconstruct(d)
    with no_disk(tmp_path, monkeypatch):
        back = brume.wavelet_reconstruct(d)
    assert_bits(back, reference)
    assert back.shape == x.shape
    if boundary == "periodic":
        np.testing.assert_allclose(back, x, rtol=0, atol=1e-5 * np.abs(x).max())


def test_a_tampered_dict_is_refused_without_disk(tmp_path, monkeypatch):
    d = brume.wavelet_decompose(np.load(FOGMAP16), "haar", 2, "periodic")
    d["layers"]["approx"] = d["layers"]["approx"][:2]
    with no_disk(tmp_path, monkeypatch):
        with pytest.raises(brume.BrumeError, match="approx") as short:
            brume.wavelet_reconstruct(d)
        del d["layers"]["approx"]
        with pytest.raises(brume.BrumeError, match="approx") as missing:
            brume.wavelet_reconstruct(d)
    assert "shape" in str(short.value) and "no-such-tmp" not in str(short.value)
    assert "no-such-tmp" not in str(missing.value)
