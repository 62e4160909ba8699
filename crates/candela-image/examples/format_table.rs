//! Measures every HDR encoding on the same test image and prints the Markdown table of
//! `docs/formats.md` (run by `bench/formats.sh`): the seed's comparison of HDR formats
//! ("Image Representation") made with our own numbers.
//!
//! The test image sweeps luminance from 1e-6 to 1e8 cd/m² (log steps, along x) and the
//! visible gamut (along y: 64 hues on the spectral locus, each at 4 saturations from
//! white to the locus). Errors are against the exact values: relative luminance error
//! and CIEDE2000 with a per-pixel white of the reference luminance.

use std::time::Instant;

use candela_color::chromaticity::{xy_to_xyz, xyz_to_lab, xyz_to_xy};
use candela_color::{DeltaE, Observer};
use candela_image::io::{self, Format, WriteSpec};
use candela_image::{Channels, Colorimetry, Image};

const W: usize = 1024;
const HUES: usize = 64;
const SATS: usize = 4;

fn test_image() -> Image {
    let cmfs = Observer::Cie1931TwoDegree.cmfs();
    let locus: Vec<[f64; 2]> = (0..HUES)
        .map(|i| {
            let wl = 400.0 + 300.0 * i as f64 / (HUES - 1) as f64;
            xyz_to_xy(cmfs.table()[(wl as usize) - 360])
        })
        .collect();
    let white = [1.0 / 3.0, 1.0 / 3.0];
    let mut data = Vec::with_capacity(W * HUES * SATS * 3);
    for hue in &locus {
        for s in 0..SATS {
            let t = s as f64 / SATS as f64 + 0.24; // 0.24 .. 0.99 of the way to the locus
            let xy = [
                white[0] + t * (hue[0] - white[0]),
                white[1] + t * (hue[1] - white[1]),
            ];
            let unit = xy_to_xyz(xy);
            for x in 0..W {
                let lum = 10f64.powf(-6.0 + 14.0 * x as f64 / (W - 1) as f64); // cd/m²
                let y = lum / 179.0;
                data.extend_from_slice(&[(unit[0] * y) as f32, y as f32, (unit[2] * y) as f32]);
            }
        }
    }
    let mut img = Image::from_data(W as u32, (HUES * SATS) as u32, Channels::Rgb, data).unwrap();
    img.colorimetry = Colorimetry::Xyz;
    img
}

fn xyz_of(img: &Image) -> Vec<[f64; 3]> {
    let mut x = img.clone();
    x.convert_colorimetry(Colorimetry::Xyz).unwrap();
    // Absolute cd/m² (formats differ in how they split scale and exposure: XYZE stores
    // cd/m² with EXPOSURE=1/179 for radiance-scaled pictures).
    let k = x.cd_per_unit();
    x.data()
        .chunks_exact(3)
        .map(|p| [p[0] as f64 * k, p[1] as f64 * k, p[2] as f64 * k])
        .collect()
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((p / 100.0) * (v.len() - 1) as f64).round() as usize]
}

fn main() {
    let reference = test_image();
    let exact = xyz_of(&reference);
    let cases: &[(&str, Format, Option<&str>, Colorimetry)] = &[
        (
            "Radiance RGBE (standard primaries)",
            Format::Radiance,
            None,
            Colorimetry::radiance(),
        ),
        ("Radiance XYZE", Format::Radiance, None, Colorimetry::Xyz),
        (
            "TIFF LogLuv 32-bit",
            Format::Tiff,
            Some("logluv"),
            Colorimetry::Xyz,
        ),
        (
            "TIFF LogLuv 24-bit",
            Format::Tiff,
            Some("logluv24"),
            Colorimetry::Xyz,
        ),
        (
            "TIFF IEEE float (96-bit RGB)",
            Format::Tiff,
            Some("float"),
            Colorimetry::srgb(),
        ),
        (
            "OpenEXR half, PIZ",
            Format::OpenExr,
            Some("half-piz"),
            Colorimetry::srgb(),
        ),
        (
            "OpenEXR float, ZIP",
            Format::OpenExr,
            Some("float-zip"),
            Colorimetry::srgb(),
        ),
        ("PFM (float RGB)", Format::Pfm, None, Colorimetry::srgb()),
    ];
    println!("| encoding | bytes/pixel | sweep within 1% | luminance error median / 99% / max | ΔE00 99% | pixels ΔE00 > 1 | encode Mpixel/s | decode Mpixel/s |");
    println!("|---|---|---|---|---|---|---|---|");
    let pixels = (reference.width() * reference.height()) as f64;
    for (name, format, comp, colorimetry) in cases {
        let mut img = reference.clone();
        img.convert_colorimetry(*colorimetry).unwrap();
        let spec = WriteSpec {
            format: *format,
            compression: comp.map(str::to_string),
            ..Default::default()
        };
        let (mut t_enc, mut t_dec) = (f64::INFINITY, f64::INFINITY);
        let mut bytes = Vec::new();
        let mut decoded = None;
        for _ in 0..3 {
            let t = Instant::now();
            bytes = io::encode(&img, &spec).unwrap();
            t_enc = t_enc.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            decoded = Some(io::decode(&bytes).unwrap().image);
            t_dec = t_dec.min(t.elapsed().as_secs_f64());
        }
        let got = xyz_of(&decoded.unwrap());
        let mut lum_err: Vec<f64> = exact
            .iter()
            .zip(&got)
            .map(|(a, b)| (b[1] - a[1]).abs() / a[1])
            .collect();
        let mut de: Vec<f64> = exact
            .iter()
            .zip(&got)
            .map(|(a, b)| {
                let white = [a[1] * 0.950_47, a[1], a[1] * 1.088_83];
                DeltaE::Ciede2000.between(xyz_to_lab(*a, white), xyz_to_lab(*b, white))
            })
            .collect();
        let within = lum_err.iter().filter(|&&e| e < 0.01).count() as f64 / pixels * 100.0;
        let over = de.iter().filter(|&&d| d > 1.0).count() as f64 / pixels * 100.0;
        let fmt_err = |e: f64| {
            if e >= 0.01 {
                format!("{:.1}%", 100.0 * e)
            } else {
                format!("{:.2}%", 100.0 * e)
            }
        };
        let med = percentile(&mut lum_err, 50.0);
        let p99 = percentile(&mut lum_err, 99.0);
        let max = lum_err.iter().cloned().fold(0.0, f64::max);
        println!(
            "| {name} | {:.2} | {:.1}% | {} / {} / {} | {:.2} | {:.1}% | {:.0} | {:.0} |",
            bytes.len() as f64 / pixels,
            within,
            fmt_err(med),
            fmt_err(p99),
            fmt_err(max),
            percentile(&mut de, 99.0),
            over,
            pixels / t_enc / 1e6,
            pixels / t_dec / 1e6
        );
    }
}
