//! The sky matrix integrates back to the weather file's irradiances.
//!
//! gendaymtx's method fixes what "integrates" means and how close it must be:
//! * sky: the Perez distribution is normalised with the discrete sum
//!   Σ_p L_p Ω_p sin(altitude of the patch centre) over the sky patches, so that sum is
//!   the diffuse horizontal irradiance exactly (`-O1`, white sky colour): tolerance 1e-9
//!   (rounding only). Integrating each patch exactly (∫ cos θ dΩ over the patch instead of
//!   its centre's cos θ × Ω) gives between cos(α/2) and 1 times that (α the band width:
//!   0.55 % less at most for MF = 1);
//! * sun: the direct normal irradiance is shared among the 4 nearest patches with weights
//!   summing to 1, so Σ_p L_p Ω_p is the direct normal irradiance exactly (1e-9), and
//!   Σ_p L_p Ω_p sin(alt_p) differs from DNI · sin(alt_sun) by at most
//!   DNI · max_i |alt_i − alt_sun| over the 4 patches (|sin a − sin b| ≤ |a − b|); with
//!   the sun up that altitude distance is at most 1.5 band widths (the nearest centres lie
//!   in the sun's band or the next ones; 18° for MF = 1). With the sun below the horizon
//!   but direct light in the hour (the middle of the hour before sunrise), gendaymtx
//!   still puts the sun in the lowest band, and the bound is all there is.

mod common;

use std::f64::consts::PI;

use candela_daylight::patches::SkyPatches;
use candela_daylight::sky_matrix::{
    day_number, gendaymtx_sun, sky_matrix, sky_step, sun_steps, DewPoint, SkyMatrixOptions,
    SkyOutput, SkyParts, StepInput, DEFAULT_SKY_COLOR, RGB_LUMINANCE,
};
use candela_daylight::weather::{read_epw, read_tmy3, Weather, WeatherUnits};
use common::weather_dir;

fn files() -> Vec<Weather> {
    vec![
        read_epw(weather_dir().join("tmy_45.000_8.000_2005_2016.epw")).unwrap(),
        read_tmy3(weather_dir().join("723170TYA.CSV")).unwrap(),
    ]
}

fn opts(mf: u32, parts: SkyParts) -> SkyMatrixOptions {
    SkyMatrixOptions {
        subdivision: mf,
        parts,
        output: SkyOutput::Solar,
        sky_color: [1.0; 3],
        ..Default::default()
    }
}

#[test]
fn sky_only_integrates_to_diffuse_horizontal() {
    for w in files() {
        for mf in [1, 2, 4] {
            let sky = sky_matrix(&w, &opts(mf, SkyParts::SkyOnly)).unwrap();
            let p = &sky.patches;
            let alpha = p.band_width();
            let (mut worst, mut worst_exact) = (0.0f64, 0.0f64);
            let mut n = 0;
            for (c, &ri) in sky.records.iter().enumerate() {
                let r = &w.records[ri];
                if r.diffuse <= 1e-4 {
                    continue;
                }
                let (mut e, mut e_exact) = (0.0, 0.0);
                for q in p.iter().skip(1) {
                    let l = sky.matrix.get(q.index, c).unwrap()[1] as f64;
                    e += l * q.solid_angle * q.centre_altitude.sin();
                    // ∫ cos θ dΩ over the patch.
                    let (a, b) = q.altitude;
                    let frac = (q.azimuth.1 - q.azimuth.0) / (2.0 * PI);
                    e_exact += l * PI * (b.sin().powi(2) - a.sin().powi(2)) * frac;
                }
                worst = worst.max((e / r.diffuse - 1.0).abs());
                let ratio = e_exact / e;
                assert!(
                    ratio <= 1.0 + 1e-6 && ratio >= (alpha / 2.0).cos() - 1e-6,
                    "{}: exact-projection ratio {ratio}",
                    w.source
                );
                worst_exact = worst_exact.max(1.0 - ratio);
                n += 1;
            }
            assert!(n > 4000, "{n} daylight steps");
            // The matrix is stored in single precision: 1e-6, not 1e-9, for the matrix.
            assert!(worst < 1e-6, "{} MF {mf}: {worst}", w.source);
            eprintln!(
                "{} MF {mf}: {n} steps, sky sum vs DHI worst {worst:.2e}, exact patch \
                 projection at most {:.3} % lower (bound {:.3} %)",
                w.source,
                100.0 * worst_exact,
                100.0 * (1.0 - (alpha / 2.0).cos())
            );
        }
    }
}

#[test]
fn sun_only_integrates_to_direct_normal_times_cos_zenith() {
    for w in files() {
        for mf in [1, 2, 4, 6] {
            let patches = SkyPatches::reinhart(mf).unwrap();
            let o = opts(mf, SkyParts::SunOnly);
            let alpha = patches.band_width();
            let (mut worst_normal, mut worst_bound) = (0.0f64, 0.0f64);
            // Worst horizontal deviation (fraction of DNI): sun below the horizon (DNI in
            // the hour but the middle of the hour before sunrise or after sunset), and up.
            let (mut worst_below, mut worst_up) = (0.0f64, 0.0f64);
            // Relative to DNI sin(alt) itself, sun above 10 degrees.
            let mut worst_rel10 = 0.0f64;
            for r in w.records.iter().filter(|r| r.direct > 1.0) {
                let jd = day_number(r.month, r.day, false);
                let sun = gendaymtx_sun(&w.site, jd, r.hour, 0.0);
                let s = sky_step(
                    &patches,
                    &StepInput {
                        units: WeatherUnits::Irradiance,
                        direct: r.direct,
                        diffuse: r.diffuse,
                        sun,
                        day_number: jd,
                        dew_point: 11.0,
                    },
                    &o,
                );
                assert_eq!(s.values[0], [0.0; 3], "no ground with -d");
                assert_eq!(s.sun_patches.len(), 4);
                let (mut normal, mut horiz, mut bound) = (0.0, 0.0, 0.0f64);
                for q in patches.iter().skip(1) {
                    let l = s.values[q.index][1];
                    normal += l * q.solid_angle;
                    horiz += l * q.solid_angle * q.centre_altitude.sin();
                }
                for &(i, share) in &s.sun_patches {
                    assert!(share > 0.0);
                    let q = patches.patch(i).unwrap();
                    bound = bound.max((q.centre_altitude - sun.altitude).abs());
                }
                worst_normal = worst_normal.max((normal / r.direct - 1.0).abs());
                let dev = (horiz - r.direct * sun.altitude.sin()).abs() / r.direct;
                assert!(dev <= bound + 1e-12, "{} {r:?}: {dev} > {bound}", w.source);
                // Above the horizon the nearest centres are within 1.5 band widths.
                if sun.altitude > 0.0 {
                    assert!(
                        bound <= 1.5 * alpha + 1e-9,
                        "{} MF {mf}: {bound} vs {alpha}",
                        w.source
                    );
                }
                if sun.altitude > 10f64.to_radians() {
                    worst_rel10 = worst_rel10.max(dev / sun.altitude.sin());
                }
                if sun.altitude > 0.0 {
                    worst_up = worst_up.max(dev);
                    worst_bound = worst_bound.max(bound);
                } else {
                    worst_below = worst_below.max(dev);
                }
            }
            assert!(worst_normal < 1e-9, "{worst_normal}");
            eprintln!(
                "{} MF {mf}: sun sum vs DNI {worst_normal:.1e}; horizontal vs DNI sin(alt) \
                 worst {:.2} % of DNI with the sun up (altitude distance at most {:.2} deg, \
                 band {:.2} deg), {:.2} % with the sun below the horizon; above 10 degrees \
                 {:.2} % of DNI sin(alt)",
                w.source,
                100.0 * worst_up,
                worst_bound.to_degrees(),
                alpha.to_degrees(),
                100.0 * worst_below,
                100.0 * worst_rel10
            );
        }
    }
}

#[test]
fn visible_output_uses_the_perez_efficacies() {
    // -O0: the sky sum × 179 is the diffuse illuminance (DHI × diffuse efficacy) and the
    // ground is (E_dh + E_dn sin α) / π / 179 × 0.2.
    let w = &files()[0];
    let patches = SkyPatches::tregenza();
    let o = SkyMatrixOptions {
        parts: SkyParts::SkyOnly,
        ..Default::default()
    };
    let mut checked = 0;
    for r in w.records.iter().filter(|r| r.diffuse > 20.0).step_by(97) {
        let jd = day_number(r.month, r.day, false);
        let sun = gendaymtx_sun(&w.site, jd, r.hour, 0.0);
        let input = StepInput {
            units: WeatherUnits::Irradiance,
            direct: r.direct,
            diffuse: r.diffuse,
            sun,
            day_number: jd,
            dew_point: 11.0,
        };
        let s = sky_step(&patches, &input, &o);
        let (dn_lux, dh_lux) = s.illuminance;
        let eff = dh_lux / r.diffuse;
        assert!((50.0..200.0).contains(&eff), "diffuse efficacy {eff}");
        let mut e = 0.0;
        for q in patches.iter().skip(1) {
            let v = s.values[q.index];
            // Default sky colour: the green channel carries 1.004 of the luminance.
            assert!((v[0] / v[1] - DEFAULT_SKY_COLOR[0] / DEFAULT_SKY_COLOR[1]).abs() < 1e-9);
            let lum: f64 = (0..3).map(|k| v[k] * RGB_LUMINANCE[k]).sum();
            e += lum * q.solid_angle * q.centre_altitude.sin();
        }
        let colour: f64 = (0..3)
            .map(|k| DEFAULT_SKY_COLOR[k] * RGB_LUMINANCE[k])
            .sum();
        assert!((e * 179.0 / (dh_lux * colour) - 1.0).abs() < 1e-9);
        let ground = (dh_lux
            + dn_lux * sun.altitude.sin().max(0.0) * (sun.altitude > 0.0) as u8 as f64)
            / PI
            / 179.0
            * 0.2;
        assert!((s.values[0][1] / ground - 1.0).abs() < 1e-12);
        checked += 1;
    }
    assert!(checked > 20);
}

#[test]
fn options_that_change_the_matrix() {
    let w = &files()[1];
    let base = sky_matrix(w, &SkyMatrixOptions::default()).unwrap();
    assert_eq!((base.matrix.rows, base.matrix.cols), (146, 8760));
    // -u drops the night steps (about half of them).
    let day = sky_matrix(
        w,
        &SkyMatrixOptions {
            sun_hours_only: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(day.steps() > 4000 && day.steps() < 5000, "{}", day.steps());
    // Rotating by 360 degrees changes nothing (to rounding).
    let rot = sky_matrix(
        w,
        &SkyMatrixOptions {
            rotation_deg: 360.0,
            ..Default::default()
        },
    )
    .unwrap();
    for (a, b) in rot.matrix.data.iter().zip(&base.matrix.data) {
        assert!((a - b).abs() <= 1e-3 * b.abs().max(1e-3), "{a} {b}");
    }
    // A fixed dew point of 11 °C differs from the file's (TMY3 has one per hour).
    let fixed = sky_matrix(
        w,
        &SkyMatrixOptions {
            dew_point: DewPoint::Fixed(11.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_ne!(fixed.matrix.data, base.matrix.data);
    // The average has one column and says how many steps it averages.
    let avg = base.average();
    assert_eq!((avg.matrix.cols, avg.averaged), (1, Some(8760)));
    let mut out = Vec::new();
    avg.write(
        &mut out,
        candela_daylight::matrix::MatrixFormat::Ascii,
        Some("test"),
    )
    .unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(text.starts_with("#?RADIANCE\ntest\nLATLONG= 36.10000000 -79.95000000\nNAVERAGED=8760\nNROWS=146\nNCOLS=1\nNCOMP=3\nFORMAT=ascii\n\n"), "{text:.200}");
    // Suns as gendaymtx -D: every column whose sun is above -0.2665 degrees, black with
    // -s.
    let suns = sun_steps(w, &SkyMatrixOptions::default()).unwrap();
    assert_eq!(suns.len(), day.steps());
    for s in &suns {
        assert!(s.angles.altitude > -(0.2665f64.to_radians()));
        let r = &w.records[s.record];
        assert_eq!(s.column, s.record);
        // (Direct light can still give 0 lx: the Perez direct efficacy is floored at 0 for
        // the sun at the horizon.)
        assert!(s.direct_normal_lux == 0.0 || r.direct > 0.0);
        let eff = s.direct_normal_lux / r.direct.max(1e-9);
        assert!(
            s.direct_normal_lux == 0.0 || (0.0..=130.0).contains(&eff),
            "efficacy {eff}"
        );
    }
    let dark = sun_steps(
        w,
        &SkyMatrixOptions {
            parts: SkyParts::SkyOnly,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(dark
        .iter()
        .all(|s| s.direct_normal_lux == 0.0 && s.solar_radiance == 0.0));
    // Bad options are errors, not panics.
    for o in [
        SkyMatrixOptions {
            subdivision: 0,
            ..Default::default()
        },
        SkyMatrixOptions {
            ground_reflectance: [f64::NAN, 0.2, 0.2],
            ..Default::default()
        },
        SkyMatrixOptions {
            rotation_deg: f64::INFINITY,
            ..Default::default()
        },
    ] {
        assert!(sky_matrix(w, &o).is_err());
    }
}
