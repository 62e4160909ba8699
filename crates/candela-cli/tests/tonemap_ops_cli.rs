//! End-to-end runs of `candela tonemap --op <classic operator>` on a small generated
//! HDR picture, written to PNG.

mod common;
use common::*;

use std::path::Path;

use candela_image::io::{self, WriteSpec};
use candela_image::{Channels, Image};

/// A 48x32 picture over five decades: a ramp, a dark corner and a bright lamp.
fn write_scene(path: &Path) {
    let (w, h) = (48u32, 32u32);
    let mut data = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let t = x as f32 / (w - 1) as f32;
            let mut v = 10f32.powf(-3.0 + 4.0 * t) * (1.0 + 0.2 * (y as f32 * 0.9).sin());
            if (20..24).contains(&x) && (10..14).contains(&y) {
                v = 500.0;
            }
            data.extend_from_slice(&[v, v * 0.9, v * 0.7]);
        }
    }
    let img = Image::from_data(w, h, Channels::Rgb, data).unwrap();
    io::write(path, &img, &WriteSpec::for_path(path, None, None).unwrap()).unwrap();
}

const OPS: &[&str] = &[
    "ward94",
    "reinhard",
    "reinhard-local",
    "drago",
    "durand",
    "ferwerda",
    "fattal",
    "ashikhmin",
    "pattanaik",
    "mantiuk08",
];

#[test]
fn every_operator_writes_a_png() {
    let d = scratch("ops");
    let src = d.join("scene.hdr");
    write_scene(&src);
    for op in OPS {
        let out = d.join(format!("{op}.png"));
        let o = candela(&["tonemap", p(&src), p(&out), "--op", op, "--verbose"]);
        assert!(
            o.status.success(),
            "{op}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("candela tonemap:"), "{op}: {err}");
        let back = io::read(&out).unwrap().image;
        assert_eq!((back.width(), back.height()), (48, 32), "{op}");
        // Not all black, not all white: the ramp spreads over the codes.
        let g: Vec<f32> = back.data().chunks(3).map(|c| c[1]).collect();
        let (lo, hi) = g
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi - lo > 0.3, "{op}: {lo}..{hi}");
    }
}

#[test]
fn operator_parameters_are_checked() {
    let d = scratch("params");
    let src = d.join("scene.hdr");
    write_scene(&src);
    let out = d.join("x.png");
    let o = candela(&["tonemap", p(&src), p(&out), "--op", "drago", "--bias", "2"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("bias"));
    assert!(!out.exists(), "no output on error");
    let o = candela(&[
        "tonemap",
        p(&src),
        p(&out),
        "--op",
        "reinhard",
        "--key",
        "0.36",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // mantiuk08: a black level above the peak is refused; pfstmo's display is taken.
    let o = candela(&[
        "tonemap",
        p(&src),
        p(&out),
        "--op",
        "mantiuk08",
        "--black",
        "500",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("black"));
    let o = candela(&[
        "tonemap",
        p(&src),
        p(&out),
        "--op",
        "mantiuk08",
        "-u",
        "200",
        "--black",
        "0.8",
        "--ambient",
        "60",
        "--adaptation",
        "1000",
        "--verbose",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("ambient 60 lux"));
}
