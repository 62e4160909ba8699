//! `candela demo`: the main job, the rendered daylit office (`demo_office`), and
//! `demo colour`, the seed App. C colour experiment: ColorChecker patches under A, D65,
//! F2, a 2856 K black body and A+F2, rendered naively and prefiltered in XYZ, sRGB and
//! Sharp RGB, compared with full spectral integration by CIE 1994 ΔE*.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use candela_color::colorchecker;
use candela_color::experiment::{self, Order, Row};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crate::chart;

/// Options of `candela demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    #[command(subcommand)]
    which: Option<DemoKind>,
    /// Directory for the outputs (created if missing).
    #[arg(long, short, default_value = "out", global = true)]
    out: PathBuf,
}

#[derive(Debug, Subcommand)]
enum DemoKind {
    /// The daylit office (the default): renders out/demo.hdr, tone-maps it to
    /// out/demo.png, writes out/demo_false.png and the work-plane illuminance.
    Office {
        /// Most horizontal pixels.
        #[arg(short = 'x', default_value_t = 640)]
        x: u32,
        /// Most vertical pixels.
        #[arg(short = 'y', default_value_t = 480)]
        y: u32,
        /// Most samples per pixel.
        #[arg(long, default_value_t = 1024)]
        spp: u32,
        /// Seconds of rendering at most (the picture gets as many samples as fit).
        #[arg(long, default_value_t = 90.0)]
        time_limit: f64,
        /// Samples per work-plane point (65536 leave about 1 % noise on the daylit
        /// office's grid, in about 12 s on two cores; 1024 left 10-20 %).
        #[arg(long, default_value_t = 65536)]
        grid_spp: u32,
    },
    /// Seed App. C: naive vs prefiltered RGB rendering of the ColorChecker, ΔE*94 against
    /// spectral integration. Writes colour_experiment.csv and colour_experiment.png.
    Colour,
}

/// Run the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    let office = match args.which {
        None => crate::demo_office::run(&args.out, &crate::demo_office::OfficeSettings::default()),
        Some(DemoKind::Office {
            x,
            y,
            spp,
            time_limit,
            grid_spp,
        }) => crate::demo_office::run(
            &args.out,
            &crate::demo_office::OfficeSettings {
                width: x,
                height: y,
                spp,
                time_limit,
                grid_spp,
            },
        ),
        Some(DemoKind::Colour) => return colour(&args.out),
    };
    office?;
    gain_map_jpeg(&args.out)
}

/// out/demo.jpg: a gain-map JPEG (ISO 21496-1, hdrgm XMP, MPF) whose SDR base is
/// out/demo.png and whose gain map restores out/demo.hdr on HDR screens (SDR white
/// 203 cd/m², ITU-R BT.2408).
fn gain_map_jpeg(out: &std::path::Path) -> Result<()> {
    use candela_display::gainmap::{self, GainMapOptions};
    let hdr = candela_image::io::read(&out.join("demo.hdr"))?.image;
    let png = candela_image::io::read(&out.join("demo.png"))?.image;
    if png.channels() != candela_image::Channels::Rgb
        || (png.width(), png.height()) != (hdr.width(), hdr.height())
    {
        anyhow::bail!("out/demo.png does not match out/demo.hdr");
    }
    let table = candela_image::ldr::Srgb8::new();
    let mut codes = vec![0u8; png.data().len()];
    table.encode_row(png.data(), &mut codes);
    let opts = GainMapOptions::default();
    let rel = gainmap::hdr_relative(&hdr, opts.sdr_white)?;
    let enc = gainmap::encode_with_sdr(
        &rel,
        &codes,
        hdr.width(),
        hdr.height(),
        &opts,
        gainmap::SdrOperator::HistogramHuman.describe(),
    )?;
    let path = out.join("demo.jpg");
    candela_image::io::write_bytes(&path, &enc.bytes)?;
    eprintln!(
        "wrote {} (gain-map JPEG: demo.png as the SDR base, up to {:.1} stops of HDR headroom)",
        path.display(),
        enc.metadata.hdr_capacity_max
    );
    Ok(())
}

fn colour(out: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let patches = colorchecker::patches();
    let cases = experiment::default_cases()?;
    let spaces = experiment::spaces();
    let orders = [Order::Direct, Order::OneBounce];
    eprintln!(
        "App. C colour experiment: {} ColorChecker patches, {} lighting/method cases, {} spaces",
        patches.len(),
        cases.len(),
        spaces.len()
    );
    let total = (cases.len() * spaces.len() * orders.len()) as u64;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{spinner} [{bar:40}] {pos}/{len} comparisons {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let mut rows = Vec::new();
    for order in orders {
        for (lighting, method) in &cases {
            for space in &spaces {
                bar.set_message(format!(
                    "{} {} {}",
                    lighting.name,
                    method.label(),
                    space.name()
                ));
                rows.push(experiment::compare(
                    lighting, method, space, order, patches,
                )?);
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();

    print!("{}", table(&rows));
    let csv_path = out.join("colour_experiment.csv");
    candela_image::io::write_bytes(&csv_path, csv(&rows).as_bytes())?;
    let png_path = out.join("colour_experiment.png");
    chart::delta_e_bars(&rows, &png_path)?;
    eprintln!("wrote {} and {}", csv_path.display(), png_path.display());
    Ok(())
}

/// The CSV of all comparisons.
fn csv(rows: &[Row]) -> String {
    let mut s = String::from("order,lighting,method,space,median_de94,p98_de94,max_de94,count\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{:.6},{:.6},{:.6},{}",
            r.order.label(),
            r.lighting,
            r.method,
            r.space,
            r.median,
            r.p98,
            r.max,
            r.count
        );
    }
    s
}

/// A Table-1-style text table: one line per (order, lighting, method), 50% / 98% per space.
fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let spaces: Vec<String> = experiment::spaces()
        .iter()
        .map(|sp| sp.name().to_string())
        .collect();
    for order in [Order::Direct, Order::OneBounce] {
        let _ = writeln!(
            s,
            "\nCIE 1994 ΔE* percentiles, {} light ({} colours)",
            order.label(),
            rows.iter()
                .find(|r| r.order == order)
                .map_or(0, |r| r.count)
        );
        let _ = write!(s, "{:<10} {:<15}", "lighting", "method");
        for sp in &spaces {
            let _ = write!(s, " {:>15}", format!("{sp} 50%/98%"));
        }
        s.push('\n');
        let mut seen = Vec::new();
        for r in rows.iter().filter(|r| r.order == order) {
            let key = (r.lighting.clone(), r.method.clone());
            if seen.contains(&key) {
                continue;
            }
            seen.push(key.clone());
            let _ = write!(s, "{:<10} {:<15}", key.0, key.1);
            for sp in &spaces {
                if let Some(x) = rows.iter().find(|x| {
                    x.order == order && x.lighting == key.0 && x.method == key.1 && &x.space == sp
                }) {
                    let _ = write!(s, " {:>15}", format!("{:.2} / {:.2}", x.median, x.p98));
                }
            }
            s.push('\n');
        }
        let _ = write!(s, "{:<26}", "average");
        for sp in &spaces {
            let sel: Vec<&Row> = rows
                .iter()
                .filter(|x| x.order == order && &x.space == sp)
                .collect();
            let n = sel.len().max(1) as f64;
            let m = sel.iter().map(|x| x.median).sum::<f64>() / n;
            let p = sel.iter().map(|x| x.p98).sum::<f64>() / n;
            let _ = write!(s, " {:>15}", format!("{m:.2} / {p:.2}"));
        }
        s.push('\n');
    }
    s
}
