"""Irradiance cache conformance: `candela render -aa ...` and `candela trace -I -aa ...` against
the stored Radiance references made without a cache (render_ref/, rpict and rtrace -aa 0, see
render_reference.py), with the same comparison as test_render.py:

* every render conformance scene and the demo office, rendered with the cache (records placed for
  the view, diffuse indirect light interpolated, direct and specular light path traced): mean
  luminance within 2 % and 8x8 blocks within 5 % (each widened by 3x the combined noise; our
  noise is the spread of 4 renders with seeds 1-4, each with its own cache);
* the office work plane, `trace -I` with the cache at the 63 points: within 2 % (+ noise) of
  rtrace -I -aa 0;
* Radiance's own cache at the same settings (`rpict -aa .1`), against the same reference: its bias
  and ours are printed side by side (a report, with a loose bound on ours only);
* the picture and the ambient file do not depend on the thread count;
* `--ambient-file`: a second view reuses most of the records of a first one and computes few;
  a file from another scene, one from other settings and a truncated file are refused;
* bad options (-aa negative, -ad 0, absurd -ar, -ab 0) give clear errors.
"""
from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import render_reference as rr
import test_render as tr

REF = rr.REF_DIR
SCENES = list(rr.SCENES)
# Ambient settings of the check: Radiance's defaults for -aa and -ar, -ad/-as a little below them
# (64 x 64 pictures need a record almost every other pixel), ten bounces behind each record as the
# references have (-ab 8 -lr -10 there).
AMB = ["-aa", "0.1", "-ad", "768", "-as", "256", "-ar", "256", "-ab", "9"]
SPP = 64
PARTS = 4
RESULTS: dict[str, str] = {}


def render(renderer, name, seed, out, extra=(), env=None, size=None):
    s = rr.SCENES[name]
    x, y = size or (s["x"], s["y"])
    cmd = [str(renderer), "render", str(s["dir"] / s["mgf"]), "-o", str(out),
           "-x", str(x), "-y", str(y), "--spp", str(SPP), "--seed", str(seed),
           "-vf", str(s["dir"] / s["vf"]), *s.get("candela_sky", []), *tr.LIKE_RADIANCE,
           *AMB, *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    assert "panicked" not in proc.stderr
    return proc


@pytest.mark.parametrize("name", SCENES)
def test_cached_render_matches_radiance(name, candela_bin, tmp_path):
    info, ref_lum = tr.reference(name)
    pics = []
    t0 = time.time()
    for seed in range(1, PARTS + 1):
        out = tmp_path / f"{name}_{seed}.hdr"
        render(candela_bin, name, seed, out, ["-q"])
        pics.append(tr.picture_luminance(out))
    secs = time.time() - t0
    r = tr.compare(ref_lum, np.array(info["block_rel_sigma"]), info["mean_luminance_rel_sigma"], pics)
    RESULTS[name] = f"{name:13} cached {secs:6.1f} s  " + tr.describe(r)
    assert r["ok"], tr.describe(r)


def test_cached_workplane_illuminance(candela_bin):
    name = "office"
    s = rr.SCENES[name]
    ref = np.loadtxt(REF / f"{name}.lux.txt")
    pts = (s["dir"] / s["points"]).read_text()
    n = len(ref)
    vals = []
    for seed in (1, 2, 3, 4):
        cmd = [str(candela_bin), "trace", str(s["dir"] / s["mgf"]), "-I", "--lux", "--spp", "4096",
               "--seed", str(seed), *s["candela_sky"], "-aa", "0.1", "-ad", "16384", "-as", "4096",
               "-ab", "9"]
        proc = subprocess.run(cmd, input=pts, capture_output=True, text=True)
        assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
        assert "ambient cache: 63 records" in proc.stderr, proc.stderr
        vals.append(np.array(proc.stdout.split(), float))
    vals = np.array(vals)
    assert vals.shape == (4, n)
    ours = vals.mean(axis=0)
    ours_sig = vals.std(axis=0, ddof=1) / 2 / np.maximum(ours, 1e-30)
    ref_lux, ref_sig = ref[:, 6], ref[:, 7] / ref[:, 6]
    dev = ours / ref_lux - 1
    tol = tr.TOL_LUX + tr.K_SIGMA * np.hypot(ref_sig, ours_sig)
    RESULTS["office lux"] = (f"office lux cached: {n} points, mean dev {dev.mean() * 100:+.2f} %, worst |dev| "
                             f"{np.abs(dev).max() * 100:.2f} %, median tol {np.median(tol) * 100:.2f} %")
    assert abs(dev.mean()) < tr.TOL_LUX
    bad = np.abs(dev) > tol
    assert not bad.any(), f"{bad.sum()} of {n} points off; worst {np.abs(dev).max() * 100:.1f} %"


def test_radiance_cache_bias_beside_ours(candela_bin, tmp_path):
    """rpict -aa .1 (Radiance's cache) and ours at the same settings, both against the -aa 0
    reference of the cornell box: each one's bias is reported; ours must stay within 2 %."""
    name = "cornell"
    s = rr.SCENES[name]
    info, ref_lum = tr.reference(name)
    env = rr.radiance_env()
    oct_name, _ = rr.build_octree(name, tmp_path, env)
    rad = tmp_path / "rpict_cache.hdr"
    cmd = ["rpict", "-vf", str(s["dir"] / s["vf"]), "-x", str(s["x"]), "-y", str(s["y"]),
           "-aa", "0.1", "-ad", "768", "-as", "256", "-ar", "256", "-ab", "8", "-lr", "-10",
           "-lw", "1e-4", "-ps", "1", "-pj", "1", "-dj", "0.7", "-ds", "0.05", "-dt", "0",
           "-st", "0", oct_name]
    rad.write_bytes(rr.sh(cmd, tmp_path, env))
    theirs = tr.picture_luminance(rad).mean() / ref_lum.mean() - 1
    out = tmp_path / "ours.hdr"
    render(candela_bin, name, 1, out, ["-q"])
    ours = tr.picture_luminance(out).mean() / ref_lum.mean() - 1
    RESULTS["bias"] = (f"cornell -aa 0.1 -ad 768 -as 256 -ar 256: rpict bias {theirs * 100:+.2f} %, "
                       f"candela bias {ours * 100:+.2f} %")
    assert abs(ours) < tr.TOL_MEAN, RESULTS["bias"]


def test_independent_of_thread_count(candela_bin, tmp_path):
    outs = []
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        out = tmp_path / f"t{threads}.hdr"
        amb = tmp_path / f"t{threads}.amb"
        render(candela_bin, "cornell", 5, out, ["-q", "-af", str(amb)], env=env, size=(32, 32))
        outs.append((out.read_bytes(), amb.read_bytes()))
    assert outs[0][1] == outs[1][1], "the ambient file depends on the thread count"
    assert outs[0][0] == outs[1][0], "the picture depends on the thread count"


def ambient_counts(proc):
    """(records, from the file, added, computed, hemisphere rays in millions) of a run's
    "ambient cache: N records (L from the file, A new of C computed), S s, R M hemisphere
    rays, ..." line."""
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith("ambient cache:")][0]
    w = line.replace("(", "").replace(")", "").replace(",", "").split()
    return int(w[2]), int(w[4]), int(w[8]), int(w[11]), float(w[15])


def test_ambient_file_is_reused_by_another_view(candela_bin, tmp_path):
    """A first view writes the file; a zoomed-in view and a view from 5 cm to the side read it.
    Against a fresh render of the same view, the zoomed view needs no new records (its
    surfaces are a subset) and the moved one computes at most a quarter of them; both trace
    at most a quarter of the hemisphere rays."""
    name = "cornell"
    s = rr.SCENES[name]
    amb = tmp_path / "cornell.amb"
    size = (128, 128)
    render(candela_bin, name, 1, tmp_path / "a.hdr", ["-af", str(amb)], size=size)
    assert amb.is_file()
    view = (s["dir"] / s["vf"]).read_text().split()
    vp = view.index("-vp")
    moved = view[:]
    moved[vp + 1] = f"{float(view[vp + 1]) + 0.05:g}"
    vf_moved = tmp_path / "moved.vf"
    vf_moved.write_text(" ".join(moved) + "\n")
    lines = []
    for label, extra, limit in (("zoomed", ["-vh", "40", "-vv", "40"], 0.01), ("moved", ["-vf", str(vf_moved)], 0.25)):
        fresh = ambient_counts(render(candela_bin, name, 1, tmp_path / f"{label}_fresh.hdr", extra, size=size))
        copy = tmp_path / f"{label}.amb"
        copy.write_bytes(amb.read_bytes())
        reused = ambient_counts(render(candela_bin, name, 1, tmp_path / f"{label}.hdr", [*extra, "-af", str(copy)], size=size))
        new_share = reused[2] / fresh[2]
        ray_share = reused[4] / fresh[4]
        lines.append(f"{label} view: {reused[2]} new records against {fresh[2]} fresh ({(1 - new_share) * 100:.1f} % reused), "
                     f"{ray_share * 100:.1f} % of the fresh run's hemisphere rays")
        assert reused[1] > 0
        assert new_share <= limit and ray_share <= max(limit, 0.25), lines[-1]
    RESULTS["file"] = "; ".join(lines)


def test_ambient_file_refusals(candela_bin, tmp_path):
    amb = tmp_path / "c.amb"
    render(candela_bin, "cornell", 1, tmp_path / "a.hdr", ["-q", "-af", str(amb)], size=(16, 16))
    s = rr.SCENES["glossy_metal"]
    cmd = [str(candela_bin), "render", str(s["dir"] / s["mgf"]), "-o", str(tmp_path / "g.hdr"),
           "-x", "16", "-y", "16", "--spp", "1", "-vf", str(s["dir"] / s["vf"]), *AMB, "-af", str(amb)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode != 0 and "another scene" in proc.stderr, proc.stderr
    # Other settings.
    proc = subprocess.run([str(candela_bin), "render", str(rr.SCENES["cornell"]["dir"] / "cornell.mgf"),
                           "-o", str(tmp_path / "c2.hdr"), "-x", "16", "-y", "16", "--spp", "1",
                           *tr.LIKE_RADIANCE, "-aa", "0.2", "-ab", "2", "-af", str(amb)],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "other ambient settings" in proc.stderr, proc.stderr
    # Truncated.
    data = amb.read_bytes()
    cut = tmp_path / "cut.amb"
    cut.write_bytes(data[: len(data) - 40])
    proc = subprocess.run([str(candela_bin), "render", str(rr.SCENES["cornell"]["dir"] / "cornell.mgf"),
                           "-o", str(tmp_path / "c3.hdr"), "-x", "16", "-y", "16", "--spp", "1",
                           *tr.LIKE_RADIANCE, *AMB, "-af", str(cut)], capture_output=True, text=True)
    assert proc.returncode != 0 and "truncated or damaged" in proc.stderr, proc.stderr
    assert not (tmp_path / "c3.hdr").exists()


@pytest.mark.parametrize("opts, word", [
    (["-aa", "-0.1"], "-aa"),
    (["-aa", "0.1", "-ad", "0"], "-ad"),
    (["-aa", "0.1", "-ar", "99999999"], "-ar"),
    (["-aa", "0.1", "-ab", "0"], "-ab 0"),
    (["--ambient-cache", "-aa", "0"], "-aa 0"),
])
def test_bad_ambient_options(candela_bin, tmp_path, opts, word):
    proc = subprocess.run([str(candela_bin), "render", str(rr.SCENES["cornell"]["dir"] / "cornell.mgf"),
                           "-o", str(tmp_path / "x.hdr"), "-x", "8", "-y", "8", "--spp", "1", *opts],
                          capture_output=True, text=True)
    assert proc.returncode != 0
    assert word in proc.stderr, proc.stderr
    assert "panicked" not in proc.stderr


def test_ambient_bounces_beside_bounces(candela_bin, tmp_path):
    """-ab and --bounces are separate options (-ab replaces --bounces when the cache is on)."""
    out = tmp_path / "x.hdr"
    proc = subprocess.run([str(candela_bin), "render", str(rr.SCENES["cornell"]["dir"] / "cornell.mgf"),
                           "-o", str(out), "-x", "8", "-y", "8", "--spp", "1", "--bounces", "10",
                           *AMB], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "-ab 9" in out.read_bytes().decode("latin-1").split("\n\n")[0]


def pytest_terminal_summary_lines():
    return list(RESULTS.values())
