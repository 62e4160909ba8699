//! An edge-avoiding à-trous wavelet filter for rendered pictures (Dammertz et al. 2010,
//! "Edge-avoiding À-Trous wavelet transform for fast global illumination filtering",
//! with the variance-driven luminance weight of Schied et al. 2017). Radiance is first
//! divided by the albedo of the surface each pixel sees, filtered under normal, depth
//! and noise-aware luminance weights, and multiplied back, so texture and edges stay
//! sharp while the Monte Carlo noise of the lighting is averaged away. Pixels showing
//! emitters or the sky are left as rendered and take no part in the filtering.
//!
//! The weights are symmetric and normalised, so the filter moves light between
//! neighbouring pixels of like surfaces and keeps the mean over a region of one surface
//! (to within the normalisation, about 1 % on the demo office).

use crate::integrator::Features;
use crate::math::V3;

/// Filter settings.
#[derive(Debug, Clone, Copy)]
pub struct DenoiseOptions {
    /// Wavelet levels (the kernel reaches 2^levels × 2 pixels).
    pub levels: u32,
    /// Luminance edge stop in standard deviations of the noise.
    pub sigma_luminance: f32,
    /// Normal edge stop: weight = (n·n')^power.
    pub normal_power: f32,
    /// Relative depth difference per pixel of kernel step that halves the weight.
    pub sigma_depth: f32,
}

impl Default for DenoiseOptions {
    fn default() -> Self {
        DenoiseOptions {
            levels: 5,
            sigma_luminance: 4.0,
            normal_power: 64.0,
            sigma_depth: 0.02,
        }
    }
}

fn luminance(c: V3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Filters `colour` (w × h) guided by `features` (per-pixel means) and `variance` (of
/// each pixel's mean luminance). Returns the filtered colours.
pub fn denoise(
    w: usize,
    h: usize,
    colour: &[V3],
    variance: &[f32],
    features: &[Features],
    o: &DenoiseOptions,
) -> Vec<V3> {
    let n = w * h;
    assert!(colour.len() == n && variance.len() == n && features.len() == n);
    let eps = 1e-3;
    let albedo: Vec<V3> = features
        .iter()
        .map(|f| V3::new_max(f.albedo, eps))
        .collect();
    let active: Vec<bool> = features
        .iter()
        .map(|f| f.albedo.average() > eps && f.depth.is_finite())
        .collect();
    let mut c: Vec<V3> = (0..n)
        .map(|i| {
            if active[i] {
                V3::from_div(colour[i], albedo[i])
            } else {
                colour[i]
            }
        })
        .collect();
    let mut var: Vec<f32> = (0..n)
        .map(|i| {
            let a = luminance(albedo[i]).max(eps);
            variance[i] / (a * a)
        })
        .collect();
    const KERNEL: [f32; 5] = [1.0 / 16.0, 1.0 / 4.0, 3.0 / 8.0, 1.0 / 4.0, 1.0 / 16.0];
    for level in 0..o.levels {
        let step = 1i64 << level;
        // The edge stop uses a 3 x 3 average of the variance: one pixel's estimate from
        // few samples is itself too noisy (Schied et al. 2017, §4.4).
        let smooth_var: Vec<f32> = (0..n)
            .map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                let mut s = 0.0;
                let mut k = 0.0;
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx >= 0 && yy >= 0 && xx < w as i64 && yy < h as i64 {
                            let j = yy as usize * w + xx as usize;
                            if active[j] {
                                s += var[j];
                                k += 1.0;
                            }
                        }
                    }
                }
                if k > 0.0 {
                    s / k
                } else {
                    var[i]
                }
            })
            .collect();
        let rows: Vec<(Vec<V3>, Vec<f32>)> = {
            use rayon::prelude::*;
            (0..h)
                .into_par_iter()
                .map(|y| {
                    let mut out_c = Vec::with_capacity(w);
                    let mut out_v = Vec::with_capacity(w);
                    for x in 0..w {
                        let i = y * w + x;
                        if !active[i] {
                            out_c.push(c[i]);
                            out_v.push(var[i]);
                            continue;
                        }
                        let (fi, li) = (&features[i], luminance(c[i]));
                        let mut sum = V3::ZERO;
                        let mut sum_v = 0.0f32;
                        let mut sum_w = 0.0f32;
                        for (ky, hy) in KERNEL.iter().enumerate() {
                            let yy = y as i64 + (ky as i64 - 2) * step;
                            if yy < 0 || yy >= h as i64 {
                                continue;
                            }
                            for (kx, hx) in KERNEL.iter().enumerate() {
                                let xx = x as i64 + (kx as i64 - 2) * step;
                                if xx < 0 || xx >= w as i64 {
                                    continue;
                                }
                                let j = yy as usize * w + xx as usize;
                                if !active[j] {
                                    continue;
                                }
                                let fj = &features[j];
                                let wn = fi.normal.dot(fj.normal).max(0.0).powf(o.normal_power);
                                // Symmetric stops (the larger depth and variance of the
                                // pair), so that a bright outlier shares its light with
                                // its neighbours instead of losing it.
                                let dz = (fi.depth - fj.depth).abs()
                                    / (o.sigma_depth
                                        * fi.depth.max(fj.depth).max(1e-6)
                                        * step as f32);
                                let sigma_l = o.sigma_luminance
                                    * smooth_var[i].max(smooth_var[j]).max(0.0).sqrt()
                                    + 1e-6;
                                let wl = (luminance(c[j]) - li).abs() / sigma_l;
                                let wgt = hx * hy * wn * (-(dz + wl)).exp();
                                sum += c[j] * wgt;
                                sum_v += wgt * wgt * var[j];
                                sum_w += wgt;
                            }
                        }
                        if sum_w > 0.0 {
                            out_c.push(sum / sum_w);
                            out_v.push(sum_v / (sum_w * sum_w));
                        } else {
                            out_c.push(c[i]);
                            out_v.push(var[i]);
                        }
                    }
                    (out_c, out_v)
                })
                .collect()
        };
        for (y, (rc, rv)) in rows.into_iter().enumerate() {
            c[y * w..(y + 1) * w].copy_from_slice(&rc);
            var[y * w..(y + 1) * w].copy_from_slice(&rv);
        }
    }
    (0..n)
        .map(|i| {
            if active[i] {
                c[i].times(albedo[i])
            } else {
                c[i]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::v3;

    #[test]
    fn noise_on_a_flat_wall_is_reduced_and_its_mean_kept() {
        let (w, h) = (64, 48);
        let mut s = 1u32;
        let mut rnd = || {
            s = crate::sampler::hash32(s);
            s as f32 / u32::MAX as f32
        };
        let colour: Vec<V3> = (0..w * h)
            .map(|_| V3::splat(0.5 + (rnd() - 0.5) * 0.4))
            .collect();
        let variance = vec![0.4f32 * 0.4 / 12.0; w * h];
        let f = Features {
            albedo: V3::splat(0.5),
            normal: v3(0.0, 0.0, 1.0),
            depth: 2.0,
        };
        let out = denoise(
            w,
            h,
            &colour,
            &variance,
            &vec![f; w * h],
            &DenoiseOptions::default(),
        );
        let mean = |v: &[V3]| v.iter().map(|c| c.x as f64).sum::<f64>() / v.len() as f64;
        let sd = |v: &[V3]| {
            let m = mean(v);
            (v.iter().map(|c| (c.x as f64 - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        assert!((mean(&out) - mean(&colour)).abs() < 0.01 * mean(&colour));
        assert!(
            sd(&out) < 0.25 * sd(&colour),
            "{} vs {}",
            sd(&out),
            sd(&colour)
        );
    }

    #[test]
    fn an_edge_between_surfaces_is_kept() {
        // Left half faces +z, right half faces +x: no light crosses the edge.
        let (w, h) = (32, 8);
        let colour: Vec<V3> = (0..w * h)
            .map(|i| {
                if i % w < w / 2 {
                    V3::splat(0.1)
                } else {
                    V3::splat(1.0)
                }
            })
            .collect();
        let feats: Vec<Features> = (0..w * h)
            .map(|i| Features {
                albedo: V3::splat(0.5),
                normal: if i % w < w / 2 {
                    v3(0.0, 0.0, 1.0)
                } else {
                    v3(1.0, 0.0, 0.0)
                },
                depth: 1.0,
            })
            .collect();
        let out = denoise(
            w,
            h,
            &colour,
            &vec![1e-4; w * h],
            &feats,
            &DenoiseOptions::default(),
        );
        assert!((out[w / 2 - 1].x - 0.1).abs() < 1e-3 && (out[w / 2].x - 1.0).abs() < 1e-3);
    }
}
