//! Climate-based annual daylight (seed App. A, "Tools for Lighting Design and Analysis"):
//! weather files, sky subdivisions, hourly sky matrices and the annual metrics computed
//! from hourly illuminance.
