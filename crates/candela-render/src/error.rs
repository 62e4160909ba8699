//! Errors of scene loading and rendering.

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The MGF input (its message names file and line).
    #[error("{0}")]
    Mgf(candela_scene::mgf::MgfError),
    /// A colour computation (unknown illuminant name, singular space).
    #[error("colour: {0}")]
    Colour(candela_color::ColorError),
    /// Options that cannot work together or values out of range.
    #[error("{0}")]
    Options(String),
    /// Writing the picture.
    #[error("{0}")]
    Image(#[from] candela_image::ImageError),
}

/// Result with a [`RenderError`].
pub type Result<T> = std::result::Result<T, RenderError>;
