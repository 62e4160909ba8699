//! The default response recovery ([`super::Method::Auto`]): per channel, the
//! Mitsunaga–Nayar polynomial ([`super::polynomial`]) and natural cubic splines with
//! 4 to 12 interior breakpoints ([`super::spline`]) compete by k-fold cross-validation
//! over the sample pixels (Stone, "Cross-validatory choice and assessment of statistical
//! predictions", J. Royal Statistical Society B 36, 1974).
//!
//! The samples are split into five folds (every fifth sample; the samples are taken in
//! turn from 64 irradiance strata, so every fold spans the range). Each candidate is
//! fitted to four folds and scored on the fifth by how well it predicts the held-out
//! pixels' codes: the pixel's irradiance `E` is merged from its codes through the
//! candidate (`E = Σ w t f(M) / Σ w t²`, the weights `w` the same for every candidate),
//! and each code is compared with the code the candidate predicts for that irradiance,
//! `f⁻¹(t E)`. The error is measured in code units, where the camera's noise lives, so
//! a curve gains nothing by flattening where samples are dense (which a criterion in
//! irradiance units would reward). The candidate with the lowest held-out RMS code
//! error is refitted to all samples and kept.

use rayon::prelude::*;

use super::spline::{self, Basis, Channel, SIZES};
use super::{
    mitsunaga_nayar, samples_max, Calibration, Curve, Method, MnOptions, Model, Response, Samples,
};
use crate::error::{PhotoError, Result};

/// Number of cross-validation folds.
pub const FOLDS: usize = 5;

/// Fewest samples per fold for cross-validation; with fewer, the polynomial is kept.
const MIN_PER_FOLD: usize = 20;

/// The default response recovery (see the module notes) on samples from
/// [`super::select_samples`]; `exposures` are the frames' nominal relative exposures,
/// refined as the polynomial fit refines them when `opts.iterate_ratios` is set.
pub fn auto(samples: &Samples, exposures: &[f64], opts: MnOptions) -> Result<Calibration> {
    cross_validated(samples, exposures, opts, true)
}

/// A monotone table of `f` for inverting it: `f⁻¹(v)` by bisection and interpolation.
struct Inverse {
    t: Vec<f64>,
}

impl Inverse {
    const N: usize = 4096;

    fn new(c: &Curve) -> Inverse {
        let mut prev = f64::MIN;
        Inverse {
            t: (0..=Self::N)
                .map(|i| {
                    prev = prev.max(c.eval(i as f64 / Self::N as f64));
                    prev
                })
                .collect(),
        }
    }

    /// The normalised code whose value is `v` (0 below the table, 1 above).
    fn code(&self, v: f64) -> f64 {
        let t = &self.t;
        if v <= t[0] {
            return 0.0;
        }
        if v >= t[Self::N] {
            return 1.0;
        }
        let i = t.partition_point(|&x| x < v).clamp(1, Self::N);
        let (a, b) = (t[i - 1], t[i]);
        let f = if b > a { (v - a) / (b - a) } else { 0.5 };
        (i as f64 - 1.0 + f) / Self::N as f64
    }
}

/// Held-out code error of `curve` on the samples `p` with `keep(p)`: the sum of squared
/// differences (in 8-bit code units) between each code and the code the curve predicts
/// from the pixel's merged irradiance, and its degrees of freedom. The merge weights
/// come from `prior`, the same for every candidate.
fn held_out(
    ch: &Channel<'_>,
    curve: &Curve,
    prior: &Curve,
    keep: impl Fn(usize) -> bool,
) -> (f64, usize) {
    let inv = Inverse::new(curve);
    let nf = ch.frames;
    let mut w = vec![0.0; nf];
    let (mut sum, mut dof) = (0.0, 0usize);
    for p in (0..ch.len()).filter(|&p| keep(p)) {
        ch.weights(p, prior, &mut w);
        let used = w.iter().filter(|&&x| x > 0.0).count();
        if used < 2 {
            continue;
        }
        let s = &ch.m[p * nf..(p + 1) * nf];
        let (mut num, mut den) = (0.0, 0.0);
        for q in 0..nf {
            let t = ch.exposures[q];
            num += w[q] * t * curve.eval(s[q]).max(0.0);
            den += w[q] * t * t;
        }
        let e = num / den;
        for q in (0..nf).filter(|&q| w[q] > 0.0) {
            let r = (s[q] - inv.code(ch.exposures[q] * e)) * 255.0;
            sum += r * r;
        }
        dof += used - 1;
    }
    (sum, dof)
}

/// One candidate for one channel: its curve on all samples and its held-out error.
struct Candidate {
    model: Model,
    curve: Curve,
    error: f64,
}

/// Cross-validated spline size for one channel: the full fit (two weight passes) and
/// the held-out error of fits to four folds with the first pass's weights.
fn spline_candidate(ch: &Channel<'_>, interior: usize, prior: &Curve) -> Option<Candidate> {
    let basis = Basis::logit(interior);
    let k = basis.len();
    let fold = |p: usize| p % FOLDS;
    let parts = spline::normal_matrices(ch, &basis, prior, FOLDS, fold);
    let total = spline::sum(&parts);
    let first = basis.curve(&spline::solve(&total, k)?);
    let y = spline::solve(&spline::normal_matrices(ch, &basis, &first, 1, |_| 0)[0], k)?;
    let curve = basis.curve(&y);
    if !super::is_monotone(&curve) {
        return None;
    }
    let (mut sum, mut dof) = (0.0, 0usize);
    for (f, part) in parts.iter().enumerate() {
        let train: Vec<f64> = total.iter().zip(part).map(|(a, b)| a - b).collect();
        let c = basis.curve(&spline::solve(&train, k)?);
        let (s, d) = held_out(ch, &c, prior, |p| fold(p) == f);
        sum += s;
        dof += d;
    }
    Some(Candidate {
        model: Model::Spline(k),
        curve,
        error: if dof > 0 {
            (sum / dof as f64).sqrt()
        } else {
            f64::INFINITY
        },
    })
}

/// Held-out error per channel of the polynomial refitted to four folds at a time (with
/// its own exposure refinement); infinite where a fold's fit fails.
fn polynomial_errors(
    samples: &Samples,
    norm: &[Vec<f64>; 3],
    exposures: &[f64],
    opts: MnOptions,
    priors: &[Curve; 3],
    step: f64,
) -> [f64; 3] {
    let nf = samples.frames;
    let per_fold: Vec<Option<[(f64, usize); 3]>> = (0..FOLDS)
        .into_par_iter()
        .map(|f| {
            let train: Vec<usize> = (0..samples.len()).filter(|p| p % FOLDS != f).collect();
            let cal = mitsunaga_nayar(&samples.subset(&train), exposures, opts).ok()?;
            Some([0, 1, 2].map(|c| {
                let ch = Channel {
                    m: &norm[c],
                    frames: nf,
                    exposures: &cal.exposures,
                    step,
                };
                held_out(&ch, &cal.response.curves[c], &priors[c], |p| p % FOLDS == f)
            }))
        })
        .collect();
    [0, 1, 2].map(|c| {
        let mut sum = 0.0;
        let mut dof = 0usize;
        for r in &per_fold {
            match r {
                Some(r) => {
                    sum += r[c].0;
                    dof += r[c].1;
                }
                None => return f64::INFINITY,
            }
        }
        if dof > 0 {
            (sum / dof as f64).sqrt()
        } else {
            f64::INFINITY
        }
    })
}

/// Cross-validated choice per channel among splines of every size in [`SIZES`] and, with
/// `with_polynomial`, the Mitsunaga–Nayar polynomial (see the module notes).
pub(crate) fn cross_validated(
    samples: &Samples,
    exposures: &[f64],
    opts: MnOptions,
    with_polynomial: bool,
) -> Result<Calibration> {
    let nf = samples.frames;
    let step = 1.0 / samples_max(samples);
    let norm = spline::normalised(samples);
    let mn = mitsunaga_nayar(samples, exposures, opts);
    let (exps, priors) = match &mn {
        Ok(c) => (c.exposures.clone(), c.response.curves.clone()),
        Err(_) => (exposures.to_vec(), [0, 1, 2].map(|_| spline::gamma_prior())),
    };
    let channels = [0, 1, 2].map(|c| Channel {
        m: &norm[c],
        frames: nf,
        exposures: &exps,
        step,
    });
    let method = if with_polynomial {
        Method::Auto
    } else {
        Method::Spline
    };
    let enough = samples.len() >= FOLDS * MIN_PER_FOLD;
    let mut chosen: Vec<Candidate> = Vec::with_capacity(3);
    if enough {
        let jobs: Vec<(usize, usize)> = (0..3)
            .flat_map(|c| SIZES.iter().map(move |&s| (c, s)))
            .collect();
        let splines: Vec<(usize, Option<Candidate>)> = jobs
            .par_iter()
            .map(|&(c, s)| (c, spline_candidate(&channels[c], s, &priors[c])))
            .collect();
        let poly = match (&mn, with_polynomial) {
            (Ok(_), true) => polynomial_errors(samples, &norm, exposures, opts, &priors, step),
            _ => [f64::INFINITY; 3],
        };
        let mut per_channel: [Vec<Candidate>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for (c, cand) in splines {
            per_channel[c].extend(cand);
        }
        if let Ok(cal) = &mn {
            for c in 0..3 {
                if poly[c].is_finite() {
                    per_channel[c].push(Candidate {
                        model: cal.models[c],
                        curve: cal.response.curves[c].clone(),
                        error: poly[c],
                    });
                }
            }
        }
        for (c, cands) in per_channel.into_iter().enumerate() {
            let best = cands
                .into_iter()
                .filter(|k| k.error.is_finite())
                .min_by(|a, b| a.error.total_cmp(&b.error))
                .ok_or_else(|| no_fit(c))?;
            chosen.push(best);
        }
    } else {
        // Too few samples to hold any out: the polynomial, or the smallest spline.
        for c in 0..3 {
            let cand = match &mn {
                Ok(cal) if with_polynomial => Some(Candidate {
                    model: cal.models[c],
                    curve: cal.response.curves[c].clone(),
                    error: cal.residual[c],
                }),
                _ => spline::fit(&channels[c], SIZES[0], &priors[c]).map(|curve| Candidate {
                    model: Model::Spline(SIZES[0] + 2),
                    curve,
                    error: 0.0,
                }),
            };
            chosen.push(cand.ok_or_else(|| no_fit(c))?);
        }
    }
    let [r, g, b]: [Candidate; 3] = chosen
        .try_into()
        .map_err(|_| PhotoError::Response("three channels expected".into()))?;
    Ok(Calibration {
        response: Response {
            curves: [r.curve, g.curve, b.curve],
            method,
        },
        exposures: exps,
        residual: [r.error, g.error, b.error],
        models: [r.model, g.model, b.model],
    })
}

fn no_fit(c: usize) -> PhotoError {
    PhotoError::Response(format!(
        "no monotone response fits channel {} (too few unclipped pixels in overlapping exposures)",
        ["R", "G", "B"][c]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_table_inverts() {
        let c = Curve::Table((0..=255).map(|i| (i as f64 / 255.0).powf(2.2)).collect());
        let inv = Inverse::new(&c);
        for m in [0.05, 0.3, 0.5, 0.9] {
            assert!((inv.code(c.eval(m)) - m).abs() < 1e-3, "{m}");
        }
        assert_eq!(inv.code(-1.0), 0.0);
        assert_eq!(inv.code(2.0), 1.0);
    }

    #[test]
    fn the_true_curve_predicts_held_out_codes_better_than_a_wrong_one() {
        // Noise-free codes of a gamma 2.2 camera, three exposures two stops apart.
        let exposures = [1.0, 4.0, 16.0];
        let mut m = Vec::new();
        for i in 0..300 {
            let e = 10f64.powf(-3.5 + 3.5 * i as f64 / 299.0);
            for t in exposures {
                m.push(((e * t).min(1.0).powf(1.0 / 2.2) * 255.0).round() / 255.0);
            }
        }
        let ch = Channel {
            m: &m,
            frames: 3,
            exposures: &exposures,
            step: 1.0 / 255.0,
        };
        let truth = Curve::Table((0..=255).map(|i| (i as f64 / 255.0).powf(2.2)).collect());
        let wrong = Curve::Table((0..=255).map(|i| (i as f64 / 255.0).powf(1.8)).collect());
        let err = |c: &Curve| {
            let (s, d) = held_out(&ch, c, &truth, |_| true);
            (s / d as f64).sqrt()
        };
        let (good, bad) = (err(&truth), err(&wrong));
        assert!(good < 0.5, "{good}");
        assert!(bad > 3.0 * good, "{good} vs {bad}");
    }
}
