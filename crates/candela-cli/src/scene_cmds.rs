//! `candela ies ...` (luminaire photometry, IES LM-63 and EULUMDAT) and `candela sky`
//! (sun position and CIE skies).

use std::path::PathBuf;

use anyhow::Result;
use candela_scene::ies::{
    dist::Distribution, opening::opening_mgf, IesFile, PhotometricType, Tilt,
};
use clap::{Args, Subcommand};

/// Subcommands of `candela ies`.
#[derive(Debug, Subcommand)]
pub enum IesCommand {
    /// Describe an IES file: version, type, lumens (rated and integrated), beam and field
    /// angles, maximum candela.
    Info(IesInfoArgs),
    /// Candela values: reads `H V` angle pairs (degrees, the file's photometric system)
    /// from standard input, one per line, and prints the interpolated candela for each.
    Eval(IesEvalArgs),
    /// Write an MGF `ies` entity that places the luminaire (seed App. B: `ies pathname
    /// [-m multiplier] [transform]`), with the file's photometry in comments; or, with
    /// `--geometry`, its luminous opening as emitting MGF faces, as ies2rad does.
    ToMgf(IesToMgfArgs),
}

/// Options of `candela ies to-mgf`.
#[derive(Debug, Args)]
pub struct IesToMgfArgs {
    /// IES LM-63 file (checked by reading it; written as given, relative to the MGF file).
    file: PathBuf,
    /// Candela multiplier (`-m`).
    #[arg(short = 'm', long)]
    multiplier: Option<f64>,
    /// Write the luminous opening (the LM-63 shape: rectangle, box, disk, cylinder,
    /// sphere ..., in metres, nadir down -z, 0° along x) as faces of a one-sided material
    /// whose diffuse emittance `ed` is the luminaire's flux over their area, so that
    /// `candela mgf stats` reports that flux. The flux is the integrated distribution
    /// times `-m` and, with TILT data, the tilt factor at 0°. A point opening is refused.
    #[arg(long)]
    geometry: bool,
    /// MGF transform arguments after `--` (e.g. `-- -rz 90 -t 1 2 2.7`).
    #[arg(last = true, allow_hyphen_values = true)]
    xform: Vec<String>,
}

/// Options of `candela ies eval`.
#[derive(Debug, Args)]
pub struct IesEvalArgs {
    /// IES LM-63 file.
    file: PathBuf,
}

/// Options of `candela ies info`.
#[derive(Debug, Args)]
pub struct IesInfoArgs {
    /// IES LM-63 file.
    file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `candela ies`.
pub fn run_ies(cmd: IesCommand) -> Result<()> {
    match cmd {
        IesCommand::Info(a) => info(a),
        IesCommand::Eval(a) => eval(a),
        IesCommand::ToMgf(a) => to_mgf(a),
    }
}

fn to_mgf(a: IesToMgfArgs) -> Result<()> {
    let f = IesFile::read_any(&a.file)?;
    let d = Distribution::new(&f);
    let name = a.file.display().to_string();
    if name.chars().any(char::is_whitespace) {
        anyhow::bail!("{name}: MGF cannot name a file with white space in its path");
    }
    // TILT data scale the output with the lamp's tilt: the factor at 0° (lamp as
    // measured in its luminaire's usual position) for the flux reported and emitted
    let tilt = match &f.tilt {
        Tilt::None => 1.0,
        Tilt::Include(t) | Tilt::File(_, t) => t.factor(0.0),
    };
    let scale = a.multiplier.unwrap_or(1.0) * tilt;
    let lumens = d.total_lumens() * scale;
    println!("# candela ies to-mgf {name}");
    println!(
        "# {} type {:?}, {:.2} lm computed, max {:.2} cd, opening {}",
        f.version,
        f.photometric_type,
        lumens,
        d.max_candela() * scale,
        f.shape().name()
    );
    if tilt != 1.0 {
        println!("# TILT factor at 0 degrees: {tilt}");
    }
    if a.geometry {
        let stem = a
            .file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let material: String = std::iter::once("ies_".to_string())
            .chain(stem.chars().map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '-' {
                    c.to_string()
                } else {
                    "_".to_string()
                }
            }))
            .collect();
        let text = opening_mgf(&f, lumens, &material, &a.xform)
            .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        print!("{text}");
        return Ok(());
    }
    let mut line = format!("ies {name}");
    if let Some(m) = a.multiplier {
        line.push_str(&format!(" -m {m}"));
    }
    for x in &a.xform {
        line.push(' ');
        line.push_str(x);
    }
    println!("{line}");
    Ok(())
}

fn eval(a: IesEvalArgs) -> Result<()> {
    use std::io::{BufRead, Write};
    let d = Distribution::new(&IesFile::read_any(&a.file)?);
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for (n, line) in stdin.lock().lines().enumerate() {
        let line = line?;
        let v: Vec<&str> = line.split_whitespace().collect();
        if v.is_empty() {
            continue;
        }
        let parse = |s: &str| {
            s.parse::<f64>()
                .map_err(|_| anyhow::anyhow!("stdin:{}: not an angle: {s:?}", n + 1))
        };
        if v.len() != 2 {
            anyhow::bail!("stdin:{}: expected two angles `H V`, got {line:?}", n + 1);
        }
        writeln!(out, "{}", d.candela(parse(v[0])?, parse(v[1])?))?;
    }
    Ok(())
}

fn info(a: IesInfoArgs) -> Result<()> {
    let f = IesFile::read_any(&a.file)?;
    let d = Distribution::new(&f);
    let lumens = d.total_lumens();
    let (p0, p1) = (d.spread(0.0), d.spread(90.0));
    let ptype = match f.photometric_type {
        PhotometricType::C => "C",
        PhotometricType::B => "B",
        PhotometricType::A => "A",
    };
    let tilt = match &f.tilt {
        Tilt::None => "NONE".to_string(),
        Tilt::Include(_) => "INCLUDE".to_string(),
        Tilt::File(p, _) => p.display().to_string(),
    };
    let units = match f.units {
        candela_scene::ies::Units::Feet => "feet",
        candela_scene::ies::Units::Meters => "meters",
    };
    let plane_names = match f.photometric_type {
        PhotometricType::C => ("C0-180", "C90-270"),
        _ => ("horizontal", "vertical"),
    };
    if a.json {
        let v = serde_json::json!({
            "file": a.file.display().to_string(),
            "version": f.version.to_string(),
            "photometric_type": ptype,
            "tilt": tilt,
            "lamps": f.lamps,
            "lamp_lumens": f.lamp_lumens(),
            "multiplier": f.multiplier,
            "ballast_factor": f.ballast_factor,
            "ballast_lamp_factor": f.ballast_lamp_factor,
            "candela_scale": f.candela_scale(),
            "input_watts": f.input_watts,
            "units": units,
            "width": f.width, "length": f.length, "height": f.height,
            "shape": f.shape().name(),
            "symmetry": f.symmetry().name(),
            "vertical_angles": f.vertical_angles.len(),
            "horizontal_angles": f.horizontal_angles.len(),
            "computed_lumens": lumens,
            "max_candela": d.max_candela(),
            "beam_angle": [p0.beam, p1.beam],
            "field_angle": [p0.field, p1.field],
            "planes": [plane_names.0, plane_names.1],
            "keywords": f.keywords.iter().map(|(k, v)| serde_json::json!([k, v])).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("file:              {}", a.file.display());
    println!("version:           {}", f.version);
    for (k, v) in &f.keywords {
        if !k.is_empty() {
            println!("  [{k}] {}", v.replace('\n', " / "));
        }
    }
    println!("photometric type:  {ptype}");
    println!("tilt:              {tilt}");
    println!(
        "angles:            {} vertical x {} horizontal",
        f.vertical_angles.len(),
        f.horizontal_angles.len()
    );
    println!("symmetry:          {}", f.symmetry().name());
    println!(
        "opening:           {} ({} x {} x {} {units})",
        f.shape().name(),
        f.width,
        f.length,
        f.height
    );
    match f.lamp_lumens() {
        Some(l) => println!("lamp lumens:       {l} ({} lamps)", f.lamps),
        None => println!("lamp lumens:       absolute photometry"),
    }
    println!(
        "multipliers:       {} x ballast {} x ballast-lamp {} = {}",
        f.multiplier,
        f.ballast_factor,
        f.ballast_lamp_factor,
        f.candela_scale()
    );
    println!("input watts:       {}", f.input_watts);
    println!("computed lumens:   {lumens:.2}");
    if let Some(l) = f.lamp_lumens() {
        println!("efficiency:        {:.1} %", 100.0 * lumens / l);
    }
    println!("max candela:       {:.2}", d.max_candela());
    println!(
        "beam angle (50%):  {:.2} ({}), {:.2} ({})",
        p0.beam, plane_names.0, p1.beam, plane_names.1
    );
    println!(
        "field angle (10%): {:.2} ({}), {:.2} ({})",
        p0.field, plane_names.0, p1.field, plane_names.1
    );
    Ok(())
}

/// Options of `candela sky`.
#[derive(Debug, Args)]
pub struct SkyArgs {
    /// Date, YYYY-MM-DD.
    #[arg(long)]
    date: String,
    /// Local standard time, HH:MM or decimal hours.
    #[arg(long)]
    time: String,
    /// Latitude, degrees north.
    #[arg(long, allow_hyphen_values = true)]
    lat: f64,
    /// Longitude, degrees east (west negative).
    #[arg(long, allow_hyphen_values = true)]
    lon: f64,
    /// Time zone of the clock, hours east of Greenwich (e.g. -8).
    #[arg(long, allow_hyphen_values = true)]
    tz: f64,
    /// Sky type: clear, intermediate, overcast or uniform (gensky), or perez (gendaylit's
    /// all-weather sky from --direct-normal and --diffuse-horizontal).
    #[arg(long = "type", default_value = "clear")]
    kind: String,
    /// Perez sky: direct normal irradiance, W/m² (or illuminance in lux with --lux).
    #[arg(long, allow_hyphen_values = true)]
    direct_normal: Option<f64>,
    /// Perez sky: diffuse horizontal irradiance, W/m² (or illuminance in lux with --lux).
    #[arg(long, allow_hyphen_values = true)]
    diffuse_horizontal: Option<f64>,
    /// Perez sky: the two values are illuminances in lux (gendaylit -L) instead of
    /// irradiances in W/m² (gendaylit -W).
    #[arg(long)]
    lux: bool,
    /// Perez sky: dew point, °C (gendaylit -d; sets the precipitable water of the
    /// efficacy models; default gives 2 cm).
    #[arg(long, allow_hyphen_values = true, default_value_t = candela_scene::perez::DEFAULT_DEW_POINT_C)]
    dew_point: f64,
    /// Perez sky: scale the sky so that its numerically integrated horizontal illuminance
    /// equals the diffuse horizontal value exactly, instead of gendaylit's 145-direction
    /// sum (off by up to a few per cent).
    #[arg(long)]
    exact_normalization: bool,
    /// Linke-style turbidity of gensky's clear-sky zenith formula.
    #[arg(long, default_value_t = 2.45)]
    turbidity: f64,
    /// Ground reflectance.
    #[arg(long, default_value_t = 0.2)]
    ground_reflectance: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Read `dx dy dz` directions (x east, y north, z up) from standard input and print
    /// the sky radiance (W/sr/m², Radiance units) for each.
    #[arg(long)]
    eval: bool,
    /// Write the sky (with its ground, and the sun's flux in the texels it covers) as a
    /// latitude-longitude environment map for `render --env` (candela's convention:
    /// azimuth from north towards east across the picture, the top row the zenith).
    #[arg(long, value_name = "FILE")]
    map: Option<std::path::PathBuf>,
    /// Height of the --map picture in pixels (its width is twice that).
    #[arg(long, default_value_t = 256)]
    map_height: u32,
}

/// The sky as a latitude-longitude map of `height` rows: each texel the sky's mean
/// radiance over it (4 x 4 points), plus the sun's flux spread over the texel holding
/// the sun's centre, so that the map's irradiance keeps the sun's.
fn write_sky_map(
    path: &std::path::Path,
    height: u32,
    radiance: impl Fn([f64; 3]) -> f64 + Sync,
    sun: Option<([f64; 3], f64, f64)>,
) -> Result<()> {
    use candela_image::{io, Channels, Colorimetry, Image};
    use rayon::prelude::*;
    use std::f64::consts::PI;
    if !(2..=16384).contains(&height) {
        anyhow::bail!("--map-height {height}: expected 2 to 16384");
    }
    let (w, h) = (2 * height as usize, height as usize);
    let mut lum: Vec<f64> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let (i, j) = (k % w, k / w);
            let mut sum = 0.0;
            for a in 0..4 {
                let th = PI * (j as f64 + (a as f64 + 0.5) / 4.0) / h as f64;
                for b in 0..4 {
                    let ph = 2.0 * PI * (i as f64 + (b as f64 + 0.5) / 4.0) / w as f64;
                    sum += radiance([th.sin() * ph.sin(), th.sin() * ph.cos(), th.cos()]);
                }
            }
            sum / 16.0
        })
        .collect();
    if let Some((d, radiance, solid_angle)) = sun {
        let th = d[2].clamp(-1.0, 1.0).acos();
        let ph = d[0].atan2(d[1]).rem_euclid(2.0 * PI);
        let j = ((th / PI * h as f64) as usize).min(h - 1);
        let i = ((ph / (2.0 * PI) * w as f64) as usize).min(w - 1);
        let t0 = PI * j as f64 / h as f64;
        let t1 = PI * (j + 1) as f64 / h as f64;
        let texel = (t0.cos() - t1.cos()) * 2.0 * PI / w as f64;
        lum[j * w + i] += radiance * solid_angle / texel;
    }
    let data: Vec<f32> = lum.iter().flat_map(|&v| [v as f32; 3]).collect();
    let mut img = Image::from_data(w as u32, h as u32, Channels::Rgb, data)?;
    img.colorimetry = Colorimetry::radiance();
    img.header.push("candela sky --map: latitude-longitude, azimuth from north towards east, top row the zenith".into());
    io::write(path, &img, &io::WriteSpec::for_path(path, None, None)?)?;
    eprintln!(
        "wrote {} ({} x {} latitude-longitude map)",
        path.display(),
        w,
        h
    );
    Ok(())
}

pub(crate) fn parse_date(s: &str) -> Result<(i32, u32, u32)> {
    let p: Vec<&str> = s.split('-').collect();
    let bad = || anyhow::anyhow!("--date {s:?}: expected YYYY-MM-DD");
    if p.len() != 3 {
        return Err(bad());
    }
    let (y, m, d) = (
        p[0].parse::<i32>().map_err(|_| bad())?,
        p[1].parse::<u32>().map_err(|_| bad())?,
        p[2].parse::<u32>().map_err(|_| bad())?,
    );
    if !(1..=12).contains(&m) || !(1..=31).contains(&d) {
        return Err(bad());
    }
    Ok((y, m, d))
}

pub(crate) fn parse_time(s: &str) -> Result<f64> {
    let bad = || anyhow::anyhow!("--time {s:?}: expected HH:MM or decimal hours");
    let h = match s.split_once(':') {
        Some((h, m)) => {
            h.parse::<f64>().map_err(|_| bad())? + m.parse::<f64>().map_err(|_| bad())? / 60.0
        }
        None => s.parse::<f64>().map_err(|_| bad())?,
    };
    if !(0.0..=24.0).contains(&h) {
        return Err(bad());
    }
    Ok(h)
}

/// Reads `dx dy dz` lines from standard input and prints `f` of each normalised direction.
fn eval_directions(f: impl Fn([f64; 3]) -> f64) -> Result<()> {
    use std::io::{BufRead, Write};
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line?;
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| anyhow::anyhow!("stdin:{}: not a direction: {line:?}", n + 1))?;
        if v.is_empty() {
            continue;
        }
        if v.len() != 3 {
            anyhow::bail!("stdin:{}: expected `dx dy dz`", n + 1);
        }
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if !len.is_finite() || len <= 0.0 {
            anyhow::bail!("stdin:{}: zero or non-finite direction", n + 1);
        }
        writeln!(out, "{}", f([v[0] / len, v[1] / len, v[2] / len]))?;
    }
    Ok(())
}

/// `candela sky --type perez`: gendaylit's Perez all-weather sky.
fn run_perez(a: SkyArgs, (y, m, d): (i32, u32, u32), hour: f64) -> Result<()> {
    use candela_scene::perez::{day_number, PerezInput, PerezOptions, PerezSky};
    use candela_scene::sky::{sun_position, Site};
    let unit = if a.lux { "lux" } else { "W/m2" };
    let get = |v: Option<f64>, name: &str| -> Result<f64> {
        let v = v.ok_or_else(|| anyhow::anyhow!("--type perez needs --{name} ({unit})"))?;
        if !v.is_finite() || v < 0.0 {
            anyhow::bail!("--{name} {v}: must be a finite value >= 0 ({unit})");
        }
        Ok(v)
    };
    let dn = get(a.direct_normal, "direct-normal")?;
    let dh = get(a.diffuse_horizontal, "diffuse-horizontal")?;
    if !(0.0..=1.0).contains(&a.ground_reflectance) {
        anyhow::bail!(
            "--ground-reflectance {}: must be in 0..1",
            a.ground_reflectance
        );
    }
    let input = PerezInput::new(dn, dh, a.lux);
    let site = Site {
        latitude: a.lat,
        longitude: a.lon,
        time_zone: a.tz,
    };
    let sun = sun_position(y, m, d, hour, &site);
    let opts = PerezOptions {
        ground_reflectance: a.ground_reflectance,
        dew_point: a.dew_point,
    };
    let mut sky = PerezSky::gendaylit(input, &sun, day_number(m, d), &opts)?;
    let rescale = if a.exact_normalization {
        sky.normalize_exactly(200)
    } else {
        1.0
    };
    let integral = sky.horizontal_illuminance(200);
    if a.eval {
        return eval_directions(|d| sky.radiance(d));
    }
    if let Some(path) = &a.map {
        let sun = sky.solar_radiance.map(|r| {
            let half = (0.5 * sky.sun_diameter).to_radians();
            (sky.sun, r, 2.0 * std::f64::consts::PI * (1.0 - half.cos()))
        });
        return write_sky_map(path, a.map_height, |d| sky.radiance(d), sun);
    }
    if let Some(why) = sky.dark {
        eprintln!("candela sky: warning: {why}; the sky is dark (gendaylit's error sky)");
    }
    let k = sky.coefficients;
    if a.json {
        let v = serde_json::json!({
            "solar_position_algorithm": "Michalsky 1988 (Astronomical Almanac low precision), as gendaylit -y",
            "sky": "perez",
            "altitude": sun.altitude,
            "azimuth_from_south_west_positive": sun.azimuth,
            "direction": sun.direction,
            "declination": sun.declination,
            "solar_time": sun.solar_time,
            "sky_sun_direction": sky.sun,
            "sky_sun_altitude": sky.altitude,
            "epsilon": sky.epsilon,
            "delta": sky.delta,
            "precipitable_water_cm": sky.precipitable_water,
            "day_number": sky.day_number,
            "eccentricity": sky.eccentricity,
            "air_mass": sky.air_mass,
            "coefficients": {"a": k[0], "b": k[1], "c": k[2], "d": k[3], "e": k[4]},
            "direct_normal_irradiance": sky.direct_normal_irradiance,
            "diffuse_horizontal_irradiance": sky.diffuse_horizontal_irradiance,
            "direct_normal_illuminance": sky.direct_normal_illuminance,
            "diffuse_horizontal_illuminance": sky.diffuse_horizontal_illuminance,
            "diffuse_efficacy": sky.diffuse_efficacy,
            "direct_efficacy": sky.direct_efficacy,
            "diffuse_normalization": sky.diffuse_normalization,
            "zenith_radiance": sky.zenith,
            "ground_radiance": sky.ground,
            "solar_radiance": sky.solar_radiance,
            "sun_diameter_deg": sky.sun_diameter,
            "dark": sky.dark,
            "normalization": if a.exact_normalization { "exact" } else { "gendaylit 145 directions" },
            "exact_normalization_factor": rescale,
            "integrated_horizontal_illuminance": integral,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("solar position:    Michalsky (1988) almanac algorithm, as gendaylit -y");
    println!("local solar time:  {:.3} h", sun.solar_time);
    println!(
        "sun altitude:      {:.4} deg, azimuth {:.4} deg (from south, west positive)",
        sun.altitude, sun.azimuth
    );
    println!(
        "sun direction:     {:.6} {:.6} {:.6} (x east, y north, z up)",
        sky.sun[0], sky.sun[1], sky.sun[2]
    );
    println!("sky:               Perez all-weather (gendaylit)");
    if let Some(why) = sky.dark {
        println!("dark sky:          {why}");
        return Ok(());
    }
    println!(
        "clearness eps:     {:.4}   brightness delta: {:.4}   water: {:.3} cm",
        sky.epsilon, sky.delta, sky.precipitable_water
    );
    println!(
        "coefficients:      a {:.6} b {:.6} c {:.6} d {:.6} e {:.6}",
        k[0], k[1], k[2], k[3], k[4]
    );
    println!(
        "direct normal:     {:.2} W/m2, {:.1} lux (efficacy {:.2} lm/W)",
        sky.direct_normal_irradiance, sky.direct_normal_illuminance, sky.direct_efficacy
    );
    println!(
        "diffuse horiz.:    {:.2} W/m2, {:.1} lux (efficacy {:.2} lm/W)",
        sky.diffuse_horizontal_irradiance, sky.diffuse_horizontal_illuminance, sky.diffuse_efficacy
    );
    println!(
        "normalisation:     {:.4e} ({}); sky integrates to {:.1} lux",
        sky.diffuse_normalization,
        if a.exact_normalization {
            format!("exact, x{rescale:.4} of gendaylit's")
        } else {
            "gendaylit's 145-direction sum".to_string()
        },
        integral
    );
    println!("zenith radiance:   {:.4e} W/sr/m2 (179 lm/W)", sky.zenith);
    println!("ground radiance:   {:.4e} W/sr/m2", sky.ground);
    if let Some(s) = sky.solar_radiance {
        println!(
            "solar radiance:    {s:.4e} W/sr/m2 (disc {:.3} deg)",
            sky.sun_diameter
        );
    }
    Ok(())
}

/// Runs `candela sky`.
pub fn run_sky(a: SkyArgs) -> Result<()> {
    use candela_scene::sky::{sun_position, Site, Sky, SkyType};
    let (y, m, d) = parse_date(&a.date)?;
    let hour = parse_time(&a.time)?;
    if a.kind == "perez" {
        return run_perez(a, (y, m, d), hour);
    }
    if a.direct_normal.is_some() || a.diffuse_horizontal.is_some() || a.lux {
        anyhow::bail!("--direct-normal, --diffuse-horizontal and --lux need --type perez");
    }
    let kind = match a.kind.as_str() {
        "clear" => SkyType::Clear,
        "intermediate" => SkyType::Intermediate,
        "overcast" => SkyType::Overcast,
        "uniform" => SkyType::Uniform,
        k => {
            anyhow::bail!("--type {k:?}: expected clear, intermediate, overcast, uniform or perez")
        }
    };
    let site = Site {
        latitude: a.lat,
        longitude: a.lon,
        time_zone: a.tz,
    };
    let sun = sun_position(y, m, d, hour, &site);
    let sky = Sky::gensky(kind, &sun, a.turbidity, a.ground_reflectance);
    if a.eval {
        return eval_directions(|d| sky.radiance(d));
    }
    if let Some(path) = &a.map {
        // gensky's solar disc is 0.5 degrees across.
        let disc = 2.0 * std::f64::consts::PI * (1.0 - 0.25f64.to_radians().cos());
        let sun = sky.solar_radiance.map(|r| (sky.sun, r, disc));
        return write_sky_map(path, a.map_height, |d| sky.radiance(d), sun);
    }
    if a.json {
        let v = serde_json::json!({
            "solar_position_algorithm": "Michalsky 1988 (Astronomical Almanac low precision), as gensky -y",
            "altitude": sun.altitude,
            "azimuth_from_south_west_positive": sun.azimuth,
            "direction": sun.direction,
            "declination": sun.declination,
            "solar_time": sun.solar_time,
            "sky": a.kind,
            "zenith_luminance_cd_m2": sky.zenith_luminance,
            "zenith_radiance": sky.zenith,
            "ground_radiance": sky.ground,
            "normalization": sky.norm,
            "solar_radiance": sky.solar_radiance,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("solar position:    Michalsky (1988) almanac algorithm, as gensky -y");
    println!("local solar time:  {:.3} h", sun.solar_time);
    println!("declination:       {:.4} deg", sun.declination);
    println!(
        "sun altitude:      {:.4} deg, azimuth {:.4} deg (from south, west positive)",
        sun.altitude, sun.azimuth
    );
    println!(
        "sun direction:     {:.6} {:.6} {:.6} (x east, y north, z up)",
        sun.direction[0], sun.direction[1], sun.direction[2]
    );
    println!("sky:               CIE {}", a.kind);
    println!(
        "zenith luminance:  {:.1} cd/m2 (radiance {:.4e} W/sr/m2 at 203 lm/W)",
        sky.zenith_luminance, sky.zenith
    );
    println!("ground radiance:   {:.4e} W/sr/m2", sky.ground);
    if let Some(s) = sky.solar_radiance {
        println!("solar radiance:    {s:.4e} W/sr/m2");
    }
    Ok(())
}
