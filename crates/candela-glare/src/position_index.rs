//! The position index: how much less a glare source disturbs the further it lies from
//! the line of sight.
//!
//! Above the line of sight, Guth's index in the form of the IES Lighting Handbook
//! (Luckiesh & Guth 1949; Levin 1975):
//! `P = exp((35.2 − 0.31889 τ − 1.22 e^(−2τ/9)) 10⁻³ σ + (21 + 0.26667 τ − 0.002963 τ²) 10⁻⁵ σ²)`
//! with σ the angle from the line of sight and τ the angle, in the image plane, between
//! the source and the up direction (both in degrees). Below the line of sight, Iwata &
//! Osterhaus's index (CIE 2010) as evalglare 3.x computes it (with Kikuchi's coordinate
//! correction): `P = exp(6.49·10⁻³ β + 21·10⁻⁵ β²)` with
//! `β = atan(tan σ · sqrt(1 + 0.3225 cos²τ))`, which joins Guth's index at the horizon.
//! Both are capped at 16, as evalglare caps them.

use crate::geometry::dot;

/// Angles of a direction relative to a view, in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewAngles {
    /// Angle from the view direction (σ).
    pub sigma: f64,
    /// Angle in the image plane between the projected direction and the up vector (τ).
    pub tau: f64,
    /// Elevation above the plane through the view direction and the horizontal (φ).
    pub vertical: f64,
    /// Angle to the right of the vertical plane through the view direction (θ).
    pub horizontal: f64,
}

fn normalize(v: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(v, v).sqrt();
    (n > 0.0 && n.is_finite()).then(|| [v[0] / n, v[1] / n, v[2] / n])
}

impl ViewAngles {
    /// Angles of unit direction `d` for a view with unit direction `vdir` and up `vup`.
    pub fn new(d: [f64; 3], vdir: [f64; 3], vup: [f64; 3]) -> ViewAngles {
        let right = normalize([
            vdir[1] * vup[2] - vdir[2] * vup[1],
            vdir[2] * vup[0] - vdir[0] * vup[2],
            vdir[0] * vup[1] - vdir[1] * vup[0],
        ])
        .unwrap_or([1.0, 0.0, 0.0]);
        // The up direction within the image plane (perpendicular to vdir).
        let plane_up = [
            right[1] * vdir[2] - right[2] * vdir[1],
            right[2] * vdir[0] - right[0] * vdir[2],
            right[0] * vdir[1] - right[1] * vdir[0],
        ];
        let c = dot(d, vdir).clamp(-1.0, 1.0);
        let sigma = c.acos();
        let tau = normalize([d[0] - c * vdir[0], d[1] - c * vdir[1], d[2] - c * vdir[2]])
            .map(|p| dot(p, vup).clamp(-1.0, 1.0).acos())
            .unwrap_or(0.0);
        let vertical = dot(d, plane_up).clamp(-1.0, 1.0).asin();
        let horizontal = dot(d, right).clamp(-1.0, 1.0).asin();
        ViewAngles {
            sigma,
            tau,
            vertical,
            horizontal,
        }
    }
}

/// Guth's position index above the line of sight, Iwata & Osterhaus's below it, at most 16.
pub fn position_index(angles: ViewAngles) -> f64 {
    let sigma = angles.sigma.abs().to_degrees();
    let tau = angles.tau.to_degrees();
    let p = if angles.vertical < 0.0 {
        let beta = (angles.sigma.abs().tan() * (1.0 + 0.3225 * angles.tau.cos().powi(2)).sqrt())
            .atan()
            .to_degrees();
        (6.49e-3 * beta + 21e-5 * beta * beta).exp()
    } else {
        let linear = (35.2 - 0.31889 * tau - 1.22 * (-2.0 * tau / 9.0).exp()) / 1000.0 * sigma;
        let quadratic = (21.0 + 0.26667 * tau - 0.002963 * tau * tau) / 100_000.0 * sigma * sigma;
        (linear + quadratic).exp()
    };
    p.min(16.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const VDIR: [f64; 3] = [0.0, 1.0, 0.0];
    const VUP: [f64; 3] = [0.0, 0.0, 1.0];

    fn towards(azimuth_deg: f64, elevation_deg: f64) -> [f64; 3] {
        let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        [a.sin() * e.cos(), a.cos() * e.cos(), e.sin()]
    }

    #[test]
    fn line_of_sight_is_one() {
        let p = position_index(ViewAngles::new(VDIR, VDIR, VUP));
        assert!((p - 1.0).abs() < 1e-9, "{p}");
    }

    #[test]
    fn guth_straight_up_follows_the_formula() {
        // τ = 0 at 30° above the line of sight:
        // exp((35.2 − 1.22)·30/1000 + 21·900/1e5) = exp(1.0194 + 0.189)
        let a = ViewAngles::new(towards(0.0, 30.0), VDIR, VUP);
        assert!(a.tau.abs() < 1e-9 && (a.sigma.to_degrees() - 30.0).abs() < 1e-9);
        let want = ((35.2f64 - 1.22) * 30.0 / 1000.0 + 21.0 * 900.0 / 1e5).exp();
        assert!((position_index(a) - want).abs() < 1e-9);
    }

    #[test]
    fn off_axis_sources_count_less_and_the_cap_holds() {
        let near = position_index(ViewAngles::new(towards(20.0, 10.0), VDIR, VUP));
        let far = position_index(ViewAngles::new(towards(60.0, 10.0), VDIR, VUP));
        assert!(near > 1.0 && far > near);
        let side = position_index(ViewAngles::new(towards(89.0, 1.0), VDIR, VUP));
        assert!(side <= 16.0);
    }

    #[test]
    fn below_the_line_of_sight_uses_iwata_and_osterhaus() {
        // Straight down (τ = 180°): β = atan(tan σ · sqrt(1.3225)).
        let a = ViewAngles::new(towards(0.0, -30.0), VDIR, VUP);
        let beta = (30f64.to_radians().tan() * 1.3225f64.sqrt())
            .atan()
            .to_degrees();
        let want = (6.49e-3 * beta + 21e-5 * beta * beta).exp();
        assert!((position_index(a) - want).abs() < 1e-9);
        // At the horizon to the side (τ = 90°) both models agree.
        let below = position_index(ViewAngles::new(towards(40.0, -1e-6), VDIR, VUP));
        let above = position_index(ViewAngles::new(towards(40.0, 1e-6), VDIR, VUP));
        assert!((below / above - 1.0).abs() < 1e-3, "{below} {above}");
    }
}
