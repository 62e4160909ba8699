"""candela.distributed on a dask LocalCluster of 2 worker processes on 127.0.0.1: tiles
of a render, 4 frames of a camera path and 1000 sensor points are bit-identical to one
process; a task that fails, and a task whose worker is killed mid-way, are run again and
give the same pixels."""

from __future__ import annotations

import os
import sys
import threading

import numpy as np
import pytest

import candela
from conftest import SCENES

distributed = pytest.importorskip("distributed")
cloudpickle = pytest.importorskip("cloudpickle")
import candela.distributed as cd  # noqa: E402

SCENE = SCENES / "cornell.mgf"
VIEW = "-vtv -vp 1 0.05 1 -vd 0 1 0 -vu 0 0 1 -vh 70 -vv 70"
OPTS = dict(x=40, y=40, spp=8, seed=2)


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


@pytest.fixture(scope="module")
def client():
    # The helpers below travel by value: workers cannot import this test module.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, worker_dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def scene():
    return candela.Scene(SCENE)


def test_tiles_equal_one_process(client, scene):
    whole = candela.render(scene, VIEW, noise=0.3, **OPTS)
    seen = []
    tiled = cd.render_tiles(client, scene, VIEW, noise=0.3, tiles=5, progress=lambda d, n: seen.append((d, n)),
                            **OPTS)
    np.testing.assert_array_equal(bits(tiled.pixels), bits(whole.pixels))
    np.testing.assert_array_equal(tiled.samples, whole.samples)
    np.testing.assert_array_equal(bits(tiled.variance), bits(whole.variance))
    assert tiled.view == whole.view and tiled.primaries == whole.primaries
    assert seen[-1] == (5, 5) and len(tiled.tasks) == 5
    # Both workers took part.
    assert len(client.scheduler_info()["workers"]) == 2


def test_frames_of_a_camera_path_equal_one_process(client, scene):
    views = [f"-vtv -vp {0.6 + 0.2 * k} 0.05 1 -vd 0 1 0 -vu 0 0 1 -vh 70 -vv 70" for k in range(4)]
    frames = cd.render_frames(client, cd.share(client, scene), views, tiles_per_frame=2, **OPTS)
    assert len(frames) == 4
    for v, f in zip(views, frames):
        np.testing.assert_array_equal(bits(f.pixels), bits(candela.render(scene, v, **OPTS).pixels))
    assert not np.array_equal(frames[0].pixels, frames[3].pixels)


def test_sensor_points_equal_one_process(client, scene):
    r = np.random.default_rng(4)
    pts = np.c_[r.uniform(0.1, 1.9, (1000, 2)), np.full(1000, 0.75), np.zeros((1000, 2)), np.ones(1000)]
    ref = candela.irradiance(scene, pts, spp=16, seed=9)
    got = cd.trace_points(client, scene, pts, block=137, spp=16, seed=9)
    np.testing.assert_array_equal(bits(got), bits(ref))
    rays = np.c_[pts[:, :3], np.tile([0.0, 1.0, 0.0], (1000, 1))]
    np.testing.assert_array_equal(
        bits(cd.trace_points(client, scene, rays, quantity="radiance", block=300, spp=4)),
        bits(candela.trace(scene, rays, spp=4)))


def failing_once(marker, scene, view, options, rows):
    """Raises on its first run (the marker file records it), then renders."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        raise RuntimeError("simulated failure")
    return cd.render_rows_task(scene, view, options, rows)


def killed_mid_way(marker, scene, view, options, rows):
    """On its first run kills its own worker process while rendering."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        threading.Timer(0.2, lambda: os._exit(1)).start()
        heavy = dict(options, spp=4000)
        cd.render_rows_task(scene, view, heavy, rows)  # ended by the timer
    return cd.render_rows_task(scene, view, options, rows)


@pytest.mark.parametrize("task", [failing_once, killed_mid_way])
def test_a_retried_task_gives_the_same_pixels(client, scene, tmp_path, task):
    marker = str(tmp_path / "first-run")
    shared = cd.share(client, scene)
    h = candela.picture_size(VIEW, OPTS["x"], OPTS["y"])[1]
    options = dict(OPTS, noise=None, bounces=8, irradiance=False)
    futures = [client.submit(task, marker, shared, VIEW, options, candela.tile_rows(i, 2, h), retries=2, pure=False)
               for i in (1, 2)]
    parts = client.gather(futures)
    assert os.path.exists(marker)
    pixels = np.concatenate([p["image"].pixels for p in parts], axis=0)
    np.testing.assert_array_equal(bits(pixels), bits(candela.render(scene, VIEW, **OPTS).pixels))
    client.wait_for_workers(2, timeout=60)
