//! Tests of the Radiance and OBJ translators: material mapping, primitives, transforms,
//! object names, errors with their place, and hostile input.

use super::obj::{ns_roughness, parse_mtl, ObjToMgf};
use super::*;
use proptest::prelude::*;
use std::f64::consts::PI;
use std::path::Path;

fn to_rad(text: &str, opts: ToRadOptions) -> Result<ToRad, MgfError> {
    let mut p = Parser::new(ToRad::new(opts));
    p.load_str("t.mgf", text)?;
    Ok(p.handler)
}

fn rad(text: &str) -> String {
    to_rad(text, ToRadOptions::default()).unwrap().geometry
}

/// (modifier, type, id, real arguments) of each primitive in Radiance text.
fn prims(text: &str) -> Vec<(String, String, String, Vec<f64>)> {
    let words: Vec<&str> = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .flat_map(str::split_whitespace)
        .collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < words.len() {
        let (m, t, id) = (words[i], words[i + 1], words[i + 2]);
        i += 3;
        let ns: usize = words[i].parse().unwrap();
        i += 1 + ns;
        let ni: usize = words[i].parse().unwrap();
        i += 1 + ni;
        let nf: usize = words[i].parse().unwrap();
        let f = words[i + 1..i + 1 + nf]
            .iter()
            .map(|w| w.parse().unwrap())
            .collect();
        i += 1 + nf;
        out.push((m.into(), t.into(), id.into(), f));
    }
    out
}

const SQ: &str = "v a =\np 0 0 0\nv b =\np 1 0 0\nv c =\np 1 1 0\nv d =\np 0 1 0\n";

fn material_type(body: &str) -> (String, Vec<f64>) {
    let p = prims(&rad(&format!("{SQ}m x =\n{body}\nf a b c d\n")));
    let m = p.iter().find(|q| q.2 == "x").expect("material x");
    (m.1.clone(), m.3.clone())
}

#[test]
fn material_mapping_follows_mgf2rad() {
    assert_eq!(material_type("rd .5").0, "plastic");
    assert_eq!(
        material_type("c\ncxy .45 .42\nrs .7 .03\nrd .05").0,
        "metal"
    );
    assert_eq!(material_type("ir 1.52 0\nrs .08 0\nts .88 0").0, "glass");
    assert_eq!(
        material_type("ir 1.52 0\nsides 1\nrs .08 0\nts .88 0").0,
        "dielectric"
    );
    assert_eq!(material_type("rd .3\ntd .4").0, "trans");
    assert_eq!(
        material_type("c\ncxy .55 .35\nrs .2 .05\nc\ncxy .3 .55\nrd .4").0,
        "WGMDfunc"
    );
    // trans parameters: specularity, roughness, transmissivity, transmitted specularity
    let (_, f) = material_type("rd .3\ntd .3\nrs .05 .1\nts .1 .1");
    let a6 = 0.4 / 0.7;
    assert!(
        (f[3] - 0.05).abs() < 1e-6 && (f[4] - 0.1).abs() < 1e-6,
        "{f:?}"
    );
    assert!(
        (f[5] - a6).abs() < 1e-6 && (f[6] - 0.25).abs() < 1e-6,
        "{f:?}"
    );
    // grey plastic: rd / (1 - rs) in every channel
    let (_, f) = material_type("rd .45\nrs .05 .02");
    for k in 0..3 {
        assert!((f[k] - 0.45 / 0.95).abs() < 1e-6, "{f:?}");
    }
    // too much reflectance is refused, on the line of the geometry that uses it
    let e = to_rad(
        &format!("{SQ}m x =\nrd .8\nrs .5 0\nf a b c d\n"),
        Default::default(),
    )
    .err()
    .unwrap();
    assert_eq!((e.kind, e.line), (ErrorKind::BadMaterial, 12));
}

#[test]
fn emitters_light_or_glow() {
    let text = format!("{SQ}m lamp =\ned 1000\nf a b c d\n");
    let p = prims(&rad(&text));
    assert_eq!(p[0].1, "light");
    let want = 1000.0 / (PI * 179.0);
    assert!(
        p[0].3.iter().all(|v| (v - want).abs() < 1e-5),
        "{:?}",
        p[0].3
    );
    let g = to_rad(
        &text,
        ToRadOptions {
            emult: 2.0,
            glow_dist: Some(0.5),
        },
    )
    .unwrap();
    let p = prims(&g.geometry);
    assert_eq!(p[0].1, "glow");
    assert!((p[0].3[0] - 2.0 * want).abs() < 1e-5 && p[0].3[3] == 0.5);
    // ed at the threshold is not an emitter
    assert_eq!(material_type("ed .1\nrd .2").0, "plastic");
}

#[test]
fn materials_written_once_until_changed() {
    let t = format!(
        "{SQ}m x =\nrd .5\nf a b c\nm y =\nrd .2\nf a b c\nm x\nf a b c\nm x\nrd .6\nf a b c\n"
    );
    let p = prims(&rad(&t));
    let mats: Vec<&str> = p
        .iter()
        .filter(|q| q.1 == "plastic")
        .map(|q| q.2.as_str())
        .collect();
    assert_eq!(mats, ["x", "y", "x"]);
    // unnamed material is `mat`; separate material text with -m
    let mut h = ToRad::new(Default::default());
    h.separate_materials = true;
    let mut parser = Parser::new(h);
    parser.load_str("t.mgf", &format!("{SQ}f a b c\n")).unwrap();
    assert!(parser.handler.materials.contains("void plastic mat"));
    assert!(!parser.handler.geometry.contains("plastic"));
}

#[test]
fn primitives_and_inverted_forms() {
    let v = "v c =\np 0 0 0\nn 0 0 1\nv t =\np 0 0 2\n";
    let t = format!(
        "{v}o thing\nsph c 1\nsph c -1\ncyl c .5 t\ncyl c -.5 t\ncone c 1 t .5\ncone c -1 t -.5\nring c 0 2\no\n"
    );
    let p = prims(&rad(&t));
    let kinds: Vec<(&str, &str)> = p
        .iter()
        .filter(|q| q.1 != "plastic")
        .map(|q| (q.1.as_str(), q.2.as_str()))
        .collect();
    assert_eq!(
        kinds,
        [
            ("sphere", "thing.s1"),
            ("bubble", "thing.s2"),
            ("cylinder", "thing.cy1"),
            ("tube", "thing.cy2"),
            ("cone", "thing.c1"),
            ("cup", "thing.c2"),
            ("ring", "thing.r1")
        ]
    );
    assert_eq!(p[2].3, vec![0.0, 0.0, 0.0, 1.0]);
    assert_eq!(p[6].3[6..], [1.0, 0.5]);
    // a torus arrives as cones, a prism as faces
    let p = prims(&rad(&format!("{v}torus c .5 2\n{SQ}prism a b c d 1\n")));
    // (the counts mgf2rad gives, checked in conformance/test_mgf_rad.py)
    assert_eq!(p.iter().filter(|q| q.1 == "cone").count(), 10);
    assert_eq!(p.iter().filter(|q| q.1 == "polygon").count(), 6);
    // bad radii
    for bad in [
        "cone c 0 t 0",
        "cone c 1 t -1",
        "ring c 2 1",
        "ring t 0 1",
        "sph c 0",
        "cyl c 0 t",
        "sph c 1e300",
    ] {
        // (the last overflows under the transform)
        let e = to_rad(&format!("{v}xf -s 1e10\n{bad}\nxf\n"), Default::default())
            .err()
            .unwrap();
        assert_eq!((e.kind, e.line), (ErrorKind::IllegalValue, 7), "{bad}");
    }
}

#[test]
fn transforms_are_applied() {
    let v = "v c =\np 1 0 0\nn 0 0 1\n";
    let p = prims(&rad(&format!(
        "{v}xf -s 2 -t 0 0 3\nsph c .5\nring c 0 1\nxf\n"
    )));
    assert_eq!(p[1].3, vec![2.0, 0.0, 3.0, 1.0]);
    assert_eq!(p[2].3, vec![2.0, 0.0, 3.0, 0.0, 0.0, 1.0, 0.0, 2.0]);
    // a mirror reverses the vertex order of faces
    let p = prims(&rad(&format!("{SQ}xf -mx\nf a b c\nxf\n")));
    assert_eq!(p[1].3, vec![-1.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    // array instances are named as objects
    let g = rad(&format!("{SQ}xf -a 2 -t 1 0 0\nf a b c\nxf\n"));
    assert!(
        g.contains("polygon a0.f1") && g.contains("polygon a1.f2"),
        "{g}"
    );
}

#[test]
fn included_array_closes_its_instance_objects() {
    let d = std::env::temp_dir().join(format!("candela-torad-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("part.inc"), format!("{SQ}o piece\nf a b c\no\n")).unwrap();
    std::fs::write(d.join("top.mgf"), "o top\ni part.inc -a 3 -t 2 0 0\no\n").unwrap();
    let mut p = Parser::new(ToRad::new(Default::default()));
    p.load(&d.join("top.mgf")).unwrap();
    let g = &p.handler.geometry;
    for i in 0..3 {
        assert!(g.contains(&format!("top.a{i}.piece.f{}", i + 1)), "{g}");
    }
    assert!(p.state.objects.is_empty());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn smoothed_faces() {
    let v = |n: &str, p: &str, nn: &str| format!("v {n} =\np {p}\nn {nn}\n");
    let flat = format!(
        "{}{}{}f a b c\n",
        v("a", "0 0 0", "0 0 1"),
        v("b", "1 0 0", "0 0 1"),
        v("c", "1 1 0", "0 0 1")
    );
    let p = prims(&rad(&flat));
    assert_eq!(p[1].1, "polygon");
    // normals all opposite the face's: the face is turned round
    let rev = flat.replace("n 0 0 1", "n 0 0 -1");
    let p = prims(&rad(&rev));
    assert_eq!(p[1].3[..3], [1.0, 1.0, 0.0]);
    // bent normals: a Phong texfunc and its triangle
    let bent = flat.replacen("n 0 0 1", "n 0 .3 1", 1);
    let p = prims(&rad(&bent));
    assert_eq!((p[1].1.as_str(), p[1].2.as_str()), ("texfunc", "Phong"));
    assert_eq!((p[2].0.as_str(), p[2].1.as_str()), ("Phong", "polygon"));
    // at each vertex the interpolated normal is the vertex normal
    let f = &p[1].3;
    for (pt, want) in [([0.0, 0.0], 0.3 / 1.09f64.sqrt()), ([1.0, 1.0], 0.0)] {
        let ny = f[4] * pt[0] + f[5] * pt[1] + f[6];
        assert!((ny - want).abs() < 1e-6, "{ny} {want}");
    }
    // degenerate smoothed triangle: dropped
    let degen = format!(
        "{}{}{}f a b c\n",
        v("a", "0 0 0", "0 0 1"),
        v("b", "1 0 0", "0 0 1"),
        v("c", "2 0 0", "0 0 1")
    );
    assert!(!rad(&degen).contains("polygon"));
}

#[test]
fn ies_placed_with_xform_when_converted() {
    // no ies2rad output: skipped with a warning
    let h = to_rad("ies lamp.ies -m 2\n", Default::default()).unwrap();
    assert_eq!(h.warnings.len(), 1);
    assert!(h.warnings[0].contains("lamp.ies") && h.warnings[0].contains("lamp.rad"));
    assert!(!h.geometry.contains("!xform"));
    // with it: the transforms of the entity, then the enclosing ones with array instances
    // as `-i` repeats (the lines mgf2rad writes for this input)
    let d = std::env::temp_dir().join(format!("candela-ies-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("lamp.rad"), "# stand-in\n").unwrap();
    let mut h = ToRad::new(Default::default());
    h.ies_rad_dir = Some(d.clone());
    let mut p = Parser::new(h);
    p.load_str(
        "t.mgf",
        "o room\nxf -t 1 0 0\nies lamp.ies -t 0 0 3 -a 2 -t 1 0 0\nxf\n\
         xf -a 2 -t 0 5 0\nies sub/lamp.ies -m 2 -rz 90\nxf\nies lamp.ies\no\n",
    )
    .unwrap();
    let lines: Vec<&str> = p
        .handler
        .geometry
        .lines()
        .filter(|l| l.starts_with("!xform"))
        .collect();
    assert_eq!(
        lines,
        [
            "!xform -n room -t 0 0 3 -a 2 -t 1 0 0 -i 1 -t 1 0 0 lamp.rad",
            "!xform -n room.a0 -rz 90 -i 1 -i 0 -t 0 5 0 lamp.rad",
            "!xform -n room.a1 -rz 90 -i 1 -i 1 -t 0 5 0 lamp.rad",
            "!xform -n room lamp.rad",
        ]
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn from_rad_materials_and_geometry() {
    let text = "void plastic red\n0\n0\n5 .6 .2 .1 .04 .05\n\
                red polygon wall.1\n0\n0\n9 0 0 0 1 0 0 1 1 0\n\
                red polygon wall.2\n0\n0\n9 0 0 0 1 1 0 0 1 0\n\
                void alias paint red\nvoid light bulb\n0\n0\n3 10 10 10\n\
                bulb sphere 1ball\n0\n0\n4 0 0 1 .1\n\
                void texfunc wavy\n4 dx dy dz w.cal\n0\n0\n\
                red cup c\n0\n0\n8 0 0 0 0 0 1 .5 .2\n";
    let mgf = rad_to_mgf("t.rad", text, RadUnit::Metre).unwrap();
    assert!(mgf.contains("m red =\n\tc\n\t\tcxy "), "{mgf}");
    // rd is the Y of the colour less the specular part
    let y = rad_color::rgb_cie([0.6, 0.2, 0.1])[1];
    assert!(mgf.contains(&format!("\trd {:.6}\n", y * 0.96)), "{mgf}");
    assert!(mgf.contains("\trs 0.040000 0.050000\n"));
    // vertices shared between polygons, objects from identifiers
    assert_eq!(mgf.matches("\tp 0 0 0\n").count(), 1, "{mgf}");
    assert!(mgf.contains("o\no wall\n") && mgf.contains("o\no O1ball\n"));
    assert!(mgf.contains("m paint = red"));
    let ed: f64 = mgf
        .lines()
        .find_map(|l| l.strip_prefix("\ted "))
        .unwrap()
        .parse()
        .unwrap();
    assert!((ed / (10.0 * PI * 179.0) - 1.0).abs() < 1e-9, "{ed}");
    assert!(mgf.contains("cone v") && mgf.contains(" -0.5 v"), "{mgf}");
    assert!(mgf.contains("# Unsupported RADIANCE primitive:\n# void texfunc wavy"));
    // the result is good MGF
    let mut p = Parser::new(Stats::default());
    p.load_str("out.mgf", &mgf).unwrap();
    // two polygons, the sphere and the cup reduced to faces by the parser
    let mut direct = Parser::new(Stats::default());
    direct
        .load_str(
            "d.mgf",
            "v c =\np 0 0 1\nsph c .1\nv a =\np 0 0 0\nv b =\np 0 0 1\ncone a -.5 b -.2\n",
        )
        .unwrap();
    assert_eq!(p.handler.faces, 2 + direct.handler.faces);
    // units: centimetres scale the whole file
    let mgf = rad_to_mgf("t.rad", text, RadUnit::Centimetre).unwrap();
    assert!(
        mgf.contains("xf -s 1.0000e-2\n")
            && mgf.ends_with("o\nxf\n# End of data converted from RADIANCE scene input\n")
    );
}

#[test]
fn from_rad_errors_name_file_and_line() {
    let cases = [
        (
            "void plastic a\n0\n0\n5 1 1 x 0 0\n",
            4,
            "bad real argument",
        ),
        (
            "void plastic a\n0\n0\n4 1 1 1 0\n",
            1,
            "4 real arguments, 5 expected",
        ),
        ("void plastic a\n0\n0\n5 1 1\n", 4, "unexpected end of file"),
        ("void plastic a\nx\n", 2, "bad argument syntax"),
        (
            "void plastic a\n0\n0\n5 1 1 1 0 0\n!genbox a b 1 1 1\n",
            5,
            "inline command",
        ),
        ("void polygon p\n0\n0\n6 0 0 0 1 0 0\n", 1, "at least 9"),
        ("void plastic \"a\n", 1, "unterminated"),
        ("void plastic a\n0\n1 z\n", 3, "bad integer"),
    ];
    for (text, line, msg) in cases {
        let e = rad_to_mgf("bad.rad", text, RadUnit::Metre).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("bad.rad", line), "{text}: {e}");
        assert!(e.to_string().contains(msg), "{e}");
    }
}

#[test]
fn obj_faces_and_indices() {
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\n\
                o box\ng top bottom\nf 1 2 3\nf 1/1 2/1 3/1 4/1\nf 1//1 2//1 3//1\n\
                f 1/1/1 2/1/1 4/1/1\nf -4 -3 -2 -1\ng\nusemtl none\nf 1 2 3\n";
    let mut t = ObjToMgf::new(Path::new("."));
    t.add("t.obj", text, &|_| Err(std::io::ErrorKind::NotFound.into()))
        .unwrap();
    assert_eq!(t.faces, 6);
    assert!(t.warnings.iter().any(|w| w.contains("'none'")));
    let mgf = t.finish();
    assert!(mgf.contains("o box\no top_bottom\n"), "{mgf}");
    assert!(mgf.contains("f v1 v2 v3 v4\n") && mgf.contains("f v1n1 v2n1 v3n1\n"));
    let mut p = Parser::new(Stats::default());
    p.load_str("out.mgf", &mgf).unwrap();
    assert_eq!(p.handler.faces, 6);
    assert!((p.handler.total_area() - (0.5 + 1.0 + 0.5 + 0.5 + 1.0 + 0.5)).abs() < 1e-12);
    assert!(p.state.objects.is_empty());
}

#[test]
fn obj_errors_name_file_and_line() {
    let cases = [
        ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", 3, "out of range"),
        ("v 0 0 0\nf 0 1 1\n", 2, "index 0"),
        ("v 0 0\n", 1, "needs 4 numbers"),
        ("v 0 0 x\n", 1, "'x' is not a number"),
        ("v 0 0 0\nv 1 0 0\n\nf 1 2\n", 4, "at least 3"),
        ("v 0 0 0\nf 1/2/3/4 1 1\n", 2, "bad face vertex"),
        ("v 0 0 0\nf 1//1 1 1\n", 2, "normal index 1 out of range"),
        ("v 0 0 \\\n 0\nf a 1 1\n", 3, "bad vertex index 'a'"),
    ];
    for (text, line, msg) in cases {
        let mut t = ObjToMgf::new(Path::new("."));
        let e = t
            .add("bad.obj", text, &|_| {
                Err(std::io::ErrorKind::NotFound.into())
            })
            .unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("bad.obj", line), "{text}: {e}");
        assert!(e.message.contains(msg), "{e}");
    }
    let e = parse_mtl("m.mtl", "newmtl a\nKd 1 x 1\n").unwrap_err();
    assert_eq!(e.line, 2);
}

#[test]
fn mtl_mapping() {
    let m = parse_mtl(
        "m.mtl",
        "newmtl a\nKd .5 .5 .5\nKs .1 .1 .1\nNs 50\nd .25\nNi 1.4\nnewmtl l\nKd 0\nKe 2 2 2\n",
    )
    .unwrap();
    assert_eq!(m.len(), 2);
    let a = m[0].1.to_mgf("a");
    assert!(a.contains("\tir 1.4 0\n"), "{a}");
    assert!(a.contains("\trd 0.125000\n"), "{a}");
    assert!(a.contains("\trs 0.025000 0.200000\n"), "{a}");
    assert!(a.contains("\tts 0.750000 0\n"), "{a}");
    let l = m[1].1.to_mgf("l");
    assert!(l.contains(&format!("\ted {}", lexer::fmt_g12(2.0 * PI * 179.0))));
    assert_eq!(ns_roughness(0.0), 1.0);
    assert!((ns_roughness(200.0) - 0.1).abs() < 1e-12);
    // reflectance above 1 is scaled down to fit
    let m = parse_mtl("m.mtl", "newmtl b\nKd 1 1 1\nKs 1 1 1\n").unwrap();
    let b = m[0].1.to_mgf("b");
    assert!(b.contains("\trd 0.500000\n") && b.contains("\trs 0.500000 1.000000"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn hostile_text_never_panics(s in "[ -~\n\t]{0,400}") {
        let _ = rad_to_mgf("x.rad", &s, RadUnit::Metre);
        let mut t = ObjToMgf::new(Path::new("/nonexistent"));
        let _ = t.add("x.obj", &s, &|_| Err(std::io::ErrorKind::NotFound.into()));
        let _ = parse_mtl("x.mtl", &s);
        let mut p = Parser::new(ToRad::new(Default::default()));
        let _ = p.load_str("x.mgf", &s);
    }

    #[test]
    fn structured_hostile_input_never_panics(
        words in proptest::collection::vec(
            prop_oneof![
                Just("f".to_string()), Just("v".to_string()), Just("vn".to_string()),
                Just("0".to_string()), Just("-1".to_string()), Just("3".to_string()),
                Just("1/1/1".to_string()), Just("//".to_string()), Just("\n".to_string()),
                Just("polygon".to_string()), Just("void".to_string()),
                Just("1e308".to_string()), Just("nan".to_string()),
            ],
            0..80,
        )
    ) {
        let s = words.join(" ");
        let _ = rad_to_mgf("x.rad", &s, RadUnit::Metre);
        let mut t = ObjToMgf::new(Path::new("/nonexistent"));
        let _ = t.add("x.obj", &s, &|_| Err(std::io::ErrorKind::NotFound.into()));
    }
}

#[test]
fn from_rad_vertex_table_starts_over_safely() {
    // 6000 triangles, 18000 distinct vertices: past the table size, names are reused
    let mut text = String::from("void plastic w\n0\n0\n5 .5 .5 .5 0 0\n");
    for i in 0..6000 {
        let x = i as f64;
        text.push_str(&format!(
            "w polygon t{i}\n0\n0\n9 {x} 0 0 {x} 1 0 {x} 0 1\n"
        ));
    }
    let mgf = rad_to_mgf("t.rad", &text, RadUnit::Metre).unwrap();
    assert!(
        mgf.contains("v v0 =")
            && !mgf.contains(&format!("v v{} =", super::from_rad::VERTEX_TABLE + 2))
    );
    let mut p = Parser::new(Stats::default());
    p.load_str("out.mgf", &mgf).unwrap();
    assert_eq!(p.handler.faces, 6000);
    assert!((p.handler.total_area() - 3000.0).abs() < 1e-9);
    assert_eq!(p.handler.bbox, Some(([0.0; 3], [5999.0, 1.0, 1.0])));
}
