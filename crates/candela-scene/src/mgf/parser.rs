//! The streaming parser: reads lines, keeps contexts, calls the handler for the entities it
//! supports and reduces the others to simpler ones (the `mg_load`/`mg_handle` mechanism).
//! Memory holds the contexts in use and the open include files, never the whole input.

use super::context::{State, XfLevel};
use super::entity::{Entity, COUNT};
use super::error::{ErrorKind, MgfError, Result};
use super::lexer::{fmt_g12, Pos, Source};
use super::readahead::ReadAhead;
use super::reduce;
use super::xf::XfSpec;
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::io::{BufReader, Cursor};
use std::path::{Path, PathBuf};

/// Default subdivisions per quarter circle (`mg_nqcdivs`).
pub const DEFAULT_NQCDIVS: usize = 5;
/// Read buffer per open file: big reads, bounded memory.
const READ_BUFFER: usize = 256 * 1024;
/// Deepest include nesting.
pub const MAX_INCLUDE_DEPTH: usize = 64;

/// Receives entities (the `mg_ehand` table as a trait).
pub trait Handler {
    /// Does the handler take this entity? Unsupported entities are reduced or dropped.
    fn supports(&self, e: Entity) -> bool;
    /// Does the handler take this curved entity (`sph`, `cyl`, `cone`, `ring`, `torus`,
    /// `prism`) in the current contexts, or should it be reduced to faces? Defaults to
    /// [`Handler::supports`]; a renderer that keeps surfaces analytic but needs faces
    /// for, say, emitting materials decides here from `state`'s material.
    fn takes_curved(&self, state: &State, e: Entity) -> bool {
        let _ = state;
        self.supports(e)
    }
    /// A curved entity is about to be reduced to faces (its faces and, for `sph` and
    /// `cyl`, the cones it becomes follow, then [`Handler::reduced`]); `exact_area` is
    /// the area of the exact surface in the file's frame. Nothing by default.
    fn reducing(&mut self, state: &State, e: Entity, exact_area: Option<f64>) {
        let _ = (state, e, exact_area);
    }
    /// The reduction [`Handler::reducing`] announced is over.
    fn reduced(&mut self, e: Entity) {
        let _ = e;
    }
    /// One entity; `args[0]` is the keyword. Contexts in `state` are already updated.
    fn entity(
        &mut self,
        state: &State,
        e: Entity,
        args: &[&str],
    ) -> std::result::Result<(), MgfError>;
}

struct FileCtx {
    name: String,
    dir: PathBuf,
    canon: Option<PathBuf>,
    reader: ReadAhead,
}

/// The parser.
pub struct Parser<H: Handler> {
    /// Contexts.
    pub state: State,
    /// The client.
    pub handler: H,
    /// Subdivisions per quarter circle for curved surfaces.
    pub nqcdivs: usize,
    /// Refuse unknown entities (`mg_uhand = NULL`) instead of counting them.
    pub strict: bool,
    /// Unknown entities seen (`mg_nunknown`).
    pub nunknown: usize,
    /// Entities read from the input, per [`Entity::index`] (not counting reduced ones).
    pub counts: [u64; COUNT],
    /// Version from the last `#?MGF` line.
    pub version: Option<String>,
    files: Vec<FileCtx>,
    pub(crate) warp_cone_ends: bool,
    /// The numbers of the `p` or `n` line being handled, parsed ahead by the reader.
    numbers: Option<[f64; 3]>,
    /// Inside includes the handler takes itself: entities update contexts only.
    muted: usize,
}

impl<H: Handler> Parser<H> {
    /// A parser feeding `handler`.
    pub fn new(handler: H) -> Parser<H> {
        Parser {
            state: State::default(),
            handler,
            nqcdivs: DEFAULT_NQCDIVS,
            strict: false,
            nunknown: 0,
            counts: [0; COUNT],
            version: None,
            files: Vec::new(),
            warp_cone_ends: false,
            numbers: None,
            muted: 0,
        }
    }

    /// Loads a file (`mg_load`).
    pub fn load(&mut self, path: &Path) -> Result<()> {
        self.open(path)?;
        let r = self.run_file(0, self.state.objects.len());
        self.pop_file();
        r
    }

    /// Loads MGF text; includes are relative to the current directory.
    pub fn load_str(&mut self, name: &str, text: &str) -> Result<()> {
        self.push_source(
            name,
            PathBuf::from("."),
            None,
            Box::new(Cursor::new(text.as_bytes().to_vec())),
        );
        let r = self.run_file(0, self.state.objects.len());
        self.pop_file();
        r
    }

    /// Leaves the innermost open file.
    fn pop_file(&mut self) {
        self.files.pop();
        self.state.file_dir = self.files.last().map(|f| f.dir.clone()).unwrap_or_default();
    }

    fn push_source(
        &mut self,
        name: &str,
        dir: PathBuf,
        canon: Option<PathBuf>,
        src: Box<dyn Source>,
    ) {
        self.state.file_dir = dir.clone();
        self.files.push(FileCtx {
            name: name.to_string(),
            dir,
            canon,
            reader: ReadAhead::new(src),
        });
    }

    fn open(&mut self, path: &Path) -> Result<()> {
        let resolved = if path.is_relative() {
            match self.files.last() {
                Some(f) => f.dir.join(path),
                None => path.to_path_buf(),
            }
        } else {
            path.to_path_buf()
        };
        let shown = resolved.display().to_string();
        if self.files.len() >= MAX_INCLUDE_DEPTH {
            return Err(MgfError::with_text(
                ErrorKind::Include,
                format!("{shown}: includes nested too deep"),
            ));
        }
        let file = std::fs::File::open(&resolved)
            .map_err(|e| MgfError::with_text(ErrorKind::NoFile, format!("{shown}: {e}")))?;
        let canon = std::fs::canonicalize(&resolved).ok();
        if canon.is_some() && self.files.iter().any(|f| f.canon == canon) {
            return Err(MgfError::with_text(
                ErrorKind::Include,
                format!("{shown}: includes itself"),
            ));
        }
        let dir = resolved
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        self.push_source(
            &shown,
            dir,
            canon,
            Box::new(BufReader::with_capacity(READ_BUFFER, file)),
        );
        Ok(())
    }

    /// Reads the top file to its end. `extra_xf` levels were pushed for this file by `i`;
    /// `obase` objects were open before them (an `i` array adds an instance object).
    fn run_file(&mut self, extra_xf: usize, obase: usize) -> Result<()> {
        let base = self.state.xf.len() - extra_xf.min(self.state.xf.len());
        let top = self.files.len() - 1;
        loop {
            let batch = match self.files[top].reader.next_batch() {
                Ok(Some(b)) => b,
                Ok(None) => {
                    // end of file: close the levels pushed by `i` (arrays re-read the file)
                    if self.state.xf.len() == base + extra_xf && extra_xf > 0 {
                        self.dispatch(&["xf"]).map_err(|e| self.place(e, 0, ""))?;
                        if self.state.xf.len() == base + extra_xf {
                            continue;
                        }
                    }
                    break;
                }
                Err(e) => return Err(self.place(e, 0, "")),
            };
            let seeks = self.files[top].reader.seeks();
            let mut result = Ok(());
            let all: Vec<&str> = batch.words().collect();
            for k in 0..batch.len() {
                self.files[top].reader.set_pos(&batch, k);
                let (lineno, line, words) = batch.line(k);
                let toks = &all[words];
                if toks.is_empty() {
                    continue;
                }
                self.numbers = batch.numbers(k);
                let r = self.line(toks, line);
                self.numbers = None;
                if let Err(e) = r {
                    result = Err(self.place(e, lineno, line));
                    break;
                }
                if self.files[top].reader.seeks() != seeks {
                    // an array restarted its body: the rest of the batch comes again
                    break;
                }
            }
            self.files[top].reader.recycle(batch);
            result?;
        }
        if self.state.xf.len() != base || self.state.objects.len() < obase {
            let n = self
                .files
                .last()
                .map(|f| f.reader.pos().lineno)
                .unwrap_or(0);
            return Err(self.place(
                MgfError::with_text(ErrorKind::Context, "unbalanced xf at end of file"),
                n,
                "",
            ));
        }
        Ok(())
    }

    fn place(&self, mut e: MgfError, line: usize, text: &str) -> MgfError {
        if e.file.is_empty() {
            if let Some(f) = self.files.last() {
                e.file = f.name.clone();
            }
            if e.line == 0 {
                e.line = line;
            }
            if e.text.is_empty() {
                e.text = text.trim().to_string();
            }
        }
        e
    }

    fn line(&mut self, toks: &[&str], raw: &str) -> Result<()> {
        let kw = toks[0];
        let e = if kw.starts_with('#') {
            Some(Entity::Comment)
        } else {
            Entity::from_name(kw)
        };
        match e {
            Some(e) => {
                self.counts[e.index()] += 1;
                if e == Entity::Comment {
                    let rest = raw.trim_start().trim_start_matches('#').trim_start();
                    if let Some(v) = rest
                        .strip_prefix('?')
                        .map(str::trim_start)
                        .and_then(|r| r.strip_prefix("MGF"))
                    {
                        let v = v.trim().to_string();
                        if v.split('.')
                            .next()
                            .and_then(|m| m.parse::<u32>().ok())
                            .unwrap_or(1)
                            > 2
                        {
                            eprintln!(
                                "candela: warning: MGF version {v} is newer than this parser (2.0)"
                            );
                        }
                        self.version = Some(v);
                    }
                }
                self.dispatch_entity(e, toks)
            }
            None => {
                if self.strict {
                    return Err(ErrorKind::UnknownEntity.into());
                }
                if self.nunknown == 0 {
                    let f = self.files.last().map(|f| f.name.as_str()).unwrap_or("");
                    eprintln!(
                        "candela: warning: {f}: ignoring unknown entity '{kw}' (and any others)"
                    );
                }
                self.nunknown += 1;
                Ok(())
            }
        }
    }

    fn client(&mut self, e: Entity, args: &[&str]) -> Result<()> {
        if self.muted > 0 {
            return Ok(());
        }
        self.handler.entity(&self.state, e, args)
    }

    /// One entity from the input or from a reduction (`mg_handle`).
    pub fn dispatch(&mut self, args: &[&str]) -> Result<()> {
        let e = if args[0].starts_with('#') {
            Entity::Comment
        } else {
            Entity::from_name(args[0]).ok_or(ErrorKind::UnknownEntity)?
        };
        self.dispatch_entity(e, args)
    }

    /// [`Parser::dispatch`] for an entity already looked up (`args[0]` is its keyword).
    fn dispatch_entity(&mut self, e: Entity, args: &[&str]) -> Result<()> {
        let supported = match e {
            Entity::Sph
            | Entity::Cyl
            | Entity::Cone
            | Entity::Ring
            | Entity::Torus
            | Entity::Prism => self.handler.takes_curved(&self.state, e),
            _ => self.handler.supports(e),
        };
        match e {
            Entity::Comment => {}
            Entity::Color => self.state.color_entity(args)?,
            Entity::Cxy | Entity::Cspec | Entity::Cct | Entity::Cmix => {
                self.state.color_value(args)?;
                if !supported {
                    return self.reduce_color(e);
                }
            }
            Entity::Material => self.state.material_entity(args)?,
            Entity::Ir
            | Entity::Sides
            | Entity::Rd
            | Entity::Td
            | Entity::Ed
            | Entity::Rs
            | Entity::Ts => self.state.material_value(args)?,
            Entity::Vertex => self.state.vertex_entity(args)?,
            Entity::Point | Entity::Normal => match self.numbers.take() {
                Some(x) => self.state.set_vertex_value(e == Entity::Point, x),
                None => self.state.vertex_value(args)?,
            },
            Entity::Object => self.state.object_entity(args)?,
            Entity::Xf => return self.xf(args, supported),
            Entity::Include => {
                if supported {
                    if args.len() < 2 {
                        return Err(ErrorKind::ArgCount.into());
                    }
                    self.client(e, args)?;
                    // The handler takes the file's geometry itself (instancing); the file
                    // is still read here, with the handler muted, for the contexts it
                    // leaves behind: materials, colours and vertices an included file
                    // defines stay in force after it.
                    self.muted += 1;
                    let r = self.include(args);
                    self.muted -= 1;
                    return r;
                }
                return self.include(args);
            }
            Entity::Face => {
                if args.len() < 4 {
                    return Err(ErrorKind::ArgCount.into());
                }
                let st = &mut self.state;
                st.face.clear();
                for v in &args[1..] {
                    let v = st.vertices.lookup(v).ok_or(ErrorKind::Undefined)?;
                    st.face.push(*v);
                }
            }
            Entity::FaceHoles => {
                let f = reduce::face_holes(args)?;
                for v in f.iter().skip(1) {
                    if self.state.vertex(v).is_none() {
                        return Err(ErrorKind::Undefined.into());
                    }
                }
                if !supported {
                    let f: Vec<&str> = f.iter().map(String::as_str).collect();
                    return self.dispatch(&f);
                }
            }
            Entity::Ies => {
                reduce::check_ies(args)?;
            }
            Entity::Sph
            | Entity::Cyl
            | Entity::Cone
            | Entity::Ring
            | Entity::Torus
            | Entity::Prism => {
                if !supported {
                    let area = reduce::exact_area(self, e, args);
                    self.handler.reducing(&self.state, e, area);
                    let r = reduce::reduce(self, e, args);
                    self.handler.reduced(e);
                    return r;
                }
                reduce::check(self, e, args)?;
            }
        }
        if supported {
            self.client(e, args)?;
        }
        Ok(())
    }

    fn reduce_color(&mut self, e: Entity) -> Result<()> {
        let c = self.state.color().clone();
        let spectral = c.defined() == candela_color::mgf_color::Defined::Spectrum;
        if e != Entity::Cspec && spectral && self.handler.supports(Entity::Cspec) {
            let s = c.samples();
            let sum: f64 = s.iter().sum();
            let sf = if sum > 0.0 { s.len() as f64 / sum } else { 1.0 };
            let mut out = vec!["cspec".to_string(), "380".into(), "780".into()];
            out.extend(s.iter().map(|v| format!("{:.4}", v * sf)));
            let out: Vec<&str> = out.iter().map(String::as_str).collect();
            return self.client(Entity::Cspec, &out);
        }
        if self.handler.supports(Entity::Cxy) {
            let xy = c.xy();
            let (x, y) = (format!("{:.4}", xy[0]), format!("{:.4}", xy[1]));
            return self.client(Entity::Cxy, &["cxy", &x, &y]);
        }
        Ok(())
    }

    fn include(&mut self, args: &[&str]) -> Result<()> {
        if args.len() < 2 {
            return Err(ErrorKind::ArgCount.into());
        }
        self.open(Path::new(args[1]))?;
        let obase = self.state.objects.len();
        let mut extra = 0;
        if args.len() > 2 {
            let mut xf = vec!["xf"];
            xf.extend_from_slice(&args[2..]);
            if let Err(e) = self.dispatch(&xf) {
                self.pop_file();
                return Err(e);
            }
            extra = 1;
        }
        let r = self.run_file(extra, obase);
        self.pop_file();
        r.map_err(|inner| MgfError {
            inner: Some(Box::new(inner)),
            ..MgfError::with_text(ErrorKind::Include, args[1])
        })
    }

    fn xf(&mut self, args: &[&str], supported: bool) -> Result<()> {
        if args.len() == 1 {
            let level = self.state.xf.pop().ok_or(ErrorKind::Context)?;
            if supported {
                return self.client(Entity::Xf, args);
            }
            let Some(spec) = &level.spec else {
                return Ok(());
            };
            if spec.dims.is_empty() {
                return Ok(());
            }
            if self.handler.supports(Entity::Object) {
                self.state.object_entity(&["o"])?;
                self.client(Entity::Object, &["o"])?;
            }
            // next array instance: odometer, last dimension fastest
            let mut index = level.index.clone();
            let mut k = index.len();
            let more = loop {
                if k == 0 {
                    break false;
                }
                k -= 1;
                index[k] += 1;
                if index[k] < spec.dims[k] {
                    break true;
                }
                index[k] = 0;
            };
            if more {
                if let Some((depth, pos)) = level.restart {
                    let level = self.make_level(
                        level.args.clone(),
                        Some(spec.clone()),
                        index,
                        Some((depth, pos)),
                    );
                    self.state.xf.push(level);
                    self.array_object()?;
                    if let Some(f) = self.files.get_mut(depth) {
                        f.reader.seek(pos)?;
                    }
                }
            }
            return Ok(());
        }
        let owned: Vec<String> = args[1..].iter().map(|s| s.to_string()).collect();
        if supported {
            let level = self.make_level(owned, None, Vec::new(), None);
            self.state.xf.push(level);
            return self.client(Entity::Xf, args);
        }
        let spec = XfSpec::parse(&args[1..])?;
        if !spec.dims.is_empty() {
            // nested arrays multiply the passes over the innermost body: bound the product
            let open: i64 = self
                .state
                .xf
                .iter()
                .filter_map(|l| l.spec.as_ref())
                .map(XfSpec::instances)
                .product();
            if open.saturating_mul(spec.instances()) > super::xf::MAX_REPEAT {
                return Err(ErrorKind::IllegalValue.into());
            }
        }
        let index = vec![0; spec.dims.len()];
        let restart = if spec.dims.is_empty() {
            None
        } else {
            self.files
                .last()
                .map(|f| (self.files.len() - 1, f.reader.pos()))
        };
        let arrays = !spec.dims.is_empty();
        let level = self.make_level(owned, Some(spec), index, restart);
        self.state.xf.push(level);
        if arrays {
            self.array_object()?;
        }
        Ok(())
    }

    fn array_object(&mut self) -> Result<()> {
        if !self.handler.supports(Entity::Object) {
            return Ok(());
        }
        let Some(level) = self.state.xf.last() else {
            return Ok(());
        };
        let mut name = String::from("a");
        for (k, i) in level.index.iter().enumerate() {
            if k > 0 {
                name.push('.');
            }
            name.push_str(&i.to_string());
        }
        self.state.object_entity(&["o", &name])?;
        self.client(Entity::Object, &["o", &name])
    }

    fn make_level(
        &self,
        args: Vec<String>,
        spec: Option<XfSpec>,
        index: Vec<usize>,
        restart: Option<(usize, Pos)>,
    ) -> XfLevel {
        let parent = self.state.transform();
        let mut h = DefaultHasher::new();
        self.state.xid().hash(&mut h);
        args.hash(&mut h);
        index.hash(&mut h);
        let xid = h.finish() | 1;
        let total = match &spec {
            Some(s) => parent.after(&s.instance(&index)),
            None => parent,
        };
        XfLevel {
            args,
            spec,
            index,
            total,
            xid,
            restart,
        }
    }
}

/// `%.12g` as a String argument list helper for reductions.
pub(crate) fn g(x: f64) -> String {
    fmt_g12(x)
}
