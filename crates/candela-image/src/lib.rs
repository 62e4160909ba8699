//! HDR images for Candela: one [`Image`] model with colorimetry, photometric scale,
//! exposure, view and provenance, and readers and writers for the HDR formats of the
//! seed's "Image Representation" notes.

pub mod compare;
pub mod error;
pub mod image;
pub mod io;
pub mod ldr;
pub mod openexr;
pub mod pfm;
pub mod radiance;
pub mod stats;
pub mod tiff;

pub use error::{ErrorKind, ImageError, Position, Result};
pub use image::{Channels, Colorimetry, Image, MAX_DIMENSION, MAX_PIXELS};
