//! Instancing of MGF includes: the triangles of an included file are stored once as a
//! prototype with its own BVH, and every `i file xf ...` (each array element included)
//! places it with an affine transform. Rays are carried into the prototype's frame
//! rather than the geometry into the world, so a file included a thousand times costs
//! the memory of one copy.

use crate::bvh::{Aabb, Bvh};
use crate::geometry::{hit_triangle, Sheared, Triangle};
use crate::math::{v3, Ray, V3};

/// An affine map p ↦ M p + t in `f32`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    /// Rows of the linear part.
    pub m: [[f32; 3]; 3],
    /// Translation.
    pub t: V3,
}

impl Affine {
    /// From a row-major linear part and a translation in `f64` (candela-scene's `Xform`).
    pub fn from_f64(m: [[f64; 3]; 3], t: [f64; 3]) -> Affine {
        Affine {
            m: m.map(|r| r.map(|v| v as f32)),
            t: V3::from_f64(t),
        }
    }

    /// The inverse map, computed in `f64`; `None` when the linear part is singular.
    pub fn inverse(&self) -> Option<Affine> {
        let m = self.m.map(|r| r.map(|v| v as f64));
        let det = determinant(&m);
        if det.abs() < 1e-300 || !det.is_finite() {
            return None;
        }
        let c = |r0: usize, c0: usize, r1: usize, c1: usize| {
            m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
        };
        // Adjugate over the determinant.
        let inv = [
            [
                c(1, 1, 2, 2) / det,
                -c(0, 1, 2, 2) / det,
                c(0, 1, 1, 2) / det,
            ],
            [
                -c(1, 0, 2, 2) / det,
                c(0, 0, 2, 2) / det,
                -c(0, 0, 1, 2) / det,
            ],
            [
                c(1, 0, 2, 1) / det,
                -c(0, 0, 2, 1) / det,
                c(0, 0, 1, 1) / det,
            ],
        ];
        let t = [self.t.x as f64, self.t.y as f64, self.t.z as f64];
        let it = [0, 1, 2].map(|i| -(inv[i][0] * t[0] + inv[i][1] * t[1] + inv[i][2] * t[2]));
        Some(Affine::from_f64(inv, it))
    }

    /// M v (a direction; no translation).
    #[inline]
    pub fn vector(&self, v: V3) -> V3 {
        let m = &self.m;
        v3(
            m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
            m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
        )
    }

    /// Mᵀ v: with M the world-to-object map, this carries an object-space normal to
    /// the world (the inverse transpose of the object-to-world map).
    #[inline]
    pub fn transpose_vector(&self, v: V3) -> V3 {
        let m = &self.m;
        v3(
            m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
            m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z,
        )
    }

    /// M p + t.
    #[inline]
    pub fn point(&self, p: V3) -> V3 {
        self.vector(p) + self.t
    }

    /// Does the map mirror (negative determinant)?
    pub fn mirrors(&self) -> bool {
        determinant(&self.m.map(|r| r.map(|v| v as f64))) < 0.0
    }
}

fn determinant(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Triangles stored once, in their own frame, with their BVH.
#[derive(Debug, Clone, Default)]
pub struct Prototype {
    /// Triangles in leaf order once built.
    pub triangles: Vec<Triangle>,
    bvh: Bvh,
    bounds: Option<Aabb>,
}

impl Prototype {
    /// A prototype of `triangles` (materials index the scene's list); call
    /// [`Prototype::build`] before tracing.
    pub fn new(triangles: Vec<Triangle>) -> Prototype {
        Prototype {
            triangles,
            ..Prototype::default()
        }
    }

    /// Builds the BVH and stores the triangles in its leaf order.
    pub fn build(&mut self) {
        let bounds: Vec<Aabb> = self.triangles.iter().map(Triangle::bounds).collect();
        self.bounds = bounds.iter().copied().reduce(Aabb::union);
        self.bvh = Bvh::build(&bounds);
        let ordered: Vec<Triangle> = self
            .bvh
            .order
            .iter()
            .map(|&i| self.triangles[i as usize])
            .collect();
        for (k, id) in self.bvh.order.iter_mut().enumerate() {
            *id = k as u32;
        }
        self.triangles = ordered;
    }

    /// Nearest hit of an object-space ray before `t_max`: distance, triangle and
    /// barycentric weights.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<(f32, u32, [f32; 3])> {
        let sheared = Sheared::new(ray);
        let mut best = None;
        self.bvh.traverse(ray, t_max, |id, tm| {
            if let Some((t, bc)) =
                hit_triangle(ray, &sheared, &self.triangles[id as usize], 0.0, tm)
            {
                best = Some((t, id, bc));
                return Some(t);
            }
            Some(tm)
        });
        best
    }

    /// Does an object-space ray hit anything before `t_max`?
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let sheared = Sheared::new(ray);
        let mut hit = false;
        self.bvh.traverse(ray, t_max, |id, tm| {
            if hit_triangle(ray, &sheared, &self.triangles[id as usize], 0.0, tm).is_some() {
                hit = true;
                return None;
            }
            Some(tm)
        });
        hit
    }
}

/// One placement of a prototype.
#[derive(Debug, Clone, Copy)]
pub struct Instance {
    /// Index of the prototype.
    pub prototype: u32,
    /// Object-to-world map.
    pub to_world: Affine,
    /// World-to-object map.
    pub to_object: Affine,
    /// The map mirrors: world faces turn the other way round, so their geometric
    /// normals (right-handed with the transformed vertex order) flip.
    pub mirrored: bool,
}

impl Instance {
    /// A placement; `None` when `to_world` is singular.
    pub fn new(prototype: u32, to_world: Affine) -> Option<Instance> {
        Some(Instance {
            prototype,
            to_world,
            to_object: to_world.inverse()?,
            mirrored: to_world.mirrors(),
        })
    }

    /// The ray in the prototype's frame: same parameter t for the same point.
    #[inline]
    pub fn object_ray(&self, ray: &Ray) -> Ray {
        Ray::new(self.to_object.point(ray.o), self.to_object.vector(ray.d))
    }

    /// An object-space direction normal to a surface, as a unit world normal (before
    /// the mirror flip).
    #[inline]
    pub fn world_normal(&self, n: V3) -> V3 {
        self.to_object.transpose_vector(n).normalized()
    }

    /// World bounds of the placed prototype (its box's eight corners mapped).
    pub fn bounds(&self, proto: &Prototype) -> Option<Aabb> {
        let b = proto.bounds?;
        let mut out = Aabb::EMPTY;
        for k in 0..8 {
            let c = v3(
                if k & 1 == 0 { b.min.x } else { b.max.x },
                if k & 2 == 0 { b.min.y } else { b.max.y },
                if k & 4 == 0 { b.min.z } else { b.max.z },
            );
            out = out.grow(self.to_world.point(c));
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_and_normals() {
        // Rotation about z by 90°, scale 2, mirror in x, translation.
        let a = Affine::from_f64(
            [[0.0, 2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]],
            [1.0, -3.0, 0.5],
        );
        let inv = a.inverse().unwrap();
        let p = v3(0.3, -1.2, 4.0);
        let back = inv.point(a.point(p));
        assert!((back - p).length() < 1e-5, "{back:?}");
        assert!(a.mirrors());
        let inst = Instance::new(0, a).unwrap();
        // The normal of the plane z = 0 stays ±z.
        let n = inst.world_normal(v3(0.0, 0.0, 1.0));
        assert!((n - v3(0.0, 0.0, 1.0)).length() < 1e-6);
        assert!(Affine::from_f64([[0.0; 3]; 3], [0.0; 3])
            .inverse()
            .is_none());
    }
}
