//! Candela's renderer: physically based path tracing of MGF scenes in physical units
//! (radiance in W/sr/m^2 with Radiance's 179 lm/W white), with spectral prefiltering to
//! the rendering space (seed App. C), IES luminaires, CIE skies and sun, and Radiance
//! views.

pub mod ambient;
pub mod bvh;
pub mod coefficients;
pub mod colour;
pub mod denoise;
pub mod depth;
pub mod emitter_shape;
pub mod envmap;
pub mod error;
pub mod geometry;
pub mod instance;
pub mod integrator;
pub mod light;
pub mod loader;
pub mod material;
pub mod math;
pub mod medium;
pub mod quadric;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod sensor;
pub mod sky_setup;
pub mod spectral;
pub mod surface;
pub mod tiles;
pub mod triangulate;
pub mod workplane;

pub use error::{RenderError, Result};
pub use integrator::Settings;
pub use loader::{load_file, load_str, ColourChoice, LoadOptions};
pub use render::{render, RenderOptions, Rendered};
pub use scene::Scene;
