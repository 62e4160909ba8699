//! Annual daylight metrics from hourly illuminance at sensors.
//!
//! * Daylight autonomy DA (Reinhart and Walkenhorst 2001, after the Association Suisse des
//!   Electriciens 1989): the fraction of occupied hours in which a sensor receives at
//!   least the threshold (default 300 lx) from daylight.
//! * Useful daylight illuminance UDI (Nabil and Mardaljevic 2005, 2006): the fractions of
//!   occupied hours below 100 lx ("fell short"), from 100 to 2000 lx inclusive
//!   ("useful", UDI 100–2000) and above 2000 lx ("exceeded").
//! * Spatial daylight autonomy sDA300/50% and annual sunlight exposure ASE1000,250 of
//!   IES LM-83-12 ("Approved Method: IES Spatial Daylight Autonomy (sDA) and Annual
//!   Sunlight Exposure (ASE)"), with the rules implemented as follows:
//!   - analysis period: LM-83-12's ten hours from 8 AM to 6 PM of every day of the year,
//!     3650 hours in a 365-day year ([`Occupancy::lm83`]), taken here on the weather
//!     file's clock, local standard time without daylight saving (a clock-time schedule
//!     with daylight saving can be given with [`Occupancy::from_flags`]); a time step is
//!     in when the middle of its hour is, so EPW/TMY3 hours ending 9:00 to 18:00;
//!   - sDA: the fraction of analysis points with at least 300 lx in at least 50 % of the
//!     analysis hours;
//!   - operable shading for sDA ([`Blinds::Lm83`]): in every analysis hour in which more
//!     than 2 % of the analysis points receive more than 1000 lx of direct sunlight (the
//!     ASE quantity, computed without the shading), the shading is taken as closed and the
//!     illuminance of every point for that hour is the one computed with the shading
//!     closed; otherwise the shading-open illuminance is used. One shading group for all
//!     points (LM-83's separate blind groups are not modelled);
//!   - ASE: the fraction of analysis points receiving more than 1000 lx of direct
//!     sunlight (direct sun only, no interreflections, no operable shading) in more than
//!     250 analysis hours.
//! * Daylight factor: interior over unobstructed exterior horizontal illuminance under the
//!   CIE overcast sky, in per cent (Moon and Spencer 1942; CIE S 011 type 1 sky).
//!
//! Hourly values are sensor-major ([`HourlyIlluminance`]), as
//! [`crate::timestep::timestep_illuminance`] returns them.

use std::f64::consts::PI;

use crate::matrix::Matrix;
use crate::timestep::rgb_to_illuminance;

/// Why a metric could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// A value count that is not sensors × steps.
    #[error("{what}: {len} values are not {sensors} sensors x {steps} time steps")]
    Shape {
        /// Which input.
        what: &'static str,
        /// Values given.
        len: usize,
        /// Sensors claimed.
        sensors: usize,
        /// Steps claimed.
        steps: usize,
    },
    /// NaN or infinite illuminance.
    #[error("{what}: value {value} at sensor {sensor}, step {step} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Sensor index.
        sensor: usize,
        /// Step index.
        step: usize,
        /// The value.
        value: f32,
    },
    /// The schedule does not have one entry per time step.
    #[error("occupancy has {occupancy} steps but the illuminance {steps}")]
    Steps {
        /// Steps of the schedule.
        occupancy: usize,
        /// Steps of the illuminance.
        steps: usize,
    },
    /// A second illuminance input (direct sun, shading closed) of another size.
    #[error("{what} has {found_sensors} sensors x {found_steps} steps, the illuminance {sensors} x {steps}")]
    Mismatch {
        /// Which input.
        what: &'static str,
        /// Sensors of the main illuminance.
        sensors: usize,
        /// Steps of the main illuminance.
        steps: usize,
        /// Sensors of this input.
        found_sensors: usize,
        /// Steps of this input.
        found_steps: usize,
    },
    /// The schedule has no occupied step.
    #[error("no occupied hours")]
    NoOccupiedHours,
    /// No sensors to average over.
    #[error("no sensors")]
    NoSensors,
    /// A custom occupied step past the end.
    #[error("occupied step index {index} is past the {steps} time steps")]
    StepIndex {
        /// The index given.
        index: usize,
        /// Number of steps.
        steps: usize,
    },
    /// A threshold, fraction or window out of range.
    #[error("{0}")]
    Option(String),
    /// An RGB matrix that cannot be turned into illuminance.
    #[error(transparent)]
    Matrix(#[from] crate::timestep::TimestepError),
}

/// Illuminance (lux) at `sensors` points for `steps` time steps, sensor after sensor:
/// value (s, t) is `lux[s · steps + t]`.
#[derive(Debug, Clone, PartialEq)]
pub struct HourlyIlluminance {
    sensors: usize,
    steps: usize,
    lux: Vec<f32>,
}

impl HourlyIlluminance {
    /// Checks the size and that every value is finite.
    pub fn new(
        sensors: usize,
        steps: usize,
        lux: Vec<f32>,
    ) -> Result<HourlyIlluminance, MetricsError> {
        Self::checked("illuminance", sensors, steps, lux)
    }

    fn checked(
        what: &'static str,
        sensors: usize,
        steps: usize,
        lux: Vec<f32>,
    ) -> Result<HourlyIlluminance, MetricsError> {
        if sensors.checked_mul(steps) != Some(lux.len()) {
            return Err(MetricsError::Shape {
                what,
                len: lux.len(),
                sensors,
                steps,
            });
        }
        if let Some(i) = lux.iter().position(|v| !v.is_finite()) {
            return Err(MetricsError::NotFinite {
                what,
                sensor: i / steps.max(1),
                step: i % steps.max(1),
                value: lux[i],
            });
        }
        Ok(HourlyIlluminance {
            sensors,
            steps,
            lux,
        })
    }

    /// From an RGB result matrix of [`crate::timestep::timestep`] (sensors × steps × 3,
    /// Radiance irradiance units): 179 × (0.265 R + 0.670 G + 0.065 B).
    pub fn from_rgb(m: &Matrix) -> Result<HourlyIlluminance, MetricsError> {
        let lux = rgb_to_illuminance(m)?;
        Self::checked("illuminance", m.rows, m.cols, lux)
    }

    /// Number of sensors.
    pub fn sensors(&self) -> usize {
        self.sensors
    }

    /// Number of time steps.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The time series of one sensor.
    pub fn sensor(&self, s: usize) -> Option<&[f32]> {
        if s >= self.sensors {
            return None;
        }
        self.lux.get(s * self.steps..(s + 1) * self.steps)
    }

    /// All values, sensor-major.
    pub fn values(&self) -> &[f32] {
        &self.lux
    }

    fn at(&self, s: usize, t: usize) -> f32 {
        self.lux[s * self.steps + t]
    }
}

/// Which time steps are occupied (count in the metrics).
#[derive(Debug, Clone, PartialEq)]
pub struct Occupancy {
    occupied: Vec<bool>,
}

impl Occupancy {
    /// Steps whose time (local standard time, hours; for weather records the middle of
    /// the hour, [`crate::weather::WeatherRecord::hour`]) lies in `start ≤ time < end`,
    /// every day.
    pub fn daily(
        hours: impl IntoIterator<Item = f64>,
        start: f64,
        end: f64,
    ) -> Result<Occupancy, MetricsError> {
        if !(start.is_finite() && end.is_finite() && start < end) {
            return Err(MetricsError::Option(format!(
                "occupancy window {start}..{end} must be finite and start before it ends"
            )));
        }
        Ok(Occupancy {
            occupied: hours.into_iter().map(|h| h >= start && h < end).collect(),
        })
    }

    /// LM-83-12's analysis period and this crate's default schedule: 8:00 to 18:00 local
    /// standard time every day.
    pub fn lm83(hours: impl IntoIterator<Item = f64>) -> Occupancy {
        Occupancy {
            occupied: hours
                .into_iter()
                .map(|h| (8.0..18.0).contains(&h))
                .collect(),
        }
    }

    /// Every step occupied.
    pub fn always(steps: usize) -> Occupancy {
        Occupancy {
            occupied: vec![true; steps],
        }
    }

    /// A custom schedule, one flag per step.
    pub fn from_flags(occupied: Vec<bool>) -> Occupancy {
        Occupancy { occupied }
    }

    /// A custom list of occupied step indices out of `steps`.
    pub fn from_indices(steps: usize, indices: &[usize]) -> Result<Occupancy, MetricsError> {
        let mut occupied = vec![false; steps];
        for &i in indices {
            *occupied
                .get_mut(i)
                .ok_or(MetricsError::StepIndex { index: i, steps })? = true;
        }
        Ok(Occupancy { occupied })
    }

    /// Number of steps.
    pub fn steps(&self) -> usize {
        self.occupied.len()
    }

    /// Number of occupied steps.
    pub fn occupied_hours(&self) -> usize {
        self.occupied.iter().filter(|&&o| o).count()
    }

    /// Whether step `t` is occupied.
    pub fn is_occupied(&self, t: usize) -> bool {
        self.occupied.get(t).copied().unwrap_or(false)
    }

    fn check(&self, e: &HourlyIlluminance) -> Result<usize, MetricsError> {
        if self.occupied.len() != e.steps {
            return Err(MetricsError::Steps {
                occupancy: self.occupied.len(),
                steps: e.steps,
            });
        }
        if e.sensors == 0 {
            return Err(MetricsError::NoSensors);
        }
        match self.occupied_hours() {
            0 => Err(MetricsError::NoOccupiedHours),
            n => Ok(n),
        }
    }
}

fn check_threshold(name: &str, v: f64) -> Result<(), MetricsError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(MetricsError::Option(format!(
            "{name} must be finite and >= 0 (got {v})"
        )))
    }
}

fn check_fraction(name: &str, v: f64) -> Result<(), MetricsError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(MetricsError::Option(format!(
            "{name} must be a fraction in 0..=1 (got {v})"
        )))
    }
}

/// Daylight autonomy of every sensor: the fraction (0..1) of occupied hours with
/// illuminance ≥ `threshold` lux (Reinhart and Walkenhorst 2001; 300 lx is the usual
/// threshold).
pub fn daylight_autonomy(
    e: &HourlyIlluminance,
    occ: &Occupancy,
    threshold: f64,
) -> Result<Vec<f64>, MetricsError> {
    check_threshold("DA threshold", threshold)?;
    let n = occ.check(e)? as f64;
    Ok((0..e.sensors)
        .map(|s| {
            (0..e.steps)
                .filter(|&t| occ.occupied[t] && e.at(s, t) as f64 >= threshold)
                .count() as f64
                / n
        })
        .collect())
}

/// UDI fractions of one sensor (summing to 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Udi {
    /// Below the lower bound ("fell short", UDI < 100 lx).
    pub fell_short: f64,
    /// From the lower to the upper bound inclusive (UDI 100–2000 lx).
    pub useful: f64,
    /// Above the upper bound ("exceeded", UDI > 2000 lx).
    pub exceeded: f64,
}

/// Useful daylight illuminance per sensor (Nabil and Mardaljevic 2006) with bounds
/// `low` and `high` (100 and 2000 lx in their definition): fractions of occupied hours
/// below `low`, in `low..=high` and above `high`.
pub fn useful_daylight_illuminance(
    e: &HourlyIlluminance,
    occ: &Occupancy,
    low: f64,
    high: f64,
) -> Result<Vec<Udi>, MetricsError> {
    check_threshold("UDI lower bound", low)?;
    check_threshold("UDI upper bound", high)?;
    if low > high {
        return Err(MetricsError::Option(format!("UDI bounds {low} > {high}")));
    }
    let n = occ.check(e)? as f64;
    Ok((0..e.sensors)
        .map(|s| {
            let (mut short, mut over) = (0usize, 0usize);
            for t in (0..e.steps).filter(|&t| occ.occupied[t]) {
                let v = e.at(s, t) as f64;
                if v < low {
                    short += 1;
                } else if v > high {
                    over += 1;
                }
            }
            let (fs, ex) = (short as f64 / n, over as f64 / n);
            Udi {
                fell_short: fs,
                useful: 1.0 - fs - ex,
                exceeded: ex,
            }
        })
        .collect())
}

/// LM-83-12 operable shading for sDA.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Blinds<'a> {
    /// No operable shading: every hour uses the shading-open illuminance.
    None,
    /// LM-83-12's rule: an occupied hour in which more than `sensor_fraction` (2 %) of the
    /// points receive more than `direct_threshold` (1000 lx) of direct sunlight
    /// (`direct_sun`, computed without the shading) uses `closed` (the illuminance with
    /// the shading closed) for every point.
    Lm83 {
        /// Direct-sun illuminance without shading (the ASE input).
        direct_sun: &'a HourlyIlluminance,
        /// Illuminance with the shading closed.
        closed: &'a HourlyIlluminance,
        /// Direct-sun level, lux (LM-83-12: 1000; more than counts).
        direct_threshold: f64,
        /// Fraction of points (LM-83-12: 0.02; more than closes the shading).
        sensor_fraction: f64,
    },
}

impl<'a> Blinds<'a> {
    /// [`Blinds::Lm83`] with LM-83-12's 1000 lx and 2 %.
    pub fn lm83(direct_sun: &'a HourlyIlluminance, closed: &'a HourlyIlluminance) -> Blinds<'a> {
        Blinds::Lm83 {
            direct_sun,
            closed,
            direct_threshold: 1000.0,
            sensor_fraction: 0.02,
        }
    }
}

/// sDA options (defaults: LM-83-12's 300 lx, 50 %, no operable shading).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SdaOptions<'a> {
    /// Illuminance threshold, lux (≥ counts).
    pub threshold: f64,
    /// Fraction of occupied hours a point must reach the threshold in (≥ counts).
    pub time_fraction: f64,
    /// Operable shading.
    pub blinds: Blinds<'a>,
}

impl Default for SdaOptions<'_> {
    fn default() -> Self {
        SdaOptions {
            threshold: 300.0,
            time_fraction: 0.5,
            blinds: Blinds::None,
        }
    }
}

/// Result of [`spatial_daylight_autonomy`].
#[derive(Debug, Clone, PartialEq)]
pub struct Sda {
    /// Fraction of points that pass (0..1).
    pub sda: f64,
    /// Per point: occupied hours at or above the threshold (with the shading rule applied).
    pub hours_at_threshold: Vec<usize>,
    /// Per point: whether it passes.
    pub passing: Vec<bool>,
    /// Per step: whether the shading was closed (always false without shading and for
    /// unoccupied steps).
    pub blinds_closed: Vec<bool>,
    /// Occupied hours in the analysis period.
    pub occupied_hours: usize,
}

fn same_shape(
    what: &'static str,
    a: &HourlyIlluminance,
    b: &HourlyIlluminance,
) -> Result<(), MetricsError> {
    if (a.sensors, a.steps) != (b.sensors, b.steps) {
        return Err(MetricsError::Mismatch {
            what,
            sensors: a.sensors,
            steps: a.steps,
            found_sensors: b.sensors,
            found_steps: b.steps,
        });
    }
    Ok(())
}

/// Which occupied steps LM-83's shading rule closes: more than `fraction` of the points
/// above `threshold` lux of direct sun.
pub fn blinds_schedule(
    direct_sun: &HourlyIlluminance,
    occ: &Occupancy,
    threshold: f64,
    fraction: f64,
) -> Result<Vec<bool>, MetricsError> {
    check_threshold("direct-sun threshold", threshold)?;
    check_fraction("sensor fraction", fraction)?;
    occ.check(direct_sun)?;
    let n = direct_sun.sensors as f64;
    Ok((0..direct_sun.steps)
        .map(|t| {
            occ.occupied[t] && {
                let lit = (0..direct_sun.sensors)
                    .filter(|&s| direct_sun.at(s, t) as f64 > threshold)
                    .count();
                lit as f64 > fraction * n
            }
        })
        .collect())
}

/// Spatial daylight autonomy sDA (IES LM-83-12; see the module notes for the rules):
/// the fraction of points with illuminance ≥ `threshold` in ≥ `time_fraction` of the
/// occupied hours, with the operable-shading rule of `opts.blinds`.
pub fn spatial_daylight_autonomy(
    e: &HourlyIlluminance,
    occ: &Occupancy,
    opts: &SdaOptions,
) -> Result<Sda, MetricsError> {
    check_threshold("sDA threshold", opts.threshold)?;
    check_fraction("sDA time fraction", opts.time_fraction)?;
    let n = occ.check(e)?;
    let (closed_at, closed) = match opts.blinds {
        Blinds::None => (vec![false; e.steps], None),
        Blinds::Lm83 {
            direct_sun,
            closed,
            direct_threshold,
            sensor_fraction,
        } => {
            same_shape("direct-sun illuminance", e, direct_sun)?;
            same_shape("shading-closed illuminance", e, closed)?;
            (
                blinds_schedule(direct_sun, occ, direct_threshold, sensor_fraction)?,
                Some(closed),
            )
        }
    };
    let hours: Vec<usize> = (0..e.sensors)
        .map(|s| {
            (0..e.steps)
                .filter(|&t| {
                    occ.occupied[t] && {
                        let v = match closed {
                            Some(c) if closed_at[t] => c.at(s, t),
                            _ => e.at(s, t),
                        };
                        v as f64 >= opts.threshold
                    }
                })
                .count()
        })
        .collect();
    let need = opts.time_fraction * n as f64;
    let passing: Vec<bool> = hours.iter().map(|&h| h as f64 >= need).collect();
    let sda = passing.iter().filter(|&&p| p).count() as f64 / e.sensors as f64;
    Ok(Sda {
        sda,
        hours_at_threshold: hours,
        passing,
        blinds_closed: closed_at,
        occupied_hours: n,
    })
}

/// Result of [`annual_sunlight_exposure`].
#[derive(Debug, Clone, PartialEq)]
pub struct Ase {
    /// Fraction of points exposed (0..1).
    pub ase: f64,
    /// Per point: occupied hours with direct sun above the threshold.
    pub hours_above: Vec<usize>,
    /// Per point: more than the allowed hours.
    pub exposed: Vec<bool>,
}

/// Annual sunlight exposure ASE (IES LM-83-12): the fraction of points receiving more
/// than `threshold` lux (1000) of direct sunlight in more than `hours` (250) occupied
/// hours. `direct_sun` must be the direct-sun-only illuminance without operable shading
/// (a `-d` sky matrix with direct-only coefficients, e.g. `rfluxmtx -ab 0` or `rtrace
/// -ab 0` with the sun).
pub fn annual_sunlight_exposure(
    direct_sun: &HourlyIlluminance,
    occ: &Occupancy,
    threshold: f64,
    hours: usize,
) -> Result<Ase, MetricsError> {
    check_threshold("ASE threshold", threshold)?;
    occ.check(direct_sun)?;
    let above: Vec<usize> = (0..direct_sun.sensors)
        .map(|s| {
            (0..direct_sun.steps)
                .filter(|&t| occ.occupied[t] && direct_sun.at(s, t) as f64 > threshold)
                .count()
        })
        .collect();
    let exposed: Vec<bool> = above.iter().map(|&h| h > hours).collect();
    Ok(Ase {
        ase: exposed.iter().filter(|&&x| x).count() as f64 / direct_sun.sensors as f64,
        hours_above: above,
        exposed,
    })
}

/// Daylight factor, per cent: 100 × interior / exterior horizontal illuminance, both
/// under the same CIE overcast sky (the exterior one unobstructed).
pub fn daylight_factor(
    interior_lux: f64,
    exterior_horizontal_lux: f64,
) -> Result<f64, MetricsError> {
    if !(exterior_horizontal_lux.is_finite() && exterior_horizontal_lux > 0.0) {
        return Err(MetricsError::Option(format!(
            "exterior horizontal illuminance must be finite and > 0 (got {exterior_horizontal_lux})"
        )));
    }
    if !(interior_lux.is_finite() && interior_lux >= 0.0) {
        return Err(MetricsError::Option(format!(
            "interior illuminance must be finite and >= 0 (got {interior_lux})"
        )));
    }
    Ok(100.0 * interior_lux / exterior_horizontal_lux)
}

/// Unobstructed horizontal illuminance (lux) of the CIE overcast sky (Moon and Spencer:
/// L(θ) = L_z (1 + 2 cos θ) / 3) of zenith luminance `zenith_luminance` (cd/m²):
/// ∫ L cos θ dΩ = 7π/9 L_z (gensky's overcast factor 0.777778 = 7/9), ground excluded.
pub fn cie_overcast_horizontal_illuminance(zenith_luminance: f64) -> f64 {
    7.0 * PI / 9.0 * zenith_luminance
}
