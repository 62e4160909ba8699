//! The irradiance cache proper: records of indirect irradiance with their validity
//! radii and gradients, Ward's error measure and interpolation (Ward, Rubinstein &
//! Clear 1988, "A Ray Tracing Solution for Diffuse Interreflection"), gradient
//! extrapolation (Ward & Heckbert 1992), radius bounds from Radiance's `-ar`, the
//! gradient limit on the radius, and neighbour clamping of radii (Křivánek et al.
//! 2006, "Making radiance and irradiance caching practical").
//!
//! Lookup uses a hierarchy of hashed uniform grids, one per power-of-two cell size:
//! a record lives in the one cell of the finest level whose cells are at least twice
//! its reach, so a query visits at most eight cells per occupied level.

use super::hemisphere::{apply_gradient, HemisphereEstimate};
use super::AmbientParams;
use crate::math::V3;
use rustc_hash::FxHashMap;

/// One cached value of indirect irradiance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmbientRecord {
    /// Position and unit surface normal.
    pub p: V3,
    pub n: V3,
    /// Indirect irradiance (W/m², rendering-space RGB).
    pub e: V3,
    /// Validity radius R: the position term of the error is |P − Pᵢ| / R.
    pub radius: f32,
    /// Rotational and translational gradients, per colour channel.
    pub rotational: [V3; 3],
    pub translational: [V3; 3],
}

/// Ward's error of using a record at `p` with normal `n`:
/// ε = |P − Pᵢ| / Rᵢ + √(1 − N·Nᵢ); `None` when the record lies in front of `p`
/// (Ward 1988: (P − Pᵢ)·(N + Nᵢ)/2 < 0, with a tolerance of 1 % of the radius).
pub fn ward_error(r: &AmbientRecord, p: V3, n: V3) -> Option<f32> {
    let d = p - r.p;
    if d.dot(n + r.n) * 0.5 < -0.01 * r.radius {
        return None;
    }
    let cos = n.dot(r.n).min(1.0);
    if cos <= 0.0 {
        return None;
    }
    Some(d.length() / r.radius + (1.0 - cos).max(0.0).sqrt())
}

/// The interpolation weight of a record with error `eps` at accuracy `a`:
/// Ward's 1/ε, less 1/a so that it falls to zero at the edge of the record's reach
/// instead of jumping there; zero outside (ε ≥ a).
pub fn ward_weight(eps: f32, a: f32) -> f32 {
    if eps >= a {
        return 0.0;
    }
    1.0 / eps.max(1e-4) - 1.0 / a
}

/// The record's value extrapolated to `p`, `n` by its gradients (never below zero).
pub fn extrapolate(r: &AmbientRecord, p: V3, n: V3) -> V3 {
    let e = r.e
        + apply_gradient(&r.rotational, r.n.cross(n))
        + apply_gradient(&r.translational, p - r.p);
    e.max(V3::ZERO)
}

/// Grid key: level and cell coordinates.
type Cell = (u8, i32, i32, i32);

/// A set of records with their lookup structure.
#[derive(Debug, Clone)]
pub struct AmbientCache {
    pub params: AmbientParams,
    /// Radius bounds from `-ar` and the scene size (Radiance's `minarad`, `maxarad`).
    pub min_radius: f32,
    pub max_radius: f32,
    records: Vec<AmbientRecord>,
    /// Per record: the level it is filed under.
    filed_at: Vec<u8>,
    cells: FxHashMap<Cell, Vec<u32>>,
    /// Levels holding at least one record (bit k: level k).
    occupied: u64,
    /// Cell size of level 0.
    base: f32,
}

/// Levels of the grid hierarchy.
const LEVELS: u32 = 48;

impl AmbientCache {
    /// An empty cache for a scene whose bounding cube has side `scene_size`.
    pub fn new(params: AmbientParams, scene_size: f32) -> AmbientCache {
        let size = if scene_size.is_finite() && scene_size > 0.0 {
            scene_size
        } else {
            1.0
        };
        // Radiance's setambres: minarad = size / ar, maxarad = 64 minarad, at most
        // 0.2 size; without -ar the smallest radius is only a numerical floor.
        let (min_radius, max_radius) = if params.resolution > 0 {
            let lo = size / params.resolution as f32;
            (lo, (64.0 * lo).min(0.2 * size))
        } else {
            (1e-5 * size, 0.2 * size)
        };
        AmbientCache {
            params,
            min_radius,
            max_radius: max_radius.max(min_radius),
            records: Vec::new(),
            filed_at: Vec::new(),
            cells: FxHashMap::default(),
            occupied: 0,
            base: size * 1e-6,
        }
    }

    /// The records, in the order they were added.
    pub fn records(&self) -> &[AmbientRecord] {
        &self.records
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Is the cache empty?
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Bytes the records and their index hold.
    pub fn memory_bytes(&self) -> usize {
        let rec = std::mem::size_of::<AmbientRecord>() + 1 + 4;
        self.records.capacity() * rec
            + self.cells.len() * (std::mem::size_of::<Cell>() + std::mem::size_of::<Vec<u32>>() + 8)
    }

    /// The validity radius for a new record from its hemisphere estimate: the harmonic
    /// mean distance, no larger than the gradient allows (a full step of R changes the
    /// value by at most its own size), within the `-ar` bounds.
    pub fn radius_for(&self, est: &HemisphereEstimate) -> f32 {
        let mut r = est.harmonic_distance;
        let lum = est.irradiance.average();
        let g = (est.translational[0] + est.translational[1] + est.translational[2]) * (1.0 / 3.0);
        let gl = g.length();
        if gl > 0.0 && lum > 0.0 {
            r = r.min(lum / gl);
        }
        if !r.is_finite() {
            r = self.max_radius;
        }
        r.clamp(self.min_radius, self.max_radius)
    }

    /// How far a record of radius `r` reaches (where its position error alone is `a`).
    fn reach(&self, r: f32) -> f32 {
        self.params.accuracy * r
    }

    fn level_for(&self, reach: f32) -> u8 {
        let mut level = 0u32;
        let mut c = self.base;
        while c < 2.0 * reach && level + 1 < LEVELS {
            c *= 2.0;
            level += 1;
        }
        level as u8
    }

    fn cell_size(&self, level: u8) -> f32 {
        self.base * (1u64 << level) as f32
    }

    fn cell_of(&self, level: u8, p: V3) -> Cell {
        let c = self.cell_size(level);
        let f = |x: f32| (x / c).floor().clamp(i32::MIN as f32, i32::MAX as f32) as i32;
        (level, f(p.x), f(p.y), f(p.z))
    }

    /// Calls `f` with the index of every record that may reach `p`.
    fn candidates(&self, p: V3, mut f: impl FnMut(usize)) {
        let mut levels = self.occupied;
        while levels != 0 {
            let level = levels.trailing_zeros() as u8;
            levels &= levels - 1;
            let half = 0.5 * self.cell_size(level);
            let lo = self.cell_of(level, p - V3::splat(half));
            let hi = self.cell_of(level, p + V3::splat(half));
            for ix in lo.1..=hi.1 {
                for iy in lo.2..=hi.2 {
                    for iz in lo.3..=hi.3 {
                        if let Some(list) = self.cells.get(&(level, ix, iy, iz)) {
                            for &i in list {
                                f(i as usize);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Interpolated indirect irradiance at `p` with unit normal `n`, or `None` when no
    /// record is valid there (error below the accuracy `-aa`).
    pub fn lookup(&self, p: V3, n: V3) -> Option<V3> {
        let a = self.params.accuracy;
        let mut sum = V3::ZERO;
        let mut wsum = 0.0f32;
        self.candidates(p, |i| {
            let r = &self.records[i];
            if let Some(eps) = ward_error(r, p, n) {
                let w = ward_weight(eps, a);
                if w > 0.0 {
                    sum += extrapolate(r, p, n) * w;
                    wsum += w;
                }
            }
        });
        (wsum > 0.0).then(|| sum / wsum)
    }

    /// Is some record valid at `p`, `n`?
    pub fn covers(&self, p: V3, n: V3) -> bool {
        let a = self.params.accuracy;
        let mut found = false;
        self.candidates(p, |i| {
            if !found {
                if let Some(eps) = ward_error(&self.records[i], p, n) {
                    found = eps < a;
                }
            }
        });
        found
    }

    /// Adds a record, clamping its radius by each neighbour that reaches its position
    /// (R ≤ Rⱼ + |P − Pⱼ|), and files it in the grid. Records already in the cache keep
    /// their radius, so a point found covered stays covered.
    pub fn insert(&mut self, mut rec: AmbientRecord) {
        rec.radius = rec.radius.clamp(self.min_radius, self.max_radius);
        let reach = self.reach(rec.radius);
        let mut near = Vec::new();
        self.candidates(rec.p, |i| near.push(i));
        for i in near {
            let other = &mut self.records[i];
            let d = (other.p - rec.p).length();
            if d < self.params.accuracy * (other.radius + rec.radius) {
                rec.radius = rec.radius.min((other.radius + d).max(self.min_radius));
            }
        }
        let level = self.level_for(reach);
        let cell = self.cell_of(level, rec.p);
        let id = self.records.len() as u32;
        self.records.push(rec);
        self.filed_at.push(level);
        self.cells.entry(cell).or_default().push(id);
        self.occupied |= 1u64 << level;
    }

    /// Adds records in order, leaving out each one a record already in the cache
    /// covers at its own position; returns how many were added.
    pub fn insert_uncovered(&mut self, recs: impl IntoIterator<Item = AmbientRecord>) -> usize {
        let mut added = 0;
        for r in recs {
            if !self.covers(r.p, r.n) {
                self.insert(r);
                added += 1;
            }
        }
        added
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::v3;

    fn params(a: f32) -> AmbientParams {
        AmbientParams {
            accuracy: a,
            ..AmbientParams::default()
        }
    }

    fn record(p: V3, n: V3, e: f32, radius: f32) -> AmbientRecord {
        AmbientRecord {
            p,
            n,
            e: V3::splat(e),
            radius,
            rotational: [V3::ZERO; 3],
            translational: [V3::ZERO; 3],
        }
    }

    #[test]
    fn ward_error_and_weight_by_hand() {
        let r = record(V3::ZERO, v3(0.0, 0.0, 1.0), 1.0, 2.0);
        // 0.2 m away in the plane: 0.2 / 2 = 0.1; normals equal.
        let e = ward_error(&r, v3(0.2, 0.0, 0.0), v3(0.0, 0.0, 1.0)).unwrap();
        assert!((e - 0.1).abs() < 1e-6);
        // Normal tilted by 60°: sqrt(1 - 0.5) = 0.7071.
        let n = v3(60f32.to_radians().sin(), 0.0, 60f32.to_radians().cos());
        let e = ward_error(&r, V3::ZERO, n).unwrap();
        assert!((e - 0.5f32.sqrt()).abs() < 1e-5);
        // Weight 1/ε − 1/a: ε = 0.1, a = 0.2 → 10 − 5.
        assert!((ward_weight(0.1, 0.2) - 5.0).abs() < 1e-5);
        assert_eq!(ward_weight(0.2, 0.2), 0.0);
        assert_eq!(ward_weight(0.3, 0.2), 0.0);
        // A record in front of the point (the point lies behind its surface) is left
        // out.
        assert!(ward_error(&r, v3(0.0, 0.0, -0.5), v3(0.0, 0.0, 1.0)).is_none());
        // Facing away.
        assert!(ward_error(&r, V3::ZERO, v3(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn lookup_interpolates_between_records_and_stops_at_their_reach() {
        let mut c = AmbientCache::new(params(0.2), 10.0);
        let n = v3(0.0, 0.0, 1.0);
        c.insert(record(V3::ZERO, n, 1.0, 1.0));
        c.insert(record(v3(0.3, 0.0, 0.0), n, 3.0, 1.0));
        // Halfway: equal weights.
        let mid = c.lookup(v3(0.15, 0.0, 0.0), n).unwrap();
        assert!((mid.x - 2.0).abs() < 1e-4, "{mid:?}");
        // At the first record: its weight dominates.
        let at = c.lookup(v3(0.0, 0.0, 0.0), n).unwrap();
        assert!(at.x < 1.01);
        // Far away: nothing.
        assert!(c.lookup(v3(5.0, 0.0, 0.0), n).is_none());
        assert!(!c.covers(v3(0.0, 0.75, 0.0), n));
        assert!(c.covers(v3(0.0, 0.1, 0.0), n));
    }

    #[test]
    fn a_new_record_is_clamped_by_the_neighbours_that_reach_it() {
        let mut c = AmbientCache::new(params(0.5), 100.0);
        let n = v3(0.0, 0.0, 1.0);
        // Reach 0.5 × 3 = 1.5: it reaches the origin, 1 m away.
        c.insert(record(v3(1.0, 0.0, 0.0), n, 1.0, 3.0));
        c.insert(record(V3::ZERO, n, 1.0, 10.0));
        assert!(
            (c.records()[1].radius - 4.0).abs() < 1e-5,
            "{}",
            c.records()[1].radius
        );
        // Records already placed keep their radius (placement relies on it: a point
        // found covered stays covered).
        assert!((c.records()[0].radius - 3.0).abs() < 1e-5);
        // A far record is not clamped.
        c.insert(record(v3(50.0, 0.0, 0.0), n, 1.0, 10.0));
        assert!((c.records()[2].radius - 10.0).abs() < 1e-5);
    }

    #[test]
    fn radius_bounds_follow_ambient_resolution() {
        let p = AmbientParams {
            resolution: 100,
            ..AmbientParams::default()
        };
        let c = AmbientCache::new(p, 10.0);
        assert!((c.min_radius - 0.1).abs() < 1e-6);
        assert!((c.max_radius - 2.0).abs() < 1e-6); // min(6.4, 0.2 × 10)
        let p = AmbientParams {
            resolution: 1000,
            ..AmbientParams::default()
        };
        let c = AmbientCache::new(p, 10.0);
        assert!((c.max_radius - 0.64).abs() < 1e-5);
    }

    #[test]
    fn many_records_are_all_found() {
        let mut c = AmbientCache::new(params(0.3), 10.0);
        let n = v3(0.0, 0.0, 1.0);
        let mut k = 0u32;
        for i in 0..40 {
            for j in 0..40 {
                let r = 0.05 + 0.02 * ((i * 7 + j * 3) % 5) as f32;
                c.insert(record(v3(i as f32 * 0.1, j as f32 * 0.1, 0.0), n, 1.0, r));
                k += 1;
            }
        }
        assert_eq!(c.len(), k as usize);
        // Every record covers its own position (brute force agrees with the grid).
        for r in c.records().to_vec() {
            assert!(c.covers(r.p, r.n));
        }
        for q in [
            v3(0.33, 1.27, 0.0),
            v3(2.05, 3.99, 0.0),
            v3(-0.01, 0.0, 0.0),
        ] {
            let brute = c
                .records()
                .iter()
                .any(|r| ward_error(r, q, n).is_some_and(|e| e < 0.3));
            assert_eq!(brute, c.covers(q, n), "{q:?}");
        }
    }
}
