//! `candela ies ...`: luminaire photometry (IES LM-63).

use std::path::PathBuf;

use anyhow::Result;
use candela_scene::ies::{dist::Distribution, IesFile, PhotometricType, Tilt};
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
    }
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
