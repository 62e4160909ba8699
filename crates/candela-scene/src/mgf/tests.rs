//! Parser tests: each entity, reduction counts, transforms, arrays, includes and every error
//! category with a malformed file.

use super::*;
use std::path::PathBuf;

fn stats(text: &str) -> Result<(Stats, Parser<Stats>), MgfError> {
    let mut p = Parser::new(Stats::default());
    p.load_str("t.mgf", text)?;
    let s = p.handler.clone();
    Ok((s, p))
}

fn filtered(spec: &str, text: &str) -> String {
    let mut p = Parser::new(Writer::new(Vec::new(), parse_keep(spec).unwrap()));
    p.load_str("t.mgf", text).unwrap();
    String::from_utf8(p.handler.finish().unwrap()).unwrap()
}

fn kind(text: &str) -> ErrorKind {
    stats(text).err().expect("an error").kind
}

const SQUARE: &str = "v a =\np 0 0 0\nv b =\np 1 0 0\nv c =\np 1 1 0\nv d =\np 0 1 0\n";

#[test]
fn face_area_and_bbox() {
    let (s, _) = stats(&format!("{SQUARE}m lamp =\ned 100\nf a b c d\n")).unwrap();
    assert_eq!(s.faces, 1);
    assert!((s.total_area() - 1.0).abs() < 1e-12);
    assert!((s.total_flux() - 100.0).abs() < 1e-9);
    assert_eq!(s.bbox, Some(([0.0; 3], [1.0, 1.0, 0.0])));
    assert!(s.materials.contains_key("lamp"));
}

#[test]
fn reductions_face_counts() {
    let c = "v c =\np 0 0 0\nn 0 0 1\nv t =\np 0 0 2\n";
    let n = 5;
    let (s, _) = stats(&format!("{c}sph c 1\n")).unwrap();
    // 2n cones, first and last are triangle fans of 4n, the rest quads of 4n
    assert_eq!(s.faces, (2 * n * 4 * n) as u64);
    let area = s.total_area();
    assert!((area - 4.0 * std::f64::consts::PI).abs() < 0.4, "{area}");
    let (s, _) = stats(&format!("{c}cyl c 1 t\n")).unwrap();
    assert_eq!(s.faces, (4 * n) as u64);
    let (s, _) = stats(&format!("{c}cone c 1 t 0\n")).unwrap();
    assert_eq!(s.faces, (4 * n) as u64);
    let (s, _) = stats(&format!("{c}ring c 0 1\n")).unwrap();
    assert_eq!(s.faces, (4 * n) as u64);
    assert!((s.total_area() - std::f64::consts::PI).abs() < 0.06);
    let (s, _) = stats(&format!("{c}ring c 0.5 1\n")).unwrap();
    assert_eq!(s.faces, (4 * n) as u64);
    let (s, _) = stats(&format!("{c}torus c 1 2\n")).unwrap();
    assert_eq!(s.faces, (4 * n * 4 * n) as u64);
    let (s, _) = stats(&format!("{SQUARE}prism a b c d 2\n")).unwrap();
    assert_eq!(s.faces, 6);
    assert!((s.total_area() - 10.0).abs() < 1e-9);
    // nqcdivs is settable
    let mut p = Parser::new(Stats::default());
    p.nqcdivs = 2;
    p.load_str("t", &format!("{c}ring c 0 1\n")).unwrap();
    assert_eq!(p.handler.faces, 8);
}

#[test]
fn face_with_holes() {
    let text = format!(
        "{SQUARE}v e =\np .25 .25 0\nv f =\np .75 .25 0\nv g =\np .75 .75 0\nfh a b c d - e g f\n"
    );
    let (s, _) = stats(&text).unwrap();
    assert_eq!(s.faces, 1);
    assert_eq!(s.face_vertices, 9);
    assert!((s.total_area() - (1.0 - 0.125)).abs() < 1e-9);
    assert!(filtered("f,v,p,xf", &text).contains("f a b c d f e g f d"));
}

#[test]
fn transforms_and_arrays() {
    let text = format!("{SQUARE}xf -s 2 -t 10 0 0\nf a b c d\nxf\n");
    let (s, _) = stats(&text).unwrap();
    assert_eq!(s.bbox, Some(([10.0, 0.0, 0.0], [12.0, 2.0, 0.0])));
    assert!((s.total_area() - 4.0).abs() < 1e-9);
    // the seed's 3x4x5 array of spheres, moved to (15,30,45)
    let text = "v v0 =\np 0 0 0\nxf -a 3 -t 1 0 0 -a 4 -t 0 1 0 -a 5 -t 0 0 1 -i 1 -t 15 30 45\nsph v0 0.1\nxf\n";
    let mut p = Parser::new(Stats::default());
    p.nqcdivs = 1;
    p.load_str("t", text).unwrap();
    assert_eq!(p.handler.faces, 60 * 8);
    let (lo, hi) = p.handler.bbox.unwrap();
    assert!(
        (lo[0] - 14.9).abs() < 1e-9 && (hi[2] - 49.1).abs() < 1e-9,
        "{lo:?} {hi:?}"
    );
    // array instances are objects a<i>.<j>
    let out = filtered(
        "f,v,p,o",
        &format!("{SQUARE}xf -a 2 -t 0 0 1 -a 2 -t 0 1 0\nf a b c d\nxf\n"),
    );
    for name in ["o a0.0", "o a0.1", "o a1.0", "o a1.1"] {
        assert!(out.contains(name), "{out}");
    }
    assert_eq!(
        out.matches("\nf ").count() + out.starts_with("f ") as usize,
        4
    );
}

#[test]
fn mirror_reverses_faces() {
    let out = filtered("f,v,p", &format!("{SQUARE}xf -mx\nf a b c d\nxf\n"));
    assert!(out.contains("f d c b a"), "{out}");
    assert!(out.contains("p -1 0 0"), "{out}");
}

#[test]
fn colors_reduce_to_target() {
    let out = filtered("c,cxy,m,rd,f,v,p", "c\ncct 3000\nm\nrd .5\n");
    assert!(out.contains("cxy 0.43"), "{out}");
    let out = filtered("c,cxy,cspec,m,rd", "c\ncct 3000\n");
    assert!(out.contains("cspec 380 780"), "{out}");
    let out = filtered("2", "c r =\ncxy .5 .3\nc\ncmix 1 r\n");
    assert!(out.contains("cmix 1 r"));
}

#[test]
fn version_one_reduces_fh_only() {
    let text = format!("{SQUARE}sph a 1\nfh a b c d\n#?MGF 1.1\n");
    let out = filtered("1", &text);
    assert!(out.contains("sph a 1") && out.contains("f a b c d") && !out.contains("fh"));
    let mut p = Parser::new(Stats::default());
    p.load_str("t", &text).unwrap();
    assert_eq!(p.version.as_deref(), Some("1.1"));
    assert_eq!(p.counts[Entity::Sph.index()], 1);
}

#[test]
fn unknown_entities_counted_or_refused() {
    let (_, p) = stats("foo 1 2\nbar\n").unwrap();
    assert_eq!(p.nunknown, 2);
    let mut p = Parser::new(Stats::default());
    p.strict = true;
    let e = p.load_str("t.mgf", "# ok\nfoo 1 2\n").unwrap_err();
    assert_eq!(
        (e.kind, e.line, e.text.as_str()),
        (ErrorKind::UnknownEntity, 2, "foo 1 2")
    );
    assert_eq!(e.file, "t.mgf");
}

#[test]
fn error_categories() {
    assert_eq!(kind("v a =\np 1 2\n"), ErrorKind::ArgCount);
    assert_eq!(kind("f a b\n"), ErrorKind::ArgCount);
    assert_eq!(kind("v a =\np 1 x 2\n"), ErrorKind::ArgType);
    assert_eq!(kind("sides x\n"), ErrorKind::ArgType);
    assert_eq!(kind("rd 2\n"), ErrorKind::IllegalValue);
    assert_eq!(
        kind("v c =\np 0 0 0\nring c 0 1\n"),
        ErrorKind::IllegalValue
    );
    assert_eq!(kind("cxy 2 2\n"), ErrorKind::IllegalValue);
    assert_eq!(kind("f a b c\n"), ErrorKind::Undefined);
    assert_eq!(kind("m nope\n"), ErrorKind::Undefined);
    assert_eq!(kind("i /nonexistent/x.mgf\n"), ErrorKind::NoFile);
    assert_eq!(
        kind(&format!("# {}\n", "x".repeat(5000))),
        ErrorKind::LineTooLong
    );
    assert_eq!(kind("o\n"), ErrorKind::Context);
    assert_eq!(kind("xf\n"), ErrorKind::Context);
    assert_eq!(kind("xf -t 1 0 0\n"), ErrorKind::Context);
    let mut p = Parser::new(Stats {
        check_materials: true,
        ..Stats::default()
    });
    let e = p
        .load_str("t", &format!("{SQUARE}rd .6\nrs .6 0\nf a b c\n"))
        .unwrap_err();
    assert_eq!((e.kind, e.line), (ErrorKind::BadMaterial, 11));
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("candela-mgf-{}-{name}", std::process::id()));
    std::fs::create_dir_all(d.join("sub")).unwrap();
    d
}

#[test]
fn includes_relative_cycles_and_errors() {
    let d = tmpdir("incl");
    std::fs::write(d.join("sub/piece.mgf"), format!("{SQUARE}f a b c d\n")).unwrap();
    std::fs::write(d.join("sub/arr.mgf"), "i piece.mgf -a 3 -t 0 0 1\n").unwrap();
    std::fs::write(d.join("main.mgf"), "i sub/arr.mgf -t 5 0 0\n").unwrap();
    let mut p = Parser::new(Stats::default());
    p.load(&d.join("main.mgf")).unwrap();
    assert_eq!(p.handler.faces, 3);
    assert_eq!(p.handler.bbox, Some(([5.0, 0.0, 0.0], [6.0, 1.0, 2.0])));
    std::fs::write(d.join("loop.mgf"), "i sub/back.mgf\n").unwrap();
    std::fs::write(d.join("sub/back.mgf"), "i ../loop.mgf\n").unwrap();
    let e = Parser::new(Stats::default())
        .load(&d.join("loop.mgf"))
        .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Include);
    std::fs::write(d.join("sub/bad.mgf"), "# one\nf x y z\n").unwrap();
    std::fs::write(d.join("top.mgf"), "i sub/bad.mgf\n").unwrap();
    let e = Parser::new(Stats::default())
        .load(&d.join("top.mgf"))
        .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Include);
    assert_eq!(e.line, 1);
    let root = e.root();
    assert_eq!((root.kind, root.line), (ErrorKind::Undefined, 2));
    assert!(root.file.ends_with("bad.mgf"));
    assert!(e.to_string().contains("bad.mgf:2"));
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn passthrough_keeps_xf() {
    let text = format!("{SQUARE}xf -t 1 0 0\nsph a 1\nxf\n");
    let out = filtered("f,v,p,xf", &text);
    assert!(out.contains("xf -t 1 0 0"));
    assert!(out.contains("v _sv1 = _sv2"), "{out}");
    assert_eq!(out.lines().filter(|l| l.starts_with("f ")).count(), 200);
}

/// The seed's two-drawer file cabinet (App. B section 1.2), inches scaled to metres.
const CABINET: &str = "# Conversion from inches to meters\nxf -s .0254\nm burgundy_formica =\n\nc\ncxy .362 .283\n\nrd .0402\nc\nrs .0284 .05\nsides 1\n\nv fc.xy =\n\np .05 0 0\nv fc.xY =\n\np .05 18 0\nv fc.XY =\n\np 35.95 18 0\nv fc.Xy =\n\np 35.95 0 0\nprism fc.xy fc.xY fc.XY fc.Xy 24\nv fcd.Xz =\n\np 34 0 0\nv fcd.XZ =\n\np 34 0 10\nv fcd.xZ =\n\np 0 0 10\nv fcd.xz =\n\np 0 0 0\no drawer\n\nxf -t 1 18.1 2 -a 2 -t 0 0 11\nprism fcd.xz fcd.Xz fcd.XZ fcd.xZ .9\nxf\n\no\nxf\n";

#[test]
fn seed_file_cabinet() {
    let (s, p) = stats(CABINET).unwrap();
    // the cabinet and two drawers, six faces each
    assert_eq!(s.faces, 18);
    let (lo, hi) = s.bbox.unwrap();
    let want_lo = [0.05 * 0.0254, 0.0, 0.0];
    let want_hi = [35.95 * 0.0254, 19.0 * 0.0254, 24.0 * 0.0254];
    for k in 0..3 {
        assert!((lo[k] - want_lo[k]).abs() < 1e-12 && (hi[k] - want_hi[k]).abs() < 1e-12);
    }
    assert!(s.materials.contains_key("burgundy_formica"));
    assert!(p.state.objects.is_empty() && p.state.xf.is_empty());
}

#[test]
fn ies_arguments() {
    // the seed's room example: a translation right after the name, arrays, then `-m` first
    let good = [
        "ies hlrs2gna.ies -t 1.2192 2.1336 2.74 -a 5 -t 2.4384 0 0 -a 2 -t 0 2.4384 0\n",
        "ies a.ies -m 2 -rz 90\n",
        "ies a.ies\n",
    ];
    for t in good {
        assert!(stats(t).is_ok(), "{t}");
    }
    assert_eq!(kind("ies a.ies -m 0\n"), ErrorKind::IllegalValue);
    assert_eq!(kind("ies a.ies -m\n"), ErrorKind::ArgCount);
    assert_eq!(kind("ies a.ies -t 1 2\n"), ErrorKind::ArgCount);
    assert_eq!(kind("ies\n"), ErrorKind::ArgCount);
}
