//! `candela render` and `candela trace`: path-traced pictures and rtrace-style point
//! queries of MGF scenes, with Radiance view options and an optional CIE sky.

use anyhow::{bail, Result};
use candela_image::io::{Format, WriteSpec};
use candela_image::view::View;
use candela_image::{Colorimetry, Image};
use candela_render::integrator::Settings;
use candela_render::sensor::{luminous, read_sensors, trace_sensors, Quantity};
use candela_render::{ColourChoice, LoadOptions, RenderOptions, Scene};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// View options taken out of the command line before clap sees it (they are
/// Radiance-style multi-word options such as `-vp 1 2 3`).
pub const VIEW_ARG: &str = "--view-words";

/// Words each Radiance view option takes after it.
fn view_option_arity(word: &str) -> Option<usize> {
    match word {
        "-vtv" | "-vtl" | "-vth" | "-vta" | "-vtc" | "-vts" => Some(0),
        "-vp" | "-vd" | "-vu" => Some(3),
        "-vh" | "-vv" | "-vs" | "-vl" | "-vo" | "-va" | "-vf" => Some(1),
        _ => None,
    }
}

/// Moves Radiance view options of `render`, `interp`, `glare` and `composite` into one `--view-words`
/// argument.
pub fn gather_view_options(args: Vec<String>) -> Vec<String> {
    if !matches!(
        args.get(1).map(String::as_str),
        Some("render" | "interp" | "glare" | "composite")
    ) {
        return args;
    }
    let mut out = Vec::with_capacity(args.len());
    let mut words: Vec<String> = Vec::new();
    let mut i = 0;
    while i < args.len() {
        match view_option_arity(&args[i]) {
            Some(k) if i > 1 => {
                let end = (i + 1 + k).min(args.len());
                words.extend(args[i..end].iter().cloned());
                i = end;
            }
            _ => {
                out.push(args[i].clone());
                i += 1;
            }
        }
    }
    if !words.is_empty() {
        out.push(format!("{VIEW_ARG}={}", words.join(" ")));
    }
    out
}

/// Builds a view from Radiance view words, reading `-vf` files in place.
pub fn parse_view(words: &str, base: Option<View>) -> Result<View> {
    Ok(View::from_words(words, base)?)
}

/// Scene, sky and colour options shared by `render` and `trace`.
#[derive(Debug, Args, Clone)]
pub struct SceneArgs {
    /// The MGF scene (metres; `ies` and `i` paths relative to it).
    pub scene: PathBuf,
    /// Add a sky with sun: clear, intermediate, overcast or uniform as gensky makes
    /// them, or perez, gendaylit's all-weather sky from --direct-normal and
    /// --diffuse-horizontal (all need --date, --time, --lat, --lon, --tz).
    #[arg(long)]
    pub sky: Option<String>,
    /// Perez sky: direct normal irradiance, W/m² (illuminance in lux with --sky-lux).
    #[arg(long)]
    pub direct_normal: Option<f64>,
    /// Perez sky: diffuse horizontal irradiance, W/m² (illuminance in lux with --sky-lux).
    #[arg(long)]
    pub diffuse_horizontal: Option<f64>,
    /// Perez sky: the two values are illuminances in lux (gendaylit -L).
    #[arg(long)]
    pub sky_lux: bool,
    /// Date for the sky, YYYY-MM-DD.
    #[arg(long)]
    pub date: Option<String>,
    /// Local standard time for the sky, HH:MM or decimal hours.
    #[arg(long)]
    pub time: Option<String>,
    /// Latitude, degrees north.
    #[arg(long, allow_hyphen_values = true)]
    pub lat: Option<f64>,
    /// Longitude, degrees east (west negative).
    #[arg(long, allow_hyphen_values = true)]
    pub lon: Option<f64>,
    /// Time zone of the clock, hours east of Greenwich.
    #[arg(long, allow_hyphen_values = true)]
    pub tz: Option<f64>,
    /// Turbidity of the clear sky's zenith formula.
    #[arg(long, default_value_t = 2.45)]
    pub turbidity: f64,
    /// Ground reflectance for the sky's ground glow.
    #[arg(long, default_value_t = 0.2)]
    pub ground_reflectance: f64,
    /// Light the scene with an environment map instead of a sky: a 2:1
    /// latitude-longitude HDR picture of radiance (x east, y north, z up; the top row the
    /// zenith, the left edge north, the middle south; as `candela probe` writes them),
    /// seen in the background and sampled by luminance.
    #[arg(long, value_name = "MAP", conflicts_with = "sky")]
    pub env: Option<PathBuf>,
    /// Turn the environment map about +z, degrees counter-clockwise seen from above.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub env_rotate: f64,
    /// Multiply the environment map's radiance (for maps not in absolute units).
    #[arg(long, default_value_t = 1.0)]
    pub env_scale: f64,
    /// Keep the sun in the environment map's pixels instead of making it a disc source.
    #[arg(long)]
    pub no_sun_extract: bool,
    /// Rendering space every spectrum is prefiltered into (seed App. C): auto, sharp,
    /// srgb or xyz. `auto` predicts, from the scene's own reflectance and emitter
    /// spectra, how far each space's per-channel products fall from the spectral
    /// colours of single and paired reflections, takes the closest (Sharp on ties) and
    /// says why. `radiance` multiplies colours channel by channel in Radiance's RGB, as
    /// Radiance does (for comparing with it).
    #[arg(long, default_value = "auto")]
    pub space: String,
    /// Dominant illuminant to prefilter for (A, D65, F2, 3000K, ..., or a file of
    /// `wavelength,value` lines); default: D65 with a sky, else the emitters'
    /// flux-weighted mix.
    #[arg(long)]
    pub illuminant: Option<String>,
    /// Subdivisions per quarter circle for the curved entities reduced to faces: tori
    /// and prisms always, cylinders, cones and rings when they emit, are panes, or
    /// with --facet-curves.
    #[arg(long, default_value_t = 5)]
    pub nqcdivs: usize,
    /// Reduce cylinders, cones and rings to faces instead of tracing them as exact
    /// surfaces (analytic is the default, as in Radiance).
    #[arg(long)]
    pub facet_curves: bool,
    /// Expand MGF includes into world triangles instead of instancing them (each
    /// included file is otherwise stored once and placed by its transforms).
    #[arg(long)]
    pub flatten_includes: bool,
    /// Fill the scene with a uniform grey participating medium (fog, mist) of this
    /// extinction coefficient, 1/m (the mean free path is its inverse). Light from the
    /// sky and sun cannot cross it: only sources inside light the scene.
    #[arg(long, value_name = "PER_METRE")]
    pub medium: Option<f32>,
    /// Single-scattering albedo of --medium (1: scatters only; 0: absorbs only).
    #[arg(long, default_value_t = 1.0, requires = "medium")]
    pub medium_albedo: f32,
    /// Henyey–Greenstein asymmetry of --medium (0 isotropic, towards 1 forward).
    #[arg(
        long,
        default_value_t = 0.0,
        requires = "medium",
        allow_negative_numbers = true
    )]
    pub medium_g: f32,
    /// Most scattering events per path (in the medium as on surfaces).
    #[arg(long, default_value_t = 8)]
    pub bounces: u32,
    /// Seed of the sample sequence (same seed, same picture, any thread count).
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
}

/// Reads a latitude-longitude map as radiance in the scene's rendering space: the
/// picture's colours to linear sRGB, its photometric scale and exposure to Radiance
/// units (cd/m² / 179), times `scale`.
pub fn load_environment_map(
    path: &Path,
    scene: &Scene,
    rotate_deg: f64,
    scale: f64,
) -> Result<candela_render::envmap::EnvMap> {
    use anyhow::Context;
    if !(scale.is_finite() && scale > 0.0) {
        bail!("--env-scale {scale}: expected a positive number");
    }
    if !rotate_deg.is_finite() {
        bail!("--env-rotate {rotate_deg}: expected a number of degrees");
    }
    let mut img = candela_image::io::read(path)?.image;
    let c = img.channels().count();
    if let Some(k) = img.data().iter().position(|v| !v.is_finite() || *v < 0.0) {
        let px = k / c;
        bail!(
            "{}: pixel {},{} holds {}: an environment map's radiance must be finite and not negative",
            path.display(),
            px % img.width() as usize,
            px / img.width() as usize,
            img.data()[k]
        );
    }
    if img.channels() == candela_image::Channels::Y {
        let (w, h) = (img.width(), img.height());
        let data: Vec<f32> = img.data().iter().flat_map(|&v| [v; 3]).collect();
        let scale = (img.photometric_scale, img.exposure);
        img = Image::from_data(w, h, candela_image::Channels::Rgb, data)?;
        (img.photometric_scale, img.exposure) = scale;
    } else {
        img.convert_colorimetry(Colorimetry::srgb())
            .with_context(|| format!("{}: cannot convert its colours to sRGB", path.display()))?;
    }
    let k = (img.cd_per_unit() / candela_image::image::RADIANCE_SCALE * scale) as f32;
    let m = scene.output_to_render();
    let c = img.channels().count();
    let texels: Vec<candela_render::math::V3> = img
        .data()
        .chunks_exact(c)
        .map(|p| {
            let v = [p[0] * k, p[1] * k, p[2] * k];
            candela_render::math::v3(
                m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
                m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
                m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
            )
            .max(candela_render::math::V3::ZERO)
        })
        .collect();
    candela_render::envmap::EnvMap::new(
        img.width() as usize,
        img.height() as usize,
        texels,
        rotate_deg,
    )
    .with_context(|| format!("{}", path.display()))
}

/// Loads the scene of `a` with embedded files, adds the sky, builds the BVH.
pub fn load_scene(
    a: &SceneArgs,
    text: Option<&str>,
    embedded: Vec<(String, String)>,
) -> Result<Scene> {
    load_scene_bands(a, text, embedded, None)
}

/// As [`load_scene`], in spectral band mode when `bands` is given.
pub fn load_scene_bands(
    a: &SceneArgs,
    text: Option<&str>,
    embedded: Vec<(String, String)>,
    bands: Option<[f64; 3]>,
) -> Result<Scene> {
    let colour = ColourChoice {
        space: a.space.clone(),
        illuminant: a.illuminant.clone(),
        daylight: a.sky.is_some() || a.env.is_some(),
        bands,
    };
    let opts = LoadOptions {
        nqcdivs: a.nqcdivs,
        embedded,
        flatten_includes: a.flatten_includes,
        facet_curves: a.facet_curves,
    };
    let mut scene = match text {
        Some(t) => candela_render::load_str(&a.scene.display().to_string(), t, &colour, &opts)?,
        None => candela_render::load_file(&a.scene, &colour, &opts)?,
    };
    if let Some(kind) = &a.sky {
        scene.set_sky(make_sky(a, kind)?);
    }
    if let Some(path) = &a.env {
        let map = load_environment_map(path, &scene, a.env_rotate, a.env_scale)?;
        if let Some(sun) = scene.set_environment_map(map, !a.no_sun_extract) {
            let d = sun.direction;
            eprintln!(
                "candela: {}: sun taken out of the map as a disc source: {} pixels, {:.2e} sr, altitude {:.1} deg, azimuth {:.1} deg east of north (--no-sun-extract keeps it in the map)",
                path.display(),
                sun.texels,
                sun.solid_angle,
                d.z.clamp(-1.0, 1.0).asin().to_degrees(),
                d.x.atan2(d.y).to_degrees().rem_euclid(360.0)
            );
        }
    }
    if let Some(e) = a.medium {
        scene.medium = Some(
            candela_render::medium::Medium::new(e, a.medium_albedo, a.medium_g)
                .map_err(anyhow::Error::msg)?,
        );
    }
    scene.finish();
    if bands.is_some_and(|b| b[0] > 380.0) {
        return Ok(scene); // warnings were printed for the first band
    }
    for w in &scene.stats.warnings {
        eprintln!("candela: warning: {w}");
    }
    if scene.stats.degenerate_faces > 0 {
        eprintln!(
            "candela: warning: {} degenerate face(s) skipped",
            scene.stats.degenerate_faces
        );
    }
    if !scene.has_lights() {
        eprintln!("candela: warning: the scene has no light sources (no ed emitters, ies luminaires or --sky); the picture will be black");
    }
    Ok(scene)
}

fn make_sky(a: &SceneArgs, kind: &str) -> Result<candela_render::light::SkyModel> {
    use candela_render::sky_setup::{build_sky, SkyKind, SkySpec};
    let kind = SkyKind::from_name(kind, a.direct_normal, a.diffuse_horizontal, a.sky_lux)?;
    let need = |what: &str| anyhow::anyhow!("--sky needs {what}");
    let date = crate::scene_cmds::parse_date(a.date.as_deref().ok_or_else(|| need("--date"))?)?;
    let hour = crate::scene_cmds::parse_time(a.time.as_deref().ok_or_else(|| need("--time"))?)?;
    let site = candela_scene::sky::Site {
        latitude: a.lat.ok_or_else(|| need("--lat"))?,
        longitude: a.lon.ok_or_else(|| need("--lon"))?,
        time_zone: a.tz.ok_or_else(|| need("--tz"))?,
    };
    let (sky, warning) = build_sky(&SkySpec {
        kind,
        date,
        hour,
        site,
        turbidity: a.turbidity,
        ground_reflectance: a.ground_reflectance,
    })?;
    if let Some(w) = warning {
        eprintln!("candela: warning: {w}");
    }
    Ok(sky)
}

/// Options of `candela render`.
#[derive(Debug, Args)]
#[command(
    after_help = "View options are Radiance's: -vtv|-vtl|-vth|-vta|-vtc|-vts, -vp X Y Z, -vd X Y Z, \
-vu X Y Z, -vh DEG, -vv DEG, -vs S, -vl L, -vo D, -va D and -vf FILE (a view file or a picture's \
VIEW line), applied in order over the default view -vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 45 -vv 45.\n\n\
Examples:\n  candela render room.mgf -o room.hdr -vf room.vf -x 640 -y 480 --spp 256\n  \
candela render office.mgf -o office.exr -vp 2 1 1.5 -vd 0 1 0 -vh 70 -vv 50 \\\n      \
--sky clear --date 2026-03-21 --time 10:30 --lat 52 --lon 4.4 --tz 1 --noise 0.02\n\n\
The picture is radiance in W/sr/m^2 (179 lm/W, so luminance = 179 Y cd/m^2), linear sRGB \
primaries with a D65 white, absolute colorimetry. Ctrl-C stops early and writes the picture so far."
)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub ambient: crate::ambient_opts::AmbientArgs,
    /// Output picture (.hdr, .exr, .pfm, .tif, ...). Float formats keep colours outside
    /// the output primaries (negative components); RGBE cannot and clips them.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Primaries of the output picture: an RGB space name (srgb, the default, radiance,
    /// rec2020, acescg, sharp, ...) or xyz (a `.hdr` output is then XYZE, which holds
    /// every colour). A `.xyze` output defaults to xyz.
    #[arg(long)]
    pub primaries: Option<String>,
    /// Depth file, as `rpict -z`: the distance along each pixel's centre ray to the
    /// first surface (raw 32-bit floats in the machine's byte order, top row first, no
    /// header; 1e10 where the ray meets nothing), for `pinterp` and reprojection.
    #[arg(short = 'z', value_name = "FILE.zbf")]
    pub depth: Option<PathBuf>,
    /// Most horizontal pixels (one of -x/-y shrinks to keep square pixels, as rpict).
    #[arg(short = 'x', default_value_t = 512)]
    pub x: u32,
    /// Most vertical pixels.
    #[arg(short = 'y', default_value_t = 512)]
    pub y: u32,
    /// Samples per pixel (the most, with --noise).
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// Adaptive sampling: stop a pixel when the standard error of its luminance is
    /// below this fraction of it (e.g. 0.02).
    #[arg(long)]
    pub noise: Option<f32>,
    /// Time budget in seconds: no sampling pass starts that would end after it
    /// (--spp stays the most). (`--time` is the sky's clock time.)
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Irradiance picture, as rpict -i: each pixel is the irradiance (W/m², so 179·Y
    /// is illuminance in lux) on the surface it sees; `candela falsecolor -i` maps it.
    #[arg(short = 'i', long)]
    pub irradiance: bool,
    /// Full spectral rendering: 81 wavelengths every 5 nm from 380 to 780 nm, three per
    /// pass through the renderer, integrated with the CIE 1931 colour-matching functions
    /// (the reference for the RGB modes; 27 times the work). Not with --denoise.
    #[arg(long)]
    pub spectral: bool,
    /// Filter the Monte Carlo noise (edge-avoiding à-trous wavelets guided by albedo,
    /// normal and depth); the unfiltered picture goes to OUT with `_raw` added.
    #[arg(long)]
    pub denoise: bool,
    /// Also write the per-pixel standard error of luminance (cd/m^2) as a grey picture.
    #[arg(long)]
    pub error_map: Option<PathBuf>,
    /// Most memory the render may take, in bytes or with a K, M, G or T suffix (powers
    /// of 1024), e.g. 8G. By default the memory the system reports available; a render
    /// whose estimate exceeds it is refused before anything is allocated.
    #[arg(long, value_parser = parse_bytes)]
    pub max_memory: Option<u64>,
    /// Quiet: no progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Render only strip I of N (rows split evenly, 1-based) into OUT, for rendering
    /// one picture on several machines; `candela stitch` puts the strips together,
    /// bit-identical to the picture rendered at once with the same seed.
    #[arg(long, value_name = "I/N")]
    pub tile: Option<String>,
    #[arg(long = "view-words", hide = true, default_value = "")]
    pub view_words: String,
}

static STOP: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_interrupt(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
    // A second Ctrl-C ends the program the usual way.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
    }
}

fn catch_interrupt() {
    #[cfg(unix)]
    unsafe {
        libc::signal(
            libc::SIGINT,
            on_interrupt as *const () as libc::sighandler_t,
        );
    }
}

/// Summary of a render for the caller.
pub struct RenderSummary {
    pub rendered: candela_render::Rendered,
    pub seconds: f64,
}

/// Renders with a progress bar; shared by `render` and the demo.
pub fn render_with_progress_cached(
    scene: &Scene,
    opts: &RenderOptions,
    cache: Option<&candela_render::integrator::CachedIndirect>,
    quiet: bool,
) -> Result<RenderSummary> {
    let t0 = Instant::now();
    let total = opts.spp as u64 * opts.width as u64 * opts.height as u64;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% {msg} (ETA {eta})",
        )
        .expect("valid template"),
    );
    catch_interrupt();
    let progress = |p: candela_render::render::Progress| {
        bar.set_position(p.samples);
        let secs = t0.elapsed().as_secs_f64().max(1e-3);
        bar.set_message(format!(
            "{:.2} M samples/s, pass {}",
            p.samples as f64 / secs / 1e6,
            p.pass
        ));
    };
    let r = match cache {
        Some(c) => candela_render::render::render_cached(scene, opts, c, &STOP, &progress)?,
        None => candela_render::render(scene, opts, &STOP, &progress)?,
    };
    bar.finish_and_clear();
    Ok(RenderSummary {
        rendered: r,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// As [`render_with_progress_cached`] without a cache.
pub fn render_with_progress(
    scene: &Scene,
    opts: &RenderOptions,
    quiet: bool,
) -> Result<RenderSummary> {
    render_with_progress_cached(scene, opts, None, quiet)
}

/// Places irradiance-cache records for the view of `opts` (reading and writing the
/// ambient file), then renders with the cache.
fn render_ambient(
    scene: &Scene,
    opts: &mut RenderOptions,
    amb: &crate::ambient_opts::AmbientArgs,
    quiet: bool,
) -> Result<(RenderSummary, crate::ambient_opts::AmbientRun)> {
    use candela_render::ambient::placement::view_sites;
    let params = amb.params(opts.settings.max_bounces)?;
    opts.settings = amb.settings(scene, &params);
    let mut run = crate::ambient_opts::AmbientRun::start(amb, scene, params, quiet)?;
    catch_interrupt();
    let t0 = Instant::now();
    let proj = opts.view.projection()?;
    let levels = view_sites(
        scene,
        &proj,
        opts.width,
        opts.height,
        opts.seed,
        opts.irradiance,
    );
    run.place(scene, &levels, &opts.settings, &STOP, quiet);
    let ctx = run.context(scene, opts.seed);
    let mut s = render_with_progress_cached(scene, opts, Some(&ctx), quiet)?;
    s.seconds = t0.elapsed().as_secs_f64();
    let misses = ctx.misses.load(Ordering::Relaxed);
    drop(ctx);
    if let Some(n) = run.save()? {
        if !quiet {
            eprintln!("ambient file: {n} records written");
        }
    }
    if !quiet {
        eprintln!("{}", run.summary(misses));
    }
    Ok((s, run))
}

/// A byte count with an optional K, M, G or T suffix (powers of 1024; `B`, `iB`
/// accepted after it).
pub fn parse_bytes(text: &str) -> std::result::Result<u64, String> {
    let t = text.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, shift) = match t.chars().last().map(|c| c.to_ascii_uppercase()) {
        Some('K') => (&t[..t.len() - 1], 10),
        Some('M') => (&t[..t.len() - 1], 20),
        Some('G') => (&t[..t.len() - 1], 30),
        Some('T') => (&t[..t.len() - 1], 40),
        _ => (t, 0),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a size such as 8G, 512M or 1000000"))?;
    if !v.is_finite() || v < 0.0 || v * (1u64 << shift) as f64 > u64::MAX as f64 {
        return Err(format!("{text:?} is not a usable size"));
    }
    Ok((v * (1u64 << shift) as f64) as u64)
}

/// Write a rendered picture in the requested output primaries (sRGB when none; `.xyze`
/// means XYZ), warning unless `quiet` when an RGBE file must clip colours outside its
/// primaries. Returns the image as written.
fn write_picture(
    path: &Path,
    mut img: Image,
    spec: &WriteSpec,
    primaries: Option<&str>,
    quiet: bool,
) -> Result<Image> {
    let xyze = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xyze"));
    let target = match primaries {
        Some(p) if p.eq_ignore_ascii_case("xyz") => Some(Colorimetry::Xyz),
        Some(p) => Some(Colorimetry::from_space(&candela_color::RgbSpace::by_name(
            p,
        )?)),
        None if xyze => Some(Colorimetry::Xyz),
        None => None,
    };
    if let Some(t) = target {
        img.convert_colorimetry(t)?;
    }
    if spec.format == Format::Radiance && img.colorimetry != Colorimetry::Xyz && !quiet {
        let clipped = pixels_with_negative_components(&img);
        if clipped > 0 {
            let share = 100.0 * clipped as f64 / (img.width() as f64 * img.height() as f64);
            eprintln!(
                "warning: {}: {clipped} pixels ({share:.2} %) have colours outside the output \
                 primaries; RGBE cannot hold their negative components and clips them (their \
                 colour shifts). Write .exr, .pfm or .tif to keep them, or --primaries xyz \
                 for an XYZE picture.",
                path.display()
            );
        }
    }
    candela_image::io::write(path, &img, spec)?;
    Ok(img)
}

/// Pixels with a colour component below -1e-6 of their largest one (what RGBE clips).
fn pixels_with_negative_components(img: &Image) -> usize {
    let c = img.channels().count();
    if c < 3 {
        return 0;
    }
    img.data()
        .chunks_exact(c)
        .filter(|p| {
            let top = p[0].max(p[1]).max(p[2]);
            top > 0.0 && p[..3].iter().any(|&v| v < -1e-6 * top)
        })
        .count()
}

/// Runs `candela render`.
pub fn run_render(a: RenderArgs) -> Result<()> {
    if let Some(tile) = &a.tile {
        return run_tile(&a, tile);
    }
    if a.spectral {
        return run_spectral(a);
    }
    let scene = load_scene(&a.scene, None, Vec::new())?;
    let opts = options_of(&a)?;
    let (w, h) = (opts.width, opts.height);
    if !a.quiet {
        print_scene(&scene);
    }
    let spec = WriteSpec::for_path(&a.output, None, None)?;
    check_depth_target(a.depth.as_deref())?;
    let mut opts = opts;
    let (s, ambient) = if a.ambient.enabled() {
        let (s, run) = render_ambient(&scene, &mut opts, &a.ambient, a.quiet)?;
        (s, Some(run))
    } else {
        (render_with_progress(&scene, &opts, a.quiet)?, None)
    };
    let mut img = s.rendered.image.clone();
    img.header.push(provenance("render", &a.scene, &opts));
    if let Some(run) = &ambient {
        img.header.push(run.header_line());
    }
    if let Some(raw) = &s.rendered.raw {
        let mut raw = raw.clone();
        raw.header = img.header.clone();
        let path = raw_path(&a.output);
        write_picture(&path, raw, &spec, a.primaries.as_deref(), true)?;
    }
    let img = write_picture(&a.output, img, &spec, a.primaries.as_deref(), a.quiet)?;
    if let Some(path) = &a.error_map {
        write_error_map(path, &s.rendered, w, h)?;
    }
    if let Some(path) = &a.depth {
        write_depth(path, &scene, &opts)?;
    }
    if !a.quiet {
        report(&s, &img, &a.output);
    }
    Ok(())
}

/// Render options from the command line for a view.
fn options_of(a: &RenderArgs) -> Result<RenderOptions> {
    let view = parse_view(&a.view_words, None)?;
    let proj = view.projection()?;
    let (w, h) = candela_render::render::fit_resolution(proj.v_size / proj.h_size, a.x, a.y);
    Ok(RenderOptions {
        width: w,
        height: h,
        view,
        spp: a.spp,
        noise: a.noise,
        seed: a.scene.seed,
        first_sample: 0,
        settings: Settings {
            max_bounces: a.scene.bounces,
            ..Settings::default()
        },
        time_limit: a.time_limit,
        denoise: a.denoise,
        irradiance: a.irradiance,
        max_memory: a.max_memory,
    })
}

/// `candela render --spectral`: the picture as the integral over 81 wavelengths, rendered
/// in rounds over every band so that Ctrl-C still writes a whole picture.
fn run_spectral(a: RenderArgs) -> Result<()> {
    use candela_render::spectral::render_spectral;
    if a.denoise {
        bail!("--spectral renders the reference without filtering; leave out --denoise");
    }
    if a.ambient.enabled() {
        bail!("--spectral is the brute-force reference; it does not take the ambient (irradiance cache) options");
    }
    let opts = options_of(&a)?;
    let spec = WriteSpec::for_path(&a.output, None, None)?;
    check_depth_target(a.depth.as_deref())?;
    let t0 = Instant::now();
    let bands = candela_render::colour::band_triples();
    catch_interrupt();
    let load = |k: usize, band: [f64; 3]| {
        load_scene_bands(&a.scene, None, Vec::new(), Some(band))
            .map_err(|e| candela_render::RenderError::Options(format!("band {}: {e:#}", k + 1)))
    };
    let mut printed = false;
    let render = |scene: &Scene, o: &RenderOptions, k: usize, round: usize| {
        if !a.quiet {
            if !printed {
                print_scene(scene);
                printed = true;
            }
            eprintln!(
                "round {}, band {}/{}: {:?} nm, {} samples/pixel",
                round + 1,
                k + 1,
                bands.len(),
                bands[k],
                o.spp
            );
        }
        render_with_progress(scene, o, a.quiet)
            .map(|s| s.rendered)
            .map_err(|e| candela_render::RenderError::Options(format!("{e:#}")))
    };
    let r = render_spectral(&opts, &STOP, load, render)?;
    let mut img = r.image;
    let note = if r.stopped { ", stopped early" } else { "" };
    img.header.push(format!(
        "{} --spectral",
        provenance("render", &a.scene, &opts)
    ));
    let img = write_picture(&a.output, img, &spec, a.primaries.as_deref(), a.quiet)?;
    if let Some(path) = &a.depth {
        // Depth does not depend on wavelength: any band's scene has the geometry.
        let scene = load_scene_bands(&a.scene, None, Vec::new(), Some(bands[0]))?;
        write_depth(path, &scene, &opts)?;
    }
    if !a.quiet {
        let secs = t0.elapsed().as_secs_f64();
        let lum = img.luminance_values()?;
        let mean = lum.iter().sum::<f64>() / lum.len() as f64 * img.cd_per_unit();
        eprintln!(
            "wrote {} (spectral, 81 wavelengths, {} round(s){note}): {} x {}, {:.1} s ({:.2} M samples/s), mean luminance {mean:.4} cd/m^2",
            a.output.display(),
            r.rounds,
            img.width(),
            img.height(),
            secs,
            r.total_samples as f64 / secs / 1e6
        );
    }
    Ok(())
}

/// `dir/name_raw.ext` for `dir/name.ext`.
pub fn raw_path(p: &Path) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match p.extension() {
        Some(e) => format!("{stem}_raw.{}", e.to_string_lossy()),
        None => format!("{stem}_raw"),
    };
    p.with_file_name(name)
}

/// Prints what the scene holds.
pub fn print_scene(scene: &Scene) {
    let st = &scene.stats;
    let c = scene.colour.as_ref().expect("loaded scenes have colours");
    eprintln!(
        "scene: {} faces -> {} triangles, {} spheres, {} cones/cylinders, {} rings, {} emitting primitives, {} luminaires{}",
        st.faces,
        st.triangles,
        st.spheres,
        st.cones,
        st.rings,
        st.emitters,
        st.luminaires,
        if scene.environment.is_some() {
            ", sky"
        } else {
            ""
        }
    );
    if st.instances > 0 {
        eprintln!(
            "instancing: {} placements of {} prototypes (an included file per entry context) stand for {} triangles",
            st.instances,
            scene.prototypes.len(),
            st.instanced_triangles
        );
    }
    eprintln!(
        "colour: prefiltered into {} for {}",
        c.space_name(),
        c.illuminant
    );
    if let Some(why) = &c.space_reason {
        eprintln!("colour: {why}");
    }
}

fn provenance(cmd: &str, a: &SceneArgs, o: &RenderOptions) -> String {
    format!(
        "candela {cmd} {} -x {} -y {} --spp {}{} --bounces {} --space {} --seed {}{}",
        a.scene.display(),
        o.width,
        o.height,
        o.spp,
        o.noise.map(|n| format!(" --noise {n}")).unwrap_or_default(),
        o.settings.max_bounces,
        a.space,
        a.seed,
        a.sky
            .as_ref()
            .map(|k| format!(
                " --sky {k} --date {} --time {} --lat {} --lon {} --tz {}",
                a.date.as_deref().unwrap_or("?"),
                a.time.as_deref().unwrap_or("?"),
                a.lat.unwrap_or(0.0),
                a.lon.unwrap_or(0.0),
                a.tz.unwrap_or(0.0)
            ))
            .unwrap_or_default()
    )
}

fn report(s: &RenderSummary, img: &candela_image::Image, out: &Path) {
    let r = &s.rendered;
    let lum = img.luminance_values().unwrap_or_default();
    let mean = lum.iter().sum::<f64>() / lum.len().max(1) as f64 * img.cd_per_unit();
    let spp_mean = r.samples.iter().map(|&k| k as f64).sum::<f64>() / r.samples.len().max(1) as f64;
    eprintln!(
        "{}{}: {} x {}, {:.1} samples/pixel, {:.1} s ({:.2} M samples/s), mean luminance {:.4} cd/m^2",
        if r.stopped { "stopped early; wrote " } else { "wrote " },
        out.display(),
        img.width(),
        img.height(),
        spp_mean,
        s.seconds,
        r.total_samples as f64 / s.seconds.max(1e-9) / 1e6,
        mean
    );
}

/// Refuses a depth file whose folder does not exist before anything is rendered.
fn check_depth_target(path: Option<&Path>) -> Result<()> {
    if let Some(p) = path {
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            bail!(
                "-z {}: folder {} does not exist",
                p.display(),
                dir.display()
            );
        }
    }
    Ok(())
}

fn write_depth(path: &Path, scene: &Scene, o: &RenderOptions) -> Result<()> {
    let proj = o.view.projection()?;
    let z = candela_render::depth::depth_buffer(scene, &proj, o.width, o.height);
    candela_image::io::write_bytes(path, &candela_render::depth::depth_bytes(&z))?;
    Ok(())
}

fn write_error_map(path: &Path, r: &candela_render::Rendered, w: u32, h: u32) -> Result<()> {
    let mut img = candela_image::Image::new(w, h, candela_image::Channels::Rgb)?;
    img.colorimetry = candela_image::Colorimetry::srgb();
    for (i, v) in r.variance.iter().enumerate() {
        let e = v.max(0.0).sqrt();
        img.data_mut()[3 * i..3 * i + 3].copy_from_slice(&[e, e, e]);
    }
    candela_image::io::write(path, &img, &WriteSpec::for_path(path, None, None)?)?;
    Ok(())
}

/// `candela render --tile I/N`: one strip of rows of the picture, with the header
/// lines `candela stitch` needs (candela_render::tiles).
fn run_tile(a: &RenderArgs, tile: &str) -> Result<()> {
    use candela_render::tiles::{check_splittable, mark_tile, render_rows, Tile};
    let tile = Tile::parse(tile)?;
    let refused = [
        (a.spectral, "--spectral"),
        (a.error_map.is_some(), "--error-map"),
        (a.depth.is_some(), "-z"),
        (
            a.ambient.enabled(),
            "the ambient (irradiance cache) options",
        ),
    ];
    if let Some((_, what)) = refused.iter().find(|(on, _)| *on) {
        bail!("--tile does not take {what}: render the whole picture for it");
    }
    let scene = load_scene(&a.scene, None, Vec::new())?;
    let opts = options_of(a)?;
    check_splittable(&opts)?;
    let rows = tile.rows(opts.height)?;
    let spec = WriteSpec::for_path(&a.output, None, None)?;
    if !a.quiet {
        print_scene(&scene);
    }
    let t0 = Instant::now();
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(opts.spp as u64 * opts.width as u64 * (rows.end - rows.start) as u64)
    };
    catch_interrupt();
    let progress = |p: candela_render::render::Progress| bar.set_position(p.samples);
    let r = render_rows(&scene, &opts, rows.clone(), &STOP, &progress)?;
    bar.finish_and_clear();
    if r.stopped {
        bail!(
            "interrupted: strip {}/{} not written (a strip with fewer samples would not stitch into the picture)",
            tile.index,
            tile.count
        );
    }
    let mut img = r.image;
    img.header.push(provenance("render", &a.scene, &opts));
    mark_tile(&mut img, tile, opts.width, opts.height)?;
    write_picture(&a.output, img, &spec, a.primaries.as_deref(), a.quiet)?;
    if !a.quiet {
        eprintln!(
            "wrote {}: strip {}/{}, rows {}..{} of {} x {}, {:.1} s",
            a.output.display(),
            tile.index,
            tile.count,
            rows.start,
            rows.end,
            opts.width,
            opts.height,
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// Options of `candela trace`.
#[derive(Debug, Args)]
#[command(
    after_help = "Reads lines `x y z dx dy dz` from standard input and prints, per line, the \
radiance arriving at x y z from direction -d (looking along d) as `r g b` (W/sr/m^2, linear sRGB \
primaries), or with -I the irradiance on a surface at x y z facing d (W/m^2), or with --lux one \
illuminance value in lux. Like rtrace (-I) for sensor grids:\n\n  \
candela trace room.mgf -I --lux --spp 4096 < grid.pts > lux.txt"
)]
pub struct TraceArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub ambient: crate::ambient_opts::AmbientArgs,
    /// Irradiance on a surface facing the direction instead of radiance along it.
    #[arg(short = 'I')]
    pub irradiance: bool,
    /// Print luminous values only: illuminance (lux) with -I, luminance (cd/m^2)
    /// without.
    #[arg(long)]
    pub lux: bool,
    /// Samples per point.
    #[arg(long, default_value_t = 1024)]
    pub spp: u32,
}

/// `candela trace` with the irradiance cache: records placed at the sensors (or the
/// surfaces their rays see), then each sensor traced with the cache.
fn trace_ambient(
    scene: &Scene,
    sensors: &[candela_render::sensor::Sensor],
    quantity: Quantity,
    a: &TraceArgs,
) -> Result<Vec<[f32; 3]>> {
    use candela_render::ambient::sensors::{sensor_sites, trace_sensors_cached};
    let params = a.ambient.params(a.scene.bounces)?;
    let settings = a.ambient.settings(scene, &params);
    let mut run = crate::ambient_opts::AmbientRun::start(&a.ambient, scene, params, true)?;
    let levels = sensor_sites(scene, sensors, quantity, a.scene.seed);
    run.place(scene, &levels, &settings, &STOP, true);
    let ctx = run.context(scene, a.scene.seed);
    let values = trace_sensors_cached(
        scene,
        sensors,
        quantity,
        a.spp,
        a.scene.seed,
        &settings,
        &ctx,
    );
    let misses = ctx.misses.load(Ordering::Relaxed);
    drop(ctx);
    run.save()?;
    eprintln!("{}", run.summary(misses));
    Ok(values)
}

/// Runs `candela trace`.
pub fn run_trace(a: TraceArgs) -> Result<()> {
    if a.spp == 0 {
        bail!("--spp must be at least 1");
    }
    let scene = load_scene(&a.scene, None, Vec::new())?;
    let sensors = read_sensors(std::io::stdin().lock(), "stdin")?;
    let quantity = if a.irradiance {
        Quantity::Irradiance
    } else {
        Quantity::Radiance
    };
    let values = if a.ambient.enabled() {
        trace_ambient(&scene, &sensors, quantity, &a)?
    } else {
        trace_sensors(
            &scene,
            &sensors,
            quantity,
            a.spp,
            a.scene.seed,
            a.scene.bounces,
        )
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for v in values {
        if a.lux {
            writeln!(out, "{:.6e}", luminous(v))?;
        } else {
            writeln!(out, "{:.6e}\t{:.6e}\t{:.6e}", v[0], v[1], v[2])?;
        }
    }
    Ok(())
}
