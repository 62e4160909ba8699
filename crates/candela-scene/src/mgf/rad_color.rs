//! Colour between MGF and Radiance, as the translators convert it (seed App. B; Radiance
//! `cie_rgb`/`rgb_cie` with its standard primaries and equal-energy white, and the parser
//! library's `c_isgrey`/`c_equiv` colour tests).

use candela_color::mgf_color::Defined;
use candela_color::{MgfColor, RgbSpace};
use std::sync::OnceLock;

fn space() -> &'static RgbSpace {
    static S: OnceLock<RgbSpace> = OnceLock::new();
    S.get_or_init(RgbSpace::radiance)
}

/// Radiance `bright`: the Y of an RGB value in the standard primaries.
pub fn bright(c: [f64; 3]) -> f64 {
    let m = space().to_xyz_matrix();
    m.0[1][0] * c[0] + m.0[1][1] * c[1] + m.0[1][2] * c[2]
}

/// Radiance `cie_rgb`: CIE XYZ to RGB, clipped below to the gamut by desaturating toward the
/// grey of the same Y (negative Y gives black).
pub fn cie_rgb(xyz: [f64; 3]) -> [f64; 3] {
    let mut c = space().from_xyz(xyz);
    let y = xyz[1];
    if y < 0.0 {
        return [0.0; 3];
    }
    let mut scale: f64 = 1.0;
    let mut clipped = false;
    for v in c {
        if v < 0.0 {
            scale = scale.min(-y / (v - y));
            clipped = true;
        }
    }
    if clipped {
        c = c.map(|v| scale * v + (1.0 - scale) * y);
    }
    c
}

/// Radiance `rgb_cie`: RGB in the standard primaries to CIE XYZ.
pub fn rgb_cie(rgb: [f64; 3]) -> [f64; 3] {
    space().to_xyz(rgb)
}

/// The parser library's `c_isgrey`: chromaticity within (0.323..0.343, 0.323..0.343).
pub fn mgf_grey(c: &MgfColor) -> bool {
    let [x, y] = c.xy();
    (0.323..=0.343).contains(&x) && (0.323..=0.343).contains(&y)
}

/// The parser library's `c_equiv`: same definition kind, chromaticities within 0.015
/// (sum of the differences), and for spectra every normalised sample within 1/200.
pub fn mgf_equiv(a: &MgfColor, b: &MgfColor) -> bool {
    if a.defined() != b.defined() {
        return false;
    }
    let (pa, pb) = (a.xy(), b.xy());
    if (pa[0] - pb[0]).abs() + (pa[1] - pb[1]).abs() > 0.015 {
        return false;
    }
    if a.defined() == Defined::Chromaticity {
        return true;
    }
    let norm = |c: &MgfColor| {
        let m = c.samples().iter().cloned().fold(0.0, f64::max);
        let s: Vec<f64> = c
            .samples()
            .iter()
            .map(|v| if m > 0.0 { v / m } else { 0.0 })
            .collect();
        s
    };
    let (sa, sb) = (norm(a), norm(b));
    let (ta, tb): (f64, f64) = (sa.iter().sum(), sb.iter().sum());
    let thresh = (ta + tb) / 200.0;
    sa.iter()
        .zip(&sb)
        .all(|(x, y)| (x * tb - y * ta).abs() <= thresh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_energy_white_is_unit_rgb() {
        let c = cie_rgb([1.0, 1.0, 1.0]);
        for v in c {
            assert!((v - 1.0).abs() < 1e-9, "{c:?}");
        }
        assert!((bright([1.0, 1.0, 1.0]) - 1.0).abs() < 1e-9);
        // Radiance's CIE_rf, CIE_gf as its color.h macros evaluate for these primaries
        assert!((bright([1.0, 0.0, 0.0]) - 0.26510582).abs() < 1e-7);
        assert!((bright([0.0, 1.0, 0.0]) - 0.67010582).abs() < 1e-7);
    }

    #[test]
    fn out_of_gamut_is_desaturated_to_zero() {
        // a spectral green far outside the CRT primaries
        let xyz = [0.1, 0.8, 0.1];
        let c = cie_rgb(xyz);
        assert!(c.iter().all(|v| *v >= -1e-12), "{c:?}");
        assert!(c.iter().any(|v| v.abs() < 1e-12), "{c:?}");
        // brightness is kept
        assert!((bright(c) - 0.8).abs() < 1e-9);
        let back = rgb_cie(cie_rgb([0.3, 0.4, 0.2]));
        assert!((back[1] - 0.4).abs() < 1e-9);
    }

    #[test]
    fn grey_and_equivalence() {
        let g = MgfColor::default();
        assert!(mgf_grey(&g));
        let red = MgfColor::from_cxy(0.6, 0.3).unwrap();
        assert!(!mgf_grey(&red));
        assert!(!mgf_equiv(&g, &red));
        assert!(mgf_equiv(&red, &MgfColor::from_cxy(0.605, 0.305).unwrap()));
        let a = MgfColor::from_cct(3000.0).unwrap();
        let b = MgfColor::from_cct(3010.0).unwrap();
        assert!(mgf_equiv(&a, &b));
        assert!(!mgf_equiv(&a, &MgfColor::from_cct(6500.0).unwrap()));
        // a spectrum and a chromaticity are never equivalent
        let xy = a.xy();
        assert!(!mgf_equiv(&a, &MgfColor::from_cxy(xy[0], xy[1]).unwrap()));
    }
}
