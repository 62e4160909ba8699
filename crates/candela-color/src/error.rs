//! Typed errors of the colour core.

use thiserror::Error;

/// Everything that can go wrong in `candela-color`: bad spectra, bad names, bad numbers.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ColorError {
    /// A wavelength grid that is empty, not increasing, negative or not finite.
    #[error("invalid wavelength grid: {0}")]
    InvalidGrid(String),
    /// Wavelength and value lists of different lengths.
    #[error("spectrum has {wavelengths} wavelengths but {values} values")]
    LengthMismatch { wavelengths: usize, values: usize },
    /// A value that must be a finite number is NaN or infinite.
    #[error("{what} must be a finite number, got {value}")]
    NotFinite { what: String, value: f64 },
    /// A value outside the range where the quantity is defined.
    #[error("{what} = {value} is out of range ({range})")]
    OutOfRange {
        what: String,
        value: f64,
        range: String,
    },
    /// A spectrum that does not overlap the colour-matching functions at all.
    #[error("spectrum {lo}..{hi} nm does not overlap the observer's range {cmf_lo}..{cmf_hi} nm")]
    NoOverlap {
        lo: f64,
        hi: f64,
        cmf_lo: f64,
        cmf_hi: f64,
    },
    /// A name (colour space, illuminant, adaptation transform, ...) that is not known.
    #[error("unknown {kind} '{name}' (known: {known})")]
    UnknownName {
        kind: &'static str,
        name: String,
        known: String,
    },
    /// A matrix that cannot be inverted (degenerate primaries or white).
    #[error("singular matrix: {0}")]
    Singular(String),
    /// An embedded data table that failed to parse (a build defect, reported rather than hidden).
    #[error("data table {table}, line {line}: {message}")]
    Data {
        table: &'static str,
        line: usize,
        message: String,
    },
}

/// Result alias of the colour core.
pub type Result<T> = std::result::Result<T, ColorError>;

/// Check that `value` is finite, naming it in the error.
pub(crate) fn finite(what: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ColorError::NotFinite {
            what: what.to_string(),
            value,
        })
    }
}

/// The lookup key of a user-typed name: lower case, letters and digits only, so
/// "Rec.2020", "rec2020" and "REC-2020" all match.
pub(crate) fn name_key(name: &str) -> String {
    name.chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .map(|c| c.to_ascii_lowercase())
        .collect()
}
