//! MGF to Radiance scene description (`candela mgf to-rad`), the translation Radiance's
//! `mgf2rad` makes (seed App. B, "Translators"): each MGF material becomes the closest
//! Radiance material (light/glow, glass/dielectric, WGMDfunc, trans, plastic, metal), faces
//! become `polygon`s, and spheres, cylinders, cones and rings keep their Radiance primitives
//! (`sphere`/`bubble`, `cylinder`/`tube`, `cone`/`cup`, `ring`). Tori and prisms arrive reduced
//! by the parser (tori to cones, prisms to faces); faces whose vertex normals bend become
//! Phong-smoothed triangles (`tmesh.cal`). `xf` transforms are applied to the geometry, `o`
//! names name the primitives, and `ies` entities place `ies2rad`'s output with `!xform`.

use super::context::{Material, State, Vertex};
use super::entity::Entity;
use super::error::{ErrorKind, MgfError};
use super::lexer::{flt, fmt_exact};
use super::parser::Handler;
use super::rad_color::{bright, cie_rgb, mgf_equiv, mgf_grey};
use candela_color::photometry::RADIANCE_WHITE_EFFICACY_LM_PER_W;
use candela_color::MgfColor;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write;

/// Diffuse emittance (lm/m^2) above which a material is an emitter (`mgf2rad`).
pub const EMITTER_THRESHOLD: f64 = 0.1;
/// Thickness assumed for one-sided (dielectric) materials, metres (`C_1SIDEDTHICK`).
pub const ONE_SIDED_THICKNESS: f64 = 0.005;
/// Cosine of the angle within which vertex normals count as the face normal (`COSTOL`).
pub const SMOOTH_COS_TOLERANCE: f64 = 0.999995;

/// Options of the translation (`mgf2rad -e -g`).
#[derive(Debug, Clone, PartialEq)]
pub struct ToRadOptions {
    /// Emitter multiplier (`-e`).
    pub emult: f64,
    /// Glow distance, metres (`-g`): emitters become `glow` with this radius of influence
    /// instead of `light`.
    pub glow_dist: Option<f64>,
}

impl Default for ToRadOptions {
    fn default() -> Self {
        ToRadOptions {
            emult: 1.0,
            glow_dist: None,
        }
    }
}

/// The `mgf2rad` handler: collects Radiance text for materials and for geometry (the same
/// text when the caller joins them; `-m` puts materials in a file of their own).
#[derive(Debug, Default)]
pub struct ToRad {
    /// Options.
    pub opts: ToRadOptions,
    /// Material definitions.
    pub materials: String,
    /// Geometry (and the comments of the input).
    pub geometry: String,
    /// Materials are written to `materials` (true) or in line with the geometry (false).
    pub separate_materials: bool,
    /// Warnings (entities skipped).
    pub warnings: Vec<String>,
    /// Counts per primitive type for the names (`f`, `s`, `cy`, `c`, `r`).
    counts: HashMap<&'static str, u64>,
    /// Material name -> clock of the definition last written.
    written: HashMap<String, u64>,
    /// Polygons written.
    pub polygons: u64,
    /// Where `ies` entities look for the Radiance file `ies2rad` made of their IES file
    /// (`NAME.rad` for `NAME.ies`); `None`: the current directory, as mgf2rad looks.
    pub ies_rad_dir: Option<std::path::PathBuf>,
}

/// Numbers that overflowed (a huge scale, a chromaticity with y near 0) are refused rather
/// than written as `inf`, which no Radiance reader takes.
fn finite(v: &[f64]) -> Result<(), MgfError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(MgfError::with_text(
            ErrorKind::IllegalValue,
            "a coordinate or value overflows",
        ))
    }
}

/// A cone or cylinder whose ends coincide once transformed (points so far out that the
/// difference is lost) has no axis: Radiance refuses it, so it is refused here.
fn distinct_ends(a: [f64; 3], b: [f64; 3]) -> Result<(), MgfError> {
    if a == b {
        Err(MgfError::with_text(
            ErrorKind::IllegalValue,
            "the ends coincide after the transform",
        ))
    } else {
        Ok(())
    }
}

/// Appends `x` as [`fmt_exact`] writes it, without a temporary string.
fn push_exact(out: &mut String, x: f64) {
    let a = x.abs();
    let _ = if x == 0.0 {
        write!(out, "0")
    } else if (1e-5..1e15).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    };
}

fn v3(out: &mut String, p: [f64; 3]) {
    push_exact(out, p[0]);
    out.push(' ');
    push_exact(out, p[1]);
    out.push(' ');
    push_exact(out, p[2]);
    out.push('\n');
}

fn rgb_line(out: &mut String, n: usize, c: [f64; 3], extra: &[f64]) {
    let _ = write!(out, "{n} {:.6} {:.6} {:.6}", c[0], c[1], c[2]);
    for x in extra {
        let _ = write!(out, " {x:.6}");
    }
    out.push('\n');
}

/// `mgf2rad`'s `cvtcolor`: an MGF colour of luminance factor `y` in Radiance RGB.
pub fn color_rgb(c: &MgfColor, y: f64) -> [f64; 3] {
    let [x, yy] = c.xy();
    // no luminance (or a chromaticity on y = 0, which has none to give): black
    if y <= 0.0 || yy <= 0.0 {
        return [0.0; 3];
    }
    let xyz = [x / yy * y, y, y * (1.0 / yy - 1.0) - x / yy * y];
    cie_rgb(xyz)
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `mgf2rad`'s `isgrey` on an RGB value: within 5 % of its own brightness.
fn rgb_grey(c: [f64; 3]) -> bool {
    let y = bright(c);
    let d2: f64 = c.iter().map(|v| (y - v) * (y - v)).sum();
    d2 <= y * y * 0.0025
}

/// Do two non-negligible components (value above 0.01) have different colours?
fn clash(a: (f64, &MgfColor), b: (f64, &MgfColor)) -> bool {
    a.0 > 0.01 && b.0 > 0.01 && !mgf_equiv(a.1, b.1)
}

/// The Radiance definition of an MGF material named `name` (`mgf2rad`'s `material`).
pub fn material_text(m: &Material, name: &str, opts: &ToRadOptions) -> Result<String, ErrorKind> {
    let mut o = String::new();
    if m.ed > EMITTER_THRESHOLD {
        let c = color_rgb(
            &m.ed_c,
            opts.emult * m.ed / (PI * RADIANCE_WHITE_EFFICACY_LM_PER_W),
        );
        match opts.glow_dist {
            Some(d) => {
                let _ = writeln!(o, "\nvoid glow {name}\n0\n0");
                rgb_line(&mut o, 4, c, &[d]);
            }
            None => {
                let _ = writeln!(o, "\nvoid light {name}\n0\n0");
                rgb_line(&mut o, 3, c, &[]);
            }
        }
        return Ok(o);
    }
    let total = m.rd + m.td + m.rs + m.ts;
    if !(0.0..=1.0).contains(&total) {
        return Err(ErrorKind::BadMaterial);
    }
    // clear glass or dielectric
    if m.nr > 1.1
        && m.ts > 0.25
        && m.rs <= 0.125
        && m.td <= 0.01
        && m.rd <= 0.01
        && m.rs_a <= 0.01
        && m.ts_a <= 0.01
    {
        let mut c = color_rgb(&m.ts_c, m.ts + m.rs);
        if !m.two_sided {
            c = c.map(|v| v.powf(1.0 / ONE_SIDED_THICKNESS));
            let _ = writeln!(o, "\nvoid dielectric {name}\n0\n0");
            let _ = writeln!(
                o,
                "5 {} {} {} {:.6} 0",
                fmt_exact(c[0]),
                fmt_exact(c[1]),
                fmt_exact(c[2]),
                m.nr
            );
        } else {
            let _ = writeln!(o, "\nvoid glass {name}\n0\n0");
            rgb_line(&mut o, 4, c, &[m.nr]);
        }
        return Ok(o);
    }
    // separate colours for the specular and transmitted parts: WGMDfunc
    let wgmd = (m.rs > 0.02 && m.ts > 0.02 && (m.rs_a - m.ts_a).abs() > 0.02)
        || (m.rs > 0.05 && m.rd > 0.05 && !mgf_grey(&m.rs_c) && !mgf_equiv(&m.rd_c, &m.rs_c))
        || clash((m.ts, &m.ts_c), (m.td, &m.td_c))
        || clash((m.td, &m.td_c), (m.rd, &m.rd_c))
        || clash((m.rd, &m.rd_c), (m.ts, &m.ts_c));
    if wgmd {
        let mut rs = color_rgb(&m.rs_c, m.rs);
        let mut ts = color_rgb(&m.ts_c, m.ts);
        let td = color_rgb(&m.td_c, m.td);
        let rd = color_rgb(&m.rd_c, m.rd);
        let mut rs_mod = "void";
        let mut ts_mod = "void";
        if !rgb_grey(rs) {
            let _ = writeln!(
                o,
                "\nvoid colorfunc rs_rgb*\n4 {:.6} {:.6} {:.6} .\n0\n0",
                rs[0], rs[1], rs[2]
            );
            rs_mod = "rs_rgb*";
            rs[1] = 1.0;
        }
        if !rgb_grey(ts) {
            let _ = writeln!(
                o,
                "\nvoid colorfunc ts_rgb*\n4 {:.6} {:.6} {:.6} .\n0\n0",
                ts[0], ts[1], ts[2]
            );
            ts_mod = "ts_rgb*";
            ts[1] = 1.0;
        }
        let _ = writeln!(o, "\nvoid WGMDfunc {name}");
        let _ = writeln!(o, "13\t{rs_mod} {:.6} {:.6} {:.6}", rs[1], m.rs_a, m.rs_a);
        let _ = writeln!(o, "\t{ts_mod} {:.6} {:.6} {:.6}", ts[1], m.ts_a, m.ts_a);
        let _ = writeln!(o, "\tvoid\n\t0 0 1 .\n0");
        let _ = writeln!(o, "9\t{:.6} {:.6} {:.6}", rd[0], rd[1], rd[2]);
        let _ = writeln!(o, "\t{:.6} {:.6} {:.6}", rd[0], rd[1], rd[2]);
        let _ = writeln!(o, "\t{:.6} {:.6} {:.6}", td[0], td[1], td[2]);
        return Ok(o);
    }
    // translucent: trans
    if m.td + m.ts > 0.01 {
        let d = m.rd + m.td + m.ts;
        let mut c = add(
            add(color_rgb(&m.rd_c, m.rd / d), color_rgb(&m.td_c, m.td / d)),
            color_rgb(&m.ts_c, m.ts / d),
        );
        let a5 = if m.rs + m.ts > 0.0001 {
            (m.rs * m.rs_a + m.ts * m.ts_a) / (m.rs + m.ts)
        } else {
            0.0
        };
        let a6 = (m.td + m.ts) / d;
        let s = if a6 < 0.999 {
            m.rd / (1.0 - m.rs) / (1.0 - a6)
        } else {
            m.td + m.ts
        };
        c = c.map(|v| v * s);
        let _ = writeln!(o, "\nvoid trans {name}\n0\n0");
        let _ = writeln!(o, "7 {:.6} {:.6} {:.6}", c[0], c[1], c[2]);
        let _ = writeln!(
            o,
            "\t{:.6} {:.6} {:.6} {:.6}",
            m.rs,
            a5,
            a6,
            m.ts / (m.ts + m.td)
        );
        return Ok(o);
    }
    // plastic: uncoloured or weak highlights
    if m.rs < 0.1 && (m.rs < 0.1 * m.rd || mgf_grey(&m.rs_c)) {
        let c = color_rgb(&m.rd_c, m.rd / (1.0 - m.rs));
        let _ = writeln!(o, "\nvoid plastic {name}\n0\n0");
        rgb_line(&mut o, 5, c, &[m.rs, m.rs_a]);
        return Ok(o);
    }
    // metal
    let c = if mgf_equiv(&m.rd_c, &m.rs_c) {
        color_rgb(&m.rs_c, m.rs + m.rd)
    } else {
        add(color_rgb(&m.rs_c, m.rs), color_rgb(&m.rd_c, m.rd))
    };
    let _ = writeln!(o, "\nvoid metal {name}\n0\n0");
    let spec = if m.rd + m.rs > 0.0 {
        m.rs / (m.rd + m.rs)
    } else {
        0.0
    };
    rgb_line(&mut o, 5, c, &[spec, m.rs_a]);
    Ok(o)
}

/// How a face's vertex normals sit against its own normal (`flat_tri`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flatness {
    Flat,
    ReversedFlat,
    Bent,
    ReversedBent,
    Degenerate,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn flatness(p: [[f64; 3]; 3], n: [[f64; 3]; 3]) -> Flatness {
    let vn = cross(sub(p[1], p[0]), sub(p[2], p[1]));
    let l = dot(vn, vn).sqrt();
    if l == 0.0 {
        return Flatness::Degenerate;
    }
    let vn = vn.map(|c| c / l);
    let d = n.map(|ni| dot(vn, ni));
    if d.iter().all(|x| *x < 0.0) {
        if d.iter().any(|x| *x > -SMOOTH_COS_TOLERANCE) {
            return Flatness::ReversedBent;
        }
        return Flatness::ReversedFlat;
    }
    if d.iter().any(|x| *x < SMOOTH_COS_TOLERANCE) {
        return Flatness::Bent;
    }
    Flatness::Flat
}

/// Barycentric coordinate vectors of a triangle in its major projection plane
/// (`comp_baryc`): the dropped axis and two rows `[a, b, c]` giving the weights of the first
/// two vertices as `a u + b v + c`. None for a degenerate triangle.
fn barycentric(p: [[f64; 3]; 3]) -> Option<(usize, [[f64; 3]; 2])> {
    const TINY: f64 = 1e-6;
    let n = cross(sub(p[0], p[1]), sub(p[2], p[1]));
    let mut ax = if n[1] * n[1] > n[0] * n[0] { 1 } else { 0 };
    if n[2] * n[2] > n[ax] * n[ax] {
        ax = 2;
    }
    let (a0, a1) = ((ax + 1) % 3, (ax + 2) % 3);
    let mut tm = [[0.0; 3]; 2];
    let mut v = p;
    for row in tm.iter_mut() {
        let ab = [v[0][a0] - v[1][a0], v[0][a1] - v[1][a1]];
        let cb = [v[2][a0] - v[1][a0], v[2][a1] - v[1][a1]];
        let d = cb[0] * cb[0] + cb[1] * cb[1];
        if d <= TINY * TINY {
            return None;
        }
        let t = (cb[0] * ab[0] + cb[1] * ab[1]) / d;
        let va = [ab[0] - cb[0] * t, ab[1] - cb[1] * t];
        let d = va[0] * va[0] + va[1] * va[1];
        if d <= TINY * TINY {
            return None;
        }
        let va = [va[0] / d, va[1] / d];
        *row = [va[0], va[1], -(v[1][a0] * va[0] + v[1][a1] * va[1])];
        v = [v[1], v[2], v[0]];
    }
    Some((ax, tm))
}

/// The `xform` arguments of the transforms in effect, innermost first (each applies after
/// the ones inside it); an array level's `-a N` becomes `-i INDEX`, its current instance.
fn enclosing_xform_args(st: &State) -> Vec<String> {
    let mut out = Vec::new();
    for level in st.xf.iter().rev() {
        let mut dim = 0;
        let mut k = 0;
        while k < level.args.len() {
            if level.args[k] == "-a" && k + 1 < level.args.len() {
                out.push("-i".to_string());
                out.push(level.index.get(dim).copied().unwrap_or(0).to_string());
                dim += 1;
                k += 2;
            } else {
                out.push(level.args[k].clone());
                k += 1;
            }
        }
    }
    out
}

impl ToRad {
    /// A translator with these options.
    pub fn new(opts: ToRadOptions) -> ToRad {
        ToRad {
            opts,
            ..ToRad::default()
        }
    }

    fn next(&mut self, kind: &'static str) -> u64 {
        let n = self.counts.entry(kind).or_insert(0);
        *n += 1;
        *n
    }

    /// `o` names in effect, each followed by a dot (`mgf2rad`'s `object`).
    fn object(st: &State) -> String {
        let mut s = String::new();
        for o in &st.objects {
            s.push_str(o);
            s.push('.');
        }
        s
    }

    /// The current material's name, writing its definition when it changed.
    fn material<'s>(&mut self, st: &'s State) -> Result<&'s str, MgfError> {
        let name = st.materials.current_name().unwrap_or("mat");
        let m = st.material();
        if self.written.get(name) == Some(&m.clock) {
            return Ok(name);
        }
        let text = material_text(m, name, &self.opts)?;
        // every word but the name (an MGF name such as `inf` may read as a number) is a
        // keyword or a number
        let nums: Vec<f64> = text
            .split_whitespace()
            .filter(|w| *w != name)
            .filter_map(|w| w.parse::<f64>().ok())
            .collect();
        finite(&nums)?;
        if self.separate_materials {
            self.materials.push_str(&text);
        } else {
            self.geometry.push_str(&text);
        }
        self.written.insert(name.to_string(), m.clock);
        Ok(name)
    }

    fn face(&mut self, st: &State, args: &[&str]) -> Result<(), MgfError> {
        let x = st.transform();
        let mut reverse = x.reverses();
        let mut verts = Vec::with_capacity(args.len() - 1);
        for a in &args[1..] {
            verts.push(*st.vertex(a).ok_or(ErrorKind::Undefined)?);
        }
        let mat = self.material(st)?;
        if verts.len() <= 4 && verts.iter().all(|v| v.has_normal()) {
            let f = flatness(
                [verts[0].p, verts[1].p, verts[2].p],
                [verts[0].n, verts[1].n, verts[2].n],
            );
            match f {
                Flatness::Degenerate => return Ok(()),
                Flatness::ReversedFlat => reverse = !reverse,
                Flatness::Flat => {}
                Flatness::Bent | Flatness::ReversedBent => {
                    let inv = reverse ^ (f == Flatness::ReversedBent);
                    self.smooth_triangle(st, mat, [verts[0], verts[1], verts[2]], inv)?;
                    if verts.len() == 4 {
                        self.smooth_triangle(st, mat, [verts[2], verts[3], verts[0]], inv)?;
                    }
                    return Ok(());
                }
            }
        }
        let n = self.next("f");
        let obj = Self::object(st);
        let _ = writeln!(
            self.geometry,
            "\n{mat} polygon {obj}f{n}\n0\n0\n{}",
            3 * verts.len()
        );
        if reverse {
            verts.reverse();
        }
        let pts: Vec<[f64; 3]> = verts.iter().map(|v| x.point(v.p)).collect();
        finite(pts.as_flattened())?;
        for q in pts {
            v3(&mut self.geometry, q);
        }
        self.polygons += 1;
        Ok(())
    }

    /// A triangle with interpolated vertex normals (`mgf2rad`'s `do_tri`): a `Phong`
    /// texfunc of `tmesh.cal` with the barycentric normal coefficients, then the triangle.
    fn smooth_triangle(
        &mut self,
        st: &State,
        mat: &str,
        mut v: [Vertex; 3],
        inv: bool,
    ) -> Result<(), MgfError> {
        if inv {
            v.swap(0, 2);
        }
        let x = st.transform();
        let p = v.map(|q| x.point(q.p));
        finite(p.as_flattened())?;
        let Some((ax, tm)) = barycentric(p) else {
            return Ok(());
        };
        let n = v.map(|q| x.normal(q.n));
        let _ = writeln!(
            self.geometry,
            "\n{mat} texfunc Phong\n4 dx dy dz tmesh.cal\n0\n10\t{ax}"
        );
        for i in 0..3 {
            let a = n[0][i] - n[2][i];
            let b = n[1][i] - n[2][i];
            let _ = writeln!(
                self.geometry,
                "{:14.8} {:14.8} {:14.8}",
                tm[0][0] * a + tm[1][0] * b,
                tm[0][1] * a + tm[1][1] * b,
                tm[0][2] * a + tm[1][2] * b + n[2][i]
            );
        }
        let k = self.next("t");
        let _ = writeln!(
            self.geometry,
            "\nPhong polygon {}t{k}\n0\n0\n9",
            Self::object(st)
        );
        for q in p {
            v3(&mut self.geometry, q);
        }
        self.polygons += 1;
        Ok(())
    }

    /// `ies FILE [-m MULT] [xf...]` (`mgf2rad`'s `r_ies`): when `ies2rad`'s output
    /// for FILE is there, an `!xform` line placing it with the entity's transform then the
    /// enclosing ones (array instances as `-i` repeats); otherwise a warning and a comment,
    /// as no IES conversion is run here.
    fn ies(&mut self, st: &State, args: &[&str]) -> Result<(), MgfError> {
        let file = args[1];
        let base = file.rsplit('/').next().unwrap_or(file);
        let stem = match base.rfind('.') {
            Some(d) => &base[..d],
            None => base,
        };
        let rad_name = format!("{stem}.rad");
        let dir = self
            .ies_rad_dir
            .clone()
            .unwrap_or_else(|| std::path::PathBuf::from("."));
        // the multiplier was ies2rad's, used when the .rad file was made
        let options = args.get(2) == Some(&"-m");
        let own: Vec<&str> = args[if options { 4 } else { 2 }.min(args.len())..].to_vec();
        if !dir.join(&rad_name).is_file() {
            let w = format!(
                "ies {file}: no {rad_name} here; IES files are not converted by this command \
                 (run `ies2rad{} {file}` in this directory, then translate again); skipped",
                if options { " -m MULT" } else { "" }
            );
            let _ = writeln!(self.geometry, "# {w}");
            self.warnings.push(w);
            return Ok(());
        }
        if options {
            self.warnings.push(format!(
                "ies {file}: -m was for ies2rad when {rad_name} was made; not repeated"
            ));
        }
        let mut line = String::from("\n!xform");
        let obj = Self::object(st);
        if let Some(o) = obj.strip_suffix('.') {
            line.push_str(" -n ");
            line.push_str(o);
        }
        for a in &own {
            line.push(' ');
            line.push_str(a);
        }
        let enclosing = enclosing_xform_args(st);
        if !own.is_empty() && !enclosing.is_empty() {
            line.push_str(" -i 1");
        }
        for a in &enclosing {
            line.push(' ');
            line.push_str(a);
        }
        let _ = writeln!(self.geometry, "{line} {rad_name}");
        Ok(())
    }

    fn sphere(&mut self, st: &State, args: &[&str]) -> Result<(), MgfError> {
        if args.len() != 3 {
            return Err(ErrorKind::ArgCount.into());
        }
        let x = st.transform();
        let c = st.vertex(args[1]).ok_or(ErrorKind::Undefined)?;
        let r = x.length(flt(args[2])?);
        if r == 0.0 {
            // (the parser's own reduction refuses it too)
            return Err(ErrorKind::IllegalValue.into());
        }
        finite(&[x.point(c.p).as_slice(), &[r]].concat())?;
        let mat = self.material(st)?;
        let n = self.next("s");
        let ty = if r < 0.0 { "bubble" } else { "sphere" };
        let c = x.point(c.p);
        let _ = writeln!(
            self.geometry,
            "\n{mat} {ty} {}s{n}\n0\n0\n4 {} {} {} {}",
            Self::object(st),
            fmt_exact(c[0]),
            fmt_exact(c[1]),
            fmt_exact(c[2]),
            fmt_exact(r.abs())
        );
        Ok(())
    }

    fn cylinder(&mut self, st: &State, args: &[&str]) -> Result<(), MgfError> {
        if args.len() != 4 {
            return Err(ErrorKind::ArgCount.into());
        }
        let x = st.transform();
        let a = st.vertex(args[1]).ok_or(ErrorKind::Undefined)?.p;
        let b = st.vertex(args[3]).ok_or(ErrorKind::Undefined)?.p;
        let r = x.length(flt(args[2])?);
        if r == 0.0 {
            return Err(ErrorKind::IllegalValue.into());
        }
        finite(&[x.point(a), x.point(b), [r; 3]].concat())?;
        distinct_ends(x.point(a), x.point(b))?;
        let mat = self.material(st)?;
        let n = self.next("cy");
        let ty = if r < 0.0 { "tube" } else { "cylinder" };
        let _ = writeln!(
            self.geometry,
            "\n{mat} {ty} {}cy{n}\n0\n0\n7",
            Self::object(st)
        );
        v3(&mut self.geometry, x.point(a));
        v3(&mut self.geometry, x.point(b));
        let _ = writeln!(self.geometry, "{}", fmt_exact(r.abs()));
        Ok(())
    }

    fn cone(&mut self, st: &State, args: &[&str]) -> Result<(), MgfError> {
        if args.len() != 5 {
            return Err(ErrorKind::ArgCount.into());
        }
        let x = st.transform();
        let a = st.vertex(args[1]).ok_or(ErrorKind::Undefined)?.p;
        let b = st.vertex(args[3]).ok_or(ErrorKind::Undefined)?.p;
        let mut r1 = x.length(flt(args[2])?);
        let mut r2 = x.length(flt(args[4])?);
        let inverted = if r1 == 0.0 {
            if r2 == 0.0 {
                return Err(ErrorKind::IllegalValue.into());
            }
            r2 < 0.0
        } else {
            if r2 != 0.0 && (r1 < 0.0) != (r2 < 0.0) {
                return Err(ErrorKind::IllegalValue.into());
            }
            r1 < 0.0
        };
        if inverted {
            r1 = -r1;
            r2 = -r2;
        }
        finite(&[x.point(a), x.point(b), [r1, r2, 0.0]].concat())?;
        distinct_ends(x.point(a), x.point(b))?;
        let mat = self.material(st)?;
        let n = self.next("c");
        let ty = if inverted { "cup" } else { "cone" };
        let _ = writeln!(
            self.geometry,
            "\n{mat} {ty} {}c{n}\n0\n0\n8",
            Self::object(st)
        );
        v3(&mut self.geometry, x.point(a));
        v3(&mut self.geometry, x.point(b));
        let _ = writeln!(self.geometry, "{} {}", fmt_exact(r1), fmt_exact(r2));
        Ok(())
    }

    fn ring(&mut self, st: &State, args: &[&str]) -> Result<(), MgfError> {
        if args.len() != 4 {
            return Err(ErrorKind::ArgCount.into());
        }
        let x = st.transform();
        let c = *st.vertex(args[1]).ok_or(ErrorKind::Undefined)?;
        if !c.has_normal() {
            return Err(ErrorKind::IllegalValue.into());
        }
        let r1 = x.length(flt(args[2])?);
        let r2 = x.length(flt(args[3])?);
        if r1 < 0.0 || r2 <= r1 {
            return Err(ErrorKind::IllegalValue.into());
        }
        finite(&[x.point(c.p), x.normal(c.n), [r1, r2, 0.0]].concat())?;
        let mat = self.material(st)?;
        let n = self.next("r");
        let _ = writeln!(
            self.geometry,
            "\n{mat} ring {}r{n}\n0\n0\n8",
            Self::object(st)
        );
        v3(&mut self.geometry, x.point(c.p));
        v3(&mut self.geometry, x.normal(c.n));
        let _ = writeln!(self.geometry, "{} {}", fmt_exact(r1), fmt_exact(r2));
        Ok(())
    }
}

impl Handler for ToRad {
    fn supports(&self, e: Entity) -> bool {
        // objects are taken (and ignored: the state tracks them) so that `xf -a` array
        // instances get their `a<i>.<j>` object names, as in mgf2rad
        matches!(
            e,
            Entity::Comment
                | Entity::Object
                | Entity::Face
                | Entity::Sph
                | Entity::Cyl
                | Entity::Cone
                | Entity::Ring
                | Entity::Ies
        )
    }

    fn entity(&mut self, st: &State, e: Entity, args: &[&str]) -> Result<(), MgfError> {
        match e {
            Entity::Comment => {
                let first = args[0].trim_start_matches('#');
                self.geometry.push('#');
                for a in std::iter::once(first)
                    .filter(|s| !s.is_empty())
                    .chain(args[1..].iter().copied())
                {
                    self.geometry.push(' ');
                    self.geometry.push_str(a);
                }
                self.geometry.push('\n');
                Ok(())
            }
            Entity::Face => self.face(st, args),
            Entity::Sph => self.sphere(st, args),
            Entity::Cyl => self.cylinder(st, args),
            Entity::Cone => self.cone(st, args),
            Entity::Ring => self.ring(st, args),
            Entity::Ies => self.ies(st, args),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_written_as_fmt_exact() {
        for x in [0.0, -1.5, 0.1 + 0.2, 3e-9, 2e17, -7.25e300] {
            let mut s = String::new();
            push_exact(&mut s, x);
            assert_eq!(s, fmt_exact(x));
        }
    }
}
