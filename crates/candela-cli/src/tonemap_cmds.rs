//! `candela tonemap`: HDR picture in, picture for a display out.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use candela_color::{RgbSpace, Transfer};
use candela_image::io::{self, Format, WriteSpec};
use candela_image::ldr::{Codes8, Srgb8};
use candela_image::{Channels, Colorimetry, Image};
use candela_tonemap::calibration::MacbethCalibration;
use candela_tonemap::histogram_adjust;
use candela_tonemap::pixel_pass::RowScratch;
use candela_tonemap::{Constants, Display, DisplayRange, Options, Report};
use clap::{ArgAction, Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

/// The tone-mapping operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Operator {
    /// Histogram adjustment with human visibility (Ward Larson et al. 1997; seed App. F).
    Histogram,
    /// Ward 1994 contrast-based scale factor (Graphics Gems IV).
    Ward94,
    /// Reinhard et al. 2002 photographic tone reproduction, global (--key, --white).
    Reinhard,
    /// Reinhard et al. 2002 dodging and burning (--key, --phi, --epsilon).
    ReinhardLocal,
    /// Drago et al. 2003 adaptive logarithmic mapping (--bias).
    Drago,
    /// Durand and Dorsey 2002 bilateral base/detail (--contrast, --sigma-s, --sigma-r).
    Durand,
    /// Ferwerda et al. 1996 photopic/scotopic adaptation (--adaptation).
    Ferwerda,
    /// Fattal et al. 2002 gradient domain compression (--alpha, --beta).
    Fattal,
    /// Ashikhmin 2002 local adaptation by scale selection (--threshold).
    Ashikhmin,
    /// Pattanaik et al. 2000 visual adaptation, steady state (--adaptation).
    Pattanaik,
    /// Mantiuk et al. 2008 display adaptive tone mapping (--black, --ambient,
    /// --reflectivity, --ppd, --enhancement; peak from -u).
    Mantiuk08,
}

/// Which constants the histogram operator uses where the paper and pcond differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConstantSet {
    /// The paper's (veil share 0.087, Eq. 13 scotopic luminance on XYZ).
    Paper,
    /// Radiance 6 pcond's (veil share 0.08, its RGB scotopic fit, random pixel samples
    /// in the histogram).
    Radiance,
}

/// Options of `candela tonemap`.
///
/// The histogram operator's switches are pcond's: `-h` turns on every human-vision
/// effect, `-a -v -s -c` one each; `-l` or `-e` map linearly. Help is `--help` only,
/// because `-h` means "human".
#[derive(Debug, Args)]
#[command(disable_help_flag = true)]
pub struct TonemapArgs {
    /// Input HDR picture (any format `candela info` reads).
    input: PathBuf,
    /// Output: PNG/JPEG (display-encoded, 8-bit) or an HDR format holding linear
    /// display values (1 = the display's maximum), as pcond writes.
    output: PathBuf,
    /// Operator.
    #[arg(long, value_enum, default_value_t = Operator::Histogram)]
    op: Operator,
    /// All human-vision effects: acuity, veil, contrast sensitivity, colour (pcond -h).
    #[arg(short = 'h', action = ArgAction::SetTrue)]
    human: bool,
    /// Loss of visual acuity in dim regions (pcond -a).
    #[arg(short = 'a')]
    acuity: bool,
    /// Veiling glare from bright sources (pcond -v).
    #[arg(short = 'v')]
    veil: bool,
    /// Human contrast sensitivity ceiling instead of the linear one (pcond -s).
    #[arg(short = 's')]
    sensitivity: bool,
    /// Loss of colour vision in mesopic and scotopic light (pcond -c).
    #[arg(short = 'c')]
    colour: bool,
    /// Weight the adaptation histogram toward the centre of the view (pcond -w).
    #[arg(short = 'w')]
    centre_weighted: bool,
    /// Linear mapping with the scale chosen from the mean adaptation (pcond -l).
    #[arg(short = 'l')]
    linear: bool,
    /// Fixed linear scale: a factor, or +S / -S stops (pcond -e; implies -l).
    #[arg(short = 'e', allow_hyphen_values = true)]
    exposure: Option<String>,
    /// Display maximum luminance Ldmax, cd/m² (pcond -u).
    #[arg(short = 'u', default_value_t = 100.0)]
    ld_max: f64,
    /// Display dynamic range Ldmax/Ldmin (pcond -d).
    #[arg(short = 'd', default_value_t = 100.0)]
    ld_dyn: f64,
    /// Display primaries and white as 8 numbers: xr yr xg yg xb yb xw yw (pcond -p).
    #[arg(short = 'p', num_args = 8, value_names = ["XR", "YR", "XG", "YG", "XB", "YB", "XW", "YW"], conflicts_with = "display")]
    primaries: Option<Vec<f64>>,
    /// Device colour correction computed by Radiance's macbethcal (pcond -f): replaces
    /// the conversion to the display primaries.
    #[arg(short = 'f', conflicts_with = "primaries")]
    calibration: Option<PathBuf>,
    /// Display colour space by name (srgb, displayp3, rec2020, adobergb, radiance, ...).
    #[arg(long, default_value = "srgb")]
    display: String,
    /// Display gamma instead of the sRGB curve for PNG/JPEG output.
    #[arg(long)]
    gamma: Option<f64>,
    /// Write the mapping function (world cd/m², display cd/m², one pair a line) here
    /// (pcond -x).
    #[arg(short = 'x')]
    mapping: Option<PathBuf>,
    /// Constants where the paper and pcond differ (see docs/tonemap.md).
    #[arg(long, value_enum, default_value_t = ConstantSet::Paper)]
    constants: ConstantSet,
    /// JPEG quality, 1..100.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=100))]
    quality: Option<u8>,
    /// Print what was done (foveal size, histogram, skipped steps, mapping) on stderr.
    #[arg(long)]
    verbose: bool,
    /// Print help.
    #[arg(long, action = ArgAction::Help)]
    help: Option<bool>,
    #[command(flatten)]
    classic: Box<ClassicArgs>,
}

/// Parameters of the classic operators (each defaults to its paper's value).
#[derive(Debug, Args)]
pub struct ClassicArgs {
    /// Colour saturation exponent s in C_out = (C_in / L_in)^s L_out (default 1;
    /// fattal 0.5).
    #[arg(long)]
    saturation: Option<f64>,
    /// World (pattanaik: cone) adaptation luminance in cd/m² (ward94, ferwerda,
    /// pattanaik; default: log-mean luminance; mantiuk08: the scene adaptation at which
    /// its contrasts are judged, default each contrast's background).
    #[arg(long)]
    adaptation: Option<f64>,
    /// Key value a (reinhard, reinhard-local; default 0.18).
    #[arg(long)]
    key: Option<f64>,
    /// Lwhite in units of the key-scaled luminance (reinhard; default: the largest).
    #[arg(long)]
    white: Option<f64>,
    /// Sharpening phi (reinhard-local; default 8).
    #[arg(long)]
    phi: Option<f64>,
    /// Activity threshold epsilon (reinhard-local; default 0.05).
    #[arg(long)]
    epsilon: Option<f64>,
    /// Bias b (drago; default 0.85).
    #[arg(long)]
    bias: Option<f64>,
    /// Target base contrast (durand; default 5).
    #[arg(long)]
    contrast: Option<f64>,
    /// Spatial sigma in pixels (durand; default 2% of the larger side).
    #[arg(long)]
    sigma_s: Option<f64>,
    /// Range sigma in log10 units (durand; default 0.4).
    #[arg(long)]
    sigma_r: Option<f64>,
    /// Alpha as a multiple of the mean gradient (fattal; default 0.1).
    #[arg(long)]
    alpha: Option<f64>,
    /// Gradient attenuation exponent beta (fattal; default 0.85).
    #[arg(long)]
    beta: Option<f64>,
    /// Scale-selection threshold (ashikhmin; default 0.5).
    #[arg(long)]
    threshold: Option<f64>,
    /// Display black level in cd/m² (mantiuk08; default Ldmax / Ldyn, from -u and -d).
    #[arg(long)]
    black: Option<f64>,
    /// Ambient illuminance on the screen in lux (mantiuk08; default 0).
    #[arg(long)]
    ambient: Option<f64>,
    /// Screen reflectivity (mantiuk08; default 0.01).
    #[arg(long)]
    reflectivity: Option<f64>,
    /// Pixels per visual degree (mantiuk08; default 30).
    #[arg(long)]
    ppd: Option<f64>,
    /// Contrast enhancement factor (mantiuk08; default 1).
    #[arg(long)]
    enhancement: Option<f64>,
}

/// Run one of the classic operators; the image and a one-line description.
fn classic(
    op: Operator,
    input: &candela_image::Image,
    a: &ClassicArgs,
    display: &Display,
) -> Result<(candela_image::Image, String)> {
    use candela_tonemap::operators as ops;
    let sat = a.saturation.unwrap_or(1.0);
    Ok(match op {
        Operator::Histogram => unreachable!("handled by histogram_adjust"),
        Operator::Ward94 => {
            let o = ops::Ward94Options {
                adaptation: a.adaptation,
                saturation: sat,
            };
            (ops::ward94(input, &o, display)?, o.describe())
        }
        Operator::Reinhard => {
            let mut o = ops::ReinhardOptions {
                white: a.white,
                saturation: sat,
                ..Default::default()
            };
            o.key = a.key.unwrap_or(o.key);
            (ops::reinhard(input, &o, display)?, o.describe())
        }
        Operator::ReinhardLocal => {
            let mut o = ops::ReinhardLocalOptions {
                saturation: sat,
                ..Default::default()
            };
            o.key = a.key.unwrap_or(o.key);
            o.phi = a.phi.unwrap_or(o.phi);
            o.epsilon = a.epsilon.unwrap_or(o.epsilon);
            (ops::reinhard_local(input, &o, display)?, o.describe())
        }
        Operator::Drago => {
            let mut o = ops::DragoOptions {
                saturation: sat,
                ..Default::default()
            };
            o.bias = a.bias.unwrap_or(o.bias);
            (ops::drago(input, &o, display)?, o.describe())
        }
        Operator::Durand => {
            let mut o = ops::DurandOptions {
                sigma_s: a.sigma_s,
                saturation: sat,
                ..Default::default()
            };
            o.contrast = a.contrast.unwrap_or(o.contrast);
            o.sigma_r = a.sigma_r.unwrap_or(o.sigma_r);
            (ops::durand(input, &o, display)?, o.describe())
        }
        Operator::Ferwerda => {
            let o = ops::FerwerdaOptions {
                adaptation: a.adaptation,
                saturation: sat,
            };
            (ops::ferwerda(input, &o, display)?, o.describe())
        }
        Operator::Fattal => {
            let mut o = ops::FattalOptions::default();
            o.alpha = a.alpha.unwrap_or(o.alpha);
            o.beta = a.beta.unwrap_or(o.beta);
            o.saturation = a.saturation.unwrap_or(o.saturation);
            (ops::fattal(input, &o, display)?, o.describe())
        }
        Operator::Ashikhmin => {
            let mut o = ops::AshikhminOptions {
                saturation: sat,
                ..Default::default()
            };
            o.threshold = a.threshold.unwrap_or(o.threshold);
            (ops::ashikhmin(input, &o, display)?, o.describe())
        }
        Operator::Pattanaik => {
            let o = ops::PattanaikOptions {
                cone_adaptation: a.adaptation,
                saturation: sat,
                ..Default::default()
            };
            (ops::pattanaik(input, &o, display)?, o.describe())
        }
        Operator::Mantiuk08 => {
            let mut o = ops::Mantiuk08Options {
                black: a.black,
                scene_adaptation: a.adaptation,
                saturation: sat,
                ..Default::default()
            };
            o.ambient = a.ambient.unwrap_or(o.ambient);
            o.reflectivity = a.reflectivity.unwrap_or(o.reflectivity);
            o.pixels_per_degree = a.ppd.unwrap_or(o.pixels_per_degree);
            o.enhancement = a.enhancement.unwrap_or(o.enhancement);
            (ops::mantiuk08(input, &o, display)?, o.describe())
        }
    })
}

/// pcond's exposure syntax: `+S`/`-S` are stops, a bare number a factor.
fn parse_exposure(s: &str) -> Result<f64> {
    let v: f64 = s.parse().with_context(|| format!("-e {s}: not a number"))?;
    let k = if s.starts_with('+') || s.starts_with('-') {
        2f64.powf(v)
    } else {
        v
    };
    if !(k.is_finite() && k > 0.0) {
        bail!("-e {s}: the exposure factor must be positive");
    }
    Ok(k)
}

fn display_of(args: &TonemapArgs) -> Result<Display> {
    let colorimetry = match &args.primaries {
        Some(p) => Colorimetry::Rgb {
            primaries: [[p[0], p[1]], [p[2], p[3]], [p[4], p[5]]],
            white: [p[6], p[7]],
        },
        None => Colorimetry::from_space(&RgbSpace::by_name(&args.display)?),
    };
    colorimetry
        .to_xyz_matrix()
        .context("the display primaries do not make an RGB space")?;
    let transfer = match args.gamma {
        Some(g) if g.is_finite() && g > 0.0 => Transfer::Gamma(g),
        Some(g) => bail!("--gamma {g}: must be a positive number"),
        None => Transfer::Srgb,
    };
    if !(args.ld_max.is_finite() && args.ld_max > 0.0) {
        bail!(
            "-u {}: the display maximum must be a positive luminance",
            args.ld_max
        );
    }
    if !(args.ld_dyn.is_finite() && args.ld_dyn > 1.0) {
        bail!(
            "-d {}: the display dynamic range must be above 1",
            args.ld_dyn
        );
    }
    Ok(Display {
        range: DisplayRange {
            ld_max: args.ld_max,
            ld_dyn: args.ld_dyn,
        },
        colorimetry,
        transfer,
    })
}

fn spinner(message: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner().with_style(
        ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("valid template"),
    );
    bar.set_message(message.to_string());
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

/// A tone-mapped result: display values, or 8-bit codes made from them directly.
enum Mapped {
    Picture(Image),
    Codes(Codes8),
}

/// Histogram adjustment to 8-bit sRGB codes: each row is mapped into a per-thread float
/// row and encoded from there.
fn histogram_codes(
    input: &Image,
    opts: &Options,
    display: &Display,
    calibration: Option<&MacbethCalibration>,
) -> candela_tonemap::Result<(Codes8, Report)> {
    let (mapper, mut report) = histogram_adjust::prepare(input, opts, display, calibration)?;
    let clock = std::time::Instant::now();
    let w = mapper.width();
    let srgb8 = Srgb8::new();
    let mut data = vec![0u8; w * mapper.height() * 3];
    data.par_chunks_mut(w * 3).enumerate().for_each_init(
        || (vec![0f32; w * 3], RowScratch::default()),
        |(row, scratch), (y, codes)| {
            mapper.map_row(y, row, scratch);
            srgb8.encode_row(row, codes);
        },
    );
    report
        .timings
        .push(("pixels and codes", clock.elapsed().as_secs_f64()));
    let codes = Codes8 {
        width: input.width(),
        height: input.height(),
        channels: Channels::Rgb,
        data,
        header: input.header.clone(),
    };
    Ok((codes, report))
}

/// Run `candela tonemap`.
pub fn run(args: TonemapArgs) -> Result<()> {
    let display = display_of(&args)?;
    let mut spec = WriteSpec::for_path(&args.output, None, None)?;
    spec.quality = args.quality;
    let ldr = matches!(spec.format, Format::Png | Format::Jpeg);
    let mut opts = if args.human {
        Options::human()
    } else {
        Options::default()
    };
    opts.acuity |= args.acuity;
    opts.veil |= args.veil;
    opts.contrast |= args.sensitivity;
    opts.colour |= args.colour;
    opts.centre_weighted = args.centre_weighted;
    opts.linear = args.linear;
    opts.exposure = args.exposure.as_deref().map(parse_exposure).transpose()?;
    opts.constants = match args.constants {
        ConstantSet::Paper => Constants::PAPER,
        ConstantSet::Radiance => Constants::RADIANCE,
    };

    let calibration = args
        .calibration
        .as_deref()
        .map(MacbethCalibration::read)
        .transpose()?;
    let bar = spinner(&format!("reading {}", args.input.display()));
    let t0 = std::time::Instant::now();
    let input = io::read(&args.input)?.image;
    let t_read = t0.elapsed();
    bar.set_message(format!(
        "tone mapping {}x{} ({:?})",
        input.width(),
        input.height(),
        args.op
    ));
    // 8-bit sRGB output of histogram adjustment goes from each mapped row straight to
    // its codes, without a float picture in between.
    let codes_direct = ldr
        && args.op == Operator::Histogram
        && !spec.auto_exposure
        && matches!(spec.compression.as_deref(), None | Some("8"))
        && display.transfer == Transfer::Srgb
        && display.colorimetry.approx_eq(&Colorimetry::srgb());
    let (out, report, line) = match args.op {
        Operator::Histogram if codes_direct => {
            histogram_codes(&input, &opts, &display, calibration.as_ref())
                .map(|(c, r)| (Mapped::Codes(c), Some(r), None))
                .with_context(|| format!("cannot tone-map {}", args.input.display()))?
        }
        Operator::Histogram => {
            // The picture is not needed afterwards: its pixels are mapped in place.
            histogram_adjust::histogram_adjust_owned(input, &opts, &display, calibration.as_ref())
                .map(|(o, r)| (Mapped::Picture(o), Some(r), None))
                .with_context(|| format!("cannot tone-map {}", args.input.display()))?
        }
        op => {
            if args.mapping.is_some() {
                bail!("-x (the mapping function) is written by the histogram operator only");
            }
            if calibration.is_some() {
                bail!("-f (device correction) is applied by the histogram operator only");
            }
            let (o, line) = classic(op, &input, &args.classic, &display)
                .with_context(|| format!("cannot tone-map {}", args.input.display()))?;
            (Mapped::Picture(o), None, Some(line))
        }
    };
    let t_map = t0.elapsed() - t_read;
    bar.finish_and_clear();
    if let (true, Some(line)) = (args.verbose, &line) {
        eprintln!("candela tonemap: {line}");
    }
    if let (true, Some(report)) = (args.verbose, &report) {
        for line in report.describe() {
            eprintln!("candela tonemap: {line}");
        }
    }
    if let (Some(path), Some(report)) = (&args.mapping, &report) {
        let text: String = report
            .mapping_table()
            .iter()
            .map(|(w, d)| format!("{w:e} {d:e}\n"))
            .collect();
        io::write_bytes(path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let argv: Vec<String> = std::env::args().collect();
    let written = match out {
        Mapped::Codes(mut codes) => {
            codes.header.push(argv.join(" "));
            io::write_codes(&args.output, &codes, &spec)
        }
        Mapped::Picture(mut out) => {
            out.header.push(argv.join(" "));
            if ldr {
                candela_tonemap::display::prepare_for_srgb_writer(&mut out, display.transfer);
            }
            io::write(&args.output, &out, &spec)
        }
    };
    written.with_context(|| format!("cannot write {}", args.output.display()))?;
    if args.verbose {
        let t_write = t0.elapsed() - t_read - t_map;
        eprintln!(
            "candela tonemap: read {:.3} s, map {:.3} s, write {:.3} s",
            t_read.as_secs_f64(),
            t_map.as_secs_f64(),
            t_write.as_secs_f64()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direct_codes_equal_the_float_picture_written_as_png() {
        // A window scene with a glare source and a mesopic corner, so that veil and
        // colour loss both act, in every switch set.
        let (w, h) = (173u32, 91u32);
        let data: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = (i % w, i / w);
                let l = if x > 120 && y < 40 {
                    40.0 + x as f32
                } else if x < 40 {
                    0.002 * (1 + y % 7) as f32
                } else {
                    0.05 + 0.01 * ((x * 7 + y * 13) % 30) as f32
                };
                [l, l * 0.8, l * 0.6]
            })
            .collect();
        let mut img = Image::from_data(w, h, Channels::Rgb, data).unwrap();
        img.header.push("test picture".into());
        let display = Display::default();
        let mut sets = vec![Options::default(), Options::human()];
        sets.push(Options {
            constants: Constants::RADIANCE,
            ..Options::human()
        });
        sets.push(Options {
            linear: true,
            ..Options::default()
        });
        for opts in sets {
            let (codes, _) = histogram_codes(&img, &opts, &display, None).unwrap();
            let (picture, _) =
                candela_tonemap::histogram_adjust_calibrated(&img, &opts, &display, None).unwrap();
            let options = candela_image::ldr::WriteOptions::default();
            let via_floats = candela_image::ldr::encode(&picture, &options).unwrap();
            let direct = candela_image::ldr::encode_codes(&codes, &options).unwrap();
            assert!(direct == via_floats, "{opts:?}");
            // Mapped in place (the HDR output path): the same values.
            let (in_place, _) =
                histogram_adjust::histogram_adjust_owned(img.clone(), &opts, &display, None)
                    .unwrap();
            assert!(in_place.data() == picture.data(), "{opts:?}");
            assert_eq!(in_place.colorimetry, picture.colorimetry);
            assert_eq!(in_place.photometric_scale, picture.photometric_scale);
            assert_eq!(in_place.header, picture.header);
        }
    }

    #[test]
    fn exposure_syntax_is_pconds() {
        assert_eq!(parse_exposure("2").unwrap(), 2.0);
        assert_eq!(parse_exposure("+2").unwrap(), 4.0);
        assert_eq!(parse_exposure("-1").unwrap(), 0.5);
        assert!(parse_exposure("0").is_err());
        assert!(parse_exposure("x").is_err());
    }
}
