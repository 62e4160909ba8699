//! Writing MGF (the `mgfilt` handler): entities the caller keeps are written back; the parser
//! reduces the others. When `xf` itself is not kept, transforms are applied to the geometry
//! and vertices are written, transformed, just before the geometry that uses them.

use super::context::State;
use super::entity::{Entity, ALL, COUNT};
use super::error::{ErrorKind, MgfError};
use super::lexer::fmt_g12;
use super::parser::Handler;
use std::collections::HashMap;
use std::io::Write;

/// Which entities to keep, from `mgfilt`'s first argument: a version (`1`, `1.1`, `2`) or a
/// comma list of entity keywords.
pub fn parse_keep(spec: &str) -> Result<[bool; COUNT], String> {
    let mut keep = [false; COUNT];
    if let Ok(v) = spec.parse::<f64>() {
        if !(1.0..3.0).contains(&v) {
            return Err(format!("unsupported MGF version {spec} (1.x or 2.0)"));
        }
        for e in ALL {
            keep[e.index()] = v >= 2.0 || e != Entity::FaceHoles;
        }
        return Ok(keep);
    }
    for name in spec.split(',').filter(|s| !s.is_empty()) {
        let e = Entity::from_name(name).ok_or_else(|| format!("unknown MGF entity '{name}'"))?;
        keep[e.index()] = true;
    }
    Ok(keep)
}

/// MGF output handler.
pub struct Writer<W: Write> {
    out: W,
    keep: [bool; COUNT],
    apply_xf: bool,
    written: HashMap<String, (u64, u64)>,
    buf: Vec<u8>,
    /// Faces written.
    pub faces: u64,
}

fn io_err(e: std::io::Error) -> MgfError {
    MgfError::with_text(ErrorKind::Io, format!("writing output: {e}"))
}

impl<W: Write> Writer<W> {
    /// Writes the kept entities to `out`.
    pub fn new(out: W, keep: [bool; COUNT]) -> Writer<W> {
        Writer {
            out,
            keep,
            apply_xf: !keep[Entity::Xf.index()],
            written: HashMap::new(),
            buf: Vec::new(),
            faces: 0,
        }
    }

    /// Writes a comment line.
    pub fn comment(&mut self, text: &str) -> std::io::Result<()> {
        writeln!(self.out, "# {text}")
    }

    /// The output, flushed.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }

    fn vertex(&mut self, st: &State, name: &str) -> Result<(), MgfError> {
        let v = st.vertex(name).ok_or(ErrorKind::Undefined)?;
        let key = (v.clock, st.xid());
        if self.written.get(name) == Some(&key) {
            return Ok(());
        }
        let x = st.transform();
        let p = x.point(v.p);
        writeln!(self.out, "v {name} =").map_err(io_err)?;
        writeln!(
            self.out,
            "\tp {} {} {}",
            fmt_g12(p[0]),
            fmt_g12(p[1]),
            fmt_g12(p[2])
        )
        .map_err(io_err)?;
        if v.has_normal() && self.keep[Entity::Normal.index()] {
            let n = x.normal(v.n);
            writeln!(
                self.out,
                "\tn {} {} {}",
                fmt_g12(n[0]),
                fmt_g12(n[1]),
                fmt_g12(n[2])
            )
            .map_err(io_err)?;
        }
        self.written.insert(name.to_string(), key);
        Ok(())
    }

    fn line(&mut self, args: &[&str]) -> Result<(), MgfError> {
        // the words joined in a reused buffer, then one write
        let buf = &mut self.buf;
        buf.clear();
        for (i, a) in args.iter().enumerate() {
            if i > 0 {
                buf.push(b' ');
            }
            buf.extend_from_slice(a.as_bytes());
        }
        buf.push(b'\n');
        self.out.write_all(buf).map_err(io_err)
    }

    fn geometry(&mut self, st: &State, e: Entity, args: &[&str]) -> Result<(), MgfError> {
        let x = st.transform();
        let rev = x.reverses();
        let mut out: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        let is_vertex = |i: usize| -> bool {
            match e {
                Entity::Face | Entity::FaceHoles => args[i] != "-",
                Entity::Sph | Entity::Ring | Entity::Torus => i == 1,
                Entity::Cyl => i == 1 || i == 3,
                Entity::Cone => i == 1 || i == 3,
                Entity::Prism => i < args.len() - 1,
                _ => false,
            }
        };
        for i in 1..args.len() {
            if is_vertex(i) {
                self.vertex(st, args[i])?;
            } else if e != Entity::Ies {
                if let Ok(v) = args[i].parse::<f64>() {
                    out[i] = fmt_g12(x.length(v));
                }
            }
        }
        if rev {
            match e {
                Entity::Face | Entity::FaceHoles => {
                    // reverse each contour in place
                    let mut start = 1;
                    for i in 1..=out.len() {
                        if i == out.len() || out[i] == "-" {
                            out[start..i].reverse();
                            start = i + 1;
                        }
                    }
                }
                Entity::Prism => {
                    let n = out.len() - 1;
                    out[1..n].reverse();
                }
                _ => {}
            }
        }
        let refs: Vec<&str> = out.iter().map(String::as_str).collect();
        self.line(&refs)
    }
}

impl<W: Write> Handler for Writer<W> {
    fn supports(&self, e: Entity) -> bool {
        // includes are always expanded, as mgfilt does: the output stands on its own
        // (when transforms are applied, vertices are written from their contexts instead)
        let vertex = matches!(e, Entity::Vertex | Entity::Point | Entity::Normal);
        e != Entity::Include && self.keep[e.index()] && !(vertex && self.apply_xf)
    }

    fn entity(&mut self, st: &State, e: Entity, args: &[&str]) -> Result<(), MgfError> {
        if matches!(e, Entity::Face | Entity::FaceHoles) {
            self.faces += 1;
        }
        if self.apply_xf {
            if matches!(e, Entity::Vertex | Entity::Point | Entity::Normal) {
                return Ok(());
            }
            if e.is_geometry() && e != Entity::Ies {
                return self.geometry(st, e, args);
            }
        }
        self.line(args)
    }
}

/// An `f` entity naming `vertices`, continued with `\\` past about 72 columns (the
/// line length MGF readers accept comfortably).
pub fn face_line(vertices: &[String]) -> String {
    let mut line = String::from("f");
    let mut width = 1;
    for n in vertices {
        if width > 72 {
            line.push_str(" \\\n ");
            width = 1;
        }
        line.push(' ');
        line.push_str(n);
        width += n.len() + 1;
    }
    line
}
