//! Loss of visual acuity (seed App. F §5.3): each pixel is resampled from a mip-map
//! (Williams 1983) at the resolution the eye resolves at its foveal adaptation level,
//! `R(La)` cycles per degree from Eq. 15, interpolated between the four nearest foveal
//! samples and between the two nearest pyramid levels.

use rayon::prelude::*;

use crate::foveal::FovealImage;
use crate::veil::foveal_coordinate;
use crate::vision;

/// An image pyramid over a picture: level s averages 2^s × 2^s pixels. Level 0 is the
/// picture itself and is not copied: [`Pyramid::blur_row`] takes it from the row it
/// rewrites.
#[derive(Debug, Clone)]
pub struct Pyramid {
    /// Levels 1 and up: (width, height, RGB data), finest first.
    levels: Vec<(usize, usize, Vec<f32>)>,
    /// For each level from 1, for each picture column: the level's lower sample and the
    /// fraction toward the next (bilinear, extrapolated at the edges).
    col_index: Vec<Vec<u32>>,
    col_frac: Vec<Vec<f32>>,
}

candela_image::cpu_dispatch! {
    /// One row of the next level: each pixel the mean of a 2 × 2 block of rows `r0` and
    /// `r1` (an odd last column is left out).
    fn halve_rows(r0: &[f32], r1: &[f32], row: &mut [f32]) {
        for ((a, b), o) in r0.chunks_exact(6).zip(r1.chunks_exact(6)).zip(row.chunks_exact_mut(3)) {
            for c in 0..3 {
                o[c] = (a[c] + a[3 + c] + b[c] + b[3 + c]) * 0.25;
            }
        }
    }
}

/// Position of picture pixel `i` on a pyramid level of `n` samples, each `size` pixels
/// across: (lower sample, fraction), extrapolating at the edges.
fn level_coordinate(i: usize, n: usize, size: f64) -> (usize, f64) {
    let t = (i as f64 + 0.5) / size - 0.5;
    let mut k = t as i64; // truncation toward zero
    while k >= n as i64 - 1 {
        k -= 1;
    }
    let k = k.max(0);
    (k as usize, t - k as f64)
}

impl Pyramid {
    /// Build levels 1 up to `2^top` pixels per sample (or as far as the picture allows)
    /// over the RGB picture `rgb`.
    pub fn build(rgb: &[f32], width: usize, height: usize, top: u32) -> Pyramid {
        let mut levels: Vec<(usize, usize, Vec<f32>)> = Vec::new();
        for _ in 0..top {
            let (w, h, src) = match levels.last() {
                Some((w, h, d)) => (*w, *h, d.as_slice()),
                None => (width, height, rgb),
            };
            let (nw, nh) = (w / 2, h / 2);
            if nw < 2 || nh < 2 {
                break;
            }
            let mut data = vec![0.0f32; nw * nh * 3];
            data.par_chunks_mut(nw * 3)
                .enumerate()
                .for_each(|(y, row)| {
                    let r0 = &src[2 * y * w * 3..(2 * y + 1) * w * 3];
                    let r1 = &src[(2 * y + 1) * w * 3..(2 * y + 2) * w * 3];
                    halve_rows(r0, r1, row);
                });
            levels.push((nw, nh, data));
        }
        let (mut col_index, mut col_frac) = (Vec::new(), Vec::new());
        for (i, &(lw, _, _)) in levels.iter().enumerate() {
            let size = (2usize << i) as f64;
            let (k, f): (Vec<u32>, Vec<f32>) = (0..width)
                .map(|x| {
                    let (k, f) = level_coordinate(x, lw, size);
                    (k as u32, f as f32)
                })
                .unzip();
            col_index.push(k);
            col_frac.push(f);
        }
        Pyramid {
            levels,
            col_index,
            col_frac,
        }
    }

    /// Number of levels, the picture included.
    pub fn depth(&self) -> usize {
        self.levels.len() + 1
    }

    /// Picture row `y` seen with `rates[x]` picture pixels per resolved sample at each
    /// pixel: `row` holds the picture's row (level 0) and receives the result. Each
    /// pixel blends the two levels bracketing its rate (level 0 below one pixel), each
    /// level interpolated bilinearly and clipped at zero, in f32. `scratch` is reused
    /// between calls.
    #[inline(always)]
    pub fn blur_row(&self, y: usize, row: &mut [f32], rates: &[f32], scratch: &mut Vec<Vec<f32>>) {
        let top = self.levels.len();
        if top == 0 {
            return;
        }
        scratch.resize_with(top, Vec::new);
        for (s, ((w, h, data), line)) in self.levels.iter().zip(scratch.iter_mut()).enumerate() {
            let (iy, dy) = level_coordinate(y, *h, (2usize << s) as f64);
            let dy = dy as f32;
            let a = &data[iy * w * 3..(iy + 1) * w * 3];
            let b = &data[(iy + 1) * w * 3..(iy + 2) * w * 3];
            line.clear();
            line.extend(a.iter().zip(b).map(|(&a, &b)| (1.0 - dy) * a + dy * b));
            // Room to read a pixel as four values (RGB and the next one's R).
            line.extend([0.0; 4]);
        }
        // Blocks of pixels: each block's levels are taken in turn (usually two: the
        // rate changes slowly), and each pixel adds its two, the three channels as one
        // vector.
        const N: usize = 64;
        for (b, (block, rates)) in row.chunks_mut(3 * N).zip(rates.chunks(N)).enumerate() {
            let n = rates.len();
            let x0 = b * N;
            // The coarsest level s0 whose next finer level is at most `rate` pixels,
            // 2^(s0-1) <= rate, from the exponent of the (normal, >= 1) rate; 0 (the
            // picture itself) below one pixel and in the lanes past the row's end.
            // d = (2^s0 − rate) / 2^(s0−1), the division by a power of two exact.
            let mut rate = [0f32; N];
            rate[..n].copy_from_slice(rates);
            let mut s0 = [0u32; N];
            let mut d = [0f32; N];
            for i in 0..N {
                let e = (rate[i].to_bits() >> 23).saturating_sub(127);
                let s = if rate[i] >= 1.0 {
                    (e + 1).min(top as u32)
                } else {
                    0
                };
                let k = s.max(1) - 1;
                let (half, inv_half) = (
                    f32::from_bits((127 + k) << 23),
                    f32::from_bits((127 - k) << 23),
                );
                s0[i] = s;
                d[i] = ((2.0 * half - rate[i]) * inv_half).clamp(0.0, 1.0);
            }
            let (lo, hi) = s0
                .iter()
                .filter(|&&s| s > 0)
                .fold((u32::MAX, 0), |(lo, hi), &s| (lo.min(s), hi.max(s)));
            if hi == 0 {
                continue;
            }
            let mut acc = [[0f32; 4]; N];
            for s in lo - 1..=hi {
                let (index, frac) = if s > 0 {
                    let k = s as usize - 1;
                    (
                        &self.col_index[k][x0..x0 + n],
                        &self.col_frac[k][x0..x0 + n],
                    )
                } else {
                    (&[][..], &[][..])
                };
                for (i, p) in block.chunks_exact(3).enumerate() {
                    // col · (1 − d) + finer · d, the finer level left out where d = 0.
                    let w = if s0[i] == s {
                        1.0 - d[i]
                    } else if s0[i] == s + 1 && d[i] != 0.0 {
                        d[i]
                    } else {
                        continue;
                    };
                    let v: [f32; 4] = if s == 0 {
                        [p[0], p[1], p[2], 0.0]
                    } else {
                        let line = &scratch[s as usize - 1];
                        let j = index[i] as usize * 3;
                        let (a, b) = (&line[j..j + 4], &line[j + 3..j + 7]);
                        let f = frac[i];
                        std::array::from_fn(|c| ((1.0 - f) * a[c] + f * b[c]).max(0.0))
                    };
                    for c in 0..4 {
                        acc[i][c] += v[c] * w;
                    }
                }
            }
            for (i, p) in block.chunks_exact_mut(3).enumerate() {
                if s0[i] > 0 {
                    p.copy_from_slice(&acc[i][..3]);
                }
            }
        }
    }
}

/// Sample rates (picture pixels per just-resolved sample) at every foveal sample.
#[derive(Debug, Clone)]
pub struct AcuityMap {
    width: usize,
    height: usize,
    rates: Vec<f64>,
    /// The largest rate: the pyramid must reach it.
    pub max_rate: f64,
    /// Picture size.
    pic_width: usize,
    pic_height: usize,
    /// For each picture column: the lower foveal column and the fraction toward the next.
    columns: Vec<(u32, f32)>,
}

impl AcuityMap {
    /// Rates from the (veiled) adaptation luminances `la` (cd/m², one per foveal sample)
    /// and the view directions: the solid angle of a picture pixel from the direction
    /// differences, over the angle of one cycle at R(La) (Eq. 15).
    pub fn new(
        fov: &FovealImage,
        la: &[f64],
        dirs: &[[f64; 3]],
        pic_width: usize,
        pic_height: usize,
    ) -> AcuityMap {
        let (w, h) = (fov.width, fov.height);
        let mut rates = vec![1.0; w * h];
        let mut max_rate: f64 = 1.0;
        for y in 1..h.saturating_sub(1) {
            for x in 1..w - 1 {
                let mut dxv = [0.0; 3];
                let mut dyv = [0.0; 3];
                for i in 0..3 {
                    dxv[i] = 0.5 * w as f64 / pic_width as f64
                        * (dirs[y * w + x + 1][i] - dirs[y * w + x - 1][i]);
                    dyv[i] = 0.5 * h as f64 / pic_height as f64
                        * (dirs[(y + 1) * w + x][i] - dirs[(y - 1) * w + x][i]);
                }
                let cp = [
                    dxv[1] * dyv[2] - dxv[2] * dyv[1],
                    dxv[2] * dyv[0] - dxv[0] * dyv[2],
                    dxv[0] * dyv[1] - dxv[1] * dyv[0],
                ];
                let omega = 0.5 * (cp[0] * cp[0] + cp[1] * cp[1] + cp[2] * cp[2]).sqrt();
                let r = if omega <= 1e-12 {
                    1.0
                } else {
                    (std::f64::consts::PI / 180.0) / omega.sqrt() / vision::acuity(la[y * w + x])
                };
                rates[y * w + x] = r;
                if r > max_rate {
                    max_rate = r;
                }
            }
        }
        // Copy the perimeter from the nearest interior samples.
        if w > 2 && h > 2 {
            for x in 1..w - 1 {
                rates[x] = rates[w + x];
                rates[(h - 1) * w + x] = rates[(h - 2) * w + x];
            }
            for y in 0..h {
                rates[y * w] = rates[y * w + 1];
                rates[y * w + w - 1] = rates[y * w + w - 2];
            }
        }
        AcuityMap {
            width: w,
            height: h,
            rates,
            max_rate,
            pic_width,
            pic_height,
            columns: (0..pic_width)
                .map(|x| {
                    let (k, f) = foveal_coordinate(x, pic_width, w);
                    (k as u32, f as f32)
                })
                .collect(),
        }
    }

    /// Pyramid levels needed: the next power of two above the largest rate.
    pub fn levels_needed(&self) -> u32 {
        (self.max_rate.ln() / 2f64.ln()) as u32 + 1
    }

    /// [`AcuityMap::rate_at`] along picture row `y`, in f32, into `out` (`line` is
    /// scratch space): the foveal rows interpolated once, then each pixel between two
    /// samples of that line.
    #[inline(always)]
    pub fn row_rates(&self, y: usize, line: &mut Vec<f32>, out: &mut Vec<f32>) {
        let (iy, dy) = foveal_coordinate(y, self.pic_height, self.height);
        let w = self.width;
        let (a, b) = (
            &self.rates[iy * w..(iy + 1) * w],
            &self.rates[(iy + 1) * w..(iy + 2) * w],
        );
        line.clear();
        line.extend(
            a.iter()
                .zip(b)
                .map(|(&a, &b)| ((1.0 - dy) * a + dy * b) as f32),
        );
        out.clear();
        out.extend(self.columns.iter().map(|&(k, f)| {
            let k = k as usize;
            (1.0 - f) * line[k] + f * line[k + 1]
        }));
    }

    /// Rate at picture pixel (x, y), interpolated bilinearly between foveal samples.
    pub fn rate_at(&self, x: usize, y: usize) -> f64 {
        let (ix, dx) = foveal_coordinate(x, self.pic_width, self.width);
        let (iy, dy) = foveal_coordinate(y, self.pic_height, self.height);
        let r = |xx: usize, yy: usize| self.rates[yy * self.width + xx];
        (1.0 - dy) * ((1.0 - dx) * r(ix, iy) + dx * r(ix + 1, iy))
            + dy * ((1.0 - dx) * r(ix, iy + 1) + dx * r(ix + 1, iy + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixel (x, y) of the picture blurred at `rate` everywhere.
    fn blurred(p: &Pyramid, rgb: &[f32], w: usize, x: usize, y: usize, rate: f32) -> [f32; 3] {
        let mut row = rgb[y * w * 3..(y + 1) * w * 3].to_vec();
        p.blur_row(y, &mut row, &vec![rate; w], &mut Vec::new());
        [row[3 * x], row[3 * x + 1], row[3 * x + 2]]
    }

    #[test]
    fn pyramid_levels_average_blocks() {
        let (w, h) = (8, 8);
        let rgb: Vec<f32> = (0..w * h).flat_map(|i| [(i % w) as f32; 3]).collect();
        let p = Pyramid::build(&rgb, w, h, 5);
        assert_eq!(p.depth(), 3); // 8, 4, 2
                                  // Rate below 1: the picture itself.
        assert_eq!(blurred(&p, &rgb, w, 3, 3, 0.5), [3.0; 3]);
        // Rate exactly 2: level 1 only; bilinear interpolation of the 2 x 2 means
        // reproduces a linear ramp in the interior.
        let s = blurred(&p, &rgb, w, 2, 0, 2.0);
        assert!((s[0] - 2.0).abs() < 1e-6, "{s:?}");
        // At the left edge the level is extrapolated, then clipped at zero.
        assert_eq!(blurred(&p, &rgb, w, 0, 0, 2.0)[0], 0.0);
        // Blurring keeps the mean of a linear ramp at the centre.
        let s = blurred(&p, &rgb, w, 4, 4, 3.0);
        assert!((s[0] - 4.0).abs() < 0.6, "{s:?}");
    }

    /// The mip-map lookup written out per pixel in f64: level s0 with 2^(s0-1) <= rate
    /// (the top level above), blended toward the next finer level, each level bilinear
    /// between its four nearest samples and clipped at zero.
    fn reference(levels: &[(usize, usize, Vec<f32>)], x: usize, y: usize, rate: f64) -> [f64; 3] {
        let at = |s: usize| -> [f64; 3] {
            let (w, h, d) = &levels[s];
            if s == 0 {
                let i = (y * w + x) * 3;
                return [d[i] as f64, d[i + 1] as f64, d[i + 2] as f64];
            }
            let size = (1usize << s) as f64;
            let (ix, dx) = level_coordinate(x, *w, size);
            let (iy, dy) = level_coordinate(y, *h, size);
            let v = |xx: usize, yy: usize, c: usize| d[(yy * w + xx) * 3 + c] as f64;
            std::array::from_fn(|c| {
                let lo = (1.0 - dx) * v(ix, iy, c) + dx * v(ix + 1, iy, c);
                let hi = (1.0 - dx) * v(ix, iy + 1, c) + dx * v(ix + 1, iy + 1, c);
                ((1.0 - dy) * lo + dy * hi).max(0.0)
            })
        };
        let mut s0 = levels.len() - 1;
        while s0 > 0 && (1u64 << (s0 - 1)) as f64 > rate {
            s0 -= 1;
        }
        if s0 == 0 {
            return at(0);
        }
        let d = (((1u64 << s0) as f64 - rate) / (1u64 << (s0 - 1)) as f64).clamp(0.0, 1.0);
        let (col, finer) = (at(s0), at(s0 - 1));
        std::array::from_fn(|c| col[c] * (1.0 - d) + finer[c] * d)
    }

    #[test]
    fn row_blur_matches_the_per_pixel_lookup() {
        // A noisy picture of odd size (levels 101, 50, 25, 12, 6, 3) and rates from
        // below one pixel to beyond the top level, changing along the row.
        let (w, h) = (101usize, 77usize);
        let mut state = 12345u64;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let rgb: Vec<f32> = (0..w * h * 3).map(|_| 10.0 * noise() * noise()).collect();
        let p = Pyramid::build(&rgb, w, h, 7);
        assert_eq!(p.depth(), 6);
        let mut levels = vec![(w, h, rgb.clone())];
        levels.extend(p.levels.iter().cloned());
        let mut worst = 0f64;
        let mut scratch = Vec::new();
        for y in [0, 1, 2, 38, 75, 76] {
            let rates: Vec<f32> = (0..w).map(|x| 0.5 + 0.45 * x as f32).collect();
            let mut row = rgb[y * w * 3..(y + 1) * w * 3].to_vec();
            p.blur_row(y, &mut row, &rates, &mut scratch);
            for x in 0..w {
                let want = reference(&levels, x, y, rates[x] as f64);
                for c in 0..3 {
                    let err = (row[3 * x + c] as f64 - want[c]).abs() / (want[c].abs() + 1e-3);
                    worst = worst.max(err);
                }
            }
        }
        assert!(worst < 1e-5, "worst relative difference {worst:e}");
    }

    /// A black foveal image of a perspective view `horiz` × 30 degrees, its sample
    /// directions and size.
    fn blank_foveal(horiz: f64) -> (FovealImage, Vec<[f64; 3]>, usize, usize) {
        let v = candela_image::View {
            horiz,
            vert: 30.0,
            ..Default::default()
        };
        let p = v.projection().unwrap();
        let (w, h) = crate::foveal::foveal_size(&p);
        let fov = FovealImage {
            width: w,
            height: h,
            data: vec![[0.0; 3]; w * h],
        };
        let dirs = crate::foveal::sample_directions(&p, w, h);
        (fov, dirs, w, h)
    }

    #[test]
    fn row_rates_match_the_bilinear_rate() {
        let (fov, dirs, w, h) = blank_foveal(50.0);
        let la: Vec<f64> = (0..w * h).map(|i| 1e-3 * (1.0 + (i % 17) as f64)).collect();
        let map = AcuityMap::new(&fov, &la, &dirs, 640, 383);
        let (mut line, mut out) = (Vec::new(), Vec::new());
        for y in [0, 5, 191, 382] {
            map.row_rates(y, &mut line, &mut out);
            for (x, &r) in out.iter().enumerate() {
                let want = map.rate_at(x, y);
                assert!(
                    (r as f64 - want).abs() <= 1e-5 * want,
                    "{x} {y}: {r} vs {want}"
                );
            }
        }
    }

    #[test]
    fn dark_adaptation_needs_coarser_samples() {
        let (fov, dirs, w, h) = blank_foveal(40.0);
        let bright = AcuityMap::new(&fov, &vec![100.0; w * h], &dirs, 2000, 1500);
        let dark = AcuityMap::new(&fov, &vec![0.001; w * h], &dirs, 2000, 1500);
        let (b, d) = (bright.rate_at(1000, 750), dark.rate_at(1000, 750));
        assert!(d > 5.0 * b, "dark {d} bright {b}");
        // 2000 px over a 40° perspective view: 47.96 px/degree at the centre; the rate is
        // sqrt(2) px/degree over the acuity (the solid angle is taken as half the
        // parallelogram of the pixel's direction differences, as in pcond).
        let ppd = 1000.0 / (20f64.to_radians().tan()) * 1f64.to_radians();
        let want = 2f64.sqrt() * ppd / vision::acuity(100.0);
        assert!((b - want).abs() < 0.01 * want, "{b} vs {want}");
    }
}
