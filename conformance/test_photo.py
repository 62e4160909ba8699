"""HDR photography against OpenCV (opencv-python-headless): bracket merge, response
recovery and exposure alignment on the same simulated brackets.

Brackets are made here with numpy, independently of candela's own simulator: a
procedural HDR scene (sky, sun, shadowed interior with a black cavity, irregular
coloured patches; about six orders of magnitude) photographed through a known response
with photon noise (20000 e- full well), read noise (4 e-) and 8-bit quantisation, saved
as PNG (one class as JPEG, quality 95) with a `file seconds` list. The error measure is
the scale-invariant log-luminance RMS error against the true scene over every pixel: the
RMS of ln Y - ln Y_true after removing its mean (a self-calibrated merge has no absolute
scale; OpenCV's neither).

Camera classes: gamma 2.2; sRGB; a film-like S-curve (gamma 2.2, then a tanh shoulder
and toe of contrast 2.5) and a strong one (contrast 4); different curves per channel
(gamma 1.8, sRGB, gamma 2.6); sRGB through JPEG. Spacings: two stops (eight exposures,
1/4000 s to 4 s) and one stop (fifteen, 1/4096 s to 4 s), both covering the scene; for
the S-curves also seven exposures two stops apart ending at 1 s, where the shadows are
underexposed.

Checks:
* ``candela merge`` with its default response recovery has an error no larger than the
  best of OpenCV's CalibrateDebevec+MergeDebevec (70 samples and lambda 10, the
  defaults, or 300 samples and lambda 3) and
  CalibrateRobertson+MergeRobertson (30 iterations/0.01, 100/1e-4) on every class and
  spacing;
* over the whole matrix, candela's error is on (geometric) average at most 0.8 of
  OpenCV's best, and every case of the matrix was measured;
* with random shifts of up to 30 pixels, candela's alignment (median threshold
  bitmaps) is at least as exact as OpenCV's AlignMTB, and the aligned merge is
  better than OpenCV's AlignMTB + Debevec pipeline.
The measured numbers are printed (``-s``) and collected in the summary table.
"""

from __future__ import annotations

import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")
PIL_Image = pytest.importorskip("PIL.Image")

W, H = 320, 240
TIMES = [1 / 4000, 1 / 1000, 1 / 250, 1 / 60, 1 / 15, 1 / 4, 1.0, 4.0]
SPACINGS = {
    "2-stop": TIMES,
    "1-stop": [2.0**k / 4096 for k in range(15)],
    "2-stop-to-1s": TIMES[:-1],
}
RESULTS: list[str] = []
# (class, spacing) -> (candela error, OpenCV's best error)
MATRIX: dict[tuple[str, str], tuple[float, float]] = {}


def srgb_oetf(s):
    return np.where(s <= 0.0031308, 12.92 * s, 1.055 * np.power(np.maximum(s, 0), 1 / 2.4) - 0.055)


def curve(name):
    if name == "gamma2.2":
        return lambda s: np.power(s, 1 / 2.2)
    if name == "srgb":
        return srgb_oetf
    if name in ("s-curve", "s-curve-strong"):
        c = 2.5 if name == "s-curve" else 4.0
        t = lambda v: np.tanh(c * (v - 0.5))  # noqa: E731
        return lambda s: (t(np.power(s, 1 / 2.2)) - t(0.0)) / (t(1.0) - t(0.0))
    if name == "gamma1.8":
        return lambda s: np.power(s, 1 / 1.8)
    if name == "gamma2.6":
        return lambda s: np.power(s, 1 / 2.6)
    raise ValueError(name)


def value_noise(u, v, seed):
    """Smooth non-periodic noise in [0, 1] (bilinear interpolation of a random lattice)."""
    lattice = np.random.default_rng(seed).random((512, 512))  # fixed: same scene in every frame
    u, v = np.clip(u, 0, 510), np.clip(v, 0, 510)
    i, j = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = u - i, v - j
    a = lattice[j, i] * (1 - fu) + lattice[j, i + 1] * fu
    b = lattice[j + 1, i] * (1 - fu) + lattice[j + 1, i + 1] * fu
    return a * (1 - fv) + b * fv


def scene(u, v):
    """Scene irradiance (H, W, 3) at pixel coordinates u, v (arrays, margins allowed)."""
    x, y = u / W, v / H
    out = np.zeros(u.shape + (3,))
    # Ground: patches of random colour under a vertical light gradient with texture.
    albedos = np.array([[0.6, 0.2, 0.15], [0.2, 0.5, 0.2], [0.15, 0.2, 0.6],
                        [0.7, 0.7, 0.65], [0.05, 0.05, 0.05], [0.4, 0.3, 0.2]])
    cell = (value_noise(np.floor(x * 8 + 8) * 1.37 + 0.5, np.floor(y * 6 + 6) * 2.11 + 0.5, 5) * 6).astype(int)
    light = 12 * (0.6 + 2 * (1 - y) + 0.3 * (value_noise((u + 64) / 9, (v + 64) / 9, 6) - 0.5) * 2)
    out[:] = albedos[np.clip(cell, 0, 5)] * light[..., None]
    sky = y < 0.4
    cloud = value_noise((u + 64) / 40, (v + 64) / 25, 7)
    k = 20 + 60 * y + 30 * cloud
    out[sky] = (np.stack([0.55 * k, 0.75 * k, k], -1))[sky]
    interior = (x > 0.12) & (x < 0.32) & (y > 0.55)
    t = 0.6 + 0.8 * value_noise((u + 64) / 6, (v + 64) / 6, 8)
    out[interior] = (np.stack([0.012 * t, 0.010 * t, 0.008 * t], -1))[interior]
    cavity = (x > 0.16) & (x < 0.22) & (y > 0.75)
    out[cavity] = 0.0004
    sun = np.hypot(x - 0.78, (y - 0.16) * H / W) < 0.025
    out[sun] = [3000, 2800, 2400]
    return out


def photograph(curves, seed, shifts, rng, times=TIMES):
    """8-bit frames (list of (H, W, 3) uint8 RGB) and the truth at reference coordinates."""
    yy, xx = np.mgrid[0:H, 0:W].astype(float) + 0.5
    truth = scene(xx, yy)
    frames = []
    for q, t in enumerate(times):
        dx, dy = shifts[q]
        e = scene(xx + dx, yy + dy)
        electrons = np.minimum(e * t, 4.0) * 20000
        noisy = electrons + np.sqrt(electrons) * rng.standard_normal(e.shape) + 4 * rng.standard_normal(e.shape)
        s = np.clip(noisy / 20000, 0, 1)
        m = np.stack([curves[c](s[..., c]) for c in range(3)], -1)
        frames.append(np.round(m * 255).astype(np.uint8))
    return frames, truth


def save_set(d: Path, frames, ext, times=TIMES):
    lines = []
    for q, f in enumerate(frames):
        name = f"f{q}.{ext}"
        img = PIL_Image.fromarray(f)
        if ext == "jpg":
            img.save(d / name, quality=95)
        else:
            img.save(d / name)
        lines.append(f"{name} {times[q]!r}")
    (d / "list.txt").write_text("\n".join(lines) + "\n")
    return d / "list.txt", [d / f"f{q}.{ext}" for q in range(len(frames))]


def parse_pfm(data: bytes) -> np.ndarray:
    parts = data.split(b"\n", 3)
    kind, dims, scale = parts[0].strip(), parts[1].split(), float(parts[2])
    w, h = int(dims[0]), int(dims[1])
    ch = 3 if kind == b"PF" else 1
    arr = np.frombuffer(parts[3][: w * h * ch * 4], dtype="<f4" if scale < 0 else ">f4")
    return arr.reshape(h, w, ch)[::-1].astype(np.float64)


def lum(rgb):
    return 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]


def log_rms(img, truth, mask=None):
    a, b = lum(img), lum(truth)
    ok = (b > 0) & np.isfinite(a)
    if mask is not None:
        ok &= mask
    d = np.log(np.maximum(a[ok], 1e-12)) - np.log(b[ok])
    d -= d.mean()
    return float(np.sqrt(np.mean(d * d)))


def run(candela_bin, *args):
    p = subprocess.run([str(candela_bin), *map(str, args)], capture_output=True, text=True, timeout=120)
    assert "panicked" not in p.stderr, p.stderr
    assert p.returncode == 0, p.stderr
    return p


def candela_merge(candela_bin, d: Path, list_path: Path, *flags):
    out = d / "ours.hdr"
    run(candela_bin, "merge", "--list", list_path, "-o", out, *flags)
    run(candela_bin, "convert", out, d / "ours.pfm")
    header = out.read_bytes().split(b"\n\n", 1)[0].decode("latin-1")
    shifts = {}
    for line in header.splitlines():
        if line.startswith("EXPOSURE_INPUT="):
            w = line.split()
            shifts[Path(w[1]).name] = (int(w[-2]), int(w[-1]))
    return parse_pfm((d / "ours.pfm").read_bytes()), shifts


def opencv_load(paths):
    return [cv2.imread(str(p), cv2.IMREAD_COLOR) for p in paths]


# OpenCV's calibrations with reasonable settings: (samples, lambda, random) for
# CalibrateDebevec (the default is 70, 10, False), (max_iter, threshold) for
# CalibrateRobertson (the default is 30, 0.01).
DEBEVEC_SETTINGS = [(70, 10.0, False), (300, 3.0, False)]
ROBERTSON_SETTINGS = [(30, 0.01), (100, 1e-4)]


def opencv_merges(images, times=TIMES):
    """OpenCV's merges, by name, with each calibration setting."""
    t = np.array(times, dtype=np.float32)
    out = {}
    for samples, lam, rnd in DEBEVEC_SETTINGS:
        rd = cv2.createCalibrateDebevec(samples, lam, rnd).process(images, t)
        img = cv2.createMergeDebevec().process(images, t, rd)[..., ::-1]
        out[f"Debevec({samples},{lam:g})"] = img
    for iters, threshold in ROBERTSON_SETTINGS:
        rr = cv2.createCalibrateRobertson(iters, threshold).process(images, t)
        img = cv2.createMergeRobertson().process(images, t, rr)[..., ::-1]
        out[f"Robertson({iters},{threshold:g})"] = img
    return out


CLASSES = {
    "gamma2.2": (["gamma2.2"] * 3, "png"),
    "srgb": (["srgb"] * 3, "png"),
    "s-curve": (["s-curve"] * 3, "png"),
    "s-curve-strong": (["s-curve-strong"] * 3, "png"),
    "per-channel": (["gamma1.8", "srgb", "gamma2.6"], "png"),
    "srgb-jpeg": (["srgb"] * 3, "jpg"),
}
CASES = [(c, sp) for c in CLASSES for sp in ("2-stop", "1-stop")] + [
    ("s-curve", "2-stop-to-1s"),
    ("s-curve-strong", "2-stop-to-1s"),
]


@pytest.mark.parametrize("case,spacing", CASES)
def test_merge_beats_opencv(candela_bin, tmp_path, case, spacing):
    names, ext = CLASSES[case]
    times = SPACINGS[spacing]
    rng = np.random.default_rng(zlib.crc32(f"{case}/{spacing}".encode()))
    frames, truth = photograph([curve(n) for n in names], 1, [(0, 0)] * len(times), rng, times)
    list_path, paths = save_set(tmp_path, frames, ext, times)
    ours, _ = candela_merge(candela_bin, tmp_path, list_path, "--no-align")
    errors = {"candela": log_rms(ours, truth)}
    for name, img in opencv_merges(opencv_load(paths), times).items():
        errors[name] = log_rms(img.astype(np.float64), truth)
    best = min((v, k) for k, v in errors.items() if k != "candela")
    MATRIX[(case, spacing)] = (errors["candela"], best[0])
    line = (f"{case:15} {spacing:12} log-lum RMS: candela {errors['candela']:.4f}, "
            f"best OpenCV {best[0]:.4f} ({best[1]}); "
            + ", ".join(f"{k} {v:.4f}" for k, v in errors.items() if k != "candela"))
    RESULTS.append(line)
    print(line)
    assert errors["candela"] <= best[0], line


def test_alignment_at_least_as_exact_as_opencv(candela_bin, tmp_path):
    rng = np.random.default_rng(2024)
    shifts = [tuple(int(v) for v in rng.integers(-30, 31, 2)) for _ in TIMES]
    pivot = len(TIMES) // 2
    shifts[pivot] = (0, 0)
    frames, truth = photograph([curve("srgb")] * 3, 2, shifts, rng)
    list_path, paths = save_set(tmp_path, frames, "png")
    ours, found = candela_merge(candela_bin, tmp_path, list_path)
    our_err = [float(np.hypot(*np.subtract(found[p.name], s))) for p, s in zip(paths, shifts)]

    images = opencv_load(paths)
    mtb = cv2.createAlignMTB()
    grey = [cv2.cvtColor(i, cv2.COLOR_BGR2GRAY) for i in images]
    cv_err = []
    for q, s in enumerate(shifts):
        sh = mtb.calculateShift(grey[pivot], grey[q])
        # Either sign convention, whichever is closer (in OpenCV's favour).
        e = min(np.hypot(sh[0] - s[0], sh[1] - s[1]), np.hypot(sh[0] + s[0], sh[1] + s[1]))
        cv_err.append(float(e))
    aligned = [np.empty_like(i) for i in images]
    mtb.process(images, aligned)
    t = np.array(TIMES, dtype=np.float32)
    rd = cv2.createCalibrateDebevec().process(aligned, t)
    cv_img = cv2.createMergeDebevec().process(aligned, t, rd)[..., ::-1].astype(np.float64)
    inner = np.zeros((H, W), bool)
    inner[32:-32, 32:-32] = True
    e_ours, e_cv = log_rms(ours, truth, inner), log_rms(cv_img, truth, inner)
    line = (f"alignment (shifts up to 30 px): worst error candela {max(our_err):.2f} px, "
            f"OpenCV AlignMTB {max(cv_err):.2f} px; aligned merge log-lum RMS candela {e_ours:.4f}, "
            f"OpenCV AlignMTB+Debevec {e_cv:.4f}")
    RESULTS.append(line)
    print(line)
    assert max(our_err) <= max(cv_err), line
    assert max(our_err) <= 1.0, line
    assert e_ours < e_cv, line


def test_zz_summary():
    """The whole matrix was measured, and candela's margin over it: the geometric mean of
    candela's error over OpenCV's best is at most 0.8 (printed with the table)."""
    print("\nHDR photography vs OpenCV " + cv2.__version__)
    for line in RESULTS:
        print("  " + line)
    missing = [c for c in CASES if c not in MATRIX]
    assert not missing, f"cases not measured (run the whole file): {missing}"
    ratios = np.array([ours / best for ours, best in MATRIX.values()])
    assert np.all(np.isfinite(ratios)) and np.all(ratios > 0), ratios
    mean = float(np.exp(np.mean(np.log(ratios))))
    print(f"  candela / best OpenCV: geometric mean {mean:.3f}, worst {ratios.max():.3f}")
    assert mean <= 0.8, f"geometric mean ratio {mean:.3f}"
