"""HDR PNG (16-bit, cICP: BT.2020 primaries, PQ or HLG, full range) against colour-science.

``candela convert IN OUT.png --hdr pq|hlg --peak P`` converts the picture to BT.2020
(Bradford adaptation), takes absolute luminance (value × photometric scale / exposure),
scales any pixel whose largest channel exceeds the peak down to it (hue kept), and
encodes with SMPTE ST 2084 (``colour.models.eotf_inverse_ST2084``) or the BT.2100 HLG
inverse EOTF with L_W = peak, L_B = 0 (``colour.models.eotf_inverse_BT2100_HLG``).
The 16-bit codes, read with pypng, must lie within 16/65535 of colour-science's.
The chunk is checked byte for byte (PNG third edition §11.3.2.6: 9, 16|18, 0, 1).
"""

from __future__ import annotations

import json
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

import colour

png = pytest.importorskip("png", reason="pypng not installed (conformance/requirements.txt)")

ROOT = Path(__file__).resolve().parent.parent
PICTURES = [
    ROOT / "conformance/envmaps/royal_esplanade_1k.hdr",
    ROOT / "conformance/hdr_corpus/radiance/tulips.hdr",
    ROOT / "conformance/hdr_corpus/radiance/cabin.hdr",
]
# Radiance's standard primaries with equal-energy white (the files' colorimetry).
RADIANCE = colour.RGB_Colourspace(
    "Radiance",
    np.array([[0.640, 0.330], [0.290, 0.600], [0.150, 0.060]]),
    np.array([1 / 3, 1 / 3]),
    use_derived_matrix_RGB_to_XYZ=True,
    use_derived_matrix_XYZ_to_RGB=True,
)


def run(bin_, *args):
    p = subprocess.run([str(bin_), *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0 and "panicked" not in p.stderr, p.stderr
    return p


def read_pfm(path: Path) -> np.ndarray:
    parts = path.read_bytes().split(b"\n", 3)
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    a = np.frombuffer(parts[3], dtype="<f4" if scale < 0 else ">f4", count=w * h * 3)
    return a.reshape(h, w, 3)[::-1].astype(np.float64)


def chunks(data: bytes):
    pos = 8
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos: pos + 4])
        kind = data[pos + 4: pos + 8]
        body = data[pos + 8: pos + 8 + n]
        assert struct.unpack(">I", data[pos + 8 + n: pos + 12 + n])[0] == zlib.crc32(kind + body)
        yield kind, body
        pos += 12 + n


@pytest.mark.parametrize("transfer", ["pq", "hlg"])
@pytest.mark.parametrize("pic", PICTURES, ids=lambda p: p.stem)
def test_hdr_png_codes(candela_bin, tmp_path, pic, transfer):
    peak = 1000.0
    raw = tmp_path / "in.pfm"
    run(candela_bin, "convert", pic, raw)
    info = json.loads(run(candela_bin, "info", "--json", pic).stdout)
    k = info["photometric_scale_cd_m2"] / info["exposure"]
    rgb = colour.RGB_to_RGB(
        read_pfm(raw), RADIANCE, colour.RGB_COLOURSPACES["ITU-R BT.2020"],
        chromatic_adaptation_transform="Bradford",
    ) * k
    rgb = np.maximum(rgb, 0)
    m = rgb.max(-1, keepdims=True)
    rgb = np.where(m > peak, rgb * peak / np.maximum(m, 1e-30), rgb)
    if transfer == "pq":
        want = colour.models.eotf_inverse_ST2084(rgb)
    else:
        want = colour.models.eotf_inverse_BT2100_HLG(rgb, L_B=0, L_W=peak)
    want = np.round(np.clip(want, 0, 1) * 65535)

    out = tmp_path / "out.png"
    run(candela_bin, "convert", pic, out, "--hdr", transfer, "--peak", peak)
    data = out.read_bytes()
    found = dict(chunks(data))
    assert found[b"cICP"] == bytes([9, 16 if transfer == "pq" else 18, 0, 1])
    names = [c for c, _ in chunks(data)]
    assert names.index(b"cICP") < names.index(b"IDAT")
    assert not {b"gAMA", b"sRGB", b"iCCP"} & set(names)
    w, h, rows, meta = png.Reader(bytes=data).asDirect()
    assert meta["bitdepth"] == 16 and meta["planes"] == 3
    got = np.vstack([np.asarray(r, dtype=np.float64) for r in rows]).reshape(h, w, 3)
    diff = np.abs(got - want)
    print(f"{pic.stem} {transfer}: max code difference {diff.max():.0f}/65535")
    assert diff.max() <= 16, diff.max()
    if transfer == "pq":
        max_cll = struct.unpack(">II", found[b"cLLI"])[0] / 1e4
        assert max_cll <= peak + 1e-3 and abs(max_cll - rgb.max()) < 0.01 * peak
