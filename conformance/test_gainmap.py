"""Gain-map JPEG (Ultra HDR, ISO 21496-1, Adobe hdrgm, CIPA DC-007 MPF) against libultrahdr.

Referee: libultrahdr as bundled in PyPI ``imagecodecs`` (``ultrahdr_check``,
``ultrahdr_encode``, ``ultrahdr_decode``; float16 output is linear Rec. 709 with SDR
white at 1.0, clipped at 10000 cd/m² = 49.26 × 203). Pillow decodes the SDR base as a
plain JPEG.

* Our files (``candela convert IN OUT.jpg --gain-map --quality 95``) pass
  ``ultrahdr_check`` and libultrahdr's decode at full boost matches our HDR input
  (luminance relative to SDR white 203 cd/m², BT.2408) within median 3 % / P95 8 %.
* libultrahdr's files (ISO 21496-1 metadata only) decode with Candela within 0.05 stop
  of libultrahdr's own decode (luminance, median and P95).
* Hostile files (truncated gain map, broken MPF offset, gamma 0, negative boost range)
  give the SDR base with a ``gain map ignored`` note, or a one-line error, never a crash.

Inputs: HDR pictures of the repository (the CC0 Royal Esplanade map, Radiance test
pictures of the HDR corpus).
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

imagecodecs = pytest.importorskip("imagecodecs", reason="imagecodecs not installed")
PIL_Image = pytest.importorskip("PIL.Image", reason="Pillow not installed")

ROOT = Path(__file__).resolve().parent.parent
PICTURES = [
    ROOT / "conformance/envmaps/royal_esplanade_1k.hdr",
    ROOT / "conformance/hdr_corpus/radiance/tulips.hdr",
    ROOT / "conformance/hdr_corpus/radiance/cabin.hdr",
]
SDR_WHITE = 203.0
LIBULTRAHDR_CLIP = 10000.0 / SDR_WHITE
REC709_Y = np.array([0.2126, 0.7152, 0.0722])
ISO_URN = b"urn:iso:std:iso:ts:21496:-1\0"


def run(bin_, *args, ok=True):
    p = subprocess.run([str(bin_), *map(str, args)], capture_output=True, text=True)
    assert "panicked" not in p.stderr, p.stderr
    assert p.returncode in (0, 1, 2), f"killed by a signal: {p.returncode} {p.stderr}"
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def read_pfm(path: Path) -> np.ndarray:
    """Netpbm pfm(5): header tokens, sign of scale = byte order, rows bottom to top."""
    data = path.read_bytes()
    parts = data.split(b"\n", 3)
    kind, (w, h), scale = parts[0].strip(), map(int, parts[1].split()), float(parts[2])
    c = 3 if kind == b"PF" else 1
    a = np.frombuffer(parts[3], dtype="<f4" if scale < 0 else ">f4", count=w * h * c)
    return a.reshape(h, w, c)[::-1].astype(np.float64)


def hdr_input(bin_, pic: Path, tmp: Path) -> np.ndarray:
    """The input picture in linear sRGB, SDR white (203 cd/m²) = 1."""
    pfm = tmp / (pic.stem + "_in.pfm")
    run(bin_, "convert", pic, pfm, "--primaries", "srgb")
    info = json.loads(run(bin_, "info", "--json", pic).stdout)
    k = info["photometric_scale_cd_m2"] / info["exposure"] / SDR_WHITE
    return read_pfm(pfm) * k


def luminance(a: np.ndarray) -> np.ndarray:
    return a[..., :3] @ REC709_Y


@pytest.mark.parametrize("channels", [3, 1])
@pytest.mark.parametrize("pic", PICTURES, ids=lambda p: p.stem)
def test_our_files_pass_libultrahdr(candela_bin, tmp_path, pic, channels):
    ref = hdr_input(candela_bin, pic, tmp_path)
    out = tmp_path / "gm.jpg"
    run(candela_bin, "convert", pic, out, "--gain-map", "--quality", "95",
        "--gain-map-channels", channels)
    data = out.read_bytes()
    assert imagecodecs.ultrahdr_check(data) is True
    dec = imagecodecs.ultrahdr_decode(data).astype(np.float64)
    assert dec.shape[:2] == ref.shape[:2]
    y_ref = np.minimum(luminance(ref), LIBULTRAHDR_CLIP)
    y_dec = luminance(dec)
    # Pixels darker than 1/200 of SDR white (1 cd/m²) are left out of the relative error.
    m = y_ref > 0.005
    rel = np.abs(y_dec[m] - y_ref[m]) / y_ref[m]
    median, p95 = float(np.median(rel)), float(np.percentile(rel, 95))
    print(f"{pic.stem} {channels} ch: median {median:.4f} P95 {p95:.4f} over {m.sum()} px")
    assert median < 0.03 and p95 < 0.08, (median, p95)
    # The SDR base is an ordinary JPEG.
    with PIL_Image.open(out) as im:
        im.load()
        assert im.format == "JPEG" and im.size == (ref.shape[1], ref.shape[0])
        sdr = np.asarray(im.convert("RGB"), dtype=np.float64)
    assert 5 < sdr.mean() < 250
    # Candela's own reader at headroom 0 gives that base (within decoder rounding).
    base = tmp_path / "base.pfm"
    run(candela_bin, "convert", out, base, "--headroom", "0")
    ours = read_pfm(base)
    lin = np.where(sdr / 255 <= 0.04045, sdr / 255 / 12.92, ((sdr / 255 + 0.055) / 1.055) ** 2.4)
    assert np.median(np.abs(ours - lin)) < 2 / 255


def test_info_lists_the_metadata(candela_bin, tmp_path):
    out = tmp_path / "gm.jpg"
    run(candela_bin, "convert", PICTURES[0], out, "--gain-map", "--sdr-white", "250")
    info = json.loads(run(candela_bin, "info", "--json", out).stdout)
    g = info["gain_map"]
    assert g["iso_21496_1"] and g["xmp_hdrgm"] and g["located_by"] == "Mpf"
    assert g["sdr_white_cd_m2"] == 250 and info["photometric_scale_cd_m2"] == 250
    assert g["hdr_capacity_max_log2"] > 0 and g["gamma"] == [1.0, 1.0, 1.0]
    # The absolute scale survives: mean luminance as the input's (within 5 %).
    src = json.loads(run(candela_bin, "info", "--json", PICTURES[0]).stdout)
    ratio = info["luminance_cd_m2"]["mean"] / src["luminance_cd_m2"]["mean"]
    assert 0.95 < ratio < 1.05, ratio


def libultrahdr_file(ref: np.ndarray) -> bytes:
    rgba = np.ones(ref.shape[:2] + (4,), np.float16)
    rgba[..., :3] = np.minimum(ref, 60000)
    return imagecodecs.ultrahdr_encode(rgba)


@pytest.mark.parametrize("pic", PICTURES, ids=lambda p: p.stem)
def test_libultrahdr_files_decode_with_candela(candela_bin, tmp_path, pic):
    # libultrahdr's float input: keep the picture within its 49x range.
    ref = hdr_input(candela_bin, pic, tmp_path)
    ref = ref * min(1.0, 40.0 / max(np.percentile(luminance(ref), 99.9), 1e-6))
    data = libultrahdr_file(ref)
    jpg = tmp_path / "u.jpg"
    jpg.write_bytes(data)
    want = imagecodecs.ultrahdr_decode(data).astype(np.float64)[..., :3]
    out = tmp_path / "u.pfm"
    run(candela_bin, "convert", jpg, out)
    got = read_pfm(out)
    m = luminance(want) > 0.005
    d = np.abs(np.log2(luminance(got)[m] / luminance(want)[m]))
    median, p95 = float(np.median(d)), float(np.percentile(d, 95))
    print(f"{pic.stem}: |log2| median {median:.4f} P95 {p95:.4f} max {d.max():.3f} stop")
    assert median < 0.05 and p95 < 0.05, (median, p95)
    # A smaller headroom dims the highlights, never brightens.
    half = tmp_path / "half.pfm"
    run(candela_bin, "convert", jpg, half, "--headroom", "1")
    assert luminance(read_pfm(half)).max() <= luminance(got).max() * 1.001


def corrupt(data: bytes, what: str) -> bytes:
    b = bytearray(data)
    if what == "truncated":
        return bytes(b[: len(b) - 500])
    if what == "mpf_offset":
        i = b.index(b"MPF\0")
        # Second MP entry's offset: entries start 50 bytes into the TIFF structure.
        at = i + 4 + 50 + 16 + 8
        b[at: at + 4] = (0x7FFFFF00).to_bytes(4, "big")
        return bytes(b)
    if what in ("gamma0", "negative_boost"):
        # Both metadata forms in the gain-map picture get the absurd value, in place.
        j = b.rindex(ISO_URN) + len(ISO_URN)
        denom = int.from_bytes(b[j + 5: j + 9], "big")
        first = j + 5 + 12  # per-channel values: min, max, gamma, offsets
        if what == "gamma0":
            b[first + 8: first + 12] = (0).to_bytes(4, "big")
        else:
            lo = int.from_bytes(b[first: first + 4], "big", signed=True)
            b[first + 4: first + 8] = (lo - 3 * denom).to_bytes(4, "big", signed=True)
        key = b'hdrgm:Gamma="' if what == "gamma0" else b'hdrgm:GainMapMax="'
        k = bytes(b).rindex(key) + len(key)
        end = b.index(b'"', k)
        value = b"0" if what == "gamma0" else b"-99"
        b[k:end] = value.ljust(end - k, b" ")
        return bytes(b)
    raise ValueError(what)


@pytest.mark.parametrize("what", ["truncated", "mpf_offset", "gamma0", "negative_boost"])
def test_hostile_files(candela_bin, tmp_path, what):
    good = tmp_path / "good.jpg"
    run(candela_bin, "convert", PICTURES[1], good, "--gain-map")
    bad = tmp_path / f"{what}.jpg"
    bad.write_bytes(corrupt(good.read_bytes(), what))
    # Plain reading: the SDR base (or the HDR, where another locator still finds the
    # map), never a crash.
    out = tmp_path / "out.pfm"
    p = run(candela_bin, "convert", bad, out, ok=False)
    if p.returncode == 0:
        img = read_pfm(out)
        assert np.isfinite(img).all()
        info = json.loads(run(candela_bin, "info", "--json", bad).stdout)
        header = " ".join(info["header"])
        if what != "mpf_offset":
            assert "gain map ignored" in header, header
            assert img.max() <= 1.0 + 1e-6
    else:
        assert p.stderr.startswith("candela: error:"), p.stderr
    # The strict reader (an explicit headroom) names the problem.
    p = run(candela_bin, "convert", bad, out, "--headroom", "2", ok=False)
    if what != "mpf_offset":
        assert p.returncode == 2
        msg = p.stderr.lower()
        assert any(w in msg for w in ("byte", "gamma", "boost", "truncated", "ends")), msg
    # libultrahdr on the same file, for the record (it may refuse or decode).
    try:
        imagecodecs.ultrahdr_decode(bad.read_bytes())
    except Exception:
        pass


def test_plain_jpeg_reads_as_before(candela_bin, tmp_path):
    plain = tmp_path / "plain.jpg"
    PIL_Image.fromarray(np.full((16, 24, 3), 128, np.uint8)).save(plain, quality=95)
    info = json.loads(run(candela_bin, "info", "--json", plain).stdout)
    assert info["gain_map"] is None and info["photometric_scale_cd_m2"] == 179
    p = run(candela_bin, "convert", plain, tmp_path / "x.pfm", "--headroom", "1", ok=False)
    assert p.returncode == 2 and "no gain map" in p.stderr
