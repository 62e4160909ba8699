//! Image statistics for `candela info`: luminance in cd/m², dynamic range, gamut.

use candela_color::RgbSpace;

use crate::error::Result;
use crate::image::{Channels, Image};

/// Summary statistics of an image, luminances in cd/m².
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    /// Smallest luminance.
    pub min: f64,
    /// Smallest positive luminance.
    pub min_positive: f64,
    /// Largest luminance.
    pub max: f64,
    /// Arithmetic mean luminance.
    pub mean: f64,
    /// Geometric (log) mean over positive pixels.
    pub log_mean: f64,
    /// log2(max / smallest positive), in stops.
    pub dynamic_range_stops: f64,
    /// Share of pixels (percent) with a negative linear sRGB component beyond 1e-4 of
    /// their luminance: colours outside the sRGB gamut.
    pub out_of_srgb_gamut_percent: f64,
    /// Share of pixels with zero or negative luminance (percent).
    pub non_positive_percent: f64,
}

/// Compute the statistics.
pub fn stats(img: &Image) -> Result<Stats> {
    let k = img.cd_per_unit();
    let lum: Vec<f64> = img.luminance_values()?.into_iter().map(|y| y * k).collect();
    let n = lum.len() as f64;
    let mut min = f64::INFINITY;
    let mut max = f64::NEG_INFINITY;
    let mut min_pos = f64::INFINITY;
    let mut sum = 0.0;
    let mut log_sum = 0.0;
    let mut positive = 0usize;
    for &l in &lum {
        min = min.min(l);
        max = max.max(l);
        sum += l;
        if l > 0.0 {
            min_pos = min_pos.min(l);
            log_sum += l.ln();
            positive += 1;
        }
    }
    let log_mean = if positive > 0 {
        (log_sum / positive as f64).exp()
    } else {
        0.0
    };
    let dr = if positive > 0 && max > 0.0 {
        (max / min_pos).log2()
    } else {
        0.0
    };
    let mut out = 0usize;
    if img.channels() != Channels::Y {
        let to_xyz = img.colorimetry.to_xyz_matrix()?;
        let m = RgbSpace::srgb().from_xyz_matrix().mul(&to_xyz);
        let c = img.channels().count();
        for p in img.data().chunks_exact(c) {
            let rgb = m.apply([p[0] as f64, p[1] as f64, p[2] as f64]);
            let y = (0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]).abs();
            if rgb.iter().any(|&v| v < -1e-4 * y.max(1e-30)) {
                out += 1;
            }
        }
    }
    Ok(Stats {
        min,
        min_positive: if positive > 0 { min_pos } else { 0.0 },
        max,
        mean: sum / n,
        log_mean,
        dynamic_range_stops: dr,
        out_of_srgb_gamut_percent: 100.0 * out as f64 / n,
        non_positive_percent: 100.0 * (lum.len() - positive) as f64 / n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Colorimetry;

    #[test]
    fn luminance_statistics_in_cd_per_m2() {
        let img =
            Image::from_data(2, 1, Channels::Rgb, vec![1.0, 1.0, 1.0, 4.0, 4.0, 4.0]).unwrap();
        let s = stats(&img).unwrap();
        assert!((s.min - 179.0).abs() < 1e-3 && (s.max - 716.0).abs() < 1e-2);
        assert!((s.log_mean - 358.0).abs() < 1e-2);
        assert!((s.dynamic_range_stops - 2.0).abs() < 1e-9);
        assert_eq!(s.out_of_srgb_gamut_percent, 0.0);
    }

    #[test]
    fn saturated_xyz_is_out_of_srgb_gamut() {
        let mut img =
            Image::from_data(2, 1, Channels::Rgb, vec![0.1, 0.8, 0.1, 0.3, 0.3, 0.3]).unwrap();
        img.colorimetry = Colorimetry::Xyz;
        let s = stats(&img).unwrap();
        assert_eq!(s.out_of_srgb_gamut_percent, 50.0);
    }
}
