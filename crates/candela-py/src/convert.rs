//! Conversions between numpy arrays and the library's slices, with the checks that
//! turn bad input into Python exceptions instead of crashes: dtype, shape, memory
//! layout, finite values.

use numpy::{
    Element, IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::CandelaError;

/// A library error as a `candela.CandelaError` with the library's message (and its
/// causes, as the CLI prints them).
pub fn lib_err(e: impl std::error::Error) -> PyErr {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let s = c.to_string();
        if !text.contains(&s) {
            text.push_str(": ");
            text.push_str(&s);
        }
        cause = c.source();
    }
    CandelaError::new_err(text)
}

/// An image-library error: a missing file becomes `FileNotFoundError`, other I/O
/// failures `OSError`, the rest `CandelaError`; all with the library's message.
pub fn image_err(e: candela_image::ImageError) -> PyErr {
    use candela_image::ErrorKind;
    let text = e.to_string();
    if e.kind == ErrorKind::Io {
        let lower = text.to_ascii_lowercase();
        if lower.contains("no such file") || lower.contains("not found") {
            return PyFileNotFoundError::new_err(text);
        }
        return PyOSError::new_err(text);
    }
    CandelaError::new_err(text)
}

/// A read-only view of a C-contiguous numpy array of `T`, checked: `what` names the
/// argument in messages.
pub fn array<'py, T: Element>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    dtype_name: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    // Lists, tuples and numbers become arrays of the wanted dtype; arrays must already
    // have it (no silent conversion of an array the caller built).
    let converted;
    let obj = if obj.cast::<PyUntypedArray>().is_ok() {
        obj
    } else {
        let np = obj.py().import("numpy")?;
        converted = np.call_method1("asarray", (obj, dtype_name)).map_err(|e| {
            PyTypeError::new_err(format!(
                "{what}: expected an array of {dtype_name}, got {} ({e})",
                obj.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?;
        &converted
    };
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected a numpy array of {dtype_name}, got {}",
            obj.get_type().name()?
        )));
    };
    let Ok(typed) = untyped.cast::<PyArrayDyn<T>>() else {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected dtype {dtype_name}, got {} (convert with .astype(np.{dtype_name}))",
            untyped.dtype()
        )));
    };
    if !typed.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "{what}: the array is not C-contiguous (copy it with np.ascontiguousarray first)"
        )));
    }
    // Arrays rebuilt from a byte buffer (unpickled, received over a network) may be
    // unaligned: those are copied into fresh, aligned memory.
    let typed = if typed.is_aligned() {
        typed.clone()
    } else {
        let np = typed.py().import("numpy")?;
        np.call_method1("array", (typed,))?
            .cast_into::<PyArrayDyn<T>>()
            .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?
    };
    let ro = typed
        .try_into_readonly()
        .map_err(|e| PyValueError::new_err(format!("{what}: cannot borrow the array: {e}")))?;
    if ro.as_slice().is_err() {
        return Err(PyValueError::new_err(format!(
            "{what}: the array's memory cannot be read as one block"
        )));
    }
    Ok(ro)
}

/// The index (as `[i, j, ...]`) of the first non-finite value of `values` in an array of
/// `shape`, with the value, for messages.
fn describe_index(shape: &[usize], mut k: usize) -> String {
    let mut idx = vec![0usize; shape.len()];
    for d in (0..shape.len()).rev() {
        let n = shape[d].max(1);
        idx[d] = k % n;
        k /= n;
    }
    format!(
        "[{}]",
        idx.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// Refuses NaN and infinities.
pub fn check_finite_f64(values: &[f64], shape: &[usize], what: &str) -> PyResult<()> {
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}{} is {}: values must be finite",
            describe_index(shape, k),
            values[k]
        )));
    }
    Ok(())
}

/// Refuses NaN and infinities.
pub fn check_finite_f32(values: &[f32], shape: &[usize], what: &str) -> PyResult<()> {
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}{} is {}: values must be finite",
            describe_index(shape, k),
            values[k]
        )));
    }
    Ok(())
}

/// A float64 array whose last axis has `k` entries (`(..., k)`), finite: its values and
/// the leading shape.
pub struct Rows<'py> {
    pub array: PyReadonlyArrayDyn<'py, f64>,
    pub lead: Vec<usize>,
}

impl Rows<'_> {
    pub fn values(&self) -> &[f64] {
        self.array.as_slice().expect("checked contiguous")
    }
}

/// Checks an `(..., k)` float64 array of finite values.
pub fn rows<'py>(obj: &Bound<'py, PyAny>, k: usize, what: &str) -> PyResult<Rows<'py>> {
    let array = array::<f64>(obj, what, "float64")?;
    let shape = array.shape().to_vec();
    if shape.last() != Some(&k) {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape (..., {k}), got {shape:?}"
        )));
    }
    let values = array.as_slice().expect("checked contiguous");
    check_finite_f64(values, &shape, what)?;
    Ok(Rows {
        lead: shape[..shape.len() - 1].to_vec(),
        array,
    })
}

/// A float64 array of any shape, finite.
pub fn any_shape<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<Rows<'py>> {
    let array = array::<f64>(obj, what, "float64")?;
    let shape = array.shape().to_vec();
    check_finite_f64(array.as_slice().expect("checked"), &shape, what)?;
    Ok(Rows { lead: shape, array })
}

/// A vector of exactly `N` finite numbers (a white point, a chromaticity).
pub fn fixed<const N: usize>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; N]> {
    let a = array::<f64>(obj, what, "float64")?;
    let v = a.as_slice().expect("checked contiguous");
    let out: [f64; N] = v.try_into().map_err(|_| {
        PyValueError::new_err(format!("{what}: expected {N} numbers, got {}", v.len()))
    })?;
    check_finite_f64(&out, &[N], what)?;
    Ok(out)
}

/// A flat result vector as a numpy array of shape `lead + tail`.
pub fn shaped<'py, T: Element>(
    py: Python<'py>,
    values: Vec<T>,
    lead: &[usize],
    tail: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let mut shape = lead.to_vec();
    shape.extend_from_slice(tail);
    values.into_pyarray(py).reshape(shape)
}
