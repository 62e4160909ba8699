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
