//! The hemisphere sampling behind one irradiance record: stratified, cosine-weighted
//! directions over a grid of M × N cells (equal projected solid angle per cell), the
//! irradiance estimate, the harmonic mean distance, optional supersampling of the
//! cells that differ most from their neighbours (Radiance's `-as`), and the rotational
//! and translational irradiance gradients of Ward & Heckbert 1992 ("Irradiance
//! Gradients", Eurographics Workshop on Rendering, sections 4.1–4.2).

use crate::math::{v3, V3};
use crate::sampler::{hash32, hash_combine};
use std::f32::consts::PI;

/// What one hemisphere sample saw: the radiance arriving along it (rendering-space
/// RGB) and the distance to the first surface (infinite when none).
#[derive(Debug, Clone, Copy)]
pub struct HemisphereSample {
    pub radiance: V3,
    pub distance: f32,
}

/// The result of sampling the hemisphere above a point.
#[derive(Debug, Clone, Copy)]
pub struct HemisphereEstimate {
    /// Irradiance (W/m², RGB) from the sampled light.
    pub irradiance: V3,
    /// Harmonic mean of the distances to the surfaces the samples met (infinite when
    /// they met none).
    pub harmonic_distance: f32,
    /// Closest distance any sample met.
    pub min_distance: f32,
    /// Rotational gradient, per colour channel: E(n') ≈ E + (n × n')·g.
    pub rotational: [V3; 3],
    /// Translational gradient, per colour channel: E(p + δ) ≈ E + δ·g.
    pub translational: [V3; 3],
    /// Samples traced (cells plus supersamples).
    pub samples: u32,
}

/// The M × N grid for `divisions` samples in all (Radiance's `-ad`): N ≈ πM so that
/// the cells are close to square.
pub fn grid_for(divisions: u32) -> (u32, u32) {
    let m = ((divisions as f32 / PI).sqrt() + 0.5).max(1.0) as u32;
    let n = ((PI * m as f32) + 0.5).max(1.0) as u32;
    (m, n)
}

/// A uniform number in [0, 1) from a seed and an index.
#[inline]
fn uniform(seed: u32, i: u32) -> f32 {
    (hash32(hash_combine(seed, i)) >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Samples the hemisphere above `n` (unit) with `divisions` stratified samples plus
/// up to `supersamples` extra ones in the cells where a pilot pass (a quarter of
/// `divisions`, counted in [`HemisphereEstimate::samples`]) found the radiance to
/// differ most between neighbours. `trace(direction, sample_seed)` returns what a ray in that world
/// direction sees; `seed` makes the jitter and every sample's seed reproducible.
pub fn sample_hemisphere(
    n: V3,
    divisions: u32,
    supersamples: u32,
    seed: u32,
    mut trace: impl FnMut(V3, u32) -> HemisphereSample,
) -> HemisphereEstimate {
    let (m, nphi) = grid_for(divisions.max(1));
    let (t, b) = n.frame();
    let cells = (m * nphi) as usize;
    let mut traced = 0u32;
    // Direction in cell (j, k) of an m × nphi grid for jitter (u, v).
    let direction = |j: u32, k: u32, m: u32, nphi: u32, u: f32, v: f32| {
        let sin2 = (j as f32 + u) / m as f32;
        let sin_t = sin2.sqrt();
        let cos_t = (1.0 - sin2).max(0.0).sqrt();
        let phi = 2.0 * PI * (k as f32 + v) / nphi as f32;
        (
            t * (sin_t * phi.cos()) + b * (sin_t * phi.sin()) + n * cos_t,
            cos_t,
        )
    };
    let luminance = |r: V3| if r.is_finite() { r.average() } else { 0.0 };

    // Where the supersamples go (Radiance's -as puts them where neighbouring cells
    // differ most). Choosing by the very samples that are then averaged would bias
    // the estimate (a cell left alone is more likely one whose sample was not an
    // outlier), so the choice comes from a separate pilot pass on a grid of half the
    // resolution, used for nothing else.
    let mut extra = vec![0u32; cells];
    if supersamples > 0 && cells > 4 {
        let (pm, pn) = (m.div_ceil(2), nphi.div_ceil(2));
        let pseed = seed ^ 0x68e3_1da4;
        let pilot: Vec<f32> = (0..pm * pn)
            .map(|c| {
                let (j, k) = (c / pn, c % pn);
                let (d, _) = direction(
                    j,
                    k,
                    pm,
                    pn,
                    uniform(pseed, 2 * c),
                    uniform(pseed, 2 * c + 1),
                );
                traced += 1;
                luminance(trace(d, hash_combine(pseed, c)).radiance)
            })
            .collect();
        let mut rank: Vec<(f32, u32)> = (0..pm * pn)
            .map(|c| {
                let (j, k) = (c / pn, c % pn);
                let here = pilot[c as usize];
                let mut v = 0.0;
                let mut neighbour = |jj: u32, kk: u32| {
                    let d = here - pilot[(jj * pn + kk) as usize];
                    v += d * d;
                };
                neighbour(j, (k + 1) % pn);
                neighbour(j, (k + pn - 1) % pn);
                if j > 0 {
                    neighbour(j - 1, k);
                }
                if j + 1 < pm {
                    neighbour(j + 1, k);
                }
                (v, c)
            })
            .collect();
        // Ties by index, so the choice is reproducible.
        rank.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut chosen = vec![false; (pm * pn) as usize];
        let mut budget = supersamples as usize;
        for &(v, c) in &rank {
            // Each pilot cell covers about four cells of the main grid.
            if v <= 0.0 || budget < 4 {
                break;
            }
            chosen[c as usize] = true;
            budget -= 4;
        }
        for j in 0..m {
            for k in 0..nphi {
                let pc = ((j * pm / m) * pn + k * pn / nphi) as usize;
                if chosen[pc] {
                    extra[(j * nphi + k) as usize] = 1;
                }
            }
        }
    }

    // The main pass: every cell once, chosen cells once more; all of these are
    // independent of the choice.
    let mut sum = vec![V3::ZERO; cells];
    let mut count = vec![0u32; cells];
    let mut dist = vec![f32::INFINITY; cells];
    let mut theta = vec![0f32; cells];
    let mut inv_dist_sum = 0f64;
    for j in 0..m {
        for k in 0..nphi {
            let cell = (j * nphi + k) as usize;
            for pass in 0..=extra[cell] {
                let idx = (cell as u32).wrapping_mul(4).wrapping_add(pass);
                let (d, cos_t) = direction(
                    j,
                    k,
                    m,
                    nphi,
                    uniform(seed, 2 * idx),
                    uniform(seed, 2 * idx + 1),
                );
                let s = trace(d, hash_combine(seed ^ 0x5bd1_e995, idx));
                if s.radiance.is_finite() {
                    sum[cell] += s.radiance;
                }
                count[cell] += 1;
                traced += 1;
                let dd = s.distance.max(1e-6);
                if pass == 0 {
                    theta[cell] = cos_t.acos();
                    if dd.is_finite() {
                        inv_dist_sum += 1.0 / dd as f64;
                    }
                }
                dist[cell] = dist[cell].min(dd);
            }
        }
    }
    let l: Vec<V3> = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| *s / c.max(1) as f32)
        .collect();
    let cell_weight = PI / cells as f32;
    let irradiance = l.iter().fold(V3::ZERO, |a, &x| a + x) * cell_weight;
    // Misses count as infinitely far (they add nothing to Σ 1/d).
    let harmonic_distance = if inv_dist_sum > 0.0 {
        (cells as f64 / inv_dist_sum) as f32
    } else {
        f32::INFINITY
    };
    let min_distance = dist.iter().copied().fold(f32::INFINITY, f32::min);

    // Rotational gradient: ∫ L (n × ω) dω, with each cell's solid angle π/(MN cos θ)
    // and n × ω = sin θ v̂(φ): Σ_k v̂_k Σ_j tan θ_j L_jk · π/(MN).
    let mut rotational = [V3::ZERO; 3];
    // Translational gradient (Ward & Heckbert 1992, eq. for ∇t E): radiance changes
    // across the polar boundaries (weighted sin θ cos² θ / R) and the azimuthal
    // boundaries (weighted (sin θ+ − sin θ−) / R), R the nearer of the two cells.
    let mut translational = [V3::ZERO; 3];
    let add = |g: &mut [V3; 3], dir: V3, c: V3| {
        g[0] += dir * c.x;
        g[1] += dir * c.y;
        g[2] += dir * c.z;
    };
    for k in 0..nphi {
        let phi_c = 2.0 * PI * (k as f32 + 0.5) / nphi as f32;
        let phi_lo = 2.0 * PI * k as f32 / nphi as f32;
        let u_k = t * phi_c.cos() + b * phi_c.sin();
        let v_k = t * (-phi_c.sin()) + b * phi_c.cos();
        let v_lo = t * (-phi_lo.sin()) + b * phi_lo.cos();
        let mut tan_sum = V3::ZERO;
        let mut polar = V3::ZERO;
        let mut azimuthal = V3::ZERO;
        let kp = (k + nphi - 1) % nphi;
        for j in 0..m {
            let c = (j * nphi + k) as usize;
            tan_sum += l[c] * theta[c].tan().min(1e3);
            let sin_lo = (j as f32 / m as f32).sqrt();
            if j > 0 {
                let below = ((j - 1) * nphi + k) as usize;
                let r = dist[c].min(dist[below]);
                if r.is_finite() {
                    let cos2 = 1.0 - sin_lo * sin_lo;
                    polar += (l[c] - l[below]) * (sin_lo * cos2 / r);
                }
            }
            let side = (j * nphi + kp) as usize;
            let r = dist[c].min(dist[side]);
            if r.is_finite() {
                let sin_hi = ((j + 1) as f32 / m as f32).sqrt();
                azimuthal += (l[c] - l[side]) * ((sin_hi - sin_lo) / r);
            }
        }
        add(&mut rotational, v_k, tan_sum * cell_weight);
        add(&mut translational, u_k, polar * (2.0 * PI / nphi as f32));
        add(&mut translational, v_lo, azimuthal);
    }
    HemisphereEstimate {
        irradiance,
        harmonic_distance,
        min_distance,
        rotational,
        translational,
        samples: traced,
    }
}

/// A gradient applied to a displacement: one value per colour channel.
#[inline]
pub fn apply_gradient(g: &[V3; 3], d: V3) -> V3 {
    v3(g[0].dot(d), g[1].dot(d), g[2].dot(d))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Irradiance at `p` (normal +z) from a uniformly emitting axis-aligned rectangle
    /// of unit radiance in the plane z = `h`, by Lambert's polygon formula.
    fn rectangle_irradiance(p: V3, n: V3, x0: f32, x1: f32, y0: f32, y1: f32, h: f32) -> f32 {
        let corners = [v3(x0, y0, h), v3(x1, y0, h), v3(x1, y1, h), v3(x0, y1, h)];
        let mut e = 0.0f64;
        for i in 0..4 {
            let a = (corners[i] - p).normalized();
            let b = (corners[(i + 1) % 4] - p).normalized();
            let angle = (a.dot(b) as f64).clamp(-1.0, 1.0).acos();
            let c = a.cross(b).normalized();
            e += angle * c.dot(n) as f64;
        }
        (e.abs() / 2.0) as f32
    }

    fn rectangle_trace(p: V3) -> impl FnMut(V3, u32) -> HemisphereSample {
        move |d: V3, _| {
            if d.z <= 1e-6 {
                return HemisphereSample {
                    radiance: V3::ZERO,
                    distance: f32::INFINITY,
                };
            }
            let t = (1.0 - p.z) / d.z;
            let q = p + d * t;
            // The emitter sits in a dark ceiling, so every ray meets a surface.
            let inside = (0.2..1.2).contains(&q.x) && (-0.5..0.5).contains(&q.y);
            HemisphereSample {
                radiance: if inside { V3::ONE } else { V3::ZERO },
                distance: t,
            }
        }
    }

    #[test]
    fn grid_is_close_to_square_cells() {
        assert_eq!(grid_for(512), (13, 41));
        assert_eq!(grid_for(1), (1, 3));
    }

    #[test]
    fn irradiance_matches_the_polygon_formula() {
        let p = V3::ZERO;
        let n = v3(0.0, 0.0, 1.0);
        let est = sample_hemisphere(n, 4096, 0, 7, rectangle_trace(p));
        let truth = rectangle_irradiance(p, n, 0.2, 1.2, -0.5, 0.5, 1.0);
        let rel = (est.irradiance.x - truth).abs() / truth;
        assert!(rel < 0.01, "estimate {} truth {truth}", est.irradiance.x);
    }

    #[test]
    fn translational_gradient_extrapolates_better_than_none() {
        let p = V3::ZERO;
        let n = v3(0.0, 0.0, 1.0);
        let est = sample_hemisphere(n, 4096, 0, 11, rectangle_trace(p));
        let r = est.harmonic_distance;
        // The error of predicting the change over the step: without a gradient the
        // prediction is no change.
        let here = rectangle_irradiance(p, n, 0.2, 1.2, -0.5, 0.5, 1.0);
        for dir in [
            v3(1.0, 0.0, 0.0),
            v3(-1.0, 0.0, 0.0),
            v3(0.7, 0.7, 0.0),
            v3(-0.3, 0.8, 0.0),
        ] {
            let delta = dir.normalized() * (0.1 * r);
            let change = rectangle_irradiance(p + delta, n, 0.2, 1.2, -0.5, 0.5, 1.0) - here;
            let plain = change.abs();
            let with = (apply_gradient(&est.translational, delta).x - change).abs();
            assert!(
                with <= 0.3 * plain,
                "direction {dir:?}: error {with} with gradient, {plain} without"
            );
        }
    }

    #[test]
    fn rotational_gradient_extrapolates_better_than_none() {
        let p = V3::ZERO;
        let n = v3(0.0, 0.0, 1.0);
        let est = sample_hemisphere(n, 4096, 0, 3, rectangle_trace(p));
        let here = rectangle_irradiance(p, n, 0.2, 1.2, -0.5, 0.5, 1.0);
        for tilt in [v3(0.1, 0.0, 1.0), v3(-0.1, 0.0, 1.0), v3(0.07, 0.07, 1.0)] {
            let n2 = tilt.normalized();
            let change = rectangle_irradiance(p, n2, 0.2, 1.2, -0.5, 0.5, 1.0) - here;
            let plain = change.abs();
            let with = (apply_gradient(&est.rotational, n.cross(n2)).x - change).abs();
            assert!(
                with <= 0.3 * plain,
                "normal {n2:?}: error {with} with gradient, {plain} without"
            );
        }
    }

    #[test]
    fn supersamples_go_to_the_edges_and_are_counted() {
        let est = sample_hemisphere(v3(0.0, 0.0, 1.0), 256, 32, 5, rectangle_trace(V3::ZERO));
        let (m, n) = grid_for(256);
        let pilot = m.div_ceil(2) * n.div_ceil(2);
        assert!(
            est.samples > m * n + pilot && est.samples <= m * n + pilot + 32,
            "{}",
            est.samples
        );
        // Distances 1/cos θ to the ceiling: the harmonic mean of 1/cos θ over
        // cosine-weighted directions is 1 / E[cos θ] = 1.5.
        assert!(
            (est.harmonic_distance - 1.5).abs() < 0.02,
            "{}",
            est.harmonic_distance
        );
    }
}
