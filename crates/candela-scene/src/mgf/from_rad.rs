//! Radiance scene description to MGF (`candela mgf from-rad`), the translation Radiance's
//! `rad2mgf` makes (seed App. B, "Translators"): `polygon`, `sphere`/`bubble`,
//! `cylinder`/`tube`, `cone`/`cup` and `ring` become MGF geometry; `plastic`, `metal`
//! (and their `2` forms), `trans`/`trans2`, `glass`, `dielectric`, `mirror` and the emitters
//! `light`, `glow`, `spotlight` become MGF materials, `illum` an alias or an invisible
//! material; `instance`/`mesh` become `i` includes of an MGF file of the same base name.
//! Other primitives are written as comments. Inline commands (`!cmd`) are refused.

use super::lexer::fmt_exact;
use super::rad_color::rgb_cie;
use super::to_rad::ONE_SIDED_THICKNESS;
use candela_color::photometry::RADIANCE_WHITE_EFFICACY_LM_PER_W;
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use std::fmt::Write;

/// Vertices remembered for reuse before the table starts over (`rad2mgf`'s `NVERTS`).
pub const VERTEX_TABLE: usize = 16000;

/// A Radiance input error with its place.
pub type RadError = super::located::LocatedError;

/// Length unit of the Radiance input (`rad2mgf -d`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RadUnit {
    /// Metres (`-dm`, the default).
    #[default]
    Metre,
    /// Centimetres (`-dc`).
    Centimetre,
    /// Feet (`-df`).
    Foot,
    /// Inches (`-di`).
    Inch,
}

impl RadUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            RadUnit::Metre => 1.0,
            RadUnit::Centimetre => 0.01,
            RadUnit::Foot => 12.0 * 0.0254,
            RadUnit::Inch => 0.0254,
        }
    }
}

/// One word of the input and the line it is on.
#[derive(Debug, Clone, Copy)]
struct Word<'a> {
    text: &'a str,
    line: usize,
}

/// Words of Radiance text, one at a time: `#` comments run to the end of the line and are
/// set aside for the translator to copy, double quotes group a word.
struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    rest: &'a str,
    line: usize,
    comments: Vec<&'a str>,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Tokens<'a> {
        Tokens {
            lines: text.lines().enumerate(),
            rest: "",
            line: 0,
            comments: Vec::new(),
        }
    }

    /// The next word; `Err(line)` for an unterminated quote.
    fn next_word(&mut self) -> Result<Option<Word<'a>>, usize> {
        loop {
            self.rest = self.rest.trim_start();
            if self.rest.is_empty() {
                match self.lines.next() {
                    Some((i, l)) => {
                        self.line = i + 1;
                        self.rest = l;
                        continue;
                    }
                    None => return Ok(None),
                }
            }
            if let Some(c) = self.rest.strip_prefix('#') {
                self.comments.push(c.trim());
                self.rest = "";
                continue;
            }
            if let Some(q) = self.rest.strip_prefix('"') {
                let end = q.find('"').ok_or(self.line)?;
                self.rest = &q[end + 1..];
                return Ok(Some(Word {
                    text: &q[..end],
                    line: self.line,
                }));
            }
            let end = self
                .rest
                .find(|c: char| c.is_whitespace())
                .unwrap_or(self.rest.len());
            let text = &self.rest[..end];
            self.rest = &self.rest[end..];
            return Ok(Some(Word {
                text,
                line: self.line,
            }));
        }
    }
}

/// The translator's state (`rad2mgf`'s material table, current material and object, and
/// vertex table).
pub struct FromRad {
    out: String,
    file: String,
    unit: RadUnit,
    materials: HashSet<String>,
    current_material: String,
    current_object: String,
    vertices: HashMap<String, String>,
    /// Primitives written as comments because MGF has nothing for them, and modifiers
    /// used without an MGF definition.
    pub warnings: Vec<String>,
}

/// A legal MGF name for a Radiance modifier or material identifier: printing ASCII (others
/// become `_`), starting with a letter or `_` (else `M` is put in front).
fn material_name(s: &str) -> String {
    let n: String = s
        .chars()
        .map(|c| if c.is_ascii_graphic() { c } else { '_' })
        .collect();
    if n.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        n
    } else {
        format!("M{n}")
    }
}

fn unspace(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect()
}

struct Prim<'a> {
    modifier: String,
    kind: &'a str,
    id: String,
    sargs: Vec<String>,
    fargs: Vec<f64>,
    line: usize,
}

impl FromRad {
    /// A translator for input in `unit`.
    pub fn new(unit: RadUnit) -> FromRad {
        let mut t = FromRad {
            out: String::new(),
            file: String::new(),
            unit,
            materials: HashSet::new(),
            current_material: String::new(),
            current_object: "Untitled".into(),
            vertices: HashMap::new(),
            warnings: Vec::new(),
        };
        t.out
            .push_str("# The following was converted from RADIANCE scene input\n");
        if t.has_mult() {
            let _ = writeln!(t.out, "xf -s {:.4e}", t.unit.metres());
        }
        let _ = writeln!(t.out, "o {}", t.current_object);
        t
    }

    fn has_mult(&self) -> bool {
        let m = self.unit.metres();
        !(0.999..=1.001).contains(&m)
    }

    fn err(&self, line: usize, message: impl Into<String>) -> RadError {
        RadError {
            file: self.file.clone(),
            line,
            message: message.into(),
        }
    }

    /// Translates one Radiance file's text; `name` is used in messages and comments.
    pub fn add(&mut self, name: &str, text: &str) -> Result<(), RadError> {
        self.file = name.to_string();
        let mut t = Tokens::new(text);
        let _ = writeln!(self.out, "# Begin conversion from: {name}");
        loop {
            let w = self.word(&mut t)?;
            self.flush_comments(&mut t);
            let Some(w) = w else { break };
            if w.text.starts_with('!') {
                return Err(self.err(
                    w.line,
                    format!(
                        "inline command '{}' is not run; expand it first \
                         (e.g. `xform -e FILE > expanded.rad`)",
                        w.text
                    ),
                ));
            }
            self.primitive(&mut t, w)?;
        }
        let _ = writeln!(self.out, "# End conversion from: {name}");
        Ok(())
    }

    fn flush_comments(&mut self, t: &mut Tokens<'_>) {
        for c in t.comments.drain(..) {
            let _ = writeln!(self.out, "# {c}");
        }
    }

    fn word<'a>(&self, t: &mut Tokens<'a>) -> Result<Option<Word<'a>>, RadError> {
        t.next_word()
            .map_err(|line| self.err(line, "unterminated quoted word"))
    }

    /// The MGF text, closed (`rad2mgf`'s `uninit`).
    pub fn finish(mut self) -> String {
        self.out.push_str("o\n");
        if self.has_mult() {
            self.out.push_str("xf\n");
        }
        self.out
            .push_str("# End of data converted from RADIANCE scene input\n");
        self.out
    }

    fn primitive(&mut self, t: &mut Tokens<'_>, first: Word<'_>) -> Result<(), RadError> {
        let line = first.line;
        let mut get = |this: &Self, what: &str| -> Result<Word<'_>, RadError> {
            match this.word(t)? {
                Some(w) => Ok(w),
                None => Err(this.err(
                    t.line.max(line),
                    format!("unexpected end of file: {what} expected"),
                )),
            }
        };
        let modifier = unspace(first.text);
        let kind = get(self, "primitive type")?.text.to_string();
        let id = unspace(get(self, "identifier")?.text);
        if kind == "alias" {
            let target = unspace(get(self, "alias target")?.text);
            self.new_material(&id, Some(&target));
            return Ok(());
        }
        let bad_count = |this: &Self, w: Word<'_>| {
            this.err(
                w.line,
                format!("bad argument syntax for {kind} \"{id}\": '{}'", w.text),
            )
        };
        let w = get(self, "string argument count")?;
        let ns: usize = w.text.parse().map_err(|_| bad_count(self, w))?;
        let mut sargs = Vec::with_capacity(ns.min(1024));
        for _ in 0..ns {
            sargs.push(get(self, "string argument")?.text.to_string());
        }
        let w = get(self, "integer argument count")?;
        let ni: usize = w.text.parse().map_err(|_| bad_count(self, w))?;
        for _ in 0..ni {
            let w = get(self, "integer argument")?;
            if w.text.parse::<i64>().is_err() {
                return Err(self.err(
                    w.line,
                    format!("bad integer argument for {kind} \"{id}\": '{}'", w.text),
                ));
            }
        }
        let w = get(self, "real argument count")?;
        let nf: usize = w.text.parse().map_err(|_| bad_count(self, w))?;
        let mut fargs = Vec::with_capacity(nf.min(1 << 16));
        for _ in 0..nf {
            let w = get(self, "real argument")?;
            match w.text.parse::<f64>() {
                Ok(v) if v.is_finite() => fargs.push(v),
                _ => {
                    return Err(self.err(
                        w.line,
                        format!("bad real argument for {kind} \"{id}\": '{}'", w.text),
                    ))
                }
            }
        }
        let p = Prim {
            modifier,
            kind: &kind,
            id,
            sargs,
            fargs,
            line,
        };
        self.convert(&p)
    }

    fn bad(&self, p: &Prim<'_>, want: &str) -> RadError {
        self.err(
            p.line,
            format!(
                "bad {} \"{}\": {} real arguments, {want} expected",
                p.kind,
                p.id,
                p.fargs.len()
            ),
        )
    }

    fn convert(&mut self, p: &Prim<'_>) -> Result<(), RadError> {
        let f = &p.fargs;
        match p.kind {
            "polygon" => {
                if f.len() < 9 || !f.len().is_multiple_of(3) {
                    return Err(self.bad(p, "a multiple of 3, at least 9"));
                }
                self.set_geometry(p);
                let names: Vec<String> = f
                    .chunks(3)
                    .map(|c| self.vertex([c[0], c[1], c[2]]))
                    .collect();
                let _ = writeln!(self.out, "{}", super::writer::face_line(&names));
            }
            "cone" | "cup" => {
                if f.len() != 8 {
                    return Err(self.bad(p, "8"));
                }
                self.set_geometry(p);
                let a = self.vertex([f[0], f[1], f[2]]);
                let b = self.vertex([f[3], f[4], f[5]]);
                let s = if p.kind == "cup" { -1.0 } else { 1.0 };
                let _ = writeln!(
                    self.out,
                    "cone {a} {} {b} {}",
                    fmt_exact(s * f[6]),
                    fmt_exact(s * f[7])
                );
            }
            "sphere" | "bubble" => {
                if f.len() != 4 {
                    return Err(self.bad(p, "4"));
                }
                self.set_geometry(p);
                let c = self.vertex([f[0], f[1], f[2]]);
                let s = if p.kind == "bubble" { -1.0 } else { 1.0 };
                let _ = writeln!(self.out, "sph {c} {}", fmt_exact(s * f[3]));
            }
            "cylinder" | "tube" => {
                if f.len() != 7 {
                    return Err(self.bad(p, "7"));
                }
                self.set_geometry(p);
                let a = self.vertex([f[0], f[1], f[2]]);
                let b = self.vertex([f[3], f[4], f[5]]);
                let s = if p.kind == "tube" { -1.0 } else { 1.0 };
                let _ = writeln!(self.out, "cyl {a} {} {b}", fmt_exact(s * f[6]));
            }
            "ring" => {
                if f.len() != 8 {
                    return Err(self.bad(p, "8"));
                }
                self.set_geometry(p);
                let _ = writeln!(
                    self.out,
                    "v cent =\n\tp {} {} {}\n\tn {} {} {}",
                    fmt_exact(f[0]),
                    fmt_exact(f[1]),
                    fmt_exact(f[2]),
                    fmt_exact(f[3]),
                    fmt_exact(f[4]),
                    fmt_exact(f[5])
                );
                let (r0, r1) = if f[6] < f[7] {
                    (f[6], f[7])
                } else {
                    (f[7], f[6])
                };
                let _ = writeln!(self.out, "ring cent {} {}", fmt_exact(r0), fmt_exact(r1));
            }
            "instance" | "mesh" => {
                let Some(octree) = p.sargs.first() else {
                    return Err(self.err(
                        p.line,
                        format!("bad {} \"{}\": no file named", p.kind, p.id),
                    ));
                };
                self.set_geometry(p);
                let base = octree.rsplit('/').next().unwrap_or(octree);
                let stem = match base.rfind('.') {
                    Some(0) | None => base,
                    Some(d) => &base[..d],
                };
                let mut line = format!("i {stem}.mgf");
                for a in &p.sargs[1..] {
                    line.push(' ');
                    line.push_str(a);
                }
                let _ = writeln!(self.out, "{line}");
                // vertex names are no longer known to be defined the same way
                self.vertices.clear();
            }
            "plastic" | "plastic2" | "metal" | "metal2" => {
                let two = p.kind.ends_with('2');
                if f.len() != if two { 6 } else { 5 } {
                    return Err(self.bad(p, if two { "6" } else { "5" }));
                }
                let rough = if two { 0.5 * (f[4] + f[5]) } else { f[4] };
                self.new_material(&p.id, None);
                let xyz = rgb_cie([f[0], f[1], f[2]]);
                self.color(xyz);
                let _ = writeln!(self.out, "\trd {:.6}", xyz[1] * (1.0 - f[3]));
                if p.kind.starts_with("plastic") {
                    if f[3] > 1e-6 {
                        self.out.push_str("\tc\n");
                        let _ = writeln!(self.out, "\trs {:.6} {:.6}", f[3], rough);
                    }
                } else {
                    let _ = writeln!(self.out, "\trs {:.6} {:.6}", xyz[1] * f[3], rough);
                }
            }
            "glass" => {
                if f.len() != 3 && f.len() != 4 {
                    return Err(self.bad(p, "3 or 4"));
                }
                let n = if f.len() == 4 { f[3] } else { 1.52 };
                self.new_material(&p.id, None);
                let _ = writeln!(self.out, "\tir {n:.6} 0");
                let fr = ((1.0 - n) / (1.0 + n)).powi(2);
                let mut t = [0.0; 3];
                let mut r = [0.0; 3];
                for i in 0..3 {
                    let d = 1.0 - fr * fr * f[i] * f[i];
                    t[i] = f[i] * (1.0 - fr) * (1.0 - fr) / d;
                    r[i] = fr * (1.0 + (1.0 - 2.0 * fr) * f[i]) / d;
                }
                let xyz = rgb_cie(r);
                self.color(xyz);
                let _ = writeln!(self.out, "\trs {:.6} 0", xyz[1]);
                let xyz = rgb_cie(t);
                self.color(xyz);
                let _ = writeln!(self.out, "\tts {:.6} 0", xyz[1]);
            }
            "dielectric" => {
                if f.len() != 5 {
                    return Err(self.bad(p, "5"));
                }
                self.new_material(&p.id, None);
                let fr = ((1.0 - f[3]) / (1.0 + f[3])).powi(2);
                let e = ONE_SIDED_THICKNESS / self.unit.metres();
                let t = [0, 1, 2].map(|i| (1.0 - fr) * f[i].powf(e));
                let _ = writeln!(self.out, "\tir {:.6} 0\n\tsides 1", f[3]);
                self.out.push_str("\tc\n");
                let _ = writeln!(self.out, "\trs {fr:.6} 0");
                let xyz = rgb_cie(t);
                self.color(xyz);
                let _ = writeln!(self.out, "\tts {:.6} 0", xyz[1]);
            }
            "mirror" => {
                if p.sargs.len() == 1 {
                    let alt = unspace(&p.sargs[0]);
                    self.new_material(&p.id, Some(&alt));
                    return Ok(());
                }
                if f.len() != 3 {
                    return Err(self.bad(p, "3"));
                }
                self.new_material(&p.id, None);
                let xyz = rgb_cie([f[0], f[1], f[2]]);
                self.color(xyz);
                let _ = writeln!(self.out, "\trs {:.6} 0", xyz[1]);
            }
            "trans" | "trans2" => {
                let two = p.kind == "trans2";
                if f.len() != if two { 8 } else { 7 } {
                    return Err(self.bad(p, if two { "8" } else { "7" }));
                }
                let (rough, trans, tspec) = if two {
                    (0.5 * (f[4] + f[5]), f[6], f[7])
                } else {
                    (f[4], f[5], f[6])
                };
                self.new_material(&p.id, None);
                let xyz = rgb_cie([f[0], f[1], f[2]]);
                self.color(xyz);
                let y = xyz[1];
                let rs = f[3];
                let _ = writeln!(
                    self.out,
                    "\ttd {:.6}",
                    y * trans * (1.0 - rs) * (1.0 - tspec)
                );
                let _ = writeln!(
                    self.out,
                    "\tts {:.6} {:.6}",
                    y * trans * tspec * (1.0 - rs),
                    rough
                );
                let _ = writeln!(self.out, "\trd {:.6}", y * (1.0 - rs) * (1.0 - trans));
                self.out.push_str("\tc\n");
                let _ = writeln!(self.out, "\trs {rs:.6} {rough:.6}");
            }
            "light" | "glow" | "spotlight" => {
                if f.len() < 3 {
                    return Err(self.bad(p, "at least 3"));
                }
                self.new_material(&p.id, None);
                let xyz = rgb_cie([f[0], f[1], f[2]]);
                self.color(xyz);
                let ed = xyz[1] * PI * RADIANCE_WHITE_EFFICACY_LM_PER_W;
                let _ = writeln!(self.out, "\ted {}", fmt_exact(ed));
            }
            "illum" => {
                if p.sargs.len() == 1 && p.sargs[0] != "void" {
                    let alt = unspace(&p.sargs[0]);
                    self.new_material(&p.id, Some(&alt));
                } else {
                    self.new_material(&p.id, None);
                    self.out.push_str("\tts 1 0\n");
                }
            }
            _ => {
                let _ = writeln!(
                    self.out,
                    "\n# Unsupported RADIANCE primitive:\n# {} {} {}",
                    p.modifier, p.kind, p.id
                );
                let _ = write!(self.out, "# {}", p.sargs.len());
                for s in &p.sargs {
                    let _ = write!(self.out, " {s}");
                }
                let _ = write!(self.out, "\n# 0\n# {}", f.len());
                for v in f {
                    let _ = write!(self.out, " {}", fmt_exact(*v));
                }
                self.out.push_str("\n\n");
                self.warnings.push(format!(
                    "{}:{}: {} {}: no MGF equivalent, kept as a comment",
                    self.file, p.line, p.kind, p.id
                ));
                if self.materials.contains(&material_name(&p.modifier)) {
                    let m = p.modifier.clone();
                    self.new_material(&p.id, Some(&m));
                }
            }
        }
        Ok(())
    }

    /// `c` with the chromaticity of `xyz` (none when it is black).
    fn color(&mut self, xyz: [f64; 3]) {
        self.out.push_str("\tc\n");
        let d = xyz[0] + xyz[1] + xyz[2];
        if d > 1e-6 {
            let _ = writeln!(self.out, "\t\tcxy {:.6} {:.6}", xyz[0] / d, xyz[1] / d);
        }
    }

    /// A material definition or alias (`newmat`).
    fn new_material(&mut self, id: &str, alias: Option<&str>) {
        let id = &material_name(id);
        let alias = alias.map(material_name);
        let alias = alias.as_deref().filter(|a| self.materials.contains(*a));
        match alias {
            Some(a) => {
                let _ = writeln!(self.out, "m {id} = {a}");
            }
            None => {
                let _ = writeln!(self.out, "m {id} =");
            }
        }
        self.materials.insert(id.to_string());
        self.current_material = id.to_string();
    }

    fn set_geometry(&mut self, p: &Prim<'_>) {
        // a bounded vertex table, as rad2mgf's: names are reused (MGF redefines them) once
        // it is full, between primitives so that one face never sees a name twice
        if self.vertices.len() >= VERTEX_TABLE {
            self.vertices.clear();
        }
        // material (`setmat`)
        let modifier = material_name(&p.modifier);
        if modifier != self.current_material && p.modifier != "void" {
            if self.materials.contains(&modifier) {
                let _ = writeln!(self.out, "m {modifier}");
            } else {
                // rad2mgf selects it anyway, which MGF readers refuse as undefined
                self.warnings.push(format!(
                    "{}:{}: modifier '{}' has no MGF definition; the default material is used",
                    self.file, p.line, p.modifier
                ));
                let _ = writeln!(self.out, "m {modifier} =");
                self.materials.insert(modifier.clone());
            }
            self.current_material = modifier;
        }
        // object: the identifier less its last `.suffix` (`setobj`)
        let stem = match p.id.rfind('.') {
            Some(d) => &p.id[..d],
            None => &p.id[..],
        };
        let mut name = String::new();
        if !p.id.starts_with(|c: char| c.is_ascii_alphabetic()) {
            name.push('O');
        }
        name.extend(
            stem.chars()
                .map(|c| if ('!'..='~').contains(&c) { c } else { '?' }),
        );
        if name != self.current_object {
            let _ = writeln!(self.out, "o\no {name}");
            self.current_object = name;
        }
    }

    /// The name of a vertex at `p`, defining it on first use (`getvertid`, but only equal
    /// points share a vertex, and they are written so as to read back the same).
    fn vertex(&mut self, p: [f64; 3]) -> String {
        let key = format!("{:e} {:e} {:e}", p[0], p[1], p[2]);
        if let Some(n) = self.vertices.get(&key) {
            return n.clone();
        }
        let name = format!("v{}", self.vertices.len());
        let _ = writeln!(
            self.out,
            "v {name} =\n\tp {} {} {}",
            fmt_exact(p[0]),
            fmt_exact(p[1]),
            fmt_exact(p[2])
        );
        self.vertices.insert(key, name.clone());
        name
    }
}

/// Translates Radiance text to MGF in one call.
pub fn rad_to_mgf(name: &str, text: &str, unit: RadUnit) -> Result<String, RadError> {
    let mut t = FromRad::new(unit);
    t.add(name, text)?;
    Ok(t.finish())
}
