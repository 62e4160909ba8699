//! Sensor points, as `rtrace` takes them: `x y z dx dy dz` lines, each traced for the
//! radiance arriving from `-d` or, with `-I`, the irradiance on a surface facing `d`
//! (the illuminance a lighting report quotes, after ×179 lm/W).

use std::io::BufRead;

use rayon::prelude::*;

use crate::integrator::{irradiance, radiance, Settings};
use crate::math::{Ray, V3};
use crate::sampler::{pixel_seed, Sampler};
use crate::scene::Scene;

/// What a sensor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Radiance arriving along `-d` (W/sr/m²), `rtrace` without `-I`.
    Radiance,
    /// Irradiance on a surface facing `d` (W/m²), `rtrace -I`.
    Irradiance,
}

/// A sensor line that could not be read: the source name, its 1-based line and why.
#[derive(Debug, thiserror::Error)]
pub enum SensorError {
    #[error("{source_name}:{line}: {reason}: {text:?}")]
    Line {
        source_name: String,
        line: usize,
        reason: &'static str,
        text: String,
    },
    #[error("{source_name}: {error}")]
    Io {
        source_name: String,
        error: std::io::Error,
    },
}

/// One sensor: a position and a unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    pub p: V3,
    pub d: V3,
}

/// Reads `x y z dx dy dz` lines (blank lines and `#` comments skipped; the direction is
/// normalised). `source` names the input in errors.
pub fn read_sensors(input: impl BufRead, source: &str) -> Result<Vec<Sensor>, SensorError> {
    let mut out = Vec::new();
    for (n, line) in input.lines().enumerate() {
        let line = line.map_err(|error| SensorError::Io {
            source_name: source.to_string(),
            error,
        })?;
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let bad = |reason| SensorError::Line {
            source_name: source.to_string(),
            line: n + 1,
            reason,
            text: t.to_string(),
        };
        let v: Vec<f64> = t
            .split_whitespace()
            .map(str::parse::<f64>)
            .collect::<Result<_, _>>()
            .map_err(|_| bad("not six numbers"))?;
        if v.len() != 6 {
            return Err(bad("expected `x y z dx dy dz`"));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad("numbers must be finite"));
        }
        let d = V3::from_f64([v[3], v[4], v[5]]);
        if d.length() == 0.0 || !d.length().is_finite() {
            return Err(bad("zero direction"));
        }
        out.push(Sensor {
            p: V3::from_f64([v[0], v[1], v[2]]),
            d: d.normalized(),
        });
    }
    Ok(out)
}

/// Traces every sensor with `spp` paths of at most `bounces` scattering events; values
/// are in the scene's output RGB (linear sRGB, Radiance units). Each sensor's numbers
/// depend only on its index and `seed`, not on the thread count.
pub fn trace_sensors(
    scene: &Scene,
    sensors: &[Sensor],
    quantity: Quantity,
    spp: u32,
    seed: u32,
    bounces: u32,
) -> Vec<[f32; 3]> {
    trace_sensors_from(scene, sensors, 0, quantity, spp, seed, bounces)
}

/// As [`trace_sensors`], for sensors `first..first + sensors.len()` of a larger list:
/// each sensor gets the numbers it gets in the whole list, so blocks of a list traced
/// apart (by other processes or machines) give the same values as the list at once.
pub fn trace_sensors_from(
    scene: &Scene,
    sensors: &[Sensor],
    first: u32,
    quantity: Quantity,
    spp: u32,
    seed: u32,
    bounces: u32,
) -> Vec<[f32; 3]> {
    let settings = Settings {
        max_bounces: bounces,
        ..Settings::default()
    };
    let colour = scene.colour.as_ref();
    sensors
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let ps = pixel_seed(first.wrapping_add(i as u32), 0x7472, seed);
            let mut sum = [0f64; 3];
            for k in 0..spp {
                let mut smp = Sampler::new(ps, k);
                let c = match quantity {
                    Quantity::Irradiance => irradiance(scene, s.p, s.d, &mut smp, &settings),
                    Quantity::Radiance => radiance(scene, Ray::new(s.p, s.d), &mut smp, &settings),
                };
                if c.is_finite() {
                    sum[0] += c.x as f64;
                    sum[1] += c.y as f64;
                    sum[2] += c.z as f64;
                }
            }
            let m = sum.map(|v| (v / spp.max(1) as f64) as f32);
            match colour {
                Some(c) => c.to_output(m),
                None => m,
            }
        })
        .collect()
}

/// The luminous value (cd/m² of radiance, lux of irradiance) of a linear sRGB value in
/// Radiance units (179 lm/W, the white efficacy of Radiance).
pub fn luminous(v: [f32; 3]) -> f64 {
    let y = candela_color::RgbSpace::srgb().to_xyz_matrix().0[1];
    179.0 * (y[0] * v[0] as f64 + y[1] * v[1] as f64 + y[2] * v[2] as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_lines_parse_and_errors_name_the_line() {
        let s = read_sensors("# grid\n\n1 2 3 0 0 2\n".as_bytes(), "grid.pts").unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].d, V3::from_f64([0.0, 0.0, 1.0]));
        let e = read_sensors("1 2 3 0 0 1\n1 2 x 0 0 1\n".as_bytes(), "grid.pts").unwrap_err();
        assert!(
            e.to_string().starts_with("grid.pts:2: not six numbers"),
            "{e}"
        );
        let e = read_sensors("1 2 3 0 0 0\n".as_bytes(), "g").unwrap_err();
        assert!(e.to_string().contains("zero direction"), "{e}");
        let e = read_sensors("1 2 3 0 0\n".as_bytes(), "g").unwrap_err();
        assert!(e.to_string().contains("expected"), "{e}");
        let e = read_sensors("1 2 nan 0 0 1\n".as_bytes(), "g").unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
    }
}
