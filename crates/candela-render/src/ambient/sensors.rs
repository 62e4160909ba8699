//! Sensor points (`candela trace`) with the irradiance cache: records are placed at
//! the sensors themselves for `-I` (in the order the sensors come, so the values do
//! not depend on the thread count), or at the surfaces the sensor rays see for
//! radiance.

use super::placement::{first_site, point_seed, RecordSite};
use crate::integrator::{irradiance_cached, radiance_cached, CachedIndirect, Settings};
use crate::math::Ray;
use crate::sampler::{pixel_seed, Sampler};
use crate::scene::Scene;
use crate::sensor::{Quantity, Sensor};
use rayon::prelude::*;

/// The record sites of a sensor list (one level, in the sensors' order).
pub fn sensor_sites(
    scene: &Scene,
    sensors: &[Sensor],
    quantity: Quantity,
    seed: u32,
) -> Vec<Vec<RecordSite>> {
    let sites = sensors
        .iter()
        .filter_map(|s| match quantity {
            Quantity::Irradiance => Some(RecordSite {
                p: s.p,
                ng: s.d,
                ns: s.d,
                seed: point_seed(s.p, seed),
            }),
            Quantity::Radiance => first_site(scene, Ray::new(s.p, s.d), seed),
        })
        .collect();
    vec![sites]
}

/// Traces every sensor as [`crate::sensor::trace_sensors`] does, with diffuse indirect
/// light from the cache: `spp` samples of the direct (and, for radiance, the path
/// traced) part; values in the scene's output RGB.
pub fn trace_sensors_cached(
    scene: &Scene,
    sensors: &[Sensor],
    quantity: Quantity,
    spp: u32,
    seed: u32,
    settings: &Settings,
    cache: &CachedIndirect,
) -> Vec<[f32; 3]> {
    let colour = scene.colour.as_ref();
    sensors
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let ps = pixel_seed(i as u32, 0x7472, seed);
            let mut sum = [0f64; 3];
            for k in 0..spp {
                let mut smp = Sampler::new(ps, k);
                let c = match quantity {
                    Quantity::Irradiance => {
                        irradiance_cached(scene, s.p, s.d, &mut smp, cache, settings)
                    }
                    Quantity::Radiance => {
                        radiance_cached(scene, Ray::new(s.p, s.d), &mut smp, settings, false, cache)
                            .0
                    }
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
