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
