//! Wavefront OBJ (and its MTL materials) to MGF (`candela mgf from-obj`), the geometry
//! Radiance's `obj2rad` reads (seed App. B, "Translators"): `v`, `vn`, `f` with `v`, `v/vt`,
//! `v//vn` and `v/vt/vn` references (negative ones count back from the last vertex), `o` and
//! `g` as MGF objects, `usemtl` as MGF materials defined from `mtllib` files.
//!
//! MTL to MGF, colours taken in Radiance's standard primaries (as `rad2mgf` takes RGB):
//! `Kd` gives `rd` (its Y) and its chromaticity; `Ks` gives `rs` with roughness
//! `sqrt(2 / Ns)` (the seed's Phong-exponent-to-roughness rule, App. B application notes;
//! at most 1, which `Ns` 2 or less or absent gives); `d` (or `Tr` = 1 - d) below 1 makes the rest a clear
//! specular transmission `ts` = 1 - d, scaling `rd` and `rs` by `d`; `Ni` gives `ir`;
//! `Ke` gives `ed` = Y(Ke) · π · 179 lm/m^2, read as radiance in W/sr/m^2 the way `rad2mgf`
//! reads `light`. Reflectances summing above 1 are scaled down to sum to 1.

use super::lexer::{fmt_exact, fmt_g12};
use super::rad_color::rgb_cie;
use candela_color::photometry::RADIANCE_WHITE_EFFICACY_LM_PER_W;
use std::borrow::Cow;
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// A Wavefront OBJ input error with its place.
pub type ObjError = super::located::LocatedError;

/// One MTL material, as read.
#[derive(Debug, Clone, PartialEq)]
pub struct MtlMaterial {
    /// `Kd`.
    pub kd: [f64; 3],
    /// `Ks`.
    pub ks: [f64; 3],
    /// `Ns`.
    pub ns: f64,
    /// `Ke`.
    pub ke: [f64; 3],
    /// `d` (1 - `Tr`).
    pub d: f64,
    /// `Ni`.
    pub ni: Option<f64>,
}

impl Default for MtlMaterial {
    fn default() -> Self {
        MtlMaterial {
            kd: [0.8; 3],
            ks: [0.0; 3],
            ns: 0.0,
            ke: [0.0; 3],
            d: 1.0,
            ni: None,
        }
    }
}

/// Roughness of a Phong exponent (`Ns`): `sqrt(2 / Ns)`, the seed's recommended
/// approximation (App. B application notes, "roughness = sqrt(2/specular_power)"), at most 1
/// (`Ns` 2 or less, or absent, gives 1).
pub fn ns_roughness(ns: f64) -> f64 {
    if ns <= 2.0 {
        1.0
    } else {
        (2.0 / ns).sqrt()
    }
}

fn y_and_xy(rgb: [f64; 3]) -> (f64, Option<[f64; 2]>) {
    let xyz = rgb_cie(rgb);
    let s = xyz[0] + xyz[1] + xyz[2];
    let xy = if s > 1e-6 && xyz[1] > 0.0 {
        Some([xyz[0] / s, xyz[1] / s])
    } else {
        None
    };
    (xyz[1].max(0.0), xy)
}

fn color_lines(out: &mut String, xy: Option<[f64; 2]>) {
    out.push_str("\tc\n");
    if let Some([x, y]) = xy {
        let _ = writeln!(out, "\t\tcxy {x:.6} {y:.6}");
    }
}

impl MtlMaterial {
    /// The MGF material definition `m name = ...` (see the module notes for the mapping).
    pub fn to_mgf(&self, name: &str) -> String {
        let mut o = format!("m {name} =\n");
        let d = self.d.clamp(0.0, 1.0);
        let (mut rd, kd_xy) = y_and_xy(self.kd);
        let (mut rs, ks_xy) = y_and_xy(self.ks);
        rd *= d;
        rs *= d;
        let ts = 1.0 - d;
        let sum = rd + rs + ts;
        if sum > 1.0 {
            let k = (1.0 - ts) / (rd + rs);
            rd *= k;
            rs *= k;
        }
        if let Some(n) = self.ni {
            let _ = writeln!(o, "\tir {} 0", fmt_g12(n));
        }
        color_lines(&mut o, kd_xy);
        let _ = writeln!(o, "\trd {:.6}", rd.min(1.0));
        if rs > 0.0 {
            color_lines(&mut o, ks_xy);
            let _ = writeln!(o, "\trs {:.6} {:.6}", rs.min(1.0), ns_roughness(self.ns));
        }
        if ts > 0.0 {
            o.push_str("\tc\n");
            let _ = writeln!(o, "\tts {:.6} 0", ts);
        }
        let (ye, ke_xy) = y_and_xy(self.ke);
        if ye > 0.0 {
            color_lines(&mut o, ke_xy);
            let _ = writeln!(
                o,
                "\ted {}",
                fmt_g12(ye * PI * RADIANCE_WHITE_EFFICACY_LM_PER_W)
            );
        }
        o
    }
}

/// Continuation-joined lines, comments removed, with the number of their first line; a line
/// is borrowed from the text unless a backslash joined it to the next.
fn logical_lines(text: &str) -> impl Iterator<Item = (usize, Cow<'_, str>)> {
    let mut lines = text.lines().enumerate();
    std::iter::from_fn(move || {
        let mut joined: Option<String> = None;
        let mut start = 0;
        loop {
            let Some((i, raw)) = lines.next() else {
                return joined.map(|j| (start, Cow::Owned(j)));
            };
            if joined.is_none() {
                start = i + 1;
            }
            let line = raw.split('#').next().unwrap_or("");
            if let Some(body) = line.trim_end().strip_suffix('\\') {
                let j = joined.get_or_insert_with(String::new);
                j.push_str(body);
                j.push(' ');
                continue;
            }
            return Some(match joined {
                Some(mut j) => {
                    j.push_str(line);
                    (start, Cow::Owned(j))
                }
                None => (start, Cow::Borrowed(line)),
            });
        }
    })
}

fn nums<const N: usize>(
    toks: &[&str],
    min: usize,
    file: &str,
    line: usize,
) -> Result<[f64; N], ObjError> {
    let err = |m: String| ObjError {
        file: file.into(),
        line,
        message: m,
    };
    if toks.len() < min {
        return Err(err(format!(
            "'{}' needs {min} numbers, {} given",
            toks.first().copied().unwrap_or(""),
            toks.len().saturating_sub(1)
        )));
    }
    let mut v = [0.0; N];
    for (k, t) in toks[1..].iter().take(N).enumerate() {
        v[k] = t
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| err(format!("'{t}' is not a number")))?;
    }
    Ok(v)
}

/// Reads an MTL file's text into named materials.
pub fn parse_mtl(name: &str, text: &str) -> Result<Vec<(String, MtlMaterial)>, ObjError> {
    let mut out: Vec<(String, MtlMaterial)> = Vec::new();
    for (line, l) in logical_lines(text) {
        let toks: Vec<&str> = l.split_whitespace().collect();
        let Some(&kw) = toks.first() else { continue };
        if kw == "newmtl" {
            let n = toks.get(1).ok_or_else(|| ObjError {
                file: name.into(),
                line,
                message: "newmtl without a name".into(),
            })?;
            out.push((n.to_string(), MtlMaterial::default()));
            continue;
        }
        let Some((_, m)) = out.last_mut() else {
            continue;
        };
        match kw {
            "Kd" => m.kd = rgb_of(&toks, name, line)?,
            "Ks" => m.ks = rgb_of(&toks, name, line)?,
            "Ke" => m.ke = rgb_of(&toks, name, line)?,
            "Ns" => m.ns = nums::<1>(&toks, 2, name, line)?[0],
            "Ni" => m.ni = Some(nums::<1>(&toks, 2, name, line)?[0]),
            "d" => m.d = nums::<1>(&toks, 2, name, line)?[0],
            "Tr" => m.d = 1.0 - nums::<1>(&toks, 2, name, line)?[0],
            _ => {}
        }
    }
    Ok(out)
}

/// `Kd r [g b]`: one value means grey; `spectral` and `xyz` forms are refused.
fn rgb_of(toks: &[&str], file: &str, line: usize) -> Result<[f64; 3], ObjError> {
    if matches!(toks.get(1), Some(&"spectral") | Some(&"xyz")) {
        return Err(ObjError {
            file: file.into(),
            line,
            message: format!("{} {} colours are not supported", toks[0], toks[1]),
        });
    }
    if toks.len() == 2 {
        let v = nums::<1>(toks, 2, file, line)?[0];
        return Ok([v; 3]);
    }
    nums::<3>(toks, 4, file, line)
}

/// An MGF name for an OBJ one: printing ASCII (others become `_`), starting with a letter
/// (else `prefix` is put in front).
fn mgf_name(raw: &str, prefix: char) -> String {
    let n: String = raw
        .chars()
        .map(|c| if c.is_ascii_graphic() { c } else { '_' })
        .collect();
    if n.starts_with(|c: char| c.is_ascii_alphabetic()) {
        n
    } else {
        format!("{prefix}{n}")
    }
}

/// The translator: reads OBJ text and writes MGF.
pub struct ObjToMgf {
    out: String,
    file: String,
    dir: PathBuf,
    points: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    defined: HashSet<(usize, Option<usize>)>,
    materials: HashMap<String, MtlMaterial>,
    written: HashSet<String>,
    object_open: u32,
    /// Non-fatal remarks (missing MTL files, unknown materials, ignored statements).
    pub warnings: Vec<String>,
    /// Faces written.
    pub faces: u64,
}

impl ObjToMgf {
    /// A translator; `mtllib` files are looked for in `dir`.
    pub fn new(dir: &Path) -> ObjToMgf {
        ObjToMgf {
            out: String::from("# converted from Wavefront OBJ by candela mgf from-obj\n"),
            file: String::new(),
            dir: dir.to_path_buf(),
            points: Vec::new(),
            normals: Vec::new(),
            defined: HashSet::new(),
            materials: HashMap::new(),
            written: HashSet::new(),
            object_open: 0,
            warnings: Vec::new(),
            faces: 0,
        }
    }

    fn err(&self, line: usize, m: impl Into<String>) -> ObjError {
        ObjError {
            file: self.file.clone(),
            line,
            message: m.into(),
        }
    }

    /// Adds materials (from an MTL file's text).
    pub fn add_materials(&mut self, name: &str, text: &str) -> Result<(), ObjError> {
        for (n, m) in parse_mtl(name, text)? {
            self.materials.insert(n, m);
        }
        Ok(())
    }

    fn index(&self, t: &str, n: usize, what: &str, line: usize) -> Result<usize, ObjError> {
        let i: i64 = t
            .parse()
            .map_err(|_| self.err(line, format!("bad {what} index '{t}'")))?;
        let k = if i > 0 {
            i - 1
        } else if i < 0 {
            n as i64 + i
        } else {
            return Err(self.err(line, format!("{what} index 0 (OBJ counts from 1)")));
        };
        if k < 0 || k as usize >= n {
            return Err(self.err(
                line,
                format!("{what} index {i} out of range ({n} defined so far)"),
            ));
        }
        Ok(k as usize)
    }

    fn vertex_name(&mut self, v: usize, n: Option<usize>) -> String {
        let name = match n {
            Some(n) => format!("v{}n{}", v + 1, n + 1),
            None => format!("v{}", v + 1),
        };
        if self.defined.insert((v, n)) {
            let p = self.points[v];
            let _ = writeln!(
                self.out,
                "v {name} =\n\tp {} {} {}",
                fmt_exact(p[0]),
                fmt_exact(p[1]),
                fmt_exact(p[2])
            );
            if let Some(n) = n {
                let q = self.normals[n];
                let _ = writeln!(
                    self.out,
                    "\tn {} {} {}",
                    fmt_exact(q[0]),
                    fmt_exact(q[1]),
                    fmt_exact(q[2])
                );
            }
        }
        name
    }

    fn use_material(&mut self, name: &str, line: usize) {
        if !self.written.contains(name) {
            let m = match self.materials.get(name) {
                Some(m) => m.clone(),
                None => {
                    self.warnings.push(format!(
                        "{}:{line}: material '{name}' is not in any mtllib; default grey used",
                        self.file
                    ));
                    MtlMaterial::default()
                }
            };
            self.out.push_str(&m.to_mgf(name));
            self.written.insert(name.to_string());
        } else {
            let _ = writeln!(self.out, "m {name}");
        }
    }

    fn object(&mut self, depth: u32, name: &str) {
        while self.object_open >= depth {
            self.out.push_str("o\n");
            self.object_open -= 1;
        }
        if self.object_open + 1 < depth {
            // a group without an object: an empty-named level is not allowed in MGF
            self.out.push_str("o obj\n");
            self.object_open += 1;
        }
        let _ = writeln!(self.out, "o {name}");
        self.object_open += 1;
    }

    /// Translates OBJ text; `name` is used in messages, `read` opens `mtllib` files
    /// (relative to the translator's directory).
    pub fn add(
        &mut self,
        name: &str,
        text: &str,
        read: &dyn Fn(&Path) -> std::io::Result<String>,
    ) -> Result<(), ObjError> {
        self.file = name.to_string();
        let mut ignored: HashMap<String, usize> = HashMap::new();
        for (line, l) in logical_lines(text) {
            let toks: Vec<&str> = l.split_whitespace().collect();
            let Some(&kw) = toks.first() else { continue };
            match kw {
                "v" => {
                    let p = nums::<3>(&toks, 4, name, line)?;
                    self.points.push(p);
                }
                "vn" => {
                    let n = nums::<3>(&toks, 4, name, line)?;
                    self.normals.push(n);
                }
                "vt" | "vp" | "s" => {}
                "f" | "fo" => self.face(&toks, line)?,
                "o" | "g" => {
                    let raw = if toks.len() > 1 {
                        toks[1..].join("_")
                    } else {
                        "default".into()
                    };
                    let n = mgf_name(&raw, 'O');
                    self.object(if kw == "o" { 1 } else { 2 }, &n);
                }
                "usemtl" => {
                    let m = toks
                        .get(1)
                        .ok_or_else(|| self.err(line, "usemtl without a name"))?;
                    let m = mgf_name(m, 'M');
                    self.use_material(&m, line);
                }
                "mtllib" => {
                    for f in &toks[1..] {
                        let path = self.dir.join(f);
                        match read(&path) {
                            Ok(t) => {
                                let shown = path.display().to_string();
                                self.add_materials(&shown, &t)?;
                                self.file = name.to_string();
                            }
                            Err(e) => self.warnings.push(format!(
                                "{name}:{line}: mtllib {}: {e}; its materials default to grey",
                                path.display()
                            )),
                        }
                    }
                }
                other => *ignored.entry(other.to_string()).or_insert(0) += 1,
            }
        }
        let mut ig: Vec<_> = ignored.into_iter().collect();
        ig.sort();
        for (k, n) in ig {
            self.warnings
                .push(format!("{name}: {n} '{k}' statement(s) ignored"));
        }
        Ok(())
    }

    fn face(&mut self, toks: &[&str], line: usize) -> Result<(), ObjError> {
        if toks.len() < 4 {
            return Err(self.err(line, "a face needs at least 3 vertices"));
        }
        let mut refs = Vec::with_capacity(toks.len() - 1);
        for t in &toks[1..] {
            let mut parts = t.split('/');
            let v = parts.next().unwrap_or("");
            let _vt = parts.next();
            let vn = parts.next().filter(|s| !s.is_empty());
            if parts.next().is_some() {
                return Err(self.err(line, format!("bad face vertex '{t}'")));
            }
            let vi = self.index(v, self.points.len(), "vertex", line)?;
            let ni = match vn {
                Some(s) => Some(self.index(s, self.normals.len(), "normal", line)?),
                None => None,
            };
            refs.push((vi, ni));
        }
        let names: Vec<String> = refs.iter().map(|(v, n)| self.vertex_name(*v, *n)).collect();
        let _ = writeln!(self.out, "{}", super::writer::face_line(&names));
        self.faces += 1;
        Ok(())
    }

    /// The MGF text, objects closed.
    pub fn finish(mut self) -> String {
        for _ in 0..self.object_open {
            self.out.push_str("o\n");
        }
        self.out
    }
}

/// Translates an OBJ file (its `mtllib` files read beside it) to MGF text and warnings.
pub fn obj_to_mgf(path: &Path) -> Result<(String, Vec<String>), ObjError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ObjError {
        file: name.clone(),
        line: 0,
        message: e.to_string(),
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut t = ObjToMgf::new(dir);
    t.add(&name, &text, &|p| std::fs::read_to_string(p))?;
    let w = std::mem::take(&mut t.warnings);
    Ok((t.finish(), w))
}
