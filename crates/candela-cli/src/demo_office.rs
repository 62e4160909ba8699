//! `candela demo` (the main job): the embedded daylit office rendered in physical units,
//! tone-mapped with histogram adjustment and human vision (seed App. F), shown in false
//! colour, and its work-plane illuminance computed on a grid.

use crate::render_cmds::{load_scene, print_scene, render_with_progress, SceneArgs};
use anyhow::{Context, Result};
use candela_image::io::{self, WriteSpec};
use candela_render::sensor::{self, luminous, read_sensors, trace_sensors};
use candela_render::{RenderOptions, Settings};
use candela_tonemap::display::{prepare_for_srgb_writer, Display};
use candela_tonemap::falsecolor::{false_colour, Quantity, ScaleOptions};
use candela_tonemap::histogram_adjust::{histogram_adjust, Options};
use std::path::{Path, PathBuf};

const OFFICE: &str = include_str!("demo_scene/office.mgf");
const TROFFER: &str = include_str!("demo_scene/troffer.ies");
const VIEW: &str = include_str!("demo_scene/office.vf");
const WORKPLANE: &str = include_str!("demo_scene/workplane.pts");

/// Date, time and place of the demo's daylight: the spring equinox, mid-morning, in
/// Delft (52.0 N, 4.4 E, CET).
pub const SKY: (&str, &str, f64, f64, f64) = ("2026-03-21", "10:30", 52.0, 4.4, 1.0);

/// Settings of the office demo.
#[derive(Debug, Clone)]
pub struct OfficeSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub time_limit: f64,
    pub grid_spp: u32,
}

impl Default for OfficeSettings {
    fn default() -> Self {
        OfficeSettings {
            width: 640,
            height: 480,
            spp: 1024,
            time_limit: 90.0,
            grid_spp: 65536,
        }
    }
}

fn scene_args() -> SceneArgs {
    SceneArgs {
        scene: PathBuf::from("office.mgf"),
        sky: Some("clear".into()),
        direct_normal: None,
        diffuse_horizontal: None,
        sky_lux: false,
        date: Some(SKY.0.into()),
        time: Some(SKY.1.into()),
        lat: Some(SKY.2),
        lon: Some(SKY.3),
        tz: Some(SKY.4),
        turbidity: 2.45,
        ground_reflectance: 0.2,
        env: None,
        env_rotate: 0.0,
        env_scale: 1.0,
        no_sun_extract: false,
        space: "sharp".into(),
        illuminant: None,
        nqcdivs: 5,
        flatten_includes: false,
        facet_curves: false,
        medium: None,
        medium_albedo: 1.0,
        medium_g: 0.0,
        bounces: 8,
        seed: 0,
    }
}

/// Runs the office demo into `out`.
pub fn run(out: &Path, s: &OfficeSettings) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let a = scene_args();
    eprintln!(
        "demo: daylit office (embedded MGF, troffer IES), clear sky with sun on {} at {} (lat {} N, lon {} E, UTC{:+})",
        SKY.0, SKY.1, SKY.2, SKY.3, SKY.4
    );
    let scene = load_scene(
        &a,
        Some(OFFICE),
        vec![("troffer.ies".into(), TROFFER.into())],
    )?;
    print_scene(&scene);
    let view = crate::render_cmds::parse_view(
        &VIEW
            .split_whitespace()
            .skip(1)
            .collect::<Vec<_>>()
            .join(" "),
        None,
    )?;
    let proj = view.projection()?;
    let (w, h) =
        candela_render::render::fit_resolution(proj.v_size / proj.h_size, s.width, s.height);
    let opts = RenderOptions {
        width: w,
        height: h,
        view,
        spp: s.spp,
        noise: None,
        seed: 0,
        first_sample: 0,
        settings: Settings::default(),
        time_limit: Some(s.time_limit),
        denoise: true,
        irradiance: false,
        max_memory: None,
    };
    eprintln!(
        "rendering {w} x {h}, up to {} samples/pixel within {} s (Ctrl-C writes what is done)",
        s.spp, s.time_limit
    );
    let r = render_with_progress(&scene, &opts, false)?;
    let mut img = r.rendered.image.clone();
    img.header.push(format!(
        "candela demo: office.mgf --sky clear --date {} --time {} --lat {} --lon {} --tz {}",
        SKY.0, SKY.1, SKY.2, SKY.3, SKY.4
    ));
    let spp =
        r.rendered.samples.iter().map(|&k| k as f64).sum::<f64>() / r.rendered.samples.len() as f64;
    let hdr = out.join("demo.hdr");
    if let Some(raw) = &r.rendered.raw {
        let mut raw = raw.clone();
        raw.header = img.header.clone();
        let path = out.join("demo_raw.hdr");
        io::write(&path, &raw, &WriteSpec::for_path(&path, None, None)?)?;
    }
    io::write(&hdr, &img, &WriteSpec::for_path(&hdr, None, None)?)?;
    let lum = img.luminance_values()?;
    let k = img.cd_per_unit();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64 * k;
    let max = lum.iter().cloned().fold(0.0, f64::max) * k;
    eprintln!(
        "wrote {}: {w} x {h}, {spp:.0} samples/pixel in {:.1} s; luminance mean {mean:.1} cd/m^2, max {max:.3e} cd/m^2",
        hdr.display(),
        r.seconds
    );

    // Tone mapping with human vision (pcond -h).
    let display = Display::default();
    let (mut mapped, _) = histogram_adjust(&img, &Options::human(), &display)?;
    prepare_for_srgb_writer(&mut mapped, display.transfer);
    let png = out.join("demo.png");
    io::write(&png, &mapped, &WriteSpec::for_path(&png, None, None)?)?;
    eprintln!("wrote {} (histogram adjustment with glare, acuity, mesopic colour and contrast sensitivity)", png.display());

    // False colour.
    crate::chart::register_font()?;
    let fc = false_colour(
        &img,
        Quantity::Luminance,
        &ScaleOptions {
            max: None,
            log_decades: Some(3.0),
            divisions: 6,
            contours: false,
        },
    )?;
    let fpath = out.join("demo_false.png");
    let temp = io::temp_path(&fpath);
    if let Err(e) = crate::falsecolor_cmd::draw(&fc, fc.unit, &temp) {
        let _ = std::fs::remove_file(&temp);
        return Err(e);
    }
    io::commit_temp(&temp, &fpath)?;
    eprintln!(
        "wrote {} (luminance, log scale over 3 decades)",
        fpath.display()
    );

    // Work-plane illuminance.
    let pts = read_sensors(WORKPLANE.as_bytes(), "workplane.pts")?;
    let irr = trace_sensors(&scene, &pts, sensor::Quantity::Irradiance, s.grid_spp, 1, 8);
    let lux: Vec<f64> = irr.into_iter().map(luminous).collect();
    let mut text = String::from("# x y z lux (work plane, 0.75 m, candela trace -I)\n");
    for (s, l) in pts.iter().zip(&lux) {
        text.push_str(&format!("{:.2} {:.2} {:.2} {l:.1}\n", s.p.x, s.p.y, s.p.z));
    }
    let tpath = out.join("workplane_lux.txt");
    io::write_bytes(&tpath, text.as_bytes())?;
    print!("{}", workplane_report(&pts, &lux));
    eprintln!("wrote {}", tpath.display());
    Ok(())
}

/// The work-plane statistics as printed: min, mean, max, uniformity, and a map of the
/// grid (north at the top).
pub fn workplane_report(pts: &[sensor::Sensor], lux: &[f64]) -> String {
    let n = lux.len().max(1) as f64;
    let mean = lux.iter().sum::<f64>() / n;
    let min = lux.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = lux.iter().cloned().fold(0.0, f64::max);
    let mut s = format!(
        "work plane (0.75 m, {} points): illuminance min {min:.0} lx, mean {mean:.0} lx, max {max:.0} lx, uniformity min/mean {:.2}\n",
        lux.len(),
        min / mean.max(1e-12)
    );
    let mut xs: Vec<f32> = pts.iter().map(|p| p.p.x).collect();
    let mut ys: Vec<f32> = pts.iter().map(|p| p.p.y).collect();
    xs.sort_by(f32::total_cmp);
    xs.dedup();
    ys.sort_by(f32::total_cmp);
    ys.dedup();
    s.push_str("  y \\ x");
    for x in &xs {
        s.push_str(&format!("{x:>8.2}"));
    }
    s.push('\n');
    for y in ys.iter().rev() {
        s.push_str(&format!("{y:>7.2}"));
        for x in &xs {
            match pts.iter().position(|p| p.p.x == *x && p.p.y == *y) {
                Some(i) => s.push_str(&format!("{:>8.0}", lux[i])),
                None => s.push_str("       -"),
            }
        }
        s.push('\n');
    }
    s
}
