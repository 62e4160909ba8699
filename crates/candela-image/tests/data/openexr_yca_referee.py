"""Referee values for OpenEXR luminance/chroma (Y, RY, BY [, A]) images.

The OpenEXR Python module (3.5.3, the File API) returns the raw channels of such a file
(Y at full resolution, RY and BY sub-sampled 2 x 2, all half) and no RGB. This script
reads those raw channels with it and applies, in numpy, the steps OpenEXR's RGBA
interface (ImfRgbaFile.cpp, class RgbaInputFile::FromYca, with ImfRgbaYca.cpp) applies
when a program reads such a file as RGBA, with the same float32 arithmetic in the same
order and the same rounding to half after each step:

1. luminance weights yw from the file's chromaticities (Rec. 709 when absent), as
   RgbaYca::computeYw: the Y row of the RGB-to-XYZ matrix for Y = 1, normalised to sum 1;
2. each even row: chroma at odd x from the 14 even neighbours at x +- 1, 3, ..., 13 with
   the 27-tap reconstruction filter, samples beyond the ends clamped to the first and
   last chroma sample (reconstructChromaHoriz);
3. each odd row: chroma from the 14 even rows at y +- 1, 3, ..., 13, rows beyond the top
   clamped to row 0 and beyond the bottom to the last even row (reconstructChromaVert);
4. R = (RY + 1) Y, B = (BY + 1) Y, G = (Y - wR R - wB B) / wG, or R = G = B = Y where both
   chroma values are 0 (YCAtoRGBA);
5. fixSaturation: a pixel more saturated than its four diagonal neighbours allow is
   desaturated towards its largest component at constant luminance. The row above row 0
   is made from row 0's luminance with odd-row chroma, the row below the last from the
   last even row, as FromYca::readYCAScanLine's clamping gives them.

Usage: python openexr_yca_referee.py FILE.exr OUT.bin [all|sample]
OUT.bin: u32 width, u32 height, u32 channels (3 or 4), u32 n, then n records of u16 x,
u16 y and the channels' half bits (little-endian). `sample` keeps a fixed pseudo-random
set of 4000 pixels and the two outermost rows and columns; `all` every pixel.
"""
import struct
import sys

import numpy as np
import OpenEXR

F = np.float32
TAPS = [F(v) for v in (0.002128, -0.007540, 0.019597, -0.043159, 0.087929, -0.186077,
                       0.627123, 0.627123, -0.186077, 0.087929, -0.043159, 0.019597,
                       -0.007540, 0.002128)]
OFFSETS = [-13, -11, -9, -7, -5, -3, -1, 1, 3, 5, 7, 9, 11, 13]
HALF = np.float16


def luminance_weights(chroma):
    rx, ry, gx, gy, bx, by, wx, wy = [F(v) for v in chroma]
    one = F(1)
    X = wx * one / wy
    Z = (one - wx - wy) * one / wy
    d = rx * (by - gy) + bx * (gy - ry) + gx * (ry - by)
    sr = (X * (by - gy) - gx * (one * (by - one) + by * (X + Z))
          + bx * (one * (gy - one) + gy * (X + Z))) / d
    sg = (X * (ry - by) + rx * (one * (by - one) + by * (X + Z))
          - bx * (one * (ry - one) + ry * (X + Z))) / d
    sb = (X * (gy - ry) - rx * (one * (gy - one) + gy * (X + Z))
          + gx * (one * (ry - one) + ry * (X + Z))) / d
    m = [sr * ry, sg * gy, sb * by]
    s = m[0] + m[1] + m[2]
    return [v / s for v in m]


def filtered(samples, index):
    """sum of TAPS[t] * samples[index[t]], in float32, left to right, rounded to half."""
    acc = samples[index[0]].astype(F) * TAPS[0]
    for t in range(1, 14):
        acc = acc + samples[index[t]].astype(F) * TAPS[t]
    return acc.astype(HALF)


def std_max(a, b):
    return np.where(a < b, b, a)


def std_min(a, b):
    return np.where(b < a, b, a)


def saturation(rgb):
    mx = std_max(rgb[..., 0], std_max(rgb[..., 1], rgb[..., 2])).astype(F)
    mn = std_min(rgb[..., 0], std_min(rgb[..., 1], rgb[..., 2])).astype(F)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(mx > 0, F(1) - mn / mx, F(0)).astype(F)


def main():
    path, out, mode = sys.argv[1], sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else "sample"
    rec709 = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)
    with OpenEXR.File(path, separate_channels=True) as f:
        # (The header is read inside the block: it is emptied when the file closes.)
        chroma = f.header().get("chromaticities", rec709)
        ch = {k: v.pixels.copy() for k, v in f.channels().items()}
    Y = ch["Y"].astype(HALF)
    h, w = Y.shape
    # Chroma rows and columns (a luminance-only file has none: zeros, as FromYca fills).
    cw, chh = (w + 1) // 2, (h + 1) // 2
    RY = ch.get("RY", np.zeros((chh, cw))).astype(HALF)
    BY = ch.get("BY", np.zeros((chh, cw))).astype(HALF)
    A = ch["A"].astype(HALF) if "A" in ch else None
    yw = luminance_weights(chroma)

    # 2. Horizontal reconstruction of the even rows (chroma row k = image row 2k).
    x = np.arange(w)
    def horizontal(c):
        full = np.zeros((chh, w), HALF)
        full[:, 0::2] = c
        odd = x[1::2]
        idx = [np.clip((odd + o) // 2, 0, cw - 1) for o in OFFSETS]
        full[:, 1::2] = filtered(c.T, idx).T
        return full
    RYh, BYh = horizontal(RY), horizontal(BY)

    # 3. Rows -1 .. h of chroma, luminance and alpha (rows -1 and h as FromYca makes them).
    rows = np.arange(-1, h + 1)
    def vertical(full):
        out = np.zeros((h + 2, w), HALF)
        for r, y in enumerate(rows):
            if y == h:
                out[r] = full[max(h - 2, 0) // 2]
            elif y % 2 == 0:
                out[r] = full[y // 2]
            else:
                idx = [int(np.clip((y + o) // 2, 0, chh - 1)) for o in OFFSETS]
                out[r] = filtered(full, idx)
        return out
    ry, by = vertical(RYh), vertical(BYh)
    src = np.clip(rows, 0, h - 1)
    src[-1] = h - 2
    yy = Y[src]
    aa = A[src] if A is not None else np.ones_like(yy)

    # 4. YCA to RGB.
    Yf = yy.astype(F)
    r = (ry.astype(F) + F(1)) * Yf
    b = (by.astype(F) + F(1)) * Yf
    g = (Yf - r * F(yw[0]) - b * F(yw[2])) / F(yw[1])
    grey = (ry.astype(F) == 0) & (by.astype(F) == 0)
    rgb = np.stack([np.where(grey, yy, r.astype(HALF)), np.where(grey, yy, g.astype(HALF)),
                    np.where(grey, yy, b.astype(HALF))], -1).astype(HALF)

    # 5. fixSaturation of rows 0 .. h-1.
    sat = saturation(rgb)
    left = np.clip(np.arange(w) - 1, 0, w - 1)
    right = np.clip(np.arange(w) + 1, 0, w - 1)
    above, centre, below = sat[:-2], rgb[1:-1], sat[2:]
    smean = (above[:, left] + above[:, right]) + below[:, left]
    smean = std_min(F(1), (smean + below[:, right]) * F(0.25)).astype(F)
    s = sat[1:-1]
    smax = std_min(F(1), F(1) - (F(1) - smean) * F(0.25)).astype(F)
    fix = (s > smean) & (s > smax)
    res = centre.copy()
    if fix.any():
        c = centre[fix].astype(F)
        f_ = (smax[fix] / s[fix]).astype(F)
        mx = std_max(centre[fix][:, 0], std_max(centre[fix][:, 1], centre[fix][:, 2])).astype(F)
        o = np.stack([std_max((mx - (mx - c[:, k]) * f_).astype(F), F(0)) for k in range(3)], -1).astype(HALF)
        yin = c[:, 0] * F(yw[0]) + c[:, 1] * F(yw[1]) + c[:, 2] * F(yw[2])
        of = o.astype(F)
        yout = of[:, 0] * F(yw[0]) + of[:, 1] * F(yw[1]) + of[:, 2] * F(yw[2])
        with np.errstate(divide="ignore", invalid="ignore"):
            k = (yin / yout).astype(F)
            scaled = (of * k[:, None]).astype(HALF)
        o = np.where((yout > 0)[:, None], scaled, o)
        res[fix] = o
    alpha = aa[1:-1]
    nch = 4 if A is not None else 3
    pix = np.concatenate([res, alpha[..., None]], -1) if A is not None else res

    if mode == "all":
        ys, xs = np.mgrid[0:h, 0:w]
        ys, xs = ys.ravel(), xs.ravel()
    else:
        rng = np.random.default_rng(20260301)
        ys = list(rng.integers(0, h, 4000))
        xs = list(rng.integers(0, w, 4000))
        for yv in (0, 1, h - 2, h - 1):
            ys += [yv] * w
            xs += list(range(w))
        for xv in (0, 1, w - 2, w - 1):
            ys += list(range(h))
            xs += [xv] * h
        ys, xs = np.array(ys), np.array(xs)
    with open(out, "wb") as f:
        f.write(struct.pack("<4I", w, h, nch, len(xs)))
        bits = pix.astype(HALF).view(np.uint16)
        for xv, yv in zip(xs, ys):
            f.write(struct.pack("<2H", xv, yv) + bits[yv, xv].astype("<u2").tobytes())


if __name__ == "__main__":
    main()
