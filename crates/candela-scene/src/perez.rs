//! The Perez all-weather sky (Perez, Seals and Michalsky 1993; luminous efficacies of
//! Perez et al. 1990) as Radiance's `gendaylit` builds it from measured direct-normal and
//! diffuse-horizontal irradiance (`-W`) or illuminance (`-L`).
//!
//! Steps, in gendaylit's order:
//! 1. sun altitude α (capped at 87°), zenith angle Z = 90° − α;
//! 2. sky brightness Δ = E_dh · m / (1367 · E0) (m: Kasten's relative air mass, E0: the
//!    Spencer eccentricity factor of the day number, 365-day year) and sky clearness
//!    ε = ((E_dh + E_dn)/E_dh + 1.041 Z³)/(1 + 1.041 Z³), Z in radians; both clamped to
//!    gendaylit's ranges ε ∈ [1, 12.009], Δ ∈ [0.01, 0.6];
//! 3. diffuse and direct luminous efficacies (Perez 1990, eight ε bins, precipitable water
//!    W = exp(0.07 T_d − 0.075) from the dew point, default T_d = 10.97353115 °C as
//!    gendaylit's, W = 2);
//! 4. the five coefficients a..e of l(ζ, γ) = (1 + a e^{b/cos ζ})(1 + c e^{dγ} + e cos² γ)
//!    (Perez 1993, eight ε bins, linear in Z and Δ; the first bin's c and d are
//!    exponential; Δ raised to 0.2 for 1.065 < ε < 2.8);
//! 5. the normalisation: gendaylit integrates l cos ζ over its 145 fixed directions with
//!    equal weights 2π/145 and scales so that this sum gives the diffuse horizontal
//!    illuminance; radiance = luminance / 179 (Radiance's WHTEFFICACY);
//! 6. the solar disc (diameter 0.533°) radiance E_vdn / (2π(1 − cos 0.2665°)) / 179;
//! 7. the ground: ρ (zenith · gensky's clear or intermediate horizontal-illuminance
//!    factor + 6.8e-5/π · sun · sin α), blended across the horizon as perezlum.cal does.
//!
//! Directions: x east, y north, z up.

use std::f64::consts::PI;

use crate::sky::SunPosition;

/// Radiance's luminous efficacy of its "visible watt" (lm/W, WHTEFFICACY).
pub const WHITE_EFFICACY_LM_PER_W: f64 = 179.0;
/// gendaylit's solar constant, W/m².
pub const SOLAR_CONSTANT_W: f64 = 1367.0;
/// gendaylit's solar constant in lux.
pub const SOLAR_CONSTANT_LUX: f64 = 127_500.0;
/// Half the sun's angular diameter gendaylit uses, degrees.
pub const HALF_SUN_ANGLE_DEG: f64 = 0.2665;
/// gendaylit's default dew point (°C), which gives a precipitable water content of 2 cm.
pub const DEFAULT_DEW_POINT_C: f64 = 10.97353115;

/// Upper bounds of the eight sky-clearness bins (the lower bound of the first is 1).
const EPS_BINS: [f64; 7] = [1.065, 1.230, 1.500, 1.950, 2.800, 4.500, 6.200];

/// Perez 1993 luminance coefficients: for each ε bin, for each of a, b, c, d, e, the four
/// terms (x0, x1, x2, x3) of x0 + x1 Z + Δ (x2 + x3 Z) (first bin's c, d: see `coefficients`).
/// Single precision, as the published table is held in gendaylit.
#[rustfmt::skip]
const LUM_COEFF: [[[f32; 4]; 5]; 8] = [
    [[1.3525, -0.2576, -0.2690, -1.4366], [-0.7670, 0.0007, 1.2734, -0.1233],
     [2.8000, 0.6004, 1.2375, 1.0000], [1.8734, 0.6297, 0.9738, 0.2809], [0.0356, -0.1246, -0.5718, 0.9938]],
    [[-1.2219, -0.7730, 1.4148, 1.1016], [-0.2054, 0.0367, -3.9128, 0.9156],
     [6.9750, 0.1774, 6.4477, -0.1239], [-1.5798, -0.5081, -1.7812, 0.1080], [0.2624, 0.0672, -0.2190, -0.4285]],
    [[-1.1000, -0.2515, 0.8952, 0.0156], [0.2782, -0.1812, -4.5000, 1.1766],
     [24.7219, -13.0812, -37.7000, 34.8438], [-5.0000, 1.5218, 3.9229, -2.6204], [-0.0156, 0.1597, 0.4199, -0.5562]],
    [[-0.5484, -0.6654, -0.2672, 0.7117], [0.7234, -0.6219, -5.6812, 2.6297],
     [33.3389, -18.3000, -62.2500, 52.0781], [-3.5000, 0.0016, 1.1477, 0.1062], [0.4659, -0.3296, -0.0876, -0.0329]],
    [[-0.6000, -0.3566, -2.5000, 2.3250], [0.2937, 0.0496, -5.6812, 1.8415],
     [21.0000, -4.7656, -21.5906, 7.2492], [-3.5000, -0.1554, 1.4062, 0.3988], [0.0032, 0.0766, -0.0656, -0.1294]],
    [[-1.0156, -0.3670, 1.0078, 1.4051], [0.2875, -0.5328, -3.8500, 3.3750],
     [14.0000, -0.9999, -7.1406, 7.5469], [-3.4000, -0.1078, -1.0750, 1.5702], [-0.0672, 0.4016, 0.3017, -0.4844]],
    [[-1.0000, 0.0211, 0.5025, -0.5119], [-0.3000, 0.1922, 0.7023, -1.6317],
     [19.0000, -5.0000, 1.2438, -1.9094], [-4.0000, 0.0250, 0.3844, 0.2656], [1.0468, -0.3788, -2.4517, 1.4656]],
    [[-1.0500, 0.0289, 0.4260, 0.3590], [-0.3250, 0.1156, 0.7781, 0.0025],
     [31.0625, -14.5000, -46.1148, 55.3750], [-7.2312, 0.4050, 13.3500, 0.6234], [1.5000, -0.6426, 1.8564, 0.5636]],
];

/// Perez 1990 diffuse horizontal luminous efficacy: a + b W + c cos Z + d ln Δ per ε bin.
#[rustfmt::skip]
const DIFFUSE_EFFICACY: [[f64; 4]; 8] = [
    [97.24, -0.46, 12.00, -8.91], [107.22, 1.15, 0.59, -3.95], [104.97, 2.96, -5.53, -8.77],
    [102.39, 5.59, -13.95, -13.90], [100.71, 5.94, -22.75, -23.74], [106.42, 3.83, -36.15, -28.83],
    [141.88, 1.90, -53.24, -14.03], [152.23, 0.35, -45.27, -7.98],
];

/// Perez 1990 direct normal luminous efficacy: a + b W + c e^{5.73 Z − 5} + d Δ per ε bin.
#[rustfmt::skip]
const DIRECT_EFFICACY: [[f64; 4]; 8] = [
    [57.20, -4.55, -2.98, 117.12], [98.99, -3.46, -1.21, 12.38], [109.83, -4.90, -1.71, -8.81],
    [110.34, -5.84, -1.99, -4.56], [106.36, -3.97, -1.75, -6.16], [107.19, -1.25, -1.51, -26.73],
    [105.75, 0.77, -1.26, -34.44], [101.18, 1.58, -1.10, -8.29],
];

/// What was measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PerezInput {
    /// Direct normal and diffuse horizontal irradiance, W/m² (gendaylit `-W`).
    Irradiance {
        direct_normal: f64,
        diffuse_horizontal: f64,
    },
    /// Direct normal and diffuse horizontal illuminance, lux (gendaylit `-L`).
    Illuminance {
        direct_normal: f64,
        diffuse_horizontal: f64,
    },
}

impl PerezInput {
    /// Irradiances (W/m²) or, with `lux`, illuminances: gendaylit's `-W` or `-L`.
    pub fn new(direct_normal: f64, diffuse_horizontal: f64, lux: bool) -> PerezInput {
        if lux {
            PerezInput::Illuminance {
                direct_normal,
                diffuse_horizontal,
            }
        } else {
            PerezInput::Irradiance {
                direct_normal,
                diffuse_horizontal,
            }
        }
    }
}

/// Options with gendaylit's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerezOptions {
    /// Ground reflectance (gendaylit `-g`, default 0.2).
    pub ground_reflectance: f64,
    /// Dew point, °C (gendaylit `-d`; outside −40..40 gendaylit uses the default).
    pub dew_point: f64,
}

impl Default for PerezOptions {
    fn default() -> Self {
        PerezOptions {
            ground_reflectance: 0.2,
            dew_point: DEFAULT_DEW_POINT_C,
        }
    }
}

/// Inputs gendaylit would not accept.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerezError {
    #[error("{0} must be a finite value >= 0 (got {1})")]
    Negative(&'static str, f64),
    #[error("ground reflectance must be in 0..=1 (got {0})")]
    GroundReflectance(f64),
}

/// The Perez sky, in Radiance radiance units (W/sr/m², luminance / 179).
#[derive(Debug, Clone, PartialEq)]
pub struct PerezSky {
    /// Unit vector towards the sun used by the distribution (altitude capped at 87°).
    pub sun: [f64; 3],
    /// Sun altitude used, degrees (capped at 87°).
    pub altitude: f64,
    /// Sky clearness ε (clamped to 1..12.009).
    pub epsilon: f64,
    /// Sky brightness Δ (clamped to 0.01..0.6).
    pub delta: f64,
    /// Atmospheric precipitable water content, cm.
    pub precipitable_water: f64,
    /// Day number of the year (gendaylit's, 365-day calendar) used for the eccentricity.
    pub day_number: u32,
    /// Eccentricity correction E0 = (R0/R)².
    pub eccentricity: f64,
    /// Relative optical air mass.
    pub air_mass: f64,
    /// Direct normal irradiance, W/m².
    pub direct_normal_irradiance: f64,
    /// Diffuse horizontal irradiance, W/m².
    pub diffuse_horizontal_irradiance: f64,
    /// Direct normal illuminance, lux.
    pub direct_normal_illuminance: f64,
    /// Diffuse horizontal illuminance, lux.
    pub diffuse_horizontal_illuminance: f64,
    /// Diffuse luminous efficacy, lm/W (0 for illuminance input, which needs none at the end).
    pub diffuse_efficacy: f64,
    /// Direct luminous efficacy, lm/W.
    pub direct_efficacy: f64,
    /// Perez coefficients a, b, c, d, e.
    pub coefficients: [f64; 5],
    /// Scale from relative luminance l(ζ, γ) to radiance (gendaylit's skyfunc A1).
    pub diffuse_normalization: f64,
    /// Ground radiance, W/sr/m², reflectance applied (A2).
    pub ground: f64,
    /// Zenith radiance, W/sr/m².
    pub zenith: f64,
    /// Radiance of the solar disc (W/sr/m²), None for a dark sky.
    pub solar_radiance: Option<f64>,
    /// Angular diameter of the solar disc, degrees (gendaylit's `solar source`: 0.533).
    pub sun_diameter: f64,
    /// Why gendaylit would print its zero "error sky" instead (sun below the horizon,
    /// no light at all, direct beyond the solar constant, a positive coefficient b).
    pub dark: Option<&'static str>,
}

/// gendaylit's day number: day of a 365-day year (no leap day).
pub fn day_number(month: u32, day: u32) -> u32 {
    const START: [u32; 12] = [0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334];
    START[(month.clamp(1, 12) - 1) as usize] + day
}

/// Spencer's eccentricity correction factor (R0/R)² for a day number.
pub fn eccentricity(day_number: u32) -> f64 {
    let g = 2.0 * PI * (day_number as f64 - 1.0) / 365.0;
    1.00011
        + 0.034221 * g.cos()
        + 0.00128 * g.sin()
        + 0.000719 * (2.0 * g).cos()
        + 0.000077 * (2.0 * g).sin()
}

/// Kasten (1966) relative air mass for a solar zenith angle in degrees (≤ 90).
pub fn air_mass(zenith_deg: f64) -> f64 {
    let z = zenith_deg.min(90.0);
    1.0 / (z.to_radians().cos() + 0.15 * (93.885 - z).powf(-1.253))
}

/// The ε bin (0..8) of the luminance and efficacy tables.
fn bin(epsilon: f64) -> usize {
    EPS_BINS.iter().take_while(|&&b| epsilon >= b).count()
}

fn clamp_params(eps: f64, delta: f64) -> (f64, f64) {
    let eps = if eps < 1.0 {
        1.0
    } else if eps > 12.01 {
        12.01 - 0.001
    } else {
        eps
    };
    (eps, delta.clamp(0.01, 0.6))
}

/// Sky clearness from irradiances and the solar zenith angle (radians).
pub fn clearness(direct_normal: f64, diffuse_horizontal: f64, zenith: f64) -> f64 {
    let k = 1.041 * zenith.powi(3);
    ((diffuse_horizontal + direct_normal) / diffuse_horizontal + k) / (1.0 + k)
}

/// Sky brightness from the diffuse horizontal irradiance, air mass and eccentricity.
pub fn brightness(diffuse_horizontal: f64, air_mass: f64, eccentricity: f64) -> f64 {
    diffuse_horizontal * air_mass / (SOLAR_CONSTANT_W * eccentricity)
}

/// Perez 1990 diffuse horizontal luminous efficacy (lm/W); `zenith` in radians.
pub fn diffuse_efficacy(epsilon: f64, delta: f64, water: f64, zenith: f64) -> f64 {
    let k = DIFFUSE_EFFICACY[bin(epsilon)];
    k[0] + k[1] * water + k[2] * zenith.cos() + k[3] * delta.ln()
}

/// Perez 1990 direct normal luminous efficacy (lm/W, not below 0); `zenith` in radians.
pub fn direct_efficacy(epsilon: f64, delta: f64, water: f64, zenith: f64) -> f64 {
    let k = DIRECT_EFFICACY[bin(epsilon)];
    (k[0] + k[1] * water + k[2] * (5.73 * zenith - 5.0).exp() + k[3] * delta).max(0.0)
}

/// Perez 1993 coefficients a..e for ε, Δ and the solar zenith angle (radians).
pub fn coefficients(epsilon: f64, delta: f64, zenith: f64) -> [f64; 5] {
    let mut delta = delta;
    if epsilon > 1.065 && epsilon < 2.8 && delta < 0.2 {
        delta = 0.2;
    }
    // The table's bins are looked up with ε in single precision.
    let n = bin(epsilon as f32 as f64);
    let x = |i: usize| LUM_COEFF[n][i].map(|v| v as f64);
    let lin = |i: usize| {
        let t = x(i);
        t[0] + t[1] * zenith + delta * (t[2] + t[3] * zenith)
    };
    if n > 0 {
        [lin(0), lin(1), lin(2), lin(3), lin(4)]
    } else {
        let c = x(2);
        let d = x(3);
        [
            lin(0),
            lin(1),
            (delta * (c[0] + c[1] * zenith)).powf(c[2]).exp() - c[3],
            -(delta * (d[0] + d[1] * zenith)).exp() + d[2] + delta * d[3],
            lin(4),
        ]
    }
}

/// Relative luminance l(ζ, γ) of the Perez model (ζ: zenith angle, γ: angle to the sun).
pub fn relative_luminance(k: &[f64; 5], cos_zeta: f64, gamma: f64) -> f64 {
    (1.0 + k[0] * (k[1] / cos_zeta).exp())
        * (1.0 + k[2] * (k[3] * gamma).exp() + k[4] * gamma.cos().powi(2))
}

/// gendaylit's normalising sum: l cos θ over its 145 fixed sky directions (zenith angles
/// 84..12° in rings of 30, 30, 24, 24, 18, 12 and 6 azimuths, and the zenith) times 2π/145.
fn gendaylit_integral(k: &[f64; 5], zenith: f64) -> f64 {
    const RINGS: [(f64, usize); 8] = [
        (84.0, 30),
        (72.0, 30),
        (60.0, 24),
        (48.0, 24),
        (36.0, 18),
        (24.0, 12),
        (12.0, 6),
        (0.0, 1),
    ];
    let mut sum = 0.0;
    for &(theta_deg, n) in &RINGS {
        let theta = theta_deg.to_radians();
        for j in 0..n {
            let phi = (j as f64 * 360.0 / n as f64).to_radians();
            let cg = zenith.cos() * theta.cos() + zenith.sin() * theta.sin() * phi.cos();
            let gamma = if cg > 1.0 { 0.0 } else { cg.acos() };
            // gendaylit keeps these values in single precision.
            let l = relative_luminance(k, theta.cos(), gamma) as f32 as f64;
            sum += l * theta.cos();
        }
    }
    sum * 2.0 * PI / 145.0
}

/// gensky's polynomial horizontal-illuminance factors (clear, intermediate).
fn normsc(intermediate: bool, altitude: f64) -> f64 {
    const CLEAR: [f64; 5] = [2.766521, 0.547665, -0.369832, 0.009237, 0.059229];
    const INTER: [f64; 5] = [3.5556, -2.7152, -1.3081, 1.0660, 0.60227];
    let c = if intermediate { &INTER } else { &CLEAR };
    let x = (altitude - PI / 4.0) / (PI / 4.0);
    c.iter().rev().fold(0.0, |acc, k| acc * x + k)
}

fn check(name: &'static str, v: f64) -> Result<f64, PerezError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(PerezError::Negative(name, v))
    }
}

impl PerezSky {
    /// The sky gendaylit makes (`gendaylit M D H -y Y -W dn dh` or `-L dn dh`) for a sun
    /// position and the day number of the date ([`day_number`]).
    pub fn gendaylit(
        input: PerezInput,
        sun: &SunPosition,
        day_number: u32,
        opts: &PerezOptions,
    ) -> Result<PerezSky, PerezError> {
        let (dn, dh) = match input {
            PerezInput::Irradiance {
                direct_normal,
                diffuse_horizontal,
            }
            | PerezInput::Illuminance {
                direct_normal,
                diffuse_horizontal,
            } => (
                check("direct normal value", direct_normal)?,
                check("diffuse horizontal value", diffuse_horizontal)?,
            ),
        };
        let rho = opts.ground_reflectance;
        if !(0.0..=1.0).contains(&rho) {
            return Err(PerezError::GroundReflectance(rho));
        }
        let td = if (-40.0..=40.0).contains(&opts.dew_point) {
            opts.dew_point
        } else {
            DEFAULT_DEW_POINT_C
        };
        let water = (0.07 * td - 0.075).exp();
        let mut alt = sun.altitude.to_radians();
        let azi = sun.azimuth.to_radians();
        if alt > 87f64.to_radians() {
            alt = 87f64.to_radians();
        }
        let dir = [-azi.sin() * alt.cos(), -azi.cos() * alt.cos(), alt.sin()];
        let zenith_deg = 90.0 - alt.to_degrees();
        let z = zenith_deg.to_radians();
        let e0 = eccentricity(day_number);
        let m = air_mass(zenith_deg);
        let mut sky = PerezSky {
            sun: dir,
            altitude: alt.to_degrees(),
            epsilon: 0.0,
            delta: 0.0,
            precipitable_water: water,
            day_number,
            eccentricity: e0,
            air_mass: m,
            direct_normal_irradiance: 0.0,
            diffuse_horizontal_irradiance: 0.0,
            direct_normal_illuminance: 0.0,
            diffuse_horizontal_illuminance: 0.0,
            diffuse_efficacy: 0.0,
            direct_efficacy: 0.0,
            coefficients: [0.0; 5],
            diffuse_normalization: 0.0,
            ground: 0.0,
            zenith: 0.0,
            solar_radiance: None,
            sun_diameter: 2.0 * HALF_SUN_ANGLE_DEG,
            dark: None,
        };
        if alt <= 0.0 {
            sky.dark = Some("sun below the horizon");
            return Ok(sky);
        }
        if dn + dh == 0.0 {
            sky.dark = Some("no direct or diffuse light with the sun up");
            return Ok(sky);
        }
        let (eps, delta, e_dn, e_dh, ev_dn, ev_dh, eff_dh, eff_dn);
        match input {
            PerezInput::Irradiance { .. } => {
                if dn > SOLAR_CONSTANT_W {
                    sky.dark = Some("direct irradiance exceeds the solar constant");
                    return Ok(sky);
                }
                (eps, delta) = clamp_params(clearness(dn, dh, z), brightness(dh, m, e0));
                eff_dh = diffuse_efficacy(eps, delta, water, z);
                eff_dn = direct_efficacy(eps, delta, water, z);
                (e_dn, e_dh) = (dn, dh);
                (ev_dn, ev_dh) = (dn * eff_dn, dh * eff_dh);
            }
            PerezInput::Illuminance { .. } => {
                if dn > SOLAR_CONSTANT_LUX {
                    sky.dark = Some("direct illuminance exceeds the solar constant");
                    return Ok(sky);
                }
                // gendaylit's fixed-point search for the irradiances: start from the solar
                // constants' ratio, then divide by the efficacies; at most nine rounds.
                let k = SOLAR_CONSTANT_W / SOLAR_CONSTANT_LUX;
                let (mut idh, mut idn) = (dh * k, dn * k);
                let (mut e, mut d) = clamp_params(clearness(idn, idh, z), brightness(idh, m, e0));
                let (mut t1, mut t2) = (0.1, 0.1);
                let mut rounds = 0;
                let inside =
                    |e: f64, d: f64| (1.0..=12.01).contains(&e) && (0.01..=0.6).contains(&d);
                while ((idh - t1).abs() > 10.0 || (idn - t2).abs() > 10.0 || inside(e, d))
                    && rounds != 9
                {
                    t1 = idh;
                    t2 = idn;
                    rounds += 1;
                    idh = dh / diffuse_efficacy(e, d, water, z);
                    let de = direct_efficacy(e, d, water, z);
                    idn = if de < 0.1 { 0.0 } else { dn / de };
                    (e, d) = clamp_params(clearness(idn, idh, z), brightness(idh, m, e0));
                }
                (eps, delta) = (e, d);
                (e_dn, e_dh, ev_dn, ev_dh) = (idn, idh, dn, dh);
                eff_dh = if idh > 0.0 { dh / idh } else { 0.0 };
                eff_dn = if idn > 0.0 { dn / idn } else { 0.0 };
            }
        }
        let k = coefficients(eps, delta, z);
        let norm = ev_dh / gendaylit_integral(&k, z) / WHITE_EFFICACY_LM_PER_W;
        let omega = 2.0 * PI * (1.0 - HALF_SUN_ANGLE_DEG.to_radians().cos());
        let solar = ev_dn / omega / WHITE_EFFICACY_LM_PER_W;
        let zenith = relative_luminance(&k, 1.0, z) * norm;
        let factor = if eps == 1.0 {
            0.777778
        } else if eps >= 6.0 {
            let f2 = 0.274 * (0.91 + 10.0 * (-3.0 * z).exp() + 0.45 * dir[2] * dir[2]);
            normsc(false, alt) / f2 / PI
        } else {
            let f2 =
                (2.739 + 0.9891 * (0.3119 + 2.6 * alt).sin()) * (-z * (0.4441 + 1.48 * alt)).exp();
            normsc(true, alt) / f2 / PI
        };
        let mut ground = zenith * factor;
        if eps > 1.0 {
            ground += 6.8e-5 / PI * solar * dir[2];
        }
        sky.epsilon = eps;
        sky.delta = delta;
        sky.direct_normal_irradiance = e_dn;
        sky.diffuse_horizontal_irradiance = e_dh;
        sky.direct_normal_illuminance = ev_dn;
        sky.diffuse_horizontal_illuminance = ev_dh;
        sky.diffuse_efficacy = eff_dh;
        sky.direct_efficacy = eff_dn;
        sky.coefficients = k;
        if k[1] > 0.0 {
            sky.dark = Some("positive Perez coefficient b");
            return Ok(sky);
        }
        sky.diffuse_normalization = norm;
        sky.zenith = zenith;
        sky.ground = ground * rho;
        sky.solar_radiance = Some(if eps > 1.0 { solar } else { 0.0 });
        Ok(sky)
    }

    /// Sky radiance (W/sr/m², Radiance units) towards unit direction `d`, the ground glow
    /// blended in below the horizon as perezlum.cal does. Excludes the solar disc.
    pub fn radiance(&self, d: [f64; 3]) -> f64 {
        if self.dark.is_some() {
            return 0.0;
        }
        let cosg = d[0] * self.sun[0] + d[1] * self.sun[1] + d[2] * self.sun[2];
        let gamma = cosg.clamp(-1.0, 1.0).acos();
        let k = &self.coefficients;
        let dz = if d[2] - 0.01 > 0.0 { d[2] } else { 0.01 };
        let sky = self.diffuse_normalization
            * (1.0 + k[0] * (k[1] / dz).exp())
            * (1.0 + k[2] * (k[3] * gamma).exp() + k[4] * cosg * cosg);
        let wa = (d[2] + 1.01).powi(10);
        let wb = (d[2] + 1.01).powi(-10);
        (wa * sky + wb * self.ground) / (wa + wb)
    }

    /// Rescales the sky term (not the ground glow) so that the numerically integrated
    /// horizontal illuminance ([`horizontal_illuminance`](Self::horizontal_illuminance)
    /// with `n`) equals the diffuse horizontal illuminance, instead of gendaylit's
    /// 145-direction sum (which leaves the true integral off by up to a few per cent).
    /// Returns the factor applied.
    pub fn normalize_exactly(&mut self, n: usize) -> f64 {
        if self.dark.is_some() || self.diffuse_normalization <= 0.0 {
            return 1.0;
        }
        let with_sky = self.horizontal_illuminance(n);
        let saved = self.diffuse_normalization;
        self.diffuse_normalization = 0.0;
        let ground_only = self.horizontal_illuminance(n);
        let s = (self.diffuse_horizontal_illuminance - ground_only) / (with_sky - ground_only);
        self.diffuse_normalization = saved * s;
        self.zenith *= s;
        s
    }

    /// Horizontal illuminance (lux) of the sky function over the upper hemisphere,
    /// integrated numerically with `n` × 4n midpoint cells in (cos θ, φ): the check of
    /// gendaylit's 145-direction normalisation.
    pub fn horizontal_illuminance(&self, n: usize) -> f64 {
        let mut sum = 0.0;
        for i in 0..n {
            let mu = (i as f64 + 0.5) / n as f64;
            let s = (1.0 - mu * mu).sqrt();
            for j in 0..4 * n {
                let phi = (j as f64 + 0.5) / (4 * n) as f64 * 2.0 * PI;
                sum += self.radiance([s * phi.cos(), s * phi.sin(), mu]) * mu;
            }
        }
        sum * (2.0 * PI / (4 * n) as f64) / n as f64 * WHITE_EFFICACY_LM_PER_W
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sun_at(altitude: f64, azimuth: f64) -> SunPosition {
        let (a, z) = (altitude.to_radians(), azimuth.to_radians());
        SunPosition {
            altitude,
            azimuth,
            direction: [-z.sin() * a.cos(), -z.cos() * a.cos(), a.sin()],
            declination: 0.0,
            solar_time: 12.0,
        }
    }

    fn w(dn: f64, dh: f64) -> PerezInput {
        PerezInput::Irradiance {
            direct_normal: dn,
            diffuse_horizontal: dh,
        }
    }

    #[test]
    fn clearness_brightness_by_hand() {
        // Sun 30° up (Z = 60° = π/3), 1 January (day 1, E0 = 1.00011 + 0.034221 + 0.000719
        // = 1.035050), 500 W/m² direct, 100 W/m² diffuse.
        // Z³ = 1.148381, 1.041 Z³ = 1.195464: ε = (6 + 1.195464)/2.195464 = 3.277423.
        // Air mass 1/(0.5 + 0.15 · 33.885^−1.253) = 1/(0.5 + 0.0018155) = 1.992764;
        // Δ = 100 · 1.992769 / (1367 · 1.035050) = 0.140840.
        let s = PerezSky::gendaylit(
            w(500.0, 100.0),
            &sun_at(30.0, 0.0),
            1,
            &PerezOptions::default(),
        )
        .unwrap();
        assert!(
            (s.eccentricity - 1.035050).abs() < 1e-6,
            "{}",
            s.eccentricity
        );
        assert!((s.epsilon - 3.277423).abs() < 2e-6, "{}", s.epsilon);
        assert!((s.air_mass - 1.992764).abs() < 2e-5, "{}", s.air_mass);
        assert!((s.delta - 0.140840).abs() < 2e-6, "{}", s.delta);
        assert!((s.precipitable_water - 2.0).abs() < 1e-8);
        // Bin 6 (2.8 ≤ ε < 4.5): diffuse efficacy 106.42 + 3.83·2 − 36.15·0.5 − 28.83 ln Δ.
        let eff = 106.42 + 7.66 - 18.075 - 28.83 * 0.140840f64.ln();
        assert!(
            (s.diffuse_efficacy - eff).abs() < 1e-3,
            "{} {eff}",
            s.diffuse_efficacy
        );
        // Direct: 107.19 − 1.25·2 − 1.51 e^{5.73·π/3 − 5} − 26.73 Δ.
        let effd = 107.19 - 2.5 - 1.51 * (5.73 * PI / 3.0 - 5.0).exp() - 26.73 * 0.140840;
        assert!(
            (s.direct_efficacy - effd).abs() < 1e-3,
            "{} {effd}",
            s.direct_efficacy
        );
        // Coefficient a of bin 6 with Z = π/3 (ε ≥ 2.8, so Δ is not raised to 0.2):
        // a = −1.0156 − 0.3670 Z + Δ(1.0078 + 1.4051 Z).
        let zz = PI / 3.0;
        let a = -1.0156 - 0.3670 * zz + 0.140840 * (1.0078 + 1.4051 * zz);
        assert!((s.coefficients[0] - a).abs() < 1e-5, "{:?}", s.coefficients);
        // Solar radiance: E_vdn / (2π(1 − cos 0.2665°)) / 179.
        let omega = 2.0 * PI * (1.0 - 0.2665f64.to_radians().cos());
        let sol = 500.0 * s.direct_efficacy / omega / 179.0;
        assert!((s.solar_radiance.unwrap() / sol - 1.0).abs() < 1e-12);
        assert!(s.dark.is_none());
    }

    #[test]
    fn low_clearness_raises_delta_for_coefficients() {
        // ε in 1.065..2.8 with a small Δ: coefficients use Δ = 0.2.
        let k = coefficients(1.5, 0.05, 1.0);
        let k2 = coefficients(1.5, 0.2, 1.0);
        assert_eq!(k, k2);
        assert_ne!(coefficients(5.0, 0.05, 1.0), coefficients(5.0, 0.2, 1.0));
    }

    #[test]
    fn integral_matches_diffuse_illuminance() {
        let opts = PerezOptions::default();
        let mut worst: f64 = 0.0;
        for &(alt, dn, dh) in &[
            (60.0, 800.0, 100.0),
            (30.0, 500.0, 150.0),
            (15.0, 200.0, 120.0),
            (45.0, 0.0, 250.0),
            (70.0, 50.0, 400.0),
            (10.0, 600.0, 60.0),
        ] {
            let mut s = PerezSky::gendaylit(w(dn, dh), &sun_at(alt, 30.0), 172, &opts).unwrap();
            let e = s.horizontal_illuminance(400);
            let rel = e / s.diffuse_horizontal_illuminance - 1.0;
            eprintln!(
                "alt {alt} dn {dn} dh {dh}: eps {:.3}, gendaylit normalisation off by {rel:+.4}",
                s.epsilon
            );
            worst = worst.max(rel.abs());
            // gendaylit's 145-direction sum: within a few per cent.
            assert!(rel.abs() < 0.03, "alt {alt} dn {dn} dh {dh}: {rel}");
            // Exact normalisation: the integral on a finer grid within 0.1 %.
            s.normalize_exactly(200);
            let rel = s.horizontal_illuminance(600) / s.diffuse_horizontal_illuminance - 1.0;
            assert!(rel.abs() < 1e-3, "exact: alt {alt} dn {dn} dh {dh}: {rel}");
        }
        eprintln!("worst gendaylit integral deviation {worst:.4}");
    }

    #[test]
    fn illuminance_input_round_trips() {
        let opts = PerezOptions::default();
        let a = PerezSky::gendaylit(w(600.0, 120.0), &sun_at(40.0, 0.0), 100, &opts).unwrap();
        let b = PerezSky::gendaylit(
            PerezInput::Illuminance {
                direct_normal: a.direct_normal_illuminance,
                diffuse_horizontal: a.diffuse_horizontal_illuminance,
            },
            &sun_at(40.0, 0.0),
            100,
            &opts,
        )
        .unwrap();
        assert!(
            (b.epsilon / a.epsilon - 1.0).abs() < 0.02,
            "{} {}",
            a.epsilon,
            b.epsilon
        );
        assert!(
            (b.delta / a.delta - 1.0).abs() < 0.02,
            "{} {}",
            a.delta,
            b.delta
        );
        assert!((b.diffuse_normalization / a.diffuse_normalization - 1.0).abs() < 0.02);
    }

    #[test]
    fn dark_and_bad_inputs() {
        let opts = PerezOptions::default();
        let s = PerezSky::gendaylit(w(100.0, 50.0), &sun_at(-5.0, 0.0), 1, &opts).unwrap();
        assert!(s.dark.is_some());
        assert_eq!(s.radiance([0.0, 0.0, 1.0]), 0.0);
        assert!(PerezSky::gendaylit(w(-1.0, 50.0), &sun_at(20.0, 0.0), 1, &opts).is_err());
        assert!(PerezSky::gendaylit(w(1.0, f64::NAN), &sun_at(20.0, 0.0), 1, &opts).is_err());
        let s = PerezSky::gendaylit(w(1400.0, 50.0), &sun_at(20.0, 0.0), 1, &opts).unwrap();
        assert!(s.dark.is_some());
    }

    #[test]
    fn ground_below_horizon() {
        let s = PerezSky::gendaylit(
            w(700.0, 100.0),
            &sun_at(50.0, 0.0),
            180,
            &PerezOptions::default(),
        )
        .unwrap();
        let g = s.radiance([0.0, 0.0, -1.0]);
        assert!((g / s.ground - 1.0).abs() < 1e-6);
        assert!((s.radiance([0.0, 0.0, 1.0]) / s.zenith - 1.0).abs() < 1e-5);
    }
}
