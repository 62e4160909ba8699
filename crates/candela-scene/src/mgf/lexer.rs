//! Line reading: physical lines joined by backslash-newline continuations into one logical
//! entity line of at most [`MAX_LINE`] bytes, with line numbers and seekable byte offsets (the
//! parser re-reads the body of an `xf -a` array, as `mg_fgetpos`/`mg_fgoto` do).

use super::error::{ErrorKind, MgfError, Result};
use std::io::{BufRead, Read, Seek, SeekFrom};

/// Longest logical line, continuations included (`MG_MAXLINE`).
pub const MAX_LINE: usize = 4096;

/// Anything the parser can read from.
pub trait Source: BufRead + Seek {}
impl<T: BufRead + Seek> Source for T {}

/// A position to come back to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pos {
    /// Byte offset of the next physical line.
    pub offset: u64,
    /// Number of physical lines read before it.
    pub lineno: usize,
}

/// Reads logical lines.
pub struct LineReader {
    src: Box<dyn Source>,
    pos: Pos,
    phys: Vec<u8>,
}

impl LineReader {
    /// Wraps a source positioned at its start.
    pub fn new(src: Box<dyn Source>) -> LineReader {
        LineReader {
            src,
            pos: Pos {
                offset: 0,
                lineno: 0,
            },
            phys: Vec::new(),
        }
    }

    /// Where the next line starts.
    pub fn pos(&self) -> Pos {
        self.pos
    }

    /// Goes back to a position from [`LineReader::pos`].
    pub fn seek(&mut self, pos: Pos) -> Result<()> {
        self.src
            .seek(SeekFrom::Start(pos.offset))
            .map_err(|e| MgfError::with_text(ErrorKind::Io, e.to_string()))?;
        self.pos = pos;
        Ok(())
    }

    /// Reads the next logical line into `out` (continuations replaced by a space, the final
    /// newline removed). Returns the 1-based number of its first physical line, or None at the
    /// end. A line longer than [`MAX_LINE`] is an `LineTooLong` error.
    pub fn next_line(&mut self, out: &mut String) -> Result<Option<usize>> {
        out.clear();
        let first = self.pos.lineno + 1;
        let mut total = 0usize;
        let mut any = false;
        loop {
            self.phys.clear();
            let limit = (MAX_LINE + 2 - total.min(MAX_LINE)) as u64;
            let n = (&mut self.src)
                .take(limit)
                .read_until(b'\n', &mut self.phys)
                .map_err(|e| MgfError::with_text(ErrorKind::Io, e.to_string()))?;
            if n == 0 {
                return Ok(if any { Some(first) } else { None });
            }
            any = true;
            self.pos.offset += n as u64;
            let ended = self.phys.last() == Some(&b'\n');
            if ended {
                self.pos.lineno += 1;
            }
            total += n;
            if total > MAX_LINE || (!ended && n as u64 == limit) {
                let shown: String =
                    String::from_utf8_lossy(&self.phys[..self.phys.len().min(60)]).into_owned();
                return Err(MgfError {
                    line: first,
                    ..MgfError::with_text(ErrorKind::LineTooLong, format!("{shown}..."))
                });
            }
            let mut body: &[u8] = &self.phys;
            if ended {
                body = &body[..body.len() - 1];
                if body.last() == Some(&b'\r') {
                    body = &body[..body.len() - 1];
                }
            }
            if ended && body.last() == Some(&b'\\') {
                out.push_str(&String::from_utf8_lossy(&body[..body.len() - 1]));
                out.push(' ');
                continue;
            }
            out.push_str(&String::from_utf8_lossy(body));
            return Ok(Some(first));
        }
    }
}

/// Is `s` an integer (`isint`)?
pub fn is_int(s: &str) -> bool {
    let t = s.strip_prefix(['+', '-']).unwrap_or(s);
    !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit())
}

/// Is `s` a floating-point number (`isflt`)? Finite values only.
pub fn is_flt(s: &str) -> bool {
    let ok_chars = s
        .bytes()
        .all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E'));
    ok_chars && s.parse::<f64>().map(|v| v.is_finite()).unwrap_or(false)
}

/// Is `s` a name (`isname`): a letter then printing non-white characters?
pub fn is_name(s: &str) -> bool {
    let mut b = s.bytes();
    match b.next() {
        Some(c) if c.is_ascii_alphabetic() || c == b'_' => {}
        _ => return false,
    }
    b.all(|c| c.is_ascii_graphic())
}

/// Parses a float argument or fails with `ArgType`.
pub fn flt(s: &str) -> std::result::Result<f64, ErrorKind> {
    if is_flt(s) {
        Ok(s.parse().unwrap_or(0.0))
    } else {
        Err(ErrorKind::ArgType)
    }
}

/// Parses an integer argument or fails with `ArgType`.
pub fn int(s: &str) -> std::result::Result<i64, ErrorKind> {
    if is_int(s) {
        s.parse().map_err(|_| ErrorKind::IllegalValue)
    } else {
        Err(ErrorKind::ArgType)
    }
}

/// The shortest decimal that reads back as the same number (plain between 1e-5 and 1e15,
/// else in exponent form): coordinates a translator writes stay distinct when they were.
pub fn fmt_exact(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if (1e-5..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// `%.12g`, the parser library's `FLTFMT`, used for the numbers of reduced entities.
pub fn fmt_g12(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return if x.is_finite() {
            "0".into()
        } else {
            format!("{x}")
        };
    }
    // one exact formatting to 12 significant digits, then the `%g` layout by hand
    let sci = format!("{:.11e}", x);
    let (mant, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let (neg, mant) = match mant.strip_prefix('-') {
        Some(m) => (true, m),
        None => (false, mant),
    };
    let mut out = String::with_capacity(20);
    if neg {
        out.push('-');
    }
    if !(-5..12).contains(&exp) {
        out.push_str(trim_zeros(mant));
        out.push('e');
        out.push(if exp < 0 { '-' } else { '+' });
        if exp.abs() < 10 {
            out.push('0');
        }
        out.push_str(&exp.abs().to_string());
        return out;
    }
    let digits: Vec<u8> = mant.bytes().filter(|b| b.is_ascii_digit()).collect();
    let mut body = String::with_capacity(24);
    if exp >= 0 {
        let e = exp as usize;
        body.push_str(std::str::from_utf8(&digits[..=e]).unwrap_or("0"));
        body.push('.');
        body.push_str(std::str::from_utf8(&digits[e + 1..]).unwrap_or(""));
    } else {
        body.push_str("0.");
        for _ in 0..(-exp - 1) {
            body.push('0');
        }
        body.push_str(std::str::from_utf8(&digits).unwrap_or(""));
    }
    out.push_str(trim_zeros(&body));
    out
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn reader(s: &str) -> LineReader {
        LineReader::new(Box::new(Cursor::new(s.as_bytes().to_vec())))
    }

    #[test]
    fn exact_numbers_read_back() {
        for x in [
            0.0,
            1.0,
            -2.5,
            0.1 + 0.2,
            1e-7,
            -3.0e-300,
            1.7976931348623157e308,
            123456789.12345679,
            1.0 + 1e-15,
        ] {
            let s = fmt_exact(x);
            assert!(is_flt(&s), "{s}");
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
        assert_eq!(fmt_exact(2.0), "2");
        assert_eq!(fmt_exact(-0.125), "-0.125");
        assert_eq!(fmt_exact(1e20), "1e20");
    }

    #[test]
    fn continuation_and_numbers() {
        let mut r = reader("v a =\np 1 \\\n 2 3\n\nlast");
        let mut s = String::new();
        assert_eq!(r.next_line(&mut s).unwrap(), Some(1));
        assert_eq!(s, "v a =");
        assert_eq!(r.next_line(&mut s).unwrap(), Some(2));
        assert_eq!(
            s.split_whitespace().collect::<Vec<_>>(),
            ["p", "1", "2", "3"]
        );
        assert_eq!(r.next_line(&mut s).unwrap(), Some(4));
        assert_eq!(r.next_line(&mut s).unwrap(), Some(5));
        assert_eq!(s, "last");
        assert_eq!(r.next_line(&mut s).unwrap(), None);
    }

    #[test]
    fn too_long() {
        let long = format!("# {}\n", "x".repeat(5000));
        let mut r = reader(&long);
        let e = r.next_line(&mut String::new()).unwrap_err();
        assert_eq!(e.kind, ErrorKind::LineTooLong);
    }

    #[test]
    fn g12() {
        assert_eq!(fmt_g12(0.5), "0.5");
        assert_eq!(fmt_g12(1.0 / 3.0), "0.333333333333");
        assert_eq!(fmt_g12(-2.0), "-2");
        assert_eq!(fmt_g12(1e-7), "1e-07");
        assert_eq!(fmt_g12(123456.0), "123456");
        assert_eq!(fmt_g12(6.123233995736766e-17), "6.12323399574e-17");
        assert_eq!(fmt_g12(-0.000123456789012345), "-0.000123456789012");
        assert_eq!(fmt_g12(99999999999.9), "99999999999.9");
        assert_eq!(fmt_g12(1e12), "1e+12");
        assert_eq!(fmt_g12(0.951056516295), "0.951056516295");
        assert_eq!(fmt_g12(-1.5e100), "-1.5e+100");
    }

    #[test]
    fn types() {
        assert!(is_int("-12") && !is_int("1.5") && !is_int(""));
        assert!(is_flt("1.5e3") && is_flt("-.5") && !is_flt("abc") && !is_flt("inf"));
        assert!(is_name("v1") && !is_name("1v") && !is_name(""));
    }
}
