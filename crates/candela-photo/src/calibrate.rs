//! Absolute calibration: the photometric scale (cd/m² per unit of Y, the TIFF STONITS
//! idea of the seed's App. E) of a merged image, so `candela info` reports real
//! luminance.
//!
//! * From a measurement: a luminance meter read `LUM` cd/m² at pixel (X, Y) (or the mean
//!   over a rectangle); the scale is `LUM · exposure / Ȳ` ([`calibrate_to`]).
//!
//! Either way the values are then rescaled to the Radiance convention (radiance in
//! W/sr/m², 179 cd/m² per unit Y), which every output format carries.
//! * From the camera's exposure settings: when the frames' relative exposures are
//!   `t · (ISO/100) / N²` (all three from Exif), a merged value of 1 is the luminance that
//!   just clips at t = 1 s, N = 1, ISO 100. By the saturation-based speed of ISO 12232
//!   (`H_sat = 78 / S` lux·s) and the focal-plane exposure `H = q L t / N²` (q = 0.65 for
//!   a typical lens), that is `78 / (0.65 · 100) = 1.2` cd/m²: the default camera
//!   constant ([`calibrate_from_exposure`]). Cameras differ; measure once with
//!   [`calibrate_to`] and reuse the constant.

use candela_image::image::RADIANCE_SCALE;
use candela_image::Image;

use crate::error::{PhotoError, Result};

/// Default camera constant, cd/m² per unit of merged value (see the module notes).
pub const SATURATION_CAMERA_CONSTANT: f64 = 78.0 / (0.65 * 100.0);

/// A measured luminance at a pixel or over a rectangle (pixel coordinates, top-left
/// origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width (1 for a pixel).
    pub w: u32,
    /// Height (1 for a pixel).
    pub h: u32,
    /// Luminance in cd/m².
    pub luminance: f64,
}

impl Measurement {
    /// Parse `X,Y,LUM` or `X,Y,W,H,LUM`.
    pub fn parse(text: &str) -> Result<Measurement> {
        let bad = || {
            PhotoError::Argument(format!(
                "--calibrate '{text}': expected X,Y,LUM or X,Y,W,H,LUM (pixel coordinates, luminance in cd/m²)"
            ))
        };
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let int = |s: &str| s.parse::<u32>().map_err(|_| bad());
        let (x, y, w, h, l) = match parts.as_slice() {
            [x, y, l] => (int(x)?, int(y)?, 1, 1, *l),
            [x, y, w, h, l] => (int(x)?, int(y)?, int(w)?, int(h)?, *l),
            _ => return Err(bad()),
        };
        let luminance: f64 = l.parse().map_err(|_| bad())?;
        if !(luminance.is_finite() && luminance > 0.0) || w == 0 || h == 0 {
            return Err(bad());
        }
        Ok(Measurement {
            x,
            y,
            w,
            h,
            luminance,
        })
    }
}

/// Set `img.photometric_scale` so the measured region reads `m.luminance`; returns the
/// scale.
pub fn calibrate_to(img: &mut Image, m: &Measurement) -> Result<f64> {
    let (iw, ih) = (img.width(), img.height());
    if m.x >= iw
        || m.y >= ih
        || m.x as u64 + m.w as u64 > iw as u64
        || m.y as u64 + m.h as u64 > ih as u64
    {
        return Err(PhotoError::Argument(format!(
            "calibration region {}x{} at ({}, {}) is outside the {iw} x {ih} image",
            m.w, m.h, m.x, m.y
        )));
    }
    let y = img.luminance_values()?;
    let mut sum = 0.0;
    for row in m.y..m.y + m.h {
        for col in m.x..m.x + m.w {
            sum += y[row as usize * iw as usize + col as usize];
        }
    }
    let mean = sum / (m.w as f64 * m.h as f64);
    if !(mean > 0.0 && mean.is_finite()) {
        return Err(PhotoError::Argument(format!(
            "the calibration region at ({}, {}) is black in the merged image",
            m.x, m.y
        )));
    }
    let scale = m.luminance * img.exposure / mean;
    to_radiance_units(img, scale);
    Ok(scale)
}

/// Make `scale` (cd/m² per unit Y) the image's calibration in the Radiance convention:
/// the values are multiplied by `scale / 179` and the photometric scale set to 179, so
/// they are radiance in W/sr/m² and every format (Radiance RGBE has no scale field)
/// carries the calibration.
fn to_radiance_units(img: &mut Image, scale: f64) {
    let k = (scale / RADIANCE_SCALE) as f32;
    let c = img.channels().count();
    let colour = if c == 4 { 3 } else { c };
    for p in img.data_mut().chunks_exact_mut(c) {
        for v in &mut p[..colour] {
            *v *= k;
        }
    }
    img.photometric_scale = RADIANCE_SCALE;
}

/// Set the scale from the camera constant `k` (cd/m² per unit; see the module notes),
/// for an image merged with exposures `t · (ISO/100) / N²`.
pub fn calibrate_from_exposure(img: &mut Image, k: f64) -> Result<f64> {
    if !(k.is_finite() && k > 0.0) {
        return Err(PhotoError::Argument(format!(
            "camera constant {k} is not positive"
        )));
    }
    let scale = k * img.exposure;
    to_radiance_units(img, scale);
    Ok(scale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::Channels;

    #[test]
    fn measurement_sets_the_scale() {
        let mut img =
            Image::from_data(2, 1, Channels::Rgb, vec![0.5, 0.5, 0.5, 2.0, 2.0, 2.0]).unwrap();
        img.colorimetry = candela_image::Colorimetry::srgb();
        let m = Measurement::parse("1,0,400").unwrap();
        calibrate_to(&mut img, &m).unwrap();
        let y = img.luminance_values().unwrap()[1];
        assert!((y * img.cd_per_unit() / 400.0 - 1.0).abs() < 1e-5);
        assert!(Measurement::parse("1,0").is_err());
        assert!(Measurement::parse("1,0,-3").is_err());
        assert!(calibrate_to(&mut img, &Measurement::parse("5,0,1").unwrap()).is_err());
        let r = Measurement::parse("0,0,2,1,100").unwrap();
        assert_eq!((r.w, r.h), (2, 1));
        assert!(
            (calibrate_from_exposure(&mut img, SATURATION_CAMERA_CONSTANT).unwrap() - 1.2).abs()
                < 1e-12
        );
    }
}
