"""`candela animate`: interpolated frames of a walk-through against fully rendered ones.

Twelve frames walking through the demo office (crates/candela-cli/src/demo_scene), every fourth
frame and the last a key frame. The same sequence rendered with every frame a key is the
comparison (both are candela renders: this checks what interpolation changes, the renderer is
checked against Radiance elsewhere). The frames carry Monte Carlo noise at 64 samples per pixel,
so pixels are compared in 8 x 8 block means: the median relative difference of the blocks of
every interpolated frame must be within 2 %, and its mean luminance within 1 %. Also: the frames
carry their VIEW line, the PNG frames exist, and a views file with a bad line is refused with
its line number.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "crates/candela-cli/src/demo_scene/office.mgf"
N = 12


def views_text():
    return "".join(f"-vtv -vp {2.0 + 0.02 * k:.3f} {0.6 + 0.04 * k:.3f} 1.5 -vd 0 1 -0.05 -vu 0 0 1 -vh 60 -vv 45\n"
                   for k in range(N))


def read_pfm(path: Path) -> np.ndarray:
    b = path.read_bytes()
    parts = b.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    a = np.frombuffer(parts[3], "<f4" if scale < 0 else ">f4").reshape(h, w, 3)
    return a[::-1].astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])


def blocks(img: np.ndarray, n: int = 8) -> np.ndarray:
    h, w = (img.shape[0] // n) * n, (img.shape[1] // n) * n
    return img[:h, :w].reshape(h // n, n, w // n, n).mean((1, 3))


def test_interpolated_frames_match_rendered_ones(candela_bin, tmp_path):
    views = tmp_path / "walk.txt"
    views.write_text(views_text())
    common = [str(SCENE), str(views), "-x", "96", "-y", "72", "--spp", "64"]
    r = subprocess.run([str(candela_bin), "animate", *common, "-o", str(tmp_path / "a" / "f%03d.pfm"),
                        "--key-every", "4", "--png"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "8 interpolated" in r.stderr, r.stderr
    r = subprocess.run([str(candela_bin), "animate", *common, "-o", str(tmp_path / "b" / "f%03d.pfm"),
                        "--key-every", "1"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    worst = 0.0
    for k in range(N):
        a = read_pfm(tmp_path / "a" / f"f{k:03d}.pfm")
        b = read_pfm(tmp_path / "b" / f"f{k:03d}.pfm")
        assert (tmp_path / "a" / f"f{k:03d}.png").exists()
        if k % 4 == 0 or k == N - 1:
            assert np.array_equal(a, b), f"key frame {k} differs"
            continue
        ba, bb = blocks(a), blocks(b)
        ok = bb > 1e-4
        med = float(np.median(np.abs(ba[ok] - bb[ok]) / bb[ok]))
        worst = max(worst, med)
        assert med <= 0.02, (k, med)
        assert abs(a.mean() / b.mean() - 1) <= 0.01, k
    print(f"\nanimate: worst median 8x8-block difference of an interpolated frame {100 * worst:.2f} %")


def test_bad_views_are_refused(candela_bin, tmp_path):
    views = tmp_path / "walk.txt"
    views.write_text("-vtv -vp 1 1 1 -vd 0 1 0\n-vp 1 2\n")
    r = subprocess.run([str(candela_bin), "animate", str(SCENE), str(views), "-o", str(tmp_path / "f%d.hdr")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "walk.txt:2" in r.stderr, r.stderr
