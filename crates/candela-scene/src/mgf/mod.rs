//! The Materials and Geometry Format 1.1 (seed App. B), as the parser library reads it:
//! a streaming parser with colour, material, vertex, object and transform contexts
//! ([`Parser`], [`Handler`]), reduction of curved and composite entities to faces
//! ([`reduce`]), an MGF writer for `mgfilt`-style filtering ([`Writer`]) and scene
//! statistics ([`Stats`]), and the translators to and from Radiance scene files
//! ([`to_rad`], [`from_rad`]) and from Wavefront OBJ ([`obj`]).

// Small fixed-size vector maths reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod context;
pub mod entity;
pub mod error;
pub mod from_rad;
pub mod lexer;
pub mod located;
pub mod obj;
pub mod parser;
pub mod rad_color;
pub mod readahead;
pub mod reduce;
pub mod stats;
pub mod to_rad;
pub mod writer;
pub mod xf;

pub use context::{Material, State, Vertex};
pub use entity::Entity;
pub use error::{ErrorKind, MgfError};
pub use from_rad::{rad_to_mgf, FromRad, RadError, RadUnit};
pub use obj::{obj_to_mgf, ObjError};
pub use parser::{Handler, Parser, DEFAULT_NQCDIVS};
pub use stats::Stats;
pub use to_rad::{ToRad, ToRadOptions};
pub use writer::{parse_keep, Writer};

#[cfg(test)]
mod tests;
#[cfg(test)]
mod translate_tests;
