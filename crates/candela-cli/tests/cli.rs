//! End-to-end runs of the `candela` binary.

mod common;
use common::*;

use std::process::{Command, Output};

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn numbers(o: &Output) -> Vec<f64> {
    stdout(o)
        .split_whitespace()
        .map(|t| t.parse().expect("numeric output"))
        .collect()
}

#[test]
fn help_and_version() {
    let o = candela(&["--help"]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("demo") && stdout(&o).contains("color"));
    let o = candela(&["--version"]);
    assert!(stdout(&o).starts_with("candela "));
    for sub in [
        &["demo", "--help"][..],
        &["color", "convert", "--help"],
        &["color", "spectrum", "--help"],
    ] {
        assert!(candela(sub).status.success(), "{sub:?}");
    }
}

#[test]
fn demo_office_writes_its_pictures_and_the_work_plane() {
    // The main job at a small size and budget: every output is written, the work-plane
    // report is printed, the picture is in cd/m² with its view.
    let dir = scratch("demo-office");
    let o = candela(&[
        "demo",
        "office",
        "-x",
        "48",
        "-y",
        "36",
        "--spp",
        "4",
        "--time-limit",
        "20",
        "--grid-spp",
        "16",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("work plane (0.75 m, 63 points)"),
        "{}",
        stdout(&o)
    );
    for f in [
        "demo.hdr",
        "demo_raw.hdr",
        "demo.png",
        "demo_false.png",
        "workplane_lux.txt",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let info = candela(&["info", dir.join("demo.hdr").to_str().unwrap()]);
    let text = stdout(&info);
    assert!(
        text.contains("48 x 36") && text.contains("-vtv -vp 3.6 4.7 1.6"),
        "{text}"
    );
    let lux = std::fs::read_to_string(dir.join("workplane_lux.txt")).unwrap();
    assert_eq!(lux.lines().filter(|l| !l.starts_with('#')).count(), 63);
}

#[test]
fn demo_colour_writes_csv_and_png() {
    let dir = scratch("demo");
    let o = candela(&["demo", "colour", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("prefilt A"));
    let csv = std::fs::read_to_string(dir.join("colour_experiment.csv")).unwrap();
    // Header plus 11 cases x 3 spaces x 2 orders.
    assert_eq!(csv.lines().count(), 1 + 66);
    // Prefiltered direct light is exact (App. C: "exact results for the direct component").
    for line in csv.lines().filter(|l| l.starts_with("direct,A,prefilt A,")) {
        let max: f64 = line.split(',').nth(6).unwrap().parse().unwrap();
        assert!(max < 1e-6, "{line}");
    }
    let png = std::fs::read(dir.join("colour_experiment.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
    // `demo colour` is the same job.
    assert!(candela(&["demo", "colour", "--out", dir.to_str().unwrap()])
        .status
        .success());
}

#[test]
fn convert_srgb_to_xyz() {
    let o = candela(&[
        "color", "convert", "--from", "srgb", "--to", "xyz", "0.2", "0.4", "0.6",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = numbers(&o);
    // Linear sRGB (0.2, 0.4, 0.6) through the IEC 61966-2-1 matrix.
    let want = [0.33382, 0.37192, 0.62184];
    for k in 0..3 {
        assert!((v[k] - want[k]).abs() < 2e-4, "{v:?}");
    }
    let o = candela(&[
        "color", "convert", "--from", "xyz", "--to", "lab", "--json", "0.95047", "1", "1.08883",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((j["output"][0].as_f64().unwrap() - 100.0).abs() < 1e-3);
}

#[test]
fn spectrum_cct_and_deltae() {
    let o = candela(&["color", "spectrum", "--cct", "2856", "--to", "xy"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = numbers(&o);
    assert!(
        (v[0] - 0.4476).abs() < 1e-3 && (v[1] - 0.4074).abs() < 1e-3,
        "{v:?}"
    );
    let o = candela(&["color", "spectrum", "--illuminant", "D65", "--to", "cct"]);
    let v = numbers(&o);
    assert!((v[0] - 6504.0).abs() < 5.0, "{v:?}");
    let o = candela(&[
        "color",
        "deltae",
        "--formula",
        "2000",
        "50",
        "2.6772",
        "-79.7751",
        "50",
        "0",
        "-82.7485",
    ]);
    let v = numbers(&o);
    assert!((v[0] - 2.0425).abs() < 1e-4, "{v:?}");
}

#[test]
fn bad_input_is_a_clear_error_never_a_panic() {
    let cases: &[&[&str]] = &[
        &[
            "color", "convert", "--from", "nospace", "--to", "xyz", "1", "2", "3",
        ],
        &[
            "color", "convert", "--from", "srgb", "--to", "xyz", "1", "2",
        ],
        &[
            "color", "convert", "--from", "srgb", "--to", "xyz", "NaN", "2", "3",
        ],
        &["color", "spectrum", "--illuminant", "Q7", "--to", "xy"],
        &["color", "spectrum", "--cct", "-5", "--to", "xy"],
        &["color", "spectrum", "--blackbody", "NaN", "--to", "xy"],
        &[
            "color",
            "spectrum",
            "--illuminant",
            "D65",
            "--to",
            "nonsense",
        ],
        &[
            "color",
            "deltae",
            "--formula",
            "1999",
            "1",
            "2",
            "3",
            "4",
            "5",
            "6",
        ],
        &["color", "deltae", "1", "2", "3"],
    ];
    for args in cases {
        let o = candela(args);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!err.trim().is_empty(), "{args:?}: no message");
    }
}

#[test]
fn bad_spectrum_files() {
    let dir = scratch("spectra");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let negative = write("neg.csv", "-5,1\n400,2\n");
    let outside = write("far.csv", "900,1\n1000,2\n");
    let garbage = write("bad.csv", "wavelength,value\n400,1\n500,abc\n");
    let decreasing = write("dec.csv", "500,1\n400,2\n");
    for p in [
        &negative,
        &outside,
        &garbage,
        &decreasing,
        &dir.join("missing.csv"),
    ] {
        let o = candela(&[
            "color",
            "spectrum",
            "--file",
            p.to_str().unwrap(),
            "--to",
            "xyz",
        ]);
        assert!(!o.status.success(), "{}", p.display());
        assert!(!stderr(&o).contains("panicked"));
        assert!(stderr(&o).contains("error"), "{}", stderr(&o));
    }
    let good = write("good.csv", "# flat\nwavelength_nm,value\n380,1\n780,1\n");
    let o = candela(&[
        "color",
        "spectrum",
        "--file",
        good.to_str().unwrap(),
        "--to",
        "xy",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn batch_protocol_answers_each_line() {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_candela"))
        .args(["color", "batch"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"{\"op\":\"delta_e\",\"formula\":\"76\",\"lab1\":[0,3,0],\"lab2\":[0,0,4]}\nnot json\n{\"op\":\"nope\"}\n")
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert!((lines[0]["ok"].as_f64().unwrap() - 5.0).abs() < 1e-12);
    assert!(lines[1]["error"].is_string());
    assert!(lines[2]["error"].as_str().unwrap().contains("unknown op"));
}

#[test]
fn batch_numbers_parse_to_the_nearest_double() {
    use std::io::Write;
    // Long decimals (19 significant digits) where a fast float parser can land one ulp
    // off; ΔE76 of (L, 0, 0) against black is L itself, so the answer must be exactly
    // the double Rust's own parser gives.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let values: Vec<String> = (0..400)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            format!(
                "{}.{:018}",
                1 + (state >> 58),
                (state >> 4) % 1_000_000_000_000_000_000
            )
        })
        .collect();
    let mut child = Command::new(env!("CARGO_BIN_EXE_candela"))
        .args(["color", "batch"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = String::new();
    for v in &values {
        input.push_str(&format!(
            "{{\"op\":\"delta_e\",\"formula\":\"76\",\"lab1\":[{v},0,0],\"lab2\":[0,0,0]}}\n"
        ));
    }
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let answers: Vec<f64> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["ok"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert_eq!(answers.len(), values.len());
    for (v, a) in values.iter().zip(&answers) {
        assert_eq!(*a, v.parse::<f64>().unwrap(), "{v}");
    }
}
