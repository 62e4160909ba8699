//! Scene input for Candela (seed App. A and App. B): the Materials and Geometry Format
//! 1.1, luminaire photometry (IES LM-63, EULUMDAT), CIE skies with the sun, and the Perez
//! all-weather sky of gendaylit.

pub mod ies;
pub mod mgf;
pub mod perez;
pub mod sky;
