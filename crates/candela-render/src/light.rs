//! Light sources: emitting surfaces (MGF `ed`), IES luminaires with their candela
//! distributions over the luminous opening (as ies2rad models them), and the sky and
//! sun of candela-scene as an environment, with the sampling densities needed for
//! multiple importance sampling.

use crate::math::{v3, V3};
use candela_scene::ies::dist::Distribution;
use candela_scene::perez::PerezSky;
use candela_scene::sky::Sky;

/// A sky model the environment can hold: gensky's CIE skies or gendaylit's Perez sky.
#[derive(Debug, Clone)]
pub enum SkyModel {
    Cie(Sky),
    Perez(PerezSky),
}

impl SkyModel {
    /// Sky radiance (W/sr/m², Radiance units, no sun) towards unit `d`.
    pub fn radiance(&self, d: [f64; 3]) -> f64 {
        match self {
            SkyModel::Cie(s) => s.radiance(d),
            SkyModel::Perez(s) => s.radiance(d),
        }
    }
    /// Unit direction to the sun.
    pub fn sun(&self) -> [f64; 3] {
        match self {
            SkyModel::Cie(s) => s.sun,
            SkyModel::Perez(s) => s.sun,
        }
    }
    /// Radiance of the solar disc, when the sun is up and part of the model.
    pub fn solar_radiance(&self) -> Option<f64> {
        match self {
            SkyModel::Cie(s) => s.solar_radiance,
            SkyModel::Perez(s) => s.solar_radiance,
        }
    }
    /// Diameter of the solar disc in degrees as the generator writes it (gensky 0.5,
    /// gendaylit 0.533).
    pub fn sun_diameter(&self) -> f64 {
        match self {
            SkyModel::Cie(_) => 0.5,
            SkyModel::Perez(s) => s.sun_diameter,
        }
    }
}
use std::f32::consts::PI;

/// How an emitter's radiance depends on direction.
#[derive(Debug, Clone)]
pub enum Profile {
    /// Diffuse: the same radiance every way out of the front side.
    Uniform(V3),
    /// A luminaire: radiance = I(ω) / (A cos θ) over its flat opening, I from a
    /// candela distribution in the luminaire frame.
    Goniometric(usize),
}

/// What emits: an index into the scene's list of that primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Triangle(u32),
    Sphere(u32),
    /// A cone or cylinder side, exact (as Radiance's `light` cones that mgf2rad writes).
    Cone(u32),
    /// A ring or disc, exact.
    Ring(u32),
}

/// One emitting primitive.
#[derive(Debug, Clone)]
pub struct Emitter {
    pub shape: Shape,
    pub profile: Profile,
    /// Radiant power in Radiance units (W), for light selection.
    pub power: f32,
}

/// A luminaire distribution placed in the scene.
#[derive(Debug, Clone)]
pub struct Luminaire {
    pub dist: Distribution,
    /// Rows of the world-to-luminaire rotation (luminaire z up, aimed down −z).
    pub to_local: [V3; 3],
    /// Colour of one candela in Radiance radiance units (1/179 W/sr per cd, times the
    /// luminaire's colour).
    pub colour: V3,
    /// Candela multiplier (MGF `ies -m`).
    pub multiplier: f32,
    /// Total area of the luminous opening (m^2); zero for a point source.
    pub area: f32,
    /// Position (for point luminaires).
    pub position: V3,
    /// Total flux in Radiance units (W).
    pub power: f32,
}

impl Luminaire {
    /// Intensity in Radiance units (W/sr, coloured) towards world direction `d`.
    pub fn intensity(&self, d: V3) -> V3 {
        let l = v3(
            self.to_local[0].dot(d),
            self.to_local[1].dot(d),
            self.to_local[2].dot(d),
        );
        let cd = self.dist.candela_dir([l.x as f64, l.y as f64, l.z as f64]) as f32;
        self.colour * (cd * self.multiplier)
    }
    /// The opening's outward normal (−z of the luminaire).
    pub fn down(&self) -> V3 {
        -self.to_local[2]
    }
}

/// The sun: a disc of uniform radiance.
#[derive(Debug, Clone, Copy)]
pub struct Sun {
    pub dir: V3,
    pub cos_max: f32,
    pub radiance: V3,
}

impl Sun {
    /// Solid angle of the disc.
    pub fn solid_angle(&self) -> f32 {
        2.0 * PI * (1.0 - self.cos_max)
    }
}

/// Sky (with ground glow below the horizon) and sun, or an environment map.
#[derive(Debug, Clone)]
pub struct Environment {
    pub sky: SkyModel,
    /// Rendering-space colour of one Radiance unit of sky radiance.
    pub colour: V3,
    pub sun: Option<Sun>,
    /// An environment map that replaces the sky's radiance (`sky` then only names the
    /// model for reports).
    pub map: Option<crate::envmap::EnvMap>,
    table: DirectionTable,
}

impl Environment {
    /// An environment from a sky model; the sun disc has the diameter its generator's
    /// `source` line gives.
    pub fn new(sky: SkyModel, sky_colour: V3, sun_colour: V3) -> Environment {
        let sun = sky.solar_radiance().map(|s| Sun {
            dir: V3::from_f64(sky.sun()).normalized(),
            cos_max: (0.5 * sky.sun_diameter()).to_radians().cos() as f32,
            radiance: sun_colour * s as f32,
        });
        let table = DirectionTable::new(64, 128, |d| sky.radiance(d.to_f64()) as f32);
        Environment {
            sky,
            colour: sky_colour,
            sun,
            map: None,
            table,
        }
    }

    /// An environment of a radiance map, sampled in proportion to `luminance` of its
    /// radiance on a grid as fine as the map (at most 1024 rows), with the sun taken out of
    /// it (if any) as a disc.
    pub fn from_map(
        map: crate::envmap::EnvMap,
        sun: Option<crate::envmap::ExtractedSun>,
        luminance: impl Fn(V3) -> f32 + Sync,
        placeholder: SkyModel,
    ) -> Environment {
        // Cells as fine as the texels (at most 1024 rows), each averaged over 3 x 3 points
        // so that the grid's offset from the texels' loses nothing bright.
        let nt = map.height().min(1024);
        let table = DirectionTable::averaged(nt, 2 * nt, 3, |d| luminance(map.radiance(d)));
        Environment {
            sky: placeholder,
            colour: V3::ONE,
            sun: sun.map(|s| Sun {
                dir: s.direction,
                cos_max: 1.0 - s.solid_angle / (2.0 * PI),
                radiance: s.radiance,
            }),
            map: Some(map),
            table,
        }
    }

    /// Sky radiance (no sun) towards `d`.
    pub fn sky_radiance(&self, d: V3) -> V3 {
        match &self.map {
            Some(m) => m.radiance(d),
            None => self.colour * self.sky.radiance(d.to_f64()) as f32,
        }
    }
    /// Samples a sky direction with its density.
    pub fn sample_sky(&self, u: f32, v: f32) -> (V3, f32) {
        self.table.sample(u, v)
    }
    /// Density of [`Environment::sample_sky`].
    pub fn sky_pdf(&self, d: V3) -> f32 {
        self.table.pdf(d)
    }
}

/// A piecewise-constant density over the sphere on a (θ from +z, φ from +x) grid,
/// proportional to a function times the cell solid angle.
#[derive(Debug, Clone)]
pub struct DirectionTable {
    nt: usize,
    np: usize,
    rows: Vec<f32>,
    cols: Vec<f32>,
    density: Vec<f32>,
}

fn cdf_pick(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len() - 1;
    let i = cdf.partition_point(|&c| c <= u).clamp(1, n) - 1;
    let w = cdf[i + 1] - cdf[i];
    (
        i,
        if w > 0.0 {
            ((u - cdf[i]) / w).clamp(0.0, 1.0)
        } else {
            0.5
        },
    )
}

impl DirectionTable {
    /// Tabulates `f` at cell centres (a floor of 1 % of the mean keeps every direction
    /// possible, so that the density never vanishes where `f` is small but not zero).
    pub fn new(nt: usize, np: usize, f: impl Fn(V3) -> f32 + Sync) -> DirectionTable {
        Self::averaged(nt, np, 1, f)
    }

    /// As [`DirectionTable::new`], with `f` averaged over `k` × `k` points of each cell
    /// (uniform in cos θ and φ) instead of taken at its centre, so that a feature smaller
    /// than a cell (the sun in an environment map) still weighs its cell.
    pub fn averaged(
        nt: usize,
        np: usize,
        k: usize,
        f: impl Fn(V3) -> f32 + Sync,
    ) -> DirectionTable {
        use rayon::prelude::*;
        let k = k.max(1);
        let dphi = 2.0 * PI / np as f32;
        let mut w = vec![0f32; nt * np];
        w.par_chunks_mut(np).enumerate().for_each(|(i, row)| {
            let t0 = PI * i as f32 / nt as f32;
            let t1 = PI * (i + 1) as f32 / nt as f32;
            let omega = (t0.cos() - t1.cos()) * dphi;
            for (j, cell) in row.iter_mut().enumerate() {
                let mut sum = 0.0f32;
                for a in 0..k {
                    let ct = t0.cos() + (t1.cos() - t0.cos()) * (a as f32 + 0.5) / k as f32;
                    let st = (1.0 - ct * ct).max(0.0).sqrt();
                    for b in 0..k {
                        let pc = (j as f32 + (b as f32 + 0.5) / k as f32) * dphi;
                        sum += f(v3(st * pc.cos(), st * pc.sin(), ct)).max(0.0);
                    }
                }
                *cell = sum / (k * k) as f32 * omega;
            }
        });
        let total: f32 = w.iter().sum::<f32>().max(1e-30);
        let mut solid = vec![0f32; nt * np];
        for i in 0..nt {
            let t0 = PI * i as f32 / nt as f32;
            let t1 = PI * (i + 1) as f32 / nt as f32;
            for j in 0..np {
                solid[i * np + j] = (t0.cos() - t1.cos()) * dphi;
                w[i * np + j] += 0.01 * total * solid[i * np + j] / (4.0 * PI);
            }
        }
        let total: f32 = w.iter().sum();
        let mut rows = vec![0f32; nt + 1];
        let mut cols = vec![0f32; nt * (np + 1)];
        for i in 0..nt {
            let row = &w[i * np..(i + 1) * np];
            let s: f32 = row.iter().sum();
            rows[i + 1] = rows[i] + s / total;
            let c = &mut cols[i * (np + 1)..(i + 1) * (np + 1)];
            for j in 0..np {
                c[j + 1] = c[j] + if s > 0.0 { row[j] / s } else { 1.0 / np as f32 };
            }
            c[np] = 1.0;
        }
        rows[nt] = 1.0;
        let density = (0..nt * np).map(|k| w[k] / total / solid[k]).collect();
        DirectionTable {
            nt,
            np,
            rows,
            cols,
            density,
        }
    }

    /// A direction and its density per steradian.
    pub fn sample(&self, u: f32, v: f32) -> (V3, f32) {
        let (i, ti) = cdf_pick(&self.rows, u);
        let (j, tj) = cdf_pick(&self.cols[i * (self.np + 1)..(i + 1) * (self.np + 1)], v);
        let c0 = (PI * i as f32 / self.nt as f32).cos();
        let c1 = (PI * (i + 1) as f32 / self.nt as f32).cos();
        let ct = c0 + (c1 - c0) * ti;
        let st = (1.0 - ct * ct).max(0.0).sqrt();
        let phi = (j as f32 + tj) * 2.0 * PI / self.np as f32;
        let d = v3(st * phi.cos(), st * phi.sin(), ct);
        // The density of the cell `pdf` finds the direction in: at a cell's edge rounding
        // can put it in the neighbour, and light sampling and MIS must agree.
        (d, self.pdf(d))
    }

    /// Density per steradian of a unit direction.
    pub fn pdf(&self, d: V3) -> f32 {
        let theta = d.z.clamp(-1.0, 1.0).acos();
        let phi = d.y.atan2(d.x).rem_euclid(2.0 * PI);
        let i = ((theta / PI * self.nt as f32) as usize).min(self.nt - 1);
        let j = ((phi / (2.0 * PI) * self.np as f32) as usize).min(self.np - 1);
        self.density[i * self.np + j]
    }
}

/// Uniform direction inside a cone around `axis` with its density.
pub fn sample_cone(axis: V3, cos_max: f32, u: f32, v: f32) -> V3 {
    let ct = 1.0 - u * (1.0 - cos_max);
    let st = (1.0 - ct * ct).max(0.0).sqrt();
    let phi = 2.0 * PI * v;
    let (t, b) = axis.frame();
    t * (st * phi.cos()) + b * (st * phi.sin()) + axis * ct
}

/// Power-proportional choice among emitters.
#[derive(Debug, Clone, Default)]
pub struct PowerTable {
    cdf: Vec<f32>,
}

impl PowerTable {
    /// From powers (all zero → uniform).
    pub fn new(powers: &[f32]) -> PowerTable {
        let total: f32 = powers.iter().map(|p| p.max(0.0)).sum();
        let mut cdf = Vec::with_capacity(powers.len() + 1);
        cdf.push(0.0);
        let mut acc = 0.0;
        for p in powers {
            acc += if total > 0.0 {
                p.max(0.0) / total
            } else {
                1.0 / powers.len() as f32
            };
            cdf.push(acc);
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        PowerTable { cdf }
    }
    /// Index and its probability.
    pub fn pick(&self, u: f32) -> Option<(usize, f32)> {
        if self.cdf.len() < 2 {
            return None;
        }
        let (i, _) = cdf_pick(&self.cdf, u);
        Some((i, self.prob(i)))
    }
    /// Probability of index `i`.
    pub fn prob(&self, i: usize) -> f32 {
        self.cdf[i + 1] - self.cdf[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_table_density_integrates_to_one_and_matches_samples() {
        let t = DirectionTable::new(16, 32, |d| 1.0 + 5.0 * d.z.max(0.0));
        let mut integral = 0.0f64;
        let n = 200;
        for i in 0..n {
            for j in 0..n {
                let ct = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
                let phi = 2.0 * PI * (j as f32 + 0.5) / n as f32;
                let st = (1.0 - ct * ct).sqrt();
                let d = v3(st * phi.cos(), st * phi.sin(), ct);
                integral += t.pdf(d) as f64 * (4.0 * std::f64::consts::PI / (n * n) as f64);
            }
        }
        assert!((integral - 1.0).abs() < 0.01, "{integral}");
        for k in 0..100 {
            let (d, p) = t.sample((k as f32 + 0.5) / 100.0, (k as f32 * 0.618_034).fract());
            assert!((d.length() - 1.0).abs() < 1e-4);
            assert!((p - t.pdf(d)).abs() <= 1e-3 * p, "{p} vs {}", t.pdf(d));
        }
    }

    #[test]
    fn power_table_picks_in_proportion() {
        let t = PowerTable::new(&[1.0, 3.0]);
        assert_eq!(t.pick(0.2).unwrap().0, 0);
        assert_eq!(t.pick(0.3).unwrap().0, 1);
        assert!((t.prob(1) - 0.75).abs() < 1e-6);
    }
}
