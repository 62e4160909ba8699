//! `candela daylight`: climate-based annual daylight of a scene (the two-phase
//! daylight-coefficient method of Radiance's rfluxmtx + gendaymtx + dctimestep) and the
//! metrics a daylighting report quotes: DA, sDA, ASE, UDI, and the daylight factor.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use candela_color::RgbSpace;
use candela_daylight::matrix::{write_matrix, Matrix, MatrixFormat};
use candela_daylight::metrics::{
    annual_sunlight_exposure, daylight_autonomy, daylight_factor, spatial_daylight_autonomy,
    useful_daylight_illuminance, Blinds, HourlyIlluminance, Occupancy, SdaOptions,
};
use candela_daylight::patches::SkyPatches;
use candela_daylight::sky_matrix::{sky_matrix, sun_steps, SkyMatrixOptions};
use candela_daylight::timestep::timestep_illuminance;
use candela_daylight::weather::read_weather;
use candela_image::io;
use candela_render::coefficients::{
    daylight_coefficients, direct_sun_factors, CoefficientOptions, PatchBounds,
};
use candela_render::sensor::{luminous, read_sensors, trace_sensors, Quantity, Sensor};
use candela_render::workplane::workplane_grid;
use candela_render::{ColourChoice, LoadOptions, Scene};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

use crate::daylight_plan::{write_plan, PlanLayer};

/// How hourly illuminance is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HourlyFormat {
    /// `hourly.csv`: one row per time step (month, day, hour, then lux per sensor).
    Csv,
    /// `hourly.f32`: little-endian float32, sensor-major (sensors × steps), with
    /// `hourly.json` giving the shape.
    Binary,
    /// Not written.
    None,
}

/// Options of `candela daylight`.
#[derive(Debug, Args)]
#[command(after_help = "\
Annual (climate-based) daylight by the two-phase method: for every sensor the daylight \
coefficients of the sky patches (Reinhart subdivision --mf, patch 0 the ground) are traced \
once, then each hour's illuminance is the coefficients times that hour's Perez sky from the \
weather file, as Radiance's rfluxmtx -I, gendaymtx and dctimestep make it. Direct sun for ASE \
is traced separately to the sun's exact position every hour.

Sensors: --points FILE (x y z dx dy dz lines, as rtrace reads them) or --grid SPACING over the \
upward faces of the --floor material at --height above them.

Metrics (occupied hours: --occupied 8,18, local standard time, every day, as IES LM-83): \
daylight autonomy DA (--da 300 lx), spatial daylight autonomy sDA 300 lx / 50 % (with LM-83's \
operable-shading rule when --blinds-closed gives the scene with its blinds closed), annual sunlight exposure ASE 1000 lx / 250 h (direct sun only), useful \
daylight illuminance UDI 100-2000 lx and its fell-short and exceeded parts, and with \
--daylight-factor the daylight factor under the CIE overcast sky.

Writes into the --output folder: sensors.csv (per sensor: position and every metric), \
summary.json, hourly.csv (or .f32), plan pictures da.png, udi.png, ase.png (df.png) for grids, \
and report.html.

Examples:
  candela daylight office.mgf --weather amsterdam.epw --grid 0.5 --floor floor -o study
  candela daylight office.mgf --weather site.tmy3.csv --points desks.pts --mf 2 -o study
  candela daylight office.mgf --daylight-factor --grid 0.5 -o df")]
pub struct DaylightArgs {
    /// The MGF scene (metres, z up, y north) with its windows.
    scene: PathBuf,
    /// Weather file: EPW, TMY3 CSV or Radiance .wea.
    #[arg(long)]
    weather: Option<PathBuf>,
    /// Sensor points file (x y z dx dy dz per line).
    #[arg(long)]
    points: Option<PathBuf>,
    /// A sensor grid of this spacing (m) over the floor.
    #[arg(long)]
    grid: Option<f64>,
    /// Height of the grid above the floor, m.
    #[arg(long, default_value_t = 0.75)]
    height: f64,
    /// Material whose upward faces are the floor for --grid.
    #[arg(long, default_value = "floor")]
    floor: String,
    /// Output folder.
    #[arg(short = 'o', long)]
    output: PathBuf,
    /// Reinhart sky subdivision (1 = Tregenza's 145 patches, 2 = 577, 4 = 2305).
    #[arg(long, default_value_t = 1)]
    mf: u32,
    /// Diffuse bounces, counting the one at the sensor (Radiance's -ab).
    #[arg(long, default_value_t = 3)]
    bounces: u32,
    /// Paths per sensor for the interreflected part of the coefficients (like rfluxmtx's -ad).
    #[arg(long, default_value_t = 16384)]
    paths: u32,
    /// Rays per sensor for the directly seen sky, shared among the patches (each on a
    /// jittered grid).
    #[arg(long, default_value_t = 65536)]
    direct_rays: u32,
    /// Seed of the sample sequences.
    #[arg(long, default_value_t = 1)]
    seed: u32,
    /// Ground reflectance outside (gendaymtx -g).
    #[arg(long, default_value_t = 0.2)]
    ground_reflectance: f64,
    /// Daylight autonomy threshold, lux.
    #[arg(long, default_value_t = 300.0)]
    da: f64,
    /// UDI bounds LOW,HIGH in lux.
    #[arg(long, default_value = "100,2000")]
    udi: String,
    /// Occupied hours START,END (local standard time, every day).
    #[arg(long, default_value = "8,18")]
    occupied: String,
    /// Also compute the daylight factor under the CIE overcast sky (no weather needed).
    #[arg(long)]
    daylight_factor: bool,
    /// Samples per sensor for the daylight factor.
    #[arg(long, default_value_t = 16384)]
    df_spp: u32,
    /// Rendering space for the materials (auto, sharp, srgb, radiance, xyz).
    #[arg(long, default_value = "auto")]
    space: String,
    /// Also write the coefficient matrix (Radiance matrix format, as rfluxmtx writes it).
    #[arg(long)]
    coefficients: Option<PathBuf>,
    /// The same scene with its operable shading (blinds) closed: sDA then follows IES
    /// LM-83's rule, taking this scene's illuminance in every occupied hour in which more
    /// than 2 % of the sensors get over 1000 lx of direct sun.
    #[arg(long, value_name = "SCENE.mgf")]
    blinds_closed: Option<PathBuf>,
    /// Use this coefficient matrix (e.g. from rfluxmtx) instead of tracing.
    #[arg(long)]
    use_coefficients: Option<PathBuf>,
    /// Hourly illuminance output.
    #[arg(long, value_enum, default_value_t = HourlyFormat::Csv)]
    hourly: HourlyFormat,
}

fn pair(text: &str, what: &str) -> Result<(f64, f64)> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("{what} {text}: expected two numbers A,B"))?;
    match v[..] {
        [a, b] if a.is_finite() && b.is_finite() && a < b => Ok((a, b)),
        _ => bail!("{what} {text}: expected two numbers A,B with A < B"),
    }
}

fn load(args: &DaylightArgs) -> Result<Scene> {
    load_path(args, &args.scene)
}

fn load_path(args: &DaylightArgs, path: &Path) -> Result<Scene> {
    let colour = ColourChoice {
        space: args.space.clone(),
        illuminant: None,
        daylight: true,
        bands: None,
    };
    let mut scene = candela_render::load_file(path, &colour, &LoadOptions::default())
        .with_context(|| format!("cannot load {}", path.display()))?;
    scene.finish();
    for w in &scene.stats.warnings {
        eprintln!("candela: warning: {w}");
    }
    Ok(scene)
}

fn sensors(args: &DaylightArgs, scene: &Scene) -> Result<Vec<Sensor>> {
    match (&args.points, args.grid) {
        (Some(_), Some(_)) => bail!("give either --points or --grid, not both"),
        (None, None) => {
            bail!("no sensors: give --points FILE or --grid SPACING (with --floor MATERIAL)")
        }
        (Some(p), None) => {
            let f =
                std::fs::File::open(p).with_context(|| format!("cannot open {}", p.display()))?;
            let s = read_sensors(std::io::BufReader::new(f), &p.display().to_string())?;
            if s.is_empty() {
                bail!("{}: no sensor points", p.display());
            }
            Ok(s)
        }
        (None, Some(spacing)) => Ok(workplane_grid(scene, &args.floor, spacing, args.height)?),
    }
}

fn bar(len: u64, what: &str) -> Result<ProgressBar> {
    let b = ProgressBar::new(len);
    b.set_style(ProgressStyle::with_template(&format!(
        "{what} {{bar:30}} {{pos}}/{{len}} sensors, {{elapsed}} (eta {{eta}})"
    ))?);
    Ok(b)
}

/// Linear sRGB (the renderer's output) to Radiance's RGB, in which gendaymtx's sky and
/// the luminance weights 0.265, 0.670, 0.065 are given.
fn to_radiance_rgb(rows: &mut [[f32; 3]]) -> Result<()> {
    let m = RgbSpace::srgb().conversion_to(&RgbSpace::radiance(), None)?;
    for v in rows.iter_mut() {
        let x = m.apply([v[0] as f64, v[1] as f64, v[2] as f64]);
        *v = [x[0] as f32, x[1] as f32, x[2] as f32];
    }
    Ok(())
}

fn coefficient_matrix(
    args: &DaylightArgs,
    scene: &Scene,
    sensors: &[Sensor],
    patches: &SkyPatches,
) -> Result<Matrix> {
    if let Some(path) = &args.use_coefficients {
        let m = candela_daylight::matrix::read_matrix(path)?;
        if m.rows != sensors.len() || m.cols != patches.len() || m.comps != 3 {
            bail!(
                "{}: a {} x {} x {} matrix, expected {} sensors x {} patches x 3",
                path.display(),
                m.rows,
                m.cols,
                m.comps,
                sensors.len(),
                patches.len()
            );
        }
        return Ok(m);
    }
    trace_coefficients(args, scene, sensors, patches, "coefficients")
}

/// The coefficient matrix traced in `scene` (in Radiance's RGB).
fn trace_coefficients(
    args: &DaylightArgs,
    scene: &Scene,
    sensors: &[Sensor],
    patches: &SkyPatches,
    label: &str,
) -> Result<Matrix> {
    let opts = CoefficientOptions {
        paths: args.paths,
        bounces: args.bounces,
        seed: args.seed,
        direct_rays: args.direct_rays,
    };
    let bounds: Vec<PatchBounds> = patches
        .iter()
        .map(|p| PatchBounds {
            altitude: p.altitude,
            azimuth: p.azimuth,
        })
        .collect();
    // A uniform environment lets the paths sample the windows; the coefficients do not
    // depend on its level.
    let mut scene = scene.clone();
    scene.set_sky(candela_render::coefficients::uniform_environment());
    scene.finish();
    let scene = &scene;
    let progress = bar(sensors.len() as u64, label)?;
    let t = Instant::now();
    let mut rows = daylight_coefficients(
        scene,
        sensors,
        &bounds,
        &|d| patches.index_of(d),
        &opts,
        &|n| progress.set_position(n as u64),
    )?;
    progress.finish_and_clear();
    eprintln!(
        "daylight coefficients: {} sensors x {} patches, {} paths each, {} bounces, {:.1} s",
        sensors.len(),
        patches.len(),
        args.paths,
        args.bounces,
        t.elapsed().as_secs_f64()
    );
    to_radiance_rgb(&mut rows)?;
    Ok(Matrix {
        rows: sensors.len(),
        cols: patches.len(),
        comps: 3,
        data: rows.into_iter().flatten().collect(),
    })
}

/// Per-sensor results.
#[derive(Debug, Default, Clone)]
struct SensorMetrics {
    da: f64,
    udi: [f64; 3],
    ase_hours: usize,
    sda_hours: usize,
    sda_pass: bool,
    df: Option<f64>,
    annual_mean: f64,
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    io::write_bytes(path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

fn daylight_factors(
    args: &DaylightArgs,
    scene: &mut Scene,
    sensors: &[Sensor],
) -> Result<(Vec<f64>, f64)> {
    use candela_render::sky_setup::{build_sky, SkyKind, SkySpec};
    use candela_scene::sky::{Site, SkyType};
    // The overcast sky's distribution does not depend on the sun; its level does, and
    // cancels in the ratio.
    let spec = SkySpec {
        kind: SkyKind::Cie(SkyType::Overcast),
        date: (2026, 3, 21),
        hour: 12.0,
        site: Site {
            latitude: 45.0,
            longitude: 0.0,
            time_zone: 0.0,
        },
        turbidity: 2.45,
        ground_reflectance: args.ground_reflectance,
    };
    let (sky, _) = build_sky(&spec)?;
    let exterior = horizontal_sky_illuminance(&sky);
    scene.set_sky(sky);
    scene.finish();
    let progress = bar(sensors.len() as u64, "daylight factor")?;
    progress.set_position(0);
    let values = trace_sensors(
        scene,
        sensors,
        Quantity::Irradiance,
        args.df_spp,
        args.seed,
        args.bounces,
    );
    progress.finish_and_clear();
    let df = values
        .iter()
        .map(|v| daylight_factor(luminous(*v), exterior).map_err(anyhow::Error::from))
        .collect::<Result<Vec<f64>>>()?;
    Ok((df, exterior))
}

/// Unobstructed horizontal illuminance of a sky (lux), ground excluded, by a fine
/// midpoint rule over altitude and azimuth.
fn horizontal_sky_illuminance(sky: &candela_render::light::SkyModel) -> f64 {
    let (na, nz) = (720usize, 360usize);
    let mut sum = 0.0;
    for i in 0..nz {
        let th = (i as f64 + 0.5) / nz as f64 * std::f64::consts::FRAC_PI_2;
        let (s, c) = th.sin_cos();
        let ring = s
            * c
            * (std::f64::consts::FRAC_PI_2 / nz as f64)
            * (2.0 * std::f64::consts::PI / na as f64);
        for j in 0..na {
            let ph = (j as f64 + 0.5) / na as f64 * 2.0 * std::f64::consts::PI;
            sum += sky.radiance([s * ph.cos(), s * ph.sin(), c]) * ring;
        }
    }
    179.0 * sum
}

/// Run `candela daylight`.
pub fn run(args: DaylightArgs) -> Result<()> {
    if args.weather.is_none() && !args.daylight_factor {
        bail!("nothing to compute: give --weather FILE for annual metrics, or --daylight-factor");
    }
    if args.paths == 0 || args.df_spp == 0 {
        bail!("--paths and --df-spp must be at least 1");
    }
    let (udi_low, udi_high) = pair(&args.udi, "--udi")?;
    let (occ_start, occ_end) = pair(&args.occupied, "--occupied")?;
    let weather = args.weather.as_ref().map(read_weather).transpose()?;
    let mut scene = load(&args)?;
    let sensors = sensors(&args, &scene)?;
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    eprintln!("{} sensors", sensors.len());
    let mut per = vec![SensorMetrics::default(); sensors.len()];
    let mut summary = serde_json::Map::new();
    summary.insert("scene".into(), args.scene.display().to_string().into());
    summary.insert("sensors".into(), sensors.len().into());
    let mut layers: Vec<PlanLayer> = Vec::new();

    if let Some(weather) = &weather {
        let opts = SkyMatrixOptions {
            subdivision: args.mf,
            ground_reflectance: [args.ground_reflectance; 3],
            ..SkyMatrixOptions::default()
        };
        let t = Instant::now();
        let sky = sky_matrix(weather, &opts)?;
        eprintln!(
            "sky matrix: {} patches x {} steps from {} ({:.1} s)",
            sky.patches.len(),
            sky.steps(),
            weather.source,
            t.elapsed().as_secs_f64()
        );
        let dc = coefficient_matrix(&args, &scene, &sensors, &sky.patches)?;
        if let Some(path) = &args.coefficients {
            let mut bytes = Vec::new();
            write_matrix(
                &mut bytes,
                &dc,
                MatrixFormat::Ascii,
                Some("candela daylight"),
            )?;
            io::write_bytes(path, &bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        let t = Instant::now();
        let lux = timestep_illuminance(&dc, &sky.matrix)?;
        let steps = sky.steps();
        let hourly = HourlyIlluminance::new(sensors.len(), steps, lux)?;
        let hours: Vec<f64> = sky
            .records
            .iter()
            .map(|&r| weather.records[r].hour)
            .collect();
        let occupancy = Occupancy::daily(hours.iter().copied(), occ_start, occ_end)?;
        // Direct sun at its exact position each hour, for ASE.
        let suns = sun_steps(weather, &opts)?;
        let directions: Vec<[f64; 3]> = suns.iter().map(|s| s.direction).collect();
        let factors = direct_sun_factors(&scene, &sensors, &directions);
        let mut direct = vec![0f32; sensors.len() * steps];
        for (s, row) in direct.chunks_exact_mut(steps).enumerate() {
            for (k, sun) in suns.iter().enumerate() {
                row[sun.column] = factors[s * suns.len() + k] * sun.direct_normal_lux as f32;
            }
        }
        let direct = HourlyIlluminance::new(sensors.len(), steps, direct)?;
        let da = daylight_autonomy(&hourly, &occupancy, args.da)?;
        let udi = useful_daylight_illuminance(&hourly, &occupancy, udi_low, udi_high)?;
        let closed = match &args.blinds_closed {
            Some(path) => {
                let shaded = load_path(&args, path)?;
                let dc =
                    trace_coefficients(&args, &shaded, &sensors, &sky.patches, "blinds closed")?;
                let lux = timestep_illuminance(&dc, &sky.matrix)?;
                Some(HourlyIlluminance::new(sensors.len(), steps, lux)?)
            }
            None => None,
        };
        let sda_opts = match &closed {
            Some(c) => SdaOptions {
                blinds: Blinds::lm83(&direct, c),
                ..SdaOptions::default()
            },
            None => SdaOptions::default(),
        };
        let sda = spatial_daylight_autonomy(&hourly, &occupancy, &sda_opts)?;
        let ase = annual_sunlight_exposure(&direct, &occupancy, 1000.0, 250)?;
        for (s, m) in per.iter_mut().enumerate() {
            m.da = da[s];
            m.udi = [udi[s].fell_short, udi[s].useful, udi[s].exceeded];
            m.ase_hours = ase.hours_above[s];
            m.sda_hours = sda.hours_at_threshold[s];
            m.sda_pass = sda.passing[s];
            let row = hourly.sensor(s).unwrap_or(&[]);
            let occ: Vec<f64> = (0..steps)
                .filter(|&t| occupancy.is_occupied(t))
                .map(|t| row[t] as f64)
                .collect();
            m.annual_mean = occ.iter().sum::<f64>() / occ.len().max(1) as f64;
        }
        eprintln!("metrics: {:.1} s", t.elapsed().as_secs_f64());
        let mean =
            |f: &dyn Fn(&SensorMetrics) -> f64| per.iter().map(f).sum::<f64>() / per.len() as f64;
        summary.insert("weather".into(), weather.source.clone().into());
        summary.insert(
            "site".into(),
            serde_json::json!({"name": weather.site.name, "latitude": weather.site.latitude,
                "longitude": weather.site.longitude, "time_zone": weather.site.time_zone}),
        );
        summary.insert("time_steps".into(), steps.into());
        summary.insert("occupied_hours".into(), occupancy.occupied_hours().into());
        summary.insert("sky_patches".into(), sky.patches.len().into());
        summary.insert(
            "settings".into(),
            serde_json::json!({"mf": args.mf, "bounces": args.bounces, "paths": args.paths,
                "seed": args.seed, "ground_reflectance": args.ground_reflectance,
                "occupied": [occ_start, occ_end]}),
        );
        summary.insert("sDA_300_50".into(), sda.sda.into());
        summary.insert("ASE_1000_250".into(), ase.ase.into());
        summary.insert("mean_DA".into(), mean(&|m| m.da).into());
        summary.insert(
            "mean_UDI".into(),
            serde_json::json!({"fell_short": mean(&|m| m.udi[0]), "useful": mean(&|m| m.udi[1]),
                "exceeded": mean(&|m| m.udi[2])}),
        );
        let shading = match &args.blinds_closed {
            Some(path) => format!(
                "LM-83 operable shading: {} closed in {} of {} occupied hours",
                path.display(),
                sda.blinds_closed.iter().filter(|&&c| c).count(),
                occupancy.occupied_hours()
            ),
            None => "none: sDA without LM-83's operable-shading rule (give --blinds-closed)".into(),
        };
        summary.insert("shading".into(), shading.into());
        write_hourly(&args, weather, &sky.records, &hourly)?;
        layers.push(PlanLayer::new(
            "da",
            &format!("daylight autonomy DA{}", args.da),
            "% of occupied hours",
            per.iter().map(|m| 100.0 * m.da).collect(),
            0.0,
            100.0,
        ));
        layers.push(PlanLayer::new(
            "udi",
            &format!("UDI {udi_low}-{udi_high} lx"),
            "% of occupied hours",
            per.iter().map(|m| 100.0 * m.udi[1]).collect(),
            0.0,
            100.0,
        ));
        layers.push(PlanLayer::new(
            "ase",
            "direct sun above 1000 lx",
            "occupied hours",
            per.iter().map(|m| m.ase_hours as f64).collect(),
            0.0,
            500.0,
        ));
        println!(
            "sDA300/50% {:.1} %   ASE1000/250h {:.1} %   mean DA{} {:.1} %   mean UDI {:.1} % (short {:.1} %, exceeded {:.1} %)",
            100.0 * sda.sda,
            100.0 * ase.ase,
            args.da,
            100.0 * mean(&|m| m.da),
            100.0 * mean(&|m| m.udi[1]),
            100.0 * mean(&|m| m.udi[0]),
            100.0 * mean(&|m| m.udi[2])
        );
    }
    if args.daylight_factor {
        let (df, exterior) = daylight_factors(&args, &mut scene, &sensors)?;
        let mean = df.iter().sum::<f64>() / df.len() as f64;
        let min = df.iter().cloned().fold(f64::INFINITY, f64::min);
        for (m, v) in per.iter_mut().zip(&df) {
            m.df = Some(*v);
        }
        summary.insert(
            "daylight_factor".into(),
            serde_json::json!({"mean": mean, "min": min, "uniformity": min / mean,
                "exterior_horizontal_lux": exterior}),
        );
        layers.push(PlanLayer::new(
            "df",
            "daylight factor (CIE overcast)",
            "%",
            df.clone(),
            0.0,
            10.0,
        ));
        println!(
            "daylight factor: mean {mean:.2} %, min {min:.2} %, uniformity {:.2}",
            min / mean
        );
    }
    write_sensor_table(
        &args.output.join("sensors.csv"),
        &sensors,
        &per,
        weather.is_some(),
    )?;
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(summary.clone()))? + "\n";
    write_text(&args.output.join("summary.json"), &text)?;
    let mut pictures = Vec::new();
    if args.grid.is_some() {
        crate::chart::register_font()?;
        for layer in &layers {
            let path = args.output.join(format!("{}.png", layer.name));
            write_plan(&path, &sensors, layer)?;
            pictures.push((layer.title.clone(), format!("{}.png", layer.name)));
        }
    }
    write_text(
        &args.output.join("report.html"),
        &report_html(&summary, &pictures),
    )?;
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

fn write_hourly(
    args: &DaylightArgs,
    weather: &candela_daylight::weather::Weather,
    records: &[usize],
    hourly: &HourlyIlluminance,
) -> Result<()> {
    match args.hourly {
        HourlyFormat::None => Ok(()),
        HourlyFormat::Binary => {
            let bytes: Vec<u8> = hourly
                .values()
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect();
            io::write_bytes(&args.output.join("hourly.f32"), &bytes)?;
            let shape = serde_json::json!({"sensors": hourly.sensors(), "steps": hourly.steps(),
                "layout": "sensor-major little-endian float32, lux",
                "hours": records.iter().map(|&r| {
                    let w = &weather.records[r];
                    [w.month as f64, w.day as f64, w.hour]
                }).collect::<Vec<_>>()});
            write_text(
                &args.output.join("hourly.json"),
                &(serde_json::to_string(&shape)? + "\n"),
            )
        }
        HourlyFormat::Csv => {
            let mut out = Vec::with_capacity(hourly.steps() * (hourly.sensors() * 8 + 16));
            write!(out, "month,day,hour")?;
            for s in 0..hourly.sensors() {
                write!(out, ",s{s}")?;
            }
            writeln!(out)?;
            for (t, &r) in records.iter().enumerate() {
                let w = &weather.records[r];
                write!(out, "{},{},{}", w.month, w.day, w.hour)?;
                for s in 0..hourly.sensors() {
                    write!(out, ",{:.3}", hourly.values()[s * hourly.steps() + t])?;
                }
                writeln!(out)?;
            }
            io::write_bytes(&args.output.join("hourly.csv"), &out)?;
            Ok(())
        }
    }
}

fn write_sensor_table(
    path: &Path,
    sensors: &[Sensor],
    per: &[SensorMetrics],
    annual: bool,
) -> Result<()> {
    let mut out = String::from("sensor,x,y,z,dx,dy,dz");
    if annual {
        out.push_str(",mean_lux,DA,UDI_short,UDI_useful,UDI_exceeded,sDA_hours,sDA_pass,ASE_hours");
    }
    if per.first().is_some_and(|m| m.df.is_some()) {
        out.push_str(",DF_percent");
    }
    out.push('\n');
    for (i, (s, m)) in sensors.iter().zip(per).enumerate() {
        out.push_str(&format!(
            "{i},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
            s.p.x, s.p.y, s.p.z, s.d.x, s.d.y, s.d.z
        ));
        if annual {
            out.push_str(&format!(
                ",{:.1},{:.4},{:.4},{:.4},{:.4},{},{},{}",
                m.annual_mean,
                m.da,
                m.udi[0],
                m.udi[1],
                m.udi[2],
                m.sda_hours,
                m.sda_pass as u8,
                m.ase_hours
            ));
        }
        if let Some(df) = m.df {
            out.push_str(&format!(",{df:.3}"));
        }
        out.push('\n');
    }
    write_text(path, &out)
}

fn report_html(
    summary: &serde_json::Map<String, serde_json::Value>,
    pictures: &[(String, String)],
) -> String {
    let escape = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut rows = String::new();
    for (k, v) in summary {
        let value = match v {
            serde_json::Value::Number(n) => n
                .as_f64()
                .map(|f| {
                    if f.fract() == 0.0 {
                        format!("{f:.0}")
                    } else {
                        format!("{f:.4}")
                    }
                })
                .unwrap_or_default(),
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        rows.push_str(&format!(
            "<tr><th>{}</th><td>{}</td></tr>\n",
            escape(k),
            escape(&value)
        ));
    }
    let mut figures = String::new();
    for (title, file) in pictures {
        figures.push_str(&format!(
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
            escape(file),
            escape(title),
            escape(title)
        ));
    }
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Daylight report</title>\n\
<style>body{{font-family:sans-serif;margin:2em;max-width:60em}}table{{border-collapse:collapse}}\
th,td{{border:1px solid #ccc;padding:.3em .6em;text-align:left}}figure{{display:inline-block;margin:1em}}</style>\n\
</head><body>\n<h1>Daylight report</h1>\n<p>Fractions are 0&ndash;1; sDA and ASE follow IES LM-83-12 \
(8:00&ndash;18:00 local standard time unless changed); operable shading as the shading row says. Per-sensor values \
are in sensors.csv, hourly illuminance in hourly.csv.</p>\n<table>\n{rows}</table>\n{figures}</body></html>\n"
    )
}
