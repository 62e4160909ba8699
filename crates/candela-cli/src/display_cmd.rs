//! `candela display`: simulations of HDR displays (`candela_display::dual`, the
//! dual-modulation LED/LCD display of seed App. G; `candela_display::two_layer`, the
//! static two-transparency viewer).

use std::path::PathBuf;

use anyhow::{Context, Result};
use candela_display::dual::{self, DualParams, LcdCompensation};
use candela_display::fidelity::FidelityReport;
use candela_display::two_layer::{self, LayerParams};
use candela_image::io;
use clap::{Args, Subcommand};

/// Subcommands of `candela display`.
#[derive(Debug, Subcommand)]
pub enum DisplayCommand {
    /// Dual-modulation display (LED array behind an LCD, seed App. G): LED drives, LCD
    /// image, simulated view and error report.
    Dual(DualArgs),
    /// Static two-layer viewer (two stacked transparencies): back and front film layers,
    /// simulated view with misregistration and error report.
    Layers(LayersArgs),
}

/// Options of `candela display dual`.
#[derive(Debug, Args)]
#[command(
    after_help = "The input is taken in cd/m² (value x photometric scale / exposure), \
times --exposure; pixels brighter than --led-peak (all LEDs full, LCD open) are scaled down to it, \
all channels alike. Writes PREFIX_led.pfm (one drive 0..1 per LED), PREFIX_lcd.png (LCD codes; \
10-bit codes as 16-bit x 64), PREFIX_sim.hdr (the displayed image, cd/m²) and PREFIX.json (the \
display model and the error report). See docs/display.md.\n\nExamples:\n  candela display dual \
office.hdr -o out/office\n  candela display dual sky.exr -o out/sky --leds hex --psf-sigma 0.8 \
--led-peak 8000 --lcd-contrast 2000 --lcd-bits 10"
)]
pub struct DualArgs {
    /// The HDR picture (any format candela reads), in cd/m².
    pub input: PathBuf,
    /// Output prefix: PREFIX_led.pfm, PREFIX_lcd.png, PREFIX_sim.hdr, PREFIX.json.
    #[arg(short, long, value_name = "PREFIX")]
    pub output: PathBuf,
    /// LED layout: COLSxROWS grid, hex (32 columns, hexagonal) or hexCOLSxROWS.
    #[arg(long, default_value = "32x18")]
    pub leds: String,
    /// Measured PSF: lines 'r value', r in LED pitches from 0.
    #[arg(long, value_name = "FILE", conflicts_with = "psf_sigma")]
    pub psf: Option<PathBuf>,
    /// Gaussian PSF standard deviation in LED pitches (cut at 4 sigma).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub psf_sigma: Option<f64>,
    /// Peak luminance, all LEDs full and the LCD open, cd/m².
    #[arg(
        long,
        value_name = "L",
        default_value_t = 4000.0,
        allow_negative_numbers = true
    )]
    pub led_peak: f64,
    /// LCD contrast (open over closed transmittance; leakage is 1/C).
    #[arg(
        long,
        value_name = "C",
        default_value_t = 1000.0,
        allow_negative_numbers = true
    )]
    pub lcd_contrast: f64,
    /// LCD code depth: 8 or 10 bits.
    #[arg(long, value_name = "BITS", default_value_t = 8)]
    pub lcd_bits: u32,
    /// Factor on the input's cd/m² before the peak clip.
    #[arg(
        long,
        value_name = "K",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub exposure: f64,
    /// Gauss-Seidel sweeps of the LED PSF compensation (0: drives = downsampled values).
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub led_iterations: usize,
    /// What the LCD image divides by: psf (the simulated backlight) or none (the nearest
    /// LED's drive, no blur correction; for comparison).
    #[arg(long, value_name = "MODE", default_value = "psf")]
    pub lcd_compensation: String,
}

/// Options of `candela display layers`.
#[derive(Debug, Args)]
#[command(
    after_help = "The light box is the picture's brightest channel value: clear film on \
both layers shows it. Writes PREFIX_back.tif (the blurred grey scaling layer) and \
PREFIX_front.tif (the colour detail layer), both 16-bit codes of log transmittance over the \
density range (65535 clear), PREFIX_sim.hdr (the view with the misregistration, cd/m²) and \
PREFIX.json (the model and the error reports, misregistered and in register). See \
docs/display.md.\n\nExample:\n  candela display layers church.hdr -o out/church --blur 16 \
--density-range 2 --misregister 3,-2"
)]
pub struct LayersArgs {
    /// The HDR picture (any format candela reads).
    pub input: PathBuf,
    /// Output prefix: PREFIX_back.tif, PREFIX_front.tif, PREFIX_sim.hdr, PREFIX.json.
    #[arg(short, long, value_name = "PREFIX")]
    pub output: PathBuf,
    /// Standard deviation of the back layer's blur, pixels (0: none).
    #[arg(
        long,
        value_name = "PX",
        default_value_t = 12.0,
        allow_negative_numbers = true
    )]
    pub blur: f64,
    /// Density range of each film layer (transmittance 10^-D to 1).
    #[arg(
        long,
        value_name = "D",
        default_value_t = 2.0,
        allow_negative_numbers = true
    )]
    pub density_range: f64,
    /// Misregistration of the back layer under the front one, pixels (x right, y down).
    #[arg(
        long,
        value_name = "DX,DY",
        default_value = "0,0",
        allow_hyphen_values = true
    )]
    pub misregister: String,
}

/// Run a `candela display` subcommand.
pub fn run(cmd: DisplayCommand) -> Result<()> {
    match cmd {
        DisplayCommand::Dual(args) => run_dual(args),
        DisplayCommand::Layers(args) => run_layers(args),
    }
}

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

fn print_report(r: &FidelityReport) {
    println!(
        "  log10 luminance RMS {:.4}, over one JND {:.2} %, clipped highlights {:.2} %, raised blacks {:.2} %",
        r.log_rms,
        100.0 * r.jnd_share,
        100.0 * r.clipped_share,
        100.0 * r.raised_black_share
    );
    println!(
        "  halo zone ({} px) {:.2} % of pixels: added light {:.3} of its target, {:.2} % over one JND",
        r.halo_radius_px,
        100.0 * r.halo_zone_share,
        r.halo_energy,
        100.0 * r.halo_jnd_share
    );
    println!(
        "  target {:.4e} .. {:.4e} cd/m² ({:.0} : 1), displayed max {:.4e} cd/m²",
        r.target_min_positive_cd_m2,
        r.target_max_cd_m2,
        if r.target_min_positive_cd_m2 > 0.0 {
            r.target_max_cd_m2 / r.target_min_positive_cd_m2
        } else {
            0.0
        },
        r.sim_max_cd_m2
    );
}

fn run_dual(args: DualArgs) -> Result<()> {
    let img = io::read(&args.input)?.image;
    let lcd_compensation = match args.lcd_compensation.to_ascii_lowercase().as_str() {
        "psf" => LcdCompensation::Psf,
        "none" => LcdCompensation::None,
        other => anyhow::bail!("--lcd-compensation {other}: use psf or none"),
    };
    let defaults = DualParams::default();
    let params = DualParams {
        leds: args.leds,
        psf_sigma: args.psf_sigma.unwrap_or(defaults.psf_sigma),
        psf_file: args.psf,
        led_peak: args.led_peak,
        lcd_contrast: args.lcd_contrast,
        lcd_bits: args.lcd_bits,
        exposure: args.exposure,
        led_iterations: args.led_iterations,
        lcd_compensation,
    };
    let r = dual::simulate(&img, &params)
        .with_context(|| format!("simulating {}", args.input.display()))?;
    let files = r.write(
        &args.output,
        &args.input.to_string_lossy(),
        &[command_line()],
    )?;
    println!(
        "dual modulation: {} LEDs ({:?} {}x{}), peak {} cd/m², LCD {} bit 1:{}; {:.2} % of pixels clipped to the peak",
        r.layout.len(),
        r.layout.kind,
        r.layout.columns,
        r.layout.rows,
        r.led_peak,
        r.lcd.bits,
        r.lcd.contrast,
        100.0 * r.peak_clipped_share
    );
    print_report(&r.report);
    for f in [&files.led, &files.lcd, &files.sim, &files.json] {
        println!("wrote {}", f.display());
    }
    Ok(())
}

fn run_layers(args: LayersArgs) -> Result<()> {
    let misregister = parse_pair(&args.misregister)?;
    let img = io::read(&args.input)?.image;
    let params = LayerParams {
        blur_px: args.blur,
        density_range: args.density_range,
        misregister,
    };
    let r = two_layer::simulate(&img, &params)
        .with_context(|| format!("simulating {}", args.input.display()))?;
    let files = r.write(
        &args.output,
        &args.input.to_string_lossy(),
        &[command_line()],
    )?;
    println!(
        "two-layer viewer: light box {:.4e} cd/m², density range {} per layer, blur {} px, misregistration {},{} px",
        r.light_box, params.density_range, params.blur_px, misregister[0], misregister[1]
    );
    println!(" misregistered:");
    print_report(&r.report);
    println!(" in register:");
    print_report(&r.report_aligned);
    for f in [&files.back, &files.front, &files.sim, &files.json] {
        println!("wrote {}", f.display());
    }
    Ok(())
}

fn parse_pair(s: &str) -> Result<[f64; 2]> {
    let bad = || anyhow::anyhow!("--misregister {s}: give DX,DY in pixels, e.g. 3,-2");
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    Ok([a, b])
}
