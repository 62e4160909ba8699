//! Radiance RGBE and XYZE pictures (`.hdr`, `.pic`): header, resolution string in all
//! eight orientations, flat / old run-length / new per-component run-length scanlines.
//!
//! Written here rather than with a crate: the format is the project's own subject (seed
//! course notes "Image Representation"), and we need Radiance's exact behaviour: its
//! rounding of mantissas, its RLE choices (so files match byte for byte), and every
//! header line kept as provenance.

use rayon::prelude::*;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image, RADIANCE_SCALE};

/// Shortest scanline a run-length scanline can have (the format's limit, used when
/// reading).
const MIN_RLE_WIDTH: usize = 8;
/// Shortest scanline Radiance 6 actually run-length encodes when writing (narrower ones
/// it writes flat; measured against the referee's pvalue). We write the same.
const MIN_RLE_WRITE_WIDTH: usize = 17;
/// Longest scanline Radiance run-length encodes.
const MAX_RLE_WIDTH: usize = 0x7fff;
/// Shortest run worth a run code.
const MIN_RUN: usize = 4;
/// Largest header accepted, bytes.
const MAX_HEADER_BYTES: usize = 1 << 20;

/// The pixel encoding of a Radiance picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelFormat {
    /// `32-bit_rle_rgbe`.
    Rgbe,
    /// `32-bit_rle_xyze`.
    Xyze,
}

/// How scanlines were (or are to be) stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Raw 4-byte pixels.
    Flat,
    /// Repeat-pixel markers (1, 1, 1, n) of old Radiance files.
    OldRle,
    /// Per-component adaptive run-length (Radiance 2.0 and later).
    NewRle,
}

/// One of the eight resolution-string orientations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Orientation {
    /// Scanlines run along X (columns are scanlines) instead of Y.
    pub x_major: bool,
    /// The major axis counts upward (+).
    pub major_positive: bool,
    /// The minor axis counts upward (+).
    pub minor_positive: bool,
}

impl Orientation {
    /// The standard `-Y N +X M`: top row first, left to right.
    pub const STANDARD: Orientation = Orientation {
        x_major: false,
        major_positive: false,
        minor_positive: true,
    };

    /// The resolution line for an image of `width` x `height`.
    pub fn resolution_line(&self, width: u32, height: u32) -> String {
        let sign = |p: bool| if p { '+' } else { '-' };
        if self.x_major {
            format!(
                "{}X {} {}Y {}",
                sign(self.major_positive),
                width,
                sign(self.minor_positive),
                height
            )
        } else {
            format!(
                "{}Y {} {}X {}",
                sign(self.major_positive),
                height,
                sign(self.minor_positive),
                width
            )
        }
    }

    /// Top-down (x, y) of position `i` in file scanline `s`.
    fn pixel(&self, s: usize, i: usize, width: usize, height: usize) -> (usize, usize) {
        if self.x_major {
            let x = if self.major_positive {
                s
            } else {
                width - 1 - s
            };
            let y = if self.minor_positive {
                height - 1 - i
            } else {
                i
            };
            (x, y)
        } else {
            let y = if self.major_positive {
                height - 1 - s
            } else {
                s
            };
            let x = if self.minor_positive {
                i
            } else {
                width - 1 - i
            };
            (x, y)
        }
    }
}

/// What a Radiance header said, beyond the pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct RadianceInfo {
    /// RGBE or XYZE.
    pub format: PixelFormat,
    /// How the scanlines were stored (the first scanline's encoding).
    pub encoding: Encoding,
    /// Resolution-string orientation.
    pub orientation: Orientation,
    /// The magic line (`#?RADIANCE`, `#?RGBE`, ...).
    pub magic: String,
    /// Product of COLORCORR lines (per channel), 1 when absent.
    pub colorcorr: [f64; 3],
}

/// Parse `text` as a sequence of numbers, or None.
fn numbers(text: &str) -> Option<Vec<f64>> {
    text.split_whitespace()
        .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect()
}

/// RGBE bytes of a colour, as Radiance's `setcolr` makes them (truncated mantissas,
/// negative components 0; values past the exponent range saturate).
#[inline]
pub fn float_to_rgbe(c: [f32; 3]) -> [u8; 4] {
    // NaN and negatives become 0 (`f32::max` returns the other operand for NaN).
    let (r, g, b) = (c[0].max(0.0), c[1].max(0.0), c[2].max(0.0));
    let d = r.max(g).max(b);
    // Radiance compares in double precision.
    if (d as f64) <= 1e-32 {
        return [0, 0, 0, 0];
    }
    if !d.is_finite() {
        return [255, 255, 255, 255];
    }
    // Radiance: d = frexp(d, &e) * 256 / d, which is exactly 2^(8 - e). d is a normal f32
    // here (above 1e-32), so e comes from its exponent bits, and the products r * 2^(8-e)
    // are exact in f32 as they are in Radiance's double arithmetic.
    let e = ((d.to_bits() >> 23) & 0xff) as i32 - 126;
    if e + 128 > 255 {
        return [255, 255, 255, 255]; // beyond the exponent byte: saturate
    }
    let k = f32::from_bits(((127 + 8 - e) as u32) << 23);
    [(r * k) as u8, (g * k) as u8, (b * k) as u8, (e + 128) as u8]
}

/// frexp for positive finite normal or subnormal doubles: d = m · 2^e, m in [0.5, 1).
#[cfg(test)]
fn frexp(d: f64) -> (f64, i32) {
    let bits = d.to_bits();
    let exp_bits = ((bits >> 52) & 0x7ff) as i32;
    if exp_bits == 0 {
        let (m, e) = frexp(d * 2f64.powi(64));
        return (m, e - 64);
    }
    let e = exp_bits - 1022;
    let m = f64::from_bits((bits & !(0x7ff << 52)) | (1022u64 << 52));
    (m, e)
}

/// 2^(e - 136) for every exponent byte e (entry 0 unused), as exact f32 bit patterns.
const EXPONENT_SCALE: [f32; 256] = {
    let mut t = [0f32; 256];
    let mut e = 1;
    while e < 256 {
        let p = e as i32 - 136; // -135 ..= 119
        t[e] = if p >= -126 {
            f32::from_bits(((p + 127) as u32) << 23)
        } else {
            f32::from_bits(1u32 << (p + 149))
        };
        e += 1;
    }
    t
};

/// The colour of RGBE bytes, as Radiance's `colr_color` gives it: (m + 0.5) · 2^(e-136).
#[inline]
pub fn rgbe_to_float(p: [u8; 4]) -> [f32; 3] {
    if p[3] == 0 {
        return [0.0; 3];
    }
    // 2^(e - 136) is exact in f32 for every e in 1..=255 (down to the subnormal 2^-135),
    // and (m + 0.5) has 9 significant bits, so one f32 multiply rounds the exact product
    // just as Radiance's double product stored into a float does.
    let k = EXPONENT_SCALE[p[3] as usize];
    [
        (p[0] as f32 + 0.5) * k,
        (p[1] as f32 + 0.5) * k,
        (p[2] as f32 + 0.5) * k,
    ]
}

/// A cursor over the file bytes that reports offsets in errors.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn byte(&mut self, what: &str) -> Result<u8> {
        let b = *self
            .bytes
            .get(self.pos)
            .ok_or_else(|| ImageError::truncated(what, self.pos as u64))?;
        self.pos += 1;
        Ok(b)
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        if self.bytes.len() - self.pos < n {
            return Err(ImageError::truncated(what, self.bytes.len() as u64));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn line(&mut self, what: &str) -> Result<&'a str> {
        let rest = &self.bytes[self.pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| ImageError::truncated(what, self.bytes.len() as u64))?;
        let text = std::str::from_utf8(&rest[..end]).map_err(|_| {
            ImageError::malformed(
                format!("{what} is not text"),
                Position::Byte(self.pos as u64),
            )
        })?;
        self.pos += end + 1;
        Ok(text.trim_end_matches('\r'))
    }
}

/// Whether `bytes` start like a Radiance picture.
pub fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(b"#?")
}

/// Parse the resolution string.
fn parse_resolution(line: &str, position: Position) -> Result<(Orientation, u32, u32)> {
    let bad = || ImageError::malformed(format!("bad resolution string '{line}'"), position.clone());
    let t: Vec<&str> = line.split_whitespace().collect();
    if t.len() != 4 {
        return Err(bad());
    }
    let axis = |s: &str| -> Option<(bool, char)> {
        let mut c = s.chars();
        let sign = match c.next()? {
            '+' => true,
            '-' => false,
            _ => return None,
        };
        let a = c.next()?;
        (c.next().is_none() && (a == 'X' || a == 'Y')).then_some((sign, a))
    };
    let (major_positive, major) = axis(t[0]).ok_or_else(bad)?;
    let (minor_positive, minor) = axis(t[2]).ok_or_else(bad)?;
    if major == minor {
        return Err(bad());
    }
    let n_major: u64 = t[1].parse().map_err(|_| bad())?;
    let n_minor: u64 = t[3].parse().map_err(|_| bad())?;
    let x_major = major == 'X';
    let (w, h) = if x_major {
        (n_major, n_minor)
    } else {
        (n_minor, n_major)
    };
    check_dimensions(w, h, position)?;
    Ok((
        Orientation {
            x_major,
            major_positive,
            minor_positive,
        },
        w as u32,
        h as u32,
    ))
}

/// The end offset of a valid new-RLE scanline of `n` pixels starting at `pos`, or None
/// when it is not a run-length scanline or its codes are not valid.
fn rle_scanline_end(bytes: &[u8], pos: usize, n: usize) -> Option<usize> {
    match bytes.get(pos..pos + 4) {
        Some(&[2, 2, hi, lo])
            if (MIN_RLE_WIDTH..=MAX_RLE_WIDTH).contains(&n)
                && hi & 0x80 == 0
                && ((hi as usize) << 8 | lo as usize) == n => {}
        _ => return None,
    }
    let mut p = pos + 4;
    for _ in 0..4 {
        let mut i = 0;
        while i < n {
            let code = *bytes.get(p)? as usize;
            p += 1;
            if code > 128 {
                i += code - 128;
                p += 1;
            } else {
                if code == 0 {
                    return None;
                }
                i += code;
                p += code;
            }
            if i > n {
                return None;
            }
        }
    }
    (p <= bytes.len()).then_some(p)
}

/// Decode one scanline of `n` pixels into `out` (4 bytes per pixel); returns the
/// encoding it used.
fn read_scanline(c: &mut Cursor, n: usize, out: &mut [u8], s: usize) -> Result<Encoding> {
    let start = c.pos;
    let head = c.bytes.get(c.pos..c.pos + 4);
    if let Some(&[2, 2, hi, lo]) = head {
        if (MIN_RLE_WIDTH..=MAX_RLE_WIDTH).contains(&n) && hi & 0x80 == 0 {
            let len = ((hi as usize) << 8) | lo as usize;
            if len != n {
                return Err(ImageError::malformed(
                    format!("run-length scanline of {len} pixels in a {n}-pixel picture"),
                    Position::Scanline(s),
                ));
            }
            c.pos += 4;
            for comp in 0..4 {
                let mut i = 0;
                while i < n {
                    let code = c.byte("a run-length scanline")? as usize;
                    if code > 128 {
                        let run = code - 128;
                        let v = c.byte("a run-length scanline")?;
                        if i + run > n {
                            return Err(ImageError::malformed(
                                format!("run of {run} goes past the end of the scanline (component {comp}, pixel {i})"),
                                Position::Byte(c.pos as u64 - 2),
                            ));
                        }
                        for k in i..i + run {
                            out[4 * k + comp] = v;
                        }
                        i += run;
                    } else {
                        if code == 0 || i + code > n {
                            return Err(ImageError::malformed(
                                format!(
                                    "bad literal count {code} at pixel {i} of component {comp}"
                                ),
                                Position::Byte(c.pos as u64 - 1),
                            ));
                        }
                        let lit = c.take(code, "a run-length scanline")?;
                        for (k, &v) in lit.iter().enumerate() {
                            out[4 * (i + k) + comp] = v;
                        }
                        i += code;
                    }
                }
            }
            return Ok(Encoding::NewRle);
        }
    }
    // Flat pixels, possibly with old-style repeat markers.
    let mut encoding = Encoding::Flat;
    let mut i = 0;
    let mut shift = 0u32;
    while i < n {
        let p = c.take(4, "a scanline")?;
        if p[0] == 1 && p[1] == 1 && p[2] == 1 {
            if i == 0 {
                return Err(ImageError::malformed(
                    "repeat marker with no pixel before it",
                    Position::Byte(c.pos as u64 - 4),
                ));
            }
            encoding = Encoding::OldRle;
            let count = (p[3] as usize)
                .checked_shl(shift)
                .filter(|_| shift < 32)
                .unwrap_or(usize::MAX);
            if count > n - i {
                return Err(ImageError::malformed(
                    format!("repeat of {count} pixels goes past the end of the scanline"),
                    Position::Byte(c.pos as u64 - 4),
                ));
            }
            let prev = [
                out[4 * (i - 1)],
                out[4 * (i - 1) + 1],
                out[4 * (i - 1) + 2],
                out[4 * (i - 1) + 3],
            ];
            for k in i..i + count {
                out[4 * k..4 * k + 4].copy_from_slice(&prev);
            }
            i += count;
            shift += 8;
        } else {
            out[4 * i..4 * i + 4].copy_from_slice(p);
            i += 1;
            shift = 0;
        }
    }
    let _ = start;
    Ok(encoding)
}

/// Read a Radiance picture from bytes.
/// Everything before the pixels.
#[derive(Debug, Clone)]
struct Header {
    magic: String,
    format: PixelFormat,
    exposure: f64,
    colorcorr: [f64; 3],
    colorimetry: Colorimetry,
    pixel_aspect: f64,
    view: Option<String>,
    lines: Vec<String>,
    orientation: Orientation,
    width: u32,
    height: u32,
}

/// Parse the header and resolution string; leaves the cursor at the first scanline.
fn parse_header(c: &mut Cursor) -> Result<Header> {
    let bytes = c.bytes;
    if !sniff(bytes) {
        return Err(ImageError::new(
            ErrorKind::BadMagic,
            "not a Radiance picture (no '#?' magic line)",
            Position::Byte(0),
        ));
    }
    let magic = c.line("the magic line")?.to_string();
    let mut format = None;
    let mut exposure = 1.0f64;
    let mut colorcorr = [1.0f64; 3];
    let mut colorimetry = Colorimetry::radiance();
    let mut primaries_given = false;
    let mut pixel_aspect = 1.0f64;
    let mut view: Option<String> = None;
    let mut header = Vec::new();
    let mut line_no = 1;
    loop {
        if c.pos > MAX_HEADER_BYTES {
            return Err(ImageError::malformed(
                "header longer than 1 MiB",
                Position::Line(line_no),
            ));
        }
        let line = c.line("the header")?;
        line_no += 1;
        if line.is_empty() {
            break;
        }
        let bad = |what: &str| {
            ImageError::malformed(format!("bad {what} line '{line}'"), Position::Line(line_no))
        };
        if let Some(v) = line.strip_prefix("FORMAT=") {
            format = Some(match v.trim() {
                "32-bit_rle_rgbe" => PixelFormat::Rgbe,
                "32-bit_rle_xyze" => PixelFormat::Xyze,
                other => {
                    return Err(ImageError::new(
                        ErrorKind::Unsupported,
                        format!(
                            "pixel format '{other}' (only 32-bit_rle_rgbe and 32-bit_rle_xyze)"
                        ),
                        Position::Line(line_no),
                    ))
                }
            });
        } else if let Some(v) = line.strip_prefix("EXPOSURE=") {
            let n = numbers(v)
                .filter(|n| n.len() == 1 && n[0] > 0.0)
                .ok_or_else(|| bad("EXPOSURE"))?;
            exposure *= n[0];
        } else if let Some(v) = line.strip_prefix("COLORCORR=") {
            let n = numbers(v)
                .filter(|n| n.len() == 3 && n.iter().all(|&x| x > 0.0))
                .ok_or_else(|| bad("COLORCORR"))?;
            for k in 0..3 {
                colorcorr[k] *= n[k];
            }
            header.push(line.to_string());
        } else if let Some(v) = line.strip_prefix("PRIMARIES=") {
            let n = numbers(v)
                .filter(|n| n.len() == 8)
                .ok_or_else(|| bad("PRIMARIES"))?;
            colorimetry = Colorimetry::Rgb {
                primaries: [[n[0], n[1]], [n[2], n[3]], [n[4], n[5]]],
                white: [n[6], n[7]],
            };
            colorimetry.to_xyz_matrix().map_err(|_| bad("PRIMARIES"))?;
            primaries_given = true;
        } else if let Some(v) = line.strip_prefix("PIXASPECT=") {
            let n = numbers(v)
                .filter(|n| n.len() == 1 && n[0] > 0.0)
                .ok_or_else(|| bad("PIXASPECT"))?;
            pixel_aspect *= n[0];
        } else if let Some(v) = line.strip_prefix("VIEW=") {
            let v = v.trim();
            view = Some(match view {
                Some(old) => format!("{old} {v}"),
                None => v.to_string(),
            });
        } else {
            header.push(line.to_string());
        }
    }
    let format = format.unwrap_or(PixelFormat::Rgbe);
    if format == PixelFormat::Xyze {
        if primaries_given {
            header.push("# PRIMARIES ignored in an XYZE picture".into());
        }
        colorimetry = Colorimetry::Xyz;
    }
    let res_pos = Position::Byte(c.pos as u64);
    let res_line = c.line("the resolution string")?;
    let (orientation, width, height) = parse_resolution(res_line, res_pos)?;
    Ok(Header {
        magic,
        format,
        exposure,
        colorcorr,
        colorimetry,
        pixel_aspect,
        view,
        lines: header,
        orientation,
        width,
        height,
    })
}

/// Read a Radiance picture from bytes.
pub fn decode(bytes: &[u8]) -> Result<(Image, RadianceInfo)> {
    let mut c = Cursor { bytes, pos: 0 };
    let hd = parse_header(&mut c)?;
    let (orientation, width, height) = (hd.orientation, hd.width, hd.height);
    let (w, h) = (width as usize, height as usize);
    let (n_scan, n_len) = if orientation.x_major { (w, h) } else { (h, w) };

    // Find where each scanline starts: run-length scanlines are walked code by code
    // (cheap: a literal block is skipped whole); any other scanline, or one whose codes
    // are bad, is decoded here so that its exact error is reported.
    let mut bounds = Vec::with_capacity(n_scan);
    let mut encoding = None;
    let mut scratch = vec![0u8; n_len * 4];
    for s in 0..n_scan {
        let start = c.pos;
        if let Some(end) = rle_scanline_end(c.bytes, start, n_len) {
            c.pos = end;
            encoding.get_or_insert(Encoding::NewRle);
        } else {
            let e =
                read_scanline(&mut c, n_len, &mut scratch, s).map_err(|e| match e.position {
                    Position::None => ImageError {
                        position: Position::Scanline(s),
                        ..e
                    },
                    _ => e,
                })?;
            encoding.get_or_insert(e);
        }
        bounds.push((start, c.pos));
    }
    // Decode the scanlines in parallel (they were validated above) and convert them to
    // floats in top-down order.
    let decode_line = |s: usize, line: &mut [u8]| {
        let (start, end) = bounds[s];
        let mut sc = Cursor {
            bytes: &bytes[..end],
            pos: start,
        };
        read_scanline(&mut sc, n_len, line, s).map(|_| ())
    };
    let mut data = vec![0f32; w * h * 3];
    if orientation == Orientation::STANDARD {
        // File scanline s is image row s: no intermediate picture.
        data.par_chunks_mut(w * 3).enumerate().try_for_each_init(
            || vec![0u8; n_len * 4],
            |line, (s, row)| {
                decode_line(s, line)?;
                for (d, p) in row.chunks_exact_mut(3).zip(line.chunks_exact(4)) {
                    d.copy_from_slice(&rgbe_to_float([p[0], p[1], p[2], p[3]]));
                }
                Ok::<(), ImageError>(())
            },
        )?;
    } else {
        let mut raw = vec![0u8; w * h * 4];
        raw.par_chunks_exact_mut(n_len * 4)
            .enumerate()
            .try_for_each(|(s, line)| decode_line(s, line))?;
        data.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
            for x in 0..w {
                // Find the file position of top-down (x, y).
                let (s, i) = file_position(&orientation, x, y, w, h);
                let p = &raw[(s * n_len + i) * 4..(s * n_len + i) * 4 + 4];
                row[3 * x..3 * x + 3].copy_from_slice(&rgbe_to_float([p[0], p[1], p[2], p[3]]));
            }
        });
    }
    let mut img = Image::from_data(width, height, Channels::Rgb, data)?;
    img.colorimetry = hd.colorimetry;
    img.photometric_scale = format_scale(&hd.colorimetry);
    img.exposure = hd.exposure;
    img.view = hd.view;
    img.pixel_aspect = hd.pixel_aspect;
    img.header = hd.lines;
    Ok((
        img,
        RadianceInfo {
            format: hd.format,
            encoding: encoding.unwrap_or(Encoding::Flat),
            orientation,
            magic: hd.magic,
            colorcorr: hd.colorcorr,
        },
    ))
}

/// File scanline and position of top-down pixel (x, y): the inverse of `Orientation::pixel`.
fn file_position(o: &Orientation, x: usize, y: usize, w: usize, h: usize) -> (usize, usize) {
    if o.x_major {
        let s = if o.major_positive { x } else { w - 1 - x };
        let i = if o.minor_positive { h - 1 - y } else { y };
        (s, i)
    } else {
        let s = if o.major_positive { h - 1 - y } else { y };
        let i = if o.minor_positive { x } else { w - 1 - x };
        (s, i)
    }
}

/// Options for writing a Radiance picture.
#[derive(Debug, Clone)]
pub struct WriteOptions {
    /// Scanline storage (new RLE by default, as Radiance writes).
    pub encoding: Encoding,
    /// Orientation of the resolution string.
    pub orientation: Orientation,
    /// SOFTWARE= value.
    pub software: String,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            encoding: Encoding::NewRle,
            orientation: Orientation::STANDARD,
            software: format!("candela {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// Append one component of a scanline in Radiance's adaptive run-length code: runs of
/// at least four equal bytes become run codes (up to 127), everything between them
/// literal blocks of up to 128; a short run of 2 or 3 right before a long one is also
/// coded as a run, exactly as Radiance's `fwritecolrs` chooses.
fn rle_component(bytes: &[u8], out: &mut Vec<u8>) {
    let n = bytes.len();
    let mut j = 0;
    while j < n {
        // Find the next run of at least MIN_RUN starting at or after j.
        let mut beg = j;
        let mut cnt = 0;
        while beg < n {
            // Skip eight single-byte groups at a time where no two neighbours are equal
            // (the common case in noisy data); the groups found are the same.
            while beg + 9 <= n {
                let a = u64::from_le_bytes(bytes[beg..beg + 8].try_into().expect("8 bytes"));
                let b = u64::from_le_bytes(bytes[beg + 1..beg + 9].try_into().expect("8 bytes"));
                let x = a ^ b;
                let has_zero_byte =
                    x.wrapping_sub(0x0101_0101_0101_0101) & !x & 0x8080_8080_8080_8080;
                if has_zero_byte != 0 {
                    break;
                }
                beg += 8;
            }
            if beg >= n {
                cnt = 0;
                break;
            }
            cnt = 1;
            while cnt < 127 && beg + cnt < n && bytes[beg + cnt] == bytes[beg] {
                cnt += 1;
            }
            if cnt >= MIN_RUN {
                break;
            }
            beg += cnt;
        }
        // A short run of identical bytes filling all of j..beg is sent as a run.
        if beg - j > 1 && beg - j < MIN_RUN && bytes[j + 1..beg].iter().all(|&b| b == bytes[j]) {
            out.push((128 + beg - j) as u8);
            out.push(bytes[j]);
            j = beg;
        }
        while j < beg {
            let c = (beg - j).min(128);
            out.push(c as u8);
            out.extend_from_slice(&bytes[j..j + c]);
            j += c;
        }
        if cnt >= MIN_RUN && beg < n {
            out.push((128 + cnt) as u8);
            out.push(bytes[beg]);
            j = beg + cnt;
        } else {
            j = beg;
        }
    }
}

/// Encode one scanline of RGBE pixels.
fn encode_scanline(pixels: &[[u8; 4]], encoding: Encoding, out: &mut Vec<u8>) {
    let n = pixels.len();
    if encoding != Encoding::NewRle || !(MIN_RLE_WRITE_WIDTH..=MAX_RLE_WIDTH).contains(&n) {
        if encoding == Encoding::OldRle {
            encode_old_rle(pixels, out);
        } else {
            for p in pixels {
                out.extend_from_slice(p);
            }
        }
        return;
    }
    out.extend_from_slice(&[2, 2, (n >> 8) as u8, (n & 0xff) as u8]);
    let mut comp = vec![0u8; n];
    for k in 0..4 {
        for (c, p) in comp.iter_mut().zip(pixels) {
            *c = p[k];
        }
        rle_component(&comp, out);
    }
}

/// Old-style repeat markers for runs of identical pixels (for writing test files).
fn encode_old_rle(pixels: &[[u8; 4]], out: &mut Vec<u8>) {
    let mut i = 0;
    while i < pixels.len() {
        out.extend_from_slice(&pixels[i]);
        let mut run = 0;
        while i + 1 + run < pixels.len() && pixels[i + 1 + run] == pixels[i] && run < 255 {
            run += 1;
        }
        if run >= 2 && pixels[i][..3] != [1, 1, 1] {
            out.extend_from_slice(&[1, 1, 1, run as u8]);
            i += 1 + run;
        } else {
            i += 1;
        }
    }
}

/// cd/m² per unit of Y in a picture's un-exposed values: RGBE holds radiance
/// (179 lm/W of equal-energy white), XYZE holds Y in cd/m² (so `ra_xyze` records
/// EXPOSURE=1/179 when it converts radiance without changing the numbers).
fn format_scale(colorimetry: &Colorimetry) -> f64 {
    match colorimetry {
        Colorimetry::Xyz => 1.0,
        Colorimetry::Rgb { .. } => RADIANCE_SCALE,
    }
}

/// The header fields a writer puts out.
struct HeaderFields<'a> {
    colorimetry: Colorimetry,
    exposure: f64,
    pixel_aspect: f64,
    view: Option<&'a str>,
    lines: &'a [String],
}

/// Header text through the blank line (the resolution line is written by the caller).
fn write_header(h: &HeaderFields, options: &WriteOptions, out: &mut Vec<u8>) {
    let format = match h.colorimetry {
        Colorimetry::Xyz => PixelFormat::Xyze,
        Colorimetry::Rgb { .. } => PixelFormat::Rgbe,
    };
    out.extend_from_slice(b"#?RADIANCE\n");
    for line in h.lines {
        // One SOFTWARE= line: ours replaces the one a previous writer left.
        let replaced = !options.software.is_empty() && line.starts_with("SOFTWARE=");
        if line.contains('\n') || line.is_empty() || replaced {
            continue;
        }
        out.extend_from_slice(line.as_bytes());
        out.push(b'\n');
    }
    if !options.software.is_empty() {
        out.extend_from_slice(format!("SOFTWARE={}\n", options.software).as_bytes());
    }
    if let Colorimetry::Rgb {
        primaries: p,
        white: w,
    } = h.colorimetry
    {
        if !h.colorimetry.approx_eq(&Colorimetry::radiance()) {
            out.extend_from_slice(
                format!(
                    "PRIMARIES= {:.4} {:.4} {:.4} {:.4} {:.4} {:.4} {:.4} {:.4}\n",
                    p[0][0], p[0][1], p[1][0], p[1][1], p[2][0], p[2][1], w[0], w[1]
                )
                .as_bytes(),
            );
        }
    }
    if (h.exposure - 1.0).abs() > 1e-9 {
        out.extend_from_slice(format!("EXPOSURE={:e}\n", h.exposure).as_bytes());
    }
    if h.pixel_aspect != 1.0 {
        out.extend_from_slice(format!("PIXASPECT={}\n", h.pixel_aspect).as_bytes());
    }
    if let Some(v) = h.view {
        out.extend_from_slice(format!("VIEW= {v}\n").as_bytes());
    }
    out.extend_from_slice(match format {
        PixelFormat::Rgbe => b"FORMAT=32-bit_rle_rgbe\n\n".as_slice(),
        PixelFormat::Xyze => b"FORMAT=32-bit_rle_xyze\n\n".as_slice(),
    });
}

/// Encode an image as a Radiance picture. XYZ images are written as XYZE, RGB images
/// as RGBE (with PRIMARIES when not the Radiance standard), grey as equal RGB. Alpha
/// is not representable and is dropped.
pub fn encode(img: &Image, options: &WriteOptions) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(img.width() as usize * img.height() as usize * 3 + 512);
    write_header(
        &HeaderFields {
            colorimetry: img.colorimetry,
            exposure: img.exposure * format_scale(&img.colorimetry) / img.photometric_scale,
            pixel_aspect: img.pixel_aspect,
            view: img.view.as_deref(),
            lines: &img.header,
        },
        options,
        &mut out,
    );
    let (w, h) = (img.width() as usize, img.height() as usize);
    let o = options.orientation;
    out.extend_from_slice(o.resolution_line(img.width(), img.height()).as_bytes());
    out.push(b'\n');
    let (n_scan, n_len) = if o.x_major { (w, h) } else { (h, w) };
    let scanlines: Vec<Vec<u8>> = (0..n_scan)
        .into_par_iter()
        .map(|s| {
            let pixels: Vec<[u8; 4]> = if o == Orientation::STANDARD {
                // Fast path: file scanline s is image row s, left to right.
                let row = img.row(s as u32);
                match img.channels() {
                    Channels::Y => row.iter().map(|&v| float_to_rgbe([v, v, v])).collect(),
                    ch => row
                        .chunks_exact(ch.count())
                        .map(|p| float_to_rgbe([p[0], p[1], p[2]]))
                        .collect(),
                }
            } else {
                (0..n_len)
                    .map(|i| {
                        let (x, y) = o.pixel(s, i, w, h);
                        float_to_rgbe(img.rgb(x as u32, y as u32))
                    })
                    .collect()
            };
            let mut buf = Vec::with_capacity(n_len * 4);
            encode_scanline(&pixels, options.encoding, &mut buf);
            buf
        })
        .collect();
    for s in scanlines {
        out.extend_from_slice(&s);
    }
    Ok(out)
}

/// What a streaming conversion changes on the way through.
#[derive(Debug, Clone, Default)]
pub struct StreamEdit {
    /// Multiply pixel values by this (and record it in EXPOSURE); 1 keeps them.
    pub exposure: f64,
    /// Convert the colour channels to this colorimetry (exact matrix, no adaptation).
    pub target: Option<Colorimetry>,
    /// Header lines to append (provenance).
    pub extra_header: Vec<String>,
}

/// Worst-case encoded size of one scanline of `n` pixels.
fn max_scanline_bytes(n: usize) -> usize {
    (4 * n).max(4 + 4 * (n + n / 128 + 2))
}

/// Convert a Radiance picture to another Radiance picture one scanline at a time, so
/// memory stays proportional to the width whatever the height (for files too large to
/// hold). The orientation is kept; exposure and colorimetry change as `edit` says.
/// Returns (width, height).
pub fn stream_convert<R: std::io::Read, W: std::io::Write>(
    mut input: R,
    mut output: W,
    edit: &StreamEdit,
    options: &WriteOptions,
) -> Result<(u32, u32)> {
    let io_err = |e: std::io::Error| ImageError::io(&e);
    // Read the header: through the blank line and the resolution line after it.
    let mut buf: Vec<u8> = Vec::with_capacity(8192);
    let mut chunk = [0u8; 8192];
    let header_end = loop {
        if let Some(i) = buf.windows(2).position(|w| w == b"\n\n") {
            if let Some(j) = buf[i + 2..].iter().position(|&b| b == b'\n') {
                break i + 2 + j + 1;
            }
        }
        if buf.len() > MAX_HEADER_BYTES {
            return Err(ImageError::malformed(
                "header longer than 1 MiB",
                Position::Byte(buf.len() as u64),
            ));
        }
        let n = input.read(&mut chunk).map_err(io_err)?;
        if n == 0 {
            if !sniff(&buf) {
                return Err(ImageError::new(
                    ErrorKind::BadMagic,
                    "not a Radiance picture (no '#?' magic line)",
                    Position::Byte(0),
                ));
            }
            return Err(ImageError::truncated("the header", buf.len() as u64));
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let mut c = Cursor {
        bytes: &buf[..header_end],
        pos: 0,
    };
    let hd = parse_header(&mut c)?;
    let (w, h) = (hd.width as usize, hd.height as usize);
    let (n_scan, n_len) = if hd.orientation.x_major {
        (w, h)
    } else {
        (h, w)
    };

    let factor = if edit.exposure > 0.0 {
        edit.exposure
    } else {
        1.0
    };
    let target = edit.target.unwrap_or(hd.colorimetry);
    let matrix = if target.approx_eq(&hd.colorimetry) {
        None
    } else {
        let to_xyz = hd.colorimetry.to_xyz_matrix()?;
        let from_xyz = target.to_xyz_matrix()?.inverse().map_err(|e| {
            ImageError::new(
                ErrorKind::CannotEncode,
                format!("bad target primaries: {e}"),
                Position::None,
            )
        })?;
        Some(from_xyz.mul(&to_xyz))
    };
    let mut lines = hd.lines.clone();
    lines.extend(edit.extra_header.iter().cloned());
    let mut out = Vec::new();
    write_header(
        &HeaderFields {
            colorimetry: target,
            exposure: hd.exposure * factor * format_scale(&target) / format_scale(&hd.colorimetry),
            pixel_aspect: hd.pixel_aspect,
            view: hd.view.as_deref(),
            lines: &lines,
        },
        options,
        &mut out,
    );
    out.extend_from_slice(
        hd.orientation
            .resolution_line(hd.width, hd.height)
            .as_bytes(),
    );
    out.push(b'\n');
    output.write_all(&out).map_err(io_err)?;

    // Scanlines: keep a window of at least one worst-case scanline in `buf`; decode a
    // batch of scanlines in order (runs hide where the next one starts), then convert
    // and re-encode the batch in parallel and write it in order.
    const BATCH: usize = 64;
    let need = max_scanline_bytes(n_len);
    let mut start = header_end;
    let mut base = 0u64; // file offset of buf[0]
    let mut eof = false;
    let mut raw = vec![0u8; n_len * 4 * BATCH];
    let passthrough = matrix.is_none() && factor == 1.0;
    let mut s = 0;
    while s < n_scan {
        let count = BATCH.min(n_scan - s);
        for line in raw.chunks_exact_mut(n_len * 4).take(count) {
            while buf.len() - start < need && !eof {
                let n = input.read(&mut chunk).map_err(io_err)?;
                if n == 0 {
                    eof = true;
                }
                buf.extend_from_slice(&chunk[..n]);
            }
            let mut c = Cursor {
                bytes: &buf[start..],
                pos: 0,
            };
            let window_base = base + start as u64;
            read_scanline(&mut c, n_len, line, s).map_err(|e| match e.position {
                Position::Byte(b) => ImageError {
                    position: Position::Byte(b + window_base),
                    ..e
                },
                _ => ImageError {
                    position: Position::Scanline(s),
                    ..e
                },
            })?;
            start += c.pos;
            if start > need.max(1 << 16) {
                buf.drain(..start);
                base += start as u64;
                start = 0;
            }
            s += 1;
        }
        let encoded: Vec<Vec<u8>> = raw
            .par_chunks_exact(n_len * 4)
            .take(count)
            .map(|line| {
                let pixels: Vec<[u8; 4]> = line
                    .chunks_exact(4)
                    .map(|q| {
                        let q = [q[0], q[1], q[2], q[3]];
                        if passthrough {
                            return q;
                        }
                        let mut v = rgbe_to_float(q);
                        if let Some(m) = &matrix {
                            let t = m.apply([v[0] as f64, v[1] as f64, v[2] as f64]);
                            v = [t[0] as f32, t[1] as f32, t[2] as f32];
                        }
                        if factor != 1.0 {
                            v = v.map(|c| (c as f64 * factor) as f32);
                        }
                        float_to_rgbe(v)
                    })
                    .collect();
                let mut out = Vec::with_capacity(n_len * 4);
                encode_scanline(&pixels, options.encoding, &mut out);
                out
            })
            .collect();
        for e in encoded {
            output.write_all(&e).map_err(io_err)?;
        }
    }
    output.flush().map_err(io_err)?;
    Ok((hd.width, hd.height))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_image(w: u32, h: u32) -> Image {
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                // Runs, ramps and a wide exponent range.
                let v = if x < w / 3 {
                    0.5
                } else {
                    (x as f32 + 1.0) * 10f32.powi((y % 7) as i32 - 3)
                };
                data.extend_from_slice(&[v, v * 0.5, if y % 2 == 0 { v } else { 0.0 }]);
            }
        }
        Image::from_data(w, h, Channels::Rgb, data).unwrap()
    }

    #[test]
    fn rgbe_conversion_matches_radiance_rules() {
        assert_eq!(float_to_rgbe([1.0, 0.5, 0.25]), [128, 64, 32, 129]);
        assert_eq!(float_to_rgbe([0.0, 0.0, 0.0]), [0, 0, 0, 0]);
        assert_eq!(float_to_rgbe([-1.0, 1.0, f32::NAN]), [0, 128, 0, 129]);
        assert_eq!(
            rgbe_to_float([128, 64, 32, 129]),
            [1.003_906_3, 0.503_906_25, 0.253_906_25]
        );
        // Decoding then encoding is the identity on canonical pixels.
        for p in [[200u8, 13, 0, 140], [255, 255, 255, 200], [128, 1, 77, 100]] {
            assert_eq!(float_to_rgbe(rgbe_to_float(p)), p);
        }
        assert_eq!(frexp(1.0), (0.5, 1));
        assert_eq!(frexp(3.0), (0.75, 2));
        let (m, e) = frexp(1e-310);
        assert!((0.5..1.0).contains(&m) && e == -1029, "{m} {e}");
    }

    /// Radiance's setcolr in double precision, written out literally.
    fn setcolr_reference(c: [f32; 3]) -> [u8; 4] {
        let clean = |v: f32| {
            if v.is_nan() || v <= 0.0 {
                0.0
            } else {
                v as f64
            }
        };
        let (r, g, b) = (clean(c[0]), clean(c[1]), clean(c[2]));
        let d = r.max(g).max(b);
        if d <= 1e-32 {
            return [0, 0, 0, 0];
        }
        let (m, e) = frexp(d);
        if e + 128 > 255 {
            return [255, 255, 255, 255];
        }
        let k = m * 256.0 / d;
        [(r * k) as u8, (g * k) as u8, (b * k) as u8, (e + 128) as u8]
    }

    proptest::proptest! {
        #[test]
        fn integer_encoding_equals_radiance_double_arithmetic(
            r in proptest::num::f32::ANY, g in proptest::num::f32::ANY, b in proptest::num::f32::ANY,
            s in 0.0f32..1.0, k in -40i32..40) {
            proptest::prop_assert_eq!(float_to_rgbe([r, g, b]), setcolr_reference([r, g, b]));
            // Values near one another (the common case) and across the exponent range.
            let base = 10f32.powi(k);
            let c = [base, base * s, base * s * s];
            proptest::prop_assert_eq!(float_to_rgbe(c), setcolr_reference(c));
        }
    }

    #[test]
    fn round_trip_all_encodings_and_orientations() {
        let img = test_image(37, 11);
        for encoding in [Encoding::Flat, Encoding::OldRle, Encoding::NewRle] {
            for bits in 0..8 {
                let o = Orientation {
                    x_major: bits & 1 != 0,
                    major_positive: bits & 2 != 0,
                    minor_positive: bits & 4 != 0,
                };
                let opts = WriteOptions {
                    encoding,
                    orientation: o,
                    ..Default::default()
                };
                let bytes = encode(&img, &opts).unwrap();
                let (back, info) = decode(&bytes).unwrap();
                assert_eq!(info.orientation, o);
                assert_eq!((back.width(), back.height()), (37, 11));
                for y in 0..11 {
                    for x in 0..37 {
                        let want = rgbe_to_float(float_to_rgbe(img.rgb(x, y)));
                        assert_eq!(back.rgb(x, y), want, "{encoding:?} {o:?} ({x},{y})");
                    }
                }
            }
        }
    }

    #[test]
    fn header_fields_survive() {
        let mut img = test_image(8, 2);
        img.exposure = 2.5;
        img.pixel_aspect = 1.25;
        img.view = Some("-vtv -vp 0 0 1 -vd 0 1 0 -vh 45 -vv 30".into());
        img.header = vec!["rpict -ab 2 scene.oct".into()];
        img.colorimetry = Colorimetry::srgb();
        let (back, _) = decode(&encode(&img, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.exposure, 2.5);
        assert_eq!(back.pixel_aspect, 1.25);
        assert_eq!(back.view, img.view);
        assert!(back.colorimetry.approx_eq(&Colorimetry::srgb()));
        assert_eq!(back.header[0], "rpict -ab 2 scene.oct");
        img.colorimetry = Colorimetry::Xyz;
        let bytes = encode(&img, &WriteOptions::default()).unwrap();
        assert!(String::from_utf8_lossy(&bytes).contains("FORMAT=32-bit_rle_xyze"));
        assert_eq!(decode(&bytes).unwrap().0.colorimetry, Colorimetry::Xyz);
    }

    #[test]
    fn exposure_lines_multiply() {
        let mut bytes =
            b"#?RADIANCE\nEXPOSURE=2\nEXPOSURE= 3\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1\n".to_vec();
        bytes.extend_from_slice(&[128, 128, 128, 129]);
        let (img, _) = decode(&bytes).unwrap();
        assert_eq!(img.exposure, 6.0);
    }

    #[test]
    fn rle_runs_are_coded_like_radiance() {
        let mut out = Vec::new();
        rle_component(&[5, 5, 5, 5, 5, 1, 2, 3, 3, 9], &mut out);
        assert_eq!(out, vec![133, 5, 5, 1, 2, 3, 3, 9]);
        out.clear();
        // A short run (2) right before a long run is sent as a run.
        rle_component(&[7, 7, 4, 4, 4, 4], &mut out);
        assert_eq!(out, vec![130, 7, 132, 4]);
        out.clear();
        rle_component(&[1; 300], &mut out);
        assert_eq!(out, vec![255, 1, 255, 1, 174, 1]);
    }

    #[test]
    fn hostile_inputs_are_errors() {
        let good = encode(&test_image(20, 5), &WriteOptions::default()).unwrap();
        assert_eq!(decode(b"P6\n").unwrap_err().kind, ErrorKind::BadMagic);
        for cut in [5, 30, good.len() - 1, good.len() - 20] {
            assert!(decode(&good[..cut]).is_err(), "cut at {cut}");
        }
        let huge = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000000 +X 100000000\n";
        assert_eq!(decode(huge).unwrap_err().kind, ErrorKind::BadDimensions);
        let zero = b"#?RADIANCE\n\n-Y 0 +X 5\n";
        assert_eq!(decode(zero).unwrap_err().kind, ErrorKind::BadDimensions);
        let bad_res = b"#?RADIANCE\n\n-Y 5 -Y 5\n";
        assert_eq!(decode(bad_res).unwrap_err().kind, ErrorKind::Malformed);
        // A run past the end of the scanline.
        let mut runaway = b"#?RADIANCE\n\n-Y 1 +X 8\n".to_vec();
        runaway.extend_from_slice(&[2, 2, 0, 8, 200, 1]);
        let e = decode(&runaway).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Malformed);
        assert!(e.to_string().contains("past the end"), "{e}");
        let bad_exposure = b"#?RADIANCE\nEXPOSURE=abc\n\n-Y 1 +X 1\n\0\0\0\0";
        assert!(decode(bad_exposure)
            .unwrap_err()
            .to_string()
            .contains("header line 2"));
    }

    #[test]
    fn streaming_matches_whole_image_conversion() {
        let mut img = test_image(45, 9);
        img.header = vec!["origin".into()];
        for bits in [4u8, 0, 3, 7] {
            let o = Orientation {
                x_major: bits & 1 != 0,
                major_positive: bits & 2 != 0,
                minor_positive: bits & 4 != 0,
            };
            let opts = WriteOptions {
                orientation: o,
                ..Default::default()
            };
            let file = encode(&img, &opts).unwrap();
            // Pass-through keeps pixels bit for bit.
            let mut out = Vec::new();
            stream_convert(&file[..], &mut out, &StreamEdit::default(), &opts).unwrap();
            let (a, _) = decode(&file).unwrap();
            let (b, _) = decode(&out).unwrap();
            assert_eq!(a.data(), b.data());
            assert_eq!(
                b.header,
                vec!["origin".to_string(), format!("SOFTWARE={}", opts.software)]
            );
            // Exposure and XYZ conversion agree with the in-memory path.
            let edit = StreamEdit {
                exposure: 2.0,
                target: Some(Colorimetry::Xyz),
                extra_header: vec!["candela convert".into()],
            };
            let mut out = Vec::new();
            stream_convert(&file[..], &mut out, &edit, &opts).unwrap();
            let (b, _) = decode(&out).unwrap();
            let mut want = a.clone();
            want.convert_colorimetry(Colorimetry::Xyz).unwrap();
            want.apply_exposure(2.0);
            let (want, _) = decode(&encode(&want, &opts).unwrap()).unwrap();
            assert_eq!(b.data(), want.data());
            // XYZE un-exposed values are cd/m² (ra_xyze writes EXPOSURE=1/179).
            assert!((b.exposure - 2.0 / RADIANCE_SCALE).abs() < 1e-12);
            assert_eq!(b.photometric_scale, 1.0);
            assert!((b.cd_per_unit() - a.cd_per_unit() / 2.0).abs() < 1e-9);
            assert_eq!(b.colorimetry, Colorimetry::Xyz);
        }
        // Truncated input is an error naming a byte offset, not a panic.
        let file = encode(&img, &WriteOptions::default()).unwrap();
        let e = stream_convert(
            &file[..file.len() - 10],
            Vec::new(),
            &StreamEdit::default(),
            &WriteOptions::default(),
        )
        .unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
        assert!(stream_convert(
            &b"junk"[..],
            Vec::new(),
            &StreamEdit::default(),
            &WriteOptions::default()
        )
        .is_err());
    }

    proptest::proptest! {
        #[test]
        fn mutated_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..20) {
            let good = encode(&test_image(23, 4), &WriteOptions::default()).unwrap();
            crate::test_support::for_each_mutant(&good, seed, flips, |b| {
                let _ = decode(b);
            });
        }
    }
}
