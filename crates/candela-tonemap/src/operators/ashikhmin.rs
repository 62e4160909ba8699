//! Ashikhmin, "A tone mapping algorithm for high contrast images", Eurographics
//! Workshop on Rendering 2002, pp. 145–156.
//!
//! Local adaptation by scale selection (§4): `L_s` is the Gaussian-weighted mean
//! luminance at scale `s` (σ = s pixels here), and the adaptation luminance of a pixel
//! is `L_s` for the largest `s` (1 ≤ s ≤ 10) before the relative difference
//! `|L_s − L_2s| / L_s` first reaches the threshold 0.5; where the test fails already
//! at `s = 1` (on an edge) the pixel's own luminance.
//!
//! Tone mapping of the adaptation level (§3) through the perceptual capacity function
//! built from threshold-versus-intensity data (log = natural logarithm):
//!
//! - `C(L) = L / 0.0014` for L < 0.0034,
//! - `2.4483 + log(L / 0.0034) / 0.4027` for 0.0034 ≤ L < 1,
//! - `16.5630 + (L − 1) / 0.4027` for 1 ≤ L < 7.2444,
//! - `32.0693 + log(L / 7.2444) / 0.0556` above,
//!
//! `TM(L) = (C(L) − C(Lwmin)) / (C(Lwmax) − C(Lwmin))` (display-relative, `Ldmax` = 1),
//! and detail is kept by `Ld = L · TM(La) / La` (Eq. 8, the "local contrast"
//! version). Paper values: threshold 0.5, smax 10. The Debian pfstools build has no
//! `pfstmo_ashikhmin02`.

use candela_image::Image;
use rayon::prelude::*;

use super::{check, gaussian_blur_fast, Prepared};
use crate::display::Display;
use crate::error::Result;

/// Parameters of [`ashikhmin`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AshikhminOptions {
    /// Threshold on the relative difference between scales `s` and `2s`.
    pub threshold: f64,
    /// Largest scale in pixels.
    pub max_scale: usize,
    /// Colour saturation exponent.
    pub saturation: f64,
}

impl Default for AshikhminOptions {
    fn default() -> Self {
        AshikhminOptions {
            threshold: 0.5,
            max_scale: 10,
            saturation: 1.0,
        }
    }
}

impl AshikhminOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Ashikhmin 2002 local adaptation by scale selection, threshold {}, scales 1..{} px, saturation {}",
            self.threshold, self.max_scale, self.saturation
        )
    }
}

/// The capacity function C(L) of §3, L in cd/m².
pub fn capacity(l: f64) -> f64 {
    if !(l > 0.0) {
        0.0
    } else if l < 0.0034 {
        l / 0.0014
    } else if l < 1.0 {
        2.4483 + (l / 0.0034).ln() / 0.4027
    } else if l < 7.2444 {
        16.5630 + (l - 1.0) / 0.4027
    } else {
        32.0693 + (l / 7.2444).ln() / 0.0556
    }
}

/// Per-pixel adaptation luminance by scale selection.
pub fn local_adaptation(lum: &[f32], w: usize, h: usize, threshold: f64, smax: usize) -> Vec<f32> {
    let mut planes: Vec<Option<Vec<f32>>> = vec![None; 2 * smax + 1];
    let get = |s: usize, planes: &mut Vec<Option<Vec<f32>>>| {
        if planes[s].is_none() {
            planes[s] = Some(gaussian_blur_fast(lum, w, h, s as f64));
        }
    };
    // Where even the smallest scale fails the test (at an edge), the pixel adapts to
    // itself; a blurred value there would darken the dark side of every edge.
    let mut la = lum.to_vec();
    let mut done = vec![false; w * h];
    let t = threshold as f32;
    for s in 1..=smax {
        get(s, &mut planes);
        get(2 * s, &mut planes);
        let ls = planes[s].take().expect("scale s");
        let l2 = planes[2 * s].as_ref().expect("scale 2s");
        la.par_iter_mut()
            .zip(done.par_iter_mut())
            .zip(ls.par_iter().zip(l2.par_iter()))
            .for_each(|((a, d), (&v, &v2))| {
                if *d {
                    return;
                }
                if v > 0.0 && (v - v2).abs() / v < t {
                    *a = v;
                } else {
                    *d = true;
                }
            });
    }
    la
}

/// Tone-map `img` with Ashikhmin's operator.
pub fn ashikhmin(img: &Image, opts: &AshikhminOptions, display: &Display) -> Result<Image> {
    check("threshold", opts.threshold, 1e-6, 1e6)?;
    check("max scale", opts.max_scale as f64, 1.0, 100.0)?;
    check("saturation", opts.saturation, 0.0, 10.0)?;
    let p = Prepared::new(img)?;
    let (w, h) = (p.width, p.height);
    let lmax = p.max_luminance();
    let lmin = p.lum.par_iter().cloned().reduce(|| f32::MAX, f32::min) as f64;
    let (cmin, cmax) = (capacity(lmin), capacity(lmax));
    if !(cmax > cmin) {
        // A flat picture: mid grey where there is light.
        let ld: Vec<f32> = p
            .lum
            .iter()
            .map(|&l| if l > 0.0 { 0.5 } else { 0.0 })
            .collect();
        return p.finish(&ld, opts.saturation, display);
    }
    let la = local_adaptation(&p.lum, w, h, opts.threshold, opts.max_scale);
    let inv = 1.0 / (cmax - cmin);
    let ld: Vec<f32> = p
        .lum
        .par_iter()
        .zip(la.par_iter())
        .map(|(&l, &a)| {
            if l > 0.0 && a > 0.0 {
                let tm = (capacity(a as f64) - cmin) * inv;
                (l as f64 * tm / a as f64) as f32
            } else {
                0.0
            }
        })
        .collect();
    p.finish(&ld, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn capacity_by_hand_and_monotonic() {
        // Joins of the branches: 0.0034 / 0.0014 = 2.4286 ≈ 2.4483; at 1:
        // 2.4483 + ln(294.12) / 0.4027 = 2.4483 + 14.1147 = 16.563; at 7.2444:
        // 16.563 + 6.2444 / 0.4027 = 32.069.
        assert!((capacity(1.0) - 16.5630).abs() < 1e-12);
        assert!((capacity(0.999_999) - 16.563).abs() < 1e-3);
        assert!((capacity(7.2443999) - 32.0693).abs() < 1e-3);
        assert!((capacity(0.001) - 0.001 / 0.0014).abs() < 1e-12);
        // 100 cd/m²: 32.0693 + ln(13.8037) / 0.0556 = 32.0693 + 47.2112 = 79.2805.
        assert!(
            (capacity(100.0) - 79.2805).abs() < 1e-3,
            "{}",
            capacity(100.0)
        );
        let mut last = -1.0;
        for i in -60..60 {
            let c = capacity(10f64.powf(i as f64 / 10.0));
            assert!(c > last);
            last = c;
        }
    }

    #[test]
    fn flat_regions_map_through_tm() {
        // Two flat halves, 0.01 and 100 cd/m²; far from the edge La = L, so
        // Ld = TM(L): 0 for the darkest, 1 for the brightest.
        let (w, h) = (80, 10);
        let lum: Vec<f32> = (0..w * h)
            .map(|i| if i % w < w / 2 { 0.01 } else { 100.0 })
            .collect();
        let out = ashikhmin(
            &grey(w as u32, h as u32, &lum),
            &AshikhminOptions::default(),
            &linear_display(),
        )
        .unwrap();
        let d = out.data();
        assert!(d[3 * (5 * w + 2)].abs() < 1e-4);
        assert!((d[3 * (5 * w + w - 3)] - 1.0).abs() < 1e-4);
        // Scale selection stops at the edge: the dark side near the edge is not lifted
        // by the bright side much (relative change > 0.5 at small scales).
        assert!(
            d[3 * (5 * w + w / 2 - 2)] < 0.05,
            "{}",
            d[3 * (5 * w + w / 2 - 2)]
        );
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            assert_displayable(
                &ashikhmin(&img, &AshikhminOptions::default(), &linear_display()).unwrap(),
            );
        }
        assert_displayable(
            &ashikhmin(
                &hdr_scene(60, 40),
                &AshikhminOptions::default(),
                &linear_display(),
            )
            .unwrap(),
        );
    }
}
