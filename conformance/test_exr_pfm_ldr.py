"""OpenEXR, PFM and PNG/JPEG conformance of candela-image against the referees.

The Rust side is the example driver ``crates/candela-image/examples/format_roundtrip.rs``:
``write FORMAT RAW OUT [options]`` encodes a raw little-endian float32 image
(``RAW`` + ``RAW.json`` sidecar) with our writer, ``read IN RAW`` decodes any of the
formats with our reader and writes the raw values and metadata back.

Referees:

* OpenEXR: the PyPI ``OpenEXR`` package (the reference C++ library, 3.x). It must read
  our files to the same values and attributes, and we must read what it writes, for
  every compression it offers that the ``exr`` crate implements, half/float/uint,
  scanline and tiled, single and multi-part. Lossy compressions (B44, DWA) are
  compared with OpenEXR's own decoding of the same file.
* PFM: Pillow reads and writes grey ``Pf``; colour ``PF`` has no maintained Python
  reader (imageio only has it through the FreeImage binary), so the referee is an
  independent numpy reading of the Netpbm pfm(5) description (three whitespace
  terminated header tokens, sign of the scale = byte order, rows bottom to top).
* PNG/JPEG: Pillow for 8-bit PNG, grey 16-bit PNG and JPEG; pypng (pure Python) for
  16-bit colour PNG, which Pillow truncates to 8 bits. The expected codes come from
  the IEC 61966-2-1 sRGB curve written out in numpy; colour conversion of non-sRGB
  input from colour-science (``RGB_to_RGB`` without adaptation).

All random data comes from numpy Generators seeded from ``SEED``.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import example_binary

import colour

ROOT = Path(__file__).resolve().parent.parent
SEED = 20260415

OpenEXR = pytest.importorskip("OpenEXR", reason="OpenEXR not installed (conformance/requirements.txt)")
PIL_Image = pytest.importorskip("PIL.Image", reason="Pillow not installed (conformance/requirements.txt)")
png = pytest.importorskip("png", reason="pypng not installed (conformance/requirements.txt)")

SRGB = {"primaries": [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]], "white": [0.3127, 0.3290]}
RADIANCE = {"primaries": [[0.640, 0.330], [0.290, 0.600], [0.150, 0.060]], "white": [1 / 3, 1 / 3]}
REC2020 = {"primaries": [[0.708, 0.292], [0.170, 0.797], [0.131, 0.046]], "white": [0.3127, 0.3290]}
NCH = {"rgb": 3, "rgba": 4, "y": 1}
HALF_MAX = 65504.0


# ---------------------------------------------------------------- fixtures and helpers


@pytest.fixture(scope="session")
def tool():
    """The example binary crates/candela-image/examples/format_roundtrip.rs."""
    return example_binary("format_roundtrip")


def run(tool, *args, ok=True):
    p = subprocess.run([str(tool), *map(str, args)], capture_output=True, text=True)
    assert "panicked" not in p.stderr, p.stderr
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def write_raw(path: Path, data: np.ndarray, channels: str, **meta) -> Path:
    """data: H x W x C float32 (or H x W for grey)."""
    data = np.asarray(data, dtype="<f4")
    h, w = data.shape[:2]
    data.tofile(path)
    path.with_name(path.name + ".json").write_text(
        json.dumps({"width": w, "height": h, "channels": channels, **meta})
    )
    return path


def read_raw(path: Path):
    meta = json.loads(path.with_name(path.name + ".json").read_text())
    c = NCH[meta["channels"]]
    data = np.fromfile(path, dtype="<f4").reshape(meta["height"], meta["width"], c)
    return data, meta


def hdr_values(rng, shape, negatives=True):
    """Values from 1e-4 to 1e4 with a few negatives and exact zeros."""
    v = np.exp(rng.uniform(np.log(1e-4), np.log(1e4), size=shape))
    if negatives:
        v[rng.random(shape) < 0.05] *= -1
    v[rng.random(shape) < 0.02] = 0.0
    return v.astype(np.float32)


def to_half(v):
    """Our writer's rule: finite values clamped to +-65504, then round to nearest even."""
    v = np.where(np.isfinite(v), np.clip(v, -HALF_MAX, HALF_MAX), v)
    return v.astype(np.float16).astype(np.float32)


def exr_channels(path: Path) -> tuple[dict, dict]:
    with OpenEXR.File(str(path), separate_channels=True) as f:
        # Copies: the binding's dicts are emptied when the file closes.
        return dict(f.header()), {k: np.array(v.pixels) for k, v in f.channels().items()}


def srgb_oetf(lin):
    lin = np.clip(np.nan_to_num(np.asarray(lin, dtype=np.float64), nan=0.0), 0.0, 1.0)
    return np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)


def srgb_eotf(v):
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def colour_space(c):
    return colour.RGB_Colourspace(
        "test", np.array(c["primaries"]), np.array(c["white"]), use_derived_matrix_RGB_to_XYZ=True,
        use_derived_matrix_XYZ_to_RGB=True,
    )


# ---------------------------------------------------------------- OpenEXR: ours -> OpenEXR

EXR_WRITE_CASES = [
    (pixel, comp, ch)
    for pixel in ("float", "half")
    for comp in ("none", "rle", "zips", "zip", "piz")
    for ch in ("rgb", "rgba", "y")
]


@pytest.mark.parametrize("pixel,comp,ch", EXR_WRITE_CASES)
def test_openexr_reads_our_files(tool, tmp_path, pixel, comp, ch):
    rng = np.random.default_rng([SEED, EXR_WRITE_CASES.index((pixel, comp, ch))])
    h, w = 37, 53
    data = hdr_values(rng, (h, w, NCH[ch]))
    if pixel == "half":
        data[0, 0, 0] = 1e6  # beyond the half range: clamped
    raw = write_raw(tmp_path / "in.raw", data, ch, colorimetry=SRGB)
    args = ["--compression", comp] + (["--half"] if pixel == "half" else [])
    run(tool, "write", "exr", raw, tmp_path / "o.exr", *args)
    header, chans = exr_channels(tmp_path / "o.exr")
    names = {"rgb": "RGB", "rgba": "RGBA", "y": "Y"}[ch]
    assert sorted(chans) == sorted(names)
    want = to_half(data) if pixel == "half" else data
    want_dtype = np.float16 if pixel == "half" else np.float32
    for k, name in enumerate(names):
        got = chans[name]
        assert got.dtype == want_dtype, name
        np.testing.assert_array_equal(got.astype(np.float32), want[..., k], err_msg=name)
    assert str(header["compression"]).endswith(
        {"none": "NO", "rle": "RLE", "zips": "ZIPS", "zip": "ZIP", "piz": "PIZ"}[comp] + "_COMPRESSION"
    )
    if pixel == "half":
        assert chans[names[0]][0, 0] == np.float16(HALF_MAX)


def test_openexr_sees_our_attributes(tool, tmp_path):
    rng = np.random.default_rng([SEED, 1000])
    data = hdr_values(rng, (6, 9, 3), negatives=False)
    for colorimetry, chroma in (
        (RADIANCE, [0.64, 0.33, 0.29, 0.60, 0.15, 0.06, 1 / 3, 1 / 3]),
        (SRGB, [0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290]),
        ("xyz", [1, 0, 0, 1, 0, 0, 1 / 3, 1 / 3]),
    ):
        raw = write_raw(
            tmp_path / "in.raw", data, "rgb", colorimetry=colorimetry, photometric_scale=179.0,
            exposure=2.0, pixel_aspect=1.25, view="-vtv -vp 0 0 1", header=["rpict -ab 2 x.oct", "pfilt -x /2"],
        )
        run(tool, "write", "exr", raw, tmp_path / "o.exr")
        header, chans = exr_channels(tmp_path / "o.exr")
        np.testing.assert_allclose(header["chromaticities"], chroma, atol=1e-7)
        # whiteLuminance: cd/m2 of (1,1,1) in the stored values = 179 / exposure.
        assert header["whiteLuminance"] == pytest.approx(89.5, rel=1e-7)
        assert header["pixelAspectRatio"] == pytest.approx(0.8, rel=1e-7)
        assert header["comments"] == "rpict -ab 2 x.oct\npfilt -x /2"
        assert header["software"].startswith("candela ")
        assert float(np.ravel(header["candelaExposure"])[0]) == 2.0
        assert header["candelaView"] == "-vtv -vp 0 0 1"
        # OpenEXR's RGB->XYZ rule (ImfChromaticities RGBtoXYZ with whiteLuminance)
        # gives the luminance we mean: Y * photometric_scale / exposure.
        if colorimetry != "xyz":
            cs = colour_space(colorimetry)
            lum_exr = header["whiteLuminance"] * (np.stack([chans[c] for c in "RGB"], -1) @ cs.matrix_RGB_to_XYZ[1])
            lum_ours = 179.0 / 2.0 * (data @ cs.matrix_RGB_to_XYZ[1])
            np.testing.assert_allclose(lum_exr, lum_ours, rtol=1e-6)


# ---------------------------------------------------------------- OpenEXR: OpenEXR -> ours

LOSSLESS = ["NO", "RLE", "ZIPS", "ZIP", "PIZ", "PXR24"]  # PXR24 is lossless for half / uint
LOSSY = ["B44", "B44A", "DWAA", "DWAB"]
EXR_READ_CASES = [
    (comp, dtype, layout)
    for comp in LOSSLESS + LOSSY
    for dtype in ("f2", "f4", "u4")
    for layout in ("scanline", "tiled")
    if not (comp in LOSSY and dtype != "f2")  # B44/DWA: half data is their use
]


@pytest.mark.parametrize("comp,dtype,layout", EXR_READ_CASES)
def test_we_read_openexr_files(tool, tmp_path, comp, dtype, layout):
    rng = np.random.default_rng([SEED, 2000 + EXR_READ_CASES.index((comp, dtype, layout))])
    h, w = 45, 67
    if dtype == "u4":
        rgba = rng.integers(0, 1 << 24, size=(h, w, 4), dtype=np.uint32)  # exact in f32
    else:
        rgba = hdr_values(rng, (h, w, 4), negatives=True)
        if dtype == "f2":
            rgba = np.clip(rgba, -HALF_MAX, HALF_MAX)
        rgba = rgba.astype(dtype)
    header = {"compression": getattr(OpenEXR, comp + "_COMPRESSION"), "type": OpenEXR.scanlineimage}
    if layout == "tiled":
        tiles = OpenEXR.TileDescription()
        tiles.xSize, tiles.ySize = 16, 8
        tiles.mode = OpenEXR.ONE_LEVEL
        header.update(type=OpenEXR.tiledimage, tiles=tiles)
    with OpenEXR.File(header, {c: rgba[..., k] for k, c in enumerate("RGBA")}) as f:
        f.write(str(tmp_path / "ref.exr"))
    _, ref = exr_channels(tmp_path / "ref.exr")  # OpenEXR's own decoding (lossy cases)
    ref = np.stack([ref[c] for c in "RGBA"], -1).astype(np.float32)
    run(tool, "read", tmp_path / "ref.exr", tmp_path / "back.raw")
    got, meta = read_raw(tmp_path / "back.raw")
    assert meta["channels"] == "rgba"
    assert meta["info"]["tiled"] == (layout == "tiled")
    assert meta["info"]["compression"] == {"NO": "none"}.get(comp, comp.lower())
    if comp.startswith("DWA"):
        # The exr crate's DWA inverse DCT rounds a few samples (about 0.03 %) to a
        # neighbouring half value; measured worst case 4 half ULPs.
        ulp = np.spacing(np.abs(ref).astype(np.float16)).astype(np.float32)
        assert np.all(np.abs(got - ref) <= 4 * ulp), np.max(np.abs(got - ref) / ulp)
        assert np.mean(got != ref) < 1e-3
    else:
        np.testing.assert_array_equal(got, ref)
    # No chromaticities / whiteLuminance in the file: Rec. 709 and the Radiance default.
    assert meta["colorimetry"] == {"primaries": SRGB["primaries"], "white": SRGB["white"]}
    assert meta["photometric_scale"] == 179.0


def test_we_read_openexr_attributes(tool, tmp_path):
    rng = np.random.default_rng([SEED, 3000])
    rgb = hdr_values(rng, (5, 8, 3), negatives=False)
    cases = [
        (REC2020, [0.708, 0.292, 0.170, 0.797, 0.131, 0.046, 0.3127, 0.3290]),
        ("xyz", [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1 / 3, 1 / 3]),
    ]
    for want, chroma in cases:
        header = {
            "compression": OpenEXR.ZIP_COMPRESSION,
            "chromaticities": tuple(chroma),
            "whiteLuminance": 250.0,
            "pixelAspectRatio": 2.0,
            "comments": "made by OpenEXR\nsecond line",
        }
        with OpenEXR.File(header, {"RGB": rgb}) as f:
            f.write(str(tmp_path / "attr.exr"))
        run(tool, "read", tmp_path / "attr.exr", tmp_path / "back.raw")
        got, meta = read_raw(tmp_path / "back.raw")
        np.testing.assert_array_equal(got, rgb)
        if want == "xyz":
            assert meta["colorimetry"] == "xyz"
        else:
            np.testing.assert_allclose(meta["colorimetry"]["primaries"], want["primaries"], atol=1e-12)
            np.testing.assert_allclose(meta["colorimetry"]["white"], want["white"], atol=1e-12)
        assert meta["photometric_scale"] == 250.0 and meta["exposure"] == 1.0
        assert meta["pixel_aspect"] == 0.5
        assert meta["header"] == ["made by OpenEXR", "second line"]


def test_we_read_openexr_layouts(tool, tmp_path):
    rng = np.random.default_rng([SEED, 4000])
    # Grey only.
    y = hdr_values(rng, (7, 9), negatives=False)
    with OpenEXR.File({"compression": OpenEXR.PIZ_COMPRESSION}, {"Y": y}) as f:
        f.write(str(tmp_path / "y.exr"))
    run(tool, "read", tmp_path / "y.exr", tmp_path / "y.raw")
    got, meta = read_raw(tmp_path / "y.raw")
    assert meta["channels"] == "y"
    np.testing.assert_array_equal(got[..., 0], y)
    # Multi-part: the first part with colour is read.
    rgb = hdr_values(rng, (7, 9, 3))
    parts = [
        OpenEXR.Part({"compression": OpenEXR.ZIP_COMPRESSION}, {"Z": np.ones((7, 9), "f4")}, name="depth"),
        OpenEXR.Part({"compression": OpenEXR.RLE_COMPRESSION}, {"RGB": rgb}, name="beauty"),
    ]
    with OpenEXR.File(parts) as f:
        f.write(str(tmp_path / "mp.exr"))
    run(tool, "read", tmp_path / "mp.exr", tmp_path / "mp.raw")
    got, meta = read_raw(tmp_path / "mp.raw")
    assert (meta["info"]["part"], meta["info"]["part_name"]) == (1, "beauty")
    np.testing.assert_array_equal(got, rgb)
    # Data window away from the origin: the data window's pixels, origin reported.
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "dataWindow": (np.array([10, 20], "i4"), np.array([18, 26], "i4")),
        "displayWindow": (np.array([0, 0], "i4"), np.array([99, 99], "i4")),
    }
    with OpenEXR.File(header, {"RGB": rgb}) as f:
        f.write(str(tmp_path / "dw.exr"))
    run(tool, "read", tmp_path / "dw.exr", tmp_path / "dw.raw")
    got, meta = read_raw(tmp_path / "dw.raw")
    assert meta["info"]["data_window_origin"] == [10, 20]
    np.testing.assert_array_equal(got, rgb)


def test_unsupported_openexr_files_are_clear_errors(tool, tmp_path):
    # Smooth data that does compress (OpenEXR stores a chunk raw when compressing
    # does not make it smaller, and such chunks are readable).
    yy, xx = np.mgrid[0:64, 0:64]
    rgb = np.stack([xx / 64, yy / 64, (xx + yy) / 128], -1).astype("f2")
    for comp in ("ZSTD", "HTJ2K32"):
        if not hasattr(OpenEXR, comp + "_COMPRESSION"):
            continue
        with OpenEXR.File({"compression": getattr(OpenEXR, comp + "_COMPRESSION")}, {"RGB": rgb}) as f:
            f.write(str(tmp_path / "u.exr"))
        p = run(tool, "read", tmp_path / "u.exr", tmp_path / "u.raw", ok=False)
        assert p.returncode != 0 and "Unsupported" in p.stderr, p.stderr
    # A file without colour channels names what it found.
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, {"Z": np.ones((4, 4), "f4")}) as f:
        f.write(str(tmp_path / "z.exr"))
    p = run(tool, "read", tmp_path / "z.exr", tmp_path / "z.raw", ok=False)
    assert p.returncode != 0 and "Unsupported" in p.stderr and "channels: Z" in p.stderr, p.stderr
    # Truncated files: a typed error, no panic.
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, {"RGB": rgb}) as f:
        f.write(str(tmp_path / "good.exr"))
    good = (tmp_path / "good.exr").read_bytes()
    (tmp_path / "cut.exr").write_bytes(good[: len(good) - 3])
    p = run(tool, "read", tmp_path / "cut.exr", tmp_path / "cut.raw", ok=False)
    assert p.returncode != 0 and ("Truncated" in p.stderr or "Malformed" in p.stderr), p.stderr


# ---------------------------------------------------------------- PFM


def parse_pfm(data: bytes):
    """Independent reading of Netpbm pfm(5): returns (top-down array, scale, grey)."""
    tokens, pos = [], 0
    for _ in range(4):
        while data[pos : pos + 1].isspace():
            pos += 1
        start = pos
        while not data[pos : pos + 1].isspace():
            pos += 1
        tokens.append(data[start:pos].decode("ascii"))
    pos += 1  # the single whitespace byte after the scale
    ident, w, h, scale = tokens[0], int(tokens[1]), int(tokens[2]), float(tokens[3])
    c = 1 if ident == "Pf" else 3
    dt = "<f4" if scale < 0 else ">f4"
    arr = np.frombuffer(data, dtype=dt, count=w * h * c, offset=pos).reshape(h, w, c)
    return arr[::-1].astype(np.float32), scale, ident == "Pf"


def make_pfm(arr: np.ndarray, scale: float, sep=b"\n") -> bytes:
    """A PFM from a top-down H x W x C array, rows bottom-up."""
    h, w, c = arr.shape
    dt = "<f4" if scale < 0 else ">f4"
    head = (b"Pf" if c == 1 else b"PF") + sep + f"{w} {h}".encode() + sep + repr(scale).encode() + b"\n"
    return head + np.ascontiguousarray(arr[::-1]).astype(dt).tobytes()


@pytest.mark.parametrize("ch", ["rgb", "y"])
@pytest.mark.parametrize("endian", ["little", "big"])
def test_pfm_both_ways(tool, tmp_path, ch, endian):
    rng = np.random.default_rng([SEED, 5000 + (ch == "y") * 2 + (endian == "big")])
    h, w = 23, 31
    data = hdr_values(rng, (h, w, NCH[ch]))
    data[0, 0] = np.inf  # specials survive bit-exact
    raw = write_raw(tmp_path / "in.raw", data, ch, colorimetry=SRGB, exposure=0.25)
    run(tool, "write", "pfm", raw, tmp_path / "o.pfm", *(["--big-endian"] if endian == "big" else []))
    blob = (tmp_path / "o.pfm").read_bytes()
    arr, scale, grey = parse_pfm(blob)
    assert grey == (ch == "y")
    assert (scale < 0) == (endian == "little")
    assert abs(scale) == 4.0  # |scale| = 1 / exposure
    np.testing.assert_array_equal(arr, data)
    if ch == "y":
        pil = np.array(PIL_Image.open(tmp_path / "o.pfm"))
        np.testing.assert_array_equal(pil, data[..., 0])
    # The other way: a file made by numpy (odd whitespace) and one by Pillow.
    sign = -1.0 if endian == "little" else 1.0
    (tmp_path / "np.pfm").write_bytes(make_pfm(data, sign * 2.0, sep=b" \n\t"))
    run(tool, "read", tmp_path / "np.pfm", tmp_path / "np.raw")
    got, meta = read_raw(tmp_path / "np.raw")
    np.testing.assert_array_equal(got, data)
    assert meta["exposure"] == 0.5 and meta["info"]["scale"] == 2.0
    assert meta["info"]["endian"] == endian.capitalize()
    if ch == "y":
        PIL_Image.fromarray(data[..., 0]).save(tmp_path / "pil.pfm")
        run(tool, "read", tmp_path / "pil.pfm", tmp_path / "pil.raw")
        got, _ = read_raw(tmp_path / "pil.raw")
        np.testing.assert_array_equal(got[..., 0], data[..., 0])


def test_pfm_keeps_values_unless_conversion_is_asked_for(tool, tmp_path):
    """PFM records no primaries: the values go out as they are (as pvalue, pfstools,
    OpenCV and imageio write them); `--to-srgb` converts, keeping neutrals neutral
    (Bradford, colour-science's RGB_to_RGB with the same transform)."""
    rng = np.random.default_rng([SEED, 5100])
    data = rng.random((4, 6, 3)).astype(np.float32)
    raw = write_raw(tmp_path / "in.raw", data, "rgb", colorimetry=RADIANCE)
    run(tool, "write", "pfm", raw, tmp_path / "raw.pfm")
    np.testing.assert_array_equal(parse_pfm((tmp_path / "raw.pfm").read_bytes())[0], data)
    run(tool, "write", "pfm", raw, tmp_path / "o.pfm", "--to-srgb")
    arr, _, _ = parse_pfm((tmp_path / "o.pfm").read_bytes())
    want = colour.RGB_to_RGB(data.astype(np.float64), colour_space(RADIANCE), colour_space(SRGB),
                             chromatic_adaptation_transform="Bradford")
    np.testing.assert_allclose(arr, want, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("cat", ["bradford", "cat02", "von kries", "absolute"])
def test_convert_primaries_adapts_the_white_like_colour_science(tool, candela_bin, tmp_path, cat):
    """`candela convert --primaries srgb` from a Radiance-primaries image: Bradford by
    default, `--cat` another transform, `--absolute` none; neutrals stay neutral unless
    absolute."""
    rng = np.random.default_rng([SEED, 5200])
    data = rng.random((5, 7, 3)).astype(np.float32)
    data[0, 0] = 0.5  # a neutral grey
    raw = write_raw(tmp_path / "in.raw", data, "rgb", colorimetry=RADIANCE)
    run(tool, "write", "exr", raw, tmp_path / "in.exr")
    flags = ["--absolute"] if cat == "absolute" else ["--cat", cat.replace(" ", "")]
    run(candela_bin, "convert", tmp_path / "in.exr", tmp_path / "o.pfm", "--primaries", "srgb", *flags)
    arr, _, _ = parse_pfm((tmp_path / "o.pfm").read_bytes())
    names = {"bradford": "Bradford", "cat02": "CAT02", "von kries": "Von Kries", "absolute": None}
    want = colour.RGB_to_RGB(data.astype(np.float64), colour_space(RADIANCE), colour_space(SRGB),
                             chromatic_adaptation_transform=names[cat])
    np.testing.assert_allclose(arr, want, rtol=2e-5, atol=2e-6)
    grey = arr[0, 0]
    if cat == "absolute":
        assert grey[0] > 0.55 and grey[2] < 0.48, grey
    else:
        np.testing.assert_allclose(grey, 0.5, rtol=1e-5)


def test_bad_pfm_headers_are_typed_errors(tool, tmp_path):
    cases = {
        b"PF\nten 2\n-1\n": "Malformed",
        b"PF\n0 2\n-1\n": "BadDimensions",
        b"PF\n2000000 2000000\n-1\n": "BadDimensions",
        b"PF\n2 2\n0\n": "Malformed",
        b"PF\n2 2\n-1\n" + b"\0" * 10: "Truncated",
    }
    for blob, kind in cases.items():
        (tmp_path / "bad.pfm").write_bytes(blob)
        p = run(tool, "read", tmp_path / "bad.pfm", tmp_path / "bad.raw", ok=False)
        assert p.returncode != 0 and p.stderr.split(": ")[1] == kind, (blob, p.stderr)
        assert "byte" in p.stderr, p.stderr


# ---------------------------------------------------------------- PNG / JPEG


def expected_codes(lin, bits, k=1.0, alpha=None):
    maxv = (1 << bits) - 1
    codes = np.round(srgb_oetf(np.asarray(lin, np.float64) * k) * maxv)
    if alpha is not None:
        codes = np.concatenate([codes, np.round(np.clip(alpha, 0, 1) * maxv)[..., None]], -1)
    return codes


def read_png_ints(path: Path):
    w, h, rows, info = png.Reader(filename=str(path)).asDirect()
    arr = np.vstack([np.asarray(r, dtype=np.int64) for r in rows]).reshape(h, w, info["planes"])
    return arr, info


def ldr_test_data(rng, h, w, c):
    """Linear sRGB values spread over the whole code range (and a little beyond)."""
    lin = srgb_eotf(rng.random((h, w, c))) * 1.02 - 0.01
    return lin.astype(np.float32)


@pytest.mark.parametrize("ch", ["rgb", "rgba", "y"])
@pytest.mark.parametrize("bits", [8, 16])
def test_referees_read_our_png(tool, tmp_path, ch, bits):
    rng = np.random.default_rng([SEED, 6000 + bits + NCH[ch]])
    h, w = 29, 41
    data = ldr_test_data(rng, h, w, NCH[ch])
    if ch == "rgba":
        data[..., 3] = rng.random((h, w))
    raw = write_raw(tmp_path / "in.raw", data, ch, colorimetry=SRGB)
    run(tool, "write", "png", raw, tmp_path / "o.png", *(["--png16"] if bits == 16 else []), "--exposure", "0.8")
    ints, info = read_png_ints(tmp_path / "o.png")
    assert info["bitdepth"] == bits
    colour_part = data[..., :3] if ch != "y" else data
    want = expected_codes(colour_part, bits, k=0.8, alpha=data[..., 3] if ch == "rgba" else None)
    assert np.max(np.abs(ints - want)) <= (1 if bits == 16 else 0.5 + 1e-9)
    pil = PIL_Image.open(tmp_path / "o.png")
    assert pil.info.get("srgb") == 0 and pil.info.get("Software", "").startswith("candela")
    if bits == 8 or ch == "y":  # Pillow keeps these at full precision
        arr = np.array(pil).astype(np.int64).reshape(ints.shape)
        np.testing.assert_array_equal(arr, ints)


def test_png_converts_to_srgb_and_auto_exposes(tool, tmp_path):
    rng = np.random.default_rng([SEED, 6100])
    h, w = 20, 50
    data = hdr_values(rng, (h, w, 3), negatives=True)
    raw = write_raw(tmp_path / "in.raw", data, "rgb", colorimetry=RADIANCE)
    run(tool, "write", "png", raw, tmp_path / "o.png", "--png16", "--auto-exposure", "--exposure", "0.5")
    ints, _ = read_png_ints(tmp_path / "o.png")
    srgb = colour.RGB_to_RGB(data.astype(np.float64), colour_space(RADIANCE), colour_space(SRGB),
                             chromatic_adaptation_transform="Bradford")
    peak = np.max(np.where(np.isfinite(srgb), srgb, 0), axis=-1).clip(min=0).ravel()
    p99 = np.percentile(peak, 99, method="inverted_cdf")  # nearest rank
    want = expected_codes(srgb, 16, k=0.5 / p99)
    assert np.max(np.abs(ints - want)) <= 1


def test_we_read_referee_png_and_jpeg(tool, tmp_path):
    rng = np.random.default_rng([SEED, 7000])
    h, w = 33, 47
    # 8-bit RGB and RGBA PNG by Pillow (untagged: sRGB assumed).
    for mode, c in (("RGB", 3), ("RGBA", 4)):
        codes = rng.integers(0, 256, size=(h, w, c), dtype=np.uint8)
        PIL_Image.fromarray(codes, mode).save(tmp_path / "p8.png")
        run(tool, "read", tmp_path / "p8.png", tmp_path / "p8.raw")
        got, meta = read_raw(tmp_path / "p8.raw")
        assert meta["info"]["tag"] == "Untagged" and meta["photometric_scale"] == 179.0
        np.testing.assert_allclose(got[..., :3], srgb_eotf(codes[..., :3] / 255.0), rtol=1e-6, atol=1e-9)
        if c == 4:
            np.testing.assert_allclose(got[..., 3], codes[..., 3] / 255.0, rtol=1e-6)
    # 16-bit grey by Pillow (I;16).
    codes16 = rng.integers(0, 65536, size=(h, w), dtype=np.uint16)
    PIL_Image.fromarray(codes16).save(tmp_path / "g16.png")
    run(tool, "read", tmp_path / "g16.png", tmp_path / "g16.raw")
    got, meta = read_raw(tmp_path / "g16.raw")
    assert meta["channels"] == "y" and meta["info"]["bit_depth"] == 16
    np.testing.assert_allclose(got[..., 0], srgb_eotf(codes16 / 65535.0), rtol=1e-6, atol=1e-9)
    # 16-bit RGB with gAMA 1/2.2 by pypng: a pure 2.2 power, not the sRGB curve.
    codes = rng.integers(0, 65536, size=(h, w, 3), dtype=np.uint16)
    with open(tmp_path / "gamma.png", "wb") as f:
        png.Writer(w, h, greyscale=False, bitdepth=16, gamma=1 / 2.2).write(f, codes.reshape(h, w * 3))
    run(tool, "read", tmp_path / "gamma.png", tmp_path / "gamma.raw")
    got, meta = read_raw(tmp_path / "gamma.raw")
    assert meta["info"]["tag"] == "Gamma"
    gama = round(100000 / 2.2) / 100000  # as stored in the chunk
    np.testing.assert_allclose(got, (codes / 65535.0) ** (1 / gama), rtol=2e-6, atol=1e-9)
    # JPEG by Pillow (libjpeg): our decoder (jpeg-decoder) agrees within a few codes.
    smooth = np.zeros((64, 96, 3), np.uint8)
    yy, xx = np.mgrid[0:64, 0:96]
    smooth[..., 0], smooth[..., 1], smooth[..., 2] = xx * 2.5, yy * 3.5, 128 + 60 * np.sin(xx / 9.0)
    PIL_Image.fromarray(smooth).save(tmp_path / "p.jpg", quality=95)
    ref = np.array(PIL_Image.open(tmp_path / "p.jpg")).astype(np.float64)
    run(tool, "read", tmp_path / "p.jpg", tmp_path / "p.raw")
    got, meta = read_raw(tmp_path / "p.raw")
    assert meta["info"]["format"] == "Jpeg"
    ours = np.round(srgb_oetf(got) * 255.0)
    assert np.max(np.abs(ours - ref)) <= 3, np.max(np.abs(ours - ref))
    assert np.mean(np.abs(ours - ref)) < 0.5


def test_pillow_reads_our_jpeg(tool, tmp_path):
    yy, xx = np.mgrid[0:48, 0:80]
    lin = srgb_eotf(np.stack([xx / 79.0, yy / 47.0, 0.5 + 0 * xx], -1)).astype(np.float32)
    raw = write_raw(tmp_path / "in.raw", lin, "rgb", colorimetry=SRGB)
    run(tool, "write", "jpeg", raw, tmp_path / "o.jpg", "--quality", "95")
    pil = PIL_Image.open(tmp_path / "o.jpg")
    assert pil.format == "JPEG" and pil.size == (80, 48)
    err = np.abs(np.array(pil).astype(np.float64) - expected_codes(lin, 8))
    assert np.max(err) <= 6 and np.mean(err) < 1.0, (np.max(err), np.mean(err))
