//! Transforms (`xf`): rigid motions with uniform scale, composed in argument order, with
//! `-i N` repeats and `-a N` arrays (seed App. B section 2.2.2 and `xf_handler`).

use super::error::ErrorKind;
use super::lexer::{flt, int};

/// An affine transform `p' = R p + t` with `R = scale * rotation (* mirror)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Xform {
    /// Linear part (rows).
    pub m: [[f64; 3]; 3],
    /// Translation.
    pub t: [f64; 3],
    /// Uniform scale factor (absolute value).
    pub scale: f64,
}

impl Default for Xform {
    fn default() -> Self {
        Xform::IDENTITY
    }
}

impl Xform {
    /// No change.
    pub const IDENTITY: Xform = Xform {
        m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
        scale: 1.0,
    };

    /// `self` after `first`: the transform that applies `first`, then `self`.
    pub fn after(&self, first: &Xform) -> Xform {
        let mut m = [[0.0; 3]; 3];
        let mut t = self.t;
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = (0..3).map(|k| self.m[i][k] * first.m[k][j]).sum();
                t[i] += self.m[i][j] * first.t[j];
            }
        }
        Xform {
            m,
            t,
            scale: self.scale * first.scale,
        }
    }

    /// Transforms a point (`xf_xfmpoint`).
    pub fn point(&self, p: [f64; 3]) -> [f64; 3] {
        let v = self.vector(p);
        [v[0] + self.t[0], v[1] + self.t[1], v[2] + self.t[2]]
    }

    /// Transforms a vector, scaled, no translation (`xf_xfmvect`).
    pub fn vector(&self, p: [f64; 3]) -> [f64; 3] {
        let m = &self.m;
        [
            m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2],
            m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2],
            m[2][0] * p[0] + m[2][1] * p[1] + m[2][2] * p[2],
        ]
    }

    /// Rotates a normal, no scale (`xf_rotvect`).
    pub fn normal(&self, n: [f64; 3]) -> [f64; 3] {
        let v = self.vector(n);
        let s = if self.scale != 0.0 { self.scale } else { 1.0 };
        [v[0] / s, v[1] / s, v[2] / s]
    }

    /// Scales a length (`xf_scale`).
    pub fn length(&self, d: f64) -> f64 {
        d * self.scale
    }

    /// Does this transform mirror (reverse face orientation)?
    pub fn reverses(&self) -> bool {
        let m = &self.m;
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        det < 0.0
    }

    fn rot(axis: usize, degrees: f64) -> Xform {
        let (s, c) = degrees.to_radians().sin_cos();
        let (a, b) = match axis {
            0 => (1, 2),
            1 => (2, 0),
            _ => (0, 1),
        };
        let mut x = Xform::IDENTITY;
        x.m[a][a] = c;
        x.m[a][b] = -s;
        x.m[b][a] = s;
        x.m[b][b] = c;
        x
    }

    /// `self` applied `n` times, by repeated squaring: O(log n) products, so that a
    /// `-i 1000000` or the last instances of an `-a 1000000` array cost microseconds (one
    /// product per repeat made `xf -a 1000000 -i 1000000` 10^12 products, and an array's
    /// instances quadratic). Powers of one matrix commute, so only the rounding differs
    /// from the product taken `n` times, and it is smaller.
    fn pow(&self, n: usize) -> Xform {
        let mut r = Xform::IDENTITY;
        let mut base = *self;
        let mut n = n;
        while n > 0 {
            if n & 1 == 1 {
                r = base.after(&r);
            }
            n >>= 1;
            if n > 0 {
                base = base.after(&base);
            }
        }
        r
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Repeat {
    Times(usize),
    Array(usize),
}

/// A parsed `xf` argument list: segments of options, each repeated.
#[derive(Debug, Clone, PartialEq)]
pub struct XfSpec {
    segments: Vec<(Repeat, Xform)>,
    /// Sizes of the `-a` dimensions, in order.
    pub dims: Vec<usize>,
}

/// Largest `-i`/`-a` count we accept, and the largest number of array instances: the
/// product of the `-a` counts of one `xf` and of all the arrays open around it (nested
/// `xf -a` levels multiply the passes over the innermost body, so without the bound on
/// the product six nested `xf -a 1000000` lines in a 100-byte file would ask for 10^36
/// passes). The C library has no bound, but loops that long are a denial of service.
pub const MAX_REPEAT: i64 = 1_000_000;

impl XfSpec {
    /// Parses the arguments after `xf` (`args` excludes the keyword).
    pub fn parse(args: &[&str]) -> Result<XfSpec, ErrorKind> {
        let mut segments = vec![(Repeat::Times(1), Xform::IDENTITY)];
        let mut dims = Vec::new();
        let mut i = 0;
        let need = |i: usize, n: usize| {
            if i + n < args.len() {
                Ok(())
            } else {
                Err(ErrorKind::ArgCount)
            }
        };
        while i < args.len() {
            let op = args[i];
            let step = match op {
                "-t" => {
                    need(i, 3)?;
                    let mut x = Xform::IDENTITY;
                    for k in 0..3 {
                        x.t[k] = flt(args[i + 1 + k])?;
                    }
                    i += 4;
                    Some(x)
                }
                "-rx" | "-ry" | "-rz" => {
                    need(i, 1)?;
                    let axis = (op.as_bytes()[2] - b'x') as usize;
                    let d = flt(args[i + 1])?;
                    i += 2;
                    Some(Xform::rot(axis, d))
                }
                "-s" => {
                    need(i, 1)?;
                    let s = flt(args[i + 1])?;
                    if s == 0.0 {
                        return Err(ErrorKind::IllegalValue);
                    }
                    i += 2;
                    let mut x = Xform::IDENTITY;
                    for k in 0..3 {
                        x.m[k][k] = s;
                    }
                    x.scale = s.abs();
                    Some(x)
                }
                "-mx" | "-my" | "-mz" => {
                    let axis = (op.as_bytes()[2] - b'x') as usize;
                    let mut x = Xform::IDENTITY;
                    x.m[axis][axis] = -1.0;
                    i += 1;
                    Some(x)
                }
                "-i" | "-a" => {
                    need(i, 1)?;
                    let n = int(args[i + 1])?;
                    if !(1..=MAX_REPEAT).contains(&n) || (op == "-i" && n < 0) {
                        return Err(ErrorKind::IllegalValue);
                    }
                    let rep = if op == "-a" {
                        dims.push(n as usize);
                        Repeat::Array(dims.len() - 1)
                    } else {
                        Repeat::Times(n as usize)
                    };
                    segments.push((rep, Xform::IDENTITY));
                    i += 2;
                    None
                }
                _ => return Err(ErrorKind::IllegalValue),
            };
            if let Some(x) = step {
                let last = segments.last_mut().expect("one segment");
                last.1 = x.after(&last.1);
            }
        }
        if dims.iter().map(|&n| n as i64).product::<i64>() > MAX_REPEAT {
            return Err(ErrorKind::IllegalValue);
        }
        Ok(XfSpec { segments, dims })
    }

    /// The number of array instances (the product of the `-a` counts; 1 without arrays).
    pub fn instances(&self) -> i64 {
        self.dims.iter().map(|&n| n as i64).product()
    }

    /// The transform of one array instance (`index[k]` for each `-a` dimension).
    pub fn instance(&self, index: &[usize]) -> Xform {
        let mut total = Xform::IDENTITY;
        for (rep, x) in &self.segments {
            let n = match *rep {
                Repeat::Times(n) => n,
                Repeat::Array(d) => index.get(d).copied().unwrap_or(0),
            };
            total = x.pow(n).after(&total);
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12)
    }

    #[test]
    fn order_of_arguments() {
        let s = XfSpec::parse(&["-t", "1", "0", "0", "-rz", "90"]).unwrap();
        let x = s.instance(&[]);
        // translate first, then rotate: (0,0,0) -> (1,0,0) -> (0,1,0)
        assert!(close(x.point([0.0; 3]), [0.0, 1.0, 0.0]));
        let s = XfSpec::parse(&["-s", "2", "-mx"]).unwrap();
        let x = s.instance(&[]);
        assert!(close(x.point([1.0, 1.0, 1.0]), [-2.0, 2.0, 2.0]));
        assert!(x.reverses());
        assert_eq!(x.length(1.5), 3.0);
    }

    #[test]
    fn arrays_and_repeats() {
        let s = XfSpec::parse(&[
            "-a", "3", "-t", "1", "0", "0", "-i", "2", "-t", "0", "0", "5",
        ])
        .unwrap();
        assert_eq!(s.dims, vec![3]);
        assert!(close(s.instance(&[2]).point([0.0; 3]), [2.0, 0.0, 10.0]));
        assert_eq!(
            XfSpec::parse(&["-t", "1"]).unwrap_err(),
            ErrorKind::ArgCount
        );
        assert_eq!(
            XfSpec::parse(&["-rx", "a"]).unwrap_err(),
            ErrorKind::ArgType
        );
        assert_eq!(XfSpec::parse(&["-q"]).unwrap_err(), ErrorKind::IllegalValue);
        assert_eq!(
            XfSpec::parse(&["-a", "0"]).unwrap_err(),
            ErrorKind::IllegalValue
        );
    }

    #[test]
    fn powers_by_squaring() {
        // the same transform as the product taken n times, to rounding
        let s = XfSpec::parse(&["-rz", "7", "-s", "1.01", "-t", "0.5", "-1", "2"]).unwrap();
        let x = s.instance(&[]);
        for n in [0usize, 1, 2, 3, 5, 8, 13, 64, 100] {
            let mut slow = Xform::IDENTITY;
            for _ in 0..n {
                slow = x.after(&slow);
            }
            let fast = x.pow(n);
            let tol = 1e-12 * (1.0 + slow.scale);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((fast.m[i][j] - slow.m[i][j]).abs() < tol, "n {n}");
                }
                assert!((fast.t[i] - slow.t[i]).abs() < tol * 100.0, "n {n}");
            }
            assert!((fast.scale - slow.scale).abs() < tol, "n {n}");
        }
        // a million repeats and the last instance of a million-array: immediate
        let s = XfSpec::parse(&["-a", "1000000", "-i", "1000000", "-rz", "1"]).unwrap();
        let x = s.instance(&[999_999]);
        assert!(close(x.point([0.0; 3]), [0.0; 3]));
        assert_eq!(s.instances(), 1_000_000);
    }

    #[test]
    fn seed_ring_example() {
        // xf -t 5 0 0 ; xf -rx 180 ; ring at (0,10,0) -> (5,-10,0), normal (0,0,-1)
        let outer = XfSpec::parse(&["-t", "5", "0", "0"]).unwrap().instance(&[]);
        let inner = XfSpec::parse(&["-rx", "180"]).unwrap().instance(&[]);
        let total = outer.after(&inner);
        assert!(close(total.point([0.0, 10.0, 0.0]), [5.0, -10.0, 0.0]));
        assert!(close(total.normal([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0]));
    }
}
