"""Scenes, renders, traces, tone mapping and false colour from Python against the CLI
(the same library calls: results must be identical), `render --tile` + `stitch`
bit-identical to the whole render, and bad input."""

from __future__ import annotations

import pickle
import subprocess

import numpy as np
import pytest

import candela
from conftest import SCENES

SCENE = SCENES / "cornell.mgf"
VIEW = "-vtv -vp 1 0.05 1 -vd 0 1 0 -vu 0 0 1 -vh 70 -vv 70"
OPTS = dict(x=48, y=40, spp=6, seed=11)


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


def run(args, cwd=None, check=True):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, cwd=cwd, check=check)


@pytest.fixture(scope="module")
def scene():
    return candela.Scene(SCENE)


@pytest.fixture(scope="module")
def whole(scene):
    return candela.render(scene, VIEW, **OPTS)


def test_render_equals_the_cli(whole, candela_bin, tmp_path):
    out = tmp_path / "cli.exr"
    run([candela_bin, "render", SCENE, *VIEW.split(), "-x", 48, "-y", 40, "--spp", 6, "--seed", 11, "-q",
         "-o", out])
    cli = candela.read(out)
    assert whole.pixels.shape == cli.pixels.shape == (40, 40, 3)
    np.testing.assert_array_equal(bits(whole.pixels), bits(cli.pixels))
    assert whole.pixels.max() > 0
    np.testing.assert_allclose(np.array(whole.primaries), np.array(candela.space_chromaticities("srgb")[0]))
    assert whole.view == cli.view
    assert whole.samples.shape == (40, 40) and np.all(whole.samples == 6)


def test_rows_hold_the_pixels_of_the_whole_render(scene, whole):
    part = candela.render(scene, VIEW, rows=(7, 23), **OPTS)
    np.testing.assert_array_equal(bits(part.pixels), bits(whole.pixels[7:23]))
    noisy = dict(OPTS, spp=32)
    full = candela.render(scene, VIEW, noise=0.3, **noisy)
    strip = candela.render(scene, VIEW, noise=0.3, rows=(0, 9), **noisy)
    np.testing.assert_array_equal(bits(strip.pixels), bits(full.pixels[:9]))
    np.testing.assert_array_equal(strip.samples, full.samples[:9])
    assert full.samples.min() < 32  # adaptive sampling stopped some pixels early
    with pytest.raises(candela.CandelaError, match="denoise"):
        candela.render(scene, VIEW, rows=(0, 4), denoise=True, **OPTS)


def test_cli_tiles_stitch_bit_identically(candela_bin, tmp_path):
    common = [SCENE, *VIEW.split(), "-x", 50, "-y", 50, "--spp", 4, "--noise", 0.2, "--seed", 5, "-q"]
    run([candela_bin, "render", *common, "-o", tmp_path / "full.hdr"])
    for i in (1, 2, 3):
        run([candela_bin, "render", *common, "--tile", f"{i}/3", "-o", tmp_path / f"part_{i}.hdr"])
    run([candela_bin, "stitch", tmp_path / "part_3.hdr", tmp_path / "part_1.hdr", tmp_path / "part_2.hdr",
         "-o", tmp_path / "st.hdr"])
    full, st = candela.read(tmp_path / "full.hdr"), candela.read(tmp_path / "st.hdr")
    np.testing.assert_array_equal(bits(st.pixels), bits(full.pixels))
    assert st.view == full.view
    # The encoded scanlines are the same bytes.
    body = lambda p: p.read_bytes().split(b"\n-Y 50 +X 50\n", 1)[1]  # noqa: E731
    assert body(tmp_path / "st.hdr") == body(tmp_path / "full.hdr")
    assert any(line.startswith("candela stitch") for line in st.header)
    assert any(line.startswith("candela render") for line in st.header)
    part = candela.read(tmp_path / "part_2.hdr")
    assert any(line.startswith("CANDELA_TILE= 2 3") for line in part.header) and part.view is None
    # Mismatched parts are refused with a reason.
    run([candela_bin, "render", *common[:-3], "--seed", 6, "-q", "--tile", "2/3", "-o", tmp_path / "other.hdr"])
    cases = {
        "missing": [tmp_path / "part_1.hdr", tmp_path / "part_3.hdr"],
        "both strip": [tmp_path / "part_1.hdr", tmp_path / "part_1.hdr", tmp_path / "part_3.hdr"],
        "header lines": [tmp_path / "part_1.hdr", tmp_path / "other.hdr", tmp_path / "part_3.hdr"],
        "not a strip": [tmp_path / "full.hdr"],
    }
    for want, parts in cases.items():
        p = run([candela_bin, "stitch", *parts, "-o", tmp_path / "bad.hdr"], check=False)
        assert p.returncode == 2 and want in p.stderr, (want, p.stderr)
        assert not (tmp_path / "bad.hdr").exists()
    p = run([candela_bin, "render", *common, "--tile", "2/3", "--denoise", "-o", tmp_path / "d.hdr"], check=False)
    assert p.returncode == 2 and "denoise" in p.stderr
    p = run([candela_bin, "render", *common, "--tile", "4/3", "-o", tmp_path / "d.hdr"], check=False)
    assert p.returncode == 2 and "I/N" in p.stderr


def sensor_grid(n):
    g = np.linspace(0.2, 1.8, n)
    x, y = np.meshgrid(g, g)
    return np.c_[x.ravel(), y.ravel(), np.full(n * n, 0.01), np.zeros(n * n), np.zeros(n * n), np.ones(n * n)]


def test_irradiance_and_trace_equal_the_cli(scene, candela_bin, tmp_path):
    pts = sensor_grid(5)
    e = candela.irradiance(scene, pts, spp=64, seed=3)
    assert e.shape == (25, 3) and e.dtype == np.float32 and e.max() > 0
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in pts)
    cli = subprocess.run([str(candela_bin), "trace", str(SCENE), "-I", "--spp", "64", "--seed", "3"],
                         input=text, capture_output=True, text=True, check=True).stdout
    ref = np.array([[float(v) for v in line.split()] for line in cli.splitlines()])
    np.testing.assert_allclose(e, ref, rtol=1e-6)  # the CLI prints 7 significant digits
    # Blocks traced apart with their first index give the same numbers.
    part = candela.irradiance(scene, np.ascontiguousarray(pts[10:]), spp=64, seed=3, first=10)
    np.testing.assert_array_equal(bits(part), bits(e[10:]))
    rays = np.c_[pts[:, :3] + [0, 0, 0.5], np.tile([0.0, 0.0, -1.0], (25, 1))]
    radiance = candela.trace(scene, rays, spp=16)
    assert radiance.shape == (25, 3) and np.all(np.isfinite(radiance))


def test_bad_scene_input(tmp_path, scene):
    with pytest.raises(FileNotFoundError, match="nope.mgf"):
        candela.Scene(tmp_path / "nope.mgf")
    bad = tmp_path / "bad.mgf"
    bad.write_text("v a =\n p 0 0\n")
    with pytest.raises(candela.CandelaError, match="bad.mgf"):
        candela.Scene(bad)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\)"):
        candela.irradiance(scene, np.zeros((4, 5)))
    with pytest.raises(TypeError, match="float64"):
        candela.irradiance(scene, np.zeros((4, 6), np.float32))
    with pytest.raises(ValueError, match="C-contiguous"):
        candela.irradiance(scene, np.zeros((4, 12))[:, ::2])
    nan = sensor_grid(2)
    nan[1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        candela.irradiance(scene, nan)
    with pytest.raises(ValueError, match="no length"):
        candela.irradiance(scene, np.zeros((2, 6)))
    with pytest.raises(candela.CandelaError, match="view"):
        candela.render(scene, "-vtq", x=8, y=8)
    with pytest.raises(ValueError, match="sky needs"):
        candela.Scene(SCENE, sky="clear")


def test_scene_pickles_as_its_source(scene, whole):
    again = pickle.loads(pickle.dumps(scene))
    assert again._loaded is None
    np.testing.assert_array_equal(bits(candela.render(again, VIEW, **OPTS).pixels), bits(whole.pixels))
    text = candela.Scene(text=SCENE.read_text(), name="cornell.mgf")
    np.testing.assert_array_equal(bits(candela.render(text, VIEW, **OPTS).pixels), bits(whole.pixels))


def test_tonemap_and_falsecolor_equal_the_cli(whole, candela_bin, tmp_path):
    src = tmp_path / "in.exr"
    whole.write(src)
    out = tmp_path / "tm.exr"
    run([candela_bin, "tonemap", src, out])
    tm = candela.tonemap(candela.read(src))
    np.testing.assert_array_equal(bits(tm.pixels), bits(candela.read(out).pixels))
    assert 0 <= tm.pixels.min() and tm.pixels.max() <= 1.0 + 1e-6
    from PIL import Image as PILImage

    png = tmp_path / "fc.png"
    run([candela_bin, "falsecolor", src, png])
    rgb, scale = candela.falsecolor(candela.read(src))
    assert rgb.shape == (40, 40, 3) and rgb.dtype == np.uint8
    drawn = np.asarray(PILImage.open(png).convert("RGB"))[:40, :40]
    np.testing.assert_array_equal(rgb, drawn)
    assert scale["unit"] == "cd/m²" and scale["max"] > 0
