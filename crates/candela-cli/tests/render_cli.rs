//! End-to-end runs of `candela render` and `candela trace`: physical values on scenes with
//! known answers, bad input, and determinism.

mod common;
use common::{candela, p, scratch};
use std::io::Write;
use std::process::{Command, Stdio};

/// A closed 1 m cube of grey (rd 0.5) walls with a 0.2 × 0.2 m ceiling emitter of
/// `ed` lm/m², facing down.
fn cube(ed: f64) -> String {
    let mut s = String::from("m wall =\n\tc\n\trd 0.5\n");
    let v = [
        ("a", [0, 0, 0]),
        ("b", [1, 0, 0]),
        ("c", [1, 1, 0]),
        ("d", [0, 1, 0]),
        ("e", [0, 0, 1]),
        ("f", [1, 0, 1]),
        ("g", [1, 1, 1]),
        ("h", [0, 1, 1]),
    ];
    for (n, q) in v {
        s += &format!("v {n} =\n\tp {} {} {}\n", q[0], q[1], q[2]);
    }
    s += "f a b c d\nf e h g f\nf a e f b\nf b f g c\nf c g h d\nf d h e a\n";
    s += &format!("m lamp =\n\tc\n\ted {ed}\n");
    for (n, q) in [
        ("l1", [0.4, 0.4]),
        ("l2", [0.6, 0.4]),
        ("l3", [0.6, 0.6]),
        ("l4", [0.4, 0.6]),
    ] {
        s += &format!("v {n} =\n\tp {} {} 0.999\n", q[0], q[1]);
    }
    s += "f l1 l4 l3 l2\n";
    s
}

fn trace(scene: &str, args: &[&str], input: &str) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_candela"))
        .arg("trace")
        .arg(scene)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    c.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    c.wait_with_output().unwrap()
}

#[test]
fn emitter_seen_directly_has_its_luminance() {
    // ed 1000 lm/m² diffuse: luminance 1000/π cd/m², whatever the bounces.
    let d = scratch("direct");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let o = trace(p(&scene), &["--lux", "--spp", "16"], "0.5 0.5 0.5 0 0 1\n");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: f64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
    assert!((v - 1000.0 / std::f64::consts::PI).abs() < 0.5, "{v}");
}

#[test]
fn floor_illuminance_scales_with_the_emitter_and_converges() {
    let d = scratch("lux");
    let (a, b) = (d.join("a.mgf"), d.join("b.mgf"));
    std::fs::write(&a, cube(1000.0)).unwrap();
    std::fs::write(&b, cube(2000.0)).unwrap();
    let pts = "0.5 0.5 0.001 0 0 1\n0.2 0.3 0.001 0 0 1\n";
    let la = trace(p(&a), &["-I", "--lux", "--spp", "4096"], pts);
    let lb = trace(p(&b), &["-I", "--lux", "--spp", "4096"], pts);
    let parse = |o: &std::process::Output| -> Vec<f64> {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| l.trim().parse().unwrap())
            .collect()
    };
    let (va, vb) = (parse(&la), parse(&lb));
    // Radiance (mgf2rad of this cube, rtrace -I -aa 0 -ab 10 -ad 8192 -lw 1e-6 -lr -12)
    // gives 19.23 and 16.36 lx at the two points.
    assert!((va[0] / 19.23 - 1.0).abs() < 0.02, "{va:?}");
    assert!((va[1] / 16.36 - 1.0).abs() < 0.02, "{va:?}");
    for k in 0..2 {
        assert!((vb[k] / va[k] - 2.0).abs() < 0.05, "{va:?} {vb:?}");
    }
}

#[test]
fn render_writes_a_picture_with_its_view_and_same_seed_same_picture() {
    let d = scratch("pic");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let args = |out: &str| {
        vec![
            "render".to_string(),
            p(&scene).to_string(),
            "-o".into(),
            out.to_string(),
            "-vp".into(),
            "0.5".into(),
            "0.05".into(),
            "0.5".into(),
            "-vd".into(),
            "0".into(),
            "1".into(),
            "0".into(),
            "-vh".into(),
            "60".into(),
            "-vv".into(),
            "45".into(),
            "-x".into(),
            "40".into(),
            "-y".into(),
            "40".into(),
            "--spp".into(),
            "4".into(),
            "-q".into(),
        ]
    };
    let (o1, o2) = (d.join("1.hdr"), d.join("2.hdr"));
    for o in [&o1, &o2] {
        let a = args(p(o));
        let r = candela(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    assert_eq!(std::fs::read(&o1).unwrap(), std::fs::read(&o2).unwrap());
    let info = candela(&["info", p(&o1)]);
    let text = String::from_utf8_lossy(&info.stdout);
    // -vh 60 -vv 45 with -x 40 -y 40: y shrinks to keep square pixels, as rpict does.
    assert!(text.contains("40 x 29"), "{text}");
    assert!(text.contains("-vp 0.5 0.05 0.5"), "{text}");
}

#[test]
fn bad_scenes_give_clear_errors_and_no_file() {
    let d = scratch("bad");
    let nan = d.join("nan.mgf");
    std::fs::write(
        &nan,
        "v a =\n\tp 0 0 nan\nv b =\n\tp 1 0 0\nv c =\n\tp 0 1 0\nf a b c\n",
    )
    .unwrap();
    let out = d.join("o.hdr");
    let r = candela(&[
        "render",
        p(&nan),
        "-o",
        p(&out),
        "-x",
        "8",
        "-y",
        "8",
        "--spp",
        "1",
        "-q",
    ]);
    assert_eq!(r.status.code(), Some(2));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("nan.mgf:2"), "{e}");
    assert!(!out.exists());

    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let r = candela(&[
        "render",
        p(&scene),
        "-o",
        p(&out),
        "-x",
        "100000",
        "-y",
        "100000",
        "-q",
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("at most"));
    assert!(!out.exists());

    let r = candela(&["render", p(&scene), "-o", p(&out), "-vq", "1", "-q"]);
    assert_ne!(r.status.code(), Some(0));
}

#[test]
fn a_scene_without_lights_warns_and_renders_black() {
    let d = scratch("dark");
    let scene = d.join("dark.mgf");
    std::fs::write(
        &scene,
        "m w =\n\trd 0.5\nv a =\n\tp -1 1 -1\nv b =\n\tp 1 1 -1\nv c =\n\tp 1 1 1\nv e =\n\tp 1 1 1\nf a b c\nf a c e\n",
    )
    .unwrap();
    let out = d.join("o.hdr");
    let r = candela(&[
        "render",
        p(&scene),
        "-o",
        p(&out),
        "-x",
        "8",
        "-y",
        "8",
        "--spp",
        "2",
    ]);
    assert!(r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("no light sources"), "{e}");
    assert!(e.contains("degenerate"), "{e}");
    let info = String::from_utf8_lossy(&candela(&["info", p(&out)]).stdout).to_string();
    assert!(info.contains("max 0"), "{info}");
}

#[test]
fn trace_rejects_malformed_lines_with_their_number() {
    let d = scratch("trace-bad");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let o = trace(p(&scene), &[], "0 0 0 0 0 1\n0 0 zero 0 0 1\n");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("stdin:2"));
}

#[test]
fn irradiance_picture_holds_illuminance() {
    // rpict -i semantics: looking down at the floor centre of the cube, 179·Y of each
    // pixel is the floor illuminance there (Radiance: 19.23 lx at the centre).
    let d = scratch("irr");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let out = d.join("irr.hdr");
    let r = candela(&[
        "render",
        p(&scene),
        "-o",
        p(&out),
        "-i",
        "-vp",
        "0.5",
        "0.5",
        "0.9",
        "-vd",
        "0",
        "0",
        "-1",
        "-vu",
        "0",
        "1",
        "0",
        "-vh",
        "5",
        "-vv",
        "5",
        "-x",
        "4",
        "-y",
        "4",
        "--spp",
        "1024",
        "-q",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let info = String::from_utf8_lossy(&candela(&["info", "--json", p(&out)]).stdout).to_string();
    let v: serde_json::Value = serde_json::from_str(&info).unwrap();
    let mean = v["luminance_cd_m2"]["mean"]
        .as_f64()
        .expect("mean luminance in the JSON");
    assert!((mean / 19.23 - 1.0).abs() < 0.03, "{mean}");
}

#[test]
fn memory_estimate_refuses_before_allocating() {
    let d = scratch("memory");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let out = d.join("o.hdr");
    for extra in [&[][..], &["--spectral"][..], &["--denoise"][..]] {
        let mut args = vec![
            "render",
            p(&scene),
            "-o",
            p(&out),
            "-x",
            "16384",
            "-y",
            "16384",
            "--max-memory",
            "1G",
            "-q",
        ];
        args.extend_from_slice(extra);
        let r = candela(&args);
        assert_eq!(r.status.code(), Some(2), "{extra:?}");
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(
            e.contains("16384 x 16384 needs about") && e.contains("--max-memory (1.00 GiB)"),
            "{e}"
        );
        assert!(!out.exists());
    }
    let r = candela(&["render", p(&scene), "-o", p(&out), "--max-memory", "lots"]);
    assert_eq!(r.status.code(), Some(2));
    // A small picture fits a small limit.
    let r = candela(&[
        "render",
        p(&scene),
        "-o",
        p(&out),
        "-x",
        "8",
        "-y",
        "8",
        "--spp",
        "1",
        "--max-memory",
        "1M",
        "-q",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn view_file_may_be_a_rendered_picture() {
    let d = scratch("vf-picture");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let first = d.join("first.hdr");
    let view = [
        "-vtv", "-vp", "0.5", "0.1", "0.4", "-vd", "0", "1", "0.2", "-vh", "70",
    ];
    let mut args = vec![
        "render",
        p(&scene),
        "-o",
        p(&first),
        "-x",
        "16",
        "-y",
        "16",
        "--spp",
        "2",
        "-q",
    ];
    args.extend_from_slice(&view);
    assert!(candela(&args).status.success());
    let second = d.join("second.hdr");
    let r = candela(&[
        "render",
        p(&scene),
        "-o",
        p(&second),
        "-vf",
        p(&first),
        "-x",
        "16",
        "-y",
        "16",
        "--spp",
        "2",
        "-q",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let view_line = |path: &std::path::Path| {
        let bytes = std::fs::read(path).unwrap();
        let end = bytes.windows(2).position(|w| w == b"\n\n").unwrap();
        String::from_utf8_lossy(&bytes[..end])
            .lines()
            .find(|l| l.starts_with("VIEW="))
            .map(str::to_string)
            .unwrap()
    };
    assert_eq!(view_line(&first), view_line(&second));
    assert!(
        view_line(&second).contains("-vh 70"),
        "{}",
        view_line(&second)
    );
}

#[cfg(unix)]
#[test]
fn interrupted_spectral_render_writes_every_band() {
    use std::io::{BufRead, BufReader};
    let d = scratch("spectral-stop");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let out = d.join("o.hdr");
    let mut c = Command::new(env!("CARGO_BIN_EXE_candela"))
        .args([
            "render",
            p(&scene),
            "-o",
            p(&out),
            "-x",
            "4",
            "-y",
            "4",
            "--spp",
            "65536",
            "--spectral",
            "-vp",
            "0.5",
            "0.05",
            "0.5",
            "-vd",
            "0",
            "1",
            "0",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(c.stderr.take().unwrap());
    let mut text = String::new();
    let mut line = String::new();
    // Interrupt once the second round has begun: every band has samples by then.
    while err.read_line(&mut line).unwrap() > 0 {
        text.push_str(&line);
        if line.starts_with("round 2, band 3/") {
            unsafe {
                libc::kill(c.id() as libc::pid_t, libc::SIGINT);
            }
        }
        line.clear();
    }
    let status = c.wait().unwrap();
    assert!(status.success(), "{text}");
    assert!(text.contains("stopped early"), "{text}");
    assert!(!text.contains("round 4,"), "{text}");
    let r = candela(&["info", "--json", p(&out)]);
    let info = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success() && info.contains("\"width\":4"), "{info}");
}

/// The grey cube with a red wall and a tungsten lamp.
fn coloured_cube() -> String {
    cube(1000.0)
        .replace(
            "m wall =\n\tc\n\trd 0.5\n",
            "m wall =\n\tc\n\t\tcxy 0.55 0.32\n\trd 0.3\n",
        )
        .replace("m lamp =\n\tc\n", "m lamp =\n\tc\n\t\tcct 2856\n")
}

fn render_small(
    scene: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> std::process::Output {
    let mut a = vec![
        "render",
        p(scene),
        "-o",
        p(out),
        "-vp",
        "0.5",
        "0.05",
        "0.5",
        "-vd",
        "0",
        "1",
        "0",
        "-x",
        "8",
        "-y",
        "8",
    ];
    a.extend_from_slice(extra);
    if !extra.contains(&"--spp") {
        a.extend_from_slice(&["--spp", "2"]);
    }
    candela(&a)
}

#[test]
fn the_working_space_is_chosen_per_scene_and_says_why() {
    let d = scratch("auto_space");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, coloured_cube()).unwrap();
    let out = d.join("a.hdr");
    let r = render_small(&scene, &out, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("chosen: smallest predicted error"), "{err}");
    assert!(
        err.contains("sharp ") && err.contains("srgb ") && err.contains("xyz "),
        "{err}"
    );
    let r = render_small(&scene, &out, &["--space", "srgb"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("prefiltered into srgb") && !err.contains("chosen"),
        "{err}"
    );
}

#[test]
fn the_dominant_illuminant_may_be_a_spectrum_file() {
    let d = scratch("illuminant_file");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, coloured_cube()).unwrap();
    let spd = d.join("lamp.csv");
    let text: String = (38..=78)
        .map(|k| format!("{},{}\n", k * 10, k as f64 / 78.0))
        .collect();
    std::fs::write(&spd, text).unwrap();
    let out = d.join("a.hdr");
    let r = render_small(&scene, &out, &["--illuminant", p(&spd)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("lamp.csv (spectrum file)"), "{err}");
    std::fs::write(&spd, "400,1\n500,x\n").unwrap();
    let _ = std::fs::remove_file(&out);
    let r = render_small(&scene, &out, &["--illuminant", p(&spd)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("line 2"), "{err}");
    assert!(!out.exists());
}

#[test]
fn spectral_bands_trace_the_paths_of_the_rgb_render() {
    // Seed App. C compares renders that follow exactly the same paths. In a neutral
    // scene prefiltering is exact, so the spectral and RGB renders of one seed must
    // agree to rounding, far closer than two seeds' noise apart.
    let d = scratch("same_paths");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let read = |name: &str, extra: &[&str]| {
        let out = d.join(name);
        // 16 samples: rounds of 2, 2, 4 and 8, each over every band.
        let mut a = vec!["--spp", "16", "--primaries", "xyz", "--space", "xyz", "-q"];
        a.extend_from_slice(extra);
        let r = render_small(&scene, &out, &a);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let (img, _) = candela_image::pfm::decode(&std::fs::read(&out).unwrap()).unwrap();
        img.data().to_vec()
    };
    let rgb = read("rgb.pfm", &["--seed", "5"]);
    let spectral = read("spectral.pfm", &["--seed", "5", "--spectral"]);
    let other_seed = read("other.pfm", &["--seed", "6"]);
    let diff = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| ((x - y).abs() / x.abs().max(y.abs()).max(1e-6)) as f64)
            .fold(0.0, f64::max)
    };
    let same = diff(&rgb, &spectral);
    let noise = diff(&rgb, &other_seed);
    assert!(
        same < 0.01 && noise > 10.0 * same,
        "same seed {same}, other seed {noise}"
    );
}

#[test]
fn depth_file_holds_the_distance_along_each_centre_ray() {
    let d = scratch("depth");
    let scene = d.join("cube.mgf");
    std::fs::write(&scene, cube(1000.0)).unwrap();
    let (pic, zbf) = (d.join("a.hdr"), d.join("a.zbf"));
    // From (0.5, 0.05, 0.5) looking +y at the wall y = 1: the centre rays of an 8 x 8
    // picture with -vh 60 meet that wall at 0.95 / (cos of their angle off the axis).
    let r = render_small(
        &scene,
        &pic,
        &["-vh", "60", "-vv", "60", "-z", p(&zbf), "-q"],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let bytes = std::fs::read(&zbf).unwrap();
    assert_eq!(bytes.len(), 8 * 8 * 4);
    let z: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|c| f32::from_ne_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let t = (30f64).to_radians().tan();
    for (i, v) in z.iter().enumerate() {
        let (x, y) = ((i % 8) as f64, (i / 8) as f64);
        let (u, w) = (
            ((x + 0.5) / 8.0 - 0.5) * 2.0 * t,
            (0.5 - (y + 0.5) / 8.0) * 2.0 * t,
        );
        let want = 0.95 * (1.0 + u * u + w * w).sqrt();
        assert!(
            (*v as f64 - want).abs() < 1e-4 * want,
            "pixel {i}: {v} vs {want}"
        );
    }
    let bad = d.join("no_such_dir").join("a.zbf");
    let r = render_small(&scene, &d.join("b.hdr"), &["-z", p(&bad), "-q"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("does not exist"),
        "{err}"
    );
    assert!(
        !bad.exists() && !d.join("b.hdr").exists(),
        "refused before rendering"
    );
}
