//! `candela glare`: glare sources and indices (DGP, DGI, UGR, VCP, CGI) of 180° fisheye
//! pictures, as evalglare evaluates them.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use candela_glare::{
    check::check_picture, evaluate, Background, GlareOptions, GlareReport, PixelGeometry, Task,
    Threshold,
};
use candela_image::io::{self, WriteSpec};
use candela_image::view::{View, ViewType};
use candela_image::{Channels, Colorimetry, Image};
use candela_tonemap::display::{prepare_for_srgb_writer, Display};
use candela_tonemap::histogram_adjust::{histogram_adjust, Options};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

/// Background luminance definitions (evalglare `-q`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BackgroundArg {
    /// (Ev − Ed)/π: the CIE definition, from the illuminance not due to sources.
    Indirect,
    /// Mean luminance of the picture outside the sources.
    Mean,
    /// Ev/π.
    Total,
}

/// Options of `candela glare`.
#[derive(Debug, Args)]
#[command(after_help = "\
The pictures must be 180-degree fisheyes in cd/m^2: angular (-vta) or hemispherical (-vth), \
-vh 180 -vv 180, as `render` writes them or `merge` makes them from a calibrated fisheye \
bracket. The view comes from the picture's VIEW line; Radiance view options on the command \
line (-vta -vh 180 -vv 180 -vd 0 1 0 -vu 0 0 1 ...) are applied over it, and are needed for \
photographs, which have none.

Sources: every pixel brighter than the threshold is a source pixel. With --task, the threshold \
is 5 times the task area's mean luminance; otherwise 2000 cd/m^2. --threshold F follows \
evalglare's -b: above 100 it is a luminance in cd/m^2, otherwise a multiple of the task (or, \
without a task, the whole picture's) mean luminance. Source pixels within half the search \
angle of one another form one source; inside a source, pixels above the peak limit (the sun's \
disc) become sources of their own.

Pixel coordinates (--task) count from the top-left corner; evalglare's -t counts rows from \
the bottom: row = height - 1 - evalglare's y.

Examples:
  candela glare office.hdr
  candela glare --task 500,500,1.0 --json report.json --check check.png office.hdr
  candela glare -vta -vh 180 -vv 180 photo.hdr
  candela glare views/*.hdr            (one line per picture)")]
pub struct GlareArgs {
    /// Fisheye pictures (Radiance, OpenEXR, TIFF, PFM; luminance in cd/m^2).
    #[arg(required = true)]
    pictures: Vec<PathBuf>,
    /// Source threshold: > 100 is cd/m^2, otherwise a multiple of the task (or mean) luminance.
    #[arg(short = 'b', long)]
    threshold: Option<f64>,
    /// Task area: pixel column, row (from the top) and opening angle in radians.
    #[arg(short = 't', long, value_name = "X,Y,ANGLE")]
    task: Option<String>,
    /// Opening angle of the search cone that groups source pixels, radians.
    #[arg(short = 'r', long, default_value_t = 0.2)]
    search_angle: f64,
    /// Peak extraction limit, cd/m^2.
    #[arg(short = 'Y', long, default_value_t = 50_000.0)]
    peak: f64,
    /// Do not extract peaks.
    #[arg(short = 'x', long)]
    no_peaks: bool,
    /// Background luminance for DGI and UGR.
    #[arg(short = 'q', long, value_enum, default_value_t = BackgroundArg::Indirect)]
    background: BackgroundArg,
    /// Vertical illuminance measured at the camera, lux (used for DGP).
    #[arg(short = 'i', long)]
    illuminance: Option<f64>,
    /// Multiply DGP by the low-light factor below 1000 lx (evalglare -C l+).
    #[arg(long)]
    low_light: bool,
    /// Write the full report (sources and indices) as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a check picture (PNG, ...): sources coloured over the tone-mapped picture.
    /// With several pictures, a folder to write NAME_check.png files into.
    #[arg(short = 'c', long)]
    check: Option<PathBuf>,
    /// Radiance view options gathered from the command line.
    #[arg(long = "view-words", hide = true, default_value = "")]
    pub view_words: String,
}

fn parse_task(text: &str) -> Result<Task> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("--task {text}: expected X,Y,ANGLE (three numbers)"))?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) || v[2] <= 0.0 {
        bail!("--task {text}: expected X,Y,ANGLE with a positive opening angle in radians");
    }
    Ok(Task {
        x: v[0],
        y: v[1],
        angle: v[2],
    })
}

/// The picture's view: its VIEW line with the command line's options applied over it.
fn picture_view(img: &Image, path: &Path, words: &str) -> Result<View> {
    let base = match &img.view {
        Some(line) => Some(
            View::from_words(line, None)
                .with_context(|| format!("{}: unreadable VIEW line", path.display()))?,
        ),
        None => None,
    };
    if base.is_none() && words.trim().is_empty() {
        bail!(
            "{}: no VIEW line in the header; give the fisheye's view on the command line, \
             e.g. -vta -vh 180 -vv 180 (angular) or -vth -vh 180 -vv 180 (hemispherical)",
            path.display()
        );
    }
    let view = View::from_words(words, base)?;
    match view.kind {
        ViewType::Parallel => bail!(
            "{}: a parallel view has no field of view to evaluate",
            path.display()
        ),
        ViewType::Angular | ViewType::Hemispherical => {}
        other => eprintln!(
            "glare: warning: {} has a -vt{} view, not a fisheye: the evaluated field of view is \
             only what the picture covers",
            path.display(),
            other.letter()
        ),
    }
    Ok(view)
}

struct Evaluated {
    report: GlareReport,
    labels: Vec<u32>,
    geometry: PixelGeometry,
    image: Image,
}

fn evaluate_picture(path: &Path, args: &GlareArgs, opts: &GlareOptions) -> Result<Evaluated> {
    let image = io::read(path)?.image;
    let view = picture_view(&image, path, &args.view_words)?;
    let (w, h) = (image.width() as usize, image.height() as usize);
    let geometry = PixelGeometry::new(&view.projection()?, w, h);
    let k = image.cd_per_unit();
    let luminance: Vec<f64> = image
        .luminance_values()
        .with_context(|| format!("{}: no luminance", path.display()))?
        .into_iter()
        .map(|y| y * k)
        .collect();
    if view.kind == ViewType::Perspective {
        // Evalglare's check: a fisheye photograph labelled as a perspective view.
        let (cx, cy, r) = (w as f64 / 2.0, h as f64 / 2.0, (w + h) as f64 / 4.0);
        let corners: Vec<f64> = (0..w * h)
            .filter(|&i| ((i % w) as f64 - cx).hypot((i / w) as f64 - cy) > r)
            .map(|i| luminance[i])
            .collect();
        let dark = corners.iter().filter(|&&l| l < 7.0).count();
        if !corners.is_empty() && dark as f64 > 0.7 * corners.len() as f64 {
            bail!(
                "{}: the corners are black but the view is perspective: a fisheye picture needs \
                 -vta or -vth",
                path.display()
            );
        }
    }
    let (report, labels) =
        evaluate(&geometry, &luminance, opts).with_context(|| format!("{}", path.display()))?;
    Ok(Evaluated {
        report,
        labels,
        geometry,
        image,
    })
}

fn print_report(path: &Path, r: &GlareReport) {
    println!("{}", path.display());
    println!(
        "  vertical illuminance {:.1} lx, mean luminance {:.1} cd/m^2, max {:.4e} cd/m^2",
        r.vertical_illuminance, r.mean_luminance, r.max_luminance
    );
    if let Some(t) = r.task_luminance {
        println!("  task luminance {t:.1} cd/m^2");
    }
    println!(
        "  threshold {:.1} cd/m^2: {} source(s), {:.4} sr, mean {:.1} cd/m^2, direct {:.1} lx; background {:.1} cd/m^2",
        r.threshold,
        r.sources.len(),
        r.indices.source_solid_angle,
        r.indices.source_luminance,
        r.indices.direct_illuminance,
        r.indices.background_luminance
    );
    if !r.sources.is_empty() {
        println!("     #   pixels   x       y        L cd/m^2    omega sr   P      angle");
        for (i, s) in r.sources.iter().enumerate() {
            println!(
                "  {:>4} {:>8} {:>7.1} {:>7.1} {:>12.1} {:>10.6} {:>6.2} {:>6.1}{}",
                i + 1,
                s.source.pixels,
                s.source.centroid[0],
                s.source.centroid[1],
                s.source.luminance,
                s.source.solid_angle,
                s.position_index,
                s.angle_from_view,
                if s.source.peak { "  peak" } else { "" }
            );
        }
    }
    let i = &r.indices;
    println!(
        "  DGP {:.3}  DGI {:.2}  UGR {:.2}  VCP {:.1}  CGI {:.2}  Lveil {:.2} cd/m^2",
        i.dgp, i.dgi, i.ugr, i.vcp, i.cgi, i.veiling_luminance
    );
    for n in &r.notes {
        println!("  note: {n}");
    }
}

fn write_check(e: &Evaluated, opts: &GlareOptions, path: &Path) -> Result<()> {
    let display = Display::default();
    let (mut mapped, _) = histogram_adjust(&e.image, &Options::human(), &display)?;
    prepare_for_srgb_writer(&mut mapped, display.transfer);
    let mut rgb = mapped;
    if rgb.channels() != Channels::Rgb {
        let (w, h) = (rgb.width(), rgb.height());
        let c = rgb.channels().count();
        let data: Vec<f32> = rgb
            .data()
            .chunks_exact(c)
            .flat_map(|p| {
                if c >= 3 {
                    [p[0], p[1], p[2]]
                } else {
                    [p[0]; 3]
                }
            })
            .collect();
        rgb = Image::from_data(w, h, Channels::Rgb, data)?;
        rgb.colorimetry = Colorimetry::srgb();
    }
    let n = e.labels.len();
    let valid: Vec<bool> = (0..n).map(|k| e.geometry.is_valid(k)).collect();
    let task: Vec<bool> = match opts.task {
        Some(t) => {
            let centre = e
                .geometry
                .direction_at(t.x.floor() + 0.5, t.y.floor() + 0.5);
            let c = (t.angle / 2.0).cos();
            (0..n)
                .map(|k| {
                    centre.is_some_and(|d| {
                        let p = e.geometry.direction(k);
                        p[0] * d[0] + p[1] * d[1] + p[2] * d[2] >= c
                    })
                })
                .collect()
        }
        None => vec![false; n],
    };
    check_picture(rgb.data_mut(), &e.labels, &task, &valid);
    io::write(path, &rgb, &WriteSpec::for_path(path, None, None)?)
        .with_context(|| format!("cannot write {}", path.display()))
}

fn check_path(args: &GlareArgs, picture: &Path) -> Option<PathBuf> {
    let check = args.check.as_ref()?;
    if args.pictures.len() == 1 {
        return Some(check.clone());
    }
    let stem = picture
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Some(check.join(format!("{stem}_check.png")))
}

/// Run `candela glare`.
pub fn run(args: GlareArgs) -> Result<()> {
    let with_task = args.task.is_some();
    let opts = GlareOptions {
        threshold: Threshold::from_factor(args.threshold, with_task),
        task: args.task.as_deref().map(parse_task).transpose()?,
        search_angle: args.search_angle,
        peak_limit: (!args.no_peaks).then_some(args.peak),
        background: match args.background {
            BackgroundArg::Indirect => Background::Indirect,
            BackgroundArg::Mean => Background::MeanOutsideSources,
            BackgroundArg::Total => Background::Total,
        },
        measured_illuminance: args.illuminance,
        low_light_correction: args.low_light,
    };
    if !(args.search_angle > 0.0 && args.search_angle < std::f64::consts::PI) {
        bail!(
            "--search-angle {}: expected an angle in radians between 0 and pi",
            args.search_angle
        );
    }
    if let Some(dir) = args.check.as_ref().filter(|_| args.pictures.len() > 1) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let several = args.pictures.len() > 1;
    let bar = if several {
        let b = ProgressBar::new(args.pictures.len() as u64);
        b.set_style(ProgressStyle::with_template(
            "glare {bar:30} {pos}/{len} {msg}",
        )?);
        b
    } else {
        ProgressBar::hidden()
    };
    let mut reports = Vec::new();
    if several {
        println!(
            "{:<40} {:>10} {:>6} {:>7} {:>7} {:>6} {:>7} {:>7}",
            "picture", "Ev lx", "DGP", "DGI", "UGR", "VCP", "CGI", "sources"
        );
    }
    for path in &args.pictures {
        bar.set_message(path.display().to_string());
        let e = evaluate_picture(path, &args, &opts)?;
        if let Some(check) = check_path(&args, path) {
            write_check(&e, &opts, &check)?;
        }
        if several {
            let i = &e.report.indices;
            bar.suspend(|| {
                println!(
                    "{:<40} {:>10.1} {:>6.3} {:>7.2} {:>7.2} {:>6.1} {:>7.2} {:>7}",
                    path.display(),
                    e.report.vertical_illuminance,
                    i.dgp,
                    i.dgi,
                    i.ugr,
                    i.vcp,
                    i.cgi,
                    e.report.sources.len()
                )
            });
        } else {
            print_report(path, &e.report);
        }
        reports.push((path.clone(), e.report));
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(json) = &args.json {
        let doc: Vec<serde_json::Value> = reports
            .iter()
            .map(|(p, r)| {
                let mut v = serde_json::to_value(r).expect("reports serialise");
                v["picture"] = serde_json::Value::String(p.display().to_string());
                v
            })
            .collect();
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        io::write_bytes(json, text.as_bytes())
            .with_context(|| format!("cannot write {}", json.display()))?;
    }
    Ok(())
}
