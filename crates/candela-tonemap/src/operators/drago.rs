//! Drago, Myszkowski, Annen and Chiba, "Adaptive logarithmic mapping for displaying
//! high contrast scenes", Computer Graphics Forum 22(3) (Eurographics 2003),
//! pp. 419–426.
//!
//! Eq. 4: with world luminances scaled by the world adaptation (`Lw / Lwa`, `Lwa` the
//! log-mean), the logarithm's base moves from 2 (dark) to 10 (bright) with Perlin's
//! bias function:
//!
//! `Ld = (Ldmax · 0.01 / log10(Lwmax + 1)) · ln(Lw + 1) / ln(2 + 8 (Lw / Lwmax)^(ln b / ln 0.5))`
//!
//! Paper values: bias `b = 0.85`, `Ldmax = 100` cd/m² (the reference display, so that
//! `Lwmax` maps to 1 = display white). pfstmo_drago03 has the same bias and the same
//! normalisation (its `Ldmax` is fixed at 100).

use candela_image::Image;
use rayon::prelude::*;

use super::{check, Prepared};
use crate::display::Display;
use crate::error::Result;

/// Parameters of [`drago`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragoOptions {
    /// Bias `b` (0.7..0.9 in the paper; 0.85 default).
    pub bias: f64,
    /// `Ldmax` of Eq. 4, cd/m² (100: the brightest world pixel maps to display white).
    pub ld_max: f64,
    /// Exposure factor applied to `Lw / Lwa` (1 in the paper's results).
    pub exposure: f64,
    /// Colour saturation exponent.
    pub saturation: f64,
}

impl Default for DragoOptions {
    fn default() -> Self {
        DragoOptions {
            bias: 0.85,
            ld_max: 100.0,
            exposure: 1.0,
            saturation: 1.0,
        }
    }
}

impl DragoOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Drago et al. 2003 adaptive logarithmic, bias {}, Ldmax {}, exposure {}, saturation {}",
            self.bias, self.ld_max, self.exposure, self.saturation
        )
    }
}

/// Eq. 4 for one (adaptation-scaled) world luminance `lw` and maximum `lw_max`.
pub fn curve(lw: f64, lw_max: f64, bias: f64, ld_max: f64) -> f64 {
    if !(lw > 0.0 && lw_max > 0.0) {
        return 0.0;
    }
    let p = bias.ln() / 0.5f64.ln();
    let scale = ld_max * 0.01 / (lw_max + 1.0).log10();
    scale * (lw + 1.0).ln() / (2.0 + 8.0 * (lw / lw_max).powf(p)).ln()
}

/// Tone-map `img` with Drago's adaptive logarithmic mapping.
pub fn drago(img: &Image, opts: &DragoOptions, display: &Display) -> Result<Image> {
    check("bias", opts.bias, 0.01, 0.99)?;
    check("Ldmax", opts.ld_max, 1e-6, 1e9)?;
    check("exposure", opts.exposure, 1e-12, 1e12)?;
    check("saturation", opts.saturation, 0.0, 10.0)?;
    let p = Prepared::new(img)?;
    let k = opts.exposure / p.log_mean();
    let lw_max = p.max_luminance() * k;
    let pw = (opts.bias.ln() / 0.5f64.ln()) as f32;
    let scale = if lw_max > 0.0 {
        (opts.ld_max * 0.01 / (lw_max + 1.0).log10()) as f32
    } else {
        0.0
    };
    let (kf, inv_max) = (
        k as f32,
        if lw_max > 0.0 { 1.0 / lw_max } else { 0.0 } as f32,
    );
    let ld: Vec<f32> = p
        .lum
        .par_iter()
        .map(|&l| {
            let lw = l * kf;
            scale * lw.ln_1p() / (2.0 + 8.0 * (lw * inv_max).powf(pw)).ln()
        })
        .collect();
    p.finish(&ld, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn curve_by_hand() {
        // The maximum maps to Ldmax / 100: ln(x + 1) / log10(x + 1) / ln 10 = 1.
        assert!((curve(50.0, 50.0, 0.85, 100.0) - 1.0).abs() < 1e-12);
        // Lw = 1, Lwmax = 100, b = 0.85: p = ln 0.85 / ln 0.5 = 0.234465;
        // 0.01^p = 0.339680; ln(2 + 2.717437) = 1.551266;
        // Ld = (1 / 2.004321) · 0.693147 / 1.551266 = 0.222932.
        let v = curve(1.0, 100.0, 0.85, 100.0);
        assert!((v - 0.222932).abs() < 1e-5, "{v}");
        // Monotonic.
        let mut last = 0.0;
        for i in 1..2000 {
            let v = curve(i as f64 * 0.05, 100.0, 0.85, 100.0);
            assert!(v > last);
            last = v;
        }
    }

    #[test]
    fn operator_matches_the_curve() {
        let img = grey(3, 1, &[1.0, 10.0, 100.0]);
        let out = drago(&img, &DragoOptions::default(), &linear_display()).unwrap();
        let lwa = ((1.0f64 + 1e-4) * (10.0 + 1e-4) * (100.0 + 1e-4)).cbrt();
        for (i, l) in [1.0, 10.0, 100.0].iter().enumerate() {
            let want = curve(l / lwa, 100.0 / lwa, 0.85, 100.0);
            assert!((out.data()[3 * i] as f64 - want).abs() < 1e-4);
        }
        assert!((out.data()[6] - 1.0).abs() < 1e-5);
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            assert_displayable(&drago(&img, &DragoOptions::default(), &linear_display()).unwrap());
        }
        let o = DragoOptions {
            bias: 1.5,
            ..Default::default()
        };
        assert!(drago(&grey(1, 1, &[1.0]), &o, &linear_display()).is_err());
    }
}
