//! Daylight coefficients (Tregenza & Waters 1983): for each sensor, the irradiance it
//! receives from each patch of the sky and ground when that patch alone has unit
//! radiance, as Radiance's `rfluxmtx -I` computes them for the two-phase method.
//!
//! Paths leave the sensor cosine-distributed, scatter off the scene's surfaces (BSDF
//! sampling only: the sky is not in the scene, so there is nothing to sample directly),
//! pass straight through thin panes, and when they leave the scene their weight is added
//! to the patch their direction falls in. A patch's coefficient is then π times the mean
//! weight per path, in W/m² per W/sr/m² of patch radiance. Hourly irradiance is the
//! coefficient matrix times the sky matrix of each hour.
//!
//! Each sensor's coefficients depend only on its index and the seed, not on the thread
//! count. Light emitted by the scene's own luminaires is not part of the coefficients.

use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::material::Material;
use crate::math::{offset_origin, Ray, V3};
use crate::sampler::{pixel_seed, Sampler};
use crate::scene::Scene;
use crate::sensor::Sensor;

/// Sampling of the coefficient calculation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoefficientOptions {
    /// Paths per sensor (rfluxmtx's `-ad` plays this part).
    pub paths: u32,
    /// Most diffuse or glossy scattering events on a path, the one at the sensor
    /// included (Radiance's `-ab`); passes straight through panes do not count.
    pub bounces: u32,
    /// Seed of the sample sequences.
    pub seed: u32,
}

/// Why coefficients cannot be computed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CoefficientError {
    /// The scene has a participating medium, which the coefficients do not model.
    #[error("daylight coefficients do not model a participating medium (--medium)")]
    Medium,
    /// No patches to bin into.
    #[error("no sky patches to bin into")]
    NoPatches,
}

/// Coefficients of every sensor for `patches` bins: `bin(direction)` names the patch a
/// direction leaving the scene falls in (`None`: nowhere, dropped). Returns sensor-major
/// rows of `patches` RGB values in the scene's output RGB. `progress` is called with the
/// number of sensors finished so far.
pub fn daylight_coefficients(
    scene: &Scene,
    sensors: &[Sensor],
    patches: usize,
    bin: &(dyn Fn([f64; 3]) -> Option<usize> + Sync),
    opts: &CoefficientOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<[f32; 3]>, CoefficientError> {
    if scene.medium.is_some() {
        return Err(CoefficientError::Medium);
    }
    if patches == 0 {
        return Err(CoefficientError::NoPatches);
    }
    let white = Material::lambertian("sensor", V3::ONE);
    // A patch of unit radiance is daylight-coloured (D65), as `Scene::set_sky` colours
    // the sky: its colour in the rendering space.
    let d65 = candela_color::illuminant::by_name("D65").expect("D65 is tabulated");
    let sky = scene
        .colour
        .as_ref()
        .map(|c| V3::from_f64(c.unit_luminance_rgb(&d65)))
        .unwrap_or(V3::ONE);
    let done = AtomicUsize::new(0);
    let rows: Vec<Vec<[f32; 3]>> = sensors
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let mut sums = vec![[0f64; 3]; patches];
            let seed = pixel_seed(i as u32, 0x6463, opts.seed);
            for k in 0..opts.paths {
                let mut sampler = Sampler::new(seed, k);
                trace_one(
                    scene,
                    s,
                    &white,
                    sky,
                    opts.bounces,
                    &mut sampler,
                    bin,
                    &mut sums,
                );
            }
            let scale = std::f64::consts::PI / opts.paths.max(1) as f64;
            let colour = scene.colour.as_ref();
            let row = sums
                .iter()
                .map(|v| {
                    let m = [
                        (v[0] * scale) as f32,
                        (v[1] * scale) as f32,
                        (v[2] * scale) as f32,
                    ];
                    match colour {
                        Some(c) => c.to_output(m),
                        None => m,
                    }
                })
                .collect();
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            row
        })
        .collect();
    Ok(rows.into_iter().flatten().collect())
}

/// One path from a sensor; its weight goes to the patch it leaves the scene through.
#[allow(clippy::too_many_arguments)]
fn trace_one(
    scene: &Scene,
    s: &Sensor,
    white: &Material,
    sky: V3,
    max_bounces: u32,
    sampler: &mut Sampler,
    bin: &(dyn Fn([f64; 3]) -> Option<usize> + Sync),
    sums: &mut [[f64; 3]],
) {
    if max_bounces == 0 {
        return;
    }
    let (b0, b1) = sampler.next2();
    let (b2, _) = sampler.next2();
    let Some(first) = white.sample(s.d, s.d, true, (b0, b1, b2)) else {
        return;
    };
    let mut beta = first.weight;
    let mut ray = Ray::new(offset_origin(s.p, s.d, first.wi), first.wi);
    let mut bounces = 1u32;
    let mut panes = 0u32;
    let mut albedo = 1.0f32;
    loop {
        let Some(h) = scene.intersect(&ray, f32::INFINITY) else {
            if let Some(b) = bin(ray.d.to_f64()) {
                if let Some(cell) = sums.get_mut(b) {
                    let beta = beta.times(sky);
                    cell[0] += beta.x as f64;
                    cell[1] += beta.y as f64;
                    cell[2] += beta.z as f64;
                }
            }
            return;
        };
        let m = &scene.materials[h.material as usize];
        let (ng, ns) = if h.front {
            (h.ng, h.ns)
        } else {
            (-h.ng, -h.ns)
        };
        let (b0, b1) = sampler.next2();
        let (b2, rr) = sampler.next2();
        let Some(b) = m.sample(-ray.d, ns, h.front, (b0, b1, b2)) else {
            return;
        };
        if b.wi.dot(ng) * b.wi.dot(ns) <= 0.0 && !b.straight {
            return;
        }
        beta = beta.times(b.weight);
        if !beta.is_finite() || beta.is_black() {
            return;
        }
        if b.straight {
            panes += 1;
            if panes > 32 {
                return;
            }
        } else {
            if bounces >= max_bounces {
                return;
            }
            bounces += 1;
            // Russian roulette after the third event, on the scalar albedo as the
            // integrator does it.
            albedo *= m.albedo().min(1.0);
            if bounces > 3 {
                let q = albedo.clamp(0.05, 0.95);
                if rr >= q {
                    return;
                }
                beta = beta / q;
                albedo /= q;
            }
        }
        ray = Ray::new(offset_origin(h.p, ng, b.wi), b.wi);
    }
}

/// For direct-sun studies (IES LM-83's annual sunlight exposure): for each sensor and each
/// sun direction, the cosine of incidence times the luminous transmittance of whatever
/// stands between the sensor and the sun (0 behind opaque surfaces, a pane's
/// transmittance through glazing, 0 for a sun below the sensor's surface). Multiplied by
/// the direct-normal illuminance it gives the direct-sun illuminance, with the sun's
/// exact position instead of the sky patch it falls in. Sensor-major: `sensors × suns`.
pub fn direct_sun_factors(scene: &Scene, sensors: &[Sensor], suns: &[[f64; 3]]) -> Vec<f32> {
    let d65 = candela_color::illuminant::by_name("D65").expect("D65 is tabulated");
    let sky = scene
        .colour
        .as_ref()
        .map(|c| V3::from_f64(c.unit_luminance_rgb(&d65)))
        .unwrap_or(V3::ONE);
    let luminance = |v: V3| match scene.colour.as_ref() {
        Some(c) => c.luminance([v.x, v.y, v.z]) as f64,
        None => v.average() as f64,
    };
    let white = luminance(sky);
    sensors
        .par_iter()
        .flat_map_iter(|s| {
            suns.iter().map(move |d| {
                let d = V3::from_f64(*d).normalized();
                let cos = d.dot(s.d);
                if cos <= 0.0 || !cos.is_finite() {
                    return 0.0;
                }
                let t = scene.transmittance(s.p, s.d, d, f32::INFINITY);
                (cos as f64 * luminance(t.times(sky)) / white) as f32
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loader::{load_str, ColourChoice, LoadOptions};

    fn daylight() -> ColourChoice {
        ColourChoice {
            daylight: true,
            ..ColourChoice::default()
        }
    }

    /// Upper hemisphere in two halves by azimuth (east, west), lower hemisphere third.
    fn halves(d: [f64; 3]) -> Option<usize> {
        Some(if d[2] < 0.0 {
            2
        } else if d[0] >= 0.0 {
            0
        } else {
            1
        })
    }

    #[test]
    fn an_open_sensor_sees_pi_from_the_sky() {
        // No geometry: every path escapes; a uniform unit-radiance sky gives π W/m², half
        // from each half of the hemisphere, nothing from the ground.
        let scene = load_str("empty.mgf", "", &daylight(), &LoadOptions::default()).unwrap();
        let sensors = [Sensor {
            p: V3::ZERO,
            d: V3::from_f64([0.0, 0.0, 1.0]),
        }];
        let opts = CoefficientOptions {
            paths: 4096,
            bounces: 1,
            seed: 1,
        };
        let dc = daylight_coefficients(&scene, &sensors, 3, &halves, &opts, &|_| {}).unwrap();
        let total: f32 = dc.iter().map(|c| c[1]).sum();
        assert!(
            (total - std::f32::consts::PI).abs() < 1e-3,
            "{total} {dc:?}"
        );
        assert!(
            (dc[0][1] - std::f32::consts::FRAC_PI_2).abs() < 0.02,
            "{:?}",
            dc
        );
        assert_eq!(dc[2], [0.0; 3]);
    }

    #[test]
    fn zero_bounces_see_nothing_and_the_thread_count_does_not_matter() {
        let scene = load_str("empty.mgf", "", &daylight(), &LoadOptions::default()).unwrap();
        let sensors: Vec<Sensor> = (0..8)
            .map(|i| Sensor {
                p: V3::from_f64([i as f64, 0.0, 0.0]),
                d: V3::from_f64([0.0, 0.0, 1.0]),
            })
            .collect();
        let none = CoefficientOptions {
            paths: 16,
            bounces: 0,
            seed: 1,
        };
        let dc = daylight_coefficients(&scene, &sensors, 3, &halves, &none, &|_| {}).unwrap();
        assert!(dc.iter().all(|c| *c == [0.0; 3]));
        let some = CoefficientOptions { bounces: 2, ..none };
        let a = daylight_coefficients(&scene, &sensors, 3, &halves, &some, &|_| {}).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| {
            daylight_coefficients(&scene, &sensors, 3, &halves, &some, &|_| {}).unwrap()
        });
        assert_eq!(a, b);
    }

    #[test]
    fn direct_sun_is_cosine_in_the_open_and_zero_below() {
        let scene = load_str("empty.mgf", "", &daylight(), &LoadOptions::default()).unwrap();
        let up = Sensor {
            p: V3::ZERO,
            d: V3::from_f64([0.0, 0.0, 1.0]),
        };
        let f = direct_sun_factors(&scene, &[up], &[[0.0, 0.6, 0.8], [0.0, 1.0, -0.1]]);
        assert!((f[0] - 0.8).abs() < 1e-4, "{f:?}");
        assert_eq!(f[1], 0.0);
    }
}
