//! The display model: luminance range (Ldmax, dynamic range), primaries and white, and
//! transfer function; and the last step of seed App. F §6, "translate CIE results to
//! display RGB values": a white-balanced (von Kries in Sharp RGB, seed App. C) matrix
//! to the display primaries and a gamut clip that desaturates toward grey.

use candela_color::{chromaticity::xy_to_xyz, Cat, Mat3, Transfer};
use candela_image::{Channels, Colorimetry, Image};
use rayon::prelude::*;

use crate::error::Result;
use crate::histogram::DisplayRange;

/// A display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Display {
    /// Luminance range.
    pub range: DisplayRange,
    /// Primaries and white of the display (sRGB by default).
    pub colorimetry: Colorimetry,
    /// Encoding of the file written for it (sRGB curve by default).
    pub transfer: Transfer,
}

impl Default for Display {
    /// An sRGB monitor of 100 cd/m² with a 32:1 range.
    fn default() -> Display {
        Display {
            range: DisplayRange::default(),
            colorimetry: Colorimetry::srgb(),
            transfer: Transfer::Srgb,
        }
    }
}

/// White of a colorimetry as XYZ with Y = 1 (XYZ data: equal-energy white).
fn white_of(c: &Colorimetry) -> [f64; 3] {
    match c {
        Colorimetry::Rgb { white, .. } => xy_to_xyz(*white),
        Colorimetry::Xyz => [1.0, 1.0, 1.0],
    }
}

/// Matrix from `src` colour values to `dst` RGB, adapting the source white to the
/// display white (von Kries in Sharp RGB, as Radiance's `comprgb2rgbWBmat`), so that
/// neutral stays neutral on the display.
pub fn white_balanced_matrix(src: &Colorimetry, dst: &Colorimetry) -> Result<Mat3> {
    let to_xyz = src.to_xyz_matrix()?;
    let from_xyz = dst.to_xyz_matrix()?.inverse()?;
    let (ws, wd) = (white_of(src), white_of(dst));
    let same_white = ws.iter().zip(&wd).all(|(a, b)| (a - b).abs() < 1e-4);
    let adapt = if same_white {
        Mat3::IDENTITY
    } else {
        Cat::Sharp.adaptation_matrix(ws, wd)?
    };
    Ok(from_xyz.mul(&adapt).mul(&to_xyz))
}

/// Radiance's white balance between colorimetries (`comprgb2rgbWBmat`): as
/// [`white_balanced_matrix`] but with the Sharp matrix and the four-decimal inverse
/// Radiance tabulates beside it (`vkmat`, `ivkmat` in spec_rgb.c), so that values agree
/// with pcond's to the last digit.
pub fn radiance_white_balanced_matrix(src: &Colorimetry, dst: &Colorimetry) -> Result<Mat3> {
    const VK: Mat3 = Mat3([
        [1.2694, -0.0988, -0.1706],
        [-0.8364, 1.8006, 0.0357],
        [0.0297, -0.0315, 1.0018],
    ]);
    const IVK: Mat3 = Mat3([
        [0.8156, 0.0472, 0.1372],
        [0.3791, 0.5769, 0.0440],
        [-0.0123, 0.0167, 0.9955],
    ]);
    let to_xyz = src.to_xyz_matrix()?;
    let from_xyz = dst.to_xyz_matrix()?.inverse()?;
    let (ws, wd) = (white_of(src), white_of(dst));
    if ws.iter().zip(&wd).all(|(a, b)| (a - b).abs() < 1e-4) {
        return Ok(from_xyz.mul(&to_xyz));
    }
    let (s, d) = (VK.apply(ws), VK.apply(wd));
    let gain = Mat3::diag([d[0] / s[0], d[1] / s[1], d[2] / s[2]]);
    Ok(from_xyz.mul(&IVK).mul(&gain).mul(&VK).mul(&to_xyz))
}

/// Clip an RGB colour into the unit cube by desaturating toward the grey of the same
/// luminance `y` (computed from the colour clipped to the cube first, which keeps
/// saturated colours from turning white); black below 0, white above 1.
pub fn clip_to_gamut(c: [f64; 3], luminance_row: [f64; 3]) -> [f64; 3] {
    if c.iter().all(|&v| (0.0..=1.0).contains(&v)) {
        return c;
    }
    clip_between(c, luminance_row, [0.0; 3], [1.0; 3]).map(|v| v.clamp(0.0, 1.0))
}

/// [`clip_to_gamut`] for a block of colours held as three planes (R, G, B), in f32, in
/// loops that vectorise: every lane is computed and those inside the cube keep their
/// values.
#[inline(always)]
pub fn clip_planes<const N: usize>(planes: &mut [[f32; N]; 3], luminance_row: [f32; 3]) {
    let mut k = [1f32; N];
    let mut grey = [0f32; N];
    let mut clipped = [false; N];
    for i in 0..N {
        let c =
            [planes[0][i], planes[1][i], planes[2][i]].map(|v| if v.is_nan() { 0.0 } else { v });
        let cl = c.map(|v| v.clamp(0.0, 1.0));
        let v = (luminance_row[0] * cl[0] + luminance_row[1] * cl[1] + luminance_row[2] * cl[2])
            .clamp(0.0, 1.0);
        let mut ki = 1f32;
        let mut out = false;
        for &ch in &c {
            let lo = ch < 0.0;
            let hi = ch > 1.0;
            let bound = if lo { 0.0 } else { 1.0 };
            let kc = (bound - v) / (ch - v);
            ki = if lo | hi { ki.min(kc) } else { ki };
            out |= lo | hi;
        }
        k[i] = ki;
        grey[i] = v;
        clipped[i] = out;
        for (p, &ch) in planes.iter_mut().zip(&c) {
            p[i] = ch;
        }
    }
    for plane in planes.iter_mut() {
        for i in 0..N {
            let c = plane[i];
            let mixed = (k[i] * c + (1.0 - k[i]) * grey[i]).clamp(0.0, 1.0);
            plane[i] = if clipped[i] { mixed } else { c };
        }
    }
}

/// Clip a colour into the box `lower`..`upper` by desaturating toward the grey of the
/// same brightness between the box's black and white corners (Radiance `clipgamut`
/// with a device gamut).
pub fn clip_between(
    c: [f64; 3],
    luminance_row: [f64; 3],
    lower: [f64; 3],
    upper: [f64; 3],
) -> [f64; 3] {
    let c = c.map(|v| if v.is_nan() { 0.0 } else { v });
    let cl = c.map(|v| v.clamp(0.0, 1.0));
    let brt = luminance_row[0] * cl[0] + luminance_row[1] * cl[1] + luminance_row[2] * cl[2];
    let bmin = (lower[0] + lower[1] + lower[2]) / 3.0;
    let bmax = (upper[0] + upper[1] + upper[2]) / 3.0;
    if brt < bmin {
        return lower;
    }
    if brt > bmax {
        return upper;
    }
    let v = (brt - bmin) / (bmax - bmin);
    let grey: [f64; 3] = std::array::from_fn(|i| v * upper[i] + (1.0 - v) * lower[i]);
    let mut k: f64 = 1.0;
    let mut clipped = false;
    for i in 0..3 {
        if c[i] < lower[i] {
            k = k.min((lower[i] - grey[i]) / (c[i] - grey[i]));
            clipped = true;
        } else if c[i] > upper[i] {
            k = k.min((upper[i] - grey[i]) / (c[i] - grey[i]));
            clipped = true;
        }
    }
    if !clipped {
        return c;
    }
    std::array::from_fn(|i| k * c[i] + (1.0 - k) * grey[i])
}

/// Convert display-relative values (1 = display white) of any colorimetry to the
/// display's primaries, white-balanced and clipped to the gamut; the image's
/// colorimetry becomes the display's and its photometric scale Ldmax.
pub fn to_display(img: &mut Image, display: &Display) -> Result<()> {
    let m = white_balanced_matrix(&img.colorimetry, &display.colorimetry)?;
    let y_row = display.colorimetry.luminance_coefficients()?;
    let c = img.channels().count();
    let grey = img.channels() == Channels::Y;
    img.data_mut().par_chunks_mut(c).for_each(|p| {
        let v = if grey {
            [p[0] as f64; 3]
        } else {
            m.apply([p[0] as f64, p[1] as f64, p[2] as f64])
        };
        let v = clip_to_gamut(v, y_row);
        if grey {
            p[0] = v[0] as f32;
        } else {
            p[0] = v[0] as f32;
            p[1] = v[1] as f32;
            p[2] = v[2] as f32;
        }
    });
    img.colorimetry = display.colorimetry;
    img.photometric_scale = display.range.ld_max;
    img.exposure = 1.0;
    Ok(())
}

/// Re-express display values so that a writer applying the sRGB curve (PNG/JPEG)
/// produces the display's own transfer function instead.
pub fn prepare_for_srgb_writer(img: &mut Image, transfer: Transfer) {
    if transfer == Transfer::Srgb {
        return;
    }
    let c = img.channels().count();
    let colour = if img.channels() == Channels::Rgba {
        3
    } else {
        c
    };
    img.data_mut().par_chunks_mut(c).for_each(|p| {
        for v in &mut p[..colour] {
            let signal = transfer.encode((*v as f64).clamp(0.0, 1.0));
            *v = Transfer::Srgb.decode(signal) as f32;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_balance_keeps_neutral_neutral() {
        let m = white_balanced_matrix(&Colorimetry::radiance(), &Colorimetry::srgb()).unwrap();
        let w = m.apply([1.0, 1.0, 1.0]);
        for c in w {
            assert!((c - 1.0).abs() < 1e-3, "{w:?}");
        }
        let x = white_balanced_matrix(&Colorimetry::Xyz, &Colorimetry::srgb()).unwrap();
        let w = x.apply([0.5, 0.5, 0.5]);
        assert!(w.iter().all(|c| (c - 0.5).abs() < 1e-3), "{w:?}");
    }

    #[test]
    fn gamut_clip_desaturates_toward_grey() {
        let row = [0.2126, 0.7152, 0.0722];
        assert_eq!(clip_to_gamut([0.2, 0.3, 0.4], row), [0.2, 0.3, 0.4]);
        let c = clip_to_gamut([1.5, 0.5, 0.2], row);
        assert!(c.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(
            (c[0] - 1.0).abs() < 1e-12,
            "one channel lands on the cube face"
        );
        assert!(c[0] > c[1] && c[1] > c[2], "hue order kept");
        assert_eq!(clip_to_gamut([-1.0, -1.0, -1.0], row), [0.0; 3]);
        assert_eq!(clip_to_gamut([3.0, 3.0, 3.0], row), [1.0; 3]);
        assert_eq!(
            clip_to_gamut([f64::NAN, 0.5, 0.5], row).map(|v| v.is_nan()),
            [false; 3]
        );
    }

    #[test]
    fn clip_planes_agree_with_the_exact_clip() {
        // Colours inside, beyond one face, beyond several, below zero, far out, NaN.
        let row = [0.2126f64, 0.7152, 0.0722];
        let row32 = row.map(|v| v as f32);
        const N: usize = 64;
        let colour = |i: usize| -> [f32; 3] {
            let t = i as f32 / N as f32;
            match i % 4 {
                0 => [0.2 + t, 0.5 * t, 0.9 - t],
                1 => [3.0 * t, -0.3 + t, 0.4],
                2 => [1.5, 1.2 * t, -0.5 * t],
                _ => [20.0 * t, if i == 7 { f32::NAN } else { 0.1 }, 0.05],
            }
        };
        let mut planes: [[f32; N]; 3] =
            std::array::from_fn(|k| std::array::from_fn(|i| colour(i)[k]));
        clip_planes(&mut planes, row32);
        for i in 0..N {
            let want = clip_to_gamut(colour(i).map(|v| v as f64), row);
            let got = planes.map(|p| p[i]);
            for (g, w) in got.iter().zip(want) {
                assert!((*g as f64 - w).abs() < 1e-6, "{i}: {got:?} vs {want:?}");
            }
        }
    }
}
