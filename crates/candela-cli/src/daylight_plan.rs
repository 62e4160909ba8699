//! Plan pictures of a daylight metric over a sensor grid: each grid point a cell in the
//! perceptual false-colour scale of `candela falsecolor`, seen from above (north up),
//! with the scale and the mean beside it.

use std::path::Path;

use anyhow::{anyhow, Result};
use candela_image::io;
use candela_render::sensor::Sensor;
use candela_tonemap::falsecolor::palette;
use plotters::prelude::*;

/// One metric to draw.
#[derive(Debug, Clone)]
pub struct PlanLayer {
    /// File stem.
    pub name: String,
    /// Title drawn over the plan.
    pub title: String,
    /// Unit of the scale.
    pub unit: String,
    /// One value per sensor.
    pub values: Vec<f64>,
    /// Bottom and top of the scale.
    pub range: (f64, f64),
}

impl PlanLayer {
    /// A layer with a fixed scale.
    pub fn new(
        name: &str,
        title: &str,
        unit: &str,
        values: Vec<f64>,
        low: f64,
        high: f64,
    ) -> PlanLayer {
        PlanLayer {
            name: name.into(),
            title: title.into(),
            unit: unit.into(),
            values,
            range: (low, high),
        }
    }
}

const CELL_MAX: f64 = 40.0;
const LEGEND: u32 = 150;

/// Draws `layer` for a grid of `sensors` (as `workplane_grid` lays them) into a PNG.
pub fn write_plan(path: &Path, sensors: &[Sensor], layer: &PlanLayer) -> Result<()> {
    let xs: Vec<f64> = sensors.iter().map(|s| s.p.x as f64).collect();
    let ys: Vec<f64> = sensors.iter().map(|s| s.p.y as f64).collect();
    let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let (x0, x1, y0, y1) = (min(&xs), max(&xs), min(&ys), max(&ys));
    // Grid spacing: the smallest positive gap between points along x or y.
    let mut gaps: Vec<f64> = xs
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .chain(ys.windows(2).map(|w| (w[1] - w[0]).abs()))
        .filter(|&g| g > 1e-6)
        .collect();
    gaps.sort_by(f64::total_cmp);
    let spacing = gaps.first().copied().unwrap_or(1.0);
    // Whole pixels per cell, so that neighbouring cells meet without gaps.
    let cell = (600.0 / ((x1 - x0) / spacing + 1.0).max((y1 - y0) / spacing + 1.0))
        .clamp(4.0, CELL_MAX)
        .floor();
    let cols = ((x1 - x0) / spacing).round() as u32 + 1;
    let rows = ((y1 - y0) / spacing).round() as u32 + 1;
    let (w, h) = (
        (cols as f64 * cell) as u32 + 20,
        (rows as f64 * cell) as u32 + 50,
    );
    let height = h.max(240);
    let temp = io::temp_path(path);
    let result = (|| -> Result<()> {
        let root = BitMapBackend::new(&temp, (w + LEGEND, height)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| anyhow!("{e}");
        root.fill(&WHITE).map_err(e)?;
        let font = ("sans-serif", 14).into_font().color(&BLACK);
        root.draw_text(&layer.title, &font, (10, 8)).map_err(e)?;
        let (lo, hi) = layer.range;
        let colour = |v: f64| {
            let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
            let c = palette(t).map(|x| (x * 255.0).round() as u8);
            RGBColor(c[0], c[1], c[2])
        };
        for (s, v) in sensors.iter().zip(&layer.values) {
            let i = ((s.p.x as f64 - x0) / spacing).round();
            let j = ((y1 - s.p.y as f64) / spacing).round();
            let (px, py) = (10 + (i * cell) as i32, 40 + (j * cell) as i32);
            root.draw(&Rectangle::new(
                [(px, py), (px + cell as i32, py + cell as i32)],
                colour(*v).filled(),
            ))
            .map_err(e)?;
        }
        let lx = w as i32 + 10;
        let (top, bottom) = (40i32, height as i32 - 30);
        let steps = 64;
        for k in 0..steps {
            let t0 = k as f64 / steps as f64;
            let t1 = (k + 1) as f64 / steps as f64;
            let y = |t: f64| bottom - ((bottom - top) as f64 * t) as i32;
            root.draw(&Rectangle::new(
                [(lx, y(t1)), (lx + 24, y(t0))],
                colour(lo + (hi - lo) * (t0 + t1) / 2.0).filled(),
            ))
            .map_err(e)?;
        }
        for k in 0..=4 {
            let t = k as f64 / 4.0;
            let y = bottom - ((bottom - top) as f64 * t) as i32;
            let label = format!("{:.0}", lo + (hi - lo) * t);
            root.draw_text(&label, &font, (lx + 30, y - 7)).map_err(e)?;
        }
        root.draw_text(&layer.unit, &font, (lx - 4, 20))
            .map_err(e)?;
        let mean = layer.values.iter().sum::<f64>() / layer.values.len().max(1) as f64;
        root.draw_text(&format!("mean {mean:.1}"), &font, (lx, height as i32 - 20))
            .map_err(e)?;
        root.present().map_err(e)?;
        Ok(())
    })();
    if let Err(err) = result {
        let _ = std::fs::remove_file(&temp);
        return Err(err.context(format!("cannot write {}", path.display())));
    }
    io::commit_temp(&temp, path)?;
    Ok(())
}
