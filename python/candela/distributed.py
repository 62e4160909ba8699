"""Renders, animations and sensor grids over a ``dask.distributed`` Client.

Any scheduler works: a ``LocalCluster`` on one machine, or a cluster of machines whose
workers have the ``candela`` package installed. Work is split into tasks that each
depend only on the scene, the settings and their own rows, frames or points:

* :func:`render_tiles` renders strips of rows of one picture and stitches them,
* :func:`render_frames` renders one picture per view of a camera path,
* :func:`trace_points` traces blocks of sensor points (irradiance or radiance).

Candela's sampling is deterministic per pixel and per point (every sample depends
only on the pixel or point index, its sample number and the seed), so the stitched
result is bit-identical to a single-process render with the same seed, whatever the
split, the number of workers or the order tasks finish in, and a task that failed or
whose worker died and was run again gives the same numbers.

The scene travels once per worker, not once per task: it is scattered to every worker
(``broadcast=True``) and each worker loads it (parses the MGF, builds the BVH) on first
use, then shares it between its tasks. Use :func:`share` to send a scene once for
several calls.
"""

from __future__ import annotations

import sys
import time
import uuid
from typing import Any, Callable, Sequence

import numpy as np

from . import Image, Scene, irradiance, picture_size, render, tile_rows, trace

__all__ = ["share", "render_tiles", "render_frames", "trace_points", "render_rows_task", "trace_block_task"]

Progress = bool | Callable[[int, int], None]


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise ImportError(
            "candela.distributed needs dask.distributed: pip install 'candela[distributed]'"
        ) from e
    return distributed


def share(client: Any, scene: Scene) -> Any:
    """Sends ``scene`` to every worker of ``client`` once; pass the returned future in
    place of the scene to the functions here (and to your own ``client.submit`` calls)
    so that several calls reuse it."""
    if not isinstance(scene, Scene):
        raise TypeError(f"share: expected a candela.Scene, got {type(scene).__name__}")
    return client.scatter(scene, broadcast=True, hash=False)


def _scene_future(client: Any, scene: Any) -> Any:
    distributed = _distributed()
    if isinstance(scene, distributed.Future):
        return scene
    if isinstance(scene, Scene):
        return share(client, scene)
    return share(client, Scene(scene))


def render_rows_task(scene: Scene, view: str, options: dict[str, Any], rows: tuple[int, int]) -> dict[str, Any]:
    """One task of :func:`render_tiles`: rows ``(start, end)`` of the picture, with the
    seconds the render took on the worker."""
    t0 = time.perf_counter()
    img = render(scene, view, rows=rows, **options)
    return {"image": img, "rows": tuple(rows), "seconds": time.perf_counter() - t0}


def trace_block_task(
    scene: Scene, points: np.ndarray, first: int, quantity: str, options: dict[str, Any]
) -> dict[str, Any]:
    """One task of :func:`trace_points`: points ``first .. first + len(points)``."""
    t0 = time.perf_counter()
    f = irradiance if quantity == "irradiance" else trace
    values = f(scene, points, first=first, **options)
    return {"values": values, "first": first, "seconds": time.perf_counter() - t0}


def _gather(client: Any, futures: list[Any], progress: Progress, what: str) -> list[Any]:
    """Results in submission order, reporting completions as they come."""
    distributed = _distributed()
    total = len(futures)
    if progress:
        done = 0
        for _ in distributed.as_completed(futures):
            done += 1
            if callable(progress):
                progress(done, total)
            else:
                print(f"candela.distributed: {done}/{total} {what}", file=sys.stderr, flush=True)
    return client.gather(futures)


def _render_options(
    x: int, y: int, spp: int, noise: float | None, seed: int, bounces: int, irradiance: bool
) -> dict[str, Any]:
    return dict(x=x, y=y, spp=spp, noise=noise, seed=seed, bounces=bounces, irradiance=irradiance)


def _submit_tiles(
    client: Any,
    scene_f: Any,
    view: str,
    options: dict[str, Any],
    tiles: int | None,
    retries: int,
    tag: str,
) -> list[Any]:
    w, h = picture_size(view, options["x"], options["y"])
    n = tiles if tiles is not None else min(h, 4 * max(1, len(client.scheduler_info().get("workers", {}))))
    if n < 1:
        raise ValueError(f"tiles {n}: expected at least 1")
    return [
        client.submit(
            render_rows_task,
            scene_f,
            view,
            options,
            tile_rows(i, n, h),
            key=f"candela-{tag}-tile-{i}-of-{n}",
            retries=retries,
            pure=False,
        )
        for i in range(1, n + 1)
    ]


def _stitch(parts: list[dict[str, Any]]) -> Image:
    parts = sorted(parts, key=lambda p: p["rows"][0])
    first: Image = parts[0]["image"]
    pixels = np.concatenate([p["image"].pixels for p in parts], axis=0)
    out = Image._from_parts(pixels, first.meta())
    out.samples = np.concatenate([p["image"].samples for p in parts], axis=0)
    out.variance = np.concatenate([p["image"].variance for p in parts], axis=0)
    out.tasks = [{"rows": p["rows"], "seconds": p["seconds"]} for p in parts]  # type: ignore[attr-defined]
    return out


def render_tiles(
    client: Any,
    scene: Any,
    view: str,
    *,
    x: int = 512,
    y: int = 512,
    spp: int = 16,
    noise: float | None = None,
    seed: int = 0,
    bounces: int = 8,
    irradiance: bool = False,
    tiles: int | None = None,
    retries: int = 2,
    progress: Progress = False,
) -> Image:
    """Renders one picture as ``tiles`` strips of rows (default: four per worker) on
    the workers of ``client`` and stitches them: the same pixels as
    ``candela.render(scene, view, ...)`` in one process. ``scene`` is a Scene, a path
    or a future from :func:`share`; a failed task is run again up to ``retries``
    times; ``progress`` prints (True) or calls ``progress(done, total)``.

    The result's ``tasks`` lists each strip's rows and the seconds it took on its
    worker."""
    scene_f = _scene_future(client, scene)
    options = _render_options(x, y, spp, noise, seed, bounces, irradiance)
    futures = _submit_tiles(client, scene_f, view, options, tiles, retries, uuid.uuid4().hex)
    return _stitch(_gather(client, futures, progress, "tiles"))


def render_frames(
    client: Any,
    scene: Any,
    views: Sequence[str],
    *,
    x: int = 512,
    y: int = 512,
    spp: int = 16,
    noise: float | None = None,
    seed: int = 0,
    bounces: int = 8,
    irradiance: bool = False,
    tiles_per_frame: int = 1,
    retries: int = 2,
    progress: Progress = False,
) -> list[Image]:
    """Renders one picture per view (the frames of a camera path), each split into
    ``tiles_per_frame`` strips, on the workers of ``client``; frame k equals
    ``candela.render(scene, views[k], ...)`` in one process."""
    if len(views) == 0:
        raise ValueError("render_frames: no views")
    scene_f = _scene_future(client, scene)
    options = _render_options(x, y, spp, noise, seed, bounces, irradiance)
    tag = uuid.uuid4().hex
    per_frame = [
        _submit_tiles(client, scene_f, v, options, tiles_per_frame, retries, f"{tag}-frame-{k}")
        for k, v in enumerate(views)
    ]
    flat = [f for fs in per_frame for f in fs]
    results = _gather(client, flat, progress, "tasks")
    frames, k = [], 0
    for fs in per_frame:
        frames.append(_stitch(results[k : k + len(fs)]))
        k += len(fs)
    return frames


def trace_points(
    client: Any,
    scene: Any,
    points: Any,
    *,
    quantity: str = "irradiance",
    block: int = 250,
    spp: int = 1024,
    seed: int = 0,
    bounces: int = 8,
    retries: int = 2,
    progress: Progress = False,
) -> np.ndarray:
    """Irradiance (or, with ``quantity="radiance"``, radiance) at sensor points
    ``(N, 6)`` ``x y z dx dy dz``, traced in blocks of ``block`` points on the workers
    of ``client``: float32 ``(N, 3)``, equal to ``candela.irradiance(scene, points)``
    (or ``candela.trace``) in one process."""
    if quantity not in ("irradiance", "radiance"):
        raise ValueError(f"quantity {quantity!r}: expected 'irradiance' or 'radiance'")
    a = np.asarray(points)
    if a.dtype != np.float64:
        raise TypeError(f"points: expected dtype float64, got {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 6:
        raise ValueError(f"points: expected shape (N, 6), got {a.shape}")
    if block < 1:
        raise ValueError(f"block {block}: expected at least 1")
    if len(a) == 0:
        return np.zeros((0, 3), np.float32)
    scene_f = _scene_future(client, scene)
    options = dict(spp=spp, seed=seed, bounces=bounces)
    tag = uuid.uuid4().hex
    futures = [
        client.submit(
            trace_block_task,
            scene_f,
            np.ascontiguousarray(a[s : s + block]),
            s,
            quantity,
            options,
            key=f"candela-{tag}-points-{s}",
            retries=retries,
            pure=False,
        )
        for s in range(0, len(a), block)
    ]
    results = _gather(client, futures, progress, "blocks")
    return np.concatenate([r["values"] for r in sorted(results, key=lambda r: r["first"])], axis=0)
