//! The classic tone-mapping operators of the seed's "Image Display" notes, one module
//! each, with the paper next to its code.
//!
//! Every operator works the same way:
//!
//! 1. [`Prepared::new`] reads the picture's luminance in cd/m² (Y times
//!    [`Image::cd_per_unit`]); NaN, ±∞ and negative values count as black.
//! 2. The operator computes a display-relative luminance `Ld` per pixel (1 = display
//!    white).
//! 3. [`Prepared::finish`] puts the colour back by ratio,
//!    `C_out = (C_in / L_in)^s · Ld` with `s` the saturation (1 keeps the colour), and
//!    converts to the display's primaries with [`crate::display::to_display`]. The
//!    result is RGB (an alpha channel is not carried over) with the input's view and
//!    header.
//!
//! The operators are written for speed on two cores: rayon over rows, no allocation
//! per pixel, separable or FFT filters.

use candela_image::{Channels, Colorimetry, Image};
use rayon::prelude::*;

use crate::display::{to_display, Display};
use crate::error::{Result, TonemapError};

pub mod ashikhmin;
pub mod drago;
pub mod durand;
pub mod fattal;
pub mod ferwerda;
pub mod mantiuk08;
pub mod pattanaik;
pub mod reinhard;
pub mod ward94;

pub use ashikhmin::{ashikhmin, AshikhminOptions};
pub use drago::{drago, DragoOptions};
pub use durand::{durand, DurandOptions};
pub use fattal::{fattal, FattalOptions};
pub use ferwerda::{ferwerda, FerwerdaOptions};
pub use mantiuk08::{mantiuk08, Mantiuk08Options};
pub use pattanaik::{pattanaik, pattanaik_sequence, AdaptationState, PattanaikOptions};
pub use reinhard::{reinhard, reinhard_local, ReinhardLocalOptions, ReinhardOptions};
pub use ward94::{ward94, Ward94Options};

/// Offset added before taking logarithms of luminance, cd/m² (Reinhard et al. 2002's δ).
pub const LOG_DELTA: f64 = 1e-4;

/// A picture ready for an operator: clean colour, luminance in cd/m².
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Colour per pixel (3 values, file units), unusable values set to 0; grey
    /// pictures repeat Y.
    pub rgb: Vec<f32>,
    /// Luminance per pixel, cd/m².
    pub lum: Vec<f32>,
    /// cd/m² per unit of file value.
    pub cd_per_unit: f64,
    /// What the colour values mean (grey pictures: the display's, filled in by
    /// [`Prepared::finish`]).
    pub colorimetry: Option<Colorimetry>,
    /// Matrix rows to CIE XYZ (for the scotopic luminance); identity for grey.
    pub to_xyz: [[f64; 3]; 3],
    /// The picture's view, pixel aspect and header, carried to the result.
    view: Option<String>,
    pixel_aspect: f64,
    header: Vec<String>,
}

impl Prepared {
    /// Read `img`: its luminance in cd/m² and clean colour values.
    pub fn new(img: &Image) -> Result<Prepared> {
        let cdu = img.cd_per_unit();
        if !(cdu > 0.0 && cdu.is_finite()) {
            return Err(TonemapError::Invalid(format!(
                "the picture's scale ({cdu} cd/m2 per unit) is unusable"
            )));
        }
        let (w, h) = (img.width() as usize, img.height() as usize);
        let grey = img.channels() == Channels::Y;
        let (colorimetry, to_xyz) = if grey {
            (None, candela_color::Mat3::IDENTITY.0)
        } else {
            (Some(img.colorimetry), img.colorimetry.to_xyz_matrix()?.0)
        };
        let k = to_xyz[1];
        let c = img.channels().count();
        let ok = |v: f32| if v.is_finite() && v > 0.0 { v } else { 0.0 };
        let mut rgb = vec![0.0f32; w * h * 3];
        let mut lum = vec![0.0f32; w * h];
        rgb.par_chunks_mut(3)
            .zip(lum.par_iter_mut())
            .zip(img.data().par_chunks(c))
            .for_each(|((o, l), p)| {
                if grey {
                    let v = ok(p[0]);
                    o.copy_from_slice(&[v, v, v]);
                    *l = (v as f64 * cdu) as f32;
                } else {
                    o.copy_from_slice(&[ok(p[0]), ok(p[1]), ok(p[2])]);
                    let y = k[0] * o[0] as f64 + k[1] * o[1] as f64 + k[2] * o[2] as f64;
                    let y = (y * cdu) as f32;
                    *l = if y.is_finite() && y > 0.0 { y } else { 0.0 };
                }
            });
        Ok(Prepared {
            width: w,
            height: h,
            rgb,
            lum,
            cd_per_unit: cdu,
            colorimetry,
            to_xyz,
            view: img.view.clone(),
            pixel_aspect: img.pixel_aspect,
            header: img.header.clone(),
        })
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.lum.len()
    }

    /// True for a picture without pixels (never: images have at least one).
    pub fn is_empty(&self) -> bool {
        self.lum.is_empty()
    }

    /// Largest luminance, cd/m² (0 for an all-black picture).
    pub fn max_luminance(&self) -> f64 {
        self.lum.par_iter().cloned().reduce(|| 0.0, f32::max) as f64
    }

    /// Log-mean luminance as Reinhard et al. 2002 Eq. 1, `exp(mean ln(δ + L))`, cd/m².
    pub fn log_mean(&self) -> f64 {
        log_mean(&self.lum)
    }

    /// CIE XYZ of pixel `i` in cd/m².
    pub fn xyz(&self, i: usize) -> [f64; 3] {
        let p = &self.rgb[3 * i..3 * i + 3];
        let m = &self.to_xyz;
        let s = self.cd_per_unit;
        [0, 1, 2]
            .map(|r| (m[r][0] * p[0] as f64 + m[r][1] * p[1] as f64 + m[r][2] * p[2] as f64) * s)
    }

    /// Colour back by ratio (`C_out = (C_in / L_in)^s · Ld`, `ld` display-relative) and
    /// conversion to the display; black pixels become grey of level `Ld`.
    pub fn finish(&self, ld: &[f32], saturation: f64, display: &Display) -> Result<Image> {
        self.finish_with_grey(ld, &[], saturation, display)
    }

    /// As [`Prepared::finish`], plus an achromatic display-relative level added per
    /// pixel (`grey` empty for none), as Ferwerda's scotopic term.
    pub fn finish_with_grey(
        &self,
        ld: &[f32],
        grey: &[f32],
        saturation: f64,
        display: &Display,
    ) -> Result<Image> {
        debug_assert_eq!(ld.len(), self.len());
        let s = saturation as f32;
        let inv = (1.0 / self.cd_per_unit) as f32;
        let mut out = vec![0.0f32; self.len() * 3];
        out.par_chunks_mut(3).enumerate().for_each(|(i, o)| {
            let l = ld[i];
            let l = if l.is_finite() && l > 0.0 { l } else { 0.0 };
            let g = grey.get(i).copied().unwrap_or(0.0);
            let g = if g.is_finite() && g > 0.0 { g } else { 0.0 };
            let y = self.lum[i] * inv;
            let p = &self.rgb[3 * i..3 * i + 3];
            for c in 0..3 {
                let ratio = if y > 0.0 { p[c] / y } else { 1.0 };
                let ratio = if s == 1.0 { ratio } else { ratio.powf(s) };
                let v = ratio * l + g;
                o[c] = if v.is_finite() { v } else { 0.0 };
            }
        });
        let mut img = Image::from_data(self.width as u32, self.height as u32, Channels::Rgb, out)?;
        img.colorimetry = self.colorimetry.unwrap_or(display.colorimetry);
        to_display(&mut img, display)?;
        img.view = self.view.clone();
        img.pixel_aspect = self.pixel_aspect;
        img.header = self.header.clone();
        Ok(img)
    }
}

/// `exp(mean ln(δ + L))` over luminances in cd/m² with δ = [`LOG_DELTA`].
pub fn log_mean(lum: &[f32]) -> f64 {
    if lum.is_empty() {
        return LOG_DELTA;
    }
    let sum: f64 = lum.par_iter().map(|&l| (LOG_DELTA + l as f64).ln()).sum();
    (sum / lum.len() as f64).exp()
}

/// Check a parameter: finite and inside `[lo, hi]`.
pub(crate) fn check(name: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(TonemapError::Invalid(format!(
            "{name} = {v}: must lie in [{lo}, {hi}]"
        )))
    }
}

/// Normalised 1-D Gaussian kernel `exp(−x² / 2σ²)`, radius ⌈3σ⌉ (at least 1 tap).
pub fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    if !(sigma > 0.0) {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil() as usize;
    let k: Vec<f64> = (0..=2 * r)
        .map(|i| {
            let x = i as f64 - r as f64;
            (-x * x / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let s: f64 = k.iter().sum();
    k.iter().map(|v| (v / s) as f32).collect()
}

/// Separable Gaussian blur (standard deviation `sigma` pixels) of a `w`×`h` plane, the
/// edge pixels repeated outward.
pub fn gaussian_blur(src: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    let k = gaussian_kernel(sigma);
    if k.len() == 1 {
        return src.to_vec();
    }
    let r = k.len() / 2;
    // Horizontal pass.
    let mut tmp = vec![0.0f32; w * h];
    tmp.par_chunks_mut(w).zip(src.par_chunks(w)).for_each_init(
        || vec![0.0f32; w + 2 * r],
        |pad, (out, row)| {
            let first = row[0];
            let last = row[w - 1];
            pad[..r].fill(first);
            pad[r..r + w].copy_from_slice(row);
            pad[r + w..].fill(last);
            for (x, o) in out.iter_mut().enumerate() {
                let win = &pad[x..x + k.len()];
                *o = win.iter().zip(&k).map(|(a, b)| a * b).sum();
            }
        },
    );
    // Vertical pass: whole rows at a time (vectorises).
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        o.fill(0.0);
        for (j, &kj) in k.iter().enumerate() {
            let yy = (y + j).saturating_sub(r).min(h - 1);
            let row = &tmp[yy * w..(yy + 1) * w];
            for (a, b) in o.iter_mut().zip(row) {
                *a += kj * b;
            }
        }
    });
    out
}

/// Box widths (odd) of three successive box filters whose combination has variance
/// σ² (Kovesi's "fast almost-Gaussian filtering").
fn box_radii(sigma: f64) -> [usize; 3] {
    let n = 3.0;
    let wi = ((12.0 * sigma * sigma / n) + 1.0).sqrt().floor() as usize;
    let wl = if wi.is_multiple_of(2) { wi - 1 } else { wi };
    let wu = wl + 2;
    let wlf = wl as f64;
    let m = ((12.0 * sigma * sigma - n * wlf * wlf - 4.0 * n * wlf - 3.0 * n) / (-4.0 * wlf - 4.0))
        .round()
        .clamp(0.0, 3.0) as usize;
    [0, 1, 2].map(|i| if i < m { wl / 2 } else { wu / 2 })
}

/// One box filter of radius `r` along rows of a `w`-wide plane, edges repeated.
fn box_rows(src: &[f32], dst: &mut [f32], w: usize, r: usize) {
    let inv = 1.0 / (2 * r + 1) as f32;
    dst.par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .for_each(|(o, row)| {
            let at = |i: isize| row[i.clamp(0, w as isize - 1) as usize];
            let mut acc: f32 = (-(r as isize)..=r as isize).map(at).sum();
            for (x, v) in o.iter_mut().enumerate() {
                *v = acc * inv;
                let xi = x as isize;
                acc += at(xi + r as isize + 1) - at(xi - r as isize);
            }
        });
}

fn transpose_f32(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(h).enumerate().for_each(|(x, col)| {
        for (y, o) in col.iter_mut().enumerate() {
            *o = src[y * w + x];
        }
    });
    out
}

/// Gaussian blur in constant time per pixel: exact FIR below σ = 3, three box
/// filters of the same variance above (peak within 15 % of the Gaussian).
pub fn gaussian_blur_fast(src: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    if sigma < 3.0 {
        return gaussian_blur(src, w, h, sigma);
    }
    let radii = box_radii(sigma);
    let mut a = src.to_vec();
    let mut b = vec![0.0f32; w * h];
    for &r in &radii {
        box_rows(&a, &mut b, w, r);
        std::mem::swap(&mut a, &mut b);
    }
    let mut t = transpose_f32(&a, w, h);
    let mut u = vec![0.0f32; w * h];
    for &r in &radii {
        box_rows(&t, &mut u, h, r);
        std::mem::swap(&mut t, &mut u);
    }
    transpose_f32(&t, h, w)
}

#[cfg(test)]
pub(crate) mod test_util {
    use super::*;

    /// A grey picture (Y channel) of luminances in cd/m² (scale 1).
    pub fn grey(w: u32, h: u32, lum: &[f32]) -> Image {
        let mut img = Image::from_data(w, h, Channels::Y, lum.to_vec()).unwrap();
        img.photometric_scale = 1.0;
        img
    }

    /// A linear-display sRGB display (so output values are display-relative luminance).
    pub fn linear_display() -> Display {
        Display::default()
    }

    /// A wide-range test picture: a luminance ramp over 6 decades with a bright spot.
    pub fn hdr_scene(w: u32, h: u32) -> Image {
        let mut data = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            for x in 0..w {
                let t = x as f32 / (w.max(2) - 1) as f32;
                let mut l = 10f32.powf(-2.0 + 6.0 * t) * (1.0 + 0.3 * ((y as f32) * 0.7).sin());
                if (x as i64 - w as i64 / 3).abs() < 3 && (y as i64 - h as i64 / 2).abs() < 3 {
                    l = 1e5;
                }
                data.extend_from_slice(&[l * 1.1 / 179.0, l / 179.0, l * 0.8 / 179.0]);
            }
        }
        Image::from_data(w, h, Channels::Rgb, data).unwrap()
    }

    /// Pictures that must give a defined result: NaN/Inf/negative pixels, all black,
    /// 1×1, 1×N and N×1.
    pub fn bad_inputs() -> Vec<Image> {
        let mut v = Vec::new();
        let data = vec![
            f32::NAN,
            1.0,
            1.0,
            f32::INFINITY,
            0.5,
            0.5,
            -3.0,
            0.2,
            0.1,
            1.0,
            f32::NEG_INFINITY,
            2.0,
        ];
        v.push(Image::from_data(2, 2, Channels::Rgb, data).unwrap());
        v.push(Image::new(7, 5, Channels::Rgb).unwrap());
        v.push(Image::from_data(1, 1, Channels::Rgb, vec![0.3, 0.2, 0.1]).unwrap());
        v.push(Image::from_data(1, 1, Channels::Y, vec![f32::NAN]).unwrap());
        let col: Vec<f32> = (0..9).map(|i| 10f32.powi(i - 4)).collect();
        v.push(Image::from_data(1, 9, Channels::Y, col.clone()).unwrap());
        v.push(Image::from_data(9, 1, Channels::Y, col).unwrap());
        let mut rgba = Image::new(3, 2, Channels::Rgba).unwrap();
        rgba.data_mut()
            .iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = i as f32 * 0.1);
        v.push(rgba);
        v
    }

    /// The output is finite and within the display cube.
    pub fn assert_displayable(img: &Image) {
        assert!(
            img.data()
                .iter()
                .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
            "{:?}",
            &img.data()[..img.data().len().min(12)]
        );
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::*;
    use super::*;

    #[test]
    fn blur_keeps_constants_and_mass() {
        let w = 17;
        let h = 9;
        let c = vec![2.5f32; w * h];
        let b = gaussian_blur(&c, w, h, 3.0);
        assert!(b.iter().all(|v| (v - 2.5).abs() < 1e-5));
        let mut d = vec![0.0f32; 41 * 41];
        d[20 * 41 + 20] = 1.0;
        let b = gaussian_blur(&d, 41, 41, 2.0);
        let s: f32 = b.iter().sum();
        assert!((s - 1.0).abs() < 1e-4);
        // Variance of the blurred impulse along x is σ².
        let var: f32 = (0..41)
            .map(|x| {
                let col: f32 = (0..41).map(|y| b[y * 41 + x]).sum();
                col * (x as f32 - 20.0).powi(2)
            })
            .sum();
        assert!((var - 4.0).abs() < 0.05, "{var}");
        // 1-pixel-wide planes.
        assert_eq!(gaussian_blur(&[1.0, 2.0], 1, 2, 5.0).len(), 2);
    }

    #[test]
    fn fast_blur_is_almost_gaussian() {
        for sigma in [3.0, 5.5, 12.0] {
            let r = box_radii(sigma);
            let var: f64 = r
                .iter()
                .map(|&r| {
                    let w = (2 * r + 1) as f64;
                    (w * w - 1.0) / 12.0
                })
                .sum();
            assert!((var.sqrt() - sigma).abs() / sigma < 0.1, "{sigma}: {r:?}");
            let (w, h) = (241, 201);
            let mut d = vec![0.0f32; w * h];
            let c = 100 * w + 120;
            d[c] = 1.0;
            let a = gaussian_blur_fast(&d, w, h, sigma);
            let b = gaussian_blur(&d, w, h, sigma);
            let s: f32 = a.iter().sum();
            assert!((s - 1.0).abs() < 1e-3, "{s}");
            let peak = (a[c] - b[c]).abs() / b[c];
            assert!(peak < 0.15, "{sigma}: {peak}");
        }
        let c = gaussian_blur_fast(&[3.0; 40], 8, 5, 4.0);
        assert!(c.iter().all(|v| (v - 3.0).abs() < 1e-5));
    }

    #[test]
    fn prepared_cleans_and_scales() {
        let img = grey(3, 1, &[f32::NAN, -1.0, 4.0]);
        let p = Prepared::new(&img).unwrap();
        assert_eq!(p.lum, vec![0.0, 0.0, 4.0]);
        let lm = p.log_mean();
        let want = ((2.0 * LOG_DELTA.ln() + (4.0 + LOG_DELTA).ln()) / 3.0).exp();
        assert!((lm - want).abs() < 1e-12 * want);
        let mut bad = grey(1, 1, &[1.0]);
        bad.photometric_scale = f64::NAN;
        assert!(Prepared::new(&bad).is_err());
    }

    #[test]
    fn finish_keeps_colour_ratios() {
        let mut img = Image::from_data(1, 1, Channels::Rgb, vec![0.2, 0.4, 0.1]).unwrap();
        img.colorimetry = Colorimetry::srgb();
        let p = Prepared::new(&img).unwrap();
        let out = p.finish(&[0.5], 1.0, &linear_display()).unwrap();
        let d = out.data();
        // Same primaries and white: pixel = (C / Y) · 0.5.
        let y = (0.2126 * 0.2 + 0.7152 * 0.4 + 0.0722 * 0.1) as f32;
        for (c, v) in [0.2f32, 0.4, 0.1].iter().zip(d) {
            assert!((c / y * 0.5 - v).abs() < 2e-3, "{d:?}");
        }
        let grey_out = p.finish(&[0.5], 0.0, &linear_display()).unwrap();
        assert!(grey_out.data().iter().all(|v| (v - 0.5).abs() < 2e-3));
    }

    #[test]
    fn finish_carries_view_and_header() {
        let mut img = grey(2, 1, &[1.0, 2.0]);
        img.view = Some("-vtv -vh 40 -vv 30".into());
        img.header = vec!["rpict -vf v.vf s.oct".into()];
        let out = Prepared::new(&img)
            .unwrap()
            .finish(&[0.1, 0.2], 1.0, &linear_display())
            .unwrap();
        assert_eq!(out.view, img.view);
        assert_eq!(out.header, img.header);
        assert_eq!(out.photometric_scale, 100.0);
        assert_eq!(out.channels(), Channels::Rgb);
    }

    /// Every operator with its defaults on one picture.
    fn run_all(img: &Image) -> Vec<(&'static str, Result<Image>)> {
        let d = linear_display();
        vec![
            ("ward94", ward94(img, &Ward94Options::default(), &d)),
            ("ferwerda", ferwerda(img, &FerwerdaOptions::default(), &d)),
            ("reinhard", reinhard(img, &ReinhardOptions::default(), &d)),
            (
                "reinhard-local",
                reinhard_local(img, &ReinhardLocalOptions::default(), &d),
            ),
            ("drago", drago(img, &DragoOptions::default(), &d)),
            ("durand", durand(img, &DurandOptions::default(), &d)),
            ("fattal", fattal(img, &FattalOptions::default(), &d)),
            (
                "ashikhmin",
                ashikhmin(img, &AshikhminOptions::default(), &d),
            ),
            (
                "pattanaik",
                pattanaik(img, &PattanaikOptions::default(), &d),
            ),
            (
                "mantiuk08",
                mantiuk08(img, &Mantiuk08Options::default(), &d),
            ),
        ]
    }

    fn special() -> impl proptest::strategy::Strategy<Value = f32> {
        use proptest::prelude::*;
        prop_oneof![
            6 => 0.0f32..1e4,
            1 => Just(f32::NAN),
            1 => Just(f32::INFINITY),
            1 => Just(f32::NEG_INFINITY),
            1 => -1e3f32..0.0,
            1 => Just(0.0f32),
            1 => Just(f32::MAX),
            1 => Just(f32::MIN_POSITIVE),
        ]
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        #[test]
        fn no_operator_panics_on_hostile_pixels(
            w in 1u32..9,
            h in 1u32..9,
            grey_pic in proptest::bool::ANY,
            values in proptest::collection::vec(special(), 8 * 8 * 3),
        ) {
            let c = if grey_pic { Channels::Y } else { Channels::Rgb };
            let n = (w * h) as usize * c.count();
            let img = Image::from_data(w, h, c, values[..n].to_vec()).unwrap();
            for (name, r) in run_all(&img) {
                let out = r.unwrap_or_else(|e| panic!("{name}: {e}"));
                proptest::prop_assert_eq!((out.width(), out.height()), (w, h));
                proptest::prop_assert!(
                    out.data().iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
                    "{}: {:?}", name, out.data()
                );
            }
        }
    }
}
