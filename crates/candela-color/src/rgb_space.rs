//! RGB colour spaces defined by primaries and white point (seed App. B §6.1.2, App. C).

use crate::adaptation::Cat;
use crate::chromaticity::{xy_to_xyz, xyz_to_xy};
use crate::error::{ColorError, Result};
use crate::matrix::Mat3;
use crate::transfer::Transfer;
use crate::{Xy, Xyz};

/// CIE D65 white as the RGB standards give it.
pub const D65_XY: Xy = [0.3127, 0.3290];
/// The ACES white point (SMPTE ST 2065-1).
pub const ACES_WHITE_XY: Xy = [0.32168, 0.33767];
/// Equal-energy white.
pub const E_XY: Xy = [1.0 / 3.0, 1.0 / 3.0];

/// A linear RGB space: its XYZ matrices, primaries, white and usual transfer function.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbSpace {
    name: String,
    primaries: [Xy; 3],
    white: Xy,
    to_xyz: Mat3,
    from_xyz: Mat3,
    transfer: Transfer,
}

/// Normalised primary matrix: RGB -> XYZ such that RGB (1,1,1) is `white` with Y = 1.
pub fn normalised_primary_matrix(primaries: [Xy; 3], white: Xy) -> Result<Mat3> {
    let cols = primaries.map(xy_to_xyz);
    let p = Mat3([
        [cols[0][0], cols[1][0], cols[2][0]],
        [cols[0][1], cols[1][1], cols[2][1]],
        [cols[0][2], cols[1][2], cols[2][2]],
    ]);
    let s = p.inverse()?.apply(xy_to_xyz(white));
    Ok(p.mul(&Mat3::diag(s)))
}

impl RgbSpace {
    /// A space from primaries and white (the matrix derived exactly, as in App. B).
    pub fn from_primaries(
        name: &str,
        primaries: [Xy; 3],
        white: Xy,
        transfer: Transfer,
    ) -> Result<RgbSpace> {
        for xy in primaries.iter().chain(std::iter::once(&white)) {
            if !xy[0].is_finite() || !xy[1].is_finite() || xy[1] == 0.0 {
                return Err(ColorError::OutOfRange {
                    what: format!("chromaticity of {name}"),
                    value: xy[1],
                    range: "finite, y != 0".into(),
                });
            }
        }
        let to_xyz = normalised_primary_matrix(primaries, white)?;
        Ok(RgbSpace {
            name: name.into(),
            primaries,
            white,
            from_xyz: to_xyz.inverse()?,
            to_xyz,
            transfer,
        })
    }

    /// A space from its XYZ -> RGB matrix (Sharp RGB is published that way).
    pub fn from_matrix(name: &str, from_xyz: Mat3, transfer: Transfer) -> Result<RgbSpace> {
        let to_xyz = from_xyz.inverse()?;
        let col = |j: usize| xyz_to_xy([to_xyz.0[0][j], to_xyz.0[1][j], to_xyz.0[2][j]]);
        let white = xyz_to_xy(to_xyz.apply([1.0, 1.0, 1.0]));
        Ok(RgbSpace {
            name: name.into(),
            primaries: [col(0), col(1), col(2)],
            white,
            to_xyz,
            from_xyz,
            transfer,
        })
    }

    /// Radiance standard primaries (seed App. B: CRT primaries, equal-energy white).
    pub fn radiance() -> RgbSpace {
        Self::from_primaries(
            "radiance",
            [[0.640, 0.330], [0.290, 0.600], [0.150, 0.060]],
            E_XY,
            Transfer::Linear,
        )
        .expect("valid primaries")
    }

    /// sRGB / ITU-R BT.709, D65.
    pub fn srgb() -> RgbSpace {
        Self::from_primaries(
            "srgb",
            [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]],
            D65_XY,
            Transfer::Srgb,
        )
        .expect("valid primaries")
    }

    /// ITU-R BT.2020, D65 (display gamma 2.4 as the default encoding).
    pub fn rec2020() -> RgbSpace {
        Self::from_primaries(
            "rec2020",
            [[0.708, 0.292], [0.170, 0.797], [0.131, 0.046]],
            D65_XY,
            Transfer::Gamma(2.4),
        )
        .expect("valid primaries")
    }

    /// ACES 2065-1 (AP0), ACES white, linear.
    pub fn aces_ap0() -> RgbSpace {
        Self::from_primaries(
            "aces2065-1",
            [[0.7347, 0.2653], [0.0, 1.0], [0.0001, -0.0770]],
            ACES_WHITE_XY,
            Transfer::Linear,
        )
        .expect("valid primaries")
    }

    /// ACEScg (AP1), ACES white, linear.
    pub fn aces_ap1() -> RgbSpace {
        Self::from_primaries(
            "acescg",
            [[0.713, 0.293], [0.165, 0.830], [0.128, 0.044]],
            ACES_WHITE_XY,
            Transfer::Linear,
        )
        .expect("valid primaries")
    }

    /// Display P3 (DCI-P3 primaries, D65, sRGB curve).
    pub fn display_p3() -> RgbSpace {
        Self::from_primaries(
            "display-p3",
            [[0.680, 0.320], [0.265, 0.690], [0.150, 0.060]],
            D65_XY,
            Transfer::Srgb,
        )
        .expect("valid primaries")
    }

    /// Adobe RGB (1998), D65, gamma 563/256.
    pub fn adobe_rgb() -> RgbSpace {
        Self::from_primaries(
            "adobe-rgb",
            [[0.64, 0.33], [0.21, 0.71], [0.15, 0.06]],
            D65_XY,
            Transfer::Gamma(563.0 / 256.0),
        )
        .expect("valid primaries")
    }

    /// Sharp RGB (seed App. C): the Sharp adaptation matrix used as a rendering space,
    /// equal-energy white.
    pub fn sharp() -> RgbSpace {
        Self::from_matrix("sharp", Cat::Sharp.matrix(), Transfer::Linear).expect("invertible")
    }

    /// CIE XYZ as an "RGB" space (identity matrices, equal-energy white).
    pub fn xyz() -> RgbSpace {
        RgbSpace {
            name: "xyz".into(),
            primaries: [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
            white: E_XY,
            to_xyz: Mat3::IDENTITY,
            from_xyz: Mat3::IDENTITY,
            transfer: Transfer::Linear,
        }
    }

    /// The names [`RgbSpace::by_name`] understands.
    pub const NAMES: &'static str =
        "radiance, srgb (rec709), rec2020, aces2065-1 (ap0), acescg (ap1), display-p3 (p3), adobe-rgb, sharp, xyz";

    /// Look a space up by name (case insensitive, with the aliases of [`RgbSpace::NAMES`]).
    pub fn by_name(name: &str) -> Result<RgbSpace> {
        let n = crate::error::name_key(name);
        Ok(match n.as_str() {
            "radiance" | "rad" | "std" | "radiancestd" => Self::radiance(),
            "srgb" | "rec709" | "bt709" => Self::srgb(),
            "rec2020" | "bt2020" => Self::rec2020(),
            "aces" | "aces20651" | "ap0" => Self::aces_ap0(),
            "acescg" | "ap1" => Self::aces_ap1(),
            "displayp3" | "p3" | "p3d65" => Self::display_p3(),
            "adobergb" | "adobe" | "adobergb1998" => Self::adobe_rgb(),
            "sharp" => Self::sharp(),
            "xyz" | "ciexyz" => Self::xyz(),
            _ => {
                return Err(ColorError::UnknownName {
                    kind: "colour space",
                    name: name.into(),
                    known: Self::NAMES.into(),
                })
            }
        })
    }

    /// The space's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Primaries (x, y) of R, G, B.
    pub fn primaries(&self) -> [Xy; 3] {
        self.primaries
    }

    /// White point chromaticity.
    pub fn white(&self) -> Xy {
        self.white
    }

    /// White point XYZ with Y = 1 (the chromaticity of RGB (1, 1, 1); for spaces given
    /// by a rounded published matrix, such as Sharp, that RGB has Y slightly off 1).
    pub fn white_xyz(&self) -> Xyz {
        let w = self.to_xyz.apply([1.0, 1.0, 1.0]);
        [w[0] / w[1], 1.0, w[2] / w[1]]
    }

    /// The usual encoding of this space.
    pub fn transfer(&self) -> Transfer {
        self.transfer
    }

    /// Linear RGB -> XYZ matrix.
    pub fn to_xyz_matrix(&self) -> Mat3 {
        self.to_xyz
    }

    /// XYZ -> linear RGB matrix.
    pub fn from_xyz_matrix(&self) -> Mat3 {
        self.from_xyz
    }

    /// Linear RGB -> XYZ.
    pub fn to_xyz(&self, rgb: [f64; 3]) -> Xyz {
        self.to_xyz.apply(rgb)
    }

    /// XYZ -> linear RGB.
    pub fn from_xyz(&self, xyz: Xyz) -> [f64; 3] {
        self.from_xyz.apply(xyz)
    }

    /// Matrix taking linear RGB in `self` to linear RGB in `dst`; when the whites differ,
    /// colours are adapted with `cat` (`None` keeps XYZ unchanged, no adaptation).
    pub fn conversion_to(&self, dst: &RgbSpace, cat: Option<Cat>) -> Result<Mat3> {
        let adapt = match cat {
            Some(c) => c.adaptation_matrix(self.white_xyz(), dst.white_xyz())?,
            None => Mat3::IDENTITY,
        };
        Ok(dst.from_xyz.mul(&adapt).mul(&self.to_xyz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_matrix_is_the_iec_one() {
        let m = RgbSpace::srgb().to_xyz_matrix();
        let want = [
            [0.4124, 0.3576, 0.1805],
            [0.2126, 0.7152, 0.0722],
            [0.0193, 0.1192, 0.9505],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((m.0[i][j] - want[i][j]).abs() < 1e-4);
            }
        }
        // The inverse matches App. C's M_sRGB to its 4 printed decimals.
        let inv = RgbSpace::srgb().from_xyz_matrix();
        assert!((inv.0[0][0] - 3.2410).abs() < 1e-3 && (inv.0[1][1] - 1.8760).abs() < 1e-3);
    }

    #[test]
    fn radiance_white_is_equal_energy_and_luminance_row() {
        let r = RgbSpace::radiance();
        let w = r.white_xyz();
        assert!((w[0] - 1.0).abs() < 1e-12 && (w[2] - 1.0).abs() < 1e-12);
        // Radiance's luminance coefficients: 0.265 R + 0.670 G + 0.065 B (App. B cmix example).
        let m = r.to_xyz_matrix();
        assert!((m.0[1][0] - 0.2651).abs() < 1e-3);
        assert!((m.0[1][1] - 0.6701).abs() < 1e-3);
        assert!((m.0[1][2] - 0.0648).abs() < 1e-3);
    }

    #[test]
    fn ap0_matrix_matches_st2065() {
        let m = RgbSpace::aces_ap0().to_xyz_matrix();
        assert!((m.0[0][0] - 0.9525523959).abs() < 1e-8);
        assert!((m.0[1][1] - 0.7281660966).abs() < 1e-8);
        assert!((m.0[2][2] - 1.0088251844).abs() < 1e-8);
    }

    #[test]
    fn sharp_space_round_trips_and_names_resolve() {
        let s = RgbSpace::sharp();
        let xyz = [0.3, 0.4, 0.5];
        let back = s.to_xyz(s.from_xyz(xyz));
        for k in 0..3 {
            assert!((back[k] - xyz[k]).abs() < 1e-12);
        }
        for n in [
            "sRGB",
            "Rec.2020",
            "ACEScg",
            "p3",
            "Adobe RGB",
            "xyz",
            "radiance",
            "ap0",
        ] {
            assert!(RgbSpace::by_name(n).is_ok(), "{n}");
        }
        assert!(RgbSpace::by_name("nope").is_err());
    }

    #[test]
    fn degenerate_primaries_are_an_error() {
        let r = RgbSpace::from_primaries(
            "bad",
            [[0.3, 0.3], [0.3, 0.3], [0.1, 0.1]],
            D65_XY,
            Transfer::Linear,
        );
        assert!(r.is_err());
    }
}
