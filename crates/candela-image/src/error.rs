//! Typed errors of the image crate: every decoder failure names the file and the place.

use std::path::PathBuf;

use thiserror::Error;

/// Where in a file something went wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Position {
    /// Unknown or whole-file.
    None,
    /// A byte offset from the start of the file.
    Byte(u64),
    /// A header line (1-based).
    Line(usize),
    /// A scanline (0-based, in file order).
    Scanline(usize),
}

impl std::fmt::Display for Position {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Position::None => Ok(()),
            Position::Byte(b) => write!(f, " at byte {b}"),
            Position::Line(l) => write!(f, " at header line {l}"),
            Position::Scanline(s) => write!(f, " at scanline {s}"),
        }
    }
}

/// What kind of failure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ErrorKind {
    /// The bytes do not start the way the format requires.
    BadMagic,
    /// The file ends before the data it announces.
    Truncated,
    /// A malformed header, resolution line, tag or run.
    Malformed,
    /// Dimensions of zero or beyond [`crate::MAX_PIXELS`].
    BadDimensions,
    /// A valid file using a feature this reader does not handle.
    Unsupported,
    /// The image cannot be written in the requested format or options.
    CannotEncode,
    /// The operating system refused a read or write.
    Io,
}

/// An image error: the kind, a message, the file (when known) and the position.
#[derive(Debug, Clone, Error, PartialEq, Eq)]
#[error("{}{message}{position}", path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
pub struct ImageError {
    /// What kind of failure.
    pub kind: ErrorKind,
    /// What went wrong, for people.
    pub message: String,
    /// The file, once known.
    pub path: Option<PathBuf>,
    /// Where in the file.
    pub position: Position,
}

impl ImageError {
    /// A new error without file name.
    pub fn new(kind: ErrorKind, message: impl Into<String>, position: Position) -> ImageError {
        ImageError {
            kind,
            message: message.into(),
            path: None,
            position,
        }
    }

    /// Attach the file name (the innermost one wins).
    pub fn in_file(mut self, path: impl Into<PathBuf>) -> ImageError {
        if self.path.is_none() {
            self.path = Some(path.into());
        }
        self
    }

    /// A truncation error at a byte offset.
    pub fn truncated(what: &str, offset: u64) -> ImageError {
        ImageError::new(
            ErrorKind::Truncated,
            format!("file ends inside {what}"),
            Position::Byte(offset),
        )
    }

    /// A malformed-data error.
    pub fn malformed(message: impl Into<String>, position: Position) -> ImageError {
        ImageError::new(ErrorKind::Malformed, message, position)
    }

    /// An I/O error.
    pub fn io(e: &std::io::Error) -> ImageError {
        ImageError::new(ErrorKind::Io, e.to_string(), Position::None)
    }
}

/// Result alias of the image crate.
pub type Result<T> = std::result::Result<T, ImageError>;
