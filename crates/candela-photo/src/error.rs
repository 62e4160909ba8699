//! Typed errors of the photography crate: each names the file (when there is one) and
//! what is wrong with it or with the set of exposures.

use std::path::PathBuf;

use candela_image::ImageError;
use thiserror::Error;

/// What went wrong while building an HDR image from exposures.
#[derive(Debug, Error)]
pub enum PhotoError {
    /// A file could not be read or decoded (the image crate's error names it).
    #[error(transparent)]
    Image(#[from] ImageError),
    /// A file is readable but unusable as an exposure (an HDR file, no pixels, ...).
    #[error("{}: {message}", path.display())]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A file's exposure time is missing or invalid.
    #[error("{}: {message}", path.display())]
    MissingExposure {
        /// The file.
        path: PathBuf,
        /// What is missing.
        message: String,
    },
    /// A malformed line of an exposure list or a response file.
    #[error("{}:{line}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The exposures do not form a usable bracket (too few, sizes differ, exposure
    /// order contradicts brightness, every pixel clipped, ...).
    #[error("{0}")]
    Set(String),
    /// An option value is out of range for the data (a calibration pixel outside the
    /// image, a non-positive luminance, ...).
    #[error("{0}")]
    Argument(String),
    /// A colour chart could not be located, sampled or fitted.
    #[error(transparent)]
    Chart(#[from] crate::chart::ChartError),
    /// The response could not be recovered from these exposures.
    #[error("response recovery failed: {0}")]
    Response(String),
}

impl PhotoError {
    /// An unusable input file.
    pub fn input(path: impl Into<PathBuf>, message: impl Into<String>) -> PhotoError {
        PhotoError::Input {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Result alias of the photography crate.
pub type Result<T> = std::result::Result<T, PhotoError>;
