//! Scenes and rendering: MGF scenes with skies loaded through candela-render, pictures
//! (whole or rows of them), and rtrace-style rays and sensor points on (N, 6) arrays.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use candela_image::View;
use candela_render::integrator::Settings;
use candela_render::math::V3;
use candela_render::sensor::{trace_sensors_from, Quantity, Sensor};
use candela_render::sky_setup::{build_sky, SkyKind, SkySpec};
use candela_render::{ColourChoice, LoadOptions, RenderOptions};
use numpy::{PyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use crate::convert::{lib_err, rows, shaped};
use crate::image::{meta_dict, pixels_array};

/// A loaded scene: geometry with its BVH, materials prefiltered into the rendering
/// space, lights and sky. Immutable; shared by every render and trace.
#[pyclass(frozen, module = "candela._candela", name = "LoadedScene")]
pub struct LoadedScene {
    inner: Arc<candela_render::Scene>,
}

#[pymethods]
impl LoadedScene {
    /// Counts of what the scene holds (faces, triangles, spheres, emitters, ...).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.inner.stats;
        let d = PyDict::new(py);
        d.set_item("faces", s.faces)?;
        d.set_item("triangles", s.triangles)?;
        d.set_item("degenerate_faces", s.degenerate_faces)?;
        d.set_item("spheres", s.spheres)?;
        d.set_item("cones", s.cones)?;
        d.set_item("rings", s.rings)?;
        d.set_item("instances", s.instances)?;
        d.set_item("instanced_triangles", s.instanced_triangles)?;
        d.set_item("emitters", s.emitters)?;
        d.set_item("luminaires", s.luminaires)?;
        Ok(d)
    }

    /// Warnings the loader gave.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.stats.warnings.clone()
    }

    /// Does the scene have light sources (emitters, luminaires or a sky)?
    #[getter]
    fn has_lights(&self) -> bool {
        self.inner.has_lights()
    }

    /// The rendering space, dominant illuminant and why the space was chosen.
    #[getter]
    fn colour<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let Some(c) = &self.inner.colour {
            d.set_item("space", c.space_name())?;
            d.set_item("illuminant", c.illuminant.clone())?;
            d.set_item("reason", c.space_reason.clone())?;
        }
        Ok(d)
    }
}

/// Loads an MGF scene from `path`, or from `text` named `name` (includes and `ies`
/// paths relative to the current folder unless given in `embedded`, a list of
/// `(name, text)` pairs), adds a sky when `sky` names one, and builds the BVH.
#[pyfunction]
#[pyo3(signature = (
    path=None, text=None, name="scene.mgf", embedded=Vec::new(), space="auto",
    illuminant=None, nqcdivs=5, facet_curves=false, flatten_includes=false, sky=None,
    date=None, hour=None, lat=None, lon=None, tz=None, turbidity=2.45,
    ground_reflectance=0.2, direct_normal=None, diffuse_horizontal=None, sky_lux=false
))]
#[allow(clippy::too_many_arguments)]
pub fn load_scene(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<String>,
    name: &str,
    embedded: Vec<(String, String)>,
    space: &str,
    illuminant: Option<String>,
    nqcdivs: usize,
    facet_curves: bool,
    flatten_includes: bool,
    sky: Option<String>,
    date: Option<(i32, u32, u32)>,
    hour: Option<f64>,
    lat: Option<f64>,
    lon: Option<f64>,
    tz: Option<f64>,
    turbidity: f64,
    ground_reflectance: f64,
    direct_normal: Option<f64>,
    diffuse_horizontal: Option<f64>,
    sky_lux: bool,
) -> PyResult<LoadedScene> {
    let colour = ColourChoice {
        space: space.to_string(),
        illuminant,
        daylight: sky.is_some(),
        bands: None,
    };
    let opts = LoadOptions {
        nqcdivs,
        embedded,
        flatten_includes,
        facet_curves,
    };
    let sky_model = match &sky {
        None => None,
        Some(kind) => {
            let kind = SkyKind::from_name(kind, direct_normal, diffuse_horizontal, sky_lux)
                .map_err(lib_err)?;
            let need = |what: &str| PyValueError::new_err(format!("sky needs {what}"));
            let spec = SkySpec {
                kind,
                date: date.ok_or_else(|| need("date=(year, month, day)"))?,
                hour: hour.ok_or_else(|| need("hour (local standard time)"))?,
                site: candela_scene::sky::Site {
                    latitude: lat.ok_or_else(|| need("lat"))?,
                    longitude: lon.ok_or_else(|| need("lon"))?,
                    time_zone: tz.ok_or_else(|| need("tz"))?,
                },
                turbidity,
                ground_reflectance,
            };
            Some(build_sky(&spec).map_err(lib_err)?)
        }
    };
    let scene = py
        .detach(|| {
            let mut scene = match (&path, &text) {
                (Some(p), None) => candela_render::load_file(p, &colour, &opts)?,
                (None, Some(t)) => candela_render::load_str(name, t, &colour, &opts)?,
                _ => {
                    return Err(candela_render::RenderError::Options(
                        "give either a path or the scene text".into(),
                    ))
                }
            };
            let mut warnings = Vec::new();
            if let Some((model, warning)) = sky_model {
                scene.set_sky(model);
                warnings.extend(warning);
            }
            scene.finish();
            scene.stats.warnings.extend(warnings);
            Ok(scene)
        })
        .map_err(|e| match (&path, e) {
            (Some(p), candela_render::RenderError::Mgf(m)) if !p.exists() => {
                pyo3::exceptions::PyFileNotFoundError::new_err(m.to_string())
            }
            (_, e) => lib_err(e),
        })?;
    Ok(LoadedScene {
        inner: Arc::new(scene),
    })
}

/// Never set: renders from Python run to the end.
static NEVER: AtomicBool = AtomicBool::new(false);

/// Renders `view` (Radiance view words, e.g. `-vtv -vp 2 1 1.5 -vd 0 1 0 -vh 60
/// -vv 45`) at most `x` by `y` pixels (one side shrunk to the view's aspect, as
/// rpict), or only `rows` `(start, end)` of that picture (same pixels as the whole
/// render). Returns `(pixels, metadata, samples, variance)`.
#[pyfunction]
#[pyo3(signature = (
    scene, view, x=512, y=512, spp=16, noise=None, seed=0, bounces=8, irradiance=false,
    denoise=false, time_limit=None, rows=None
))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn render<'py>(
    py: Python<'py>,
    scene: &LoadedScene,
    view: &str,
    x: u32,
    y: u32,
    spp: u32,
    noise: Option<f32>,
    seed: u32,
    bounces: u32,
    irradiance: bool,
    denoise: bool,
    time_limit: Option<f64>,
    rows: Option<(u32, u32)>,
) -> PyResult<(
    Bound<'py, PyArrayDyn<f32>>,
    Bound<'py, PyDict>,
    Bound<'py, PyArrayDyn<u32>>,
    Bound<'py, PyArrayDyn<f32>>,
)> {
    if x == 0 || y == 0 {
        return Err(PyValueError::new_err(format!(
            "resolution {x} x {y}: need at least 1 x 1"
        )));
    }
    if let Some(n) = noise {
        if !(n.is_finite() && n > 0.0) {
            return Err(PyValueError::new_err(format!(
                "noise {n}: expected a positive number"
            )));
        }
    }
    if let Some(t) = time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(PyValueError::new_err(format!(
                "time_limit {t}: expected a positive number of seconds"
            )));
        }
    }
    let view = View::from_words(view, None).map_err(lib_err)?;
    let proj = view.projection().map_err(lib_err)?;
    let (w, h) = candela_render::render::fit_resolution(proj.v_size / proj.h_size, x, y);
    let opts = RenderOptions {
        width: w,
        height: h,
        view,
        spp,
        noise,
        seed,
        first_sample: 0,
        settings: Settings {
            max_bounces: bounces,
            ..Settings::default()
        },
        time_limit,
        denoise,
        irradiance,
        max_memory: None,
    };
    let inner = scene.inner.clone();
    let r = py
        .detach(move || match rows {
            None => candela_render::render(&inner, &opts, &NEVER, &|_| {}),
            Some((a, b)) => {
                candela_render::tiles::render_rows(&inner, &opts, a..b, &NEVER, &|_| {})
            }
        })
        .map_err(lib_err)?;
    let rh = r.image.height() as usize;
    let meta = meta_dict(py, &r.image)?;
    meta.set_item("width", w)?;
    meta.set_item("height", h)?;
    meta.set_item("rows", rows.unwrap_or((0, h)))?;
    meta.set_item("stopped", r.stopped)?;
    meta.set_item("total_samples", r.total_samples)?;
    let samples = shaped(py, r.samples, &[rh, w as usize], &[])?;
    let variance = shaped(py, r.variance, &[rh, w as usize], &[])?;
    Ok((pixels_array(py, r.image)?, meta, samples, variance))
}

/// Sensors from an (N, 6) float64 array of `x y z dx dy dz` rows (directions
/// normalised; zero directions refused).
fn sensors_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Sensor>> {
    let r = rows(obj, 6, what)?;
    if r.array.ndim() != 2 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape (N, 6), got {:?}",
            r.array.shape()
        )));
    }
    r.values()
        .chunks_exact(6)
        .enumerate()
        .map(|(i, v)| {
            let d = V3::from_f64([v[3], v[4], v[5]]);
            let len = d.length();
            if len == 0.0 || !len.is_finite() {
                return Err(PyValueError::new_err(format!(
                    "{what}[{i}]: direction ({}, {}, {}) has no length",
                    v[3], v[4], v[5]
                )));
            }
            Ok(Sensor {
                p: V3::from_f64([v[0], v[1], v[2]]),
                d: d.normalized(),
            })
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn trace_quantity<'py>(
    py: Python<'py>,
    scene: &LoadedScene,
    input: &Bound<'py, PyAny>,
    what: &str,
    quantity: Quantity,
    spp: u32,
    seed: u32,
    bounces: u32,
    first: u32,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    if spp == 0 {
        return Err(PyValueError::new_err("spp must be at least 1"));
    }
    let sensors = sensors_of(input, what)?;
    let n = sensors.len();
    if (first as u64) + (n as u64) > u32::MAX as u64 {
        return Err(PyValueError::new_err(format!(
            "first {first} + {n} points exceed the index range"
        )));
    }
    let inner = scene.inner.clone();
    let values = py
        .detach(move || trace_sensors_from(&inner, &sensors, first, quantity, spp, seed, bounces));
    shaped(py, values.concat(), &[n], &[3])
}

/// Radiance (W/sr/m², linear sRGB) arriving at each ray's origin from `-d`, for rays
/// (N, 6) `x y z dx dy dz`, as `candela trace`. `first` is the index of the first ray
/// in a larger list (each ray's samples depend on its index and `seed`).
#[pyfunction]
#[pyo3(signature = (scene, rays, spp=1024, seed=0, bounces=8, first=0))]
pub fn trace<'py>(
    py: Python<'py>,
    scene: &LoadedScene,
    rays: &Bound<'py, PyAny>,
    spp: u32,
    seed: u32,
    bounces: u32,
    first: u32,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    trace_quantity(
        py,
        scene,
        rays,
        "rays",
        Quantity::Radiance,
        spp,
        seed,
        bounces,
        first,
    )
}

/// Irradiance (W/m², linear sRGB) on surfaces at points facing normals, (N, 6)
/// `x y z nx ny nz`, as `candela trace -I`.
#[pyfunction]
#[pyo3(signature = (scene, points_normals, spp=1024, seed=0, bounces=8, first=0))]
pub fn irradiance<'py>(
    py: Python<'py>,
    scene: &LoadedScene,
    points_normals: &Bound<'py, PyAny>,
    spp: u32,
    seed: u32,
    bounces: u32,
    first: u32,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    trace_quantity(
        py,
        scene,
        points_normals,
        "points_normals",
        Quantity::Irradiance,
        spp,
        seed,
        bounces,
        first,
    )
}

/// The strip `index` of `count` (1-based) of a picture `height` rows high: `(start,
/// end)` rows, as `candela render --tile I/N` splits it.
#[pyfunction]
pub fn tile_rows(index: u32, count: u32, height: u32) -> PyResult<(u32, u32)> {
    let r = candela_render::tiles::Tile::new(index, count)
        .and_then(|t| t.rows(height))
        .map_err(lib_err)?;
    Ok((r.start, r.end))
}

/// The size `(width, height)` of a picture of `view` at most `x` by `y` pixels (one
/// side shrunk to the view's aspect, as rpict and `candela render` do).
#[pyfunction]
pub fn picture_size(view: &str, x: u32, y: u32) -> PyResult<(u32, u32)> {
    if x == 0 || y == 0 {
        return Err(PyValueError::new_err(format!(
            "resolution {x} x {y}: need at least 1 x 1"
        )));
    }
    let view = View::from_words(view, None).map_err(lib_err)?;
    let proj = view.projection().map_err(lib_err)?;
    Ok(candela_render::render::fit_resolution(
        proj.v_size / proj.h_size,
        x,
        y,
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(picture_size, m)?)?;
    m.add_class::<LoadedScene>()?;
    m.add_function(wrap_pyfunction!(load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(trace, m)?)?;
    m.add_function(wrap_pyfunction!(irradiance, m)?)?;
    m.add_function(wrap_pyfunction!(tile_rows, m)?)?;
    Ok(())
}
