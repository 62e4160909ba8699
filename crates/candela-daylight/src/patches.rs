//! Sky subdivisions: Tregenza's 145 patches (Tregenza 1987, "Subdivision of the sky
//! hemisphere for luminance measurements", Lighting Res. Technol. 19(1)) and Reinhart's
//! subdivisions of them by a factor MF, numbered exactly as Radiance's `reinhart.cal`
//! (`rbin`), `tregenza.cal` (`tbin`) and gendaymtx's `rh_init()` number them.
//!
//! * Index 0 is the ground (every direction with altitude below 0), solid angle 2π.
//! * Then 7·MF bands of equal altitude width α = 90° / (7·MF + 0.5), from the horizon up;
//!   band `r` holds MF · (30, 30, 24, 24, 18, 12, 6)\[r / MF\] patches of equal azimuth
//!   width, the first centred on north (+y) and the rest following towards east (+x), i.e.
//!   azimuth measured from north through east (the man page of gendaymtx says "west";
//!   its code, `reinhart.cal` and `tregenza.cal` go east).
//! * Last, the zenith cap above altitude 90° − α/2 (one patch).
//!
//! That is 144·MF² + 2 indices (146 for MF = 1: Tregenza's 145 plus the ground). Patch
//! centres are gendaymtx's: the middle altitude of the band (the pole for the cap) and the
//! azimuth of the patch's middle. Directions: x east, y north, z up.

use std::f64::consts::PI;

/// Tregenza's patches per band, horizon first.
const TREGENZA_ROWS: [usize; 7] = [30, 30, 24, 24, 18, 12, 6];

/// Largest subdivision accepted (gendaymtx takes any; 2306 patches at MF = 4 are common,
/// MF = 64 already makes 590 000).
pub const MAX_SUBDIVISION: u32 = 64;

/// Errors of [`SkyPatches::reinhart`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatchError {
    /// MF outside 1..=[`MAX_SUBDIVISION`].
    #[error("sky subdivision MF must be 1..={MAX_SUBDIVISION} (got {0})")]
    Subdivision(u32),
}

/// What a patch is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PatchKind {
    /// Index 0: every direction below the horizon.
    Ground,
    /// A patch of an altitude band.
    Band,
    /// The last index: the cap around the zenith.
    ZenithCap,
}

/// One patch of a [`SkyPatches`] subdivision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    /// Index in gendaymtx's row order (0 the ground).
    pub index: usize,
    /// Ground, band patch or zenith cap.
    pub kind: PatchKind,
    /// Band number from the horizon (0..7·MF); 7·MF for the cap, none for the ground.
    pub band: Option<usize>,
    /// Altitude range, radians (−π/2..0 for the ground).
    pub altitude: (f64, f64),
    /// Azimuth range from north towards east, radians (the first patch of a band starts
    /// at minus half its width; the ground and cap span 0..2π).
    pub azimuth: (f64, f64),
    /// Centre direction (unit vector, x east, y north, z up) as gendaymtx places it.
    pub centre: [f64; 3],
    /// Altitude of the centre, radians (the middle of the band; ±π/2 for cap and ground).
    pub centre_altitude: f64,
    /// Azimuth of the centre from north towards east, radians (0 for cap and ground).
    pub centre_azimuth: f64,
    /// Exact solid angle, sr.
    pub solid_angle: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Band {
    first: usize,
    count: usize,
}

/// A Reinhart subdivision MF of the Tregenza sky (MF = 1 is Tregenza's), with the ground.
#[derive(Debug, Clone, PartialEq)]
pub struct SkyPatches {
    mf: u32,
    alpha: f64,
    bands: Vec<Band>,
    len: usize,
    /// Every patch, computed once.
    table: Vec<Patch>,
}

/// Unit vector for an altitude and an azimuth from north towards east (gendaymtx's
/// `vector()` macro).
pub fn direction(altitude: f64, azimuth: f64) -> [f64; 3] {
    let c = altitude.cos();
    [c * azimuth.sin(), c * azimuth.cos(), altitude.sin()]
}

impl SkyPatches {
    /// The Tregenza sky: 145 patches and the ground (`tregenza.cal`, gendaymtx `-m 1`).
    pub fn tregenza() -> SkyPatches {
        Self::build(1)
    }

    /// Reinhart's subdivision MF (`reinhart.cal` with `MF`, gendaymtx `-m MF`).
    pub fn reinhart(mf: u32) -> Result<SkyPatches, PatchError> {
        if !(1..=MAX_SUBDIVISION).contains(&mf) {
            return Err(PatchError::Subdivision(mf));
        }
        Ok(Self::build(mf))
    }

    fn build(mf: u32) -> SkyPatches {
        let m = mf as usize;
        let alpha = (PI / 2.0) / (7.0 * mf as f64 + 0.5);
        let mut bands = Vec::with_capacity(7 * m);
        let mut first = 1;
        for r in 0..7 * m {
            let count = TREGENZA_ROWS[r / m] * m;
            bands.push(Band { first, count });
            first += count;
        }
        let mut p = SkyPatches {
            mf,
            alpha,
            bands,
            len: first + 1,
            table: Vec::new(),
        };
        p.table = (0..p.len).filter_map(|i| p.compute(i)).collect();
        p
    }

    /// The subdivision factor MF.
    pub fn subdivision(&self) -> u32 {
        self.mf
    }

    /// Number of indices, ground and zenith cap included (144·MF² + 2).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never true: there is always the ground and the cap.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Altitude width of a band, radians: (π/2) / (7·MF + 0.5).
    pub fn band_width(&self) -> f64 {
        self.alpha
    }

    /// Number of altitude bands below the cap (7·MF).
    pub fn band_count(&self) -> usize {
        self.bands.len()
    }

    /// Index of the zenith cap (the last one).
    pub fn zenith_index(&self) -> usize {
        self.len - 1
    }

    /// The band of a sky index and its position in the band.
    fn locate(&self, index: usize) -> Option<(usize, usize)> {
        if index == 0 || index >= self.len - 1 {
            return None;
        }
        // Bands are few (7·MF): a binary search on their first index.
        let r = self.bands.partition_point(|b| b.first <= index) - 1;
        Some((r, index - self.bands[r].first))
    }

    /// The patch at `index`, `None` past the end.
    pub fn patch(&self, index: usize) -> Option<Patch> {
        self.table.get(index).copied()
    }

    fn compute(&self, index: usize) -> Option<Patch> {
        if index >= self.len {
            return None;
        }
        let a = self.alpha;
        if index == 0 {
            return Some(Patch {
                index,
                kind: PatchKind::Ground,
                band: None,
                altitude: (-PI / 2.0, 0.0),
                azimuth: (0.0, 2.0 * PI),
                centre: [0.0, 0.0, -1.0],
                centre_altitude: -PI / 2.0,
                centre_azimuth: 0.0,
                solid_angle: 2.0 * PI,
            });
        }
        if index == self.len - 1 {
            return Some(Patch {
                index,
                kind: PatchKind::ZenithCap,
                band: Some(self.bands.len()),
                altitude: (self.bands.len() as f64 * a, PI / 2.0),
                azimuth: (0.0, 2.0 * PI),
                centre: [0.0, 0.0, 1.0],
                centre_altitude: PI / 2.0,
                centre_azimuth: 0.0,
                solid_angle: 2.0 * PI * (1.0 - (0.5 * a).cos()),
            });
        }
        let (r, j) = self.locate(index)?;
        let n = self.bands[r].count as f64;
        let (lo, hi) = (a * r as f64, a * (r + 1) as f64);
        let azi = 2.0 * PI * j as f64 / n;
        let half = PI / n;
        Some(Patch {
            index,
            kind: PatchKind::Band,
            band: Some(r),
            altitude: (lo, hi),
            azimuth: (azi - half, azi + half),
            centre: direction(a * (r as f64 + 0.5), azi),
            centre_altitude: a * (r as f64 + 0.5),
            centre_azimuth: azi,
            solid_angle: 2.0 * PI * (hi.sin() - lo.sin()) / n,
        })
    }

    /// Centre direction of a patch (gendaymtx's `rh_vector`); `None` past the end.
    pub fn centre(&self, index: usize) -> Option<[f64; 3]> {
        self.patch(index).map(|p| p.centre)
    }

    /// Exact solid angle of a patch, sr; `None` past the end.
    pub fn solid_angle(&self, index: usize) -> Option<f64> {
        self.patch(index).map(|p| p.solid_angle)
    }

    /// All patches in index order.
    pub fn iter(&self) -> impl Iterator<Item = Patch> + '_ {
        self.table.iter().copied()
    }

    /// All patches in index order, as a slice.
    pub fn as_slice(&self) -> &[Patch] {
        &self.table
    }

    /// The patch a direction falls in, as `reinhart.cal`'s `rbin` (and `tregenza.cal`'s
    /// `tbin` for MF = 1) computes it: ground for altitude < 0, band ⌊altitude / α⌋, the cap
    /// from band 7·MF up, azimuth bins centred on j·360°/n from north towards east (an
    /// azimuth within 0.0001° below the end of the circle wraps to 0, as the `.cal` files
    /// do). The direction need not be normalised; `None` for a zero or non-finite vector.
    pub fn index_of(&self, d: [f64; 3]) -> Option<usize> {
        // Scaled by the largest component first, so huge or tiny vectors work too.
        let m = d[0].abs().max(d[1].abs()).max(d[2].abs());
        if !m.is_finite() || m == 0.0 || d.iter().any(|v| v.is_nan()) {
            return None;
        }
        let d = [d[0] / m, d[1] / m, d[2] / m];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let dz = (d[2] / len).clamp(-1.0, 1.0);
        let alt = dz.asin().to_degrees();
        if alt < 0.0 {
            return Some(0);
        }
        let row = (alt / self.alpha.to_degrees()).floor() as usize;
        if row >= self.bands.len() {
            return Some(self.len - 1);
        }
        let mut azi = d[0].atan2(d[1]).to_degrees();
        if azi < 0.0 {
            azi += 360.0;
        }
        let band = &self.bands[row];
        let inc = 360.0 / band.count as f64;
        let j = if 359.9999 - 0.5 * inc - azi > 0.0 {
            (((azi + 0.5 * inc) / inc).floor() as usize).min(band.count - 1)
        } else {
            0
        };
        Some(band.first + j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_match_gendaymtx() {
        assert_eq!(SkyPatches::tregenza().len(), 146);
        for mf in 1..=6u32 {
            let p = SkyPatches::reinhart(mf).unwrap();
            assert_eq!(p.len(), 144 * (mf * mf) as usize + 2);
        }
        assert_eq!(SkyPatches::reinhart(4).unwrap().len(), 2306);
        assert!(SkyPatches::reinhart(0).is_err());
        assert!(SkyPatches::reinhart(MAX_SUBDIVISION + 1).is_err());
    }

    #[test]
    fn solid_angles_sum_to_two_pi() {
        for mf in 1..=6 {
            let p = SkyPatches::reinhart(mf).unwrap();
            let sky: f64 = p.iter().skip(1).map(|q| q.solid_angle).sum();
            assert!((sky / (2.0 * PI) - 1.0).abs() < 1e-12, "MF {mf}: {sky}");
            assert_eq!(p.solid_angle(0), Some(2.0 * PI));
        }
    }

    #[test]
    fn solid_angles_match_numerical_integration() {
        // Each band patch: ∫∫ cos(alt) d alt d azi over its ranges, by the midpoint rule.
        let p = SkyPatches::reinhart(2).unwrap();
        for q in p.iter().filter(|q| q.kind == PatchKind::Band).step_by(37) {
            let n = 2000;
            let h = (q.altitude.1 - q.altitude.0) / n as f64;
            let s: f64 = (0..n)
                .map(|i| (q.altitude.0 + (i as f64 + 0.5) * h).cos() * h)
                .sum::<f64>()
                * (q.azimuth.1 - q.azimuth.0);
            assert!((s / q.solid_angle - 1.0).abs() < 1e-6, "{q:?}");
        }
    }

    #[test]
    fn centre_round_trip() {
        for mf in 1..=6 {
            let p = SkyPatches::reinhart(mf).unwrap();
            for q in p.iter() {
                assert_eq!(p.index_of(q.centre), Some(q.index), "MF {mf} {q:?}");
                let n: f64 = q.centre.iter().map(|x| x * x).sum();
                assert!((n - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn tregenza_cal_numbering() {
        // tregenza.cal: patch 1 due north at the horizon, 2 towards the east, 30 the last of
        // the first row; 31 starts row 2; 145 the zenith.
        let p = SkyPatches::tregenza();
        let north = direction(6f64.to_radians(), 0.0);
        let east_of_north = direction(6f64.to_radians(), 12f64.to_radians());
        let west_of_north = direction(6f64.to_radians(), -12f64.to_radians());
        assert_eq!(p.index_of(north), Some(1));
        assert_eq!(p.index_of(east_of_north), Some(2));
        assert_eq!(p.index_of(west_of_north), Some(30));
        assert_eq!(p.index_of(direction(18f64.to_radians(), 0.0)), Some(31));
        // 61 + tazi(15) for 24..36 degrees; 85 for 36..48; 109 for 48..60; 127; 139.
        assert_eq!(
            p.index_of(direction(30f64.to_radians(), 90f64.to_radians())),
            Some(61 + 6)
        );
        assert_eq!(p.index_of(direction(40f64.to_radians(), 0.0)), Some(85));
        assert_eq!(p.index_of(direction(50f64.to_radians(), 0.0)), Some(109));
        assert_eq!(p.index_of(direction(65f64.to_radians(), 0.0)), Some(127));
        assert_eq!(p.index_of(direction(80f64.to_radians(), 0.0)), Some(139));
        assert_eq!(p.index_of([0.0, 0.0, 1.0]), Some(145));
        assert_eq!(p.index_of([0.3, 0.2, -0.1]), Some(0));
        assert_eq!(p.index_of([0.0, 0.0, 0.0]), None);
        assert_eq!(p.index_of([f64::NAN, 0.0, 1.0]), None);
        assert_eq!(p.index_of([0.0, 0.0, f64::INFINITY]), None);
        assert_eq!(p.index_of([0.0, 1e300, 1e299]), p.index_of([0.0, 1.0, 0.1]));
        assert_eq!(
            p.index_of([0.0, 1e-300, 1e-301]),
            p.index_of([0.0, 1.0, 0.1])
        );
        // Same bins as tregenza.cal's formula, on a grid of directions.
        let tbin = |d: [f64; 3]| -> usize {
            let alt = d[2].asin().to_degrees();
            let mut azi = d[0].atan2(d[1]).to_degrees();
            if azi < 0.0 {
                azi += 360.0;
            }
            let tazi = |inc: f64| {
                if 359.9999 - 0.5 * inc - azi > 0.0 {
                    ((azi + 0.5 * inc) / inc).floor() as usize
                } else {
                    0
                }
            };
            if alt < 0.0 {
                return 0;
            }
            match (alt / 12.0).floor() as usize {
                0 => 1 + tazi(12.0),
                1 => 31 + tazi(12.0),
                2 => 61 + tazi(15.0),
                3 => 85 + tazi(15.0),
                4 => 109 + tazi(20.0),
                5 => 127 + tazi(30.0),
                6 => 139 + tazi(60.0),
                _ => 145,
            }
        };
        for i in 0..90 {
            for k in 0..72 {
                let d = direction(
                    (i as f64 + 0.37).to_radians(),
                    (k as f64 * 5.0 + 0.21).to_radians(),
                );
                assert_eq!(p.index_of(d), Some(tbin(d)), "{i} {k}");
            }
        }
    }

    #[test]
    fn patch_bounds_contain_directions() {
        let p = SkyPatches::reinhart(3).unwrap();
        for q in p.iter().filter(|q| q.kind == PatchKind::Band) {
            // Points just inside each corner land in the patch (1e-5 rad is more than the
            // 0.0001 degree sliver below the end of the circle that the .cal files wrap).
            let e = 1e-5;
            for (alt, azi) in [
                (q.altitude.0 + e, q.azimuth.0 + e),
                (q.altitude.1 - e, q.azimuth.1 - e),
                (q.altitude.0 + e, q.azimuth.1 - e),
            ] {
                assert_eq!(p.index_of(direction(alt, azi)), Some(q.index), "{q:?}");
            }
        }
        assert_eq!(p.patch(p.len()), None);
        assert_eq!(p.centre(p.len()), None);
        // The sliver: within 0.0001 degree below 360 - half a patch, reinhart.cal says 0.
        let last = p.patch(90).unwrap();
        let d = direction(last.centre_altitude, last.azimuth.1 - 1e-7);
        assert_eq!(p.index_of(d), Some(1));
    }
}
