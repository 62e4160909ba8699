//! Named and unnamed contexts for colour, material and vertex (`c_hcolor`, `c_hmaterial`,
//! `c_hvertex`), and the object and transform stacks.

use super::error::ErrorKind;
use super::lexer::{flt, int, is_name};
use super::xf::{XfSpec, Xform};
use candela_color::MgfColor;

type R = Result<(), ErrorKind>;

/// A vertex context: point and (possibly zero) normal.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vertex {
    /// Position.
    pub p: [f64; 3],
    /// Surface normal, all zero when none was given.
    pub n: [f64; 3],
    /// Bumped on every change (lets writers notice redefinitions).
    pub clock: u64,
}

impl Vertex {
    /// Has a normal been given?
    pub fn has_normal(&self) -> bool {
        self.n != [0.0; 3]
    }
}

/// A material context (`C_MATERIAL`).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Real part of the index of refraction.
    pub nr: f64,
    /// Imaginary part.
    pub ni: f64,
    /// Two-sided (`sides 2`, the default) or one-sided.
    pub two_sided: bool,
    /// Diffuse reflectance and its colour.
    pub rd: f64,
    pub rd_c: MgfColor,
    /// Diffuse transmittance and its colour.
    pub td: f64,
    pub td_c: MgfColor,
    /// Diffuse emittance, lm/m^2, and its colour.
    pub ed: f64,
    pub ed_c: MgfColor,
    /// Specular reflectance, colour and roughness.
    pub rs: f64,
    pub rs_c: MgfColor,
    pub rs_a: f64,
    /// Specular transmittance, colour and roughness.
    pub ts: f64,
    pub ts_c: MgfColor,
    pub ts_a: f64,
    /// Bumped on every change.
    pub clock: u64,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            nr: 1.0,
            ni: 0.0,
            two_sided: true,
            rd: 0.0,
            rd_c: MgfColor::default(),
            td: 0.0,
            td_c: MgfColor::default(),
            ed: 0.0,
            ed_c: MgfColor::default(),
            rs: 0.0,
            rs_c: MgfColor::default(),
            rs_a: 0.0,
            ts: 0.0,
            ts_c: MgfColor::default(),
            ts_a: 0.0,
            clock: 0,
        }
    }
}

impl Material {
    /// A physically possible material: reflected plus transmitted fraction at most 1
    /// (`MG_EBADMAT` otherwise).
    pub fn check(&self) -> R {
        if self.rd + self.td + self.rs + self.ts > 1.0 + 1e-6 {
            Err(ErrorKind::BadMaterial)
        } else {
            Ok(())
        }
    }
}

/// One level of the transform stack.
#[derive(Debug, Clone)]
pub struct XfLevel {
    /// Arguments as given.
    pub args: Vec<String>,
    /// Parsed spec (None when the client handles `xf` itself).
    pub spec: Option<XfSpec>,
    /// Current array index per dimension.
    pub index: Vec<usize>,
    /// Total transform in effect (this level after the enclosing ones).
    pub total: Xform,
    /// Unique id of this transform (same arguments and index give the same id).
    pub xid: u64,
    /// Where the body starts, to re-read it for the next array instance.
    pub(crate) restart: Option<(usize, super::lexer::Pos)>,
}

/// The Fx hash (as in rustc) of a name: a multiply-rotate per 8 bytes, much cheaper than
/// SipHash for the short context names of MGF files.
fn fx_hash(name: &str) -> u64 {
    const K: u64 = 0x51_7c_c1_b7_27_22_0a_95;
    let mut h: u64 = 0;
    let mut chunks = name.as_bytes().chunks_exact(8);
    for c in &mut chunks {
        let w = u64::from_le_bytes(c.try_into().expect("8 bytes"));
        h = (h.rotate_left(5) ^ w).wrapping_mul(K);
    }
    let mut w = 0u64;
    for (k, &b) in chunks.remainder().iter().enumerate() {
        w |= u64::from(b) << (8 * k);
    }
    (h.rotate_left(5) ^ w ^ name.len() as u64).wrapping_mul(K)
}

/// One named context.
#[derive(Debug, Clone)]
struct Slot<T> {
    name: String,
    hash: u64,
    value: T,
}

/// A named context table with one unnamed current value. Named values live in slots that
/// a redefinition reuses, found through an open-addressing index on their names' hashes;
/// the current one is kept as a slot number, so that changing it (`p`, `n`, `rd` ...)
/// needs no name lookup.
#[derive(Debug, Clone)]
pub struct Table<T> {
    /// Slot number plus one per cell (0: empty); a power of two cells, at most half full.
    cells: Vec<u32>,
    slots: Vec<Slot<T>>,
    current: Option<usize>,
    unnamed: T,
}

impl<T: Clone + Default> Default for Table<T> {
    fn default() -> Self {
        Table {
            cells: Vec::new(),
            slots: Vec::new(),
            current: None,
            unnamed: T::default(),
        }
    }
}

impl<T: Clone + Default> Table<T> {
    /// The current value.
    #[inline]
    pub fn get(&self) -> &T {
        match self.current {
            Some(i) => &self.slots[i].value,
            None => &self.unnamed,
        }
    }
    /// The current value, to change it.
    #[inline]
    pub fn get_mut(&mut self) -> &mut T {
        match self.current {
            Some(i) => &mut self.slots[i].value,
            None => &mut self.unnamed,
        }
    }
    /// Name of the current context (None for the unnamed one).
    pub fn current_name(&self) -> Option<&str> {
        self.current.map(|i| self.slots[i].name.as_str())
    }
    /// A named value.
    #[inline]
    pub fn lookup(&self, name: &str) -> Option<&T> {
        self.find(name, fx_hash(name)).map(|i| &self.slots[i].value)
    }

    /// First cell to probe for `hash` (its high bits, Fibonacci hashing).
    #[inline]
    fn home(&self, hash: u64) -> usize {
        let bits = self.cells.len().trailing_zeros();
        (hash.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> (64 - bits)) as usize
    }

    /// The slot named `name` (whose hash is `hash`).
    #[inline]
    fn find(&self, name: &str, hash: u64) -> Option<usize> {
        if self.cells.is_empty() {
            return None;
        }
        let mask = self.cells.len() - 1;
        let mut i = self.home(hash);
        loop {
            let c = self.cells[i] as usize;
            if c == 0 {
                return None;
            }
            let s = &self.slots[c - 1];
            if s.hash == hash && s.name == name {
                return Some(c - 1);
            }
            i = (i + 1) & mask;
        }
    }

    /// Adds a slot (the name is not in the table yet); returns its number.
    fn insert(&mut self, name: &str, hash: u64) -> usize {
        if (self.slots.len() + 1) * 2 > self.cells.len() {
            let n = (self.cells.len() * 2).max(16);
            self.cells = vec![0; n];
            for k in 0..self.slots.len() {
                let h = self.slots[k].hash;
                self.place(h, k);
            }
        }
        let k = self.slots.len();
        self.slots.push(Slot {
            name: name.to_string(),
            hash,
            value: T::default(),
        });
        self.place(hash, k);
        k
    }

    fn place(&mut self, hash: u64, slot: usize) {
        let mask = self.cells.len() - 1;
        let mut i = self.home(hash);
        while self.cells[i] != 0 {
            i = (i + 1) & mask;
        }
        self.cells[i] = slot as u32 + 1;
    }
    /// Number of named contexts.
    pub fn len(&self) -> usize {
        self.slots.len()
    }
    /// No named contexts?
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The context entity itself: `e`, `e name`, `e name =`, `e name = template`.
    /// `allow_unnamed`: whether `e` alone selects the unnamed default (`c`, `m`; not `v`).
    fn select(&mut self, args: &[&str], allow_unnamed: bool, reset: impl Fn(&mut T, &T)) -> R {
        if args.len() > 4 {
            return Err(ErrorKind::ArgCount);
        }
        if args.len() == 1 {
            if !allow_unnamed {
                return Err(ErrorKind::ArgCount);
            }
            let d = T::default();
            reset(&mut self.unnamed, &d);
            self.current = None;
            return Ok(());
        }
        if !is_name(args[1]) {
            return Err(ErrorKind::IllegalValue);
        }
        let hash = fx_hash(args[1]);
        if args.len() == 2 {
            let i = self.find(args[1], hash).ok_or(ErrorKind::Undefined)?;
            self.current = Some(i);
            return Ok(());
        }
        if args[2] != "=" {
            return Err(ErrorKind::ArgType);
        }
        let template = if args.len() == 4 {
            match self.lookup(args[3]) {
                Some(t) => t.clone(),
                None => return Err(ErrorKind::Undefined),
            }
        } else {
            T::default()
        };
        let i = match self.find(args[1], hash) {
            Some(i) => i,
            None => self.insert(args[1], hash),
        };
        reset(&mut self.slots[i].value, &template);
        self.current = Some(i);
        Ok(())
    }
}

/// Everything the parser knows at a point of the input, offered to handlers.
#[derive(Debug, Clone, Default)]
pub struct State {
    /// Colour contexts.
    pub colors: Table<MgfColor>,
    /// Material contexts.
    pub materials: Table<Material>,
    /// Vertex contexts.
    pub vertices: Table<Vertex>,
    /// Object names, outermost first.
    pub objects: Vec<String>,
    /// Transform stack, outermost first.
    pub xf: Vec<XfLevel>,
    /// Directory of the file being read (what `i` and `ies` paths are relative to).
    pub file_dir: std::path::PathBuf,
    clock: u64,
    pub(crate) face: Vec<Vertex>,
}

impl State {
    /// The current colour.
    pub fn color(&self) -> &MgfColor {
        self.colors.get()
    }
    /// The current material.
    pub fn material(&self) -> &Material {
        self.materials.get()
    }
    /// A vertex by name (`c_getvert`).
    pub fn vertex(&self, name: &str) -> Option<&Vertex> {
        self.vertices.lookup(name)
    }
    /// The vertices of the `f` entity being handled (from the input or from a reduction),
    /// in argument order, looked up once by the parser; handlers of faces can use them
    /// instead of looking each name up again. Empty before the first face.
    pub fn face_vertices(&self) -> &[Vertex] {
        &self.face
    }
    /// The transform in effect.
    pub fn transform(&self) -> Xform {
        self.xf.last().map(|l| l.total).unwrap_or_default()
    }
    /// Id of the transform in effect (0 for none).
    pub fn xid(&self) -> u64 {
        self.xf.last().map(|l| l.xid).unwrap_or(0)
    }

    fn tick(&mut self) -> u64 {
        self.clock += 1;
        self.clock
    }

    /// `c`.
    pub fn color_entity(&mut self, args: &[&str]) -> R {
        self.colors.select(args, true, |c, t| *c = t.clone())
    }

    /// `cxy`, `cspec`, `cct`, `cmix`: change the current colour.
    pub fn color_value(&mut self, args: &[&str]) -> R {
        let new = match args[0] {
            "cxy" => {
                if args.len() != 3 {
                    return Err(ErrorKind::ArgCount);
                }
                let (x, y) = (flt(args[1])?, flt(args[2])?);
                MgfColor::from_cxy(x, y).map_err(|_| ErrorKind::IllegalValue)?
            }
            "cspec" => {
                if args.len() < 4 {
                    return Err(ErrorKind::ArgCount);
                }
                let (a, b) = (int(args[1])?, int(args[2])?);
                let v = args[3..]
                    .iter()
                    .map(|s| flt(s))
                    .collect::<Result<Vec<_>, _>>()?;
                if a <= 0 || b <= a || v.iter().any(|x| *x < 0.0) {
                    return Err(ErrorKind::IllegalValue);
                }
                MgfColor::from_cspec(a as f64, b as f64, &v).map_err(|_| ErrorKind::IllegalValue)?
            }
            "cct" => {
                if args.len() != 2 {
                    return Err(ErrorKind::ArgCount);
                }
                let t = flt(args[1])?;
                MgfColor::from_cct(t).map_err(|_| ErrorKind::IllegalValue)?
            }
            _ => {
                if args.len() < 3 || args.len().is_multiple_of(2) {
                    return Err(ErrorKind::ArgCount);
                }
                let mut parts = Vec::new();
                for pair in args[1..].chunks(2) {
                    let w = flt(pair[0])?;
                    let c = self.colors.lookup(pair[1]).ok_or(ErrorKind::Undefined)?;
                    parts.push((w, c));
                }
                MgfColor::mix(&parts).map_err(|_| ErrorKind::IllegalValue)?
            }
        };
        *self.colors.get_mut() = new;
        Ok(())
    }

    /// `m`.
    pub fn material_entity(&mut self, args: &[&str]) -> R {
        let clock = self.tick();
        self.materials.select(args, true, |m, t| {
            *m = t.clone();
            m.clock = clock;
        })
    }

    /// `ir`, `sides`, `rd`, `td`, `ed`, `rs`, `ts`.
    pub fn material_value(&mut self, args: &[&str]) -> R {
        let color = self.color().clone();
        let clock = self.tick();
        let want = match args[0] {
            "ir" | "rs" | "ts" => 3,
            _ => 2,
        };
        if args.len() != want {
            return Err(ErrorKind::ArgCount);
        }
        let m = self.materials.get_mut();
        match args[0] {
            "sides" => {
                m.two_sided = match int(args[1])? {
                    1 => false,
                    2 => true,
                    _ => return Err(ErrorKind::IllegalValue),
                }
            }
            "ir" => {
                m.nr = flt(args[1])?;
                m.ni = flt(args[2])?;
            }
            key => {
                let v = flt(args[1])?;
                let a = if want == 3 { flt(args[2])? } else { 0.0 };
                let bounded = key != "ed";
                if v < 0.0 || (bounded && v > 1.0) || a < 0.0 {
                    return Err(ErrorKind::IllegalValue);
                }
                match key {
                    "rd" => (m.rd, m.rd_c) = (v, color),
                    "td" => (m.td, m.td_c) = (v, color),
                    "ed" => (m.ed, m.ed_c) = (v, color),
                    "rs" => (m.rs, m.rs_c, m.rs_a) = (v, color, a),
                    _ => (m.ts, m.ts_c, m.ts_a) = (v, color, a),
                }
            }
        }
        m.clock = clock;
        Ok(())
    }

    /// `v`.
    pub fn vertex_entity(&mut self, args: &[&str]) -> R {
        let clock = self.tick();
        self.vertices.select(args, false, |v, t| {
            *v = *t;
            v.clock = clock;
        })
    }

    /// `p` and `n`.
    pub fn vertex_value(&mut self, args: &[&str]) -> R {
        if args.len() != 4 {
            return Err(ErrorKind::ArgCount);
        }
        let mut x = [0.0; 3];
        for k in 0..3 {
            x[k] = flt(args[k + 1])?;
        }
        self.set_vertex_value(args[0] == "p", x);
        Ok(())
    }

    /// Sets the point (`point` true) or the normal of the current vertex, as `p`/`n` do.
    pub fn set_vertex_value(&mut self, point: bool, x: [f64; 3]) {
        let clock = self.tick();
        let v = self.vertices.get_mut();
        if point {
            v.p = x;
        } else {
            // normals are kept unit length (`c_hvertex` normalises them)
            let l = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            v.n = if l > 0.0 { x.map(|c| c / l) } else { x };
        }
        v.clock = clock;
    }

    /// `o`.
    pub fn object_entity(&mut self, args: &[&str]) -> R {
        match args.len() {
            1 => self.objects.pop().map(|_| ()).ok_or(ErrorKind::Context),
            2 => {
                self.objects.push(args[1].to_string());
                Ok(())
            }
            _ => Err(ErrorKind::ArgCount),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_contexts() {
        let mut s = State::default();
        s.vertex_entity(&["v", "a", "="]).unwrap();
        s.vertex_value(&["p", "1", "2", "3"]).unwrap();
        s.vertex_entity(&["v", "b", "=", "a"]).unwrap();
        assert_eq!(s.vertex("b").unwrap().p, [1.0, 2.0, 3.0]);
        s.vertex_value(&["n", "0", "0", "1"]).unwrap();
        assert!(!s.vertex("a").unwrap().has_normal());
        assert!(s.vertex("b").unwrap().has_normal());
        // redefinition resets to the default
        s.vertex_entity(&["v", "b", "="]).unwrap();
        assert_eq!(s.vertex("b").unwrap().p, [0.0; 3]);
        assert_eq!(s.vertex_entity(&["v", "zz"]), Err(ErrorKind::Undefined));
        assert_eq!(s.vertex_entity(&["v"]), Err(ErrorKind::ArgCount));
        assert_eq!(s.vertex_entity(&["v", "a", "+"]), Err(ErrorKind::ArgType));
        assert_eq!(
            s.vertex_entity(&["v", "a", "=", "q"]),
            Err(ErrorKind::Undefined)
        );
    }

    #[test]
    fn many_names() {
        let mut s = State::default();
        for i in 0..5000 {
            let name = format!("v{i}");
            s.vertex_entity(&["v", &name, "="]).unwrap();
            s.vertex_value(&["p", &i.to_string(), "0", "0"]).unwrap();
        }
        assert_eq!(s.vertices.len(), 5000);
        for i in (0..5000).rev() {
            assert_eq!(s.vertex(&format!("v{i}")).unwrap().p[0], i as f64);
        }
        assert!(s.vertex("v5000").is_none() && s.vertex("").is_none());
        // a redefinition reuses the slot
        s.vertex_entity(&["v", "v7", "=", "v9"]).unwrap();
        assert_eq!(s.vertices.len(), 5000);
        assert_eq!(s.vertex("v7").unwrap().p[0], 9.0);
        assert_eq!(s.vertices.current_name(), Some("v7"));
    }

    #[test]
    fn material_and_color() {
        let mut s = State::default();
        s.material_entity(&["m", "red", "="]).unwrap();
        s.color_entity(&["c", "r", "="]).unwrap();
        s.color_value(&["cxy", "0.6", "0.3"]).unwrap();
        s.material_value(&["rd", "0.5"]).unwrap();
        assert!((s.material().rd_c.xy()[0] - 0.6).abs() < 1e-9);
        assert_eq!(
            s.material_value(&["rd", "1.5"]),
            Err(ErrorKind::IllegalValue)
        );
        assert_eq!(
            s.material_value(&["sides", "3"]),
            Err(ErrorKind::IllegalValue)
        );
        assert_eq!(s.material_value(&["rs", "0.1"]), Err(ErrorKind::ArgCount));
        s.material_value(&["td", "0.6"]).unwrap();
        assert_eq!(s.material().check(), Err(ErrorKind::BadMaterial));
        s.color_entity(&["c", "w", "="]).unwrap();
        s.color_value(&["cmix", "1", "r", "1", "w"]).unwrap();
        assert_eq!(
            s.color_value(&["cmix", "1", "nope"]),
            Err(ErrorKind::Undefined)
        );
        s.color_value(&["cct", "3000"]).unwrap();
        s.color_value(&["cspec", "400", "700", "1", "2", "3"])
            .unwrap();
        assert_eq!(s.object_entity(&["o"]), Err(ErrorKind::Context));
    }
}
