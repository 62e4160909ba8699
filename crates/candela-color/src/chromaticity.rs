//! Tristimulus and chromaticity coordinates: XYZ, xyY, CIE 1976 u'v', CIE 1960 uv,
//! CIE L*a*b* and L*u*v* with any reference white (CIE 015:2004 §8).

use crate::{Lab, Xy, Xyz};

/// CIE ε = (6/29)³: the L* linear-segment threshold in Y/Yn.
pub const CIE_EPSILON: f64 = 216.0 / 24389.0;
/// CIE κ = (29/3)³: slope of the linear segment of L*.
pub const CIE_KAPPA: f64 = 24389.0 / 27.0;

/// Chromaticity (x, y) of a tristimulus value; (0, 0) maps to (0, 0) rather than NaN.
pub fn xyz_to_xy(xyz: Xyz) -> Xy {
    let s = xyz[0] + xyz[1] + xyz[2];
    if s == 0.0 {
        return [0.0, 0.0];
    }
    [xyz[0] / s, xyz[1] / s]
}

/// XYZ -> xyY.
pub fn xyz_to_xyy(xyz: Xyz) -> [f64; 3] {
    let xy = xyz_to_xy(xyz);
    [xy[0], xy[1], xyz[1]]
}

/// xyY -> XYZ (y = 0 gives black).
pub fn xyy_to_xyz(xyy: [f64; 3]) -> Xyz {
    let [x, y, big_y] = xyy;
    if y == 0.0 {
        return [0.0, 0.0, 0.0];
    }
    [x * big_y / y, big_y, (1.0 - x - y) * big_y / y]
}

/// The tristimulus value with chromaticity `xy` and Y = 1.
pub fn xy_to_xyz(xy: Xy) -> Xyz {
    xyy_to_xyz([xy[0], xy[1], 1.0])
}

/// CIE 1976 UCS u'v' from XYZ.
pub fn xyz_to_uv_prime(xyz: Xyz) -> [f64; 2] {
    let d = xyz[0] + 15.0 * xyz[1] + 3.0 * xyz[2];
    if d == 0.0 {
        return [0.0, 0.0];
    }
    [4.0 * xyz[0] / d, 9.0 * xyz[1] / d]
}

/// CIE 1976 u'v' from xy.
pub fn xy_to_uv_prime(xy: Xy) -> [f64; 2] {
    let d = -2.0 * xy[0] + 12.0 * xy[1] + 3.0;
    [4.0 * xy[0] / d, 9.0 * xy[1] / d]
}

/// xy from CIE 1976 u'v'.
pub fn uv_prime_to_xy(uv: [f64; 2]) -> Xy {
    let d = 6.0 * uv[0] - 16.0 * uv[1] + 12.0;
    [9.0 * uv[0] / d, 4.0 * uv[1] / d]
}

/// CIE 1960 UCS uv from xy (used for CCT and Duv).
pub fn xy_to_uv1960(xy: Xy) -> [f64; 2] {
    let d = -2.0 * xy[0] + 12.0 * xy[1] + 3.0;
    [4.0 * xy[0] / d, 6.0 * xy[1] / d]
}

/// xy from CIE 1960 uv.
pub fn uv1960_to_xy(uv: [f64; 2]) -> Xy {
    let d = 2.0 * uv[0] - 8.0 * uv[1] + 4.0;
    [3.0 * uv[0] / d, 2.0 * uv[1] / d]
}

fn lab_f(t: f64) -> f64 {
    if t > CIE_EPSILON {
        t.cbrt()
    } else {
        (CIE_KAPPA * t + 16.0) / 116.0
    }
}

fn lab_f_inv(f: f64) -> f64 {
    let t = f * f * f;
    if t > CIE_EPSILON {
        t
    } else {
        (116.0 * f - 16.0) / CIE_KAPPA
    }
}

/// CIE 1976 L*a*b* of `xyz` relative to `white` (both on the same scale; L* = 100 at white).
pub fn xyz_to_lab(xyz: Xyz, white: Xyz) -> Lab {
    let fx = lab_f(xyz[0] / white[0]);
    let fy = lab_f(xyz[1] / white[1]);
    let fz = lab_f(xyz[2] / white[2]);
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// XYZ from CIE 1976 L*a*b* relative to `white`.
pub fn lab_to_xyz(lab: Lab, white: Xyz) -> Xyz {
    let fy = (lab[0] + 16.0) / 116.0;
    let fx = fy + lab[1] / 500.0;
    let fz = fy - lab[2] / 200.0;
    let yr = if lab[0] > CIE_KAPPA * CIE_EPSILON {
        fy * fy * fy
    } else {
        lab[0] / CIE_KAPPA
    };
    [
        lab_f_inv(fx) * white[0],
        yr * white[1],
        lab_f_inv(fz) * white[2],
    ]
}

/// CIE 1976 L*u*v* of `xyz` relative to `white`.
pub fn xyz_to_luv(xyz: Xyz, white: Xyz) -> [f64; 3] {
    let yr = xyz[1] / white[1];
    let l = if yr > CIE_EPSILON {
        116.0 * yr.cbrt() - 16.0
    } else {
        CIE_KAPPA * yr
    };
    let [u, v] = xyz_to_uv_prime(xyz);
    let [un, vn] = xyz_to_uv_prime(white);
    [l, 13.0 * l * (u - un), 13.0 * l * (v - vn)]
}

/// XYZ from CIE 1976 L*u*v* relative to `white`.
pub fn luv_to_xyz(luv: [f64; 3], white: Xyz) -> Xyz {
    let [l, u, v] = luv;
    if l <= 0.0 {
        return [0.0, 0.0, 0.0];
    }
    let y = if l > CIE_KAPPA * CIE_EPSILON {
        ((l + 16.0) / 116.0).powi(3)
    } else {
        l / CIE_KAPPA
    } * white[1];
    let [un, vn] = xyz_to_uv_prime(white);
    let up = u / (13.0 * l) + un;
    let vp = v / (13.0 * l) + vn;
    let x = y * 9.0 * up / (4.0 * vp);
    let z = y * (12.0 - 3.0 * up - 20.0 * vp) / (4.0 * vp);
    [x, y, z]
}

/// Cylindrical L*C*h (hue in degrees, 0..360) of L*a*b* or L*u*v*.
pub fn to_lch(lab: Lab) -> [f64; 3] {
    let c = lab[1].hypot(lab[2]);
    let h = lab[2].atan2(lab[1]).to_degrees().rem_euclid(360.0);
    [lab[0], c, h]
}

#[cfg(test)]
mod tests {
    use super::*;

    const D65: Xyz = [0.95047, 1.0, 1.08883];

    #[test]
    fn lab_of_known_colours() {
        // White is L* 100, a* b* 0; 18% grey is L* 49.496.
        let w = xyz_to_lab(D65, D65);
        assert!((w[0] - 100.0).abs() < 1e-12 && w[1].abs() < 1e-12 && w[2].abs() < 1e-12);
        let g = xyz_to_lab([0.18 * D65[0], 0.18, 0.18 * D65[2]], D65);
        assert!((g[0] - 49.496).abs() < 1e-3);
        // sRGB red (0.4124, 0.2126, 0.0193) under D65: Lab (53.24, 80.09, 67.20).
        let r = xyz_to_lab([0.412456, 0.212673, 0.019334], D65);
        assert!(
            (r[0] - 53.24).abs() < 0.01
                && (r[1] - 80.09).abs() < 0.02
                && (r[2] - 67.20).abs() < 0.02
        );
    }

    #[test]
    fn round_trips() {
        for xyz in [[0.2, 0.3, 0.4], [0.001, 0.002, 0.003], [0.9, 0.5, 0.05]] {
            let back = lab_to_xyz(xyz_to_lab(xyz, D65), D65);
            let back2 = luv_to_xyz(xyz_to_luv(xyz, D65), D65);
            let back3 = xyy_to_xyz(xyz_to_xyy(xyz));
            for k in 0..3 {
                assert!((back[k] - xyz[k]).abs() < 1e-12);
                assert!((back2[k] - xyz[k]).abs() < 1e-12);
                assert!((back3[k] - xyz[k]).abs() < 1e-12);
            }
            let xy = xyz_to_xy(xyz);
            let uv = uv_prime_to_xy(xy_to_uv_prime(xy));
            let uv60 = uv1960_to_xy(xy_to_uv1960(xy));
            assert!((uv[0] - xy[0]).abs() < 1e-12 && (uv60[1] - xy[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn d65_uv_prime() {
        let uv = xy_to_uv_prime([0.3127, 0.3290]);
        assert!((uv[0] - 0.1978).abs() < 1e-4 && (uv[1] - 0.4683).abs() < 1e-4);
    }
}
