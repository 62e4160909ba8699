//! Spectral prefiltering for RGB rendering (seed App. C, §2).
//!
//! For a scene whose light is dominated by one source spectrum, each material's
//! reflectance spectrum is integrated once under that source (Eq. 1) and white-balanced
//! into the rendering space, as §2.2 prescribes for each of its three spaces:
//!
//! - XYZ: each of X, Y, Z divided by the source white's;
//! - Sharp RGB: each of R, G, B divided by the source white's (the right half of Eq. 2);
//! - Radiance RGB: each channel divided too, which is Radiance's own arithmetic (its
//!   primaries with an equal-energy white, colours multiplied channel by channel), for
//!   like-for-like comparisons with Radiance;
//! - any other RGB space (sRGB): "applying both Eq. (1) and Eq. (2) prior to rendering",
//!   a von Kries adaptation in Sharp RGB from the source white to the space's own white,
//!   then into the space. Dividing by the white in sRGB itself instead (a von Kries in
//!   the broad sRGB primaries) makes interreflections between saturated surfaces several
//!   ΔE*94 worse (docs/spectral.md).
//!
//! The dominant source then renders as neutral (1, 1, 1), and the renderer's per-channel
//! products give the exact colour of the direct component. Every colour (materials and
//! sources) goes through the same linear balance, so [`Prefilter::scene_xyz`] undoes it
//! exactly. The left half of Eq. 2 maps results to a display with its own white.

use crate::adaptation::Cat;
use crate::error::{ColorError, Result};
use crate::matrix::Mat3;
use crate::observer::Observer;
use crate::rgb_space::RgbSpace;
use crate::spectrum::Spectrum;
use crate::Xyz;

/// A prefilter for one rendering space and one dominant illuminant.
#[derive(Debug, Clone)]
pub struct Prefilter {
    space: RgbSpace,
    observer: Observer,
    illuminant: Spectrum,
    /// Unnormalised Y of the dominant illuminant (the scale of source colours).
    illuminant_y: f64,
    /// XYZ of the dominant white, Y = 1.
    white_xyz: Xyz,
    /// Its coordinates in the rendering space (R_w, G_w, B_w of Eq. 2).
    white_rgb: [f64; 3],
    /// Scene XYZ (dominant white at Y = 1) to balanced rendering values.
    balance: Mat3,
    /// Its inverse.
    unbalance: Mat3,
}

/// How §2.2 of seed App. C balances colours for `space` (module docs), as a matrix from
/// XYZ under the dominant illuminant (white `white_xyz`, Y = 1) to rendering values.
fn balance_matrix(space: &RgbSpace, white_xyz: Xyz, white_rgb: [f64; 3]) -> Result<Mat3> {
    let per_channel = Mat3::diag(white_rgb.map(|c| 1.0 / c)).mul(&space.from_xyz_matrix());
    match space.name() {
        "xyz" | "sharp" | "radiance" => Ok(per_channel),
        _ => {
            let adapt = Cat::Sharp.adaptation_matrix(white_xyz, space.white_xyz())?;
            // The space's white at Y = 1 is (1, 1, 1) up to its matrix's rounding; divide
            // that out so the dominant white is exactly neutral.
            let m = space.from_xyz_matrix().mul(&adapt);
            let w = m.apply(white_xyz);
            Ok(Mat3::diag(w.map(|c| 1.0 / c)).mul(&m))
        }
    }
}

impl Prefilter {
    /// Prepare prefiltering into `space` for the dominant `illuminant`.
    pub fn new(space: RgbSpace, illuminant: &Spectrum, observer: Observer) -> Result<Prefilter> {
        let cmfs = observer.cmfs();
        let white_xyz = cmfs.white_of(illuminant)?;
        let illuminant_y = cmfs.xyz_of(illuminant)?[1];
        let white_rgb = space.from_xyz(white_xyz);
        if white_rgb.iter().any(|&c| c.abs() < 1e-9) {
            return Err(ColorError::Singular(format!(
                "illuminant white has a zero component in {}",
                space.name()
            )));
        }
        let balance = balance_matrix(&space, white_xyz, white_rgb)?;
        let unbalance = balance.inverse()?;
        Ok(Prefilter {
            space,
            observer,
            illuminant: illuminant.clone(),
            illuminant_y,
            white_xyz,
            white_rgb,
            balance,
            unbalance,
        })
    }

    /// The rendering space.
    pub fn space(&self) -> &RgbSpace {
        &self.space
    }

    /// XYZ of the dominant illuminant's white, Y = 1.
    pub fn white_xyz(&self) -> Xyz {
        self.white_xyz
    }

    /// The dominant white in the rendering space (before balancing).
    pub fn white_rgb(&self) -> [f64; 3] {
        self.white_rgb
    }

    /// The balance (module docs): scene XYZ, dominant white at Y = 1, to rendering
    /// values in which that white is (1, 1, 1).
    pub fn balance_matrix(&self) -> Mat3 {
        self.balance
    }

    /// The inverse of [`Prefilter::balance_matrix`]: rendered values to scene XYZ.
    pub fn unbalance_matrix(&self) -> Mat3 {
        self.unbalance
    }

    /// Eq. 1: XYZ of a reflectance under the dominant illuminant, white Y = 1.
    pub fn reflectance_xyz(&self, reflectance: &Spectrum) -> Result<Xyz> {
        self.observer
            .cmfs()
            .xyz_reflective(reflectance, &self.illuminant)
    }

    /// The prefiltered, white-balanced reflectance in the rendering space (for Sharp
    /// RGB diag(1/RGB_w) M_S XYZ_m, Eq. 2's right half).
    pub fn reflectance_rgb(&self, reflectance: &Spectrum) -> Result<[f64; 3]> {
        Ok(self.balance.apply(self.reflectance_xyz(reflectance)?))
    }

    /// A light source's colour for rendering: its rendering-space RGB divided by the
    /// dominant white, in units where the dominant illuminant as given is (1, 1, 1).
    pub fn source_rgb(&self, source: &Spectrum) -> Result<[f64; 3]> {
        let xyz = self.observer.cmfs().xyz_of(source)?;
        let scaled = xyz.map(|c| c / self.illuminant_y);
        Ok(self.balance.apply(scaled))
    }

    /// A light source's colour for rendering per unit luminance: its XYZ scaled to
    /// Y = 1, balanced.
    pub fn unit_source_rgb(&self, source: &Spectrum) -> Result<[f64; 3]> {
        let xyz = self.observer.cmfs().xyz_of(source)?;
        if xyz[1] <= 0.0 {
            return Ok([0.0; 3]);
        }
        Ok(self.balance.apply(xyz.map(|c| c / xyz[1])))
    }

    /// Undo the balancing: the scene-referred XYZ (under the dominant illuminant, its
    /// white at Y = 1) of a rendered, balanced RGB value.
    pub fn scene_xyz(&self, rendered: [f64; 3]) -> Xyz {
        self.unbalance.apply(rendered)
    }

    /// The left half of Eq. 2: the matrix taking rendered, balanced RGB to linear
    /// `display` RGB, adapting the scene white to the display white with `cat`.
    pub fn display_matrix(&self, display: &RgbSpace, cat: Cat) -> Result<Mat3> {
        let adapt = cat.adaptation_matrix(self.white_xyz, display.white_xyz())?;
        Ok(display.from_xyz_matrix().mul(&adapt).mul(&self.unbalance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::illuminant;

    #[test]
    fn direct_component_is_exact_in_every_space() {
        let a = illuminant::by_name("A").unwrap();
        let red = crate::colorchecker::patches()[14].1.clone();
        for space in [RgbSpace::srgb(), RgbSpace::sharp(), RgbSpace::xyz()] {
            let p = Prefilter::new(space, &a, Observer::Cie1931TwoDegree).unwrap();
            let rgb = p.reflectance_rgb(&red).unwrap();
            let light = p.source_rgb(&a).unwrap();
            for c in light {
                assert!((c - 1.0).abs() < 1e-12);
            }
            let rendered = [rgb[0] * light[0], rgb[1] * light[1], rgb[2] * light[2]];
            let got = p.scene_xyz(rendered);
            let want = p.reflectance_xyz(&red).unwrap();
            for k in 0..3 {
                assert!((got[k] - want[k]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn srgb_balances_in_sharp_rgb_to_its_own_white() {
        // §2.2: for sRGB, Eq. 1 and Eq. 2 applied before rendering: a von Kries
        // adaptation in Sharp RGB from the source white to D65, then sRGB.
        let a = illuminant::by_name("A").unwrap();
        let p = Prefilter::new(RgbSpace::srgb(), &a, Observer::Cie1931TwoDegree).unwrap();
        let white = p.source_rgb(&a).unwrap();
        for c in white {
            assert!((c - 1.0).abs() < 1e-12, "{white:?}");
        }
        let adapt = Cat::Sharp
            .adaptation_matrix(p.white_xyz(), RgbSpace::srgb().white_xyz())
            .unwrap();
        let blue = crate::colorchecker::patches()[12].1.clone();
        let xyz = p.reflectance_xyz(&blue).unwrap();
        let want = RgbSpace::srgb().from_xyz(adapt.apply(xyz));
        let got = p.reflectance_rgb(&blue).unwrap();
        for k in 0..3 {
            assert!((got[k] - want[k]).abs() < 1e-6, "{got:?} vs {want:?}");
        }
    }

    /// Mean CIE94 error of two-bounce paths between every pair of ColorChecker patches
    /// under `light`, rendered as per-channel products of prefiltered reflectances.
    fn two_bounce_error(p: &Prefilter, light: &Spectrum) -> f64 {
        let cmfs = Observer::Cie1931TwoDegree.cmfs();
        let patches = crate::colorchecker::patches();
        let white = p.white_xyz();
        let mut sum = 0.0;
        let mut n = 0;
        for (i, (_, a)) in patches.iter().enumerate() {
            for (_, b) in &patches[i..] {
                let both = a.mul(b, crate::Extrapolation::Zero);
                let want = cmfs.xyz_reflective(&both, light).unwrap();
                let (ra, rb) = (p.reflectance_rgb(a).unwrap(), p.reflectance_rgb(b).unwrap());
                let got = p.scene_xyz([ra[0] * rb[0], ra[1] * rb[1], ra[2] * rb[2]]);
                let lab = |x| crate::chromaticity::xyz_to_lab(x, white);
                sum += crate::DeltaE::Cie94.between(lab(got), lab(want));
                n += 1;
            }
        }
        sum / n as f64
    }

    #[test]
    fn sharp_balanced_srgb_keeps_interreflections_closer() {
        // The reason sRGB is balanced in Sharp RGB: dividing by the white in the broad
        // sRGB primaries makes products of saturated reflectances worse.
        let a = illuminant::by_name("A").unwrap();
        let p = Prefilter::new(RgbSpace::srgb(), &a, Observer::Cie1931TwoDegree).unwrap();
        let seed_way = two_bounce_error(&p, &a);
        let mut srgb_division = p.clone();
        srgb_division.balance =
            Mat3::diag(p.white_rgb().map(|c| 1.0 / c)).mul(&RgbSpace::srgb().from_xyz_matrix());
        srgb_division.unbalance = srgb_division.balance.inverse().unwrap();
        let naive_way = two_bounce_error(&srgb_division, &a);
        assert!(seed_way < 0.8 * naive_way, "{seed_way} vs {naive_way}");
    }

    #[test]
    fn white_reflector_renders_to_display_white() {
        let a = illuminant::by_name("A").unwrap();
        let p = Prefilter::new(RgbSpace::sharp(), &a, Observer::Cie1931TwoDegree).unwrap();
        let m = p.display_matrix(&RgbSpace::srgb(), Cat::Sharp).unwrap();
        let white = m.apply([1.0, 1.0, 1.0]);
        for c in white {
            assert!((c - 1.0).abs() < 1e-9, "{white:?}");
        }
    }
}
