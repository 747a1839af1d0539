"""brume's shards mapped over a Dask cluster: each task computes one shard (`shard=(i, n)`),
the client gathers the parts and `brume.merge` reassembles them into exactly what one call
returns (bit for bit).

    python tests/python/dask_shards.py SCENE.toml [N]     # a local cluster, N shards (default 8)

Against a real cluster, pass its scheduler's address to `Client(...)` instead of a LocalCluster;
every worker needs brume installed and the scene's files at the same path.
"""

import sys

import brume
from dask.distributed import Client, LocalCluster


def map_shards(client, fn, n, *args, **kwargs):
    """`fn(*args, shard=(i, n), **kwargs)` for i in 0..n on the cluster, merged on the client."""
    # pure=False: a fresh task key for every call (a scene file may change between two calls
    # with the same arguments), so a result is never served from an earlier call's task
    futures = [client.submit(fn, *args, shard=(i, n), pure=False, **kwargs) for i in range(n)]
    return brume.merge(client.gather(futures))


def render_fog(client, scene, n, **options):
    """A fog render (`brume.fog_render`) in n shards of image rows."""
    return map_shards(client, brume.fog_render, n, str(scene), **options)


def render_smoke(client, scene, n, **options):
    """A smoke render (`brume.render`) in n shards of image rows."""
    return map_shards(client, brume.render, n, str(scene), **options)


def fog_optical_depths(client, scene, rays, n, **options):
    """Optical depths of K rays (`brume.fog_optical_depth`) in n shards of ray ranges."""
    return map_shards(client, brume.fog_optical_depth, n, str(scene), rays, **options)


def smoke_optical_depths(client, scene, points, light, method, n, **options):
    """Optical depths of K points (`brume.optical_depths`) in n shards of point ranges."""
    return map_shards(client, brume.optical_depths, n, str(scene), points, light, method, **options)


if __name__ == "__main__":
    scene = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            image = render_fog(client, scene, n)
    print({k: v.shape for k, v in image.items()})
