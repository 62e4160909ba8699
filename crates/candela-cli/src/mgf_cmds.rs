//! `candela mgf`: MGF 1.1 scene files (seed App. B). `filter` works as the seed's `mgfilt`
//! does, `stats` summarises a scene.

use anyhow::{Context, Result};
use candela_scene::mgf::lexer::fmt_g12;
use candela_scene::mgf::{entity::ALL, parse_keep, Entity, Parser, Stats, Writer};
use clap::{Args, Subcommand};
use std::io::Write;
use std::path::PathBuf;

/// Subcommands of `candela mgf`.
#[derive(Debug, Subcommand)]
pub enum MgfCommand {
    /// Print entity counts, faces after reduction, bounding box, materials and emitted flux.
    Stats(StatsArgs),
    /// Write MGF with only the given entities (a version such as `1` or `2`, or a list such
    /// as `f,v,p,xf`), reducing the others, like mgfilt.
    Filter(FilterArgs),
}

/// Flags shared by the MGF subcommands.
#[derive(Debug, Args)]
pub struct ParseFlags {
    /// Subdivisions per quarter circle when curved surfaces are reduced to faces.
    #[arg(long, default_value_t = candela_scene::mgf::DEFAULT_NQCDIVS)]
    pub nqcdivs: usize,
    /// Stop at the first unknown entity instead of counting and ignoring them.
    #[arg(long)]
    pub strict: bool,
}

/// `candela mgf stats`.
#[derive(Debug, Args)]
pub struct StatsArgs {
    /// MGF files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub flags: ParseFlags,
}

/// `candela mgf filter`.
#[derive(Debug, Args)]
pub struct FilterArgs {
    /// A version (`1`, `1.1`, `2`) or a comma list of entities to keep.
    pub keep: String,
    /// MGF files; standard input when none is given (read whole: `xf -a` arrays re-read
    /// their body, which needs a seekable input).
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub flags: ParseFlags,
}

/// Runs a `candela mgf` subcommand.
pub fn run(cmd: MgfCommand) -> Result<()> {
    match cmd {
        MgfCommand::Stats(a) => stats(a),
        MgfCommand::Filter(a) => filter(a),
    }
}

fn setup<H: candela_scene::mgf::Handler>(p: &mut Parser<H>, f: &ParseFlags) -> Result<()> {
    anyhow::ensure!(
        f.nqcdivs >= 1 && f.nqcdivs <= 1000,
        "--nqcdivs must be 1..1000"
    );
    p.nqcdivs = f.nqcdivs;
    p.strict = f.strict;
    Ok(())
}

fn stats(a: StatsArgs) -> Result<()> {
    let mut p = Parser::new(Stats {
        check_materials: true,
        ..Stats::default()
    });
    setup(&mut p, &a.flags)?;
    for f in &a.files {
        p.load(f).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let s = &p.handler;
    let mut out = String::new();
    out.push_str("entities (array bodies once per instance):\n");
    for e in ALL {
        let n = p.counts[e.index()];
        if n > 0 && e != Entity::Comment {
            out.push_str(&format!("  {:<6} {n}\n", e.name()));
        }
    }
    if p.nunknown > 0 {
        out.push_str(&format!("  unknown {}\n", p.nunknown));
    }
    out.push_str(&format!(
        "faces after reduction: {} ({} face vertices, nqcdivs {})\n",
        s.faces, s.face_vertices, p.nqcdivs
    ));
    match s.bbox {
        Some((lo, hi)) => {
            let g = |v: &[f64; 3]| v.map(fmt_g12).join(" ");
            out.push_str(&format!("bounding box: [{}] .. [{}]\n", g(&lo), g(&hi)))
        }
        None => out.push_str("bounding box: empty\n"),
    }
    out.push_str(&format!("total area: {:.6} m^2\n", s.total_area()));
    out.push_str("materials (faces, area m^2, ed lm/m^2, flux lm):\n");
    for (name, m) in &s.materials {
        out.push_str(&format!(
            "  {name} {} {:.6} {} {:.6}\n",
            m.faces, m.area, m.ed, m.flux
        ));
    }
    out.push_str(&format!("total emitted flux: {:.6} lm\n", s.total_flux()));
    std::io::stdout().write_all(out.as_bytes())?;
    Ok(())
}

fn filter(a: FilterArgs) -> Result<()> {
    let keep = parse_keep(&a.keep).map_err(anyhow::Error::msg)?;
    let stdout = std::io::stdout();
    let w = Writer::new(std::io::BufWriter::new(stdout.lock()), keep);
    let mut p = Parser::new(w);
    setup(&mut p, &a.flags)?;
    if a.files.is_empty() {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin(), &mut text)
            .context("reading MGF from standard input")?;
        p.load_str("<stdin>", &text)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    for f in &a.files {
        let before = p.nunknown;
        p.load(f).map_err(|e| anyhow::anyhow!("{e}"))?;
        if p.nunknown > before {
            let n = p.nunknown - before;
            p.handler
                .comment(&format!("{}: {n} unknown entities", f.display()))
                .context("writing MGF to standard output")?;
        }
    }
    p.handler
        .finish()
        .context("writing MGF to standard output")?;
    Ok(())
}
