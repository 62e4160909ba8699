"""Render conformance: `candela render` and `candela trace` against stored Radiance references.

The references (conformance/render_ref/, built by render_reference.py: mgf2rad + gensky + oconv,
rpict and rtrace -I without an ambient cache, several independent runs averaged) are compared
with our renderer on the same MGF file, view and sky:

* mean luminance of the picture within 2 % (+ 3x the combined noise of the two means, which is
  a few tenths of a percent),
* every 8x8 block within 5 % + 3x the combined block noise (reference: spread of its runs,
  stored; ours: the spread of 4 renders with seeds 1-4, each a quarter of the samples). Blocks whose
  widened tolerance passes 15 % are not compared, and counted; at least 80 % of the lit
  blocks and at least 16 blocks must be compared, so the test cannot pass by comparing nothing.
  Near-black blocks (under 1 % of the picture mean: sky-less background) are compared in
  absolute terms (within 1 % of the picture mean),
* illuminance at the work-plane points within 2 % (+ 3x the combined noise).

`test_comparison_has_teeth` checks, without the renderer, that the same comparison rejects the
reference dimmed by 5 % and the reference with its least tolerant block dimmed by 20 %.
The renderer tests fail (never skip) when `candela render --help` fails: a build without the
renderer must not pass the render conformance. `test_reference_still_reproducible` re-runs a
cheap Radiance run on every test run, so that a stale stored reference cannot hide.

Luminance: candela's pictures carry a PRIMARIES line (sRGB/D65), Radiance's have none (Radiance
standard primaries); each picture's luminance comes from its own primaries, 179 lm/W.
Environment: CANDELA_RENDER_SPP_SCALE multiplies our sample counts (default 1).
"""
from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import render_reference as rr

REF = rr.REF_DIR
SCENES = list(rr.SCENES)
# Samples per pixel for our side, split over two seeds (noise estimate). Measured on the 2
# shared cores here: about 0.1-0.2 M samples/s, so 64x64 x 1024 = 4.2 M takes 7-60 s (the
# office, 96x72 x 2048 = 14 M, about 50-120 s); trace: 63 points x 2 x 65536 in about 30 s.
SPP = {"office": 2048, "cornell": 1024, "ies_spot": 1024, "skylit_room": 1024,
       "glossy_metal": 1024, "panel_room": 1024, "sphere_room": 1024, "tube_disk": 1024}
TRACE_SPP = 65536
PARTS = 4            # our picture = mean of 4 renders with seeds 1..4; their spread = our noise
# Radiance multiplies reflectances in its own RGB (primaries within 0.01 of sRGB's, equal-energy
# white); candela's default prefilters into Sharp RGB (seed App. C), which differs from it by up
# to 7 % in luminance where light has bounced several times off one saturated colour (the red
# corner of `cornell`). Like is compared with like: render with Radiance's arithmetic (`--space
# radiance`: its primaries, colours multiplied channel by channel) when the renderer offers it.
LIKE_RADIANCE = ["--space", "radiance"]
BOUNCES = 10          # Radiance side: -ab 8 and -lr -10 (ten reflections, Russian roulette)

TOL_MEAN = 0.02
TOL_BLOCK = 0.05
TOL_LUX = 0.02
K_SIGMA = 3.0
MAX_BLOCK_TOL = 0.15
MIN_FRACTION = 0.8
MIN_BLOCKS = 16
DARK = 0.01

RESULTS: dict[str, str] = {}

RADIANCE_PRIMARIES = (0.640, 0.330, 0.290, 0.600, 0.150, 0.060, 1 / 3, 1 / 3)


def luminance_weights(primaries) -> np.ndarray:
    """Y row of the RGB -> XYZ matrix for the given chromaticities (rx ry gx gy bx by wx wy)."""
    if tuple(np.round(primaries, 4)) == tuple(np.round(RADIANCE_PRIMARIES, 4)):
        return rr.RADIANCE_Y  # the rounded weights Radiance's own tools use
    rx, ry, gx, gy, bx, by, wx, wy = primaries
    m = np.array([[rx / ry, gx / gy, bx / by], [1.0, 1.0, 1.0],
                  [(1 - rx - ry) / ry, (1 - gx - gy) / gy, (1 - bx - by) / by]])
    white = np.array([wx / wy, 1.0, (1 - wx - wy) / wy])
    s = np.linalg.solve(m, white)
    return m[1] * s


def picture_primaries(path: Path):
    for line in Path(path).read_bytes().split(b"\n\n", 1)[0].decode("latin-1").splitlines():
        if line.startswith("PRIMARIES="):
            return tuple(float(v) for v in line.split("=", 1)[1].split())
    return RADIANCE_PRIMARIES


def picture_luminance(path: Path) -> np.ndarray:
    rgb = rr.read_picture(path)
    return rr.WHITE_EFFICACY * rgb @ luminance_weights(picture_primaries(path))


def reference(name):
    info_path = REF / f"{name}.json"
    if not info_path.exists():
        pytest.fail(f"{info_path} missing: run python conformance/render_reference.py {name}")
    info = json.loads(info_path.read_text())
    lum = picture_luminance(REF / f"{name}.hdr")
    return info, lum


def compare(ref_lum, ref_block_sigma, ref_mean_sigma, parts):
    """Compares luminance pictures; returns a dict with 'ok' and the numbers.

    parts: our independent estimates (different seeds); the comparison uses their mean and
    the standard error of that mean (their spread / sqrt(n)); with one part our noise is
    taken as zero."""
    parts = np.array(parts)
    n = len(parts)
    ours = parts.mean(axis=0)
    assert ours.shape == ref_lum.shape, f"picture size {ours.shape} != reference {ref_lum.shape}"
    rm, om = ref_lum.mean(), ours.mean()

    def sem(x):
        return x.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.zeros(x.shape[1:])

    om_sig = float(sem(parts.mean(axis=(1, 2)))) / max(om, 1e-30)
    mean_tol = TOL_MEAN + K_SIGMA * np.hypot(ref_mean_sigma, om_sig)
    mean_dev = om / rm - 1
    br = rr.block_means(ref_lum)
    bo = rr.block_means(ours)
    bo_sig = sem(np.array([rr.block_means(p) for p in parts])) / np.maximum(bo, 1e-30)
    dark = br < DARK * br.mean()
    tol = TOL_BLOCK + K_SIGMA * np.hypot(ref_block_sigma, bo_sig)
    dev = bo / np.maximum(br, 1e-30) - 1
    comparable = ~dark & (tol <= MAX_BLOCK_TOL)
    bad = comparable & (np.abs(dev) > tol)
    dark_bad = dark & (np.abs(bo - br) > DARK * br.mean())
    n_lit = int((~dark).sum())
    n_cmp = int(comparable.sum())
    ok = (abs(mean_dev) <= mean_tol and not bad.any() and not dark_bad.any()
          and n_cmp >= MIN_BLOCKS and n_cmp >= MIN_FRACTION * n_lit)
    used = np.abs(dev[comparable]) / tol[comparable] if n_cmp else np.array([np.inf])
    return {
        "ok": bool(ok), "mean_ref": float(rm), "mean_ours": float(om), "mean_dev": float(mean_dev),
        "mean_tol": float(mean_tol), "blocks": int(br.size), "lit": n_lit, "compared": n_cmp,
        "failed": int(bad.sum()), "dark_failed": int(dark_bad.sum()),
        "worst_dev": float(np.abs(dev[comparable]).max()) if n_cmp else float("nan"),
        "worst_used": float(used.max()), "median_tol": float(np.median(tol[comparable])) if n_cmp else float("nan"),
        "tol": tol, "comparable": comparable,
    }


def describe(r):
    return (f"mean {r['mean_ours']:.4g} vs {r['mean_ref']:.4g} cd/m2 ({r['mean_dev'] * 100:+.2f} %, "
            f"tol {r['mean_tol'] * 100:.2f} %); blocks compared {r['compared']}/{r['lit']} lit of "
            f"{r['blocks']}, failed {r['failed']} (+{r['dark_failed']} dark), worst |dev| "
            f"{r['worst_dev'] * 100:.2f} %, median tol {r['median_tol'] * 100:.2f} %, "
            f"tol used {r['worst_used']:.2f}")


@pytest.mark.parametrize("name", SCENES)
def test_reference_files(name):
    """The stored reference is what its JSON says: size, per-block luminance, noise, commands."""
    info, lum = reference(name)
    assert lum.shape == (info["y"], info["x"])
    assert info["x"] % rr.BLOCK == 0 and info["y"] % rr.BLOCK == 0
    blocks = rr.block_means(lum)
    stored = np.array(info["block_luminance"])
    # RGBE keeps about 1/256 relative per pixel
    np.testing.assert_allclose(blocks, stored, rtol=0.01, atol=1e-6 * stored.mean())
    assert abs(lum.mean() / info["mean_luminance"] - 1) < 0.005
    sig = np.array(info["block_rel_sigma"])
    assert sig.shape == blocks.shape and np.isfinite(sig).all()
    assert info["runs"] >= 2 and any(c.startswith("rpict") for c in info["commands"])
    lit = blocks >= DARK * blocks.mean()
    # the reference must be good enough to test a 5 % block tolerance on most lit blocks
    assert np.mean(sig[lit] * K_SIGMA + TOL_BLOCK <= MAX_BLOCK_TOL) >= MIN_FRACTION
    if "points" in rr.SCENES[name]:
        lux = np.loadtxt(REF / f"{name}.lux.txt")
        pts = np.loadtxt(rr.SCENES[name]["dir"] / rr.SCENES[name]["points"])
        assert lux.shape == (len(pts), 8) and (lux[:, 6] > 0).all()


@pytest.mark.parametrize("name", SCENES)
def test_comparison_has_teeth(name):
    """The comparison accepts the reference itself and rejects plainly wrong pictures."""
    info, lum = reference(name)
    sig = np.array(info["block_rel_sigma"])
    msig = info["mean_luminance_rel_sigma"]
    same = compare(lum, sig, msig, [lum])
    assert same["ok"], describe(same)
    dim = compare(lum, sig, msig, [lum * (1 - 0.05)])
    assert not dim["ok"], "a 5 % dimmer picture passed: " + describe(dim)
    # dim the compared block with the smallest tolerance by 20 %
    tol = np.where(same["comparable"], same["tol"], np.inf)
    by, bx = np.unravel_index(np.argmin(tol), tol.shape)
    b = rr.BLOCK
    spot = lum.copy()
    spot[by * b:(by + 1) * b, bx * b:(bx + 1) * b] *= 0.8
    r = compare(lum, sig, msig, [spot])
    assert not r["ok"] and r["failed"] >= 1, "a block dimmed by 20 % passed: " + describe(r)


@pytest.fixture(scope="module")
def renderer(candela_bin):
    proc = subprocess.run([str(candela_bin), "render", "--help"], capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"`candela render --help` failed (exit {proc.returncode}): the renderer is not "
                    f"in this build ({(proc.stderr or proc.stdout).strip().splitlines()[:1]})")
    global EXTRA
    EXTRA = LIKE_RADIANCE if "--space" in proc.stdout else []
    return candela_bin


EXTRA: list[str] = []


def spp_for(name):
    return max(2, int(SPP[name] * float(os.environ.get("CANDELA_RENDER_SPP_SCALE", "1"))))


@pytest.mark.parametrize("name", SCENES)
def test_render_matches_radiance(name, renderer, tmp_path):
    info, ref_lum = reference(name)
    s = rr.SCENES[name]
    part = max(1, spp_for(name) // PARTS)
    pics = []
    t0 = time.time()
    for seed in range(1, PARTS + 1):
        out = tmp_path / f"{name}_{seed}.hdr"
        cmd = [str(renderer), "render", str(s["dir"] / s["mgf"]), "-o", str(out),
               "-x", str(s["x"]), "-y", str(s["y"]), "--spp", str(part), "--seed", str(seed),
               "--bounces", str(BOUNCES), "-vf", str(s["dir"] / s["vf"]), *s.get("candela_sky", []),
               *EXTRA]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
        assert "panicked" not in proc.stderr
        pics.append(picture_luminance(out))
    secs = time.time() - t0
    assert pics[0].shape == ref_lum.shape, \
        f"candela wrote {pics[0].shape[::-1]} pixels, reference {ref_lum.shape[::-1]}"
    r = compare(ref_lum, np.array(info["block_rel_sigma"]), info["mean_luminance_rel_sigma"], pics)
    RESULTS[name] = f"{name:13} {PARTS * part:6d} spp {secs:6.1f} s  " + describe(r)
    assert r["ok"], describe(r)


def test_workplane_illuminance(renderer):
    """Office work plane: `candela trace --lux` against rtrace -I (lux)."""
    name = "office"
    s = rr.SCENES[name]
    ref = np.loadtxt(REF / f"{name}.lux.txt")
    pts = (s["dir"] / s["points"]).read_text()
    n = len(ref)
    # every point twice: if our sampling differs per line, the two answers give our noise
    cmd = [str(renderer), "trace", str(s["dir"] / s["mgf"]), "-I", "--lux", "--spp",
           str(TRACE_SPP), "--bounces", str(BOUNCES), *s["candela_sky"], *EXTRA]
    t0 = time.time()
    proc = subprocess.run(cmd, input=pts + pts, capture_output=True, text=True)
    secs = time.time() - t0
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    vals = np.array(proc.stdout.split(), float)
    assert vals.size == 2 * n, f"{vals.size} numbers for {2 * n} points"
    a, b = vals[:n], vals[n:]
    ours = (a + b) / 2
    ours_sig = np.abs(a - b) / 2 / np.maximum(ours, 1e-30)
    ref_lux, ref_sig = ref[:, 6], ref[:, 7] / ref[:, 6]
    dev = ours / ref_lux - 1
    tol = TOL_LUX + K_SIGMA * np.hypot(ref_sig, ours_sig)
    RESULTS["office lux"] = (f"office lux    {TRACE_SPP:6d} spp {secs:6.1f} s  {n} points, worst |dev| "
                             f"{np.abs(dev).max() * 100:.2f} %, median tol {np.median(tol) * 100:.2f} %, "
                             f"tol used {np.max(np.abs(dev) / tol):.2f}")
    bad = np.abs(dev) > tol
    assert not bad.any(), (f"{bad.sum()} of {n} points off, worst at {pts.splitlines()[np.argmax(np.abs(dev))]}: "
                           f"{ours[np.argmax(np.abs(dev))]:.1f} vs {ref_lux[np.argmax(np.abs(dev))]:.1f} lux")


def test_reference_still_reproducible():
    """One rpict run at -ad 128 agrees with the stored cornell reference (Radiance unchanged)."""
    assert rr.check("cornell")


def pytest_terminal_summary_lines():
    return ["(dev = ours / Radiance - 1; tol used <= 1 passes)"] + [RESULTS[k] for k in sorted(RESULTS)]
