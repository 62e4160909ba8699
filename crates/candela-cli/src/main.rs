//! `candela`: real-number lighting simulation and HDR imaging from the command line.
//!
//! A thin layer over the library crates: each subcommand parses its flags, calls the
//! library, and prints or writes the result.

mod ambient_opts;
mod animate_cmd;
mod calibrate_cmds;
mod chart;
mod color;
mod composite_cmd;
mod daylight_cmd;
mod daylight_plan;
mod demo;
mod demo_office;
mod display_cmd;
mod falsecolor_cmd;
mod glare_cmd;
mod image_cmds;
mod interp_cmd;
mod mgf_cmds;
mod photo_cmds;
mod probe_cmd;
mod render_cmds;
mod scene_cmds;
mod stitch_cmd;
mod tonemap_cmds;

use clap::{Parser, Subcommand};

/// Candela: lighting simulation and high-dynamic-range imaging in physical units.
#[derive(Debug, Parser)]
#[command(name = "candela", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the main job on embedded data and write its outputs into `out/`.
    Demo(demo::DemoArgs),
    /// Colour science: convert colours, evaluate spectra, colour differences.
    #[command(subcommand)]
    Color(color::ColorCommand),
    /// Describe HDR image files: format, size, colorimetry, luminance in cd/m², header.
    Info(image_cmds::InfoArgs),
    /// Convert an image between formats, primaries and exposures.
    Convert(image_cmds::ConvertArgs),
    /// Compare two images; exit status 1 when --max-rel is exceeded.
    Compare(image_cmds::CompareArgs),
    /// Tone-map an HDR picture for a display (histogram adjustment with human vision).
    Tonemap(tonemap_cmds::TonemapArgs),
    /// Show luminance (or illuminance) as a perceptual colour map with a legend.
    Falsecolor(falsecolor_cmd::FalsecolorArgs),
    /// Merge bracketed LDR exposures into one HDR image (align, response, deghost, deflare).
    Merge(photo_cmds::MergeArgs),
    /// Recover a camera response curve from bracketed exposures and save it as .rsp.
    Response(photo_cmds::ResponseArgs),
    /// Camera colour calibration from a photographed Macbeth ColorChecker (as macbethcal).
    #[command(subcommand)]
    Calibrate(calibrate_cmds::CalibrateCommand),
    /// Luminaire photometry: IES LM-63 and EULUMDAT files.
    #[command(subcommand)]
    Ies(scene_cmds::IesCommand),
    /// Sun position and CIE sky for a date, time and place (as gensky).
    Sky(scene_cmds::SkyArgs),
    /// MGF scene files: statistics, filtering to entity subsets (mgfilt), translation to and
    /// from Radiance scenes (mgf2rad, rad2mgf) and from Wavefront OBJ.
    #[command(subcommand)]
    Mgf(mgf_cmds::MgfCommand),
    /// Render an MGF scene to an HDR picture in physical units (path tracing, IES
    /// luminaires, CIE sky; Radiance view options).
    Render(render_cmds::RenderArgs),
    /// Put the strips of `render --tile I/N` back into the whole picture.
    Stitch(stitch_cmd::StitchArgs),
    /// Radiance or irradiance at points read from standard input (like rtrace).
    Trace(render_cmds::TraceArgs),
    /// A new view from pictures with depth files, as pinterp (in-between frames, views
    /// moved a little).
    Interp(interp_cmd::InterpArgs),
    /// Glare sources and indices (DGP, DGI, UGR, VCP, CGI) of 180-degree fisheye pictures,
    /// as evalglare evaluates them.
    Glare(glare_cmd::GlareArgs),
    /// Annual daylight of a scene from a weather file (daylight coefficients, as
    /// Radiance's two-phase method): hourly illuminance, DA, sDA, ASE, UDI, daylight factor.
    Daylight(daylight_cmd::DaylightArgs),
    /// Place synthetic objects into a photograph by differential rendering, lit by a
    /// light probe (Debevec 1998).
    Composite(composite_cmd::CompositeArgs),
    /// A walk-through from a list of views: key frames rendered, the frames between
    /// them interpolated by reprojection, only their holes rendered.
    Animate(animate_cmd::AnimateArgs),
    /// Light probes for image-based lighting: unwrap mirror-ball photographs, convert
    /// environment maps between latlong, angular, cube and octahedral layouts, and measure
    /// their illuminance.
    #[command(subcommand)]
    Probe(probe_cmd::ProbeCommand),
    /// Simulate HDR displays: the dual-modulation LED/LCD display (seed App. G) and the
    /// static two-layer transparency viewer, with error reports.
    #[command(subcommand)]
    Display(display_cmd::DisplayCommand),
}

/// Die quietly like other Unix tools when the reader of our output goes away
/// (`candela ... | head`), instead of panicking on the failed write.
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal disposition to its default before any threads start.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    restore_default_sigpipe();
    let cli = Cli::parse_from(ambient_opts::gather(render_cmds::gather_view_options(
        std::env::args().collect(),
    )));
    let result = match cli.command {
        Command::Demo(args) => demo::run(args),
        Command::Color(cmd) => color::run(cmd),
        Command::Info(args) => image_cmds::info(args),
        Command::Convert(args) => image_cmds::convert(args),
        Command::Compare(args) => match image_cmds::compare(args) {
            Ok(true) => Ok(()),
            Ok(false) => std::process::exit(1),
            Err(e) => Err(e),
        },
        Command::Tonemap(args) => tonemap_cmds::run(args),
        Command::Falsecolor(args) => falsecolor_cmd::run(args),
        Command::Merge(args) => photo_cmds::merge(args),
        Command::Response(args) => photo_cmds::response(args),
        Command::Calibrate(cmd) => calibrate_cmds::run(cmd),
        Command::Ies(cmd) => scene_cmds::run_ies(cmd),
        Command::Sky(args) => scene_cmds::run_sky(args),
        Command::Mgf(cmd) => mgf_cmds::run(cmd),
        Command::Render(args) => render_cmds::run_render(args),
        Command::Stitch(args) => stitch_cmd::run(args),
        Command::Trace(args) => render_cmds::run_trace(args),
        Command::Interp(args) => interp_cmd::run(args),
        Command::Glare(args) => glare_cmd::run(args),
        Command::Daylight(args) => daylight_cmd::run(args),
        Command::Probe(cmd) => probe_cmd::run(cmd),
        Command::Composite(args) => composite_cmd::run(args),
        Command::Animate(args) => animate_cmd::run(args),
        Command::Display(cmd) => display_cmd::run(cmd),
    };
    if let Err(err) = result {
        eprintln!("candela: error: {err}");
        for cause in err.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        std::process::exit(2);
    }
}
