//! Glare from fisheye pictures (seed App. A, visual comfort; App. F, glare): the glare
//! sources of a 180° angular or hemispherical fisheye picture in cd/m², found the way
//! evalglare finds them (Wienold & Christoffersen 2006), and the indices a lighting
//! designer reports — DGP, DGI, UGR, VCP, CGI — with the vertical illuminance and the
//! background luminance they rest on.
//!
//! ```text
//! picture (cd/m²) + view ─► PixelGeometry (direction, solid angle per pixel)
//!                        ─► threshold (absolute, or × task or mean luminance)
//!                        ─► sources (grouped within half the search angle, peaks split)
//!                        ─► indices
//! ```

pub mod check;
pub mod geometry;
pub mod indices;
pub mod position_index;
pub mod sources;

pub use geometry::PixelGeometry;
pub use indices::{Background, Field, Indices};
pub use sources::{DetectionOptions, GlareSource};

use geometry::dot;
use rayon::prelude::*;

/// How the source threshold is chosen (evalglare `-b`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// A fixed luminance, cd/m² (evalglare's default 2000, or any `-b` above 100).
    Absolute(f64),
    /// A multiple of the task area's mean luminance (evalglare `-t` with `-b` ≤ 100,
    /// default 5).
    TimesTask(f64),
    /// A multiple of the picture's mean luminance (`-b` ≤ 100 without a task).
    TimesMean(f64),
}

impl Threshold {
    /// Evalglare's rule for a `-b` factor: above 100 it is a luminance; otherwise it
    /// multiplies the task luminance when a task is given, else the mean luminance.
    /// Without a factor: 5 × the task luminance with a task, else 2000 cd/m².
    pub fn from_factor(factor: Option<f64>, with_task: bool) -> Threshold {
        match (factor, with_task) {
            (Some(f), _) if f > 100.0 => Threshold::Absolute(f),
            (Some(f), true) => Threshold::TimesTask(f),
            (Some(f), false) => Threshold::TimesMean(f),
            (None, true) => Threshold::TimesTask(5.0),
            (None, false) => Threshold::Absolute(2000.0),
        }
    }
}

/// The task area: a cone around one pixel's direction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Task {
    /// Pixel column (from the left).
    pub x: f64,
    /// Pixel row (from the top).
    pub y: f64,
    /// Opening angle of the cone, radians (pixels within half of it belong to the task).
    pub angle: f64,
}

/// Everything that controls an evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlareOptions {
    /// Source threshold.
    pub threshold: Threshold,
    /// Task area, if any.
    pub task: Option<Task>,
    /// Search cone opening angle, radians (evalglare `-r`, 0.2).
    pub search_angle: f64,
    /// Peak extraction limit, cd/m² (evalglare `-Y`, 50,000); `None` turns it off.
    pub peak_limit: Option<f64>,
    /// Background luminance definition (evalglare `-q`).
    pub background: Background,
    /// Vertical illuminance measured at the camera, lux, used for DGP instead of the
    /// picture's (evalglare `-i`).
    pub measured_illuminance: Option<f64>,
    /// Apply the low-light factor to DGP below 1000 lx (evalglare `-C l+`; off by
    /// default, as in evalglare since 2.14).
    pub low_light_correction: bool,
}

impl Default for GlareOptions {
    /// Evalglare's defaults: 2000 cd/m² threshold, 0.2 rad search, peaks above 50,000.
    fn default() -> GlareOptions {
        GlareOptions {
            threshold: Threshold::Absolute(2000.0),
            task: None,
            search_angle: 0.2,
            peak_limit: Some(50_000.0),
            background: Background::Indirect,
            measured_illuminance: None,
            low_light_correction: false,
        }
    }
}

/// A source as reported: its geometry and luminance, with its position index.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SourceReport {
    /// The source.
    #[serde(flatten)]
    pub source: GlareSource,
    /// Position index at its centroid.
    pub position_index: f64,
    /// Angle from the line of sight, degrees.
    pub angle_from_view: f64,
}

/// The result of evaluating one picture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GlareReport {
    /// Vertical illuminance integrated from the picture, lux.
    pub vertical_illuminance: f64,
    /// Solid-angle-weighted mean luminance of the picture, cd/m².
    pub mean_luminance: f64,
    /// Total solid angle of the picture, steradians.
    pub solid_angle: f64,
    /// Greatest pixel luminance, cd/m².
    pub max_luminance: f64,
    /// Mean luminance of the task area, cd/m², when a task was given.
    pub task_luminance: Option<f64>,
    /// The threshold used, cd/m².
    pub threshold: f64,
    /// The glare sources.
    pub sources: Vec<SourceReport>,
    /// The indices.
    pub indices: Indices,
    /// Notes a user should read (low light, out-of-range values).
    pub notes: Vec<String>,
}

/// Reasons an evaluation cannot be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GlareError {
    /// The luminance buffer does not match the geometry.
    #[error("{got} luminance values for a {width}x{height} picture")]
    SizeMismatch {
        /// Values given.
        got: usize,
        /// Picture width.
        width: usize,
        /// Picture height.
        height: usize,
    },
    /// The task pixel is outside the picture or outside the view.
    #[error("task position {x},{y} is outside the picture's field of view")]
    TaskOutside {
        /// Column.
        x: f64,
        /// Row.
        y: f64,
    },
    /// No pixel lies in the view.
    #[error("no pixel of the picture lies in its view")]
    EmptyView,
}

/// Mean luminance within the task cone (solid-angle weighted).
pub fn task_luminance(
    geometry: &PixelGeometry,
    luminance: &[f64],
    task: &Task,
) -> Result<f64, GlareError> {
    let inside = task.x >= 0.0
        && task.y >= 0.0
        && task.x < geometry.width() as f64
        && task.y < geometry.height() as f64;
    let centre = inside
        .then(|| geometry.direction_at(task.x.floor() + 0.5, task.y.floor() + 0.5))
        .flatten()
        .ok_or(GlareError::TaskOutside {
            x: task.x,
            y: task.y,
        })?;
    let cos_half = (task.angle / 2.0).cos();
    let (sum, omega) = (0..luminance.len())
        .into_par_iter()
        .filter(|&k| geometry.is_valid(k) && dot(geometry.direction(k), centre) >= cos_half)
        .map(|k| {
            (
                geometry.solid_angle(k) * luminance[k],
                geometry.solid_angle(k),
            )
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    if omega > 0.0 {
        Ok(sum / omega)
    } else {
        Err(GlareError::TaskOutside {
            x: task.x,
            y: task.y,
        })
    }
}

/// Evaluate glare for a picture of luminances in cd/m² (row-major, top row first).
/// Returns the report and, per pixel, its source index (`u32::MAX` for none).
pub fn evaluate(
    geometry: &PixelGeometry,
    luminance: &[f64],
    opts: &GlareOptions,
) -> Result<(GlareReport, Vec<u32>), GlareError> {
    let n = geometry.width() * geometry.height();
    if luminance.len() != n {
        return Err(GlareError::SizeMismatch {
            got: luminance.len(),
            width: geometry.width(),
            height: geometry.height(),
        });
    }
    let vdir = geometry.view_direction;
    let (ev, flux, omega, max) = (0..n)
        .into_par_iter()
        .filter(|&k| geometry.is_valid(k))
        .map(|k| {
            let w = geometry.solid_angle(k);
            let l = luminance[k];
            (dot(geometry.direction(k), vdir) * w * l, w * l, w, l)
        })
        .reduce(
            || (0.0, 0.0, 0.0, 0.0f64),
            |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3.max(b.3)),
        );
    if omega <= 0.0 {
        return Err(GlareError::EmptyView);
    }
    let mean = flux / omega;
    let task = opts
        .task
        .as_ref()
        .map(|t| task_luminance(geometry, luminance, t))
        .transpose()?;
    let threshold = match opts.threshold {
        Threshold::Absolute(l) => l,
        Threshold::TimesTask(f) => f * task.unwrap_or(mean),
        Threshold::TimesMean(f) => f * mean,
    };
    let detection = DetectionOptions {
        threshold,
        search_angle: opts.search_angle,
        peak_limit: opts.peak_limit,
    };
    let (sources, labels) = sources::detect(geometry, luminance, &detection);
    let field = Field {
        vertical_illuminance: ev,
        mean_luminance: mean,
        solid_angle: omega,
        view_direction: vdir,
        view_up: geometry.view_up,
        low_light_correction: opts.low_light_correction,
    };
    let mut found = indices::indices(&sources, &field, opts.background);
    let dgp_ev = opts.measured_illuminance.unwrap_or(ev);
    if opts.measured_illuminance.is_some() {
        found.dgp = indices::dgp(dgp_ev, &sources, &field);
        if opts.low_light_correction {
            found.low_light_factor = indices::low_light_factor(dgp_ev);
        }
    }
    let mut notes = Vec::new();
    if dgp_ev < 380.0 {
        notes.push(format!(
            "vertical illuminance {dgp_ev:.0} lx is below 380 lx: DGP was fitted on brighter scenes and may underestimate glare"
        ));
    }
    if found.dgp < 0.2 {
        notes.push("DGP below 0.2 lies outside the range of the studies it was fitted on".into());
    }
    let reports = sources
        .into_iter()
        .map(|s| SourceReport {
            position_index: indices::source_position_index(&s, &field),
            angle_from_view: dot(s.direction, vdir).clamp(-1.0, 1.0).acos().to_degrees(),
            source: s,
        })
        .collect();
    Ok((
        GlareReport {
            vertical_illuminance: ev,
            mean_luminance: mean,
            solid_angle: omega,
            max_luminance: max,
            task_luminance: task,
            threshold,
            sources: reports,
            indices: found,
            notes,
        },
        labels,
    ))
}
