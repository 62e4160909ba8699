#!/usr/bin/env bash
# The Python package against its referees, same data, same run; prints ratios:
#  1. candela.read of a 4096 x 2048 RGBE picture vs imagecodecs.rgbe_decode of the
#     same file (target >= 2x),
#  2. candela.spectra_to_xyz vs colour-science's vectorised msds_to_XYZ (integration,
#     both on the same 1 nm reflectances and illuminant, no interpolation) (target >= 10x),
#  3. candela.distributed.render_tiles with 2 Dask workers vs 1 on a render of about
#     BENCH_RENDER_SECONDS (default 60) of single-core work (target >= 1.8x on 2
#     cores), with the scheduler overhead per task.
# Each worker renders on one core (RAYON_NUM_THREADS=1), so 1 vs 2 workers is 1 vs 2
# cores. Needs the package in .venv (./test.sh builds it, or pip install ./python).
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/common.sh
bench_env
"$PY" -c 'import candela, distributed, imagecodecs, colour' 2>/dev/null || {
    echo "bench/python.sh: the candela package is not in .venv: run ./test.sh or .venv/bin/pip install ./python" >&2
    exit 1
}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
export BENCH_WORK=$WORK BENCH_SCENE=$CONF/render_scenes/cornell.mgf
cat > "$WORK/bench_python.py" <<'PY'
import os, time, warnings
import numpy as np

warnings.filterwarnings("ignore")
import colour
import imagecodecs
import candela


def best(f, n=5):
    t = float("inf")
    for _ in range(n):
        s = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - s)
    return t


def main():
    work = os.environ["BENCH_WORK"]

    # 1. RGBE decoding: a 4096 x 2048 picture (gradients plus a noisy half), RLE-encoded.
    w, h = 4096, 2048
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.stack([(x / w) * 10, (y / h) * 5, np.full_like(x, 0.5)], -1)
    img[h // 2:] *= rng.uniform(0.5, 2, (h // 2, w, 1)).astype(np.float32)
    path = os.path.join(work, "bench.hdr")
    candela.write(path, np.ascontiguousarray(img))
    data = open(path, "rb").read()
    t_ours = best(lambda: candela.read(path))
    t_ic = best(lambda: imagecodecs.rgbe_decode(open(path, "rb").read()))
    print(f"read 4096x2048 RGBE from the file: candela.read {t_ours * 1e3:.1f} ms, "
          f"imagecodecs.rgbe_decode(file bytes) {t_ic * 1e3:.1f} ms: ratio {t_ic / t_ours:.2f}x (target >= 2)")
    t_ours = best(lambda: candela.decode(data))
    t_ic = best(lambda: imagecodecs.rgbe_decode(data))
    print(f"decode the same bytes in memory: candela.decode {t_ours * 1e3:.1f} ms, "
          f"imagecodecs.rgbe_decode {t_ic * 1e3:.1f} ms: ratio {t_ic / t_ours:.2f}x")

    # 2. Spectra to XYZ: 200 000 reflectances on the 1 nm CMF grid under D65.
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    wl = cmfs.wavelengths.astype(float)
    refl = rng.uniform(0, 1, (200_000, wl.size))
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(cmfs.shape)
    ill = (wl, d65.values.astype(float))
    msds = colour.MultiSpectralDistributions(refl.T, wl)
    t_ours = best(lambda: candela.spectra_to_xyz(refl, wl, illuminant=ill), 3)
    t_col = best(lambda: colour.msds_to_XYZ(msds, cmfs, d65, method="Integration", shape=cmfs.shape), 3)
    ours = candela.spectra_to_xyz(refl, wl, illuminant=ill)
    ref = colour.msds_to_XYZ(msds, cmfs, d65, method="Integration", shape=cmfs.shape) / 100
    err = np.max(np.abs(ours - ref) / np.maximum(np.abs(ref), 1e-9))
    print(f"spectra to XYZ, 200000 x 471: candela {t_ours * 1e3:.1f} ms, colour msds_to_XYZ {t_col * 1e3:.1f} ms: "
          f"ratio {t_col / t_ours:.1f}x (target >= 10; max rel difference {err:.1e})")

    # 3. 2 Dask workers vs 1.
    import distributed
    import candela.distributed as cd

    scene = candela.Scene(os.environ["BENCH_SCENE"])
    view = "-vtv -vp 1 0.05 1 -vd 0 1 0 -vu 0 0 1 -vh 70 -vv 70"
    target = float(os.environ.get("BENCH_RENDER_SECONDS", "60"))
    os.environ["RAYON_NUM_THREADS"] = "1"  # inherited by the worker processes
    probe_spp = 4
    t = time.perf_counter()
    candela.render(scene, view, x=400, y=400, spp=probe_spp)
    # The probe ran on every core; a worker renders on one.
    per_spp = (time.perf_counter() - t) / probe_spp * (os.cpu_count() or 1)
    spp = max(probe_spp, int(target / per_spp))
    results = {}
    for n in (1, 2):
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                           dashboard_address=None, env={"RAYON_NUM_THREADS": "1"})
        client = distributed.Client(cluster)
        shared = cd.share(client, scene)
        cd.render_tiles(client, shared, view, x=64, y=64, spp=1, tiles=2 * n)  # warm: scene loaded on workers
        t = time.perf_counter()
        pic = cd.render_tiles(client, shared, view, x=400, y=400, spp=spp, tiles=16)
        wall = time.perf_counter() - t
        busy = sum(task["seconds"] for task in pic.tasks)
        results[n] = (wall, busy, len(pic.tasks), pic.pixels)
        client.close()
        cluster.close()
    (w1, b1, k1, p1), (w2, b2, k2, p2) = results[1], results[2]
    same = np.array_equal(p1.view(np.uint32), p2.view(np.uint32))
    print(f"render 400x400 at {spp} spp ({b1:.0f} s of work): 1 worker {w1:.1f} s, 2 workers {w2:.1f} s: "
          f"ratio {w1 / w2:.2f}x (target >= 1.8); pictures identical: {same}")
    print(f"scheduler overhead per task: 1 worker {(w1 - b1) / k1 * 1e3:.1f} ms, "
          f"2 workers {(2 * w2 - b2) / k2 * 1e3:.1f} ms (wall x workers - task time, per task)")


if __name__ == "__main__":  # Dask starts workers by re-importing this file
    main()
PY
"$PY" "$WORK/bench_python.py"
