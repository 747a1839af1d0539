"""Shards over a dask.distributed LocalCluster (the example tests/python/dask_shards.py and the
README's Scale-out example): every merged result against one unsharded call in this process, the
reference, bit for bit; the merge's refusals of missing, duplicate and mismatched parts."""

import re

import numpy as np
import pytest

import brume
from conftest import FIXTURES, ROOT

distributed = pytest.importorskip("dask.distributed")
import dask_shards  # noqa: E402  (tests/python is on the path: conftest's folder)

SCENE16 = FIXTURES / "fog" / "scene16.toml"

SMOKE = """
[volume]
min = [-1, -1, -1]
max = [1, 1, 1]
extinction_resolution = [12, 10, 8]
occlusion_resolution = [6, 5, 4]
[[rbf]]
center = [0.1, 0, 0]
density = 3.0
inverse_width = 3.0
[[light]]
position = [0.05, 0.6, 0.1]
intensity = 1
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
up = [0, 1, 0]
fov = 40
resolution = [7, 5]
"""


@pytest.fixture(scope="module")
def client():
    # threads in this process (processes=False): the workers share the built extension module
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        with distributed.Client(cluster) as c:
            yield c


def same(a, b):
    """Bit-identical: the same keys, shapes, dtypes and bytes."""
    if isinstance(a, dict):
        assert sorted(a) == sorted(b)
        for k in a:
            same(a[k], b[k])
    else:
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()


def test_fog_render_and_optical_depths_on_a_local_cluster(client):
    one = brume.fog_render(SCENE16)
    # 32 rows: uneven shards, and more shards than rows
    for n in (3, 40):
        same(dask_shards.render_fog(client, SCENE16, n), one)
    one = brume.fog_render(SCENE16, integrator="thesis", sun=None)
    same(dask_shards.render_fog(client, SCENE16, 4, integrator="thesis"), one)
    rays = brume.fog_rays(SCENE16)[::97]
    one = brume.fog_optical_depth(SCENE16, rays)
    for n in (2, 25):
        same(dask_shards.fog_optical_depths(client, SCENE16, rays, n), one)
    one = brume.fog_render(SCENE16, rays)
    same(dask_shards.map_shards(client, brume.fog_render, 3, str(SCENE16), rays), one)


def test_smoke_render_and_optical_depths_on_a_local_cluster(client, tmp_path):
    scene = tmp_path / "smoke.toml"
    scene.write_text(SMOKE)
    for method in ("stated", "exact"):
        one = brume.render(scene, method)
        same(dask_shards.render_smoke(client, scene, 3, method=method), one)
    pts = np.array([[0.1 * i - 0.3, 0.05 * i, -0.1 * i] for i in range(6)])
    for method in ("exact", "opv"):
        one = brume.optical_depths(scene, pts, 0, method)
        same(dask_shards.smoke_optical_depths(client, scene, pts, 0, method, 4), one)


def test_merge_refuses_missing_duplicate_and_mismatched_parts():
    parts = [brume.fog_optical_depth(SCENE16, brume.fog_rays(SCENE16)[:9], shard=(i, 3)) for i in range(3)]
    assert parts[0]["shard"]["shard"] == {"index": 0, "count": 3}
    same(brume.merge(parts[::-1]), brume.fog_optical_depth(SCENE16, brume.fog_rays(SCENE16)[:9]))
    with pytest.raises(brume.BrumeError, match=r"1 of the 3 shards .* missing: shard 1/3"):
        brume.merge([parts[0], parts[2]])
    with pytest.raises(brume.BrumeError, match=r"parts\[2\]: shard 1/3 given twice \(also parts\[1\]\)"):
        brume.merge([parts[0], parts[1], parts[1], parts[2]])
    other = brume.fog_optical_depth(SCENE16, brume.fog_rays(SCENE16)[:9], "thesis", shard=(1, 3))
    with pytest.raises(brume.BrumeError, match=r"parts\[1\]: key `keys.option.integrator`"):
        brume.merge([parts[0], other, parts[2]])
    with pytest.raises(brume.BrumeError, match="shard"):
        brume.fog_render(SCENE16, shard=(2, 2))
    with pytest.raises(brume.BrumeError, match="no key `shard`"):
        brume.merge([{"optical_depth": np.zeros(3)}])


def test_readme_scale_out_example_runs_on_a_local_cluster(monkeypatch):
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Scale-out\n", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(ROOT)
    ns = {}
    exec(compile(blocks[0], "README.md", "exec"), ns)
    same(ns["image"], brume.fog_render(SCENE16))
