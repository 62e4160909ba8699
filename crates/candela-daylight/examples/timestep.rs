//! `timestep`: dctimestep's daylight-coefficient product from two Radiance matrix files.
//!
//! ```text
//! timestep [-oa|-of|-od] [--lux] DC.mtx SKY.mtx     # result matrix to standard output
//! timestep --bench SENSORS PATCHES STEPS            # time the product on made-up data
//! ```
//!
//! `DC.mtx`: sensors × patches (what rfluxmtx writes), `SKY.mtx`: patches × time steps
//! (gendaymtx or skymtx). The result has one row per sensor and one column per step, three
//! components, or one with `--lux` (179 × (0.265 R + 0.670 G + 0.065 B)).

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use candela_daylight::matrix::{read_matrix, write_matrix, Matrix, MatrixFormat};
use candela_daylight::timestep::{timestep, timestep_illuminance};

const USAGE: &str =
    "usage: timestep [-oa|-of|-od] [--lux] DC.mtx SKY.mtx | timestep --bench SENSORS PATCHES STEPS";

fn made_up(rows: usize, cols: usize, seed: u64) -> Matrix {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let data = (0..rows * cols * 3)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect();
    Matrix {
        rows,
        cols,
        comps: 3,
        data,
    }
}

fn count(s: Option<&String>) -> Result<usize, String> {
    s.and_then(|v| v.parse().ok())
        .filter(|&v: &usize| v > 0 && v <= 100_000)
        .ok_or_else(|| USAGE.to_string())
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--bench") {
        let (s, p, h) = (
            count(args.get(1))?,
            count(args.get(2))?,
            count(args.get(3))?,
        );
        let dc = made_up(s, p, 1);
        let sky = made_up(p, h, 2);
        let t = Instant::now();
        let rgb = timestep(&dc, &sky).map_err(|e| e.to_string())?;
        let t_rgb = t.elapsed();
        let t = Instant::now();
        let lux = timestep_illuminance(&dc, &sky).map_err(|e| e.to_string())?;
        let t_lux = t.elapsed();
        println!(
            "{s} sensors x {p} patches x {h} steps: RGB product {:.2} s, illuminance product {:.2} s ({} threads; check values {} {})",
            t_rgb.as_secs_f64(),
            t_lux.as_secs_f64(),
            rayon::current_num_threads(),
            rgb.data[rgb.data.len() / 2],
            lux[lux.len() / 2]
        );
        return Ok(());
    }
    let mut format = MatrixFormat::Ascii;
    let mut lux = false;
    let mut files = Vec::new();
    for a in &args {
        match a.as_str() {
            "-oa" => format = MatrixFormat::Ascii,
            "-of" => format = MatrixFormat::Float,
            "-od" => format = MatrixFormat::Double,
            "--lux" => lux = true,
            _ if a.starts_with('-') => return Err(format!("unknown option '{a}'\n{USAGE}")),
            _ => files.push(a.clone()),
        }
    }
    let [dc, sky] = files.as_slice() else {
        return Err(USAGE.to_string());
    };
    let dc = read_matrix(dc).map_err(|e| e.to_string())?;
    let sky = read_matrix(sky).map_err(|e| e.to_string())?;
    let out = if lux {
        let v = timestep_illuminance(&dc, &sky).map_err(|e| e.to_string())?;
        Matrix {
            rows: dc.rows,
            cols: sky.cols,
            comps: 1,
            data: v,
        }
    } else {
        timestep(&dc, &sky).map_err(|e| e.to_string())?
    };
    let stdout = std::io::stdout();
    let mut w = std::io::BufWriter::new(stdout.lock());
    write_matrix(&mut w, &out, format, Some(&args.join(" ")))
        .and_then(|_| w.flush())
        .map_err(|e| format!("write error: {e}"))
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("timestep: {e}");
            ExitCode::FAILURE
        }
    }
}
