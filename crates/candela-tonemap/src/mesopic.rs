//! Loss of colour vision in dim light (seed App. F §5.2, after Ferwerda et al. 1996):
//! below the mesopic range a pixel is seen as a grey of its scotopic luminance, above it
//! in full colour, and within it as a linear blend of the two by world luminance.

use candela_color::Mat3;

use crate::vision::{
    photopic_share, scotopic_luminance, scotopic_rgb_radiance, BOT_MESOPIC,
    SCOTOPIC_WHITE_RATIO_EQ13, SCOTOPIC_WHITE_RATIO_RADIANCE, TOP_MESOPIC,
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
    lanes: Lanes,
}

/// [`ColourLoss`]'s constants in f32 for [`ColourLoss::apply_planes`].
#[derive(Debug, Clone, Copy)]
struct Lanes {
    /// Channels to world luminance, cd/m².
    luminance: [f32; 3],
    /// Channels to X, Y and Z (Eq. 13), or to Radiance's scotopic grey (row 0 only).
    xyz: [[f32; 3]; 3],
    /// Eq. 13 over this white ratio; 0 for Radiance's RGB fit.
    eq13_ratio: f32,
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
        let f = |r: [f64; 3]| r.map(|v| v as f32);
        let eq13_ratio = match (model, xyz_input) {
            (ScotopicModel::PaperXyz, _) => SCOTOPIC_WHITE_RATIO_EQ13 as f32,
            (ScotopicModel::RadianceRgb, true) => SCOTOPIC_WHITE_RATIO_RADIANCE as f32,
            (ScotopicModel::RadianceRgb, false) => 0.0,
        };
        let xyz = if eq13_ratio > 0.0 {
            to_xyz.0.map(f)
        } else {
            // scotopic_rgb_radiance over its white ratio.
            [f([0.062, 0.608, 0.330]), [0.0; 3], [0.0; 3]]
        };
        ColourLoss {
            to_xyz,
            cd_per_unit,
            model,
            xyz_input,
            lanes: Lanes {
                luminance: f(to_xyz.0[1].map(|v| v * cd_per_unit)),
                xyz,
                eq13_ratio,
            },
        }
    }

    /// [`ColourLoss::apply`] for the first `n` pixels of a block held as three planes
    /// (R, G, B), in f32, in loops that vectorise: every pixel is computed and the
    /// photopic ones are kept as they were.
    #[inline(always)]
    pub fn apply_planes<const N: usize>(&self, planes: &mut [[f32; N]; 3], n: usize) {
        let t = &self.lanes;
        let dot = |r: [f32; 3], i: usize, p: &[[f32; N]; 3]| {
            r[0] * p[0][i] + r[1] * p[1][i] + r[2] * p[2][i]
        };
        let top = TOP_MESOPIC as f32;
        let (bot, inv_span) = (
            BOT_MESOPIC as f32,
            (1.0 / (TOP_MESOPIC - BOT_MESOPIC)) as f32,
        );
        let n = n.min(N);
        let mut any = false;
        for i in 0..n {
            any |= dot(t.luminance, i, planes) < top;
        }
        if !any {
            return;
        }
        let mut share = [0f32; N];
        let mut grey = [0f32; N];
        for i in 0..n {
            let lw = dot(t.luminance, i, planes);
            share[i] = ((lw - bot) * inv_span).clamp(0.0, 1.0);
            grey[i] = if t.eq13_ratio > 0.0 {
                let (x, y, z) = (
                    dot(t.xyz[0], i, planes),
                    dot(t.xyz[1], i, planes),
                    dot(t.xyz[2], i, planes),
                );
                let s = y * (1.33 * (1.0 + (y + z) / x) - 1.68) / t.eq13_ratio;
                if x > 0.0 {
                    s
                } else {
                    0.0
                }
            } else {
                dot(t.xyz[0], i, planes)
            };
        }
        for plane in planes.iter_mut() {
            for i in 0..n {
                let (k, v) = (share[i], plane[i]);
                let b = (1.0 - k) * grey[i];
                plane[i] = if k >= 1.0 - 1e-6 {
                    v
                } else if k <= 1e-6 {
                    b
                } else {
                    v * k + b
                };
            }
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

    #[test]
    fn planes_agree_with_the_exact_step() {
        // Every model on colours from scotopic to photopic, and a black pixel.
        let srgb = candela_image::Colorimetry::srgb().to_xyz_matrix().unwrap();
        let losses = [
            ColourLoss::new(srgb, 179.0, ScotopicModel::PaperXyz, false),
            ColourLoss::new(srgb, 179.0, ScotopicModel::RadianceRgb, false),
            ColourLoss::new(Mat3::IDENTITY, 179.0, ScotopicModel::RadianceRgb, true),
            ColourLoss::new(Mat3::IDENTITY, 179.0, ScotopicModel::PaperXyz, true),
        ];
        const N: usize = 64;
        let pixel = |i: usize| {
            let l = 1e-5 * 1.15f32.powi(i as i32);
            [
                l * (1.0 + (i % 3) as f32),
                l * (0.2 + (i % 5) as f32),
                l * (i % 7) as f32,
            ]
        };
        for loss in losses {
            for block in 0..2 {
                let pixels: Vec<[f32; 3]> = (0..N).map(|i| pixel(block * N + i)).collect();
                let mut planes: [[f32; N]; 3] =
                    std::array::from_fn(|c| std::array::from_fn(|i| pixels[i][c]));
                loss.apply_planes(&mut planes, N);
                for (i, input) in pixels.iter().enumerate() {
                    let mut want = *input;
                    loss.apply(&mut want);
                    // f32 rounding, relative to the pixel's size (the grey of Eq. 13
                    // cancels for reddish colours).
                    let scale = input.iter().fold(0f32, |a, &v| a.max(v));
                    for (c, plane) in planes.iter().enumerate() {
                        let got = plane[i];
                        assert!(
                            (got - want[c]).abs() <= 2e-6 * scale,
                            "{i}: {got} vs {}",
                            want[c]
                        );
                    }
                }
            }
        }
    }
}
