//! Reading spectra from two-column text (`wavelength_nm,value` per line), the form
//! spectrometers and published tables export. `#` starts a comment; one header line
//! before the numbers is allowed; fields may be separated by commas, semicolons,
//! tabs or spaces.

use thiserror::Error;

use crate::error::ColorError;
use crate::spectrum::Spectrum;

/// Why a spectrum text did not parse, with the 1-based line it happened on.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SpectrumTextError {
    /// A line without two fields.
    #[error("line {line}: expected 'wavelength,value', got '{text}'")]
    MissingField { line: usize, text: String },
    /// A field that is not a number (after the first data line).
    #[error("line {line}: '{text}' is not a number")]
    NotANumber { line: usize, text: String },
    /// No data lines at all.
    #[error("no 'wavelength,value' lines found")]
    Empty,
    /// The numbers do not make a valid spectrum (order, sign, NaN).
    #[error("{0}")]
    Invalid(#[from] ColorError),
}

/// Parse a two-column spectrum from text.
pub fn parse_spectrum_text(text: &str) -> Result<Spectrum, SpectrumTextError> {
    let mut wl = Vec::new();
    let mut vals = Vec::new();
    let mut header_seen = false;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut fields = line.split([',', ' ', '\t', ';']).filter(|f| !f.is_empty());
        let (Some(a), Some(b)) = (fields.next(), fields.next()) else {
            return Err(SpectrumTextError::MissingField {
                line: i + 1,
                text: line.chars().take(80).collect(),
            });
        };
        match (a.parse::<f64>(), b.parse::<f64>()) {
            (Ok(w), Ok(v)) => {
                wl.push(w);
                vals.push(v);
            }
            _ if wl.is_empty() && !header_seen => header_seen = true,
            (Err(_), _) => {
                return Err(SpectrumTextError::NotANumber {
                    line: i + 1,
                    text: a.chars().take(40).collect(),
                })
            }
            (_, Err(_)) => {
                return Err(SpectrumTextError::NotANumber {
                    line: i + 1,
                    text: b.chars().take(40).collect(),
                })
            }
        }
    }
    if wl.is_empty() {
        return Err(SpectrumTextError::Empty);
    }
    Ok(Spectrum::new(wl, vals)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn reads_header_comments_and_separators() {
        let s = parse_spectrum_text("# lamp\nnm;W\n400;1\n500\t2 # peak\n600, 3\n").unwrap();
        assert_eq!(s.wavelengths(), &[400.0, 500.0, 600.0]);
        assert_eq!(s.values(), &[1.0, 2.0, 3.0]);
    }

    #[test]
    fn errors_name_the_line() {
        assert_eq!(
            parse_spectrum_text("400,1\n500,x\n"),
            Err(SpectrumTextError::NotANumber {
                line: 2,
                text: "x".into()
            })
        );
        assert!(matches!(
            parse_spectrum_text("400\n"),
            Err(SpectrumTextError::MissingField { line: 1, .. })
        ));
        assert_eq!(
            parse_spectrum_text("# nothing\n"),
            Err(SpectrumTextError::Empty)
        );
        assert!(matches!(
            parse_spectrum_text("500,1\n400,1\n"),
            Err(SpectrumTextError::Invalid(_))
        ));
        assert!(matches!(
            parse_spectrum_text("-3,1\n400,1\n"),
            Err(SpectrumTextError::Invalid(_))
        ));
        assert!(matches!(
            parse_spectrum_text("400,nan\n500,1\n"),
            Err(SpectrumTextError::Invalid(_))
        ));
    }

    proptest! {
        #[test]
        fn never_panics_on_arbitrary_text(text in "\\PC{0,400}") {
            let _ = parse_spectrum_text(&text);
        }

        #[test]
        fn never_panics_on_numeric_garbage(lines in prop::collection::vec(
            ("[-+]?[0-9]{0,4}(\\.[0-9]{0,3})?(e[-+]?[0-9]{1,3})?", "[-+]?[0-9]{0,4}(\\.[0-9]{0,3})?|inf|NaN|x"), 0..40)) {
            let text: String = lines.iter().map(|(a, b)| format!("{a},{b}\n")).collect();
            if let Ok(s) = parse_spectrum_text(&text) {
                prop_assert!(s.wavelengths().windows(2).all(|w| w[0] < w[1]));
            }
        }
    }
}
