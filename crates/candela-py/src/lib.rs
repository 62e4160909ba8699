//! `candela._candela`, the extension module of the `candela` Python package: thin
//! conversions between numpy arrays and the library crates (candela-image,
//! candela-color, candela-render, candela-tonemap), the same calls the `candela` CLI
//! makes. Heavy work runs without the GIL; library errors become `candela.CandelaError`
//! (or `FileNotFoundError` / `OSError`) with the library's messages; bad arrays
//! (dtype, shape, layout, non-finite values) raise `TypeError` / `ValueError`.

use pyo3::prelude::*;

mod color;
mod convert;
mod image;
mod scene;
mod tonemap;

pyo3::create_exception!(
    _candela,
    CandelaError,
    pyo3::exceptions::PyValueError,
    "An error reported by the Candela library (bad file, unknown name, impossible options)."
);

#[pymodule]
fn _candela(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CandelaError", m.py().get_type::<CandelaError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    image::register(m)?;
    color::register(m)?;
    scene::register(m)?;
    tonemap::register(m)?;
    Ok(())
}
