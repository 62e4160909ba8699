//! Mitsunaga and Nayar, "Radiometric self calibration", CVPR 1999: `f` is a polynomial
//! `Σ cₙ Mⁿ` fitted to pairs of exposures `q, q+1` of the same pixels by minimising
//! `Σ (f(M_q) − R_q f(M_{q+1}))² / σ²` under `f(1) = 1`, with `σ²` the noise of the pair
//! under the current estimate ([`crate::noise`]), the exposure ratios `R_q` re-estimated
//! from the fit (`R_q = exp mean ln f(M_q)/f(M_{q+1})`) and the order chosen by the
//! weighted residual, as hdrgen and Photosphere do. The exponential ambiguity of the
//! iteration (`f^γ` fits as well as `f` with ratios `R^γ`) is removed by keeping the
//! bracket's total span as given.

use super::{
    fit_range, is_monotone, samples_max, Calibration, Curve, Method, Model, Response, Samples,
};
use crate::error::{PhotoError, Result};
use crate::linalg::NormalEquations;
use crate::noise;

/// Options of [`mitsunaga_nayar`].
#[derive(Debug, Clone, Copy)]
pub struct MnOptions {
    /// Highest polynomial order tried.
    pub max_order: usize,
    /// Re-estimate the exposure ratios from the fit (needed when the exposures are only
    /// assumed; with trusted Exif or list times they are refined only slightly).
    pub iterate_ratios: bool,
}

impl Default for MnOptions {
    fn default() -> Self {
        MnOptions {
            max_order: 8,
            iterate_ratios: true,
        }
    }
}

/// Variance of the pair residual `f(a) − R f(b)` under the current estimate `prev`
/// ([`crate::noise`]: photon noise, read noise and quantisation through the slope), so
/// noisy dark codes do not dominate the fit.
fn pair_variance(prev: &Curve, a: f64, b: f64, r: f64, step: f64) -> f64 {
    noise::variance(prev.eval(a), prev.slope(a), step)
        + r * r * noise::variance(prev.eval(b), prev.slope(b), step)
}

/// Mitsunaga–Nayar 1999 fit of one channel with fixed ratios `r[q] = e_q / e_{q+1}`;
/// `prev` is the current estimate, used for the residuals' variances. Returns the
/// coefficients and the RMS normalised residual.
fn mn_fit(
    m: &[f64],
    nf: usize,
    r: &[f64],
    order: usize,
    prev: &Curve,
    step: f64,
) -> Option<(Vec<f64>, f64)> {
    let n = order; // unknowns c_0..c_{N-1}; c_N = 1 - Σ.
    let mut ne = NormalEquations::new(n);
    let mut row = vec![0.0; n];
    let mut pa = vec![0.0; order + 1];
    let mut pb = vec![0.0; order + 1];
    let mut count = 0usize;
    let mut weights = Vec::new();
    for s in m.chunks_exact(nf) {
        for q in 0..nf - 1 {
            let (a, b) = (s[q], s[q + 1]);
            if !(fit_range(a) && fit_range(b)) {
                continue;
            }
            let (mut xa, mut xb) = (1.0, 1.0);
            for k in 0..=order {
                pa[k] = xa;
                pb[k] = xb;
                xa *= a;
                xb *= b;
            }
            let dn = pa[order] - r[q] * pb[order];
            for k in 0..n {
                row[k] = (pa[k] - r[q] * pb[k]) - dn;
            }
            let w = 1.0 / pair_variance(prev, a, b, r[q], step);
            weights.push(w);
            ne.add_dense(&row, -dn, w);
            count += 1;
        }
    }
    if count < order + 2 {
        return None;
    }
    let mut c = ne.solve()?;
    let last = 1.0 - c.iter().sum::<f64>();
    c.push(last);
    let curve = Curve::Polynomial(c.clone());
    let mut se = 0.0;
    let mut k = 0;
    for s in m.chunks_exact(nf) {
        for q in 0..nf - 1 {
            let (a, b) = (s[q], s[q + 1]);
            if fit_range(a) && fit_range(b) {
                let e = curve.eval(a) - r[q] * curve.eval(b);
                se += e * e * weights[k];
                k += 1;
            }
        }
    }
    Some((c, (se / count as f64).sqrt()))
}

/// Mitsunaga–Nayar 1999 polynomial self-calibration (see the module notes) on samples
/// from [`super::select_samples`]; `exposures` are the frames' nominal relative exposures.
pub fn mitsunaga_nayar(
    samples: &Samples,
    exposures: &[f64],
    opts: MnOptions,
) -> Result<Calibration> {
    let nf = samples.frames;
    let max = samples_max(samples);
    let norm: [Vec<f64>; 3] = samples
        .codes
        .clone()
        .map(|c| c.iter().map(|&v| v as f64 / max).collect());
    let nominal: Vec<f64> = exposures.windows(2).map(|w| w[0] / w[1]).collect();
    let mut ratios = nominal.clone();
    let guess = Curve::Table((0..=255).map(|i| (i as f64 / 255.0).powf(2.2)).collect());
    let step = 1.0 / max;
    // Order per channel with the nominal ratios, two passes for relative weights.
    let mut orders = [0usize; 3];
    let mut curves: [Curve; 3] = [guess.clone(), guess.clone(), guess.clone()];
    let mut residual = [0.0; 3];
    for ch in 0..3 {
        let mut best: Option<(f64, usize, Vec<f64>, f64)> = None;
        for order in 1..=opts.max_order {
            let Some((c0, _)) = mn_fit(&norm[ch], nf, &ratios, order, &guess, step) else {
                continue;
            };
            let Some((c, e)) = mn_fit(&norm[ch], nf, &ratios, order, &Curve::Polynomial(c0), step)
            else {
                continue;
            };
            if !is_monotone(&Curve::Polynomial(c.clone())) {
                continue;
            }
            let score = e * (1.0 + 0.03 * order as f64);
            if best.as_ref().is_none_or(|b| score < b.0) {
                best = Some((score, order, c, e));
            }
        }
        let (_, order, c, e) = best.ok_or_else(|| {
            PhotoError::Response(format!(
                "no monotone polynomial fits channel {} (too few unclipped pixels in overlapping exposures)",
                ["R", "G", "B"][ch]
            ))
        })?;
        orders[ch] = order;
        curves[ch] = Curve::Polynomial(c);
        residual[ch] = e;
    }
    if opts.iterate_ratios && nf > 1 {
        for _ in 0..30 {
            // Ratios from all channels: R_q = mean f(M_q) / f(M_{q+1}).
            let mut new = vec![0.0; nf - 1];
            for (q, r) in new.iter_mut().enumerate() {
                let (mut sum, mut n) = (0.0, 0usize);
                for ch in 0..3 {
                    for s in norm[ch].chunks_exact(nf) {
                        let (a, b) = (s[q], s[q + 1]);
                        if fit_range(a) && fit_range(b) && a > 0.05 {
                            let (fa, fb) = (curves[ch].eval(a), curves[ch].eval(b));
                            if fa > 0.0 && fb > 0.0 {
                                sum += (fa / fb).ln();
                                n += 1;
                            }
                        }
                    }
                }
                *r = if n > 0 {
                    (sum / n as f64).exp()
                } else {
                    ratios[q]
                };
            }
            let change = new
                .iter()
                .zip(&ratios)
                .map(|(a, b)| (a / b).ln().abs())
                .fold(0.0, f64::max);
            ratios = new;
            for ch in 0..3 {
                if let Some((c, e)) = mn_fit(&norm[ch], nf, &ratios, orders[ch], &curves[ch], step)
                {
                    if is_monotone(&Curve::Polynomial(c.clone())) {
                        curves[ch] = Curve::Polynomial(c);
                        residual[ch] = e;
                    }
                }
            }
            if change < 1e-5 {
                break;
            }
        }
        // Remove the exponential ambiguity (f^γ with R^γ fits as well): keep the span
        // of the bracket, Σ ln R, as given (individual ratios stay refined) and map the
        // curves and ratios back by 1/γ.
        let span = |r: &[f64]| r.iter().map(|v| v.ln()).sum::<f64>();
        let gamma = span(&ratios) / span(&nominal);
        if gamma.is_finite() && (gamma - 1.0).abs() > 1e-6 && gamma > 0.2 {
            for c in curves.iter_mut() {
                let table: Vec<f64> = (0..=255)
                    .map(|i| c.eval(i as f64 / 255.0).max(0.0).powf(1.0 / gamma))
                    .collect();
                *c = Curve::Polynomial(Curve::Table(table).to_polynomial());
            }
            ratios.iter_mut().for_each(|r| *r = r.powf(1.0 / gamma));
        }
    }
    Ok(Calibration {
        response: Response {
            curves,
            method: Method::MitsunagaNayar,
        },
        exposures: exposures_from_ratios(exposures, &ratios),
        residual,
        models: orders.map(Model::Polynomial),
    })
}

/// Exposures with the given successive ratios and the nominal geometric mean.
fn exposures_from_ratios(nominal: &[f64], ratios: &[f64]) -> Vec<f64> {
    let mut e = vec![1.0];
    for r in ratios {
        let last = *e.last().unwrap_or(&1.0);
        e.push(last / r);
    }
    let g_nominal: f64 = nominal.iter().map(|v| v.ln()).sum::<f64>() / nominal.len() as f64;
    let g: f64 = e.iter().map(|v| v.ln()).sum::<f64>() / e.len() as f64;
    let k = (g_nominal - g).exp();
    e.iter().map(|v| v * k).collect()
}
