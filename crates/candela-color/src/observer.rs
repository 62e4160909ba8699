//! CIE standard observers and tristimulus integration (seed App. C Eq. 1).

use std::sync::OnceLock;

use crate::data;
use crate::error::{ColorError, Result};
use crate::spectrum::{Extrapolation, Grid, Spectrum};
use crate::Xyz;

/// A CIE standard colorimetric observer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Observer {
    /// CIE 1931 2-degree observer (the one MGF and App. C use).
    Cie1931TwoDegree,
    /// CIE 1964 10-degree supplementary observer.
    Cie1964TenDegree,
}

/// Colour-matching functions x̄, ȳ, z̄ on a uniform grid.
#[derive(Debug, Clone)]
pub struct Cmfs {
    grid: Grid,
    /// x̄, ȳ, z̄ interleaved per wavelength, for cache-friendly integration.
    xyz: Vec<[f64; 3]>,
}

impl Cmfs {
    fn from_table(t: &data::Table) -> Cmfs {
        let start = t.wavelengths[0];
        let step = t.wavelengths[1] - start;
        let grid = Grid::new(start, *t.wavelengths.last().unwrap(), step)
            .expect("CMF table grid is valid");
        let xyz = (0..t.wavelengths.len())
            .map(|i| [t.values[0][i], t.values[1][i], t.values[2][i]])
            .collect();
        Cmfs { grid, xyz }
    }

    /// The wavelength grid of the tables (360..830 nm, 1 nm).
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// x̄, ȳ, z̄ at each grid wavelength.
    pub fn table(&self) -> &[[f64; 3]] {
        &self.xyz
    }

    /// One function (0 = x̄, 1 = ȳ, 2 = z̄) as a spectrum.
    pub fn component(&self, k: usize) -> Spectrum {
        Spectrum::new(
            self.grid.wavelengths(),
            self.xyz.iter().map(|v| v[k]).collect(),
        )
        .expect("CMF grid is valid")
    }

    /// Σ v(λ) x̄(λ) Δλ etc. for values already sampled on [`Cmfs::grid`].
    ///
    /// This is the discrete form of Eq. 1 used by CIE 015 for 1 nm data. Panics only if
    /// `values` has the wrong length, which is a programming error.
    #[inline]
    pub fn integrate_sampled(&self, values: &[f64]) -> Xyz {
        assert_eq!(
            values.len(),
            self.xyz.len(),
            "values must be on the CMF grid"
        );
        let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
        for (v, c) in values.iter().zip(&self.xyz) {
            x += v * c[0];
            y += v * c[1];
            z += v * c[2];
        }
        let d = self.grid.step();
        [x * d, y * d, z * d]
    }

    /// Unnormalised tristimulus values of an emission spectrum (Eq. 1 with ρ = 1):
    /// the spectrum is resampled onto the CMF grid, zero outside its range.
    ///
    /// For a spectral radiance in W/(sr·m²·nm), `683 * Y` is luminance in cd/m².
    pub fn xyz_of(&self, s: &Spectrum) -> Result<Xyz> {
        self.check_overlap(s)?;
        Ok(self.integrate_sampled(&s.sample(&self.grid, Extrapolation::Zero)))
    }

    /// Tristimulus values of a reflectance (or transmittance) under an illuminant,
    /// normalised so the perfect reflector has Y = 1 (Eq. 1 divided by the white's Y).
    ///
    /// Both spectra are resampled onto the CMF grid with constant extrapolation past
    /// their measured ends, the CIE 015 practice for truncated tables.
    pub fn xyz_reflective(&self, reflectance: &Spectrum, illuminant: &Spectrum) -> Result<Xyz> {
        self.check_overlap(reflectance)?;
        self.check_overlap(illuminant)?;
        let r = reflectance.sample(&self.grid, Extrapolation::Constant);
        let i = illuminant.sample(&self.grid, Extrapolation::Constant);
        let ri: Vec<f64> = r.iter().zip(&i).map(|(a, b)| a * b).collect();
        let white = self.integrate_sampled(&i);
        if white[1] <= 0.0 {
            return Err(ColorError::OutOfRange {
                what: "illuminant luminance".into(),
                value: white[1],
                range: "> 0".into(),
            });
        }
        let xyz = self.integrate_sampled(&ri);
        Ok([xyz[0] / white[1], xyz[1] / white[1], xyz[2] / white[1]])
    }

    /// White point of an illuminant, normalised to Y = 1.
    pub fn white_of(&self, illuminant: &Spectrum) -> Result<Xyz> {
        self.check_overlap(illuminant)?;
        let w = self.integrate_sampled(&illuminant.sample(&self.grid, Extrapolation::Constant));
        if w[1] <= 0.0 {
            return Err(ColorError::OutOfRange {
                what: "illuminant luminance".into(),
                value: w[1],
                range: "> 0".into(),
            });
        }
        Ok([w[0] / w[1], 1.0, w[2] / w[1]])
    }

    fn check_overlap(&self, s: &Spectrum) -> Result<()> {
        let (lo, hi) = s.range();
        if hi < self.grid.start() || lo > self.grid.end() {
            return Err(ColorError::NoOverlap {
                lo,
                hi,
                cmf_lo: self.grid.start(),
                cmf_hi: self.grid.end(),
            });
        }
        Ok(())
    }
}

impl Observer {
    /// The observer's colour-matching functions at 1 nm, 360..830 nm.
    pub fn cmfs(self) -> &'static Cmfs {
        static TWO: OnceLock<Cmfs> = OnceLock::new();
        static TEN: OnceLock<Cmfs> = OnceLock::new();
        match self {
            Observer::Cie1931TwoDegree => {
                TWO.get_or_init(|| Cmfs::from_table(data::cie1931_2deg()))
            }
            Observer::Cie1964TenDegree => {
                TEN.get_or_init(|| Cmfs::from_table(data::cie1964_10deg()))
            }
        }
    }

    /// Parse `2`, `1931`, `10`, `1964`.
    pub fn from_name(name: &str) -> Result<Observer> {
        match name.trim().to_ascii_lowercase().as_str() {
            "2" | "1931" | "cie1931" | "2deg" => Ok(Observer::Cie1931TwoDegree),
            "10" | "1964" | "cie1964" | "10deg" => Ok(Observer::Cie1964TenDegree),
            _ => Err(ColorError::UnknownName {
                kind: "observer",
                name: name.into(),
                known: "2 (CIE 1931), 10 (CIE 1964)".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cmf_peaks_are_the_cie_values() {
        let c = Observer::Cie1931TwoDegree.cmfs();
        // ȳ(555 nm) = 1.0 exactly in the CIE 1931 table; x̄(600 nm) = 1.0622.
        assert_eq!(c.table()[555 - 360][1], 1.0);
        assert!((c.table()[600 - 360][0] - 1.0622).abs() < 1e-4);
        assert_eq!(c.grid().len(), 471);
    }

    #[test]
    fn equal_energy_white_is_at_one_third() {
        for obs in [Observer::Cie1931TwoDegree, Observer::Cie1964TenDegree] {
            let c = obs.cmfs();
            let e = Spectrum::constant(c.grid(), 1.0);
            let xyz = c.xyz_of(&e).unwrap();
            let s = xyz[0] + xyz[1] + xyz[2];
            assert!((xyz[0] / s - 1.0 / 3.0).abs() < 2e-4, "{obs:?}");
            assert!((xyz[1] / s - 1.0 / 3.0).abs() < 2e-4, "{obs:?}");
            // Integral of ȳ over the 1931 table is 106.857 (CIE 015).
            if obs == Observer::Cie1931TwoDegree {
                assert!((xyz[1] - 106.857).abs() < 0.01);
            }
        }
    }

    #[test]
    fn disjoint_spectrum_is_an_error() {
        let s = Spectrum::new(vec![900.0, 1000.0], vec![1.0, 1.0]).unwrap();
        assert!(matches!(
            Observer::Cie1931TwoDegree.cmfs().xyz_of(&s),
            Err(ColorError::NoOverlap { .. })
        ));
    }
}
