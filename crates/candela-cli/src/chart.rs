//! Bar charts of the colour experiment, drawn with plotters and the embedded DejaVu Sans
//! font (so charts render the same on any machine, with no system font lookup).

use std::path::Path;

use anyhow::{anyhow, Result};
use candela_color::experiment::{Order, Row};
use plotters::prelude::*;
use plotters::style::FontStyle;

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

pub(crate) fn register_font() -> Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("embedded font failed to load"))
    }
}

const SPACE_COLOURS: [RGBColor; 3] = [
    RGBColor(200, 90, 60),
    RGBColor(70, 130, 200),
    RGBColor(60, 160, 90),
];

/// Grouped bars (median solid, 98th percentile as a light bar behind it) for every
/// lighting/method case and rendering space, one panel per light-path order.
pub fn delta_e_bars(rows: &[Row], path: &Path) -> Result<()> {
    register_font()?;
    let temp = candela_image::io::temp_path(path);
    let drawn = draw(rows, &temp);
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&temp);
        return Err(e);
    }
    Ok(candela_image::io::commit_temp(&temp, path)?)
}

fn draw(rows: &[Row], file: &Path) -> Result<()> {
    let root = BitMapBackend::new(file, (1600, 1100)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let (title, body) = root.split_vertically(50);
    title
        .draw_text(
            "Seed App. C: CIE 1994 ΔE* of RGB rendering vs spectral integration (ColorChecker)",
            &("sans-serif", 26).into_font().color(&BLACK),
            (20, 12),
        )
        .map_err(|e| anyhow!("{e}"))?;
    let panels = body.split_evenly((2, 1));
    let spaces: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for r in rows {
            if !v.contains(&r.space) {
                v.push(r.space.clone());
            }
        }
        v
    };
    for (panel, order) in panels.iter().zip([Order::Direct, Order::OneBounce]) {
        let sel: Vec<&Row> = rows.iter().filter(|r| r.order == order).collect();
        let mut cases: Vec<(String, String)> = Vec::new();
        for r in &sel {
            let k = (r.lighting.clone(), r.method.clone());
            if !cases.contains(&k) {
                cases.push(k);
            }
        }
        let ymax = sel.iter().map(|r| r.p98).fold(1.0_f64, f64::max) * 1.1;
        let n = cases.len() as f64;
        let mut chart = ChartBuilder::on(panel)
            .margin(15)
            .caption(format!("{} light", order.label()), ("sans-serif", 22))
            .x_label_area_size(70)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n, 0.0..ymax)
            .map_err(|e| anyhow!("{e}"))?;
        let labels = cases.clone();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE)
            .x_labels(cases.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                if (x - x.floor() - 0.5).abs() < 0.26 && i < labels.len() {
                    format!("{} {}", labels[i].0, labels[i].1)
                } else {
                    String::new()
                }
            })
            .y_desc("ΔE*94 (bar and number: median; light bar: 98th percentile)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        let width = 0.8 / spaces.len() as f64;
        for (si, space) in spaces.iter().enumerate() {
            let colour = SPACE_COLOURS[si % SPACE_COLOURS.len()];
            let mut bars = Vec::new();
            let mut labels_text: Vec<(f64, f64, String)> = Vec::new();
            for (ci, case) in cases.iter().enumerate() {
                if let Some(r) = sel
                    .iter()
                    .find(|r| r.lighting == case.0 && r.method == case.1 && &r.space == space)
                {
                    let x0 = ci as f64 + 0.1 + si as f64 * width;
                    bars.push(Rectangle::new(
                        [(x0, 0.0), (x0 + width * 0.9, r.p98)],
                        colour.mix(0.3).filled(),
                    ));
                    bars.push(Rectangle::new(
                        [(x0, 0.0), (x0 + width * 0.9, r.median)],
                        colour.filled(),
                    ));
                    labels_text.push((x0, r.p98 + ymax * 0.01, format!("{:.1}", r.median)));
                }
            }
            chart
                .draw_series(labels_text.drain(..).map(|(x, y, t)| {
                    Text::new(
                        t,
                        (x, y),
                        ("sans-serif", 12).into_font().color(&BLACK.mix(0.8)),
                    )
                }))
                .map_err(|e| anyhow!("{e}"))?;
            chart
                .draw_series(bars)
                .map_err(|e| anyhow!("{e}"))?
                .label(space.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled())
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    root.present()
        .map_err(|e| anyhow!("cannot write {}: {e}", file.display()))?;
    Ok(())
}
