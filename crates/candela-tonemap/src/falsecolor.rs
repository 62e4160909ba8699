//! False-colour maps of luminance or illuminance (seed App. A, "analysis": Radiance's
//! `falsecolor`): each pixel's value in cd/m² (or lux for irradiance pictures) placed on
//! a linear or logarithmic scale and shown in a perceptual colour scale, optionally as
//! contour lines at the scale divisions.
//!
//! The colour scale is interpolated in CIELAB between five anchors of increasing
//! lightness (dark blue, violet, teal, green, yellow), so lightness rises steadily
//! with the value and the map reads correctly in greyscale too.

use candela_color::chromaticity::{lab_to_xyz, xyz_to_lab};
use candela_color::{RgbSpace, Transfer};
use candela_image::{Channels, Image};
use rayon::prelude::*;

use crate::error::{Result, TonemapError};

/// What the pixel values are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Radiance pictures: luminance, cd/m².
    Luminance,
    /// Irradiance pictures (`rpict -i`): illuminance, lux.
    Illuminance,
}

impl Quantity {
    /// Unit label.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Luminance => "cd/m²",
            Quantity::Illuminance => "lux",
        }
    }
}

/// How values map to the colour scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleOptions {
    /// Value at the top of the scale (None: the 99.5th percentile, rounded up to a
    /// 1-2-5 step).
    pub max: Option<f64>,
    /// Decades below the top shown on a logarithmic scale (None: linear from 0).
    pub log_decades: Option<f64>,
    /// Number of divisions (legend steps and contour levels).
    pub divisions: usize,
    /// Draw contour lines at the divisions instead of filled colour.
    pub contours: bool,
}

impl Default for ScaleOptions {
    fn default() -> ScaleOptions {
        ScaleOptions {
            max: None,
            log_decades: None,
            divisions: 8,
            contours: false,
        }
    }
}

/// A false-colour picture: 8-bit sRGB pixels and its scale.
#[derive(Debug, Clone)]
pub struct FalseColour {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// sRGB bytes, 3 per pixel, top row first.
    pub rgb: Vec<u8>,
    /// Legend ticks: (value, position 0 = bottom .. 1 = top of the scale).
    pub ticks: Vec<(f64, f64)>,
    /// Unit label.
    pub unit: &'static str,
    /// Scale top.
    pub max: f64,
    /// Scale bottom.
    pub min: f64,
    /// Logarithmic scale.
    pub log: bool,
}

const ANCHORS_SRGB: [[f64; 3]; 5] = [
    [0.10, 0.04, 0.33],
    [0.42, 0.12, 0.55],
    [0.08, 0.52, 0.56],
    [0.35, 0.75, 0.30],
    [0.99, 0.93, 0.20],
];

/// Colour at position `t` in [0, 1] of the perceptual scale, as sRGB-encoded values.
pub fn palette(t: f64) -> [f64; 3] {
    let space = RgbSpace::srgb();
    let white = space.white_xyz();
    let lab_of = |c: [f64; 3]| {
        let lin = c.map(|v| Transfer::Srgb.decode(v));
        xyz_to_lab(space.to_xyz(lin), white)
    };
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (ANCHORS_SRGB.len() - 1) as f64;
    let i = (x as usize).min(ANCHORS_SRGB.len() - 2);
    let f = x - i as f64;
    let (a, b) = (lab_of(ANCHORS_SRGB[i]), lab_of(ANCHORS_SRGB[i + 1]));
    let lab = [
        a[0] + f * (b[0] - a[0]),
        a[1] + f * (b[1] - a[1]),
        a[2] + f * (b[2] - a[2]),
    ];
    let lin = space.from_xyz(lab_to_xyz(lab, white));
    lin.map(|v| Transfer::Srgb.encode(v.clamp(0.0, 1.0)))
}

/// A 1-2-5 step at or above `v`.
fn nice_ceiling(v: f64) -> f64 {
    if !(v > 0.0 && v.is_finite()) {
        return 1.0;
    }
    let p = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= v * (1.0 - 1e-9) {
            return m * p;
        }
    }
    10.0 * p
}

/// Map `img` to false colour.
pub fn false_colour(img: &Image, quantity: Quantity, opts: &ScaleOptions) -> Result<FalseColour> {
    if opts.divisions == 0 || opts.divisions > 100 {
        return Err(TonemapError::Invalid(format!(
            "{} divisions: give 1 to 100",
            opts.divisions
        )));
    }
    let cdu = img.cd_per_unit();
    if !(cdu > 0.0 && cdu.is_finite()) {
        return Err(TonemapError::Invalid(
            "the picture's scale is unusable".into(),
        ));
    }
    let values: Vec<f64> = if img.channels() == Channels::Y {
        img.data().iter().map(|&v| v as f64 * cdu).collect()
    } else {
        img.luminance_values()?
            .into_iter()
            .map(|v| v * cdu)
            .collect()
    };
    let values: Vec<f64> = values
        .into_iter()
        .map(|v| if v.is_finite() && v > 0.0 { v } else { 0.0 })
        .collect();
    let max = match opts.max {
        Some(m) if m > 0.0 && m.is_finite() => m,
        Some(m) => {
            return Err(TonemapError::Invalid(format!(
                "scale maximum {m} must be positive"
            )))
        }
        None => {
            let mut sorted = values.clone();
            sorted.sort_by(|a, b| a.total_cmp(b));
            let k = ((sorted.len() as f64 * 0.995) as usize).min(sorted.len() - 1);
            nice_ceiling(sorted[k])
        }
    };
    let (log, min) = match opts.log_decades {
        Some(d) if d > 0.0 && d.is_finite() => (true, max / 10f64.powf(d)),
        Some(d) => {
            return Err(TonemapError::Invalid(format!(
                "{d} decades must be positive"
            )))
        }
        None => (false, 0.0),
    };
    let position = |v: f64| -> f64 {
        if log {
            if v <= min {
                0.0
            } else {
                ((v / min).log10() / (max / min).log10()).min(1.0)
            }
        } else {
            (v / max).min(1.0)
        }
    };
    let n = opts.divisions;
    let band = |v: f64| -> usize { ((position(v) * n as f64) as usize).min(n - 1) };
    let (w, h) = (img.width() as usize, img.height() as usize);
    let band_colour = |b: usize| palette((b as f64 + 0.5) / n as f64);
    let mut rgb = vec![0u8; w * h * 3];
    rgb.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let v = values[y * w + x];
            let c = if opts.contours {
                let b = band(v);
                let edge = (x + 1 < w && band(values[y * w + x + 1]) != b)
                    || (y + 1 < h && band(values[(y + 1) * w + x]) != b);
                if edge {
                    band_colour(b)
                } else {
                    [0.0; 3]
                }
            } else {
                palette(position(v))
            };
            for k in 0..3 {
                row[3 * x + k] = (c[k] * 255.0).round() as u8;
            }
        }
    });
    let ticks = (0..=n)
        .map(|i| {
            let p = i as f64 / n as f64;
            let v = if log {
                min * (max / min).powf(p)
            } else {
                max * p
            };
            (v, p)
        })
        .collect();
    Ok(FalseColour {
        width: w,
        height: h,
        rgb,
        ticks,
        unit: quantity.unit(),
        max,
        min,
        log,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_lightness_rises_steadily() {
        let space = RgbSpace::srgb();
        let mut last = -1.0;
        for i in 0..=50 {
            let c = palette(i as f64 / 50.0).map(|v| Transfer::Srgb.decode(v));
            let l = xyz_to_lab(space.to_xyz(c), space.white_xyz())[0];
            assert!(l > last, "L* must increase along the scale");
            last = l;
        }
    }

    #[test]
    fn scale_maps_values_to_positions() {
        let img = Image::from_data(4, 1, Channels::Y, vec![0.0, 1.0, 10.0, 100.0]).unwrap();
        // Radiance scale 179: values are 0, 179, 1790, 17900 cd/m².
        let lin = false_colour(
            &img,
            Quantity::Luminance,
            &ScaleOptions {
                max: Some(17900.0),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(
            &lin.rgb[9..12],
            &palette(1.0).map(|v| (v * 255.0).round() as u8)
        );
        assert_eq!(lin.ticks.len(), 9);
        assert_eq!(lin.unit, "cd/m²");
        let log = false_colour(
            &img,
            Quantity::Illuminance,
            &ScaleOptions {
                max: Some(17900.0),
                log_decades: Some(2.0),
                ..Default::default()
            },
        )
        .unwrap();
        // 1790 is one decade below the top of a two-decade scale: the middle.
        assert_eq!(
            &log.rgb[6..9],
            &palette(0.5).map(|v| (v * 255.0).round() as u8)
        );
        assert!((log.ticks[4].0 - 1790.0).abs() < 1e-6);
        assert_eq!(log.unit, "lux");
        // Automatic maximum: a 1-2-5 step.
        let auto = false_colour(&img, Quantity::Luminance, &ScaleOptions::default()).unwrap();
        assert_eq!(auto.max, 20000.0);
        assert!(false_colour(
            &img,
            Quantity::Luminance,
            &ScaleOptions {
                divisions: 0,
                ..Default::default()
            }
        )
        .is_err());
    }

    #[test]
    fn contours_mark_band_edges_only() {
        let data: Vec<f32> = (0..64).map(|i| (i % 8) as f32).collect();
        let img = Image::from_data(8, 8, Channels::Y, data).unwrap();
        let fc = false_colour(
            &img,
            Quantity::Luminance,
            &ScaleOptions {
                max: Some(8.0 * 179.0),
                divisions: 2,
                contours: true,
                ..Default::default()
            },
        )
        .unwrap();
        // Band edge between columns 3 and 4: column 3 is drawn, column 0 is black.
        assert_ne!(&fc.rgb[9..12], &[0, 0, 0]);
        assert_eq!(&fc.rgb[0..3], &[0, 0, 0]);
    }
}
