//! Daylight coefficients (Tregenza & Waters 1983): for each sensor, the irradiance it
//! receives from each patch of the sky and ground when that patch alone has unit
//! radiance, as Radiance's `rfluxmtx -I` computes them for the two-phase method.
//!
//! Two parts, each with its own sampling:
//!
//! - **Direct**: the patches the sensor sees directly (through panes or not) are each
//!   sampled on their own, with jittered stratified directions uniform in solid angle
//!   inside the patch: `∫patch T(ω) cos θ dω`, T the transmittance along the ray (0 behind opaque
//!   surfaces). Each patch gets the same number of rays however small its share of the
//!   hemisphere, which is where binning random rays is noisiest (a patch holding the sun
//!   is often seen by a few hundredths of the rays).
//! - **Indirect**: paths leave the sensor cosine-distributed, scatter off the scene's
//!   surfaces (BSDF sampling only: the sky is not in the scene, so there is nothing to
//!   sample directly), pass straight through thin panes, and when they leave the scene
//!   after at least one scattering event their weight is added to the patch their
//!   direction falls in; π times the mean weight per path. When the scene holds a
//!   uniform environment (the same radiance in every direction, ground included:
//!   [`uniform_environment`]), each scattering vertex also samples a direction towards
//!   the sky through the windows (the renderer's portal and sky sampling) and bins that
//!   sample's contribution, with multiple importance sampling against the escaping path;
//!   this is what makes the coefficient of a small patch seen through a window after a
//!   bounce (the sun's patch lighting the floor) converge.
//!
//! Coefficients are W/m² per W/sr/m² of patch radiance. Hourly irradiance is the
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
    /// Rays per sensor for the direct part, shared equally among the patches, each
    /// patch's on a jittered square grid (at least 2 × 2).
    pub direct_rays: u32,
}

/// Where a patch lies: altitude and azimuth ranges in radians, azimuth from north (+y)
/// towards east (+x); directions are x east, y north, z up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchBounds {
    /// Lowest and highest altitude.
    pub altitude: (f64, f64),
    /// Azimuth range.
    pub azimuth: (f64, f64),
}

impl PatchBounds {
    /// Solid angle of the patch.
    pub fn solid_angle(&self) -> f64 {
        (self.azimuth.1 - self.azimuth.0) * (self.altitude.1.sin() - self.altitude.0.sin())
    }

    /// The direction at `(u, v)` in `[0, 1)²`, uniform in solid angle over the patch.
    pub fn direction(&self, u: f64, v: f64) -> [f64; 3] {
        let (s0, s1) = (self.altitude.0.sin(), self.altitude.1.sin());
        let z = s0 + (s1 - s0) * u;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let az = self.azimuth.0 + (self.azimuth.1 - self.azimuth.0) * v;
        [r * az.sin(), r * az.cos(), z]
    }
}

/// The environment [`daylight_coefficients`] samples windows with: gensky's uniform sky
/// with ground reflectance 1, so the ground is as bright as the sky (radiance
/// `radiance` everywhere; its value does not matter).
pub fn uniform_environment() -> crate::light::SkyModel {
    use candela_scene::sky::{Sky, SkyType, SunPosition};
    let sun = SunPosition {
        altitude: 45.0,
        azimuth: 0.0,
        direction: [
            0.0,
            -std::f64::consts::FRAC_1_SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
        ],
        declination: 0.0,
        solar_time: 12.0,
    };
    crate::light::SkyModel::Cie(Sky::gensky(SkyType::Uniform, &sun, 2.45, 1.0))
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

/// Coefficients of every sensor for the patches `bounds`: `bin(direction)` names the
/// patch a direction leaving the scene falls in (`None`: nowhere, dropped), consistent
/// with the bounds. Returns sensor-major rows of one RGB value per patch in the scene's
/// output RGB. `progress` is called with the number of sensors finished so far.
pub fn daylight_coefficients(
    scene: &Scene,
    sensors: &[Sensor],
    bounds: &[PatchBounds],
    bin: &(dyn Fn([f64; 3]) -> Option<usize> + Sync),
    opts: &CoefficientOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<[f32; 3]>, CoefficientError> {
    if scene.medium.is_some() {
        return Err(CoefficientError::Medium);
    }
    let patches = bounds.len();
    if patches == 0 {
        return Err(CoefficientError::NoPatches);
    }
    let side = ((opts.direct_rays as f64 / patches as f64).sqrt().round() as usize).max(2);
    let white = Material::lambertian("sensor", V3::ONE);
    // A patch of unit radiance is daylight-coloured (D65), as `Scene::set_sky` colours
    // the sky: its colour in the rendering space.
    let d65 = candela_color::illuminant::by_name("D65").expect("D65 is tabulated");
    let sky = scene
        .colour
        .as_ref()
        .map(|c| V3::from_f64(c.unit_luminance_rgb(&d65)))
        .unwrap_or(V3::ONE);
    // The uniform environment's radiance in rendering-space units of `sky`, to turn light
    // samples back into unit-radiance weights; none: no light sampling.
    let unit = scene.environment.as_ref().map(|_| {
        let (v, _, _, _) = scene.environment(V3::ZERO, V3::from_f64([0.0, 0.0, 1.0]));
        v.y / sky.y.max(1e-30)
    });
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
                    unit,
                    opts.bounces,
                    &mut sampler,
                    bin,
                    &mut sums,
                );
            }
            let scale = std::f64::consts::PI / opts.paths.max(1) as f64;
            for v in sums.iter_mut() {
                *v = v.map(|x| x * scale);
            }
            if opts.bounces > 0 {
                direct_part(scene, s, sky, bounds, side, seed, &mut sums);
            }
            let colour = scene.colour.as_ref();
            let row = sums
                .iter()
                .map(|v| {
                    let m = [v[0] as f32, v[1] as f32, v[2] as f32];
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

/// The direct part: each patch sampled on its own `side` × `side` jittered grid
/// (stratified, so smooth parts converge fast; jittered, so a window edge crossing the
/// patch leaves no bias).
#[allow(clippy::too_many_arguments)]
fn direct_part(
    scene: &Scene,
    s: &Sensor,
    sky: V3,
    bounds: &[PatchBounds],
    side: usize,
    seed: u32,
    sums: &mut [[f64; 3]],
) {
    let n = (side * side) as f64;
    for (p, b) in bounds.iter().enumerate() {
        // A patch wholly behind the sensor's surface sees nothing.
        if b.altitude.1 < 0.0 && s.d.z >= 0.0 && s.d.x == 0.0 && s.d.y == 0.0 {
            continue;
        }
        let mut sampler = Sampler::new(pixel_seed(p as u32, 0x6469, seed), 0);
        let mut acc = [0f64; 3];
        for i in 0..side {
            for j in 0..side {
                let (du, dv) = sampler.next2();
                let u = (i as f64 + du as f64) / side as f64;
                let v = (j as f64 + dv as f64) / side as f64;
                let d = V3::from_f64(b.direction(u, v));
                let cos = d.dot(s.d);
                if cos <= 0.0 {
                    continue;
                }
                let t = scene.transmittance(s.p, s.d, d, f32::INFINITY);
                acc[0] += (t.x * cos) as f64;
                acc[1] += (t.y * cos) as f64;
                acc[2] += (t.z * cos) as f64;
            }
        }
        let omega = b.solid_angle();
        sums[p][0] += acc[0] * sky.x as f64 * omega / n;
        sums[p][1] += acc[1] * sky.y as f64 * omega / n;
        sums[p][2] += acc[2] * sky.z as f64 * omega / n;
    }
}

/// One path from a sensor; its weight goes to the patch it leaves the scene through, if
/// it scattered on the way (the direct part is counted by [`direct_part`]).
#[allow(clippy::too_many_arguments)]
fn trace_one(
    scene: &Scene,
    s: &Sensor,
    white: &Material,
    sky: V3,
    unit: Option<f32>,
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
    // The last scattering vertex, for the MIS weight of an escaping path.
    let (mut prev_p, mut prev_pdf, mut prev_delta) = (s.p, 0.0f32, true);
    let add = |d: V3, w: V3, sums: &mut [[f64; 3]]| {
        if let Some(cell) = bin(d.to_f64()).and_then(|b| sums.get_mut(b)) {
            cell[0] += w.x as f64;
            cell[1] += w.y as f64;
            cell[2] += w.z as f64;
        }
    };
    loop {
        let Some(h) = scene.intersect(&ray, f32::INFINITY) else {
            if bounces == 1 {
                return; // straight from the sensor: the direct part
            }
            let w = match unit {
                Some(_) if !prev_delta => mis(prev_pdf, scene.environment(prev_p, ray.d).1),
                _ => 1.0,
            };
            add(ray.d, beta.times(sky) * w, sums);
            return;
        };
        let m = &scene.materials[h.material as usize];
        let (ng, ns) = if h.front {
            (h.ng, h.ns)
        } else {
            (-h.ng, -h.ns)
        };
        let wo = -ray.d;
        let (l0, l1) = sampler.next2();
        let (l2, l3) = sampler.next2();
        let (b0, b1) = sampler.next2();
        let (b2, rr) = sampler.next2();
        if let Some(u) = unit.filter(|_| bounces < max_bounces && m.has_smooth_lobe()) {
            // A sky direction through the windows; emitter samples are not daylight.
            if let Some(ls) = scene
                .sample_light(h.p, ng, [l0, l1, l2, l3])
                .filter(|l| !l.dist.is_finite() || l.dist >= 1e29)
            {
                if ls.wi.dot(ng) * ls.wi.dot(ns) > 0.0 {
                    let (f, pdf_b) = m.eval(wo, ls.wi, ns);
                    if !f.is_black() && ls.pdf > 0.0 {
                        let c = ls.value * (mis(ls.pdf, pdf_b) / (ls.pdf * u));
                        add(ls.wi, beta.times(f).times(c), sums);
                    }
                }
            }
        }
        let Some(b) = m.sample(wo, ns, h.front, (b0, b1, b2)) else {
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
            prev_p = h.p;
            prev_pdf = b.pdf;
            prev_delta = b.delta;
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

/// Power heuristic weight of strategy `a` against `b` (Veach 1997).
fn mis(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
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

    const PI: f64 = std::f64::consts::PI;
    const HALVES: [PatchBounds; 3] = [
        PatchBounds {
            altitude: (0.0, PI / 2.0),
            azimuth: (0.0, PI),
        },
        PatchBounds {
            altitude: (0.0, PI / 2.0),
            azimuth: (PI, 2.0 * PI),
        },
        PatchBounds {
            altitude: (-PI / 2.0, 0.0),
            azimuth: (0.0, 2.0 * PI),
        },
    ];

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
            paths: 16,
            bounces: 1,
            seed: 1,
            direct_rays: 4096,
        };
        let dc = daylight_coefficients(&scene, &sensors, &HALVES, &halves, &opts, &|_| {}).unwrap();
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
            direct_rays: 64,
        };
        let dc = daylight_coefficients(&scene, &sensors, &HALVES, &halves, &none, &|_| {}).unwrap();
        assert!(dc.iter().all(|c| *c == [0.0; 3]));
        let some = CoefficientOptions { bounces: 2, ..none };
        let a = daylight_coefficients(&scene, &sensors, &HALVES, &halves, &some, &|_| {}).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| {
            daylight_coefficients(&scene, &sensors, &HALVES, &halves, &some, &|_| {}).unwrap()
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
