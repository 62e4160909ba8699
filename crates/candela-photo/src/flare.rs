//! Lens flare removal, the optional last step of the seed's HDR photography pipeline
//! (shown before/after in the Photosphere slides): the camera's point-spread function is
//! estimated from the brightest pixels and the light it scatters is subtracted.
//!
//! Model (after Ward's Photosphere and the glare measurements of Talvala, Adams, Horowitz
//! and Levoy, "Veiling glare in high dynamic range imaging", SIGGRAPH 2007): the recorded
//! image is the true one plus `S(x) = k Σ_s L_s A_s / max(r, r₀)^p`, where the sum runs
//! over source pixels `s` (those above `source_factor` × the median luminance) at distance
//! `r`, `L_s A_s` their luminance times area.
//!
//! The exponent `p` is fitted (within [1, 4] by default; [`Exponent`]): where scatter
//! dominates, the darkest pixels at a given scatter level are scatter plus the darkest
//! true values, so the lower envelope of the luminance, taken over cells binned by
//! `ln S₁` (`S₁` the scatter for `k = 1`), follows `c + k S₁` for the right `p` and
//! bends away from it for a wrong one. For each `p` the envelope (each bin's 5th
//! percentile) is fitted by `c + k S₁` with `c, k ≥ 0` in relative least squares, bins
//! far above the fit (lit by the scene rather than by scatter) weighted down; the `p`
//! with the smallest misfit wins (quarter steps, then a golden-section search around the
//! best). An exponent counts only where its scatter makes up most of the envelope in at
//! least three bins; when none does, or the best misfit is above 15 % (the scatter is
//! too faint against the scene to show its fall-off), `p = 2`. The true image is
//! non-negative, so the PSF scale `k` is then the largest admissible one: a low
//! percentile of `L(x) / S₁(x)` over non-source cells. The scatter is computed on a
//! coarse grid (cells of `cell` pixels), interpolated bilinearly and subtracted from
//! every channel in proportion, never below `floor` × the original value.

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
    /// The fall-off exponent: fitted to the image's lower envelope, or fixed.
    pub exponent: Exponent,
}

/// How [`deflare`] chooses the PSF's fall-off exponent `p`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exponent {
    /// Use this exponent.
    Fixed(f64),
    /// Fit it within `[min, max]` (see the module notes).
    Fit {
        /// Smallest exponent tried.
        min: f64,
        /// Largest exponent tried.
        max: f64,
    },
}

impl Default for FlareOptions {
    fn default() -> Self {
        FlareOptions {
            source_factor: 20.0,
            percentile: 0.002,
            floor: 0.25,
            cell: 0,
            exponent: Exponent::Fit { min: 1.0, max: 4.0 },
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
    /// Whether `p` was fitted to the image (false: fixed by the options, or the common
    /// 1/r² because the image does not show the fall-off).
    pub fitted: bool,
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
            fitted: false,
        });
    }
    let r0 = cell as f64;
    let total: f64 = grid.iter().sum::<f64>() * (cell * cell) as f64;
    // Scatter for exponent p with k = 1, the bound on k, the light it explains, and how
    // well `c + k S₁` follows the lower envelope of the image (the fit's score).
    let evaluate = |p: f64| -> Option<Evaluation> {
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
        let cells: Vec<usize> = (0..gw * gh)
            .filter(|&i| grid[i] <= threshold && s1[i] > 0.0)
            .collect();
        let mut ratios: Vec<f64> = cells.iter().map(|&i| grid[i] / s1[i]).collect();
        if ratios.is_empty() {
            return None;
        }
        let rank = ((ratios.len() as f64 * opts.percentile) as usize).min(ratios.len() - 1);
        let (_, k, _) = ratios.select_nth_unstable_by(rank, |a, b| a.total_cmp(b));
        let k = *k;
        let explained: f64 =
            cells.iter().map(|&i| (k * s1[i]).min(grid[i])).sum::<f64>() * (cell * cell) as f64;
        let score = envelope_misfit(&cells, &grid, &s1);
        Some(Evaluation {
            score,
            psf: Psf {
                k,
                p,
                removed: explained / total.max(1e-30),
                fitted: false,
            },
            s1,
        })
    };
    let better = |a: &Option<Evaluation>, b: &Option<Evaluation>| match (a, b) {
        (Some(a), Some(b)) => a.score < b.score,
        (Some(_), None) => true,
        _ => false,
    };
    let best = match opts.exponent {
        Exponent::Fixed(p) => evaluate(p),
        Exponent::Fit { min, max } => {
            // Quarter steps, then golden-section search between the neighbours of the
            // best one.
            let steps = ((max - min) / 0.25).ceil().max(1.0) as usize;
            let grid_p: Vec<f64> = (0..=steps)
                .map(|i| (min + 0.25 * i as f64).min(max))
                .collect();
            let mut best: Option<Evaluation> = None;
            let mut at = 0;
            for (i, &p) in grid_p.iter().enumerate() {
                let e = evaluate(p);
                if better(&e, &best) {
                    best = e;
                    at = i;
                }
            }
            let (mut a, mut b) = (
                grid_p[at.saturating_sub(1)],
                grid_p[(at + 1).min(grid_p.len() - 1)],
            );
            let g = (5f64.sqrt() - 1.0) / 2.0;
            let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
            let (mut ec, mut ed) = (evaluate(c), evaluate(d));
            while b - a > 0.01 {
                if better(&ec, &ed) {
                    b = d;
                    d = c;
                    ed = ec;
                    c = b - g * (b - a);
                    ec = evaluate(c);
                } else {
                    a = c;
                    c = d;
                    ec = ed;
                    d = a + g * (b - a);
                    ed = evaluate(d);
                }
            }
            for e in [ec, ed] {
                if better(&e, &best) {
                    best = e;
                }
            }
            // No exponent makes the envelope look like scatter over a floor: the common
            // 1/r².
            match best {
                Some(mut e) if e.score <= MAX_MISFIT => {
                    e.psf.fitted = true;
                    Some(e)
                }
                _ => evaluate(2.0_f64.clamp(min, max)),
            }
        }
    };
    let Some(Evaluation { psf, s1, .. }) = best else {
        return Ok(Psf {
            k: 0.0,
            p: 0.0,
            removed: 0.0,
            fitted: false,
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

/// One exponent's scatter and fit.
struct Evaluation {
    /// Misfit of the lower envelope ([`envelope_misfit`]); lower is better.
    score: f64,
    psf: Psf,
    /// Scatter per cell for k = 1.
    s1: Vec<f64>,
}

/// Largest relative RMS misfit of the envelope fit that identifies the exponent.
const MAX_MISFIT: f64 = 0.15;

/// Bins of `ln S₁` for the envelope fit, and the fewest cells a bin needs.
const ENVELOPE_BINS: usize = 16;
const ENVELOPE_MIN_CELLS: usize = 5;

/// How badly `c + k S₁` (c, k ≥ 0) follows the lower envelope of the cells' luminance
/// (see the module notes): the cells are binned by `ln S₁`, each bin's envelope is the
/// 5th percentile of its luminance, and the fit is least squares in relative terms,
/// with bins far above the model (lit by the scene, not by scatter) weighted down. The
/// weighted RMS relative misfit; infinite unless at least three well-fitted bins are
/// mostly scatter (`k S₁ ≥ c`).
fn envelope_misfit(cells: &[usize], lum: &[f64], s1: &[f64]) -> f64 {
    let (lo, hi) = cells.iter().fold((f64::MAX, f64::MIN), |(l, h), &i| {
        let v = s1[i].ln();
        (l.min(v), h.max(v))
    });
    if hi <= lo || !(hi.is_finite() && lo.is_finite()) {
        return f64::INFINITY;
    }
    let mut bins: Vec<Vec<(f64, f64)>> = vec![Vec::new(); ENVELOPE_BINS];
    for &i in cells {
        let b = ((s1[i].ln() - lo) / (hi - lo) * ENVELOPE_BINS as f64) as usize;
        bins[b.min(ENVELOPE_BINS - 1)].push((lum[i], s1[i]));
    }
    let pts: Vec<(f64, f64)> = bins
        .into_iter()
        .filter(|b| b.len() >= ENVELOPE_MIN_CELLS)
        .map(|mut b| {
            let q = b.len() / 20;
            b.select_nth_unstable_by(q, |x, y| x.0.total_cmp(&y.0));
            let e = b[q].0;
            let mid = b.len() / 2;
            b.select_nth_unstable_by(mid, |x, y| x.1.total_cmp(&y.1));
            (e, b[mid].1)
        })
        .filter(|&(e, _)| e > 0.0)
        .collect();
    if pts.len() < 3 {
        return f64::INFINITY;
    }
    let mut w = vec![1.0; pts.len()];
    let mut model = vec![0.0; pts.len()];
    let (mut c, mut k) = (0.0, 0.0);
    for _ in 0..8 {
        (c, k) = nonnegative_line(&pts, &w);
        for (j, &(e, s)) in pts.iter().enumerate() {
            model[j] = c + k * s;
            w[j] = if e <= 1.3 * model[j] {
                1.0
            } else {
                (1.3 * model[j] / e).powi(2)
            };
        }
    }
    // The exponent shows only where scatter makes up most of the envelope: with fewer
    // than three such bins (scatter too faint, or too flat to tell from the floor) this
    // exponent explains nothing.
    let scattered = pts
        .iter()
        .zip(&w)
        .filter(|(&(_, s), &wt)| wt > 0.5 && k * s >= c)
        .count();
    if scattered < 3 {
        return f64::INFINITY;
    }
    let (mut num, mut den) = (0.0, 0.0);
    for (j, &(e, _)) in pts.iter().enumerate() {
        let r = (e - model[j]) / e;
        num += w[j] * r * r;
        den += w[j];
    }
    (num / den.max(1e-300)).sqrt()
}

/// Least squares `e ≈ c + k s` in relative terms (`Σ w ((e − c − k s)/e)²`) with
/// `c, k ≥ 0`.
fn nonnegative_line(pts: &[(f64, f64)], w: &[f64]) -> (f64, f64) {
    // Normal equations of the rows (1/e, s/e) = 1.
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&(e, s), &wt) in pts.iter().zip(w) {
        let (u, v) = (1.0 / e, s / e);
        a11 += wt * u * u;
        a12 += wt * u * v;
        a22 += wt * v * v;
        b1 += wt * u;
        b2 += wt * v;
    }
    let cost = |c: f64, k: f64| -> f64 {
        pts.iter()
            .zip(w)
            .map(|(&(e, s), &wt)| wt * ((e - c - k * s) / e).powi(2))
            .sum()
    };
    let det = a11 * a22 - a12 * a12;
    let mut options = vec![
        (if a11 > 0.0 { (b1 / a11).max(0.0) } else { 0.0 }, 0.0),
        (0.0, if a22 > 0.0 { (b2 / a22).max(0.0) } else { 0.0 }),
    ];
    if det.abs() > 1e-300 {
        let c = (b1 * a22 - b2 * a12) / det;
        let k = (a11 * b2 - a12 * b1) / det;
        if c >= 0.0 && k >= 0.0 {
            options.push((c, k));
        }
    }
    options
        .into_iter()
        .min_by(|x, y| cost(x.0, x.1).total_cmp(&cost(y.0, y.1)))
        .unwrap_or((0.0, 0.0))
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

    /// A dark scene (a floor of 10⁻³ with brighter blocks and a bright right part) with
    /// one small source and scatter `k Φ / r^p0` from it.
    fn scene_with_flare(p0: f64, k0: f64) -> (Image, Vec<f64>) {
        let (w, h) = (384usize, 288usize);
        let (sx, sy) = (60.0, 50.0);
        let truth: Vec<f64> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                if (x - sx).hypot(y - sy) < 5.0 {
                    return 5000.0;
                }
                let block = ((x / 24.0) as u64 * 7 + (y / 24.0) as u64 * 13) % 10 < 3;
                let floor = if block { 5e-3 } else { 1e-3 };
                if x > 0.6 * w as f64 {
                    floor + 0.05
                } else {
                    floor
                }
            })
            .collect();
        let flux: f64 = truth.iter().filter(|v| **v > 100.0).sum();
        let data: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                let r = (x - sx).hypot(y - sy).max(3.0);
                [(truth[i] + k0 * flux / r.powf(p0)) as f32; 3]
            })
            .collect();
        (
            Image::from_data(w as u32, h as u32, Channels::Rgb, data).unwrap(),
            truth,
        )
    }

    #[test]
    fn the_psf_exponent_is_fitted() {
        for (p0, k0) in [(1.6, 2e-5), (2.0, 2e-5), (2.7, 2e-4)] {
            let (mut img, truth) = scene_with_flare(p0, k0);
            let before = err(&img, &truth);
            let psf = deflare(&mut img, &FlareOptions::default()).unwrap();
            let after = err(&img, &truth);
            assert!(
                (psf.p - p0).abs() < 0.15,
                "true exponent {p0}, fitted {}",
                psf.p
            );
            assert!(
                after < before * 0.6,
                "p {p0}: log error {before} -> {after}"
            );
            // The fitted exponent removes the flare better than the common 1/r², which
            // is used as given when fixed.
            let (mut fixed, _) = scene_with_flare(p0, k0);
            let opts = FlareOptions {
                exponent: Exponent::Fixed(2.0),
                ..Default::default()
            };
            assert_eq!(deflare(&mut fixed, &opts).unwrap().p, 2.0);
            if (p0 - 2.0f64).abs() > 0.5 {
                let with_fixed = err(&fixed, &truth);
                assert!(
                    after < with_fixed,
                    "p {p0}: fitted {after}, fixed 2: {with_fixed}"
                );
            }
        }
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
