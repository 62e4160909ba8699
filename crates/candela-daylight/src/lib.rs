//! Climate-based annual daylight (seed App. A, "Tools for Lighting Design and Analysis"):
//! weather files, sky subdivisions, hourly sky matrices, daylight-coefficient time steps
//! and the annual metrics computed from hourly illuminance, following Radiance's
//! epw2wea, gendaymtx, rfluxmtx and dctimestep and IES LM-83-12.
//!
//! * [`weather`]: EPW, TMY3 and `.wea` readers (site, hourly direct and diffuse values);
//! * [`patches`]: Tregenza and Reinhart sky patches numbered as `reinhart.cal`;
//! * [`sky_matrix`]: gendaymtx's Perez sky matrix;
//! * [`matrix`]: Radiance matrix files (read and write);
//! * [`timestep`]: dctimestep's coefficient-matrix × sky-matrix product;
//! * [`metrics`]: DA, sDA, ASE, UDI and the daylight factor.

#![warn(missing_docs)]

pub mod matrix;
pub mod metrics;
pub mod patches;
pub mod sky_matrix;
pub mod timestep;
pub mod weather;
