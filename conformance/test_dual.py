"""Dual-modulation display (seed App. G) and the static two-layer viewer, recomputed.

``candela display dual IN -o PREFIX`` writes the LED drives (PFM), the LCD codes (PNG),
the displayed image (Radiance) and PREFIX.json with the display model. Here the displayed
image is rebuilt with numpy from the LED file, the PSF and positions in the JSON and the
LCD codes (read with pypng), and must match PREFIX_sim.hdr (read with Radiance's
pvalue) within RGBE precision. The report's log-luminance RMS and share over one JND
(App. F TVI, written out again here) are recomputed from the input picture (pvalue,
colour-science's Bradford conversion to Rec. 709) and the written sim. The must-fail
case: the LCD image divided by the nearest LED's drive instead of the simulated
backlight (``--lcd-compensation none``) must be clearly worse. ``display layers``: the
view is rebuilt from the two 16-bit TIFFs (imagecodecs) with the misregistration.
Pictures: 10^4:1 to 10^6:1 range, shifted so their brightest pixel sits at the peak.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import colour

png = pytest.importorskip("png", reason="pypng not installed")
imagecodecs = pytest.importorskip("imagecodecs", reason="imagecodecs not installed")

ROOT = Path(__file__).resolve().parent.parent
PICTURES = [
    ROOT / "conformance/hdr_corpus/radiance/pinterp.hdr",
    ROOT / "conformance/hdr_corpus/radiance/hdrgen_test.hdr",
    ROOT / "conformance/hdr_corpus/radiance/forestfl.hdr",
]
PEAK = 4000.0
RADIANCE = colour.RGB_Colourspace(
    "Radiance",
    np.array([[0.640, 0.330], [0.290, 0.600], [0.150, 0.060]]),
    np.array([1 / 3, 1 / 3]),
    use_derived_matrix_RGB_to_XYZ=True,
    use_derived_matrix_XYZ_to_RGB=True,
)
W709 = np.array([0.2126, 0.7152, 0.0722])
FIGURES: dict[str, dict] = {}


def run(bin_, *args, ok=True):
    p = subprocess.run([str(bin_), *map(str, args)], capture_output=True, text=True)
    assert "panicked" not in p.stderr, p.stderr
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def read_hdr(radiance_bin, path: Path) -> np.ndarray:
    """Un-exposed RGB values of a standard-orientation Radiance picture, top row first."""
    info = subprocess.run([radiance_bin / "getinfo", "-d", path], capture_output=True,
                          text=True, check=True).stdout.split()
    assert info[-4] == "-Y" and info[-2] == "+X", info
    h, w = int(info[-3]), int(info[-1])
    raw = subprocess.run([radiance_bin / "pvalue", "-h", "-H", "-df", "-o", path],
                         capture_output=True, check=True).stdout
    return np.frombuffer(raw, dtype=np.float32).reshape(h, w, 3).astype(np.float64)


def read_pfm_grey(path: Path) -> np.ndarray:
    parts = path.read_bytes().split(b"\n", 3)
    assert parts[0] == b"Pf"
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    a = np.frombuffer(parts[3], dtype="<f4" if scale < 0 else ">f4", count=w * h)
    return a.reshape(h, w)[::-1].astype(np.float64)


def read_png(path: Path) -> np.ndarray:
    w, h, rows, info = png.Reader(filename=str(path)).read()
    a = np.vstack([np.asarray(r, dtype=np.int64) for r in rows])
    return a.reshape(h, w, info["planes"])


def threshold(la):
    """App. F Table 1 (Ferwerda et al. 1996): just-noticeable ΔL in cd/m²."""
    la = np.asarray(la, dtype=np.float64)
    out = np.full(la.shape, 1.38e-3)
    ok = la >= 1.148e-4
    l = np.log10(np.where(ok, la, 1.0))
    log_dl = np.where(l < -1.44, (0.405 * l + 1.6) ** 2.18 - 2.86,
             np.where(l < -0.0184, l - 0.395,
             np.where(l < 1.9, (0.249 * np.clip(l, -1.0, None) + 0.65) ** 2.7 - 0.72, l - 1.255)))
    return np.where(ok, 10.0 ** log_dl, out)


def target_709(radiance_bin, pic: Path, exposure: float) -> np.ndarray:
    rgb = read_hdr(radiance_bin, pic) * 179.0 * exposure
    rgb = colour.RGB_to_RGB(rgb, RADIANCE, colour.RGB_COLOURSPACES["sRGB"],
                            chromatic_adaptation_transform="Bradford")
    rgb = np.where(np.isfinite(rgb) & (rgb > 0), rgb, 0.0)
    m = rgb.max(axis=2, keepdims=True)
    return rgb * np.where(m > PEAK, PEAK / np.maximum(m, 1e-30), 1.0)


def fidelity(target_y, sim_y):
    floor = 1.38e-3
    d = np.log10(np.maximum(sim_y, floor) / np.maximum(target_y, floor))
    return float(np.sqrt(np.mean(d * d))), float(np.mean(np.abs(sim_y - target_y) > threshold(target_y)))


def max_luminance(bin_, pic: Path) -> float:
    return json.loads(run(bin_, "info", "--json", pic).stdout)["luminance_cd_m2"]["max"]


def backlight(model: dict, drive: np.ndarray) -> np.ndarray:
    h, w = model["height"], model["width"]
    psf = model["psf"]
    xs, ys = np.arange(w) + 0.5, np.arange(h) + 0.5
    out = np.zeros((h, w))
    rad = psf["radius_px"]
    for d, (cx, cy) in zip(drive.ravel(), model["leds"]["positions_px"]):
        if d == 0:
            continue
        x0, x1 = np.searchsorted(xs, cx - rad), np.searchsorted(xs, cx + rad, side="right")
        y0, y1 = np.searchsorted(ys, cy - rad), np.searchsorted(ys, cy + rad, side="right")
        r2 = (xs[None, x0:x1] - cx) ** 2 + (ys[y0:y1, None] - cy) ** 2
        if psf["kind"] == "gaussian":
            g = np.exp(-r2 / (2 * psf["sigma_px"] ** 2))
        else:
            g = np.interp(np.sqrt(r2), psf["r_px"], psf["value"])
        out[y0:y1, x0:x1] += d * psf["scale"] * np.where(r2 <= rad * rad, g, 0.0)
    return out


def dual(bin_, pic, tmp_path, *extra, name="d"):
    exposure = PEAK / max_luminance(bin_, pic)
    prefix = tmp_path / name
    run(bin_, "display", "dual", pic, "-o", prefix, "--led-peak", PEAK,
        "--exposure", f"{exposure:.9g}", *extra)
    model = json.loads(Path(f"{prefix}.json").read_text())
    return prefix, model, exposure


@pytest.mark.parametrize("pic", PICTURES, ids=lambda p: p.stem)
def test_dual_recomputed_from_files(candela_bin, radiance_bin, tmp_path, pic):
    prefix, model, exposure = dual(candela_bin, pic, tmp_path)
    drive = read_pfm_grey(Path(f"{prefix}_led.pfm"))
    leds = model["leds"]
    assert drive.shape == (leds["rows"], leds["columns"])
    assert drive.min() >= 0 and drive.max() <= 1
    b = backlight(model, drive)
    lcd = model["lcd"]
    codes = read_png(Path(f"{prefix}_lcd.png")) >> lcd["png_code_shift"]
    vmax = 2 ** lcd["bits"] - 1
    leak = 1.0 / lcd["contrast"]
    tau = leak + (1 - leak) * (codes / vmax) ** lcd["gamma"]
    sim = model["target"]["peak_cd_m2"] * b[:, :, None] * tau
    written = read_hdr(radiance_bin, Path(f"{prefix}_sim.hdr")) * 179.0
    # RGBE keeps 8 bits of mantissa relative to the largest channel of each pixel.
    tol = 0.008 * written.max(axis=2, keepdims=True) + 1e-6
    err = np.abs(sim - written)
    assert np.all(err <= tol), f"worst {np.max(err / tol):.2f} of tolerance"

    # The report, recomputed from the input picture and the written sim.
    target = target_709(radiance_bin, pic, exposure)
    ty, sy = target @ W709, written @ W709
    log_rms, jnd = fidelity(ty, sy)
    rep = model["report"]
    assert abs(log_rms - rep["log_rms"]) < 0.004 + 0.03 * rep["log_rms"], (log_rms, rep)
    assert abs(jnd - rep["jnd_share"]) < 0.01, (jnd, rep)
    t_range = rep["target_max_cd_m2"] / rep["target_min_positive_cd_m2"]
    assert 1e4 <= t_range <= 1e6, t_range
    FIGURES.setdefault(pic.stem, {})["dual"] = rep | {"range": t_range}


@pytest.mark.parametrize("pic", PICTURES, ids=lambda p: p.stem)
def test_without_psf_compensation_is_clearly_worse(candela_bin, tmp_path, pic):
    _, good, _ = dual(candela_bin, pic, tmp_path, name="good")
    _, bad, _ = dual(candela_bin, pic, tmp_path, "--lcd-compensation", "none", name="bad")
    g, b = good["report"], bad["report"]
    FIGURES.setdefault(pic.stem, {})["no_compensation"] = b
    assert b["log_rms"] > 2.0 * g["log_rms"], (g["log_rms"], b["log_rms"])
    assert b["jnd_share"] > 2.0 * g["jnd_share"], (g["jnd_share"], b["jnd_share"])


@pytest.mark.parametrize("pic", PICTURES, ids=lambda p: p.stem)
def test_layers_recomputed_from_files(candela_bin, radiance_bin, tmp_path, pic):
    prefix = tmp_path / "v"
    dx, dy = 3.0, -2.0
    run(candela_bin, "display", "layers", pic, "-o", prefix, "--blur", 12,
        "--density-range", 2, "--misregister", f"{dx},{dy}")
    model = json.loads(Path(f"{prefix}.json").read_text())
    back = imagecodecs.tiff_decode(Path(f"{prefix}_back.tif").read_bytes()).astype(np.float64)
    front = imagecodecs.tiff_decode(Path(f"{prefix}_front.tif").read_bytes()).astype(np.float64)
    assert back.ndim == 2 and front.shape == back.shape + (3,)
    d = model["density_range"]
    tb, tf = 10 ** (d * (back / 65535 - 1)), 10 ** (d * (front / 65535 - 1))
    h, w = back.shape
    fx = np.clip(np.arange(w) + dx, 0, w - 1)
    fy = np.clip(np.arange(h) + dy, 0, h - 1)
    x0, y0 = np.floor(fx).astype(int), np.floor(fy).astype(int)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    ax, ay = (fx - x0)[None, :], (fy - y0)[:, None]
    shifted = ((tb[y0][:, x0] * (1 - ax) + tb[y0][:, x1] * ax) * (1 - ay)
               + (tb[y1][:, x0] * (1 - ax) + tb[y1][:, x1] * ax) * ay)
    sim = model["light_box_cd_m2"] * shifted[:, :, None] * tf
    written = read_hdr(radiance_bin, Path(f"{prefix}_sim.hdr")) * 179.0
    tol = 0.008 * written.max(axis=2, keepdims=True) + 1e-6
    assert np.all(np.abs(sim - written) <= tol)
    # What the misregistration adds to the log-luminance RMS: at least twice as much
    # without the blur as with it, on the pictures whose structure is coarse against a
    # 12-pixel blur (pinterp, 200 x 126 with sharp 10^4 steps everywhere, is not: its
    # figures are recorded, see docs/display.md).
    rep, aligned = model["report"], model["report_aligned"]
    prefix0 = tmp_path / "v0"
    run(candela_bin, "display", "layers", pic, "-o", prefix0, "--blur", 0,
        "--misregister", f"{dx},{dy}")
    sharp = json.loads(Path(f"{prefix0}.json").read_text())
    added_sharp = sharp["report"]["log_rms"] - sharp["report_aligned"]["log_rms"]
    added_blur = rep["log_rms"] - aligned["log_rms"]
    if pic.stem != "pinterp":
        assert added_sharp > 2 * added_blur, (added_sharp, added_blur)
    FIGURES.setdefault(pic.stem, {})["layers"] = {"misregistered": rep, "aligned": aligned,
                                                  "sharp_misregistered": sharp["report"]}


def test_psf_file_is_used(candela_bin, radiance_bin, tmp_path):
    pic = PICTURES[2]
    psf = tmp_path / "psf.txt"
    r = np.linspace(0, 2.4, 25)
    psf.write_text("# r (LED pitches)  relative intensity\n"
                   + "".join(f"{a:.3f} {np.exp(-a * a / 0.72):.6f}\n" for a in r))
    prefix, model, _ = dual(candela_bin, pic, tmp_path, "--psf", psf, "--leds", "hex")
    assert model["psf"]["kind"] == "table" and model["leds"]["kind"] == "hex"
    b = backlight(model, read_pfm_grey(Path(f"{prefix}_led.pfm")))
    codes = read_png(Path(f"{prefix}_lcd.png"))
    leak = 1.0 / model["lcd"]["contrast"]
    sim = PEAK * b[:, :, None] * (leak + (1 - leak) * (codes / 255.0) ** 2.2)
    written = read_hdr(radiance_bin, Path(f"{prefix}_sim.hdr")) * 179.0
    assert np.all(np.abs(sim - written) <= 0.008 * written.max(axis=2, keepdims=True) + 1e-6)


@pytest.mark.parametrize("args, words", [
    (["--lcd-contrast", "0"], "--lcd-contrast"),
    (["--lcd-contrast", "nan"], "--lcd-contrast"),
    (["--lcd-bits", "12"], "--lcd-bits"),
    (["--psf-sigma", "-1"], "--psf-sigma"),
    (["--led-peak", "0"], "--led-peak"),
    (["--leds", "0x4"], "--leds"),
    (["--leds", "many"], "--leds"),
    (["--exposure", "-2"], "--exposure"),
    (["--lcd-compensation", "maybe"], "--lcd-compensation"),
])
def test_dual_bad_options(candela_bin, tmp_path, args, words):
    p = run(candela_bin, "display", "dual", PICTURES[2], "-o", tmp_path / "x", *args, ok=False)
    assert p.returncode == 2 and words in p.stderr, p.stderr
    assert not list(tmp_path.iterdir())


def test_bad_files(candela_bin, tmp_path):
    psf = tmp_path / "bad_psf.txt"
    psf.write_text("0 1\n0.5 oops\n")
    p = run(candela_bin, "display", "dual", PICTURES[2], "-o", tmp_path / "x", "--psf", psf, ok=False)
    assert p.returncode == 2 and "bad_psf.txt: line 2" in p.stderr, p.stderr
    trunc = tmp_path / "trunc.hdr"
    trunc.write_bytes(PICTURES[2].read_bytes()[:300])
    for sub in ("dual", "layers"):
        p = run(candela_bin, "display", sub, trunc, "-o", tmp_path / "y", ok=False)
        assert p.returncode == 2 and "trunc.hdr" in p.stderr, p.stderr
    for args in (["--blur", "-1"], ["--density-range", "0"], ["--misregister", "a,b"]):
        p = run(candela_bin, "display", "layers", PICTURES[2], "-o", tmp_path / "z", *args, ok=False)
        assert p.returncode == 2 and args[0] in p.stderr, p.stderr
    assert not list(tmp_path.glob("[xyz]*"))


def test_zz_print_figures():
    """The measured figures, for docs/display.md (run with -s to see them)."""
    for name, f in FIGURES.items():
        d = f.get("dual")
        if d:
            print(f"\n{name}: range {d['range']:.3g}:1  dual log_rms {d['log_rms']:.4f} "
                  f"jnd {100 * d['jnd_share']:.2f}% clipped {100 * d['clipped_share']:.2f}% "
                  f"halo {d['halo_energy']:.3f} (zone {100 * d['halo_zone_share']:.1f}%, "
                  f"{100 * d['halo_jnd_share']:.1f}% over JND)")
        n = f.get("no_compensation")
        if n:
            print(f"  no PSF compensation: log_rms {n['log_rms']:.4f} jnd {100 * n['jnd_share']:.2f}% "
                  f"halo {n['halo_energy']:.3f}")
        lay = f.get("layers")
        if lay:
            for k in ("aligned", "misregistered", "sharp_misregistered"):
                r = lay[k]
                print(f"  layers {k}: log_rms {r['log_rms']:.4f} jnd {100 * r['jnd_share']:.2f}% "
                      f"halo {r['halo_energy']:.3f} raised {100 * r['raised_black_share']:.2f}%")
