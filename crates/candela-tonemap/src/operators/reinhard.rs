//! Reinhard, Stark, Shirley and Ferwerda, "Photographic tone reproduction for digital
//! images", ACM Transactions on Graphics 21(3) (SIGGRAPH 2002), pp. 267–276.
//!
//! Global operator (§3.1): the picture is scaled to the key `a` of a photographic
//! exposure, `Lm = a / Lwa · Lw` (Eq. 2, `Lwa` the log-mean of Eq. 1), then compressed
//! with a burn-out of the brightest values,
//! `Ld = Lm (1 + Lm / Lwhite²) / (1 + Lm)` (Eq. 4), `Lwhite` the smallest scaled
//! luminance that becomes white (default: the largest in the picture, as the paper
//! suggests; then nothing burns out and the brightest pixel lands exactly on 1).
//!
//! Local operator (§3.2, "automatic dodging and burning"): centre-surround Gaussian
//! responses `V1(s) = Lm ⊗ R1(s)` with `R1 = exp(−r² / (α1 s)²) / π (α1 s)²`,
//! `α1 = 1 / 2√2`, surround `α2 = 1.6 α1` (Eq. 5–6), on 8 scales `s = 1.6^i` pixels;
//! the activity `V = (V1 − V2) / (2^φ a / s² + V1)` (Eq. 7) picks per pixel the largest
//! scale with `|V| < ε` (Eq. 8), and `Ld = Lm / (1 + V1(s_m))` (Eq. 9). Paper values:
//! φ = 8, ε = 0.05. The surround at scale `s` is the centre at `1.6 s`, so 9 separable
//! Gaussian blurs (σ = α1 s / √2 = s / 4) serve all scales.
//!
//! pfstmo_reinhard02 (pfstools 2.2) has the same key and the same default `Lwhite`, but
//! φ = 1 instead of the paper's 8; its local variant (`--scales`) spreads 8 scales
//! between 1 and 43 pixels and keeps the scale at which the activity first exceeds ε
//! (the paper: the largest scale below ε).

use candela_image::Image;
use rayon::prelude::*;

use super::{check, gaussian_blur, Prepared};
use crate::display::Display;
use crate::error::Result;

/// Parameters of the global operator [`reinhard`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReinhardOptions {
    /// Key value `a` (0.18: a normal-key scene).
    pub key: f64,
    /// `Lwhite` in units of the scaled luminance `Lm`; `None`: the largest `Lm`.
    pub white: Option<f64>,
    /// Colour saturation exponent.
    pub saturation: f64,
}

impl Default for ReinhardOptions {
    fn default() -> Self {
        ReinhardOptions {
            key: 0.18,
            white: None,
            saturation: 1.0,
        }
    }
}

impl ReinhardOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Reinhard et al. 2002 photographic (global), key {}, Lwhite {}, saturation {}",
            self.key,
            self.white.map_or("max".to_string(), |w| w.to_string()),
            self.saturation
        )
    }
}

/// Parameters of the local operator [`reinhard_local`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReinhardLocalOptions {
    /// Key value `a`.
    pub key: f64,
    /// Sharpening parameter φ.
    pub phi: f64,
    /// Threshold ε on the centre-surround activity.
    pub epsilon: f64,
    /// Number of scales (1.6 apart, the smallest 1 pixel).
    pub scales: usize,
    /// Colour saturation exponent.
    pub saturation: f64,
}

impl Default for ReinhardLocalOptions {
    fn default() -> Self {
        ReinhardLocalOptions {
            key: 0.18,
            phi: 8.0,
            epsilon: 0.05,
            scales: 8,
            saturation: 1.0,
        }
    }
}

impl ReinhardLocalOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Reinhard et al. 2002 photographic dodging and burning, key {}, phi {}, epsilon {}, {} scales, saturation {}",
            self.key, self.phi, self.epsilon, self.scales, self.saturation
        )
    }
}

/// Eq. 4: display value of scaled luminance `lm` with white point `white`.
pub fn global_curve(lm: f64, white: f64) -> f64 {
    lm * (1.0 + lm / (white * white)) / (1.0 + lm)
}

/// The ratio between successive scales and the centre's α1 (paper §3.2).
pub const SCALE_RATIO: f64 = 1.6;
/// α1 = 1 / (2√2).
pub const ALPHA_1: f64 = 0.353_553_390_593_273_8;

fn scaled(p: &Prepared, key: f64) -> (Vec<f32>, f64) {
    let lwa = p.log_mean();
    let k = (key / lwa) as f32;
    (p.lum.par_iter().map(|&l| l * k).collect(), lwa)
}

/// Tone-map `img` with the global photographic operator.
pub fn reinhard(img: &Image, opts: &ReinhardOptions, display: &Display) -> Result<Image> {
    check("key", opts.key, 1e-6, 100.0)?;
    check("saturation", opts.saturation, 0.0, 10.0)?;
    if let Some(w) = opts.white {
        check("white", w, 1e-9, 1e30)?;
    }
    let p = Prepared::new(img)?;
    let (lm, _) = scaled(&p, opts.key);
    let white = match opts.white {
        Some(w) => w,
        None => {
            let m = lm.par_iter().cloned().reduce(|| 0.0, f32::max) as f64;
            if m > 0.0 {
                m
            } else {
                1.0
            }
        }
    };
    let inv_w2 = (1.0 / (white * white)) as f32;
    let ld: Vec<f32> = lm
        .par_iter()
        .map(|&l| l * (1.0 + l * inv_w2) / (1.0 + l))
        .collect();
    p.finish(&ld, opts.saturation, display)
}

/// Tone-map `img` with the local dodging-and-burning operator.
pub fn reinhard_local(
    img: &Image,
    opts: &ReinhardLocalOptions,
    display: &Display,
) -> Result<Image> {
    check("key", opts.key, 1e-6, 100.0)?;
    check("phi", opts.phi, 0.0, 64.0)?;
    check("epsilon", opts.epsilon, 1e-9, 1e9)?;
    check("scales", opts.scales as f64, 1.0, 16.0)?;
    check("saturation", opts.saturation, 0.0, 10.0)?;
    let p = Prepared::new(img)?;
    let (w, h) = (p.width, p.height);
    let (lm, _) = scaled(&p, opts.key);
    let sigma = |i: usize| ALPHA_1 * SCALE_RATIO.powi(i as i32) / std::f64::consts::SQRT_2;
    let num = (2f64.powf(opts.phi) * opts.key) as f32;
    let eps = opts.epsilon as f32;
    // Per pixel: the centre response at the chosen scale, and whether the search stopped.
    let mut v1 = gaussian_blur(&lm, w, h, sigma(0));
    let mut chosen = v1.clone();
    let mut done = vec![false; w * h];
    for i in 0..opts.scales {
        let v2 = gaussian_blur(&lm, w, h, sigma(i + 1));
        let s = SCALE_RATIO.powi(i as i32) as f32;
        let bias = num / (s * s);
        chosen
            .par_iter_mut()
            .zip(done.par_iter_mut())
            .zip(v1.par_iter().zip(v2.par_iter()))
            .for_each(|((c, d), (&a, &b))| {
                if *d {
                    return;
                }
                let v = (a - b) / (bias + a);
                if v.abs() < eps {
                    *c = a;
                } else {
                    *d = true;
                }
            });
        v1 = v2;
    }
    let ld: Vec<f32> = lm
        .par_iter()
        .zip(chosen.par_iter())
        .map(|(&l, &c)| l / (1.0 + c))
        .collect();
    p.finish(&ld, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn global_curve_by_hand() {
        // Lm = 1, Lwhite = 2: 1 · (1 + 1/4) / 2 = 0.625.
        assert!((global_curve(1.0, 2.0) - 0.625).abs() < 1e-12);
        // Lm = Lwhite gives exactly 1.
        assert!((global_curve(7.0, 7.0) - 1.0).abs() < 1e-12);
        // Monotonic below Lwhite.
        let mut last = 0.0;
        for i in 1..1000 {
            let v = global_curve(i as f64 * 0.01, 10.0);
            assert!(v > last);
            last = v;
        }
    }

    #[test]
    fn global_on_a_known_picture() {
        // Two pixels, 1 and 100 cd/m²: Lwa = sqrt((1 + δ)(100 + δ)) ≈ 10.
        let img = grey(2, 1, &[1.0, 100.0]);
        let out = reinhard(&img, &ReinhardOptions::default(), &linear_display()).unwrap();
        let lwa = ((1.0f64 + 1e-4) * (100.0 + 1e-4)).sqrt();
        let lm = [0.18 / lwa, 18.0 / lwa];
        let want = [global_curve(lm[0], lm[1]), 1.0];
        let d = out.data();
        // Display values are linear (to_display does not encode): compare directly.
        assert!((d[0] as f64 - want[0]).abs() < 1e-4, "{d:?} {want:?}");
        assert!((d[3] as f64 - want[1]).abs() < 1e-4, "{d:?}");
        // By hand: Lm0 = 0.0180, Lwhite = 1.80: 0.0180 (1 + 0.0180 / 3.24) / 1.0180 = 0.01778.
        assert!((d[0] - 0.01778).abs() < 1e-4);
    }

    #[test]
    fn local_is_global_without_white_on_flat_areas() {
        // On a constant picture every scale agrees, V = 0, and Ld = Lm / (1 + Lm).
        let img = grey(16, 12, &[5.0; 192]);
        let out =
            reinhard_local(&img, &ReinhardLocalOptions::default(), &linear_display()).unwrap();
        let lm = 0.18 * 5.0 / (5.0 + 1e-4);
        let want = lm / (1.0 + lm);
        assert!(out.data().iter().all(|v| (*v as f64 - want).abs() < 1e-4));
    }

    #[test]
    fn local_keeps_edges_and_range() {
        let img = hdr_scene(64, 32);
        let out =
            reinhard_local(&img, &ReinhardLocalOptions::default(), &linear_display()).unwrap();
        assert_displayable(&out);
        // Brighter parts of the ramp stay brighter (row 5, left to right, 8 apart).
        let row: Vec<f32> = (0..8)
            .map(|i| out.data()[(5 * 64 + i * 8) * 3 + 1])
            .collect();
        assert!(row.windows(2).all(|p| p[1] > p[0]), "{row:?}");
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            assert_displayable(
                &reinhard(&img, &ReinhardOptions::default(), &linear_display()).unwrap(),
            );
            assert_displayable(
                &reinhard_local(&img, &ReinhardLocalOptions::default(), &linear_display()).unwrap(),
            );
        }
        let o = ReinhardOptions {
            key: -1.0,
            ..Default::default()
        };
        assert!(reinhard(&grey(1, 1, &[1.0]), &o, &linear_display()).is_err());
    }
}
