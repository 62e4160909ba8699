//! Camera response recovery: the function `f` from a normalised code `M ∈ [0, 1]` to
//! relative sensor irradiance `I = f(M)`, normalised so `f(1) = 1` (the clipping level),
//! per channel.
//!
//! * Mitsunaga and Nayar, "Radiometric self calibration", CVPR 1999: `f` is a polynomial
//!   `Σ cₙ Mⁿ` fitted to pairs of exposures `q, q+1` of the same pixels by minimising
//!   `Σ (f(M_q) − R_q f(M_{q+1}))²` under `f(1) = 1`, with the exposure ratios `R_q`
//!   re-estimated from the fit (`R_q = mean f(M_q)/f(M_{q+1})`) and the order chosen by
//!   the error, as hdrgen and Photosphere do ([`mitsunaga_nayar`]). The exponential
//!   ambiguity of the iteration (`f^γ` fits as well as `f` with ratios `R^γ`) is removed
//!   by keeping the bracket's total span as given.
//! * Debevec and Malik, "Recovering high dynamic range radiance maps from photographs",
//!   SIGGRAPH 1997: `g = ln f⁻¹` tabulated over 256 codes from
//!   `w(Z)(g(Z) − ln E − ln Δt) = 0` plus a second-difference smoothness term `λ`
//!   ([`debevec`]).
//! * Robertson, Borman and Stevenson, "Estimation-theoretic approach to dynamic range
//!   enhancement using multiple exposures", J. Electronic Imaging 2003: alternating
//!   estimates of irradiance and of the inverse response table ([`robertson`]).
//!
//! All three read the same robust samples ([`select_samples`]): pixels from smooth
//! regions (low local contrast, so small misalignment and noise matter little), whose
//! codes grow with exposure (moving things are left out), spread over the irradiance
//! range. A response is saved as hdrgen's `.rsp` text: one line per channel R, G, B,
//! `N c₀ c₁ … c_N` ([`Response::to_rsp`], [`Response::from_rsp`]).

use std::path::Path;

use rayon::prelude::*;

use crate::error::{PhotoError, Result};
use crate::frame::Frame;
use crate::linalg::NormalEquations;

/// One channel's response `f: M ∈ [0, 1] → I`.
#[derive(Debug, Clone, PartialEq)]
pub enum Curve {
    /// `Σ cₙ Mⁿ` (coefficients from c₀).
    Polynomial(Vec<f64>),
    /// Values at `M = i / (n − 1)`, linearly interpolated.
    Table(Vec<f64>),
}

impl Curve {
    /// `f(m)`.
    pub fn eval(&self, m: f64) -> f64 {
        match self {
            Curve::Polynomial(c) => c.iter().rev().fold(0.0, |acc, &k| acc * m + k),
            Curve::Table(t) => {
                let x = m.clamp(0.0, 1.0) * (t.len() - 1) as f64;
                let i = (x.floor() as usize).min(t.len() - 2);
                let f = x - i as f64;
                t[i] * (1.0 - f) + t[i + 1] * f
            }
        }
    }

    /// The curve as a polynomial: itself, or a least-squares fit of a table in relative
    /// terms (order 3..=9, the best monotone one), with `f(1) = 1`.
    pub fn to_polynomial(&self) -> Vec<f64> {
        match self {
            Curve::Polynomial(c) => c.clone(),
            Curve::Table(t) => {
                let n = t.len();
                let pts: Vec<(f64, f64)> =
                    (0..n).map(|i| (i as f64 / (n - 1) as f64, t[i])).collect();
                let mut best: Option<(f64, Vec<f64>)> = None;
                for order in 3..=9 {
                    let mut ne = NormalEquations::new(order + 1);
                    let mut row = vec![0.0; order + 1];
                    for &(m, v) in &pts {
                        let mut p = 1.0;
                        for r in row.iter_mut() {
                            *r = p;
                            p *= m;
                        }
                        let w = 1.0 / v.max(0.004).powi(2);
                        ne.add_dense(&row, v, w);
                    }
                    let Some(mut c) = ne.solve() else { continue };
                    let top = Curve::Polynomial(c.clone()).eval(1.0);
                    if top <= 0.0 {
                        continue;
                    }
                    c.iter_mut().for_each(|k| *k /= top);
                    let poly = Curve::Polynomial(c.clone());
                    if !is_monotone(&poly) {
                        continue;
                    }
                    let err = pts
                        .iter()
                        .filter(|(_, v)| *v > 0.004)
                        .map(|&(m, v)| ((poly.eval(m) - v) / v).abs())
                        .fold(0.0, f64::max);
                    if best.as_ref().is_none_or(|b| err < b.0 * 0.9) {
                        best = Some((err, c));
                    }
                }
                best.map(|b| b.1).unwrap_or_else(|| vec![0.0, 1.0])
            }
        }
    }
}

/// Non-decreasing over [0, 1] (checked on 257 points, with a small tolerance).
fn is_monotone(c: &Curve) -> bool {
    let mut prev = c.eval(0.0);
    if prev < -0.02 {
        return false;
    }
    for i in 1..=256 {
        let v = c.eval(i as f64 / 256.0);
        if v < prev - 1e-4 || !v.is_finite() {
            return false;
        }
        prev = prev.max(v);
    }
    true
}

/// How a response was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Mitsunaga–Nayar polynomial self-calibration.
    MitsunagaNayar,
    /// Debevec–Malik with smoothness.
    Debevec,
    /// Robertson et al. iterative estimation.
    Robertson,
    /// Read from a file or given as a known curve.
    Given,
}

impl Method {
    /// Parse `mitsunaga`/`mn`, `debevec`, `robertson`.
    pub fn from_name(name: &str) -> Result<Method> {
        match name.to_ascii_lowercase().as_str() {
            "mitsunaga" | "mitsunaga-nayar" | "mn" | "polynomial" => Ok(Method::MitsunagaNayar),
            "debevec" | "debevec-malik" => Ok(Method::Debevec),
            "robertson" => Ok(Method::Robertson),
            other => Err(PhotoError::Argument(format!(
                "unknown response method '{other}' (known: mitsunaga, debevec, robertson)"
            ))),
        }
    }

    /// Name for people and headers.
    pub fn name(self) -> &'static str {
        match self {
            Method::MitsunagaNayar => "Mitsunaga-Nayar",
            Method::Debevec => "Debevec-Malik",
            Method::Robertson => "Robertson",
            Method::Given => "given",
        }
    }
}

/// A camera response: one curve per channel R, G, B.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// R, G, B curves.
    pub curves: [Curve; 3],
    /// Where it came from.
    pub method: Method,
}

impl Response {
    /// The same curve in all channels.
    pub fn uniform(curve: Curve, method: Method) -> Response {
        Response {
            curves: [curve.clone(), curve.clone(), curve],
            method,
        }
    }

    /// Linear irradiance per code for each channel (`levels` codes), made non-decreasing
    /// and non-negative.
    pub fn lut(&self, levels: u32) -> [Vec<f32>; 3] {
        let max = (levels - 1) as f64;
        self.curves.clone().map(|c| {
            let mut prev = 0f32;
            (0..levels)
                .map(|i| {
                    let v = (c.eval(i as f64 / max) as f32).max(prev);
                    prev = v;
                    v
                })
                .collect()
        })
    }

    /// hdrgen `.rsp` text: per channel R, G, B a line `N c₀ … c_N` (tables are fitted
    /// by [`Curve::to_polynomial`]).
    pub fn to_rsp(&self) -> String {
        let mut s = String::new();
        for c in &self.curves {
            let p = c.to_polynomial();
            s.push_str(&(p.len() - 1).to_string());
            for k in p {
                s.push_str(&format!(" {k:.10e}"));
            }
            s.push('\n');
        }
        s
    }

    /// Parse `.rsp` text (`path` for messages): three lines `N c₀ … c_N`; blank lines and
    /// `#` comments are skipped; each curve must rise to a positive `f(1)`.
    pub fn from_rsp(text: &str, path: &Path) -> Result<Response> {
        let mut curves = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let err = |message: String| PhotoError::Syntax {
                path: path.to_path_buf(),
                line: i + 1,
                message,
            };
            if curves.len() == 3 {
                return Err(err("more than three response lines (R, G, B)".into()));
            }
            let mut words = line.split_whitespace();
            let order: usize = words
                .next()
                .and_then(|w| w.parse().ok())
                .filter(|&n| n <= 20)
                .ok_or_else(|| err("expected the polynomial order 0..20 first".into()))?;
            let coeffs: Vec<f64> = words
                .map(|w| w.parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| err("a coefficient is not a finite number".into()))?;
            if coeffs.len() != order + 1 {
                return Err(err(format!(
                    "order {order} needs {} coefficients, found {}",
                    order + 1,
                    coeffs.len()
                )));
            }
            let c = Curve::Polynomial(coeffs);
            if c.eval(1.0) <= c.eval(0.0) {
                return Err(err(
                    "the response does not rise from code 0 to the top".into()
                ));
            }
            curves.push(c);
        }
        if curves.len() == 1 {
            curves = vec![curves[0].clone(); 3];
        }
        let [r, g, b]: [Curve; 3] =
            curves
                .try_into()
                .map_err(|c: Vec<Curve>| PhotoError::Syntax {
                    path: path.to_path_buf(),
                    line: text.lines().count().max(1),
                    message: format!("{} response lines; expected 3 (R, G, B) or 1", c.len()),
                })?;
        Ok(Response {
            curves: [r, g, b],
            method: Method::Given,
        })
    }

    /// Read a `.rsp` file.
    pub fn load(path: &Path) -> Result<Response> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| candela_image::ImageError::io(&e).in_file(path))?;
        Response::from_rsp(&text, path)
    }

    /// Write a `.rsp` file atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        Ok(candela_image::io::write_bytes(
            path,
            self.to_rsp().as_bytes(),
        )?)
    }
}

/// Sample pixels for response recovery: `codes[s * frames + q]` is channel `c`'s code of
/// sample `s` in frame `q` (frames sorted darkest first).
#[derive(Debug, Clone)]
pub struct Samples {
    /// Number of frames.
    pub frames: usize,
    /// Codes per channel, sample-major.
    pub codes: [Vec<u16>; 3],
    /// Positions (reference frame coordinates).
    pub positions: Vec<(u32, u32)>,
}

impl Samples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Keep every k-th sample so at most `n` remain.
    fn thin(&self, n: usize) -> Samples {
        let k = self.len().div_ceil(n.max(1)).max(1);
        let keep: Vec<usize> = (0..self.len()).step_by(k).collect();
        let f = self.frames;
        Samples {
            frames: f,
            codes: self.codes.clone().map(|c| {
                keep.iter()
                    .flat_map(|&s| c[s * f..(s + 1) * f].iter().copied())
                    .collect()
            }),
            positions: keep.iter().map(|&s| self.positions[s]).collect(),
        }
    }
}

/// Choose up to `count` sample pixels (see the module notes). `shifts[q]` is frame `q`'s
/// offset from alignment: frame `q` shows reference pixel `(x, y)` at `(x − dx, y − dy)`.
pub fn select_samples(frames: &[Frame], shifts: &[(i32, i32)], count: usize) -> Result<Samples> {
    let nf = frames.len();
    let (w, h) = (frames[0].width as i64, frames[0].height as i64);
    let reference = nf / 2;
    let max = frames[0].max_code() as f64;
    let margin = shifts
        .iter()
        .map(|s| s.0.abs().max(s.1.abs()) as i64)
        .max()
        .unwrap_or(0)
        + 2;
    let candidates_wanted = (count * 20).max(2000) as f64;
    let area = ((w - 2 * margin).max(1) * (h - 2 * margin).max(1)) as f64;
    let step = ((area / candidates_wanted).sqrt().floor() as i64).max(1);
    let ys: Vec<i64> = (margin..h - margin).step_by(step as usize).collect();
    let code_at = |q: usize, x: i64, y: i64, c: usize| -> u16 {
        let f = &frames[q];
        let (sx, sy) = (x - shifts[q].0 as i64, y - shifts[q].1 as i64);
        f.codes.get(((sy * w + sx) * 3) as usize + c)
    };
    // (contrast, log irradiance estimate, x, y)
    let mut cands: Vec<(f32, f32, u32, u32)> = ys
        .par_iter()
        .flat_map_iter(|&y| {
            (margin..w - margin)
                .step_by(step as usize)
                .filter_map(move |x| {
                    // Local contrast in the reference frame, all channels.
                    let mut contrast = 0f64;
                    for c in 0..3 {
                        let v = code_at(reference, x, y, c) as f64;
                        for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                            let n = code_at(reference, x + dx, y + dy, c) as f64;
                            contrast = contrast.max((n - v).abs() / max);
                        }
                    }
                    // Codes must grow with exposure (tolerance for noise and JPEG).
                    let mut useful = 0;
                    let mut best = (0usize, 0f64);
                    for c in 0..3 {
                        let mut prev = 0f64;
                        for q in 0..nf {
                            let v = code_at(q, x, y, c) as f64 / max;
                            if v + 0.04 < prev {
                                return None;
                            }
                            prev = prev.max(v);
                            if c == 1 && v > 0.02 && v < 0.95 {
                                useful += 1;
                                if (v - 0.5).abs() < (best.1 - 0.5).abs() || best.1 == 0.0 {
                                    best = (q, v);
                                }
                            }
                        }
                    }
                    if useful < 2 {
                        return None;
                    }
                    // Rough log irradiance (gamma 2.2 guess) for stratification.
                    let e = (best.1.powf(2.2) / frames[best.0].exposure.max(1e-30)).ln();
                    Some((contrast as f32, e as f32, x as u32, y as u32))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    if cands.len() < 8 {
        return Err(PhotoError::Response(format!(
            "only {} usable sample pixels (the exposures overlap too little, or the scene moves)",
            cands.len()
        )));
    }
    // Keep the smoother 60 %.
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    cands.truncate((cands.len() * 6 / 10).max(8));
    // Stratify by irradiance: round robin over 64 bins.
    let (lo, hi) = cands
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), c| (l.min(c.1), h.max(c.1)));
    let bins = 64usize;
    let mut binned: Vec<Vec<(u32, u32)>> = vec![Vec::new(); bins];
    for c in &cands {
        let b = (((c.1 - lo) / (hi - lo).max(1e-6)) * (bins as f32 - 1.0)) as usize;
        binned[b.min(bins - 1)].push((c.2, c.3));
    }
    let mut positions = Vec::with_capacity(count);
    let mut round = 0;
    while positions.len() < count {
        let mut any = false;
        for b in &binned {
            if let Some(&p) = b.get(round) {
                positions.push(p);
                any = true;
                if positions.len() == count {
                    break;
                }
            }
        }
        if !any {
            break;
        }
        round += 1;
    }
    let codes = [0, 1, 2].map(|c| {
        positions
            .iter()
            .flat_map(|&(x, y)| (0..nf).map(move |q| code_at(q, x as i64, y as i64, c)))
            .collect()
    });
    Ok(Samples {
        frames: nf,
        codes,
        positions,
    })
}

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

/// A recovered response with the exposures that fit it.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The response.
    pub response: Response,
    /// Relative exposures of the frames (refined ratios, same geometric mean as given).
    pub exposures: Vec<f64>,
    /// RMS of the relative pair residual per channel.
    pub residual: [f64; 3],
}

/// Codes counted as informative for fitting: above black, below clipping.
fn fit_range(m: f64) -> bool {
    m > 0.01 && m < 0.97
}

/// Variance of the pair residual `f(a) − R f(b)` under the current estimate `prev`:
/// photon noise, read noise and quantisation through the slope (the noise model of
/// [`crate::merge`]), so noisy dark codes do not dominate the fit.
fn pair_variance(prev: &Curve, a: f64, b: f64, r: f64, step: f64) -> f64 {
    let slope = |m: f64| (prev.eval((m + 0.01).min(1.0)) - prev.eval((m - 0.01).max(0.0))) / 0.02;
    let (fa, fb) = (prev.eval(a).max(0.0), prev.eval(b).max(0.0));
    let (sa, sb) = (slope(a), slope(b));
    crate::merge::PHOTON_NOISE * (fa + r * r * fb)
        + 2.0 * crate::merge::READ_NOISE
        + (sa * sa + r * r * sb * sb) * step * step / 12.0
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
/// from [`select_samples`]; `exposures` are the frames' nominal relative exposures.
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

fn samples_max(samples: &Samples) -> f64 {
    let m = samples
        .codes
        .iter()
        .flat_map(|c| c.iter())
        .copied()
        .max()
        .unwrap_or(255);
    if m > 255 {
        65535.0
    } else {
        255.0
    }
}

/// 8-bit bin of a code (16-bit codes are shifted down).
fn bin8(code: u16, max: f64) -> usize {
    if max > 255.0 {
        (code >> 8) as usize
    } else {
        code as usize
    }
}

/// Normalise a table so its top entry is 1.
fn normalise_table(mut t: Vec<f64>) -> Result<Curve> {
    let top = t[t.len() - 1];
    if !(top > 0.0 && top.is_finite()) {
        return Err(PhotoError::Response(
            "the response does not rise to the top code".into(),
        ));
    }
    t.iter_mut().for_each(|v| *v /= top);
    Ok(Curve::Table(t))
}

/// Debevec–Malik 1997 (see the module notes) with smoothness `lambda` on up to 400 of
/// the samples, hat weights `w(z) = min(z, 255 − z)`, `g(128) = 0`; the table is then
/// normalised to 1 at the top code.
pub fn debevec(samples: &Samples, exposures: &[f64], lambda: f64) -> Result<Calibration> {
    let s = samples.thin(400);
    let nf = s.frames;
    let max = samples_max(&s);
    let np = s.len();
    let w = |z: usize| -> f64 { (z.min(255 - z)) as f64 };
    let curves: Vec<Curve> = (0..3)
        .into_par_iter()
        .map(|ch| {
            let n = 256 + np;
            let mut ne = NormalEquations::new(n);
            for p in 0..np {
                for q in 0..nf {
                    let z = bin8(s.codes[ch][p * nf + q], max);
                    let wz = w(z);
                    if wz == 0.0 {
                        continue;
                    }
                    ne.add_sparse(&[(z, 1.0), (256 + p, -1.0)], exposures[q].ln(), wz * wz);
                }
            }
            ne.add_sparse(&[(128, 1.0)], 0.0, 1.0);
            for z in 1..255 {
                let k = lambda * w(z);
                ne.add_sparse(&[(z - 1, 1.0), (z, -2.0), (z + 1, 1.0)], 0.0, k * k);
            }
            // End codes carry no data; tie them to their neighbours' trend weakly.
            ne.add_sparse(&[(0, 1.0), (1, -2.0), (2, 1.0)], 0.0, lambda * lambda);
            ne.add_sparse(&[(253, 1.0), (254, -2.0), (255, 1.0)], 0.0, lambda * lambda);
            let x = ne.solve().ok_or_else(|| {
                PhotoError::Response(
                    "Debevec-Malik system is singular (a sample never seen unclipped)".into(),
                )
            })?;
            normalise_table(x[..256].iter().map(|g| g.exp()).collect())
        })
        .collect::<Result<_>>()?;
    let [r, g, b]: [Curve; 3] = curves.try_into().expect("three channels");
    Ok(Calibration {
        response: Response {
            curves: [r, g, b],
            method: Method::Debevec,
        },
        exposures: exposures.to_vec(),
        residual: [0.0; 3],
    })
}

/// Robertson et al. 2003 (see the module notes): Gaussian weights
/// `exp(−4 (z − 127.5)² / 127.5²)`, clipped codes (0, 255) left out of the irradiance
/// estimate, `iterations` rounds; codes without data are interpolated and the top code
/// extrapolated from its neighbours before normalising to 1.
pub fn robertson(samples: &Samples, exposures: &[f64], iterations: usize) -> Result<Calibration> {
    let nf = samples.frames;
    let max = samples_max(samples);
    let np = samples.len();
    let w: Vec<f64> = (0..256)
        .map(|z| {
            if z == 0 || z == 255 {
                0.0
            } else {
                let d = (z as f64 - 127.5) / 127.5;
                (-4.0 * d * d).exp()
            }
        })
        .collect();
    let curves: Vec<Curve> = (0..3)
        .into_par_iter()
        .map(|ch| {
            let z: Vec<usize> = samples.codes[ch].iter().map(|&c| bin8(c, max)).collect();
            let mut inv: Vec<f64> = (0..256).map(|i| (i as f64 / 255.0).powf(2.2)).collect();
            let mut x = vec![0.0; np];
            for _ in 0..iterations.max(1) {
                for (p, xp) in x.iter_mut().enumerate() {
                    let (mut num, mut den) = (0.0, 0.0);
                    for q in 0..nf {
                        let zz = z[p * nf + q];
                        num += w[zz] * exposures[q] * inv[zz];
                        den += w[zz] * exposures[q] * exposures[q];
                    }
                    *xp = if den > 0.0 { num / den } else { -1.0 };
                }
                let mut sum = vec![0.0; 256];
                let mut cnt = vec![0usize; 256];
                for p in 0..np {
                    if x[p] < 0.0 {
                        continue;
                    }
                    for q in 0..nf {
                        let zz = z[p * nf + q];
                        sum[zz] += exposures[q] * x[p];
                        cnt[zz] += 1;
                    }
                }
                let known: Vec<usize> = (1..255).filter(|&i| cnt[i] > 0).collect();
                if known.len() < 4 {
                    return Err(PhotoError::Response(
                        "too few unclipped samples for Robertson's method".into(),
                    ));
                }
                for i in 0..256 {
                    inv[i] = if (1..255).contains(&i) && cnt[i] > 0 {
                        sum[i] / cnt[i] as f64
                    } else {
                        f64::NAN
                    };
                }
                fill_gaps(&mut inv, &known);
                let mid = inv[128];
                if mid > 0.0 {
                    inv.iter_mut().for_each(|v| *v /= mid);
                }
            }
            normalise_table(inv)
        })
        .collect::<Result<_>>()?;
    let [r, g, b]: [Curve; 3] = curves.try_into().expect("three channels");
    Ok(Calibration {
        response: Response {
            curves: [r, g, b],
            method: Method::Robertson,
        },
        exposures: exposures.to_vec(),
        residual: [0.0; 3],
    })
}

/// Interpolate NaN entries between known ones; extrapolate the ends linearly from the
/// two nearest known entries; keep the table non-decreasing.
fn fill_gaps(t: &mut [f64], known: &[usize]) {
    let n = t.len();
    let (first, last) = (known[0], known[known.len() - 1]);
    for pair in known.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        for i in a + 1..b {
            let f = (i - a) as f64 / (b - a) as f64;
            t[i] = t[a] * (1.0 - f) + t[b] * f;
        }
    }
    let (k0, k1) = (known[1], first);
    let slope = (t[k0] - t[k1]) / (k0 - k1) as f64;
    for i in 0..first {
        t[i] = (t[first] - slope * (first - i) as f64).max(0.0);
    }
    let k2 = known[known.len() - 2];
    let slope = (t[last] - t[k2]) / (last - k2) as f64;
    for i in last + 1..n {
        t[i] = t[last] + slope * (i - last) as f64;
    }
    for i in 1..n {
        if t[i] < t[i - 1] {
            t[i] = t[i - 1];
        }
    }
}

/// Recover a response by `method` from aligned frames (sorted darkest first).
pub fn recover(
    frames: &[Frame],
    shifts: &[(i32, i32)],
    method: Method,
    iterate_ratios: bool,
) -> Result<Calibration> {
    let exposures: Vec<f64> = frames.iter().map(|f| f.exposure).collect();
    let count = match method {
        Method::Debevec => 1500,
        _ => 3000,
    };
    let samples = select_samples(frames, shifts, count)?;
    match method {
        Method::MitsunagaNayar | Method::Given => mitsunaga_nayar(
            &samples,
            &exposures,
            MnOptions {
                iterate_ratios,
                ..Default::default()
            },
        ),
        Method::Debevec => debevec(&samples, &exposures, 10.0),
        Method::Robertson => robertson(&samples, &exposures, 30),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rsp_round_trip_and_errors() {
        let r = Response {
            curves: [
                Curve::Polynomial(vec![0.0, 0.2, 0.8]),
                Curve::Polynomial(vec![0.01, 0.1, 0.3, 0.59]),
                Curve::Polynomial(vec![0.0, 1.0]),
            ],
            method: Method::MitsunagaNayar,
        };
        let text = r.to_rsp();
        let back = Response::from_rsp(&text, Path::new("a.rsp")).unwrap();
        for (a, b) in r.curves.iter().zip(&back.curves) {
            for i in 0..=10 {
                let m = i as f64 / 10.0;
                assert!((a.eval(m) - b.eval(m)).abs() < 1e-9);
            }
        }
        let p = Path::new("bad.rsp");
        assert!(Response::from_rsp("2 0 1\n", p)
            .unwrap_err()
            .to_string()
            .contains("bad.rsp:1"));
        assert!(Response::from_rsp("1 0 1\n1 0 1\n", p).is_err());
        assert!(Response::from_rsp("1 1 -1\n", p).is_err());
        assert!(Response::from_rsp("x\n", p).is_err());
        assert!(Response::from_rsp("", p).is_err());
    }

    #[test]
    fn table_to_polynomial_fits_a_gamma_curve() {
        let t: Vec<f64> = (0..256).map(|i| (i as f64 / 255.0).powf(2.2)).collect();
        let c = Curve::Table(t.clone());
        let p = Curve::Polynomial(c.to_polynomial());
        for i in (32..256).step_by(8) {
            let m = i as f64 / 255.0;
            let rel = (p.eval(m) - t[i]).abs() / t[i];
            assert!(rel < 0.02, "code {i}: {rel}");
        }
    }
}
