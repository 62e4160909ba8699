//! Radiance RGBE and XYZE pictures (`.hdr`, `.pic`): header, resolution string in all
//! eight orientations, flat / old run-length / new per-component run-length scanlines.
//!
//! Written here rather than with a crate: the format is the project's own subject (seed
//! course notes "Image Representation"), and we need Radiance's exact behaviour: its
//! rounding of mantissas, its RLE choices (so files match byte for byte), and every
//! header line kept as provenance.

mod scanline;

use rayon::prelude::*;

use scanline::{
    edit_planes, encode_scanline, floats_to_planes, planar_pixel, planes_to_floats, read_scanline,
    rle_scanline_end,
};
pub use scanline::{float_to_rgbe, rgbe_to_float};

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Adaptation, Channels, Colorimetry, Image, RADIANCE_SCALE};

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
    /// Whether a PRIMARIES line was read (otherwise an RGBE picture has Radiance's
    /// standard primaries).
    pub primaries_given: bool,
}

/// Parse `text` as a sequence of numbers, or None.
fn numbers(text: &str) -> Option<Vec<f64>> {
    text.split_whitespace()
        .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect()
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

    /// A header line, bytes that are not UTF-8 (Latin-1 comments of old writers)
    /// replaced rather than refused.
    fn header_line(&mut self) -> Result<std::borrow::Cow<'a, str>> {
        let rest = &self.bytes[self.pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| ImageError::truncated("the header", self.bytes.len() as u64))?;
        self.pos += end + 1;
        let line = &rest[..end];
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        Ok(String::from_utf8_lossy(line))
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

/// Whether `bytes` start like a Radiance picture: a `#?` magic line, or, as Radiance's
/// own readers accept (the magic line is optional to them, and older writers such as
/// pfilt and Xim began with their command line), a text header ended by a blank line
/// and followed by a valid resolution string.
pub fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(b"#?") || headerless_start(bytes)
}

/// A header without magic line: text (no control bytes but tab and CR; bytes above 127
/// allowed for old Latin-1 comments) up to the first blank line within the header limit,
/// then a resolution string.
fn headerless_start(bytes: &[u8]) -> bool {
    let limit = bytes.len().min(MAX_HEADER_BYTES);
    let head = &bytes[..limit];
    let end = if head.first() == Some(&b'\n') {
        Some(0)
    } else {
        head.windows(2).position(|w| w == b"\n\n").map(|i| i + 1)
    };
    let Some(end) = end else {
        return false;
    };
    let texty = |b: &u8| *b >= 0x20 || matches!(*b, b'\t' | b'\r' | b'\n');
    if !head[..end].iter().all(texty) {
        return false;
    }
    let rest = &bytes[end + 1..];
    let Some(n) = rest.iter().take(64).position(|&b| b == b'\n') else {
        return false;
    };
    std::str::from_utf8(&rest[..n])
        .is_ok_and(|l| parse_resolution(l.trim_end_matches('\r'), Position::None).is_ok())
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

/// Read a Radiance picture from bytes.
/// Everything before the pixels.
#[derive(Debug, Clone)]
struct Header {
    magic: String,
    format: PixelFormat,
    exposure: f64,
    colorcorr: [f64; 3],
    colorimetry: Colorimetry,
    primaries_given: bool,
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
            "not a Radiance picture (no '#?' magic line, nor a text header ending in a blank line before a resolution string)",
            Position::Byte(0),
        ));
    }
    // The magic line is optional, as in Radiance's readers (old headers begin with the
    // command that wrote them); an empty magic then.
    let magic = if bytes.starts_with(b"#?") {
        c.line("the magic line")?.to_string()
    } else {
        String::new()
    };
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
        let line = c.header_line()?;
        let line = line.as_ref();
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
        primaries_given,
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
    let mut data = crate::image::pixel_buffer(w * h * 3);
    if orientation == Orientation::STANDARD {
        // File scanline s is image row s: no intermediate picture.
        data.par_chunks_mut(w * 3).enumerate().try_for_each_init(
            || vec![0u8; n_len * 4],
            |line, (s, row)| {
                decode_line(s, line)?;
                planes_to_floats(line, n_len, row);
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
                let line = &raw[s * n_len * 4..(s + 1) * n_len * 4];
                row[3 * x..3 * x + 3].copy_from_slice(&rgbe_to_float(planar_pixel(line, n_len, i)));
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
            primaries_given: hd.primaries_given,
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
    let mut out = crate::image::file_buffer(img.width() as usize * img.height() as usize * 3 + 512);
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
    // Scanlines are encoded in parallel in groups (one planar buffer per worker) and
    // appended in order.
    const GROUP: usize = 16;
    let groups: Vec<Vec<u8>> = (0..n_scan.div_ceil(GROUP))
        .into_par_iter()
        .map_init(
            || vec![0u8; n_len * 4],
            |line, g| {
                let mut buf = Vec::with_capacity(n_len * 4 * GROUP);
                for s in g * GROUP..(g * GROUP + GROUP).min(n_scan) {
                    if o == Orientation::STANDARD {
                        // Fast path: file scanline s is image row s, left to right.
                        let row = img.row(s as u32);
                        match img.channels() {
                            Channels::Y => floats_to_planes::<1>(row, n_len, line),
                            Channels::Rgb => floats_to_planes::<3>(row, n_len, line),
                            Channels::Rgba => floats_to_planes::<4>(row, n_len, line),
                        }
                    } else {
                        for i in 0..n_len {
                            let (x, y) = o.pixel(s, i, w, h);
                            let q = float_to_rgbe(img.rgb(x as u32, y as u32));
                            for (k, &v) in q.iter().enumerate() {
                                line[k * n_len + i] = v;
                            }
                        }
                    }
                    encode_scanline(line, n_len, options.encoding, &mut buf);
                }
                buf
            },
        )
        .collect();
    for g in groups {
        out.extend_from_slice(&g);
    }
    Ok(out)
}

/// What a streaming conversion changes on the way through.
#[derive(Debug, Clone, Default)]
pub struct StreamEdit {
    /// Multiply pixel values by this (and record it in EXPOSURE); 1 keeps them.
    pub exposure: f64,
    /// Convert the colour channels to this colorimetry.
    pub target: Option<Colorimetry>,
    /// White handling of that conversion (Bradford by default: neutrals stay neutral).
    pub adaptation: Adaptation,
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
    let matrix = hd
        .colorimetry
        .conversion_to(&target, edit.adaptation)
        .map_err(|e| ImageError::new(ErrorKind::CannotEncode, e.message, Position::None))?;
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

    // Scanlines, a batch at a time: find where each scanline of the batch ends (walking
    // run codes is cheap; a scanline that is not valid run-length code is decoded here,
    // in order, so that its exact error is reported), then decode, convert and re-encode
    // the batch in parallel and write it in order. `buf` holds the batch's bytes: memory
    // stays proportional to the width.
    const BATCH: usize = 64;
    let need = max_scanline_bytes(n_len);
    let mut start = header_end;
    let mut base = 0u64; // file offset of buf[0]
    let mut eof = false;
    let mut raw = vec![0u8; n_len * 4 * BATCH];
    let mut spans: Vec<Option<(usize, usize)>> = Vec::with_capacity(BATCH);
    // Radiance's ra_xyze converts in float (its COLORMAT) and scales in double.
    let edit = scanline::ColourEdit {
        matrix: matrix.map_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], |m| {
            m.0.map(|row| row.map(|v| v as f32))
        }),
        has_matrix: matrix.is_some(),
        factor,
    };
    let passthrough = matrix.is_none() && factor == 1.0;
    let mut s = 0;
    while s < n_scan {
        let count = BATCH.min(n_scan - s);
        if start > need.max(1 << 16) {
            buf.drain(..start);
            base += start as u64;
            start = 0;
        }
        spans.clear();
        for line in raw.chunks_exact_mut(n_len * 4).take(count) {
            while buf.len() - start < need && !eof {
                let n = input.read(&mut chunk).map_err(io_err)?;
                if n == 0 {
                    eof = true;
                }
                buf.extend_from_slice(&chunk[..n]);
            }
            if let Some(end) = rle_scanline_end(&buf, start, n_len) {
                spans.push(Some((start, end)));
                start = end;
            } else {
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
                spans.push(None);
                start += c.pos;
            }
            s += 1;
        }
        let first = s - count;
        let encoded: Vec<Result<Vec<u8>>> = raw
            .par_chunks_exact_mut(n_len * 4)
            .zip(spans.par_iter())
            .enumerate()
            .map(|(k, (line, span))| {
                if let Some((a, b)) = *span {
                    let mut c = Cursor {
                        bytes: &buf[..b],
                        pos: a,
                    };
                    read_scanline(&mut c, n_len, line, first + k)?;
                }
                if !passthrough {
                    edit_planes(line, n_len, &edit);
                }
                let mut out = Vec::with_capacity(n_len * 4);
                encode_scanline(line, n_len, options.encoding, &mut out);
                Ok(out)
            })
            .collect();
        for e in encoded {
            output.write_all(&e?).map_err(io_err)?;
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
    fn old_headers_without_magic_line_are_read() {
        // As pfilt and Xim wrote them: the command line first, no FORMAT, two EXPOSURE
        // lines, a PIXASPECT, a Latin-1 comment byte.
        let mut bytes = b"pfilt -x 2 -y 1 -e 2 old.pic\nXim format conversion by:\n\
            \tEXPOSURE=2\nEXPOSURE=2\nEXPOSURE=0.5\nPIXASPECT=1.5\n# caf\xe9\n\n-Y 1 +X 2\n"
            .to_vec();
        bytes.extend_from_slice(&[128, 128, 128, 129, 64, 64, 64, 130]);
        assert!(sniff(&bytes));
        assert_eq!(
            crate::io::Format::detect(&bytes),
            Some(crate::io::Format::Radiance)
        );
        let (img, _) = decode(&bytes).unwrap();
        assert_eq!((img.width(), img.height()), (2, 1));
        assert_eq!(img.rgb(0, 0), rgbe_to_float([128, 128, 128, 129]));
        assert_eq!(img.rgb(1, 0), rgbe_to_float([64, 64, 64, 130]));
        // EXPOSURE lines multiply (2 x 0.5); the indented one belongs to Xim's note and,
        // as for Radiance's isexpos(), is no EXPOSURE line.
        assert_eq!(img.exposure, 1.0);
        assert_eq!(img.pixel_aspect, 1.5);
        assert!(img.header.iter().any(|l| l.starts_with("pfilt -x 2")));
        // An empty header (the blank line first) is a header too.
        let mut empty = b"\n-Y 1 +X 1\n".to_vec();
        empty.extend_from_slice(&[128, 128, 128, 129]);
        assert_eq!(
            decode(&empty).unwrap().0.rgb(0, 0),
            rgbe_to_float([128, 128, 128, 129])
        );
        // Text that is not followed by a resolution string is not a picture.
        assert!(!sniff(b"m wall =\n c\n\nrd .5\n"));
        assert!(!sniff(b"P6\n2 1\n255\n\x00\x00\x00\x00\x00\x00"));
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
                adaptation: Adaptation::default(),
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
