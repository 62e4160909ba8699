"""libtiff's own LogLuv float coding, timed in-process through ctypes (bench/tiff.sh).

usage: tiff_libtiff.py IN_LOGLUV32.tif OUT.tif

Reads IN with SGILOGDATAFMT_FLOAT (strip by strip into one float XYZ array: libtiff's
decode to floats), then writes those floats as 32-bit LogLuv (SGILOG, no dithering,
the same rows per strip). Prints {"decode": s, "encode": s} with file reading and
writing included, as the candela side does.
"""
import ctypes
import ctypes.util
import json
import sys
import time

import numpy as np

TAG_IMAGEWIDTH, TAG_IMAGELENGTH, TAG_COMPRESSION, TAG_PHOTOMETRIC = 256, 257, 259, 262
TAG_SAMPLESPERPIXEL, TAG_ROWSPERSTRIP, TAG_PLANARCONFIG = 277, 278, 284
TAG_SGILOGDATAFMT, TAG_SGILOGENCODE = 65560, 65561
SGILOGDATAFMT_FLOAT, COMPRESSION_SGILOG, PHOTOMETRIC_LOGLUV = 0, 34676, 32845


def load():
    path = ctypes.util.find_library("tiff") or "libtiff.so.6"
    L = ctypes.CDLL(path)
    L.TIFFOpen.restype = ctypes.c_void_p
    L.TIFFOpen.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
    L.TIFFClose.argtypes = [ctypes.c_void_p]
    L.TIFFNumberOfStrips.restype = ctypes.c_uint32
    L.TIFFNumberOfStrips.argtypes = [ctypes.c_void_p]
    for f in (L.TIFFReadEncodedStrip, L.TIFFWriteEncodedStrip):
        f.restype = ctypes.c_ssize_t
        f.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_void_p, ctypes.c_ssize_t]
    L.TIFFSetWarningHandler.restype = ctypes.c_void_p
    L.TIFFSetWarningHandler.argtypes = [ctypes.c_void_p]
    L.TIFFSetWarningHandler(None)
    return L


def get_u32(L, tif, tag):
    v = ctypes.c_uint32(0)
    assert L.TIFFGetField(ctypes.c_void_p(tif), ctypes.c_uint32(tag), ctypes.byref(v))
    return v.value


def setf(L, tif, tag, value):
    assert L.TIFFSetField(ctypes.c_void_p(tif), ctypes.c_uint32(tag), value) == 1, tag


def main():
    src, dst = sys.argv[1], sys.argv[2]
    L = load()
    t0 = time.perf_counter()
    tif = L.TIFFOpen(src.encode(), b"r")
    assert tif, src
    setf(L, tif, TAG_SGILOGDATAFMT, ctypes.c_int(SGILOGDATAFMT_FLOAT))
    w, h = get_u32(L, tif, TAG_IMAGEWIDTH), get_u32(L, tif, TAG_IMAGELENGTH)
    rps = get_u32(L, tif, TAG_ROWSPERSTRIP)
    xyz = np.empty((h, w, 3), np.float32)
    strip_bytes = rps * w * 12
    base = xyz.ctypes.data
    for s in range(L.TIFFNumberOfStrips(ctypes.c_void_p(tif))):
        rows = min(rps, h - s * rps)
        n = L.TIFFReadEncodedStrip(ctypes.c_void_p(tif), s, base + s * strip_bytes, rows * w * 12)
        assert n == rows * w * 12, (s, n)
    L.TIFFClose(ctypes.c_void_p(tif))
    t1 = time.perf_counter()
    out = L.TIFFOpen(dst.encode(), b"w")
    assert out, dst
    setf(L, out, TAG_IMAGEWIDTH, ctypes.c_uint32(w))
    setf(L, out, TAG_IMAGELENGTH, ctypes.c_uint32(h))
    setf(L, out, TAG_COMPRESSION, ctypes.c_int(COMPRESSION_SGILOG))
    setf(L, out, TAG_PHOTOMETRIC, ctypes.c_int(PHOTOMETRIC_LOGLUV))
    setf(L, out, TAG_SAMPLESPERPIXEL, ctypes.c_int(3))
    setf(L, out, TAG_PLANARCONFIG, ctypes.c_int(1))
    setf(L, out, TAG_SGILOGDATAFMT, ctypes.c_int(SGILOGDATAFMT_FLOAT))
    setf(L, out, TAG_SGILOGENCODE, ctypes.c_int(0))
    setf(L, out, TAG_ROWSPERSTRIP, ctypes.c_uint32(rps))
    for s in range((h + rps - 1) // rps):
        rows = min(rps, h - s * rps)
        n = L.TIFFWriteEncodedStrip(ctypes.c_void_p(out), s, base + s * strip_bytes, rows * w * 12)
        assert n == rows * w * 12, (s, n)
    L.TIFFClose(ctypes.c_void_p(out))
    t2 = time.perf_counter()
    print(json.dumps({"decode": t1 - t0, "encode": t2 - t1}))


if __name__ == "__main__":
    main()
