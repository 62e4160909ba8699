//! Camera response recovery: the function `f` from a normalised code `M ∈ [0, 1]` to
//! relative sensor irradiance `I = f(M)`, normalised so `f(1) = 1` (the clipping level),
//! per channel. One module per method:
//!
//! * [`polynomial`]: Mitsunaga and Nayar, "Radiometric self calibration", CVPR 1999 —
//!   a polynomial fitted to pairs of exposures, with exposure-ratio iteration.
//! * [`spline`]: a natural cubic regression spline (de Boor, "A practical guide to
//!   splines", 1978) fitted by the maximum-likelihood criterion of Robertson, Borman and
//!   Stevenson 2003 with the irradiances eliminated, breakpoints dense at the toe and the
//!   shoulder.
//! * [`select`]: the default, [`Method::Auto`] — per channel, the polynomial and splines
//!   of several sizes compete by k-fold cross-validation over the sample pixels (Stone,
//!   "Cross-validatory choice and assessment of statistical predictions", 1974); the one
//!   that predicts held-out pixels' codes best is kept.
//! * [`debevec`]: Debevec and Malik, "Recovering high dynamic range radiance maps from
//!   photographs", SIGGRAPH 1997 — a smoothed log-response table.
//! * [`robertson`]: Robertson, Borman and Stevenson, "Estimation-theoretic approach to
//!   dynamic range enhancement using multiple exposures", J. Electronic Imaging 2003 —
//!   alternating estimates of irradiance and of the inverse response table.
//!
//! All read the same robust samples ([`samples::select_samples`]). A response is saved
//! as hdrgen's `.rsp` text ([`rsp`]).

pub mod debevec;
pub mod polynomial;
pub mod robertson;
pub mod rsp;
pub mod samples;
pub mod select;
pub mod spline;

pub use debevec::debevec;
pub use polynomial::{mitsunaga_nayar, MnOptions};
pub use robertson::robertson;
pub use samples::{select_samples, Samples};
pub use select::auto;
pub use spline::spline;

use std::fmt;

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

    /// Slope `f'(m)`, by central differences over ±0.01 (clamped to [0, 1]).
    pub fn slope(&self, m: f64) -> f64 {
        let (a, b) = ((m - 0.01).max(0.0), (m + 0.01).min(1.0));
        (self.eval(b) - self.eval(a)) / (b - a)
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
pub(crate) fn is_monotone(c: &Curve) -> bool {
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
    /// Per channel, the best of the polynomial and splines by cross-validation (the
    /// default).
    Auto,
    /// Mitsunaga–Nayar polynomial self-calibration.
    MitsunagaNayar,
    /// Natural cubic regression spline, size chosen by cross-validation.
    Spline,
    /// Debevec–Malik with smoothness.
    Debevec,
    /// Robertson et al. iterative estimation.
    Robertson,
    /// Read from a file or given as a known curve.
    Given,
}

impl Method {
    /// Parse `auto`, `mitsunaga`/`mn`, `spline`, `debevec`, `robertson`.
    pub fn from_name(name: &str) -> Result<Method> {
        match name.to_ascii_lowercase().as_str() {
            "auto" | "cross-validated" | "cv" => Ok(Method::Auto),
            "mitsunaga" | "mitsunaga-nayar" | "mn" | "polynomial" => Ok(Method::MitsunagaNayar),
            "spline" => Ok(Method::Spline),
            "debevec" | "debevec-malik" => Ok(Method::Debevec),
            "robertson" => Ok(Method::Robertson),
            other => Err(PhotoError::Argument(format!(
                "unknown response method '{other}' (known: auto, mitsunaga, spline, debevec, robertson)"
            ))),
        }
    }

    /// Name for people and headers.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "cross-validated",
            Method::MitsunagaNayar => "Mitsunaga-Nayar",
            Method::Spline => "spline",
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
    /// and non-negative; codes above 0 that a curve maps to 0 or below (a fit's toe
    /// dipping under black) get a straight line from 0 to the first positive value, so
    /// no code above black reads as no light.
    pub fn lut(&self, levels: u32) -> [Vec<f32>; 3] {
        let max = (levels - 1) as f64;
        self.curves.clone().map(|c| {
            let mut prev = 0f32;
            let mut t: Vec<f32> = (0..levels)
                .map(|i| {
                    let v = (c.eval(i as f64 / max) as f32).max(prev);
                    prev = v;
                    v
                })
                .collect();
            if let Some(k1) = (1..t.len()).find(|&i| t[i] > 0.0) {
                let top = t[k1];
                for (i, v) in t.iter_mut().enumerate().take(k1).skip(1) {
                    *v = top * i as f32 / k1 as f32;
                }
            }
            t
        })
    }
}

/// The kind and size of the curve fitted to one channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// A polynomial of this order (Mitsunaga–Nayar).
    Polynomial(usize),
    /// A natural cubic spline with this many breakpoints.
    Spline(usize),
    /// A table over the codes (Debevec–Malik, Robertson).
    Table,
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Model::Polynomial(n) => write!(f, "polynomial of order {n}"),
            Model::Spline(n) => write!(f, "spline with {n} breakpoints"),
            Model::Table => write!(f, "table"),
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
    /// Fit residual per channel: for Mitsunaga–Nayar the RMS of the relative pair
    /// residual; for splines and [`Method::Auto`] the held-out RMS code error (8-bit
    /// code units) of the chosen curve; 0 where the method reports none.
    pub residual: [f64; 3],
    /// The curve kind and size per channel.
    pub models: [Model; 3],
}

impl Calibration {
    /// One line for people and file headers: the method and, per channel, the curve.
    pub fn describe(&self) -> String {
        let m = &self.models;
        if m[0] == m[1] && m[1] == m[2] {
            format!("{} ({})", self.response.method.name(), m[0])
        } else {
            format!(
                "{} (R {}, G {}, B {})",
                self.response.method.name(),
                m[0],
                m[1],
                m[2]
            )
        }
    }
}

/// Codes counted as informative for the polynomial fit: above black, below clipping.
pub(crate) fn fit_range(m: f64) -> bool {
    m > 0.01 && m < 0.97
}

/// The code scale of the samples: 255 for 8-bit data, 65535 for 16-bit.
pub(crate) fn samples_max(samples: &Samples) -> f64 {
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
pub(crate) fn bin8(code: u16, max: f64) -> usize {
    if max > 255.0 {
        (code >> 8) as usize
    } else {
        code as usize
    }
}

/// Normalise a table so its top entry is 1.
pub(crate) fn normalise_table(mut t: Vec<f64>) -> Result<Curve> {
    let top = t[t.len() - 1];
    if !(top > 0.0 && top.is_finite()) {
        return Err(PhotoError::Response(
            "the response does not rise to the top code".into(),
        ));
    }
    t.iter_mut().for_each(|v| *v /= top);
    Ok(Curve::Table(t))
}

/// Recover a response by `method` from aligned frames (sorted darkest first);
/// `iterate_ratios` re-estimates the exposure ratios (needed when they are only
/// assumed).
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
    let mn = MnOptions {
        iterate_ratios,
        ..Default::default()
    };
    match method {
        Method::Auto | Method::Given => auto(&samples, &exposures, mn),
        Method::MitsunagaNayar => mitsunaga_nayar(&samples, &exposures, mn),
        Method::Spline => spline(&samples, &exposures, mn),
        Method::Debevec => debevec(&samples, &exposures, 10.0),
        Method::Robertson => robertson(&samples, &exposures, 30),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn lut_is_monotone_and_positive_above_black() {
        // A toe that dips below zero: codes 1..3 would read as no light.
        let dip = Curve::Polynomial(vec![-0.01, 0.5, 0.51]);
        let lut = Response::uniform(dip, Method::Given).lut(256);
        for t in &lut {
            assert_eq!(t[0], 0.0);
            assert!(t[1] > 0.0, "{:?}", &t[..8]);
            assert!(t.windows(2).all(|w| w[1] >= w[0]));
            assert!((t[255] - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn method_names_parse_and_describe() {
        for (name, m) in [
            ("auto", Method::Auto),
            ("MN", Method::MitsunagaNayar),
            ("spline", Method::Spline),
            ("debevec", Method::Debevec),
            ("Robertson", Method::Robertson),
        ] {
            assert_eq!(Method::from_name(name).unwrap(), m);
        }
        let e = Method::from_name("magic").unwrap_err().to_string();
        assert!(e.contains("known: auto"), "{e}");
        let cal = Calibration {
            response: Response::uniform(Curve::Polynomial(vec![0.0, 1.0]), Method::Auto),
            exposures: vec![1.0, 2.0],
            residual: [0.0; 3],
            models: [Model::Spline(8), Model::Spline(8), Model::Polynomial(5)],
        };
        assert_eq!(
            cal.describe(),
            "cross-validated (R spline with 8 breakpoints, G spline with 8 breakpoints, B polynomial of order 5)"
        );
    }
}
