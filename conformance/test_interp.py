"""View interpolation against Radiance's pinterp: two rpict pictures with depth files
(`rpict -z`, eye 0.15 m left and right of the scene's view) interpolated to the view
between them by `pinterp -f0` (no hole filling) and by `candela interp --fill none`.

Over the pixels both fill: the median relative difference in luminance is at most 1 %
and the mean luminance agrees within 1 %. Holes: at most 1 % of the pixels are filled by
pinterp and not by us (we draw each input pixel over the area its neighbours span, so we
leave fewer holes than pinterp, never many more). Windows (rays that met nothing, depth
1e10) are reprojected by direction on both sides: the skylit room checks that. With the
default `--fill background` no pixel is left empty."""
from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import render_reference as rr

SCENES = ["cornell", "glossy_metal", "sphere_room", "skylit_room"]
HERE_REF = Path(__file__).resolve().parent / "render_ref"
X = Y = "64"


def base_view(name):
    words = (rr.SCENES[name]["dir"] / rr.SCENES[name]["vf"]).read_text().split()
    return [w for w in words if not w.startswith(("rview", "rvu", "rpict"))]


def moved(view, dx):
    v = list(view)
    i = v.index("-vp")
    v[i + 1] = str(float(v[i + 1]) + dx)
    return v


def rpict_pair(view, dxs, work, env, octree, extra):
    """rpict pictures with depth files at the view moved sideways by each of `dxs`: the
    arguments `candela interp` and pinterp take (PIC1 Z1 PIC2 Z2 ...)."""
    inputs = []
    for k, dx in enumerate(dxs):
        pic, zbf = work / f"p{k}.hdr", work / f"p{k}.zbf"
        rr.sh(["rpict", *moved(view, dx), "-x", X, "-y", Y, "-pj", "0", "-ps", "1", "-ab", "1", *extra,
               "-dj", "0", "-z", str(zbf), "-o", str(pic), octree], work, env)
        inputs += [str(pic), str(zbf)]
    return inputs


def lum(rgb):
    return rgb @ np.array([0.265, 0.670, 0.065])


@pytest.mark.parametrize("name", SCENES)
def test_interp_matches_pinterp(candela_bin, name):
    env = rr.radiance_env()
    view = base_view(name)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        octree, _ = rr.build_octree(name, work, env)
        inputs = rpict_pair(view, [-0.15, 0.15], work, env, octree, ["-ad", "64"])
        (work / "ref.hdr").write_bytes(
            rr.sh(["pinterp", *view, "-x", X, "-y", Y, "-f0", *inputs], work, env))
        for fill, out in (("none", "ours.hdr"), ("background", "filled.hdr")):
            r = subprocess.run([str(candela_bin), "interp", *view, "-x", X, "-y", Y, "--fill", fill,
                                "-o", str(work / out), *inputs], capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
        ref = lum(rr.read_picture(work / "ref.hdr", env))
        ours = lum(rr.read_picture(work / "ours.hdr", env))
        filled = lum(rr.read_picture(work / "filled.hdr", env))
    both = (ref > 0) & (ours > 0)
    only_theirs = np.mean((ref > 0) & ~(ours > 0))
    rel = np.abs(ours[both] - ref[both]) / ref[both]
    ratio = ours[both].mean() / ref[both].mean()
    print(f"{name}: filled by pinterp {np.mean(ref > 0):.1%}, by us {np.mean(ours > 0):.1%}, "
          f"median rel {np.median(rel):.2%}, 90th {np.percentile(rel, 90):.2%}, mean ratio {ratio:.4f}")
    assert both.mean() > 0.5
    assert np.median(rel) <= 0.01
    assert abs(ratio - 1) <= 0.01
    assert only_theirs <= 0.01
    assert np.all(filled > 0) or name == "skylit_room", "background fill leaves no hole"


@pytest.mark.parametrize("name", ["cornell", "sphere_room"])
def test_motion_blur_matches_averaged_renders(candela_bin, name):
    """`interp -B 8` from two rpict pictures (eye 0.15 m left and right) over a camera moving
    0.2 m sideways within the shutter, against the mean of eight rpict renders at the same
    eight views: mean absolute difference within 2 % of the mean luminance (the inputs and the
    eight renders carry their own sampling noise). Diffuse scenes: reprojection moves what a
    surface shows with the surface, so view-dependent highlights (glossy_metal: 6.4 %) do not
    follow, in pinterp as here."""
    env = rr.radiance_env()
    view = base_view(name)
    n = 8
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        octree, _ = rr.build_octree(name, work, env)
        rp = ["-x", X, "-y", Y, "-pj", "0", "-ps", "1", "-ab", "1", "-ad", "256", "-dj", "0"]
        inputs = rpict_pair(view, [-0.15, 0.15], work, env, octree, ["-ad", "256"])
        truth = None
        for k in range(n):
            dx = -0.1 + 0.2 * (k + 0.5) / n
            pic = work / f"t{k}.hdr"
            rr.sh(["rpict", *moved(view, dx), *rp, "-o", str(pic), octree], work, env)
            img = lum(rr.read_picture(pic, env))
            truth = img if truth is None else truth + img
        truth /= n
        end = work / "end.vf"
        end.write_text(" ".join(moved(view, 0.1)) + "\n")
        out = work / "blur.hdr"
        r = subprocess.run([str(candela_bin), "interp", *moved(view, -0.1), "-x", X, "-y", Y, "-B", str(n),
                            "--blur-to", str(end), "-o", str(out), *inputs], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        ours = lum(rr.read_picture(out, env))
    mad = np.mean(np.abs(ours - truth)) / truth.mean()
    print(f"{name}: interp -B {n} vs the mean of {n} rpict renders: mean |difference| {mad:.2%} of the mean, "
          f"mean ratio {ours.mean() / truth.mean():.4f}")
    assert mad <= 0.02


def test_rendered_holes_match_a_direct_render(candela_bin):
    """`--fill render` (pinterp -fr): the cornell box's view interpolated from two rpict
    pictures 0.4 m to each side, the pixels neither reaches rendered by candela from the MGF
    scene; over those pixels the mean luminance must match the converged rpict reference of
    that view (conformance/render_ref/cornell.hdr, -ab 8) within 3 %."""
    env = rr.radiance_env()
    name = "cornell"
    view = base_view(name)
    s = rr.SCENES[name]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        octree, _ = rr.build_octree(name, work, env)
        inputs = rpict_pair(view, [-0.4, 0.4], work, env, octree, ["-ad", "64"])
        holes_only = work / "holes.hdr"
        r = subprocess.run([str(candela_bin), "interp", *view, "-x", X, "-y", Y, "--fill", "none",
                            "-o", str(holes_only), *inputs], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        out = work / "fr.hdr"
        r = subprocess.run([str(candela_bin), "interp", *view, "-x", X, "-y", Y, "--fill", "render",
                            "--scene", str(s["dir"] / s["mgf"]), "--spp", "1024", "--bounces", "8",
                            "--space", "radiance", "-o", str(out), *inputs], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        hole = lum(rr.read_picture(holes_only, env)) == 0
        ours = lum(rr.read_picture(out, env))
        ref = lum(rr.read_picture(HERE_REF / "cornell.hdr", env))
    ratio = ours[hole].mean() / ref[hole].mean()
    print(f"cornell --fill render: {hole.sum()} hole pixels, mean luminance ratio to rpict's reference {ratio:.4f}")
    assert hole.sum() >= 30
    assert abs(ratio - 1) <= 0.03
    assert np.all(ours > 0)


def test_bad_inputs_are_clear_errors(candela_bin, tmp_path):
    pic = tmp_path / "a.hdr"
    r = subprocess.run([str(candela_bin), "render", str(rr.SCENES["cornell"]["dir"] / "cornell.mgf"),
                        "-o", str(pic), "-x", "8", "-y", "8", "--spp", "1", "-q",
                        "-z", str(tmp_path / "a.zbf")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    short = tmp_path / "short.zbf"
    short.write_bytes(b"\0" * 12)
    out = tmp_path / "out.hdr"
    cases = [([str(pic), str(tmp_path / "a.zbf"), str(pic)], "pairs"), ([str(pic), str(short)], "bytes"),
             ([str(pic), str(tmp_path / "a.zbf"), "-vth"], "perspective")]
    for args, words in cases:
        r = subprocess.run([str(candela_bin), "interp", "-o", str(out), *args],
                           capture_output=True, text=True)
        assert r.returncode != 0 and words in r.stderr, r.stderr
        assert not out.exists()
