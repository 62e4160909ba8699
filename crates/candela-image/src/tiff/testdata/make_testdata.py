"""Writes the small TIFF files the tiff module's unit tests read, with tifffile (and
imagecodecs for LZW and the predictors) as the independent writer:

    .venv/bin/python crates/candela-image/src/tiff/testdata/make_testdata.py

Every sample is a function of (x, y, c) that the Rust tests compute again (`pattern_*`
in read.rs), so the expected values are tifffile's input, not Candela's output.
"""

from pathlib import Path

import numpy as np
import tifffile

HERE = Path(__file__).resolve().parent


def grid(h, w, c):
    y, x, k = np.meshgrid(np.arange(h), np.arange(w), np.arange(c), indexing="ij")
    return x, y, k


def pattern_u16(h, w, c):
    x, y, k = grid(h, w, c)
    return ((x * 2039 + y * 7919 + k * 20011) * 37 % 65536).astype(np.uint16)


def pattern_f32(h, w, c):
    # Spans many binades and both signs, with a few exact zeros.
    x, y, k = grid(h, w, c)
    v = (x - 7.0) * 0.37 + (y * 3 + k) * 1.25
    return np.ldexp(v, (x + y * 5 + k * 3) % 23 - 11).astype(np.float32)


def pattern_f16(h, w, c):
    # Small integers times powers of two: exact in half and float32.
    x, y, k = grid(h, w, c)
    return np.ldexp((x * 5 + y * 3 + k * 7) % 41 - 20.0, (x + y + k) % 9 - 4).astype(np.float16)


def pattern_i(h, w, c, dtype):
    x, y, k = grid(h, w, c)
    info = np.iinfo(dtype)
    v = (x * 977 + y * 3001 + k * 65537) * 2654435761 % (int(info.max) - int(info.min) + 1)
    return (v + int(info.min)).astype(dtype)


def write(name, data, **kw):
    tifffile.imwrite(HERE / name, data, metadata=None, software=None, **kw)


def main():
    # LZW, predictor 2 on 16-bit words, chunky RGB, little- and big-endian.
    for order, tag in (("<", "le"), (">", "be")):
        write(f"lzw_pred2_u16_rgb_{tag}.tif", pattern_u16(5, 21, 3), photometric="rgb",
              compression="lzw", predictor=2, rowsperstrip=2, byteorder=order)
    # Deflate (zlib, code 8), predictor 3 on float32 RGB in strips of 2 rows.
    write("deflate_pred3_f32_rgb.tif", pattern_f32(5, 19, 3), photometric="rgb",
          compression="zlib", compressionargs={"level": 6}, predictor=3, rowsperstrip=2)
    # 40 x 24 float32 grey in 32 x 16 tiles: 2 x 2 tiles, the right and lower ones
    # padded. LZW with predictor 3, big-endian.
    write("tiled_lzw_pred3_f32_grey_be.tif", pattern_f32(24, 40, 1)[..., 0],
          photometric="minisblack", compression="lzw", predictor=3, tile=(16, 32), byteorder=">")
    # Half floats in separate planes, 16 x 16 tiles of a 20 x 18 image, Deflate (32946)
    # with predictor 3.
    half = pattern_f16(18, 20, 3)
    write("tiled_planar_deflate_pred3_f16.tif", np.ascontiguousarray(np.moveaxis(half, -1, 0)),
          photometric="rgb", planarconfig="separate", compression="deflate", predictor=3,
          tile=(16, 16))
    # Signed 16-bit grey, PackBits.
    write("packbits_i16_grey.tif", pattern_i(4, 13, 1, np.int16)[..., 0],
          photometric="minisblack", compression="packbits")
    # Unsigned 32-bit RGB, Deflate with predictor 2 on 32-bit words, big-endian.
    write("deflate_pred2_u32_rgb_be.tif", pattern_i(3, 9, 3, np.uint32), photometric="rgb",
          compression="zlib", predictor=2, byteorder=">")
    # 8-bit RGBA (unassociated alpha), LZW with predictor 2 on bytes.
    write("lzw_pred2_u8_rgba.tif", pattern_i(6, 11, 4, np.uint8), photometric="rgb",
          extrasamples=[2], compression="lzw", predictor=2, rowsperstrip=4)


if __name__ == "__main__":
    main()
