//! Hourly sky matrices as Radiance's `gendaymtx` (`src/gen/gendaymtx.c`, Ian Ashdown's
//! Perez code with G. Ward's patch and sun handling) computes them: one column per weather
//! time step, one row per patch of a [`SkyPatches`] subdivision (row 0 the ground), three
//! values (R, G, B) per entry, in Radiance radiance units W/sr/m² (so that
//! 179 lm/W × (0.265 R + 0.670 G + 0.065 B) is the luminance in cd/m²).
//!
//! For each time step, in gendaymtx's order:
//! 1. the sun from gendaymtx's own solar position ([`SunModel::Gendaymtx`]: the
//!    sinusoidal declination 0.4093 sin(2π(J − 81)/365) and equation of time
//!    0.170 sin(4π(J − 80)/373) − 0.129 sin(2π(J − 8)/355) of `sun.c`'s `sdec`/`stadj`, J
//!    the day of a 365-day year, one more after a February 29 has been read) at the
//!    record's hour (the middle of the hour for EPW/TMY3, see [`crate::weather`]);
//! 2. a step with direct + diffuse ≤ 10⁻⁴ is black (ground included);
//! 3. Perez et al. 1990 sky clearness ε (kept in 1..11.9) and brightness Δ (kept in
//!    0.01..0.6) from the irradiances, with the solar zenith angle kept in 3°..90°,
//!    Kasten's air mass, Spencer's eccentricity and the precipitable water
//!    exp(0.07 T_d − 0.075) cm of the dew point T_d (11 °C for `.wea` input; for EPW input
//!    the mean of the record's and the two previous records' dew points, as gendaymtx
//!    reading an EPW file does since Radiance 6.0's `loadEPW.c`, see [`DewPoint`]);
//!    diffuse and direct luminous efficacies of the ε bin; illuminance input (`.wea`
//!    units 3) goes through gendaymtx's five-round fixed-point search instead;
//! 4. the ground patch: (E_vh,diffuse + E_vn,direct · sin α) / (π · 179) × ground
//!    reflectance (direct term only with the sun up);
//! 5. every sky patch gets the Perez et al. 1993 relative luminance at its centre,
//!    normalised so that Σ L_p cos θ_p Ω_p over the sky patches equals the diffuse
//!    horizontal illuminance, divided by 179 and multiplied by the sky colour;
//! 6. the sun: its direct normal illuminance / 179 goes to the four patches whose centres
//!    are nearest the sun (largest dot product), patch i receiving the share
//!    w_i / Σ w, w_i = 1 / (1.002 − cos γ_i), divided by its solid angle.
//!
//! `-O1` ([`SkyOutput::Solar`]) replaces the illuminances by irradiance × 179 before steps
//! 4–6, so the values are solar (not visible) radiance. `-d`, `-s`, `-m`, `-g`, `-c`, `-r`,
//! `-u`, `-i` and `-A` are options here and `-D` (the suns, for rcontrib) is
//! [`sun_steps`]; `-M`/`-n` (modifier list, no matrix) and `-5` (fixed sun solid angle for
//! the five-phase method) are not implemented.
//!
//! The reference is gendaymtx of Radiance 6 as of 2025 (`LBNL-ETA/Radiance`,
//! `src/gen/gendaymtx.c` with `loadEPW.c`; the 2024 change "improved consistency with
//! gendaylit" added the lower bound of ε and the upper bound 0.6 of Δ).

use std::f64::consts::PI;

use rayon::prelude::*;

use crate::matrix::{write_matrix, Matrix, MatrixFormat};
use crate::patches::{direction, PatchError, SkyPatches};
use crate::weather::{Weather, WeatherRecord, WeatherSite, WeatherUnits};

/// Radiance's luminous efficacy of its radiance unit, lm/W (`WHTEFFICACY`).
pub const WHITE_EFFICACY: f64 = 179.0;
/// Radiance's luminance weights of R, G, B (`bright()`: 0.265, 0.670, 0.065).
pub const RGB_LUMINANCE: [f64; 3] = [0.265, 0.670, 0.065];
/// gendaymtx's default sky colour (`-c 0.960 1.004 1.118`).
pub const DEFAULT_SKY_COLOR: [f64; 3] = [0.960, 1.004, 1.118];
/// gendaymtx's fixed surface dew point, °C.
pub const DEW_POINT_C: f64 = 11.0;
/// Number of patches gendaymtx spreads the sun over (`NSUNPATCH`).
pub const SUN_PATCHES: usize = 4;
/// gendaymtx's solar constant, W/m².
pub const SOLAR_CONSTANT_W: f64 = 1367.0;
/// gendaymtx's solar constant in lux.
pub const SOLAR_CONSTANT_LUX: f64 = 127_500.0;
/// Half the solar disc (gendaymtx `SUN_ANG_DEG / 2`): the sun counts as "in the sky" for
/// `-u` while its altitude is above minus this.
pub const HALF_SUN_DEG: f64 = 0.2665;

/// Which parts go into the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkyParts {
    /// Sky, ground and sun (gendaymtx default).
    SunAndSky,
    /// The sun only: sky and ground black (`-d`).
    SunOnly,
    /// Sky and ground, no sun (`-s`).
    SkyOnly,
}

/// What the values measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkyOutput {
    /// Visible radiance, luminance / 179 (`-O0`, the default).
    Visible,
    /// Total solar radiance, W/sr/m² (`-O1`).
    Solar,
}

/// Which solar position to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SunModel {
    /// gendaymtx's: `sdec`/`stadj`/`salt`/`sazi` of Radiance's `sun.c` (no year).
    Gendaymtx,
    /// Michalsky (1988) as `candela_scene::sky::sun_position` (gensky `-y`): more
    /// accurate (about 0.01°), needs a year: the record's, else `default_year`.
    Michalsky {
        /// Year for records without one (`.wea` files).
        default_year: i32,
    },
}

/// Options, with gendaymtx's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkyMatrixOptions {
    /// Reinhart subdivision MF (`-m`, 1 = Tregenza).
    pub subdivision: u32,
    /// `-d` / `-s`.
    pub parts: SkyParts,
    /// `-O0` / `-O1`.
    pub output: SkyOutput,
    /// Ground reflectance per channel (`-g`, 0.2 0.2 0.2).
    pub ground_reflectance: [f64; 3],
    /// Sky colour (`-c`, 0.960 1.004 1.118; its luminance should be 1).
    pub sky_color: [f64; 3],
    /// Rotation of the sky about the zenith, degrees counter-clockwise seen from above,
    /// i.e. towards west (`-r`).
    pub rotation_deg: f64,
    /// Skip time steps with the sun below −0.2665° (`-u`).
    pub sun_hours_only: bool,
    /// Solar position model.
    pub sun_model: SunModel,
    /// Dew point for the precipitable water of the luminous efficacies.
    pub dew_point: DewPoint,
    /// Time-step length in minutes for gendaymtx's `-i`: a step whose solar time is within
    /// half a step of sunrise (sunset) is evaluated halfway between sunrise (sunset) and
    /// the end (start) of the step; 0 (the default) leaves times alone.
    pub time_interval_min: f64,
}

/// Where the dew point comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DewPoint {
    /// One value for every step, °C (gendaymtx reading a `.wea` file: 11 °C).
    Fixed(f64),
    /// The records' dew points as gendaymtx reads an EPW file: the mean of this record's
    /// and the two previous records' values (the first record's counted three times);
    /// a record without one keeps the previous step's value and restarts the mean; 11 °C
    /// until a record has one. `.wea` files have none, so this is 11 °C for them.
    FromWeather,
}

impl Default for SkyMatrixOptions {
    fn default() -> Self {
        SkyMatrixOptions {
            subdivision: 1,
            parts: SkyParts::SunAndSky,
            output: SkyOutput::Visible,
            ground_reflectance: [0.2; 3],
            sky_color: DEFAULT_SKY_COLOR,
            rotation_deg: 0.0,
            sun_hours_only: false,
            sun_model: SunModel::Gendaymtx,
            dew_point: DewPoint::FromWeather,
            time_interval_min: 0.0,
        }
    }
}

/// Why no sky matrix could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkyMatrixError {
    /// The subdivision MF is not accepted.
    #[error(transparent)]
    Patches(#[from] PatchError),
    /// An option value is out of range (negative or non-finite reflectance, colour,
    /// rotation).
    #[error("{0}")]
    Option(String),
    /// Nothing left to compute (no records, or `-u` and the sun never up); names the
    /// weather file.
    #[error("{0}: no time steps to put in the matrix")]
    Empty(String),
}

/// Sun angles as gendaymtx uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolarAngles {
    /// Altitude, radians.
    pub altitude: f64,
    /// Azimuth from north towards east, radians, the rotation applied.
    pub azimuth: f64,
}

impl SolarAngles {
    /// Unit vector towards the sun (x east, y north, z up).
    pub fn direction(&self) -> [f64; 3] {
        direction(self.altitude, self.azimuth)
    }
}

/// The day number gendaymtx gives a date: day of a 365-day year (Radiance `jdate`), 60 for
/// February 29, and one more for every later date once a February 29 has been seen.
pub fn day_number(month: u32, day: u32, leap_seen: bool) -> u32 {
    const START: [u32; 12] = [0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334];
    if month == 2 && day == 29 {
        return 60;
    }
    START[(month.clamp(1, 12) - 1) as usize] + day + leap_seen as u32
}

/// gendaymtx's solar position (Radiance `sun.c`: `sdec`, `stadj`, `salt`, `sazi`) for day
/// number `jd` and local standard time `hour`, rotated by `rotation_deg` (gendaymtx `-r`).
pub fn gendaymtx_sun(site: &WeatherSite, jd: u32, hour: f64, rotation_deg: f64) -> SolarAngles {
    let lat = site.latitude.to_radians();
    let sd = 0.4093 * (2.0 * PI / 365.0 * (jd as f64 - 81.0)).sin();
    let h = (hour + stadj(site, jd)) * (PI / 12.0);
    let alt = (lat.sin() * sd.sin() - lat.cos() * sd.cos() * h.cos()).asin();
    let sazi = -(sd.cos() * h.sin()).atan2(-lat.cos() * sd.sin() - lat.sin() * sd.cos() * h.cos());
    SolarAngles {
        altitude: alt,
        azimuth: sazi + PI - rotation_deg.to_radians(),
    }
}

/// Solar position for a record by the chosen model.
pub fn solar_angles(
    model: SunModel,
    site: &WeatherSite,
    rec: &WeatherRecord,
    jd: u32,
    rotation_deg: f64,
) -> SolarAngles {
    match model {
        SunModel::Gendaymtx => gendaymtx_sun(site, jd, rec.hour, rotation_deg),
        SunModel::Michalsky { default_year } => {
            let s = candela_scene::sky::sun_position(
                rec.year.unwrap_or(default_year),
                rec.month,
                rec.day,
                rec.hour,
                &site.site(),
            );
            // sky.rs: azimuth from south, positive towards west.
            SolarAngles {
                altitude: s.altitude.to_radians(),
                azimuth: (s.azimuth + 180.0 - rotation_deg).to_radians(),
            }
        }
    }
}

/// Perez et al. 1993 coefficients (Table 1: per ε bin, a..e as x0 + x1 Z + Δ(x2 + x3 Z)).
#[rustfmt::skip]
const PEREZ: [[f64; 20]; 8] = [
    [1.3525, -0.2576, -0.2690, -1.4366, -0.7670, 0.0007, 1.2734, -0.1233, 2.8000, 0.6004,
     1.2375, 1.0000, 1.8734, 0.6297, 0.9738, 0.2809, 0.0356, -0.1246, -0.5718, 0.9938],
    [-1.2219, -0.7730, 1.4148, 1.1016, -0.2054, 0.0367, -3.9128, 0.9156, 6.9750, 0.1774,
     6.4477, -0.1239, -1.5798, -0.5081, -1.7812, 0.1080, 0.2624, 0.0672, -0.2190, -0.4285],
    [-1.1000, -0.2515, 0.8952, 0.0156, 0.2782, -0.1812, -4.5000, 1.1766, 24.7219, -13.0812,
     -37.7000, 34.8438, -5.0000, 1.5218, 3.9229, -2.6204, -0.0156, 0.1597, 0.4199, -0.5562],
    [-0.5484, -0.6654, -0.2672, 0.7117, 0.7234, -0.6219, -5.6812, 2.6297, 33.3389, -18.3000,
     -62.2500, 52.0781, -3.5000, 0.0016, 1.1477, 0.1062, 0.4659, -0.3296, -0.0876, -0.0329],
    [-0.6000, -0.3566, -2.5000, 2.3250, 0.2937, 0.0496, -5.6812, 1.8415, 21.0000, -4.7656,
     -21.5906, 7.2492, -3.5000, -0.1554, 1.4062, 0.3988, 0.0032, 0.0766, -0.0656, -0.1294],
    [-1.0156, -0.3670, 1.0078, 1.4051, 0.2875, -0.5328, -3.8500, 3.3750, 14.0000, -0.9999,
     -7.1406, 7.5469, -3.4000, -0.1078, -1.0750, 1.5702, -0.0672, 0.4016, 0.3017, -0.4844],
    [-1.0000, 0.0211, 0.5025, -0.5119, -0.3000, 0.1922, 0.7023, -1.6317, 19.0000, -5.0000,
     1.2438, -1.9094, -4.0000, 0.0250, 0.3844, 0.2656, 1.0468, -0.3788, -2.4517, 1.4656],
    [-1.0500, 0.0289, 0.4260, 0.3590, -0.3250, 0.1156, 0.7781, 0.0025, 31.0625, -14.5000,
     -46.1148, 55.3750, -7.2312, 0.4050, 13.3500, 0.6234, 1.5000, -0.6426, 1.8564, 0.5636],
];

/// Perez et al. 1990 Table 4: diffuse efficacy a + b W + c cos Z + d ln Δ.
#[rustfmt::skip]
const DIFFUSE_EFF: [[f64; 4]; 8] = [
    [97.24, -0.46, 12.00, -8.91], [107.22, 1.15, 0.59, -3.95], [104.97, 2.96, -5.53, -8.77],
    [102.39, 5.59, -13.95, -13.90], [100.71, 5.94, -22.75, -23.74], [106.42, 3.83, -36.15, -28.83],
    [141.88, 1.90, -53.24, -14.03], [152.23, 0.35, -45.27, -7.98],
];

/// Perez et al. 1990 Table 4: direct efficacy a + b W + c e^{5.73 Z − 5} + d Δ.
#[rustfmt::skip]
const DIRECT_EFF: [[f64; 4]; 8] = [
    [57.20, -4.55, -2.98, 117.12], [98.99, -3.46, -1.21, 12.38], [109.83, -4.90, -1.71, -8.81],
    [110.34, -5.84, -1.99, -4.56], [106.36, -3.97, -1.75, -6.16], [107.19, -1.25, -1.51, -26.73],
    [105.75, 0.77, -1.26, -34.44], [101.18, 1.58, -1.10, -8.29],
];

/// Upper bounds of the ε bins (gendaymtx `SkyClearCat`, the last one 12.01).
const EPS_UPPER: [f64; 8] = [1.065, 1.230, 1.500, 1.950, 2.800, 4.500, 6.200, 12.01];

fn category(eps: f64) -> usize {
    // gendaymtx: the first bin with lower <= ε < upper; ε is >= 1 and capped, so one
    // always matches (index 7 is kept for anything past the table, which C would overrun).
    EPS_UPPER.iter().position(|&u| eps < u).unwrap_or(7)
}

/// The Perez quantities of one time step.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Perez {
    zenith: f64,
    eps: f64,
    delta: f64,
    index: usize,
    water: f64,
    e0: f64,
    air_mass: f64,
}

impl Perez {
    fn diffuse_eff(&self) -> f64 {
        let k = DIFFUSE_EFF[self.index];
        k[0] + k[1] * self.water + k[2] * self.zenith.cos() + k[3] * self.delta.ln()
    }

    fn direct_eff(&self) -> f64 {
        let k = DIRECT_EFF[self.index];
        (k[0] + k[1] * self.water + k[2] * (5.73 * self.zenith - 5.0).exp() + k[3] * self.delta)
            .max(0.0)
    }

    /// Clearness and brightness from irradiances, kept in 1..`eps_cap` and 0.01..0.6.
    fn set_params(&mut self, dir_irrad: f64, diff_irrad: f64, eps_cap: f64) {
        let z3 = self.zenith.powi(3);
        self.delta = diff_irrad * self.air_mass / (SOLAR_CONSTANT_W * self.e0);
        self.eps = ((diff_irrad + dir_irrad) / diff_irrad + 1.041 * z3) / (1.0 + 1.041 * z3);
        if self.eps > eps_cap {
            self.eps = eps_cap;
        } else if self.eps < 1.0 {
            self.eps = 1.0;
        }
        self.delta = self.delta.clamp(0.01, 0.6);
    }

    /// Coefficients a..e (Perez 1993 eqs. 6–8; Δ raised to 0.2 for 1.065 < ε < 2.8).
    fn coefficients(&self) -> [f64; 5] {
        let mut delta = self.delta;
        if self.eps > 1.065 && self.eps < 2.8 && delta < 0.2 {
            delta = 0.2;
        }
        let x = &PEREZ[self.index];
        let z = self.zenith;
        let lin =
            |i: usize| x[4 * i] + x[4 * i + 1] * z + delta * (x[4 * i + 2] + x[4 * i + 3] * z);
        if self.index != 0 {
            [lin(0), lin(1), lin(2), lin(3), lin(4)]
        } else {
            [
                lin(0),
                lin(1),
                (delta * (x[8] + x[9] * z)).powf(x[10]).exp() - x[11],
                -(delta * (x[12] + x[13] * z)).exp() + x[14] + delta * x[15],
                lin(4),
            ]
        }
    }
}

/// What gendaymtx derives from the measured values of a step before it shapes the sky.
#[derive(Debug, Clone, Copy)]
struct Derived {
    perez: Perez,
    /// Direct normal and diffuse horizontal irradiance, W/m².
    irradiance: (f64, f64),
    /// Direct normal and diffuse horizontal illuminance, lux (179 × irradiance for `-O1`).
    illuminance: (f64, f64),
}

/// gendaymtx's `ComputeSky` up to the sky distribution: `None` for a black step
/// (direct + diffuse ≤ 1e-4).
fn derive(input: &StepInput, output: SkyOutput) -> Option<Derived> {
    let StepInput {
        units,
        direct,
        diffuse,
        sun,
        day_number: jd,
        dew_point,
    } = *input;
    if direct + diffuse <= 1e-4 {
        return None;
    }
    let alt = sun.altitude;
    let mut dir = direct;
    if units == WeatherUnits::HorizontalIrradiance && alt > 1e-6 {
        dir /= alt.sin();
    }
    let zenith = if alt <= 0.0 {
        PI / 2.0
    } else if alt >= 87f64.to_radians() {
        3f64.to_radians()
    } else {
        PI / 2.0 - alt
    };
    let zdeg = zenith.to_degrees();
    let g = (jd as f64 - 1.0) * (2.0 * PI / 365.0);
    let mut p = Perez {
        zenith,
        eps: 1.0,
        delta: 0.01,
        index: 0,
        water: (0.07 * dew_point - 0.075).exp(),
        e0: 1.00011
            + 0.034221 * g.cos()
            + 0.00128 * g.sin()
            + 0.000719 * (2.0 * g).cos()
            + 0.000077 * (2.0 * g).sin(),
        air_mass: 1.0 / (zenith.cos() + 0.15 * (93.885 - zdeg).powf(-1.253)),
    };
    let (dir_irrad, diff_irrad, mut dir_illum, mut diff_illum);
    if units != WeatherUnits::Illuminance {
        (dir_irrad, diff_irrad) = (dir, diffuse);
        p.set_params(dir_irrad, diff_irrad, 11.9);
        p.index = category(p.eps);
        diff_illum = diff_irrad * p.diffuse_eff();
        dir_illum = dir_irrad * p.direct_eff();
    } else {
        // CalcSkyParamFromIllum: start from the solar constants' ratio, then at most five
        // rounds dividing by the efficacies of the current bin.
        (dir_illum, diff_illum) = (dir, diffuse);
        let k = SOLAR_CONSTANT_W / SOLAR_CONSTANT_LUX;
        let (mut di, mut dn) = (diff_illum * k, dir_illum * k);
        p.set_params(dn, di, 12.0);
        let (mut t1, mut t2) = (0.1, 0.1);
        let mut count = 0;
        while ((di - t1).abs() > 10.0 || (dn - t2).abs() > 10.0) && count != 5 {
            t1 = di;
            t2 = dn;
            count += 1;
            p.index = category(p.eps);
            di = diff_illum / p.diffuse_eff();
            dn = p.direct_eff();
            if dn > 0.1 {
                dn = dir_illum / dn;
            }
            p.set_params(dn, di, 12.0);
        }
        p.index = category(p.eps);
        (dir_irrad, diff_irrad) = (dn, di);
    }
    if output == SkyOutput::Solar {
        diff_illum = diff_irrad * WHITE_EFFICACY;
        dir_illum = dir_irrad * WHITE_EFFICACY;
    }
    Some(Derived {
        perez: p,
        irradiance: (dir_irrad, diff_irrad),
        illuminance: (dir_illum, diff_illum),
    })
}

/// One column of a sky matrix with what gendaymtx derived on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct SkyStep {
    /// Patch values (R, G, B), W/sr/m², index 0 the ground.
    pub values: Vec<[f64; 3]>,
    /// The sun as used (altitude not capped; the Perez distribution caps it at 87°).
    pub sun: SolarAngles,
    /// Day number used for the eccentricity.
    pub day_number: u32,
    /// Direct normal and diffuse horizontal irradiance used, W/m² (after units 2's
    /// division by sin α, or the search for illuminance input).
    pub irradiance: (f64, f64),
    /// Direct normal and diffuse horizontal illuminance used, lux (× 179 of the
    /// irradiance for `-O1`).
    pub illuminance: (f64, f64),
    /// Sky clearness ε and brightness Δ (as capped), `None` for a black step.
    pub clearness: Option<(f64, f64)>,
    /// The patches that received the sun and their share of it (summing to 1).
    pub sun_patches: Vec<(usize, f64)>,
}

fn bright(c: [f64; 3]) -> f64 {
    RGB_LUMINANCE[0] * c[0] + RGB_LUMINANCE[1] * c[1] + RGB_LUMINANCE[2] * c[2]
}

/// The inputs of one column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInput {
    /// What `direct` and `diffuse` are.
    pub units: WeatherUnits,
    /// Direct value (normal irradiance W/m², horizontal irradiance, or normal lux).
    pub direct: f64,
    /// Diffuse horizontal value (W/m² or lux).
    pub diffuse: f64,
    /// The sun.
    pub sun: SolarAngles,
    /// Day number for the eccentricity ([`day_number`]).
    pub day_number: u32,
    /// Dew point, °C.
    pub dew_point: f64,
}

/// Computes one column as gendaymtx's `ComputeSky` and `AddDirect` (the option fields
/// `subdivision`, `sun_hours_only`, `sun_model`, `dew_point` and `time_interval_min` are
/// not used here: `patches` and `input` carry them).
pub fn sky_step(patches: &SkyPatches, input: &StepInput, opts: &SkyMatrixOptions) -> SkyStep {
    let n = patches.len();
    let sun = input.sun;
    let mut step = SkyStep {
        values: vec![[0.0; 3]; n],
        sun,
        day_number: input.day_number,
        irradiance: (0.0, 0.0),
        illuminance: (0.0, 0.0),
        clearness: None,
        sun_patches: Vec::new(),
    };
    let Some(d) = derive(input, opts.output) else {
        return step;
    };
    let (sky_color, ground_refl, sun_color) = match opts.parts {
        SkyParts::SunAndSky => (opts.sky_color, opts.ground_reflectance, 1.0),
        SkyParts::SunOnly => ([0.0; 3], [0.0; 3], 1.0),
        SkyParts::SkyOnly => (opts.sky_color, opts.ground_reflectance, 0.0),
    };
    let alt = sun.altitude;
    let p = d.perez;
    let zenith = p.zenith;
    let (dir_illum, diff_illum) = d.illuminance;
    step.irradiance = d.irradiance;
    step.illuminance = d.illuminance;
    step.clearness = Some((p.eps, p.delta));
    // Ground.
    let mut g0 = diff_illum;
    if alt > 0.0 {
        g0 += dir_illum * alt.sin();
    }
    g0 /= PI * WHITE_EFFICACY;
    step.values[0] = [
        g0 * ground_refl[0],
        g0 * ground_refl[1],
        g0 * ground_refl[2],
    ];
    // Sky patches.
    if bright(sky_color) > 1e-4 {
        let k = p.coefficients();
        let (cz, sz) = (zenith.cos(), zenith.sin());
        let mut rel = 0.0;
        let mut lum = vec![0.0f64; n];
        for (i, l) in lum.iter_mut().enumerate().skip(1) {
            let Some(q) = patches.patch(i) else { continue };
            let (palt, pazi) = (q.centre_altitude, q.centre_azimuth);
            let aas = (pazi - sun.azimuth).abs();
            let zsa = PI / 2.0 - palt;
            let cg = (cz * zsa.cos() + sz * zsa.sin() * aas.cos()).clamp(-1.0, 1.0);
            let gamma = cg.acos();
            let v = (1.0 + k[0] * (k[1] / zsa.cos()).exp())
                * (1.0 + k[2] * (k[3] * gamma).exp() + k[4] * gamma.cos() * gamma.cos());
            // gendaymtx keeps patch values in single precision.
            *l = (v.max(0.0) as f32) as f64;
            rel += *l * palt.sin() * q.solid_angle;
        }
        if rel <= 1e-6 {
            lum.iter_mut().skip(1).for_each(|l| *l = 1.0);
            rel = PI;
        }
        let s = diff_illum / rel / WHITE_EFFICACY;
        for (v, l) in step.values.iter_mut().zip(&lum).skip(1) {
            *v = [
                l * s * sky_color[0],
                l * s * sky_color[1],
                l * s * sky_color[2],
            ];
        }
    }
    // Sun.
    if dir_illum > 1e-4 && sun_color > 1e-4 {
        let sv = sun.direction();
        let mut near = [(-1.0f64, 0usize); SUN_PATCHES];
        for q in patches.iter().skip(1) {
            let c = q.centre;
            let d = c[0] * sv[0] + c[1] * sv[1] + c[2] * sv[2];
            if let Some(i) = near.iter().position(|&(nd, _)| d > nd) {
                near.copy_within(i..SUN_PATCHES - 1, i + 1);
                near[i] = (d, q.index);
            }
        }
        let w: Vec<f64> = near.iter().map(|&(d, _)| 1.0 / (1.002 - d)).collect();
        let wtot: f64 = w.iter().sum();
        for (&(_, pi), wi) in near.iter().zip(&w) {
            let share = wi / wtot;
            let dom = patches.solid_angle(pi).unwrap_or(1.0);
            let add = share * dir_illum / WHITE_EFFICACY / dom * sun_color;
            for c in step.values[pi].iter_mut() {
                *c += add;
            }
            step.sun_patches.push((pi, share));
        }
    }
    step
}

/// An hourly sky matrix: rows are patches (0 the ground), columns time steps.
#[derive(Debug, Clone, PartialEq)]
pub struct SkyMatrix {
    /// The subdivision of the rows.
    pub patches: SkyPatches,
    /// `patches.len() × steps × 3`, W/sr/m².
    pub matrix: Matrix,
    /// For each column, the index of its record in the weather file (all records unless
    /// `-u` dropped night steps; empty for an averaged matrix).
    pub records: Vec<usize>,
    /// Site latitude and longitude (east positive), degrees, for the `LATLONG=` line.
    pub latlong: (f64, f64),
    /// For an averaged matrix ([`SkyMatrix::average`]), the number of steps averaged
    /// (gendaymtx `-A` writes it as `NAVERAGED=`).
    pub averaged: Option<usize>,
}

fn check_options(o: &SkyMatrixOptions) -> Result<(), SkyMatrixError> {
    let bad = |v: f64| !v.is_finite() || v < 0.0;
    if o.ground_reflectance.iter().any(|&v| bad(v)) {
        return Err(SkyMatrixError::Option(format!(
            "ground reflectance must be finite and >= 0 (got {:?})",
            o.ground_reflectance
        )));
    }
    if o.sky_color.iter().any(|&v| bad(v)) {
        return Err(SkyMatrixError::Option(format!(
            "sky colour must be finite and >= 0 (got {:?})",
            o.sky_color
        )));
    }
    if !o.rotation_deg.is_finite() {
        return Err(SkyMatrixError::Option(format!(
            "rotation must be finite (got {})",
            o.rotation_deg
        )));
    }
    Ok(())
}

/// gendaymtx's sunrise and sunset in solar time (hours) for a date (its `solar_sunrise`,
/// `solar_sunset`: the sinusoidal declination of the 365-day [`day_number`] without leap
/// day, in single precision as there); NaN where the sun does not rise or set that day.
pub fn gendaymtx_sunrise_sunset(latitude_deg: f64, month: u32, day: u32) -> (f64, f64) {
    let jd = day_number(month, day, false) as f64;
    let sd = 0.4093 * (2.0 * PI / 365.0 * (jd - 81.0)).sin();
    let w = (-(latitude_deg.to_radians().tan() * sd.tan())) as f32;
    let half = (PI / 2.0 - (w as f64).atan2((1.0f32 - w * w).sqrt() as f64)) * 180.0 / (PI * 15.0);
    (12.0 - half, 12.0 + half)
}

/// gendaymtx's `-i` shift of a solar time `st` (hours) for steps of `interval_min`
/// minutes: within half a step of sunrise the time moves halfway between sunrise and the
/// end of the step, within half a step before sunset halfway between its start and sunset.
pub fn interval_adjusted(st: f64, sunrise_sunset: (f64, f64), interval_min: f64) -> f64 {
    if interval_min <= 0.0 {
        return st;
    }
    let h = interval_min / 120.0;
    let (rise, set) = sunrise_sunset;
    if (rise - st).abs() <= h {
        (st + h + rise) / 2.0
    } else if (set - st).abs() < h {
        (st - h + set) / 2.0
    } else {
        st
    }
}

/// Solar-time offset gendaymtx adds to the clock (its `stadj`), hours.
fn stadj(site: &WeatherSite, jd: u32) -> f64 {
    let j = jd as f64;
    let lon_west = (-site.longitude).to_radians();
    let meridian_west = (-15.0 * site.time_zone).to_radians();
    0.170 * (4.0 * PI / 373.0 * (j - 80.0)).sin() - 0.129 * (2.0 * PI / 355.0 * (j - 8.0)).sin()
        + 12.0 / PI * (meridian_west - lon_west)
}

/// Per-record quantities that depend on the records before it.
#[derive(Debug, Clone, Copy)]
struct Prepared {
    record: usize,
    jd: u32,
    sun: SolarAngles,
    dew_point: f64,
}

/// Day numbers, dew points and sun positions in file order, as gendaymtx's main loop.
fn prepare(weather: &Weather, opts: &SkyMatrixOptions) -> Vec<Prepared> {
    let mut leap = false;
    let mut hist: Option<[f32; 2]> = None;
    let mut dew = DEW_POINT_C;
    let mut out = Vec::with_capacity(weather.records.len());
    for (i, r) in weather.records.iter().enumerate() {
        match opts.dew_point {
            DewPoint::Fixed(t) => dew = t,
            DewPoint::FromWeather => match r.dew_point {
                Some(t) => {
                    let t = t as f32;
                    let h = hist.unwrap_or([t, t]);
                    dew = (1.0 / 3.0) * (h[0] + h[1] + t) as f64;
                    hist = Some([h[1], t]);
                }
                None => hist = None,
            },
        }
        let jd = day_number(r.month, r.day, leap);
        if r.month == 2 && r.day == 29 {
            leap = true;
        }
        let mut rec = r.clone();
        if opts.time_interval_min > 0.0 {
            let sta = stadj(&weather.site, jd);
            let rs = gendaymtx_sunrise_sunset(weather.site.latitude, r.month, r.day);
            rec.hour = interval_adjusted(r.hour + sta, rs, opts.time_interval_min) - sta;
        }
        let sun = solar_angles(opts.sun_model, &weather.site, &rec, jd, opts.rotation_deg);
        if opts.sun_hours_only && sun.altitude <= -HALF_SUN_DEG.to_radians() {
            continue;
        }
        out.push(Prepared {
            record: i,
            jd,
            sun,
            dew_point: dew,
        });
    }
    out
}

/// The sky matrix of a weather file, as `gendaymtx` makes it from that file (EPW) or from
/// the equivalent `.wea` (time steps in parallel with rayon).
pub fn sky_matrix(weather: &Weather, opts: &SkyMatrixOptions) -> Result<SkyMatrix, SkyMatrixError> {
    check_options(opts)?;
    let patches = SkyPatches::reinhart(opts.subdivision)?;
    let steps = prepare(weather, opts);
    if steps.is_empty() {
        return Err(SkyMatrixError::Empty(weather.source.clone()));
    }
    let n = patches.len();
    let columns: Vec<Vec<[f64; 3]>> = steps
        .par_iter()
        .map(|p| {
            let r = &weather.records[p.record];
            let input = StepInput {
                units: weather.units,
                direct: r.direct,
                diffuse: r.diffuse,
                sun: p.sun,
                day_number: p.jd,
                dew_point: p.dew_point,
            };
            sky_step(&patches, &input, opts).values
        })
        .collect();
    let ncols = columns.len();
    let mut m = Matrix::zeros(n, ncols, 3);
    for (c, col) in columns.iter().enumerate() {
        for (p, v) in col.iter().enumerate() {
            let k = (p * ncols + c) * 3;
            m.data[k] = v[0] as f32;
            m.data[k + 1] = v[1] as f32;
            m.data[k + 2] = v[2] as f32;
        }
    }
    Ok(SkyMatrix {
        patches,
        matrix: m,
        records: steps.iter().map(|s| s.record).collect(),
        latlong: (weather.site.latitude, weather.site.longitude),
        averaged: None,
    })
}

/// The sun of one sky-matrix column, as gendaymtx `-D` describes it for rcontrib.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunStep {
    /// Column of the sky matrix ([`sky_matrix`] with the same options).
    pub column: usize,
    /// Index of the weather record.
    pub record: usize,
    /// Day number of the step ([`day_number`]).
    pub day_number: u32,
    /// The sun (rotation applied).
    pub angles: SolarAngles,
    /// Unit vector towards the sun (x east, y north, z up).
    pub direction: [f64; 3],
    /// Direct normal illuminance, lux (179 × the direct irradiance with
    /// [`SkyOutput::Solar`]); 0 for a black step.
    pub direct_normal_lux: f64,
    /// Radiance of gendaymtx's solar disc (0.533°): direct_normal_lux / (179 π r²).
    pub solar_radiance: f64,
}

/// The suns gendaymtx `-D` writes: one per column whose sun is above −0.2665° (any part
/// of the disc up), with the direct normal illuminance of the Perez efficacies (zero
/// for a black step). With [`SkyParts::SkyOnly`] the suns are black, as there.
pub fn sun_steps(
    weather: &Weather,
    opts: &SkyMatrixOptions,
) -> Result<Vec<SunStep>, SkyMatrixError> {
    check_options(opts)?;
    SkyPatches::reinhart(opts.subdivision)?;
    let r = HALF_SUN_DEG.to_radians();
    Ok(prepare(weather, opts)
        .iter()
        .enumerate()
        .filter(|(_, p)| p.sun.altitude > -r)
        .map(|(column, p)| {
            let rec = &weather.records[p.record];
            let input = StepInput {
                units: weather.units,
                direct: rec.direct,
                diffuse: rec.diffuse,
                sun: p.sun,
                day_number: p.jd,
                dew_point: p.dew_point,
            };
            let lux = match (derive(&input, opts.output), opts.parts) {
                (Some(d), SkyParts::SunAndSky | SkyParts::SunOnly) => d.illuminance.0,
                _ => 0.0,
            };
            SunStep {
                column,
                record: p.record,
                day_number: p.jd,
                angles: p.sun,
                direction: p.sun.direction(),
                direct_normal_lux: lux,
                solar_radiance: lux / (WHITE_EFFICACY * PI * r * r),
            }
        })
        .collect())
}

impl SkyMatrix {
    /// Number of time steps (columns).
    pub fn steps(&self) -> usize {
        self.matrix.cols
    }

    /// The average sky over all columns, one column (gendaymtx `-A`).
    pub fn average(&self) -> SkyMatrix {
        let (n, c) = (self.matrix.rows, self.matrix.cols);
        let mut m = Matrix::zeros(n, 1, 3);
        for p in 0..n {
            let mut s = [0.0f64; 3];
            for v in self.matrix.data[p * c * 3..(p + 1) * c * 3].chunks_exact(3) {
                s[0] += v[0] as f64;
                s[1] += v[1] as f64;
                s[2] += v[2] as f64;
            }
            for (k, v) in s.iter().enumerate() {
                m.data[p * 3 + k] = (v / c as f64) as f32;
            }
        }
        SkyMatrix {
            patches: self.patches.clone(),
            matrix: m,
            records: Vec::new(),
            latlong: self.latlong,
            averaged: Some(c),
        }
    }

    /// Writes the matrix as gendaymtx does: `#?RADIANCE`, the `command` line if given,
    /// `LATLONG= lat lon` (east positive), `NAVERAGED=` for an average, `NROWS`, `NCOLS`,
    /// `NCOMP=3`, `BigEndian=` for binary, `FORMAT`, then patch rows of time-step columns.
    pub fn write<W: std::io::Write>(
        &self,
        w: &mut W,
        format: MatrixFormat,
        command: Option<&str>,
    ) -> std::io::Result<()> {
        let mut info = Vec::new();
        if let Some(c) = command {
            info.push(c.to_string());
        }
        info.push(format!(
            "LATLONG= {:.8} {:.8}",
            self.latlong.0, self.latlong.1
        ));
        if let Some(n) = self.averaged {
            info.push(format!("NAVERAGED={n}"));
        }
        write_matrix(w, &self.matrix, format, Some(&info.join("\n")))
    }
}
