//! End-to-end runs of `candela merge` and `candela response` on simulated brackets
//! written as PNG and JPEG files, and on bad input.

mod common;
use common::*;

use std::path::{Path, PathBuf};

use candela_color::Transfer;
use candela_image::io::{self, WriteSpec};
use candela_image::{Channels, Colorimetry, Image};
use candela_photo::simulate::{log_rms, simulate, Camera, CameraCurve, SimOptions, SimSet};

/// Write 8-bit codes as an sRGB-tagged file whose stored codes are exactly `codes`.
fn write_codes(path: &Path, w: u32, h: u32, codes: &[u16]) {
    let lut: Vec<f32> = (0..256)
        .map(|v| Transfer::Srgb.decode(v as f64 / 255.0) as f32)
        .collect();
    let data = codes.iter().map(|&c| lut[c as usize]).collect();
    let mut img = Image::from_data(w, h, Channels::Rgb, data).unwrap();
    img.colorimetry = Colorimetry::srgb();
    let mut spec = WriteSpec::for_path(path, None, None).unwrap();
    spec.quality = Some(95);
    io::write(path, &img, &spec).unwrap();
}

/// A simulated bracket on disk with a list file; returns (set, list path, image paths).
fn bracket(dir: &Path, ext: &str, shift: i32) -> (SimSet, PathBuf, Vec<PathBuf>) {
    let mut o = SimOptions::standard(192, 144, Camera::uniform(CameraCurve::Srgb), 11);
    o.times = vec![1.0 / 4000.0, 1.0 / 500.0, 1.0 / 60.0, 1.0 / 8.0, 1.0, 4.0];
    o.max_shift = shift;
    let set = simulate(&o);
    let mut list = String::new();
    let mut paths = Vec::new();
    for (i, f) in set.frames.iter().enumerate() {
        let name = format!("exp{i}.{ext}");
        let path = dir.join(&name);
        write_codes(&path, f.width, f.height, &f.codes.to_u16());
        list.push_str(&format!("{name} {}\n", o.times[i]));
        paths.push(path);
    }
    let lp = dir.join("list.txt");
    std::fs::write(&lp, list).unwrap();
    (set, lp, paths)
}

fn only_files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn merge_png_bracket_matches_truth_and_reuses_the_response() {
    let d = scratch("png");
    let (set, list, _) = bracket(&d, "png", 12);
    let out = d.join("m.hdr");
    let rsp = d.join("cam.rsp");
    let o = candela(&[
        "merge",
        "--list",
        p(&list),
        "-o",
        p(&out),
        "--save-response",
        p(&rsp),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = io::read(&out).unwrap().image;
    let w = img.width() as usize;
    let inner = |i: usize| {
        let (x, y) = (i % w, i / w);
        x >= 12 && y >= 12 && x < w - 12 && y < img.height() as usize - 12
    };
    let rms = log_rms(img.data(), &set.truth, inner);
    println!("PNG bracket via CLI: log-lum RMS {rms:.4}");
    assert!(rms < 0.08, "log RMS {rms}");
    assert!(img.header.iter().any(|h| h.contains("EXPOSURE_INPUT=")));
    // The saved response reproduces the merge.
    let out2 = d.join("m2.exr");
    let o = candela(&[
        "merge",
        "--list",
        p(&list),
        "-o",
        p(&out2),
        "--response",
        p(&rsp),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = io::read(&out2).unwrap().image;
    let rms2 = log_rms(again.data(), &set.truth, inner);
    assert!((rms2 - rms).abs() < 0.02, "{rms} vs {rms2}");
}

#[test]
fn merge_jpeg_with_calibration_deghost_and_deflare() {
    let d = scratch("jpeg");
    let (set, list, _) = bracket(&d, "jpg", 0);
    // Float output: RGBE would round the calibrated pixel by up to 0.4 %.
    let out = d.join("m.exr");
    let o = candela(&[
        "merge",
        "--list",
        p(&list),
        "-o",
        p(&out),
        "--calibrate",
        "100,100,250",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = io::read(&out).unwrap().image;
    let rms = log_rms(img.data(), &set.truth, |_| true);
    println!("JPEG bracket via CLI: log-lum RMS {rms:.4}");
    assert!(rms < 0.1, "log RMS {rms}");
    // The calibrated pixel reads 250 cd/m² (Radiance convention, 179 per unit Y).
    let y = img.luminance_values().unwrap()[100 * img.width() as usize + 100];
    assert!(
        (y * img.cd_per_unit() / 250.0 - 1.0).abs() < 1e-3,
        "{}",
        y * img.cd_per_unit()
    );
    let info = candela(&["info", p(&out)]);
    assert!(info.status.success());

    // A static scene without glare: ghost and flare removal must do little harm away
    // from the black cavity (where JPEG noise makes any subtraction large in log terms).
    let out2 = d.join("m2.exr");
    let o = candela(&[
        "merge",
        "--list",
        p(&list),
        "-o",
        p(&out2),
        "--deghost",
        "--deflare",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("deghost:") && err.contains("deflare:"),
        "{err}"
    );
    let img2 = io::read(&out2).unwrap().image;
    let lit = |i: usize| set.truth[i * 3 + 1] > 0.001;
    let (a, b) = (
        log_rms(img.data(), &set.truth, lit),
        log_rms(img2.data(), &set.truth, lit),
    );
    println!("JPEG with --deghost --deflare: log-lum RMS {b:.4} (plain {a:.4}) outside the cavity");
    assert!(b < a + 0.03, "{a} -> {b}");
}

#[test]
fn response_command_writes_rsp_and_plot() {
    let d = scratch("rsp");
    let (_, list, _) = bracket(&d, "png", 0);
    let rsp = d.join("c.rsp");
    let png = d.join("c.png");
    for method in ["mitsunaga", "debevec", "robertson"] {
        let o = candela(&[
            "response",
            "--list",
            p(&list),
            "--no-align",
            "--method",
            method,
            "-o",
            p(&rsp),
            "--plot",
            p(&png),
        ]);
        assert!(
            o.status.success(),
            "{method}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = std::fs::read_to_string(&rsp).unwrap();
        assert_eq!(text.lines().count(), 3, "{text}");
        let r = candela_photo::Response::from_rsp(&text, &rsp).unwrap();
        // sRGB camera: f(0.5) = 0.214.
        let v = r.curves[1].eval(0.5);
        assert!((v / 0.214 - 1.0).abs() < 0.08, "{method}: f(0.5) = {v}");
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    }
}

/// Exit status 2, the message contains `needle`, and no output (or partial file) exists.
fn refused(args: &[&str], dir: &Path, out: &Path, needle: &str) {
    let before = only_files(dir);
    let o = candela(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: expected '{needle}' in: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "{} was written", out.display());
    assert_eq!(only_files(dir), before, "files changed");
}

#[test]
fn bad_input_is_a_clear_error_without_output() {
    let d = scratch("bad");
    let (_, list, paths) = bracket(&d, "png", 0);
    let out = d.join("out.hdr");
    let o = p(&out);
    refused(
        &["merge", p(&paths[0]), "-o", o, "--stops", "2"],
        &d,
        &out,
        "at least two",
    );
    // Different sizes.
    let small = d.join("small.png");
    write_codes(&small, 8, 8, &[128; 192]);
    refused(
        &["merge", p(&paths[0]), p(&small), "-o", o, "--stops", "2"],
        &d,
        &out,
        "same size",
    );
    // All clipped.
    let white: Vec<PathBuf> = (0..2)
        .map(|i| {
            let f = d.join(format!("white{i}.png"));
            write_codes(&f, 16, 16, &[255; 768]);
            f
        })
        .collect();
    let wl = d.join("white.txt");
    std::fs::write(&wl, "white0.png 0.1\nwhite1.png 0.2\n").unwrap();
    refused(
        &["merge", "--list", p(&wl), "--no-align", "-o", o],
        &d,
        &out,
        "sample pixels",
    );
    refused(
        &[
            "merge",
            p(&white[0]),
            p(&white[1]),
            "--no-align",
            "-o",
            o,
            "--response",
            p(&d.join("none.rsp")),
        ],
        &d,
        &out,
        "none.rsp",
    );
    // Missing exposure data (PNG files have no Exif).
    refused(
        &["merge", p(&paths[0]), p(&paths[1]), "-o", o],
        &d,
        &out,
        "no Exif exposure time",
    );
    // Corrupt JPEG.
    let bad = d.join("broken.jpg");
    std::fs::write(
        &bad,
        [0xff, 0xd8, 0xff, 0xe0, 0, 16, b'J', b'F', b'I', b'F', 0, 1],
    )
    .unwrap();
    refused(
        &["merge", p(&paths[0]), p(&bad), "-o", o, "--stops", "1"],
        &d,
        &out,
        "broken.jpg",
    );
    // Inconsistent list: times swapped.
    let swapped = d.join("swapped.txt");
    let text = std::fs::read_to_string(&list).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let (a, b) = (
        lines[0].split_once(' ').unwrap(),
        lines[5].split_once(' ').unwrap(),
    );
    let mut fixed = format!("{} {}\n{} {}\n", a.0, b.1, b.0, a.1);
    for l in &lines[1..5] {
        fixed.push_str(l);
        fixed.push('\n');
    }
    std::fs::write(&swapped, fixed).unwrap();
    refused(
        &["merge", "--list", p(&swapped), "-o", o],
        &d,
        &out,
        "inconsistent",
    );
    // A malformed list line and a bad calibration spec.
    let badlist = d.join("badlist.txt");
    std::fs::write(&badlist, "exp0.png fast\n").unwrap();
    refused(
        &["merge", "--list", p(&badlist), "-o", o],
        &d,
        &out,
        "badlist.txt:1",
    );
    refused(
        &["merge", "--list", p(&list), "-o", o, "--calibrate", "1,2"],
        &d,
        &out,
        "X,Y,LUM",
    );
}

#[test]
fn merge_reads_exif_and_calibrates_from_it() {
    let d = scratch("exif");
    let (set, _, paths) = bracket(&d, "jpg", 0);
    let times = [(1u32, 4000u32), (1, 500), (1, 60), (1, 8), (1, 1), (4, 1)];
    let mut args: Vec<String> = vec!["merge".into()];
    for (path, &(num, den)) in paths.iter().zip(&times) {
        let jpeg = std::fs::read(path).unwrap();
        let mut with = jpeg[..2].to_vec();
        with.extend(candela_photo::exposure::exif_segment(num, den, 40, 100));
        with.extend(&jpeg[2..]);
        std::fs::write(path, with).unwrap();
        args.push(p(path).into());
    }
    let out = d.join("exif.hdr");
    args.extend(["--no-align", "-o", p(&out), "--calibrate", "exif"].map(String::from));
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = candela(&a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = io::read(&out).unwrap().image;
    let rms = log_rms(img.data(), &set.truth, |_| true);
    assert!(rms < 0.1, "log RMS {rms}");
    // f/4, ISO 100: exposures are t/16, so a merged value of 1 at t = 1 s is 16 units of
    // the simulated irradiance; the 1.2 cd/m² camera constant then fixes luminance.
    let y = img.luminance_values().unwrap();
    let truth_y: f64 = set
        .truth
        .chunks_exact(3)
        .map(|t| 0.2126 * t[0] as f64 + 0.7152 * t[1] as f64 + 0.0722 * t[2] as f64)
        .sum();
    let ours: f64 = y.iter().sum::<f64>() * img.cd_per_unit();
    let expect = truth_y * 16.0 * 1.2;
    assert!((ours / expect - 1.0).abs() < 0.1, "{ours} vs {expect}");
}

/// A chart calibration (`candela calibrate chart` on a synthetic chart whose camera mixes
/// channels), as a .cal and a JSON file in `dir`.
fn chart_calibration(dir: &Path) -> (PathBuf, PathBuf) {
    use candela_color::{illuminant, Grid, Mat3, RgbSpace};
    use candela_photo::chart;
    let (w, h) = (180u32, 120u32);
    let e = illuminant::cie_e(&Grid::visible_5nm());
    let refs = chart::references(&e, &RgbSpace::radiance()).unwrap();
    let cam = Mat3([[0.85, 0.1, 0.05], [0.1, 0.8, 0.1], [0.0, 0.15, 0.85]]);
    let mut data = vec![0.02f32; (w * h * 3) as usize];
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f64 * 6.0 / w as f64, y as f64 * 4.0 / h as f64);
            let (c, r) = (u as usize, v as usize);
            if !(0.1..0.9).contains(&(u - c as f64)) || !(0.1..0.9).contains(&(v - r as f64)) {
                continue;
            }
            let s = cam.apply(refs[r * 6 + c]);
            for k in 0..3 {
                data[((y * w + x) * 3) as usize + k] = (0.7 * s[k].max(0.0)) as f32;
            }
        }
    }
    let photo = dir.join("chart.hdr");
    let img = Image::from_data(w, h, Channels::Rgb, data).unwrap();
    io::write(
        &photo,
        &img,
        &WriteSpec::for_path(&photo, None, None).unwrap(),
    )
    .unwrap();
    let (cal, js) = (dir.join("cam.cal"), dir.join("cam.json"));
    let o = candela(&[
        "calibrate",
        "chart",
        p(&photo),
        "--corners",
        "0,119,179,119,0,0,179,0",
        "-o",
        p(&cal),
        "--json",
        p(&js),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (cal, js)
}

#[test]
fn merge_applies_a_chart_calibration_like_convert() {
    let d = scratch("chartcal");
    let (_, list, _) = bracket(&d, "png", 0);
    let (cal, js) = chart_calibration(&d);
    let plain = d.join("plain.exr");
    let o = candela(&["merge", "--list", p(&list), "-o", p(&plain)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for src in [&cal, &js] {
        // merge --calibration equals merge, then convert --calibration.
        let (merged, converted) = (d.join("merged.exr"), d.join("converted.exr"));
        let o = candela(&[
            "merge",
            "--list",
            p(&list),
            "-o",
            p(&merged),
            "--calibration",
            p(src),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        let o = candela(&["convert", "--calibration", p(src), p(&plain), p(&converted)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (a, b, raw) = (
            io::read(&merged).unwrap().image,
            io::read(&converted).unwrap().image,
            io::read(&plain).unwrap().image,
        );
        assert_eq!(a.colorimetry, b.colorimetry, "{src:?}");
        let mut worst = 0.0f64;
        let mut moved = 0.0f64;
        for ((x, y), z) in a.data().iter().zip(b.data()).zip(raw.data()) {
            let scale = (y.abs() as f64).max(1e-3);
            worst = worst.max((x - y).abs() as f64 / scale);
            moved = moved.max((x - z).abs() as f64 / scale);
        }
        println!("merge --calibration {src:?}: max rel. difference to convert {worst:.2e}");
        assert!(worst < 2e-3, "{src:?}: {worst}");
        assert!(moved > 0.01, "{src:?}: the calibration changed nothing");
        let text = String::from_utf8_lossy(&std::fs::read(&merged).unwrap()).into_owned();
        assert!(text.contains("colour calibration"), "no header note");
    }
    // The JSON labels the result with its working space (Radiance primaries).
    let img = io::read(&d.join("merged.exr")).unwrap().image;
    assert_ne!(img.colorimetry, Colorimetry::srgb());
    // A bad calibration file is refused before any work, and nothing is written.
    let bad = d.join("bad.cal");
    std::fs::write(&bad, "not a calibration\n").unwrap();
    let out = d.join("never.exr");
    refused(
        &[
            "merge",
            "--list",
            p(&list),
            "-o",
            p(&out),
            "--calibration",
            p(&bad),
        ],
        &d,
        &out,
        "bad.cal",
    );
}
