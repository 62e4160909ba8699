//! Colour science for Candela: spectra, CIE observers, illuminants, chromaticity and
//! uniform colour spaces, RGB spaces, chromatic adaptation, colour difference,
//! photometry, and spectral prefiltering for RGB rendering (seed App. B §6.1.2, App. C).
//!
//! Conventions: XYZ triples are `[f64; 3]`; relative colorimetry normalises the white to
//! Y = 1; absolute quantities keep their radiometric units (W/sr/m²/nm for spectral
//! radiance, giving cd/m² as 683 × Y).

// Index loops over 3x3 matrices read more clearly in tests than iterator chains.
#![cfg_attr(test, allow(clippy::needless_range_loop))]

pub mod adaptation;
pub mod cct;
pub mod chromaticity;
pub mod colorchecker;
pub mod data;
pub mod delta_e;
pub mod error;
pub mod experiment;
pub mod illuminant;
pub mod matrix;
pub mod mgf_color;
pub mod observer;
pub mod photometry;
pub mod prefilter;
pub mod rgb_space;
pub mod spectrum;
pub mod spectrum_csv;
pub mod transfer;
pub mod working_space;

pub use adaptation::Cat;
pub use delta_e::DeltaE;
pub use error::{ColorError, Result};
pub use matrix::Mat3;
pub use mgf_color::MgfColor;
pub use observer::Observer;
pub use prefilter::Prefilter;
pub use rgb_space::RgbSpace;
pub use spectrum::{Extrapolation, Grid, Spectrum};
pub use transfer::Transfer;

/// CIE XYZ tristimulus value.
pub type Xyz = [f64; 3];
/// CIE 1931 (x, y) chromaticity.
pub type Xy = [f64; 2];
/// CIE 1976 L*a*b*.
pub type Lab = [f64; 3];
