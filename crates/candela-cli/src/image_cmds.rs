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
    /// Write a gain-map JPEG (ISO 21496-1 + Adobe hdrgm XMP + MPF): an SDR base that
    /// every viewer shows and a gain map that restores the HDR on HDR screens.
    #[arg(long)]
    gain_map: bool,
    /// SDR base of --gain-map: histogram, human, reinhard, reinhard-local, drago, durand.
    #[arg(long, default_value = "histogram")]
    op: String,
    /// Gain-map channels, 1 (luminance) or 3 (per colour).
    #[arg(long, default_value_t = 3)]
    gain_map_channels: u8,
    /// Gain-map downscale factor (1: full resolution).
    #[arg(long, default_value_t = 1)]
    gain_map_scale: u32,
    /// Gamma of the stored gain-map values.
    #[arg(long, default_value_t = 1.0)]
    gain_map_gamma: f64,
    /// Largest boost over the SDR base, in stops (brighter pixels clip).
    #[arg(long, default_value_t = candela_display::gainmap::MAX_BOOST_STOPS)]
    max_boost: f64,
    /// cd/m² of SDR white (HDR value 1.0) for gain-map output (ITU-R BT.2408: 203).
    #[arg(long, default_value_t = candela_image::ldr::gainmap::SDR_WHITE_BT2408)]
    sdr_white: f64,
    /// Reading a gain-map JPEG: the display headroom in stops (default: the file's
    /// maximum, the full HDR rendition; 0 gives the SDR base).
    #[arg(long)]
    headroom: Option<f64>,
    /// Write a 16-bit HDR PNG with a cICP chunk: pq (absolute cd/m²) or hlg.
    #[arg(long, value_parser = ["pq", "hlg"])]
    hdr: Option<String>,
    /// Peak luminance in cd/m² of --hdr output; brighter pixels are scaled down to it.
    #[arg(long, default_value_t = 1000.0)]
    peak: f64,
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

/// The gain-map metadata of a JPEG file, when it has one, as JSON.
fn gain_map_json(path: &std::path::Path) -> Option<serde_json::Value> {
    use candela_image::ldr::gainmap;
    if path == std::path::Path::new("-") {
        return None;
    }
    let bytes = std::fs::read(path).ok()?;
    if candela_image::ldr::detect(&bytes) != Some(candela_image::ldr::LdrFormat::Jpeg) {
        return None;
    }
    Some(match gainmap::parse(&bytes) {
        Ok(None) => return None,
        Ok(Some(f)) => {
            let i = f.info;
            let m = i.metadata;
            json!({
                "source": format!("{:?}", i.source),
                "iso_21496_1": i.has_iso, "xmp_hdrgm": i.has_xmp,
                "located_by": format!("{:?}", i.locator),
                "offset": i.offset, "length": i.length,
                "gain_map_min_log2": m.gain_map_min, "gain_map_max_log2": m.gain_map_max,
                "gamma": m.gamma, "offset_sdr": m.offset_sdr, "offset_hdr": m.offset_hdr,
                "hdr_capacity_min_log2": m.hdr_capacity_min, "hdr_capacity_max_log2": m.hdr_capacity_max,
                "multichannel": m.multichannel, "use_base_colour_space": m.use_base_colour_space,
                "sdr_white_cd_m2": i.sdr_white, "sdr_white_recorded": i.sdr_white_recorded,
                "note": f.note,
            })
        }
        Err(e) => json!({"error": e.to_string()}),
    })
}

fn info_one(path: &std::path::Path, as_json: bool) -> Result<()> {
    let d = io::read(path)?;
    let img = &d.image;
    let s = stats::stats(img)?;
    let gain_map = gain_map_json(path);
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
                "gain_map": gain_map,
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
    if let Some(g) = &gain_map {
        println!("  gain map");
        if let Some(map) = g.as_object() {
            for (k, v) in map {
                println!("    {k:<24} {v}");
            }
        }
    }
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
    if args.gain_map && args.hdr.is_some() {
        bail!("--gain-map writes a JPEG and --hdr a PNG: choose one");
    }
    let mut spec = WriteSpec::for_path(
        &args.output,
        args.format.as_deref(),
        args.compression.as_deref(),
    )?;
    if args.gain_map && spec.format != Format::Jpeg {
        bail!("--gain-map writes a JPEG: name the output .jpg");
    }
    if args.hdr.is_some() && spec.format != Format::Png {
        bail!("--hdr writes a 16-bit PNG with cICP: name the output .png");
    }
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
    if spec.format == Format::Radiance
        && starts_radiance
        && calibration.is_none()
        && args.headroom.is_none()
    {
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
    let mut img: Image = match args.headroom {
        Some(h) => {
            candela_image::ldr::gainmap::decode_hdr(&bytes, Some(h))
                .map_err(|e| e.in_file(&args.input))?
                .0
        }
        None => {
            io::decode(&bytes)
                .map_err(|e| e.in_file(&args.input))?
                .image
        }
    };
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
    if args.gain_map {
        let (exif, xmp) = user_metadata(&bytes);
        let opts = candela_display::gainmap::GainMapOptions {
            quality: args.quality.unwrap_or(95),
            map_quality: args.quality.unwrap_or(95),
            channels: args.gain_map_channels,
            scale: args.gain_map_scale,
            gamma: args.gain_map_gamma,
            sdr_white: args.sdr_white,
            operator: candela_display::gainmap::SdrOperator::by_name(&args.op)?,
            max_boost_stops: args.max_boost,
            exif,
            xmp,
            ..Default::default()
        };
        let enc = candela_display::gainmap::encode(&img, &opts)
            .with_context(|| format!("cannot make a gain-map JPEG of {}", args.input.display()))?;
        io::write_bytes(&args.output, &enc.bytes)
            .with_context(|| format!("cannot write {}", args.output.display()))?;
        return Ok(());
    }
    if let Some(t) = &args.hdr {
        use candela_display::hdr_png::{self, HdrTransfer};
        let transfer = if t == "pq" {
            HdrTransfer::Pq
        } else {
            HdrTransfer::Hlg
        };
        let png = hdr_png::encode(&img, transfer, args.peak)
            .with_context(|| format!("cannot make an HDR PNG of {}", args.input.display()))?;
        io::write_bytes(&args.output, &png)
            .with_context(|| format!("cannot write {}", args.output.display()))?;
        return Ok(());
    }
    io::write(&args.output, &img, &spec)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    Ok(())
}

/// The Exif payload and XMP packet of a JPEG input, kept in a gain-map JPEG made of it.
fn user_metadata(bytes: &[u8]) -> (Option<Vec<u8>>, Option<String>) {
    use candela_image::ldr::gainmap::container;
    if candela_image::ldr::detect(bytes) != Some(candela_image::ldr::LdrFormat::Jpeg) {
        return (None, None);
    }
    let Ok(segs) = container::segments(bytes, 0) else {
        return (None, None);
    };
    let b = container::blocks(bytes, &segs);
    (
        b.exif.map(|e| e.1),
        b.xmp
            .first()
            .map(|x| String::from_utf8_lossy(&x.1).into_owned()),
    )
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
