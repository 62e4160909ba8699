//! Device colour correction from a Radiance `macbethcal` file (pcond `-f`): a 3 × 3
//! matrix, a clip to the device gamut, then a piecewise-linear curve per channel
//! through six points, applied to display values in that order as pcond applies them.

use std::path::Path;

use candela_color::Mat3;

use crate::display::clip_between;
use crate::error::{Result, TonemapError};

/// A parsed `macbethcal` correction.
#[derive(Debug, Clone, PartialEq)]
pub struct MacbethCalibration {
    /// Matrix applied first (`ro = a*rn + b*gn + c*bn` lines).
    pub matrix: Mat3,
    /// Curve inputs per channel (`rxa`, `gxa`, `bxa`), increasing.
    pub xa: [[f64; 6]; 3],
    /// Curve outputs per channel (`rya`, `gya`, `bya`).
    pub ya: [[f64; 6]; 3],
    /// Device gamut: the colour whose curves give 0 and 1.
    pub gamut_min: [f64; 3],
    /// Upper gamut corner.
    pub gamut_max: [f64; 3],
}

fn bad(path: &Path, line: usize, what: String) -> TonemapError {
    TonemapError::Invalid(format!("{}:{line}: {what}", path.display()))
}

fn numbers(text: &str) -> Option<Vec<f64>> {
    text.split(',')
        .map(|t| t.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect()
}

impl MacbethCalibration {
    /// Read a calibration file.
    pub fn read(path: &Path) -> Result<MacbethCalibration> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| TonemapError::Invalid(format!("cannot read {}: {e}", path.display())))?;
        MacbethCalibration::parse(&text, path)
    }

    /// Parse the text of a calibration file (`path` names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<MacbethCalibration> {
        let mut xa = [[f64::NAN; 6]; 3];
        let mut ya = [[f64::NAN; 6]; 3];
        let mut m = [[f64::NAN; 3]; 3];
        let mut found = [false; 9];
        for (n, raw) in text.lines().enumerate() {
            let line = raw.trim();
            let ch = ["r", "g", "b"];
            for (c, name) in ch.iter().enumerate() {
                for (k, arr) in [("xa", 0usize), ("ya", 1)] {
                    let prefix = format!("{name}{k}(i) : select(i,");
                    if let Some(rest) = line.strip_prefix(&prefix) {
                        let inner = rest.split(')').next().unwrap_or("");
                        let v = numbers(inner).filter(|v| v.len() == 6).ok_or_else(|| {
                            bad(path, n + 1, format!("expected six numbers in '{line}'"))
                        })?;
                        let dst = if arr == 0 { &mut xa[c] } else { &mut ya[c] };
                        dst.copy_from_slice(&v);
                        found[c * 2 + arr] = true;
                    }
                }
                let prefix = format!("{name}o = ");
                if let Some(rest) = line.strip_prefix(&prefix) {
                    let terms: Vec<&str> = rest.trim_end_matches(';').split('+').collect();
                    let mut row = [f64::NAN; 3];
                    if terms.len() == 3 {
                        for (t, (term, var)) in terms.iter().zip(["rn", "gn", "bn"]).enumerate() {
                            row[t] = term
                                .trim()
                                .strip_suffix(var)
                                .and_then(|s| s.trim().strip_suffix('*'))
                                .and_then(|s| s.trim().parse::<f64>().ok())
                                .unwrap_or(f64::NAN);
                        }
                    }
                    if row.iter().any(|v| !v.is_finite()) {
                        return Err(bad(
                            path,
                            n + 1,
                            format!("cannot read the matrix row '{line}'"),
                        ));
                    }
                    m[c] = row;
                    found[6 + c] = true;
                }
            }
        }
        let names = ["rxa", "rya", "gxa", "gya", "bxa", "bya", "ro", "go", "bo"];
        let missing: Vec<&str> = names
            .iter()
            .zip(found)
            .filter(|(_, f)| !f)
            .map(|(n, _)| *n)
            .collect();
        if !missing.is_empty() {
            return Err(TonemapError::Invalid(format!(
                "{}: not a macbethcal file (missing {})",
                path.display(),
                missing.join(", ")
            )));
        }
        let mut gamut_min = [0.0; 3];
        let mut gamut_max = [0.0; 3];
        for c in 0..3 {
            let (x, y) = (&xa[c], &ya[c]);
            if x.windows(2).any(|w| !(w[1] > w[0])) || y.windows(2).any(|w| !(w[1] > w[0])) {
                return Err(TonemapError::Invalid(format!(
                    "{}: the {} curve is not increasing",
                    path.display(),
                    ["red", "green", "blue"][c]
                )));
            }
            gamut_min[c] = x[0] - y[0] * (x[1] - x[0]) / (y[1] - y[0]);
            gamut_max[c] = x[4] + (1.0 - y[4]) * (x[5] - x[4]) / (y[5] - y[4]);
        }
        Ok(MacbethCalibration {
            matrix: Mat3(m),
            xa,
            ya,
            gamut_min,
            gamut_max,
        })
    }

    /// Correct one display colour; `luminance_row` weighs the grey the gamut clip
    /// desaturates toward.
    pub fn apply(&self, c: [f64; 3], luminance_row: [f64; 3]) -> [f64; 3] {
        let v = self.matrix.apply(c);
        let v = clip_between(v, luminance_row, self.gamut_min, self.gamut_max);
        let mut out = [0.0; 3];
        for ch in 0..3 {
            let (x, y) = (&self.xa[ch], &self.ya[ch]);
            let d = v[ch];
            let mut j = 0;
            while j < 4 && x[j + 1] <= d {
                j += 1;
            }
            out[ch] = ((x[j + 1] - d) * y[j] + (d - x[j]) * y[j + 1]) / (x[j + 1] - x[j]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "{\n comment\n}\n\
rxa(i) : select(i,0.01,0.05,0.12,0.26,0.45,0.72);\n\
rya(i) : select(i,0.03,0.09,0.19,0.36,0.58,0.92);\n\
gxa(i) : select(i,0.01,0.05,0.12,0.25,0.44,0.68);\n\
gya(i) : select(i,0.03,0.09,0.19,0.36,0.59,0.92);\n\
bxa(i) : select(i,0.01,0.05,0.11,0.22,0.39,0.60);\n\
bya(i) : select(i,0.03,0.09,0.19,0.36,0.58,0.86);\n\
ro = 0.996481*rn + 0.0330281*gn + -0.0631404*bn ;\n\
go = -0.128683*rn + 1.10867*gn + 0.00853095*bn ;\n\
bo = -0.0483914*rn + -0.0860065*gn + 1.11507*bn ;\n";

    #[test]
    fn parses_and_applies_a_macbethcal_file() {
        let cal = MacbethCalibration::parse(FILE, Path::new("c.cal")).unwrap();
        assert_eq!(cal.matrix.0[0][0], 0.996481);
        assert_eq!(cal.matrix.0[2][1], -0.0860065);
        assert_eq!(cal.ya[2][5], 0.86);
        // A curve point maps exactly (identity matrix aside): x = 0.12 -> 0.19 on red.
        let id = MacbethCalibration {
            matrix: Mat3::IDENTITY,
            ..cal.clone()
        };
        let out = id.apply([0.12, 0.12, 0.11], [0.2, 0.7, 0.1]);
        assert!(
            (out[0] - 0.19).abs() < 1e-12 && (out[2] - 0.19).abs() < 1e-12,
            "{out:?}"
        );
    }

    #[test]
    fn broken_files_name_the_problem() {
        let e = MacbethCalibration::parse("hello\n", Path::new("x.cal")).unwrap_err();
        assert!(e.to_string().contains("missing rxa"), "{e}");
        let bad = FILE.replace("0.01,0.05,0.12,0.26,0.45,0.72", "0.01,0.05");
        let e = MacbethCalibration::parse(&bad, Path::new("x.cal")).unwrap_err();
        assert!(e.to_string().contains("x.cal:4"), "{e}");
        let flat = FILE.replace(
            "0.01,0.05,0.12,0.26,0.45,0.72",
            "0.01,0.05,0.05,0.26,0.45,0.72",
        );
        assert!(MacbethCalibration::parse(&flat, Path::new("x.cal")).is_err());
    }
}
