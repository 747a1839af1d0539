"""FogScene, fog_rays, fog_optical_depth, fog_render against `brume fog`, bit for bit."""

import numpy as np
import pytest

import brume
from conftest import FIXTURES, assert_bits

SCENE = FIXTURES / "fog" / "scene16.toml"


@pytest.fixture(scope="module")
def scene():
    return brume.FogScene(SCENE)


def test_scene_object(scene):
    assert scene.width == 48 and scene.height == 32
    assert str(scene.path) == str(SCENE)
    assert "scene16.toml" in repr(scene)


def test_rays_match_cli(cli, tmp_path, scene):
    cli("fog", "rays", SCENE, "--out", tmp_path / "rays.npy")
    ref = np.load(tmp_path / "rays.npy")
    assert_bits(brume.fog_rays(scene), ref)
    assert_bits(brume.fog_rays(str(SCENE)), ref)  # a path works wherever a scene does


@pytest.mark.parametrize(
    "integrator,flags,kw",
    [
        ("exact", [], {}),
        ("fixed-step", ["--step", "0.25"], {"step": 0.25}),
        ("thesis", [], {}),
        ("thesis", ["--vertical", "stated", "--d-ref", "4", "--mu", "0.5"],
         {"vertical": "stated", "d_ref": 4.0, "mu": 0.5}),
        ("sparse", ["--d-eps", "0.01"], {"d_eps": 0.01}),
    ],
)
def test_optical_depth_matches_cli(cli, tmp_path, scene, integrator, flags, kw):
    cli("fog", "rays", SCENE, "--out", tmp_path / "rays.npy")
    cli("fog", "optical-depth", SCENE, "--rays", tmp_path / "rays.npy", "--integrator",
        integrator, *flags, "--out", tmp_path / "tau.npy")
    rays = np.load(tmp_path / "rays.npy")
    tau = brume.fog_optical_depth(scene, rays, integrator=integrator, **kw)
    assert_bits(tau, np.load(tmp_path / "tau.npy"))


def test_render_matches_cli(cli, tmp_path, scene):
    cli("fog", "render", SCENE, "--integrator", "exact", "--out", tmp_path / "img.exr")
    img = brume.fog_render(scene, integrator="exact")
    exr = brume.read_field(tmp_path / "img.exr")
    assert img["radiance"].shape == (32, 48, 3)
    for c, name in enumerate("RGB"):
        assert_bits(img["radiance"][..., c].astype(np.float32).astype(np.float64), exr[name])
    for name in ("optical_depth", "transmittance"):
        assert_bits(img[name].astype(np.float32).astype(np.float64), exr[name])


def test_render_given_rays_and_sun_match_cli(cli, tmp_path, scene):
    rays = brume.fog_rays(scene)[:37]
    np.save(tmp_path / "rays.npy", rays)
    cli("fog", "render", SCENE, "--rays", tmp_path / "rays.npy", "--integrator", "thesis",
        "--out", tmp_path / "r.exr")
    img = brume.fog_render(scene, rays, integrator="thesis")
    exr = brume.read_field(tmp_path / "r.exr")
    assert_bits(img["radiance"][..., 0].astype(np.float32).astype(np.float64), exr["R"])
    sunny = tmp_path / "sunny.toml"
    sunny.write_text(SCENE.read_text() + "\n[sun]\ndirection = [0.3, 1.0, 0.2]\ncolor = [1.0, 0.9, 0.8]\n")
    (tmp_path / "fogmap16.npy").write_bytes((FIXTURES / "fog" / "fogmap16.npy").read_bytes())
    cli("fog", "render", sunny, "--sun", "exact", "--sun-nodes", "4", "--out", tmp_path / "s.exr")
    img = brume.fog_render(sunny, sun="exact", sun_nodes=4)
    exr = brume.read_field(tmp_path / "s.exr")
    assert_bits(img["radiance"][..., 2].astype(np.float32).astype(np.float64), exr["B"])


def test_errors(cli, tmp_path, scene):
    rays = brume.fog_rays(scene)
    with pytest.raises(brume.BrumeError, match="step"):
        brume.fog_optical_depth(scene, rays, integrator="fixed-step")
    with pytest.raises(brume.BrumeError, match="integrator"):
        brume.fog_optical_depth(scene, rays, integrator="montecarlo")
    with pytest.raises(brume.BrumeError, match="7"):
        brume.fog_optical_depth(scene, rays[:, :6])
    bad = rays.copy()
    bad[3, 4] = np.nan
    with pytest.raises(brume.BrumeError):
        brume.fog_optical_depth(scene, bad)
    with pytest.raises(brume.BrumeError, match="rays or sun"):
        brume.fog_render(scene, rays, sun="exact")
    with pytest.raises(TypeError, match="FogScene"):
        brume.fog_rays(42)
    # a broken scene file: the same message as the CLI's
    broken = tmp_path / "broken.toml"
    broken.write_text(SCENE.read_text().replace("gamma = 0.5", "gamma = 1.5"))
    (tmp_path / "fogmap16.npy").write_bytes((FIXTURES / "fog" / "fogmap16.npy").read_bytes())
    with pytest.raises(brume.BrumeError) as e:
        brume.FogScene(broken)
    p = cli("fog", "rays", broken, "--out", tmp_path / "r.npy", check=False)
    assert p.returncode == 2 and str(e.value) in p.stderr
    assert "gamma" in str(e.value)
