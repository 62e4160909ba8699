//! Light probes for image-based lighting: environment maps in four layouts, mirror-ball
//! photographs unwrapped into them, and the photometry of a probe.
//!
//! ```text
//! mirror-ball photo(s) ─► detect (or --ball) ─► mirror_ball::unwrap ─┐
//!                                                                   ├─► EnvMap ─► resample (any layout, rotated)
//! latlong / angular / cube / octahedral picture ─► EnvMap::new ─────┘        └─► info (lux, sun, range)
//! ```
//!
//! Conventions, shared with the renderer's environment light: world directions x east,
//! y north, z up (Radiance); the layouts are described in [`layout`]. Rotations turn the
//! map about +z counter-clockwise seen from above.

#![warn(missing_docs)]

pub mod detect;
pub mod error;
pub mod info;
pub mod layout;
pub mod map;
pub mod mirror_ball;
pub mod resample;
pub mod vector;

pub use detect::{find_ball, Detection};
pub use error::{ProbeError, Result};
pub use info::{analyze, BrightRegion, Illuminance, InfoOptions, ProbeInfo};
pub use layout::{infer_layout, Geometry, Layout, CUBE_FACES};
pub use map::EnvMap;
pub use mirror_ball::{unwrap, Ball, BallMapping, BallPhoto, BlendOptions, Camera, Frame};
pub use resample::{output_geometry, resample, Progress, ResampleOptions};
