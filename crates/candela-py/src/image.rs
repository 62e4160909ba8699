//! Images: files to float32 numpy arrays with their metadata and back, luminance in
//! cd/m², colour conversion; all through candela-image.

use std::path::PathBuf;

use candela_image::io::{self, Format, WriteSpec};
use candela_image::{Adaptation, Channels, Colorimetry, Image};
use numpy::{PyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use crate::convert::{array, check_finite_f32, image_err, lib_err, shaped};

/// Metadata of an image as a dict (the keys of `candela.Image`'s attributes).
pub fn meta_dict<'py>(py: Python<'py>, img: &Image) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match img.colorimetry {
        Colorimetry::Rgb { primaries, white } => {
            let p: Vec<(f64, f64)> = primaries.iter().map(|p| (p[0], p[1])).collect();
            d.set_item("primaries", p)?;
            d.set_item("white", (white[0], white[1]))?;
        }
        Colorimetry::Xyz => {
            d.set_item("primaries", py.None())?;
            d.set_item("white", py.None())?;
        }
    }
    d.set_item("photometric_scale", img.photometric_scale)?;
    d.set_item("exposure", img.exposure)?;
    d.set_item("view", img.view.clone())?;
    d.set_item("pixel_aspect", img.pixel_aspect)?;
    d.set_item("header", img.header.clone())?;
    Ok(d)
}

/// The pixels of an image as a float32 array `(H, W, C)` (C = 1, 3 or 4), without a
/// copy.
pub fn pixels_array<'py>(py: Python<'py>, img: Image) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (w, h, c) = (
        img.width() as usize,
        img.height() as usize,
        img.channels().count(),
    );
    shaped(py, img.into_data(), &[h, w], &[c])
}

fn get<'py, T: FromPyObjectOwned<'py>>(
    meta: &Bound<'py, PyDict>,
    key: &str,
    default: T,
) -> PyResult<T> {
    match meta.get_item(key)? {
        Some(v) if !v.is_none() => v
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("image metadata {key:?}: wrong type"))),
        _ => Ok(default),
    }
}

/// The colorimetry in metadata: `primaries` (three (x, y) pairs) and `white`, or
/// `primaries` None for CIE XYZ; without the key, Radiance's standard primaries.
pub fn colorimetry_of(meta: &Bound<'_, PyDict>) -> PyResult<Colorimetry> {
    if !meta.contains("primaries")? {
        return Ok(Colorimetry::radiance());
    }
    let primaries: Option<Vec<(f64, f64)>> = get(meta, "primaries", None)?;
    let Some(p) = primaries else {
        return Ok(Colorimetry::Xyz);
    };
    if p.len() != 3 {
        return Err(PyValueError::new_err(format!(
            "image metadata 'primaries': expected three (x, y) pairs, got {}",
            p.len()
        )));
    }
    let white: Option<(f64, f64)> = get(meta, "white", None)?;
    let Some(w) = white else {
        return Err(PyValueError::new_err(
            "image metadata: 'primaries' without 'white'",
        ));
    };
    let c = Colorimetry::Rgb {
        primaries: [[p[0].0, p[0].1], [p[1].0, p[1].1], [p[2].0, p[2].1]],
        white: [w.0, w.1],
    };
    c.to_xyz_matrix().map_err(image_err)?;
    Ok(c)
}

/// An image from a float32 array `(H, W)`, `(H, W, 1)`, `(H, W, 3)` or `(H, W, 4)` and
/// metadata (missing keys take Radiance's defaults). `finite`: refuse NaN and
/// infinities.
pub fn image_from_py(
    pixels: &Bound<'_, PyAny>,
    meta: Option<&Bound<'_, PyDict>>,
    finite: bool,
) -> PyResult<Image> {
    let a = array::<f32>(pixels, "pixels", "float32")?;
    let shape = a.shape().to_vec();
    let (h, w, channels) = match shape[..] {
        [h, w] | [h, w, 1] => (h, w, Channels::Y),
        [h, w, 3] => (h, w, Channels::Rgb),
        [h, w, 4] => (h, w, Channels::Rgba),
        _ => {
            return Err(PyValueError::new_err(format!(
                "pixels: expected shape (H, W), (H, W, 1), (H, W, 3) or (H, W, 4), got {shape:?}"
            )))
        }
    };
    let values = a.as_slice().expect("checked contiguous");
    if finite {
        check_finite_f32(values, &shape, "pixels")?;
    }
    let (w32, h32) = (
        u32::try_from(w).map_err(|_| PyValueError::new_err("pixels: too wide"))?,
        u32::try_from(h).map_err(|_| PyValueError::new_err("pixels: too high"))?,
    );
    let mut img = Image::from_data(w32, h32, channels, values.to_vec()).map_err(image_err)?;
    if let Some(m) = meta {
        img.colorimetry = colorimetry_of(m)?;
        img.photometric_scale = get(m, "photometric_scale", img.photometric_scale)?;
        img.exposure = get(m, "exposure", img.exposure)?;
        img.view = get(m, "view", None)?;
        img.pixel_aspect = get(m, "pixel_aspect", img.pixel_aspect)?;
        img.header = get(m, "header", Vec::new())?;
        for (what, v) in [
            ("photometric_scale", img.photometric_scale),
            ("exposure", img.exposure),
            ("pixel_aspect", img.pixel_aspect),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PyValueError::new_err(format!(
                    "image metadata {what:?} is {v}: expected a positive number"
                )));
            }
        }
    }
    Ok(img)
}

/// Reads an image file: `(pixels, metadata)`, pixels float32 `(H, W, C)` top row
/// first, metadata with the file's format, encoding and where its colorimetry came
/// from.
#[pyfunction]
pub fn read_image<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, PyArrayDyn<f32>>, Bound<'py, PyDict>)> {
    let decoded = py.detach(|| io::read(&path)).map_err(image_err)?;
    let meta = meta_dict(py, &decoded.image)?;
    meta.set_item("format", decoded.format.name())?;
    meta.set_item("encoding", decoded.encoding)?;
    meta.set_item("colorimetry_source", decoded.colorimetry_source)?;
    Ok((pixels_array(py, decoded.image)?, meta))
}

/// Decodes file contents held in memory (any format [`read_image`] reads).
#[pyfunction]
pub fn decode_image<'py>(
    py: Python<'py>,
    data: &[u8],
) -> PyResult<(Bound<'py, PyArrayDyn<f32>>, Bound<'py, PyDict>)> {
    let decoded = py.detach(|| io::decode(data)).map_err(image_err)?;
    let meta = meta_dict(py, &decoded.image)?;
    meta.set_item("format", decoded.format.name())?;
    meta.set_item("encoding", decoded.encoding)?;
    meta.set_item("colorimetry_source", decoded.colorimetry_source)?;
    Ok((pixels_array(py, decoded.image)?, meta))
}

/// Does the encoding `spec` names keep NaN and infinities (float TIFF, OpenEXR, PFM)?
fn keeps_non_finite(spec: &WriteSpec) -> bool {
    let comp = spec
        .compression
        .as_deref()
        .unwrap_or("")
        .to_ascii_lowercase();
    match spec.format {
        Format::OpenExr | Format::Pfm => true,
        Format::Tiff => comp.starts_with("float") || comp.starts_with("half"),
        _ => false,
    }
}

/// Writes pixels and metadata to `path` (format from the extension unless `format`
/// names one), atomically.
#[pyfunction]
#[pyo3(signature = (path, pixels, meta, format=None, compression=None, auto_exposure=false, quality=None))]
#[allow(clippy::too_many_arguments)]
pub fn write_image(
    py: Python<'_>,
    path: PathBuf,
    pixels: &Bound<'_, PyAny>,
    meta: &Bound<'_, PyDict>,
    format: Option<&str>,
    compression: Option<&str>,
    auto_exposure: bool,
    quality: Option<u8>,
) -> PyResult<()> {
    let mut spec = WriteSpec::for_path(&path, format, compression).map_err(image_err)?;
    spec.auto_exposure = auto_exposure;
    if let Some(q) = quality {
        if !(1..=100).contains(&q) {
            return Err(PyValueError::new_err(format!(
                "quality {q}: expected 1 to 100"
            )));
        }
        spec.quality = Some(q);
    }
    let img = image_from_py(pixels, Some(meta), !keeps_non_finite(&spec))?;
    py.detach(|| io::write(&path, &img, &spec))
        .map_err(image_err)
}

/// Luminance in cd/m² per pixel, `(H, W)` float64: Y of the colour channels times the
/// photometric scale over the exposure.
#[pyfunction]
pub fn luminance<'py>(
    py: Python<'py>,
    pixels: &Bound<'py, PyAny>,
    meta: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let img = image_from_py(pixels, Some(meta), false)?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let values = py
        .detach(|| {
            let k = img.cd_per_unit();
            img.luminance_values()
                .map(|v| v.into_iter().map(|y| y * k).collect::<Vec<f64>>())
        })
        .map_err(image_err)?;
    shaped(py, values, &[h, w], &[])
}

/// Converts the colour channels to `target` (an RGB space name or `xyz`), adapting the
/// white with `cat` (`absolute`: no adaptation).
#[pyfunction]
#[pyo3(signature = (pixels, meta, target, cat="bradford"))]
pub fn convert_colorimetry<'py>(
    py: Python<'py>,
    pixels: &Bound<'py, PyAny>,
    meta: &Bound<'py, PyDict>,
    target: &str,
    cat: &str,
) -> PyResult<(Bound<'py, PyArrayDyn<f32>>, Bound<'py, PyDict>)> {
    let mut img = image_from_py(pixels, Some(meta), false)?;
    let target = if target.eq_ignore_ascii_case("xyz") {
        Colorimetry::Xyz
    } else {
        Colorimetry::from_space(&candela_color::RgbSpace::by_name(target).map_err(lib_err)?)
    };
    let adaptation = if cat.eq_ignore_ascii_case("absolute") {
        Adaptation::Absolute
    } else {
        Adaptation::Chromatic(candela_color::Cat::from_name(cat).map_err(lib_err)?)
    };
    py.detach(|| img.convert_colorimetry_with(target, adaptation))
        .map_err(image_err)?;
    let meta_out = meta.copy()?;
    let m = meta_dict(py, &img)?;
    meta_out.update(m.as_mapping())?;
    Ok((pixels_array(py, img)?, meta_out))
}

/// The primaries ((x, y) of R, G, B) and white (x, y) of a named RGB space (srgb,
/// radiance, rec2020, acescg, sharp, ...).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn space_chromaticities(name: &str) -> PyResult<(Vec<(f64, f64)>, (f64, f64))> {
    let s = candela_color::RgbSpace::by_name(name).map_err(lib_err)?;
    let p = s.primaries().iter().map(|p| (p[0], p[1])).collect();
    let w = s.white();
    Ok((p, (w[0], w[1])))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(space_chromaticities, m)?)?;
    m.add_function(wrap_pyfunction!(read_image, m)?)?;
    m.add_function(wrap_pyfunction!(decode_image, m)?)?;
    m.add_function(wrap_pyfunction!(write_image, m)?)?;
    m.add_function(wrap_pyfunction!(luminance, m)?)?;
    m.add_function(wrap_pyfunction!(convert_colorimetry, m)?)?;
    Ok(())
}
