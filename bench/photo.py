"""Helper of bench/photo.sh.

make DIR MP     seven JPEG exposures (sRGB camera, two stops apart, random shifts up to
                8 pixels, photon noise) of an MP-megapixel synthetic HDR scene, with
                DIR/list.txt ('file seconds'), DIR/shifts.txt and the true scene
                (DIR/truth.npy, float32, the reference frame).
opencv DIR      the same job as `candela merge --list DIR/list.txt -o OUT.hdr` with
                OpenCV: imread x7, AlignMTB, CalibrateDebevec, MergeDebevec, imwrite
                DIR/opencv.hdr. Timed inside this process (from the first imread to the
                written file: Python and OpenCV start-up are outside); prints one line
                `wall_s=... cpu_s=... threads=...`.
quality DIR A.hdr B.hdr
                log-luminance RMS error (scale-invariant) of both merged images against
                the truth, inside a border of 16 pixels (the alignment shifts), so both
                sides are seen to do the same work.
"""

import sys
import time
from pathlib import Path

import numpy as np

TIMES = [1 / 1000, 1 / 250, 1 / 60, 1 / 15, 1 / 4, 1.0, 4.0]


def make(d: Path, mp: float):
    from PIL import Image

    w = int(round((mp * 1e6 * 4 / 3) ** 0.5))
    h = int(round(w * 3 / 4))
    rng = np.random.default_rng(1)
    m = 16
    yy, xx = np.mgrid[0 : h + 2 * m, 0 : w + 2 * m].astype(np.float32)
    # Smooth light gradient over five decades, blocky texture, a bright window.
    light = np.exp(np.float32(11.5) * (xx / (w + 2 * m)) - np.float32(4.6))
    coarse = rng.uniform(0.2, 1.0, ((h + 2 * m) // 24 + 2, (w + 2 * m) // 24 + 2)).astype(np.float32)
    tex = np.repeat(np.repeat(coarse, 24, 0), 24, 1)[: h + 2 * m, : w + 2 * m]
    base = light * tex
    scene = np.stack([base * 0.9, base, base * 0.8], -1)
    del light, coarse, tex, base, yy, xx
    ref = len(TIMES) // 2
    np.save(d / "truth.npy", scene[m : m + h, m : m + w])
    lines = []
    for q, t in enumerate(TIMES):
        dx, dy = (0, 0) if q == ref else tuple(int(v) for v in rng.integers(-8, 9, 2))
        e = scene[m + dy : m + dy + h, m + dx : m + dx + w] * np.float32(t)
        e = np.minimum(e, 4.0) * np.float32(20000)
        e += np.sqrt(e) * rng.standard_normal(e.shape, dtype=np.float32)
        s = np.clip(e / np.float32(20000), 0, 1)
        v = np.where(s <= 0.0031308, 12.92 * s, 1.055 * np.power(s, 1 / 2.4) - 0.055)
        Image.fromarray(np.round(v * 255).astype(np.uint8)).save(d / f"e{q}.jpg", quality=92)
        lines.append(f"e{q}.jpg {t!r}")
    (d / "list.txt").write_text("\n".join(lines) + "\n")
    print(f"{len(TIMES)} exposures of {w} x {h} ({w * h / 1e6:.1f} MP)")


def opencv(d: Path):
    import cv2

    threads = cv2.getNumThreads()
    t0, c0 = time.perf_counter(), time.process_time()
    images = [cv2.imread(str(d / f"e{q}.jpg"), cv2.IMREAD_COLOR) for q in range(len(TIMES))]
    aligned = [np.empty_like(i) for i in images]
    cv2.createAlignMTB().process(images, aligned)
    t = np.array(TIMES, dtype=np.float32)
    response = cv2.createCalibrateDebevec().process(aligned, t)
    hdr = cv2.createMergeDebevec().process(aligned, t, response)
    cv2.imwrite(str(d / "opencv.hdr"), hdr)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(f"wall_s={wall:.4f} cpu_s={cpu:.4f} threads={threads}")


def quality(d: Path, paths):
    import cv2

    truth = np.load(d / "truth.npy")
    b = 16

    def lum(rgb):
        return 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]

    y = lum(truth)[b:-b, b:-b].astype(np.float64)
    for p in paths:
        img = cv2.imread(str(p), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_COLOR)[..., ::-1]
        a = lum(img.astype(np.float64))[b:-b, b:-b]
        ok = (a > 0) & np.isfinite(a) & (y > 0)
        diff = np.log(a[ok]) - np.log(y[ok])
        diff -= diff.mean()
        print(f"{Path(p).name}: log-lum RMS {np.sqrt(np.mean(diff * diff)):.4f} "
              f"({100 * (1 - ok.mean()):.2f} % of pixels zero or invalid)")


if __name__ == "__main__":
    if sys.argv[1] == "make":
        make(Path(sys.argv[2]), float(sys.argv[3]))
    elif sys.argv[1] == "opencv":
        opencv(Path(sys.argv[2]))
    else:
        quality(Path(sys.argv[2]), sys.argv[3:])
