//! End-to-end runs of `candela calibrate chart` and `candela convert --calibration` on a
//! synthetic Macbeth chart photograph, and on bad input.

mod common;
use common::*;

use std::path::Path;

use candela_color::{illuminant, Grid, Mat3, RgbSpace};
use candela_image::io::{self, WriteSpec};
use candela_image::{Channels, Image};
use candela_photo::chart;

const W: u32 = 300;
const H: u32 = 200;

/// A chart filling the picture, photographed by a camera with crosstalk and a
/// power-law response per channel, scaled by `exposure`.
fn write_chart(path: &Path, exposure: f64) -> [[f64; 3]; 24] {
    let e = illuminant::cie_e(&Grid::visible_5nm());
    let refs = chart::references(&e, &RgbSpace::radiance()).unwrap();
    let cam = Mat3([[0.85, 0.1, 0.05], [0.1, 0.8, 0.1], [0.0, 0.15, 0.85]]);
    let mut data = vec![0.02f32; (W * H * 3) as usize];
    for y in 0..H {
        for x in 0..W {
            let (u, v) = (x as f64 * 6.0 / W as f64, y as f64 * 4.0 / H as f64);
            let (c, r) = (u as usize, v as usize);
            if !(0.1..0.9).contains(&(u - c as f64)) || !(0.1..0.9).contains(&(v - r as f64)) {
                continue;
            }
            let s = cam.apply(refs[r * 6 + c]);
            for k in 0..3 {
                let g = [1.1, 1.0, 0.92][k];
                data[((y * W + x) * 3) as usize + k] =
                    (exposure * 0.7 * s[k].max(0.0).powf(g)) as f32;
            }
        }
    }
    let img = Image::from_data(W, H, Channels::Rgb, data).unwrap();
    io::write(path, &img, &WriteSpec::for_path(path, None, None).unwrap()).unwrap();
    refs
}

const CORNERS: &str = "0,199,299,199,0,0,299,0";

#[test]
fn calibrates_a_chart_and_converts_with_it() {
    let d = scratch("happy");
    let photo = d.join("chart.hdr");
    let refs = write_chart(&photo, 1.0);
    let (cal, js, check) = (d.join("cam.cal"), d.join("cam.json"), d.join("check.png"));
    let out = candela(&[
        "calibrate",
        "chart",
        p(&photo),
        "--corners",
        CORNERS,
        "-o",
        p(&cal),
        "--json",
        p(&js),
        "--check",
        p(&check),
        "-v",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("mean CIEDE2000") && err.contains("dark skin"),
        "{err}"
    );
    // The .cal file parses as a macbethcal file (candela tonemap -f's reader).
    let text = std::fs::read_to_string(&cal).unwrap();
    assert!(text.contains("pcomb -f"), "{text}");
    candela_tonemap::calibration::MacbethCalibration::parse(&text, &cal).unwrap();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&js).unwrap()).unwrap();
    assert_eq!(doc["patches"].as_array().unwrap().len(), 24);
    assert!(
        doc["mean_delta_e2000_after"].as_f64().unwrap() < 1.0,
        "{doc}"
    );
    assert!(std::fs::metadata(&check).unwrap().len() > 100);
    // Converting the chart itself brings the white patch to its reference.
    for src in [&cal, &js] {
        let fixed = d.join("fixed.hdr");
        let out = candela(&["convert", "--calibration", p(src), p(&photo), p(&fixed)]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = io::read(&fixed).unwrap().image;
        // White is patch 19: row 3, column 0; its centre pixel.
        let px = img.rgb(W / 12, H * 7 / 8);
        for c in 0..3 {
            let rel = (px[c] as f64 - refs[18][c]).abs() / refs[18][c];
            assert!(rel < 0.02, "{src:?} {px:?} {:?}", refs[18]);
        }
    }
}

#[test]
fn luminance_sets_an_absolute_scale() {
    let d = scratch("luminance");
    let photo = d.join("chart.hdr");
    write_chart(&photo, 1.0);
    let cal = d.join("abs.cal");
    let out = candela(&[
        "calibrate",
        "chart",
        p(&photo),
        "--corners",
        CORNERS,
        "-o",
        p(&cal),
        "--luminance",
        "250",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fixed = d.join("fixed.hdr");
    let out = candela(&["convert", "--calibration", p(&cal), p(&photo), p(&fixed)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let px = io::read(&fixed).unwrap().image.rgb(W / 12, H * 7 / 8);
    let y = RgbSpace::radiance().to_xyz([px[0] as f64, px[1] as f64, px[2] as f64])[1];
    assert!((179.0 * y - 250.0).abs() < 5.0, "{}", 179.0 * y);
}

#[test]
fn bad_input_fails_with_a_message_and_no_file() {
    let d = scratch("bad");
    let photo = d.join("chart.hdr");
    write_chart(&photo, 1.0);
    let bright = d.join("bright.hdr");
    write_chart(&bright, 6.0);
    let cal = d.join("cam.cal");
    let cases: [(&Path, &str, &[&str], &str); 4] = [
        (&photo, "0,199,399,199,0,0,299,0", &[], "outside"),
        (&photo, "0,199,299,199,0,0", &[], "eight numbers"),
        (&bright, CORNERS, &["--clip", "1"], "clipped"),
        (&photo, "0,0,299,0,0,199,299,199", &[], "brighter"),
    ];
    for (pic, corners, extra, want) in cases {
        let mut args = vec![
            "calibrate",
            "chart",
            p(pic),
            "--corners",
            corners,
            "-o",
            p(&cal),
        ];
        args.extend_from_slice(extra);
        let out = candela(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{corners}");
        assert!(err.contains(want), "{want}: {err}");
        assert!(!cal.exists());
    }
    let out = candela(&[
        "convert",
        "--calibration",
        p(&d.join("missing.cal")),
        p(&photo),
        p(&d.join("o.hdr")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.cal"));
}

/// A chart (black body, 24 patches with gaps) rotated by `deg` about the centre of a
/// 640 x 480 noisy grey picture; returns the true corners (Radiance coordinates) and
/// the noise-free camera colour of each patch.
fn write_rotated_chart(path: &Path, deg: f64) -> (String, Vec<[f64; 3]>) {
    let e = illuminant::cie_e(&Grid::visible_5nm());
    let refs = chart::references(&e, &RgbSpace::radiance()).unwrap();
    let cam = Mat3([[0.85, 0.1, 0.05], [0.1, 0.8, 0.1], [0.0, 0.15, 0.85]]);
    let camera = |r: [f64; 3]| {
        let s = cam.apply(r);
        [
            0.7 * s[0].max(0.0).powf(1.1),
            0.7 * s[1].max(0.0),
            0.7 * s[2].max(0.0).powf(0.92),
        ]
    };
    let (w, h) = (640u32, 480u32);
    let (cw, ch) = (330.0, 220.0);
    let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
    let (cx, cy) = (320.0, 240.0);
    let mut data = vec![0f32; (w * h * 3) as usize];
    let mut seed = 5u64;
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x as f64 - cx, y as f64 - cy);
            // Chart coordinates in 0..1 (picture y down, chart rows down).
            let u = (c * dx + s * dy) / cw + 0.5;
            let v = (-s * dx + c * dy) / ch + 0.5;
            let mut val = [0.18; 3];
            if (-0.02..1.02).contains(&u) && (-0.03..1.03).contains(&v) {
                val = [0.012; 3];
                let (pu, pv) = (u * 6.0, v * 4.0);
                let (col, row) = (pu.floor(), pv.floor());
                if (0.0..6.0).contains(&pu)
                    && (0.0..4.0).contains(&pv)
                    && (0.1..0.9).contains(&(pu - col))
                    && (0.1..0.9).contains(&(pv - row))
                {
                    val = camera(refs[row as usize * 6 + col as usize]);
                }
            }
            for k in 0..3 {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let n = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                data[((y * w + x) * 3) as usize + k] = (val[k] * (1.0 + 0.02 * n)) as f32;
            }
        }
    }
    let img = Image::from_data(w, h, Channels::Rgb, data).unwrap();
    io::write(path, &img, &WriteSpec::for_path(path, None, None).unwrap()).unwrap();
    let corner = |du: f64, dv: f64| {
        let (dx, dy) = ((du - 0.5) * cw, (dv - 0.5) * ch);
        let (x, y) = (cx + c * dx - s * dy, cy + s * dx + c * dy);
        format!("{x:.3},{:.3}", (h - 1) as f64 - y)
    };
    let corners = [
        corner(0.0, 0.0),
        corner(1.0, 0.0),
        corner(0.0, 1.0),
        corner(1.0, 1.0),
    ]
    .join(",");
    (corners, refs.iter().map(|&r| camera(r)).collect())
}

fn correction_of(doc: &serde_json::Value) -> chart::Correction {
    let g = |k: &str, r: usize, c: usize| doc[k][r][c].as_f64().unwrap();
    let mut corr = chart::Correction {
        xa: [[0.0; 6]; 3],
        ya: [[0.0; 6]; 3],
        matrix: Mat3::IDENTITY,
    };
    for r in 0..3 {
        for c in 0..6 {
            corr.xa[r][c] = g("curve_x", r, c);
            corr.ya[r][c] = g("curve_y", r, c);
        }
        for c in 0..3 {
            corr.matrix.0[r][c] = g("matrix", r, c);
        }
    }
    corr
}

#[test]
fn detects_the_chart_without_corners() {
    use candela_color::chromaticity::xyz_to_lab;
    use candela_color::delta_e::ciede2000;
    let d = scratch("detect");
    let space = RgbSpace::radiance();
    for deg in [0.0, 17.0, -30.0] {
        let photo = d.join(format!("chart{deg}.hdr"));
        let (corners, camera) = write_rotated_chart(&photo, deg);
        let mut docs = Vec::new();
        for given in [true, false] {
            let js = d.join(format!("cam{deg}{given}.json"));
            let cal = d.join(format!("cam{deg}{given}.cal"));
            let mut args = vec![
                "calibrate",
                "chart",
                p(&photo),
                "-o",
                p(&cal),
                "--json",
                p(&js),
            ];
            if given {
                args.extend(["--corners", corners.as_str()]);
            }
            let out = candela(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{deg}: {err}");
            assert_eq!(err.contains("detected chart"), !given, "{err}");
            docs.push(
                serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&js).unwrap())
                    .unwrap(),
            );
        }
        assert_eq!(docs[1]["corners_detected"], true);
        let truth: Vec<f64> = corners.split(',').map(|v| v.parse().unwrap()).collect();
        let found: Vec<f64> = docs[1]["corners"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for k in 0..4 {
            let e = (found[2 * k] - truth[2 * k]).hypot(found[2 * k + 1] - truth[2 * k + 1]);
            eprintln!("rotation {deg}: corner {k} off by {e:.2} px");
            assert!(e < 0.02 * 330.0, "{deg}: corner {k} off by {e} px");
        }
        let (a, b) = (correction_of(&docs[0]), correction_of(&docs[1]));
        let lab = |c: [f64; 3]| xyz_to_lab(space.to_xyz(c), space.white_xyz());
        let de: Vec<f64> = camera
            .iter()
            .map(|&c| ciede2000(lab(a.apply(c)), lab(b.apply(c))))
            .collect();
        let worst = de.iter().copied().fold(0.0, f64::max);
        let mean = de.iter().sum::<f64>() / de.len() as f64;
        eprintln!(
            "rotation {deg}: detected and given corners' fits differ by {mean:.4} dE00 \
             on the mean, {worst:.4} at most"
        );
        // The corners agree to a fraction of a pixel; the fit itself moves this much when
        // its sampling regions move by that fraction (2 % pixel noise).
        assert!(mean < 0.05 && worst < 0.2, "{deg}: {mean} {worst}");
    }
}

#[test]
fn refuses_a_picture_without_a_chart() {
    let d = scratch("nochart");
    let photo = d.join("grey.hdr");
    let data: Vec<f32> = (0..200 * 150 * 3)
        .map(|i| 0.1 + 0.3 * ((i / 3) % 200) as f32 / 200.0)
        .collect();
    let img = Image::from_data(200, 150, Channels::Rgb, data).unwrap();
    io::write(
        &photo,
        &img,
        &WriteSpec::for_path(&photo, None, None).unwrap(),
    )
    .unwrap();
    let cal = d.join("x.cal");
    let out = candela(&["calibrate", "chart", p(&photo), "-o", p(&cal)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("no colour chart found"), "{err}");
    assert!(!cal.exists());
}
