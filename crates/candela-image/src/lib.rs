//! HDR images for Candela: one [`Image`] model with colorimetry, photometric scale,
//! exposure, view and provenance, and readers and writers for the HDR formats of the
//! seed's "Image Representation" notes.

pub mod colorimetry;
pub mod compare;
mod dispatch;
pub mod error;
pub mod image;
pub mod io;
pub mod ldr;
pub mod openexr;
pub mod pfm;
pub mod radiance;
pub mod reproject;
mod runs;
pub mod stats;
pub mod tiff;
pub mod view;

pub use colorimetry::{Adaptation, Colorimetry};
pub use error::{ErrorKind, ImageError, Position, Result};
pub use image::{Channels, Image, MAX_DIMENSION, MAX_PIXELS};
pub use view::{Projection, View, ViewType};

#[cfg(test)]
pub(crate) mod test_support {
    //! Shared by the decoders' unit tests.

    /// Call `check` on `flips` deterministic byte changes of `good` (from `seed`), and on
    /// a truncation of it: the decoders must return errors, never panic, on both.
    pub fn for_each_mutant(good: &[u8], seed: u64, flips: usize, mut check: impl FnMut(&[u8])) {
        let mut bytes = good.to_vec();
        let mut s = seed;
        for _ in 0..flips {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let i = (s >> 33) as usize % bytes.len();
            bytes[i] = (s >> 17) as u8;
        }
        check(&bytes);
        check(&bytes[..(seed as usize) % bytes.len()]);
    }
}
