//! Radiance view parameters: the `VIEW=` header line and the `-vt? -vp -vd -vu -vh -vv
//! -vs -vl -vo -va` options (seed App. A, "rendering"), and the ray through any point
//! of the image plane for each of Radiance's six projections.
//!
//! Image-plane coordinates are Radiance's: `(x, y)` in `[0, 1]²` with `x` to the right
//! and `y` *up* from the bottom edge, before the `-vs`/`-vl` shifts.

use crate::error::{ErrorKind, ImageError, Position, Result};
use std::path::Path;

/// Projection type (`-vt?`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewType {
    /// `-vtv`: linear perspective.
    Perspective,
    /// `-vtl`: parallel (orthographic); `-vh`/`-vv` are world sizes.
    Parallel,
    /// `-vth`: hemispherical fisheye (orthographic projection of the hemisphere).
    Hemispherical,
    /// `-vta`: angular (equidistant) fisheye.
    Angular,
    /// `-vtc`: cylindrical panorama.
    Cylindrical,
    /// `-vts`: planisphere (stereographic) fisheye.
    Planisphere,
}

impl ViewType {
    /// The option letter (`v`, `l`, `h`, `a`, `c`, `s`).
    pub fn letter(self) -> char {
        match self {
            ViewType::Perspective => 'v',
            ViewType::Parallel => 'l',
            ViewType::Hemispherical => 'h',
            ViewType::Angular => 'a',
            ViewType::Cylindrical => 'c',
            ViewType::Planisphere => 's',
        }
    }

    /// The type for an option letter.
    pub fn from_letter(c: char) -> Option<ViewType> {
        Some(match c {
            'v' => ViewType::Perspective,
            'l' => ViewType::Parallel,
            'h' => ViewType::Hemispherical,
            'a' => ViewType::Angular,
            'c' => ViewType::Cylindrical,
            's' => ViewType::Planisphere,
            _ => return None,
        })
    }
}

/// View parameters as the user gives them (Radiance's `VIEW` struct before `setview`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Projection.
    pub kind: ViewType,
    /// Eye point (`-vp`).
    pub point: [f64; 3],
    /// View direction (`-vd`); its length is the focal distance.
    pub direction: [f64; 3],
    /// Up vector (`-vu`).
    pub up: [f64; 3],
    /// Horizontal size in degrees (world units for parallel views), `-vh`.
    pub horiz: f64,
    /// Vertical size, `-vv`.
    pub vert: f64,
    /// Horizontal image shift in image widths, `-vs`.
    pub shift: f64,
    /// Vertical image lift in image heights, `-vl`.
    pub lift: f64,
    /// Fore clipping distance, `-vo`.
    pub fore: f64,
    /// Aft clipping distance (0: none), `-va`.
    pub aft: f64,
}

impl Default for View {
    /// Radiance's standard view: `-vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 45 -vv 45`.
    fn default() -> View {
        View {
            kind: ViewType::Perspective,
            point: [0.0; 3],
            direction: [0.0, 1.0, 0.0],
            up: [0.0, 0.0, 1.0],
            horiz: 45.0,
            vert: 45.0,
            shift: 0.0,
            lift: 0.0,
            fore: 0.0,
            aft: 0.0,
        }
    }
}

/// The start of a view file: all of a text file (up to 1 MiB), and no more than the
/// header of a picture (reading stops at the header's blank line, so a large picture
/// costs only its header).
pub fn read_view_file(path: &Path) -> Result<Vec<u8>> {
    use std::io::{BufRead, Read};
    const MAX_HEADER: u64 = 1 << 20;
    let open = std::fs::File::open(path).map_err(|e| ImageError::io(&e).in_file(path))?;
    let mut r = std::io::BufReader::new(open).take(MAX_HEADER);
    let mut bytes = Vec::new();
    loop {
        let n = r
            .read_until(b'\n', &mut bytes)
            .map_err(|e| ImageError::io(&e).in_file(path))?;
        if n == 0 || (bytes.starts_with(b"#?") && bytes.ends_with(b"\n\n")) {
            return Ok(bytes);
        }
    }
}

fn view_error(message: String) -> ImageError {
    ImageError::new(ErrorKind::Malformed, message, Position::None)
}

fn parse_numbers<const N: usize>(option: &str, args: &[&str]) -> Result<[f64; N]> {
    if args.len() < N {
        return Err(view_error(format!(
            "view option {option} needs {N} number(s), got {}",
            args.len()
        )));
    }
    let mut out = [0.0; N];
    for (o, a) in out.iter_mut().zip(args) {
        *o = a
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                view_error(format!(
                    "view option {option}: '{a}' is not a finite number"
                ))
            })?;
    }
    Ok(out)
}

impl View {
    /// Apply one view option at the start of `args` (`-vtv`, `-vp x y z`, ...).
    /// Returns how many words it used, or `None` when `args[0]` is not a view option.
    pub fn apply_option(&mut self, args: &[&str]) -> Result<Option<usize>> {
        let Some(opt) = args.first() else {
            return Ok(None);
        };
        let rest = &args[1..];
        let Some(tail) = opt.strip_prefix("-v") else {
            return Ok(None);
        };
        let mut chars = tail.chars();
        let Some(letter) = chars.next() else {
            return Ok(None);
        };
        let extra = chars.as_str();
        match letter {
            't' => {
                let mut c = extra.chars();
                let (Some(t), None) = (c.next(), c.next()) else {
                    return Err(view_error(format!("bad view type option '{opt}'")));
                };
                self.kind = ViewType::from_letter(t)
                    .ok_or_else(|| view_error(format!("unknown view type '-vt{t}'")))?;
                Ok(Some(1))
            }
            _ if !extra.is_empty() => Ok(None),
            'p' => {
                self.point = parse_numbers::<3>(opt, rest)?;
                Ok(Some(4))
            }
            'd' => {
                self.direction = parse_numbers::<3>(opt, rest)?;
                Ok(Some(4))
            }
            'u' => {
                self.up = parse_numbers::<3>(opt, rest)?;
                Ok(Some(4))
            }
            'h' | 'v' | 's' | 'l' | 'o' | 'a' => {
                let [v] = parse_numbers::<1>(opt, rest)?;
                match letter {
                    'h' => self.horiz = v,
                    'v' => self.vert = v,
                    's' => self.shift = v,
                    'l' => self.lift = v,
                    'o' => self.fore = v,
                    _ => self.aft = v,
                }
                Ok(Some(2))
            }
            _ => Ok(None),
        }
    }

    /// Apply every view option found in a word list (a `VIEW=` value or a command
    /// line); other words are skipped, as Radiance's `sscanview` does. Returns the
    /// number of view options applied.
    pub fn apply_options(&mut self, words: &[&str]) -> Result<usize> {
        let mut i = 0;
        let mut n = 0;
        while i < words.len() {
            match self.apply_option(&words[i..])? {
                Some(k) => {
                    i += k;
                    n += 1;
                }
                None => i += 1,
            }
        }
        Ok(n)
    }

    /// Apply a view file as Radiance's `-vf` reads one: in a picture (a header opening
    /// with `#?`) only the header is read, up to its blank line, and only its view
    /// lines count (`VIEW=` lines and command lines of rpict, rview, rvu and pinterp,
    /// in order, so the last `VIEW=` wins); any other file is text whose view options
    /// all apply. The pixels of a picture are never read or decoded.
    pub fn apply_view_file(&mut self, bytes: &[u8]) -> Result<usize> {
        if !bytes.starts_with(b"#?") {
            let text = String::from_utf8_lossy(bytes);
            let words: Vec<&str> = text.split_whitespace().collect();
            return self.apply_options(&words);
        }
        let end = bytes
            .windows(2)
            .position(|w| w == b"\n\n")
            .map_or(bytes.len(), |i| i + 1);
        let header = String::from_utf8_lossy(&bytes[..end]);
        let mut n = 0;
        for line in header.lines() {
            let line = line.trim();
            let words: Vec<&str> = if let Some(v) = line.strip_prefix("VIEW=") {
                v.split_whitespace().collect()
            } else {
                let mut w = line.split_whitespace();
                let program = w.next().unwrap_or("");
                let base = program.rsplit(['/', '\\']).next().unwrap_or(program);
                let base = base.strip_suffix(".exe").unwrap_or(base);
                if !matches!(base, "rpict" | "rview" | "rvu" | "pinterp") {
                    continue;
                }
                w.collect()
            };
            n += self.apply_options(&words)?;
        }
        Ok(n)
    }

    /// Radiance view options as one string (`-vp 1 2 3 -vf room.vf -vh 60`), applied in
    /// order over `base` (the standard view when `None`); `-vf FILE` reads a view file
    /// or a picture's header in place ([`View::apply_view_file`], [`read_view_file`]).
    pub fn from_words(words: &str, base: Option<View>) -> Result<View> {
        let mut view = base.unwrap_or_default();
        let w: Vec<&str> = words.split_whitespace().collect();
        let mut i = 0;
        while i < w.len() {
            if w[i] == "-vf" {
                let file = w
                    .get(i + 1)
                    .ok_or_else(|| view_error("-vf needs a file name".into()))?;
                let bytes = read_view_file(Path::new(file))?;
                view.apply_view_file(&bytes).map_err(|e| e.in_file(file))?;
                i += 2;
                continue;
            }
            match view.apply_option(&w[i..])? {
                Some(k) => i += k,
                None => return Err(view_error(format!("not a view option: {}", w[i]))),
            }
        }
        Ok(view)
    }

    /// Parse a `VIEW=` value (or any text holding view options) over the standard view.
    pub fn parse(text: &str) -> Result<View> {
        let mut v = View::default();
        let words: Vec<&str> = text.split_whitespace().collect();
        v.apply_options(&words)?;
        Ok(v)
    }

    /// The view as Radiance writes it in a `VIEW=` line.
    pub fn to_view_string(&self) -> String {
        let p = self.point;
        let d = self.direction;
        let u = self.up;
        format!(
            "-vt{} -vp {} {} {} -vd {} {} {} -vu {} {} {} -vh {} -vv {} -vo {} -va {} -vs {} -vl {}",
            self.kind.letter(),
            p[0],
            p[1],
            p[2],
            d[0],
            d[1],
            d[2],
            u[0],
            u[1],
            u[2],
            self.horiz,
            self.vert,
            self.fore,
            self.aft,
            self.shift,
            self.lift
        )
    }

    /// Check the parameters and compute the image-plane vectors (Radiance `setview`).
    pub fn projection(&self) -> Result<Projection> {
        const TINY: f64 = 1e-6;
        if self.aft < -TINY || (self.aft > TINY && self.aft <= self.fore) {
            return Err(view_error("illegal fore/aft clipping plane".into()));
        }
        let dir_len = norm(self.direction);
        if dir_len == 0.0 || !dir_len.is_finite() {
            return Err(view_error("zero view direction".into()));
        }
        let vdir = scale(self.direction, 1.0 / dir_len);
        let up_len = norm(self.up);
        if up_len == 0.0 || !up_len.is_finite() {
            return Err(view_error("zero view up vector".into()));
        }
        let vup = scale(self.up, 1.0 / up_len);
        let h = cross(vdir, vup);
        let h_len = norm(h);
        if h_len <= 1e-12 {
            return Err(view_error("view up parallel to view direction".into()));
        }
        let hvec = scale(h, 1.0 / h_len);
        let vvec = cross(hvec, vdir);
        if self.horiz.is_nan() || self.horiz <= TINY {
            return Err(view_error("illegal horizontal view size".into()));
        }
        if self.vert.is_nan() || self.vert <= TINY {
            return Err(view_error("illegal vertical view size".into()));
        }
        let ill_h = || Err(view_error("illegal horizontal view size".into()));
        let ill_v = || Err(view_error("illegal vertical view size".into()));
        let half = |deg: f64| deg.to_radians() / 2.0;
        let (hn, vn) = match self.kind {
            ViewType::Parallel => (self.horiz, self.vert),
            ViewType::Perspective => {
                if self.horiz >= 180.0 - TINY {
                    return ill_h();
                }
                if self.vert >= 180.0 - TINY {
                    return ill_v();
                }
                (2.0 * half(self.horiz).tan(), 2.0 * half(self.vert).tan())
            }
            ViewType::Cylindrical => {
                if self.horiz > 360.0 + TINY {
                    return ill_h();
                }
                if self.vert >= 180.0 - TINY {
                    return ill_v();
                }
                (self.horiz.to_radians(), 2.0 * half(self.vert).tan())
            }
            ViewType::Angular => {
                if self.horiz > 360.0 + TINY {
                    return ill_h();
                }
                if self.vert > 360.0 + TINY {
                    return ill_v();
                }
                (self.horiz.to_radians(), self.vert.to_radians())
            }
            ViewType::Hemispherical => {
                if self.horiz > 180.0 + TINY {
                    return ill_h();
                }
                if self.vert > 180.0 + TINY {
                    return ill_v();
                }
                (2.0 * half(self.horiz).sin(), 2.0 * half(self.vert).sin())
            }
            ViewType::Planisphere => {
                if self.horiz >= 360.0 - TINY {
                    return ill_h();
                }
                if self.vert >= 360.0 - TINY {
                    return ill_v();
                }
                let f = |a: f64| 2.0 * a.sin() / (1.0 + a.cos());
                (f(half(self.horiz)), f(half(self.vert)))
            }
        };
        let (hvec, vvec) = match self.kind {
            ViewType::Angular | ViewType::Planisphere => (hvec, vvec),
            ViewType::Cylindrical => (hvec, scale(vvec, vn)),
            _ => (scale(hvec, hn), scale(vvec, vn)),
        };
        Ok(Projection {
            view: View {
                direction: vdir,
                up: vup,
                ..*self
            },
            hvec,
            vvec,
            h_size: hn,
            v_size: vn,
        })
    }
}

/// A checked view with its image-plane vectors (Radiance's `VIEW` after `setview`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// The view, with unit direction and up vectors.
    pub view: View,
    /// Horizontal image-plane vector (scaled by the plane width where the type does).
    pub hvec: [f64; 3],
    /// Vertical image-plane vector.
    pub vvec: [f64; 3],
    /// Image-plane width: `sqrt(hn2)` in Radiance.
    pub h_size: f64,
    /// Image-plane height: `sqrt(vn2)`.
    pub v_size: f64,
}

impl Projection {
    /// Ray origin and unit direction through image point `(x, y)` (`[0,1]²`, `y` up),
    /// or `None` outside the projection (beyond a fisheye's circle). Radiance `viewray`.
    pub fn ray(&self, x: f64, y: f64) -> Option<([f64; 3], [f64; 3])> {
        let v = &self.view;
        let x = x + v.shift - 0.5;
        let y = y + v.lift - 0.5;
        let d = v.direction;
        let along = |z: f64, x: f64, y: f64| -> [f64; 3] {
            [
                z * d[0] + x * self.hvec[0] + y * self.vvec[0],
                z * d[1] + x * self.hvec[1] + y * self.vvec[1],
                z * d[2] + x * self.hvec[2] + y * self.vvec[2],
            ]
        };
        let from_eye = |dir: [f64; 3]| -> ([f64; 3], [f64; 3]) {
            let o = [
                v.point[0] + v.fore * dir[0],
                v.point[1] + v.fore * dir[1],
                v.point[2] + v.fore * dir[2],
            ];
            let n = norm(dir);
            (o, scale(dir, 1.0 / n))
        };
        match v.kind {
            ViewType::Parallel => {
                let o = [
                    v.point[0] + v.fore * d[0] + x * self.hvec[0] + y * self.vvec[0],
                    v.point[1] + v.fore * d[1] + x * self.hvec[1] + y * self.vvec[1],
                    v.point[2] + v.fore * d[2] + x * self.hvec[2] + y * self.vvec[2],
                ];
                Some((o, d))
            }
            ViewType::Perspective => Some(from_eye(along(1.0, x, y))),
            ViewType::Hemispherical => {
                let z = 1.0 - x * x * self.h_size * self.h_size - y * y * self.v_size * self.v_size;
                if z < 0.0 {
                    return None;
                }
                Some(from_eye(along(z.sqrt(), x, y)))
            }
            ViewType::Cylindrical => {
                let a = x * v.horiz.to_radians();
                Some(from_eye(along(a.cos(), a.sin(), y)))
            }
            ViewType::Angular => {
                let x = x * v.horiz / 180.0;
                let y = y * v.vert / 180.0;
                let r2 = x * x + y * y;
                if r2 > 1.0 {
                    return None;
                }
                let r = r2.sqrt();
                let z = (std::f64::consts::PI * r).cos();
                let k = if r <= 1e-6 {
                    std::f64::consts::PI
                } else {
                    (1.0 - z * z).sqrt() / r
                };
                Some(from_eye(along(z, x * k, y * k)))
            }
            ViewType::Planisphere => {
                let x = x * self.h_size;
                let y = y * self.v_size;
                let r2 = x * x + y * y;
                let z = (1.0 - r2) / (1.0 + r2);
                let k = if r2 <= 1e-12 {
                    std::f64::consts::PI
                } else {
                    ((1.0 - z * z) / r2).sqrt()
                };
                Some(from_eye(along(z, x * k, y * k)))
            }
        }
    }
}

impl Projection {
    /// Where world point `p` appears: its image point (`[0,1]²`, `y` up, as
    /// [`Projection::ray`] takes it) and its distance from the ray origin, or `None`
    /// behind the view (Radiance `viewloc`). Perspective and parallel views only; other
    /// types give `None` (see [`Projection::can_locate`]).
    pub fn locate(&self, p: [f64; 3]) -> Option<([f64; 2], f64)> {
        let v = &self.view;
        let disp = [p[0] - v.point[0], p[1] - v.point[1], p[2] - v.point[2]];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let z = dot(disp, v.direction);
        let (h2, v2) = (self.h_size * self.h_size, self.v_size * self.v_size);
        let (x, y, dist) = match v.kind {
            ViewType::Perspective => {
                if z <= 1e-12 {
                    return None;
                }
                let q = scale(disp, 1.0 / z);
                (
                    dot(q, self.hvec) / h2,
                    dot(q, self.vvec) / v2,
                    norm(disp) - v.fore,
                )
            }
            ViewType::Parallel => (
                dot(disp, self.hvec) / h2,
                dot(disp, self.vvec) / v2,
                z - v.fore,
            ),
            _ => return None,
        };
        if dist <= 0.0 {
            return None;
        }
        Some(([x + 0.5 - v.shift, y + 0.5 - v.lift], dist))
    }

    /// Where a point infinitely far along direction `d` appears (a pixel whose ray met
    /// nothing, as pinterp reprojects them): its image point, or `None` behind the view
    /// or for views other than perspective (a parallel view sees no point at infinity).
    pub fn locate_direction(&self, d: [f64; 3]) -> Option<[f64; 2]> {
        let v = &self.view;
        if v.kind != ViewType::Perspective {
            return None;
        }
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let z = dot(d, v.direction);
        if z <= 1e-12 {
            return None;
        }
        let q = scale(d, 1.0 / z);
        let (h2, v2) = (self.h_size * self.h_size, self.v_size * self.v_size);
        Some([
            dot(q, self.hvec) / h2 + 0.5 - v.shift,
            dot(q, self.vvec) / v2 + 0.5 - v.lift,
        ])
    }

    /// Whether [`Projection::locate`] handles this view type.
    pub fn can_locate(&self) -> bool {
        matches!(self.view.kind, ViewType::Perspective | ViewType::Parallel)
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn scale(v: [f64; 3], k: f64) -> [f64; 3] {
    [v[0] * k, v[1] * k, v[2] * k]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locate_inverts_ray_for_perspective_and_parallel_views() {
        for words in [
            "-vtv -vp 1 2 3 -vd 0.3 1 -0.2 -vu 0 0 1 -vh 60 -vv 40 -vs 0.1 -vl -0.05",
            "-vtl -vp 0 0 0 -vd 0 1 0 -vh 4 -vv 3",
        ] {
            let proj = View::from_words(words, None).unwrap().projection().unwrap();
            for (x, y, t) in [(0.5, 0.5, 2.0), (0.1, 0.9, 5.5), (0.8, 0.2, 0.7)] {
                let (o, d) = proj.ray(x, y).unwrap();
                let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
                let ([u, v], dist) = proj.locate(p).unwrap();
                assert!(
                    (u - x).abs() < 1e-9 && (v - y).abs() < 1e-9,
                    "{words}: {u} {v}"
                );
                assert!((dist - t).abs() < 1e-9, "{words}: {dist} vs {t}");
            }
        }
        let proj = View::default().projection().unwrap();
        assert!(proj.locate([0.0, -1.0, 0.0]).is_none(), "behind the eye");
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    #[test]
    fn view_file_of_a_picture_reads_its_header_view_lines_only() {
        let mut pic = b"#?RADIANCE\nrpict -vth -vp 1 2 3 -x 64 -y 64 -vf old.vf scene.oct\n\
            oconv scene.rad -vp 9 9 9\nVIEW= -vtv -vd 0 1 0 -vh 60\nFORMAT=32-bit_rle_rgbe\n\n\
            -Y 2 +X 2\n"
            .to_vec();
        // Pixel bytes that are not text and hold a view-looking string.
        pic.extend_from_slice(&[0xff, 0xfe, 0x80, 0x02, 0x00]);
        pic.extend_from_slice(b"\nVIEW= -vp 7 7 7\n");
        let mut v = View::default();
        assert_eq!(v.apply_view_file(&pic).unwrap(), 5);
        assert_eq!(
            v.kind,
            ViewType::Perspective,
            "the VIEW line comes after rpict's"
        );
        assert_eq!(
            v.point,
            [1.0, 2.0, 3.0],
            "oconv's words and the pixels are ignored"
        );
        assert_eq!((v.direction, v.horiz), ([0.0, 1.0, 0.0], 60.0));
        // A plain view file applies every option it holds.
        let mut w = View::default();
        assert_eq!(
            w.apply_view_file(b"rview -vtl -vp 0 0 5\n-vv 30\n")
                .unwrap(),
            3
        );
        assert_eq!(
            (w.kind, w.point, w.vert),
            (ViewType::Parallel, [0.0, 0.0, 5.0], 30.0)
        );
        assert!(View::default()
            .apply_view_file(b"VIEW= -vp 1 x 3\n")
            .is_err());
    }

    #[test]
    fn parses_a_view_line_and_writes_it_back() {
        let v =
            View::parse("rpict -vth -vp 1 2 3 -vd 0 0 -1 -vu 0 1 0 -vh 180 -vv 180 -x 5").unwrap();
        assert_eq!(v.kind, ViewType::Hemispherical);
        assert_eq!(v.point, [1.0, 2.0, 3.0]);
        assert_eq!(v.direction, [0.0, 0.0, -1.0]);
        assert_eq!(v.horiz, 180.0);
        let again = View::parse(&v.to_view_string()).unwrap();
        assert_eq!(again, v);
    }

    #[test]
    fn bad_options_are_errors() {
        assert!(View::parse("-vtq").is_err());
        assert!(View::parse("-vp 1 2").is_err());
        assert!(View::parse("-vh abc").is_err());
        assert!(View::parse("-vh nan").is_err());
        let mut v = View::default();
        v.up = v.direction;
        assert!(v.projection().is_err());
        v = View::default();
        v.horiz = 180.0;
        assert!(v.projection().is_err());
    }

    #[test]
    fn perspective_corners_are_at_half_the_view_angle() {
        let v = View {
            horiz: 60.0,
            vert: 40.0,
            ..View::default()
        };
        let p = v.projection().unwrap();
        let (_, centre) = p.ray(0.5, 0.5).unwrap();
        assert!((dot(centre, [0.0, 1.0, 0.0]) - 1.0).abs() < 1e-12);
        let (_, right) = p.ray(1.0, 0.5).unwrap();
        assert!((dot(right, centre).acos().to_degrees() - 30.0).abs() < 1e-9);
        let (_, top) = p.ray(0.5, 1.0).unwrap();
        assert!((dot(top, centre).acos().to_degrees() - 20.0).abs() < 1e-9);
        assert!(top[2] > 0.0, "y is up");
        assert!(
            right[0] > 0.0,
            "x is to the right (-vd 0 1 0, -vu 0 0 1: +X)"
        );
    }

    #[test]
    fn fisheyes_map_the_edge_to_their_angle() {
        for (kind, size) in [
            (ViewType::Angular, 180.0),
            (ViewType::Hemispherical, 180.0),
            (ViewType::Planisphere, 180.0),
            (ViewType::Angular, 300.0),
        ] {
            let v = View {
                kind,
                horiz: size,
                vert: size,
                ..View::default()
            };
            let p = v.projection().unwrap();
            let (_, edge) = p.ray(1.0, 0.5).unwrap();
            let angle = dot(edge, [0.0, 1.0, 0.0])
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            assert!(
                (angle - size / 2.0).abs() < 1e-6,
                "{kind:?} {size}: {angle}"
            );
            // The corner of a hemispherical view, or of an angular one over 254.6°,
            // is outside the circle of directions.
            let outside = kind == ViewType::Hemispherical || size > 255.0;
            assert_eq!(p.ray(1.0, 1.0).is_none(), outside, "{kind:?} {size} corner");
        }
    }

    #[test]
    fn cylindrical_and_parallel_views() {
        let v = View {
            kind: ViewType::Cylindrical,
            horiz: 360.0,
            vert: 90.0,
            ..View::default()
        };
        let p = v.projection().unwrap();
        let (_, back) = p.ray(0.0, 0.5).unwrap();
        assert!((back[1] + 1.0).abs() < 1e-9);
        let par = View {
            kind: ViewType::Parallel,
            horiz: 4.0,
            vert: 2.0,
            ..View::default()
        }
        .projection()
        .unwrap();
        let (o, d) = par.ray(1.0, 1.0).unwrap();
        assert_eq!(d, [0.0, 1.0, 0.0]);
        assert!((o[0] - 2.0).abs() < 1e-12 && (o[2] - 1.0).abs() < 1e-12);
    }
}
