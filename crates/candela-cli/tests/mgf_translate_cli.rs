//! End-to-end runs of `candela mgf to-rad`, `from-rad` and `from-obj`: output to stdout and
//! to files, the material file, errors with file and line, and no output file on error.

mod common;
use common::*;

const SCENE: &str = "v a =\n\tp 0 0 0\nv b =\n\tp 1 0 0\nv c =\n\tp 1 1 0\n\
                     m lamp =\n\ted 500\nf a b c\nm red =\n\tc\n\t\tcxy .6 .3\n\trd .4\n\
                     o ball\nsph a .5\no\n";

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

#[test]
fn to_rad_stdout_file_and_material_file() {
    let d = scratch("torad");
    let f = d.join("s.mgf");
    std::fs::write(&f, SCENE).unwrap();
    let s = ok(&candela(&["mgf", "to-rad", p(&f)]));
    assert!(
        s.contains("void light lamp") && s.contains("lamp polygon f1"),
        "{s}"
    );
    assert!(
        s.contains("void plastic red") && s.contains("red sphere ball.s1"),
        "{s}"
    );
    let o = d.join("s.rad");
    let m = d.join("mat.rad");
    std::fs::write(&m, "# earlier\n").unwrap();
    let s = ok(&candela(&[
        "mgf",
        "to-rad",
        p(&f),
        "-e",
        "2",
        "-g",
        "0.3",
        "-m",
        p(&m),
        "-o",
        p(&o),
    ]));
    assert!(s.is_empty());
    let geo = std::fs::read_to_string(&o).unwrap();
    let mat = std::fs::read_to_string(&m).unwrap();
    assert!(geo.starts_with("## Translated from MGF by candela mgf to-rad -e 2 -g 0.3 -m "));
    assert!(!geo.contains("glow") && geo.contains("lamp polygon f1"));
    assert!(
        mat.starts_with("# earlier\n") && mat.contains("void glow lamp"),
        "{mat}"
    );
    let want = 2.0 * 500.0 / (std::f64::consts::PI * 179.0);
    assert!(mat.contains(&format!("{want:.6}")), "{mat}");
}

#[test]
fn to_rad_errors_leave_no_file() {
    let d = scratch("toradbad");
    let f = d.join("bad.mgf");
    std::fs::write(&f, "v a =\n\tp 0 0 0\nm x =\n\trd .9\n\trs .5 0\nsph a 1\n").unwrap();
    let o = d.join("out.rad");
    let out = candela(&["mgf", "to-rad", p(&f), "-o", p(&o)]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("bad.mgf:6: Bad material specification"), "{e}");
    assert!(!o.exists());
    let out = candela(&["mgf", "to-rad", p(&f), "-g", "-1"]);
    assert!(!out.status.success());
    // ies entities: skipped with a warning
    std::fs::write(&f, "ies lamp.ies\n").unwrap();
    let out = candela(&["mgf", "to-rad", p(&f)]);
    let s = ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("lamp.ies"));
    assert!(s.contains("# ies lamp.ies"), "{s}");
}

#[test]
fn from_rad_round_trip_and_errors() {
    let d = scratch("fromrad");
    let r = d.join("s.rad");
    std::fs::write(
        &r,
        "void metal steel\n0\n0\n5 .7 .7 .7 .9 .05\n\
         steel polygon plate.1\n0\n0\n12 0 0 0 2 0 0 2 1 0 0 1 0\n\
         steel tube pipe\n0\n0\n7 0 0 0 0 0 1 .1\n",
    )
    .unwrap();
    let o = d.join("s.mgf");
    ok(&candela(&["mgf", "from-rad", p(&r), "-o", p(&o)]));
    let mgf = std::fs::read_to_string(&o).unwrap();
    assert!(mgf.contains("m steel =") && mgf.contains("cyl v"), "{mgf}");
    let s = ok(&candela(&["mgf", "stats", p(&o)]));
    assert!(s.contains("steel "), "{s}");
    let back = ok(&candela(&["mgf", "to-rad", p(&o)]));
    assert!(back.contains("void metal steel") && back.contains("steel tube pipe.cy1"));
    // errors: file and line, no output file
    std::fs::write(
        &r,
        "void metal steel\n0\n0\n4 .7 .7 .7 .9\nsteel sphere s\n",
    )
    .unwrap();
    let bad = d.join("bad.mgf");
    let out = candela(&["mgf", "from-rad", p(&r), "-o", p(&bad)]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("s.rad:1: bad metal \"steel\""), "{e}");
    assert!(!bad.exists());
    std::fs::write(&r, "!xform -t 1 0 0 other.rad\n").unwrap();
    let e = String::from_utf8_lossy(&candela(&["mgf", "from-rad", p(&r)]).stderr).into_owned();
    assert!(e.contains("s.rad:1: inline command '!xform'"), "{e}");
    let out = candela(&["mgf", "from-rad", "-d", "z", p(&r)]);
    assert!(!out.status.success());
}

#[test]
fn from_obj_with_materials() {
    let d = scratch("fromobj");
    std::fs::write(
        d.join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\no quad\nusemtl blue\nf 1 2 3 4\nf -4 -2 -1\n",
    )
    .unwrap();
    std::fs::write(d.join("m.mtl"), "newmtl blue\nKd .1 .2 .7\n").unwrap();
    let s = ok(&candela(&["mgf", "from-obj", p(&d.join("m.obj"))]));
    assert!(s.contains("m blue =") && s.contains("o quad"), "{s}");
    let o = d.join("m.mgf");
    ok(&candela(&[
        "mgf",
        "from-obj",
        p(&d.join("m.obj")),
        "-o",
        p(&o),
    ]));
    let st = ok(&candela(&["mgf", "stats", p(&o)]));
    assert!(st.contains("faces after reduction: 2 "), "{st}");
    assert!(st.contains("total area: 1.500000"), "{st}");
    // errors: file and line, no output file
    std::fs::write(d.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let bad = d.join("bad.mgf");
    let out = candela(&["mgf", "from-obj", p(&d.join("bad.obj")), "-o", p(&bad)]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("bad.obj:3: vertex index 7 out of range"), "{e}");
    assert!(!bad.exists());
}

#[test]
fn help_teaches_with_examples() {
    for cmd in ["to-rad", "from-rad", "from-obj"] {
        let s = ok(&candela(&["mgf", cmd, "--help"]));
        assert!(
            s.contains("Examples:") && s.contains(&format!("candela mgf {cmd}")),
            "{s}"
        );
    }
}

#[test]
fn to_rad_and_from_rad_read_standard_input() {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let run = |args: &[&str], input: &str| -> String {
        let mut c = Command::new(env!("CARGO_BIN_EXE_candela"))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        c.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
        ok(&c.wait_with_output().unwrap())
    };
    let rad = run(&["mgf", "to-rad"], "v a =\n\tp 1 2 3\nsph a 2\n");
    assert!(rad.contains("mat sphere s1\n0\n0\n4 1 2 3 2\n"), "{rad}");
    let mgf = run(&["mgf", "from-rad"], &rad);
    assert!(
        mgf.contains("sph v0 2\n") && mgf.contains("\tp 1 2 3\n"),
        "{mgf}"
    );
}
