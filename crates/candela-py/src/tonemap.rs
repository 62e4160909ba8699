//! Tone mapping and false colour of pictures held as arrays, through candela-tonemap.

use candela_image::Colorimetry;
use candela_tonemap::falsecolor::{false_colour, Quantity, ScaleOptions};
use candela_tonemap::{histogram_adjust, Display, DisplayRange, Options};
use numpy::PyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use crate::convert::{lib_err, shaped};
use crate::image::{image_from_py, meta_dict, pixels_array};

/// Histogram adjustment (seed App. F, pcond's switches) of a picture for a display of
/// `ld_max` cd/m² and range `ld_dyn`:1 in the primaries of `display` (an RGB space).
/// Returns display-linear values (1 = Ldmax) and their metadata.
#[pyfunction]
#[pyo3(signature = (
    pixels, meta, human=false, acuity=false, veil=false, contrast=false, colour=false,
    centre_weighted=false, linear=false, exposure=None, ld_max=100.0, ld_dyn=100.0,
    display="srgb"
))]
#[allow(clippy::too_many_arguments)]
pub fn tonemap<'py>(
    py: Python<'py>,
    pixels: &Bound<'py, PyAny>,
    meta: &Bound<'py, PyDict>,
    human: bool,
    acuity: bool,
    veil: bool,
    contrast: bool,
    colour: bool,
    centre_weighted: bool,
    linear: bool,
    exposure: Option<f64>,
    ld_max: f64,
    ld_dyn: f64,
    display: &str,
) -> PyResult<(Bound<'py, PyArrayDyn<f32>>, Bound<'py, PyDict>)> {
    if !(ld_max.is_finite() && ld_max > 0.0 && ld_dyn.is_finite() && ld_dyn > 1.0) {
        return Err(PyValueError::new_err(format!(
            "ld_max {ld_max}, ld_dyn {ld_dyn}: expected a positive maximum and a range above 1"
        )));
    }
    let img = image_from_py(pixels, Some(meta), true)?;
    let base = if human {
        Options::human()
    } else {
        Options::default()
    };
    let opts = Options {
        acuity: base.acuity || acuity,
        veil: base.veil || veil,
        contrast: base.contrast || contrast,
        colour: base.colour || colour,
        centre_weighted,
        linear: linear || exposure.is_some(),
        exposure,
        ..base
    };
    let space = candela_color::RgbSpace::by_name(display).map_err(lib_err)?;
    let display = Display {
        range: DisplayRange { ld_max, ld_dyn },
        colorimetry: Colorimetry::from_space(&space),
        transfer: space.transfer(),
    };
    let (out, _report) = py
        .detach(|| histogram_adjust(&img, &opts, &display))
        .map_err(lib_err)?;
    let m = meta_dict(py, &out)?;
    Ok((pixels_array(py, out)?, m))
}

/// Luminance (or, with `illuminance`, the illuminance of an irradiance picture) as the
/// perceptual false-colour scale: `(rgb, scale)`, rgb uint8 (H, W, 3) sRGB, scale a
/// dict with `ticks` [(value, position)], `unit`, `min`, `max`, `log`.
#[pyfunction]
#[pyo3(signature = (pixels, meta, illuminance=false, max=None, log=None, divisions=8, contours=false))]
#[allow(clippy::too_many_arguments)]
pub fn falsecolor<'py>(
    py: Python<'py>,
    pixels: &Bound<'py, PyAny>,
    meta: &Bound<'py, PyDict>,
    illuminance: bool,
    max: Option<f64>,
    log: Option<f64>,
    divisions: usize,
    contours: bool,
) -> PyResult<(Bound<'py, PyArrayDyn<u8>>, Bound<'py, PyDict>)> {
    let img = image_from_py(pixels, Some(meta), true)?;
    let quantity = if illuminance {
        Quantity::Illuminance
    } else {
        Quantity::Luminance
    };
    let opts = ScaleOptions {
        max,
        log_decades: log,
        divisions,
        contours,
    };
    let fc = py
        .detach(|| false_colour(&img, quantity, &opts))
        .map_err(lib_err)?;
    let d = PyDict::new(py);
    d.set_item("ticks", fc.ticks.clone())?;
    d.set_item("unit", fc.unit)?;
    d.set_item("min", fc.min)?;
    d.set_item("max", fc.max)?;
    d.set_item("log", fc.log)?;
    let rgb = shaped(py, fc.rgb, &[fc.height, fc.width], &[3])?;
    Ok((rgb, d))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tonemap, m)?)?;
    m.add_function(wrap_pyfunction!(falsecolor, m)?)?;
    Ok(())
}
