//! candela-color over numpy arrays: each function takes `(..., k)` float64 arrays,
//! calls the library function of the same name on every row (in parallel, without the
//! GIL) and returns `(..., j)` arrays.

use candela_color::{
    cct, chromaticity as ch, delta_e as de, illuminant, photometry, Cat, DeltaE, Mat3, Observer,
    Prefilter, RgbSpace, Spectrum, Transfer,
};
use numpy::{PyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::convert::{any_shape, fixed, lib_err, rows, shaped, Rows};

type Out<'py> = PyResult<Bound<'py, PyArrayDyn<f64>>>;

/// Rows of `K` values mapped to rows of `J` values by `f`, in parallel without the GIL.
fn map_rows<'py, const K: usize, const J: usize>(
    py: Python<'py>,
    input: &Bound<'py, PyAny>,
    what: &str,
    f: impl Fn([f64; K]) -> [f64; J] + Sync + Send,
) -> Out<'py> {
    let r = rows(input, K, what)?;
    let v = r.values();
    let out: Vec<f64> = py.detach(|| {
        let mut out = vec![0.0; v.len() / K * J];
        out.par_chunks_mut(J * 1024)
            .zip(v.par_chunks(K * 1024))
            .for_each(|(o, i)| {
                for (oo, ii) in o.chunks_exact_mut(J).zip(i.chunks_exact(K)) {
                    oo.copy_from_slice(&f(ii.try_into().expect("K values")));
                }
            });
        out
    });
    shaped(py, out, &r.lead, if J == 1 { &[] } else { &[J] })
}

/// As [`map_rows`] for a fallible `f`: the first failing row's index and the
/// library's message become a `CandelaError`.
fn try_map_rows<'py, const K: usize, const J: usize>(
    py: Python<'py>,
    input: &Bound<'py, PyAny>,
    what: &str,
    f: impl Fn([f64; K]) -> candela_color::Result<[f64; J]> + Sync + Send,
) -> Out<'py> {
    let r = rows(input, K, what)?;
    let v = r.values();
    let result: Result<Vec<f64>, (usize, candela_color::ColorError)> = py.detach(|| {
        let per_row: Vec<Result<[f64; J], _>> = v
            .par_chunks_exact(K)
            .map(|c| f(c.try_into().expect("K values")))
            .collect();
        let mut out = Vec::with_capacity(per_row.len() * J);
        for (i, r) in per_row.into_iter().enumerate() {
            out.extend_from_slice(&r.map_err(|e| (i, e))?);
        }
        Ok(out)
    });
    let out =
        result.map_err(|(i, e)| lib_err(std::io::Error::other(format!("{what} row {i}: {e}"))))?;
    shaped(py, out, &r.lead, if J == 1 { &[] } else { &[J] })
}

macro_rules! simple {
    ($(#[$doc:meta])* $name:ident, $k:literal -> $j:literal, $f:expr) => {
        $(#[$doc])*
        #[pyfunction]
        pub fn $name<'py>(py: Python<'py>, values: &Bound<'py, PyAny>) -> Out<'py> {
            map_rows::<$k, $j>(py, values, stringify!($name), $f)
        }
    };
}

simple!(
    /// CIE XYZ (..., 3) to chromaticity xy (..., 2).
    xyz_to_xy, 3 -> 2, ch::xyz_to_xy);
simple!(
    /// CIE XYZ to xyY.
    xyz_to_xyy, 3 -> 3, ch::xyz_to_xyy);
simple!(
    /// xyY to CIE XYZ.
    xyy_to_xyz, 3 -> 3, ch::xyy_to_xyz);
simple!(
    /// Chromaticity xy to XYZ with Y = 1.
    xy_to_xyz, 2 -> 3, ch::xy_to_xyz);
simple!(
    /// CIE XYZ to CIE 1976 u'v'.
    xyz_to_uv_prime, 3 -> 2, ch::xyz_to_uv_prime);
simple!(
    /// xy to CIE 1976 u'v'.
    xy_to_uv_prime, 2 -> 2, ch::xy_to_uv_prime);
simple!(
    /// CIE 1976 u'v' to xy.
    uv_prime_to_xy, 2 -> 2, ch::uv_prime_to_xy);
simple!(
    /// xy to CIE 1960 uv.
    xy_to_uv1960, 2 -> 2, ch::xy_to_uv1960);
simple!(
    /// CIE 1960 uv to xy.
    uv1960_to_xy, 2 -> 2, ch::uv1960_to_xy);
simple!(
    /// L*a*b* (or L*u*v*) to LCh (hue in degrees).
    to_lch, 3 -> 3, ch::to_lch);

/// CIE XYZ to L*a*b* relative to `white` (XYZ).
#[pyfunction]
pub fn xyz_to_lab<'py>(
    py: Python<'py>,
    xyz: &Bound<'py, PyAny>,
    white: &Bound<'py, PyAny>,
) -> Out<'py> {
    let w = fixed::<3>(white, "white")?;
    map_rows::<3, 3>(py, xyz, "xyz", move |v| ch::xyz_to_lab(v, w))
}

/// L*a*b* to CIE XYZ relative to `white`.
#[pyfunction]
pub fn lab_to_xyz<'py>(
    py: Python<'py>,
    lab: &Bound<'py, PyAny>,
    white: &Bound<'py, PyAny>,
) -> Out<'py> {
    let w = fixed::<3>(white, "white")?;
    map_rows::<3, 3>(py, lab, "lab", move |v| ch::lab_to_xyz(v, w))
}

/// CIE XYZ to L*u*v* relative to `white`.
#[pyfunction]
pub fn xyz_to_luv<'py>(
    py: Python<'py>,
    xyz: &Bound<'py, PyAny>,
    white: &Bound<'py, PyAny>,
) -> Out<'py> {
    let w = fixed::<3>(white, "white")?;
    map_rows::<3, 3>(py, xyz, "xyz", move |v| ch::xyz_to_luv(v, w))
}

/// L*u*v* to CIE XYZ relative to `white`.
#[pyfunction]
pub fn luv_to_xyz<'py>(
    py: Python<'py>,
    luv: &Bound<'py, PyAny>,
    white: &Bound<'py, PyAny>,
) -> Out<'py> {
    let w = fixed::<3>(white, "white")?;
    map_rows::<3, 3>(py, luv, "luv", move |v| ch::luv_to_xyz(v, w))
}

/// Correlated colour temperature (K) and Duv of chromaticities xy (..., 2) ->
/// (..., 2), Robertson's method.
#[pyfunction]
pub fn cct_robertson<'py>(py: Python<'py>, xy: &Bound<'py, PyAny>) -> Out<'py> {
    try_map_rows::<2, 2>(py, xy, "xy", |v| cct::cct_robertson(v).map(|(t, d)| [t, d]))
}

/// Chromaticity xy (..., 2) of the Planckian radiator at temperatures (...) in K.
#[pyfunction]
pub fn planckian_xy<'py>(py: Python<'py>, temperature: &Bound<'py, PyAny>) -> Out<'py> {
    let r = any_shape(temperature, "temperature")?;
    let v = r.values();
    let res: Result<Vec<[f64; 2]>, _> =
        py.detach(|| v.par_iter().map(|&t| cct::planckian_xy(t)).collect());
    let xy = res.map_err(lib_err)?;
    shaped(py, xy.concat(), &r.lead, &[2])
}

/// `f` over pairs of rows of two L*a*b* arrays of equal shape (..., 3) -> (...).
fn pairwise<'py>(
    py: Python<'py>,
    lab1: &Bound<'py, PyAny>,
    lab2: &Bound<'py, PyAny>,
    f: impl Fn([f64; 3], [f64; 3]) -> f64 + Sync + Send,
) -> Out<'py> {
    let a = rows(lab1, 3, "lab1")?;
    let b = rows(lab2, 3, "lab2")?;
    if a.array.shape() != b.array.shape() {
        return Err(PyValueError::new_err(format!(
            "lab1 has shape {:?}, lab2 {:?}: expected the same",
            a.array.shape(),
            b.array.shape()
        )));
    }
    let (va, vb) = (a.values(), b.values());
    let out: Vec<f64> = py.detach(|| {
        va.par_chunks_exact(3)
            .zip(vb.par_chunks_exact(3))
            .map(|(p, q)| f([p[0], p[1], p[2]], [q[0], q[1], q[2]]))
            .collect()
    });
    shaped(py, out, &a.lead, &[])
}

/// Colour difference between L*a*b* arrays of equal shape (..., 3) -> (...):
/// `formula` 76, 94, 94-textiles or 2000 (CIE 1994 uses `lab1` as the reference).
#[pyfunction]
#[pyo3(signature = (lab1, lab2, formula="2000"))]
pub fn delta_e<'py>(
    py: Python<'py>,
    lab1: &Bound<'py, PyAny>,
    lab2: &Bound<'py, PyAny>,
    formula: &str,
) -> Out<'py> {
    let f = DeltaE::from_name(formula).map_err(lib_err)?;
    pairwise(py, lab1, lab2, move |p, q| f.between(p, q))
}

/// CIEDE2000 colour difference ((..., 3), (..., 3)) -> (...).
#[pyfunction]
pub fn ciede2000<'py>(
    py: Python<'py>,
    lab1: &Bound<'py, PyAny>,
    lab2: &Bound<'py, PyAny>,
) -> Out<'py> {
    pairwise(py, lab1, lab2, de::ciede2000)
}

/// ΔE*ab 1976 ((..., 3), (..., 3)) -> (...).
#[pyfunction]
pub fn cie76<'py>(py: Python<'py>, lab1: &Bound<'py, PyAny>, lab2: &Bound<'py, PyAny>) -> Out<'py> {
    pairwise(py, lab1, lab2, de::cie76)
}

fn cat_named(name: &str) -> PyResult<Cat> {
    Cat::from_name(name).map_err(lib_err)
}

/// The 3x3 von Kries matrix of `cat` taking XYZ seen under white `source_white` to
/// `target_white` (XYZ).
#[pyfunction]
pub fn adaptation_matrix<'py>(
    py: Python<'py>,
    cat: &str,
    source_white: &Bound<'py, PyAny>,
    target_white: &Bound<'py, PyAny>,
) -> Out<'py> {
    let m = cat_named(cat)?
        .adaptation_matrix(
            fixed::<3>(source_white, "source_white")?,
            fixed::<3>(target_white, "target_white")?,
        )
        .map_err(lib_err)?;
    matrix_array(py, &m)
}

/// Chromatic adaptation of XYZ (..., 3) from `source_white` to `target_white` with
/// transform `cat` (bradford, cat02, cat16, sharp, vonkries, xyz).
#[pyfunction]
#[pyo3(signature = (xyz, source_white, target_white, cat="bradford"))]
pub fn adapt<'py>(
    py: Python<'py>,
    xyz: &Bound<'py, PyAny>,
    source_white: &Bound<'py, PyAny>,
    target_white: &Bound<'py, PyAny>,
    cat: &str,
) -> Out<'py> {
    let m = cat_named(cat)?
        .adaptation_matrix(
            fixed::<3>(source_white, "source_white")?,
            fixed::<3>(target_white, "target_white")?,
        )
        .map_err(lib_err)?;
    map_rows::<3, 3>(py, xyz, "xyz", move |v| m.apply(v))
}

fn matrix_array<'py>(py: Python<'py>, m: &Mat3) -> Out<'py> {
    shaped(py, m.0.concat(), &[3], &[3])
}

fn space_named(name: &str) -> PyResult<RgbSpace> {
    RgbSpace::by_name(name).map_err(lib_err)
}

/// The 3x3 matrix from linear RGB of `space` to CIE XYZ.
#[pyfunction]
pub fn rgb_to_xyz_matrix<'py>(py: Python<'py>, space: &str) -> Out<'py> {
    matrix_array(py, &space_named(space)?.to_xyz_matrix())
}

/// Linear RGB of `space` (..., 3) to CIE XYZ.
#[pyfunction]
pub fn rgb_to_xyz<'py>(py: Python<'py>, rgb: &Bound<'py, PyAny>, space: &str) -> Out<'py> {
    let s = space_named(space)?;
    map_rows::<3, 3>(py, rgb, "rgb", move |v| s.to_xyz(v))
}

/// CIE XYZ (..., 3) to linear RGB of `space`.
#[pyfunction]
pub fn xyz_to_rgb<'py>(py: Python<'py>, xyz: &Bound<'py, PyAny>, space: &str) -> Out<'py> {
    let s = space_named(space)?;
    map_rows::<3, 3>(py, xyz, "xyz", move |v| s.from_xyz(v))
}

/// Linear RGB (..., 3) of `source` to linear RGB of `target`, the whites adapted with
/// `cat` (None: colorimetric, no adaptation).
#[pyfunction]
#[pyo3(signature = (rgb, source, target, cat=None))]
pub fn rgb_to_rgb<'py>(
    py: Python<'py>,
    rgb: &Bound<'py, PyAny>,
    source: &str,
    target: &str,
    cat: Option<&str>,
) -> Out<'py> {
    let cat = cat.map(cat_named).transpose()?;
    let m = space_named(source)?
        .conversion_to(&space_named(target)?, cat)
        .map_err(lib_err)?;
    map_rows::<3, 3>(py, rgb, "rgb", move |v| m.apply(v))
}

fn transfer_named(name: &str) -> PyResult<Transfer> {
    Transfer::from_name(name).map_err(lib_err)
}

/// Encodes linear values (any shape) with a transfer function (srgb, gamma2.2, pq,
/// hlg, linear, ...).
#[pyfunction]
pub fn transfer_encode<'py>(
    py: Python<'py>,
    values: &Bound<'py, PyAny>,
    transfer: &str,
) -> Out<'py> {
    let t = transfer_named(transfer)?;
    let r = any_shape(values, "values")?;
    let v = r.values();
    let out: Vec<f64> = py.detach(|| v.par_iter().map(|&x| t.encode(x)).collect());
    shaped(py, out, &r.lead, &[])
}

/// Decodes transfer-encoded values (any shape) to linear.
#[pyfunction]
pub fn transfer_decode<'py>(
    py: Python<'py>,
    values: &Bound<'py, PyAny>,
    transfer: &str,
) -> Out<'py> {
    let t = transfer_named(transfer)?;
    let r = any_shape(values, "values")?;
    let v = r.values();
    let out: Vec<f64> = py.detach(|| v.par_iter().map(|&x| t.decode(x)).collect());
    shaped(py, out, &r.lead, &[])
}

/// Wavelengths (M,) as a checked, increasing grid.
fn wavelengths(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let r = any_shape(obj, "wavelengths")?;
    if r.lead.len() != 1 {
        return Err(PyValueError::new_err(format!(
            "wavelengths: expected shape (M,), got {:?}",
            r.lead
        )));
    }
    let w = r.values().to_vec();
    Spectrum::new(w.clone(), vec![0.0; w.len()]).map_err(lib_err)?;
    Ok(w)
}

/// Spectra `(..., M)` on `wavelengths` `(M,)`, checked against the grid.
fn spectra<'py>(obj: &Bound<'py, PyAny>, m: usize) -> PyResult<Rows<'py>> {
    rows(obj, m, "values")
}

/// An illuminant given as a name (A, D65, F2, 2856K, ...) or a `(wavelengths, values)`
/// pair.
fn illuminant_of(obj: &Bound<'_, PyAny>) -> PyResult<Spectrum> {
    if let Ok(name) = obj.extract::<String>() {
        return illuminant::by_name(&name).map_err(lib_err);
    }
    let (w, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = obj.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "illuminant: expected a name or a (wavelengths, values) pair of arrays",
        )
    })?;
    let w = wavelengths(&w)?;
    let v = spectra(&v, w.len())?;
    if !v.lead.is_empty() {
        return Err(PyValueError::new_err(
            "illuminant values: expected one spectrum of shape (M,)",
        ));
    }
    Spectrum::new(w, v.values().to_vec()).map_err(lib_err)
}

/// The dominant illuminant of a prefilter: given, or D65.
fn dominant(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Spectrum> {
    match obj {
        Some(o) => illuminant_of(o),
        None => illuminant::by_name("D65").map_err(lib_err),
    }
}

fn observer_named(name: &str) -> PyResult<Observer> {
    Observer::from_name(name).map_err(lib_err)
}

/// CIE XYZ of spectra `values` (..., M) sampled at `wavelengths` (M,).
///
/// With an `illuminant` the spectra are reflectances (or transmittances): XYZ under it
/// with the perfect reflector at Y = 1, every spectrum and the illuminant resampled
/// linearly onto the observer's 1 nm grid, constant past their ends (CIE 015). Without
/// one they are emission spectra: the unnormalised Σ S x̄ Δλ on the 1 nm grid, zero
/// outside their range (683 Y is then cd/m² for W/(sr m² nm)).
#[pyfunction]
#[pyo3(signature = (values, wavelengths, illuminant=None, observer="2"))]
pub fn spectra_to_xyz<'py>(
    py: Python<'py>,
    values: &Bound<'py, PyAny>,
    wavelengths: &Bound<'py, PyAny>,
    illuminant: Option<&Bound<'py, PyAny>>,
    observer: &str,
) -> Out<'py> {
    let w = self::wavelengths(wavelengths)?;
    let obs = observer_named(observer)?;
    let s = spectra(values, w.len())?;
    let v = s.values();
    let xyz: Vec<[f64; 3]> = match illuminant {
        Some(ill) => {
            let ill = illuminant_of(ill)?;
            let weights = obs.cmfs().weights_for_samples(&ill, &w).map_err(lib_err)?;
            py.detach(|| weights.apply_many(v))
        }
        None => {
            let cmfs = obs.cmfs();
            let res: candela_color::Result<Vec<[f64; 3]>> = py.detach(|| {
                v.par_chunks_exact(w.len())
                    .map(|row| cmfs.xyz_of(&Spectrum::new(w.clone(), row.to_vec())?))
                    .collect()
            });
            res.map_err(lib_err)?
        }
    };
    shaped(py, xyz.concat(), &s.lead, &[3])
}

/// Photopic luminous quantity (683 ∫ S V dλ) of spectra (..., M) at `wavelengths`:
/// lumens from W/nm, cd/m² from W/(sr m² nm), lux from W/(m² nm).
#[pyfunction]
pub fn luminous<'py>(
    py: Python<'py>,
    values: &Bound<'py, PyAny>,
    wavelengths: &Bound<'py, PyAny>,
) -> Out<'py> {
    let w = self::wavelengths(wavelengths)?;
    let s = spectra(values, w.len())?;
    let v = s.values();
    let res: candela_color::Result<Vec<f64>> = py.detach(|| {
        v.par_chunks_exact(w.len())
            .map(|row| {
                Ok(photometry::luminous(&Spectrum::new(
                    w.clone(),
                    row.to_vec(),
                )?))
            })
            .collect()
    });
    shaped(py, res.map_err(lib_err)?, &s.lead, &[])
}

/// Prefiltered, white-balanced rendering RGB (seed App. C) of reflectances (..., M) at
/// `wavelengths` for rendering in `space` under the dominant `illuminant` (a name or
/// `(wavelengths, values)`; default D65).
#[pyfunction]
#[pyo3(signature = (values, wavelengths, space="sharp", illuminant=None, observer="2"))]
pub fn prefilter_reflectances<'py>(
    py: Python<'py>,
    values: &Bound<'py, PyAny>,
    wavelengths: &Bound<'py, PyAny>,
    space: &str,
    illuminant: Option<&Bound<'py, PyAny>>,
    observer: &str,
) -> Out<'py> {
    let w = self::wavelengths(wavelengths)?;
    let p = Prefilter::new(
        space_named(space)?,
        &dominant(illuminant)?,
        observer_named(observer)?,
    )
    .map_err(lib_err)?;
    let s = spectra(values, w.len())?;
    let v = s.values();
    let res: candela_color::Result<Vec<[f64; 3]>> = py.detach(|| {
        v.par_chunks_exact(w.len())
            .map(|row| p.reflectance_rgb(&Spectrum::new(w.clone(), row.to_vec())?))
            .collect()
    });
    shaped(py, res.map_err(lib_err)?.concat(), &s.lead, &[3])
}

/// Prefiltered rendering RGB of emission spectra (..., M) in units where the dominant
/// `illuminant` is (1, 1, 1).
#[pyfunction]
#[pyo3(signature = (values, wavelengths, space="sharp", illuminant=None, observer="2"))]
pub fn prefilter_sources<'py>(
    py: Python<'py>,
    values: &Bound<'py, PyAny>,
    wavelengths: &Bound<'py, PyAny>,
    space: &str,
    illuminant: Option<&Bound<'py, PyAny>>,
    observer: &str,
) -> Out<'py> {
    let w = self::wavelengths(wavelengths)?;
    let p = Prefilter::new(
        space_named(space)?,
        &dominant(illuminant)?,
        observer_named(observer)?,
    )
    .map_err(lib_err)?;
    let s = spectra(values, w.len())?;
    let v = s.values();
    let res: candela_color::Result<Vec<[f64; 3]>> = py.detach(|| {
        v.par_chunks_exact(w.len())
            .map(|row| p.source_rgb(&Spectrum::new(w.clone(), row.to_vec())?))
            .collect()
    });
    shaped(py, res.map_err(lib_err)?.concat(), &s.lead, &[3])
}

/// A named illuminant's spectrum: `(wavelengths, values)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn illuminant_spectrum<'py>(
    py: Python<'py>,
    name: &str,
) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>)> {
    let s = illuminant::by_name(name).map_err(lib_err)?;
    let n = s.len();
    Ok((
        shaped(py, s.wavelengths().to_vec(), &[n], &[])?,
        shaped(py, s.values().to_vec(), &[n], &[])?,
    ))
}

/// Planck's spectral radiance of a black body at `temperature` K on `wavelengths` nm,
/// W/(sr m² nm).
#[pyfunction]
pub fn planck_radiance<'py>(
    py: Python<'py>,
    wavelengths: &Bound<'py, PyAny>,
    temperature: f64,
) -> Out<'py> {
    if !(temperature.is_finite() && temperature > 0.0) {
        return Err(PyValueError::new_err(format!(
            "temperature {temperature}: expected a positive number of kelvin"
        )));
    }
    let r = any_shape(wavelengths, "wavelengths")?;
    let out: Vec<f64> = r
        .values()
        .iter()
        .map(|&w| illuminant::planck_radiance(w, temperature))
        .collect();
    shaped(py, out, &r.lead, &[])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    macro_rules! add {
        ($($f:ident),*) => { $( m.add_function(wrap_pyfunction!($f, m)?)?; )* };
    }
    add!(
        xyz_to_xy,
        xyz_to_xyy,
        xyy_to_xyz,
        xy_to_xyz,
        xyz_to_uv_prime,
        xy_to_uv_prime,
        uv_prime_to_xy,
        xy_to_uv1960,
        uv1960_to_xy,
        to_lch,
        xyz_to_lab,
        lab_to_xyz,
        xyz_to_luv,
        luv_to_xyz,
        cct_robertson,
        planckian_xy,
        delta_e,
        ciede2000,
        cie76,
        adaptation_matrix,
        adapt,
        rgb_to_xyz_matrix,
        rgb_to_xyz,
        xyz_to_rgb,
        rgb_to_rgb,
        transfer_encode,
        transfer_decode,
        spectra_to_xyz,
        luminous,
        prefilter_reflectances,
        prefilter_sources,
        illuminant_spectrum,
        planck_radiance
    );
    Ok(())
}
