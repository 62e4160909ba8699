//! `candela probe`: light probes for image-based lighting (`candela_probe`): unwrap a
//! photographed mirror ball, convert maps between layouts, measure a map's photometry.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use candela_image::io::{self, WriteSpec};
use candela_image::view::{View, ViewType};
use candela_image::Image;
use candela_probe::layout::infer_layout;
use candela_probe::map::sanitize;
use candela_probe::{
    analyze, find_ball, output_geometry, resample, unwrap, Ball, BallMapping, BallPhoto,
    BlendOptions, Camera, EnvMap, Frame, InfoOptions, Layout, ResampleOptions,
};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

const CONVENTIONS: &str = "Directions: x east, y north, z up (Radiance). latlong: W = 2H, top row \
the zenith, left edge north, middle south, azimuth from north towards east. angular: Radiance's \
-vta -vh 360 -vv 360 -vd 0 1 0 -vu 0 0 1 picture (centre north, rim south). cube: six faces \
stacked top to bottom +x, -x, +y, -y, +z, -z, each -vtv -vh 90 -vv 90 with -vu +z for the side \
faces, -y for +z and +y for -z. octahedral: Clarberg's equal-area map, +z at the centre, east \
right, north up, -z in the corners. --size is the output width: latlong W x W/2, angular and \
octahedral W x W, cube W x 6W.";

/// Subcommands of `candela probe`.
#[derive(Debug, Subcommand)]
pub enum ProbeCommand {
    /// Unwrap a photographed mirror ball (one view, or two merged) into an environment map.
    Unwrap(UnwrapArgs),
    /// Convert an environment map to another layout (latlong, angular, cube, octahedral),
    /// optionally turned about the zenith.
    Convert(ConvertArgs),
    /// Illuminance on horizontal and vertical planes, the brightest region (sun), dynamic
    /// range and clipping warnings of an environment map.
    Info(InfoArgs),
}

/// Options of `candela probe unwrap`.
#[derive(Debug, Args)]
#[command(
    after_help = "The camera looks north with +z up unless the picture's VIEW line or \
--view says otherwise (rpict writes VIEW lines). The camera is orthographic unless --perspective \
or --fov is given, or the VIEW line is a perspective (-vtv) view, whose -vh is then the field of \
view. The ball is found automatically (the largest circle with a strong edge all round) unless \
--ball gives it; unsure finds are refused. With --second, the second picture's camera is the \
first's turned by --angle degrees counter-clockwise seen from above (90: the first looks north, \
the second west), and the two are blended so each fills the other's rim and hides the other's \
camera.\n\nExamples:\n  candela probe unwrap ball.hdr -o env.hdr --to latlong\n  \
candela probe unwrap ball.hdr -o env.hdr --ball 512,498,470 --reflectance 0.62,0.63,0.65\n  \
candela probe unwrap ball.hdr -o env.exr --perspective 12 --size 2048\n  \
candela probe unwrap a.hdr --second b.hdr --angle 90 -o env.hdr --to cube"
)]
pub struct UnwrapArgs {
    /// The photograph of the mirror ball (any HDR format candela reads).
    #[arg(value_name = "BALL")]
    pub picture: PathBuf,
    /// Output map (format from the extension; written atomically).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Output layout: latlong, angular, cube or octahedral.
    #[arg(long, default_value = "latlong")]
    pub to: String,
    /// The ball's circle, X,Y,R in pixels from the picture's top-left corner (y down; the
    /// top-left pixel's centre is 0.5,0.5). Found automatically when absent.
    #[arg(long, value_name = "X,Y,R")]
    pub ball: Option<String>,
    /// The mirror's reflectance, divided out: one value or R,G,B.
    #[arg(long, value_name = "R[,G,B]")]
    pub reflectance: Option<String>,
    /// Perspective camera at this distance from the ball's centre, in ball radii.
    #[arg(long, value_name = "DIST", conflicts_with = "fov")]
    pub perspective: Option<f64>,
    /// Perspective camera with this horizontal field of view of the whole picture, degrees.
    #[arg(long, value_name = "DEG")]
    pub fov: Option<f64>,
    /// Radiance view options for the camera's orientation, applied over the picture's
    /// VIEW line, e.g. --view "-vd 1 0 0 -vu 0 0 1".
    #[arg(long, value_name = "OPTIONS", allow_hyphen_values = true)]
    pub view: Option<String>,
    /// A second photograph of the ball from a camera turned about +z by --angle.
    #[arg(long, value_name = "BALL2", requires = "angle")]
    pub second: Option<PathBuf>,
    /// Turn of the second camera about +z, degrees counter-clockwise seen from above.
    #[arg(
        long,
        value_name = "DEG",
        allow_negative_numbers = true,
        requires = "second"
    )]
    pub angle: Option<f64>,
    /// The ball's circle in the second picture (found automatically when absent).
    #[arg(long, value_name = "X,Y,R", requires = "second")]
    pub second_ball: Option<String>,
    /// Output width in pixels (latlong W x W/2, angular/octahedral W x W, cube faces W):
    /// by default as fine as the ball resolves at its centre.
    #[arg(long, value_name = "W")]
    pub size: Option<u32>,
}

/// Options of `candela probe convert`.
#[derive(Debug, Args)]
#[command(after_help = convert_help())]
pub struct ConvertArgs {
    /// Input map.
    pub input: PathBuf,
    /// Output map (format from the extension; written atomically).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Output layout: latlong, angular, cube or octahedral.
    #[arg(long)]
    pub to: String,
    /// Input layout; by default inferred from the shape: 2:1 latlong, 1:6 cube, square
    /// angular (octahedral when the corners outside the inscribed circle hold light).
    #[arg(long)]
    pub from: Option<String>,
    /// Turn the map about +z by this many degrees, counter-clockwise seen from above.
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub rotate: f64,
    /// Output width in pixels (latlong W x W/2, angular/octahedral W x W, cube faces W):
    /// by default as fine as the input.
    #[arg(long, value_name = "W")]
    pub size: Option<u32>,
}

fn convert_help() -> String {
    format!(
        "{CONVENTIONS}\n\nExamples:\n  candela probe convert env.hdr -o probe.hdr --to angular\n  \
candela probe convert probe.hdr -o env.exr --to latlong --rotate 90 --size 2048\n  \
candela probe convert env.hdr -o cube.hdr --to cube --size 512"
    )
}

/// Options of `candela probe info`.
#[derive(Debug, Args)]
#[command(
    after_help = "Illuminance in lux is the cosine-weighted integral of the map's \
luminance (its own primaries and photometric scale: 179 x Y for Radiance files) over the \
hemisphere each plane faces: up (horizontal) and vertical planes facing north, east, south and \
west. The brightest region is the connected area around the peak above --threshold times the \
peak. A clipped sun is flagged when several pixels share the peak value exactly, or when a \
compact bright region gives less direct-normal illuminance than half the diffuse horizontal \
illuminance of the rest of the map.\n\nExamples:\n  candela probe info env.hdr\n  \
candela probe info probe.hdr --from angular --json"
)]
pub struct InfoArgs {
    /// The map.
    pub map: PathBuf,
    /// Its layout (inferred from the shape by default, as in convert).
    #[arg(long)]
    pub from: Option<String>,
    /// The brightest region's bound, as a fraction of the peak luminance.
    #[arg(long, default_value_t = 0.1)]
    pub threshold: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs a `candela probe` subcommand.
pub fn run(cmd: ProbeCommand) -> Result<()> {
    match cmd {
        ProbeCommand::Unwrap(a) => run_unwrap(a),
        ProbeCommand::Convert(a) => run_convert(a),
        ProbeCommand::Info(a) => run_info(a),
    }
}

fn provenance() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

fn progress_bar(rows: u32, what: &str) -> Result<ProgressBar> {
    let bar = ProgressBar::new(rows as u64);
    bar.set_style(ProgressStyle::with_template(&format!(
        "{what} {{bar:30}} {{pos}}/{{len}} rows, {{elapsed}} (eta {{eta}})"
    ))?);
    Ok(bar)
}

fn parse_layout(s: &str) -> Result<Layout> {
    Ok(s.parse::<Layout>()?)
}

/// Read a map and its layout (given, or inferred with the reason), checked.
fn read_map(path: &Path, from: Option<&str>) -> Result<(EnvMap, String)> {
    let img = io::read(path)?.image;
    let (layout, how) = match from {
        Some(f) => (parse_layout(f)?, "given".to_string()),
        None => {
            let (l, why) = infer_layout(&img).map_err(|e| e.in_file(path))?;
            (l, format!("inferred from {why}; --from overrides"))
        }
    };
    let map = EnvMap::new(img, layout).map_err(|e| e.in_file(path))?;
    if map.clamped_negatives() > 0 {
        eprintln!(
            "candela: warning: {}: {} negative value(s) set to zero",
            path.display(),
            map.clamped_negatives()
        );
    }
    Ok((map, how))
}

fn write_map(path: &Path, img: &Image) -> Result<()> {
    let spec = WriteSpec::for_path(path, None, None)?;
    io::write(path, img, &spec).with_context(|| format!("cannot write {}", path.display()))
}

fn run_convert(a: ConvertArgs) -> Result<()> {
    let to = parse_layout(&a.to)?;
    WriteSpec::for_path(&a.output, None, None)?;
    let (map, how) = read_map(&a.input, a.from.as_deref())?;
    let g = map.geometry();
    eprintln!(
        "{}: {} {} x {} ({how})",
        a.input.display(),
        g.layout(),
        g.width(),
        g.height()
    );
    let dst = output_geometry(to, a.size, g.detail_width())?;
    let bar = progress_bar(dst.height(), "convert")?;
    let progress = |done: u32, _: u32| bar.set_position(done as u64);
    let mut out = resample(&map, &dst, a.rotate, &ResampleOptions::default(), &progress)
        .map_err(|e| e.in_file(&a.input))?;
    bar.finish_and_clear();
    out.header.push(provenance());
    write_map(&a.output, &out)?;
    eprintln!(
        "wrote {}: {} {} x {}{}",
        a.output.display(),
        to,
        dst.width(),
        dst.height(),
        if a.rotate != 0.0 {
            format!(", turned {}° counter-clockwise seen from above", a.rotate)
        } else {
            String::new()
        }
    );
    Ok(())
}

fn run_info(a: InfoArgs) -> Result<()> {
    let (map, how) = read_map(&a.map, a.from.as_deref())?;
    let info = analyze(
        &map,
        &InfoOptions {
            threshold: a.threshold,
        },
    )
    .map_err(|e| e.in_file(&a.map))?;
    if a.json {
        let mut v = serde_json::to_value(&info)?;
        v["file"] = serde_json::Value::String(a.map.display().to_string());
        v["layout_source"] = serde_json::Value::String(how);
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let e = &info.illuminance;
    println!(
        "{}: {} {} x {} ({how})",
        a.map.display(),
        info.layout,
        info.width,
        info.height
    );
    println!("illuminance, lx: horizontal (up) {:.6}", e.up);
    println!(
        "  vertical facing north {:.6}, east {:.6}, south {:.6}, west {:.6}",
        e.north, e.east, e.south, e.west
    );
    println!(
        "luminance, cd/m²: mean {:.6}, max {:.6e}, min positive {}",
        info.mean_luminance,
        info.max_luminance,
        info.min_positive_luminance
            .map_or("none".to_string(), |m| format!("{m:.6e}"))
    );
    match info.dynamic_range_stops {
        Some(s) => println!("dynamic range: {s:.2} stops"),
        None => println!("dynamic range: none (no positive pixel)"),
    }
    if let Some(r) = &info.brightest {
        println!(
            "brightest region (>= {} x peak): azimuth {:.2}° from north towards east, elevation {:.2}°",
            info.threshold, r.azimuth_deg, r.elevation_deg
        );
        println!(
            "  {} pixels, {:.4e} sr ({:.3}° across), mean {:.6e} cd/m², {:.6} lx at normal incidence, {:.2} % of the horizontal illuminance",
            r.pixels,
            r.solid_angle_sr,
            r.equivalent_diameter_deg,
            r.mean_luminance,
            r.normal_illuminance_lux,
            100.0 * r.share_of_horizontal
        );
    }
    for w in &info.warnings {
        println!("warning: {w}");
    }
    Ok(())
}

fn parse_reflectance(s: Option<&str>) -> Result<[f64; 3]> {
    let Some(s) = s else {
        return Ok([1.0; 3]);
    };
    let v: Vec<f64> = s
        .split(',')
        .map(|w| w.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("--reflectance {s}: expected R or R,G,B"))?;
    let r = match v[..] {
        [r] => [r; 3],
        [r, g, b] => [r, g, b],
        _ => bail!("--reflectance {s}: expected one value or three (R,G,B)"),
    };
    if !r.iter().all(|x| x.is_finite() && *x > 0.0 && *x <= 1.5) {
        bail!("--reflectance {s}: each value must be more than 0 (a mirror reflects at most 1)");
    }
    Ok(r)
}

/// One ball picture, read and checked, with its circle.
struct LoadedBall {
    image: Image,
    ball: Ball,
    view: Option<View>,
    /// Whether the view names its type (`-vt?`): only then does it choose the camera.
    typed: bool,
}

/// Whether Radiance view words name a view type.
fn names_type(words: &str) -> bool {
    words.split_whitespace().any(|w| w.starts_with("-vt"))
}

fn load_ball(path: &Path, circle: Option<&str>) -> Result<LoadedBall> {
    let mut image = io::read(path)?.image;
    sanitize(&mut image).map_err(|e| e.in_file(path))?;
    let ball = match circle {
        Some(c) => {
            let b: Ball = c.parse()?;
            b.check_inside(image.width(), image.height())
                .map_err(|e| e.in_file(path))?;
            b
        }
        None => {
            let d = find_ball(&image).map_err(|e| e.in_file(path))?;
            eprintln!(
                "{}: found the ball at {:.2},{:.2} radius {:.2} ({:.0} % of the rim fits, {:.2} px RMS); --ball overrides",
                path.display(),
                d.ball.x,
                d.ball.y,
                d.ball.radius,
                100.0 * d.support,
                d.rms_px
            );
            d.ball
        }
    };
    let view = match &image.view {
        Some(v) => {
            Some(View::parse(v).with_context(|| format!("{}: its VIEW line", path.display()))?)
        }
        None => None,
    };
    let typed = image.view.as_deref().is_some_and(names_type);
    Ok(LoadedBall {
        image,
        ball,
        view,
        typed,
    })
}

fn camera_for(
    a: &UnwrapArgs,
    view: Option<&View>,
    image: &Image,
    ball: &Ball,
) -> Result<(Camera, String)> {
    if let Some(d) = a.perspective {
        return Ok((
            Camera::Perspective { distance: d },
            format!("perspective, {d} ball radii away"),
        ));
    }
    if let Some(f) = a.fov {
        let c = Camera::from_fov(f, image.width(), ball.radius)?;
        let d = match c {
            Camera::Perspective { distance } => distance,
            Camera::Orthographic => f64::INFINITY,
        };
        return Ok((
            c,
            format!("perspective, {f}° across the picture ({d:.3} ball radii away)"),
        ));
    }
    if let Some(v) = view.filter(|v| v.kind == ViewType::Perspective) {
        let c = Camera::from_fov(v.horiz, image.width(), ball.radius)?;
        let d = match c {
            Camera::Perspective { distance } => distance,
            Camera::Orthographic => f64::INFINITY,
        };
        return Ok((
            c,
            format!(
                "perspective from the VIEW (-vh {}: {d:.3} ball radii away)",
                v.horiz
            ),
        ));
    }
    Ok((Camera::Orthographic, "orthographic".into()))
}

fn run_unwrap(a: UnwrapArgs) -> Result<()> {
    let to = parse_layout(&a.to)?;
    WriteSpec::for_path(&a.output, None, None)?;
    let reflectance = parse_reflectance(a.reflectance.as_deref())?;
    let first = load_ball(&a.picture, a.ball.as_deref())?;
    // The camera's view: the picture's VIEW line, then --view over it.
    let mut view = first.view;
    let mut typed = first.typed;
    if let Some(words) = &a.view {
        view = Some(View::from_words(words, view).with_context(|| format!("--view {words}"))?);
        typed |= names_type(words);
    }
    let frame = match &view {
        Some(v) => Frame::from_view(v).map_err(|e| e.in_file(&a.picture))?,
        None => Frame::default(),
    };
    let (camera, said) = camera_for(
        &a,
        view.as_ref().filter(|_| typed),
        &first.image,
        &first.ball,
    )?;
    let mapping = BallMapping::new(
        first.ball,
        camera,
        frame,
        first.image.width(),
        first.image.height(),
    )
    .map_err(|e| e.in_file(&a.picture))?;
    eprintln!(
        "{}: camera {said}, looking {:.3} {:.3} {:.3}",
        a.picture.display(),
        frame.forward[0],
        frame.forward[1],
        frame.forward[2]
    );
    let mut detail = std::f64::consts::PI * first.ball.radius;
    let second = match &a.second {
        Some(path) => {
            let s = load_ball(path, a.second_ball.as_deref())?;
            let angle = a.angle.unwrap_or(0.0);
            if !angle.is_finite() {
                bail!("--angle {angle}: not a number of degrees");
            }
            if (angle.rem_euclid(360.0) - 180.0).abs() > 150.0 {
                eprintln!(
                    "candela: warning: --angle {angle}: the two cameras nearly coincide, so neither can fill the other's rim"
                );
            }
            let frame2 = frame.rotated(angle);
            if let Some(v2) = &s.view {
                if let Ok(f) = Frame::from_view(v2) {
                    let off = candela_probe::vector::angle_between(f.forward, frame2.forward);
                    if off.to_degrees() > 2.0 {
                        eprintln!(
                            "candela: warning: {}: its VIEW line looks {:.1}° away from the first camera turned by {angle}°; --angle is used",
                            path.display(),
                            off.to_degrees()
                        );
                    }
                }
            }
            let (camera2, _) =
                camera_for(&a, s.view.as_ref().filter(|_| s.typed), &s.image, &s.ball)?;
            let m2 = BallMapping::new(s.ball, camera2, frame2, s.image.width(), s.image.height())
                .map_err(|e| e.in_file(path))?;
            detail = detail.max(std::f64::consts::PI * s.ball.radius);
            Some((s, m2))
        }
        None => None,
    };
    let mut photos = vec![BallPhoto {
        image: &first.image,
        mapping,
        reflectance,
    }];
    if let Some((s, m2)) = &second {
        photos.push(BallPhoto {
            image: &s.image,
            mapping: m2.clone(),
            reflectance,
        });
    }
    let dst = output_geometry(to, a.size, detail)?;
    let bar = progress_bar(dst.height(), "unwrap")?;
    let progress = |done: u32, _: u32| bar.set_position(done as u64);
    let mut out = unwrap(
        &photos,
        &dst,
        &BlendOptions::default(),
        &ResampleOptions::default(),
        &progress,
    )
    .map_err(|e| e.in_file(&a.picture))?;
    bar.finish_and_clear();
    out.header.push(provenance());
    write_map(&a.output, &out)?;
    eprintln!(
        "wrote {}: {} {} x {} from {} view(s)",
        a.output.display(),
        to,
        dst.width(),
        dst.height(),
        photos.len()
    );
    Ok(())
}
