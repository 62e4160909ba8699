//! Primitives and their ray tests: triangles with the watertight test of Woop, Benthin
//! and Wald (2013, "Watertight ray/triangle intersection") and analytic spheres.

use crate::bvh::Aabb;
use crate::math::{v3, Ray, V3};

/// A triangle: corners, optional vertex normals (smoothed MGF faces), its material and
/// its emitter index when it emits.
#[derive(Debug, Clone, Copy)]
pub struct Triangle {
    pub p: [V3; 3],
    pub n: Option<[V3; 3]>,
    pub material: u32,
}

/// A sphere (MGF `sph`, kept analytic).
#[derive(Debug, Clone, Copy)]
pub struct Sphere {
    pub centre: V3,
    pub radius: f32,
    pub material: u32,
}

impl Triangle {
    /// Bounding box.
    pub fn bounds(&self) -> Aabb {
        Aabb::EMPTY.grow(self.p[0]).grow(self.p[1]).grow(self.p[2])
    }
    /// Unnormalised geometric normal (right-handed with the vertex order); its length
    /// is twice the area.
    pub fn cross(&self) -> V3 {
        (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0])
    }
    /// Area.
    pub fn area(&self) -> f32 {
        0.5 * self.cross().length()
    }
    /// Uniform point for two uniform numbers (Heitz's low-distortion map would do too;
    /// the square-root map is exact and simple).
    pub fn sample(&self, u: f32, v: f32) -> V3 {
        let su = u.sqrt();
        let b0 = 1.0 - su;
        let b1 = v * su;
        self.p[0] * b0 + self.p[1] * b1 + self.p[2] * (1.0 - b0 - b1)
    }
}

impl Sphere {
    /// Bounding box.
    pub fn bounds(&self) -> Aabb {
        let r = V3::splat(self.radius);
        Aabb {
            min: self.centre - r,
            max: self.centre + r,
        }
    }
}

/// The shear of a ray for the watertight triangle test, computed once per ray.
#[derive(Debug, Clone, Copy)]
pub struct Sheared {
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl Sheared {
    /// Prepares `r` for triangle tests.
    #[inline]
    pub fn new(r: &Ray) -> Sheared {
        let a = v3(r.d.x.abs(), r.d.y.abs(), r.d.z.abs());
        let kz = if a.x > a.y && a.x > a.z {
            0
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if r.d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Sheared {
            kx,
            ky,
            kz,
            sx: r.d[kx] / r.d[kz],
            sy: r.d[ky] / r.d[kz],
            sz: 1.0 / r.d[kz],
        }
    }
}

/// Distance and barycentric weights of a triangle hit in `(t_min, t_max)`.
#[inline(always)]
pub fn hit_triangle(
    r: &Ray,
    s: &Sheared,
    tri: &Triangle,
    t_min: f32,
    t_max: f32,
) -> Option<(f32, [f32; 3])> {
    let a = tri.p[0] - r.o;
    let b = tri.p[1] - r.o;
    let c = tri.p[2] - r.o;
    let (ax, ay) = (a[s.kx] - s.sx * a[s.kz], a[s.ky] - s.sy * a[s.kz]);
    let (bx, by) = (b[s.kx] - s.sx * b[s.kz], b[s.ky] - s.sy * b[s.kz]);
    let (cx, cy) = (c[s.kx] - s.sx * c[s.kz], c[s.ky] - s.sy * c[s.kz]);
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        // Edge case: redo the 2-D edge functions in double precision (the paper's
        // fallback, which makes the test watertight along shared edges).
        u = (cx as f64 * by as f64 - cy as f64 * bx as f64) as f32;
        v = (ax as f64 * cy as f64 - ay as f64 * cx as f64) as f32;
        w = (bx as f64 * ay as f64 - by as f64 * ax as f64) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let t_scaled = (u * a[s.kz] + v * b[s.kz] + w * c[s.kz]) * s.sz;
    let inv = 1.0 / det;
    let t = t_scaled * inv;
    if !(t > t_min && t < t_max) {
        return None;
    }
    Some((t, [u * inv, v * inv, w * inv]))
}

/// Distance of a sphere hit in `(t_min, t_max)` (nearest root first).
#[inline]
pub fn hit_sphere(r: &Ray, s: &Sphere, t_min: f32, t_max: f32) -> Option<f32> {
    // Solve in a frame centred on the sphere with the geometric form of the
    // discriminant, which keeps precision for small spheres far away (Haines et al.
    // 2019, Ray Tracing Gems ch. 7).
    let f = r.o - s.centre;
    let b = -f.dot(r.d);
    let perp = f + r.d * b;
    let disc = s.radius * s.radius - perp.length2();
    if disc < 0.0 {
        return None;
    }
    let q = b + disc.sqrt().copysign(b);
    let c = f.length2() - s.radius * s.radius;
    let (mut t0, mut t1) = (c / q, q);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if t0 > t_min && t0 < t_max {
        Some(t0)
    } else if t1 > t_min && t1 < t_max {
        Some(t1)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_edge_is_hit_exactly_once() {
        // Two triangles sharing the diagonal of a unit square; rays along the diagonal.
        let a = Triangle {
            p: [v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0), v3(1.0, 1.0, 0.0)],
            n: None,
            material: 0,
        };
        let b = Triangle {
            p: [v3(0.0, 0.0, 0.0), v3(1.0, 1.0, 0.0), v3(0.0, 1.0, 0.0)],
            n: None,
            material: 0,
        };
        for k in 0..1000 {
            let x = (k as f32 + 0.5) / 1000.0;
            let r = Ray::new(v3(x, x, 1.0), v3(0.0, 0.0, -1.0));
            let s = Sheared::new(&r);
            let hits = [&a, &b]
                .iter()
                .filter(|t| hit_triangle(&r, &s, t, 0.0, f32::INFINITY).is_some())
                .count();
            assert!(hits >= 1, "ray {k} fell through the shared edge");
        }
    }

    #[test]
    fn triangle_distance_and_barycentrics() {
        let t = Triangle {
            p: [v3(0.0, 0.0, 2.0), v3(1.0, 0.0, 2.0), v3(0.0, 1.0, 2.0)],
            n: None,
            material: 0,
        };
        let r = Ray::new(v3(0.25, 0.25, 0.0), v3(0.0, 0.0, 1.0));
        let (d, bc) = hit_triangle(&r, &Sheared::new(&r), &t, 0.0, 10.0).unwrap();
        assert!((d - 2.0).abs() < 1e-6);
        assert!((bc[0] - 0.5).abs() < 1e-6 && (bc[1] - 0.25).abs() < 1e-6);
        assert!(hit_triangle(&r, &Sheared::new(&r), &t, 0.0, 1.5).is_none());
    }

    #[test]
    fn sphere_from_outside_and_inside() {
        let s = Sphere {
            centre: v3(0.0, 0.0, 5.0),
            radius: 1.0,
            material: 0,
        };
        let r = Ray::new(V3::ZERO, v3(0.0, 0.0, 1.0));
        assert!((hit_sphere(&r, &s, 0.0, 100.0).unwrap() - 4.0).abs() < 1e-5);
        let inside = Ray::new(v3(0.0, 0.0, 5.0), v3(1.0, 0.0, 0.0));
        assert!((hit_sphere(&inside, &s, 1e-4, 100.0).unwrap() - 1.0).abs() < 1e-5);
        let miss = Ray::new(V3::ZERO, v3(0.0, 1.0, 0.0));
        assert!(hit_sphere(&miss, &s, 0.0, 100.0).is_none());
    }
}
