//! Correlated colour temperature from chromaticity by Robertson's method (A. R. Robertson,
//! "Computation of correlated color temperature and distribution temperature", JOSA 58,
//! 1968), with the isotemperature lines tabulated in Wyszecki & Stiles, Table 1(3.11).

use crate::chromaticity::xy_to_uv1960;
use crate::error::{finite, ColorError, Result};
use crate::illuminant::planck_radiance;
use crate::observer::Observer;
use crate::spectrum::{Grid, Spectrum};
use crate::Xy;

/// Isotemperature lines: reciprocal temperature (MK⁻¹), CIE 1960 u, v, and slope t.
const ROBERTSON: [[f64; 4]; 31] = [
    [0.0, 0.18006, 0.26352, -0.24341],
    [10.0, 0.18066, 0.26589, -0.25479],
    [20.0, 0.18133, 0.26846, -0.26876],
    [30.0, 0.18208, 0.27119, -0.28539],
    [40.0, 0.18293, 0.27407, -0.30470],
    [50.0, 0.18388, 0.27709, -0.32675],
    [60.0, 0.18494, 0.28021, -0.35156],
    [70.0, 0.18611, 0.28342, -0.37915],
    [80.0, 0.18740, 0.28668, -0.40955],
    [90.0, 0.18880, 0.28997, -0.44278],
    [100.0, 0.19032, 0.29326, -0.47888],
    [125.0, 0.19462, 0.30141, -0.58204],
    [150.0, 0.19962, 0.30921, -0.70471],
    [175.0, 0.20525, 0.31647, -0.84901],
    [200.0, 0.21142, 0.32312, -1.0182],
    [225.0, 0.21807, 0.32909, -1.2168],
    [250.0, 0.22511, 0.33439, -1.4512],
    [275.0, 0.23247, 0.33904, -1.7298],
    [300.0, 0.24010, 0.34308, -2.0637],
    [325.0, 0.24792, 0.34655, -2.4681],
    [350.0, 0.25591, 0.34951, -2.9641],
    [375.0, 0.26400, 0.35200, -3.5814],
    [400.0, 0.27218, 0.35407, -4.3633],
    [425.0, 0.28039, 0.35577, -5.3762],
    [450.0, 0.28863, 0.35714, -6.7262],
    [475.0, 0.29685, 0.35823, -8.5955],
    [500.0, 0.30505, 0.35907, -11.324],
    [525.0, 0.31320, 0.35968, -15.628],
    [550.0, 0.32129, 0.36011, -23.325],
    [575.0, 0.32931, 0.36038, -40.770],
    [600.0, 0.33724, 0.36051, -116.45],
];

/// Correlated colour temperature (K) and distance from the Planckian locus Duv in CIE
/// 1960 uv (positive above the locus, toward green) of a chromaticity.
///
/// Robertson's method covers 1667 K to infinity; chromaticities beyond the table, or
/// farther than 0.05 from the locus where the method is not meaningful, are errors.
pub fn cct_robertson(xy: Xy) -> Result<(f64, f64)> {
    finite("x", xy[0])?;
    finite("y", xy[1])?;
    let [u, v] = xy_to_uv1960(xy);
    // Signed distance of (u, v) to each isotemperature line, measured along the
    // locus direction (positive toward higher reciprocal temperature).
    let distance = |row: &[f64; 4]| {
        let t = row[3];
        let len = (1.0 + t * t).sqrt();
        ((v - row[2]) - t * (u - row[1])) / len
    };
    let mut prev = distance(&ROBERTSON[0]);
    for i in 1..ROBERTSON.len() {
        let d = distance(&ROBERTSON[i]);
        if (d < 0.0) != (prev < 0.0) || d == 0.0 {
            let (a, b) = (&ROBERTSON[i - 1], &ROBERTSON[i]);
            let f = prev / (prev - d); // 0 at line i-1, 1 at line i
            let mired = a[0] + f * (b[0] - a[0]);
            let cct = 1.0e6 / mired;
            let duv = duv_at(u, v, cct)?;
            if duv.abs() > 0.05 {
                return Err(ColorError::OutOfRange {
                    what: "distance from the Planckian locus (Duv)".into(),
                    value: duv,
                    range: "|Duv| <= 0.05".into(),
                });
            }
            return Ok((cct, duv));
        }
        prev = d;
    }
    Err(ColorError::OutOfRange {
        what: "chromaticity x".into(),
        value: xy[0],
        range: "within the Robertson table (1667 K and above)".into(),
    })
}

/// Signed distance in uv 1960 from the Planckian point at `cct`.
fn duv_at(u: f64, v: f64, cct: f64) -> Result<f64> {
    let [pu, pv] = xy_to_uv1960(planckian_xy(cct)?);
    let d = ((u - pu).powi(2) + (v - pv).powi(2)).sqrt();
    Ok(if v >= pv { d } else { -d })
}

/// Chromaticity of a black body at `temperature` K for the CIE 1931 observer, by
/// integrating Planck's law at 1 nm over 360..830 nm.
pub fn planckian_xy(temperature: f64) -> Result<Xy> {
    finite("temperature", temperature)?;
    if !(100.0..=1e9).contains(&temperature) {
        return Err(ColorError::OutOfRange {
            what: "temperature".into(),
            value: temperature,
            range: "100 K to 1e9 K".into(),
        });
    }
    let cmfs = Observer::Cie1931TwoDegree.cmfs();
    let s = Spectrum::from_fn(&Grid::cie_1nm(), |w| planck_radiance(w, temperature));
    let xyz = cmfs.xyz_of(&s)?;
    Ok(crate::chromaticity::xyz_to_xy(xyz))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d65_and_a_cct() {
        // D65 is 6504 K; A (defined with the old c2) lies at 2856 K on the modern scale.
        let (t, duv) = cct_robertson([0.31271, 0.32902]).unwrap();
        assert!((t - 6504.0).abs() < 5.0, "{t}");
        assert!((duv - 0.0032).abs() < 5e-4, "{duv}");
        let (t, duv) = cct_robertson([0.44757, 0.40745]).unwrap();
        assert!((t - 2856.0).abs() < 3.0, "{t}");
        assert!(duv.abs() < 5e-4, "{duv}");
    }

    #[test]
    fn planckian_round_trip() {
        for t in [2000.0, 3000.0, 5000.0, 10000.0] {
            let (back, duv) = cct_robertson(planckian_xy(t).unwrap()).unwrap();
            assert!((back - t).abs() / t < 2e-3, "{t}: {back}");
            assert!(duv.abs() < 1e-4);
        }
    }

    #[test]
    fn far_from_locus_is_an_error() {
        assert!(cct_robertson([0.15, 0.06]).is_err());
        assert!(cct_robertson([0.7, 0.29]).is_err());
        assert!(cct_robertson([f64::NAN, 0.3]).is_err());
    }
}
