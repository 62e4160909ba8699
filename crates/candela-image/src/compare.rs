//! Differences between two images of the same size, for `candela compare` and the
//! conformance suite: errors in absolute units (file value / exposure, so differently
//! exposed files compare by what they represent), luminance ratio, log-luminance PSNR,
//! and the share of pixels whose colour differs visibly.

use candela_color::chromaticity::xyz_to_lab;
use candela_color::DeltaE;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{Channels, Image};

/// The comparison of a test image against a reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Root-mean-square difference of the colour values (reference units).
    pub rmse: f64,
    /// Largest absolute difference of a colour value.
    pub max_abs: f64,
    /// Largest relative difference |b - a| / |a| over values with |a| above 1e-6 of the
    /// reference's largest value.
    pub max_rel: f64,
    /// Mean luminance of the test image over that of the reference.
    pub mean_luminance_ratio: f64,
    /// 20 log10(range of log2 L / RMSE of log2 L) over pixels positive in both.
    pub log_psnr_db: f64,
    /// Percent of pixels with CIEDE2000 above `delta_e_threshold`, each pixel judged in
    /// L*a*b* relative to a white of the brighter of its two luminances (adapted to the
    /// pixel, so the measure is independent of absolute level).
    pub over_delta_e_percent: f64,
    /// The threshold used.
    pub delta_e_threshold: f64,
}

/// Compare `test` against `reference`.
pub fn compare(reference: &Image, test: &Image, delta_e_threshold: f64) -> Result<Comparison> {
    if reference.width() != test.width() || reference.height() != test.height() {
        return Err(ImageError::new(
            ErrorKind::Malformed,
            format!(
                "sizes differ: {} x {} vs {} x {}",
                reference.width(),
                reference.height(),
                test.width(),
                test.height()
            ),
            Position::None,
        ));
    }
    // Bring both to absolute CIE XYZ so colorimetry and exposure differences count as
    // what they mean, not as raw numbers.
    let xyz = |img: &Image| -> Result<Vec<[f64; 3]>> {
        let m = img.colorimetry.to_xyz_matrix()?;
        let k = 1.0 / img.exposure;
        let c = img.channels().count();
        Ok(img
            .data()
            .chunks_exact(c)
            .map(|p| {
                if img.channels() == Channels::Y {
                    let y = p[0] as f64 * k;
                    [y, y, y]
                } else {
                    m.apply([p[0] as f64 * k, p[1] as f64 * k, p[2] as f64 * k])
                }
            })
            .collect())
    };
    let a = xyz(reference)?;
    let b = xyz(test)?;
    let peak = a.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    let floor = peak * 1e-6;
    let (mut se, mut max_abs, mut max_rel) = (0.0, 0.0_f64, 0.0_f64);
    let (mut ya, mut yb) = (0.0, 0.0);
    let (mut log_se, mut log_n, mut log_min, mut log_max) =
        (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY);
    let mut over = 0usize;
    for (pa, pb) in a.iter().zip(&b) {
        for k in 0..3 {
            let d = pb[k] - pa[k];
            se += d * d;
            max_abs = max_abs.max(d.abs());
            if pa[k].abs() > floor {
                max_rel = max_rel.max(d.abs() / pa[k].abs());
            }
        }
        ya += pa[1];
        yb += pb[1];
        if pa[1] > 0.0 && pb[1] > 0.0 {
            let (la, lb) = (pa[1].log2(), pb[1].log2());
            log_se += (la - lb).powi(2);
            log_n += 1;
            log_min = log_min.min(la);
            log_max = log_max.max(la);
        }
        let white_y = pa[1].max(pb[1]);
        if white_y > 0.0 {
            let white = [white_y * 0.950_47, white_y, white_y * 1.088_83];
            let de = DeltaE::Ciede2000.between(xyz_to_lab(*pa, white), xyz_to_lab(*pb, white));
            if de > delta_e_threshold {
                over += 1;
            }
        }
    }
    let n = a.len() as f64;
    let log_rmse = if log_n > 0 {
        (log_se / log_n as f64).sqrt()
    } else {
        0.0
    };
    let range = (log_max - log_min).max(1.0);
    Ok(Comparison {
        rmse: (se / (3.0 * n)).sqrt(),
        max_abs,
        max_rel,
        mean_luminance_ratio: if ya != 0.0 { yb / ya } else { f64::NAN },
        log_psnr_db: if log_rmse > 0.0 {
            20.0 * (range / log_rmse).log10()
        } else {
            f64::INFINITY
        },
        over_delta_e_percent: 100.0 * over as f64 / n,
        delta_e_threshold,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_have_no_error() {
        let a = Image::from_data(2, 1, Channels::Rgb, vec![1.0, 0.5, 0.2, 3.0, 2.0, 1.0]).unwrap();
        let c = compare(&a, &a, 1.0).unwrap();
        assert_eq!(c.rmse, 0.0);
        assert_eq!(c.max_rel, 0.0);
        assert_eq!(c.mean_luminance_ratio, 1.0);
        assert!(c.log_psnr_db.is_infinite());
        assert_eq!(c.over_delta_e_percent, 0.0);
    }

    #[test]
    fn exposure_is_taken_into_account() {
        let a = Image::from_data(1, 1, Channels::Rgb, vec![1.0, 1.0, 1.0]).unwrap();
        let mut b = a.clone();
        b.apply_exposure(4.0);
        assert!(compare(&a, &b, 1.0).unwrap().max_rel < 1e-12);
        let mut c = a.clone();
        c.data_mut()[0] = 1.1;
        let r = compare(&a, &c, 1.0).unwrap();
        assert!(
            (r.max_rel - 0.1).abs() < 0.05 && r.over_delta_e_percent == 100.0,
            "{r:?}"
        );
        let d = Image::from_data(2, 1, Channels::Rgb, vec![0.0; 6]).unwrap();
        assert!(compare(&a, &d, 1.0).is_err());
    }
}
