//! MGF's curved surfaces other than spheres, kept analytic (seed App. B, `cone`, `cyl`,
//! `ring`): truncated cones (a cylinder is a cone with equal radii) and flat annuli.
//! Reducing them to faces (the parser's `nqcdivs` facets a quarter circle) costs
//! triangles and shows facets in highlights; the exact surfaces cost one quadratic or
//! one plane test and give exact normals, as Radiance's `cone`, `cylinder` and `ring`
//! (which mgf2rad writes for them) do.

use crate::bvh::Aabb;
use crate::math::{v3, Ray, V3};

/// A truncated cone from `base` (radius `r0`) along unit `axis` for `length` (radius
/// `r1` there); `inward` when MGF gave negative radii (the normal points to the axis).
#[derive(Debug, Clone, Copy)]
pub struct Cone {
    pub base: V3,
    pub axis: V3,
    pub length: f32,
    pub r0: f32,
    pub r1: f32,
    pub inward: bool,
    pub material: u32,
}

/// A flat annulus around `centre` in the plane of unit `normal` (which is its front),
/// between radii `r_in` (0 for a disc) and `r_out`.
#[derive(Debug, Clone, Copy)]
pub struct Ring {
    pub centre: V3,
    pub normal: V3,
    pub r_in: f32,
    pub r_out: f32,
    pub material: u32,
}

impl Cone {
    /// Bounding box: the two end discs' boxes.
    pub fn bounds(&self) -> Aabb {
        let top = self.base + self.axis * self.length;
        disc_bounds(self.base, self.axis, self.r0).union(disc_bounds(top, self.axis, self.r1))
    }

    /// Unit normal at a point `p` on the surface (outward unless `inward`).
    pub fn normal_at(&self, p: V3) -> V3 {
        let f = p - self.base;
        let s = f.dot(self.axis);
        let radial = f - self.axis * s;
        let k = (self.r1 - self.r0) / self.length;
        let len = radial.length();
        let n = if len > 0.0 {
            (radial * (1.0 / len) - self.axis * k).normalized()
        } else {
            // At an apex: the axis, away from the wide end.
            self.axis * if k > 0.0 { -1.0 } else { 1.0 }
        };
        if self.inward {
            -n
        } else {
            n
        }
    }
}

impl Ring {
    /// Bounding box.
    pub fn bounds(&self) -> Aabb {
        disc_bounds(self.centre, self.normal, self.r_out)
    }
}

/// The box of a disc of radius `r` around `c` perpendicular to unit `n`: along each
/// axis the disc extends `r √(1 − n_i²)`.
fn disc_bounds(c: V3, n: V3, r: f32) -> Aabb {
    let e = |ni: f32| r * (1.0 - ni * ni).max(0.0).sqrt();
    let ext = v3(e(n.x), e(n.y), e(n.z));
    Aabb {
        min: c - ext,
        max: c + ext,
    }
}

/// Distance of the nearest hit of a cone's side in `(t_min, t_max)`.
///
/// With `f` the origin relative to the base and `s = (f + t d)·a` the height along
/// the axis, the side is `|f + t d − s a|² = (r0 + k s)²`, `k = (r1 − r0)/length`: a
/// quadratic in t, solved in f64 from the components perpendicular to the axis (which
/// keeps precision for thin cylinders far from the origin), with the roots kept where
/// `0 ≤ s ≤ length`.
#[inline]
pub fn hit_cone(r: &Ray, c: &Cone, t_min: f32, t_max: f32) -> Option<f32> {
    let d64 = |v: V3| [v.x as f64, v.y as f64, v.z as f64];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let a = d64(c.axis);
    let f = d64(r.o - c.base);
    let d = d64(r.d);
    let (fa, da) = (dot(f, a), dot(d, a));
    let fp = [0, 1, 2].map(|i| f[i] - fa * a[i]);
    let dp = [0, 1, 2].map(|i| d[i] - da * a[i]);
    let len = c.length as f64;
    let k = (c.r1 as f64 - c.r0 as f64) / len;
    let rad = c.r0 as f64 + k * fa;
    let qa = dot(dp, dp) - k * k * da * da;
    let qb = 2.0 * (dot(fp, dp) - k * da * rad);
    let qc = dot(fp, fp) - rad * rad;
    let roots = if qa.abs() < 1e-12 {
        // Along a cylinder's axis or a cone's generator: one root or none.
        if qb.abs() < 1e-300 {
            return None;
        }
        [-qc / qb, f64::INFINITY]
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return None;
        }
        let q = -0.5 * (qb + disc.sqrt().copysign(qb));
        let (t0, t1) = (q / qa, if q != 0.0 { qc / q } else { q / qa });
        if t0 <= t1 {
            [t0, t1]
        } else {
            [t1, t0]
        }
    };
    roots.into_iter().find_map(|t| {
        let s = fa + t * da;
        let tf = t as f32;
        (tf > t_min && tf < t_max && (0.0..=len).contains(&s) && k * s + c.r0 as f64 >= 0.0)
            .then_some(tf)
    })
}

/// Distance of a ring hit in `(t_min, t_max)`: the plane, then the radii.
#[inline]
pub fn hit_ring(r: &Ray, g: &Ring, t_min: f32, t_max: f32) -> Option<f32> {
    let dn = r.d.dot(g.normal);
    if dn == 0.0 {
        return None;
    }
    let t = (g.centre - r.o).dot(g.normal) / dn;
    if !(t > t_min && t < t_max) {
        return None;
    }
    let rho2 = (r.at(t) - g.centre).length2();
    (rho2 <= g.r_out * g.r_out && rho2 >= g.r_in * g.r_in).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cylinder() -> Cone {
        Cone {
            base: v3(0.0, 0.0, 0.0),
            axis: v3(0.0, 0.0, 1.0),
            length: 2.0,
            r0: 0.5,
            r1: 0.5,
            inward: false,
            material: 0,
        }
    }

    #[test]
    fn cylinder_side_from_outside_inside_and_past_the_ends() {
        let c = cylinder();
        let r = Ray::new(v3(-3.0, 0.0, 1.0), v3(1.0, 0.0, 0.0));
        let t = hit_cone(&r, &c, 0.0, 100.0).unwrap();
        assert!((t - 2.5).abs() < 1e-5, "{t}");
        let n = c.normal_at(r.at(t));
        assert!((n - v3(-1.0, 0.0, 0.0)).length() < 1e-5, "{n:?}");
        // From the axis outwards: the far wall at 0.5.
        let inside = Ray::new(v3(0.0, 0.0, 1.0), v3(0.0, 1.0, 0.0));
        assert!((hit_cone(&inside, &c, 1e-4, 100.0).unwrap() - 0.5).abs() < 1e-5);
        // Above the top and along the axis: no side hit.
        let above = Ray::new(v3(-3.0, 0.0, 2.5), v3(1.0, 0.0, 0.0));
        assert!(hit_cone(&above, &c, 0.0, 100.0).is_none());
        let along = Ray::new(v3(0.1, 0.0, -1.0), v3(0.0, 0.0, 1.0));
        assert!(hit_cone(&along, &c, 0.0, 100.0).is_none());
        // A slanted ray through the open end hits the inside of the wall.
        let d = v3(0.3, 0.0, -1.0).normalized();
        let t = hit_cone(&Ray::new(v3(0.0, 0.0, 3.0), d), &c, 0.0, 100.0).unwrap();
        let p = Ray::new(v3(0.0, 0.0, 3.0), d).at(t);
        assert!((p.x - 0.5).abs() < 1e-4 && p.z > 0.0 && p.z < 2.0, "{p:?}");
    }

    #[test]
    fn cone_normal_leans_with_the_taper_and_inward_flips_it() {
        // Radius 1 at z = 0 to 0 at z = 1: the side is at 45 degrees.
        let mut c = Cone {
            base: v3(0.0, 0.0, 0.0),
            axis: v3(0.0, 0.0, 1.0),
            length: 1.0,
            r0: 1.0,
            r1: 0.0,
            inward: false,
            material: 0,
        };
        let r = Ray::new(v3(-5.0, 0.0, 0.5), v3(1.0, 0.0, 0.0));
        let t = hit_cone(&r, &c, 0.0, 100.0).unwrap();
        assert!((t - 4.5).abs() < 1e-5, "{t}");
        let n = c.normal_at(r.at(t));
        let want = v3(-1.0, 0.0, 1.0).normalized();
        assert!((n - want).length() < 1e-5, "{n:?}");
        c.inward = true;
        assert!((c.normal_at(r.at(t)) + want).length() < 1e-5);
        // The mirror cone below the apex is not part of the surface.
        let below = Ray::new(v3(-5.0, 0.0, 1.5), v3(1.0, 0.0, 0.0));
        assert!(hit_cone(&below, &c, 0.0, 100.0).is_none());
    }

    #[test]
    fn random_rays_hit_points_on_the_surface_and_inside_the_box() {
        let c = Cone {
            base: v3(1.0, 2.0, 3.0),
            axis: v3(1.0, 1.0, 0.5).normalized(),
            length: 1.7,
            r0: 0.4,
            r1: 0.9,
            inward: false,
            material: 0,
        };
        let b = c.bounds();
        let mut hits = 0;
        for i in 0..4000 {
            let u = (i as f32 * 0.618_034).fract();
            let v = (i as f32 * 0.414_213_6).fract();
            let o = v3(-2.0 + 6.0 * u, -1.0 + 6.0 * v, 6.0);
            let target = c.base + c.axis * (c.length * v) + v3(u - 0.5, v - 0.5, 0.0);
            let r = Ray::new(o, (target - o).normalized());
            if let Some(t) = hit_cone(&r, &c, 0.0, 100.0) {
                hits += 1;
                let p = r.at(t);
                let f = p - c.base;
                let s = f.dot(c.axis);
                let radial = (f - c.axis * s).length();
                let want = c.r0 + (c.r1 - c.r0) * s / c.length;
                assert!((radial - want).abs() < 1e-4, "{radial} vs {want}");
                assert!(s >= -1e-4 && s <= c.length + 1e-4);
                let eps = V3::splat(1e-4);
                assert!(p.min(b.min - eps) == b.min - eps && p.max(b.max + eps) == b.max + eps);
            }
        }
        assert!(hits > 500, "{hits}");
    }

    #[test]
    fn ring_between_its_radii() {
        let g = Ring {
            centre: v3(0.0, 0.0, 1.0),
            normal: v3(0.0, 0.0, 1.0),
            r_in: 0.2,
            r_out: 0.5,
            material: 0,
        };
        let down = v3(0.0, 0.0, -1.0);
        assert!(
            (hit_ring(&Ray::new(v3(0.3, 0.0, 3.0), down), &g, 0.0, 9.0).unwrap() - 2.0).abs()
                < 1e-6
        );
        assert!(hit_ring(&Ray::new(v3(0.1, 0.0, 3.0), down), &g, 0.0, 9.0).is_none());
        assert!(hit_ring(&Ray::new(v3(0.6, 0.0, 3.0), down), &g, 0.0, 9.0).is_none());
        assert!(hit_ring(&Ray::new(v3(0.3, 0.0, 3.0), down), &g, 0.0, 1.5).is_none());
        let b = g.bounds();
        assert!((b.max.x - 0.5).abs() < 1e-6 && (b.max.z - 1.0).abs() < 1e-6);
    }
}
