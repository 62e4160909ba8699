//! `skymtx`: the sky matrix of a weather file (EPW, TMY3 CSV or Radiance `.wea`) with
//! gendaymtx's options, written to standard output in Radiance's matrix format.
//!
//! ```text
//! skymtx [-m N] [-d|-s] [-O0|-O1] [-g r g b] [-c r g b] [-r deg] [-u] [-A] [-h]
//!        [-i minutes] [-D sunfile] [-oa|-of|-od] [--michalsky] [--dew-point C] [--full-year]
//!        weather_file
//! ```
//!
//! Same meanings as gendaymtx(1) (`-D` writes the suns as gendaymtx's `-D` does, named by
//! the minute of the year; the matrix still goes to standard output); `--michalsky` uses the Michalsky solar position instead
//! of gendaymtx's, `--dew-point C` one dew point for every step instead of the file's
//! (gendaymtx: the EPW file's, 11 °C for `.wea`), `--full-year` asks a `.wea` file for
//! every hour of a year.

use std::io::Write;
use std::process::ExitCode;

use candela_daylight::matrix::MatrixFormat;
use candela_daylight::sky_matrix::{
    sky_matrix, sun_steps, DewPoint, SkyMatrixOptions, SkyOutput, SkyParts, SunModel,
};
use candela_daylight::weather::{parse_epw, parse_tmy3, parse_wea, Coverage, WeatherFormat};

const USAGE: &str = "usage: skymtx [-m N] [-d|-s] [-O0|-O1] [-g r g b] [-c r g b] [-r deg] [-u] [-A] [-h] [-i minutes] [-D sunfile] [-oa|-of|-od] [--michalsky] [--dew-point C] [--full-year] weather_file";

fn number(args: &[String], i: usize, what: &str) -> Result<f64, String> {
    let s = args
        .get(i)
        .ok_or_else(|| format!("{what}: missing value\n{USAGE}"))?;
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{what}: '{s}' is not a number"))
}

/// A number as C's `%.3e` writes it (`1.952e+06`).
fn c_exp(v: f64) -> String {
    let s = format!("{v:.3e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let (sign, digits) = e.strip_prefix('-').map_or(("+", e), |d| ("-", d));
            format!("{m}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let mut o = SkyMatrixOptions::default();
    let mut format = MatrixFormat::Ascii;
    let mut header = true;
    let mut average = false;
    let mut full_year = false;
    let mut suns_file: Option<String> = None;
    let mut input = None;
    let mut i = 1;
    while i < args.len() {
        let a = args[i].as_str();
        match a {
            "-m" => {
                let v = number(&args, i + 1, "-m")?;
                if v.fract() != 0.0 || !(1.0..=64.0).contains(&v) {
                    return Err(format!("-m: '{v}' must be a whole number 1..64"));
                }
                o.subdivision = v as u32;
                i += 1;
            }
            "-d" => o.parts = SkyParts::SunOnly,
            "-s" => o.parts = SkyParts::SkyOnly,
            "-O0" => o.output = SkyOutput::Visible,
            "-O1" => o.output = SkyOutput::Solar,
            "-g" | "-c" => {
                let v = [
                    number(&args, i + 1, a)?,
                    number(&args, i + 2, a)?,
                    number(&args, i + 3, a)?,
                ];
                if a == "-g" {
                    o.ground_reflectance = v;
                } else {
                    o.sky_color = v;
                }
                i += 3;
            }
            "-r" | "-rz" => {
                o.rotation_deg = number(&args, i + 1, a)?;
                i += 1;
            }
            "-u" => o.sun_hours_only = true,
            "-A" => average = true,
            "-h" => header = false,
            "-oa" => format = MatrixFormat::Ascii,
            "-of" => format = MatrixFormat::Float,
            "-od" => format = MatrixFormat::Double,
            "--michalsky" => o.sun_model = SunModel::Michalsky { default_year: 2021 },
            "--full-year" => full_year = true,
            "--dew-point" => {
                o.dew_point = DewPoint::Fixed(number(&args, i + 1, a)?);
                i += 1;
            }
            "-D" => {
                suns_file = Some(
                    args.get(i + 1)
                        .ok_or_else(|| format!("-D: missing file name\n{USAGE}"))?
                        .clone(),
                );
                i += 1;
            }
            "-i" => {
                o.time_interval_min = number(&args, i + 1, a)?;
                i += 1;
            }
            _ if a.starts_with('-') && a.len() > 1 => {
                return Err(format!("unknown option '{a}'\n{USAGE}"))
            }
            _ => {
                if input.is_some() {
                    return Err(format!("more than one input file\n{USAGE}"));
                }
                input = Some(a.to_string());
            }
        }
        i += 1;
    }
    let path = input.ok_or_else(|| USAGE.to_string())?;
    let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
    let text = String::from_utf8(bytes)
        .unwrap_or_else(|e| e.into_bytes().iter().map(|&b| b as char).collect());
    let weather = match WeatherFormat::sniff(&text) {
        WeatherFormat::Epw => parse_epw(&text, &path),
        WeatherFormat::Tmy3 => parse_tmy3(&text, &path),
        WeatherFormat::Wea => parse_wea(
            &text,
            &path,
            if full_year {
                Coverage::FullYear
            } else {
                Coverage::Increasing
            },
        ),
    }
    .map_err(|e| e.to_string())?;
    let mut sky = sky_matrix(&weather, &o).map_err(|e| e.to_string())?;
    if let Some(file) = &suns_file {
        let suns = sun_steps(&weather, &o).map_err(|e| e.to_string())?;
        let mut text = String::new();
        for s in &suns {
            // gendaymtx's solar_minute(): minutes from midnight, January 1.
            let hour = weather.records[s.record].hour;
            let id = 24 * 60 * (s.day_number as i64 - 1) + (hour * 60.0 + 0.5) as i64;
            let r = c_exp(s.solar_radiance);
            let d = s.direction;
            text.push_str(&format!(
                "\nvoid light solar{id}\n0\n0\n3 {r} {r} {r}\n\nsolar{id} source sun{id}\n0\n0\n4 {:.6} {:.6} {:.6} 0.5330\n",
                d[0], d[1], d[2]
            ));
        }
        std::fs::write(file, text).map_err(|e| format!("{file}: {e}"))?;
    }
    if average {
        sky = sky.average();
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let command = args.join(" ");
    if header {
        sky.write(&mut out, format, Some(&command))
    } else {
        // Data only, as gendaymtx -h.
        let mut buf = Vec::new();
        sky.write(&mut buf, format, None).and_then(|_| {
            let start = buf
                .windows(2)
                .position(|w| w == b"\n\n")
                .map_or(0, |p| p + 2);
            out.write_all(&buf[start..])
        })
    }
    .and_then(|_| out.flush())
    .map_err(|e| format!("write error: {e}"))
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("skymtx: {e}");
            ExitCode::FAILURE
        }
    }
}
