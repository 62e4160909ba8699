//! Durand and Dorsey, "Fast bilateral filtering for the display of high-dynamic-range
//! images", ACM Transactions on Graphics 21(3) (SIGGRAPH 2002), pp. 257–266.
//!
//! The log10 luminance is split into a base layer, the edge-preserving bilateral
//! filter of itself (spatial Gaussian σs, range Gaussian σr on log10 values), and a
//! detail layer (the remainder). Only the base is compressed, so that its range becomes
//! `log10(contrast)`, and the largest base value lands on display white (§6):
//!
//! `log Ld = (B − max B) · log10(contrast) / (max B − min B) + (log L − B)`.
//!
//! The bilateral filter is the paper's fast approximation (§5.1–5.2): piecewise-linear
//! in intensity (segments σr apart; each segment a Gaussian convolution of
//! `g_r(I − i_j) · I` normalised by the convolution of `g_r(I − i_j)`, linear
//! interpolation between the two nearest segments), computed on a picture subsampled by
//! `z ≈ σs / 2` and interpolated bilinearly back to full resolution.
//!
//! Paper values: σs = 2 % of the picture size, σr = 0.4, contrast 5. pfstmo_durand02
//! uses σs = 40 pixels whatever the size, and works on natural logarithms: its σr 0.4
//! and "base contrast 5" are in ln units (a 148:1 base range), with the 1st
//! percentile of the base anchored at e^−4.3 instead of the maximum at white.

use candela_image::Image;
use rayon::prelude::*;

use super::{check, gaussian_blur, Prepared};
use crate::display::Display;
use crate::error::Result;

/// Parameters of [`durand`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DurandOptions {
    /// Target contrast of the base layer (its range becomes log10 of it).
    pub contrast: f64,
    /// Spatial σ in pixels; `None`: 2 % of the larger side.
    pub sigma_s: Option<f64>,
    /// Range σ on log10 luminance.
    pub sigma_r: f64,
    /// Colour saturation exponent.
    pub saturation: f64,
}

impl Default for DurandOptions {
    fn default() -> Self {
        DurandOptions {
            contrast: 5.0,
            sigma_s: None,
            sigma_r: 0.4,
            saturation: 1.0,
        }
    }
}

impl DurandOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Durand and Dorsey 2002 bilateral base/detail, contrast {}, sigma_s {}, sigma_r {}, saturation {}",
            self.contrast,
            self.sigma_s
                .map_or("2% of the size".to_string(), |s| format!("{s} px")),
            self.sigma_r,
            self.saturation
        )
    }
}

/// Box-average `src` (w×h) down by `z` (ceil sizes).
fn box_down(src: &[f32], w: usize, h: usize, z: usize) -> (Vec<f32>, usize, usize) {
    let (zw, zh) = (w.div_ceil(z), h.div_ceil(z));
    let mut out = vec![0.0f32; zw * zh];
    out.par_chunks_mut(zw).enumerate().for_each(|(gy, row)| {
        for (gx, o) in row.iter_mut().enumerate() {
            let (mut s, mut n) = (0.0f32, 0.0f32);
            for y in gy * z..((gy + 1) * z).min(h) {
                for x in gx * z..((gx + 1) * z).min(w) {
                    s += src[y * w + x];
                    n += 1.0;
                }
            }
            *o = s / n;
        }
    });
    (out, zw, zh)
}

/// The fast piecewise-linear bilateral filter of `img` (w×h), spatial σ `sigma_s`
/// pixels, range σ `sigma_r`.
pub fn bilateral(img: &[f32], w: usize, h: usize, sigma_s: f64, sigma_r: f64) -> Vec<f32> {
    let (lo, hi) = img
        .par_iter()
        .fold(|| (f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)))
        .reduce(
            || (f32::MAX, f32::MIN),
            |(a, b), (c, d)| (a.min(c), b.max(d)),
        );
    if !(hi > lo) {
        return img.to_vec();
    }
    let z = ((sigma_s / 2.0).floor() as usize).clamp(1, w.max(h));
    let (small, zw, zh) = box_down(img, w, h, z);
    let sigma_low = sigma_s / z as f64;
    let segments = (((hi - lo) as f64 / sigma_r).ceil() as usize).max(1) + 1;
    let step = (hi - lo) / (segments - 1) as f32;
    let inv2s2 = (1.0 / (2.0 * sigma_r * sigma_r)) as f32;
    let mut out = vec![0.0f32; w * h];
    let mut g = vec![0.0f32; zw * zh];
    let mut hh = vec![0.0f32; zw * zh];
    for j in 0..segments {
        let ij = lo + j as f32 * step;
        g.par_iter_mut()
            .zip(hh.par_iter_mut())
            .zip(small.par_iter())
            .for_each(|((g, hv), &v)| {
                let d = v - ij;
                *g = (-d * d * inv2s2).exp();
                *hv = *g * v;
            });
        let gb = gaussian_blur(&g, zw, zh, sigma_low);
        let hb = gaussian_blur(&hh, zw, zh, sigma_low);
        let jj: Vec<f32> = gb
            .par_iter()
            .zip(hb.par_iter())
            .map(|(&g, &hv)| if g > 1e-20 { hv / g } else { ij })
            .collect();
        let zf = z as f32;
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let src = &img[y * w..(y + 1) * w];
            let gy = ((y as f32 + 0.5) / zf - 0.5).clamp(0.0, (zh - 1) as f32);
            let y0 = gy.floor() as usize;
            let y1 = (y0 + 1).min(zh - 1);
            let fy = gy - y0 as f32;
            for (x, (o, &v)) in row.iter_mut().zip(src).enumerate() {
                let t = 1.0 - ((v - ij) / step).abs();
                if t <= 0.0 {
                    continue;
                }
                let gx = ((x as f32 + 0.5) / zf - 0.5).clamp(0.0, (zw - 1) as f32);
                let x0 = gx.floor() as usize;
                let x1 = (x0 + 1).min(zw - 1);
                let fx = gx - x0 as f32;
                let a = jj[y0 * zw + x0] * (1.0 - fx) + jj[y0 * zw + x1] * fx;
                let b = jj[y1 * zw + x0] * (1.0 - fx) + jj[y1 * zw + x1] * fx;
                *o += t * (a * (1.0 - fy) + b * fy);
            }
        });
    }
    out
}

/// Tone-map `img` with Durand and Dorsey's base/detail decomposition.
pub fn durand(img: &Image, opts: &DurandOptions, display: &Display) -> Result<Image> {
    check("contrast", opts.contrast, 1.0 + 1e-9, 1e9)?;
    check("sigma_r", opts.sigma_r, 1e-3, 100.0)?;
    check("saturation", opts.saturation, 0.0, 10.0)?;
    let p = Prepared::new(img)?;
    let (w, h) = (p.width, p.height);
    let sigma_s = match opts.sigma_s {
        Some(s) => {
            check("sigma_s", s, 0.0, 1e5)?;
            s
        }
        None => 0.02 * w.max(h) as f64,
    };
    let lmax = p.max_luminance();
    if !(lmax > 0.0) {
        return p.finish(&vec![0.0; p.len()], opts.saturation, display);
    }
    // Floor for black pixels: the smallest positive luminance, at most 8 decades down.
    let min_pos = p
        .lum
        .par_iter()
        .cloned()
        .filter(|&l| l > 0.0)
        .reduce(|| f32::MAX, f32::min);
    let floor = min_pos.max((lmax * 1e-8) as f32);
    let log_l: Vec<f32> = p.lum.par_iter().map(|&l| l.max(floor).log10()).collect();
    let base = bilateral(&log_l, w, h, sigma_s, opts.sigma_r);
    let (bmin, bmax) = base
        .par_iter()
        .fold(|| (f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)))
        .reduce(
            || (f32::MAX, f32::MIN),
            |(a, b), (c, d)| (a.min(c), b.max(d)),
        );
    let target = opts.contrast.log10() as f32;
    let cf = if bmax - bmin > target {
        target / (bmax - bmin)
    } else {
        1.0
    };
    let ld: Vec<f32> = log_l
        .par_iter()
        .zip(base.par_iter())
        .zip(p.lum.par_iter())
        .map(|((&i, &b), &l)| {
            if l > 0.0 {
                10f32.powf((b - bmax) * cf + (i - b))
            } else {
                0.0
            }
        })
        .collect();
    p.finish(&ld, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn bilateral_smooths_flat_regions_and_keeps_steps() {
        // A noisy step of 2 log units: either side is smoothed toward its own mean,
        // the step stays (range σ 0.4 ≪ 2).
        let (w, h) = (64, 32);
        let img: Vec<f32> = (0..w * h)
            .map(|i| {
                let x = i % w;
                let noise = 0.05 * ((i * 7919 % 13) as f32 / 6.0 - 1.0);
                if x < w / 2 {
                    noise
                } else {
                    2.0 + noise
                }
            })
            .collect();
        let b = bilateral(&img, w, h, 4.0, 0.4);
        let row = &b[16 * w..17 * w];
        assert!(row[..w / 2 - 4].iter().all(|v| v.abs() < 0.05), "{row:?}");
        assert!(
            row[w / 2 + 4..].iter().all(|v| (v - 2.0).abs() < 0.05),
            "{row:?}"
        );
        assert!(row[w / 2 + 1] - row[w / 2 - 2] > 1.8, "{row:?}");
        // Constant input: unchanged.
        assert_eq!(bilateral(&[0.7; 12], 4, 3, 2.0, 0.4), vec![0.7; 12]);
    }

    #[test]
    fn base_range_is_compressed_to_the_contrast() {
        // Two flat halves, 1 and 10^4 cd/m²: the base equals the picture, detail is 0,
        // so the output is exactly two levels 1 and 1/5 (contrast 5).
        let (w, h) = (40, 20);
        let lum: Vec<f32> = (0..w * h)
            .map(|i| if i % w < w / 2 { 1.0 } else { 1e4 })
            .collect();
        let img = grey(w as u32, h as u32, &lum);
        let out = durand(&img, &DurandOptions::default(), &linear_display()).unwrap();
        let d = out.data();
        let (dark, bright) = (d[3 * (10 * w + 2)], d[3 * (10 * w + w - 3)]);
        assert!((bright - 1.0).abs() < 1e-3, "{bright}");
        assert!((dark - 0.2).abs() < 1e-3, "{dark}");
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            assert_displayable(
                &durand(&img, &DurandOptions::default(), &linear_display()).unwrap(),
            );
        }
        assert_displayable(
            &durand(
                &hdr_scene(50, 30),
                &DurandOptions::default(),
                &linear_display(),
            )
            .unwrap(),
        );
    }
}
