//! The Materials and Geometry Format 1.1 (seed App. B), as the parser library reads it:
//! a streaming parser with colour, material, vertex, object and transform contexts
//! ([`Parser`], [`Handler`]), reduction of curved and composite entities to faces
//! ([`reduce`]), an MGF writer for `mgfilt`-style filtering ([`Writer`]) and scene
//! statistics ([`Stats`]).

// Small fixed-size vector maths reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod context;
pub mod entity;
pub mod error;
pub mod lexer;
pub mod parser;
pub mod reduce;
pub mod stats;
pub mod writer;
pub mod xf;

pub use context::{Material, State, Vertex};
pub use entity::Entity;
pub use error::{ErrorKind, MgfError};
pub use parser::{Handler, Parser, DEFAULT_NQCDIVS};
pub use stats::Stats;
pub use writer::{parse_keep, Writer};

#[cfg(test)]
mod tests;
