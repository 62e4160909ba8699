//! CIE illuminants and Planckian radiators.
//!
//! CIE 015:2004: illuminant A (defined by formula), the D series from the daylight basis
//! functions S0/S1/S2, the tabulated D50/D55/D65/D75, fluorescent F1..F12, equal-energy E,
//! and Planck's law at any temperature. MGF's `cct` entity (seed App. B) is a Planckian
//! spectrum normalised to its peak.

use crate::data;
use crate::error::{finite, ColorError, Result};
use crate::spectrum::{Extrapolation, Grid, Spectrum};

/// First radiation constant for spectral radiance, 2hc² in W·m²/sr (CODATA 2018).
pub const PLANCK_C1L: f64 = 1.191_042_972e-16;
/// First radiation constant 2πhc² in W·m² (CODATA 2018).
pub const PLANCK_C1: f64 = 3.741_771_852e-16;
/// Second radiation constant hc/k in m·K (CODATA 2018).
pub const PLANCK_C2: f64 = 1.438_776_877e-2;
/// The value of c2 used to define illuminant A and the D-series CCTs (CIE 015:2004).
pub const CIE_C2_ILLUMINANT_A: f64 = 1.435e-2;

/// Spectral radiance of a black body at `temperature` K and `wavelength_nm`, in
/// W/(sr·m²·nm) (Planck's law with CODATA 2018 constants, refractive index 1).
pub fn planck_radiance(wavelength_nm: f64, temperature: f64) -> f64 {
    let l = wavelength_nm * 1e-9;
    PLANCK_C1L / (l.powi(5) * ((PLANCK_C2 / (l * temperature)).exp_m1())) * 1e-9
}

/// A black-body spectrum at `temperature` K on `grid`, in W/(sr·m²·nm).
pub fn blackbody(temperature: f64, grid: &Grid) -> Result<Spectrum> {
    check_temperature(temperature, 1.0)?;
    Ok(Spectrum::from_fn(grid, |w| planck_radiance(w, temperature)))
}

fn check_temperature(t: f64, min: f64) -> Result<()> {
    finite("temperature", t)?;
    if t < min || t > 1e6 {
        return Err(ColorError::OutOfRange {
            what: "temperature".into(),
            value: t,
            range: format!("{min} K to 1e6 K"),
        });
    }
    Ok(())
}

/// CIE standard illuminant A on `grid`, by its defining formula (relative, 100 at 560 nm).
pub fn cie_a(grid: &Grid) -> Spectrum {
    let c = CIE_C2_ILLUMINANT_A * 1e9 / 2848.0; // c2 / T in nm
    Spectrum::from_fn(grid, |w| {
        100.0 * (560.0 / w).powi(5) * (c / 560.0).exp_m1() / (c / w).exp_m1()
    })
}

/// Chromaticity (x, y) of the CIE daylight locus at correlated colour temperature `cct`
/// K (CIE 015:2004 Eq. 3.3/3.4), valid from 4000 K to 25000 K.
pub fn daylight_xy(cct: f64) -> Result<[f64; 2]> {
    check_daylight_range(cct)?;
    Ok(daylight_locus(cct))
}

fn check_daylight_range(cct: f64) -> Result<()> {
    finite("temperature", cct)?;
    if !(4000.0..=25000.0).contains(&cct) {
        return Err(ColorError::OutOfRange {
            what: "daylight CCT".into(),
            value: cct,
            range: "4000 K to 25000 K".into(),
        });
    }
    Ok(())
}

/// The daylight locus polynomial (no range check).
fn daylight_locus(cct: f64) -> [f64; 2] {
    let t = cct;
    let x = if t <= 7000.0 {
        -4.6070e9 / t.powi(3) + 2.9678e6 / t.powi(2) + 0.09911e3 / t + 0.244063
    } else {
        -2.0064e9 / t.powi(3) + 1.9018e6 / t.powi(2) + 0.24748e3 / t + 0.237040
    };
    let y = -3.000 * x * x + 2.870 * x - 0.275;
    [x, y]
}

/// Relative spectral power of CIE daylight with chromaticity `xy`, from the basis
/// functions S0 + M1 S1 + M2 S2 with M1, M2 rounded to three decimals as CIE 015
/// prescribes; tabulated 300..830 nm at 5 nm.
pub fn daylight_from_xy(xy: [f64; 2]) -> Result<Spectrum> {
    let [x, y] = xy;
    finite("x", x)?;
    finite("y", y)?;
    let m = 0.0241 + 0.2562 * x - 0.7341 * y;
    if m.abs() < 1e-9 {
        return Err(ColorError::OutOfRange {
            what: "daylight chromaticity".into(),
            value: x,
            range: "near the daylight locus".into(),
        });
    }
    let round3 = |v: f64| (v * 1000.0).round() / 1000.0;
    let m1 = round3((-1.3515 - 1.7703 * x + 5.9114 * y) / m);
    let m2 = round3((0.0300 - 31.4424 * x + 30.0717 * y) / m);
    let t = data::cie_daylight_basis();
    let values = (0..t.wavelengths.len())
        .map(|i| t.values[0][i] + m1 * t.values[1][i] + m2 * t.values[2][i])
        .collect();
    Spectrum::new(t.wavelengths.clone(), values)
}

/// CIE D-series illuminant of nominal temperature `cct` K. Like D65 (6504 K), the nominal
/// value is corrected by 1.4388/1.4380 for the change of c2 since the series was defined.
/// The nominal temperature must lie in the D series' 4000..25000 K range.
pub fn d_series(nominal_cct: f64) -> Result<Spectrum> {
    check_daylight_range(nominal_cct)?;
    daylight_from_xy(daylight_locus(nominal_cct * 1.4388 / 1.4380))
}

/// Equal-energy illuminant E on `grid`.
pub fn cie_e(grid: &Grid) -> Spectrum {
    Spectrum::constant(grid, 100.0)
}

/// Fluorescent illuminant F1..F12 (CIE 015:2004 Table T.6, 380..780 nm at 5 nm).
pub fn cie_f(n: usize) -> Result<Spectrum> {
    if !(1..=12).contains(&n) {
        return Err(ColorError::UnknownName {
            kind: "fluorescent illuminant",
            name: format!("F{n}"),
            known: "F1..F12".into(),
        });
    }
    Ok(data::cie_f_illuminants()
        .spectrum(&format!("F{n}"))
        .expect("table has F1..F12"))
}

/// The names [`by_name`] understands.
pub const NAMES: &str =
    "A, D50, D55, D65, D75, D<cct> (e.g. D93), E, F1..F12, BB<K> or <K>K (black body)";

/// A named illuminant: `A`, `D50`, `D55`, `D65`, `D75` (CIE tables), any other `Dnn`
/// (D series at nn*100 K), `E`, `F1`..`F12`, `BB2856`/`2856K` (black body).
pub fn by_name(name: &str) -> Result<Spectrum> {
    let n = name.trim().to_ascii_uppercase();
    let unknown = || ColorError::UnknownName {
        kind: "illuminant",
        name: name.into(),
        known: NAMES.into(),
    };
    let grid_300_830 = Grid::new(300.0, 830.0, 1.0).expect("valid grid");
    match n.as_str() {
        "A" => return Ok(cie_a(&grid_300_830)),
        "E" => return Ok(cie_e(&Grid::cie_1nm())),
        "D50" | "D55" | "D65" | "D75" => {
            return Ok(data::cie_d_illuminants()
                .spectrum(&n)
                .expect("table has it"))
        }
        _ => {}
    }
    if let Some(rest) = n.strip_prefix("FL").or_else(|| n.strip_prefix('F')) {
        return cie_f(rest.parse().map_err(|_| unknown())?);
    }
    if let Some(rest) = n.strip_prefix('D') {
        let v: f64 = rest.parse().map_err(|_| unknown())?;
        return d_series(v * 100.0);
    }
    let kelvin = n
        .strip_prefix("BB")
        .or_else(|| n.strip_suffix('K'))
        .ok_or_else(unknown)?;
    let t: f64 = kelvin.trim().parse().map_err(|_| unknown())?;
    blackbody(t, &Grid::new(300.0, 830.0, 1.0).expect("valid grid"))
}

/// MGF `cct T` (seed App. B): a black-body spectrum on 380..780 nm at 10 nm with its
/// maximum normalised to 1. The parser library rejects temperatures below 1000 K.
pub fn mgf_cct(temperature: f64) -> Result<Spectrum> {
    check_temperature(temperature, 1000.0)?;
    let grid = Grid::new(380.0, 780.0, 10.0).expect("valid grid");
    let s = Spectrum::from_fn(&grid, |w| planck_radiance(w, temperature));
    let peak = s.max_value();
    Ok(s.scaled(1.0 / peak))
}

/// Resample any illuminant for display or export on a 1 nm CIE grid.
pub fn on_cie_grid(s: &Spectrum) -> Spectrum {
    s.resample(&Grid::cie_1nm(), Extrapolation::Constant)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chromaticity::xyz_to_xy;
    use crate::observer::Observer;

    fn xy_of(s: &Spectrum) -> [f64; 2] {
        xyz_to_xy(Observer::Cie1931TwoDegree.cmfs().white_of(s).unwrap())
    }

    #[test]
    fn illuminant_a_is_100_at_560_and_at_its_cie_chromaticity() {
        let a = by_name("A").unwrap();
        assert!((a.value_at(560.0, Extrapolation::Zero) - 100.0).abs() < 1e-9);
        // CIE 015:2004 Table T.3: A = (0.44757, 0.40745).
        let xy = xy_of(&a);
        assert!(
            (xy[0] - 0.44757).abs() < 5e-5 && (xy[1] - 0.40745).abs() < 5e-5,
            "{xy:?}"
        );
        // CIE table value at 300 nm: 0.930483.
        assert!((a.value_at(300.0, Extrapolation::Zero) - 0.930483).abs() < 1e-5);
    }

    #[test]
    fn d65_and_d50_are_at_their_cie_chromaticities() {
        let xy = xy_of(&by_name("D65").unwrap());
        assert!(
            (xy[0] - 0.31272).abs() < 5e-5 && (xy[1] - 0.32903).abs() < 5e-5,
            "{xy:?}"
        );
        let xy = xy_of(&by_name("D50").unwrap());
        assert!(
            (xy[0] - 0.34567).abs() < 5e-5 && (xy[1] - 0.35851).abs() < 5e-5,
            "{xy:?}"
        );
    }

    #[test]
    fn d_series_reproduces_the_table() {
        let computed = d_series(6500.0).unwrap();
        let table = by_name("D65").unwrap();
        for &w in &[380.0, 460.0, 560.0, 700.0, 780.0] {
            let a = computed.value_at(w, Extrapolation::Zero);
            let b = table.value_at(w, Extrapolation::Zero);
            assert!((a - b).abs() < 0.01, "{w}: {a} vs {b}");
        }
        let xy = daylight_xy(6504.0).unwrap();
        assert!((xy[0] - 0.3127).abs() < 1e-4 && (xy[1] - 0.3291).abs() < 1e-4);
        assert!(daylight_xy(3000.0).is_err());
        // The top of the range works with the c2 correction applied after the check.
        assert!(d_series(25000.0).is_ok() && by_name("D250").is_ok());
        assert!(d_series(25001.0).is_err());
    }

    #[test]
    fn fluorescent_f2_chromaticity() {
        // CIE 015:2004 Table T.8: F2 = (0.37208, 0.37529).
        let xy = xy_of(&by_name("F2").unwrap());
        assert!(
            (xy[0] - 0.37208).abs() < 1e-4 && (xy[1] - 0.37529).abs() < 1e-4,
            "{xy:?}"
        );
        assert!(cie_f(13).is_err());
    }

    #[test]
    fn blackbody_2856_is_close_to_a() {
        let xy = xy_of(&by_name("2856K").unwrap());
        // A is defined with the older c2, so the CODATA black body differs slightly.
        assert!(
            (xy[0] - 0.44757).abs() < 2e-3 && (xy[1] - 0.40745).abs() < 2e-3,
            "{xy:?}"
        );
        assert!(by_name("BB-5").is_err());
        assert!(by_name("nonsense").is_err());
    }

    #[test]
    fn planck_matches_known_radiance() {
        // 5000 K at 500 nm: 2hc^2/λ^5 / (e^(hc/λkT)-1) = 1.2107e13 W/(sr m^3).
        let v = planck_radiance(500.0, 5000.0);
        assert!((v / 1.2107e4 - 1.0).abs() < 1e-3, "{v}");
    }

    #[test]
    fn mgf_cct_peaks_at_one() {
        let s = mgf_cct(3000.0).unwrap();
        assert!((s.max_value() - 1.0).abs() < 1e-12);
        assert!(mgf_cct(500.0).is_err());
    }
}
