//! An environment map: an [`Image`] in a [`Layout`], checked for pixels that cannot be
//! radiances, with bilinear lookup by direction that continues across the layout's
//! seams.

use candela_image::{Channels, Image};

use crate::error::{ProbeError, Result};
use crate::layout::{Geometry, Layout};
use crate::vector::Vec3;

/// A checked environment map.
///
/// Pixel policy: NaN and infinite values are refused ([`ProbeError::NonFinite`]: such a
/// map cannot be integrated or resampled meaningfully); negative colour values (colour
/// conversions of saturated colours, some denoisers) are clamped to zero and counted in
/// [`EnvMap::clamped_negatives`]. Alpha, when present, is resampled like a colour.
#[derive(Debug, Clone)]
pub struct EnvMap {
    image: Image,
    geometry: Geometry,
    clamped: usize,
}

impl EnvMap {
    /// Check `image` as a map in `layout`: its shape ([`Geometry::new`]) and its values
    /// (NaN/Inf refused, negatives clamped to zero).
    pub fn new(mut image: Image, layout: Layout) -> Result<EnvMap> {
        let geometry = Geometry::of_image(layout, &image)?;
        let clamped = sanitize(&mut image)?;
        Ok(EnvMap {
            image,
            geometry,
            clamped,
        })
    }

    /// The picture.
    pub fn image(&self) -> &Image {
        &self.image
    }

    /// The picture, consumed.
    pub fn into_image(self) -> Image {
        self.image
    }

    /// The layout at this picture's size.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// How many negative values were set to zero.
    pub fn clamped_negatives(&self) -> usize {
        self.clamped
    }

    /// Bilinear interpolation of the pixel values at direction `d` into `out` (one value
    /// per channel, at most 4), between the four pixel centres around its position;
    /// taps beyond the picture's edge continue across the seam (latlong azimuth and
    /// poles, cube edges, octahedral folds), and the angular map's taps outside its
    /// circle are left out with the weights renormalised. `false` when `d` is not a
    /// direction.
    pub fn sample(&self, d: Vec3, out: &mut [f64; 4]) -> bool {
        let g = &self.geometry;
        let Some(loc) = g.locate(d) else {
            return false;
        };
        let c = self.image.channels().count();
        let data = self.image.data();
        let x = loc.u - 0.5;
        let y = loc.v - 0.5;
        let (i0, j0) = (x.floor(), y.floor());
        let (fx, fy) = (x - i0, y - j0);
        let (i0, j0) = (i0 as i64, j0 as i64);
        let taps = [
            (i0, j0, (1.0 - fx) * (1.0 - fy)),
            (i0 + 1, j0, fx * (1.0 - fy)),
            (i0, j0 + 1, (1.0 - fx) * fy),
            (i0 + 1, j0 + 1, fx * fy),
        ];
        *out = [0.0; 4];
        let mut wsum = 0.0;
        for (i, j, w) in taps {
            if w <= 0.0 {
                continue;
            }
            if let Some(k) = g.texel(loc.chart, i, j) {
                let p = &data[k * c..k * c + c];
                for (o, v) in out.iter_mut().zip(p) {
                    *o += w * *v as f64;
                }
                wsum += w;
            }
        }
        if wsum <= 0.0 {
            // All four taps outside the angular circle: the nearest valid pixel.
            let i = (loc.u.floor() as i64).clamp(0, g.width() as i64 - 1);
            let j = (loc.v.floor() as i64).clamp(0, g.height() as i64 - 1);
            let k = (j * g.width() as i64 + i) as usize;
            for (o, v) in out.iter_mut().zip(&data[k * c..k * c + c]) {
                *o = *v as f64;
            }
            return true;
        }
        for o in out.iter_mut() {
            *o /= wsum;
        }
        true
    }
}

/// Refuse NaN/Inf values and clamp negative colour values to zero; returns how many
/// were clamped.
pub fn sanitize(image: &mut Image) -> Result<usize> {
    let c = image.channels().count();
    let w = image.width() as usize;
    let mut bad = 0usize;
    let mut first = None;
    for (k, v) in image.data().iter().enumerate() {
        if !v.is_finite() {
            bad += 1;
            if first.is_none() {
                first = Some(k / c);
            }
        }
    }
    if let Some(p) = first {
        return Err(ProbeError::NonFinite {
            count: bad,
            x: (p % w) as u32,
            y: (p / w) as u32,
        });
    }
    let colour = if image.channels() == Channels::Rgba {
        3
    } else {
        c
    };
    let mut clamped = 0usize;
    for p in image.data_mut().chunks_exact_mut(c) {
        for v in &mut p[..colour] {
            if *v < 0.0 {
                *v = 0.0;
                clamped += 1;
            }
        }
    }
    Ok(clamped)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vector::normalize;

    fn smooth(d: Vec3) -> f64 {
        1.0 + 0.5 * d[0] - 0.3 * d[1] + 0.2 * d[2] + 0.25 * d[0] * d[2]
    }

    fn filled(layout: Layout, width: u32) -> EnvMap {
        let g = Geometry::with_width(layout, width).unwrap();
        let mut data = vec![0f32; (g.width() * g.height()) as usize];
        for j in 0..g.height() {
            for i in 0..g.width() {
                if let Some(d) = g.pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5) {
                    if g.is_valid(i, j) {
                        data[(j * g.width() + i) as usize] = smooth(d) as f32;
                    }
                }
            }
        }
        let img = Image::from_data(g.width(), g.height(), Channels::Y, data).unwrap();
        EnvMap::new(img, layout).unwrap()
    }

    #[test]
    fn bilinear_lookup_is_seamless() {
        // A smooth function sampled anywhere, seams included, is reproduced to the
        // interpolation error of the pixel pitch.
        for (layout, w) in [
            (Layout::LatLong, 256),
            (Layout::Cube, 64),
            (Layout::Octahedral, 192),
            (Layout::Angular, 256),
        ] {
            let map = filled(layout, w);
            let mut worst: f64 = 0.0;
            let mut s = 99u64;
            let mut rnd = || {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            };
            for _ in 0..20000 {
                let Some(d) = normalize([rnd(), rnd(), rnd()]) else {
                    continue;
                };
                // Stay off the angular map's last pixel ring behind (south).
                if layout == Layout::Angular && d[1] < -0.995 {
                    continue;
                }
                let mut out = [0.0; 4];
                assert!(map.sample(d, &mut out));
                worst = worst.max((out[0] - smooth(d)).abs());
            }
            assert!(worst < 5e-3, "{layout:?}: {worst}");
        }
    }

    #[test]
    fn bad_pixels_are_refused_or_clamped() {
        let mut v = vec![1f32; 8 * 4 * 3];
        v[3 * 9 + 1] = f32::NAN;
        let img = Image::from_data(8, 4, Channels::Rgb, v.clone()).unwrap();
        let e = EnvMap::new(img, Layout::LatLong).unwrap_err();
        assert!(e.to_string().contains("x = 1, y = 1"), "{e}");
        v[3 * 9 + 1] = -2.0;
        let img = Image::from_data(8, 4, Channels::Rgb, v).unwrap();
        let m = EnvMap::new(img, Layout::LatLong).unwrap();
        assert_eq!(m.clamped_negatives(), 1);
        assert_eq!(m.image().data()[3 * 9 + 1], 0.0);
    }
}
