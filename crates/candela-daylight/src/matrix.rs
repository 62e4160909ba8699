//! Radiance matrix files (`src/util/cmatrix.c`, `rmatrix.c`): what gendaymtx, rcontrib,
//! rfluxmtx, dctimestep and rmtxop read and write.
//!
//! A file is a Radiance information header — a first line `#?RADIANCE` (any `#?` magic),
//! free lines (the commands that made it), `NROWS=`, `NCOLS=`, `NCOMP=`, `FORMAT=ascii`,
//! `float` or `double`, `BigEndian=1` or `BigEndian=0` for binary data (`fputendian()` in
//! `src/common/header.c`), optionally `EXPOSURE=` — ended by an empty line, then `NROWS × NCOLS` elements of `NCOMP` values
//! each, row after row. ASCII values are separated by any white space; binary values are
//! IEEE floats or doubles in the stated byte order (native when none is stated, as
//! cmatrix.c assumes). Without `NROWS` the row count follows from the data length, as in
//! `cm_load()`. Each `EXPOSURE=` divides the values, as `cm_getheader()` arranges.

use std::io::Write;
use std::path::Path;

/// A matrix of `rows × cols` elements of `comps` values, stored row after row, element
/// after element: value `k` of element (r, c) is `data[(r·cols + c)·comps + k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    /// Number of rows (`NROWS=`).
    pub rows: usize,
    /// Number of columns (`NCOLS=`).
    pub cols: usize,
    /// Values per element (`NCOMP=`; 3 for R, G, B).
    pub comps: usize,
    /// `rows × cols × comps` values, single precision as Radiance's `COLORV`.
    pub data: Vec<f32>,
}

impl Matrix {
    /// A zero matrix.
    pub fn zeros(rows: usize, cols: usize, comps: usize) -> Matrix {
        Matrix {
            rows,
            cols,
            comps,
            data: vec![0.0; rows * cols * comps],
        }
    }

    /// The `comps` values of element (r, c); `None` outside the matrix.
    pub fn get(&self, r: usize, c: usize) -> Option<&[f32]> {
        if r >= self.rows || c >= self.cols {
            return None;
        }
        let i = (r * self.cols + c) * self.comps;
        self.data.get(i..i + self.comps)
    }

    /// One row: `cols × comps` values.
    pub fn row(&self, r: usize) -> Option<&[f32]> {
        if r >= self.rows {
            return None;
        }
        let n = self.cols * self.comps;
        self.data.get(r * n..(r + 1) * n)
    }
}

/// How matrix values are written (`FORMAT=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatrixFormat {
    /// Decimal text, one element (its `comps` values) per line.
    Ascii,
    /// 32-bit IEEE floats, native byte order (stated in `BigEndian=`).
    Float,
    /// 64-bit IEEE doubles, native byte order.
    Double,
}

impl MatrixFormat {
    /// The `FORMAT=` word.
    pub fn name(self) -> &'static str {
        match self {
            MatrixFormat::Ascii => "ascii",
            MatrixFormat::Float => "float",
            MatrixFormat::Double => "double",
        }
    }
}

/// Why a matrix file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MatrixError {
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// File name as given.
        file: String,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// Bad contents at a 1-based line (for binary data: the line where the data starts).
    #[error("{file}:{line}: {message}")]
    Parse {
        /// File name as given.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Reads a Radiance matrix file.
pub fn read_matrix(path: impl AsRef<Path>) -> Result<Matrix, MatrixError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| MatrixError::Io {
        file: name.clone(),
        source,
    })?;
    parse_matrix(&bytes, &name)
}

fn perr(file: &str, line: usize, message: impl Into<String>) -> MatrixError {
    MatrixError::Parse {
        file: file.to_string(),
        line,
        message: message.into(),
    }
}

/// Parses a Radiance matrix from bytes; `name` is used in error messages.
pub fn parse_matrix(bytes: &[u8], name: &str) -> Result<Matrix, MatrixError> {
    if !bytes.starts_with(b"#?") {
        return Err(perr(
            name,
            1,
            "no Radiance header (a matrix file starts with '#?RADIANCE')",
        ));
    }
    let mut pos = 0;
    let mut line = 0;
    let (mut nrows, mut ncols, mut ncomp) = (None, None, None);
    let mut format = None;
    let mut big_endian = cfg!(target_endian = "big");
    let mut exposure = 1.0f64;
    loop {
        line += 1;
        let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(perr(name, line, "header does not end (no empty line)"));
        };
        let raw = &bytes[pos..pos + nl];
        pos += nl + 1;
        let text = String::from_utf8_lossy(raw);
        let text = text.trim_end_matches('\r');
        if text.is_empty() {
            break;
        }
        let count = |v: &str, what: &str| -> Result<usize, MatrixError> {
            v.trim()
                .parse::<usize>()
                .map_err(|_| perr(name, line, format!("{what}: '{}' is not a count", v.trim())))
        };
        if let Some(v) = text.strip_prefix("NROWS=") {
            nrows = Some(count(v, "NROWS")?);
        } else if let Some(v) = text.strip_prefix("NCOLS=") {
            ncols = Some(count(v, "NCOLS")?);
        } else if let Some(v) = text.strip_prefix("NCOMP=") {
            ncomp = Some(count(v, "NCOMP")?);
        } else if let Some(v) = text.strip_prefix("FORMAT=") {
            format = Some(match v.trim() {
                "ascii" => MatrixFormat::Ascii,
                "float" => MatrixFormat::Float,
                "double" => MatrixFormat::Double,
                other => {
                    return Err(perr(
                        name,
                        line,
                        format!("FORMAT={other}: only ascii, float and double matrices are read"),
                    ))
                }
            });
        } else if let Some(v) = big_endian_value(text) {
            // header.c's isbigendian(): "BigEndian", blanks, "=", blanks, then '1' or not.
            big_endian = v;
        } else if let Some(v) = text.strip_prefix("EXPOSURE=") {
            let e: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|e: &f64| e.is_finite() && *e > 0.0)
                .ok_or_else(|| perr(name, line, format!("EXPOSURE={}", v.trim())))?;
            exposure *= e;
        }
    }
    let data_line = line + 1;
    let format = format.ok_or_else(|| perr(name, data_line, "no FORMAT= line in the header"))?;
    let ncols = ncols.ok_or_else(|| perr(name, data_line, "no NCOLS= line in the header"))?;
    let ncomp = ncomp.unwrap_or(3);
    if ncols == 0 || ncomp == 0 || nrows == Some(0) {
        return Err(perr(name, data_line, "empty matrix (a count is 0)"));
    }
    let per_row = ncols
        .checked_mul(ncomp)
        .ok_or_else(|| perr(name, data_line, "matrix too large"))?;
    let body = &bytes[pos..];
    let mut data: Vec<f32> = match format {
        MatrixFormat::Ascii => parse_ascii(body, name, data_line)?,
        MatrixFormat::Float | MatrixFormat::Double => {
            let size = if format == MatrixFormat::Float { 4 } else { 8 };
            if !body.len().is_multiple_of(size) {
                return Err(perr(
                    name,
                    data_line,
                    format!(
                        "{} data bytes are not a whole number of {}-byte values",
                        body.len(),
                        size
                    ),
                ));
            }
            body.chunks_exact(size)
                .map(|c| {
                    if size == 4 {
                        let a = [c[0], c[1], c[2], c[3]];
                        if big_endian {
                            f32::from_be_bytes(a)
                        } else {
                            f32::from_le_bytes(a)
                        }
                    } else {
                        let a = [c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]];
                        (if big_endian {
                            f64::from_be_bytes(a)
                        } else {
                            f64::from_le_bytes(a)
                        }) as f32
                    }
                })
                .collect()
        }
    };
    if !data.len().is_multiple_of(per_row) {
        return Err(perr(
            name,
            data_line,
            format!(
                "{} values are not whole rows of {ncols} × {ncomp}",
                data.len()
            ),
        ));
    }
    let rows = data.len() / per_row;
    if let Some(n) = nrows {
        if n != rows {
            return Err(perr(
                name,
                data_line,
                format!("NROWS={n} but the data hold {rows} rows of {ncols} × {ncomp}"),
            ));
        }
    }
    if rows == 0 {
        return Err(perr(name, data_line, "no data"));
    }
    if let Some(bad) = data.iter().position(|v| !v.is_finite()) {
        return Err(perr(
            name,
            data_line,
            format!("value {} (row {}) is not finite", bad, bad / per_row),
        ));
    }
    if exposure != 1.0 {
        let s = (1.0 / exposure) as f32;
        data.iter_mut().for_each(|v| *v *= s);
    }
    Ok(Matrix {
        rows,
        cols: ncols,
        comps: ncomp,
        data,
    })
}

/// The value of a `BigEndian=` header line, as `isbigendian()` reads it.
fn big_endian_value(line: &str) -> Option<bool> {
    let rest = line.strip_prefix("BigEndian")?.trim_start();
    let rest = rest.strip_prefix('=')?.trim_start();
    Some(rest.starts_with('1'))
}

fn parse_ascii(body: &[u8], name: &str, first_line: usize) -> Result<Vec<f32>, MatrixError> {
    let mut out = Vec::new();
    for (line, raw) in (first_line..).zip(body.split(|&b| b == b'\n')) {
        for tok in raw
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty())
        {
            let t = std::str::from_utf8(tok).unwrap_or("");
            let plain = t
                .bytes()
                .all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E'));
            match t.parse::<f64>() {
                Ok(v) if plain && v.is_finite() => out.push(v as f32),
                _ => {
                    return Err(perr(
                        name,
                        line,
                        format!("'{}' is not a finite number", String::from_utf8_lossy(tok)),
                    ))
                }
            }
        }
    }
    Ok(out)
}

/// Writes a matrix as Radiance does: `#?RADIANCE`, the lines of `info` (e.g. the
/// command line; blank lines dropped), `NROWS`, `NCOLS`, `NCOMP`, `BigEndian` (binary only), `FORMAT`, an empty line,
/// then the data. ASCII writes one element per line and an empty line after each row when
/// there is more than one column (gendaymtx's layout); values are the shortest decimal
/// that reads back as the same f32.
pub fn write_matrix<W: Write>(
    w: &mut W,
    m: &Matrix,
    format: MatrixFormat,
    info: Option<&str>,
) -> std::io::Result<()> {
    writeln!(w, "#?RADIANCE")?;
    // An empty line would end the header: blank lines of `info` are left out.
    for l in info.unwrap_or("").lines() {
        let l = l.trim_end_matches('\r');
        if !l.trim().is_empty() {
            writeln!(w, "{l}")?;
        }
    }
    writeln!(w, "NROWS={}", m.rows)?;
    writeln!(w, "NCOLS={}", m.cols)?;
    writeln!(w, "NCOMP={}", m.comps)?;
    if format != MatrixFormat::Ascii {
        writeln!(w, "BigEndian={}", u8::from(cfg!(target_endian = "big")))?;
    }
    writeln!(w, "FORMAT={}", format.name())?;
    writeln!(w)?;
    match format {
        MatrixFormat::Ascii => {
            let mut line = String::new();
            for r in 0..m.rows {
                for c in 0..m.cols {
                    line.clear();
                    let i = (r * m.cols + c) * m.comps;
                    for (k, v) in m.data[i..i + m.comps].iter().enumerate() {
                        if k > 0 {
                            line.push(' ');
                        }
                        line.push_str(&v.to_string());
                    }
                    line.push('\n');
                    w.write_all(line.as_bytes())?;
                }
                if m.cols > 1 {
                    writeln!(w)?;
                }
            }
        }
        MatrixFormat::Float => {
            let mut buf = Vec::with_capacity(4 * m.cols * m.comps);
            for row in m.data.chunks(m.cols * m.comps) {
                buf.clear();
                for v in row {
                    buf.extend_from_slice(&v.to_ne_bytes());
                }
                w.write_all(&buf)?;
            }
        }
        MatrixFormat::Double => {
            let mut buf = Vec::with_capacity(8 * m.cols * m.comps);
            for row in m.data.chunks(m.cols * m.comps) {
                buf.clear();
                for v in row {
                    buf.extend_from_slice(&(*v as f64).to_ne_bytes());
                }
                w.write_all(&buf)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Matrix {
        Matrix {
            rows: 2,
            cols: 3,
            comps: 3,
            data: (0..18).map(|i| i as f32 * 0.37 - 2.0).collect(),
        }
    }

    #[test]
    fn round_trip_all_formats() {
        let m = sample();
        for f in [
            MatrixFormat::Ascii,
            MatrixFormat::Float,
            MatrixFormat::Double,
        ] {
            let mut buf = Vec::new();
            write_matrix(&mut buf, &m, f, Some("test command\n\nsecond line")).unwrap();
            let back = parse_matrix(&buf, "mem").unwrap();
            assert_eq!(back, m, "{f:?}");
        }
    }

    #[test]
    fn rows_from_length_byte_order_and_exposure() {
        let mut b =
            b"#?RADIANCE\nNCOLS=1\nNCOMP=3\nFORMAT=float\nBigEndian = 1\nEXPOSURE=2\n\n".to_vec();
        for v in [1.0f32, 2.0, 4.0, 8.0, 16.0, 32.0] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        let m = parse_matrix(&b, "mem").unwrap();
        assert_eq!((m.rows, m.cols, m.comps), (2, 1, 3));
        assert_eq!(m.data, vec![0.5, 1.0, 2.0, 4.0, 8.0, 16.0]);
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = parse_matrix(
            b"#?RADIANCE\nNROWS=1\nNCOLS=2\nFORMAT=ascii\n\n1 2 3\n4 x 6\n",
            "dc.mtx",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("dc.mtx:7:"), "{e}");
        let e = parse_matrix(
            b"#?RADIANCE\nNROWS=2\nNCOLS=2\nFORMAT=ascii\n\n1 2 3\n4 5 6\n",
            "a",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("NROWS=2"), "{e}");
        let e = parse_matrix(b"#?RADIANCE\nNCOLS=1\nFORMAT=ascii\n\n1 nan 3\n", "a")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a:5:"), "{e}");
        assert!(parse_matrix(b"1 2 3", "a").is_err());
        assert!(parse_matrix(b"#?RADIANCE\nNCOLS=1\nFORMAT=float\n\n\x00\x00", "a").is_err());
        assert!(parse_matrix(b"#?RADIANCE\nNCOLS=1\nFORMAT=float\n", "a").is_err());
        assert!(parse_matrix(b"#?RADIANCE\nNCOLS=0\nFORMAT=float\n\n", "a").is_err());
    }
}
