//! Tone reproduction for Candela: the histogram-adjustment operator with human
//! visibility of seed App. F (Ward Larson, Rushmeier and Piatko 1997) — foveal
//! adaptation histogram, linear and human contrast ceilings, veiling glare, mesopic
//! colour loss, acuity loss — the display model, and the classic operators of the
//! seed's "Image Display" notes.

// Tests are written `!(x > 0.0)` on purpose: NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod acuity;
pub mod calibration;
pub mod display;
pub mod error;
pub mod falsecolor;
pub mod foveal;
pub mod histogram;
pub mod histogram_adjust;
pub mod mesopic;
pub mod operators;
pub mod pixel_pass;
pub mod point_samples;
pub mod veil;
pub mod vision;

pub use display::Display;
pub use error::{Result, TonemapError};
pub use histogram::DisplayRange;
pub use histogram_adjust::{
    histogram_adjust, histogram_adjust_calibrated, histogram_adjust_owned, Constants, Options,
    Report,
};
