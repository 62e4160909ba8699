"""Helper of bench/photo.sh.

make DIR MP     seven JPEG exposures (sRGB camera, two stops apart, random shifts up to
                8 pixels, photon noise) of an MP-megapixel synthetic HDR scene, with
                DIR/list.txt ('file seconds').
opencv DIR      the same job with OpenCV: imread x7, AlignMTB, CalibrateDebevec,
                MergeDebevec, imwrite .hdr.
"""

import sys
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
    lines = []
    for q, t in enumerate(TIMES):
        dx, dy = (0, 0) if q == len(TIMES) // 2 else tuple(rng.integers(-8, 9, 2))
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

    images = [cv2.imread(str(d / f"e{q}.jpg"), cv2.IMREAD_COLOR) for q in range(len(TIMES))]
    aligned = [np.empty_like(i) for i in images]
    cv2.createAlignMTB().process(images, aligned)
    t = np.array(TIMES, dtype=np.float32)
    response = cv2.createCalibrateDebevec().process(aligned, t)
    hdr = cv2.createMergeDebevec().process(aligned, t, response)
    cv2.imwrite(str(d / "opencv.hdr"), hdr)


if __name__ == "__main__":
    if sys.argv[1] == "make":
        make(Path(sys.argv[2]), float(sys.argv[3]))
    else:
        opencv(Path(sys.argv[2]))
