//! `candela stitch`: the strips of `candela render --tile I/N` put back into the whole
//! picture (candela_render::tiles::stitch checks that they belong together).

use std::path::PathBuf;

use anyhow::{Context, Result};
use candela_image::io::{self, WriteSpec};
use clap::Args;

/// Options of `candela stitch`.
#[derive(Debug, Args)]
#[command(
    after_help = "Example, four machines (or processes) rendering one picture:\n  \
for i in 1 2 3 4; do candela render room.mgf -vf room.vf -x 1280 -y 960 --spp 256 \\\n      \
--tile $i/4 -o part_$i.hdr & done; wait\n  candela stitch part_*.hdr -o full.hdr\n\n\
Strips of different renders (another command line, seed, view or size), a strip given \
twice and a missing strip are refused."
)]
pub struct StitchArgs {
    /// The strips, in any order.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// The whole picture (format from the extension).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `candela stitch`.
pub fn run(a: StitchArgs) -> Result<()> {
    let spec = WriteSpec::for_path(&a.output, None, None)?;
    let mut parts = Vec::with_capacity(a.parts.len());
    for p in &a.parts {
        let img = io::read(p)?.image;
        parts.push((p.display().to_string(), img));
    }
    let mut img = candela_render::tiles::stitch(&parts)?;
    let names: Vec<String> = parts.into_iter().map(|(n, _)| n).collect();
    img.header.push(format!(
        "candela stitch {} -o {}",
        names.join(" "),
        a.output.display()
    ));
    io::write(&a.output, &img, &spec)
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    Ok(())
}
