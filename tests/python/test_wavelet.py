"""wavelet_decompose / wavelet_reconstruct / fogmap_julia against `brume wavelet` and
`brume fogmap`, bit for bit; pywt's layout against PyWavelets itself."""

import numpy as np
import pytest

import brume
from conftest import FIXTURES, assert_bits, assert_same_report, load_json

FOGMAP16 = FIXTURES / "fog" / "fogmap16.npy"


@pytest.mark.parametrize(
    "basis,levels,boundary,extra,kw",
    [
        ("linear", 2, "periodic", [], {}),
        ("quadratic", 2, "zero", ["--margin", "4"], {"margin": 4}),
        ("haar", 3, "periodic", ["--precision", "f32"], {"precision": "f32"}),
        ("linear", 1, "zero", ["--tolerance", "1e-6"], {"tolerance": 1e-6}),
    ],
)
def test_decompose_matches_cli(cli, tmp_path, basis, levels, boundary, extra, kw):
    out = tmp_path / "p"
    cli("wavelet", "decompose", FOGMAP16, "--basis", basis, "--levels", levels,
        "--boundary", boundary, "--out", out, *extra)
    man = load_json(out / "manifest.json")
    x = np.load(FOGMAP16)
    d = brume.wavelet_decompose(x, basis, levels, boundary, **kw)
    assert_same_report(d["manifest"], man)
    assert sorted(d["layers"]) == sorted(e["file"][:-4] for e in man["layers"])
    for e in man["layers"]:
        assert_bits(d["layers"][e["file"][:-4]], np.load(out / e["file"]))
    # a path reads the map as the CLI does
    d2 = brume.wavelet_decompose(str(FOGMAP16), basis, levels, boundary, **kw)
    assert_same_report(d2["manifest"], man)
    # reconstruct: from the CLI's folder and from the dict, as `brume wavelet reconstruct`
    cli("wavelet", "reconstruct", out, "--out", tmp_path / "back.npy")
    back = np.load(tmp_path / "back.npy")
    assert_bits(brume.wavelet_reconstruct(str(out)), back)
    assert_bits(brume.wavelet_reconstruct(d), back)


def test_rows_first_matches_cli(cli, tmp_path):
    out = tmp_path / "p"
    cli("wavelet", "decompose", FOGMAP16, "--basis", "linear", "--levels", "2",
        "--boundary", "periodic", "--ordering", "rows-first", "--out", out)
    d = brume.wavelet_decompose(np.load(FOGMAP16), "linear", 2, "periodic", ordering="rows-first")
    man = load_json(out / "manifest.json")
    assert_same_report(d["manifest"], man)
    assert_bits(d["packed"], np.load(out / man["packed"]["file"]))
    cli("wavelet", "reconstruct", out, "--out", tmp_path / "back.npy")
    assert_bits(brume.wavelet_reconstruct(d), np.load(tmp_path / "back.npy"))


def test_decompose_errors_carry_brumes_message(cli, tmp_path):
    x = np.load(FOGMAP16)
    with pytest.raises(brume.BrumeError) as e:
        brume.wavelet_decompose(x, "haar", 5, "periodic")
    p = cli("wavelet", "decompose", FOGMAP16, "--basis", "haar", "--levels", "5",
            "--boundary", "periodic", "--out", tmp_path / "p", check=False)
    assert p.returncode == 2
    assert str(e.value) in p.stderr  # the CLI prints the same message after its context
    assert "multiple of 2^5" in str(e.value)
    with pytest.raises(brume.BrumeError, match="basis"):
        brume.wavelet_decompose(x, "cubic-ish", 1, "periodic")
    with pytest.raises(ValueError, match="parameter `ordering`"):  # BrumeError is a ValueError
        brume.wavelet_decompose(x, "haar", 1, "periodic", ordering="diagonal")
    with pytest.raises(brume.BrumeError, match="margin"):
        brume.wavelet_decompose(x, "haar", 1, "periodic", margin=2)
    with pytest.raises(brume.BrumeError, match="pywt"):
        brume.wavelet_decompose(x, "linear", 1, "periodic", layout="pywt")
    with pytest.raises(brume.BrumeError, match="shape"):
        brume.wavelet_decompose(np.zeros((2, 2, 2)), "haar", 1, "periodic")
    with pytest.raises(brume.BrumeError, match="non-finite|NaN|finite"):
        brume.wavelet_decompose(np.full((4, 4), np.nan), "haar", 1, "periodic")
    # a tampered pyramid is refused as a tampered folder is
    d = brume.wavelet_decompose(x, "haar", 2, "periodic")
    d["layers"]["approx"] = d["layers"]["approx"][:2]
    with pytest.raises(brume.BrumeError, match="approx"):
        brume.wavelet_reconstruct(d)


def test_periodization_is_brumes_periodic_mode():
    """pywt's name for brume's periodic mode is accepted everywhere; pywt's own "periodic" (a
    redundant extension brume lacks) is refused in pywt's layout, naming the mode to use."""
    x = np.arange(64.0).reshape(8, 8) ** 0.5
    a = brume.wavelet_decompose(x, "linear", 2, "periodic")
    b = brume.wavelet_decompose(x, "linear", 2, "periodization")
    assert a["layers"].keys() == b["layers"].keys()
    for k in a["layers"]:
        assert_bits(a["layers"][k], b["layers"][k])
    with pytest.raises(brume.BrumeError, match="periodization"):
        brume.wavelet_decompose(x, "haar", 2, "periodic", layout="pywt")


def test_pywt_layout_matches_pywavelets():
    pywt = pytest.importorskip("pywt")
    rng = np.random.default_rng(7)
    x2 = rng.standard_normal((16, 32))
    ours = brume.wavelet_decompose(x2, "haar", 3, "periodization", layout="pywt")
    ref = pywt.wavedec2(x2, "haar", mode="periodization", level=3)
    assert len(ours) == len(ref) == 4
    np.testing.assert_allclose(ours[0], ref[0], rtol=0, atol=1e-12)
    for o, r in zip(ours[1:], ref[1:]):
        for a, b in zip(o, r):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    x1 = rng.standard_normal(32)
    ours = brume.wavelet_decompose(x1, "haar", 3, "periodization", layout="pywt")
    ref = pywt.wavedec(x1, "haar", mode="periodization", level=3)
    for a, b in zip(ours, ref):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    # and pywt reconstructs the map from them
    np.testing.assert_allclose(pywt.waverec(ours, "haar", mode="periodization"), x1, atol=1e-12)


def test_fogmap_julia_matches_cli(cli, tmp_path):
    cli("fogmap", "julia", "--c", "-0.7,0.27", "--size", "40,24", "--iterations", "50",
        "--gamma", "0.7", "--out", tmp_path / "j.npy")
    m = brume.fogmap_julia(c=(-0.7, 0.27), size=(40, 24), iterations=50, gamma=0.7)
    assert_bits(m, np.load(tmp_path / "j.npy"))
    cli("fogmap", "julia", "--out", tmp_path / "d.npy")
    assert_bits(brume.fogmap_julia(), np.load(tmp_path / "d.npy"))
    cli("fogmap", "julia", "--size", "8,8", "--frames", "3", "--c-to", "-0.7,0.2",
        "--out", tmp_path / "a.npy")
    frames = brume.fogmap_julia(size=(8, 8), frames=3, c_to=(-0.7, 0.2))
    for k, f in enumerate(frames):
        assert_bits(f, np.load(tmp_path / f"a_{k:03}.npy"))
    with pytest.raises(brume.BrumeError, match="bailout"):
        brume.fogmap_julia(bailout=1.0)
