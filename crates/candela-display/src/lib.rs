//! HDR pictures for HDR screens and displays, on top of `candela-image` and
//! `candela-tonemap`:
//!
//! * [`gainmap`]: gain-map JPEG writing (ISO 21496-1 binary metadata, Adobe `hdrgm`
//!   XMP, CIPA DC-007 MPF index) — the SDR base is Candela's own tone-mapped rendition,
//!   the gain map carries log2(HDR / SDR); the reader lives in
//!   [`candela_image::ldr::gainmap`], so every `read` of such a file gives HDR. The
//!   format is today's form of the seed's App. E JPEG extension layer.
//! * [`hdr_png`]: 16-bit PNG with a `cICP` chunk (PNG third edition §11.3.2.6) for
//!   ITU-R BT.2100 PQ and HLG.

pub mod dual;
pub mod error;
pub mod fidelity;
pub mod gainmap;
pub mod hdr_png;
pub mod sim_error;
pub mod two_layer;

pub use error::{DisplayError, Result};
