//! Absolute calibration: the photometric scale (cd/m² per unit of Y, the TIFF STONITS
//! idea of the seed's App. E) of a merged image, so `candela info` reports real
//! luminance.
//!
//! * From a measurement: a luminance meter read `LUM` cd/m² at pixel (X, Y) (or the mean
//!   over a rectangle); the scale is `LUM · exposure / Ȳ` ([`calibrate_to`]).
//! * From the camera's exposure settings: when the frames' relative exposures are
//!   `t · (ISO/100) / N²` (all three from Exif), a merged value of 1 is the luminance that
//!   just clips at t = 1 s, N = 1, ISO 100. By the saturation-based speed of ISO 12232
//!   (`H_sat = 78 / S` lux·s) and the focal-plane exposure `H = q L t / N²` (q = 0.65 for
//!   a typical lens), that is `78 / (0.65 · 100) = 1.2` cd/m²: the default camera
//!   constant ([`calibrate_from_exposure`]). Cameras differ; measure once with
//!   [`calibrate_to`] and reuse the constant. When the merge used other exposures (a
//!   list file's seconds, assumed stops, ratios refined from the images),
//!   [`calibrate_from_exif`] first converts the merged values to the Exif exposures'
//!   units (the geometric mean of the per-frame ratio), and refuses a set whose
//!   exposures disagree with the Exif data frame by frame.
//!
//! Either way the values are then rescaled to the Radiance convention (radiance in
//! W/sr/m², 179 cd/m² per unit Y), which every output format carries.

use candela_image::image::RADIANCE_SCALE;
use candela_image::Image;

use crate::error::{PhotoError, Result};
use crate::frame::Frame;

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

/// Largest disagreement, in stops, between the exposures used for merging and the Exif
/// exposures, frame by frame (after the common factor is removed), that
/// [`calibrate_from_exif`] accepts: Exif reports nominal speeds and apertures in third
/// stops, and ratios refined from the images move a little.
pub const EXIF_TOLERANCE_STOPS: f64 = 0.5;

/// The Exif relative exposure `t · (ISO/100) / N²` of a frame, when its Exif block has
/// exposure time, f-number and ISO.
pub fn exif_exposure(frame: &Frame) -> Option<f64> {
    let e = frame.exif?;
    let (t, n, iso) = (e.time_s?, e.f_number?, e.iso?);
    Some(t * (iso / 100.0) / (n * n))
}

/// Refuse, before any work, a set that `--calibrate exif` cannot use: every frame needs
/// exposure time, f-number and ISO in its Exif block.
pub fn check_exif(frames: &[Frame]) -> Result<()> {
    match frames.iter().find(|f| exif_exposure(f).is_none()) {
        None => Ok(()),
        Some(f) => Err(PhotoError::MissingExposure {
            path: f.path.clone(),
            message: "calibration from Exif needs exposure time, f-number and ISO in every file's Exif block; this file lacks some (use --calibrate X,Y,LUM with a measured luminance instead)".into(),
        }),
    }
}

/// Calibrate an image merged from `frames` (sorted as merged) with relative exposures
/// `exposures` from the frames' Exif data and the camera constant `k` (see the module
/// notes): the merged values are converted to units of the Exif exposures `x_q` by the
/// geometric mean of `exposures[q] / x_q`, then [`calibrate_from_exposure`] applies.
/// Refused when a frame lacks Exif data, or when the per-frame ratios spread by more
/// than [`EXIF_TOLERANCE_STOPS`] (the exposures used for merging contradict the Exif
/// data). Returns the scale (cd/m² per unit of the merged values as given).
pub fn calibrate_from_exif(
    img: &mut Image,
    frames: &[Frame],
    exposures: &[f64],
    k: f64,
) -> Result<f64> {
    check_exif(frames)?;
    if frames.len() != exposures.len() || frames.is_empty() {
        return Err(PhotoError::Set(
            "calibration from Exif needs one exposure per frame".into(),
        ));
    }
    let ln_ratio: Vec<f64> = frames
        .iter()
        .zip(exposures)
        .map(|(f, &e)| (e / exif_exposure(f).unwrap_or(f64::NAN)).ln())
        .collect();
    if ln_ratio.iter().any(|v| !v.is_finite()) {
        return Err(PhotoError::Set(
            "calibration from Exif: an exposure is not positive".into(),
        ));
    }
    let mean = ln_ratio.iter().sum::<f64>() / ln_ratio.len() as f64;
    let (lo, hi) = (0..ln_ratio.len()).fold((0, 0), |(lo, hi), i| {
        (
            if ln_ratio[i] < ln_ratio[lo] { i } else { lo },
            if ln_ratio[i] > ln_ratio[hi] { i } else { hi },
        )
    });
    let spread = (ln_ratio[hi] - ln_ratio[lo]) / std::f64::consts::LN_2;
    if spread > EXIF_TOLERANCE_STOPS {
        return Err(PhotoError::Set(format!(
            "calibration from Exif: the exposures used for merging disagree with the Exif data by {spread:.2} stops between {} and {} (more than {EXIF_TOLERANCE_STOPS}); drop --list/--stops so the Exif exposures are used, or fix the list",
            frames[lo].path.display(),
            frames[hi].path.display()
        )));
    }
    let scale = calibrate_from_exposure(img, k * mean.exp())?;
    Ok(scale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::Channels;

    fn exif_frame(name: &str, t: f64, n: f64, iso: f64, exposure: f64) -> Frame {
        let mut f = Frame::from_codes(name, 1, 1, 256, vec![100; 3], exposure).unwrap();
        f.exif = Some(crate::exif::ExifExposure {
            time_s: Some(t),
            f_number: Some(n),
            iso: Some(iso),
        });
        f
    }

    #[test]
    fn exif_calibration_uses_the_exif_exposures_whatever_the_merge_used() {
        // One scene merged three ways: a merged value is signal / exposure, so with
        // exposures e instead of the Exif x it reads x / e times the Exif-merged value.
        let merged = |v: f32| {
            let mut i = Image::from_data(1, 1, Channels::Rgb, vec![v; 3]).unwrap();
            i.colorimetry = candela_image::Colorimetry::srgb();
            i
        };
        // f/4, ISO 100: Exif exposures t / 16.
        let frames = [
            exif_frame("a", 0.01, 4.0, 100.0, 0.01),
            exif_frame("b", 0.04, 4.0, 100.0, 0.04),
        ];
        let k = SATURATION_CAMERA_CONSTANT;
        let mut by_exif = merged(1.0);
        calibrate_from_exif(&mut by_exif, &frames, &[0.01 / 16.0, 0.04 / 16.0], k).unwrap();
        let mut plain = merged(1.0);
        calibrate_from_exposure(&mut plain, k).unwrap();
        assert_eq!(by_exif.data(), plain.data());
        // A list's seconds: 16 times the Exif exposures.
        let mut by_list = merged(1.0 / 16.0);
        calibrate_from_exif(&mut by_list, &frames, &[0.01, 0.04], k).unwrap();
        // Assumed stops, darkest 1: 1600 times.
        let mut by_stops = merged(1.0 / 1600.0);
        calibrate_from_exif(&mut by_stops, &frames, &[1.0, 4.0], k).unwrap();
        for img in [&by_list, &by_stops] {
            let r = img.data()[0] / by_exif.data()[0];
            assert!((r - 1.0).abs() < 1e-5, "{r}");
        }
        // A list that contradicts Exif (one stop claimed, two in Exif) is refused.
        let e = calibrate_from_exif(&mut merged(1.0), &frames, &[1.0, 2.0], k)
            .unwrap_err()
            .to_string();
        assert!(e.contains("disagree with the Exif data"), "{e}");
        // Missing Exif data is refused by name.
        let mut partial = frames.clone();
        partial[1].exif = None;
        let e = check_exif(&partial).unwrap_err().to_string();
        assert!(e.starts_with("b:") && e.contains("f-number"), "{e}");
    }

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
