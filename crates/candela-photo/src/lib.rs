//! HDR photography for Candela: bracketed LDR exposures in, one scene-referred linear
//! [`candela_image::Image`] out.
//!
//! The pipeline follows the seed's "Image-based Techniques / High dynamic-range
//! photography" notes (auto-bracketing, alignment, response recovery after Mitsunaga and
//! Nayar, recombination, optional lens flare removal, as Photosphere and hdrgen do):
//!
//! 1. [`frame`]: read 8/16-bit PNG, JPEG or TIFF exposures as camera codes, with their
//!    [`exif`] exposure data; [`exposure`]: their exposure from Exif, a list file or
//!    assumed stops, sorted and checked for consistency.
//! 2. [`align`]: median threshold bitmap translation search (Ward 2003).
//! 3. [`response`]: the camera response — by default per channel the best of a
//!    Mitsunaga–Nayar 1999 polynomial and natural cubic regression splines by
//!    cross-validation; also Debevec–Malik 1997 and Robertson et al. 2003; `.rsp` files.
//! 4. [`merge`]: certainty-weighted average of linearised exposures, with the camera
//!    [`noise`] model the response fits share.
//! 5. [`ghost`]: variance-based ghost regions filled from one frame.
//! 6. [`flare`]: point-spread-function estimate and subtraction of scattered light.
//! 7. [`calibrate`]: absolute luminance (cd/m² per unit) from a measurement or from
//!    ISO, aperture and time; [`chart`]: colour calibration from a photographed Macbeth
//!    ColorChecker (tone curves and a matrix, `macbethcal`'s `.cal` form).
//!
//! [`simulate`] is the simulated camera the test suites use as ground truth.

// The numeric kernels index several parallel arrays by one counter.
#![allow(clippy::needless_range_loop)]

pub mod align;
pub mod calibrate;
pub mod chart;
pub mod chart_detect;
pub mod error;
pub mod exif;
pub mod exposure;
pub mod flare;
pub mod frame;
pub mod ghost;
mod linalg;
pub mod merge;
pub mod noise;
pub mod response;
pub mod simulate;

pub use error::{PhotoError, Result};
pub use frame::{Codes, Frame};
pub use response::{Curve, Response};
