//! Where records go, and computing them, so that the cache (and so the picture) does
//! not depend on the number of threads: records are placed at the surfaces seen
//! through pixel centres on grids from coarse (every 32nd pixel) to fine (every
//! pixel), then through pixel corners. At each level the points no record covers yet are computed in parallel,
//! each from a seed of its own, and then added one by one in scan order, leaving out
//! those an earlier record of the same level already covers. Rendering afterwards
//! only reads the cache.

use super::hemisphere::{sample_hemisphere, HemisphereEstimate, HemisphereSample};
use super::{AmbientCache, AmbientParams, AmbientRecord};
use crate::integrator::{indirect_sample, Settings};
use crate::material::Interface;
use crate::math::{offset_origin, Ray, V3};
use crate::sampler::{hash_combine, Sampler};
use crate::scene::Scene;
use candela_image::view::Projection;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// A reproducible seed for a record at `p`.
pub fn point_seed(p: V3, seed: u32) -> u32 {
    hash_combine(
        hash_combine(hash_combine(seed, p.x.to_bits()), p.y.to_bits()),
        p.z.to_bits(),
    )
}

/// Samples the hemisphere above `p` (shading normal `ns`, geometric `ng`, both on the
/// side the light is wanted) for the indirect irradiance and its gradients.
pub fn estimate(
    scene: &Scene,
    p: V3,
    ng: V3,
    ns: V3,
    params: &AmbientParams,
    seed: u32,
    s: &Settings,
) -> HemisphereEstimate {
    sample_hemisphere(
        ns,
        params.divisions,
        params.supersamples,
        seed,
        |d, sample_seed| {
            if d.dot(ng) <= 0.0 {
                return HemisphereSample {
                    radiance: V3::ZERO,
                    distance: f32::INFINITY,
                };
            }
            let mut smp = Sampler::new(sample_seed, 0);
            indirect_sample(scene, p, ng, d, &mut smp, s)
        },
    )
}

/// A point that wants a record.
#[derive(Debug, Clone, Copy)]
pub struct RecordSite {
    pub p: V3,
    /// Geometric and shading normals on the side the light is wanted.
    pub ng: V3,
    pub ns: V3,
    pub seed: u32,
}

/// Computes the record for `site`.
pub fn compute(
    scene: &Scene,
    site: &RecordSite,
    cache: &AmbientCache,
    s: &Settings,
) -> AmbientRecord {
    compute_counted(scene, site, cache, s).0
}

/// As [`compute`], with the number of hemisphere rays traced.
pub fn compute_counted(
    scene: &Scene,
    site: &RecordSite,
    cache: &AmbientCache,
    s: &Settings,
) -> (AmbientRecord, u32) {
    let est = estimate(scene, site.p, site.ng, site.ns, &cache.params, site.seed, s);
    let r = AmbientRecord {
        p: site.p,
        n: site.ns,
        e: est.irradiance,
        radius: cache.radius_for(&est),
        rotational: est.rotational,
        translational: est.translational,
    };
    (r, est.samples)
}

/// Counts of a placement.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlacementStats {
    /// Records computed, and of those added (the rest were covered by records of the
    /// same level computed beside them).
    pub computed: u64,
    pub added: u64,
    /// Hemisphere rays traced.
    pub rays: u64,
}

/// Progress of a placement: level (0 = coarsest), levels in all, records so far.
#[derive(Debug, Clone, Copy)]
pub struct PlacementProgress {
    pub level: u32,
    pub levels: u32,
    pub records: usize,
}

/// Is this a material the cache serves (diffuse reflection, not a pane or glass)?
pub fn cacheable(scene: &Scene, material: u32) -> bool {
    let m = &scene.materials[material as usize];
    !m.rd.is_black() && !m.is_pane() && !matches!(m.interface, Interface::Dielectric { .. })
}

/// The first surface along a ray, looking through thin panes, as a record site when
/// the cache serves its material.
pub fn first_site(scene: &Scene, ray: Ray, seed: u32) -> Option<RecordSite> {
    first_site_of(scene, ray, seed, false)
}

/// As [`first_site`]; with `any_material` every surface is a site (irradiance pictures
/// want the irradiance on black and glossy surfaces too).
pub fn first_site_of(scene: &Scene, ray: Ray, seed: u32, any_material: bool) -> Option<RecordSite> {
    let mut r = ray;
    for _ in 0..16 {
        let h = scene.intersect(&r, f32::INFINITY)?;
        let m = &scene.materials[h.material as usize];
        if m.is_pane() {
            r = Ray::new(offset_origin(h.p, h.ng, r.d), r.d);
            continue;
        }
        if !any_material && !cacheable(scene, h.material) {
            return None;
        }
        let (ng, ns) = if h.front {
            (h.ng, h.ns)
        } else {
            (-h.ng, -h.ns)
        };
        return Some(RecordSite {
            p: h.p,
            ng,
            ns,
            seed: point_seed(h.p, seed),
        });
    }
    None
}

/// Adds records for `sites` in levels (each level a list, coarse first): computed in
/// parallel, added in order unless already covered.
pub fn place_sites(
    scene: &Scene,
    levels: &[Vec<RecordSite>],
    cache: &mut AmbientCache,
    s: &Settings,
    stop: &AtomicBool,
    progress: &(dyn Fn(PlacementProgress) + Sync),
) -> PlacementStats {
    let mut stats = PlacementStats::default();
    let rays = AtomicU64::new(0);
    for (k, sites) in levels.iter().enumerate() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let shared: &AmbientCache = cache;
        let wanted: Vec<&RecordSite> = sites
            .par_iter()
            .filter(|site| !shared.covers(site.p, site.ns))
            .collect();
        let records: Vec<AmbientRecord> = wanted
            .par_iter()
            .map(|site| {
                let (r, n) = compute_counted(scene, site, shared, s);
                rays.fetch_add(n as u64, Ordering::Relaxed);
                r
            })
            .collect();
        stats.computed += records.len() as u64;
        stats.added += cache.insert_uncovered(records) as u64;
        progress(PlacementProgress {
            level: k as u32,
            levels: levels.len() as u32,
            records: cache.len(),
        });
    }
    stats.rays = rays.load(Ordering::Relaxed);
    stats
}

/// The record sites of a picture: surfaces seen through pixel centres, in levels of
/// every 32nd, 16th, …, every pixel (each level without the pixels of coarser ones),
/// then through the pixel corners.
pub fn view_sites(
    scene: &Scene,
    proj: &Projection,
    width: u32,
    height: u32,
    seed: u32,
    any_material: bool,
) -> Vec<Vec<RecordSite>> {
    let (w, h) = (width as usize, height as usize);
    let sites: Vec<Option<RecordSite>> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let px = (x as f64 + 0.5) / w as f64;
            let py = 1.0 - (y as f64 + 0.5) / h as f64;
            let (o, d) = proj.ray(px, py)?;
            first_site_of(
                scene,
                Ray::new(V3::from_f64(o), V3::from_f64(d).normalized()),
                seed,
                any_material,
            )
        })
        .collect();
    let mut levels = Vec::new();
    let mut step = 32usize;
    loop {
        let coarser = 2 * step;
        let mut level = Vec::new();
        for y in (0..h).step_by(step) {
            for x in (0..w).step_by(step) {
                if step < 32 && x % coarser == 0 && y % coarser == 0 {
                    continue;
                }
                if let Some(site) = sites[y * w + x] {
                    level.push(site);
                }
            }
        }
        levels.push(level);
        if step == 1 {
            break;
        }
        step /= 2;
    }
    // Last, the pixel corners: jittered samples land anywhere in a pixel, and a later
    // view's pixel centres fall between this one's, so coverage at the centres alone
    // leaves gaps.
    let corners: Vec<RecordSite> = (0..(w + 1) * (h + 1))
        .into_par_iter()
        .filter_map(|i| {
            let (x, y) = (i % (w + 1), i / (w + 1));
            let px = x as f64 / w as f64;
            let py = 1.0 - y as f64 / h as f64;
            let (o, d) = proj.ray(px, py)?;
            first_site_of(
                scene,
                Ray::new(V3::from_f64(o), V3::from_f64(d).normalized()),
                seed,
                any_material,
            )
        })
        .collect();
    levels.push(corners);
    levels
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loader::{load_str, ColourChoice, LoadOptions};

    const BOX: &str = "
m white =
  c
  rd .6
m lamp =
  ed 200
v a = \n p -1 -1 0\nv b = \n p 1 -1 0\nv c = \n p 1 1 0\nv d = \n p -1 1 0
v e = \n p -1 -1 2\nv f = \n p 1 -1 2\nv g = \n p 1 1 2\nv h = \n p -1 1 2
m white
f a b c d
f e h g f
f a e f b
f b f g c
f c g h d
f d h e a
v l1 = \n p -.2 -.2 1.99\nv l2 = \n p .2 -.2 1.99\nv l3 = \n p .2 .2 1.99\nv l4 = \n p -.2 .2 1.99
m lamp
f l1 l4 l3 l2
";

    fn scene() -> Scene {
        let mut s = load_str(
            "box.mgf",
            BOX,
            &ColourChoice::default(),
            &LoadOptions::default(),
        )
        .unwrap();
        s.finish();
        s
    }

    fn sites(scene: &Scene) -> Vec<Vec<RecordSite>> {
        // A grid of floor points, in two levels.
        let mk = |step: f32| {
            let mut v = Vec::new();
            let mut x = -0.9;
            while x < 0.9 {
                let mut y = -0.9;
                while y < 0.9 {
                    let ray = Ray::new(
                        V3 { x, y, z: 1.0 },
                        V3 {
                            x: 0.0,
                            y: 0.0,
                            z: -1.0,
                        },
                    );
                    v.extend(first_site(scene, ray, 3));
                    y += step;
                }
                x += step;
            }
            v
        };
        vec![mk(0.6), mk(0.15)]
    }

    #[test]
    fn the_record_set_does_not_depend_on_the_thread_count() {
        let scene = scene();
        let params = AmbientParams {
            divisions: 64,
            supersamples: 16,
            accuracy: 0.3,
            ..AmbientParams::default()
        };
        let s = Settings {
            max_bounces: 3,
            ..Settings::default()
        };
        let levels = sites(&scene);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut cache = AmbientCache::new(params, 2.0);
                place_sites(
                    &scene,
                    &levels,
                    &mut cache,
                    &s,
                    &AtomicBool::new(false),
                    &|_| {},
                );
                cache.records().to_vec()
            })
        };
        let one = run(1);
        let two = run(2);
        assert!(one.len() > 4, "{} records", one.len());
        assert_eq!(one, two);
    }

    #[test]
    fn floor_records_see_the_lit_walls_and_ceiling() {
        let scene = scene();
        let params = AmbientParams {
            divisions: 256,
            supersamples: 32,
            ..AmbientParams::default()
        };
        let s = Settings {
            max_bounces: 2,
            ..Settings::default()
        };
        let cache = AmbientCache::new(params, 2.0);
        let site = first_site(
            &scene,
            Ray::new(
                V3 {
                    x: 0.0,
                    y: 0.0,
                    z: 1.0,
                },
                V3 {
                    x: 0.0,
                    y: 0.0,
                    z: -1.0,
                },
            ),
            1,
        )
        .unwrap();
        let r = compute(&scene, &site, &cache, &s);

        // The lamp itself is direct light: not in the record. The walls it lights are.
        assert!(r.e.x > 0.0 && r.e.is_finite());
        assert!(r.radius > 0.0 && r.radius <= cache.max_radius);
        assert!((r.n.z - 1.0).abs() < 1e-6);
    }
}
