//! Ground truth through the simulated camera: response error, log-luminance RMS error of
//! the merge against the true scene, alignment error, ghost and flare residuals. Each
//! case prints its numbers (run with `--nocapture` to see them) and asserts bounds.

use candela_photo::align::{align, AlignOptions};
use candela_photo::flare::{deflare, FlareOptions};
use candela_photo::ghost::{deghost, GhostOptions};
use candela_photo::merge::merge;
use candela_photo::response::{recover, Method};
use candela_photo::simulate::{log_rms, response_error, simulate, Camera, CameraCurve, SimOptions};

fn cameras() -> Vec<(&'static str, Camera)> {
    let mut per = Camera::uniform(CameraCurve::Gamma(2.2));
    per.curves = [
        CameraCurve::Gamma(1.8),
        CameraCurve::Srgb,
        CameraCurve::Gamma(2.6),
    ];
    vec![
        ("gamma2.2", Camera::uniform(CameraCurve::Gamma(2.2))),
        ("srgb", Camera::uniform(CameraCurve::Srgb)),
        ("s-curve", Camera::uniform(CameraCurve::SCurve(2.5))),
        ("per-channel", per),
    ]
}

#[test]
fn response_and_merge_against_truth() {
    for (name, cam) in cameras() {
        let set = simulate(&SimOptions::standard(320, 240, cam, 7));
        let shifts = vec![(0, 0); set.frames.len()];
        for method in [
            Method::Auto,
            Method::Spline,
            Method::MitsunagaNayar,
            Method::Debevec,
            Method::Robertson,
        ] {
            let cal = recover(&set.frames, &shifts, method, false).unwrap();
            let err = response_error(&cal.response, &cam);
            let img = merge(&set.frames, &shifts, &cal.response, &cal.exposures).unwrap();
            let rms = log_rms(img.data(), &set.truth, |_| true);
            println!(
                "camera {name:12} {:16} response RMS rel. error R {:.4} G {:.4} B {:.4}  log-lum RMS {rms:.4}",
                method.name(),
                err[0],
                err[1],
                err[2]
            );
            let bound = match method {
                Method::MitsunagaNayar => 0.03,
                Method::Auto => 0.04,
                Method::Spline => 0.06,
                Method::Debevec => 0.08,
                _ => 0.12,
            };
            assert!(
                err.iter().all(|e| *e < bound),
                "{name} {method:?} response error {err:?}"
            );
            let rms_bound = match method {
                Method::Auto | Method::Spline => 0.03,
                Method::MitsunagaNayar => 0.035,
                Method::Debevec => 0.05,
                _ => 0.07,
            };
            assert!(rms < rms_bound, "{name} {method:?} log RMS {rms}");
        }
    }
}

#[test]
fn alignment_recovers_shifts_up_to_30_pixels() {
    for seed in 1..=6 {
        let mut o = SimOptions::standard(384, 288, Camera::uniform(CameraCurve::Srgb), seed);
        o.max_shift = 30;
        let set = simulate(&o);
        let found = align(&set.frames, &AlignOptions::default());
        let worst = found
            .iter()
            .zip(&set.shifts)
            .map(|(a, b)| ((a.0 - b.0) as f64).hypot((a.1 - b.1) as f64))
            .fold(0.0, f64::max);
        println!(
            "alignment seed {seed}: true {:?} found {:?}, worst error {worst:.2} px",
            set.shifts, found
        );
        assert!(worst <= 1.0, "seed {seed}: worst alignment error {worst}");
        let cal = recover(&set.frames, &found, Method::MitsunagaNayar, false).unwrap();
        let img = merge(&set.frames, &found, &cal.response, &cal.exposures).unwrap();
        // Pixels every frame sees.
        let (w, h) = (o.width as usize, o.height as usize);
        let rms = log_rms(img.data(), &set.truth, |i| {
            let (x, y) = ((i % w) as i32, (i / w) as i32);
            x >= 30 && y >= 30 && x < w as i32 - 30 && y < h as i32 - 30
        });
        println!("aligned merge seed {seed}: log-lum RMS {rms:.4}");
        // A one-pixel error on the darkest frame moves the sun's edge, which only it sees.
        assert!(rms < 0.1, "aligned merge log RMS {rms}");
    }
}

#[test]
fn ghosts_are_removed() {
    let mut o = SimOptions::standard(320, 240, Camera::uniform(CameraCurve::Srgb), 3);
    o.moving_object = true;
    let set = simulate(&o);
    let shifts = vec![(0, 0); set.frames.len()];
    let cal = recover(&set.frames, &shifts, Method::MitsunagaNayar, false).unwrap();
    let plain = merge(&set.frames, &shifts, &cal.response, &cal.exposures).unwrap();
    let mut clean = plain.clone();
    let report = deghost(
        &mut clean,
        &set.frames,
        &shifts,
        &cal.response,
        &cal.exposures,
        &GhostOptions::default(),
    )
    .unwrap();
    // A pixel is a ghost when it matches neither the background nor the object.
    let w = o.width as usize;
    let scale = {
        // Global scale of the merge vs truth, from static pixels.
        let (mut s, mut n) = (0.0, 0);
        for (i, (m, t)) in plain
            .data()
            .chunks_exact(3)
            .zip(set.truth.chunks_exact(3))
            .enumerate()
        {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            if set
                .object
                .iter()
                .all(|c| (x - c.0).hypot(y - c.1) > set.object_radius + 4.0)
            {
                s += (m[1] as f64 / t[1] as f64).ln();
                n += 1;
            }
        }
        (s / n as f64).exp()
    };
    let ghosts = |img: &candela_image::Image| -> usize {
        img.data()
            .chunks_exact(3)
            .zip(set.truth.chunks_exact(3))
            .filter(|(m, t)| {
                let v = m[1] as f64 / scale;
                let bg = (v / t[1] as f64).ln().abs();
                let obj = (v / 0.6).ln().abs();
                bg > 0.3 && obj > 0.3
            })
            .count()
    };
    let (before, after) = (ghosts(&plain), ghosts(&clean));
    println!(
        "ghosts: {before} mixed pixels before, {after} after ({} regions, {} pixels replaced)",
        report.regions, report.pixels
    );
    assert!(
        before > 200,
        "the moving object should leave ghosts: {before}"
    );
    assert!(
        after * 5 < before,
        "deghosting left {after} of {before} ghost pixels"
    );
}

#[test]
fn flare_is_reduced() {
    let mut o = SimOptions::standard(320, 240, Camera::uniform(CameraCurve::Srgb), 5);
    o.glare = 2e-4;
    let set = simulate(&o);
    let shifts = vec![(0, 0); set.frames.len()];
    let cal = recover(&set.frames, &shifts, Method::MitsunagaNayar, false).unwrap();
    let mut img = merge(&set.frames, &shifts, &cal.response, &cal.exposures).unwrap();
    // The shadowed interior is where glare matters; the black cavity inside it is
    // reported too but is noise-limited (a few dozen electrons in the longest exposure).
    let cavity = |i: usize| set.truth[i * 3 + 1] < 0.001;
    let interior = |i: usize| set.truth[i * 3 + 1] < 0.1 && !cavity(i);
    let before = log_rms(img.data(), &set.truth, interior);
    let cavity_before = log_rms(img.data(), &set.truth, cavity);
    let psf = deflare(&mut img, &FlareOptions::default()).unwrap();
    let after = log_rms(img.data(), &set.truth, interior);
    let cavity_after = log_rms(img.data(), &set.truth, cavity);
    println!(
        "flare: interior log RMS {before:.4} -> {after:.4}, black cavity {cavity_before:.4} -> {cavity_after:.4} (PSF k {:.3e}, true 2e-4, p {})",
        psf.k, psf.p
    );
    // The scatter is faint against the sky around the sun: the exponent is not
    // measurable and falls back to 1/r², the simulated one.
    assert!(!psf.fitted && psf.p == 2.0, "{psf:?}");
    assert!((psf.k / 2e-4 - 1.0).abs() < 0.5, "PSF scale {}", psf.k);
    assert!(after < before * 0.6, "flare removal: {before} -> {after}");
}

#[test]
fn sixteen_bit_camera() {
    let mut cam = Camera::uniform(CameraCurve::Gamma(2.2));
    cam.bits = 16;
    let set = simulate(&SimOptions::standard(240, 180, cam, 9));
    let shifts = vec![(0, 0); set.frames.len()];
    for method in [
        Method::Auto,
        Method::MitsunagaNayar,
        Method::Debevec,
        Method::Robertson,
    ] {
        let cal = recover(&set.frames, &shifts, method, false).unwrap();
        let img = merge(&set.frames, &shifts, &cal.response, &cal.exposures).unwrap();
        let rms = log_rms(img.data(), &set.truth, |_| true);
        let err = response_error(&cal.response, &cam);
        println!(
            "16-bit camera {:16} response error {err:.4?} log-lum RMS {rms:.4}",
            method.name()
        );
        assert!(rms < 0.06, "{method:?}: {rms}");
    }
}

#[test]
fn mitsunaga_nayar_refines_inaccurate_exposure_ratios() {
    // Start from exposures of which the inner ones are wrong by 30 % (the span of the
    // bracket, which fixes the exponential ambiguity, is right) and let the ratios
    // iterate.
    let cam = Camera::uniform(CameraCurve::Srgb);
    let mut set = simulate(&SimOptions::standard(320, 240, cam, 13));
    let truth_t: Vec<f64> = set.frames.iter().map(|f| f.exposure).collect();
    let n = set.frames.len();
    for (q, f) in set.frames.iter_mut().enumerate() {
        if q > 0 && q + 1 < n {
            f.exposure *= if q % 2 == 1 { 1.3 } else { 1.0 / 1.3 };
        }
    }
    let shifts = vec![(0, 0); set.frames.len()];
    let fixed = recover(&set.frames, &shifts, Method::MitsunagaNayar, false).unwrap();
    let iterated = recover(&set.frames, &shifts, Method::MitsunagaNayar, true).unwrap();
    let rms = |cal: &candela_photo::response::Calibration| {
        let img = merge(&set.frames, &shifts, &cal.response, &cal.exposures).unwrap();
        log_rms(img.data(), &set.truth, |_| true)
    };
    // Error of the successive ratios against the true ones, in stops.
    let ratio_err = |e: &[f64]| {
        e.windows(2)
            .zip(truth_t.windows(2))
            .map(|(a, t)| ((a[1] / a[0]) / (t[1] / t[0])).log2().abs())
            .fold(0.0, f64::max)
    };
    let nominal: Vec<f64> = set.frames.iter().map(|f| f.exposure).collect();
    let (r_fixed, r_iter) = (rms(&fixed), rms(&iterated));
    println!(
        "wrong ratios (up to {:.2} stops off): log-lum RMS fixed {r_fixed:.4}, iterated {r_iter:.4}; ratio error after iterating {:.3} stops",
        ratio_err(&nominal),
        ratio_err(&iterated.exposures)
    );
    assert!(
        ratio_err(&iterated.exposures) < 0.1,
        "{:?}",
        iterated.exposures
    );
    assert!(r_iter < r_fixed && r_iter < 0.05, "{r_fixed} -> {r_iter}");
}

#[test]
fn the_default_response_beats_the_polynomial_on_a_strong_s_curve() {
    // A film-like camera with a strong toe and shoulder (tanh contrast 4 after gamma
    // 2.2), one and two stops apart: the polynomial cannot follow the toe, the
    // cross-validation picks splines.
    for step in [1usize, 2] {
        let mut o = SimOptions::standard(320, 240, Camera::uniform(CameraCurve::SCurve(4.0)), 17);
        o.times = (0..=14 / step)
            .map(|k| 2f64.powi((k * step) as i32) / 4096.0)
            .collect();
        let set = simulate(&o);
        let shifts = vec![(0, 0); set.frames.len()];
        let rms = |method| {
            let cal = recover(&set.frames, &shifts, method, false).unwrap();
            let img = merge(&set.frames, &shifts, &cal.response, &cal.exposures).unwrap();
            (log_rms(img.data(), &set.truth, |_| true), cal)
        };
        let (auto, cal) = rms(Method::Auto);
        let (poly, _) = rms(Method::MitsunagaNayar);
        println!(
            "strong S-curve, {step}-stop: log-lum RMS default {auto:.4} ({}), polynomial {poly:.4}",
            cal.describe()
        );
        assert!(
            cal.models
                .iter()
                .any(|m| matches!(m, candela_photo::response::Model::Spline(_))),
            "{}",
            cal.describe()
        );
        assert!(
            auto < 0.9 * poly,
            "{step}-stop: default {auto}, polynomial {poly}"
        );
    }
}
