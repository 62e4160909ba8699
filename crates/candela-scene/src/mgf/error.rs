//! Typed MGF errors: the parser library's error categories (seed App. B, `mg_load`).

use std::fmt;

/// The parser library's error categories (`MG_EUNK` .. `MG_ECNTXT`, less the memory and seek
/// errors that Rust reports as I/O).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// `MG_EUNK`: unknown entity (only when unknown entities are refused).
    UnknownEntity,
    /// `MG_EARGC`: wrong number of arguments.
    ArgCount,
    /// `MG_ETYPE`: argument type error (a number expected, a name expected).
    ArgType,
    /// `MG_EILL`: illegal argument value.
    IllegalValue,
    /// `MG_EUNDEF`: undefined reference (vertex, colour or material name).
    Undefined,
    /// `MG_ENOFILE`: cannot open input file.
    NoFile,
    /// `MG_EINCL`: error in an included file (the inner error is attached).
    Include,
    /// `MG_EBADMAT`: bad material specification.
    BadMaterial,
    /// `MG_ELINE`: input line too long (4096 characters with continuations).
    LineTooLong,
    /// `MG_ECNTXT`: unmatched context close (or a context left open at the end of a file).
    Context,
    /// Reading failed after the file was opened (`MG_ESEEK` and friends).
    Io,
}

impl ErrorKind {
    /// The parser library's message for this category (`mg_err`).
    pub fn message(self) -> &'static str {
        match self {
            ErrorKind::UnknownEntity => "Unknown entity",
            ErrorKind::ArgCount => "Wrong number of arguments",
            ErrorKind::ArgType => "Argument type error",
            ErrorKind::IllegalValue => "Illegal argument value",
            ErrorKind::Undefined => "Undefined reference",
            ErrorKind::NoFile => "Cannot open input file",
            ErrorKind::Include => "Error in included file",
            ErrorKind::BadMaterial => "Bad material specification",
            ErrorKind::LineTooLong => "Input line too long",
            ErrorKind::Context => "Unmatched context close",
            ErrorKind::Io => "Input read error",
        }
    }
}

/// An MGF error with its place: file, line and the offending text.
#[derive(Debug, Clone, PartialEq)]
pub struct MgfError {
    /// Category.
    pub kind: ErrorKind,
    /// File name as given (or `<string>`), empty until the parser fills it in.
    pub file: String,
    /// 1-based line number where the entity starts (0 when not known).
    pub line: usize,
    /// The offending entity text, or a detail such as the file that could not be opened.
    pub text: String,
    /// For `Include`: the error inside the included file.
    pub inner: Option<Box<MgfError>>,
}

impl MgfError {
    /// An error of `kind` whose place the parser fills in later.
    pub fn new(kind: ErrorKind) -> MgfError {
        MgfError {
            kind,
            file: String::new(),
            line: 0,
            text: String::new(),
            inner: None,
        }
    }

    /// Same, with a detail text.
    pub fn with_text(kind: ErrorKind, text: impl Into<String>) -> MgfError {
        MgfError {
            text: text.into(),
            ..MgfError::new(kind)
        }
    }

    /// The innermost error (follows `Include` chains).
    pub fn root(&self) -> &MgfError {
        match &self.inner {
            Some(e) => e.root(),
            None => self,
        }
    }
}

impl From<ErrorKind> for MgfError {
    fn from(kind: ErrorKind) -> MgfError {
        MgfError::new(kind)
    }
}

impl fmt::Display for MgfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(inner) = &self.inner {
            writeln!(f, "{inner}")?;
        }
        write!(f, "{}:{}: {}", self.file, self.line, self.kind.message())?;
        if !self.text.is_empty() {
            write!(f, ": {}", self.text)?;
        }
        Ok(())
    }
}

impl std::error::Error for MgfError {}

/// Result with an [`MgfError`].
pub type Result<T> = std::result::Result<T, MgfError>;
