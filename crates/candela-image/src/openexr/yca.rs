//! Luminance/chroma images to RGB, as OpenEXR's RGBA interface reads them
//! (`Imf::RgbaInputFile`, whose luminance/chroma path is `ImfRgbaFile.cpp` with
//! `ImfRgbaYca.cpp`; "Technical Introduction to OpenEXR", "Luminance/Chroma Images").
//!
//! Such a file stores luminance `Y = wR R + wG G + wB B` at full resolution and the
//! chroma `RY = (R - Y) / Y`, `BY = (B - Y) / Y` sub-sampled 2 x 2 (samples at even x
//! and y), with the weights of the file's chromaticities. The steps below follow the
//! library's operation for operation, in f32 with the results rounded to half where the
//! library stores them in its half-float `Rgba` buffers, so a file reads to the same
//! half values the library gives:
//!
//! 1. the weights: the Y row of the RGB-to-XYZ matrix of the chromaticities for Y = 1
//!    (`RGBtoXYZ`), divided by its sum (`computeYw`);
//! 2. every even row: the chroma of odd x from the 14 even neighbours at x ± 1, 3, …,
//!    13 with the library's 27-tap windowed-sinc reconstruction filter, samples past the
//!    ends repeating the first and the last chroma sample (`reconstructChromaHoriz`);
//! 3. every odd row: the chroma from the 14 even rows at y ± 1, 3, …, 13, rows above
//!    the top repeating row 0 and rows below the bottom the last even row
//!    (`reconstructChromaVert`);
//! 4. `R = (RY + 1) Y`, `B = (BY + 1) Y`, `G = (Y - wR R - wB B) / wG`, and
//!    `R = G = B = Y` where both chroma values are 0 (`YCAtoRGBA`);
//! 5. the filters ring near sharp edges, so a pixel far more saturated than its four
//!    diagonal neighbours is desaturated towards its largest component at constant
//!    luminance (`fixSaturation`). Its neighbours above row 0 and below the last row are
//!    the library's: row 0's luminance with odd-row chroma, and the last even row.
//!
//! A luminance-only image (no chroma) reads as grey, R = G = B = Y, exactly.

use exr::prelude::f16;

/// Half-width of the reconstruction filter (`RgbaYca::N2`: 27 taps, 13 each side).
const HALF_WIDTH: isize = 13;

/// The 14 non-zero taps of the 27-tap chroma reconstruction filter of `ImfRgbaYca.cpp`,
/// for the neighbours at offsets -13, -11, …, -1, +1, …, +13 (the even taps are zero).
const TAPS: [f32; 14] = [
    0.002128, -0.007540, 0.019597, -0.043159, 0.087929, -0.186077, 0.627123, 0.627123, -0.186077,
    0.087929, -0.043159, 0.019597, -0.007540, 0.002128,
];

/// Offset of tap `t` from the reconstructed sample.
fn offset(t: usize) -> isize {
    if t < 7 {
        2 * t as isize - HALF_WIDTH
    } else {
        2 * t as isize - HALF_WIDTH + 1
    }
}

/// Round to the nearest half (ties to even), as a store into a half buffer does.
#[inline]
fn h(v: f32) -> f32 {
    f16::from_f32(v).to_f32()
}

/// `std::max` of C++ (`a < b ? b : a`), whose NaN behaviour the steps depend on.
#[inline]
fn cmax(a: f32, b: f32) -> f32 {
    if a < b {
        b
    } else {
        a
    }
}

/// `std::min` of C++ (`b < a ? b : a`).
#[inline]
fn cmin(a: f32, b: f32) -> f32 {
    if b < a {
        b
    } else {
        a
    }
}

/// Luminance weights (wR, wG, wB) of chromaticities red, green, blue, white (x, y), in
/// f32 as `RgbaYca::computeYw` computes them; None where the primaries are degenerate.
pub(super) fn luminance_weights(c: [[f32; 2]; 4]) -> Option<[f32; 3]> {
    let [[rx, ry], [gx, gy], [bx, by], [wx, wy]] = c;
    let y = 1f32;
    let x = wx * y / wy;
    let z = (1.0 - wx - wy) * y / wy;
    let d = rx * (by - gy) + bx * (gy - ry) + gx * (ry - by);
    let sr = (x * (by - gy) - gx * (y * (by - 1.0) + by * (x + z))
        + bx * (y * (gy - 1.0) + gy * (x + z)))
        / d;
    let sg = (x * (ry - by) + rx * (y * (by - 1.0) + by * (x + z))
        - bx * (y * (ry - 1.0) + ry * (x + z)))
        / d;
    let sb = (x * (gy - ry) - rx * (y * (gy - 1.0) + gy * (x + z))
        + gx * (y * (ry - 1.0) + ry * (x + z)))
        / d;
    let m = [sr * ry, sg * gy, sb * by];
    let sum = m[0] + m[1] + m[2];
    let w = m.map(|v| v / sum);
    (w.iter().all(|v| v.is_finite()) && w[1] != 0.0).then_some(w)
}

/// The filtered value of `sample(index)` over the 14 taps around `centre` (index of the
/// tap = (centre + offset) / 2, clamped to `0..n`), summed left to right in f32 and
/// rounded to half.
#[inline]
fn filter(centre: isize, n: usize, sample: impl Fn(usize) -> f32) -> f32 {
    let last = n as isize - 1;
    let mut acc = 0f32;
    for (t, &tap) in TAPS.iter().enumerate() {
        let i = ((centre + offset(t)).div_euclid(2)).clamp(0, last) as usize;
        let v = sample(i) * tap;
        acc = if t == 0 { v } else { acc + v };
    }
    h(acc)
}

/// The planes of a luminance/chroma image: `y` and `a` are `width` x `height`, `ry` and
/// `by` (absent: 0) `width.div_ceil(2)` x `height.div_ceil(2)`; all values already
/// rounded to half.
pub(super) struct Planes<'a> {
    /// Image width.
    pub(super) width: usize,
    /// Image height.
    pub(super) height: usize,
    /// Luminance.
    pub(super) y: &'a [f32],
    /// (R - Y) / Y at even x and y.
    pub(super) ry: Option<&'a [f32]>,
    /// (B - Y) / Y at even x and y.
    pub(super) by: Option<&'a [f32]>,
    /// Alpha (1 where absent).
    pub(super) a: Option<&'a [f32]>,
}

/// Interleaved RGB (or RGBA with alpha) of a luminance/chroma image with luminance
/// weights `yw` (see the module notes), as half values in f32.
pub(super) fn to_rgb(p: &Planes, yw: [f32; 3]) -> Vec<f32> {
    let (w, hgt) = (p.width, p.height);
    let (cw, ch) = (w.div_ceil(2), hgt.div_ceil(2));
    let zero = vec![0f32; cw * ch];
    let ry = p.ry.unwrap_or(&zero);
    let by = p.by.unwrap_or(&zero);

    // 2. Full-width chroma of the even rows (chroma row k is image row 2k).
    let horizontal = |c: &[f32]| -> Vec<f32> {
        let mut full = vec![0f32; ch * w];
        for (k, row) in full.chunks_exact_mut(w).enumerate() {
            let src = &c[k * cw..(k + 1) * cw];
            for (x, v) in row.iter_mut().enumerate() {
                *v = if x % 2 == 0 {
                    src[x / 2]
                } else {
                    filter(x as isize, cw, |i| src[i])
                };
            }
        }
        full
    };
    let (ry_full, by_full) = (horizontal(ry), horizontal(by));

    // 3. and 4. RGB of rows -1 ..= height (the outer two only as neighbours for 5).
    let rgb_row = |y: isize, out: &mut [[f32; 3]]| {
        // Luminance row and chroma rows as the library's clamped reads give them.
        let (src, even_chroma) = if y < 0 {
            (0, None)
        } else if y >= hgt as isize {
            let last = hgt.saturating_sub(2);
            (last, Some(last / 2))
        } else if y % 2 == 0 {
            (y as usize, Some(y as usize / 2))
        } else {
            (y as usize, None)
        };
        let lum = &p.y[src * w..(src + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            let (cr, cb) = match even_chroma {
                Some(k) => (ry_full[k * w + x], by_full[k * w + x]),
                None => (
                    filter(y, ch, |k| ry_full[k * w + x]),
                    filter(y, ch, |k| by_full[k * w + x]),
                ),
            };
            let l = lum[x];
            *o = if cr == 0.0 && cb == 0.0 {
                [l, l, l]
            } else {
                let r = (cr + 1.0) * l;
                let b = (cb + 1.0) * l;
                let g = (l - r * yw[0] - b * yw[2]) / yw[1];
                [h(r), h(g), h(b)]
            };
        }
    };
    // 5. Desaturate, row by row with the rows above and below.
    let nc = if p.a.is_some() { 4 } else { 3 };
    let mut out = vec![0f32; w * hgt * nc];
    let mut rows = [vec![[0f32; 3]; w], vec![[0f32; 3]; w], vec![[0f32; 3]; w]];
    rgb_row(-1, &mut rows[0]);
    rgb_row(0, &mut rows[1]);
    let mut sat = [vec![0f32; w], vec![0f32; w], vec![0f32; w]];
    for k in 0..2 {
        for (s, px) in sat[k].iter_mut().zip(&rows[k]) {
            *s = saturation(*px);
        }
    }
    for (y, dst) in out.chunks_exact_mut(w * nc).enumerate() {
        rgb_row(y as isize + 1, &mut rows[2]);
        for (s, px) in sat[2].iter_mut().zip(&rows[2]) {
            *s = saturation(*px);
        }
        let a_row = p.a.map(|a| &a[y * w..(y + 1) * w]);
        for x in 0..w {
            let (l, r) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let mean = cmin(1.0, 0.25 * (sat[0][l] + sat[0][r] + sat[2][l] + sat[2][r]));
            let px = rows[1][x];
            let s = sat[1][x];
            let mut v = px;
            if s > mean {
                let max = cmin(1.0, 1.0 - (1.0 - mean) * 0.25);
                if s > max {
                    v = desaturate(px, max / s, yw);
                }
            }
            let d = &mut dst[x * nc..(x + 1) * nc];
            d[..3].copy_from_slice(&v);
            if let Some(a) = a_row {
                d[3] = a[x];
            }
        }
        rows.rotate_left(1);
        sat.rotate_left(1);
    }
    out
}

/// `1 - min / max` of a pixel (0 unless max > 0).
#[inline]
fn saturation(p: [f32; 3]) -> f32 {
    let max = cmax(p[0], cmax(p[1], p[2]));
    let min = cmin(p[0], cmin(p[1], p[2]));
    if max > 0.0 {
        1.0 - min / max
    } else {
        0.0
    }
}

/// Move `p` towards its largest component by `f` and restore its luminance.
fn desaturate(p: [f32; 3], f: f32, yw: [f32; 3]) -> [f32; 3] {
    let max = cmax(p[0], cmax(p[1], p[2]));
    let mut o = p.map(|v| h(cmax(max - (max - v) * f, 0.0)));
    let y_in = p[0] * yw[0] + p[1] * yw[1] + p[2] * yw[2];
    let y_out = o[0] * yw[0] + o[1] * yw[1] + o[2] * yw[2];
    if y_out > 0.0 {
        for v in &mut o {
            *v = h(*v * (y_in / y_out));
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::openexr::decode;
    use crate::{Channels, ErrorKind};

    /// One referee value: x, y and the half bits of each channel.
    type Record = (usize, usize, Vec<u16>);

    /// The records of a referee file written by `tests/data/openexr_yca_referee.py`,
    /// with the image's width, height and channels.
    fn referee(bytes: &[u8]) -> (usize, usize, usize, Vec<Record>) {
        let u32_at = |i: usize| u32::from_le_bytes(bytes[4 * i..4 * i + 4].try_into().unwrap());
        let (w, h, nc, n) = (u32_at(0), u32_at(1), u32_at(2), u32_at(3));
        let u16s: Vec<u16> = bytes[16..]
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect();
        let records = u16s
            .chunks_exact(2 + nc as usize)
            .take(n as usize)
            .map(|r| (r[0] as usize, r[1] as usize, r[2..].to_vec()))
            .collect();
        (w as usize, h as usize, nc as usize, records)
    }

    /// Largest difference between the decoded image and the referee's values, and the
    /// number of values that differ in any bit.
    fn compare(exr: &[u8], referee_bytes: &[u8], channels: Channels) -> (f32, usize) {
        let (img, info) = decode(exr).unwrap();
        let (w, h, nc, records) = referee(referee_bytes);
        assert_eq!((img.width() as usize, img.height() as usize), (w, h));
        assert_eq!(img.channels(), channels);
        assert_eq!(channels.count(), nc);
        assert_eq!(&info.channels[..3], ["Y", "RY", "BY"]);
        let (mut worst, mut differ) = (0f32, 0);
        for (x, y, want) in records {
            let got = &img.data()[(y * w + x) * nc..(y * w + x + 1) * nc];
            for (g, &r) in got.iter().zip(&want) {
                let r = f16::from_bits(r).to_f32();
                worst = worst.max((g - r).abs());
                differ += (f16::from_f32(*g).to_bits() != f16::from_f32(r).to_bits()) as usize;
            }
        }
        (worst, differ)
    }

    /// ILM's Rec709_YC.exr (openexr-images, Chromaticities/): luminance/chroma, PIZ, no
    /// chromaticities attribute (Rec. 709 weights). The referee is OpenEXR's reading of
    /// the raw channels plus the RGBA interface's algorithm (see the script).
    #[test]
    fn ilm_luminance_chroma_file_matches_openexr() {
        let (worst, differ) = compare(
            include_bytes!("../../tests/data/Rec709_YC.exr"),
            include_bytes!("../../tests/data/Rec709_YC.referee.bin"),
            Channels::Rgb,
        );
        eprintln!("Rec709_YC: max |difference| {worst}, {differ} values differ");
        assert_eq!((worst, differ), (0.0, 0));
    }

    /// A 38 x 26 file written by OpenEXR's RgbaOutputFile (WRITE_YCA, ZIPS: one row a
    /// block, so blocks of even and odd rows differ in size) with Rec. 2020
    /// chromaticities and alpha.
    #[test]
    fn rgba_interface_file_with_alpha_and_chromaticities_matches_openexr() {
        let (worst, differ) = compare(
            include_bytes!("../../tests/data/yca_zips_rec2020.exr"),
            include_bytes!("../../tests/data/yca_zips_rec2020.referee.bin"),
            Channels::Rgba,
        );
        assert_eq!((worst, differ), (0.0, 0));
    }

    #[test]
    fn luminance_weights_follow_the_chromaticities() {
        let rec709 = [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06], [0.3127, 0.3290]];
        let w = luminance_weights(rec709).unwrap();
        for (a, b) in w.iter().zip([0.2126, 0.7152, 0.0722]) {
            assert!((a - b).abs() < 2e-4, "{w:?}");
        }
        let xyz = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [1.0 / 3.0, 1.0 / 3.0]];
        assert_eq!(luminance_weights(xyz).unwrap(), [0.0, 1.0, 0.0]);
        let degenerate = [[0.3, 0.3], [0.3, 0.3], [0.3, 0.3], [0.3127, 0.3290]];
        assert!(luminance_weights(degenerate).is_none());
    }

    #[test]
    fn grey_and_flat_colour_survive() {
        // Chroma 0 everywhere: R = G = B = Y exactly; a constant colour stays constant.
        let (w, h) = (10, 6);
        let y: Vec<f32> = (0..w * h).map(|i| h_(i as f32 * 0.25)).collect();
        let zero = vec![0f32; (w / 2) * (h / 2)];
        let p = Planes {
            width: w,
            height: h,
            y: &y,
            ry: Some(&zero),
            by: None,
            a: None,
        };
        let rgb = to_rgb(&p, [0.2126, 0.7152, 0.0722]);
        for (px, &l) in rgb.chunks_exact(3).zip(&y) {
            assert_eq!(px, [l, l, l]);
        }
        let ones = vec![1f32; w * h];
        let c = vec![h_(0.5); (w / 2) * (h / 2)];
        let p = Planes {
            width: w,
            height: h,
            y: &ones,
            ry: Some(&c),
            by: Some(&c),
            a: Some(&ones),
        };
        let rgba = to_rgb(&p, [0.2126, 0.7152, 0.0722]);
        let first = rgba[..4].to_vec();
        assert!(
            rgba.chunks_exact(4).all(|px| px == first.as_slice()),
            "{first:?}"
        );
        assert_eq!(first[0], 1.5);
    }

    /// `h` under another name (the tests use `h` for heights).
    fn h_(v: f32) -> f32 {
        h(v)
    }

    #[test]
    fn unsupported_compressions_say_which_and_what_to_do() {
        // 64 x 64 gradients written by the OpenEXR Python module 3.5.3.
        let e = decode(include_bytes!("../../tests/data/htj2k256.exr")).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(
            e.message.contains("htj2k256") && e.message.contains("ZIP"),
            "{e}"
        );
        let e = decode(include_bytes!("../../tests/data/zstd.exr")).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(
            e.message.contains("zstd") && e.message.contains("oiiotool"),
            "{e}"
        );
    }

    #[test]
    fn mutated_luminance_chroma_files_never_panic() {
        let good = include_bytes!("../../tests/data/yca_zips_rec2020.exr");
        for seed in 0..400u64 {
            crate::test_support::for_each_mutant(good, seed, 1 + seed as usize % 12, |b| {
                let _ = decode(b);
            });
        }
    }
}
