//! What an image's colour channels mean (RGB primaries and white, or CIE XYZ), and the
//! matrices between two such meanings.
//!
//! # White handling
//!
//! Between RGB spaces whose whites differ, the default conversion keeps neutrals
//! neutral: the colour is adapted from the source white to the target white with a
//! von Kries transform in Bradford cone space ([`Adaptation::default`]), as ICC colour
//! management and colour-science's `RGB_to_RGB` do. Radiance's equal-energy white then
//! stays white in sRGB, exactly as Radiance's own converters (ra_tiff, ra_ppm), which
//! copy the numbers, show it. [`Adaptation::Absolute`] keeps the colorimetric
//! (unadapted) conversion: the same XYZ on both sides, so an equal-energy grey turns
//! pink under D65 primaries.
//!
//! CIE XYZ has no white of its own: conversions to and from [`Colorimetry::Xyz`] are
//! always colorimetric, whatever the adaptation.

use candela_color::{Cat, Mat3, RgbSpace, Xy};

use crate::error::{ErrorKind, ImageError, Position, Result};

/// How a conversion between RGB spaces with different whites treats the white.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Adaptation {
    /// Von Kries adaptation from the source white to the target white in the cone
    /// space of this transform (neutrals stay neutral).
    Chromatic(Cat),
    /// No adaptation: the XYZ of every colour is kept (colorimetric conversion).
    Absolute,
}

impl Default for Adaptation {
    /// Bradford, the transform of ICC profiles (ICC.1 Annex E) and of most colour
    /// management: well conditioned and the one users' other tools apply.
    fn default() -> Self {
        Adaptation::Chromatic(Cat::Bradford)
    }
}

impl Adaptation {
    /// Name for messages and headers: the transform's name, or `absolute`.
    pub fn name(self) -> &'static str {
        match self {
            Adaptation::Chromatic(cat) => cat.name(),
            Adaptation::Absolute => "absolute",
        }
    }
}

/// What the colour channels mean: RGB with primaries and white, or CIE XYZ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Colorimetry {
    /// Linear RGB with these primaries (R, G, B) and white chromaticities.
    Rgb {
        /// Primaries (x, y) of R, G, B.
        primaries: [Xy; 3],
        /// White point (x, y).
        white: Xy,
    },
    /// CIE 1931 XYZ (Radiance XYZE, LogLuv).
    Xyz,
}

impl Colorimetry {
    /// Radiance standard primaries with equal-energy white (the Radiance default).
    pub fn radiance() -> Colorimetry {
        Colorimetry::from_space(&RgbSpace::radiance())
    }

    /// sRGB / Rec. 709 primaries, D65 (LDR files, most OpenEXR files).
    pub fn srgb() -> Colorimetry {
        Colorimetry::from_space(&RgbSpace::srgb())
    }

    /// The colorimetry of a candela-color RGB space.
    pub fn from_space(space: &RgbSpace) -> Colorimetry {
        Colorimetry::Rgb {
            primaries: space.primaries(),
            white: space.white(),
        }
    }

    /// Matrix from the colour channels to CIE XYZ.
    pub fn to_xyz_matrix(&self) -> Result<Mat3> {
        match self {
            Colorimetry::Xyz => Ok(Mat3::IDENTITY),
            Colorimetry::Rgb { primaries, white } => {
                candela_color::rgb_space::normalised_primary_matrix(*primaries, *white).map_err(
                    |e| {
                        ImageError::new(
                            ErrorKind::Malformed,
                            format!("bad primaries: {e}"),
                            Position::None,
                        )
                    },
                )
            }
        }
    }

    /// The luminance row (Y per unit of each channel).
    pub fn luminance_coefficients(&self) -> Result<[f64; 3]> {
        Ok(self.to_xyz_matrix()?.0[1])
    }

    /// True when within 1e-4 of another colorimetry.
    pub fn approx_eq(&self, other: &Colorimetry) -> bool {
        match (self, other) {
            (Colorimetry::Xyz, Colorimetry::Xyz) => true,
            (
                Colorimetry::Rgb {
                    primaries: p,
                    white: w,
                },
                Colorimetry::Rgb {
                    primaries: q,
                    white: v,
                },
            ) => {
                let close = |a: Xy, b: Xy| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
                p.iter().zip(q).all(|(a, b)| close(*a, *b)) && close(*w, *v)
            }
            _ => false,
        }
    }
}

impl Colorimetry {
    /// White chromaticity of RGB colorimetry (None for XYZ).
    pub fn white(&self) -> Option<Xy> {
        match self {
            Colorimetry::Rgb { white, .. } => Some(*white),
            Colorimetry::Xyz => None,
        }
    }

    /// The matrix taking these colour channels to `target`'s, adapting between RGB
    /// whites as `adaptation` says (see the module docs). None when the two are the
    /// same (within [`Colorimetry::approx_eq`]).
    pub fn conversion_to(
        &self,
        target: &Colorimetry,
        adaptation: Adaptation,
    ) -> Result<Option<Mat3>> {
        if self.approx_eq(target) {
            return Ok(None);
        }
        let to_xyz = self.to_xyz_matrix()?;
        let from_xyz = target.to_xyz_matrix()?.inverse().map_err(|e| {
            ImageError::new(
                ErrorKind::Malformed,
                format!("bad target primaries: {e}"),
                Position::None,
            )
        })?;
        let adapt = match (adaptation, self.white(), target.white()) {
            (Adaptation::Chromatic(cat), Some(src), Some(dst)) => {
                let xyz = candela_color::chromaticity::xy_to_xyz;
                cat.adaptation_matrix(xyz(src), xyz(dst)).map_err(|e| {
                    ImageError::new(
                        ErrorKind::Malformed,
                        format!("cannot adapt white {src:?} to {dst:?}: {e}"),
                        Position::None,
                    )
                })?
            }
            _ => Mat3::IDENTITY,
        };
        Ok(Some(from_xyz.mul(&adapt).mul(&to_xyz)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apply(m: &Option<Mat3>, v: [f64; 3]) -> [f64; 3] {
        m.as_ref().map_or(v, |m| m.apply(v))
    }

    #[test]
    fn adapted_conversion_keeps_neutrals_neutral() {
        let (rad, srgb) = (Colorimetry::radiance(), Colorimetry::srgb());
        let m = rad.conversion_to(&srgb, Adaptation::default()).unwrap();
        let grey = apply(&m, [0.25, 0.25, 0.25]);
        for c in grey {
            assert!((c - 0.25).abs() < 1e-12, "{grey:?}");
        }
        // Without adaptation the equal-energy grey is pink under D65 primaries.
        let m = rad.conversion_to(&srgb, Adaptation::Absolute).unwrap();
        let pink = apply(&m, [1.0, 1.0, 1.0]);
        assert!(pink[0] > 1.1 && pink[2] < 0.95, "{pink:?}");
    }

    #[test]
    fn absolute_conversion_keeps_xyz() {
        let (rad, p3) = (
            Colorimetry::radiance(),
            Colorimetry::from_space(&RgbSpace::display_p3()),
        );
        let m = rad.conversion_to(&p3, Adaptation::Absolute).unwrap();
        let v = [0.7, 0.2, 0.05];
        let out = apply(&m, v);
        let a = rad.to_xyz_matrix().unwrap().apply(v);
        let b = p3.to_xyz_matrix().unwrap().apply(out);
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn xyz_has_no_white_to_adapt() {
        let rad = Colorimetry::radiance();
        let adapted = rad
            .conversion_to(&Colorimetry::Xyz, Adaptation::default())
            .unwrap();
        let absolute = rad
            .conversion_to(&Colorimetry::Xyz, Adaptation::Absolute)
            .unwrap();
        assert_eq!(adapted, absolute);
        assert!(rad
            .conversion_to(&rad, Adaptation::default())
            .unwrap()
            .is_none());
        assert_eq!(Adaptation::default().name(), "bradford");
    }
}
