//! Loss of visual acuity (seed App. F §5.3): each pixel is resampled from a mip-map
//! (Williams 1983) at the resolution the eye resolves at its foveal adaptation level,
//! `R(La)` cycles per degree from Eq. 15, interpolated between the four nearest foveal
//! samples and between the two nearest pyramid levels.

use rayon::prelude::*;

use crate::foveal::FovealImage;
use crate::veil::foveal_coordinate;
use crate::vision;

/// An image pyramid: level 0 is the picture, each next level averages 2 × 2 pixels.
#[derive(Debug, Clone)]
pub struct Pyramid {
    /// (width, height, RGB data) per level, finest first.
    levels: Vec<(usize, usize, Vec<f32>)>,
}

impl Pyramid {
    /// Build levels up to `2^top` pixels per sample (or as far as the picture allows).
    pub fn build(rgb: &[f32], width: usize, height: usize, top: u32) -> Pyramid {
        let mut levels = vec![(width, height, rgb.to_vec())];
        for _ in 0..top {
            let (w, h, src) = levels.last().unwrap();
            let (nw, nh) = (w / 2, h / 2);
            if nw < 2 || nh < 2 {
                break;
            }
            let sw = *w;
            let mut data = vec![0.0f32; nw * nh * 3];
            data.par_chunks_mut(nw * 3)
                .enumerate()
                .for_each(|(y, row)| {
                    let r0 = &src[2 * y * sw * 3..(2 * y + 1) * sw * 3];
                    let r1 = &src[(2 * y + 1) * sw * 3..(2 * y + 2) * sw * 3];
                    for x in 0..nw {
                        for c in 0..3 {
                            let s = r0[6 * x + c]
                                + r0[6 * x + 3 + c]
                                + r1[6 * x + c]
                                + r1[6 * x + 3 + c];
                            row[3 * x + c] = s * 0.25;
                        }
                    }
                });
            levels.push((nw, nh, data));
        }
        Pyramid { levels }
    }

    /// Number of levels.
    pub fn depth(&self) -> usize {
        self.levels.len()
    }

    /// Level `s` interpolated bilinearly at picture pixel (x, y), negatives clipped.
    fn sample_level(&self, s: usize, x: usize, y: usize) -> [f32; 3] {
        let (w, h, data) = &self.levels[s];
        if s == 0 {
            let i = (y * w + x) * 3;
            return [data[i], data[i + 1], data[i + 2]];
        }
        let size = (1usize << s) as f64;
        let coord = |i: usize, n: usize| -> (usize, f64) {
            let t = (i as f64 + 0.5) / size - 0.5;
            let mut k = t as i64;
            while k >= n as i64 - 1 {
                k -= 1;
            }
            let k = k.max(0);
            (k as usize, t - k as f64)
        };
        let (ix, dx) = coord(x, *w);
        let (iy, dy) = coord(y, *h);
        let at = |xx: usize, yy: usize, c: usize| data[(yy * w + xx) * 3 + c] as f64;
        let mut out = [0.0f32; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let lo = (1.0 - dx) * at(ix, iy, c) + dx * at(ix + 1, iy, c);
            let hi = (1.0 - dx) * at(ix, iy + 1, c) + dx * at(ix + 1, iy + 1, c);
            *o = ((1.0 - dy) * lo + dy * hi).max(0.0) as f32;
        }
        out
    }

    /// The picture at pixel (x, y) seen with `rate` picture pixels per resolved sample:
    /// a blend of the two levels bracketing it (level 0 below one pixel).
    pub fn sample(&self, x: usize, y: usize, rate: f64) -> [f32; 3] {
        // The coarsest level s0 whose next finer level is at most `rate` pixels.
        let mut s0 = self.levels.len() - 1;
        while s0 > 0 && (1u64 << (s0 - 1)) as f64 > rate {
            s0 -= 1;
        }
        let col = self.sample_level(s0, x, y);
        if s0 == 0 {
            return col;
        }
        let finer = self.sample_level(s0 - 1, x, y);
        let d = ((1u64 << s0) as f64 - rate) / (1u64 << (s0 - 1)) as f64;
        let d = d.clamp(0.0, 1.0) as f32;
        [
            col[0] * (1.0 - d) + finer[0] * d,
            col[1] * (1.0 - d) + finer[1] * d,
            col[2] * (1.0 - d) + finer[2] * d,
        ]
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
        }
    }

    /// Pyramid levels needed: the next power of two above the largest rate.
    pub fn levels_needed(&self) -> u32 {
        (self.max_rate.ln() / 2f64.ln()) as u32 + 1
    }

    /// Rate at picture pixel (x, y), interpolated between foveal samples.
    pub fn rate_at(&self, x: usize, y: usize, pic_width: usize, pic_height: usize) -> f64 {
        let (ix, dx) = foveal_coordinate(x, pic_width, self.width);
        let (iy, dy) = foveal_coordinate(y, pic_height, self.height);
        let r = |xx: usize, yy: usize| self.rates[yy * self.width + xx];
        (1.0 - dy) * ((1.0 - dx) * r(ix, iy) + dx * r(ix + 1, iy))
            + dy * ((1.0 - dx) * r(ix, iy + 1) + dx * r(ix + 1, iy + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pyramid_levels_average_blocks() {
        let (w, h) = (8, 8);
        let rgb: Vec<f32> = (0..w * h).flat_map(|i| [(i % w) as f32; 3]).collect();
        let p = Pyramid::build(&rgb, w, h, 5);
        assert_eq!(p.depth(), 3); // 8, 4, 2
                                  // Rate below 1: the picture itself.
        assert_eq!(p.sample(3, 3, 0.5), [3.0; 3]);
        // Rate exactly 2: level 1 only; bilinear interpolation of the 2 x 2 means
        // reproduces a linear ramp in the interior.
        let s = p.sample(2, 0, 2.0);
        assert!((s[0] - 2.0).abs() < 1e-6, "{s:?}");
        // At the left edge the level is extrapolated, then clipped at zero.
        assert_eq!(p.sample(0, 0, 2.0)[0], 0.0);
        // Blurring keeps the mean of a linear ramp at the centre.
        let s = p.sample(4, 4, 3.0);
        assert!((s[0] - 4.0).abs() < 0.6, "{s:?}");
    }

    #[test]
    fn dark_adaptation_needs_coarser_samples() {
        let v = candela_image::View {
            horiz: 40.0,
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
        let bright = AcuityMap::new(&fov, &vec![100.0; w * h], &dirs, 2000, 1500);
        let dark = AcuityMap::new(&fov, &vec![0.001; w * h], &dirs, 2000, 1500);
        let (b, d) = (
            bright.rate_at(1000, 750, 2000, 1500),
            dark.rate_at(1000, 750, 2000, 1500),
        );
        assert!(d > 5.0 * b, "dark {d} bright {b}");
        // 2000 px over a 40° perspective view: 47.96 px/degree at the centre; the rate is
        // sqrt(2) px/degree over the acuity (the solid angle is taken as half the
        // parallelogram of the pixel's direction differences, as in pcond).
        let ppd = 1000.0 / (20f64.to_radians().tan()) * 1f64.to_radians();
        let want = 2f64.sqrt() * ppd / vision::acuity(100.0);
        assert!((b - want).abs() < 0.01 * want, "{b} vs {want}");
    }
}
