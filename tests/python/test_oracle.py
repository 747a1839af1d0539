"""compare against `brume diff --json`, budget against `brume budget`, read_field."""

import numpy as np
import pytest

import brume
from conftest import FIXTURES, assert_bits, assert_same_report, load_json

FOG = FIXTURES / "fog" / "scene16.toml"
SMOKE = FIXTURES / "smoke" / "fig12_4_particles.toml"


@pytest.fixture(scope="module")
def fog_outputs(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("fog")
    cli("fog", "rays", FOG, "--out", d / "rays.npy")
    for integ, extra in [("exact", []), ("thesis", []), ("fixed-step", ["--step", "0.5"])]:
        cli("fog", "optical-depth", FOG, "--rays", d / "rays.npy", "--integrator", integ, *extra,
            "--out", d / f"{integ}.npy")
    cli("fog", "render", FOG, "--integrator", "exact", "--out", d / "exact.exr")
    cli("fog", "render", FOG, "--integrator", "thesis", "--out", d / "thesis.exr")
    return d


@pytest.mark.parametrize(
    "a,b,flags,kw",
    [
        ("thesis.npy", "exact.npy", [], {}),
        ("fixed-step.npy", "exact.npy", ["--abs", "1e-3", "--rel", "1e-2"], {"abs": 1e-3, "rel": 1e-2}),
        ("thesis.exr", "exact.exr", ["--abs", "1e-4"], {"abs": 1e-4}),
        ("thesis.exr", "exact.exr", ["--channels", "R,optical_depth", "--ulps", "4", "--peak", "2"],
         {"channels": ["R", "optical_depth"], "ulps": 4, "peak": 2.0}),
    ],
)
def test_compare_is_the_diff_report(cli, fog_outputs, a, b, flags, kw):
    d = fog_outputs
    p = cli("diff", d / a, d / b, *flags, "--json", d / "r.json", check=False)
    assert p.returncode in (0, 1)
    ref = load_json(d / "r.json")
    rep = brume.compare(str(d / a), str(d / b), **kw)
    assert_same_report(rep, ref)
    assert rep["within_tolerance"] == (p.returncode == 0)


def test_compare_arrays_and_budget(cli, fog_outputs, tmp_path):
    d = fog_outputs
    cli("budget", FOG, "--out", tmp_path / "bud")
    p = cli("diff", d / "thesis.npy", d / "exact.npy", "--budget", tmp_path / "bud" / "budget.npy",
            "--json", tmp_path / "r.json", check=False)
    ref = load_json(tmp_path / "r.json")
    rep = brume.compare(str(d / "thesis.npy"), str(d / "exact.npy"),
                        budget=str(tmp_path / "bud" / "budget.npy"))
    assert_same_report(rep, ref)
    # in-memory arrays: the same metrics, the inputs named a, b and budget
    a, b = np.load(d / "thesis.npy"), np.load(d / "exact.npy")
    bud = np.load(tmp_path / "bud" / "budget.npy")
    mem = brume.compare(a, b, budget=bud)
    assert (mem["a"], mem["b"], mem["budget"]) == ("a", "b", "budget")
    assert mem["provenance"]["inputs"] == []
    for k in ref:
        if k not in ("a", "b", "budget", "provenance"):
            assert mem[k] == ref[k], k
    assert p.returncode in (0, 1)


def test_compare_errors(fog_outputs):
    d = fog_outputs
    with pytest.raises(brume.BrumeError, match=r"a has shape \[3\] but b.* shape \[4\]"):
        brume.compare(np.zeros(3), np.zeros(4))
    with pytest.raises(brume.BrumeError, match="`abs`"):
        brume.compare(np.zeros(3), np.zeros(3), abs=-1.0)
    with pytest.raises(brume.BrumeError, match="channel"):
        brume.compare(str(d / "exact.exr"), str(d / "exact.exr"), channels=["Q"])
    with pytest.raises(brume.BrumeError, match="budget"):
        brume.compare(np.zeros(3), np.zeros(3), budget=np.zeros(2))
    assert brume.compare(np.zeros(3), np.zeros(3))["within_tolerance"] is True
    assert brume.compare(np.ones(3), np.zeros(3), abs=0.5)["within_tolerance"] is False


@pytest.mark.parametrize("scene,flags,kw", [
    (FOG, [], {}),
    (SMOKE, ["--light", "1", "--safety", "3"], {"light": 1, "safety": 3.0}),
])
def test_budget_matches_cli(cli, tmp_path, scene, flags, kw):
    cli("budget", scene, "--out", tmp_path / "b", *flags)
    ref = load_json(tmp_path / "b" / "budget.json")
    obj = brume.FogScene(scene) if scene == FOG else brume.SmokeScene(scene)
    for s in (str(scene), obj):
        got = brume.budget(s, **kw)
        assert_bits(got["map"], np.load(tmp_path / "b" / "budget.npy"))
        for k in ("kind", "quantity", "shape", "arithmetic", "budget", "map_max"):
            assert got[k] == ref[k], k
    assert got["scene"] is None and brume.budget(str(scene), **kw)["scene"] == str(scene)
    with pytest.raises(brume.BrumeError, match="safety"):
        brume.budget(obj, safety=0.5)


def test_read_field(fog_outputs):
    d = fog_outputs
    assert_bits(brume.read_field(d / "exact.npy"), np.load(d / "exact.npy"))
    img = brume.read_field(d / "exact.exr")
    assert {"R", "G", "B", "optical_depth", "transmittance"} <= set(img) and img["R"].shape == (32, 48)
    with pytest.raises(brume.BrumeError, match="missing.npy"):
        brume.read_field(d / "missing.npy")
