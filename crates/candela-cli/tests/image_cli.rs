//! End-to-end runs of `candela info`, `convert` and `compare`.

mod common;
use common::*;

use std::path::Path;
use std::process::Command;

use candela_image::radiance::{self, WriteOptions};
use candela_image::{Channels, Image};

fn write_test_hdr(path: &Path) {
    let mut data = Vec::new();
    for y in 0..16u32 {
        for x in 0..24u32 {
            let v = 0.01 * (1 + x + 24 * y) as f32;
            data.extend_from_slice(&[v, v * 0.8, v * 0.6]);
        }
    }
    let mut img = Image::from_data(24, 16, Channels::Rgb, data).unwrap();
    img.view = Some("-vtv -vp 0 0 1.5 -vd 0 1 0 -vh 60 -vv 45".into());
    std::fs::write(
        path,
        radiance::encode(&img, &WriteOptions::default()).unwrap(),
    )
    .unwrap();
}

#[test]
fn info_reports_physical_luminance() {
    let d = scratch("info");
    let f = d.join("a.hdr");
    write_test_hdr(&f);
    let o = candela(&["info", p(&f)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("24 x 16") && text.contains("cd/m²") && text.contains("-vtv"),
        "{text}"
    );
    let o = candela(&["info", "--json", p(&f)]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Luminance of the brightest pixel (v = 3.84): 179 * Y in cd/m².
    let max = j["luminance_cd_m2"]["max"].as_f64().unwrap();
    assert!((max / (179.0 * 3.84 * 0.8465) - 1.0).abs() < 0.02, "{max}");
    assert_eq!(j["width"], 24);
}

#[test]
fn convert_between_every_format_and_compare() {
    let d = scratch("convert");
    let src = d.join("a.hdr");
    write_test_hdr(&src);
    // Lossless (or float-exact) targets compare with no error beyond RGBE.
    // PFM records no primaries and holds the values unchanged by default, so the
    // colorimetric comparison needs it in the sRGB its readers assume, converted
    // without white adaptation (the same XYZ).
    for (name, max_rel, extra) in [
        ("b.exr", 1e-6, &[][..]),
        ("b.pfm", 1e-6, &["--primaries", "srgb", "--absolute"][..]),
        ("b.tif", 0.05, &[][..]),
        ("c.hdr", 1e-6, &[][..]),
    ] {
        let out = d.join(name);
        let mut args = vec!["convert", p(&src), p(&out)];
        args.extend_from_slice(extra);
        let o = candela(&args);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let o = candela(&[
            "compare",
            p(&src),
            p(&out),
            "--max-rel",
            &max_rel.to_string(),
        ]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
    // An exposure change is recorded, so the picture still means the same radiance.
    let brighter = d.join("bright.hdr");
    assert!(candela(&["convert", p(&src), p(&brighter), "--stops", "2"])
        .status
        .success());
    let o = candela(&["compare", p(&src), p(&brighter), "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["max_rel"].as_f64().unwrap() < 0.01, "{j}");
    // XYZE output by extension.
    let xyze = d.join("x.xyze");
    assert!(candela(&["convert", p(&src), p(&xyze)]).status.success());
    let o = candela(&["info", p(&xyze)]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("xyze"));
    // LDR out with auto exposure.
    let png = d.join("a.png");
    assert!(candela(&["convert", p(&src), p(&png), "--auto-exposure"])
        .status
        .success());
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    // A real difference exceeds the threshold: exit status 1, not an error.
    let o = candela(&["compare", p(&src), p(&png), "--max-rel", "0.001"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn bad_files_are_errors_naming_the_file() {
    let d = scratch("bad");
    let junk = d.join("junk.hdr");
    std::fs::write(
        &junk,
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 99999999 +X 99999999\n",
    )
    .unwrap();
    let o = candela(&["info", p(&junk)]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("junk.hdr") && !err.contains("panicked"),
        "{err}"
    );
    let out = d.join("out.hdr");
    let o = candela(&["convert", p(&junk), p(&out)]);
    assert!(!o.status.success());
    assert!(!out.exists(), "no partial output file");
    let leftovers = std::fs::read_dir(&d).unwrap().count();
    assert_eq!(leftovers, 1, "only the junk file remains");
    let o = candela(&["convert", p(&junk), p(&d.join("x.unknownext"))]);
    assert!(!o.status.success());
    let o = candela(&["info", p(&d.join("missing.hdr"))]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.hdr"));
}

#[test]
fn radiance_pipes_through_stdin_and_stdout() {
    let d = scratch("pipe");
    let src = d.join("a.hdr");
    write_test_hdr(&src);
    let out = Command::new(env!("CARGO_BIN_EXE_candela"))
        .args(["convert", p(&src), "-", "--stops", "1"])
        .output()
        .unwrap();
    assert!(out.status.success());
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_candela"))
        .args(["info", "-", "--json"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&out.stdout).unwrap();
    let o = child.wait_with_output().unwrap();
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["exposure"], 2.0);
}

#[test]
fn pfm_with_explicit_primaries_holds_those_values() {
    // PFM records no primaries: by default it holds the picture's own values unchanged,
    // and `--primaries xyz` gives XYZ values (with a note on stderr).
    let d = scratch("pfm-xyz");
    let hdr = d.join("a.hdr");
    write_test_hdr(&hdr);
    let (raw, xyz) = (d.join("s.pfm"), d.join("x.pfm"));
    assert!(candela(&["convert", p(&hdr), p(&raw)]).status.success());
    let r = candela(&["convert", p(&hdr), p(&xyz), "--primaries", "xyz"]);
    assert!(r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("cannot record primaries"));
    let px = |f: &Path| {
        let (img, _) = candela_image::pfm::decode(&std::fs::read(f).unwrap()).unwrap();
        img.rgb(5, 5)
    };
    let src = candela_image::io::read(&hdr).unwrap().image;
    let v = src.rgb(5, 5);
    assert_eq!(px(&raw), v, "the default PFM holds the RGBE values");
    let x = px(&xyz);
    let m = src.colorimetry.to_xyz_matrix().unwrap();
    let want = m.apply([v[0] as f64, v[1] as f64, v[2] as f64]);
    for k in 0..3 {
        assert!(
            (x[k] as f64 - want[k]).abs() < 1e-4 * want[k].abs().max(1e-3),
            "{x:?} vs {want:?}"
        );
    }
}
