//! Line reading: physical lines joined by backslash-newline continuations into one logical
//! entity line of at most [`MAX_LINE`] bytes, with line numbers and seekable byte offsets (the
//! parser re-reads the body of an `xf -a` array, as `mg_fgetpos`/`mg_fgoto` do).

use super::error::{ErrorKind, MgfError, Result};
use std::io::{BufRead, Seek, SeekFrom};

/// Longest logical line, continuations included (`MG_MAXLINE`).
pub const MAX_LINE: usize = 4096;

/// Anything the parser can read from (sent to the read-ahead thread, hence `Send`).
pub trait Source: BufRead + Seek + Send {}
impl<T: BufRead + Seek + Send> Source for T {}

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
    raw: Vec<u8>,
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
            raw: Vec::new(),
        }
    }

    /// The source back, for reading on from [`LineReader::pos`].
    pub fn into_source(self) -> Box<dyn Source> {
        self.src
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
        self.append_line(out)
    }

    /// [`LineReader::next_line`] appending to `out` instead of replacing it.
    pub fn append_line(&mut self, out: &mut String) -> Result<Option<usize>> {
        let mut raw = std::mem::take(&mut self.raw);
        raw.clear();
        let r = self.append_raw(&mut raw);
        // invalid UTF-8 is replaced as it would be piece by piece: the pieces of a
        // continued line are joined by a space, which no sequence can span
        match std::str::from_utf8(&raw) {
            Ok(s) => out.push_str(s),
            Err(_) => out.push_str(&String::from_utf8_lossy(&raw)),
        }
        self.raw = raw;
        r
    }

    /// [`LineReader::append_line`] as raw bytes, not checked for UTF-8 (the caller checks
    /// a whole batch of lines at once).
    pub fn append_raw(&mut self, out: &mut Vec<u8>) -> Result<Option<usize>> {
        let first = self.pos.lineno + 1;
        let mut total = 0usize;
        let mut any = false;
        loop {
            // usually the whole physical line is in the read buffer: take it from there
            let avail = self
                .src
                .fill_buf()
                .map_err(|e| MgfError::with_text(ErrorKind::Io, e.to_string()))?;
            if let Some(i) = memchr::memchr(b'\n', avail) {
                let n = i + 1;
                if total + n <= MAX_LINE {
                    let continued = append_body(&avail[..n], true, out);
                    self.src.consume(n);
                    self.pos.offset += n as u64;
                    self.pos.lineno += 1;
                    total += n;
                    any = true;
                    if !continued {
                        return Ok(Some(first));
                    }
                    out.push(b' ');
                    continue;
                }
            }
            // else gather it across buffer refills
            let ended = self.physical(total, first)?;
            let n = self.phys.len();
            if n == 0 {
                return Ok(if any { Some(first) } else { None });
            }
            any = true;
            total += n;
            if !append_body(&self.phys, ended, out) {
                return Ok(Some(first));
            }
            out.push(b' ');
        }
    }

    /// Reads one physical line, its newline included, into `phys` (empty at the end of the
    /// input); `total` bytes of the logical line were read before it. Returns whether it
    /// ended with a newline. Fails with `LineTooLong` as soon as the logical line passes
    /// [`MAX_LINE`] bytes, so that memory stays bounded.
    fn physical(&mut self, total: usize, first: usize) -> Result<bool> {
        self.phys.clear();
        loop {
            let avail = self
                .src
                .fill_buf()
                .map_err(|e| MgfError::with_text(ErrorKind::Io, e.to_string()))?;
            if avail.is_empty() {
                return Ok(false);
            }
            let (take, ended) = match memchr::memchr(b'\n', avail) {
                Some(i) => (i + 1, true),
                None => (avail.len(), false),
            };
            self.phys.extend_from_slice(&avail[..take]);
            self.src.consume(take);
            self.pos.offset += take as u64;
            if ended {
                self.pos.lineno += 1;
            }
            if total + self.phys.len() > MAX_LINE {
                let shown: String =
                    String::from_utf8_lossy(&self.phys[..self.phys.len().min(60)]).into_owned();
                return Err(MgfError {
                    line: first,
                    ..MgfError::with_text(ErrorKind::LineTooLong, format!("{shown}..."))
                });
            }
            if ended {
                return Ok(true);
            }
        }
    }
}

/// Appends a physical line to `out`, less its newline (and a carriage return before it) and
/// a continuation backslash; returns whether the line was continued.
fn append_body(phys: &[u8], ended: bool, out: &mut Vec<u8>) -> bool {
    let mut body = phys;
    if ended {
        body = &body[..body.len() - 1];
        if body.last() == Some(&b'\r') {
            body = &body[..body.len() - 1];
        }
    }
    let continued = ended && body.last() == Some(&b'\\');
    if continued {
        body = &body[..body.len() - 1];
    }
    out.extend_from_slice(body);
    continued
}

/// Splits a line into its words at ASCII white space, into `toks` (cleared first).
pub fn split_words<'a>(line: &'a str, toks: &mut Tokens<'a>) {
    toks.clear();
    let b = line.as_bytes();
    let mut i = 0;
    while i < b.len() {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if i == b.len() {
            break;
        }
        let s = i;
        while i < b.len() && !b[i].is_ascii_whitespace() {
            i += 1;
        }
        toks.push(&line[s..i]);
    }
}

/// The byte ranges of the words of `text[from..]` (split as [`split_words`] does),
/// appended to `out`.
pub fn word_spans(text: &[u8], from: usize, out: &mut Vec<(usize, usize)>) {
    let b = text;
    let mut i = from;
    while i < b.len() {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if i == b.len() {
            break;
        }
        let s = i;
        while i < b.len() && !b[i].is_ascii_whitespace() {
            i += 1;
        }
        out.push((s, i));
    }
}

/// The words of one entity line, kept on the stack for the usual short lines.
pub type Tokens<'a> = smallvec::SmallVec<[&'a str; 24]>;

/// Is `s` an integer (`isint`)?
pub fn is_int(s: &str) -> bool {
    let t = s.strip_prefix(['+', '-']).unwrap_or(s);
    !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit())
}

/// Is `s` a floating-point number (`isflt`)? Finite values only.
pub fn is_flt(s: &str) -> bool {
    parse_flt(s).is_some()
}

/// Powers of ten that are exact in an `f64`.
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// The value of a floating-point argument (`isflt` then `atof`), None when `s` is not one.
/// Plain decimals of at most 15 digits take a fast exact path (an exact integer over an
/// exact power of ten, one correctly rounded division, the same value `str::parse` gives);
/// anything else goes through `str::parse`.
pub fn parse_flt(s: &str) -> Option<f64> {
    parse_flt_bytes(s.as_bytes())
}

/// [`parse_flt`] of the bytes of a word (None when they are not a number).
pub fn parse_flt_bytes(b: &[u8]) -> Option<f64> {
    let (neg, digits) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        Some(b'+') => (false, &b[1..]),
        _ => (false, b),
    };
    let n = digits.len();
    if n <= 16 {
        // digits, then optionally a point and more digits: at most 16 digits in all, so
        // the integer `m` cannot overflow
        let mut m: u64 = 0;
        let mut i = 0;
        while i < n && digits[i].is_ascii_digit() {
            m = m * 10 + u64::from(digits[i] - b'0');
            i += 1;
        }
        let mut nd = i;
        let mut k = 0;
        if i < n && digits[i] == b'.' {
            i += 1;
            let s = i;
            while i < n && digits[i].is_ascii_digit() {
                m = m * 10 + u64::from(digits[i] - b'0');
                i += 1;
            }
            k = i - s;
            nd += k;
        }
        if i == n && nd > 0 && nd <= 15 {
            let v = m as f64 / POW10[k];
            return Some(if neg { -v } else { v });
        }
    }
    let ok_chars = b
        .iter()
        .all(|c| c.is_ascii_digit() || matches!(c, b'+' | b'-' | b'.' | b'e' | b'E'));
    if !ok_chars {
        return None;
    }
    let s = std::str::from_utf8(b).ok()?;
    s.parse::<f64>().ok().filter(|v| v.is_finite())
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
    parse_flt(s).ok_or(ErrorKind::ArgType)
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
    let mut out = String::with_capacity(24);
    push_g12(&mut out, x);
    out
}

/// A fixed buffer for one formatted number (no allocation).
struct NumberText {
    bytes: [u8; 40],
    len: usize,
}

impl std::fmt::Write for NumberText {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        if end > self.bytes.len() {
            return Err(std::fmt::Error);
        }
        self.bytes[self.len..end].copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

/// Appends `%.12g` of `x` to `out` (see [`fmt_g12`]): one exact formatting to 12
/// significant digits into a stack buffer, then the `%g` layout by hand.
pub fn push_g12(out: &mut String, x: f64) {
    use std::fmt::Write;
    if x == 0.0 || !x.is_finite() {
        if x.is_finite() {
            out.push('0');
        } else {
            let _ = write!(out, "{x}");
        }
        return;
    }
    let mut sci = NumberText {
        bytes: [0; 40],
        len: 0,
    };
    if write!(sci, "{:.11e}", x.abs()).is_err() {
        // Cannot happen (at most 18 bytes); the general path keeps it exact anyway.
        let _ = write!(out, "{x:e}");
        return;
    }
    let text = &sci.bytes[..sci.len];
    // "d.ddddddddddde[-]x": 12 digits, then the exponent.
    let e_at = text.iter().position(|&b| b == b'e').unwrap_or(text.len());
    // The mantissa is one digit, the point, eleven digits.
    let mut digits = [b'0'; 12];
    if e_at == 13 {
        digits[0] = text[0];
        digits[1..].copy_from_slice(&text[2..13]);
    }
    let exp: i32 = std::str::from_utf8(&text[(e_at + 1).min(text.len())..])
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    // Significant digits without trailing zeros (at least one).
    let sig = digits.iter().rposition(|&b| b != b'0').map_or(1, |k| k + 1);
    // ASCII digits, so the conversion cannot fail.
    let push_digits =
        |out: &mut String, d: &[u8]| out.push_str(std::str::from_utf8(d).unwrap_or(""));
    if x < 0.0 {
        out.push('-');
    }
    if !(-5..12).contains(&exp) {
        out.push(digits[0] as char);
        if sig > 1 {
            out.push('.');
            push_digits(out, &digits[1..sig]);
        }
        out.push('e');
        out.push(if exp < 0 { '-' } else { '+' });
        if exp.abs() < 10 {
            out.push('0');
        }
        let _ = write!(out, "{}", exp.abs());
    } else if exp >= 0 {
        let int_len = exp as usize + 1;
        push_digits(out, &digits[..int_len]);
        if sig > int_len {
            out.push('.');
            push_digits(out, &digits[int_len..sig]);
        }
    } else {
        out.push_str("0.");
        for _ in 0..(-exp - 1) {
            out.push('0');
        }
        push_digits(out, &digits[..sig]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The straightforward `%.12g` (format, split, rebuild) the fast writer replaced.
    fn reference_g12(x: f64) -> String {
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

    proptest::proptest! {
        #[test]
        fn g12_equals_the_reference_layout(bits in proptest::num::u64::ANY, k in -40i32..40, m in 0.0f64..10.0) {
            let x = f64::from_bits(bits);
            proptest::prop_assert_eq!(fmt_g12(x), reference_g12(x));
            let y = m * 10f64.powi(k);
            proptest::prop_assert_eq!(fmt_g12(y), reference_g12(y));
            proptest::prop_assert_eq!(fmt_g12(-y), reference_g12(-y));
        }
    }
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
    fn fast_floats_match_std() {
        let mut cases: Vec<String> = [
            "0",
            "-0",
            "+1",
            "1.",
            ".5",
            "-.5",
            "0.1",
            "123456789012345",
            "1234567890123456",
            "0.000000000000001",
            "-99.9995",
            "3.14159265358979",
            "1e3",
            "1.5E-3",
            ".",
            "-",
            "+",
            "",
            "1.2.3",
            "1-2",
            "inf",
            "nan",
            "0x10",
            "1e400",
            "12a",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let mut x: u64 = 12345;
        for _ in 0..20000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let digits = format!("{}", x >> (x % 40));
            let cut = (x as usize / 7) % (digits.len() + 1);
            let sign = ["", "-", "+"][(x as usize / 3) % 3];
            cases.push(format!("{sign}{}.{}", &digits[..cut], &digits[cut..]));
            cases.push(format!("{sign}{digits}"));
        }
        for s in &cases {
            let ok = s
                .bytes()
                .all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E'));
            let want = if ok {
                s.parse::<f64>().ok().filter(|v| v.is_finite())
            } else {
                None
            };
            let got = parse_flt(s);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{s}");
        }
    }

    #[test]
    fn words() {
        let mut t = Tokens::new();
        split_words("  f a\tb  c\r ", &mut t);
        assert_eq!(t.as_slice(), ["f", "a", "b", "c"]);
        split_words(" \t", &mut t);
        assert!(t.is_empty());
    }

    #[test]
    fn types() {
        assert!(is_int("-12") && !is_int("1.5") && !is_int(""));
        assert!(is_flt("1.5e3") && is_flt("-.5") && !is_flt("abc") && !is_flt("inf"));
        assert!(is_name("v1") && !is_name("1v") && !is_name(""));
    }
}
