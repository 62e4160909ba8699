//! Loss of colour vision in dim light (seed App. F §5.2, after Ferwerda et al. 1996):
//! below the mesopic range a pixel is seen as a grey of its scotopic luminance, above it
//! in full colour, and within it as a linear blend of the two by world luminance.

use candela_color::Mat3;

use crate::vision::{
    photopic_share, scotopic_luminance, scotopic_rgb_radiance, SCOTOPIC_WHITE_RATIO_EQ13,
    SCOTOPIC_WHITE_RATIO_RADIANCE,
};

/// How scotopic luminance is estimated for RGB pictures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScotopicModel {
    /// Eq. 13 of the paper on the pixel's CIE XYZ (from the picture's primaries).
    PaperXyz,
    /// Radiance pcond's fit for its standard RGB primaries, `0.062 R + 0.608 G + 0.330 B`
    /// (used for RGB pictures by pcond; the paper notes RGB fits are less reliable),
    /// and for XYZ pictures Eq. 13 over pcond's white ratio 2.26.
    RadianceRgb,
}

/// The colour-loss step for one picture's colorimetry.
#[derive(Debug, Clone, Copy)]
pub struct ColourLoss {
    /// Channels to XYZ.
    to_xyz: Mat3,
    /// Luminance in cd/m² per unit of Y in the picture's values.
    cd_per_unit: f64,
    model: ScotopicModel,
    xyz_input: bool,
}

impl ColourLoss {
    /// For values that convert to XYZ by `to_xyz`, with `cd_per_unit` cd/m² per unit Y;
    /// `xyz_input` when the values are XYZ themselves.
    pub fn new(
        to_xyz: Mat3,
        cd_per_unit: f64,
        model: ScotopicModel,
        xyz_input: bool,
    ) -> ColourLoss {
        ColourLoss {
            to_xyz,
            cd_per_unit,
            model,
            xyz_input,
        }
    }

    /// Apply to one pixel (in place). The grey is (b, b, b) in the picture's channels:
    /// the picture's white with luminance b.
    pub fn apply(&self, p: &mut [f32]) {
        let c = [p[0] as f64, p[1] as f64, p[2] as f64];
        let xyz = self.to_xyz.apply(c);
        let lw = xyz[1] * self.cd_per_unit;
        let share = photopic_share(lw);
        if share >= 1.0 - 1e-6 {
            return;
        }
        let grey = match (self.model, self.xyz_input) {
            (ScotopicModel::PaperXyz, _) => scotopic_luminance(xyz) / SCOTOPIC_WHITE_RATIO_EQ13,
            (ScotopicModel::RadianceRgb, true) => {
                scotopic_luminance(xyz) / SCOTOPIC_WHITE_RATIO_RADIANCE
            }
            (ScotopicModel::RadianceRgb, false) => {
                scotopic_rgb_radiance(c) / SCOTOPIC_WHITE_RATIO_RADIANCE
            }
        };
        let b = (1.0 - share) * grey;
        for v in p.iter_mut().take(3) {
            *v = if share <= 1e-6 {
                b as f32
            } else {
                (*v as f64 * share + b) as f32
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bright_pixels_keep_colour_and_dark_ones_turn_grey() {
        let loss = ColourLoss::new(Mat3::IDENTITY, 1.0, ScotopicModel::PaperXyz, true);
        let mut bright = [20.0f32, 30.0, 10.0];
        loss.apply(&mut bright);
        assert_eq!(bright, [20.0, 30.0, 10.0]);
        let mut dark = [0.002f32, 0.001, 0.0005];
        loss.apply(&mut dark);
        assert!(dark[0] == dark[1] && dark[1] == dark[2]);
        // Scotopic grey of equal-energy white equals its luminance.
        let mut white = [0.001f32; 3];
        loss.apply(&mut white);
        assert!((white[1] - 0.001).abs() < 1e-9);
        // Midway through the mesopic range: half colour, half grey.
        let mut mid = [2.8f32, 2.8, 2.8];
        loss.apply(&mut mid);
        assert!((mid[0] - 2.8).abs() < 1e-3);
    }
}
