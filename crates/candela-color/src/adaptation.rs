//! Von Kries chromatic adaptation in a choice of cone-like spaces (seed App. C Eq. 2).

use crate::error::{ColorError, Result};
use crate::matrix::Mat3;
use crate::Xyz;

/// A chromatic adaptation transform: the matrix M_C of Eq. 2 taking XYZ to the space in
/// which the von Kries diagonal scaling is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cat {
    /// Sharp RGB (Finlayson & Süsstrunk spectral sharpening), the matrix of seed App. C.
    Sharp,
    /// Bradford (Lam 1985, as used by ICC and CIECAM97s).
    Bradford,
    /// CAT02 (CIECAM02).
    Cat02,
    /// CAT16 (CAM16, Li et al. 2017).
    Cat16,
    /// Von Kries with the Hunt-Pointer-Estévez cone fundamentals.
    VonKries,
    /// Scaling of X, Y, Z directly (M_C = identity).
    XyzScaling,
}

/// The names [`Cat::from_name`] understands.
pub const CAT_NAMES: &str = "sharp, bradford, cat02, cat16, vonkries (hpe), xyz";

impl Cat {
    /// All transforms.
    pub const ALL: [Cat; 6] = [
        Cat::Sharp,
        Cat::Bradford,
        Cat::Cat02,
        Cat::Cat16,
        Cat::VonKries,
        Cat::XyzScaling,
    ];

    /// The XYZ -> cone-space matrix.
    pub fn matrix(self) -> Mat3 {
        match self {
            Cat::Sharp => Mat3([
                [1.2694, -0.0988, -0.1706],
                [-0.8364, 1.8006, 0.0357],
                [0.0297, -0.0315, 1.0018],
            ]),
            Cat::Bradford => Mat3([
                [0.8951, 0.2664, -0.1614],
                [-0.7502, 1.7135, 0.0367],
                [0.0389, -0.0685, 1.0296],
            ]),
            Cat::Cat02 => Mat3([
                [0.7328, 0.4296, -0.1624],
                [-0.7036, 1.6975, 0.0061],
                [0.0030, 0.0136, 0.9834],
            ]),
            Cat::Cat16 => Mat3([
                [0.401288, 0.650173, -0.051461],
                [-0.250268, 1.204414, 0.045854],
                [-0.002079, 0.048952, 0.953127],
            ]),
            Cat::VonKries => Mat3([
                [0.40024, 0.70760, -0.08081],
                [-0.22630, 1.16532, 0.04570],
                [0.0, 0.0, 0.91822],
            ]),
            Cat::XyzScaling => Mat3::IDENTITY,
        }
    }

    /// Name as accepted by [`Cat::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Cat::Sharp => "sharp",
            Cat::Bradford => "bradford",
            Cat::Cat02 => "cat02",
            Cat::Cat16 => "cat16",
            Cat::VonKries => "vonkries",
            Cat::XyzScaling => "xyz",
        }
    }

    /// Parse a transform name (case and punctuation insensitive).
    pub fn from_name(name: &str) -> Result<Cat> {
        let n = crate::error::name_key(name);
        Ok(match n.as_str() {
            "sharp" => Cat::Sharp,
            "bradford" => Cat::Bradford,
            "cat02" => Cat::Cat02,
            "cat16" => Cat::Cat16,
            "vonkries" | "hpe" => Cat::VonKries,
            "xyz" | "xyzscaling" | "none" => Cat::XyzScaling,
            _ => {
                return Err(ColorError::UnknownName {
                    kind: "chromatic adaptation transform",
                    name: name.into(),
                    known: CAT_NAMES.into(),
                })
            }
        })
    }

    /// The full XYZ -> XYZ von Kries matrix M_C⁻¹ diag(w'/w) M_C adapting colours seen
    /// under white `from` to their corresponding colours under white `to`.
    pub fn adaptation_matrix(self, from: Xyz, to: Xyz) -> Result<Mat3> {
        let m = self.matrix();
        let src = m.apply(from);
        let dst = m.apply(to);
        if src.iter().any(|&c| c.abs() < 1e-12) {
            return Err(ColorError::Singular(format!(
                "white {from:?} has a zero cone response in {}",
                self.name()
            )));
        }
        let gain = Mat3::diag([dst[0] / src[0], dst[1] / src[1], dst[2] / src[2]]);
        Ok(m.inverse()?.mul(&gain).mul(&m))
    }

    /// Adapt one colour from white `from` to white `to`.
    pub fn adapt(self, xyz: Xyz, from: Xyz, to: Xyz) -> Result<Xyz> {
        Ok(self.adaptation_matrix(from, to)?.apply(xyz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_maps_to_white() {
        let d65 = [0.95047, 1.0, 1.08883];
        let d50 = [0.96422, 1.0, 0.82521];
        for cat in Cat::ALL {
            let w = cat.adapt(d65, d65, d50).unwrap();
            for k in 0..3 {
                assert!((w[k] - d50[k]).abs() < 1e-12, "{cat:?}");
            }
        }
    }

    #[test]
    fn bradford_d65_to_d50_matrix_matches_lindbloom() {
        // Published Bradford D65->D50 matrix, first row 1.0478112 0.0228866 -0.0501270.
        let m = Cat::Bradford
            .adaptation_matrix([0.95047, 1.0, 1.08883], [0.96422, 1.0, 0.82521])
            .unwrap();
        assert!((m.0[0][0] - 1.0478112).abs() < 1e-6);
        assert!((m.0[0][1] - 0.0228866).abs() < 1e-6);
        assert!((m.0[0][2] + 0.0501270).abs() < 1e-6);
    }

    #[test]
    fn sharp_has_equal_energy_white() {
        let r = Cat::Sharp.matrix().apply([1.0, 1.0, 1.0]);
        for c in r {
            assert!((c - 1.0).abs() < 2e-4);
        }
        assert!(Cat::from_name("nope").is_err());
        assert_eq!(Cat::from_name("CAT-02").unwrap(), Cat::Cat02);
    }
}
