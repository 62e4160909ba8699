//! The response as a natural cubic regression spline (de Boor, "A practical guide to
//! splines", 1978, ch. IV): `f` is the natural cubic spline through values `y_j` at
//! breakpoints `x_j`, with `f(0) = 0` and `f(1) = 1`, linear in the unknown values.
//! The breakpoints are spaced evenly in `logit M` between codes 3/255 and 240/255, so
//! they are dense at the toe and the shoulder, where film-like and sRGB curves bend
//! fastest and a polynomial in `M` is weakest.
//!
//! The fit is the maximum-likelihood criterion of Robertson, Borman and Stevenson
//! (J. Electronic Imaging 2003) with the sample irradiances eliminated: for a pixel seen
//! at codes `M_q` in exposures `t_q` with weights `w_q = 1/σ²` ([`crate::noise`]),
//! the irradiance that minimises `Σ w_q (f(M_q) − t_q E)²` is the merge's
//! `E = Σ w t f / Σ w t²`, so the criterion left for `f` is the quadratic form
//! `Σ w f² − (Σ w t f)² / Σ w t²`, summed over pixels. With `f` linear in `y` that is a
//! small least-squares problem (one unknown per breakpoint), solved twice: weights first
//! from a prior estimate, then from the first solution. Because the spline has few
//! breakpoints it cannot follow the periodic deformations `f · p(log_R f)` that equal
//! exposure ratios `R` leave undetermined (Grossberg and Nayar, "Determining the camera
//! response from images: what is knowable?", PAMI 2003).
//!
//! The number of breakpoints is chosen by cross-validation ([`super::select`]).

use super::{is_monotone, samples_max, select, Calibration, Curve, MnOptions, Samples};
use crate::error::Result;
use crate::linalg::solve_spd;
use crate::noise;

/// Interior breakpoint counts the cross-validation chooses from.
pub const SIZES: [usize; 5] = [4, 6, 8, 10, 12];

/// Lowest and highest interior breakpoint, normalised codes.
const BREAK_RANGE: (f64, f64) = (3.0 / 255.0, 240.0 / 255.0);

/// Entries of the tabulated result: 16 per 8-bit code step, so 8-bit codes fall on
/// entries exactly.
const TABLE_LEN: usize = 255 * 16 + 1;

/// The natural cubic spline basis over fixed breakpoints: the spline through values `y`
/// is `Σ_j y_j B_j(M)`.
#[derive(Debug, Clone)]
pub(crate) struct Basis {
    /// Breakpoints, `x[0] = 0 < … < x[n] = 1`.
    x: Vec<f64>,
    /// Second derivatives at the breakpoints per unit value: `m_i = Σ_j s[i][j] y_j`
    /// (row-major, `(n+1)²`; rows 0 and n are zero, the natural end conditions).
    s: Vec<f64>,
}

impl Basis {
    /// `interior` breakpoints evenly spaced in `logit M` over [`BREAK_RANGE`], plus 0
    /// and 1.
    pub(crate) fn logit(interior: usize) -> Basis {
        let logit = |m: f64| (m / (1.0 - m)).ln();
        let (a, b) = (logit(BREAK_RANGE.0), logit(BREAK_RANGE.1));
        let mut x = vec![0.0];
        for i in 0..interior {
            let v = a + (b - a) * i as f64 / (interior.max(2) - 1) as f64;
            x.push(1.0 / (1.0 + (-v).exp()));
        }
        x.push(1.0);
        Basis::new(x)
    }

    /// The basis over breakpoints `x` (increasing, from 0 to 1).
    pub(crate) fn new(x: Vec<f64>) -> Basis {
        let k = x.len();
        let n = k - 1;
        let mut s = vec![0.0; k * k];
        if n >= 2 {
            // Tridiagonal system for m_1..m_{n-1}:
            // h_{i-1} m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_i m_{i+1}
            //   = 6 ((y_{i+1} − y_i) / h_i − (y_i − y_{i-1}) / h_{i-1}).
            let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
            for j in 0..k {
                let rhs: Vec<f64> = (1..n)
                    .map(|i| {
                        let y = |t: usize| if t == j { 1.0 } else { 0.0 };
                        6.0 * ((y(i + 1) - y(i)) / h[i] - (y(i) - y(i - 1)) / h[i - 1])
                    })
                    .collect();
                let m = thomas(&h, &rhs);
                for (i, v) in m.into_iter().enumerate() {
                    s[(i + 1) * k + j] = v;
                }
            }
        }
        Basis { x, s }
    }

    /// Number of values (breakpoints).
    pub(crate) fn len(&self) -> usize {
        self.x.len()
    }

    /// The basis functions at `m` (`out.len() == self.len()`).
    pub(crate) fn row(&self, m: f64, out: &mut [f64]) {
        let k = self.x.len();
        let m = m.clamp(0.0, 1.0);
        let i = match self.x.partition_point(|&b| b <= m) {
            0 => 0,
            p => (p - 1).min(k - 2),
        };
        let h = self.x[i + 1] - self.x[i];
        let a = (self.x[i + 1] - m) / h;
        let b = 1.0 - a;
        let c = (a * a * a - a) * h * h / 6.0;
        let d = (b * b * b - b) * h * h / 6.0;
        for (j, o) in out.iter_mut().enumerate() {
            *o = c * self.s[i * k + j] + d * self.s[(i + 1) * k + j];
        }
        out[i] += a;
        out[i + 1] += b;
    }

    /// The spline through `y` as a table curve.
    pub(crate) fn curve(&self, y: &[f64]) -> Curve {
        let mut row = vec![0.0; self.len()];
        Curve::Table(
            (0..TABLE_LEN)
                .map(|i| {
                    self.row(i as f64 / (TABLE_LEN - 1) as f64, &mut row);
                    row.iter().zip(y).map(|(b, v)| b * v).sum()
                })
                .collect(),
        )
    }
}

/// Solve the natural spline's tridiagonal system for the interior second derivatives
/// (`h` the n interval widths, `rhs` the n − 1 right-hand sides).
fn thomas(h: &[f64], rhs: &[f64]) -> Vec<f64> {
    let n = rhs.len();
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    for i in 0..n {
        let (lo, diag, up) = (h[i], 2.0 * (h[i] + h[i + 1]), h[i + 1]);
        let denom = if i == 0 { diag } else { diag - lo * c[i - 1] };
        c[i] = up / denom;
        d[i] = if i == 0 {
            rhs[i] / denom
        } else {
            (rhs[i] - lo * d[i - 1]) / denom
        };
    }
    for i in (0..n.saturating_sub(1)).rev() {
        d[i] -= c[i] * d[i + 1];
    }
    d
}

/// One channel's samples prepared for fitting: normalised codes, `frames` per sample.
pub(crate) struct Channel<'a> {
    /// Normalised codes, sample-major.
    pub m: &'a [f64],
    /// Frames per sample.
    pub frames: usize,
    /// Relative exposures of the frames.
    pub exposures: &'a [f64],
    /// One code step, normalised.
    pub step: f64,
}

impl Channel<'_> {
    /// Fit weights ([`noise::fit_weight`]) of sample `p`'s codes under `prior` (0 for
    /// codes that do not count).
    pub(crate) fn weights(&self, p: usize, prior: &Curve, out: &mut [f64]) {
        let s = &self.m[p * self.frames..(p + 1) * self.frames];
        for (w, &m) in out.iter_mut().zip(s) {
            *w = noise::fit_weight(m, prior.eval(m).max(0.0), prior.slope(m), self.step);
        }
    }

    /// Number of samples.
    pub(crate) fn len(&self) -> usize {
        self.m.len() / self.frames
    }
}

/// The quadratic form of the criterion in the spline values, summed per fold
/// (`fold(p)` gives sample `p`'s fold, `folds` of them): `(k × k)` row-major matrices.
pub(crate) fn normal_matrices(
    ch: &Channel<'_>,
    basis: &Basis,
    prior: &Curve,
    folds: usize,
    fold: impl Fn(usize) -> usize,
) -> Vec<Vec<f64>> {
    let k = basis.len();
    let nf = ch.frames;
    let mut out = vec![vec![0.0; k * k]; folds];
    let mut w = vec![0.0; nf];
    let mut rows = vec![0.0; nf * k];
    let mut v = vec![0.0; k];
    for p in 0..ch.len() {
        ch.weights(p, prior, &mut w);
        if w.iter().filter(|&&x| x > 0.0).count() < 2 {
            continue;
        }
        let s = &ch.m[p * nf..(p + 1) * nf];
        let a = &mut out[fold(p)];
        v.iter_mut().for_each(|x| *x = 0.0);
        let mut wtt = 0.0;
        for q in 0..nf {
            if w[q] == 0.0 {
                continue;
            }
            let r = &mut rows[q * k..(q + 1) * k];
            basis.row(s[q], r);
            let t = ch.exposures[q];
            wtt += w[q] * t * t;
            for i in 0..k {
                if r[i] == 0.0 {
                    continue;
                }
                v[i] += w[q] * t * r[i];
                let wr = w[q] * r[i];
                for j in 0..k {
                    a[i * k + j] += wr * r[j];
                }
            }
        }
        for i in 0..k {
            for j in 0..k {
                a[i * k + j] -= v[i] * v[j] / wtt;
            }
        }
    }
    out
}

/// Minimise the quadratic form `a` (`k × k`) over the spline values with `y_0 = 0` and
/// `y_{k−1} = 1`; `None` when the data do not determine them.
pub(crate) fn solve(a: &[f64], k: usize) -> Option<Vec<f64>> {
    let u = k - 2;
    let trace: f64 = (1..k - 1).map(|i| a[i * k + i]).sum::<f64>() / u.max(1) as f64;
    if !(trace > 0.0 && trace.is_finite()) {
        return None;
    }
    let mut m = vec![0.0; u * u];
    let mut b = vec![0.0; u];
    for i in 0..u {
        for j in 0..u {
            m[i * u + j] = a[(i + 1) * k + (j + 1)];
        }
        // A whisper of ridge keeps a value with almost no data from going singular.
        m[i * u + i] += 1e-9 * trace;
        b[i] = -a[(i + 1) * k + (k - 1)];
    }
    let y = solve_spd(&m, &b, u)?;
    let mut out = vec![0.0];
    out.extend(y);
    out.push(1.0);
    Some(out)
}

/// Sum of matrices.
pub(crate) fn sum(ms: &[Vec<f64>]) -> Vec<f64> {
    let mut s = vec![0.0; ms[0].len()];
    for m in ms {
        for (a, b) in s.iter_mut().zip(m) {
            *a += b;
        }
    }
    s
}

/// Fit one channel with `interior` breakpoints: weights from `prior`, then once more
/// from the first fit. `None` when the fit is not determined or not monotone.
pub(crate) fn fit(ch: &Channel<'_>, interior: usize, prior: &Curve) -> Option<Curve> {
    let basis = Basis::logit(interior);
    let k = basis.len();
    let first = solve(&normal_matrices(ch, &basis, prior, 1, |_| 0)[0], k)?;
    let first = basis.curve(&first);
    let y = solve(&normal_matrices(ch, &basis, &first, 1, |_| 0)[0], k)?;
    let c = basis.curve(&y);
    is_monotone(&c).then_some(c)
}

/// Natural cubic regression splines alone (see the module notes), the number of
/// breakpoints per channel chosen by cross-validation; the exposures (and, with
/// `opts.iterate_ratios`, their refined ratios) and the first weights come from the
/// Mitsunaga–Nayar fit.
pub fn spline(samples: &Samples, exposures: &[f64], opts: MnOptions) -> Result<Calibration> {
    select::cross_validated(samples, exposures, opts, false)
}

/// The weights' prior when no polynomial fit is available: gamma 2.2.
pub(crate) fn gamma_prior() -> Curve {
    Curve::Table((0..=255).map(|i| (i as f64 / 255.0).powf(2.2)).collect())
}

/// Normalised codes of `samples`, per channel.
pub(crate) fn normalised(samples: &Samples) -> [Vec<f64>; 3] {
    let max = samples_max(samples);
    samples
        .codes
        .clone()
        .map(|c| c.iter().map(|&v| v as f64 / max).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_interpolates_and_is_natural() {
        let b = Basis::new(vec![0.0, 0.2, 0.5, 0.7, 1.0]);
        let y = [0.0, 0.1, 0.4, 0.6, 1.0];
        let mut row = vec![0.0; 5];
        for (j, &x) in [0.0, 0.2, 0.5, 0.7, 1.0].iter().enumerate() {
            b.row(x, &mut row);
            let v: f64 = row.iter().zip(&y).map(|(a, b)| a * b).sum();
            assert!((v - y[j]).abs() < 1e-12, "{x}: {v}");
        }
        // A straight line is reproduced exactly (natural splines contain lines).
        let line = [0.0, 0.2, 0.5, 0.7, 1.0];
        for i in 0..=20 {
            let m = i as f64 / 20.0;
            b.row(m, &mut row);
            let v: f64 = row.iter().zip(&line).map(|(a, b)| a * b).sum();
            assert!((v - m).abs() < 1e-12, "{m}: {v}");
        }
        // Logit spacing: dense at both ends.
        let l = Basis::logit(8);
        assert_eq!(l.len(), 10);
        let gaps: Vec<f64> = l.x.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(gaps[1] < gaps[4] && gaps[7] < gaps[4], "{gaps:?}");
    }

    #[test]
    fn a_noise_free_gamma_camera_is_recovered() {
        // Codes of a gamma 2.2 camera for irradiances spread over four decades, four
        // exposures a stop apart.
        let exposures = [1.0, 2.0, 4.0, 8.0];
        let mut m = Vec::new();
        for i in 0..600 {
            let e = 10f64.powf(-4.0 + 4.0 * i as f64 / 599.0);
            for t in exposures {
                m.push(((e * t).min(1.0).powf(1.0 / 2.2) * 255.0).round() / 255.0);
            }
        }
        let ch = Channel {
            m: &m,
            frames: 4,
            exposures: &exposures,
            step: 1.0 / 255.0,
        };
        let f = fit(&ch, 8, &gamma_prior()).expect("a monotone fit");
        for code in [20, 60, 128, 200, 240] {
            let mm = code as f64 / 255.0;
            let rel = f.eval(mm) / mm.powf(2.2) - 1.0;
            assert!(rel.abs() < 0.01, "code {code}: {rel}");
        }
    }
}
