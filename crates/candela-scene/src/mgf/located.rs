//! An input error with its place (file and line), shared by the translators that read
//! other formats (Radiance scenes, Wavefront OBJ).

use std::fmt;

/// An error at a line of a named file.
#[derive(Debug, Clone, PartialEq)]
pub struct LocatedError {
    /// File name as given.
    pub file: String,
    /// 1-based line (0 when the file could not be read at all).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for LocatedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}

impl std::error::Error for LocatedError {}
