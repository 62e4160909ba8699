use super::dist::Distribution;
use super::*;

const ISO: &str = "IESNA:LM-63-2002
[TEST] t1
[MANUFAC] acme
[MORE] inc
TILT=NONE
1 1000 1 5 1 1 2 0.5 0.5 0.2
1.0 1.0 100
0 22.5 45 67.5 90
0
1000 900 700 400 100
";

#[test]
fn reads_2002_header_and_numbers() {
    let f = IesFile::parse(ISO, "a.ies").unwrap();
    assert_eq!(f.version, Version::Lm63_2002);
    assert_eq!(f.keyword("manufac"), Some("acme\ninc"));
    assert_eq!(f.units, Units::Meters);
    assert_eq!(f.shape().name(), "box");
    assert_eq!(f.lamp_lumens(), Some(1000.0));
    assert_eq!(f.candela[0].len(), 5);
    assert_eq!(f.tilt, Tilt::None);
}

#[test]
fn uniform_sphere_has_4_pi_lumens() {
    for (hs, mult) in [
        ("0", 1.0),
        ("0 45 90", 1.0),
        ("0 90 180", 1.0),
        ("0 90 180 270 360", 1.0),
        ("90 180 270", 1.0),
    ] {
        let nh = hs.split_whitespace().count();
        let rows = vec!["100 100 100"; nh].join("\n");
        let text = format!(
            "IESNA91\nTILT=NONE\n1 -1 1 3 {nh} 1 1 0 0 0\n1 1 10\n0 90 180\n{hs}\n{rows}\n"
        );
        let f = IesFile::parse(&text, "u.ies").unwrap();
        let d = Distribution::new(&f);
        let l = d.total_lumens();
        assert!(
            (l - mult * 400.0 * std::f64::consts::PI).abs() < 1e-6,
            "{hs}: {l}"
        );
        assert!((d.candela(123.0, 77.0) - 100.0).abs() < 1e-9);
    }
}

#[test]
fn lambertian_downlight_flux_close_to_pi_i0() {
    // I = I0 cos(theta) sampled every 2.5 degrees: flux -> pi I0.
    let v: Vec<String> = (0..=36).map(|k| format!("{}", k as f64 * 2.5)).collect();
    let c: Vec<String> = (0..=36)
        .map(|k| format!("{}", 1000.0 * (k as f64 * 2.5f64).to_radians().cos()))
        .collect();
    let text = format!(
        "TILT=NONE\n1 -1 1 37 1 1 1 -1 -1 0\n1 1 10\n{}\n0\n{}\n",
        v.join(" "),
        c.join(" ")
    );
    let f = IesFile::parse(&text, "l.ies").unwrap();
    assert_eq!(f.version, Version::Lm63_1986);
    assert_eq!(f.units, Units::Feet);
    let d = Distribution::new(&f);
    let l = d.total_lumens();
    assert!(
        (l / (std::f64::consts::PI * 1000.0) - 1.0).abs() < 1e-3,
        "{l}"
    );
    let s = d.spread(0.0);
    assert!((s.beam - 120.0).abs() < 0.05, "{s:?}");
    assert!(
        (s.field - 2.0 * (0.1f64).acos().to_degrees()).abs() < 0.2,
        "{s:?}"
    );
}

#[test]
fn symmetry_unfolds() {
    let text = "IESNA:LM-63-1995\nTILT=NONE\n1 -1 1 2 3 1 2 0 0 0\n1 1 10\n0 90\n0 45 90\n10 10\n20 20\n30 30\n";
    let d = Distribution::new(&IesFile::parse(text, "q.ies").unwrap());
    for phi in [90.0, 270.0, -90.0, 450.0] {
        assert!((d.candela(phi, 45.0) - 30.0).abs() < 1e-9);
    }
    assert!((d.candela(180.0 - 22.5, 10.0) - 15.0).abs() < 1e-9);
    assert!((d.candela(360.0 - 22.5, 10.0) - 15.0).abs() < 1e-9);
    assert_eq!(d.candela(0.0, 120.0), 0.0);
}

#[test]
fn type_b_uniform_hemisphere() {
    let text = "IES:LM-63-2019\nTILT=NONE\n1 -1 1 3 2 2 2 0 0 0\n1 1.00001 10\n-90 0 90\n0 90\n5 5 5\n5 5 5\n";
    let f = IesFile::parse(text, "b.ies").unwrap();
    assert_eq!(f.version, Version::Lm63_2019);
    assert_eq!(f.candela_scale(), 1.0);
    let d = Distribution::new(&f);
    assert!((d.total_lumens() - 5.0 * 2.0 * std::f64::consts::PI).abs() < 1e-9);
    assert!((d.candela_dir([1.0, 0.0, 0.0]) - 5.0).abs() < 1e-12);
    assert_eq!(d.candela_dir([-1.0, 0.0, 0.0]), 0.0);
}

#[test]
fn tilt_include_and_file() {
    let text = "IESNA:LM-63-1995\nTILT=INCLUDE\n1\n3\n0 45 90\n1 0.9 0.8\n1 -1 1 1 1 1 2 0 0 0\n1 1 10\n0\n0\n5\n";
    let f = IesFile::parse(text, "t.ies").unwrap();
    let Tilt::Include(t) = &f.tilt else { panic!() };
    assert_eq!(t.factors, vec![1.0, 0.9, 0.8]);
    let text2 = text.replace(
        "TILT=INCLUDE\n1\n3\n0 45 90\n1 0.9 0.8\n",
        "TILT=lamp.tlt\n",
    );
    let f2 = IesFile::parse_with(&text2, "t.ies", &|n| {
        Ok((PathBuf::from(n), "1 3\n0 45 90\n1 0.9 0.8\n".into()))
    })
    .unwrap();
    assert!(matches!(&f2.tilt, Tilt::File(p, d) if p == Path::new("lamp.tlt") && d == t));
    assert!(IesFile::parse(&text2, "t.ies").is_err());
}

#[test]
fn shapes_from_signs() {
    assert_eq!(
        LuminousShape::from_dimensions(0.0, 0.0, 0.0).name(),
        "point"
    );
    assert_eq!(
        LuminousShape::from_dimensions(1.0, 2.0, 0.0).name(),
        "rectangle"
    );
    assert_eq!(
        LuminousShape::from_dimensions(-1.0, -1.0, 0.0).name(),
        "disk"
    );
    assert_eq!(
        LuminousShape::from_dimensions(-1.0, -1.0, 2.0).name(),
        "vertical cylinder"
    );
    assert_eq!(
        LuminousShape::from_dimensions(-1.0, -1.0, -1.0).name(),
        "sphere"
    );
    assert_eq!(
        LuminousShape::from_dimensions(-1.0, 2.0, -1.0).name(),
        "horizontal cylinder along 0-180"
    );
}

fn kind(text: &str) -> (usize, IesErrorKind) {
    match IesFile::parse(text, "bad.ies") {
        Err(IesError::Syntax { file, line, kind }) => {
            assert_eq!(file, "bad.ies");
            (line, kind)
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

#[test]
fn errors_name_the_line() {
    let (l, k) = kind("IESNA:LM-63-2002\n[TEST] x\n");
    assert_eq!((l, k), (2, IesErrorKind::MissingTilt));
    let (l, k) = kind(&ISO.replace("1000 900 700 400 100\n", "1000 900 700\n"));
    assert_eq!(l, 10);
    assert!(matches!(k, IesErrorKind::Truncated(_)));
    let (l, k) = kind(&ISO.replace("0 22.5 45", "0 22.5 4x5"));
    assert_eq!((l, k), (8, IesErrorKind::BadNumber("4x5".into())));
    let (l, k) = kind(&ISO.replace("0 22.5 45 67.5", "0 45 22.5 67.5"));
    assert_eq!((l, k), (8, IesErrorKind::NonMonotonic("vertical")));
    let (_, k) = kind(&ISO.replace("1 1000 1 5 1 1 2", "1 1000 1 5 1 7 2"));
    assert!(matches!(
        k,
        IesErrorKind::BadValue {
            what: "photometric type",
            ..
        }
    ));
    let (_, k) = kind(&ISO.replace("1 1000 1 5 1 1 2", "1 1000 1 -5 1 1 2"));
    assert!(matches!(k, IesErrorKind::BadValue { .. }));
    let (_, k) = kind(&ISO.replace("\n0\n", "\n45\n"));
    assert!(matches!(
        k,
        IesErrorKind::BadRange {
            what: "horizontal",
            ..
        }
    ));
}
