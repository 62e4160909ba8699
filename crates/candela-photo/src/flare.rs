//! Lens flare removal, the optional last step of the seed's HDR photography pipeline
//! (shown before/after in the Photosphere slides): the camera's point-spread function is
//! estimated from the brightest pixels and the light it scatters is subtracted.
//!
//! Model (after Ward's Photosphere and the glare measurements of Talvala, Adams, Horowitz
//! and Levoy, "Veiling glare in high dynamic range imaging", SIGGRAPH 2007): the recorded
//! image is the true one plus `S(x) = k Σ_s L_s A_s / max(r, r₀)^p`, where the sum runs
//! over source pixels `s` (those above `source_factor` × the median luminance) at distance
//! `r`, `L_s A_s` their luminance times area. The true image is non-negative, so for
//! each exponent `p` the largest admissible `k` is a low percentile of `L(x) / S₁(x)` over
//! non-source pixels (`S₁` the scatter for `k = 1`); the `p` whose scatter explains the
//! most light under that bound is taken. The scatter is computed on a coarse grid (cells
//! of `cell` pixels), interpolated bilinearly and subtracted from every channel in
//! proportion, never below `floor` × the original value.

use candela_image::{Channels, Image};
use rayon::prelude::*;

use crate::error::{PhotoError, Result};

/// Options of [`deflare`].
#[derive(Debug, Clone, Copy)]
pub struct FlareOptions {
    /// Source pixels: luminance above this factor times the median.
    pub source_factor: f64,
    /// Percentile (0..1) of L/S₁ taken as the PSF scale.
    pub percentile: f64,
    /// Smallest kept fraction of a pixel's value.
    pub floor: f64,
    /// Coarse grid cell size, pixels (0: about 1/96 of the larger side).
    pub cell: usize,
    /// Fall-off exponents tried; the one explaining most light under the bound wins.
    pub exponents: &'static [f64],
}

impl Default for FlareOptions {
    fn default() -> Self {
        FlareOptions {
            source_factor: 20.0,
            percentile: 0.002,
            floor: 0.25,
            cell: 0,
            exponents: &[2.0],
        }
    }
}

/// The estimated point-spread function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Psf {
    /// Scale k (fraction of a source's light per pixel at 1 pixel distance).
    pub k: f64,
    /// Fall-off exponent p.
    pub p: f64,
    /// Share of the image's light removed.
    pub removed: f64,
}

/// Estimate the PSF and subtract the scattered light from `img` (linear RGB or Y).
/// Returns the PSF; an image without sources is left as it is (k = 0).
pub fn deflare(img: &mut Image, opts: &FlareOptions) -> Result<Psf> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let lum = img.luminance_values()?;
    let cell = if opts.cell > 0 {
        opts.cell
    } else {
        (w.max(h) / 96).max(1)
    };
    let (gw, gh) = (w.div_ceil(cell), h.div_ceil(cell));
    // Coarse mean luminance per cell.
    let mut grid = vec![0f64; gw * gh];
    for y in 0..h {
        for x in 0..w {
            grid[(y / cell) * gw + x / cell] += lum[y * w + x].max(0.0);
        }
    }
    for gy in 0..gh {
        for gx in 0..gw {
            let cw = (w - gx * cell).min(cell);
            let ch = (h - gy * cell).min(cell);
            grid[gy * gw + gx] /= (cw * ch) as f64;
        }
    }
    let mut sorted: Vec<f64> = lum.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return Err(PhotoError::Argument("image has no finite pixels".into()));
    }
    let mid = sorted.len() / 2;
    let (_, median, _) = sorted.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let threshold = (*median).max(1e-12) * opts.source_factor;
    // Sources: cells whose mean is above the threshold (their light, in pixel units).
    let sources: Vec<(f64, f64, f64)> = (0..gw * gh)
        .filter(|&i| grid[i] > threshold)
        .map(|i| {
            let (gx, gy) = (i % gw, i / gw);
            let area = ((w - gx * cell).min(cell) * (h - gy * cell).min(cell)) as f64;
            (
                ((gx as f64) + 0.5) * cell as f64,
                ((gy as f64) + 0.5) * cell as f64,
                grid[i] * area,
            )
        })
        .collect();
    if sources.is_empty() {
        return Ok(Psf {
            k: 0.0,
            p: 0.0,
            removed: 0.0,
        });
    }
    let r0 = cell as f64;
    let total: f64 = grid.iter().sum::<f64>() * (cell * cell) as f64;
    let mut best: Option<(f64, Psf, Vec<f64>)> = None;
    for &p in opts.exponents {
        let s1: Vec<f64> = (0..gw * gh)
            .into_par_iter()
            .map(|i| {
                let (x, y) = (
                    ((i % gw) as f64 + 0.5) * cell as f64,
                    ((i / gw) as f64 + 0.5) * cell as f64,
                );
                sources
                    .iter()
                    .map(|&(sx, sy, l)| {
                        let r = ((x - sx).powi(2) + (y - sy).powi(2)).sqrt().max(r0);
                        l / r.powf(p)
                    })
                    .sum()
            })
            .collect();
        let mut ratios: Vec<f64> = (0..gw * gh)
            .filter(|&i| grid[i] <= threshold && s1[i] > 0.0)
            .map(|i| grid[i] / s1[i])
            .collect();
        if ratios.is_empty() {
            continue;
        }
        let rank = ((ratios.len() as f64 * opts.percentile) as usize).min(ratios.len() - 1);
        let (_, k, _) = ratios.select_nth_unstable_by(rank, |a, b| a.total_cmp(b));
        let k = *k;
        let explained: f64 = (0..gw * gh)
            .filter(|&i| grid[i] <= threshold)
            .map(|i| (k * s1[i]).min(grid[i]))
            .sum::<f64>()
            * (cell * cell) as f64;
        let psf = Psf {
            k,
            p,
            removed: explained / total.max(1e-30),
        };
        if best.as_ref().is_none_or(|b| explained > b.0) {
            best = Some((explained, psf, s1));
        }
    }
    let Some((_, psf, s1)) = best else {
        return Ok(Psf {
            k: 0.0,
            p: 0.0,
            removed: 0.0,
        });
    };
    // Subtract k·S₁ (bilinear from cell centres), channels in proportion to luminance.
    let c = img.channels().count();
    let colour = if img.channels() == Channels::Y { 1 } else { 3 };
    let floor = opts.floor;
    let k = psf.k;
    let data = img.data_mut();
    data.par_chunks_mut(w * c).enumerate().for_each(|(y, row)| {
        let fy = ((y as f64 + 0.5) / cell as f64 - 0.5).clamp(0.0, (gh - 1) as f64);
        let y0 = fy.floor() as usize;
        let y1 = (y0 + 1).min(gh - 1);
        let ty = fy - y0 as f64;
        for x in 0..w {
            let fx = ((x as f64 + 0.5) / cell as f64 - 0.5).clamp(0.0, (gw - 1) as f64);
            let x0 = fx.floor() as usize;
            let x1 = (x0 + 1).min(gw - 1);
            let tx = fx - x0 as f64;
            let s = s1[y0 * gw + x0] * (1.0 - tx) * (1.0 - ty)
                + s1[y0 * gw + x1] * tx * (1.0 - ty)
                + s1[y1 * gw + x0] * (1.0 - tx) * ty
                + s1[y1 * gw + x1] * tx * ty;
            let l = lum[y * w + x];
            if l <= 0.0 || !l.is_finite() || l > threshold {
                continue;
            }
            let keep = ((l - k * s) / l).max(floor);
            for v in &mut row[x * c..x * c + colour] {
                *v *= keep as f32;
            }
        }
    });
    Ok(psf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scattered_light_around_a_source_is_removed() {
        let (w, h) = (192usize, 192usize);
        let truth: Vec<f64> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let d = (x as f64 - 40.0).hypot(y as f64 - 40.0);
                if d < 4.0 {
                    5000.0
                } else {
                    0.05 + 0.05 * (x as f64 / w as f64)
                }
            })
            .collect();
        // Flare: k / r² from the source.
        let src: f64 = truth.iter().filter(|v| **v > 100.0).sum();
        let data: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = (i % w, i / w);
                let r = (x as f64 - 40.0).hypot(y as f64 - 40.0).max(2.0);
                let v = truth[i] + 2e-4 * src / (r * r);
                [v as f32; 3]
            })
            .collect();
        let mut img = Image::from_data(w as u32, h as u32, Channels::Rgb, data).unwrap();
        let before: f64 = err(&img, &truth);
        let psf = deflare(&mut img, &FlareOptions::default()).unwrap();
        let after = err(&img, &truth);
        assert!(psf.k > 0.0);
        assert!(
            after < before * 0.5,
            "log error before {before}, after {after}"
        );
    }

    fn err(img: &Image, truth: &[f64]) -> f64 {
        let y = img.luminance_values().unwrap();
        let v: Vec<f64> = y
            .iter()
            .zip(truth)
            .filter(|(_, t)| **t < 100.0)
            .map(|(a, t)| (a.max(1e-9) / t).ln().powi(2))
            .collect();
        (v.iter().sum::<f64>() / v.len() as f64).sqrt()
    }
}
