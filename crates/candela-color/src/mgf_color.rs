//! MGF 1.1 colour semantics (seed App. B: `c`, `cxy`, `cspec`, `cct`, `cmix`, and the
//! parser library's `c_ccvt` / `c_isgrey` behaviour).
//!
//! The parser keeps every colour as 41 spectral samples from 380 to 780 nm every 10 nm
//! and/or a CIE 1931 (x, y) chromaticity, and remembers which one defined it. We keep the
//! same model with f64 samples (the C library rounds to 16-bit integers of nominal
//! maximum 10000; our samples are that scale divided by 10000, unrounded).

use crate::error::{finite, ColorError, Result};
use crate::illuminant::planck_radiance;
use crate::observer::Observer;
use crate::photometry::PHOTOPIC_EFFICACY_LM_PER_W;
use crate::spectrum::{Extrapolation, Grid, Spectrum};
use crate::{data, Xy};

/// First wavelength of the MGF spectral grid, nm.
pub const MGF_MIN_WL: f64 = 380.0;
/// Last wavelength of the MGF spectral grid, nm.
pub const MGF_MAX_WL: f64 = 780.0;
/// Number of samples (10 nm apart).
pub const MGF_SAMPLES: usize = 41;
/// Half-width of the chromaticity box around (1/3, 1/3) that `c_isgrey` calls grey.
pub const GREY_TOLERANCE: f64 = 0.01;

/// How an MGF colour was defined (which representation is authoritative).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Defined {
    /// By chromaticity (`cxy`, or the default grey).
    Chromaticity,
    /// By a spectrum (`cspec`, `cct`, or a spectral `cmix`).
    Spectrum,
}

/// An MGF colour context value.
#[derive(Debug, Clone, PartialEq)]
pub struct MgfColor {
    defined: Defined,
    xy: Xy,
    samples: [f64; MGF_SAMPLES],
}

/// The MGF grid, 380..780 nm at 10 nm.
pub fn mgf_grid() -> Grid {
    Grid::new(MGF_MIN_WL, MGF_MAX_WL, 10.0).expect("valid grid")
}

/// CIE 1931 x̄ ȳ z̄ at the 41 MGF wavelengths, each normalised to sum 1, so that an
/// equal-energy spectrum has chromaticity exactly (1/3, 1/3) as in the parser library.
fn cmf41() -> &'static [[f64; 3]; MGF_SAMPLES] {
    static CELL: std::sync::OnceLock<[[f64; 3]; MGF_SAMPLES]> = std::sync::OnceLock::new();
    CELL.get_or_init(|| {
        let t = Observer::Cie1931TwoDegree.cmfs().table();
        let mut out = [[0.0; 3]; MGF_SAMPLES];
        let mut sums = [0.0; 3];
        for (i, row) in out.iter_mut().enumerate() {
            let idx = (MGF_MIN_WL as usize + 10 * i) - 360;
            *row = t[idx];
            for k in 0..3 {
                sums[k] += row[k];
            }
        }
        for row in out.iter_mut() {
            for k in 0..3 {
                row[k] /= sums[k];
            }
        }
        out
    })
}

/// ȳ at the MGF wavelengths, unnormalised (peak 1 at 550..560 nm), for efficacy.
fn ybar41(i: usize) -> f64 {
    Observer::Cie1931TwoDegree.cmfs().table()[(MGF_MIN_WL as usize + 10 * i) - 360][1]
}

impl Default for MgfColor {
    /// The unnamed colour context: equal-energy grey, defined by chromaticity.
    fn default() -> Self {
        MgfColor {
            defined: Defined::Chromaticity,
            xy: [1.0 / 3.0, 1.0 / 3.0],
            samples: [1.0; MGF_SAMPLES],
        }
    }
}

impl MgfColor {
    /// `cxy x y`: legal values are non-negative with x + y <= 1.
    pub fn from_cxy(x: f64, y: f64) -> Result<MgfColor> {
        finite("cxy x", x)?;
        finite("cxy y", y)?;
        if x < 0.0 || y < 0.0 || x + y > 1.0 {
            return Err(ColorError::OutOfRange {
                what: "cxy chromaticity".into(),
                value: x,
                range: "x >= 0, y >= 0, x + y <= 1".into(),
            });
        }
        let t = data::mgf_cxy_basis();
        let z = 1.0 - x - y;
        let mut samples = [0.0; MGF_SAMPLES];
        for (i, s) in samples.iter_mut().enumerate() {
            let v = x * t.values[0][i] + y * t.values[1][i] + z * t.values[2][i];
            *s = v.max(0.0) / 10000.0;
        }
        Ok(MgfColor {
            defined: Defined::Chromaticity,
            xy: [x, y],
            samples,
        })
    }

    /// `cspec l_min l_max v1 .. vN`: samples outside 380..780 nm are dropped, steps
    /// under 10 nm are box-filtered into 10 nm bins, the result is linearly interpolated
    /// onto the MGF grid (zero outside the given range) and normalised to peak 1.
    pub fn from_cspec(l_min: f64, l_max: f64, values: &[f64]) -> Result<MgfColor> {
        let illegal = |what: &str, value: f64, range: &str| ColorError::OutOfRange {
            what: what.into(),
            value,
            range: range.into(),
        };
        if values.len() < 2 {
            return Err(illegal("cspec value count", values.len() as f64, ">= 2"));
        }
        let input = Spectrum::evenly_spaced(l_min, l_max, values.to_vec())?;
        if l_min >= MGF_MAX_WL || l_max <= MGF_MIN_WL {
            return Err(illegal("cspec range", l_min, "must overlap 380..780 nm"));
        }
        let step = (l_max - l_min) / (values.len() - 1) as f64;
        let source = if step < 10.0 {
            // Box filter: each 10 nm bin centred on a grid wavelength averages the
            // input samples within ±5 nm of it.
            let mut wl = Vec::new();
            let mut vals = Vec::new();
            for i in 0..MGF_SAMPLES {
                let c = MGF_MIN_WL + 10.0 * i as f64;
                let in_bin: Vec<f64> = input
                    .wavelengths()
                    .iter()
                    .zip(input.values())
                    .filter(|(&w, _)| w >= c - 5.0 && w < c + 5.0)
                    .map(|(_, &v)| v)
                    .collect();
                if !in_bin.is_empty() {
                    wl.push(c);
                    vals.push(in_bin.iter().sum::<f64>() / in_bin.len() as f64);
                }
            }
            if wl.len() < 2 {
                return Err(illegal(
                    "cspec samples inside 380..780 nm",
                    wl.len() as f64,
                    ">= 2",
                ));
            }
            Spectrum::new(wl, vals)?
        } else {
            input
        };
        let peak = source.values().iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if peak <= 1e-7 {
            return Err(illegal("cspec peak value", peak, "> 0"));
        }
        let mut samples = [0.0; MGF_SAMPLES];
        let grid = mgf_grid();
        for (s, v) in samples
            .iter_mut()
            .zip(source.sample(&grid, Extrapolation::Zero))
        {
            *s = v / peak;
        }
        let c = MgfColor::spectral(samples);
        if c.luminance_weight() <= 0.0 {
            return Err(illegal("cspec luminance", 0.0, "> 0 (spectrum invisible)"));
        }
        Ok(c)
    }

    /// `cct T`: a black body at T K (T >= 1000), normalised to its peak on the grid.
    pub fn from_cct(temperature: f64) -> Result<MgfColor> {
        let s = crate::illuminant::mgf_cct(temperature)?;
        let mut samples = [0.0; MGF_SAMPLES];
        samples.copy_from_slice(s.values());
        debug_assert!(planck_radiance(500.0, temperature) > 0.0);
        Ok(MgfColor::spectral(samples))
    }

    fn spectral(samples: [f64; MGF_SAMPLES]) -> MgfColor {
        let t = cmf41();
        let mut xyz = [0.0; 3];
        for (s, c) in samples.iter().zip(t) {
            for k in 0..3 {
                xyz[k] += s * c[k];
            }
        }
        let sum = xyz[0] + xyz[1] + xyz[2];
        let xy = if sum.abs() <= 1e-12 {
            [1.0 / 3.0, 1.0 / 3.0]
        } else {
            [xyz[0] / sum, xyz[1] / sum]
        };
        MgfColor {
            defined: Defined::Spectrum,
            xy,
            samples,
        }
    }

    /// `cmix w1 c1 w2 c2 ...`: weights are relative luminances. If any colour is defined
    /// by a spectrum the mix is spectral (each spectrum scaled to luminance ∝ its weight,
    /// summed, peak-normalised); otherwise the chromaticities are mixed as XYZ with Y = w.
    pub fn mix(parts: &[(f64, &MgfColor)]) -> Result<MgfColor> {
        if parts.is_empty() {
            return Err(ColorError::OutOfRange {
                what: "cmix colour count".into(),
                value: 0.0,
                range: ">= 1".into(),
            });
        }
        for (w, _) in parts {
            finite("cmix weight", *w)?;
        }
        let wsum: f64 = parts.iter().map(|(w, _)| w).sum();
        if wsum <= 0.0 {
            return Err(ColorError::OutOfRange {
                what: "sum of cmix weights".into(),
                value: wsum,
                range: "> 0".into(),
            });
        }
        if parts.iter().any(|(_, c)| c.defined == Defined::Spectrum) {
            let mut m = [0.0; MGF_SAMPLES];
            for (w, c) in parts {
                let lum = c.luminance_weight();
                if lum <= 0.0 {
                    return Ok(MgfColor::default());
                }
                for (mi, si) in m.iter_mut().zip(&c.samples) {
                    *mi += w / lum * si;
                }
            }
            let peak = m.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            if peak <= 0.0 {
                return Ok(MgfColor::default());
            }
            Ok(MgfColor::spectral(m.map(|v| v / peak)))
        } else {
            let (mut sx, mut sy, mut sd) = (0.0, 0.0, 0.0);
            for (w, c) in parts {
                if c.xy[1] <= 0.0 {
                    continue;
                }
                sx += w * c.xy[0] / c.xy[1];
                sy += w;
                sd += w / c.xy[1];
            }
            if sd == 0.0 {
                return Ok(MgfColor::default());
            }
            MgfColor::from_cxy(sx / sd, sy / sd)
        }
    }

    /// Σ ȳ s over the grid (relative luminance of the samples).
    fn luminance_weight(&self) -> f64 {
        self.samples
            .iter()
            .enumerate()
            .map(|(i, s)| s * ybar41(i))
            .sum()
    }

    /// Which representation defined this colour.
    pub fn defined(&self) -> Defined {
        self.defined
    }

    /// CIE 1931 chromaticity (from the 41 samples when defined by a spectrum).
    pub fn xy(&self) -> Xy {
        self.xy
    }

    /// The 41 relative spectral samples (380..780 nm every 10 nm).
    pub fn samples(&self) -> &[f64; MGF_SAMPLES] {
        &self.samples
    }

    /// The samples as a [`Spectrum`].
    pub fn spectrum(&self) -> Spectrum {
        Spectrum::new(mgf_grid().wavelengths(), self.samples.to_vec()).expect("valid grid")
    }

    /// Luminous efficacy of the colour's spectrum, lm/W, as the parser library defines
    /// it: 683 · Σ ȳ s / Σ s (178.0 lm/W for equal energy).
    pub fn efficacy(&self) -> f64 {
        let total: f64 = self.samples.iter().sum();
        if total <= 0.0 {
            return 0.0;
        }
        PHOTOPIC_EFFICACY_LM_PER_W * self.luminance_weight() / total
    }

    /// `c_isgrey`: chromaticity within ±0.01 of (1/3, 1/3) in both x and y.
    pub fn is_grey(&self) -> bool {
        let c = 1.0 / 3.0;
        (self.xy[0] - c).abs() <= GREY_TOLERANCE && (self.xy[1] - c).abs() <= GREY_TOLERANCE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_equal_energy_grey() {
        let g = MgfColor::default();
        assert!(g.is_grey());
        assert!((g.efficacy() - 178.0).abs() < 0.1, "{}", g.efficacy());
        let flat = MgfColor::from_cspec(380.0, 780.0, &[5.0; 41]).unwrap();
        assert!(
            (flat.xy()[0] - 1.0 / 3.0).abs() < 1e-12 && (flat.xy()[1] - 1.0 / 3.0).abs() < 1e-12
        );
        assert_eq!(flat.defined(), Defined::Spectrum);
    }

    #[test]
    fn cct_matches_planckian_chromaticity() {
        // The parser library gives (0.4476, 0.4074) for 2856 K on its 10 nm grid.
        let c = MgfColor::from_cct(2856.0).unwrap();
        assert!(
            (c.xy()[0] - 0.4476).abs() < 1e-3 && (c.xy()[1] - 0.4074).abs() < 1e-3,
            "{:?}",
            c.xy()
        );
        assert!(MgfColor::from_cct(999.0).is_err());
    }

    #[test]
    fn cxy_spectrum_is_approximate_and_nonnegative() {
        let c = MgfColor::from_cxy(1.0 / 3.0, 1.0 / 3.0).unwrap();
        let s = c.samples();
        let mean = s.iter().sum::<f64>() / 41.0;
        assert!(s.iter().all(|v| (v - mean).abs() / mean < 0.01));
        let red = MgfColor::from_cxy(0.64, 0.33).unwrap();
        assert!(red.samples().iter().all(|&v| v >= 0.0));
        assert!(MgfColor::from_cxy(0.7, 0.5).is_err());
        assert!(MgfColor::from_cxy(f64::NAN, 0.5).is_err());
    }

    #[test]
    fn cmix_of_monitor_primaries_is_white() {
        // App. B §6.1.2: cmix .265 R .670 G .065 B of the CRT primaries is white.
        let r = MgfColor::from_cxy(0.640, 0.330).unwrap();
        let g = MgfColor::from_cxy(0.290, 0.600).unwrap();
        let b = MgfColor::from_cxy(0.150, 0.060).unwrap();
        let w = MgfColor::mix(&[(0.265, &r), (0.670, &g), (0.065, &b)]).unwrap();
        assert!(w.is_grey(), "{:?}", w.xy());
        assert!((w.xy()[0] - 1.0 / 3.0).abs() < 2e-3 && (w.xy()[1] - 1.0 / 3.0).abs() < 2e-3);
        assert!(MgfColor::mix(&[(0.0, &r), (0.0, &g)]).is_err());
    }

    #[test]
    fn spectral_mix_weights_by_luminance() {
        let a = MgfColor::from_cct(2856.0).unwrap();
        let flat = MgfColor::from_cspec(380.0, 780.0, &[1.0, 1.0]).unwrap();
        let m = MgfColor::mix(&[(1.0, &a), (1.0, &flat)]).unwrap();
        assert_eq!(m.defined(), Defined::Spectrum);
        assert!(m.xy()[0] > flat.xy()[0] && m.xy()[0] < a.xy()[0]);
    }

    #[test]
    fn cspec_fine_steps_are_box_filtered_and_ranges_clipped() {
        let fine = MgfColor::from_cspec(300.0, 830.0, &vec![2.0; 531]).unwrap();
        assert!(fine.samples().iter().all(|&v| (v - 1.0).abs() < 1e-12));
        let narrow = MgfColor::from_cspec(500.0, 600.0, &[1.0, 1.0]).unwrap();
        assert_eq!(narrow.samples()[0], 0.0);
        assert_eq!(narrow.samples()[12], 1.0);
        assert!(MgfColor::from_cspec(800.0, 900.0, &[1.0, 1.0]).is_err());
        assert!(MgfColor::from_cspec(400.0, 700.0, &[0.0, 0.0]).is_err());
        assert!(MgfColor::from_cspec(400.0, 700.0, &[1.0]).is_err());
    }
}
