//! `candela interp`: a new view from pictures with depth files, as Radiance's `pinterp`
//! (`candela_image::reproject`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use candela_image::io::{self, WriteSpec};
use candela_image::reproject::{reproject, Coincide, Fill, Options, Source};
use candela_image::view::View;
use candela_image::Image;
use clap::Args;

use crate::render_cmds::parse_view;

/// Options of `candela interp`.
#[derive(Debug, Args)]
#[command(
    after_help = "The new view starts from the first picture's view and takes the Radiance \
view options given (-vf FILE, -vp, -vd, -vu, -vh, -vv, -vs, -vl; perspective or parallel). Each \
picture needs its VIEW line (rpict and `candela render` write it) and its depth file (`rpict -z`, \
`candela render -z`). For example, a frame half-way between two rendered ones:\n\n  \
candela render room.mgf -vf a.vf -o a.hdr -z a.zbf\n  \
candela render room.mgf -vf b.vf -o b.hdr -z b.zbf\n  \
candela interp -vf mid.vf -o mid.hdr a.hdr a.zbf b.hdr b.zbf"
)]
pub struct InterpArgs {
    /// Pictures and their depth files, in pairs: PIC1 DEPTH1 [PIC2 DEPTH2 ...].
    #[arg(required = true, num_args = 2..)]
    pub inputs: Vec<PathBuf>,
    /// Output picture.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Most horizontal pixels (one of -x/-y shrinks to keep square pixels, as rpict).
    #[arg(short = 'x', default_value_t = 512)]
    pub x: u32,
    /// Most vertical pixels.
    #[arg(short = 'y', default_value_t = 512)]
    pub y: u32,
    /// Points whose distances differ by less than this fraction coincide (pinterp -t).
    #[arg(short = 't', default_value_t = 0.02)]
    pub threshold: f64,
    /// Keep the first of coincident points instead of averaging them (pinterp -q).
    #[arg(short = 'q')]
    pub quick: bool,
    /// Holes (pixels no input reaches): `background` fills them from the farther of the
    /// nearest pixels on their row, `none` leaves them black (pinterp -fb / -f0),
    /// `render` renders them with candela from --scene (pinterp -fr).
    #[arg(long, default_value = "background")]
    pub fill: String,
    /// The MGF scene to render holes from with `--fill render` (its own luminaires light
    /// it; sky and environment options are not taken here).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Samples per hole pixel with `--fill render`.
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// Most scattering events per path with `--fill render`.
    #[arg(long, default_value_t = 8)]
    pub bounces: u32,
    /// Rendering space with `--fill render` (auto, sharp, srgb, radiance, xyz).
    #[arg(long, default_value = "auto")]
    pub space: String,
    /// Depth file of the new view (pinterp -z), as `render -z` writes them.
    #[arg(short = 'z', value_name = "FILE.zbf")]
    pub depth: Option<PathBuf>,
    /// Motion blur (pinterp -B): average this many views spread evenly over the camera's
    /// path from the new view to --blur-to's (the shutter's opening and closing), each
    /// interpolated from the pictures.
    #[arg(short = 'B', value_name = "N", requires = "blur_to")]
    pub blur: Option<u32>,
    /// The view at the end of the shutter time for -B: a view file, or a picture with a
    /// VIEW line.
    #[arg(long, value_name = "VIEWFILE")]
    pub blur_to: Option<PathBuf>,
    #[arg(long = "view-words", hide = true, default_value = "")]
    pub view_words: String,
}

fn read_source(pic: &Path, zbf: &Path) -> Result<(Image, Vec<f32>, View)> {
    let img = io::read(pic)?.image;
    let view_line = img.view.clone().with_context(|| {
        format!(
            "{}: no VIEW line: interp needs each picture's view",
            pic.display()
        )
    })?;
    let view = View::from_words(&view_line, None)
        .with_context(|| format!("{}: its VIEW line", pic.display()))?;
    let bytes = std::fs::read(zbf).with_context(|| format!("reading {}", zbf.display()))?;
    let depth = candela_render::depth::parse_depth(&bytes, img.width(), img.height())
        .with_context(|| {
            format!(
                "{}: {} bytes, but {} is {} x {} pixels ({} bytes of 32-bit floats)",
                zbf.display(),
                bytes.len(),
                pic.display(),
                img.width(),
                img.height(),
                4 * img.width() as u64 * img.height() as u64
            )
        })?;
    Ok((img, depth, view))
}

/// Runs `candela interp`.
pub fn run(a: InterpArgs) -> Result<()> {
    if !a.inputs.len().is_multiple_of(2) {
        bail!(
            "inputs come in pairs, a picture and its depth file: got {} paths",
            a.inputs.len()
        );
    }
    if !(a.threshold.is_finite() && a.threshold >= 0.0) {
        bail!(
            "-t {}: the threshold is a fraction of the distance, 0 or more",
            a.threshold
        );
    }
    let render_holes = a.fill == "render";
    let fill = match a.fill.as_str() {
        "background" => Fill::Background,
        "none" | "render" => Fill::None,
        other => bail!("--fill {other:?}: expected background, none or render"),
    };
    if render_holes && a.scene.is_none() {
        bail!("--fill render needs --scene SCENE.mgf to render the holes from");
    }
    let spec = WriteSpec::for_path(&a.output, None, None)?;
    let mut loaded = Vec::new();
    for pair in a.inputs.chunks_exact(2) {
        loaded.push(read_source(&pair[0], &pair[1])?);
    }
    let base = loaded[0].2;
    let view = parse_view(&a.view_words, Some(base))?;
    let target = view.projection()?;
    let (w, h) = candela_render::render::fit_resolution(target.v_size / target.h_size, a.x, a.y);
    let sources: Vec<Source> = loaded
        .iter()
        .map(|(img, depth, v)| {
            Ok(Source {
                image: img,
                depth,
                view: v.projection()?,
            })
        })
        .collect::<Result<_>>()?;
    let opts = Options {
        threshold: a.threshold,
        coincide: if a.quick {
            Coincide::First
        } else {
            Coincide::Average
        },
        fill,
    };
    if let Some(n) = a.blur {
        let end_file = a.blur_to.as_ref().expect("clap requires --blur-to with -B");
        return run_blur(&a, &sources, &opts, view, end_file, n, (w, h), &spec);
    }
    let out = reproject(&sources, &target, w, h, &opts)?;
    let mut img = out.image;
    if render_holes {
        let scene_path = a.scene.as_ref().expect("checked above");
        render_holes_into(&mut img, &out.hole_mask, scene_path, view, (w, h), &a)?;
    }
    img.header.push(format!(
        "candela interp -t {} {} --fill {} ({} pictures)",
        a.threshold,
        if a.quick { "-q" } else { "-a" },
        a.fill,
        loaded.len()
    ));
    io::write(&a.output, &img, &spec)?;
    if let Some(path) = &a.depth {
        io::write_bytes(path, &candela_render::depth::depth_bytes(&out.depth))?;
    }
    eprintln!(
        "wrote {}: {w} x {h} from {} picture(s), {} of {} pixels ({:.2} %) reached by none{}",
        a.output.display(),
        loaded.len(),
        out.holes,
        w as u64 * h as u64,
        100.0 * out.holes as f64 / (w as f64 * h as f64),
        if render_holes {
            ", rendered"
        } else if fill == Fill::Background {
            ", filled from the background"
        } else {
            ", left black"
        }
    );
    Ok(())
}

/// A view `t` of the way from `a` to `b` (every parameter linearly).
fn view_between(a: &View, b: &View, t: f64) -> View {
    let lerp = |x: f64, y: f64| x + (y - x) * t;
    let lerp3 = |x: [f64; 3], y: [f64; 3]| [lerp(x[0], y[0]), lerp(x[1], y[1]), lerp(x[2], y[2])];
    View {
        kind: a.kind,
        point: lerp3(a.point, b.point),
        direction: lerp3(a.direction, b.direction),
        up: lerp3(a.up, b.up),
        horiz: lerp(a.horiz, b.horiz),
        vert: lerp(a.vert, b.vert),
        shift: lerp(a.shift, b.shift),
        lift: lerp(a.lift, b.lift),
        fore: lerp(a.fore, b.fore),
        aft: lerp(a.aft, b.aft),
    }
}

/// `interp -B`: the average of `n` interpolated views along the camera's path.
#[allow(clippy::too_many_arguments)]
fn run_blur(
    a: &InterpArgs,
    sources: &[Source],
    opts: &Options,
    start: View,
    end_file: &Path,
    n: u32,
    (w, h): (u32, u32),
    spec: &WriteSpec,
) -> Result<()> {
    if n == 0 || n > 10_000 {
        bail!("-B {n}: expected 1 to 10000 views");
    }
    if a.depth.is_some() {
        bail!("-z and -B cannot go together: a blurred picture has no single depth per pixel");
    }
    let bytes = candela_image::view::read_view_file(end_file)?;
    let mut end = start;
    let applied = end
        .apply_view_file(&bytes)
        .with_context(|| format!("--blur-to {}", end_file.display()))?;
    if applied == 0 {
        bail!("--blur-to {}: no view options in it", end_file.display());
    }
    if end.kind != start.kind {
        bail!(
            "--blur-to {}: a -vt{} view, the new view is -vt{}",
            end_file.display(),
            end.kind.letter(),
            start.kind.letter()
        );
    }
    let mut sum = vec![0f64; (w * h * 3) as usize];
    let mut holes = 0u64;
    let mut last = None;
    for k in 0..n {
        let t = (k as f64 + 0.5) / n as f64;
        let v = view_between(&start, &end, t);
        let out = reproject(sources, &v.projection()?, w, h, opts)?;
        holes += out.holes as u64;
        for (s, &p) in sum.iter_mut().zip(out.image.data()) {
            *s += p as f64;
        }
        last = Some(out.image);
    }
    let mut img = last.expect("n >= 1");
    for (d, s) in img.data_mut().iter_mut().zip(&sum) {
        *d = (*s / n as f64) as f32;
    }
    img.view = Some(start.to_view_string());
    img.header.push(format!(
        "candela interp -B {n} --blur-to {} -t {} {} --fill {} ({} pictures)",
        end_file.display(),
        a.threshold,
        if a.quick { "-q" } else { "-a" },
        a.fill,
        sources.len()
    ));
    io::write(&a.output, &img, spec)?;
    eprintln!(
        "wrote {}: {w} x {h}, the mean of {n} views along the camera's path; {:.2} % of the pixels reached by no picture on average",
        a.output.display(),
        100.0 * holes as f64 / (n as f64 * w as f64 * h as f64)
    );
    Ok(())
}

/// `--fill render`: the hole pixels rendered from the scene (pinterp -fr), in the
/// pictures' colours and exposure.
fn render_holes_into(
    img: &mut Image,
    holes: &[bool],
    scene_path: &Path,
    view: View,
    (w, h): (u32, u32),
    a: &InterpArgs,
) -> Result<()> {
    if !holes.iter().any(|&h| h) {
        return Ok(());
    }
    if a.spp == 0 {
        bail!("--spp must be at least 1");
    }
    let colour = candela_render::ColourChoice {
        space: a.space.clone(),
        ..candela_render::ColourChoice::default()
    };
    let mut scene =
        candela_render::load_file(scene_path, &colour, &candela_render::LoadOptions::default())
            .with_context(|| format!("cannot load {}", scene_path.display()))?;
    scene.finish();
    let opts = candela_render::RenderOptions {
        width: w,
        height: h,
        view,
        spp: a.spp,
        noise: None,
        seed: 0,
        first_sample: 0,
        settings: candela_render::Settings {
            max_bounces: a.bounces,
            ..candela_render::Settings::default()
        },
        denoise: false,
        irradiance: false,
        time_limit: None,
        max_memory: None,
    };
    let stop = std::sync::atomic::AtomicBool::new(false);
    let r = candela_render::render::render_pixels(&scene, &opts, Some(holes), &stop, &|_| {})?;
    let mut rendered = r.image;
    rendered.convert_colorimetry(img.colorimetry)?;
    let k = img.exposure as f32;
    for (i, &hole) in holes.iter().enumerate() {
        if hole {
            for c in 0..3 {
                img.data_mut()[3 * i + c] = rendered.data()[3 * i + c] * k;
            }
        }
    }
    Ok(())
}
