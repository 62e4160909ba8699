"""Real-world HDR corpus (conformance/hdr_corpus/, sources and licences in its SOURCES.md):
files written by other programs, read by Candela to the same values as each format's own
library reads them.

Candela's reading of a file is taken from `candela convert FILE OUT.exr --compression
float-none`: a float OpenEXR keeps every decoded sample exactly (half and float32 samples
convert to float32 without rounding), keeps the primaries (``chromaticities``) and keeps
the exposure in the ``candelaExposure`` attribute while the samples stay as stored (so the
exposure is checked too: the header's for Radiance, 1/|scale| for PFM, 1 for OpenEXR and
TIFF). The output is read back with the OpenEXR Python binding.

Referees, one per class (folder):

* ``radiance/``: Radiance 6 (pyradiance wheel) ``pvalue -h -H -df``, the stored floats of
  the decoded RGBE (no ``-o``: pvalue then undoes nothing, like Candela), in file scanline
  order, turned top-down with the resolution string that ``getinfo -d`` prints. The header
  comes from ``getinfo``: the exposure is the product of the picture's own ``EXPOSURE=``
  lines (indented lines belong to the headers of input pictures and do not count, as in
  Radiance's ``isexpos``), the primaries are its own ``PRIMARIES=`` line or Radiance's
  default, the pixel aspect the product of its ``PIXASPECT=`` lines (the OpenEXR's
  ``pixelAspectRatio`` is its reciprocal). Samples must be identical (float32 equality,
  recorded at rtol 1e-6).
* ``openexr/``: the ``OpenEXR`` binding (3.5.3, the C++ library). The part and channels
  are the ones Candela documents (openexr.rs): the first flat part with ``R G B [A]`` or
  ``Y [A]``, unprefixed names before ``layer.`` prefixes. Identical samples, NaN and Inf
  included, except DWAA/DWAB, whose decoding is lossy-codec arithmetic: there at most
  ``DWA_MAX_ULPS`` half ULPs and at most 0.1 % of the samples may differ. The
  ``chromaticities`` are kept (Rec. 709 / D65 when the file has none). The binding does
  not convert luminance/chroma (``Y RY BY``) files to RGB (it returns the sub-sampled
  ``RY``/``BY`` planes as stored), so for those only the luminance is compared: the ``Y`` of
  Candela's RGB (weights from the chromaticities, as OpenEXR's RgbaYca) against the stored
  ``Y``.
* ``tiff/``: SGILOG / SGILOG24 through libtiff itself (ctypes, ``SGILOGDATAFMT_FLOAT``, the
  helpers of test_tiff.py): XYZ (LogLuv) or Y (LogL), bit for bit. Float TIFF through
  tifffile (with imagecodecs for LZW and the predictors); float64 files may differ by the
  float32 rounding.
* ``pfm/``: an independent numpy reading of the stored samples (``parse_pfm`` of
  test_exr_pfm_ldr.py), identical; the exposure must be 1/|scale|. OpenCV
  (``cv2.imread(..., IMREAD_UNCHANGED)``) is a second referee where |scale| is 1: for
  other scales it returns sample / |scale| (``hopper_be.pfm``, scale 2.5), the reciprocal
  of the physical value sample x |scale| that Candela's exposure 1/|scale| stands for.

Files that no referee reads as an image (damaged files, resolution bombs, deep OpenEXR,
which the binding returns as per-pixel sample lists and OpenEXR's RGBA interface refuses)
are listed in ``REFUSED``: the referee must refuse them too, and Candela must exit with a
typed error (status neither 0 nor 101, no panic) naming the file and the problem.

Files that a referee reads but Candela does not are listed in ``XFAIL`` with Candela's
error at the time of writing; they run as ``xfail(strict=True)``, so the suite fails as
soon as one of them starts to pass, and `test_xfail_files_are_read_by_the_referee` makes
sure the referee really reads each of them. The worst agreement per class is printed in
the "observed agreement" table at the end of the run.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from render_reference import radiance_env
from test_exr_pfm_ldr import exr_channels, parse_pfm
from test_radiance import from_file_order
from test_tiff import FMT_FLOAT, LOGL, SGILOG, SGILOG24, libtiff, tiff_tools  # noqa: F401 (fixtures)

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "conformance" / "hdr_corpus"
CLASSES = ("radiance", "openexr", "tiff", "pfm")
FILES = sorted(str(p.relative_to(CORPUS)) for c in CLASSES for p in (CORPUS / c).iterdir() if p.is_file())

DWA_MAX_ULPS = 16
RADIANCE_PRIMARIES = (0.640, 0.330, 0.290, 0.600, 0.150, 0.060, 1 / 3, 1 / 3)
REC709_D65 = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)


# Read by the referee, refused by Candela today: Candela's exact error message.
XFAIL = {
    # Luminance/chroma with B44 compression: the `exr` crate's B44 decoder miscounts
    # sub-sampled channels (the ZIP/PIZ/PXR24/... luminance/chroma files are read).
    "openexr/LuminanceChroma_Flowers.exr":
        "OpenEXR part 0 is B44-compressed with the sub-sampled channel 'BY', which this reader "
        "cannot decode; re-save it with ZIP or PIZ compression, e.g. `oiiotool in.exr "
        "--compression zip -o out.exr`",
    # OpenEXR's own tests of a wrong `type` attribute: OpenEXR reads each as the flat
    # image it is.
    "openexr/scanline_with_deepscanline_type.exr":
        "OpenEXR header uses a feature not supported: deep data not supported yet",
    "openexr/tiled_with_scanlineimage_type.exr":
        "invalid OpenEXR pixel block: compressed ZIP16 data (invalid: zlib-compressed data malformed)",
}

# Read by no referee: what Candela's error must say (besides the file name).
REFUSED = {
    "radiance/oiio_bomb-40000.hdr": "exceeds the limit",  # 40000 x 40000, 53 bytes
    "radiance/oiio_crash-res.hdr": "not an image in a known format",  # no '#?', bad resolution
    "openexr/comp_bad_pos_bounds_piz.exr": "OpenEXR",
    "openexr/comp_early_eof_piz.exr": "invalid OpenEXR header",
    "openexr/comp_short_decode_piz.exr": "OpenEXR",
    "openexr/invalid.exr": "not an image in a known format",
    "openexr/openexr_tiled.exr": "invalid OpenEXR pixel data",
    "openexr/oiio_bomb.exr": "exceeds the limit",  # 46340 x 46340 in 464 bytes
    "openexr/oiio_incomplete.exr": "invalid OpenEXR pixel block",  # truncated
    "openexr/oiio_tinydeep.exr": "deep data not supported",
    "openexr/oiio_resampled-balls.exr": "deep data not supported",
}


def _param(rel):
    if rel in XFAIL:
        return pytest.param(rel, marks=pytest.mark.xfail(strict=True, reason=f"candela: {XFAIL[rel]}"))
    return rel


READ_FILES = [_param(f) for f in FILES if f not in REFUSED]


# ---------------------------------------------------------------- helpers


def run_candela(candela_bin, src: Path, out: Path):
    cmd = [str(candela_bin), "convert", str(src), str(out), "--compression", "float-none"]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def candela_read(candela_bin, src: Path, tmp_path: Path):
    """Candela's samples (h, w, c float32 in channel order R G B [A] or Y [A]) and header."""
    out = tmp_path / "candela.exr"
    proc = run_candela(candela_bin, src, out)
    assert "panicked" not in proc.stderr, proc.stderr
    assert proc.returncode == 0, (
        f"candela convert {src.name} failed ({proc.returncode}): {proc.stderr.strip()}")
    header, ch = exr_channels(out)
    names = [c for c in ("R", "G", "B", "Y", "A") if c in ch]
    assert names in (["R", "G", "B"], ["R", "G", "B", "A"], ["Y"], ["Y", "A"]), sorted(ch)
    return np.stack([ch[c].astype(np.float32) for c in names], -1), names, header


def candela_exposure(header):
    """Candela's exposure: the custom double attribute candelaExposure (1 when absent)."""
    return float(np.asarray(header.get("candelaExposure", 1.0), np.float64).reshape(-1)[0])


def agreement(ours, ref, rtol, atol=0.0):
    """(max rel err, max abs err, tolerance used) over finite reference samples; NaN must
    meet NaN and infinities must be equal."""
    with np.errstate(invalid="ignore"):  # NaN payloads of half samples
        ours = np.asarray(ours, np.float64)
        ref = np.asarray(ref, np.float64)
    assert ours.shape == ref.shape, f"shape {ours.shape} != referee {ref.shape}"
    nan = np.isnan(ref)
    assert np.array_equal(np.isnan(ours), nan), "NaN samples differ"
    inf = np.isinf(ref)
    assert np.array_equal(ours[inf], ref[inf]), "infinite samples differ"
    fin = ~(nan | inf)
    d = np.abs(ours[fin] - ref[fin])
    if d.size == 0:
        return 0.0, 0.0, 0.0
    den = atol + rtol * np.abs(ref[fin])
    used = np.where(d == 0, 0.0, d / np.where(den == 0, 1e-300, den))
    rel = np.where(d == 0, 0.0, d / np.maximum(np.abs(ref[fin]), 1e-300))
    return float(rel.max()), float(d.max()), float(used.max())


def half_ulps(a, b):
    """|a - b| in half-float ULPs (both exactly representable as half)."""
    def key(x):
        u = np.asarray(x, np.float32).astype(np.float16).view(np.uint16).astype(np.int32)
        return np.where(u & 0x8000, -(u & 0x7FFF), u)
    return np.abs(key(a) - key(b))


@pytest.fixture(scope="module")
def stats(record):
    """Per-class worst agreement over all files (n = samples compared), handed to the
    suite's `record` table once the module is done."""
    acc: dict[str, list] = {}
    yield acc
    for name, (mr, ma, used, n, rtol, atol) in sorted(acc.items()):
        record(name, mr, ma, used, n, rtol, atol)


def note(stats, name, mr, ma, used, n, rtol, atol):
    old = stats.get(name)
    if old is None:
        stats[name] = [mr, ma, used, n, rtol, atol]
    else:
        old[:4] = [max(old[0], mr), max(old[1], ma), max(old[2], used), old[3] + n]


def check(stats, name, ours, ref, rtol, atol=0.0):
    mr, ma, used = agreement(ours, ref, rtol, atol)
    note(stats, name, mr, ma, used, int(np.asarray(ref).size), rtol, atol)
    assert used <= 1.0, f"{name}: max rel {mr:.3e}, max abs {ma:.3e} (tolerance used {used:.2f})"


def assert_chromaticities(header, want, tol, what):
    got = header.get("chromaticities")
    assert got is not None, "Candela's OpenEXR has no chromaticities"
    assert np.allclose(np.asarray(got, np.float64), want, atol=tol), f"{what}: {tuple(got)} != {want}"


# ---------------------------------------------------------------- referees


def radiance_reference(path: Path):
    """(top-down float32 pixels, exposure, primaries, pixel aspect), or None if Radiance
    refuses the file."""
    import pyradiance

    bindir = Path(pyradiance.__file__).parent / "bin"
    env = radiance_env()
    res = subprocess.run([str(bindir / "getinfo"), "-d", str(path)], capture_output=True, text=True, env=env)
    px = subprocess.run([str(bindir / "pvalue"), "-h", "-H", "-df", str(path)], capture_output=True, env=env)
    if res.returncode or px.returncode or "bad header" in res.stdout:
        return None
    m = re.search(r"([-+])([XY])\s+(\d+)\s+([-+])([XY])\s+(\d+)", res.stdout)
    assert m, res.stdout
    major_sign, major, n_major, minor_sign, _, n_minor = m.groups()
    x_major = major == "X"
    w, h = (int(n_major), int(n_minor)) if x_major else (int(n_minor), int(n_major))
    # test_radiance's orientation bits: 1 = X major, 2 = major axis positive, 4 = minor positive.
    bits = int(x_major) | (2 if major_sign == "+" else 0) | (4 if minor_sign == "+" else 0)
    raw = np.frombuffer(px.stdout, dtype=np.float32)
    scan = raw.reshape((w, h, 3) if x_major else (h, w, 3))
    pixels = from_file_order(scan, bits, w, h)
    info = subprocess.run([str(bindir / "getinfo"), str(path)], capture_output=True, text=True,
                          env=env, errors="replace").stdout
    exposure, primaries, aspect = 1.0, RADIANCE_PRIMARIES, 1.0
    for line in info.splitlines()[1:]:
        if not line.startswith("\t") or line[1:2].isspace():
            continue  # the file-name line, or a line of an input picture's header
        line = line[1:]
        if line.startswith("EXPOSURE="):
            exposure *= float(line.split("=", 1)[1])
        elif line.startswith("PRIMARIES="):
            primaries = tuple(float(v) for v in line.split("=", 1)[1].split())
        elif line.startswith("PIXASPECT="):
            aspect *= float(line.split("=", 1)[1])
    return pixels, exposure, primaries, aspect


def exr_reference(path: Path):
    """(kind, samples h x w x c, header) of the part and channels Candela reads: kind "rgb"
    or "y", "yc" (luminance/chroma: the Y plane only) or "other" (no colour channel).
    None if the binding gives no flat image. A part with only some of R G B (and no Y)
    reads as OpenEXR's RGBA interface reads it, the missing channels 0."""
    import OpenEXR

    try:
        f = OpenEXR.File(str(path), separate_channels=True)
    except Exception:  # noqa: BLE001 (the binding raises RuntimeError / ValueError)
        return None
    with f:
        for part in f.parts:
            header = dict(part.header)
            if "deep" in str(header.get("type", "")):
                continue
            ch = {k: np.array(v.pixels) for k, v in part.channels.items()}
            if any(v.dtype == object for v in ch.values()):
                continue
            prefixes = [""] + sorted({k.rsplit(".", 1)[0] + "." for k in ch if "." in k})
            for p in prefixes:
                alpha = [ch[p + "A"]] if p + "A" in ch else []
                if all(p + c in ch for c in "RGB"):
                    return "rgb", np.stack([ch[p + c] for c in "RGB"] + alpha, -1), header
                if p + "Y" in ch and (p + "RY" in ch or p + "BY" in ch):
                    return "yc", ch[p + "Y"][..., None], header
                if p + "Y" in ch:
                    return "y", np.stack([ch[p + "Y"]] + alpha, -1), header
            rgb = [ch.get(c) for c in "RGB"]
            if any(c is not None for c in rgb):
                # Some of R G B only: OpenEXR's RGBA interface fills the others with 0.
                like = next(c for c in rgb if c is not None)
                planes = [c if c is not None else np.zeros_like(like) for c in rgb]
                return "rgb", np.stack(planes + ([ch["A"]] if "A" in ch else []), -1), header
            if ch:  # a flat part without any colour channel
                return "other", np.stack([ch[k] for k in sorted(ch)], -1), header
    return None


def luminance_weights(chroma):
    """Y row of the RGB -> XYZ matrix of chromaticities (x, y of R, G, B, white), white
    Y = 1 (as OpenEXR's computeYw); columns (x, y, z) so that XYZ primaries (blue y = 0) work."""
    xr, yr, xg, yg, xb, yb, xw, yw = chroma
    prim = np.array([[xr, xg, xb], [yr, yg, yb], [1 - xr - yr, 1 - xg - yg, 1 - xb - yb]])
    white = np.array([xw / yw, 1.0, (1 - xw - yw) / yw])
    return prim[1] * np.linalg.solve(prim, white)


def tiff_reference(path: Path, get_libtiff):
    """(samples h x w x c, what) as libtiff (SGILOG; `get_libtiff()` gives the ctypes
    wrapper) or tifffile reads them."""
    import tifffile

    with tifffile.TiffFile(path) as t:
        page = t.pages[0]
        comp, photometric = int(page.compression), int(page.photometric)
        if comp in (SGILOG, SGILOG24):
            what = "LogL" if photometric == LOGL else "LogLuv"
            return get_libtiff().read(path, FMT_FLOAT, np.float32), what
        if comp not in (1, 8, 32946):  # LZW and the rest need imagecodecs
            pytest.importorskip("imagecodecs", reason="tifffile needs imagecodecs for this compression")
        arr = page.asarray()
        if int(page.planarconfig) == 2 and arr.ndim == 3:
            arr = np.moveaxis(arr, 0, -1)
        if arr.ndim == 2:
            arr = arr[..., None]
        return arr, f"float{arr.dtype.itemsize * 8}"


# ---------------------------------------------------------------- tests


def test_corpus_is_complete_and_documented():
    """At least 40 files, all four classes, each file listed in SOURCES.md, at most 3 MB
    each and 30 MB together, and every expectation names a file that exists."""
    assert len(FILES) >= 40, len(FILES)
    for c in CLASSES:
        assert any(f.startswith(c + "/") for f in FILES), c
    sources = (CORPUS / "SOURCES.md").read_text()
    listed = set(re.findall(r"^\| `([^`]+)` \|", sources, flags=re.M))
    assert sorted(listed) == FILES, (sorted(set(FILES) - listed), sorted(listed - set(FILES)))
    sizes = [(CORPUS / f).stat().st_size for f in FILES]
    assert max(sizes) <= 3 * 2**20 and sum(sizes) <= 30 * 2**20
    assert set(XFAIL) <= set(FILES) and set(REFUSED) <= set(FILES)
    assert not set(XFAIL) & set(REFUSED)


@pytest.mark.parametrize("rel", READ_FILES)
def test_candela_reads_like_the_referee(rel, candela_bin, stats, request, tmp_path):
    cls = rel.split("/", 1)[0]
    path = CORPUS / rel
    if cls == "radiance":
        request.getfixturevalue("radiance_bin")  # skips without the pyradiance wheel
        ref = radiance_reference(path)
        assert ref is not None, f"Radiance does not read {rel}"
        pixels, exposure, primaries, aspect = ref
        ours, names, header = candela_read(candela_bin, path, tmp_path)
        assert names == ["R", "G", "B"]
        check(stats, "hdr corpus: Radiance vs pvalue -df", ours, pixels, rtol=1e-6)
        assert np.array_equal(ours, pixels), "RGBE samples must decode identically"
        got_exposure = candela_exposure(header)
        assert got_exposure == pytest.approx(exposure, rel=1e-9), (got_exposure, exposure)
        assert_chromaticities(header, primaries, 1e-4, "PRIMARIES")
        # PIXASPECT is pixel height / width, OpenEXR's pixelAspectRatio width / height.
        got_aspect = float(np.asarray(header.get("pixelAspectRatio", 1.0)).reshape(-1)[0])
        assert got_aspect == pytest.approx(1 / aspect, rel=1e-6), (got_aspect, aspect)
    elif cls == "openexr":
        ref = exr_reference(path)
        assert ref is not None, f"OpenEXR does not read {rel}"
        kind, samples, src_header = ref
        ours, names, header = candela_read(candela_bin, path, tmp_path)
        chroma = src_header.get("chromaticities")
        want_chroma = REC709_D65 if chroma is None else tuple(float(v) for v in chroma)
        if kind == "yc":
            assert names[:3] == ["R", "G", "B"], names
            lum = ours[..., :3].astype(np.float64) @ luminance_weights(want_chroma)
            check(stats, "hdr corpus: OpenEXR Y/RY/BY, luminance only", lum[..., None], samples,
                  rtol=4e-3, atol=1e-4 * float(np.nanmax(np.abs(samples.astype(np.float64)))))
            return
        assert kind in ("rgb", "y"), f"{rel}: the referee's channels are {kind}"
        assert len(names) == samples.shape[-1], (names, samples.shape)
        comp = str(src_header.get("compression", ""))
        ref32 = samples.astype(np.float32)
        if "DWA" in comp:
            mr, ma, _ = agreement(ours, ref32, rtol=1.0)  # shapes, NaN and Inf
            ulps = half_ulps(ours, ref32)
            fin = np.isfinite(ref32)
            worst = int(ulps[fin].max(initial=0))
            note(stats, "hdr corpus: OpenEXR DWAA/DWAB (tol = 16 half ULPs)", mr, ma, worst / DWA_MAX_ULPS,
                 int(ref32.size), 0.0, 0.0)
            assert worst <= DWA_MAX_ULPS, f"{worst} half ULPs"
            assert np.mean(ulps[fin] > 0) <= 1e-3, np.mean(ulps[fin] > 0)
        else:
            check(stats, "hdr corpus: OpenEXR vs OpenEXR 3.5 binding", ours, ref32, rtol=1e-6)
            assert np.array_equal(ours, ref32, equal_nan=True), "samples must be identical"
        assert_chromaticities(header, want_chroma, 1e-6, "chromaticities")
        assert candela_exposure(header) == candela_exposure(src_header)  # 1: OpenEXR has none
    elif cls == "tiff":
        samples, what = tiff_reference(path, lambda: request.getfixturevalue("libtiff"))
        ours, names, header = candela_read(candela_bin, path, tmp_path)
        assert len(names) == samples.shape[-1], (names, samples.shape)
        if what.startswith("Log"):
            check(stats, f"hdr corpus: TIFF {what} vs libtiff float", ours, samples, rtol=1e-6)
            assert np.array_equal(ours, samples), "LogLuv must decode bit for bit"
            assert_chromaticities(header, (1, 0, 0, 1, 0, 0, 1 / 3, 1 / 3), 1e-6, "CIE XYZ")
        else:
            rtol = 1.2e-7 if samples.dtype == np.float64 else 1e-6
            check(stats, "hdr corpus: float TIFF vs tifffile", ours, samples, rtol=rtol)
            if samples.dtype != np.float64:
                assert np.array_equal(ours, samples, equal_nan=True)
        assert candela_exposure(header) == 1.0  # TIFF has no exposure (STONITS is a scale)
    elif cls == "pfm":
        stored, scale, grey = parse_pfm(path.read_bytes())
        ours, names, header = candela_read(candela_bin, path, tmp_path)
        assert names == (["Y"] if grey else ["R", "G", "B"]), names
        check(stats, "hdr corpus: PFM vs numpy parse", ours, stored, rtol=1e-6)
        assert np.array_equal(ours, stored, equal_nan=True)
        got_exposure = candela_exposure(header)
        assert got_exposure == pytest.approx(1 / abs(scale), rel=1e-12)
        if abs(scale) == 1.0:
            import cv2

            cv = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            cv = cv[..., None] if cv.ndim == 2 else cv[..., ::-1]  # BGR -> RGB
            assert np.array_equal(ours, cv, equal_nan=True), "OpenCV reads other samples"
    else:  # pragma: no cover
        pytest.fail(f"unknown class {cls}")


@pytest.mark.parametrize("rel", sorted(XFAIL))
def test_xfail_files_are_read_by_the_referee(rel, request):
    """The expected failures are Candela's, not the referee's."""
    path = CORPUS / rel
    cls = rel.split("/", 1)[0]
    if cls == "openexr":
        ref = exr_reference(path)
        assert ref is not None and ref[0] in ("rgb", "y", "yc") and ref[1].size > 0, rel
    elif cls == "tiff":
        samples, _ = tiff_reference(path, lambda: request.getfixturevalue("libtiff"))
        assert samples.size > 0 and np.isfinite(samples).any()
    else:
        pytest.fail(f"no referee check for the class of {rel}")


@pytest.mark.parametrize("rel", sorted(REFUSED))
def test_unreadable_files_get_a_clear_error(rel, candela_bin, request, tmp_path):
    path = CORPUS / rel
    cls = rel.split("/", 1)[0]
    if cls == "radiance":
        request.getfixturevalue("radiance_bin")
        assert radiance_reference(path) is None, f"Radiance reads {rel}"
    elif cls == "openexr":
        ref = exr_reference(path)
        assert ref is None or ref[0] == "other", f"OpenEXR reads {rel} as {ref[0]}"
    proc = run_candela(candela_bin, path, tmp_path / "out.exr")
    assert proc.returncode not in (0, 101), (proc.returncode, proc.stderr)
    assert "panicked" not in proc.stderr, proc.stderr
    msg = proc.stderr.strip()
    assert str(path) in msg, msg
    assert REFUSED[rel] in msg, msg
    assert not (tmp_path / "out.exr").exists()
