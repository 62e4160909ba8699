//! Benchmark driver for `bench/color.sh`: converts N reflectance spectra (raw
//! little-endian f64 rows on the 1 nm 360..830 nm CMF grid) under an illuminant (one
//! such row) to XYZ, times the conversion only, and writes the XYZ rows as raw f64.
//!
//! Usage: spectra_to_xyz SPECTRA.f64 ILLUMINANT.f64 OUT.f64 REPEATS [START STEP COUNT]
//!
//! With START STEP COUNT the spectra rows are on that uniform grid instead (e.g. 380 5 81
//! for measured 5 nm data) and the weights are folded onto it.

use std::time::Instant;

use candela_color::{Observer, Spectrum};

fn read_f64(path: &str) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {path}: {e}"));
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 && args.len() != 8 {
        eprintln!(
            "usage: spectra_to_xyz SPECTRA.f64 ILLUMINANT.f64 OUT.f64 REPEATS [START STEP COUNT]"
        );
        std::process::exit(2);
    }
    let cmfs = Observer::Cie1931TwoDegree.cmfs();
    let input_grid: Option<Vec<f64>> = (args.len() == 8).then(|| {
        let start: f64 = args[5].parse().expect("START in nm");
        let step: f64 = args[6].parse().expect("STEP in nm");
        let count: usize = args[7].parse().expect("COUNT");
        (0..count).map(|i| start + step * i as f64).collect()
    });
    let n_cmf = cmfs.grid().len();
    let n = input_grid.as_ref().map_or(n_cmf, Vec::len);
    let spectra = read_f64(&args[1]);
    let illuminant = read_f64(&args[2]);
    let repeats: usize = args[4].parse().expect("REPEATS is a count");
    assert_eq!(
        illuminant.len(),
        n_cmf,
        "illuminant must have {n_cmf} samples"
    );
    assert_eq!(
        spectra.len() % n,
        0,
        "spectra must be whole rows of {n} samples"
    );
    let count = spectra.len() / n;
    let ill = Spectrum::new(cmfs.grid().wavelengths(), illuminant).expect("valid illuminant");

    let mut best = f64::INFINITY;
    let mut xyz = Vec::new();
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let weights = match &input_grid {
            None => cmfs.weights(&ill),
            Some(g) => cmfs.weights_for_samples(&ill, g),
        }
        .expect("illuminant has luminance");
        xyz = weights.apply_many(&spectra);
        best = best.min(t.elapsed().as_secs_f64());
    }
    let mut out = Vec::with_capacity(xyz.len() * 24);
    for v in &xyz {
        for c in v {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    std::fs::write(&args[3], out).expect("write output");
    println!("{count} {best}");
}
