//! `candela calibrate chart`: colour calibration of a camera from a photographed Macbeth
//! ColorChecker (course notes "Measurement", App. A; Radiance's `macbethcal`), over
//! [`candela_photo::chart`]; and the reader of its `.cal` and JSON files that
//! `candela convert --calibration` uses.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use candela_color::{illuminant, Mat3, RgbSpace};
use candela_image::io::{self, WriteSpec};
use candela_photo::chart::{self, Corners, Correction, Fit, PatchSample};
use candela_photo::chart_detect;
use clap::{Args, Subcommand};
use serde_json::{json, Value};

/// Subcommands of `candela calibrate`.
#[derive(Debug, Subcommand)]
pub enum CalibrateCommand {
    /// Fit tone curves and a colour matrix to a photographed Macbeth ColorChecker
    /// (classic 24 patches) and write them as a `macbethcal`-style `.cal` file.
    Chart(ChartArgs),
}

/// Options of `candela calibrate chart`.
#[derive(Debug, Args)]
pub struct ChartArgs {
    /// The chart photograph: a linear HDR picture (.hdr, .exr, .tif, .pfm, ...) or a
    /// PNG/JPEG (decoded to linear values).
    photo: PathBuf,
    /// Chart corners in pixels, `xul,yul,xur,yur,xll,yll,xlr,ylr`: upper left (dark skin),
    /// upper right (bluish green), lower left (white), lower right (black), with y
    /// measured from the bottom of the picture (as `macbethcal -p`). Without it the
    /// chart is detected automatically (and refused when detection is unsure).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        value_name = "X,Y,..."
    )]
    corners: Vec<f64>,
    /// Output `.cal` file (for `pcomb -f`, `candela convert --calibration`).
    #[arg(short, long)]
    output: PathBuf,
    /// Also write the curves, matrix and per-patch results as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also write a check picture (PNG, ...): per patch the photographed colour, the
    /// corrected colour and the reference side by side.
    #[arg(long)]
    check: Option<PathBuf>,
    /// Illuminant of the chart for the reference colours (E, D65, D50, A, F2, ...).
    #[arg(long, default_value = "E")]
    illuminant: String,
    /// Working RGB space of the corrected values (radiance, srgb, rec2020, acescg, ...).
    #[arg(long, default_value = "radiance")]
    space: String,
    /// Reference table instead of the built-in chart: 24 lines of CIE `x y Y` in chart
    /// order (Y relative to white).
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Channel value at or above which a pixel counts as clipped (default: 0.99 for a
    /// PNG or JPEG photograph, none for an HDR picture).
    #[arg(long)]
    clip: Option<f64>,
    /// Levenberg–Marquardt iterations of the CIEDE2000 refinement (0: the linear
    /// least-squares matrix, as macbethcal).
    #[arg(long, default_value_t = 30)]
    iterations: usize,
    /// Tone curves as macbethcal sets them (each channel onto the neutral patches'
    /// reference values), instead of curves tied to the matrix so that every neutral
    /// patch is reproduced exactly.
    #[arg(long)]
    macbethcal_curves: bool,
    /// Measured luminance of the chart's white patch in cd/m²: the correction then
    /// outputs Radiance units (W/sr/m², 179 lm/W) for pictures taken with the chart's
    /// camera settings, instead of relative values (white reflector Y = 1).
    #[arg(long)]
    luminance: Option<f64>,
    /// Print the per-patch table.
    #[arg(short, long)]
    verbose: bool,
}

/// Run a `candela calibrate` subcommand.
pub fn run(cmd: CalibrateCommand) -> Result<()> {
    match cmd {
        CalibrateCommand::Chart(args) => chart_cmd(args),
    }
}

fn chart_cmd(args: ChartArgs) -> Result<()> {
    let space = RgbSpace::by_name(&args.space)?;
    let refs = match &args.reference {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            chart::parse_xyy_table(&text, &space)
                .with_context(|| format!("reference table {}", path.display()))?
        }
        None => chart::references(&illuminant::by_name(&args.illuminant)?, &space)?,
    };
    let decoded = io::read(&args.photo).map_err(|e| e.in_file(&args.photo))?;
    let ldr = matches!(decoded.format, io::Format::Png | io::Format::Jpeg);
    let clip = args.clip.or_else(|| ldr.then_some(chart::LDR_CLIP_LEVEL));
    let img = decoded.image;
    let corners = if args.corners.is_empty() {
        let d = chart_detect::detect(&img)
            .with_context(|| format!("cannot find the chart in {}", args.photo.display()))?;
        let c = d.corners;
        eprintln!(
            "candela calibrate chart: detected chart, --corners {:.1},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1} \
             (confidence {:.2}, {} of 24 patches found, colour residual {:.3}, pitch {:.1} px)",
            c.ul[0], c.ul[1], c.ur[0], c.ur[1], c.ll[0], c.ll[1], c.lr[0], c.lr[1],
            d.confidence, d.found, d.residual, d.pitch
        );
        c
    } else {
        Corners::from_slice(&args.corners)?
    };
    let samples = chart::sample(&img, &corners, clip)
        .with_context(|| format!("cannot sample the chart in {}", args.photo.display()))?;
    let options = chart::FitOptions {
        iterations: args.iterations,
        curves: if args.macbethcal_curves {
            chart::CurveModel::Reference
        } else {
            chart::CurveModel::Consistent
        },
    };
    let fit = chart::fit(&samples, &refs, &space, &options)?;

    let argv: Vec<String> = std::env::args().collect();
    let comment = vec![
        "Color correction file computed by:".to_string(),
        format!("\t{}", argv.join(" ")),
        String::new(),
        format!(
            "Usage: pcomb -f {} uncorrected.hdr > corrected.hdr",
            args.output.display()
        ),
        format!(
            "   Or: candela convert --calibration {} uncorrected.hdr corrected.hdr",
            args.output.display()
        ),
    ];
    let scale = match args.luminance {
        Some(l) => chart::luminance_scale(&refs, &space, l)?,
        None => 1.0,
    };
    let output = fit.correction.scaled(scale);
    let cal = output.to_cal(&comment);
    io::write_bytes(&args.output, cal.as_bytes())
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    if let Some(path) = &args.json {
        let doc = report_json(&fit, &output, scale, &samples, &space, &args, &corners);
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        io::write_bytes(path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.check {
        let check = chart::check_image(&fit, &space, 64)?;
        let spec = WriteSpec::for_path(path, None, None)?;
        io::write(path, &check, &spec)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let (before, after) = fit.mean_delta_e();
    let (worst, worst_de) = fit.worst();
    let linear = fit
        .patches
        .iter()
        .filter(|p| !p.excluded)
        .map(|p| p.delta_e_linear)
        .sum::<f64>()
        / fit.patches.iter().filter(|p| !p.excluded).count().max(1) as f64;
    if args.verbose {
        eprintln!(
            "{:>2} {:<14} {:>9} {:>9} {:>9} {:>7} {:>7} {:>7}",
            "#", "patch", "R", "G", "B", "noise%", "dE00<", "dE00>"
        );
        for (i, (p, s)) in fit.patches.iter().zip(&samples).enumerate() {
            let noise = s.relative_noise();
            eprintln!(
                "{:>2} {:<14} {:>9.5} {:>9.5} {:>9.5} {:>7.2} {:>7.2} {:>7.2}{}",
                i + 1,
                p.name,
                p.measured[0],
                p.measured[1],
                p.measured[2],
                100.0 * noise.iter().cloned().fold(0.0, f64::max),
                p.delta_e_before,
                p.delta_e_after,
                if p.excluded {
                    "  (clipped, not fitted)"
                } else {
                    ""
                }
            );
        }
    }
    eprintln!(
        "candela calibrate chart: mean CIEDE2000 {before:.2} before, {linear:.2} after the \
         least-squares matrix, {after:.2} after refinement; worst patch {} ({}) {worst_de:.2}",
        worst + 1,
        fit.patches[worst].name
    );
    Ok(())
}

fn report_json(
    fit: &Fit,
    c: &Correction,
    scale: f64,
    samples: &[PatchSample],
    space: &RgbSpace,
    args: &ChartArgs,
    corners: &Corners,
) -> Value {
    let (before, after) = fit.mean_delta_e();
    let (worst, worst_de) = fit.worst();
    let patches: Vec<Value> = fit
        .patches
        .iter()
        .zip(samples)
        .enumerate()
        .map(|(i, (p, s))| {
            json!({
                "patch": i + 1,
                "name": p.name,
                "measured": p.measured,
                "std_dev": s.std_dev,
                "relative_noise": s.relative_noise(),
                "pixels": s.pixels,
                "kept": s.kept,
                "clipped_pixels": s.clipped,
                "excluded": p.excluded,
                "reference": p.reference,
                "corrected": p.corrected,
                "delta_e2000_before": p.delta_e_before,
                "delta_e2000_linear": p.delta_e_linear,
                "delta_e2000_after": p.delta_e_after,
            })
        })
        .collect();
    json!({
        "space": space.name(),
        "illuminant": if args.reference.is_some() { Value::Null } else { json!(args.illuminant) },
        "corners": [
            corners.ul[0], corners.ul[1], corners.ur[0], corners.ur[1],
            corners.ll[0], corners.ll[1], corners.lr[0], corners.lr[1]
        ],
        "corners_detected": args.corners.is_empty(),
        "curve_x": c.xa,
        "curve_y": c.ya,
        "matrix": c.matrix.0,
        "linear_matrix": fit.linear.matrix.0,
        "curve_model": if args.macbethcal_curves { "macbethcal" } else { "consistent" },
        "raw_scale": fit.raw_scale,
        "luminance_scale": scale,
        "white_luminance": args.luminance,
        "mean_delta_e2000_before": before,
        "mean_delta_e2000_after": after,
        "worst": {"patch": worst + 1, "name": fit.patches[worst].name, "delta_e2000": worst_de},
        "patches": patches,
    })
}

/// Read a correction written by `candela calibrate chart`: its JSON (with the working
/// space it was fitted in) or a `macbethcal`-style `.cal` file (ours or Radiance's,
/// read by the same parser as `candela tonemap -f`).
pub fn load_correction(path: &Path) -> Result<(Correction, Option<RgbSpace>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    if let Ok(doc) = serde_json::from_str::<Value>(&text) {
        let grid = |key: &str, rows: usize, cols: usize| -> Result<Vec<Vec<f64>>> {
            let v = doc
                .get(key)
                .and_then(Value::as_array)
                .filter(|a| a.len() == rows)
                .with_context(|| format!("{}: no {rows}-row '{key}'", path.display()))?;
            v.iter()
                .map(|r| {
                    r.as_array()
                        .filter(|a| a.len() == cols)
                        .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
                        .with_context(|| {
                            format!("{}: '{key}' needs rows of {cols} numbers", path.display())
                        })
                })
                .collect()
        };
        let (x, y, m) = (
            grid("curve_x", 3, 6)?,
            grid("curve_y", 3, 6)?,
            grid("matrix", 3, 3)?,
        );
        let mut corr = Correction {
            xa: [[0.0; 6]; 3],
            ya: [[0.0; 6]; 3],
            matrix: Mat3::IDENTITY,
        };
        for c in 0..3 {
            corr.xa[c].copy_from_slice(&x[c]);
            corr.ya[c].copy_from_slice(&y[c]);
            corr.matrix.0[c].copy_from_slice(&m[c]);
            if corr.xa[c]
                .windows(2)
                .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            {
                bail!("{}: curve_x row {c} is not increasing", path.display());
            }
        }
        let space = match doc.get("space").and_then(Value::as_str) {
            Some(name) => Some(RgbSpace::by_name(name)?),
            None => None,
        };
        return Ok((corr, space));
    }
    let cal = candela_tonemap::calibration::MacbethCalibration::parse(&text, path)?;
    Ok((
        Correction {
            xa: cal.xa,
            ya: cal.ya,
            matrix: cal.matrix,
        },
        None,
    ))
}
