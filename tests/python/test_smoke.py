"""SmokeScene, optical_depths, occlusion_volume, render against `brume smoke`, bit for bit."""

import numpy as np
import pytest

import brume
from conftest import FIXTURES, assert_bits

SCENE = FIXTURES / "smoke" / "fig12_4_particles.toml"
POINTS = FIXTURES / "golden" / "inputs" / "points_fig12_4.npy"


@pytest.fixture(scope="module")
def scene():
    return brume.SmokeScene(SCENE)


@pytest.mark.parametrize("method", ["opv", "corrected", "dda", "exact"])
def test_optical_depths_match_cli(cli, tmp_path, scene, method):
    cli("smoke", "optical-depth", SCENE, "--points", POINTS, "--light", "1", "--method", method,
        "--out", tmp_path / "tau.npy")
    tau = brume.optical_depths(scene, np.load(POINTS), 1, method)
    assert_bits(tau, np.load(tmp_path / "tau.npy"))


@pytest.mark.parametrize("method,layout", [("opv", "xyz"), ("corrected", "zyx")])
def test_occlusion_volume_matches_cli(cli, tmp_path, scene, method, layout):
    cli("smoke", "propagate", SCENE, "--method", method, "--layout", layout,
        "--precision", "f64", "--out", tmp_path / "o")
    for light in (0, 2):
        v = brume.occlusion_volume(scene, light, method, layout=layout)
        assert_bits(v, np.load(tmp_path / "o" / f"occlusion_{light}.npy"))
    # the CLI's default precision f32 holds the same values rounded
    cli("smoke", "propagate", SCENE, "--method", method, "--layout", layout, "--out", tmp_path / "f")
    assert_bits(v.astype(np.float32), np.load(tmp_path / "f" / "occlusion_2.npy"))


@pytest.mark.parametrize("method,spp", [("stated", 1), ("corrected", 4)])
def test_render_matches_cli(cli, tmp_path, scene, method, spp):
    cli("smoke", "render", str(SCENE), "--method", method, "--spp", spp, "--out", tmp_path / "s.exr")
    img = brume.render(str(SCENE), method, spp=spp)
    exr = brume.read_field(tmp_path / "s.exr")
    assert img["radiance"].shape == (48, 64, 3)
    assert sorted(exr) == sorted(["R", "G", "B", *[k for k in img if k != "radiance"]])
    for c, name in enumerate("RGB"):
        assert_bits(img["radiance"][..., c].astype(np.float32).astype(np.float64), exr[name])


def test_errors(scene):
    pts = np.load(POINTS)
    with pytest.raises(brume.BrumeError, match="light"):
        brume.optical_depths(scene, pts, 9, "opv")
    with pytest.raises(brume.BrumeError, match="K×3"):
        brume.optical_depths(scene, pts[:, :2], 0, "opv")
    with pytest.raises(brume.BrumeError, match="method|opv"):
        brume.optical_depths(scene, pts, 0, "telepathy")
    with pytest.raises(brume.BrumeError, match="layout"):
        brume.occlusion_volume(scene, 0, layout="yxz")
    with pytest.raises(brume.BrumeError, match="spp"):
        brume.render(scene, spp=3)
    bad = pts.copy()
    bad[0, 0] = np.inf
    with pytest.raises(brume.BrumeError, match="points"):
        brume.optical_depths(scene, bad, 0, "dda")
    with pytest.raises(brume.BrumeError, match="nonexistent"):
        brume.SmokeScene("nonexistent.toml")
