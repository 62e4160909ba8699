//! Ward's contrast-based scale factor: G. Ward, "A contrast-based scalefactor for
//! luminance display", in P. Heckbert (ed.), *Graphics Gems IV*, Academic Press 1994,
//! pp. 415–421.
//!
//! One linear scale factor chosen so that a just-noticeable difference at the world
//! adaptation level `Lwa` maps to a just-noticeable difference at the display
//! adaptation level `Lda = Ldmax / 2` (Blackwell's threshold model,
//! `ΔL(La) = 0.0594 (1.219 + La^0.4)^2.5`):
//!
//! `Ld = m · Lw`, `m = ((1.219 + (Ldmax/2)^0.4) / (1.219 + Lwa^0.4))^2.5`,
//!
//! so the display-relative value is `m · Lw / Ldmax`. The paper takes `Lwa` as the
//! world adaptation luminance; here, by default, the log-mean luminance of the picture
//! (Reinhard et al. 2002 Eq. 1). pfstools has no Ward 1994 operator.

use candela_image::Image;
use rayon::prelude::*;

use super::{check, Prepared};
use crate::display::Display;
use crate::error::Result;

/// Parameters of [`ward94`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ward94Options {
    /// World adaptation luminance in cd/m²; `None`: the log-mean of the picture.
    pub adaptation: Option<f64>,
    /// Colour saturation exponent `s` (1 keeps the colour).
    pub saturation: f64,
}

impl Default for Ward94Options {
    fn default() -> Self {
        Ward94Options {
            adaptation: None,
            saturation: 1.0,
        }
    }
}

impl Ward94Options {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Ward 1994 contrast-based scale factor, Lwa {}, saturation {}",
            self.adaptation
                .map_or("log-mean".to_string(), |a| format!("{a} cd/m2")),
            self.saturation
        )
    }
}

/// Ward's scale factor `m` (world cd/m² to display cd/m²) for world adaptation `lwa` and
/// display maximum `ld_max`, both cd/m².
pub fn scale_factor(lwa: f64, ld_max: f64) -> f64 {
    ((1.219 + (ld_max / 2.0).powf(0.4)) / (1.219 + lwa.max(0.0).powf(0.4))).powf(2.5)
}

/// Tone-map `img` with Ward's 1994 scale factor.
pub fn ward94(img: &Image, opts: &Ward94Options, display: &Display) -> Result<Image> {
    check("saturation", opts.saturation, 0.0, 10.0)?;
    let p = Prepared::new(img)?;
    let lwa = match opts.adaptation {
        Some(a) => {
            check("adaptation luminance", a, 0.0, 1e12)?;
            a
        }
        None => p.log_mean(),
    };
    let sf = (scale_factor(lwa, display.range.ld_max) / display.range.ld_max) as f32;
    let ld: Vec<f32> = p.lum.par_iter().map(|&l| l * sf).collect();
    p.finish(&ld, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn scale_factor_by_hand() {
        // Lwa = 1, Ldmax = 100: ((1.219 + 50^0.4) / (1.219 + 1))^2.5.
        // 50^0.4 = 4.78176; (6.00076 / 2.219)^2.5 = 2.70426^2.5 = 12.0260.
        let m = scale_factor(1.0, 100.0);
        assert!((m - 12.0260).abs() < 1e-3, "{m}");
        // Lwa = Lda: the identity.
        assert!((scale_factor(50.0, 100.0) - 1.0).abs() < 1e-12);
        // Brighter worlds get smaller factors.
        assert!(scale_factor(1000.0, 100.0) < scale_factor(10.0, 100.0));
    }

    #[test]
    fn maps_linearly_with_the_log_mean() {
        // Uniform 1 cd/m² picture: Lwa = 1 + δ, Ld = m · 1 / 100.
        let img = grey(4, 4, &[1.0; 16]);
        let out = ward94(&img, &Ward94Options::default(), &linear_display()).unwrap();
        let want = scale_factor(1.0 + super::super::LOG_DELTA, 100.0) / 100.0;
        assert!(out.data().iter().all(|v| (*v as f64 - want).abs() < 1e-4));
        // Fixed adaptation, two luminances: twice the luminance, twice the value.
        let img = grey(2, 1, &[0.1, 0.2]);
        let o = Ward94Options {
            adaptation: Some(10.0),
            ..Default::default()
        };
        let out = ward94(&img, &o, &linear_display()).unwrap();
        let d = out.data();
        assert!((d[3] / d[0] - 2.0).abs() < 1e-4, "{d:?}");
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            let out = ward94(&img, &Ward94Options::default(), &linear_display()).unwrap();
            assert_displayable(&out);
        }
        let o = Ward94Options {
            saturation: f64::NAN,
            ..Default::default()
        };
        assert!(ward94(&grey(1, 1, &[1.0]), &o, &linear_display()).is_err());
    }
}
