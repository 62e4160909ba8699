//! A scene ready for rendering: primitives in a BVH, materials, emitters, luminaires and
//! the environment, with ray queries and light sampling for next-event estimation.

use crate::bvh::{Aabb, Bvh};
use crate::emitter_shape::{EmitterPoint, EmitterShape};
use crate::geometry::{hit_triangle, Sheared, Sphere, Triangle};
use crate::instance::{Instance, Prototype};
use crate::light::{sample_cone, Emitter, Environment, Luminaire, PowerTable, Profile, Shape};
use crate::material::Material;
use crate::math::{offset_origin, Ray, V3};
use crate::quadric::{Cone, Ring};
use crate::surface::Surface;

/// Which primitive a hit is on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prim {
    Triangle(u32),
    Sphere(u32),
    /// An analytic cone or cylinder side.
    Cone(u32),
    /// An analytic ring (annulus or disc).
    Ring(u32),
    /// A triangle of an instanced prototype (instances never emit).
    Instanced {
        instance: u32,
        triangle: u32,
    },
}

/// A ray–surface intersection.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub t: f32,
    pub p: V3,
    /// Geometric unit normal as the primitive defines it (front side).
    pub ng: V3,
    /// Shading unit normal on the same side as `ng`.
    pub ns: V3,
    pub material: u32,
    pub prim: Prim,
    /// The ray arrived on the front side.
    pub front: bool,
}

/// Counts gathered while building, for reports and warnings.
#[derive(Debug, Clone, Default)]
pub struct SceneStats {
    pub faces: u64,
    pub triangles: u64,
    pub degenerate_faces: u64,
    pub spheres: u64,
    /// Analytic cones and cylinders.
    pub cones: u64,
    /// Analytic rings.
    pub rings: u64,
    /// Placements of instanced includes, and the triangles they stand for.
    pub instances: u64,
    pub instanced_triangles: u64,
    pub emitters: u64,
    pub luminaires: u64,
    pub warnings: Vec<String>,
}

/// A light sample towards a shading point.
#[derive(Debug, Clone, Copy)]
pub struct LightSample {
    pub wi: V3,
    pub dist: f32,
    /// Incident radiance (or intensity / distance² for point sources).
    pub value: V3,
    /// Solid-angle density including the choice of light (0 for point sources and
    /// anything else only light sampling can find).
    pub pdf: f32,
}

/// Probabilities of the four light-sampling strategies.
#[derive(Debug, Clone, Copy, Default)]
struct Strategy {
    emitters: f32,
    points: f32,
    sky: f32,
    sun: f32,
}

/// The renderable scene.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    pub triangles: Vec<Triangle>,
    pub spheres: Vec<Sphere>,
    /// Cones and cylinders that are not panes (panes are faces).
    pub cones: Vec<Cone>,
    /// Rings that are not panes (panes are faces).
    pub rings: Vec<Ring>,
    /// Instanced geometry: prototypes and their placements (MGF includes).
    pub prototypes: Vec<Prototype>,
    pub instances: Vec<Instance>,
    pub materials: Vec<Material>,
    pub emitters: Vec<Emitter>,
    pub luminaires: Vec<Luminaire>,
    pub environment: Option<Environment>,
    /// A uniform participating medium filling the scene, if any.
    pub medium: Option<crate::medium::Medium>,
    pub stats: SceneStats,
    /// Rendering space, dominant illuminant and output conversion.
    pub colour: Option<crate::colour::ColourSetup>,
    tri_emitter: Vec<u32>,
    sphere_emitter: Vec<u32>,
    cone_emitter: Vec<u32>,
    ring_emitter: Vec<u32>,
    points: Vec<usize>,
    emitter_table: PowerTable,
    point_table: PowerTable,
    portals: Vec<u32>,
    portal_table: PowerTable,
    portal_area: f32,
    strategy: Strategy,
    bvh: Bvh,
    bounds: Option<Aabb>,
}

const NONE: u32 = u32::MAX;
/// Thin panes a shadow ray may cross before it counts as blocked.
const MAX_PANES: usize = 16;
/// Shadow rays stop this fraction short of their target, so that the target's own
/// surface is not taken for a blocker.
const SHADOW_MARGIN: f32 = 1e-4;
/// Light-sample distances from here on are directions (sky, sun), not points.
const DISTANT: f32 = 1e29;

impl Scene {
    /// Builds the acceleration structure and the light tables; call after adding
    /// primitives, emitters, luminaires and the environment.
    pub fn finish(&mut self) {
        {
            use rayon::prelude::*;
            self.prototypes.par_iter_mut().for_each(Prototype::build);
        }
        let mut bounds: Vec<Aabb> = self.triangles.iter().map(Triangle::bounds).collect();
        bounds.extend(self.spheres.iter().map(Surface::bounds));
        bounds.extend(self.cones.iter().map(Surface::bounds));
        bounds.extend(self.rings.iter().map(Surface::bounds));
        bounds.extend(self.instances.iter().map(|i| {
            i.bounds(&self.prototypes[i.prototype as usize])
                .unwrap_or(Aabb::EMPTY)
        }));
        self.bounds = bounds.iter().copied().reduce(Aabb::union);
        self.bvh = Bvh::build(&bounds);
        // Store triangles in leaf order, so that a leaf's triangles share cache lines.
        let n_tri = self.triangles.len();
        let mut new_of_old = vec![0u32; n_tri];
        let mut in_order = Vec::with_capacity(n_tri);
        for id in self.bvh.order.iter_mut() {
            if (*id as usize) < n_tri {
                new_of_old[*id as usize] = in_order.len() as u32;
                in_order.push(self.triangles[*id as usize]);
                *id = new_of_old[*id as usize];
            }
        }
        self.triangles = in_order;
        for e in &mut self.emitters {
            if let Shape::Triangle(i) = &mut e.shape {
                *i = new_of_old[*i as usize];
            }
        }
        self.tri_emitter = vec![NONE; self.triangles.len()];
        self.sphere_emitter = vec![NONE; self.spheres.len()];
        self.cone_emitter = vec![NONE; self.cones.len()];
        self.ring_emitter = vec![NONE; self.rings.len()];
        for (k, e) in self.emitters.iter().enumerate() {
            let (table, i) = match e.shape {
                Shape::Triangle(i) => (&mut self.tri_emitter, i),
                Shape::Sphere(i) => (&mut self.sphere_emitter, i),
                Shape::Cone(i) => (&mut self.cone_emitter, i),
                Shape::Ring(i) => (&mut self.ring_emitter, i),
            };
            table[i as usize] = k as u32;
        }
        let powers: Vec<f32> = self.emitters.iter().map(|e| e.power).collect();
        self.emitter_table = PowerTable::new(&powers);
        self.points = (0..self.luminaires.len())
            .filter(|&k| self.luminaires[k].area <= 0.0)
            .collect();
        let pp: Vec<f32> = self
            .points
            .iter()
            .map(|&k| self.luminaires[k].power)
            .collect();
        self.point_table = PowerTable::new(&pp);
        self.portals = (0..self.triangles.len() as u32)
            .filter(|&i| self.materials[self.triangles[i as usize].material as usize].is_pane())
            .collect();
        let areas: Vec<f32> = self
            .portals
            .iter()
            .map(|&i| self.triangles[i as usize].area())
            .collect();
        self.portal_area = areas.iter().sum();
        self.portal_table = PowerTable::new(&areas);
        let mut s = Strategy {
            emitters: if self.emitters.is_empty() { 0.0 } else { 1.0 },
            points: if self.points.is_empty() { 0.0 } else { 1.0 },
            sky: if self.environment.is_some() { 1.0 } else { 0.0 },
            sun: if self.environment.as_ref().is_some_and(|e| e.sun.is_some()) {
                1.0
            } else {
                0.0
            },
        };
        let total = s.emitters + s.points + s.sky + s.sun;
        if total > 0.0 {
            s.emitters /= total;
            s.points /= total;
            s.sky /= total;
            s.sun /= total;
        }
        self.strategy = s;
    }

    /// Does anything emit light?
    pub fn has_lights(&self) -> bool {
        !self.emitters.is_empty() || !self.luminaires.is_empty() || self.environment.is_some()
    }

    /// Bounds of all geometry.
    pub fn bounds(&self) -> Option<Aabb> {
        self.bounds
    }

    /// Nearest hit along `ray` before `t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let sheared = Sheared::new(ray);
        let n_tri = self.triangles.len() as u32;
        let n_sph = n_tri + self.spheres.len() as u32;
        let n_cone = n_sph + self.cones.len() as u32;
        let n_prim = n_cone + self.rings.len() as u32;
        let mut best: Option<(f32, Prim, [f32; 3])> = None;
        self.bvh.traverse(ray, t_max, |id, tm| {
            if id < n_tri {
                if let Some((t, bc)) =
                    hit_triangle(ray, &sheared, &self.triangles[id as usize], 0.0, tm)
                {
                    best = Some((t, Prim::Triangle(id), bc));
                    return Some(t);
                }
            } else if id < n_prim {
                if let Some((t, prim)) = self.hit_curved(ray, id - n_tri, tm) {
                    best = Some((t, prim, [0.0; 3]));
                    return Some(t);
                }
            } else {
                let k = id - n_prim;
                let inst = &self.instances[k as usize];
                let proto = &self.prototypes[inst.prototype as usize];
                if let Some((t, tri, bc)) = proto.intersect(&inst.object_ray(ray), tm) {
                    let prim = Prim::Instanced {
                        instance: k,
                        triangle: tri,
                    };
                    best = Some((t, prim, bc));
                    return Some(t);
                }
            }
            Some(tm)
        });
        let (t, prim, bc) = best?;
        let p = ray.at(t);
        let shading = |tri: &Triangle, ng: V3, to_world: &dyn Fn(V3) -> V3| match tri.n {
            Some(n) => {
                let s = to_world(n[0] * bc[0] + n[1] * bc[1] + n[2] * bc[2]).normalized();
                if s.dot(ng) < 0.0 {
                    -s
                } else {
                    s
                }
            }
            None => ng,
        };
        let exact = |s: &dyn Surface, p: V3| {
            let n = s.normal_at(p);
            (n, n, s.material())
        };
        let (ng, ns, material) = match prim {
            Prim::Triangle(id) => {
                let tri = &self.triangles[id as usize];
                let ng = tri.cross().normalized();
                (ng, shading(tri, ng, &|v| v), tri.material)
            }
            Prim::Sphere(id) => exact(&self.spheres[id as usize], p),
            Prim::Cone(id) => exact(&self.cones[id as usize], p),
            Prim::Ring(id) => exact(&self.rings[id as usize], p),
            Prim::Instanced { instance, triangle } => {
                let inst = &self.instances[instance as usize];
                let tri = &self.prototypes[inst.prototype as usize].triangles[triangle as usize];
                let ng = inst.world_normal(tri.cross());
                let ng = if inst.mirrored { -ng } else { ng };
                let ns = shading(tri, ng, &|v| inst.world_normal(v));
                (ng, ns, tri.material)
            }
        };
        Some(Hit {
            t,
            p,
            ng,
            ns,
            material,
            prim,
            front: ray.d.dot(ng) < 0.0,
        })
    }

    /// The nearest hit before `t_max` of analytic primitive `k` counted from the first
    /// sphere (spheres, then cones, then rings).
    #[inline]
    fn hit_curved(&self, ray: &Ray, k: u32, t_max: f32) -> Option<(f32, Prim)> {
        let (n_sph, n_cone) = (self.spheres.len() as u32, self.cones.len() as u32);
        if k < n_sph {
            self.spheres[k as usize]
                .hit(ray, 0.0, t_max)
                .map(|t| (t, Prim::Sphere(k)))
        } else if k < n_sph + n_cone {
            let i = k - n_sph;
            self.cones[i as usize]
                .hit(ray, 0.0, t_max)
                .map(|t| (t, Prim::Cone(i)))
        } else {
            let i = k - n_sph - n_cone;
            self.rings[i as usize]
                .hit(ray, 0.0, t_max)
                .map(|t| (t, Prim::Ring(i)))
        }
    }

    /// Transmittance from `p` (on a surface with normal `n`, or zero in a medium) along
    /// unit `d` over `dist`: zero when blocked, the product of thin panes'
    /// transmittances otherwise, times the medium's `e^(−σt dist)`.
    /// Any opaque hit ends the search (no nearest-hit ordering is needed).
    ///
    /// The shadow ray leaves from `p` lifted off its surface and aims at the target
    /// point `p + d·dist` itself: keeping `d` from the lifted origin would pass beside
    /// the target and could meet the target's own surface short of it wherever `d` is
    /// oblique to `n` (the direct light of an emitter vanished for points near its
    /// plane). Infinite distances (sky, sun) keep `d`.
    pub fn transmittance(&self, p: V3, n: V3, d: V3, dist: f32) -> V3 {
        let o = offset_origin(p, n, d);
        let (d, t_max) = if dist < DISTANT {
            let w = p + d * dist - o;
            let len = w.length();
            if len <= 0.0 {
                return V3::ONE;
            }
            (w / len, len * (1.0 - SHADOW_MARGIN))
        } else {
            (d, dist)
        };
        if t_max <= 0.0 {
            return V3::ONE;
        }
        let ray = Ray::new(o, d);
        let sheared = Sheared::new(&ray);
        let n_tri = self.triangles.len() as u32;
        let n_sph = n_tri + self.spheres.len() as u32;
        let n_prim = n_sph + self.cones.len() as u32 + self.rings.len() as u32;
        let mut through = V3::ONE;
        let mut panes = 0;
        self.bvh.traverse(&ray, t_max, |id, tm| {
            let (material, normal) = if id < n_tri {
                let tri = &self.triangles[id as usize];
                if hit_triangle(&ray, &sheared, tri, 0.0, tm).is_none() {
                    return Some(tm);
                }
                (tri.material, tri.cross().normalized())
            } else if id >= n_prim {
                // Instanced geometry holds no panes (the loader flattens includes that
                // do): any hit blocks.
                let inst = &self.instances[(id - n_prim) as usize];
                let proto = &self.prototypes[inst.prototype as usize];
                if proto.occluded(&inst.object_ray(&ray), tm) {
                    through = V3::ZERO;
                    return None;
                }
                return Some(tm);
            } else if id >= n_sph {
                // Cones and rings hold no panes (the loader makes faces of those): any
                // hit blocks.
                if self.hit_curved(&ray, id - n_tri, tm).is_some() {
                    through = V3::ZERO;
                    return None;
                }
                return Some(tm);
            } else {
                let s = &self.spheres[(id - n_tri) as usize];
                match s.hit(&ray, 0.0, tm) {
                    None => return Some(tm),
                    Some(t) => (s.material, s.normal_at(ray.at(t))),
                }
            };
            match self.materials[material as usize].pass_through(d.dot(normal).abs()) {
                Some(ts) if panes < MAX_PANES => {
                    panes += 1;
                    through = through.times(ts);
                    if through.is_black() {
                        None
                    } else {
                        Some(tm)
                    }
                }
                _ => {
                    through = V3::ZERO;
                    None
                }
            }
        });
        match &self.medium {
            Some(m) if !through.is_black() => through * m.transmittance(dist),
            _ => through,
        }
    }

    /// Emitted radiance leaving a hit back along `-d` (the ray direction `d`).
    pub fn emitted(&self, h: &Hit, d: V3) -> V3 {
        match self.emitter_of(h.prim) {
            Some(e) => self.emitter_radiance(e, h.ng, d),
            None => V3::ZERO,
        }
    }

    /// The emitter a primitive is, if it emits.
    fn emitter_of(&self, prim: Prim) -> Option<usize> {
        let e = match prim {
            Prim::Triangle(i) => self.tri_emitter.get(i as usize),
            Prim::Sphere(i) => self.sphere_emitter.get(i as usize),
            Prim::Cone(i) => self.cone_emitter.get(i as usize),
            Prim::Ring(i) => self.ring_emitter.get(i as usize),
            Prim::Instanced { .. } => None,
        };
        e.copied().filter(|&e| e != NONE).map(|e| e as usize)
    }

    /// The emitter's surface, for sampling and densities.
    fn emitter_shape(&self, shape: Shape) -> &dyn EmitterShape {
        match shape {
            Shape::Triangle(i) => &self.triangles[i as usize],
            Shape::Sphere(i) => &self.spheres[i as usize],
            Shape::Cone(i) => &self.cones[i as usize],
            Shape::Ring(i) => &self.rings[i as usize],
        }
    }

    fn emitter_radiance(&self, e: usize, n_out: V3, d: V3) -> V3 {
        let cos = -d.dot(n_out);
        if cos <= 0.0 {
            return V3::ZERO;
        }
        match &self.emitters[e].profile {
            Profile::Uniform(l) => *l,
            Profile::Goniometric(k) => {
                let lum = &self.luminaires[*k];
                let c = -d.dot(lum.down());
                if c <= 1e-4 || lum.area <= 0.0 {
                    return V3::ZERO;
                }
                lum.intensity(-d) / (lum.area * c)
            }
        }
    }

    /// Density (solid angle, with the light choice) with which light sampling from
    /// `from` would have found the emitter point `h`, for MIS.
    pub fn emitter_pdf(&self, from: V3, h: &Hit) -> f32 {
        let Some(e) = self.emitter_of(h.prim) else {
            return 0.0;
        };
        let pdf_area = self
            .emitter_shape(self.emitters[e].shape)
            .pdf_area(from, h.p, h.ng);
        let w = h.p - from;
        let d2 = w.length2();
        let cos = (h.ng.dot(w) / d2.sqrt()).abs().max(1e-6);
        self.strategy.emitters * self.emitter_table.prob(e) * pdf_area * d2 / cos
    }

    /// Radiance of the environment along `d` split into sky and sun, each with the
    /// density light sampling gives that direction from `from`.
    pub fn environment(&self, from: V3, d: V3) -> (V3, f32, V3, f32) {
        let Some(env) = &self.environment else {
            return (V3::ZERO, 0.0, V3::ZERO, 0.0);
        };
        let sky = env.sky_radiance(d);
        let sky_pdf = self.strategy.sky * self.sky_pdf(env, from, d);
        let (sun, sun_pdf) = match env.sun {
            Some(s) if d.dot(s.dir) >= s.cos_max => {
                (s.radiance, self.strategy.sun / s.solid_angle())
            }
            _ => (V3::ZERO, 0.0),
        };
        (sky, sky_pdf, sun, sun_pdf)
    }

    fn sky_pdf(&self, env: &Environment, from: V3, d: V3) -> f32 {
        let table = env.sky_pdf(d);
        if self.portals.is_empty() {
            return table;
        }
        0.5 * table + 0.5 * self.portal_pdf(from, d)
    }

    /// Density of choosing `d` by sampling a point on the portal panes uniformly.
    fn portal_pdf(&self, from: V3, d: V3) -> f32 {
        let ray = Ray::new(from, d);
        let s = Sheared::new(&ray);
        let mut pdf = 0.0;
        for &i in &self.portals {
            let t = &self.triangles[i as usize];
            if let Some((dist, _)) = hit_triangle(&ray, &s, t, 1e-5, f32::INFINITY) {
                let cos = t.cross().normalized().dot(d).abs().max(1e-6);
                pdf += dist * dist / (cos * self.portal_area);
            }
        }
        pdf
    }

    /// One light sample for a shading point `p` with geometric normal `ng` from four
    /// uniform numbers; visibility is tested (thin panes tint it).
    pub fn sample_light(&self, p: V3, ng: V3, u: [f32; 4]) -> Option<LightSample> {
        let s = self.strategy;
        let pick = u[0];
        let (e_end, p_end, s_end) = (
            s.emitters,
            s.emitters + s.points,
            s.emitters + s.points + s.sky,
        );
        let mut sample = if pick < e_end {
            self.sample_emitter(p, [pick / s.emitters, u[1], u[2]])?
        } else if pick < p_end {
            self.sample_point(p, (pick - e_end) / s.points)?
        } else if pick < s_end {
            self.sample_sky(p, [(pick - p_end) / s.sky, u[1], u[2], u[3]])?
        } else {
            let env = self.environment.as_ref()?;
            let sun = env.sun?;
            let wi = sample_cone(sun.dir, sun.cos_max, u[1], u[2]);
            // The sun's density, and the sky's for the same direction (MIS needs the
            // whole light-sampling density of the direction).
            LightSample {
                wi,
                dist: f32::INFINITY,
                value: sun.radiance + env.sky_radiance(wi),
                pdf: s.sun / sun.solid_angle() + s.sky * self.sky_pdf(env, p, wi),
            }
        };
        let dist = if sample.dist.is_finite() {
            sample.dist
        } else {
            1e30
        };
        let tr = self.transmittance(p, ng, sample.wi, dist);
        if tr.is_black() {
            return None;
        }
        sample.value = sample.value.times(tr);
        Some(sample)
    }

    fn sample_emitter(&self, p: V3, u: [f32; 3]) -> Option<LightSample> {
        let (e, prob) = self.emitter_table.pick(u[0])?;
        let em = &self.emitters[e];
        let q: EmitterPoint = self.emitter_shape(em.shape).sample_point(p, u[1], u[2])?;
        let w = q.p - p;
        let d2 = w.length2();
        if d2 <= 0.0 {
            return None;
        }
        let dist = d2.sqrt();
        let wi = w / dist;
        let value = self.emitter_radiance(e, q.n, wi);
        if value.is_black() {
            return None;
        }
        let cos = q.n.dot(-wi).abs().max(1e-6);
        Some(LightSample {
            wi,
            dist,
            value,
            pdf: self.strategy.emitters * prob * q.pdf_area * d2 / cos,
        })
    }

    fn sample_point(&self, p: V3, u: f32) -> Option<LightSample> {
        let (k, prob) = self.point_table.pick(u)?;
        let lum = &self.luminaires[self.points[k]];
        let w = lum.position - p;
        let d2 = w.length2();
        if d2 <= 0.0 {
            return None;
        }
        let dist = d2.sqrt();
        let wi = w / dist;
        let value = lum.intensity(-wi) / (d2 * self.strategy.points * prob);
        Some(LightSample {
            wi,
            dist,
            value,
            pdf: 0.0,
        })
    }

    fn sample_sky(&self, p: V3, u: [f32; 4]) -> Option<LightSample> {
        let env = self.environment.as_ref()?;
        let wi = if !self.portals.is_empty() && u[0] < 0.5 {
            let (k, _) = self.portal_table.pick(u[3])?;
            let q = self.triangles[self.portals[k] as usize].sample(u[1], u[2]);
            (q - p).normalized()
        } else {
            env.sample_sky(u[1], u[2]).0
        };
        let mut value = env.sky_radiance(wi);
        let mut pdf = self.strategy.sky * self.sky_pdf(env, p, wi);
        if let Some(sun) = env.sun {
            if wi.dot(sun.dir) >= sun.cos_max {
                value += sun.radiance;
                pdf += self.strategy.sun / sun.solid_angle();
            }
        }
        if pdf <= 0.0 {
            return None;
        }
        Some(LightSample {
            wi,
            dist: f32::INFINITY,
            value,
            pdf,
        })
    }
}

impl Scene {
    /// Makes a latitude-longitude radiance map the environment (seen in the background,
    /// sampled for light in proportion to its luminance and through the windows). The
    /// map's texels must already be in the rendering space ([`Scene::output_to_render`]).
    /// With `extract_sun`, a compact bright region becomes a sun disc
    /// ([`crate::envmap::EnvMap::extract_sun`]), returned for reporting.
    pub fn set_environment_map(
        &mut self,
        mut map: crate::envmap::EnvMap,
        extract_sun: bool,
    ) -> Option<crate::envmap::ExtractedSun> {
        let colour = self.colour.clone();
        let luminance = move |c: V3| match &colour {
            Some(s) => s.luminance([c.x, c.y, c.z]).max(0.0),
            None => c.average().max(0.0),
        };
        let sun = if extract_sun {
            map.extract_sun(&luminance)
        } else {
            None
        };
        self.environment = Some(Environment::from_map(
            map,
            sun,
            luminance,
            crate::coefficients::uniform_environment(),
        ));
        sun
    }

    /// The matrix taking linear sRGB (the output space) to the rendering space, for
    /// colours given in the output's terms, such as an environment map's.
    pub fn output_to_render(&self) -> [[f32; 3]; 3] {
        match &self.colour {
            Some(c) => c.output_to_render(),
            None => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        }
    }

    /// Adds a sky (and its sun) as the environment, in the scene's colours: both
    /// daylight components take the D65 spectrum.
    pub fn set_sky(&mut self, sky: crate::light::SkyModel) {
        let d65 = candela_color::illuminant::by_name("D65").expect("D65 is tabulated");
        let c = self
            .colour
            .as_ref()
            .map(|c| V3::from_f64(c.unit_luminance_rgb(&d65)))
            .unwrap_or(V3::ONE);
        self.environment = Some(Environment::new(sky, c, c));
    }
}
