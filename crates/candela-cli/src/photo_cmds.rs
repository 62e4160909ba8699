//! `candela merge` and `candela response`: bracketed LDR exposures in, an HDR image or a
//! camera response curve out (candela-photo does the work).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use candela_color::RgbSpace;
use candela_image::io::{self, WriteSpec};
use candela_image::Colorimetry;
use candela_photo::align::{align, AlignOptions};
use candela_photo::calibrate::{self, Measurement, SATURATION_CAMERA_CONSTANT};
use candela_photo::exposure::{self, Source};
use candela_photo::flare::{deflare, FlareOptions};
use candela_photo::ghost::{deghost, GhostOptions};
use candela_photo::response::{self, Method, Response};
use candela_photo::{frame, Frame};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;

/// Where the exposures and times come from (shared by both commands).
#[derive(Debug, Args)]
pub struct BracketArgs {
    /// Bracketed exposures: 8- or 16-bit PNG, JPEG or TIFF of one scene (may be left
    /// out with --list, which then names them).
    images: Vec<PathBuf>,
    /// Exposure list: one 'file seconds' line per image (file names relative to the
    /// list). Without it, times come from each file's Exif block.
    #[arg(long, value_name = "FILE")]
    list: Option<PathBuf>,
    /// The list's numbers are 1/seconds, as in OpenCV's sample list.txt.
    #[arg(long, requires = "list")]
    list_inverse: bool,
    /// No exposure data: assume the images are S stops apart (ordered by brightness).
    #[arg(long, value_name = "S", conflicts_with = "list")]
    stops: Option<f64>,
    /// Skip alignment (tripod shots).
    #[arg(long)]
    no_align: bool,
}

/// Options of `candela merge`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:
  candela merge a.jpg b.jpg c.jpg -o scene.hdr            (times from Exif)
  candela merge --list times.txt -o scene.exr --deghost
  candela merge *.png --stops 2 --response camera.rsp -o scene.tif --calibrate 120,80,350")]
pub struct MergeArgs {
    #[command(flatten)]
    bracket: BracketArgs,
    /// Output HDR image (.hdr, .exr, .tif LogLuv, .pfm).
    #[arg(short, long)]
    output: PathBuf,
    /// Use this camera response (.rsp, from `candela response` or hdrgen) instead of
    /// recovering one.
    #[arg(long, value_name = "FILE", conflicts_with = "calibrate_response")]
    response: Option<PathBuf>,
    /// Recover the response with this method: auto (default: per channel the best of a
    /// polynomial and splines of several sizes by cross-validation), mitsunaga, spline,
    /// debevec, robertson.
    #[arg(long, value_name = "METHOD")]
    calibrate_response: Option<String>,
    /// Also save the recovered response to this .rsp file.
    #[arg(long, value_name = "FILE")]
    save_response: Option<PathBuf>,
    /// Re-estimate the exposure ratios while fitting (Mitsunaga-Nayar; on with --stops).
    #[arg(long)]
    refine_exposures: bool,
    /// Replace regions that move between exposures by one well-exposed frame.
    #[arg(long)]
    deghost: bool,
    /// Estimate the lens point-spread function and subtract the scattered light.
    #[arg(long)]
    deflare: bool,
    /// Absolute calibration: X,Y,LUM (cd/m² measured at pixel X,Y), X,Y,W,H,LUM (mean
    /// over a rectangle), or 'exif' (from ISO, aperture and time with --camera-constant;
    /// with --list or --stops the Exif exposures still set the scale, and a set whose
    /// list or stops contradict its Exif data by more than half a stop is refused).
    #[arg(long, value_name = "SPEC")]
    calibrate: Option<String>,
    /// cd/m² per unit of merged value for --calibrate exif (ISO 12232 saturation: 1.2).
    #[arg(long, default_value_t = SATURATION_CAMERA_CONSTANT)]
    camera_constant: f64,
    /// Apply a camera colour calibration to the merged picture (`candela calibrate
    /// chart`'s .cal or JSON, or a Radiance macbethcal .cal file): tone curves, then the
    /// colour matrix, as `candela convert --calibration`; after --deghost and --deflare,
    /// before --calibrate and --primaries. A JSON file also labels the result with its
    /// working space.
    #[arg(long, value_name = "FILE")]
    calibration: Option<PathBuf>,
    /// Output primaries (an RGB space name: srgb, radiance, rec2020, ... or xyz);
    /// default: those of the exposures (sRGB), or the working space of a JSON
    /// --calibration.
    #[arg(long)]
    primaries: Option<String>,
    /// Format-specific encoding (as for `candela convert`).
    #[arg(long)]
    compression: Option<String>,
}

/// Options of `candela response`.
#[derive(Debug, Args)]
pub struct ResponseArgs {
    #[command(flatten)]
    bracket: BracketArgs,
    /// Output response file (.rsp: per channel R, G, B a line 'N c0 ... cN').
    #[arg(short, long)]
    output: PathBuf,
    /// Method: auto (per channel the best of a polynomial and splines of several sizes
    /// by cross-validation), mitsunaga, spline, debevec, robertson.
    #[arg(long, default_value = "auto")]
    method: String,
    /// Re-estimate the exposure ratios while fitting (on with --stops).
    #[arg(long)]
    refine_exposures: bool,
    /// Also draw the curves to this PNG.
    #[arg(long, value_name = "PNG")]
    plot: Option<PathBuf>,
}

fn bar(len: u64) -> ProgressBar {
    ProgressBar::new(len).with_style(
        ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    )
}

/// Frames sorted darkest first, their alignment shifts, and whether the exposures were
/// only assumed (--stops).
type Bracket = (Vec<Frame>, Vec<(i32, i32)>, bool);

/// Load, time, sort and align a bracket.
fn load_bracket(b: &BracketArgs, progress: &ProgressBar) -> Result<Bracket> {
    let list = match &b.list {
        Some(l) => Some(exposure::read_list(l, b.list_inverse)?),
        None => None,
    };
    let paths: Vec<PathBuf> = if b.images.is_empty() {
        match &list {
            Some(l) => l.iter().map(|(p, _)| p.clone()).collect(),
            None => bail!("no exposures given: name the image files, or give --list FILE"),
        }
    } else {
        b.images.clone()
    };
    if paths.len() < 2 {
        bail!(
            "{} exposure given; a bracket needs at least two images of the same scene",
            paths.len()
        );
    }
    progress.set_message(format!("reading {} exposures", paths.len()));
    let mut frames = frame::load_all(&paths)?;
    progress.inc(1);
    let source = match (list, b.stops) {
        (Some(l), _) => Source::List(l),
        (None, Some(s)) => Source::Stops(s),
        (None, None) => Source::Exif,
    };
    exposure::prepare(&mut frames, &source)?;
    let shifts = if b.no_align {
        vec![(0, 0); frames.len()]
    } else {
        progress.set_message("aligning (median threshold bitmaps)");
        align(&frames, &AlignOptions::default())
    };
    progress.inc(1);
    Ok((frames, shifts, b.stops.is_some()))
}

fn target_primaries(name: &str) -> Result<Colorimetry> {
    if name.eq_ignore_ascii_case("xyz") {
        Ok(Colorimetry::Xyz)
    } else {
        Ok(Colorimetry::from_space(&RgbSpace::by_name(name)?))
    }
}

/// `candela merge`.
pub fn merge(a: MergeArgs) -> Result<()> {
    // Refuse a bad output name or option before any work.
    let spec = WriteSpec::for_path(&a.output, None, a.compression.as_deref())?;
    let target = a.primaries.as_deref().map(target_primaries).transpose()?;
    let measurement = match a.calibrate.as_deref() {
        None => None,
        Some(s) if s.eq_ignore_ascii_case("exif") => None,
        Some(s) => Some(Measurement::parse(s)?),
    };
    let method = Method::from_name(a.calibrate_response.as_deref().unwrap_or("auto"))?;
    let given = a.response.as_deref().map(Response::load).transpose()?;
    let correction = match &a.calibration {
        Some(path) => Some(crate::calibrate_cmds::load_correction(path)?),
        None => None,
    };

    let progress = bar(6);
    let (frames, shifts, assumed) = load_bracket(&a.bracket, &progress)?;
    let from_exif = a
        .calibrate
        .as_deref()
        .is_some_and(|s| s.eq_ignore_ascii_case("exif"));
    if from_exif {
        // Whatever gave the merge its exposures (Exif, --list, --stops), the absolute
        // scale comes from the Exif data: refuse files without it before any work.
        calibrate::check_exif(&frames)?;
    }
    progress.set_message("camera response");
    let (resp, exposures, described) = match given {
        Some(r) => {
            let name = a
                .response
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default();
            (
                r,
                frames.iter().map(|f| f.exposure).collect::<Vec<_>>(),
                name,
            )
        }
        None => {
            let cal = response::recover(&frames, &shifts, method, a.refine_exposures || assumed)?;
            let d = cal.describe();
            (cal.response, cal.exposures, d)
        }
    };
    progress.inc(1);
    progress.set_message("merging");
    let mut img = candela_photo::merge::merge(&frames, &shifts, &resp, &exposures)?;
    progress.inc(1);
    let mut notes = Vec::new();
    if a.deghost {
        progress.set_message("removing ghosts");
        let g = deghost(
            &mut img,
            &frames,
            &shifts,
            &resp,
            &exposures,
            &GhostOptions::default(),
        )?;
        notes.push(format!(
            "deghost: {} regions, {} pixels from single frames",
            g.regions, g.pixels
        ));
    }
    if a.deflare {
        progress.set_message("removing lens flare");
        let psf = deflare(&mut img, &FlareOptions::default())?;
        notes.push(format!(
            "deflare: PSF k={:.4e} / r^{:.2} ({}), {:.2} % of the light removed",
            psf.k,
            psf.p,
            if psf.fitted {
                "exponent fitted"
            } else {
                "exponent 2: the image does not show the fall-off"
            },
            100.0 * psf.removed
        ));
    }
    progress.inc(1);
    if let (Some((corr, space)), Some(path)) = (&correction, &a.calibration) {
        corr.apply_image(&mut img)?;
        if let Some(space) = space {
            img.colorimetry = Colorimetry::from_space(space);
        }
        notes.push(format!("colour calibration: {}", path.display()));
    }
    if let Some(m) = &measurement {
        calibrate::calibrate_to(&mut img, m)?;
    } else if from_exif {
        calibrate::calibrate_from_exif(&mut img, &frames, &exposures, a.camera_constant)?;
    }
    if let Some(t) = target {
        img.convert_colorimetry(t)?;
    }
    let argv: Vec<String> = std::env::args().collect();
    img.header.push(argv.join(" "));
    for (f, (e, s)) in frames.iter().zip(exposures.iter().zip(&shifts)) {
        img.header.push(format!(
            "EXPOSURE_INPUT= {} {:.6e} shift {} {}",
            f.path.display(),
            e,
            s.0,
            s.1
        ));
    }
    img.header.push(format!("RESPONSE= {described}"));
    img.header.extend(notes.iter().cloned());
    progress.set_message("writing");
    io::write(&a.output, &img, &spec)
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    // Only after the image: a failed merge leaves no files behind.
    if let Some(p) = &a.save_response {
        resp.save(p)?;
    }
    progress.finish_and_clear();
    eprintln!(
        "merged {} exposures ({} .. {} s) into {} ({} x {}, response {}{})",
        frames.len(),
        frames[0].exposure,
        frames[frames.len() - 1].exposure,
        a.output.display(),
        img.width(),
        img.height(),
        described,
        if notes.is_empty() {
            String::new()
        } else {
            format!("; {}", notes.join("; "))
        }
    );
    Ok(())
}

/// `candela response`.
pub fn response(a: ResponseArgs) -> Result<()> {
    let method = Method::from_name(&a.method)?;
    let progress = bar(3);
    let (frames, shifts, assumed) = load_bracket(&a.bracket, &progress)?;
    progress.set_message(format!("{} response", method.name()));
    let cal = response::recover(&frames, &shifts, method, a.refine_exposures || assumed)?;
    progress.inc(1);
    progress.finish_and_clear();
    cal.response.save(&a.output)?;
    if let Some(png) = &a.plot {
        plot(&cal.response, png)?;
    }
    eprintln!(
        "{} response from {} exposures written to {}{}",
        cal.describe(),
        frames.len(),
        a.output.display(),
        a.plot
            .as_ref()
            .map(|p| format!(" (plot {})", p.display()))
            .unwrap_or_default()
    );
    Ok(())
}

/// Draw the R, G, B curves (relative irradiance against normalised code, log scale).
fn plot(r: &Response, path: &Path) -> Result<()> {
    crate::chart::register_font()?;
    let temp = io::temp_path(path);
    let drawn = draw(r, &temp);
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&temp);
        return Err(e);
    }
    Ok(io::commit_temp(&temp, path)?)
}

fn draw(r: &Response, file: &Path) -> Result<()> {
    let root = BitMapBackend::new(file, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let mut chart = ChartBuilder::on(&root)
        .margin(20)
        .caption(
            format!("Camera response ({})", r.method.name()),
            ("sans-serif", 24),
        )
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, (1e-4..1.0).log_scale())
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc("normalised code M")
        .y_desc("relative irradiance f(M)")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    let colours = [
        RGBColor(210, 40, 40),
        RGBColor(40, 160, 60),
        RGBColor(40, 80, 210),
    ];
    for (c, (curve, name)) in r.curves.iter().zip(["R", "G", "B"]).enumerate() {
        let colour = colours[c];
        let pts: Vec<(f64, f64)> = (1..=255)
            .map(|i| {
                let m = i as f64 / 255.0;
                (m, curve.eval(m).max(1e-4))
            })
            .collect();
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    root.present()
        .map_err(|e| anyhow!("cannot write {}: {e}", file.display()))?;
    Ok(())
}
