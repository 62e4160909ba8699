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
    assert!((t.factor(22.5) - 0.95).abs() < 1e-12);
    assert_eq!((t.factor(-5.0), t.factor(120.0)), (1.0, 0.8));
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
    let (l, k) = kind(&ISO.replace("400 100\n", "400 100\n7 8\n"));
    assert_eq!((l, k), (11, IesErrorKind::ExtraData(2)));
    assert!(IesFile::parse(&format!("{ISO}\u{1a}\n"), "dos.ies").is_ok());
    let (_, k) = kind(&ISO.replace("\n0\n", "\n45\n"));
    assert!(matches!(
        k,
        IesErrorKind::BadRange {
            what: "horizontal",
            ..
        }
    ));
}

/// A EULUMDAT file with `mc` C planes, symmetry `isym`, γ 0..180 in 5 steps, and
/// intensity `f(c, g)` cd/klm.
pub(crate) fn ldt(isym: usize, mc: usize, f: &dyn Fn(f64, f64) -> f64) -> String {
    let dc = 360.0 / mc as f64;
    let g: Vec<f64> = (0..5).map(|k| 45.0 * k as f64).collect();
    let mut s = String::new();
    for l in [
        "Acme",
        "1",
        &isym.to_string(),
        &mc.to_string(),
        &dc.to_string(),
        "5",
        "45",
        "rep",
        "lum",
        "no",
        "f.ldt",
        "2026",
        "600",
        "0",
        "80",
        "500",
        "0",
        "0",
        "0",
        "0",
        "0",
        "100",
        "85",
        "1",
        "0",
        "1",
        "2",
        "LED",
        "2000",
        "3000K",
        "80",
        "25",
    ] {
        s.push_str(l);
        s.push('\n');
    }
    for _ in 0..10 {
        s.push_str("0.5\n");
    }
    let c: Vec<f64> = (0..mc).map(|k| k as f64 * dc).collect();
    for a in c.iter().chain(g.iter()) {
        s.push_str(&format!("{a}\n"));
    }
    let planes: Vec<f64> = match isym {
        0 => c.clone(),
        1 => vec![0.0],
        2 => c.iter().copied().filter(|a| *a <= 180.0).collect(),
        3 => c
            .iter()
            .copied()
            .filter(|a| (90.0..=270.0).contains(a))
            .collect(),
        _ => c.iter().copied().filter(|a| *a <= 90.0).collect(),
    };
    for cp in planes {
        for gg in &g {
            s.push_str(&format!("{}\n", f(cp, *gg)));
        }
    }
    s
}

#[test]
fn eulumdat_symmetries_give_the_same_distribution() {
    let f = |c: f64, g: f64| 100.0 + 50.0 * (2.0 * c.to_radians()).cos().abs() + g;
    let full = IesFile::parse_eulumdat(&ldt(0, 8, &f), "full.ldt").unwrap();
    assert_eq!(full.version, Version::Eulumdat);
    assert_eq!(full.shape().name(), "disk");
    assert_eq!(full.lamp_lumens(), Some(2000.0));
    let d0 = Distribution::new(&full);
    assert!((d0.candela(0.0, 0.0) - 2.0 * 150.0).abs() < 1e-9);
    for isym in [2, 3, 4] {
        let d = Distribution::new(&IesFile::parse_eulumdat(&ldt(isym, 8, &f), "s.ldt").unwrap());
        assert!(
            (d.total_lumens() / d0.total_lumens() - 1.0).abs() < 1e-12,
            "isym {isym}"
        );
        for (c, g) in [(10.0, 20.0), (200.0, 100.0), (300.0, 170.0)] {
            assert!(
                (d.candela(c, g) - d0.candela(c, g)).abs() < 1e-9,
                "isym {isym} at {c},{g}"
            );
        }
    }
    let rot = IesFile::parse_eulumdat(&ldt(1, 1, &|_, _| 100.0), "r.ldt").unwrap();
    let l = Distribution::new(&rot).total_lumens();
    assert!((l - 200.0 * 4.0 * std::f64::consts::PI).abs() < 1e-6, "{l}");
    let bad = ldt(1, 1, &|_, _| 100.0).replacen("2000", "2x00", 1);
    match IesFile::parse_eulumdat(&bad, "b.ldt") {
        Err(IesError::Syntax {
            line: 29,
            kind: IesErrorKind::BadNumber(_),
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    let short: String = ldt(1, 1, &|_, _| 100.0)
        .lines()
        .take(40)
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(matches!(
        IesFile::parse_eulumdat(&short, "s.ldt"),
        Err(IesError::Syntax {
            kind: IesErrorKind::Truncated(_),
            ..
        })
    ));
}

#[test]
fn open_circle_of_planes_wraps_to_the_zero_plane() {
    let text = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 4 1 2 0 0 0\n1 1 10\n0 90\n0 90 180 270\n10 10\n20 20\n30 30\n40 40\n";
    let d = Distribution::new(&IesFile::parse(text, "o.ies").unwrap());
    assert!((d.candela(315.0, 45.0) - 25.0).abs() < 1e-9);
    assert!((d.candela(-45.0, 45.0) - 25.0).abs() < 1e-9);
    // mean over the circle of the piecewise-linear plane values is 25 -> 25 * 2 pi over the hemisphere
    assert!((d.total_lumens() - 25.0 * 2.0 * std::f64::consts::PI).abs() < 1e-9);
}
