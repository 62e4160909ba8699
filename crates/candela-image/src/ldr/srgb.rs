//! The IEC 61966-2-1 sRGB transfer and the 8/16-bit quantisation shared by PNG and
//! JPEG: decoded codes linearised through lookup tables, linear values clipped and
//! encoded to codes (8-bit by an exact table search, [`Srgb8`]), the conversion of an
//! image to linear sRGB primaries before writing, and auto exposure (see [`super`]).

use std::borrow::Cow;

use candela_color::Transfer;
use image::DynamicImage;
use rayon::prelude::*;

use super::AUTO_EXPOSURE_PERCENTILE;
use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{Channels, Colorimetry, Image};

/// Linear values of decoded samples: (layout, interleaved f32).
pub(super) fn linearise(decoded: DynamicImage, transfer: Transfer) -> Result<(Channels, Vec<f32>)> {
    let lut8: Vec<f32> = (0..256)
        .map(|v| transfer.decode(v as f64 / 255.0) as f32)
        .collect();
    let lut16 = || -> Vec<f32> {
        (0..65536)
            .map(|v| transfer.decode(v as f64 / 65535.0) as f32)
            .collect()
    };
    // (samples per pixel in, layout out, grey expanded to RGB?)
    fn convert<T: Copy + Into<u32> + Sync>(
        samples: &[T],
        c_in: usize,
        lut: &[f32],
        max: f32,
    ) -> (Channels, Vec<f32>) {
        let (channels, c_out) = match c_in {
            1 => (Channels::Y, 1),
            2 | 4 => (Channels::Rgba, 4),
            _ => (Channels::Rgb, 3),
        };
        let n = samples.len() / c_in;
        let mut out = vec![0f32; n * c_out];
        out.par_chunks_mut(c_out * 4096)
            .zip(samples.par_chunks(c_in * 4096))
            .for_each(|(dst, src)| {
                for (d, s) in dst.chunks_exact_mut(c_out).zip(src.chunks_exact(c_in)) {
                    let lin = |v: T| lut[v.into() as usize];
                    match c_in {
                        1 => d[0] = lin(s[0]),
                        2 => {
                            let g = lin(s[0]);
                            d.copy_from_slice(&[g, g, g, s[1].into() as f32 / max]);
                        }
                        3 => d.copy_from_slice(&[lin(s[0]), lin(s[1]), lin(s[2])]),
                        _ => d.copy_from_slice(&[
                            lin(s[0]),
                            lin(s[1]),
                            lin(s[2]),
                            s[3].into() as f32 / max,
                        ]),
                    }
                }
            });
        (channels, out)
    }
    Ok(match decoded {
        DynamicImage::ImageLuma8(b) => convert(b.as_raw(), 1, &lut8, 255.0),
        DynamicImage::ImageLumaA8(b) => convert(b.as_raw(), 2, &lut8, 255.0),
        DynamicImage::ImageRgb8(b) => convert(b.as_raw(), 3, &lut8, 255.0),
        DynamicImage::ImageRgba8(b) => convert(b.as_raw(), 4, &lut8, 255.0),
        DynamicImage::ImageLuma16(b) => convert(b.as_raw(), 1, &lut16(), 65535.0),
        DynamicImage::ImageLumaA16(b) => convert(b.as_raw(), 2, &lut16(), 65535.0),
        DynamicImage::ImageRgb16(b) => convert(b.as_raw(), 3, &lut16(), 65535.0),
        DynamicImage::ImageRgba16(b) => convert(b.as_raw(), 4, &lut16(), 65535.0),
        other => {
            return Err(ImageError::new(
                ErrorKind::Unsupported,
                format!("decoded sample layout {:?}", other.color()),
                Position::None,
            ))
        }
    })
}

/// The image in linear sRGB primaries (borrowed when it already is, or grey).
pub(super) fn in_srgb(img: &Image) -> Result<Cow<'_, Image>> {
    if img.channels() == Channels::Y || img.colorimetry.approx_eq(&Colorimetry::srgb()) {
        return Ok(Cow::Borrowed(img));
    }
    let mut c = img.clone();
    c.convert_colorimetry(Colorimetry::srgb())?;
    Ok(Cow::Owned(c))
}

/// The auto-exposure factor of an image already in sRGB primaries.
pub(super) fn auto_factor(img: &Image) -> f64 {
    let c = img.channels().count();
    let colour = if c == 1 { 1 } else { 3 };
    let mut peaks: Vec<f32> = img
        .data()
        .chunks_exact(c)
        .map(|p| {
            p[..colour]
                .iter()
                .filter(|v| v.is_finite())
                .fold(0f32, |m, &v| m.max(v))
        })
        .collect();
    let n = peaks.len();
    let rank = ((AUTO_EXPOSURE_PERCENTILE * n as f64).ceil() as usize).clamp(1, n) - 1;
    let (_, p, _) = peaks.select_nth_unstable_by(rank, |a, b| a.total_cmp(b));
    let mut level = *p as f64;
    if level <= 0.0 {
        level = peaks.iter().fold(0f32, |m, &v| m.max(v)) as f64;
    }
    if level > 0.0 && level.is_finite() {
        1.0 / level
    } else {
        1.0
    }
}

/// The factor auto exposure would apply to `img` (module notes): 1 / the 99th
/// percentile of max(R, G, B) in linear sRGB primaries.
pub fn auto_exposure(img: &Image) -> Result<f64> {
    Ok(auto_factor(in_srgb(img)?.as_ref()))
}

/// 8-bit sRGB codes of linear values in 0..=1, `round(255 · encode(v))`, by lookup:
/// code i covers the linear values from the decoded midpoint below it, so the code is
/// the number of midpoints <= v (the same result without a power function per
/// sample). A table over `v` in steps of 1/[`Srgb8::CELLS`] gives the count at the
/// cell below v's; the midpoints are further apart (over 3e-4) than those two cells
/// are wide, so at most one more midpoint lies at or below v, and one branch-free
/// comparison gives the exact count, equal to a binary search over the midpoints
/// without its unpredictable branches.
pub struct Srgb8 {
    /// The 255 midpoints, then +inf (the comparison past the last one is false).
    midpoints: [f64; 256],
    /// The least f32 at or above each midpoint: for an f32 `v`, `midpoints[c] <= v`
    /// exactly when `midpoints_f32[c] <= v`.
    midpoints_f32: [f32; 256],
    /// `start[j]`: midpoints <= (j − 1) / CELLS, a lower bound for any v in cell j.
    start: Box<[u8; Srgb8::CELLS + 1]>,
}

impl Srgb8 {
    /// Table cells over 0..=1.
    const CELLS: usize = 8192;

    /// Build the table (8 193 cells; microseconds).
    pub fn new() -> Srgb8 {
        let mut midpoints = [f64::INFINITY; 256];
        for (i, m) in midpoints.iter_mut().take(255).enumerate() {
            *m = Transfer::Srgb.decode((i as f64 + 0.5) / 255.0);
        }
        let mut start = Box::new([0u8; Self::CELLS + 1]);
        for (j, s) in start.iter_mut().enumerate() {
            let lower = (j as f64 - 1.0) / Self::CELLS as f64;
            *s = midpoints.partition_point(|&t| t <= lower) as u8;
        }
        let midpoints_f32 = midpoints.map(|m| {
            let f = m as f32;
            if (f as f64) < m {
                f.next_up()
            } else {
                f
            }
        });
        Srgb8 {
            midpoints,
            midpoints_f32,
            start,
        }
    }

    /// The code of `v`, which must lie in 0..=1.
    pub fn code(&self, v: f64) -> u8 {
        // `v * CELLS` truncated is at most CELLS, and v >= (j − 1) / CELLS even where
        // the product rounded up to j; v < (j + 1) / CELLS.
        let j = ((v * Self::CELLS as f64) as usize).min(Self::CELLS);
        let c = self.start[j] as usize;
        (c + (self.midpoints[c] <= v) as usize) as u8
    }

    /// Codes of linear values, clamped to 0..=1 first (NaN gives 0): the same codes as
    /// [`encode`] writes for an sRGB picture at exposure 1.
    pub fn encode_row(&self, linear: &[f32], codes: &mut [u8]) {
        srgb8_row(self, linear, codes)
    }
}

crate::cpu_dispatch! {
    /// [`Srgb8::encode_row`]: the same count as [`Srgb8::code`] in f32 (v · CELLS is
    /// exact in either precision, and the f32 midpoints compare with an f32 as the f64
    /// ones do). The cells come from a loop that vectorises; the reads follow in a
    /// second one.
    fn srgb8_row(table: &Srgb8, linear: &[f32], codes: &mut [u8]) {
        const CHUNK: usize = 64;
        for (codes, linear) in codes.chunks_mut(CHUNK).zip(linear.chunks(CHUNK)) {
            let mut v = [0f32; CHUNK];
            let mut cell = [0i32; CHUNK];
            for ((v, cell), &x) in v.iter_mut().zip(cell.iter_mut()).zip(linear) {
                // `max` takes 0 for NaN (`clamp` would keep it); the cell is in 0..=CELLS.
                #[allow(clippy::manual_clamp)]
                let clamped = x.max(0.0).min(1.0);
                *v = clamped;
                *cell = (*v * Srgb8::CELLS as f32) as i32;
            }
            for ((c, &v), &cell) in codes.iter_mut().zip(&v).zip(&cell) {
                let k = table.start[(cell as usize).min(Srgb8::CELLS)];
                *c = k + (table.midpoints_f32[k as usize] <= v) as u8;
            }
        }
    }
}

impl Default for Srgb8 {
    fn default() -> Self {
        Srgb8::new()
    }
}

/// Encoder-ready samples of an image already in linear sRGB primaries: `c_out`
/// channels a pixel (grey, RGB or RGBA; colour first multiplied by `k`), clipped to
/// 0..=1 (NaN → 0), colour sRGB-encoded and alpha kept linear, rounded to 8-bit codes
/// or, when `sixteen`, to 16-bit codes in PNG's big-endian byte order.
pub(super) fn quantise(lin: &Image, c_out: usize, sixteen: bool, k: f64) -> Vec<u8> {
    let (w, h) = (lin.width(), lin.height());
    let c_in = lin.channels().count();
    let max = if sixteen { 65535.0 } else { 255.0 };
    let srgb8 = Srgb8::new();
    let clamp = |v: f32, colour: bool| -> f64 {
        let v = if colour { v as f64 * k } else { v as f64 };
        if v.is_nan() {
            0.0
        } else {
            v.clamp(0.0, 1.0)
        }
    };
    // Samples of `CHUNK` pixels per task, converted straight to the encoder's bytes.
    const CHUNK: usize = 4096;
    let n = w as usize * h as usize * c_out;
    let bytes: Vec<u8> = if !sixteen {
        let mut bytes = vec![0u8; n];
        bytes
            .par_chunks_mut(c_out * CHUNK)
            .zip(lin.data().par_chunks(c_in * CHUNK))
            .for_each(|(dst, src)| {
                for (d, s) in dst.chunks_exact_mut(c_out).zip(src.chunks_exact(c_in)) {
                    for (i, v) in d.iter_mut().enumerate() {
                        let colour = i < 3;
                        let x = clamp(s[i], colour);
                        *v = if colour {
                            srgb8.code(x)
                        } else {
                            (x * max).round() as u8
                        };
                    }
                }
            });
        bytes
    } else {
        // 16-bit PNG samples are big-endian (PNG specification §7.1).
        let mut bytes = vec![0u8; 2 * n];
        bytes
            .par_chunks_mut(2 * c_out * CHUNK)
            .zip(lin.data().par_chunks(c_in * CHUNK))
            .for_each(|(dst, src)| {
                for (d, s) in dst.chunks_exact_mut(2 * c_out).zip(src.chunks_exact(c_in)) {
                    for (i, v) in d.chunks_exact_mut(2).enumerate() {
                        let colour = i < 3;
                        let x = clamp(s[i], colour);
                        let e = if colour { Transfer::Srgb.encode(x) } else { x };
                        let q = (e * max).round().clamp(0.0, max) as u16;
                        v.copy_from_slice(&q.to_be_bytes());
                    }
                }
            });
        bytes
    };
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ldr::tests::encoded;
    use crate::ldr::{decode, encode, LdrEncoding, WriteOptions};

    #[test]
    fn eight_bit_table_equals_the_binary_search() {
        let s = Srgb8::new();
        let search = |v: f64| s.midpoints[..255].partition_point(|&t| t <= v) as u8;
        // The premise of the single comparison.
        let gap = s.midpoints[..255].windows(2).map(|m| m[1] - m[0]);
        assert!(gap.fold(f64::INFINITY, f64::min) > 2.0 / Srgb8::CELLS as f64);
        let mut probe: Vec<f64> = vec![0.0, 1.0, 1e-300, 1.0 - 1e-16];
        for &m in &s.midpoints {
            probe.extend([m, m.next_up(), m.next_down()]);
        }
        for i in 0..=200_000 {
            probe.push(i as f64 / 200_000.0);
            probe.push((i as f32 / 200_000.0) as f64);
        }
        for j in 0..=Srgb8::CELLS {
            let e = j as f64 / Srgb8::CELLS as f64;
            probe.extend([e, e.next_up(), e.next_down()]);
        }
        for v in probe.into_iter().filter(|v| (0.0..=1.0).contains(v)) {
            assert_eq!(s.code(v), search(v), "{v:e}");
        }
    }

    #[test]
    fn row_codes_equal_the_single_codes() {
        let s = Srgb8::new();
        let mut probe: Vec<f32> = vec![f32::NAN, -1.0, 0.0, 1.0, 2.0, f32::INFINITY, 1e-40];
        for &m in &s.midpoints[..255] {
            let f = m as f32;
            probe.extend([f, f.next_up(), f.next_down()]);
        }
        probe.extend((0..=100_000).map(|i| i as f32 / 100_000.0));
        let mut codes = vec![0u8; probe.len()];
        s.encode_row(&probe, &mut codes);
        for (&v, &c) in probe.iter().zip(&codes) {
            let want = if v.is_nan() {
                0.0
            } else {
                (v as f64).clamp(0.0, 1.0)
            };
            assert_eq!(c, s.code(want), "{v:e}");
        }
    }

    #[test]
    fn eight_bit_lookup_equals_rounding_the_curve() {
        let n = 40_000u32;
        let data: Vec<f32> = (0..n)
            .flat_map(|i| {
                let v = (i as f32 / n as f32).powi(3) * 1.1;
                [v, v * 0.5, 1.0 - v.min(1.0)]
            })
            .collect();
        let mut img = Image::from_data(n, 1, Channels::Rgb, data.clone()).unwrap();
        img.colorimetry = Colorimetry::srgb();
        let png = encode(&img, &WriteOptions::default()).unwrap();
        let (back, _) = decode(&png).unwrap();
        let code = |v: f64| (Transfer::Srgb.encode(v.clamp(0.0, 1.0)) * 255.0).round();
        for (a, b) in data.iter().zip(back.data()) {
            assert_eq!(code(*a as f64), code(*b as f64), "{a}");
        }
    }

    #[test]
    fn writing_converts_to_srgb_exposes_and_clips() {
        // A Radiance-primaries colour is converted, not copied.
        let mut img =
            Image::from_data(2, 1, Channels::Rgb, vec![0.2, 0.4, 0.1, 2.0, -1.0, 0.5]).unwrap();
        img.colorimetry = Colorimetry::radiance();
        let opts = WriteOptions {
            encoding: LdrEncoding::Png16,
            exposure: 0.5,
            ..Default::default()
        };
        let (back, _) = decode(&encode(&img, &opts).unwrap()).unwrap();
        let mut want = img.clone();
        want.convert_colorimetry(Colorimetry::srgb()).unwrap();
        for (a, b) in want.data().iter().zip(back.data()) {
            assert!(
                (encoded(a * 0.5) - encoded(*b)).abs() <= 1.0 / 65535.0,
                "{a} {b}"
            );
        }
        // Out of gamut: negative clips to 0, above 1 to 1.
        assert_eq!(back.rgb(1, 0)[1], 0.0);
        let mut bright =
            Image::from_data(1, 1, Channels::Rgb, vec![5.0, f32::NAN, f32::INFINITY]).unwrap();
        bright.colorimetry = Colorimetry::srgb();
        let (back, _) = decode(&encode(&bright, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.rgb(0, 0), [1.0, 0.0, 1.0]);
    }

    #[test]
    fn auto_exposure_maps_the_99th_percentile_to_white() {
        // 1000 pixels: 990 at 0.1, 10 at 100 (the highlights that may clip).
        let mut data = vec![0.1f32; 3 * 1000];
        for p in data.chunks_exact_mut(3).skip(990) {
            p.copy_from_slice(&[100.0, 50.0, 1.0]);
        }
        let mut img = Image::from_data(100, 10, Channels::Rgb, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        assert!((auto_exposure(&img).unwrap() - 10.0).abs() < 1e-6);
        let opts = WriteOptions {
            auto_exposure: true,
            ..Default::default()
        };
        let (back, _) = decode(&encode(&img, &opts).unwrap()).unwrap();
        assert_eq!(back.rgb(0, 0), [1.0, 1.0, 1.0]);
        // Mostly black: the largest value is used; all black: factor 1.
        let mut sparse = Image::new(10, 10, Channels::Y).unwrap();
        sparse.data_mut()[5] = 4.0;
        assert_eq!(auto_exposure(&sparse).unwrap(), 0.25);
        assert_eq!(
            auto_exposure(&Image::new(3, 3, Channels::Rgb).unwrap()).unwrap(),
            1.0
        );
    }
}
