//! `candela info`, `candela convert`, `candela compare`: HDR files in, facts and files out.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use candela_color::RgbSpace;
use std::io::{BufRead, Read, Write};

use candela_image::io::{self, Format, WriteSpec};
use candela_image::radiance::{self, StreamEdit};
use candela_image::{compare, stats, Adaptation, Channels, Colorimetry, Image};
use clap::Args;
use serde_json::json;

/// Options of `candela info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Image files (`-` for standard input).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Print one JSON object per file.
    #[arg(long)]
    json: bool,
}

/// Options of `candela convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input file (`-` for standard input).
    input: PathBuf,
    /// Output file (`-` for standard output, Radiance format).
    output: PathBuf,
    /// Output format (default: from the extension).
    #[arg(long)]
    format: Option<String>,
    /// Format-specific encoding: Radiance rle|flat|old; TIFF logluv|logluv24|logl16|float|
    /// half|uint16|uint8, and float|uint16|uint8 with -deflate (or -zip) or -lzw for a
    /// compressed file with a predictor (float-deflate, uint16-lzw, ...); OpenEXR
    /// [float-|half-]zip|piz|rle|zips|none; PFM little|big; PNG 8|16.
    #[arg(long)]
    compression: Option<String>,
    /// Multiply pixel values by this factor (recorded as EXPOSURE).
    #[arg(long, conflicts_with = "stops")]
    exposure: Option<f64>,
    /// Change exposure by this many stops (factor 2^S).
    #[arg(long, allow_negative_numbers = true)]
    stops: Option<f64>,
    /// LDR output (PNG, JPEG): scale so the 99th percentile of max(R, G, B) maps to 1.
    #[arg(long)]
    auto_exposure: bool,
    /// JPEG quality, 1..100.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=100))]
    quality: Option<u8>,
    /// Output colour channels: an RGB space name (radiance, srgb, rec2020, acescg, ...)
    /// or xyz. A `.xyze` output defaults to xyz. Without it the values are written
    /// unchanged, in the input's primaries (recorded where the format can; PFM cannot,
    /// and its readers assume sRGB).
    #[arg(long)]
    primaries: Option<String>,
    /// Chromatic adaptation between RGB spaces whose whites differ, so that neutrals
    /// stay neutral (Radiance's equal-energy white to sRGB's D65, ...): bradford,
    /// cat02, cat16, vonkries, sharp, xyz. Conversions to and from XYZ are colorimetric.
    #[arg(long, default_value = "bradford", conflicts_with = "absolute")]
    cat: String,
    /// Convert without white adaptation (the same XYZ on both sides: an equal-energy
    /// grey turns pink in sRGB).
    #[arg(long)]
    absolute: bool,
    /// Apply a camera colour calibration first (`candela calibrate chart`'s .cal or JSON,
    /// or a Radiance macbethcal .cal file): tone curves, then the colour matrix.
    #[arg(long)]
    calibration: Option<PathBuf>,
}

/// Options of `candela compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Reference image.
    reference: PathBuf,
    /// Test image.
    test: PathBuf,
    /// Exit with status 1 when the largest relative error exceeds this.
    #[arg(long)]
    max_rel: Option<f64>,
    /// CIEDE2000 threshold for the share of visibly different pixels.
    #[arg(long, default_value_t = 1.0)]
    delta_e: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn describe_colorimetry(c: &Colorimetry) -> String {
    match c {
        Colorimetry::Xyz => "CIE XYZ".into(),
        Colorimetry::Rgb {
            primaries: p,
            white: w,
        } => {
            let named = [
                "radiance",
                "srgb",
                "rec2020",
                "acescg",
                "aces2065-1",
                "display-p3",
                "adobe-rgb",
            ]
            .iter()
            .find(|n| Colorimetry::from_space(&RgbSpace::by_name(n).expect("known")).approx_eq(c))
            .map(|n| format!(" [{n}]"))
            .unwrap_or_default();
            format!(
                "R ({:.4}, {:.4}) G ({:.4}, {:.4}) B ({:.4}, {:.4}) white ({:.4}, {:.4}){named}",
                p[0][0], p[0][1], p[1][0], p[1][1], p[2][0], p[2][1], w[0], w[1]
            )
        }
    }
}

/// Run `candela info`.
pub fn info(args: InfoArgs) -> Result<()> {
    let mut failed = 0;
    for path in &args.files {
        match info_one(path, args.json) {
            Ok(()) => {}
            Err(e) => {
                eprintln!("candela: error: {e:#}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of {} files could not be read", args.files.len());
    }
    Ok(())
}

fn info_one(path: &std::path::Path, as_json: bool) -> Result<()> {
    let d = io::read(path)?;
    let img = &d.image;
    let s = stats::stats(img)?;
    if as_json {
        println!(
            "{}",
            json!({
                "file": path.display().to_string(),
                "format": d.format.name(),
                "encoding": d.encoding,
                "width": img.width(),
                "height": img.height(),
                "channels": format!("{:?}", img.channels()),
                "colorimetry": describe_colorimetry(&img.colorimetry),
                "colorimetry_source": d.colorimetry_source,
                "exposure": img.exposure,
                "photometric_scale_cd_m2": img.photometric_scale,
                "view": img.view,
                "pixel_aspect": img.pixel_aspect,
                "luminance_cd_m2": {"min": s.min, "min_positive": s.min_positive, "max": s.max, "mean": s.mean, "log_mean": s.log_mean},
                "dynamic_range_stops": s.dynamic_range_stops,
                "out_of_srgb_gamut_percent": s.out_of_srgb_gamut_percent,
                "header": img.header,
            })
        );
        return Ok(());
    }
    println!("{}: {} ({})", path.display(), d.format.name(), d.encoding);
    println!(
        "  size           {} x {}, {:?}",
        img.width(),
        img.height(),
        img.channels()
    );
    println!(
        "  colorimetry    {}",
        describe_colorimetry(&img.colorimetry)
    );
    println!("  primaries      {}", d.colorimetry_source);
    println!("  exposure       {}", img.exposure);
    println!(
        "  scale          {} cd/m² per unit Y",
        img.photometric_scale
    );
    if let Some(v) = &img.view {
        println!("  view           {v}");
    }
    if img.pixel_aspect != 1.0 {
        println!("  pixel aspect   {}", img.pixel_aspect);
    }
    println!(
        "  luminance      min {:.4e}  max {:.4e}  mean {:.4e}  log-mean {:.4e} cd/m²",
        s.min, s.max, s.mean, s.log_mean
    );
    println!(
        "  dynamic range  {:.2} stops (max / smallest positive)",
        s.dynamic_range_stops
    );
    println!(
        "  out of sRGB    {:.3} % of pixels",
        s.out_of_srgb_gamut_percent
    );
    if !img.header.is_empty() {
        println!("  header");
        for h in &img.header {
            println!("    {h}");
        }
    }
    Ok(())
}

/// Run `candela convert`.
pub fn convert(args: ConvertArgs) -> Result<()> {
    let factor = match (args.exposure, args.stops) {
        (Some(e), _) => Some(e),
        (_, Some(s)) => Some(2f64.powf(s)),
        _ => None,
    };
    if let Some(k) = factor {
        if !k.is_finite() || k <= 0.0 {
            bail!("exposure factor must be a positive number, got {k}");
        }
    }
    let xyze_ext = args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xyze"));
    let target = match args.primaries.as_deref() {
        Some(p) if p.eq_ignore_ascii_case("xyz") => Some(Colorimetry::Xyz),
        Some(p) => Some(Colorimetry::from_space(&RgbSpace::by_name(p)?)),
        None if xyze_ext => Some(Colorimetry::Xyz),
        None => None,
    };
    let argv: Vec<String> = std::env::args().collect();
    let provenance = argv.join(" ");
    let mut spec = WriteSpec::for_path(
        &args.output,
        args.format.as_deref(),
        args.compression.as_deref(),
    )?;
    spec.auto_exposure = args.auto_exposure;
    spec.quality = args.quality;
    let adaptation = if args.absolute {
        Adaptation::Absolute
    } else {
        Adaptation::Chromatic(candela_color::Cat::from_name(&args.cat)?)
    };
    if target.is_some_and(|t| !t.approx_eq(&Colorimetry::srgb()))
        && spec.format == candela_image::io::Format::Pfm
    {
        // PFM has no field for primaries: honour the explicit request and say so.
        eprintln!(
            "candela convert: PFM cannot record primaries; {} holds {} values (PFM readers assume sRGB)",
            args.output.display(),
            args.primaries.as_deref().unwrap_or("xyz")
        );
    }

    // Radiance to Radiance streams scanline by scanline: memory stays proportional to the
    // width, so pictures larger than memory convert.
    let mut input = open_input(&args.input)?;
    let starts_radiance = input
        .fill_buf()
        .map(candela_image::radiance::sniff)
        .with_context(|| format!("cannot read {}", args.input.display()))?;
    let calibration = match &args.calibration {
        Some(path) => Some(crate::calibrate_cmds::load_correction(path)?),
        None => None,
    };
    if spec.format == Format::Radiance && starts_radiance && calibration.is_none() {
        let edit = StreamEdit {
            exposure: factor.unwrap_or(1.0),
            target,
            adaptation,
            extra_header: vec![provenance],
        };
        let options = radiance::WriteOptions {
            encoding: io::radiance_encoding(spec.compression.as_deref())?,
            ..Default::default()
        };
        stream_to(&args.output, |w| {
            radiance::stream_convert(&mut input, w, &edit, &options)
        })
        .with_context(|| {
            format!(
                "cannot convert {} to {}",
                args.input.display(),
                args.output.display()
            )
        })?;
        return Ok(());
    }

    let mut bytes = Vec::new();
    input
        .read_to_end(&mut bytes)
        .with_context(|| format!("cannot read {}", args.input.display()))?;
    let d = io::decode(&bytes).map_err(|e| e.in_file(&args.input))?;
    let mut img: Image = d.image;
    if let Some((corr, space)) = &calibration {
        corr.apply_image(&mut img)?;
        if let Some(space) = space {
            img.colorimetry = Colorimetry::from_space(space);
        }
    }
    if let Some(k) = factor {
        img.apply_exposure(k);
    }
    if let Some(t) = target {
        if img.channels() == Channels::Y {
            bail!("a grey image has no colour channels to convert to other primaries");
        }
        img.convert_colorimetry_with(t, adaptation)?;
    }
    img.header.push(provenance);
    io::write(&args.output, &img, &spec)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    Ok(())
}

fn open_input(path: &std::path::Path) -> Result<Box<dyn BufRead>> {
    if path == std::path::Path::new("-") {
        return Ok(Box::new(std::io::BufReader::new(std::io::stdin())));
    }
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    Ok(Box::new(std::io::BufReader::with_capacity(1 << 16, f)))
}

/// Run a streaming writer into `target` atomically (temporary file, then rename), or
/// into stdout for `-`.
fn stream_to<T>(
    target: &std::path::Path,
    write: impl FnOnce(&mut dyn Write) -> candela_image::Result<T>,
) -> Result<T> {
    if target == std::path::Path::new("-") {
        let mut out = std::io::BufWriter::new(std::io::stdout().lock());
        return Ok(write(&mut out)?);
    }
    let temp = io::temp_path(target);
    let file = std::fs::File::create(&temp)
        .with_context(|| format!("cannot create {}", temp.display()))?;
    let mut out = std::io::BufWriter::with_capacity(1 << 16, file);
    let result = write(&mut out).map_err(anyhow::Error::from).and_then(|v| {
        let f = out.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        std::fs::rename(&temp, target)?;
        Ok(v)
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

/// Run `candela compare`; returns whether the threshold (if any) was met.
pub fn compare(args: CompareArgs) -> Result<bool> {
    let a = io::read(&args.reference)?.image;
    let b = io::read(&args.test)?.image;
    let c = compare::compare(&a, &b, args.delta_e)?;
    if args.json {
        println!(
            "{}",
            json!({
                "rmse": c.rmse, "max_abs": c.max_abs, "max_rel": c.max_rel,
                "mean_luminance_ratio": c.mean_luminance_ratio, "log_psnr_db": c.log_psnr_db,
                "over_delta_e_percent": c.over_delta_e_percent, "delta_e_threshold": c.delta_e_threshold,
            })
        );
    } else {
        println!("rmse                  {:.6e}", c.rmse);
        println!("max abs error         {:.6e}", c.max_abs);
        println!("max rel error         {:.6e}", c.max_rel);
        println!("mean luminance ratio  {:.6}", c.mean_luminance_ratio);
        println!("log-luminance PSNR    {:.2} dB", c.log_psnr_db);
        println!(
            "pixels over ΔE00 {}   {:.3} %",
            c.delta_e_threshold, c.over_delta_e_percent
        );
    }
    Ok(match args.max_rel {
        Some(x) => c.max_rel <= x,
        None => true,
    })
}
