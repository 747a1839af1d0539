# Type information of the extension module `brume` (src/python/), installed with it by maturin.
# tests/python/test_binding.py checks that every name and parameter here matches the module.
from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Array = npt.ArrayLike
_F64 = npt.NDArray[np.float64]

__version__: str

class BrumeError(ValueError): ...

class FogScene:
    def __init__(self, path: _Path) -> None: ...
    @property
    def path(self) -> _Path: ...
    @property
    def width(self) -> Optional[int]: ...
    @property
    def height(self) -> Optional[int]: ...

class SmokeScene:
    def __init__(self, path: _Path) -> None: ...
    @property
    def path(self) -> _Path: ...
    @property
    def lights(self) -> int: ...

def wavelet_decompose(
    map: Union[_Array, _Path],
    basis: str,
    levels: int,
    boundary: str,
    *,
    margin: Optional[int] = None,
    tolerance: Optional[float] = None,
    ordering: str = "alternating",
    precision: str = "f64",
    layout: str = "brume",
) -> Any: ...
def wavelet_reconstruct(pyramid: Union[dict[str, Any], _Path]) -> np.ndarray: ...
def fogmap_julia(
    *,
    c: Optional[tuple[float, float]] = None,
    window: Optional[Sequence[float]] = None,
    size: Optional[tuple[int, int]] = None,
    iterations: Optional[int] = None,
    bailout: Optional[float] = None,
    gamma: Optional[float] = None,
    frames: Optional[int] = None,
    c_to: Optional[tuple[float, float]] = None,
) -> Union[_F64, list[_F64]]: ...
def fog_rays(scene: Union[FogScene, _Path]) -> _F64: ...
def fog_optical_depth(
    scene: Union[FogScene, _Path],
    rays: _Array,
    integrator: str = "exact",
    *,
    step: Optional[float] = None,
    vertical: Optional[str] = None,
    d_ref: Optional[float] = None,
    mu: Optional[float] = None,
    slab: Optional[float] = None,
    stop_transmittance: Optional[float] = None,
    patch_n: Optional[int] = None,
    patch_table: Optional[_Path] = None,
    d_eps: Optional[float] = None,
    shard: Optional[tuple[int, int]] = None,
) -> Union[_F64, dict[str, Any]]: ...
def fog_render(
    scene: Union[FogScene, _Path],
    rays: Optional[_Array] = None,
    integrator: str = "exact",
    *,
    sun: Optional[str] = None,
    sun_nodes: int = 8,
    step: Optional[float] = None,
    vertical: Optional[str] = None,
    d_ref: Optional[float] = None,
    mu: Optional[float] = None,
    slab: Optional[float] = None,
    stop_transmittance: Optional[float] = None,
    patch_n: Optional[int] = None,
    patch_table: Optional[_Path] = None,
    d_eps: Optional[float] = None,
    shard: Optional[tuple[int, int]] = None,
) -> dict[str, Any]: ...
def optical_depths(
    scene: Union[SmokeScene, _Path],
    points: _Array,
    light: int,
    method: str,
    *,
    layout: str = "xyz",
    shard: Optional[tuple[int, int]] = None,
) -> Union[_F64, dict[str, Any]]: ...
def occlusion_volume(
    scene: Union[SmokeScene, _Path],
    light: int = 0,
    method: str = "opv",
    *,
    pingpong: bool = False,
    layout: str = "xyz",
) -> _F64: ...
def render(
    scene: Union[SmokeScene, _Path],
    method: str = "stated",
    *,
    spp: int = 1,
    layout: str = "xyz",
    shard: Optional[tuple[int, int]] = None,
) -> dict[str, Any]: ...
def compare(
    a: Union[_Array, dict[str, _Array], _Path],
    b: Union[_Array, dict[str, _Array], _Path],
    *,
    abs: float = 0.0,
    rel: float = 0.0,
    budget: Union[_Array, dict[str, _Array], _Path, None] = None,
    ulps: Optional[int] = None,
    peak: Optional[float] = None,
    channels: Optional[Sequence[str]] = None,
    fail_percent: Optional[float] = None,
    fail_count: Optional[int] = None,
    hard_fail: Optional[float] = None,
    warn_abs: Optional[float] = None,
    warn_rel: Optional[float] = None,
    warn_percent: Optional[float] = None,
    hard_warn: Optional[float] = None,
) -> dict[str, Any]: ...
def budget(
    scene: Union[FogScene, SmokeScene, _Path],
    *,
    safety: float = 2.0,
    light: int = 0,
    quantity: str = "opv",
) -> dict[str, Any]: ...
def read_field(path: _Path) -> Union[_F64, dict[str, _F64]]: ...
def merge(parts: Sequence[dict[str, Any]]) -> Union[_F64, dict[str, _F64]]: ...
