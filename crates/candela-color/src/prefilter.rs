//! Spectral prefiltering for RGB rendering (seed App. C, §2).
//!
//! For a scene whose light is dominated by one source spectrum, each material's
//! reflectance spectrum is integrated once under that source (Eq. 1), taken into the
//! rendering space, and divided by the source's white there (the right half of Eq. 2).
//! The dominant source then renders as neutral (1, 1, 1), and the renderer's per-channel
//! products give the exact colour of the direct component. The left half of Eq. 2 maps
//! results to a display with its own white.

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
        Ok(Prefilter {
            space,
            observer,
            illuminant: illuminant.clone(),
            illuminant_y,
            white_xyz,
            white_rgb,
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

    /// Eq. 1: XYZ of a reflectance under the dominant illuminant, white Y = 1.
    pub fn reflectance_xyz(&self, reflectance: &Spectrum) -> Result<Xyz> {
        self.observer
            .cmfs()
            .xyz_reflective(reflectance, &self.illuminant)
    }

    /// The prefiltered, white-balanced RGB reflectance: diag(1/RGB_w) M_S XYZ_m.
    pub fn reflectance_rgb(&self, reflectance: &Spectrum) -> Result<[f64; 3]> {
        Ok(self.balance(self.space.from_xyz(self.reflectance_xyz(reflectance)?)))
    }

    /// A light source's colour for rendering: its rendering-space RGB divided by the
    /// dominant white, in units where the dominant illuminant as given is (1, 1, 1).
    pub fn source_rgb(&self, source: &Spectrum) -> Result<[f64; 3]> {
        let xyz = self.observer.cmfs().xyz_of(source)?;
        let scaled = xyz.map(|c| c / self.illuminant_y);
        Ok(self.balance(self.space.from_xyz(scaled)))
    }

    fn balance(&self, rgb: [f64; 3]) -> [f64; 3] {
        [
            rgb[0] / self.white_rgb[0],
            rgb[1] / self.white_rgb[1],
            rgb[2] / self.white_rgb[2],
        ]
    }

    /// Undo the balancing: the scene-referred XYZ (under the dominant illuminant, its
    /// white at Y = 1) of a rendered, balanced RGB value.
    pub fn scene_xyz(&self, rendered: [f64; 3]) -> Xyz {
        let unbalanced = [
            rendered[0] * self.white_rgb[0],
            rendered[1] * self.white_rgb[1],
            rendered[2] * self.white_rgb[2],
        ];
        self.space.to_xyz(unbalanced)
    }

    /// The left half of Eq. 2: the matrix taking rendered, balanced RGB to linear
    /// `display` RGB, adapting the scene white to the display white with `cat`.
    pub fn display_matrix(&self, display: &RgbSpace, cat: Cat) -> Result<Mat3> {
        let adapt = cat.adaptation_matrix(self.white_xyz, display.white_xyz())?;
        Ok(display
            .from_xyz_matrix()
            .mul(&adapt)
            .mul(&self.space.to_xyz_matrix())
            .mul(&Mat3::diag(self.white_rgb)))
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
