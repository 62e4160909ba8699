//! `candela falsecolor`: luminance or illuminance as a perceptual colour map with a
//! legend in physical units.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use candela_image::io;
use candela_tonemap::falsecolor::{false_colour, palette, FalseColour, Quantity, ScaleOptions};
use clap::Args;
use plotters::prelude::*;

/// Options of `candela falsecolor`.
#[derive(Debug, Args)]
pub struct FalsecolorArgs {
    /// Input picture (luminance; an irradiance picture with --illuminance).
    input: PathBuf,
    /// Output PNG with the legend at the right.
    output: PathBuf,
    /// The picture holds irradiance (`rpict -i`): show illuminance in lux.
    #[arg(short = 'i', long)]
    illuminance: bool,
    /// Top of the scale in cd/m² or lux (default: the 99.5th percentile, rounded up).
    #[arg(short = 's', long)]
    max: Option<f64>,
    /// Logarithmic scale over this many decades below the top.
    #[arg(long)]
    log: Option<f64>,
    /// Number of scale divisions.
    #[arg(short = 'n', long, default_value_t = 8)]
    divisions: usize,
    /// Contour lines at the divisions instead of filled colour.
    #[arg(long)]
    contours: bool,
    /// Legend title (default: the unit).
    #[arg(short = 'l', long)]
    label: Option<String>,
}

const LEGEND_WIDTH: u32 = 130;

fn format_value(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (0.01..100_000.0).contains(&v.abs()) {
        // Three significant digits.
        let decimals = (2 - v.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

/// Draws a false-colour picture with its legend into a PNG.
pub(crate) fn draw(fc: &FalseColour, title: &str, file: &Path) -> Result<()> {
    let (w, h) = (fc.width as u32, fc.height as u32);
    let height = h.max(220);
    let root = BitMapBackend::new(file, (w + LEGEND_WIDTH, height)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("{e}");
    root.fill(&BLACK).map_err(e)?;
    for y in 0..h {
        for x in 0..w {
            let i = ((y * w + x) * 3) as usize;
            root.draw_pixel(
                (x as i32, y as i32),
                &RGBColor(fc.rgb[i], fc.rgb[i + 1], fc.rgb[i + 2]),
            )
            .map_err(e)?;
        }
    }
    let font = ("sans-serif", 14).into_font().color(&WHITE);
    let x0 = w as i32 + 10;
    root.draw_text(title, &font, (x0, 6)).map_err(e)?;
    let (top, bottom) = (30i32, height as i32 - 14);
    let bar = |p: f64| bottom - ((bottom - top) as f64 * p) as i32;
    let n = fc.ticks.len() - 1;
    for i in 0..n {
        let (p0, p1) = (fc.ticks[i].1, fc.ticks[i + 1].1);
        let c = palette((p0 + p1) / 2.0).map(|v| (v * 255.0).round() as u8);
        root.draw(&Rectangle::new(
            [(x0, bar(p1)), (x0 + 28, bar(p0))],
            RGBColor(c[0], c[1], c[2]).filled(),
        ))
        .map_err(e)?;
    }
    for (v, p) in &fc.ticks {
        let y = bar(*p);
        root.draw(&PathElement::new(vec![(x0 + 28, y), (x0 + 34, y)], WHITE))
            .map_err(e)?;
        root.draw_text(&format_value(*v), &font, (x0 + 38, y - 7))
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Run `candela falsecolor`.
pub fn run(args: FalsecolorArgs) -> Result<()> {
    crate::chart::register_font()?;
    let img = io::read(&args.input)?.image;
    let quantity = if args.illuminance {
        Quantity::Illuminance
    } else {
        Quantity::Luminance
    };
    let opts = ScaleOptions {
        max: args.max,
        log_decades: args.log,
        divisions: args.divisions,
        contours: args.contours,
    };
    let fc = false_colour(&img, quantity, &opts)
        .with_context(|| format!("cannot map {}", args.input.display()))?;
    let title = args.label.clone().unwrap_or_else(|| fc.unit.to_string());
    let temp = io::temp_path(&args.output);
    if let Err(err) = draw(&fc, &title, &temp) {
        let _ = std::fs::remove_file(&temp);
        return Err(err.context(format!("cannot write {}", args.output.display())));
    }
    io::commit_temp(&temp, &args.output)?;
    Ok(())
}
