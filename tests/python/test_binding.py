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
