//! Ferwerda, Pattanaik, Shirley and Greenberg, "A model of visual adaptation for
//! realistic image synthesis", SIGGRAPH 1996, pp. 249–258.
//!
//! Two linear scale factors, one for cones and one for rods, each matching threshold
//! contrast at the world adaptation `Lwa` to threshold contrast at the display
//! adaptation `Lda = Ldmax / 2` (§4): `mp = tp(Lda) / tp(Lwa)`, `ms = ts(Lda) / ts(Lwa)`
//! with the threshold-versus-intensity fits of the paper (log10 cd/m²):
//!
//! - photopic `log tp(La)`: −0.72 below log La = −2.6; `log La − 1.255` above 1.9;
//!   `(0.249 log La + 0.65)^2.7 − 0.72` between;
//! - scotopic `log ts(La)`: −2.86 below log La = −3.94; `log La − 0.395` above −1.44;
//!   `(0.405 log La + 1.6)^2.18 − 2.86` between.
//!
//! The display luminance is the photopic (colour) term plus the scotopic (achromatic)
//! term weighted by the mesopic factor `k` (§4.3): `Ld = mp Lw + k ms Ls`, `k` 1 below
//! log Lwa = −2.5, 0 above 0.8 and linear in log Lwa between. `Ls` is the scotopic
//! luminance from XYZ (seed App. F Eq. 13); grey pictures count as equal-energy white.
//! `Lwa` is by default the log-mean luminance. pfstools has no Ferwerda operator.

use candela_image::Image;
use rayon::prelude::*;

use super::{check, Prepared};
use crate::display::Display;
use crate::error::Result;
use crate::vision::{scotopic_luminance, SCOTOPIC_WHITE_RATIO_EQ13};

/// Parameters of [`ferwerda`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FerwerdaOptions {
    /// World adaptation luminance, cd/m²; `None`: the log-mean of the picture.
    pub adaptation: Option<f64>,
    /// Colour saturation exponent (photopic term).
    pub saturation: f64,
}

impl Default for FerwerdaOptions {
    fn default() -> Self {
        FerwerdaOptions {
            adaptation: None,
            saturation: 1.0,
        }
    }
}

impl FerwerdaOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Ferwerda et al. 1996 photopic/scotopic scale factors, Lwa {}, saturation {}",
            self.adaptation
                .map_or("log-mean".to_string(), |a| format!("{a} cd/m2")),
            self.saturation
        )
    }
}

/// Cone threshold tp(La), cd/m².
pub fn photopic_threshold(la: f64) -> f64 {
    let l = la.max(1e-30).log10();
    let r = if l <= -2.6 {
        -0.72
    } else if l >= 1.9 {
        l - 1.255
    } else {
        (0.249 * l + 0.65).powf(2.7) - 0.72
    };
    10f64.powf(r)
}

/// Rod threshold ts(La), scotopic cd/m².
pub fn scotopic_threshold(la: f64) -> f64 {
    let l = la.max(1e-30).log10();
    let r = if l <= -3.94 {
        -2.86
    } else if l >= -1.44 {
        l - 0.395
    } else {
        (0.405 * l + 1.6).powf(2.18) - 2.86
    };
    10f64.powf(r)
}

/// Mesopic weight of the rod term at world adaptation `lwa`.
pub fn mesopic_factor(lwa: f64) -> f64 {
    let l = lwa.max(1e-30).log10();
    ((0.8 - l) / 3.3).clamp(0.0, 1.0)
}

/// The scale factors `(mp, ms, k)` for world adaptation `lwa` and display maximum
/// `ld_max`.
pub fn scale_factors(lwa: f64, ld_max: f64) -> (f64, f64, f64) {
    let lda = ld_max / 2.0;
    (
        photopic_threshold(lda) / photopic_threshold(lwa),
        scotopic_threshold(lda) / scotopic_threshold(lwa),
        mesopic_factor(lwa),
    )
}

/// Tone-map `img` with Ferwerda's visual adaptation model.
pub fn ferwerda(img: &Image, opts: &FerwerdaOptions, display: &Display) -> Result<Image> {
    check("saturation", opts.saturation, 0.0, 10.0)?;
    let p = Prepared::new(img)?;
    let lwa = match opts.adaptation {
        Some(a) => {
            check("adaptation luminance", a, 1e-12, 1e12)?;
            a
        }
        None => p.log_mean(),
    };
    let ld_max = display.range.ld_max;
    let (mp, ms, k) = scale_factors(lwa, ld_max);
    let photopic = (mp / ld_max) as f32;
    let ld: Vec<f32> = p.lum.par_iter().map(|&l| l * photopic).collect();
    let grey: Vec<f32> = if k > 0.0 {
        let s = k * ms / ld_max;
        let colour = p.colorimetry.is_some();
        (0..p.len())
            .into_par_iter()
            .map(|i| {
                let ls = if colour {
                    scotopic_luminance(p.xyz(i))
                } else {
                    p.lum[i] as f64 * SCOTOPIC_WHITE_RATIO_EQ13
                };
                (s * ls.max(0.0)) as f32
            })
            .collect()
    } else {
        Vec::new()
    };
    p.finish_with_grey(&ld, &grey, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn thresholds_by_hand() {
        // Photopic at 100 cd/m²: Weber branch, 10^(2 − 1.255) = 5.5590.
        assert!((photopic_threshold(100.0) - 5.5590).abs() < 1e-3);
        // Photopic at 1 cd/m²: 0.65^2.7 − 0.72 = 0.31251 − 0.72 → 10^−0.40749 = 0.39130.
        assert!((photopic_threshold(1.0) - 0.39130).abs() < 1e-4);
        // Scotopic at 0.01: (0.405·(−2) + 1.6)^2.18 − 2.86 = 0.79^2.18 − 2.86 = −2.26183.
        assert!((scotopic_threshold(0.01).log10() + 2.26183).abs() < 1e-4);
        assert!((scotopic_threshold(1e-6) - 10f64.powf(-2.86)).abs() < 1e-12);
        assert_eq!(mesopic_factor(1e-3), 1.0);
        assert_eq!(mesopic_factor(100.0), 0.0);
        // log Lwa = −0.85: (0.8 + 0.85) / 3.3 = 0.5.
        assert!((mesopic_factor(10f64.powf(-0.85)) - 0.5).abs() < 1e-12);
        // Monotonic thresholds.
        let mut last = (0.0, 0.0);
        for i in -60..60 {
            let la = 10f64.powf(i as f64 / 10.0);
            let t = (photopic_threshold(la), scotopic_threshold(la));
            assert!(t.0 >= last.0 && t.1 >= last.1);
            last = t;
        }
    }

    #[test]
    fn photopic_scene_is_linear_with_mp() {
        // 200 cd/m² world, Ldmax 100: k = 0, Ld = mp Lw / 100, mp = tp(50) / tp(Lwa).
        let img = grey(2, 2, &[200.0; 4]);
        let o = FerwerdaOptions {
            adaptation: Some(200.0),
            ..Default::default()
        };
        let out = ferwerda(&img, &o, &linear_display()).unwrap();
        // tp(50): log 50 = 1.69897 < 1.9, (0.249 · 1.69897 + 0.65)^2.7 − 0.72 = 0.48965,
        // 10^0.48965 = 3.0878; tp(200) = 200 · 10^−1.255 = 11.118 (Weber branch);
        // mp = 0.27773, Ld = 0.27773 · 200 / 100 = 0.55546.
        assert!(
            out.data().iter().all(|v| (v - 0.55546).abs() < 1e-4),
            "{:?}",
            out.data()
        );
    }

    #[test]
    fn dark_scene_gets_the_grey_rod_term() {
        let mut img =
            Image::from_data(1, 1, candela_image::Channels::Rgb, vec![0.0, 0.0, 1e-5]).unwrap();
        img.colorimetry = candela_image::Colorimetry::srgb();
        let out = ferwerda(&img, &FerwerdaOptions::default(), &linear_display()).unwrap();
        let d = out.data();
        // A dim pure blue is seen by the rods: a grey floor lifts red and green.
        assert!(d[0] > 0.0 && d[1] > 0.0, "{d:?}");
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            assert_displayable(
                &ferwerda(&img, &FerwerdaOptions::default(), &linear_display()).unwrap(),
            );
        }
    }
}
