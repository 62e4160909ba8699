//! Path tracing with next-event estimation and multiple importance sampling (Veach
//! 1997, power heuristic), Russian roulette after a few bounces, and thin panes treated
//! as filters that neither count as bounces nor break MIS (light sampled through a
//! window and light found through it by the path agree).

use crate::ambient::{hemisphere::HemisphereSample, AmbientCache};
use crate::material::{Interface, Material};
use crate::math::{offset_origin, Ray, V3};
use crate::medium::Medium;
use crate::sampler::Sampler;
use crate::scene::{Hit, Scene};
use std::sync::atomic::{AtomicU64, Ordering};

/// Integrator settings.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Most scattering events on a path (Radiance's `-ab` counts diffuse ones only).
    pub max_bounces: u32,
    /// First bounce at which Russian roulette may end a path.
    pub roulette_from: u32,
    /// Radiance (rendering-space RGB) assumed to arrive from everywhere once the
    /// bounce limit ends a path (Radiance's `-av`): the diffuse reflectance and
    /// transmittance at the last vertex reflect it.
    pub ambient_value: V3,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_bounces: 8,
            roulette_from: 3,
            ambient_value: V3::ZERO,
        }
    }
}

/// Power heuristic weight of strategy `a` against `b`.
#[inline]
fn mis(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

/// A surface point to scatter from.
struct Vertex<'a> {
    p: V3,
    /// Geometric and shading normals on the side of `wo`.
    ng: V3,
    ns: V3,
    wo: V3,
    front: bool,
    material: &'a Material,
}

/// What the camera ray first sees, for the denoiser's guides.
#[derive(Debug, Clone, Copy, Default)]
pub struct Features {
    /// Total reflectance and transmittance of the first surface (zero for emitters
    /// and the sky, which the denoiser leaves alone).
    pub albedo: V3,
    /// Its shading normal, towards the camera.
    pub normal: V3,
    /// Distance along the camera ray (through thin panes); infinite for the sky.
    pub depth: f32,
}

/// The state of a path between vertices.
struct PathState<'c> {
    /// The irradiance cache for the first diffuse vertex, until it is used.
    cache: Option<&'c CachedIndirect<'c>>,
    /// Features of the first surface, once seen (only collected for camera rays).
    first: Option<Features>,
    want_features: bool,
    travelled: f32,
    l: V3,
    beta: V3,
    /// Product of the scalar albedos met (drives Russian roulette).
    beta_scalar: f32,
    bounces: u32,
    panes: u32,
    prev_p: V3,
    prev_pdf: f32,
    prev_delta: bool,
}

impl<'c> PathState<'c> {
    /// A path leaving `origin` with nothing gathered yet, as after a delta event (the
    /// light its first ray finds counts in full).
    fn start(origin: V3, features: bool, cache: Option<&'c CachedIndirect<'c>>) -> PathState<'c> {
        PathState {
            cache,
            first: None,
            want_features: features,
            travelled: 0.0,
            l: V3::ZERO,
            beta: V3::ONE,
            beta_scalar: 1.0,
            bounces: 0,
            panes: 0,
            prev_p: origin,
            prev_pdf: 0.0,
            prev_delta: true,
        }
    }
}

/// Radiance arriving along a camera ray (rendering-space RGB, Radiance units).
pub fn radiance(scene: &Scene, ray: Ray, sampler: &mut Sampler, s: &Settings) -> V3 {
    radiance_and_features(scene, ray, sampler, s, false).0
}

/// Radiance along a camera ray and, when asked, what the ray first sees.
pub fn radiance_and_features(
    scene: &Scene,
    ray: Ray,
    sampler: &mut Sampler,
    s: &Settings,
    features: bool,
) -> (V3, Features) {
    let mut st = PathState::start(ray.o, features, None);
    continue_path(scene, ray, None, &mut st, sampler, s);
    (st.l, st.first.unwrap_or_default())
}

/// Irradiance (W/m^2, rendering-space RGB) at `p` on a surface facing unit `n`, as
/// `rtrace -I` computes it: π times the radiance a white Lambertian surface there
/// would reflect.
pub fn irradiance(scene: &Scene, p: V3, n: V3, sampler: &mut Sampler, s: &Settings) -> V3 {
    let white = Material::lambertian("irradiance", V3::ONE);
    let mut st = PathState::start(p, false, None);
    let v = Vertex {
        p,
        ng: n,
        ns: n,
        wo: n,
        front: true,
        material: &white,
    };
    if let Some(ray) = scatter(scene, &v, &mut st, sampler, s) {
        continue_path(scene, ray, None, &mut st, sampler, s);
    }
    st.l * std::f32::consts::PI
}

/// Follows a path from `ray` (whose first intersection may be given already) to its
/// end, adding what it gathers to `st`.
fn continue_path(
    scene: &Scene,
    mut ray: Ray,
    mut first_hit: Option<Option<Hit>>,
    st: &mut PathState,
    sampler: &mut Sampler,
    s: &Settings,
) {
    loop {
        let hit = match first_hit.take() {
            Some(h) => h,
            None => scene.intersect(&ray, f32::INFINITY),
        };
        if let Some(m) = &scene.medium {
            // A free flight: scattered in the medium before the surface (or never
            // reaching infinity), or through to it with the transmittance divided out.
            let t = m.sample_distance(sampler.next1());
            if t < hit.map_or(f32::INFINITY, |h| h.t) {
                if st.want_features && st.first.is_none() {
                    st.first = Some(Features {
                        albedo: V3::ZERO,
                        normal: -ray.d,
                        depth: st.travelled + t,
                    });
                }
                match scatter_in_medium(scene, m, ray.at(t), ray.d, st, sampler, s) {
                    Some(r) => {
                        ray = r;
                        continue;
                    }
                    None => return,
                }
            }
        }
        let Some(h) = hit else {
            if st.want_features && st.first.is_none() {
                st.first = Some(Features {
                    albedo: V3::ZERO,
                    normal: -ray.d,
                    depth: f32::INFINITY,
                });
            }
            let (sky, sky_pdf, sun, sun_pdf) = scene.environment(st.prev_p, ray.d);
            let le = sky + sun;
            if !le.is_black() {
                let w = if st.prev_delta {
                    1.0
                } else {
                    mis(st.prev_pdf, sky_pdf + sun_pdf)
                };
                st.l += st.beta.times(le) * w;
            }
            return;
        };
        let le = scene.emitted(&h, ray.d);
        if !le.is_black() {
            let w = if st.prev_delta {
                1.0
            } else {
                mis(st.prev_pdf, scene.emitter_pdf(st.prev_p, &h))
            };
            st.l += st.beta.times(le) * w;
        }
        let m = &scene.materials[h.material as usize];
        let wo = -ray.d;
        let (ng, ns) = if h.front {
            (h.ng, h.ns)
        } else {
            (-h.ng, -h.ns)
        };
        if st.want_features && st.first.is_none() {
            st.travelled += h.t;
            if !m.is_pane() {
                st.first = Some(Features {
                    albedo: if le.is_black() {
                        m.rd + m.td + m.rs + m.ts
                    } else {
                        V3::ZERO
                    },
                    normal: ns,
                    depth: st.travelled,
                });
            }
        }
        let v = Vertex {
            p: h.p,
            ng,
            ns,
            wo,
            front: h.front,
            material: m,
        };
        let next = match st.cache {
            Some(c) if st.prev_delta && cacheable(m) => {
                st.cache = None;
                match c.cache.lookup(v.p, v.ns) {
                    Some(e) => scatter_cached(scene, &v, h.material, e, st, sampler, s, c),
                    None => {
                        // No record here (a detail smaller than the placement grid, or a
                        // point seen only at this sample's jitter): this sample traces the
                        // diffuse light too, as without a cache.
                        c.misses.fetch_add(1, Ordering::Relaxed);
                        scatter(scene, &v, st, sampler, s)
                    }
                }
            }
            _ => scatter(scene, &v, st, sampler, s),
        };
        match next {
            Some(r) => ray = r,
            None => return,
        }
    }
}

/// Light sampling at a vertex, then a BSDF sample for the next ray (`None` ends the
/// path).
fn scatter(
    scene: &Scene,
    v: &Vertex,
    st: &mut PathState,
    sampler: &mut Sampler,
    s: &Settings,
) -> Option<Ray> {
    let m = v.material;
    if st.bounces >= s.max_bounces {
        add_ambient_value(v, st, s);
        return None;
    }
    let (l0, l1) = sampler.next2();
    let (l2, l3) = sampler.next2();
    let (b0, b1) = sampler.next2();
    let (b2, rr) = sampler.next2();
    if m.has_smooth_lobe() {
        if let Some(ls) = scene.sample_light(v.p, v.ng, [l0, l1, l2, l3]) {
            let geometric_side = ls.wi.dot(v.ng);
            let shading_side = ls.wi.dot(v.ns);
            if geometric_side * shading_side > 0.0 {
                let (f, pdf_b) = m.eval(v.wo, ls.wi, v.ns);
                if !f.is_black() {
                    let c = if ls.pdf > 0.0 {
                        ls.value * (mis(ls.pdf, pdf_b) / ls.pdf)
                    } else {
                        ls.value
                    };
                    st.l += st.beta.times(f).times(c);
                }
            }
        }
    }
    let b = m.sample(v.wo, v.ns, v.front, (b0, b1, b2))?;
    follow(v, b, m.albedo(), st, s, rr)
}

/// Takes the sampled direction `b` from vertex `v` (of a material with scalar albedo
/// `albedo`): updates the throughput, counts the bounce, plays Russian roulette.
fn follow(
    v: &Vertex,
    b: crate::material::BsdfSample,
    albedo: f32,
    st: &mut PathState,
    s: &Settings,
    rr: f32,
) -> Option<Ray> {
    if b.wi.dot(v.ng) * b.wi.dot(v.ns) <= 0.0 && !b.straight {
        return None;
    }
    st.beta = st.beta.times(b.weight);
    if !st.beta.is_finite() || st.beta.is_black() {
        return None;
    }
    if b.straight {
        st.panes += 1;
        if st.panes > 32 {
            return None;
        }
    } else {
        if st.want_features && st.first.is_none() {
            // Reflected off a pane first: the pane is what the pixel shows.
            st.first = Some(Features {
                albedo: V3::ZERO,
                normal: v.ns,
                depth: st.travelled,
            });
        }
        st.prev_p = v.p;
        st.prev_pdf = b.pdf;
        st.prev_delta = b.delta;
        st.bounces += 1;
        st.beta_scalar *= albedo.min(1.0);
        if !survives(st, s, rr) {
            return None;
        }
    }
    Some(Ray::new(offset_origin(v.p, v.ng, b.wi), b.wi))
}

/// Radiance's `-av` at a vertex where the bounce limit ends the path.
fn add_ambient_value(v: &Vertex, st: &mut PathState, s: &Settings) {
    if !s.ambient_value.is_black() && !v.material.is_pane() {
        let rho = v.material.rd + v.material.td;
        st.l += st.beta.times(rho).times(s.ambient_value);
    }
}

/// Russian roulette after a scattering event: `false` ends the path; survivors are
/// reweighted. The survival probability follows the scalar albedos along the path, not
/// the colour, so that all spaces and bands take the same decisions.
fn survives(st: &mut PathState, s: &Settings, rr: f32) -> bool {
    if st.bounces > s.roulette_from {
        let q = st.beta_scalar.clamp(0.05, 0.95);
        if rr >= q {
            return false;
        }
        st.beta = st.beta / q;
        st.beta_scalar /= q;
    }
    true
}

/// A scattering event at `p` in the medium for light travelling along `d`: the
/// albedo's share survives, light is sampled (attenuated on the way, weighed by the
/// phase function, MIS against phase sampling), and the next direction is drawn from
/// the phase function (`None` ends the path).
fn scatter_in_medium(
    scene: &Scene,
    m: &Medium,
    p: V3,
    d: V3,
    st: &mut PathState,
    sampler: &mut Sampler,
    s: &Settings,
) -> Option<Ray> {
    if st.bounces >= s.max_bounces {
        return None;
    }
    let (l0, l1) = sampler.next2();
    let (l2, l3) = sampler.next2();
    let (b0, b1) = sampler.next2();
    let (_, rr) = sampler.next2();
    st.beta *= m.albedo;
    if st.beta.is_black() {
        return None;
    }
    if let Some(ls) = scene.sample_light(p, V3::ZERO, [l0, l1, l2, l3]) {
        let f = m.phase(d, ls.wi);
        let c = if ls.pdf > 0.0 {
            ls.value * (mis(ls.pdf, f) / ls.pdf)
        } else {
            ls.value
        };
        st.l += st.beta.times(c) * f;
    }
    let (wi, pdf) = m.sample_phase(d, b0, b1);
    st.prev_p = p;
    st.prev_pdf = pdf;
    st.prev_delta = false;
    st.bounces += 1;
    st.beta_scalar *= m.albedo;
    if !survives(st, s, rr) {
        return None;
    }
    Some(Ray::new(p, wi))
}

/// What a path needs to take its diffuse indirect light from an irradiance cache
/// ([`crate::ambient`]) at its first diffuse vertex (seen from the camera directly or
/// through panes, mirrors and glass).
pub struct CachedIndirect<'a> {
    pub cache: &'a AmbientCache,
    /// Each scene material without its diffuse reflection: the lobes that stay path
    /// traced at the cached vertex.
    pub rest: Vec<Material>,
    /// Lookups no record covered: such a sample is traced as without a cache (records
    /// are never made during rendering, so results do not depend on the order of the
    /// work).
    pub misses: AtomicU64,
    /// The seed of the run (records' seeds derive from it).
    pub seed: u32,
}

impl<'a> CachedIndirect<'a> {
    /// The context for `scene` and `cache`.
    pub fn new(scene: &Scene, cache: &'a AmbientCache, seed: u32) -> CachedIndirect<'a> {
        CachedIndirect {
            cache,
            rest: scene
                .materials
                .iter()
                .map(Material::without_diffuse_reflection)
                .collect(),
            misses: AtomicU64::new(0),
            seed,
        }
    }
}

/// Can the cache stand in for this material's diffuse reflection?
fn cacheable(m: &Material) -> bool {
    !m.rd.is_black() && !m.is_pane() && !matches!(m.interface, Interface::Dielectric { .. })
}

/// Radiance along a camera ray with diffuse indirect light from the cache at the first
/// diffuse vertex (paths beyond it are traced as by [`radiance_and_features`]).
pub fn radiance_cached(
    scene: &Scene,
    ray: Ray,
    sampler: &mut Sampler,
    s: &Settings,
    features: bool,
    cache: &CachedIndirect,
) -> (V3, Features) {
    let mut st = PathState::start(ray.o, features, Some(cache));
    continue_path(scene, ray, None, &mut st, sampler, s);
    (st.l, st.first.unwrap_or_default())
}

/// Irradiance (W/m²) at `p` facing `n` with the indirect part from the cache: one
/// light sample for the direct part (full weight: the cache holds none of it) plus the
/// cached indirect irradiance.
pub fn irradiance_cached(
    scene: &Scene,
    p: V3,
    n: V3,
    sampler: &mut Sampler,
    cache: &CachedIndirect,
    s: &Settings,
) -> V3 {
    let (l0, l1) = sampler.next2();
    let (l2, l3) = sampler.next2();
    let mut e = V3::ZERO;
    if let Some(ls) = scene.sample_light(p, n, [l0, l1, l2, l3]) {
        let cos = ls.wi.dot(n);
        if cos > 0.0 {
            e = if ls.pdf > 0.0 {
                ls.value * (cos / ls.pdf)
            } else {
                ls.value * cos
            };
        }
    }
    match cache.cache.lookup(p, n) {
        Some(indirect) => e + indirect,
        None => {
            // No record here: this sample is path traced whole, as without a cache.
            cache.misses.fetch_add(1, Ordering::Relaxed);
            irradiance(scene, p, n, sampler, s)
        }
    }
}

/// One hemisphere sample of a record: the radiance arriving at `p` from direction `d`
/// without the light that came straight from an emitter or the sky (light sampling
/// at the cached vertex counts that), and the distance to the first surface.
pub fn indirect_sample(
    scene: &Scene,
    p: V3,
    ng: V3,
    d: V3,
    sampler: &mut Sampler,
    s: &Settings,
) -> HemisphereSample {
    let ray = Ray::new(offset_origin(p, ng, d), d);
    let hit = scene.intersect(&ray, f32::INFINITY);
    let distance = hit.map_or(f32::INFINITY, |h| h.t);
    let mut st = PathState::start(p, false, None);
    st.bounces = 1;
    // A zero density with a non-delta event gives light found by this ray the MIS
    // weight 0: it is direct light, already sampled.
    st.prev_delta = false;
    continue_path(scene, ray, Some(hit), &mut st, sampler, s);
    HemisphereSample {
        radiance: st.l,
        distance,
    }
}

/// The cached vertex: light sampling for all lobes (the diffuse lobe's share at full
/// weight, since no path will find that light by BSDF sampling), the cached indirect
/// irradiance through the diffuse reflectance, and a sample of the remaining lobes.
#[allow(clippy::too_many_arguments)]
fn scatter_cached(
    scene: &Scene,
    v: &Vertex,
    material: u32,
    e: V3,
    st: &mut PathState,
    sampler: &mut Sampler,
    s: &Settings,
    c: &CachedIndirect,
) -> Option<Ray> {
    let m = v.material;
    if st.bounces >= s.max_bounces {
        add_ambient_value(v, st, s);
        return None;
    }
    let rest = &c.rest[material as usize];
    let (l0, l1) = sampler.next2();
    let (l2, l3) = sampler.next2();
    let (b0, b1) = sampler.next2();
    let (b2, rr) = sampler.next2();
    if let Some(ls) = scene.sample_light(v.p, v.ng, [l0, l1, l2, l3]) {
        let ci = ls.wi.dot(v.ns);
        if ls.wi.dot(v.ng) * ci > 0.0 {
            let (f, _) = m.eval(v.wo, ls.wi, v.ns);
            let fd = if ci > 0.0 {
                m.rd * (ci / std::f32::consts::PI)
            } else {
                V3::ZERO
            };
            let fr = (f - fd).max(V3::ZERO);
            let c = if ls.pdf > 0.0 {
                let (_, pdf_r) = rest.eval(v.wo, ls.wi, v.ns);
                (fd + fr * mis(ls.pdf, pdf_r)) * (1.0 / ls.pdf)
            } else {
                f
            };
            st.l += st.beta.times(c).times(ls.value);
        }
    }
    st.l += st.beta.times(m.rd).times(e) * (1.0 / std::f32::consts::PI);
    if rest.albedo() <= 0.0 {
        return None;
    }
    let b = rest.sample(v.wo, v.ns, v.front, (b0, b1, b2))?;
    follow(v, b, rest.albedo(), st, s, rr)
}
