//! Environment maps as light (seed course notes VI, "Image-based Techniques": a light
//! probe placed as the scene's environment, sampled for illumination and seen in the
//! background; Debevec 1998). The map is a latitude-longitude picture of radiance in the
//! rendering space; the environment samples it in proportion to its luminance (a
//! piecewise-constant density over the sphere, pbrt's image infinite light idea) and,
//! indoors, through the windows (the renderer's portal sampling).
//!
//! Convention (shared with `candela probe`): world directions x east, y north, z up; in a
//! W × H map (W = 2H, top row first) pixel (i, j) has azimuth φ = 2π (i + 0.5)/W from
//! north (+y) towards east (+x) and polar angle θ = π (j + 0.5)/H from the zenith: the top
//! row is the zenith, the left edge north, the middle south. A rotation turns the map
//! about +z, counter-clockwise seen from above.

use crate::math::{v3, V3};

/// A latitude-longitude radiance map in rendering-space RGB (Radiance units, W/sr/m²).
#[derive(Debug, Clone)]
pub struct EnvMap {
    width: usize,
    height: usize,
    texels: Vec<V3>,
    /// cos and sin of the rotation about +z.
    rotation: (f32, f32),
}

/// Why a map cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EnvMapError {
    /// Not a 2:1 picture.
    #[error("an environment map must be a 2:1 latitude-longitude picture (got {0} x {1})")]
    NotLatLong(usize, usize),
    /// A value that is not finite or is negative.
    #[error(
        "environment map pixel {x},{y} holds {value}: radiance must be finite and not negative"
    )]
    BadValue {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// The value.
        value: f32,
    },
}

impl EnvMap {
    /// Folds the map's size, texels and rotation into an FNV-1a 64 hash `h` (the
    /// ambient file's scene key).
    pub fn content_hash(&self, mut h: u64) -> u64 {
        let mut put = |x: u32| h = crate::ambient::fnv1a(&x.to_le_bytes(), h);
        put(self.width as u32);
        put(self.height as u32);
        for t in &self.texels {
            put(t.x.to_bits());
            put(t.y.to_bits());
            put(t.z.to_bits());
        }
        put(self.rotation.0.to_bits());
        put(self.rotation.1.to_bits());
        h
    }

    /// A map from `width × height` RGB texels (row-major, top row first), already in the
    /// rendering space and Radiance units, rotated by `rotation_deg` about +z.
    pub fn new(
        width: usize,
        height: usize,
        texels: Vec<V3>,
        rotation_deg: f64,
    ) -> Result<EnvMap, EnvMapError> {
        if height < 2 || width != 2 * height || texels.len() != width * height {
            return Err(EnvMapError::NotLatLong(width, height));
        }
        for (k, t) in texels.iter().enumerate() {
            for value in [t.x, t.y, t.z] {
                if !value.is_finite() || value < 0.0 {
                    return Err(EnvMapError::BadValue {
                        x: k % width,
                        y: k / width,
                        value,
                    });
                }
            }
        }
        let r = rotation_deg.to_radians();
        Ok(EnvMap {
            width,
            height,
            texels,
            rotation: (r.cos() as f32, r.sin() as f32),
        })
    }

    /// Map width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Map height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Radiance towards unit world direction `d` (bilinear, wrapping in azimuth).
    pub fn radiance(&self, d: V3) -> V3 {
        // Undo the map's rotation: the map direction that the world direction shows.
        let (c, s) = self.rotation;
        let x = c * d.x + s * d.y;
        let y = -s * d.x + c * d.y;
        let theta = d.z.clamp(-1.0, 1.0).acos();
        let phi = x.atan2(y).rem_euclid(2.0 * std::f32::consts::PI);
        let u = phi / (2.0 * std::f32::consts::PI) * self.width as f32 - 0.5;
        let v = theta / std::f32::consts::PI * self.height as f32 - 0.5;
        let (i0, fu) = (u.floor(), u - u.floor());
        let (j0, fv) = (v.floor(), v - v.floor());
        let w = self.width as i64;
        let col = |i: f32| (i as i64).rem_euclid(w) as usize;
        let row = |j: f32| (j.max(0.0) as usize).min(self.height - 1);
        let at = |i: f32, j: f32| self.texels[row(j) * self.width + col(i)];
        let top = at(i0, j0) * (1.0 - fu) + at(i0 + 1.0, j0) * fu;
        let bottom = at(i0, j0 + 1.0) * (1.0 - fu) + at(i0 + 1.0, j0 + 1.0) * fu;
        top * (1.0 - fv) + bottom * fv
    }

    /// The world direction of the centre of texel (i, j), for tests and quadratures.
    pub fn texel_direction(&self, i: usize, j: usize) -> V3 {
        let phi = 2.0 * std::f32::consts::PI * (i as f32 + 0.5) / self.width as f32;
        let theta = std::f32::consts::PI * (j as f32 + 0.5) / self.height as f32;
        let m = v3(
            theta.sin() * phi.sin(),
            theta.sin() * phi.cos(),
            theta.cos(),
        );
        let (c, s) = self.rotation;
        v3(c * m.x - s * m.y, s * m.x + c * m.y, m.z)
    }
}

/// A sun taken out of a map: a distant disc of uniform radiance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtractedSun {
    /// Unit direction of the disc's centre.
    pub direction: V3,
    /// Solid angle of the disc, sr (that of the texels it came from).
    pub solid_angle: f32,
    /// Radiance of the disc (rendering-space RGB, Radiance units).
    pub radiance: V3,
    /// Texels taken out.
    pub texels: usize,
}

impl EnvMap {
    /// Solid angle of a texel of row `j`.
    pub fn texel_solid_angle(&self, j: usize) -> f32 {
        let t0 = std::f32::consts::PI * j as f32 / self.height as f32;
        let t1 = std::f32::consts::PI * (j + 1) as f32 / self.height as f32;
        (t0.cos() - t1.cos()) * 2.0 * std::f32::consts::PI / self.width as f32
    }

    /// Takes the sun out of the map, as Radiance's mksource makes a distant source of a
    /// map's brightest region, so that sunlit scenes converge without fireflies: the
    /// connected texels around the brightest one that are brighter than both a tenth of it
    /// and 50 times the map's median become a disc of the same solid angle and the same
    /// flux above the ring of texels around them, whose mean colour fills them in. Nothing
    /// is taken when the region is not compact (over 0.01 sr, about a 6.5° cap: a bright
    /// sky, not a sun) or not much brighter than the rest. `luminance` weighs colours.
    pub fn extract_sun(&mut self, luminance: impl Fn(V3) -> f32) -> Option<ExtractedSun> {
        let (w, h) = (self.width, self.height);
        let lum: Vec<f32> = self.texels.iter().map(|&t| luminance(t)).collect();
        let (peak_at, peak) =
            lum.iter().enumerate().fold(
                (0, 0.0f32),
                |best, (k, &l)| if l > best.1 { (k, l) } else { best },
            );
        let mut sorted = lum.clone();
        let mid = sorted.len() / 2;
        let median = *sorted.select_nth_unstable_by(mid, f32::total_cmp).1;
        let threshold = (0.1 * peak).max(50.0 * median);
        if peak.is_nan() || peak <= threshold {
            return None;
        }
        // Flood fill from the peak (4-neighbours, wrapping in azimuth).
        let mut inside = vec![false; w * h];
        let mut stack = vec![peak_at];
        inside[peak_at] = true;
        let mut region = Vec::new();
        let mut omega = 0.0f32;
        while let Some(k) = stack.pop() {
            region.push(k);
            omega += self.texel_solid_angle(k / w);
            if omega > 0.01 {
                return None;
            }
            let (i, j) = (k % w, k / w);
            let mut next = vec![(i + 1) % w + j * w, (i + w - 1) % w + j * w];
            if j > 0 {
                next.push(k - w);
            }
            if j + 1 < h {
                next.push(k + w);
            }
            for n in next {
                if !inside[n] && lum[n] > threshold {
                    inside[n] = true;
                    stack.push(n);
                }
            }
        }
        // The ring of texels around the region: their mean colour fills it in.
        let mut ring = V3::ZERO;
        let mut ring_n = 0usize;
        for &k in &region {
            let (i, j) = (k % w, k / w);
            let mut around = vec![(i + 1) % w + j * w, (i + w - 1) % w + j * w];
            if j > 0 {
                around.push(k - w);
            }
            if j + 1 < h {
                around.push(k + w);
            }
            for n in around {
                if !inside[n] {
                    ring += self.texels[n];
                    ring_n += 1;
                }
            }
        }
        let fill = if ring_n > 0 {
            ring / ring_n as f32
        } else {
            V3::ZERO
        };
        let mut flux = V3::ZERO;
        let mut centre = V3::ZERO;
        for &k in &region {
            let om = self.texel_solid_angle(k / w);
            let excess = (self.texels[k] - fill).max(V3::ZERO);
            flux += excess * om;
            centre += self.texel_direction(k % w, k / w) * (luminance(excess) * om);
            self.texels[k] = fill;
        }
        let direction = if centre.length() > 0.0 {
            centre.normalized()
        } else {
            self.texel_direction(peak_at % w, peak_at / w)
        };
        Some(ExtractedSun {
            direction,
            solid_angle: omega,
            radiance: flux / omega,
            texels: region.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(w: usize, h: usize) -> Vec<V3> {
        (0..w * h)
            .map(|k| v3((k % w) as f32, (k / w) as f32, 1.0))
            .collect()
    }

    #[test]
    fn texel_centres_read_back_exactly() {
        let m = EnvMap::new(16, 8, gradient(16, 8), 30.0).unwrap();
        for j in 0..8 {
            for i in 0..16 {
                let r = m.radiance(m.texel_direction(i, j));
                assert!(
                    (r.x - i as f32).abs() < 1e-3 && (r.y - j as f32).abs() < 1e-3,
                    "{i},{j}: {r:?}"
                );
            }
        }
    }

    #[test]
    fn the_convention_puts_north_left_and_south_in_the_middle() {
        let m = EnvMap::new(16, 8, gradient(16, 8), 0.0).unwrap();
        // Due south on the horizon: column 7.5 → between texels 7 and 8.
        let south = m.radiance(v3(0.0, -1.0, 0.0));
        assert!((south.x - 7.5).abs() < 1e-3, "{south:?}");
        // East on the horizon: a quarter of the way, column 3.5.
        let east = m.radiance(v3(1.0, 0.0, 0.0));
        assert!((east.x - 3.5).abs() < 1e-3, "{east:?}");
        // The zenith reads the top row.
        assert!(m.radiance(v3(0.0, 0.0, 1.0)).y < 1e-3);
        // Rotated by 90° counter-clockwise, what was east now shows in the north.
        let r = EnvMap::new(16, 8, gradient(16, 8), 90.0).unwrap();
        assert!((r.radiance(v3(0.0, 1.0, 0.0)).x - 3.5).abs() < 1e-3);
    }

    /// A sky of `sky` radiance with a sun of `sun` radiance and radius `r` (radians)
    /// towards `dir`.
    fn sunlit(w: usize, h: usize, dir: V3, r: f32, sky: f32, sun: f32) -> EnvMap {
        let probe = EnvMap::new(w, h, vec![V3::ZERO; w * h], 0.0).unwrap();
        let texels = (0..w * h)
            .map(|k| {
                let d = probe.texel_direction(k % w, k / w);
                let base = sky * (0.5 + 0.5 * d.z.max(0.0));
                V3::splat(if d.dot(dir) > r.cos() { sun } else { base })
            })
            .collect();
        EnvMap::new(w, h, texels, 0.0).unwrap()
    }

    /// Irradiance on a plane facing `n`: the map's quadrature plus a disc sun.
    fn irradiance(m: &EnvMap, sun: Option<ExtractedSun>, n: V3) -> f32 {
        let mut e = 0.0f64;
        for j in 0..m.height() {
            let om = m.texel_solid_angle(j) as f64;
            for i in 0..m.width() {
                let d = m.texel_direction(i, j);
                e += (m.texels[j * m.width() + i].y * d.dot(n).max(0.0)) as f64 * om;
            }
        }
        if let Some(s) = sun {
            e += (s.radiance.y * s.solid_angle * s.direction.dot(n).max(0.0)) as f64;
        }
        e as f32
    }

    #[test]
    fn sun_extraction_keeps_the_irradiance() {
        let dir = v3(0.3, -0.6, 0.74).normalized();
        let before = sunlit(1024, 512, dir, 0.03, 1.0, 5000.0);
        let mut after = before.clone();
        let sun = after.extract_sun(|c| c.y).expect("a sun to extract");
        assert!(sun.direction.dot(dir) > 0.9999, "{:?}", sun.direction);
        assert!(after.texels.iter().all(|t| t.y < 10.0));
        for n in [
            v3(0.0, 0.0, 1.0),
            v3(0.0, -1.0, 0.0),
            v3(1.0, 0.0, 0.0),
            dir,
        ] {
            let (a, b) = (
                irradiance(&before, None, n),
                irradiance(&after, Some(sun), n),
            );
            assert!((a / b - 1.0).abs() < 0.005, "{n:?}: {a} vs {b}");
        }
    }

    fn environment(m: EnvMap) -> crate::light::Environment {
        crate::light::Environment::from_map(
            m,
            None,
            |c| c.y,
            crate::coefficients::uniform_environment(),
        )
    }

    /// Calls `f(row, column, direction, solid angle)` for the cells of an `nt` × `np`
    /// grid over the sphere (θ from +z, φ from +x).
    fn for_each_cell(nt: usize, np: usize, mut f: impl FnMut(usize, usize, V3, f64)) {
        use std::f64::consts::PI;
        for i in 0..nt {
            let (t0, t1) = (PI * i as f64 / nt as f64, PI * (i + 1) as f64 / nt as f64);
            let tc = 0.5 * (t0 + t1);
            let om = (t0.cos() - t1.cos()) * 2.0 * PI / np as f64;
            for j in 0..np {
                let ph = 2.0 * PI * (j as f64 + 0.5) / np as f64;
                let d = v3(
                    (tc.sin() * ph.cos()) as f32,
                    (tc.sin() * ph.sin()) as f32,
                    tc.cos() as f32,
                );
                f(i, j, d, om);
            }
        }
    }

    #[test]
    fn the_sampling_density_integrates_to_one_and_matches_its_samples() {
        let dir = v3(0.3, -0.6, 0.74).normalized();
        let env = environment(sunlit(256, 128, dir, 0.05, 1.0, 500.0));
        // ∫ pdf dω over a grid four times finer than the density's own 128 x 256 cells.
        let (nt, np) = (512usize, 1024usize);
        let mut total = 0.0f64;
        for_each_cell(nt, np, |_, _, d, om| total += env.sky_pdf(d) as f64 * om);
        assert!((total - 1.0).abs() < 1e-3, "{total}");
        // Chi-square of 200,000 samples in 16 x 32 cells against the density's cell masses.
        let (bt, bp) = (16usize, 32usize);
        let mut counts = vec![0f64; bt * bp];
        let n = 200_000;
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        for _ in 0..n {
            let (d, pdf) = env.sample_sky(next(), next());
            assert!(
                (pdf / env.sky_pdf(d) - 1.0).abs() < 1e-3,
                "{d:?} {pdf} {}",
                env.sky_pdf(d)
            );
            let t = d.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
            let p = d.y.atan2(d.x).rem_euclid(2.0 * std::f32::consts::PI)
                / (2.0 * std::f32::consts::PI);
            let k = ((t * bt as f32) as usize).min(bt - 1) * bp
                + ((p * bp as f32) as usize).min(bp - 1);
            counts[k] += 1.0;
        }
        let mut expected = vec![0f64; bt * bp];
        for_each_cell(nt, np, |i, j, d, om| {
            expected[(i * bt / nt) * bp + j * bp / np] += env.sky_pdf(d) as f64 * om * n as f64;
        });
        let (chi2, dof) = counts
            .iter()
            .zip(&expected)
            .filter(|(_, e)| **e > 5.0)
            .fold((0.0, 0usize), |(c, k), (o, e)| {
                (c + (o - e) * (o - e) / e, k + 1)
            });
        // The 99.9th percentile of χ² with ~500 degrees of freedom is about dof + 4.3
        // sqrt(2 dof); allow a little for the grid quadrature.
        let limit = dof as f64 + 6.0 * (2.0 * dof as f64).sqrt();
        assert!(chi2 < limit, "chi2 {chi2} over {dof} cells (limit {limit})");
    }

    #[test]
    fn importance_sampling_beats_cosine_sampling_under_a_sunlit_probe() {
        let dir = v3(0.3, -0.6, 0.74).normalized();
        let map = sunlit(256, 128, dir, 0.02, 1.0, 20_000.0);
        let env = environment(map.clone());
        let n = v3(0.0, 0.0, 1.0);
        let mut s = 99u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        let (mut a, mut a2, mut c, mut c2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let k = 20_000;
        for _ in 0..k {
            let (d, pdf) = env.sample_sky(next(), next());
            let e = if pdf > 0.0 {
                (map.radiance(d).y * d.dot(n).max(0.0) / pdf) as f64
            } else {
                0.0
            };
            a += e;
            a2 += e * e;
            let w = crate::material::cosine_hemisphere(next(), next());
            let e = (std::f32::consts::PI * map.radiance(w).y) as f64;
            c += e;
            c2 += e * e;
        }
        let var = |s: f64, s2: f64| s2 / k as f64 - (s / k as f64).powi(2);
        let (vi, vc) = (var(a, a2), var(c, c2));
        // The importance-sampled mean is right (cosine sampling meets the sun too rarely to
        // say as much with these samples).
        let truth = irradiance(&map, None, n) as f64;
        assert!(
            (a / k as f64 / truth - 1.0).abs() < 0.02,
            "{} vs {truth}",
            a / k as f64
        );
        assert!(vc > 5.0 * vi, "variance: importance {vi}, cosine {vc}");
    }

    #[test]
    fn no_sun_no_extraction() {
        let mut overcast = sunlit(64, 32, v3(0.0, 0.0, 1.0), 0.0, 1.0, 1.0);
        assert!(overcast.extract_sun(|c| c.y).is_none());
        // A bright region too large to be a sun (a 20° cap) stays in the map.
        let mut wide = sunlit(256, 128, v3(0.0, -1.0, 0.3).normalized(), 0.35, 1.0, 5000.0);
        assert!(wide.extract_sun(|c| c.y).is_none());
    }

    #[test]
    fn bad_maps_are_refused() {
        assert_eq!(
            EnvMap::new(8, 8, gradient(8, 8), 0.0).unwrap_err(),
            EnvMapError::NotLatLong(8, 8)
        );
        let mut t = gradient(4, 2);
        t[5].y = f32::NAN;
        assert!(matches!(
            EnvMap::new(4, 2, t, 0.0),
            Err(EnvMapError::BadValue { x: 1, y: 1, .. })
        ));
        let mut t = gradient(4, 2);
        t[0].z = -1.0;
        assert!(EnvMap::new(4, 2, t, 0.0).is_err());
    }
}
