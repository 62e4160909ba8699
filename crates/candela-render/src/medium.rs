//! A uniform grey participating medium filling the scene (the seed's `mist` idea in its
//! simplest form, like Radiance's global `-me`/`-ma`/`-mg` medium): extinction
//! coefficient σt (per metre), single-scattering albedo and a Henyey–Greenstein phase
//! function (Henyey and Greenstein 1941, ApJ 93, 70).
//!
//! Transport follows the radiative transfer equation without approximation: free-flight
//! distances are sampled from `σt e^(−σt t)`, a path scatters in the medium with weight
//! `albedo` (the rest is absorbed), and shadow rays are attenuated by `e^(−σt d)`. Being
//! grey, the medium weighs every colour channel and wavelength band alike, so the same
//! decisions hold in every rendering space and in spectral mode. Light from infinitely far
//! (sky, sun) cannot cross an unbounded medium: only sources inside it light the scene.

use std::f32::consts::PI;

use crate::math::V3;

/// The medium's optical properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Medium {
    /// Extinction coefficient σt, 1/m (scattering plus absorption).
    pub extinction: f32,
    /// Single-scattering albedo σs / σt, 0..1.
    pub albedo: f32,
    /// Henyey–Greenstein asymmetry g, −1 < g < 1 (0 isotropic, > 0 forward).
    pub g: f32,
}

impl Medium {
    /// A medium from its properties, or why they are unusable.
    pub fn new(extinction: f32, albedo: f32, g: f32) -> Result<Medium, String> {
        if !(extinction.is_finite() && extinction > 0.0) {
            return Err(format!(
                "medium extinction {extinction} must be positive (1/m)"
            ));
        }
        if !(0.0..=1.0).contains(&albedo) {
            return Err(format!("medium albedo {albedo} must lie in 0..1"));
        }
        if !(g > -1.0 && g < 1.0) {
            return Err(format!(
                "phase asymmetry g = {g} must lie strictly between -1 and 1"
            ));
        }
        Ok(Medium {
            extinction,
            albedo,
            g,
        })
    }

    /// Transmittance over a distance `d` (0 for an infinite one).
    #[inline]
    pub fn transmittance(&self, d: f32) -> f32 {
        (-self.extinction * d).exp()
    }

    /// A free-flight distance for a uniform number `u` in [0, 1): density
    /// `σt e^(−σt t)`, so that the transmittance over the flight divides out.
    #[inline]
    pub fn sample_distance(&self, u: f32) -> f32 {
        -(1.0 - u).ln() / self.extinction
    }

    /// Phase function (1/sr) for light travelling along `d` scattered into `wi`.
    #[inline]
    pub fn phase(&self, d: V3, wi: V3) -> f32 {
        let g = self.g;
        let denom = 1.0 + g * g - 2.0 * g * d.dot(wi);
        (1.0 - g * g) / (4.0 * PI * denom * denom.max(1e-12).sqrt())
    }

    /// A scattered direction for light travelling along unit `d`, drawn from the phase
    /// function (so the weight is 1), and its density.
    pub fn sample_phase(&self, d: V3, u: f32, v: f32) -> (V3, f32) {
        let g = self.g;
        let cos = if g.abs() < 1e-3 {
            1.0 - 2.0 * u
        } else {
            let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
            ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
        };
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let phi = 2.0 * PI * v;
        let (a, b) = d.frame();
        let wi = (a * (sin * phi.cos()) + b * (sin * phi.sin()) + d * cos).normalized();
        (wi, self.phase(d, wi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::v3;

    #[test]
    fn phase_function_integrates_to_one_and_sampling_follows_it() {
        let d = v3(0.3, -0.5, 0.8).normalized();
        for g in [0.0, 0.5, -0.7, 0.9] {
            let m = Medium::new(1.0, 1.0, g).unwrap();
            // ∫ p dω over the sphere by the midpoint rule in cos θ and φ.
            let (nc, np) = (2000, 64);
            let (a, b) = d.frame();
            let mut total = 0.0f64;
            let mut mean_cos = 0.0f64;
            for i in 0..nc {
                let c = -1.0 + 2.0 * (i as f32 + 0.5) / nc as f32;
                let s = (1.0 - c * c).sqrt();
                for j in 0..np {
                    let phi = 2.0 * PI * (j as f32 + 0.5) / np as f32;
                    let wi = a * (s * phi.cos()) + b * (s * phi.sin()) + d * c;
                    let w =
                        m.phase(d, wi) as f64 * (2.0 / nc as f64) * (2.0 * PI as f64 / np as f64);
                    total += w;
                    mean_cos += w * c as f64;
                }
            }
            assert!((total - 1.0).abs() < 2e-3, "g {g}: {total}");
            // The mean cosine of Henyey–Greenstein is g.
            assert!((mean_cos - g as f64).abs() < 5e-3, "g {g}: {mean_cos}");
            // Sampled directions have that mean cosine too, and their density is the
            // phase function.
            let n = 20_000;
            let mut sampled = 0.0f64;
            for k in 0..n {
                let u = (k as f32 + 0.5) / n as f32;
                let v = (k as f32 * 0.618_034).fract();
                let (wi, pdf) = m.sample_phase(d, u, v);
                assert!((wi.length() - 1.0).abs() < 1e-4);
                assert!((pdf - m.phase(d, wi)).abs() <= 1e-4 * pdf.max(1.0));
                sampled += d.dot(wi) as f64;
            }
            assert!((sampled / n as f64 - g as f64).abs() < 5e-3, "g {g}");
        }
    }

    #[test]
    fn free_flights_have_the_mean_free_path() {
        let m = Medium::new(0.25, 0.8, 0.0).unwrap();
        let n = 100_000;
        let mean: f64 = (0..n)
            .map(|k| m.sample_distance((k as f32 + 0.5) / n as f32) as f64)
            .sum::<f64>()
            / n as f64;
        assert!((mean - 4.0).abs() < 0.02, "{mean}");
        assert!((m.transmittance(4.0) - (-1.0f32).exp()).abs() < 1e-6);
        assert_eq!(m.transmittance(f32::INFINITY), 0.0);
    }

    #[test]
    fn unusable_properties_are_refused() {
        assert!(Medium::new(0.0, 0.5, 0.0).is_err());
        assert!(Medium::new(f32::NAN, 0.5, 0.0).is_err());
        assert!(Medium::new(1.0, 1.5, 0.0).is_err());
        assert!(Medium::new(1.0, 0.5, 1.0).is_err());
    }
}
