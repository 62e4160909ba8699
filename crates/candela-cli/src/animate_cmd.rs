//! `candela animate`: a walk-through from a list of views (seed App. A, "Animation";
//! course notes "What about animation?"): key frames are rendered with their depth, the
//! frames between two keys are interpolated from them by reprojection (as pinterp does),
//! and only the pixels neither key shows are rendered.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use candela_image::io::{self, WriteSpec};
use candela_image::reproject::{reproject, Coincide, Fill, Options as ReprojectOptions, Source};
use candela_image::view::View;
use candela_image::{Channels, Colorimetry, Image};
use candela_render::render::render_pixels;
use candela_render::{RenderOptions, Settings};
use candela_tonemap::display::Display;
use candela_tonemap::histogram_adjust::{histogram_adjust, Options as TonemapOptions};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use crate::render_cmds::{load_scene, SceneArgs};

/// Options of `candela animate`.
#[derive(Debug, Args)]
#[command(after_help = "\
VIEWS is a text file with one view per line, each Radiance view options (-vtv -vp X Y Z -vd DX \
DY DZ -vu 0 0 1 -vh 60 -vv 45; a leading program name such as rview is ignored), every line \
applied over the line before it. Every --key-every'th frame and the last are rendered in full \
with their depth; each frame between two keys is reprojected from both (threshold -t, averaged) \
and the pixels neither reaches are rendered. The output names take a printf-style %d (%04d: \
frame0000.hdr, ...). --png also writes 8-bit frames, all tone-mapped with the one brightness \
mapping histogram adjustment finds for the first frame, so the sequence does not flicker.

Example:
  candela animate office.mgf walk.txt -o frames/f%04d.hdr --key-every 4 --spp 256 --png")]
pub struct AnimateArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// The views, one per line.
    views: PathBuf,
    /// Output pattern with %d or %0Nd for the frame number.
    #[arg(short = 'o', long)]
    output: String,
    /// Render every N'th frame (and the last) in full; interpolate the others.
    #[arg(long, default_value_t = 4)]
    key_every: usize,
    /// Most horizontal pixels.
    #[arg(short = 'x', default_value_t = 512)]
    x: u32,
    /// Most vertical pixels.
    #[arg(short = 'y', default_value_t = 512)]
    y: u32,
    /// Samples per pixel of key frames and of rendered holes.
    #[arg(long, default_value_t = 64)]
    spp: u32,
    /// Points whose distances differ by less than this fraction coincide.
    #[arg(short = 't', default_value_t = 0.02)]
    threshold: f64,
    /// Also write tone-mapped PNG frames beside the HDR ones.
    #[arg(long)]
    png: bool,
}

/// The frame file name for pattern `p` (`%d` or `%0Nd`).
fn frame_name(p: &str, k: usize) -> Result<String> {
    let start = p
        .find('%')
        .with_context(|| format!("-o {p:?}: needs %d or %04d for the frame number"))?;
    let rest = &p[start + 1..];
    let end = rest
        .find('d')
        .with_context(|| format!("-o {p:?}: needs %d or %04d for the frame number"))?;
    let spec = &rest[..end];
    let width: usize = if spec.is_empty() {
        0
    } else {
        spec.trim_start_matches('0')
            .parse()
            .with_context(|| format!("-o {p:?}: %{spec}d is not a width"))?
    };
    Ok(format!("{}{:0width$}{}", &p[..start], k, &rest[end + 1..]))
}

/// One view per line, each applied over the one before.
fn read_views(path: &Path) -> Result<Vec<View>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut views = Vec::new();
    let mut current = View::default();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        let words = if words[0].starts_with('-') {
            &words[..]
        } else {
            &words[1..]
        };
        current
            .apply_options(words)
            .with_context(|| format!("{}:{}: not view options", path.display(), n + 1))?;
        current
            .projection()
            .with_context(|| format!("{}:{}", path.display(), n + 1))?;
        views.push(current);
    }
    if views.is_empty() {
        bail!("{}: no views", path.display());
    }
    Ok(views)
}

struct Key {
    image: Image,
    depth: Vec<f32>,
    view: View,
}

/// Run `candela animate`.
pub fn run(a: AnimateArgs) -> Result<()> {
    if a.key_every == 0 {
        bail!("--key-every must be at least 1");
    }
    if a.spp == 0 {
        bail!("--spp must be at least 1");
    }
    frame_name(&a.output, 0)?;
    let views = read_views(&a.views)?;
    let scene = load_scene(&a.scene, None, Vec::new())?;
    let first = views[0].projection()?;
    let (w, h) = candela_render::render::fit_resolution(first.v_size / first.h_size, a.x, a.y);
    let n = views.len();
    let is_key = |k: usize| k.is_multiple_of(a.key_every) || k + 1 == n;
    let keys: Vec<usize> = (0..n).filter(|&k| is_key(k)).collect();
    let bar = ProgressBar::new(n as u64);
    bar.set_style(ProgressStyle::with_template(
        "animate {bar:30} {pos}/{len} frames, {elapsed} (eta {eta}) {msg}",
    )?);
    let t0 = Instant::now();
    let opts_for = |view: View| RenderOptions {
        width: w,
        height: h,
        view,
        spp: a.spp,
        noise: None,
        seed: a.scene.seed,
        first_sample: 0,
        settings: Settings {
            max_bounces: a.scene.bounces,
            ..Settings::default()
        },
        denoise: false,
        irradiance: false,
        time_limit: None,
        max_memory: None,
    };
    let stop = std::sync::atomic::AtomicBool::new(false);
    let mut rendered_keys: Vec<(usize, Key)> = Vec::new();
    let mut written = 0usize;
    let mut tone = None;
    let mut interpolated_pixels = 0u64;
    let mut hole_pixels = 0u64;
    for (ki, &k) in keys.iter().enumerate() {
        bar.set_message(format!("key frame {k}"));
        let opts = opts_for(views[k]);
        let r = render_pixels(&scene, &opts, None, &stop, &|_| {})?;
        let depth = candela_render::depth::depth_buffer(&scene, &opts.view.projection()?, w, h);
        let key = Key {
            image: r.image,
            depth,
            view: views[k],
        };
        // The frames between the previous key and this one.
        if let Some((pk, prev)) = rendered_keys.last() {
            for (f, frame_view) in views.iter().enumerate().take(k).skip(pk + 1) {
                bar.set_message(format!("frame {f} from keys {pk} and {k}"));
                let target = frame_view.projection()?;
                let sources = [
                    Source {
                        image: &prev.image,
                        depth: &prev.depth,
                        view: prev.view.projection()?,
                    },
                    Source {
                        image: &key.image,
                        depth: &key.depth,
                        view: key.view.projection()?,
                    },
                ];
                let ro = ReprojectOptions {
                    threshold: a.threshold,
                    coincide: Coincide::Average,
                    fill: Fill::None,
                };
                let out = reproject(&sources, &target, w, h, &ro)?;
                let mut img = out.image;
                if out.holes > 0 {
                    let holes = render_pixels(
                        &scene,
                        &opts_for(*frame_view),
                        Some(&out.hole_mask),
                        &stop,
                        &|_| {},
                    )?;
                    for (i, &hole) in out.hole_mask.iter().enumerate() {
                        if hole {
                            img.data_mut()[3 * i..3 * i + 3]
                                .copy_from_slice(&holes.image.data()[3 * i..3 * i + 3]);
                        }
                    }
                }
                interpolated_pixels += (w * h) as u64 - out.holes as u64;
                hole_pixels += out.holes as u64;
                write_frame(&a, f, img, &mut tone, "interpolated")?;
                written += 1;
                bar.inc(1);
            }
        }
        write_frame(&a, k, key.image.clone(), &mut tone, "key")?;
        written += 1;
        bar.inc(1);
        rendered_keys.push((k, key));
        if ki > 0 {
            // Only the last key is needed from here on.
            rendered_keys.drain(..rendered_keys.len() - 1);
        }
    }
    bar.finish_and_clear();
    eprintln!(
        "wrote {written} frames ({} rendered key frames, {} interpolated) in {:.1} s; of the interpolated frames' pixels {:.2} % were rendered as holes",
        keys.len(),
        n - keys.len(),
        t0.elapsed().as_secs_f64(),
        if interpolated_pixels + hole_pixels > 0 {
            100.0 * hole_pixels as f64 / (interpolated_pixels + hole_pixels) as f64
        } else {
            0.0
        }
    );
    Ok(())
}

/// The brightness mapping of the first frame, applied to every frame.
struct ToneCurve {
    map: candela_tonemap::histogram::BrightnessMap,
    ld_max: f64,
}

fn write_frame(
    a: &AnimateArgs,
    k: usize,
    mut img: Image,
    tone: &mut Option<ToneCurve>,
    kind: &str,
) -> Result<()> {
    img.header.push(format!(
        "candela animate frame {k} ({kind}) from {}",
        a.views.display()
    ));
    let path = PathBuf::from(frame_name(&a.output, k)?);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    io::write(&path, &img, &WriteSpec::for_path(&path, None, None)?)
        .with_context(|| format!("cannot write {}", path.display()))?;
    if !a.png {
        return Ok(());
    }
    if tone.is_none() {
        let display = Display::default();
        let (_, report) = histogram_adjust(&img, &TonemapOptions::default(), &display)?;
        *tone = report.map.map(|map| ToneCurve {
            map,
            ld_max: display.range.ld_max,
        });
    }
    let k_cd = img.cd_per_unit();
    let (w, h) = (img.width(), img.height());
    let mut out = Image::new(w, h, Channels::Rgb)?;
    out.colorimetry = Colorimetry::srgb();
    let lum = img.luminance_values()?;
    for (i, px) in out.data_mut().chunks_exact_mut(3).enumerate() {
        let lw = lum[i] * k_cd;
        let scale = match tone {
            Some(t) if lw > 0.0 => t.map.display_luminance(lw) / t.ld_max / lw * k_cd,
            _ => 0.0,
        };
        for (c, v) in px.iter_mut().enumerate() {
            *v = (img.data()[3 * i + c] as f64 * scale).clamp(0.0, 1.0) as f32;
        }
    }
    let png = path.with_extension("png");
    io::write(&png, &out, &WriteSpec::for_path(&png, None, None)?)
        .with_context(|| format!("cannot write {}", png.display()))
}
