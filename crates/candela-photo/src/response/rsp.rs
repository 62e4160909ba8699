//! hdrgen's `.rsp` response files (Greg Ward's hdrgen and Photosphere, after the
//! polynomial model of Mitsunaga and Nayar 1999): one line per channel R, G, B,
//! `N c₀ c₁ … c_N`, the coefficients of `f(M) = Σ cₙ Mⁿ`.

use std::path::Path;

use super::{Curve, Method, Response};
use crate::error::{PhotoError, Result};

impl Response {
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
            // |f(M)| ≤ Σ |cₙ| over [0, 1]: within f32's range the merge tables stay finite.
            let bound: f64 = coeffs.iter().map(|c| c.abs()).sum();
            if bound > f32::MAX as f64 {
                return Err(err(format!(
                    "coefficients whose magnitudes sum to {bound:e} put the response beyond the range of the merge tables ({:e})",
                    f32::MAX
                )));
            }
            let c = Curve::Polynomial(coeffs);
            let (bottom, top) = (c.eval(0.0), c.eval(1.0));
            if top <= bottom {
                return Err(err(
                    "the response does not rise from code 0 to the top".into()
                ));
            }
            if top <= 0.0 {
                return Err(err(format!(
                    "the response at the top code is {top}, not positive"
                )));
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

    /// Responses the `parse_rsp` fuzz target found accepted though the merge cannot use
    /// them: `f(1)` overflowing to infinity (the fuzzer's input was
    /// `3\u{a0} 1e308\u{a0}3\u{a0}3\u{a0} 1e308`, minimised here), a finite `f(1)` that
    /// is infinite in the f32 merge tables, and a curve rising to a negative top.
    #[test]
    fn responses_beyond_the_merge_tables_are_refused() {
        let p = Path::new("fuzz.rsp");
        for (text, words) in [
            ("1 1e308 1e308\n", "magnitudes sum to inf"),
            (
                "3\u{a0} 1e308\u{a0}3\u{a0}3\u{a0} 1e308\n",
                "magnitudes sum to",
            ),
            ("1 0 1e39\n", "beyond the range of the merge tables"),
            ("1 -5 1\n", "at the top code is -4, not positive"),
        ] {
            let e = Response::from_rsp(text, p).unwrap_err().to_string();
            assert!(
                e.starts_with("fuzz.rsp:1: ") && e.contains(words),
                "{text:?}: {e}"
            );
        }
        // Large but usable coefficients still read.
        let r = Response::from_rsp("2 0 1e30 1e30\n", p).unwrap();
        assert!(r.lut(256).iter().flatten().all(|v| v.is_finite()));
    }
}
