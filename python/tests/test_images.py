"""candela.read / candela.write against the formats' own decoders: Radiance's pvalue
(bit-exact) and imagecodecs' RGBE codec (within its half step), tifffile, the OpenEXR
binding, an independent numpy reading of PFM and OpenCV; writers round-trip bit-exactly
where the format is lossless; bad input raises clear exceptions."""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest

import candela
from conftest import CORPUS, pvalue_pixels

RADIANCE_FILES = sorted(p.name for p in (CORPUS / "radiance").iterdir())
# Read by no referee (see conformance/test_hdr_corpus.py): refused with these messages.
REFUSED = {"oiio_bomb-40000.hdr": "exceeds the limit", "oiio_crash-res.hdr": "not an image in a known format"}


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


@pytest.mark.parametrize("name", RADIANCE_FILES)
def test_radiance_pictures_read_as_pvalue_decodes_them(name, radiance_bin, radiance_env):
    path = CORPUS / "radiance" / name
    if name in REFUSED:
        with pytest.raises(candela.CandelaError, match=REFUSED[name]):
            candela.read(path)
        return
    ref = pvalue_pixels(radiance_bin, radiance_env, path)
    assert ref is not None, f"pvalue cannot read {name}"
    img = candela.read(path)
    assert img.format == "radiance"
    np.testing.assert_array_equal(bits(candela.decode(path.read_bytes()).pixels), bits(img.pixels))
    assert img.pixels.dtype == np.float32 and img.pixels.flags.c_contiguous
    assert img.pixels.shape == ref.shape
    np.testing.assert_array_equal(bits(img.pixels), bits(ref), err_msg=name)


def test_rgbe_second_referee_imagecodecs_within_half_a_step():
    """imagecodecs decodes mantissa m as m·2^(e-136), Radiance as (m+0.5)·2^(e-136): the
    two differ by half a step 2^(e-137), within one step of the pixel's largest
    component's 8-bit mantissa (pictures with unnormalised mantissas below 128 included)."""
    imagecodecs = pytest.importorskip("imagecodecs")
    n = 0
    for name in RADIANCE_FILES:
        path = CORPUS / "radiance" / name
        if name in REFUSED:
            continue
        head = path.read_bytes()[:4096]
        if not re.search(rb"\n-Y \d+ \+X \d+\n", head):
            continue  # imagecodecs reads the standard orientation only
        try:
            ref = imagecodecs.rgbe_decode(path.read_bytes())
        except Exception:  # noqa: BLE001 (its codec refuses some old encodings)
            continue
        ours = candela.read(path).pixels
        assert ours.shape == ref.shape, name
        top = ours.max(axis=2, keepdims=True).astype(np.float64)
        # One 8-bit mantissa step of the largest component: 2^(floor(log2 max) - 7).
        bound = np.exp2(np.floor(np.log2(np.maximum(top, 1e-38))) - 7)
        assert np.all(np.abs(ours - ref) <= bound), name
        n += 1
    assert n >= 10, f"only {n} pictures compared"


def parse_pfm(path) -> tuple[np.ndarray, float]:
    """The samples of a PFM read with numpy (bottom row first in the file)."""
    data = path.read_bytes()
    m = re.match(rb"(P[Ff])\s+(\d+)\s+(\d+)\s+(\S+)\s", data)
    kind, w, h, scale = m.group(1), int(m.group(2)), int(m.group(3)), float(m.group(4))
    c = 3 if kind == b"PF" else 1
    dtype = "<f4" if scale < 0 else ">f4"
    a = np.frombuffer(data[m.end() : m.end() + 4 * w * h * c], dtype=dtype).reshape(h, w, c)
    return a[::-1].astype(np.float32), scale


@pytest.mark.parametrize("name", sorted(p.name for p in (CORPUS / "pfm").iterdir()))
def test_pfm_reads_as_numpy_and_opencv(name):
    path = CORPUS / "pfm" / name
    ref, scale = parse_pfm(path)
    img = candela.read(path)
    assert img.format == "pfm"
    np.testing.assert_array_equal(bits(img.pixels), bits(ref))
    assert img.exposure == pytest.approx(1 / abs(scale))
    if abs(scale) == 1 and ref.shape[2] == 3:
        cv2 = pytest.importorskip("cv2")
        bgr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(bits(img.pixels), bits(bgr[..., ::-1]))


def test_float_tiff_reads_as_tifffile():
    tifffile = pytest.importorskip("tifffile")
    n = 0
    for path in sorted((CORPUS / "tiff").iterdir()):
        with tifffile.TiffFile(path) as t:
            page = t.pages[0]
            if page.dtype is None or page.dtype.kind != "f" or int(page.compression) in (34676, 34677):
                continue
            ref = page.asarray()
            if int(page.planarconfig) == 2 and ref.ndim == 3:
                ref = np.moveaxis(ref, 0, -1)
        if ref.ndim == 2:
            ref = ref[..., None]
        img = candela.read(path)
        assert img.format == "tiff"
        assert img.pixels.shape[:2] == ref.shape[:2], path.name
        # float64 files are rounded to float32 by both sides the same way.
        np.testing.assert_array_equal(bits(img.pixels), bits(ref[..., : img.channels].astype(np.float32)), path.name)
        n += 1
    assert n >= 4


EXR_FILES = ["GammaChart.exr", "RgbRampsDiagonal.exr", "SquaresSwirls.exr",
             "AllHalfValues.exr", "BrightRingsNanInf.exr", "Chromaticities_Rec709.exr", "WideColorGamut.exr"]


@pytest.mark.parametrize("name", EXR_FILES)
def test_openexr_reads_as_the_openexr_library(name):
    OpenEXR = pytest.importorskip("OpenEXR")
    path = CORPUS / "openexr" / name
    with OpenEXR.File(str(path), separate_channels=True) as f:
        part = f.parts[0]
        ch = {k: np.array(v.pixels) for k, v in part.channels.items()}
        header = dict(part.header)
    ref = np.stack([ch[c] for c in "RGB"] + ([ch["A"]] if "A" in ch else []), -1).astype(np.float32)
    img = candela.read(path)
    assert img.format == "openexr"
    assert img.pixels.shape == ref.shape
    finite = np.isfinite(ref)
    np.testing.assert_array_equal(np.isnan(img.pixels), np.isnan(ref))
    np.testing.assert_array_equal(bits(img.pixels[finite]), bits(ref[finite]))
    np.testing.assert_array_equal(img.pixels[np.isinf(ref)], ref[np.isinf(ref)])
    if "chromaticities" in header:
        c = header["chromaticities"]
        want = np.array(c, dtype=float).reshape(4, 2)
        got = np.array([*img.primaries, img.white])
        np.testing.assert_allclose(got, want, atol=1e-6)


@pytest.fixture
def random_rgb() -> np.ndarray:
    rng = np.random.default_rng(23)
    a = rng.lognormal(0, 3, (37, 53, 3)).astype(np.float32)
    a[0, 0] = 0
    a[1, 1] = [1e-30, 3e20, 0.5]
    return a


@pytest.mark.parametrize("compression", ["float-zip", "float-none", "float-piz", "float-rle", "float-zips"])
def test_exr_writer_round_trips_and_openexr_agrees(tmp_path, random_rgb, compression):
    OpenEXR = pytest.importorskip("OpenEXR")
    path = tmp_path / "a.exr"
    candela.write(path, candela.Image(random_rgb, primaries="srgb"), compression=compression)
    back = candela.read(path)
    np.testing.assert_array_equal(bits(back.pixels), bits(random_rgb))
    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = {k: np.array(v.pixels) for k, v in f.parts[0].channels.items()}
    np.testing.assert_array_equal(bits(np.stack([ch[c] for c in "RGB"], -1)), bits(random_rgb))


def test_exr_keeps_nan_and_infinity(tmp_path, random_rgb):
    a = random_rgb.copy()
    a[2, 3] = [np.nan, np.inf, -np.inf]
    candela.write(tmp_path / "n.exr", a)
    np.testing.assert_array_equal(bits(candela.read(tmp_path / "n.exr").pixels), bits(a))


@pytest.mark.parametrize("compression", ["float", "float-deflate", "float-lzw"])
def test_float_tiff_writer_round_trips_and_tifffile_agrees(tmp_path, random_rgb, compression):
    tifffile = pytest.importorskip("tifffile")
    path = tmp_path / "a.tif"
    candela.write(path, random_rgb, compression=compression)
    np.testing.assert_array_equal(bits(candela.read(path).pixels), bits(random_rgb))
    np.testing.assert_array_equal(bits(tifffile.imread(path)), bits(random_rgb))


@pytest.mark.parametrize("endian", ["little", "big"])
def test_pfm_writer_round_trips(tmp_path, random_rgb, endian):
    path = tmp_path / "a.pfm"
    candela.write(path, random_rgb, compression=endian)
    np.testing.assert_array_equal(bits(candela.read(path).pixels), bits(random_rgb))
    ref, _ = parse_pfm(path)
    np.testing.assert_array_equal(bits(ref), bits(random_rgb))


@pytest.mark.parametrize("compression", ["rle", "flat", "old"])
def test_rgbe_writer_is_exact_on_its_own_values_and_pvalue_agrees(tmp_path, random_rgb, radiance_bin,
                                                                    radiance_env, compression):
    """RGBE quantises; values that came out of an RGBE file go back in unchanged."""
    first = tmp_path / "a.hdr"
    candela.write(first, random_rgb, compression=compression)
    once = candela.read(first)
    np.testing.assert_array_equal(bits(once.pixels), bits(pvalue_pixels(radiance_bin, radiance_env, first)))
    second = tmp_path / "b.hdr"
    candela.write(second, once, compression=compression)
    np.testing.assert_array_equal(bits(candela.read(second).pixels), bits(once.pixels))


def test_metadata_round_trips_through_radiance_header(tmp_path, random_rgb, radiance_bin, radiance_env):
    img = candela.Image(random_rgb, primaries="srgb", exposure=0.5,
                        view="-vtv -vp 1 2 3 -vd 0 1 0 -vu 0 0 1 -vh 60 -vv 40",
                        header=["my-tool -a 1 scene.mgf"])
    path = tmp_path / "m.hdr"
    img.write(path)
    back = candela.read(path)
    assert back.exposure == 0.5
    assert back.view.startswith("-vtv -vp 1 2 3")
    assert "my-tool -a 1 scene.mgf" in back.header
    np.testing.assert_allclose(np.array(back.primaries), np.array(img.primaries), atol=1e-4)
    assert back.colorimetry_source == "from the PRIMARIES line"
    info = subprocess.run([str(radiance_bin / "getinfo"), str(path)], capture_output=True, text=True,
                          env=radiance_env).stdout
    assert "EXPOSURE=" in info and "VIEW=" in info and "my-tool -a 1 scene.mgf" in info


def test_luminance_in_cd_per_m2_against_colour(random_rgb):
    colour = pytest.importorskip("colour")
    img = candela.Image(random_rgb, primaries="srgb", exposure=2.0)
    srgb = colour.RGB_COLOURSPACES["sRGB"]
    # The matrix derived from the primaries (colour's sRGB holds the rounded published one).
    npm = colour.normalised_primary_matrix(srgb.primaries, srgb.whitepoint)
    y = random_rgb.astype(np.float64) @ npm[1]
    np.testing.assert_allclose(img.luminance(), y * 179 / 2.0, rtol=1e-6, atol=1e-30)
    xyz = img.converted("xyz")
    assert xyz.is_xyz
    np.testing.assert_allclose(xyz.pixels[..., 1], y, rtol=1e-5, atol=1e-30)


def test_missing_and_broken_files_raise_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.hdr"):
        candela.read(tmp_path / "nope.hdr")
    (tmp_path / "junk.hdr").write_bytes(b"not a picture at all")
    with pytest.raises(candela.CandelaError, match="junk.hdr"):
        candela.read(tmp_path / "junk.hdr")
    truncated = tmp_path / "cut.hdr"
    candela.write(truncated, np.ones((40, 40, 3), np.float32))
    truncated.write_bytes(truncated.read_bytes()[:200])
    with pytest.raises(candela.CandelaError, match="cut.hdr"):
        candela.read(truncated)
    with pytest.raises(OSError):
        candela.write(tmp_path / "no-such-dir" / "a.hdr", np.ones((2, 2, 3), np.float32))
    assert not (tmp_path / "no-such-dir").exists()


def test_bad_arrays_raise_clear_errors(tmp_path):
    good = np.ones((4, 5, 3), np.float32)
    with pytest.raises(TypeError, match="float32"):
        candela.write(tmp_path / "a.exr", good.astype(np.float64))
    with pytest.raises(ValueError, match="shape"):
        candela.write(tmp_path / "a.exr", np.ones((4, 5, 2), np.float32))
    with pytest.raises(ValueError, match="C-contiguous"):
        candela.write(tmp_path / "a.exr", np.ones((4, 10, 3), np.float32)[:, ::2])
    nan = good.copy()
    nan[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"pixels\[1, 2, 0\] is NaN"):
        candela.write(tmp_path / "a.hdr", nan)
    assert not (tmp_path / "a.hdr").exists()
    with pytest.raises(candela.CandelaError, match="compression"):
        candela.write(tmp_path / "a.exr", good, compression="bogus")
    with pytest.raises(candela.CandelaError, match="format"):
        candela.write(tmp_path / "a.unknown", good)
    with pytest.raises(ValueError, match="quality"):
        candela.write(tmp_path / "a.jpg", good, quality=0)


def test_grey_and_alpha_images(tmp_path):
    rng = np.random.default_rng(5)
    grey = rng.uniform(0, 10, (6, 7)).astype(np.float32)
    candela.write(tmp_path / "g.pfm", grey)
    back = candela.read(tmp_path / "g.pfm")
    assert back.pixels.shape == (6, 7, 1)
    np.testing.assert_array_equal(bits(back.pixels[..., 0]), bits(grey))
    rgba = rng.uniform(0, 1, (6, 7, 4)).astype(np.float32)
    candela.write(tmp_path / "a.exr", rgba)
    np.testing.assert_array_equal(bits(candela.read(tmp_path / "a.exr").pixels), bits(rgba))


def test_ldr_writers(tmp_path):
    from PIL import Image as PILImage

    ramp = np.linspace(0, 1, 256, dtype=np.float32)
    a = np.repeat(np.stack([ramp] * 3, -1)[None], 4, axis=0)
    candela.write(tmp_path / "r.png", candela.Image(a, primaries="srgb"))
    png = np.asarray(PILImage.open(tmp_path / "r.png"))
    assert png.shape == (4, 256, 3) and png.dtype == np.uint8
    # sRGB encoding of the ramp, as the standard's formula gives it.
    want = np.where(ramp <= 0.0031308, 12.92 * ramp, 1.055 * ramp ** (1 / 2.4) - 0.055)
    assert np.max(np.abs(png[0, :, 1] - np.round(want * 255))) <= 1
