//! `candela color ...`: colour conversions, spectra and colour differences.

use std::io::{BufRead, Write};
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use candela_color::{
    cct, chromaticity as ch, illuminant, photometry, Cat, DeltaE, Extrapolation, Grid, MgfColor,
    Observer, RgbSpace, Spectrum, Transfer, Xyz,
};
use clap::{Args, Subcommand};
use serde_json::{json, Value};

mod batch;

/// Subcommands of `candela color`.
#[derive(Debug, Subcommand)]
pub enum ColorCommand {
    /// Convert a colour between RGB spaces, XYZ, xyY, L*a*b* and L*u*v*.
    ///
    /// Example: `candela color convert --from srgb --to xyz 0.2 0.4 0.6`
    Convert(ConvertArgs),
    /// Evaluate a spectrum (illuminant, black body, MGF cct, or a CSV file).
    ///
    /// Example: `candela color spectrum --cct 2856 --to xy`
    Spectrum(SpectrumArgs),
    /// Colour difference between two L*a*b* colours.
    ///
    /// Example: `candela color deltae --formula 2000 50 2.6772 -79.7751 50 0 -82.7485`
    Deltae(DeltaeArgs),
    /// Answer JSON requests, one per line on stdin, one JSON answer per line on stdout
    /// (for scripts and the conformance suite; see `conformance/README.md`).
    Batch,
}

/// Options of `candela color convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Source: an RGB space name (radiance, srgb, rec2020, acescg, aces2065-1, display-p3,
    /// adobe-rgb, sharp), or xyz, xyy, lab, luv.
    #[arg(long)]
    from: String,
    /// Destination, same choices as --from.
    #[arg(long)]
    to: String,
    /// Chromatic adaptation between different whites: sharp, bradford, cat02, cat16,
    /// vonkries, xyz, or none to keep XYZ unchanged.
    #[arg(long, default_value = "bradford")]
    cat: String,
    /// Reference white for Lab/Luv, an illuminant name or "x,y" (default: the white of
    /// the RGB side, else D65).
    #[arg(long)]
    white: Option<String>,
    /// RGB values are encoded with the space's transfer function (e.g. sRGB curve); by
    /// default RGB is linear.
    #[arg(long)]
    encoded: bool,
    /// Print a JSON object instead of plain numbers.
    #[arg(long)]
    json: bool,
    /// Decimal places of plain output.
    #[arg(long, default_value_t = 6)]
    precision: usize,
    /// The three input values.
    #[arg(num_args = 3, allow_negative_numbers = true, required = true)]
    values: Vec<f64>,
}

/// Options of `candela color spectrum`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["illuminant", "blackbody", "cct", "file"])))]
pub struct SpectrumArgs {
    /// A CIE illuminant: A, D50, D55, D65, D75, Dnn, E, F1..F12.
    #[arg(long)]
    illuminant: Option<String>,
    /// A black body at this temperature in K (Planck, W/sr/m²/nm, 300..830 nm at 1 nm).
    #[arg(long)]
    blackbody: Option<f64>,
    /// MGF `cct` entity: black body at this temperature on the MGF 380..780 nm grid.
    #[arg(long)]
    cct: Option<f64>,
    /// A CSV file of `wavelength_nm,value` lines (# comments and a header allowed).
    #[arg(long)]
    file: Option<PathBuf>,
    /// What to print: xyz, xy, uv (CIE 1976 u'v'), cct (K and Duv), lumens (683 ∫ V S),
    /// efficacy (lm/W), rgb:SPACE (linear, white Y=1), samples.
    #[arg(long, default_value = "xy")]
    to: String,
    /// Observer: 2 (CIE 1931) or 10 (CIE 1964).
    #[arg(long, default_value = "2")]
    observer: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Decimal places of plain output.
    #[arg(long, default_value_t = 6)]
    precision: usize,
}

/// Options of `candela color deltae`.
#[derive(Debug, Args)]
pub struct DeltaeArgs {
    /// Formula: 76, 94, 94-textiles, 2000.
    #[arg(long, default_value = "2000")]
    formula: String,
    /// Reference L a b, then sample L a b.
    #[arg(num_args = 6, allow_negative_numbers = true, required = true)]
    values: Vec<f64>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Decimal places of plain output.
    #[arg(long, default_value_t = 6)]
    precision: usize,
}

/// Run a `color` subcommand.
pub fn run(cmd: ColorCommand) -> Result<()> {
    match cmd {
        ColorCommand::Convert(a) => convert(a),
        ColorCommand::Spectrum(a) => spectrum(a),
        ColorCommand::Deltae(a) => deltae(a),
        ColorCommand::Batch => batch_stdin(),
    }
}

fn check_finite(values: &[f64]) -> Result<()> {
    for (i, v) in values.iter().enumerate() {
        if !v.is_finite() {
            bail!("value {} is {v}; all values must be finite numbers", i + 1);
        }
    }
    Ok(())
}

fn print_values(values: &[f64], precision: usize) {
    let s: Vec<String> = values.iter().map(|v| format!("{v:.precision$}")).collect();
    println!("{}", s.join(" "));
}

/// A colour representation named on the command line.
enum Repr {
    Rgb(Box<RgbSpace>),
    Xyz,
    Xyy,
    Lab,
    Luv,
}

fn repr(name: &str) -> Result<Repr> {
    Ok(match name.to_ascii_lowercase().as_str() {
        "xyz" => Repr::Xyz,
        "xyy" => Repr::Xyy,
        "lab" => Repr::Lab,
        "luv" => Repr::Luv,
        _ => Repr::Rgb(Box::new(RgbSpace::by_name(name).with_context(|| {
            format!("'{name}' is neither an RGB space nor one of xyz, xyy, lab, luv")
        })?)),
    })
}

/// Parse a white given as an illuminant name or "x,y"; returns XYZ with Y = 1.
pub fn parse_white(text: &str) -> Result<Xyz> {
    if let Some((x, y)) = text.split_once(',') {
        let x: f64 = x
            .trim()
            .parse()
            .with_context(|| format!("bad white x in '{text}'"))?;
        let y: f64 = y
            .trim()
            .parse()
            .with_context(|| format!("bad white y in '{text}'"))?;
        check_finite(&[x, y])?;
        if x <= 0.0 || y <= 0.0 || x + y >= 1.0 {
            bail!("white ({x}, {y}) is not a chromaticity: need x > 0, y > 0, x + y < 1");
        }
        return Ok(ch::xy_to_xyz([x, y]));
    }
    let s = illuminant::by_name(text)?;
    Ok(Observer::Cie1931TwoDegree.cmfs().white_of(&s)?)
}

fn convert(a: ConvertArgs) -> Result<()> {
    check_finite(&a.values)?;
    let from = repr(&a.from)?;
    let to = repr(&a.to)?;
    let cat = if a.cat.eq_ignore_ascii_case("none") {
        None
    } else {
        Some(Cat::from_name(&a.cat)?)
    };
    let v = [a.values[0], a.values[1], a.values[2]];
    let white = match &a.white {
        Some(w) => parse_white(w)?,
        None => match (&from, &to) {
            (Repr::Rgb(s), _) | (_, Repr::Rgb(s)) => s.white_xyz(),
            _ => parse_white("0.3127,0.3290")?,
        },
    };
    // Input -> XYZ.
    let mut xyz = match &from {
        Repr::Rgb(s) => {
            let lin = if a.encoded {
                v.map(|c| s.transfer().decode(c))
            } else {
                v
            };
            s.to_xyz(lin)
        }
        Repr::Xyz => v,
        Repr::Xyy => ch::xyy_to_xyz(v),
        Repr::Lab => ch::lab_to_xyz(v, white),
        Repr::Luv => ch::luv_to_xyz(v, white),
    };
    // Adapt between RGB whites when both sides have one.
    if let (Repr::Rgb(s), Repr::Rgb(d), Some(c)) = (&from, &to, cat) {
        xyz = c.adapt(xyz, s.white_xyz(), d.white_xyz())?;
    }
    let out = match &to {
        Repr::Rgb(d) => {
            let lin = d.from_xyz(xyz);
            if a.encoded {
                lin.map(|c| d.transfer().encode(c))
            } else {
                lin
            }
        }
        Repr::Xyz => xyz,
        Repr::Xyy => ch::xyz_to_xyy(xyz),
        Repr::Lab => ch::xyz_to_lab(xyz, white),
        Repr::Luv => ch::xyz_to_luv(xyz, white),
    };
    if out.iter().any(|v| !v.is_finite()) {
        bail!(
            "the result is not finite ({out:?}): the input is outside the range of this conversion"
        );
    }
    if a.json {
        println!(
            "{}",
            json!({"from": a.from, "to": a.to, "input": a.values, "output": out})
        );
    } else {
        print_values(&out, a.precision);
    }
    Ok(())
}

/// Read a two-column spectrum file (see `candela_color::spectrum_csv`).
pub fn read_spectrum_csv(path: &std::path::Path) -> Result<Spectrum> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    candela_color::spectrum_csv::parse_spectrum_text(&text)
        .with_context(|| format!("{}: invalid spectrum", path.display()))
}

fn spectrum(a: SpectrumArgs) -> Result<()> {
    let observer = Observer::from_name(&a.observer)?;
    let s = if let Some(n) = &a.illuminant {
        illuminant::by_name(n)?
    } else if let Some(t) = a.blackbody {
        illuminant::blackbody(t, &Grid::new(300.0, 830.0, 1.0)?)?
    } else if let Some(t) = a.cct {
        MgfColor::from_cct(t)?.spectrum()
    } else if let Some(p) = &a.file {
        read_spectrum_csv(p)?
    } else {
        unreachable!("clap requires one source")
    };
    let cmfs = observer.cmfs();
    let (label, values): (&str, Vec<f64>) = match a.to.to_ascii_lowercase().as_str() {
        "xyz" => ("xyz", cmfs.xyz_of(&s)?.to_vec()),
        "xy" => ("xy", ch::xyz_to_xy(cmfs.xyz_of(&s)?).to_vec()),
        "uv" => ("uv_prime", ch::xyz_to_uv_prime(cmfs.xyz_of(&s)?).to_vec()),
        "cct" => {
            let (t, duv) = cct::cct_robertson(ch::xyz_to_xy(cmfs.xyz_of(&s)?))?;
            ("cct_duv", vec![t, duv])
        }
        "lumens" | "luminous" => ("luminous", vec![photometry::luminous(&s)]),
        "efficacy" => (
            "efficacy_lm_per_w",
            vec![photometry::luminous_efficacy(&s)?],
        ),
        "samples" => {
            if a.json {
                println!(
                    "{}",
                    json!({"wavelengths": s.wavelengths(), "values": s.values()})
                );
            } else {
                for (w, v) in s.wavelengths().iter().zip(s.values()) {
                    println!("{w} {v:.prec$}", prec = a.precision);
                }
            }
            return Ok(());
        }
        other => {
            if let Some(space) = other.strip_prefix("rgb:") {
                let sp = RgbSpace::by_name(space)?;
                ("rgb", sp.from_xyz(cmfs.white_of(&s)?).to_vec())
            } else {
                bail!(
                    "unknown --to '{}': use xyz, xy, uv, cct, lumens, efficacy, rgb:SPACE, samples",
                    a.to
                )
            }
        }
    };
    if a.json {
        println!("{}", json!({ label: values }));
    } else {
        print_values(&values, a.precision);
    }
    Ok(())
}

fn deltae(a: DeltaeArgs) -> Result<()> {
    check_finite(&a.values)?;
    let f = DeltaE::from_name(&a.formula)?;
    let v = &a.values;
    let d = f.between([v[0], v[1], v[2]], [v[3], v[4], v[5]]);
    if a.json {
        println!("{}", json!({"formula": a.formula, "delta_e": d}));
    } else {
        print_values(&[d], a.precision);
    }
    Ok(())
}

fn batch_stdin() -> Result<()> {
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for (i, line) in stdin.lock().lines().enumerate() {
        let line = line.context("cannot read stdin")?;
        if line.trim().is_empty() {
            continue;
        }
        let answer = match serde_json::from_str::<Value>(&line) {
            Ok(req) => match batch::answer(&req) {
                Ok(v) => json!({ "ok": v }),
                Err(e) => json!({ "error": format!("{e:#}") }),
            },
            Err(e) => json!({ "error": format!("line {}: invalid JSON: {e}", i + 1) }),
        };
        writeln!(out, "{answer}")?;
    }
    out.flush()?;
    Ok(())
}

/// Resample helper used by the batch protocol.
pub(crate) fn extrapolation(name: &str) -> Result<Extrapolation> {
    match name {
        "zero" => Ok(Extrapolation::Zero),
        "constant" => Ok(Extrapolation::Constant),
        _ => bail!("extrapolation must be 'zero' or 'constant', got '{name}'"),
    }
}

/// Transfer lookup used by the batch protocol.
pub(crate) fn transfer(name: &str) -> Result<Transfer> {
    Ok(Transfer::from_name(name)?)
}
