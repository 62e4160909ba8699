//! Typed errors of the display crate.

use thiserror::Error;

/// What went wrong while making a picture for a display.
#[derive(Debug, Error)]
pub enum DisplayError {
    /// An option outside its range (named, with the value and the range).
    #[error("{0}")]
    Option(String),
    /// Reading or writing an image failed.
    #[error(transparent)]
    Image(#[from] candela_image::ImageError),
    /// The tone mapper refused the picture.
    #[error(transparent)]
    Tonemap(#[from] candela_tonemap::TonemapError),
    /// The JPEG or PNG encoder failed.
    #[error("encoding failed: {0}")]
    Encode(String),
}

/// Result alias of the display crate.
pub type Result<T> = std::result::Result<T, DisplayError>;
