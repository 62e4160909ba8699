"""Directly lit colour: every ColorChecker patch under A, D65 and F2, rendered once by
light, against the integral colour-science computes (seed App. C: prefiltering for the
lamp makes direct light exact).

The scene is the 24 patches of the N. Ohta ColorChecker spectra (colour-science's table,
not ours) as MGF `cspec` reflectances with `rd` their luminous reflectance, a 4 x 6 grid
of 0.5 m squares under a 40 m emitting panel 2 m above them, whose `cspec` is the
illuminant (`cct 2856` for A, as users write it). A camera looks straight down; with one
scattering event every pixel holds the light reflected once. The referee is colour-science:
xy of the integral of the linearly interpolated reflectance times the illuminant with the
CIE 1931 functions on the 1 nm grid (Mitsuba 3 integrates the same continuous spectra).

Both modes must agree within 0.0005 in x and y: `--spectral` (81 wavelengths with
tent-function weights) and the default prefiltered mode for the lamp's own spectrum, in
XYZ and in Sharp primaries. Output is OpenEXR, which keeps the negative sRGB components of
saturated patches (RGBE cannot; `render` warns then).
"""

from __future__ import annotations

import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

warnings.filterwarnings("ignore")
import colour  # noqa: E402
import OpenEXR  # noqa: E402

WL = np.arange(380, 781, 10.0)
W1 = np.arange(380, 781, 1.0)
PATCH = 0.5
COLS, ROWS = 6, 4
TOL_XY = 0.0005
CHECKER = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
CMFS = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
SRGB_TO_XYZ = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ


def on_grid(sd) -> np.ndarray:
    return np.interp(WL, sd.wavelengths, sd.values)


def illuminant(name: str) -> tuple[np.ndarray, str]:
    """(values on the 10 nm grid, the MGF colour statement)."""
    if name == "A":
        # What `cct 2856` means to the MGF parser: Planck's law at 2856 K on the grid.
        b = colour.sd_blackbody(2856, colour.SpectralShape(380, 780, 10)).values
        return b / b.max(), "cct 2856"
    v = on_grid(colour.SDS_ILLUMINANTS[name])
    return v, "cspec 380 780 " + " ".join(f"{x:.5f}" for x in v)


def reference_xy(reflectance: np.ndarray, light: np.ndarray) -> np.ndarray:
    cmf = CMFS.copy().align(colour.SpectralShape(380, 780, 1)).values
    s = np.interp(W1, WL, reflectance) * np.interp(W1, WL, light)
    xyz = (s[:, None] * cmf).sum(0)
    return xyz[:2] / xyz.sum()


def scene(light_statement: str) -> tuple[str, list[np.ndarray]]:
    ybar = np.interp(WL, CMFS.wavelengths, CMFS.values[:, 1])
    out = [f"c lamp =\n\t{light_statement}\nm lamp =\n\tc lamp\n\ted 100\n"]
    for i, (x, y) in enumerate([(-20, -20), (-20, 20), (20, 20), (20, -20)]):
        out.append(f"v e{i} =\n\tp {x} {y} 2\n")
    out.append("m lamp\nf e0 e1 e2 e3\n")
    refl = []
    for k, name in enumerate(CHECKER):
        v = on_grid(CHECKER[name])
        refl.append(v)
        rd = float((v * ybar).sum() / ybar.sum())
        x0 = (k % COLS - COLS / 2) * PATCH
        y0 = (ROWS / 2 - 1 - k // COLS) * PATCH
        out.append(f"c p{k} =\n\tcspec 380 780 " + " ".join(f"{r:.5f}" for r in v) + "\n")
        out.append(f"m p{k} =\n\tc p{k}\n\trd {rd:.6f}\n")
        for j, (dx, dy) in enumerate([(0, 0), (PATCH, 0), (PATCH, PATCH), (0, PATCH)]):
            out.append(f"v q{k}_{j} =\n\tp {x0 + dx} {y0 + dy} 0\n")
        out.append(f"m p{k}\nf q{k}_0 q{k}_1 q{k}_2 q{k}_3\n")
    return "".join(out), refl


def render(candela_bin: Path, mgf: Path, out: Path, extra: list[str]) -> np.ndarray:
    # A parallel view 3 x 2 m over the grid: 8 x 8 pixels per patch.
    cmd = [candela_bin, "render", mgf, "-o", out, "-x", str(8 * COLS), "-y", str(8 * ROWS),
           "--spp", "4", "-q", "-vtl", "-vp", "0", "0", "1", "-vd", "0", "0", "-1",
           "-vu", "0", "1", "0", "-vh", str(COLS * PATCH), "-vv", str(ROWS * PATCH),
           "--bounces", "1", *extra]
    subprocess.run([str(c) for c in cmd], check=True, capture_output=True, timeout=600)
    with OpenEXR.File(str(out), separate_channels=True) as f:
        ch = f.channels()
        rgb = np.stack([np.array(ch[c].pixels, dtype=np.float64) for c in "RGB"], -1)
    return rgb @ np.asarray(SRGB_TO_XYZ).T


@pytest.mark.parametrize("light", ["A", "D65", "FL2"])
@pytest.mark.parametrize("mode", ["spectral", "prefiltered-xyz", "prefiltered-sharp"])
def test_direct_colour_of_every_patch(candela_bin, tmp_path, light, mode):
    values, statement = illuminant(light)
    text, refl = scene(statement)
    mgf = tmp_path / "checker.mgf"
    mgf.write_text(text)
    extra = {"spectral": ["--spectral"],
             "prefiltered-xyz": ["--space", "xyz"],
             "prefiltered-sharp": ["--space", "sharp"]}[mode]
    xyz = render(candela_bin, mgf, tmp_path / "o.exr", extra)
    worst = 0.0
    for k, r in enumerate(refl):
        row, col = divmod(k, COLS)
        block = xyz[8 * row + 2:8 * row + 6, 8 * col + 2:8 * col + 6].reshape(-1, 3).mean(0)
        got = block[:2] / block.sum()
        want = reference_xy(r, values)
        d = float(np.abs(got - want).max())
        worst = max(worst, d)
        assert d <= TOL_XY, f"{list(CHECKER)[k]} under {light}, {mode}: xy {got} vs {want}"
    print(f"{light} {mode}: worst xy difference {worst:.5f}")
