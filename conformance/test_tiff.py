"""TIFF conformance: candela-image's TIFF reader and writer (LogLuv per seed App. E and
libtiff's SGILOG codec, float and integer TIFF) against libtiff 4 and tifffile.

libtiff is used two ways: its tools (`tiffinfo`, `tiffcp`, Debian package
`libtiff-tools`) and the library itself through ctypes (`libtiff.so.6`, installed with
the tools), which gives libtiff's own float decoding (SGILOGDATAFMT_FLOAT) and raw codes
(SGILOGDATAFMT_RAW / _16BIT), and libtiff's encoder with SGILOGENCODE_NODITHER.

* Decoding: files holding every LogL16 code, every 32-bit Le with random (ue, ve), every
  (ue, ve) pair, and every 24-bit (u',v') cell index at several Le, written by libtiff,
  decode with ours to exactly the floats libtiff gives (bit for bit).
* Encoding: for random XYZ (40 orders of magnitude, negatives, zeros, out-of-gamut
  chromaticities, runs) our LogLuv32 / LogLuv24 / LogL16 files hold exactly the codes
  libtiff's NODITHER encoder writes, and (SGILOG) the same compressed strip bytes.
* tiffinfo reads every file we write without complaint; `tiffcp -c none` and
  `tiffcp -c sgilog` copies of our files decode with ours to the same values.
* tifffile reads our float / uint16 / uint8 files to the same values, and we read
  tifffile's (contiguous and separate planes, both byte orders, float16 too).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import example_binary

ROOT = Path(__file__).resolve().parent.parent

TAG_IMAGEWIDTH = 256
TAG_IMAGELENGTH = 257
TAG_COMPRESSION = 259
TAG_PHOTOMETRIC = 262
TAG_SAMPLESPERPIXEL = 277
TAG_ROWSPERSTRIP = 278
TAG_PLANARCONFIG = 284
TAG_SGILOGDATAFMT = 65560
TAG_SGILOGENCODE = 65561
SGILOG, SGILOG24 = 34676, 34677
LOGL, LOGLUV = 32844, 32845
FMT_FLOAT, FMT_16BIT, FMT_RAW = 0, 1, 2


# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="session")
def tiff_tool():
    """The example binary crates/candela-image/examples/tiff_roundtrip.rs."""
    return example_binary("tiff_roundtrip")


@pytest.fixture(scope="session")
def tiff_tools():
    missing = [t for t in ("tiffinfo", "tiffcp") if shutil.which(t) is None]
    if missing:
        pytest.skip(
            f"{', '.join(missing)} not installed (Debian package libtiff-tools: "
            "apt-get install libtiff-tools)"
        )
    return {t: shutil.which(t) for t in ("tiffinfo", "tiffcp")}


class LibTiff:
    """The few libtiff calls the referee needs, through ctypes."""

    def __init__(self, path: str):
        L = ctypes.CDLL(path)
        L.TIFFOpen.restype = ctypes.c_void_p
        L.TIFFOpen.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
        L.TIFFClose.argtypes = [ctypes.c_void_p]
        L.TIFFScanlineSize.restype = ctypes.c_ssize_t
        L.TIFFScanlineSize.argtypes = [ctypes.c_void_p]
        for f in (L.TIFFReadScanline, L.TIFFWriteScanline):
            f.restype = ctypes.c_int
            f.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint16]
        L.TIFFSetWarningHandler.restype = ctypes.c_void_p
        L.TIFFSetWarningHandler.argtypes = [ctypes.c_void_p]
        L.TIFFSetWarningHandler(None)
        self.L = L

    def _open(self, path, mode):
        tif = self.L.TIFFOpen(str(path).encode(), mode.encode())
        assert tif, f"libtiff cannot open {path}"
        return tif

    def _set(self, tif, tag, value):
        # Variadic: 16-bit tags take an int, 32-bit tags a uint32.
        assert self.L.TIFFSetField(ctypes.c_void_p(tif), ctypes.c_uint32(tag), value) == 1, tag

    def _get_u32(self, tif, tag):
        v = ctypes.c_uint32(0)
        assert self.L.TIFFGetField(ctypes.c_void_p(tif), ctypes.c_uint32(tag), ctypes.byref(v))
        return v.value

    def _get_u16(self, tif, tag):
        v = ctypes.c_uint16(0)
        assert self.L.TIFFGetField(ctypes.c_void_p(tif), ctypes.c_uint32(tag), ctypes.byref(v))
        return v.value

    def read(self, path, datafmt, dtype):
        """All scanlines with the SGILOG codec set to `datafmt`, as (h, w, n) `dtype`."""
        tif = self._open(path, "r")
        try:
            self._set(tif, TAG_SGILOGDATAFMT, ctypes.c_int(datafmt))
            w = self._get_u32(tif, TAG_IMAGEWIDTH)
            h = self._get_u32(tif, TAG_IMAGELENGTH)
            size = self.L.TIFFScanlineSize(ctypes.c_void_p(tif))
            n = size // np.dtype(dtype).itemsize // w
            out = np.zeros((h, w, n), dtype)
            for y in range(h):
                row = np.zeros(w * n, dtype)
                assert self.L.TIFFReadScanline(ctypes.c_void_p(tif), row.ctypes.data, y, 0) == 1
                out[y] = row.reshape(w, n)
            return out
        finally:
            self.L.TIFFClose(ctypes.c_void_p(tif))

    def write(self, path, data, compression, photometric, datafmt, rows_per_strip):
        """Write (h, w, n) pixels with the SGILOG codec, no dithering."""
        h, w = data.shape[:2]
        tif = self._open(path, "w")
        try:
            self._set(tif, TAG_IMAGEWIDTH, ctypes.c_uint32(w))
            self._set(tif, TAG_IMAGELENGTH, ctypes.c_uint32(h))
            self._set(tif, TAG_COMPRESSION, ctypes.c_int(compression))
            self._set(tif, TAG_PHOTOMETRIC, ctypes.c_int(photometric))
            self._set(tif, TAG_SAMPLESPERPIXEL, ctypes.c_int(1 if photometric == LOGL else 3))
            self._set(tif, TAG_PLANARCONFIG, ctypes.c_int(1))
            self._set(tif, TAG_SGILOGDATAFMT, ctypes.c_int(datafmt))
            self._set(tif, TAG_SGILOGENCODE, ctypes.c_int(0))  # SGILOGENCODE_NODITHER
            self._set(tif, TAG_ROWSPERSTRIP, ctypes.c_uint32(rows_per_strip))
            for y in range(h):
                row = np.ascontiguousarray(data[y])
                assert self.L.TIFFWriteScanline(ctypes.c_void_p(tif), row.ctypes.data, y, 0) == 1
        finally:
            self.L.TIFFClose(ctypes.c_void_p(tif))


@pytest.fixture(scope="session")
def libtiff(tiff_tools):
    """libtiff itself (the library libtiff-tools installs); skipped with the tools."""
    path = ctypes.util.find_library("tiff")
    if path is None:
        for cand in ("libtiff.so.6", "libtiff.so.5"):
            try:
                ctypes.CDLL(cand)
                path = cand
                break
            except OSError:
                pass
    if path is None:
        pytest.skip("libtiff shared library not found (Debian package libtiff-tools brings it)")
    return LibTiff(path)


@pytest.fixture(scope="session")
def tifffile():
    return pytest.importorskip("tifffile", reason="tifffile not installed (conformance/requirements.txt)")


# ---------------------------------------------------------------- helpers


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], check=True, capture_output=True, **kw)


def ours_encode(tool, tmp, name, data, encoding, colorimetry="xyz", big=False, rows=None, stonits=None):
    """Write `data` (h, w, c float32) with our encoder; returns the TIFF path."""
    h, w, c = data.shape
    raw = tmp / f"{name}.f32"
    np.ascontiguousarray(data, "<f4").tofile(raw)
    out = tmp / f"{name}.tif"
    cmd = [tool, "encode", "--width", w, "--height", h,
           "--channels", {1: "y", 3: "rgb", 4: "rgba"}[c],
           "--colorimetry", colorimetry, "--encoding", encoding]
    if big:
        cmd.append("--big-endian")
    if rows:
        cmd += ["--rows-per-strip", rows]
    if stonits:
        cmd += ["--stonits", stonits]
    run(cmd + [raw, out])
    return out


def ours_decode(tool, path, tmp):
    """Decode with ours: (pixels as (h, w, c) float32, info dict)."""
    out = tmp / (Path(path).stem + ".decoded.f32")
    info = json.loads(run([tool, "decode", path, out], text=True).stdout)
    c = {"y": 1, "rgb": 3, "rgba": 4}[info["channels"]]
    px = np.fromfile(out, "<f4").reshape(info["height"], info["width"], c)
    return px, info


def strip_bytes(tifffile, path):
    with tifffile.TiffFile(path) as t:
        page = t.pages[0]
        raw = open(path, "rb").read()
        return b"".join(raw[o:o + n] for o, n in zip(page.dataoffsets, page.databytecounts))


def random_xyz(rng, h, w, lo=1e-20, hi=1e19):
    """XYZ over a wide range with zeros, negatives, runs and out-of-gamut colours."""
    y = np.exp(rng.uniform(np.log(lo), np.log(hi), (h, w))).astype(np.float64)
    u = rng.uniform(-0.05, 0.7, (h, w))
    v = rng.uniform(-0.05, 0.65, (h, w))
    d = 6 * u - 16 * v + 12
    x, yy = 9 * u / d, 4 * v / d
    yy = np.where(np.abs(yy) < 1e-3, 1e-3, yy)
    xyz = np.stack([x / yy * y, y, (1 - x - yy) / yy * y], -1).astype(np.float32)
    xyz *= rng.choice([1, 1, 1, 1, 0, -1], (h, w, 1)).astype(np.float32)
    xyz[:, : w // 6] = [0.3, 0.5, 0.4]  # runs
    for _ in range(4):
        r, a = rng.integers(h), rng.integers(w)
        xyz[r, a:a + rng.integers(3, 300)] = xyz[r, a]
    return xyz


def uv(xyz):
    """u', v' of XYZ rows."""
    x = xyz.astype(np.float64)
    s = x[..., 0] + 15 * x[..., 1] + 3 * x[..., 2]
    return 4 * x[..., 0] / s, 9 * x[..., 1] / s


def bits(a):
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


# ---------------------------------------------------------------- libtiff decoding


def test_logl16_every_code_decodes_like_libtiff(tiff_tool, libtiff, tmp_path):
    codes = np.arange(65536, dtype=np.uint16).view(np.int16).reshape(256, 256, 1)
    f = tmp_path / "logl_all.tif"
    libtiff.write(f, codes, SGILOG, LOGL, FMT_16BIT, 16)
    ref = libtiff.read(f, FMT_FLOAT, np.float32)
    ours, info = ours_decode(tiff_tool, f, tmp_path)
    assert info["encoding"] == "LogL16"
    assert np.array_equal(bits(ours), bits(ref))


def test_logluv32_every_code_decodes_like_libtiff(tiff_tool, libtiff, tmp_path):
    rng = np.random.default_rng(32)
    le = np.arange(65536, dtype=np.uint32)
    uv = np.arange(65536, dtype=np.uint32)
    codes = np.concatenate([
        le << 16 | rng.integers(0, 65536, 65536).astype(np.uint32),  # every Le (and sign)
        (16384 + 77) << 16 | uv,  # every (ue, ve)
        (rng.integers(1, 32768, 65536).astype(np.uint32) << 16) | uv,
    ]).reshape(384, 512, 1)
    f = tmp_path / "luv32_all.tif"
    libtiff.write(f, codes, SGILOG, LOGLUV, FMT_RAW, 8)
    ref = libtiff.read(f, FMT_FLOAT, np.float32)
    ours, info = ours_decode(tiff_tool, f, tmp_path)
    assert info["encoding"] == "LogLuv32" and info["colorimetry"] == "xyz"
    assert info["sgilog_data_format"] == "Bits16"
    assert np.array_equal(bits(ours), bits(ref))
    # The raw codes libtiff reads back are the ones written.
    assert np.array_equal(libtiff.read(f, FMT_RAW, np.uint32), codes)


def test_logluv24_every_cell_decodes_like_libtiff(tiff_tool, libtiff, tmp_path):
    ce = np.arange(16384, dtype=np.uint32)  # includes the invalid indices >= 16289
    rows = [(le << 14) | ce for le in (0, 1, 2, 200, 511, 768, 1000, 1023)]
    rng = np.random.default_rng(24)
    rows.append(rng.integers(0, 1 << 24, 16384).astype(np.uint32))
    codes = np.concatenate(rows).reshape(-1, 512, 1)
    f = tmp_path / "luv24_all.tif"
    libtiff.write(f, codes, SGILOG24, LOGLUV, FMT_RAW, 32)
    ref = libtiff.read(f, FMT_FLOAT, np.float32)
    ours, info = ours_decode(tiff_tool, f, tmp_path)
    assert info["encoding"] == "LogLuv24"
    assert np.array_equal(bits(ours), bits(ref))


# ---------------------------------------------------------------- libtiff encoding


@pytest.mark.parametrize("encoding", ["logluv32", "logluv24", "logl16"])
@pytest.mark.parametrize("big", [False, True])
def test_encoder_writes_libtiffs_nodither_codes(encoding, big, tiff_tool, libtiff, tifffile, tmp_path):
    rng = np.random.default_rng(["logluv32", "logluv24", "logl16"].index(encoding) * 2 + big)
    h, w, rps = 37, 301, 5
    if encoding == "logluv24":
        xyz = random_xyz(rng, h, w, 1e-5, 40.0)
    else:
        xyz = random_xyz(rng, h, w)
    comp = {"logluv32": SGILOG, "logluv24": SGILOG24, "logl16": SGILOG}[encoding]
    if encoding == "logl16":
        data = np.ascontiguousarray(xyz[:, :, 1:2])
        phot, raw_fmt, raw_dtype = LOGL, FMT_16BIT, np.int16
    else:
        data = xyz
        phot, raw_fmt, raw_dtype = LOGLUV, FMT_RAW, np.uint32
    ref = tmp_path / f"ref_{encoding}.tif"
    libtiff.write(ref, data, comp, phot, FMT_FLOAT, rps)
    ours = ours_encode(tiff_tool, tmp_path, f"ours_{encoding}", data, encoding, "xyz", big, rps)
    ref_codes = libtiff.read(ref, raw_fmt, raw_dtype)
    our_codes = libtiff.read(ours, raw_fmt, raw_dtype)
    bad = np.argwhere(ref_codes != our_codes)
    assert bad.size == 0, (
        f"{len(bad)} codes differ, first at {bad[0]}: "
        f"libtiff {ref_codes[tuple(bad[0])]:#x} ours {our_codes[tuple(bad[0])]:#x} "
        f"for {data[tuple(bad[0][:2])]}"
    )
    # The compressed strips are byte for byte libtiff's.
    assert strip_bytes(tifffile, ours) == strip_bytes(tifffile, ref)
    # And libtiff's float decoding of our file is our own decoding of it.
    lib_floats = libtiff.read(ours, FMT_FLOAT, np.float32)
    our_floats, _ = ours_decode(tiff_tool, ours, tmp_path)
    assert np.array_equal(bits(lib_floats), bits(our_floats))


# ---------------------------------------------------------------- libtiff tools


WRITE_CASES = [
    ("logluv32", 3), ("logluv24", 3), ("logl16", 1),
    ("float32", 3), ("float32", 4), ("float32", 1),
    ("uint16", 3), ("uint16", 4), ("uint16", 1), ("uint8", 3),
]


@pytest.mark.parametrize("encoding,channels", WRITE_CASES)
@pytest.mark.parametrize("big", [False, True])
def test_tiffinfo_reads_our_files(encoding, channels, big, tiff_tool, tiff_tools, tmp_path):
    rng = np.random.default_rng(7)
    data = rng.uniform(0, 1, (19, 53, channels)).astype(np.float32)
    f = ours_encode(tiff_tool, tmp_path, "info", data, encoding, "srgb", big, 4, stonits=179)
    proc = subprocess.run([tiff_tools["tiffinfo"], "-D", str(f)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "error" not in proc.stderr.lower() and "warning" not in proc.stderr.lower(), proc.stderr
    out = proc.stdout
    assert "Image Width: 53 Image Length: 19" in out
    if encoding.startswith("log"):
        assert "Sample to Nits conversion factor: 1.7900e+02" in out
        assert ("SGILog24" if encoding == "logluv24" else "SGILog") in out
    else:
        assert "Compression Scheme: None" in out


def test_tiffcp_copies_of_logluv32_decode_identically(tiff_tool, tiff_tools, tifffile, tmp_path):
    rng = np.random.default_rng(1)
    xyz = random_xyz(rng, 29, 211)
    for big in (False, True):
        orig = ours_encode(tiff_tool, tmp_path, f"orig{big}", xyz, "logluv32", "xyz", big, 6, 250)
        raw = tmp_path / f"raw{big}.tif"
        back = tmp_path / f"back{big}.tif"
        run([tiff_tools["tiffcp"], "-c", "none", orig, raw])
        run([tiff_tools["tiffcp"], "-c", "sgilog", raw, back])
        a, ia = ours_decode(tiff_tool, orig, tmp_path)
        b, ib = ours_decode(tiff_tool, raw, tmp_path)
        c, ic = ours_decode(tiff_tool, back, tmp_path)
        assert ib["encoding"] == "LogLuv48" and ib["compression"] == "None"
        assert ic["encoding"] == "LogLuv32" and ia["stonits"] == ib["stonits"] == ic["stonits"] == 250
        # SGILOG -> none -> SGILOG is lossless: same floats, same strip bytes.
        assert np.array_equal(bits(a), bits(c))
        assert strip_bytes(tifffile, back) == strip_bytes(tifffile, orig)
        # The uncompressed 16-bit copy keeps Y exactly and u', v' to 2^-15.
        assert np.array_equal(bits(a[..., 1]), bits(b[..., 1]))
        pos = a[..., 1] > 0
        ua, va = uv(a[pos])
        ub, vb = uv(b[pos])
        assert max(np.max(np.abs(ua - ub)), np.max(np.abs(va - vb))) < 2.0**-15


def test_tiffcp_copies_of_logl16_and_logluv24(tiff_tool, tiff_tools, tmp_path):
    rng = np.random.default_rng(2)
    y = random_xyz(rng, 17, 120)[:, :, 1:2]
    orig = ours_encode(tiff_tool, tmp_path, "l16", y, "logl16", "xyz", True, 3)
    raw, back = tmp_path / "l16raw.tif", tmp_path / "l16back.tif"
    run([tiff_tools["tiffcp"], "-c", "none", orig, raw])
    run([tiff_tools["tiffcp"], "-c", "sgilog", raw, back])
    a, _ = ours_decode(tiff_tool, orig, tmp_path)
    b, ib = ours_decode(tiff_tool, raw, tmp_path)
    c, _ = ours_decode(tiff_tool, back, tmp_path)
    assert ib["encoding"] == "LogL16" and ib["compression"] == "None"
    assert np.array_equal(bits(a), bits(b)) and np.array_equal(bits(a), bits(c))

    xyz = random_xyz(rng, 17, 120, 1e-3, 10.0)
    xyz = np.abs(xyz)
    orig = ours_encode(tiff_tool, tmp_path, "l24", xyz, "logluv24", "xyz", False, 4)
    raw = tmp_path / "l24raw.tif"
    run([tiff_tools["tiffcp"], "-c", "none", orig, raw])
    a, _ = ours_decode(tiff_tool, orig, tmp_path)
    b, ib = ours_decode(tiff_tool, raw, tmp_path)
    assert ib["encoding"] == "LogLuv48"
    pos = a[..., 1] > 0
    # libtiff widens the 10-bit Le to 16 bits as 4 Le + 13314, plus bit 12 of the cell
    # index (its mask is 0xffd, not 0xffc): up to 0.41 % in Y.
    assert np.max(np.abs(b[..., 1][pos] / a[..., 1][pos] - 1)) < 4.2e-3


def test_tiffcp_sgilog_of_our_float_matches_our_logluv(tiff_tool, tiff_tools, tifffile, tmp_path):
    # tiffcp -c sgilog hands the float samples to libtiff's encoder as XYZ.
    rng = np.random.default_rng(3)
    xyz = random_xyz(rng, 23, 150)
    for big in (False, True):
        flt = ours_encode(tiff_tool, tmp_path, f"flt{big}", xyz, "float32", "xyz", big, 7)
        copy = tmp_path / f"flt_copy{big}.tif"
        lib_luv = tmp_path / f"flt_luv{big}.tif"
        run([tiff_tools["tiffcp"], "-c", "none", flt, copy])
        run([tiff_tools["tiffcp"], "-c", "sgilog", flt, lib_luv])
        a, ia = ours_decode(tiff_tool, flt, tmp_path)
        b, ib = ours_decode(tiff_tool, copy, tmp_path)
        assert ia["colorimetry"] == ib["colorimetry"] == "xyz"
        assert np.array_equal(bits(a), bits(xyz)) and np.array_equal(bits(b), bits(xyz))
        ours_luv = ours_encode(tiff_tool, tmp_path, f"our_luv{big}", xyz, "logluv32", "xyz", False, 7)
        assert strip_bytes(tifffile, lib_luv) == strip_bytes(tifffile, ours_luv)
        c, _ = ours_decode(tiff_tool, lib_luv, tmp_path)
        d, _ = ours_decode(tiff_tool, ours_luv, tmp_path)
        assert np.array_equal(bits(c), bits(d))


def test_tiffcp_copies_of_uint16(tiff_tool, tiff_tools, tmp_path):
    rng = np.random.default_rng(4)
    data = rng.uniform(0, 1, (11, 70, 4)).astype(np.float32)
    f = ours_encode(tiff_tool, tmp_path, "u16", data, "uint16", "srgb", True, 3)
    copy = tmp_path / "u16copy.tif"
    run([tiff_tools["tiffcp"], "-c", "none", f, copy])
    a, _ = ours_decode(tiff_tool, f, tmp_path)
    b, ib = ours_decode(tiff_tool, copy, tmp_path)
    assert ib["byte_order"] == "LittleEndian" and ib["channels"] == "rgba"
    assert np.array_equal(a, b)
    # Our writer rounds half up: floor(v * 65535 + 0.5) in f32.
    want = np.floor(data * np.float32(65535) + np.float32(0.5)) / np.float32(65535)
    assert np.array_equal(a, want)


# ---------------------------------------------------------------- tifffile


@pytest.mark.parametrize("encoding,channels", [c for c in WRITE_CASES if not c[0].startswith("log")])
@pytest.mark.parametrize("big", [False, True])
def test_tifffile_reads_our_files(encoding, channels, big, tiff_tool, tifffile, tmp_path):
    rng = np.random.default_rng(5)
    data = rng.uniform(-0.2, 1.2, (13, 41, channels)).astype(np.float32)
    if encoding == "float32":
        data[0, :3, 0] = [1e30, -1e-30, 0.0]
    f = ours_encode(tiff_tool, tmp_path, "tf", data, encoding, "srgb", big, 4)
    got = tifffile.imread(f)
    if channels == 1:
        got = got[..., None]
    if encoding == "float32":
        assert got.dtype == np.float32 and np.array_equal(bits(got), bits(data))
    else:
        m = 65535 if encoding == "uint16" else 255
        want = np.floor(np.clip(data, 0, 1) * np.float32(m) + np.float32(0.5))
        assert got.dtype == (np.uint16 if m == 65535 else np.uint8)
        assert np.array_equal(got.astype(np.float64), want)
    with tifffile.TiffFile(f) as t:
        assert t.byteorder == (">" if big else "<")


@pytest.mark.parametrize("dtype", ["float32", "float16", "uint16", "uint8", "float64"])
@pytest.mark.parametrize("planar", ["contig", "separate"])
@pytest.mark.parametrize("order", ["<", ">"])
def test_we_read_tifffiles_files(dtype, planar, order, tiff_tool, tifffile, tmp_path):
    rng = np.random.default_rng(6)
    if dtype.startswith("float"):
        data = rng.uniform(-2, 5, (9, 31, 3)).astype(dtype)
    else:
        data = rng.integers(0, np.iinfo(dtype).max + 1, (9, 31, 3)).astype(dtype)
    f = tmp_path / f"tf_{dtype}_{planar}.tif"
    stored = np.ascontiguousarray(np.moveaxis(data, -1, 0)) if planar == "separate" else data
    tifffile.imwrite(f, stored, photometric="rgb", planarconfig=planar, byteorder=order, rowsperstrip=2)
    got, info = ours_decode(tiff_tool, f, tmp_path)
    assert info["planar_separate"] == (planar == "separate")
    if dtype.startswith("float"):
        assert np.array_equal(got, data.astype(np.float32))
    else:
        m = np.iinfo(dtype).max
        assert np.array_equal(got, (data.astype(np.float32) / np.float32(m)))
    # Grey.
    grey = np.ascontiguousarray(data[..., 0])
    tifffile.imwrite(f, grey, photometric="minisblack", byteorder=order)
    got, info = ours_decode(tiff_tool, f, tmp_path)
    assert info["channels"] == "y"


# tifffile is not a LogLuv referee: it decodes SGILOG only through a codec imagecodecs
# does not have (2026.3.6 has none), so libtiff itself (above) and Radiance's ra_tiff
# (below) referee the LogLuv encodings.


# ---------------------------------------------------------------- Radiance's ra_tiff


def radiance_rgb_to_xyz():
    """Radiance standard primaries, equal-energy white: RGB -> XYZ."""
    prims, white = [(0.640, 0.330), (0.290, 0.600), (0.150, 0.060)], (1 / 3, 1 / 3)
    p = np.array([[x / y, 1.0, (1 - x - y) / y] for x, y in prims]).T
    w = np.array([white[0] / white[1], 1.0, (1 - white[0] - white[1]) / white[1]])
    return p * np.linalg.solve(p, w)


def test_radiance_ra_tiff_agrees(tiff_tool, libtiff, radiance_bin, tmp_path):
    """Larson's own converter (Radiance ra_tiff, over libtiff): its 32-bit LogLuv files hold
    exactly our codes for the same picture, and it reads our LogLuv files back with the
    same STONITS meaning (cd/m^2 = Y x STONITS, i.e. EXPOSURE = 179 / STONITS)."""
    rng = np.random.default_rng(9)
    h, w = 40, 64
    a = np.exp(rng.uniform(-8, 8, (h, w, 3))).astype("<f4")
    a[:, :5] = 0.5
    (tmp_path / "a.f32").write_bytes(a.tobytes())
    pic = tmp_path / "r.hdr"
    with open(pic, "wb") as f:
        subprocess.run([radiance_bin / "pvalue", "-r", "-h", "-H", "-df", "-y", str(h), "+x", str(w),
                        tmp_path / "a.f32"], stdout=f, check=True)
    c = np.frombuffer(run([radiance_bin / "pvalue", "-h", "-H", "-df", pic]).stdout, np.float32)
    c = c.reshape(h, w, 3)
    y = (c.astype(np.float64) @ radiance_rgb_to_xyz().T)[..., 1]

    # ra_tiff -L (32-bit LogLuv, libtiff's NODITHER default) = our codes.
    lib32 = tmp_path / "ra32.tif"
    run([radiance_bin / "ra_tiff", "-L", pic, lib32])
    ours32 = ours_encode(tiff_tool, tmp_path, "ours32", c, "logluv32", "radiance", rows=h, stonits=179)
    assert np.array_equal(libtiff.read(lib32, FMT_RAW, np.uint32), libtiff.read(ours32, FMT_RAW, np.uint32))
    got, info = ours_decode(tiff_tool, lib32, tmp_path)
    assert info["encoding"] == "LogLuv32" and info["stonits"] == 179.0
    assert np.max(np.abs(got[..., 1] / y - 1)) < 0.00136

    # ra_tiff -l (24-bit, randomly dithered by libtiff's default): within one step.
    lib24 = tmp_path / "ra24.tif"
    run([radiance_bin / "ra_tiff", "-l", pic, lib24])
    got, info = ours_decode(tiff_tool, lib24, tmp_path)
    assert info["encoding"] == "LogLuv24"
    ok = (y > 3e-4) & (y < 15)
    assert np.max(np.abs(got[..., 1][ok] / y[ok] - 1)) < 0.011

    # ra_tiff -r reads ours: EXPOSURE = 179 / STONITS, values kept (RGBE and clipping of
    # the few colours LogLuv's chromaticity steps push outside the RGB gamut allowed).
    for enc, tol in (("logluv32", 0.03), ("logluv24", 0.04)):
        f = ours_encode(tiff_tool, tmp_path, f"r_{enc}", c, enc, "radiance", stonits=100)
        back = tmp_path / f"back_{enc}.hdr"
        run([radiance_bin / "ra_tiff", "-r", f, back])
        header = back.read_bytes().split(b"\n\n")[0].decode()
        assert "EXPOSURE=1.7900e+00" in header, header
        b = np.frombuffer(run([radiance_bin / "pvalue", "-h", "-H", "-df", back]).stdout, np.float32)
        b = b.reshape(h, w, 3)
        ok = (y > 3e-4) & (y < 15) if enc == "logluv24" else y > 0
        err = np.abs(b - c).max(-1) / c.max(-1)
        assert err[ok].max() < tol, (enc, err[ok].max())
