//! Typed errors of the display simulations ([`crate::dual`], [`crate::two_layer`]).

use std::path::PathBuf;

use thiserror::Error;

/// What went wrong while simulating a dual-modulation display or a two-layer viewer.
#[derive(Debug, Error)]
pub enum SimError {
    /// An option outside its range: the option, the value given and what is allowed.
    #[error("{option} {value}: {allowed}")]
    Option {
        /// The option's name, e.g. `--lcd-contrast`.
        option: &'static str,
        /// The value as given.
        value: String,
        /// What the option accepts.
        allowed: String,
    },
    /// A point-spread-function file that does not parse (file, line, reason).
    #[error("{}: line {line}: {why}", path.display())]
    PsfFile {
        /// The file.
        path: PathBuf,
        /// Line number (1-based; 0 for the whole file).
        line: usize,
        /// What is wrong there.
        why: String,
    },
    /// The picture cannot be shown: no light at all, or a size the model refuses.
    #[error("{0}")]
    Picture(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// Reading or writing an image failed.
    #[error(transparent)]
    Image(#[from] candela_image::ImageError),
    /// Encoding a PNG failed.
    #[error("{}: PNG encoding failed: {why}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        why: String,
    },
}

impl SimError {
    /// An option error.
    pub fn option(option: &'static str, value: impl ToString, allowed: impl Into<String>) -> Self {
        SimError::Option {
            option,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// Result alias of the display simulations.
pub type SimResult<T> = std::result::Result<T, SimError>;
