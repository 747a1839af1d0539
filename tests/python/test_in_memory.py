"""Results the bindings hold in memory never go through the disk: a decomposition's manifest is
built in memory and a pyramid dict is validated in memory. Run with the working directory
read-only and the temporary directory ($TMPDIR, Python's tempfile.tempdir) pointing at a path
that does not exist, so any temporary folder fails to be created (also as root, where a
read-only mode does not stop writes), and no entry may appear in the working directory."""

import os
import tempfile

import numpy as np
import pytest

import brume
from conftest import FIXTURES, assert_bits

FOGMAP16 = FIXTURES / "fog" / "fogmap16.npy"

CASES = [
    ("linear", 2, "periodic", {}),
    ("quadratic", 2, "zero", {"margin": 2}),
    ("haar", 3, "periodic", {"precision": "f32"}),
    ("linear", 1, "zero", {"tolerance": 1e-6}),
    ("linear", 2, "periodic", {"ordering": "rows-first"}),
]


@pytest.fixture
def no_disk(tmp_path, monkeypatch):
    """A read-only working directory, and a temporary directory that does not exist."""
    ro = tmp_path / "read-only"
    ro.mkdir()
    missing = tmp_path / "no-such-tmp"
    os.chmod(ro, 0o555)
    monkeypatch.chdir(ro)
    monkeypatch.setenv("TMPDIR", str(missing))
    monkeypatch.setattr(tempfile, "tempdir", str(missing))
    try:
        yield
    finally:
        os.chmod(ro, 0o755)
    assert os.listdir(ro) == []
    assert not missing.exists()


@pytest.mark.parametrize("basis,levels,boundary,kw", CASES)
def test_decompose_and_reconstruct_touch_no_disk(basis, levels, boundary, kw, no_disk):
    x = np.load(FOGMAP16)
    d = brume.wavelet_decompose(x, basis, levels, boundary, **kw)
    man = d["manifest"]
    assert man["schema_version"] == 1 and man["basis"] == basis and "provenance" in man
    assert man["input_shape"] == list(x.shape)
    back = brume.wavelet_reconstruct(d)
    assert back.shape == x.shape
    if boundary == "periodic":
        np.testing.assert_allclose(back, x, rtol=0, atol=1e-5 * np.abs(x).max())
    # the same dict reconstructs the same bits every time
    assert_bits(brume.wavelet_reconstruct(d), back)


def test_a_tampered_dict_is_refused_without_disk(no_disk):
    x = np.load(FOGMAP16)
    d = brume.wavelet_decompose(x, "haar", 2, "periodic")
    d["layers"]["approx"] = d["layers"]["approx"][:2]
    with pytest.raises(brume.BrumeError, match="approx"):
        brume.wavelet_reconstruct(d)
    del d["layers"]["approx"]
    with pytest.raises(brume.BrumeError, match="approx"):
        brume.wavelet_reconstruct(d)
