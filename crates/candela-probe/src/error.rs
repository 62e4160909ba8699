//! Typed errors of the probe crate: every refusal says what was found and what to do.

use std::path::PathBuf;

use thiserror::Error;

use crate::layout::Layout;

/// Why a probe operation refused its input.
#[derive(Debug, Error)]
pub enum ProbeError {
    /// Reading, decoding or labelling the image failed.
    #[error(transparent)]
    Image(#[from] candela_image::ImageError),
    /// The picture's size does not fit the layout.
    #[error("a {layout} map must be {need}; this one is {width} x {height} (ratio {ratio:.3}:1)")]
    BadShape {
        /// The layout asked for.
        layout: Layout,
        /// What that layout needs.
        need: &'static str,
        /// Width found.
        width: u32,
        /// Height found.
        height: u32,
        /// Width over height.
        ratio: f64,
    },
    /// Too few pixels to hold a map of directions.
    #[error(
        "a {width} x {height} picture is too small for a {layout} map (it needs at least {need})"
    )]
    TooSmall {
        /// The layout asked for.
        layout: Layout,
        /// What that layout needs at least.
        need: &'static str,
        /// Width found.
        width: u32,
        /// Height found.
        height: u32,
    },
    /// The picture's shape matches no layout.
    #[error("cannot tell the layout of a {width} x {height} picture (ratio {ratio:.3}:1): latlong maps are 2:1, cube maps 1:6 (six faces stacked), angular and octahedral maps square; give --from")]
    UnknownLayout {
        /// Width found.
        width: u32,
        /// Height found.
        height: u32,
        /// Width over height.
        ratio: f64,
    },
    /// Pixels that are not numbers or infinite.
    #[error("{count} pixel value(s) are NaN or infinite (the first at x = {x}, y = {y} from the top); a map must hold finite radiances")]
    NonFinite {
        /// How many values.
        count: usize,
        /// Column of the first.
        x: u32,
        /// Row of the first (from the top).
        y: u32,
    },
    /// The ball circle leaves the picture or is degenerate.
    #[error("the ball at x = {x}, y = {y} with radius {radius} {problem} of the {width} x {height} picture")]
    BallOutside {
        /// Centre column (pixels from the left edge).
        x: f64,
        /// Centre row (pixels from the top edge).
        y: f64,
        /// Radius in pixels.
        radius: f64,
        /// What is wrong ("reaches 12.0 px beyond the right edge").
        problem: String,
        /// Picture width.
        width: u32,
        /// Picture height.
        height: u32,
    },
    /// Automatic ball finding was not sure.
    #[error("cannot find the mirror ball automatically: {0}; give it with --ball X,Y,R (pixels, y from the top)")]
    BallNotFound(String),
    /// An option value is out of range or malformed.
    #[error("{0}")]
    BadOption(String),
    /// An error about a named file.
    #[error("{}: {inner}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What went wrong with it.
        inner: Box<ProbeError>,
    },
}

impl ProbeError {
    /// Attach the file the error is about (the innermost name wins, and image errors
    /// that already name a file keep theirs).
    pub fn in_file(self, path: impl Into<PathBuf>) -> ProbeError {
        match self {
            ProbeError::InFile { .. } => self,
            ProbeError::Image(e) if e.path.is_some() => ProbeError::Image(e),
            other => ProbeError::InFile {
                path: path.into(),
                inner: Box::new(other),
            },
        }
    }
}

/// Result alias of the probe crate.
pub type Result<T> = std::result::Result<T, ProbeError>;
