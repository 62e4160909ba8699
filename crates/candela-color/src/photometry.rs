//! Photometry: luminous efficacy of spectra (683 lm/W photopic, 1700 lm/W scotopic) and
//! the Radiance convention of 179 lm/W for RGB radiance (DESIGN.md "Units").

use crate::data;
use crate::error::Result;
use crate::observer::Observer;
use crate::spectrum::{Extrapolation, Grid, Spectrum};

/// Maximum photopic luminous efficacy K_m, lm/W at 555 nm (CIE; SI candela definition).
pub const PHOTOPIC_EFFICACY_LM_PER_W: f64 = 683.0;
/// Maximum scotopic luminous efficacy K'_m, lm/W at 507 nm (CIE 1951).
pub const SCOTOPIC_EFFICACY_LM_PER_W: f64 = 1700.0;
/// Luminous efficacy of equal-energy white radiance in Radiance's RGB convention:
/// luminance in cd/m² = 179 × Y of the picture value.
pub const RADIANCE_WHITE_EFFICACY_LM_PER_W: f64 = 179.0;

/// The photopic luminous efficiency function V(λ) (identical to the CIE 1931 ȳ).
pub fn photopic_v() -> Spectrum {
    Observer::Cie1931TwoDegree.cmfs().component(1)
}

/// The CIE 1951 scotopic luminous efficiency function V'(λ).
pub fn scotopic_v() -> Spectrum {
    data::cie1951_scotopic()
        .spectrum("v_prime")
        .expect("table has v_prime")
}

fn weighted_integral(s: &Spectrum, lef: &Spectrum) -> f64 {
    // Trapezoid rule on the efficiency function's own 1 nm grid, the spectrum
    // interpolated there and zero outside its range.
    let (lo, hi) = lef.range();
    let grid = Grid::new(lo, hi, 1.0).expect("valid grid");
    let sv = s.sample(&grid, Extrapolation::Zero);
    let product = Spectrum::new(
        grid.wavelengths(),
        sv.iter().zip(lef.values()).map(|(a, b)| a * b).collect(),
    )
    .expect("valid grid");
    product.integral()
}

/// Photopic luminous quantity of a spectral radiometric quantity per nm: lumens from
/// W/nm, cd/m² from W/(sr·m²·nm), lux from W/(m²·nm).
pub fn luminous(s: &Spectrum) -> f64 {
    PHOTOPIC_EFFICACY_LM_PER_W * weighted_integral(s, &photopic_v())
}

/// Scotopic luminous quantity (scotopic lumens etc.) of a spectral quantity per nm.
pub fn scotopic_luminous(s: &Spectrum) -> f64 {
    SCOTOPIC_EFFICACY_LM_PER_W * weighted_integral(s, &scotopic_v())
}

/// Luminous efficacy of radiation of a spectrum, lm/W: luminous flux over the radiant
/// flux in the spectrum's measured range.
pub fn luminous_efficacy(s: &Spectrum) -> Result<f64> {
    let radiant = s.integral();
    if radiant <= 0.0 {
        return Err(crate::ColorError::OutOfRange {
            what: "radiant power".into(),
            value: radiant,
            range: "> 0".into(),
        });
    }
    Ok(luminous(s) / radiant)
}

/// Watts of radiation at `efficacy` lm/W that give `lumens`.
pub fn lumens_to_watts(lumens: f64, efficacy: f64) -> f64 {
    lumens / efficacy
}

/// Lumens from `watts` of radiation at `efficacy` lm/W.
pub fn watts_to_lumens(watts: f64, efficacy: f64) -> f64 {
    watts * efficacy
}

/// Luminous intensity in candela from radiant intensity in W/sr at `efficacy` lm/W.
pub fn w_per_sr_to_candela(w_per_sr: f64, efficacy: f64) -> f64 {
    w_per_sr * efficacy
}

/// Radiant intensity in W/sr from candela at `efficacy` lm/W.
pub fn candela_to_w_per_sr(cd: f64, efficacy: f64) -> f64 {
    cd / efficacy
}

/// Luminance in cd/m² of a Radiance RGB value in the standard primaries (179 lm/W).
pub fn radiance_rgb_luminance(rgb: [f64; 3]) -> f64 {
    let y = crate::rgb_space::RgbSpace::radiance().to_xyz(rgb)[1];
    RADIANCE_WHITE_EFFICACY_LM_PER_W * y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monochromatic_555_gives_683() {
        // A 1 W/nm line 1 nm wide at 555 nm (triangle of area 1).
        let s = Spectrum::new(vec![554.0, 555.0, 556.0], vec![0.0, 1.0, 0.0]).unwrap();
        assert!((luminous(&s) - 683.0).abs() < 0.1);
        let s = Spectrum::new(vec![506.0, 507.0, 508.0], vec![0.0, 1.0, 0.0]).unwrap();
        assert!((scotopic_luminous(&s) - 1700.0).abs() < 1.0);
    }

    #[test]
    fn equal_energy_efficacy_over_visible_range() {
        // Flat spectrum over 380..780 nm: 683 * ∫V / 400 ≈ 182 lm/W, near Radiance's 179.
        let s = Spectrum::constant(&Grid::new(380.0, 780.0, 1.0).unwrap(), 1.0);
        let k = luminous_efficacy(&s).unwrap();
        assert!((k - 182.4).abs() < 0.5, "{k}");
        assert!((radiance_rgb_luminance([1.0, 1.0, 1.0]) - 179.0).abs() < 1e-9);
        assert_eq!(
            candela_to_w_per_sr(w_per_sr_to_candela(2.0, 179.0), 179.0),
            2.0
        );
        assert_eq!(lumens_to_watts(watts_to_lumens(3.0, 683.0), 683.0), 3.0);
    }
}
