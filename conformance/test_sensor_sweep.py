"""Sensor sweep: `candela trace -I --lux` against Radiance at every sensor point of the sweep
scenes (conformance/sweep_scenes/: 338 points in five scenes; references in conformance/sweep_ref/
built by sweep_reference.py with Radiance only). The reference is what `rtrace -I -ab 9` computes,
split as Radiance splits it: the direct part by rays from the sensor to fine cells of the exact
emitting surfaces (rtrace's own source sampling is wrong near emitters: at most 64 parts per
source, cylinders sampled on their axis), the indirect part by rtrace along cosine-distributed
rays with the sources invisible to them (-dv-) and 8 more bounces; sweep_reference.py says why
and what was measured.

Every point must agree within 2 % or within 3 sigma of the combined noise, whichever is larger:
|ours / Radiance - 1| <= max(2 %, 3 hypot(sigma_ref / ref, sigma_ours / ours)). The reference's
sigma is the standard error of its samples (stored, under 0.5 % everywhere); ours is the spread
of SEEDS runs with different `--seed` divided by sqrt(len(SEEDS)).

* test_reference_files: each reference exists, was built from the scene files as they are now
  (sha256), has the points of NAME.pts in order, and its noise is under 0.5 %.
* test_sweep_covers_the_brief: at least 200 points over at least four scenes; every emitter
  shape (polygon, sphere, cylinder, ring, IES luminaire, sky and sun through glass); heights
  from the floor to 1 cm below an emitter; all six axis directions and oblique ones; shaded
  points.
* test_sweep_matches_radiance[NAME]: the comparison; a table of the worst points is printed.
* test_comparison_has_teeth: the same comparison rejects the reference scaled by 5 % (up or
  down) and by 3 % at the single least tolerant point.
* test_sweep_reference_is_fresh: a few points per scene traced again with the stored Radiance
  settings (a few seconds) agree with the stored values within their noise, so that a
  reference no longer matching its scene or Radiance cannot hide.

The candela binary comes from conftest.py (CANDELA_BIN or cargo build): a missing binary fails.
Environment: CANDELA_SWEEP_SPP_SCALE multiplies our sample count (default 1).
"""
from __future__ import annotations

import json
import os
import subprocess
import time

import numpy as np
import pytest

import sweep_reference as sr

SCENES = list(sr.SCENES)
SPP = 65536                 # per seed and point
SEEDS = (1, 2, 3, 4)        # their spread is our noise
BOUNCES = 10                # rtrace -ab 9: at most 9 reflections after the sensor, as candela's 10 events
LIKE_RADIANCE = ["--space", "radiance"]
TOL = 0.02
K_SIGMA = 3.0
MAX_REF_REL_SIGMA = 0.005
WORST_SHOWN = 12

RESULTS: dict[str, str] = {}


def reference(name):
    path = sr.REF_DIR / f"{name}.json"
    if not path.exists():
        pytest.fail(f"{path} missing: run `nice python conformance/sweep_reference.py {name}`")
    return json.loads(path.read_text())


def ref_arrays(info):
    pts = info["points"]
    return (np.array([p["lux"] for p in pts]), np.array([p["sigma"] for p in pts]))


def compare(ref, ref_sigma, parts):
    """parts: our independent estimates (one per seed), shape (n_seeds, n_points)."""
    parts = np.atleast_2d(np.asarray(parts, float))
    n = len(parts)
    ours = parts.mean(axis=0)
    ours_sigma = parts.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.zeros_like(ours)
    rel = np.hypot(ref_sigma / np.maximum(ref, 1e-9), ours_sigma / np.maximum(ours, 1e-9))
    tol = np.maximum(TOL, K_SIGMA * rel)
    dev = ours / np.maximum(ref, 1e-9) - 1
    bad = np.abs(dev) > tol
    return {"ok": not bad.any(), "ours": ours, "ours_sigma": ours_sigma, "dev": dev, "tol": tol,
            "bad": bad, "used": np.abs(dev) / tol}


def table(info, r, k=WORST_SHOWN):
    ref, ref_sigma = ref_arrays(info)
    order = np.argsort(-r["used"])[:k]
    lines = [f"{'#':>3} {'ours lx':>10} {'Radiance lx':>12} {'dev':>8} {'tol':>6} {'used':>5}  "
             f"{'direct':>9} {'point':<26} label"]
    for i in order:
        p = info["points"][i]
        pos = " ".join(f"{v:g}" for v in p["p"]) + " / " + " ".join(f"{v:.2g}" for v in p["d"])
        lines.append(f"{i:3d} {r['ours'][i]:10.2f} {ref[i]:9.2f}±{ref_sigma[i]:<5.2f} "
                     f"{100 * r['dev'][i]:+7.2f}% {100 * r['tol'][i]:5.2f}% {r['used'][i]:5.2f}  "
                     f"{p['direct']:9.2f} {pos:<26} {p['label']}"
                     + ("   <-- OUT" if r["bad"][i] else ""))
    return "\n".join(lines)


@pytest.mark.parametrize("name", SCENES)
def test_reference_files(name):
    info = reference(name)
    for f, digest in info["files"].items():
        assert sr.sha256(sr.SCENES_DIR / f) == digest, (
            f"{f} changed since sweep_ref/{name}.json was built: rebuild it "
            f"(`nice python conformance/sweep_reference.py {name}`)")
    assert set(info["files"]) == set(sr.scene_files(name))
    pts = sr.read_points(name)
    assert len(pts) == len(info["points"])
    for (p, d, label), q in zip(pts, info["points"]):
        assert np.allclose(p, q["p"]) and np.allclose(d, q["d"], atol=1e-5) and label == q["label"]
    ref, sig = ref_arrays(info)
    assert np.all(ref > 0) and np.all(np.isfinite(sig))
    assert np.all(sig / ref < MAX_REF_REL_SIGMA), f"reference noise up to {100 * (sig / ref).max():.2f} %"
    assert info["rtrace_ind"][:1] == ["-u+"] and "-aa" in info["rtrace_ind"] and info["commands"]
    assert any(c.startswith("mgf2rad") for c in info["commands"])
    assert info["radiance"].startswith("RADIANCE")


def test_sweep_covers_the_brief():
    infos = {n: reference(n) for n in SCENES}
    total = sum(len(i["points"]) for i in infos.values())
    assert len(infos) >= 4 and total >= 200, f"{total} points in {len(infos)} scenes"
    text = "\n".join((sr.SCENES_DIR / sr.SCENES[n]["mgf"]).read_text() for n in SCENES)
    words = {l.split()[0] for l in text.splitlines() if l.strip() and not l.startswith("#")}
    for entity in ("f", "sph", "cyl", "ring", "ies"):
        assert entity in words, f"no `{entity}` entity in the sweep"
    assert "ed" in words and "ts" in words, "no emitting material or no glazing"
    assert any(i["candela_sky"] and "+s" in i["gensky"] for i in infos.values()), "no sky with sun"
    pts = [p for i in infos.values() for p in i["points"]]
    dirs = np.array([p["d"] for p in pts])
    for axis in np.vstack([np.eye(3), -np.eye(3)]):
        assert (dirs @ axis > 0.9999).any(), f"no sensor facing {axis}"
    assert ((np.abs(dirs) < 0.999).all(axis=1)).sum() >= 20, "too few oblique sensors"
    assert min(p["p"][2] for p in pts) <= 0.01, "no sensor at the floor"
    assert sum("1 cm" in p["label"] for p in pts) >= 10, "too few sensors 1 cm from an emitter"
    assert sum(any(w in p["label"] for w in ("behind", "under the table", "edge", "hidden"))
               for p in pts) >= 20, "too few shaded sensors"


@pytest.fixture(scope="module")
def tracer(candela_bin):
    proc = subprocess.run([str(candela_bin), "trace", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0, f"`candela trace --help` failed:\n{proc.stderr}"
    return candela_bin


def spp():
    return max(16, int(SPP * float(os.environ.get("CANDELA_SWEEP_SPP_SCALE", "1"))))


def trace(tracer, name, seed):
    info = reference(name)
    s = sr.SCENES[name]
    pts = sr.pts_text(sr.read_points(name))
    cmd = [str(tracer), "trace", str(sr.SCENES_DIR / s["mgf"]), "-I", "--lux", "--spp", str(spp()),
           "--bounces", str(BOUNCES), "--seed", str(seed), *info["candela_sky"], *LIKE_RADIANCE]
    proc = subprocess.run(cmd, input=pts, capture_output=True, text=True)
    assert proc.returncode == 0 and "panicked" not in proc.stderr, f"{' '.join(cmd)}\n{proc.stderr}"
    vals = np.array(proc.stdout.split(), float)
    assert vals.size == len(info["points"]), f"{vals.size} values for {len(info['points'])} points"
    return vals


@pytest.mark.parametrize("name", SCENES)
def test_sweep_matches_radiance(name, tracer, capsys):
    info = reference(name)
    ref, ref_sigma = ref_arrays(info)
    t0 = time.time()
    parts = [trace(tracer, name, seed) for seed in SEEDS]
    secs = time.time() - t0
    r = compare(ref, ref_sigma, parts)
    head = (f"{name}: {len(ref)} points, {len(SEEDS)} x {spp()} spp in {secs:.1f} s; "
            f"worst |dev| {100 * np.abs(r['dev']).max():.2f} %, median |dev| "
            f"{100 * np.median(np.abs(r['dev'])):.2f} %, {int(r['bad'].sum())} out of bounds; "
            f"our noise median {100 * np.median(r['ours_sigma'] / r['ours']):.3f} %")
    RESULTS[name] = head
    with capsys.disabled():
        print(f"\n{head}\n{table(info, r)}")
    assert r["ok"], f"{head}\n{table(info, r, max(WORST_SHOWN, int(r['bad'].sum())))}"


@pytest.mark.parametrize("name", SCENES)
def test_comparison_has_teeth(name):
    info = reference(name)
    ref, sig = ref_arrays(info)
    assert compare(ref, sig, [ref, ref])["ok"]
    for f in (1.05, 0.95):
        r = compare(ref, sig, [ref * f, ref * f])
        assert not r["ok"] and r["bad"].all(), f"the reference scaled by {f} passed"
    tol = compare(ref, sig, [ref, ref])["tol"]
    one = ref.copy()
    one[np.argmin(tol)] *= 1.03
    r = compare(ref, sig, [one, one])
    assert not r["ok"] and r["bad"].sum() == 1


# (scene, point index) traced again by test_sweep_reference_is_fresh: direct-dominated points
# near each emitter (where the quadrature matters), an indirect-only one, the sun.
FRESH = {
    "panel_room": ["1 cm below the ceiling panel, 5 cm inside a corner, up",
                   "1 cm in front of the wall panel centre, east", "under the table, up"],
    "sphere_room": ["1 cm below the sphere, east (its horizon cuts the sphere)",
                    "floor at the edge of the table's shadow (x 2.91), up"],
    "tube_disk": ["1 cm beside the horizontal tube, facing it (south)",
                  "1 cm below the disk, 5 cm inside its rim, up"],
    "ies_room": ["1 cm below the panel luminaire, 5 cm inside its end, up",
                 "east wall in the spot's beam, y 1.5 z 1.5, west"],
    "daylit_room": ["floor, up (in the sun)", "room, down (sun hidden)"],
}


def test_sweep_reference_is_fresh():
    """Stored references agree with rtrace run now (the stored settings, new seeds)."""
    try:
        import pyradiance  # noqa: F401
    except ImportError:
        pytest.fail("pyradiance is needed to re-check the sweep references (conformance/requirements.txt)")
    problems, lines = [], []
    for name, labels in FRESH.items():
        info = reference(name)
        index = {p["label"]: i for i, p in enumerate(info["points"])}
        idx = [index[l] for l in labels]
        fresh, fsig, stored, ssig = sr.check(name, idx, reps=4, quiet=True)
        for i, f, fs, s, ss in zip(idx, fresh, fsig, stored, ssig):
            allowed = 3 * np.hypot(fs, ss) + 0.002 * s
            lines.append(f"{name} #{i}: now {f:.2f} ± {fs:.2f}, stored {s:.2f} ± {ss:.2f} "
                         f"({100 * (f / s - 1):+.2f} %, allowed {100 * allowed / s:.2f} %)")
            if abs(f - s) > allowed:
                problems.append(lines[-1])
    assert not problems, "stale sweep references:\n" + "\n".join(problems) + "\n\nall:\n" + "\n".join(lines)
