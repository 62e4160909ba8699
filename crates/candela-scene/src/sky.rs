//! Sun position and CIE skies as Radiance's `gensky` makes them (seed App. A, "daylight").
//!
//! Solar position: the Michalsky (1988) form of the Astronomical Almanac's low-precision
//! solar coordinates, which `gensky -y YEAR` uses (mean longitude and anomaly, ecliptic
//! longitude with two equation-of-centre terms, obliquity, right ascension, Greenwich mean
//! sidereal time, then altitude and azimuth from the local hour angle). Its stated accuracy
//! is about 0.01° for 1950–2050. Without `-y`, gensky uses an older sinusoid fit of
//! declination and equation of time, off by up to about a degree: not reproduced here.
//!
//! Skies: the CIE clear, CIE intermediate, CIE overcast and uniform luminance
//! distributions of Radiance's `skybright.cal`, with gensky's zenith luminance
//! (clear: (1.376 T − 1.81) tan α + 0.38 kcd/m², T the turbidity, default 2.45;
//! overcast: 8.6 sin α + 0.123 kcd/m²; intermediate: their mean), its horizon
//! normalisation and its ground brightness. Directions: x east, y north, z up.

use std::f64::consts::PI;

/// Luminous efficacy Radiance assigns to skylight radiance values (lm/W, that of D65):
/// gensky writes zenith luminance / 203 as the sky's radiance.
pub const SKY_EFFICACY_LM_PER_W: f64 = 203.0;
/// Luminous efficacy Radiance assigns to direct sunlight (lm/W, that of CIE illuminant B).
pub const SUN_EFFICACY_LM_PER_W: f64 = 208.0;

/// A place on Earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// Degrees north.
    pub latitude: f64,
    /// Degrees east (west negative).
    pub longitude: f64,
    /// Time zone of the clock in hours east of Greenwich (e.g. −8 for PST).
    pub time_zone: f64,
}

/// Where the sun is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunPosition {
    /// Degrees above the horizon.
    pub altitude: f64,
    /// Degrees from south, positive towards west (Radiance's convention).
    pub azimuth: f64,
    /// Unit vector towards the sun (x east, y north, z up).
    pub direction: [f64; 3],
    /// Solar declination, degrees.
    pub declination: f64,
    /// Local apparent solar time, hours.
    pub solar_time: f64,
}

/// Days from 2000-01-01 12:00 UT to the given UT instant (Gregorian calendar).
pub fn days_since_j2000(year: i32, month: u32, day: u32, ut_hours: f64) -> f64 {
    let (y, m) = if month <= 2 {
        (year - 1, month + 12)
    } else {
        (year, month)
    };
    let a = y.div_euclid(100);
    let b = 2 - a + a.div_euclid(4);
    let jd0 = (365.25 * (y as f64 + 4716.0)).floor()
        + (30.6001 * (m as f64 + 1.0)).floor()
        + day as f64
        + b as f64
        - 1524.5;
    jd0 + ut_hours / 24.0 - 2_451_545.0
}

/// Solar position at local standard time `hour` (0–24, may be fractional) of a date.
pub fn sun_position(year: i32, month: u32, day: u32, hour: f64, site: &Site) -> SunPosition {
    let deg = PI / 180.0;
    let n = days_since_j2000(year, month, day, hour - site.time_zone);
    let mean_lon = (280.460 + 0.985_647_4 * n).rem_euclid(360.0) * deg;
    let anomaly = (357.528 + 0.985_600_3 * n).rem_euclid(360.0) * deg;
    let ecl_lon = mean_lon + 1.915 * deg * anomaly.sin() + 0.020 * deg * (2.0 * anomaly).sin();
    let obliquity = (23.439 - 4e-7 * n) * deg;
    let ra = (ecl_lon.sin() * obliquity.cos()).atan2(ecl_lon.cos());
    let dec = (obliquity.sin() * ecl_lon.sin()).asin();
    let ut = 24.0 * (n - n.floor()) + 12.0;
    let gmst = 6.697_375 + 0.065_709_824_2 * n + ut;
    let lmst = gmst + site.longitude / 15.0;
    // Solar time in Radiance's sense: 12 at the meridian transit.
    let st = (lmst - ra * 12.0 / PI + 12.0).rem_euclid(24.0);
    let h = st * PI / 12.0;
    let lat = site.latitude * deg;
    let alt = (lat.sin() * dec.sin() - lat.cos() * dec.cos() * h.cos()).asin();
    let azi =
        -(dec.cos() * h.sin()).atan2(-lat.cos() * dec.sin() - lat.sin() * dec.cos() * h.cos());
    SunPosition {
        altitude: alt / deg,
        azimuth: azi / deg,
        direction: [-azi.sin() * alt.cos(), -azi.cos() * alt.cos(), alt.sin()],
        declination: dec / deg,
        solar_time: st,
    }
}

/// The sky distributions of gensky.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkyType {
    Clear,
    Intermediate,
    Overcast,
    Uniform,
}

/// A sky as gensky describes it, in Radiance radiance units (W/sr/m²; luminance =
/// radiance × [`SKY_EFFICACY_LM_PER_W`] for the zenith value gensky derives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sky {
    pub kind: SkyType,
    /// Sun direction used for the distribution (altitude capped at 87° as gensky does for
    /// skies with a sun term).
    pub sun: [f64; 3],
    /// Zenith luminance, cd/m².
    pub zenith_luminance: f64,
    /// Zenith radiance (gensky's A2), W/sr/m².
    pub zenith: f64,
    /// Ground brightness (A3), W/sr/m², ground reflectance applied.
    pub ground: f64,
    /// Normalisation factor of the distribution (A4).
    pub norm: f64,
    /// Radiance of the solar disc (W/sr/m²) when the sun is above the horizon and the sky
    /// type has one (clear, intermediate).
    pub solar_radiance: Option<f64>,
}

/// gensky's polynomial fit (in (α − π/4)/(π/4)) of horizontal illuminance over zenith
/// luminance for clear and intermediate skies.
fn normsc(kind: SkyType, altitude: f64) -> f64 {
    const CLEAR: [f64; 5] = [2.766521, 0.547665, -0.369832, 0.009237, 0.059229];
    const INTER: [f64; 5] = [3.5556, -2.7152, -1.3081, 1.0660, 0.60227];
    let c = if kind == SkyType::Intermediate {
        &INTER
    } else {
        &CLEAR
    };
    let x = (altitude - PI / 4.0) / (PI / 4.0);
    c.iter().rev().fold(0.0, |acc, k| acc * x + k)
}

impl Sky {
    /// The sky gensky makes for a sun position, turbidity (default 2.45) and ground
    /// reflectance (default 0.2).
    pub fn gensky(
        kind: SkyType,
        sun: &SunPosition,
        turbidity: f64,
        ground_reflectance: f64,
    ) -> Sky {
        let overcast = matches!(kind, SkyType::Overcast | SkyType::Uniform);
        let mut alt = sun.altitude.to_radians();
        let azi = sun.azimuth.to_radians();
        if !overcast && alt > 87f64.to_radians() {
            alt = 87f64.to_radians();
        }
        let dir = [-azi.sin() * alt.cos(), -azi.cos() * alt.cos(), alt.sin()];
        let zt = PI / 2.0 - alt;
        let norm_factor = match kind {
            SkyType::Uniform => 1.0,
            SkyType::Overcast => 0.777778,
            SkyType::Clear => {
                let f2 = 0.274 * (0.91 + 10.0 * (-3.0 * zt).exp() + 0.45 * dir[2] * dir[2]);
                normsc(kind, alt) / f2 / PI
            }
            SkyType::Intermediate => {
                let f2 = (2.739 + 0.9891 * (0.3119 + 2.6 * alt).sin())
                    * (-zt * (0.4441 + 1.48 * alt)).exp();
                normsc(kind, alt) / f2 / PI
            }
        };
        let clear_kcd = (1.376 * turbidity - 1.81) * alt.tan() + 0.38;
        let over_kcd = 8.6 * dir[2] + 0.123;
        let kcd = match kind {
            SkyType::Clear => clear_kcd,
            SkyType::Intermediate => (clear_kcd + over_kcd) / 2.0,
            _ => over_kcd,
        }
        .max(0.0);
        let zenith = kcd * 1000.0 / SKY_EFFICACY_LM_PER_W;
        let mut ground = zenith * norm_factor;
        let solar_radiance = if !overcast && dir[2] > 0.0 {
            let mut s = 1.5e9 / SUN_EFFICACY_LM_PER_W * (1.147 - 0.147 / dir[2].max(0.16));
            if kind == SkyType::Intermediate {
                s *= 0.15; // gensky's own factor for the intermediate sky's sun
            }
            ground += 6e-5 / PI * s * dir[2];
            Some(s)
        } else {
            None
        };
        ground *= ground_reflectance;
        // A4: the distribution's value at the zenith, so that skybr(zenith) = A2.
        let norm = match kind {
            SkyType::Clear => {
                (0.91 + 10.0 * (-3.0 * zt).exp() + 0.45 * dir[2] * dir[2])
                    * (1.0 - (-0.32f64).exp())
            }
            SkyType::Intermediate => {
                ((1.35 * 5.631f64.sin() + 3.12) * (4.396 - 2.6 * zt).sin() + 6.37) / 2.326
                    * (zt * -0.563 * (2.629 * (1.562 - zt) + 0.812)).exp()
            }
            _ => 1.0,
        };
        Sky {
            kind,
            sun: dir,
            zenith_luminance: kcd * 1000.0,
            zenith,
            ground,
            norm,
            solar_radiance,
        }
    }

    /// Sky radiance (W/sr/m², Radiance units) towards unit direction `d`, blended with the
    /// ground brightness below the horizon exactly as skybright.cal does.
    pub fn radiance(&self, d: [f64; 3]) -> f64 {
        let cosg = (d[0] * self.sun[0] + d[1] * self.sun[1] + d[2] * self.sun[2]).clamp(-1.0, 1.0);
        let gamma = cosg.acos();
        let a2 = self.zenith;
        let sky = match self.kind {
            SkyType::Clear => {
                let horizon = if d[2] - 0.01 > 0.0 {
                    1.0 - (-0.32 / d[2]).exp()
                } else {
                    1.0
                };
                a2 * (0.91 + 10.0 * (-3.0 * gamma).exp() + 0.45 * cosg * cosg) * horizon / self.norm
            }
            SkyType::Overcast => a2 * (1.0 + 2.0 * d[2]) / 3.0,
            SkyType::Uniform => a2,
            SkyType::Intermediate => {
                // Zenith angles of the sun and of the direction (only this model uses them).
                let zt = self.sun[2].clamp(-1.0, 1.0).acos();
                let eta = d[2].clamp(-1.0, 1.0).acos();
                a2 * (((1.35 * (5.631 - 3.59 * eta).sin() + 3.12) * (4.396 - 2.6 * zt).sin()
                    + 6.37
                    - eta)
                    / 2.326)
                    * (gamma * -0.563 * ((2.629 - eta) * (1.562 - zt) + 0.812)).exp()
                    / self.norm
            }
        };
        let wa = (d[2] + 1.01).powi(10);
        let wb = (d[2] + 1.01).powi(-10);
        (wa * sky + wb * self.ground) / (wa + wb)
    }
}

/// The 15 CIE general standard skies (CIE S 011/E:2003, ISO 15469): relative luminance
/// L/Lz = f(χ) φ(Z) / (f(Zs) φ(0)) with the gradation φ(Z) = 1 + a exp(b / cos Z) and the
/// scattering indicatrix f(χ) = 1 + c (exp(d χ) − exp(d π/2)) + e cos² χ, χ the angle to the
/// sun, Z the zenith angle, Zs that of the sun. Type 12 is the CIE clear sky of gensky.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CieGeneralSky {
    /// Sky type 1 (overcast, steep gradation) to 15 (cloudless turbid, broad corona).
    pub number: u8,
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    e: f64,
}

/// (a, b, c, d, e) of the 15 types, in the standard's order.
const CIE_GENERAL: [[f64; 5]; 15] = [
    [4.0, -0.70, 0.0, -1.0, 0.00],
    [4.0, -0.70, 2.0, -1.5, 0.15],
    [1.1, -0.80, 0.0, -1.0, 0.00],
    [1.1, -0.80, 2.0, -1.5, 0.15],
    [0.0, -1.00, 0.0, -1.0, 0.00],
    [0.0, -1.00, 2.0, -1.5, 0.15],
    [0.0, -1.00, 5.0, -2.5, 0.30],
    [0.0, -1.00, 10.0, -3.0, 0.45],
    [-1.0, -0.55, 2.0, -1.5, 0.15],
    [-1.0, -0.55, 5.0, -2.5, 0.30],
    [-1.0, -0.55, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 24.0, -2.8, 0.15],
];

impl CieGeneralSky {
    /// Sky type `number` (1–15), `None` otherwise.
    pub fn new(number: u8) -> Option<CieGeneralSky> {
        let [a, b, c, d, e] = *CIE_GENERAL.get((number as usize).checked_sub(1)?)?;
        Some(CieGeneralSky {
            number,
            a,
            b,
            c,
            d,
            e,
        })
    }

    fn gradation(&self, cos_z: f64) -> f64 {
        if cos_z <= 0.0 {
            // the limit at and below the horizon (b < 0)
            return 1.0;
        }
        1.0 + self.a * (self.b / cos_z).exp()
    }

    fn indicatrix(&self, chi: f64) -> f64 {
        1.0 + self.c * ((self.d * chi).exp() - (self.d * PI / 2.0).exp())
            + self.e * chi.cos().powi(2)
    }

    /// Luminance relative to the zenith towards unit direction `d` (upper hemisphere) for a
    /// sun in unit direction `sun`.
    pub fn relative_luminance(&self, d: [f64; 3], sun: [f64; 3]) -> f64 {
        let cos_chi = (d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2]).clamp(-1.0, 1.0);
        let zs = sun[2].clamp(-1.0, 1.0).acos();
        self.indicatrix(cos_chi.acos()) * self.gradation(d[2])
            / (self.indicatrix(zs) * self.gradation(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equinox_noon_on_the_equator_is_near_zenith() {
        let s = sun_position(
            2026,
            3,
            20,
            12.0,
            &Site {
                latitude: 0.0,
                longitude: 0.0,
                time_zone: 0.0,
            },
        );
        assert!(s.altitude > 88.0, "{s:?}");
        assert!(s.declination.abs() < 0.5);
    }

    #[test]
    fn solstice_declination() {
        let s = sun_position(
            2026,
            6,
            21,
            12.0,
            &Site {
                latitude: 37.8,
                longitude: -122.2,
                time_zone: -8.0,
            },
        );
        assert!((s.declination - 23.44).abs() < 0.05, "{s:?}");
        assert!((s.altitude - (90.0 - 37.8 + 23.44)).abs() < 1.0);
        let n: f64 = s.direction.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }

    #[test]
    fn cie_type_12_is_gensky_clear_and_type_5_is_uniform() {
        let sun = sun_position(
            2026,
            6,
            21,
            15.0,
            &Site {
                latitude: 45.0,
                longitude: 10.0,
                time_zone: 1.0,
            },
        );
        let sky = Sky::gensky(SkyType::Clear, &sun, 2.45, 0.2);
        let cie12 = CieGeneralSky::new(12).unwrap();
        let cie5 = CieGeneralSky::new(5).unwrap();
        assert!(CieGeneralSky::new(0).is_none() && CieGeneralSky::new(16).is_none());
        for k in 0..200 {
            let az = k as f64 * 0.7;
            let el = 0.35 + (k as f64 * 0.37).rem_euclid(1.2);
            let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            // skybright.cal blends the ground in with weight (Dz+1.01)^-20 relative to the sky
            let wa = (d[2] + 1.01f64).powi(10);
            let wb = (d[2] + 1.01f64).powi(-10);
            let pure = (sky.radiance(d) * (wa + wb) - wb * sky.ground) / wa;
            let r = cie12.relative_luminance(d, sky.sun);
            // skybright.cal rounds 1 - 10 exp(-3 pi/2) = 0.91020 to 0.91: agreement to 1e-3.
            assert!(
                (pure / sky.zenith / r - 1.0).abs() < 1e-3,
                "{d:?}: {} vs {r}",
                pure / sky.zenith
            );
            assert!((cie5.relative_luminance(d, sky.sun) - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn sky_is_zenith_value_at_the_zenith() {
        let sun = sun_position(
            2026,
            6,
            21,
            10.0,
            &Site {
                latitude: 45.0,
                longitude: 10.0,
                time_zone: 1.0,
            },
        );
        for k in [
            SkyType::Clear,
            SkyType::Intermediate,
            SkyType::Overcast,
            SkyType::Uniform,
        ] {
            let sky = Sky::gensky(k, &sun, 2.45, 0.2);
            let z = sky.radiance([0.0, 0.0, 1.0]);
            // the ground term still weighs 1/2.01^20 at the zenith
            assert!(
                (z / sky.zenith - 1.0).abs() < 1e-4,
                "{k:?}: {z} vs {}",
                sky.zenith
            );
        }
    }
}
