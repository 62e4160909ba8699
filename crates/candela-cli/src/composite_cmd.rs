//! `candela composite`: synthetic objects placed into a real photograph by differential
//! rendering (Debevec 1998, "Rendering synthetic objects into real scenes"; seed course
//! notes VI, mixed reality).
//!
//! The local scene models the real surfaces near the objects; the light probe lights it
//! and the objects. The local scene is rendered with the objects and without them, with
//! the same sample sequence so that their difference keeps little noise; the difference
//! (the objects' shadows, reflections and interreflections on the real surfaces) is added
//! to the photograph, and where the camera sees an object first (its depth is nearer than
//! the local scene's) the object's own rendering replaces the photograph.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use candela_image::io::{self, WriteSpec};
use candela_image::view::View;
use candela_image::{Channels, Colorimetry, Image};
use candela_render::integrator::Settings;
use candela_render::{ColourChoice, LoadOptions, RenderOptions, Scene};
use candela_tonemap::display::{prepare_for_srgb_writer, Display};
use candela_tonemap::histogram_adjust::{histogram_adjust, Options};
use clap::Args;

use crate::render_cmds::{load_environment_map, render_with_progress};

/// Options of `candela composite`.
#[derive(Debug, Args)]
#[command(after_help = "\
Differential rendering (Debevec 1998). The plate is the background photograph, calibrated to \
cd/m^2 (merge --calibrate) and with its camera's view: its VIEW line, or Radiance view options \
on the command line (-vtv -vp ... -vd ... -vu ... -vh ... -vv ...). LOCAL is an MGF model of \
the real surfaces near the objects (with their reflectances), OBJECTS the synthetic objects, \
PROBE the light probe as a latitude-longitude map (candela probe unwrap). Both renders use \
the plate's resolution and the same samples.

Example:
  candela composite --plate table.hdr --local table.mgf --objects teapot.mgf \\
      --env probe.hdr -o composite.hdr --preview composite.png")]
pub struct CompositeArgs {
    /// The background photograph (HDR, cd/m^2).
    #[arg(long)]
    plate: PathBuf,
    /// MGF model of the real surfaces near the objects.
    #[arg(long)]
    local: PathBuf,
    /// MGF file of the synthetic objects.
    #[arg(long)]
    objects: PathBuf,
    /// The light probe: a latitude-longitude HDR map (x east, y north, z up).
    #[arg(long)]
    env: PathBuf,
    /// Turn the probe about +z, degrees counter-clockwise seen from above.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    env_rotate: f64,
    /// Multiply the probe's radiance.
    #[arg(long, default_value_t = 1.0)]
    env_scale: f64,
    /// The composite (HDR).
    #[arg(short = 'o', long)]
    output: PathBuf,
    /// Also write a tone-mapped preview (PNG, JPEG).
    #[arg(long)]
    preview: Option<PathBuf>,
    /// Samples per pixel of each render.
    #[arg(long, default_value_t = 256)]
    spp: u32,
    /// Most scattering events per path.
    #[arg(long, default_value_t = 8)]
    bounces: u32,
    /// Seed of the sample sequence (the same for both renders).
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// Rendering space (auto, sharp, srgb, radiance, xyz).
    #[arg(long, default_value = "auto")]
    space: String,
    /// Radiance view options gathered from the command line.
    #[arg(long = "view-words", hide = true, default_value = "")]
    pub view_words: String,
}

fn load(text: &str, name: &str, space: &str) -> Result<Scene> {
    let colour = ColourChoice {
        space: space.to_string(),
        illuminant: None,
        daylight: true,
        bands: None,
    };
    // Built (`finish`) once the probe is in.
    candela_render::load_str(name, text, &colour, &LoadOptions::default())
        .with_context(|| format!("cannot load {name}"))
}

fn include_line(path: &Path) -> Result<String> {
    let abs =
        std::fs::canonicalize(path).with_context(|| format!("cannot open {}", path.display()))?;
    let s = abs
        .to_str()
        .with_context(|| format!("{}: not a UTF-8 path", abs.display()))?;
    if s.chars().any(char::is_whitespace) {
        bail!("{}: MGF include paths cannot hold spaces", abs.display());
    }
    Ok(format!("i {s}\n"))
}

/// The plate in the renders' terms: linear sRGB, Radiance units (cd/m² / 179).
fn plate_radiance(plate: &Image, path: &Path) -> Result<Vec<f32>> {
    let mut img = plate.clone();
    if img.channels() == Channels::Y || img.channels() == Channels::Rgba {
        bail!("{}: the plate must be an RGB picture", path.display());
    }
    img.convert_colorimetry(Colorimetry::srgb())
        .with_context(|| format!("{}: cannot convert its colours to sRGB", path.display()))?;
    let k = (img.cd_per_unit() / candela_image::image::RADIANCE_SCALE) as f32;
    Ok(img.data().iter().map(|v| v * k).collect())
}

/// Run `candela composite`.
pub fn run(a: CompositeArgs) -> Result<()> {
    if a.spp == 0 {
        bail!("--spp must be at least 1");
    }
    let plate = io::read(&a.plate)?.image;
    let base = match &plate.view {
        Some(line) => Some(
            View::from_words(line, None)
                .with_context(|| format!("{}: unreadable VIEW line", a.plate.display()))?,
        ),
        None => None,
    };
    if base.is_none() && a.view_words.trim().is_empty() {
        bail!(
            "{}: no VIEW line: give the camera's view on the command line (-vtv -vp X Y Z -vd DX DY DZ -vu 0 0 1 -vh H -vv V)",
            a.plate.display()
        );
    }
    let view = View::from_words(&a.view_words, base)?;
    view.projection()?;
    let (w, h) = (plate.width(), plate.height());
    let background = plate_radiance(&plate, &a.plate)?;

    let local_text = include_line(&a.local)?;
    let with_text = format!("{local_text}{}", include_line(&a.objects)?);
    let mut without = load(&local_text, &a.local.display().to_string(), &a.space)?;
    let mut with = load(&with_text, &a.objects.display().to_string(), &a.space)?;
    for scene in [&mut without, &mut with] {
        let map = load_environment_map(&a.env, scene, a.env_rotate, a.env_scale)?;
        scene.set_environment_map(map, true);
        scene.finish();
    }
    let opts = RenderOptions {
        width: w,
        height: h,
        view,
        spp: a.spp,
        noise: None,
        seed: a.seed,
        first_sample: 0,
        settings: Settings {
            max_bounces: a.bounces,
            ..Settings::default()
        },
        denoise: false,
        irradiance: false,
        time_limit: None,
        max_memory: None,
    };
    eprintln!("rendering the local scene with the objects");
    let r_with = render_with_progress(&with, &opts, false)?.rendered.image;
    eprintln!("rendering the local scene without them");
    let r_without = render_with_progress(&without, &opts, false)?.rendered.image;
    let proj = opts.view.projection()?;
    let z_with = candela_render::depth::depth_buffer(&with, &proj, w, h);
    let z_without = candela_render::depth::depth_buffer(&without, &proj, w, h);
    let mut data = vec![0f32; (w * h * 3) as usize];
    let mut object_pixels = 0usize;
    for k in 0..(w * h) as usize {
        let object = z_with[k] < z_without[k] * (1.0 - 1e-4);
        object_pixels += object as usize;
        for c in 0..3 {
            let i = 3 * k + c;
            data[i] = if object {
                r_with.data()[i]
            } else {
                (background[i] + r_with.data()[i] - r_without.data()[i]).max(0.0)
            };
        }
    }
    let mut out = Image::from_data(w, h, Channels::Rgb, data)?;
    out.colorimetry = Colorimetry::srgb();
    out.view = Some(opts.view.to_view_string());
    out.header.push(format!(
        "candela composite --plate {} --local {} --objects {} --env {} --spp {} --seed {}",
        a.plate.display(),
        a.local.display(),
        a.objects.display(),
        a.env.display(),
        a.spp,
        a.seed
    ));
    io::write(
        &a.output,
        &out,
        &WriteSpec::for_path(&a.output, None, None)?,
    )
    .with_context(|| format!("cannot write {}", a.output.display()))?;
    eprintln!(
        "wrote {}: {w} x {h}, {object_pixels} pixels show the objects, the rest the plate with their effect added",
        a.output.display()
    );
    if let Some(path) = &a.preview {
        let display = Display::default();
        let (mut mapped, _) = histogram_adjust(&out, &Options::human(), &display)?;
        prepare_for_srgb_writer(&mut mapped, display.transfer);
        io::write(path, &mapped, &WriteSpec::for_path(path, None, None)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        eprintln!("wrote {} (histogram adjustment)", path.display());
    }
    Ok(())
}
