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
    /// nearest pixels on their row, `none` leaves them black (pinterp -fb / -f0).
    #[arg(long, default_value = "background")]
    pub fill: String,
    /// Depth file of the new view (pinterp -z), as `render -z` writes them.
    #[arg(short = 'z', value_name = "FILE.zbf")]
    pub depth: Option<PathBuf>,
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
    let fill = match a.fill.as_str() {
        "background" => Fill::Background,
        "none" => Fill::None,
        other => bail!("--fill {other:?}: expected background or none"),
    };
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
    let out = reproject(&sources, &target, w, h, &opts)?;
    let mut img = out.image;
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
        if fill == Fill::Background {
            ", filled from the background"
        } else {
            ", left black"
        }
    );
    Ok(())
}
