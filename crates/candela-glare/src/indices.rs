//! Glare indices from the sources of a picture, in the forms evalglare computes them.
//!
//! - DGP, daylight glare probability (Wienold & Christoffersen 2006):
//!   `5.87·10⁻⁵ Ev + 0.092 log10(1 + Σ Ls² ωs / (Ev^1.87 P²)) + 0.159`, at most 1; on
//!   request times the low-light factor `e^(0.024 Ev − 4) / (1 + e^(0.024 Ev − 4))` when
//!   Ev < 1000 lx (Wienold 2009; off by default since evalglare 2.14, `-C l+` turns it on).
//! - DGI, daylight glare index (Hopkinson 1972, Chauvel et al. 1982):
//!   `10 log10 Σ 0.478 Ls^1.6 Ωs^0.8 / (Lb + 0.07 ωs^0.5 Ls)` with `Ωs = ωs / P²`.
//! - UGR, unified glare rating (CIE 117-1995): `8 log10(0.25 / Lb Σ Ls² ωs / P²)`.
//! - VCP, visual comfort probability (Guth 1963) through the discomfort glare rating
//!   `DGR = (Σ 0.5 Ls (20.4 ωs + 1.52 ωs^0.2 − 0.075) / (P La^0.44))^(n^−0.0914)` and
//!   `VCP = 50 erf((6.374 − 1.3227 ln DGR) / √2) + 50` (100 below DGR 20, 0 above 750).
//! - CGI, CIE glare index (Einhorn 1979): `8 log10(2 (1 + Ed/500) / Ev Σ Ls² ωs / P²)`.
//! - Veiling luminance: Poynter's `5 Σ Ls cos σ ωs / σ°` and the CIE (Stiles–Holladay)
//!   `Σ 10 Es / θ²` with θ in degrees.
//!
//! Ev is the vertical illuminance at the eye from the picture, Ed its part from the glare
//! sources, Lb the background luminance (evalglare's default `(Ev − Ed)/π`), La the
//! picture's average luminance, and P the position index of each source's centroid.

use crate::position_index::{position_index, ViewAngles};
use crate::sources::GlareSource;

/// How the background luminance is taken (evalglare `-q`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Background {
    /// `(Ev − Ed) / π`, the CIE definition (evalglare's default, `-q 0`).
    #[default]
    Indirect,
    /// Mean luminance of the picture outside the sources (`-q 1`).
    MeanOutsideSources,
    /// `Ev / π` (`-q 2`).
    Total,
}

/// What the indices are computed from, besides the sources.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// Vertical illuminance at the eye, lux.
    pub vertical_illuminance: f64,
    /// Solid-angle-weighted mean luminance of the picture, cd/m².
    pub mean_luminance: f64,
    /// Total solid angle of the picture, steradians.
    pub solid_angle: f64,
    /// View direction and up vector (unit).
    pub view_direction: [f64; 3],
    /// View up vector.
    pub view_up: [f64; 3],
    /// Apply the low-light factor to DGP.
    pub low_light_correction: bool,
}

/// Every index for one picture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Indices {
    /// Daylight glare probability, 0–1 (with the low-light factor where it applies).
    pub dgp: f64,
    /// Daylight glare index.
    pub dgi: f64,
    /// Unified glare rating.
    pub ugr: f64,
    /// Visual comfort probability, percent.
    pub vcp: f64,
    /// CIE glare index.
    pub cgi: f64,
    /// Discomfort glare rating behind the VCP.
    pub dgr: f64,
    /// Background luminance used by DGI and UGR, cd/m².
    pub background_luminance: f64,
    /// Illuminance from the glare sources alone, lux.
    pub direct_illuminance: f64,
    /// Solid-angle-weighted mean luminance of the sources, cd/m² (0 without sources).
    pub source_luminance: f64,
    /// Total solid angle of the sources, steradians.
    pub source_solid_angle: f64,
    /// Veiling luminance after Poynter, cd/m².
    pub veiling_luminance: f64,
    /// Veiling luminance after the CIE disability glare formula, cd/m².
    pub veiling_luminance_cie: f64,
    /// The low-light factor applied to DGP (1 when off, and at 1000 lx and above).
    pub low_light_factor: f64,
}

/// The low-light factor of DGP (Wienold 2009), applied below 1000 lx.
pub fn low_light_factor(ev: f64) -> f64 {
    if ev < 1000.0 {
        let t = (0.024 * ev - 4.0).exp();
        t / (1.0 + t)
    } else {
        1.0
    }
}

/// Position index of a source (at its centroid).
pub fn source_position_index(s: &GlareSource, field: &Field) -> f64 {
    position_index(ViewAngles::new(
        s.direction,
        field.view_direction,
        field.view_up,
    ))
}

/// Daylight glare probability from the vertical illuminance and the sources.
pub fn dgp(ev: f64, sources: &[GlareSource], field: &Field) -> f64 {
    let sum: f64 = sources
        .iter()
        .map(|s| {
            let p = source_position_index(s, field);
            s.luminance * s.luminance * s.solid_angle / (p * p)
        })
        .sum();
    let value = if sources.is_empty() {
        0.159 + 5.87e-5 * ev
    } else {
        5.87e-5 * ev + 0.092 * (1.0 + sum / ev.powf(1.87)).log10() + 0.159
    };
    let factor = if field.low_light_correction {
        low_light_factor(ev)
    } else {
        1.0
    };
    value.min(1.0) * factor
}

/// Every index for a picture's sources.
pub fn indices(sources: &[GlareSource], field: &Field, background: Background) -> Indices {
    let ev = field.vertical_illuminance;
    let ed: f64 = sources.iter().map(|s| s.illuminance).sum();
    let source_omega: f64 = sources.iter().map(|s| s.solid_angle).sum();
    let source_flux: f64 = sources.iter().map(|s| s.luminance * s.solid_angle).sum();
    let lb = match background {
        Background::Indirect => (ev - ed) / std::f64::consts::PI,
        Background::Total => ev / std::f64::consts::PI,
        Background::MeanOutsideSources => {
            if field.solid_angle > source_omega {
                (field.solid_angle * field.mean_luminance - source_flux)
                    / (field.solid_angle - source_omega)
            } else {
                field.mean_luminance
            }
        }
    };
    let la = field.mean_luminance;
    let positions: Vec<f64> = sources
        .iter()
        .map(|s| source_position_index(s, field))
        .collect();
    let weighted: f64 = sources
        .iter()
        .zip(&positions)
        .map(|(s, p)| (s.luminance / p).powi(2) * s.solid_angle)
        .sum();
    let (mut dgi, mut ugr, mut cgi, mut dgr, mut vcp) = (0.0, 0.0, 0.0, 0.0, 100.0);
    let mut veil = 0.0;
    let mut veil_cie = 0.0;
    if !sources.is_empty() {
        let dgi_sum: f64 = sources
            .iter()
            .zip(&positions)
            .map(|(s, p)| {
                let omega_p = s.solid_angle / (p * p);
                0.478 * s.luminance.powf(1.6) * omega_p.powf(0.8)
                    / (lb + 0.07 * s.solid_angle.sqrt() * s.luminance)
            })
            .sum();
        dgi = 10.0 * dgi_sum.log10();
        ugr = if lb <= 0.0 {
            -99.0
        } else if weighted == 0.0 {
            0.0
        } else {
            8.0 * (0.25 / lb * weighted).log10()
        };
        cgi = 8.0 * (2.0 * (1.0 + ed / 500.0) / ev * weighted).log10();
        let dgr_sum: f64 = sources
            .iter()
            .zip(&positions)
            .map(|(s, p)| {
                0.5 * s.luminance * (20.4 * s.solid_angle + 1.52 * s.solid_angle.powf(0.2) - 0.075)
                    / (p * la.powf(0.44))
            })
            .sum();
        dgr = dgr_sum.powf((sources.len() as f64).powf(-0.0914));
        vcp = if dgr > 750.0 {
            0.0
        } else if dgr < 20.0 {
            100.0
        } else {
            50.0 * libm::erf((6.374 - 1.3227 * dgr.ln()) / std::f64::consts::SQRT_2) + 50.0
        };
        for s in sources {
            let sigma = crate::geometry::dot(s.direction, field.view_direction)
                .clamp(-1.0, 1.0)
                .acos();
            veil +=
                s.luminance * (sigma + 1e-11).cos() * s.solid_angle / (sigma.to_degrees() + 1e-11);
            veil_cie += 10.0 * s.illuminance / (sigma.to_degrees().powi(2) + 1e-16);
        }
        veil *= 5.0;
    }
    Indices {
        dgp: dgp(ev, sources, field),
        dgi,
        ugr,
        vcp,
        cgi,
        dgr,
        background_luminance: lb,
        direct_illuminance: ed,
        source_luminance: if source_omega > 0.0 {
            source_flux / source_omega
        } else {
            0.0
        },
        source_solid_angle: source_omega,
        veiling_luminance: veil,
        veiling_luminance_cie: veil_cie,
        low_light_factor: if field.low_light_correction {
            low_light_factor(ev)
        } else {
            1.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(ev: f64) -> Field {
        Field {
            vertical_illuminance: ev,
            mean_luminance: ev / std::f64::consts::PI,
            solid_angle: 2.0 * std::f64::consts::PI,
            view_direction: [0.0, 1.0, 0.0],
            view_up: [0.0, 0.0, 1.0],
            low_light_correction: false,
        }
    }

    fn source_ahead(luminance: f64, solid_angle: f64) -> GlareSource {
        GlareSource {
            pixels: 1,
            solid_angle,
            luminance,
            min_luminance: luminance,
            max_luminance: luminance,
            centroid: [0.0; 2],
            direction: [0.0, 1.0, 0.0],
            illuminance: luminance * solid_angle,
            peak: false,
        }
    }

    #[test]
    fn dgp_of_one_source_on_the_line_of_sight() {
        // Ev = 2000 lx, one 0.01 sr source of 20,000 cd/m² straight ahead (P = 1):
        // 5.87e-5·2000 + 0.092 log10(1 + 4e6/2000^1.87) + 0.159
        let f = field(2000.0);
        let s = [source_ahead(20_000.0, 0.01)];
        let want = 5.87e-5 * 2000.0
            + 0.092 * (1.0 + 20_000f64.powi(2) * 0.01 / 2000f64.powf(1.87)).log10()
            + 0.159;
        assert!((dgp(2000.0, &s, &f) - want).abs() < 1e-12);
    }

    #[test]
    fn low_light_factor_only_below_1000_lux() {
        assert_eq!(low_light_factor(1000.0), 1.0);
        assert!((low_light_factor(200.0) - (0.8f64).exp() / (1.0 + 0.8f64.exp())).abs() < 1e-12);
        let mut f = field(200.0);
        assert_eq!(dgp(200.0, &[], &f), 0.159 + 5.87e-5 * 200.0);
        f.low_light_correction = true;
        assert!(dgp(200.0, &[], &f) < 0.159 + 5.87e-5 * 200.0);
    }

    #[test]
    fn no_sources_leaves_the_comfort_indices_neutral() {
        let i = indices(&[], &field(500.0), Background::Indirect);
        assert_eq!((i.dgi, i.ugr, i.cgi, i.vcp), (0.0, 0.0, 0.0, 100.0));
        assert!((i.background_luminance - 500.0 / std::f64::consts::PI).abs() < 1e-9);
    }

    #[test]
    fn ugr_follows_its_definition() {
        let f = field(1000.0);
        let s = [source_ahead(10_000.0, 0.001)];
        let i = indices(&s, &f, Background::Indirect);
        let lb = (1000.0 - 10.0) / std::f64::consts::PI;
        let want = 8.0 * (0.25 / lb * 1e8 * 0.001).log10();
        assert!((i.ugr - want).abs() < 1e-9, "{} {want}", i.ugr);
        assert!(i.vcp > 0.0 && i.vcp <= 100.0);
    }
}
