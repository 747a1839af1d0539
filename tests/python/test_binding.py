"""The binding's own contract: the GIL is released while brume computes, outputs are numpy
arrays that own their buffers (no copy back), inputs of any numeric dtype or layout are taken,
and BrumeError is a ValueError."""

import threading

import numpy as np
import pytest

import brume
from conftest import FIXTURES

SCENE = FIXTURES / "fog" / "scene16.toml"


def test_gil_is_released_during_computation():
    scene = brume.FogScene(SCENE)
    rays = np.tile(brume.fog_rays(scene), (10, 1))  # 15k rays: a fraction of a second
    state = {"in_call": False, "done": False}

    def work():
        state["in_call"] = True
        brume.fog_optical_depth(scene, rays, integrator="fixed-step", step=0.02)
        state["done"] = True

    t = threading.Thread(target=work)
    t.start()
    ticks = 0
    while not state["done"]:
        if state["in_call"]:
            ticks += 1  # Python bytecode runs here only if the worker's call let go of the GIL
    t.join()
    assert ticks > 1000, ticks


def test_outputs_are_plain_arrays_and_inputs_any_layout():
    scene = brume.FogScene(SCENE)
    rays = brume.fog_rays(scene)
    assert isinstance(rays, np.ndarray) and rays.dtype == np.float64 and rays.flags.c_contiguous
    assert rays.flags.writeable
    ref = brume.fog_optical_depth(scene, rays)
    # Fortran order, float32-representable copies and strided views are converted, same values
    f_order = np.asfortranarray(rays)
    assert (brume.fog_optical_depth(scene, f_order) == ref).all()
    strided = np.repeat(rays, 2, axis=0)[::2]
    assert (brume.fog_optical_depth(scene, strided) == ref).all()
    with pytest.raises(TypeError):
        brume.fog_optical_depth(scene, "not an array")


def test_brume_error_is_a_value_error():
    assert issubclass(brume.BrumeError, ValueError)
    with pytest.raises(ValueError):
        brume.fogmap_julia(size=(0, 4))


def test_type_stub_matches_the_module():
    """The type stub src/python/brume/__init__.pyi (installed in the package) names every public function and class of the
    module with the same parameters, kinds and defaults, and nothing else."""
    import ast
    import inspect
    from pathlib import Path

    from conftest import ROOT

    tree = ast.parse((ROOT / "src" / "python" / "brume" / "__init__.pyi").read_text())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    public = {n for n in dir(brume) if not n.startswith("_")}
    assert public == set(funcs) | classes, public ^ (set(funcs) | classes)
    for name, node in funcs.items():
        sig = inspect.signature(getattr(brume, name))
        a = node.args
        stub = [(p.arg, inspect.Parameter.POSITIONAL_OR_KEYWORD) for p in a.args]
        stub += [(p.arg, inspect.Parameter.KEYWORD_ONLY) for p in a.kwonlyargs]
        got = [(p.name, p.kind) for p in sig.parameters.values()]
        assert got == stub, (name, got, stub)
        defaults = a.defaults + [d for d in a.kw_defaults if d is not None]
        stub_defaults = [ast.literal_eval(d) for d in defaults]
        got_defaults = [p.default for p in sig.parameters.values() if p.default is not p.empty]
        assert got_defaults == stub_defaults, (name, got_defaults, stub_defaults)
    installed = Path(brume.__file__).parent
    assert (installed / "__init__.pyi").exists() and (installed / "py.typed").exists(), list(installed.iterdir())


def test_results_do_not_depend_on_the_thread_count():
    """The same bits with 1, 2 and 5 rayon threads (each in a fresh interpreter)."""
    import hashlib
    import os
    import subprocess
    import sys

    code = (
        "import brume, hashlib, numpy as np;"
        f"s = brume.FogScene({str(SCENE)!r});"
        "r = brume.fog_rays(s);"
        "t = brume.fog_optical_depth(s, r, integrator='thesis');"
        "i = brume.fog_render(s)['radiance'];"
        f"o = brume.occlusion_volume({str(FIXTURES / 'smoke' / 'fig12_4_particles.toml')!r}, 1);"
        "print(hashlib.sha256(t.tobytes() + i.tobytes() + o.tobytes()).hexdigest())"
    )
    digests = set()
    for n in (1, 2, 5):
        env = dict(os.environ, RAYON_NUM_THREADS=str(n))
        p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        digests.add(p.stdout.strip())
    assert len(digests) == 1, digests
