//! Errors of the tone-mapping operators.

use thiserror::Error;

/// What went wrong.
#[derive(Debug, Error)]
pub enum TonemapError {
    /// The picture's colorimetry, view or data could not be used.
    #[error(transparent)]
    Image(#[from] candela_image::ImageError),
    /// A colour conversion failed (degenerate primaries).
    #[error(transparent)]
    Color(#[from] candela_color::ColorError),
    /// An option is out of range.
    #[error("{0}")]
    Invalid(String),
}

/// Result with [`TonemapError`].
pub type Result<T> = std::result::Result<T, TonemapError>;
