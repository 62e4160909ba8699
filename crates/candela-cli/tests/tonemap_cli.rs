//! End-to-end runs of `candela tonemap` (histogram operator) and `candela falsecolor`.

mod common;
use common::*;

use std::path::Path;

use candela_image::radiance::{self, WriteOptions};
use candela_image::{io, Channels, Image};

/// A window-office-like picture: dim interior, bright window, one lamp.
fn write_scene(path: &Path) {
    let (w, h) = (96u32, 64u32);
    let mut data = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut v = 0.02 + 0.001 * ((x * 7 + y * 3) % 50) as f32;
            if x > 60 && y < 30 {
                v = 20.0 + 0.5 * x as f32;
            }
            if (x as i32 - 20).pow(2) + (y as i32 - 10).pow(2) < 4 {
                v = 3000.0;
            }
            data.extend_from_slice(&[v, v * 0.9, v * 0.7]);
        }
    }
    let mut img = Image::from_data(w, h, Channels::Rgb, data).unwrap();
    img.view = Some("-vtv -vp 0 0 1.5 -vd 0 1 0 -vu 0 0 1 -vh 60 -vv 42".into());
    std::fs::write(
        path,
        radiance::encode(&img, &WriteOptions::default()).unwrap(),
    )
    .unwrap();
}

#[test]
fn tonemap_writes_png_and_hdr_with_provenance() {
    let d = scratch("basic");
    let input = d.join("scene.hdr");
    write_scene(&input);
    for flags in [
        vec![],
        vec!["-h"],
        vec!["-l"],
        vec!["-e", "+1"],
        vec!["-v", "-c", "-w"],
    ] {
        let out = d.join("out.png");
        let mut args = vec!["tonemap", p(&input), p(&out)];
        args.extend(flags.iter());
        let r = candela(&args);
        assert!(
            r.status.success(),
            "{flags:?}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let img = io::read(&out).unwrap().image;
        assert_eq!((img.width(), img.height()), (96, 64));
    }
    let hdr = d.join("display.hdr");
    let map = d.join("map.txt");
    let r = candela(&[
        "tonemap",
        p(&input),
        p(&hdr),
        "-h",
        "-x",
        p(&map),
        "--verbose",
    ]);
    assert!(r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("foveal image"), "{err}");
    let img = io::read(&hdr).unwrap().image;
    // RGBE rounds 1.0 up by half a mantissa step.
    assert!(img
        .data()
        .iter()
        .all(|v| (0.0..=1.0 + 1.0 / 256.0).contains(v)));
    assert!(img.header.iter().any(|l| l.contains("candela tonemap")));
    assert_eq!(std::fs::read_to_string(&map).unwrap().lines().count(), 100);
}

#[test]
fn tonemap_errors_are_clear_and_leave_no_output() {
    let d = scratch("errors");
    let bad = d.join("bad.hdr");
    std::fs::write(
        &bad,
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100 +X 100\n\x02\x02",
    )
    .unwrap();
    let out = d.join("out.png");
    let r = candela(&["tonemap", p(&bad), p(&out)]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("bad.hdr"));
    assert!(!out.exists());
    let input = d.join("scene.hdr");
    write_scene(&input);
    for args in [
        vec!["-u", "0"],
        vec!["-d", "1"],
        vec!["-e", "0"],
        vec!["--gamma", "-2"],
    ] {
        let mut a = vec!["tonemap", p(&input), p(&out)];
        a.extend(args.iter());
        let r = candela(&a);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        assert!(!out.exists());
    }
    // `-h` is the human switch; help is --help.
    let r = candela(&["tonemap", "--help"]);
    assert!(r.status.success());
    assert!(String::from_utf8_lossy(&r.stdout).contains("pcond"));
}

#[test]
fn falsecolor_draws_a_legend() {
    let d = scratch("falsecolor");
    let input = d.join("scene.hdr");
    write_scene(&input);
    let out = d.join("fc.png");
    let r = candela(&["falsecolor", p(&input), p(&out), "--log", "3", "-n", "6"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let img = io::read(&out).unwrap().image;
    assert!(img.width() > 96, "legend beside the picture");
    let r = candela(&[
        "falsecolor",
        p(&input),
        p(&out),
        "--contours",
        "-i",
        "-s",
        "1000",
    ]);
    assert!(r.status.success());
    let r = candela(&["falsecolor", p(&input), p(&d.join("x.png")), "-n", "0"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(!d.join("x.png").exists());
}
