//! Low-dynamic-range files, PNG and JPEG, through the `image` crate: read and
//! linearised, or written sRGB-encoded for the screen.
//!
//! References: W3C "Portable Network Graphics (PNG) Specification" (third edition),
//! §11.3.2 colour-space chunks (`cICP`, `iCCP`, `sRGB`, `gAMA`, `cHRM` and their
//! precedence); IEC 61966-2-1 (sRGB transfer curve and primaries); ITU-T T.81 / JFIF
//! 1.02 (JPEG; JFIF files are sRGB by convention).
//!
//! # Reading
//!
//! 8- and 16-bit PNG (grey, grey + alpha, RGB, RGBA, palette; lower bit depths are
//! expanded) and baseline/progressive JPEG. Samples are divided by 255 or 65535 and
//! linearised through the file's transfer function, chosen as the PNG specification
//! orders the chunks:
//!
//! 1. `cICP`: only BT.709 primaries with the sRGB curve (1, 13) are accepted; others
//!    (PQ, HLG, BT.2020 HDR PNGs) are refused with [`ErrorKind::Unsupported`] rather
//!    than decoded wrongly;
//! 2. `iCCP`: the profile is not interpreted; sRGB is assumed and
//!    [`LdrInfo::tag`] says [`ColourTag::IccAssumedSrgb`];
//! 3. `sRGB`: the sRGB curve;
//! 4. `gAMA` (file gamma γ, `sample = light^γ`): `light = sample^(1/γ)`, a pure power;
//!    `cHRM` next to it sets the primaries and white;
//! 5. nothing: the sRGB curve (the usual assumption for untagged files; JPEG always).
//!
//! Alpha is linear coverage, only divided by its maximum. Grey files become
//! [`Channels::Y`] (grey with alpha: grey RGBA). Colorimetry: sRGB (Rec. 709, D65)
//! unless `cHRM` said otherwise. An LDR file has no absolute scale: the photometric
//! scale is left at the Radiance default ([`RADIANCE_SCALE`], so display white
//! (1, 1, 1) reads as 179 cd/m²), exposure 1.
//!
//! # Writing
//!
//! The image is converted to linear sRGB primaries ([`Image::convert_colorimetry`]:
//! exact matrix, no white adaptation), every colour value multiplied by
//! `exposure` (× the auto-exposure factor when asked), clipped to [0, 1] (negative and
//! out-of-gamut values, NaN → 0), sRGB-encoded and rounded to 8 or 16 bits. The
//! image's own `exposure` field is not undone: the stored values are what is shown, as
//! Radiance's `ra_ppm -e`. PNG files carry `sRGB` (perceptual), with the `gAMA` 45455
//! and `cHRM` the specification recommends beside it, a `Software` and a `Comment`
//! (header lines) text chunk. JPEG is 8-bit, alpha dropped, `quality` 1–100.
//!
//! Auto exposure: the factor that maps the 99th percentile (nearest rank, over all
//! pixels) of max(R, G, B) in linear sRGB to 1.0, so that at most 1 % of the pixels
//! clip in any channel; if that percentile is 0, the largest value is used instead,
//! and for an all-black image the factor is 1. See [`auto_exposure`].

use std::borrow::Cow;
use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};

use candela_color::Transfer;
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ColorType, DynamicImage, ImageEncoder, ImageFormat};
use rayon::prelude::*;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image, RADIANCE_SCALE};

/// The PNG signature.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// Percentile of max(R, G, B) that auto exposure maps to display white.
pub const AUTO_EXPOSURE_PERCENTILE: f64 = 0.99;

/// Default JPEG quality.
pub const DEFAULT_JPEG_QUALITY: u8 = 90;

/// Which LDR container.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LdrFormat {
    /// PNG.
    Png,
    /// JPEG (JFIF / EXIF).
    Jpeg,
}

/// How a file's transfer function was determined (see the module notes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColourTag {
    /// A `cICP` chunk (BT.709 primaries, sRGB curve).
    Cicp,
    /// An `iCCP` profile that was not interpreted; sRGB assumed.
    IccAssumedSrgb,
    /// An `sRGB` chunk.
    Srgb,
    /// A `gAMA` chunk (with or without `cHRM`).
    Gamma,
    /// No colour information (or a JPEG): sRGB assumed.
    Untagged,
}

/// What an LDR file was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LdrInfo {
    /// PNG or JPEG.
    pub format: LdrFormat,
    /// Bits per sample in the file (PNG IHDR; 8 for JPEG).
    pub bit_depth: u8,
    /// The transfer function the samples were linearised with.
    pub transfer: Transfer,
    /// Where it came from.
    pub tag: ColourTag,
    /// Whether the file had an alpha channel (or a transparent palette).
    pub alpha: bool,
}

/// The encoding to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LdrEncoding {
    /// 8-bit sRGB PNG.
    Png8,
    /// 16-bit sRGB PNG.
    Png16,
    /// 8-bit sRGB JPEG (baseline, 4:2:0 as the `image` crate encodes).
    Jpeg,
}

/// Options for writing PNG or JPEG.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteOptions {
    /// Container and bit depth.
    pub encoding: LdrEncoding,
    /// Multiplier applied to every colour value (after auto exposure, if any).
    pub exposure: f64,
    /// Scale first so the 99th percentile of max(R, G, B) becomes 1 (module notes).
    pub auto_exposure: bool,
    /// JPEG quality, 1 (smallest) to 100 (best).
    pub quality: u8,
    /// PNG `Software` text (left out when empty).
    pub software: String,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            encoding: LdrEncoding::Png8,
            exposure: 1.0,
            auto_exposure: false,
            quality: DEFAULT_JPEG_QUALITY,
            software: format!("candela {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// Whether `bytes` start like a PNG or a JPEG, and which.
pub fn detect(bytes: &[u8]) -> Option<LdrFormat> {
    if bytes.starts_with(&PNG_SIGNATURE) {
        Some(LdrFormat::Png)
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some(LdrFormat::Jpeg)
    } else {
        None
    }
}

/// Whether `bytes` start like a PNG or a JPEG.
pub fn sniff(bytes: &[u8]) -> bool {
    detect(bytes).is_some()
}

/// Colour chunks and text found in a PNG.
#[derive(Debug, Default)]
struct PngChunks {
    bit_depth: u8,
    colour_type: u8,
    cicp: Option<[u8; 4]>,
    iccp: bool,
    srgb: bool,
    gamma: Option<f64>,
    chrm: Option<[[f64; 2]; 4]>,
    trns: bool,
    comments: Vec<String>,
}

/// Walk the PNG chunk list (lengths checked; a broken list just ends the walk and is
/// left to the decoder to report).
fn png_chunks(bytes: &[u8]) -> PngChunks {
    let mut c = PngChunks::default();
    let mut pos = PNG_SIGNATURE.len();
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    while pos + 8 <= bytes.len() {
        let len = be(&bytes[pos..]) as usize;
        let kind = &bytes[pos + 4..pos + 8];
        let Some(data) = bytes.get(pos + 8..(pos + 8).saturating_add(len)) else {
            break;
        };
        match kind {
            b"IHDR" if len >= 10 => {
                c.bit_depth = data[8];
                c.colour_type = data[9];
            }
            b"cICP" if len == 4 => c.cicp = Some([data[0], data[1], data[2], data[3]]),
            b"iCCP" => c.iccp = true,
            b"sRGB" => c.srgb = true,
            b"gAMA" if len == 4 => {
                let g = be(data) as f64 / 100_000.0;
                // A zero (or absurd) gamma is an error the specification says to ignore.
                if (0.01..=100.0).contains(&g) {
                    c.gamma = Some(g);
                }
            }
            b"cHRM" if len == 32 => {
                let v = |i: usize| be(&data[4 * i..]) as f64 / 100_000.0;
                c.chrm = Some([[v(2), v(3)], [v(4), v(5)], [v(6), v(7)], [v(0), v(1)]]);
            }
            b"tRNS" => c.trns = true,
            b"tEXt" => {
                if let Some(z) = data.iter().position(|&b| b == 0) {
                    if &data[..z] == b"Comment" {
                        // Latin-1 text.
                        let text: String = data[z + 1..].iter().map(|&b| b as char).collect();
                        c.comments.extend(text.lines().map(str::to_string));
                    }
                }
            }
            b"IEND" => break,
            _ => {}
        }
        pos = pos + 12 + len;
    }
    c
}

/// Turn an `image` crate error into an image error.
fn wrap(e: image::ImageError, what: &str) -> ImageError {
    use image::ImageError as E;
    let text = e.to_string();
    let eof = {
        let t = text.to_ascii_lowercase();
        t.contains("eof") || t.contains("end of file") || t.contains("unexpected end")
    };
    let kind = match &e {
        E::Unsupported(_) => ErrorKind::Unsupported,
        E::Limits(_) => ErrorKind::BadDimensions,
        E::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => ErrorKind::Truncated,
        E::Encoding(_) | E::Parameter(_) if what.starts_with("writing") => ErrorKind::CannotEncode,
        _ if eof => ErrorKind::Truncated,
        _ => ErrorKind::Malformed,
    };
    ImageError::new(kind, format!("{what}: {text}"), Position::None)
}

/// Read a PNG or JPEG from bytes, linearised through the transfer function the PNG
/// colour chunks name (PNG specification §11.3.2; IEC 61966-2-1 sRGB otherwise, and
/// always for JFIF JPEG); see the module notes.
pub fn decode(bytes: &[u8]) -> Result<(Image, LdrInfo)> {
    let Some(format) = detect(bytes) else {
        return Err(ImageError::new(
            ErrorKind::BadMagic,
            "neither a PNG (89 'PNG' 0d 0a 1a 0a) nor a JPEG (ff d8 ff)",
            Position::Byte(0),
        ));
    };
    catch_unwind(AssertUnwindSafe(|| decode_inner(bytes, format))).unwrap_or_else(|_| {
        Err(ImageError::new(
            ErrorKind::Malformed,
            "the PNG/JPEG decoder failed on malformed data",
            Position::None,
        ))
    })
}

fn decode_inner(bytes: &[u8], format: LdrFormat) -> Result<(Image, LdrInfo)> {
    let (image_format, name) = match format {
        LdrFormat::Png => (ImageFormat::Png, "PNG"),
        LdrFormat::Jpeg => (ImageFormat::Jpeg, "JPEG"),
    };
    // The header first: refuse absurd sizes before the decoder allocates.
    let (w, h) = image::io::Reader::with_format(Cursor::new(bytes), image_format)
        .into_dimensions()
        .map_err(|e| wrap(e, &format!("{name} header")))?;
    check_dimensions(w as u64, h as u64, Position::None)?;
    let mut reader = image::io::Reader::with_format(Cursor::new(bytes), image_format);
    let mut limits = image::io::Limits::default();
    limits.max_image_width = Some(w);
    limits.max_image_height = Some(h);
    limits.max_alloc = Some(w as u64 * h as u64 * 8 + (64 << 20));
    reader.limits(limits);
    let decoded = reader
        .decode()
        .map_err(|e| wrap(e, &format!("{name} data")))?;

    let (chunks, mut transfer, mut tag, mut colorimetry) = match format {
        LdrFormat::Jpeg => (
            PngChunks {
                bit_depth: 8,
                ..Default::default()
            },
            Transfer::Srgb,
            ColourTag::Untagged,
            Colorimetry::srgb(),
        ),
        LdrFormat::Png => (
            png_chunks(bytes),
            Transfer::Srgb,
            ColourTag::Untagged,
            Colorimetry::srgb(),
        ),
    };
    if let Some(cicp) = chunks.cicp {
        if cicp[0] != 1 || cicp[1] != 13 || cicp[2] != 0 {
            return Err(ImageError::new(
                ErrorKind::Unsupported,
                format!(
                    "PNG cICP colour primaries {} / transfer {} / matrix {} (only BT.709 with the sRGB curve, 1/13/0, is read; HDR PNGs are not)",
                    cicp[0], cicp[1], cicp[2]
                ),
                Position::None,
            ));
        }
        tag = ColourTag::Cicp;
    } else if chunks.iccp {
        tag = ColourTag::IccAssumedSrgb;
    } else if chunks.srgb {
        tag = ColourTag::Srgb;
    } else if let Some(g) = chunks.gamma {
        tag = ColourTag::Gamma;
        transfer = Transfer::Gamma(1.0 / g);
        if let Some(c) = chunks.chrm {
            let col = Colorimetry::Rgb {
                primaries: [c[0], c[1], c[2]],
                white: c[3],
            };
            if col.to_xyz_matrix().is_ok_and(|m| m.inverse().is_ok()) {
                colorimetry = col;
                if col.approx_eq(&Colorimetry::srgb()) {
                    colorimetry = Colorimetry::srgb();
                }
            }
        }
    }

    let alpha = decoded.color().has_alpha() || chunks.trns;
    let (channels, values) = linearise(decoded, transfer)?;
    let mut img = Image::from_data(w, h, channels, values)?;
    img.colorimetry = colorimetry;
    img.photometric_scale = RADIANCE_SCALE;
    img.exposure = 1.0;
    img.header = chunks.comments;
    let bit_depth = match format {
        LdrFormat::Jpeg => 8,
        LdrFormat::Png => chunks.bit_depth,
    };
    Ok((
        img,
        LdrInfo {
            format,
            bit_depth,
            transfer,
            tag,
            alpha,
        },
    ))
}

/// Linear values of decoded samples: (layout, interleaved f32).
fn linearise(decoded: DynamicImage, transfer: Transfer) -> Result<(Channels, Vec<f32>)> {
    let lut8: Vec<f32> = (0..256)
        .map(|v| transfer.decode(v as f64 / 255.0) as f32)
        .collect();
    let lut16 = || -> Vec<f32> {
        (0..65536)
            .map(|v| transfer.decode(v as f64 / 65535.0) as f32)
            .collect()
    };
    // (samples per pixel in, layout out, grey expanded to RGB?)
    fn convert<T: Copy + Into<u32> + Sync>(
        samples: &[T],
        c_in: usize,
        lut: &[f32],
        max: f32,
    ) -> (Channels, Vec<f32>) {
        let (channels, c_out) = match c_in {
            1 => (Channels::Y, 1),
            2 | 4 => (Channels::Rgba, 4),
            _ => (Channels::Rgb, 3),
        };
        let n = samples.len() / c_in;
        let mut out = vec![0f32; n * c_out];
        out.par_chunks_mut(c_out * 4096)
            .zip(samples.par_chunks(c_in * 4096))
            .for_each(|(dst, src)| {
                for (d, s) in dst.chunks_exact_mut(c_out).zip(src.chunks_exact(c_in)) {
                    let lin = |v: T| lut[v.into() as usize];
                    match c_in {
                        1 => d[0] = lin(s[0]),
                        2 => {
                            let g = lin(s[0]);
                            d.copy_from_slice(&[g, g, g, s[1].into() as f32 / max]);
                        }
                        3 => d.copy_from_slice(&[lin(s[0]), lin(s[1]), lin(s[2])]),
                        _ => d.copy_from_slice(&[
                            lin(s[0]),
                            lin(s[1]),
                            lin(s[2]),
                            s[3].into() as f32 / max,
                        ]),
                    }
                }
            });
        (channels, out)
    }
    Ok(match decoded {
        DynamicImage::ImageLuma8(b) => convert(b.as_raw(), 1, &lut8, 255.0),
        DynamicImage::ImageLumaA8(b) => convert(b.as_raw(), 2, &lut8, 255.0),
        DynamicImage::ImageRgb8(b) => convert(b.as_raw(), 3, &lut8, 255.0),
        DynamicImage::ImageRgba8(b) => convert(b.as_raw(), 4, &lut8, 255.0),
        DynamicImage::ImageLuma16(b) => convert(b.as_raw(), 1, &lut16(), 65535.0),
        DynamicImage::ImageLumaA16(b) => convert(b.as_raw(), 2, &lut16(), 65535.0),
        DynamicImage::ImageRgb16(b) => convert(b.as_raw(), 3, &lut16(), 65535.0),
        DynamicImage::ImageRgba16(b) => convert(b.as_raw(), 4, &lut16(), 65535.0),
        other => {
            return Err(ImageError::new(
                ErrorKind::Unsupported,
                format!("decoded sample layout {:?}", other.color()),
                Position::None,
            ))
        }
    })
}

/// The image in linear sRGB primaries (borrowed when it already is, or grey).
fn in_srgb(img: &Image) -> Result<Cow<'_, Image>> {
    if img.channels() == Channels::Y || img.colorimetry.approx_eq(&Colorimetry::srgb()) {
        return Ok(Cow::Borrowed(img));
    }
    let mut c = img.clone();
    c.convert_colorimetry(Colorimetry::srgb())?;
    Ok(Cow::Owned(c))
}

/// The auto-exposure factor of an image already in sRGB primaries.
fn auto_factor(img: &Image) -> f64 {
    let c = img.channels().count();
    let colour = if c == 1 { 1 } else { 3 };
    let mut peaks: Vec<f32> = img
        .data()
        .chunks_exact(c)
        .map(|p| {
            p[..colour]
                .iter()
                .filter(|v| v.is_finite())
                .fold(0f32, |m, &v| m.max(v))
        })
        .collect();
    let n = peaks.len();
    let rank = ((AUTO_EXPOSURE_PERCENTILE * n as f64).ceil() as usize).clamp(1, n) - 1;
    let (_, p, _) = peaks.select_nth_unstable_by(rank, |a, b| a.total_cmp(b));
    let mut level = *p as f64;
    if level <= 0.0 {
        level = peaks.iter().fold(0f32, |m, &v| m.max(v)) as f64;
    }
    if level > 0.0 && level.is_finite() {
        1.0 / level
    } else {
        1.0
    }
}

/// The factor auto exposure would apply to `img` (module notes): 1 / the 99th
/// percentile of max(R, G, B) in linear sRGB primaries.
pub fn auto_exposure(img: &Image) -> Result<f64> {
    Ok(auto_factor(in_srgb(img)?.as_ref()))
}

/// CRC-32 (ISO 3309, as PNG uses it) of some bytes.
fn crc32(parts: &[&[u8]]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for part in parts {
        for &b in *part {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    0xedb8_8320 ^ (crc >> 1)
                } else {
                    crc >> 1
                };
            }
        }
    }
    !crc
}

/// One PNG chunk.
fn png_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut c = Vec::with_capacity(data.len() + 12);
    c.extend_from_slice(&(data.len() as u32).to_be_bytes());
    c.extend_from_slice(kind);
    c.extend_from_slice(data);
    c.extend_from_slice(&crc32(&[kind, data]).to_be_bytes());
    c
}

/// A tEXt chunk, if the text is Latin-1 without NUL.
fn text_chunk(keyword: &str, text: &str) -> Option<Vec<u8>> {
    let bytes: Option<Vec<u8>> = text
        .chars()
        .map(|c| u8::try_from(c as u32).ok().filter(|&b| b != 0))
        .collect();
    let mut data = keyword.as_bytes().to_vec();
    data.push(0);
    data.extend_from_slice(&bytes?);
    Some(png_chunk(b"tEXt", &data))
}

/// 8-bit sRGB codes of linear values in 0..=1, `round(255 · encode(v))`, by lookup:
/// code i covers the linear values from the decoded midpoint below it, so the code is
/// the number of midpoints <= v (the same result without a power function per
/// sample). A table over `v` in steps of 1/[`Srgb8::CELLS`] gives the count at the
/// cell below v's; the midpoints are further apart (over 3e-4) than those two cells
/// are wide, so at most one more midpoint lies at or below v, and one branch-free
/// comparison gives the exact count, equal to a binary search over the midpoints
/// without its unpredictable branches.
pub struct Srgb8 {
    /// The 255 midpoints, then +inf (the comparison past the last one is false).
    midpoints: [f64; 256],
    /// The least f32 at or above each midpoint: for an f32 `v`, `midpoints[c] <= v`
    /// exactly when `midpoints_f32[c] <= v`.
    midpoints_f32: [f32; 256],
    /// `start[j]`: midpoints <= (j − 1) / CELLS, a lower bound for any v in cell j.
    start: Box<[u8; Srgb8::CELLS + 1]>,
}

impl Srgb8 {
    /// Table cells over 0..=1.
    const CELLS: usize = 8192;

    /// Build the table (8 193 cells; microseconds).
    pub fn new() -> Srgb8 {
        let mut midpoints = [f64::INFINITY; 256];
        for (i, m) in midpoints.iter_mut().take(255).enumerate() {
            *m = Transfer::Srgb.decode((i as f64 + 0.5) / 255.0);
        }
        let mut start = Box::new([0u8; Self::CELLS + 1]);
        for (j, s) in start.iter_mut().enumerate() {
            let lower = (j as f64 - 1.0) / Self::CELLS as f64;
            *s = midpoints.partition_point(|&t| t <= lower) as u8;
        }
        let midpoints_f32 = midpoints.map(|m| {
            let f = m as f32;
            if (f as f64) < m {
                f.next_up()
            } else {
                f
            }
        });
        Srgb8 {
            midpoints,
            midpoints_f32,
            start,
        }
    }

    /// The code of `v`, which must lie in 0..=1.
    pub fn code(&self, v: f64) -> u8 {
        // `v * CELLS` truncated is at most CELLS, and v >= (j − 1) / CELLS even where
        // the product rounded up to j; v < (j + 1) / CELLS.
        let j = ((v * Self::CELLS as f64) as usize).min(Self::CELLS);
        let c = self.start[j] as usize;
        (c + (self.midpoints[c] <= v) as usize) as u8
    }

    /// Codes of linear values, clamped to 0..=1 first (NaN gives 0): the same codes as
    /// [`encode`] writes for an sRGB picture at exposure 1.
    pub fn encode_row(&self, linear: &[f32], codes: &mut [u8]) {
        srgb8_row(self, linear, codes)
    }
}

crate::cpu_dispatch! {
    /// [`Srgb8::encode_row`]: the same count as [`Srgb8::code`] in f32 (v · CELLS is
    /// exact in either precision, and the f32 midpoints compare with an f32 as the f64
    /// ones do). The cells come from a loop that vectorises; the reads follow in a
    /// second one.
    fn srgb8_row(table: &Srgb8, linear: &[f32], codes: &mut [u8]) {
        const CHUNK: usize = 64;
        for (codes, linear) in codes.chunks_mut(CHUNK).zip(linear.chunks(CHUNK)) {
            let mut v = [0f32; CHUNK];
            let mut cell = [0i32; CHUNK];
            for ((v, cell), &x) in v.iter_mut().zip(cell.iter_mut()).zip(linear) {
                // `max` takes 0 for NaN (`clamp` would keep it); the cell is in 0..=CELLS.
                #[allow(clippy::manual_clamp)]
                let clamped = x.max(0.0).min(1.0);
                *v = clamped;
                *cell = (*v * Srgb8::CELLS as f32) as i32;
            }
            for ((c, &v), &cell) in codes.iter_mut().zip(&v).zip(&cell) {
                let k = table.start[(cell as usize).min(Srgb8::CELLS)];
                *c = k + (table.midpoints_f32[k as usize] <= v) as u8;
            }
        }
    }
}

impl Default for Srgb8 {
    fn default() -> Self {
        Srgb8::new()
    }
}

/// An 8-bit picture already encoded with the sRGB curve (interleaved, top row first),
/// for writing as PNG or JPEG without a float picture in between.
#[derive(Debug, Clone)]
pub struct Codes8 {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Channels: grey, RGB or RGBA (alpha is linear coverage, as 8-bit).
    pub channels: Channels,
    /// `width · height · channels` codes.
    pub data: Vec<u8>,
    /// Header lines, written as a PNG `Comment` (as [`encode`] does).
    pub header: Vec<String>,
}

/// Encode an image as an sRGB PNG (with the `sRGB`, `gAMA`, `cHRM` chunks of PNG
/// specification §11.3.2) or a baseline JFIF JPEG (ITU-T T.81), values encoded with
/// the IEC 61966-2-1 curve; see the module notes.
pub fn encode(img: &Image, options: &WriteOptions) -> Result<Vec<u8>> {
    let bad = |m: String| ImageError::new(ErrorKind::CannotEncode, m, Position::None);
    if !(options.exposure.is_finite() && options.exposure > 0.0) {
        return Err(bad(format!(
            "exposure multiplier {} must be positive and finite",
            options.exposure
        )));
    }
    check_jpeg(img.width(), img.height(), options)?;
    let lin = in_srgb(img)?;
    let k = options.exposure
        * if options.auto_exposure {
            auto_factor(&lin)
        } else {
            1.0
        };
    let (w, h) = (img.width(), img.height());
    let c_in = img.channels().count();
    let c_out = match (img.channels(), options.encoding) {
        (Channels::Y, _) => 1,
        (Channels::Rgba, LdrEncoding::Png8 | LdrEncoding::Png16) => 4,
        _ => 3,
    };
    let max = if options.encoding == LdrEncoding::Png16 {
        65535.0
    } else {
        255.0
    };
    let srgb8 = Srgb8::new();
    let clamp = |v: f32, colour: bool| -> f64 {
        let v = if colour { v as f64 * k } else { v as f64 };
        if v.is_nan() {
            0.0
        } else {
            v.clamp(0.0, 1.0)
        }
    };
    // Samples of `CHUNK` pixels per task, converted straight to the encoder's bytes.
    const CHUNK: usize = 4096;
    let n = w as usize * h as usize * c_out;
    let bytes: Vec<u8> = if max == 255.0 {
        let mut bytes = vec![0u8; n];
        bytes
            .par_chunks_mut(c_out * CHUNK)
            .zip(lin.data().par_chunks(c_in * CHUNK))
            .for_each(|(dst, src)| {
                for (d, s) in dst.chunks_exact_mut(c_out).zip(src.chunks_exact(c_in)) {
                    for (i, v) in d.iter_mut().enumerate() {
                        let colour = i < 3;
                        let x = clamp(s[i], colour);
                        *v = if colour {
                            srgb8.code(x)
                        } else {
                            (x * max).round() as u8
                        };
                    }
                }
            });
        bytes
    } else {
        // The PNG encoder takes 16-bit samples in native byte order.
        let mut bytes = vec![0u8; 2 * n];
        bytes
            .par_chunks_mut(2 * c_out * CHUNK)
            .zip(lin.data().par_chunks(c_in * CHUNK))
            .for_each(|(dst, src)| {
                for (d, s) in dst.chunks_exact_mut(2 * c_out).zip(src.chunks_exact(c_in)) {
                    for (i, v) in d.chunks_exact_mut(2).enumerate() {
                        let colour = i < 3;
                        let x = clamp(s[i], colour);
                        let e = if colour { Transfer::Srgb.encode(x) } else { x };
                        let q = (e * max).round().clamp(0.0, max) as u16;
                        v.copy_from_slice(&q.to_ne_bytes());
                    }
                }
            });
        bytes
    };
    let sixteen = max != 255.0;
    container(w, h, c_out, sixteen, &bytes, &img.header, options)
}

/// Encode 8-bit sRGB codes as PNG or JPEG (`options.encoding` must not be 16-bit PNG;
/// exposure and auto exposure do not apply to codes).
pub fn encode_codes(codes: &Codes8, options: &WriteOptions) -> Result<Vec<u8>> {
    let bad = |m: String| ImageError::new(ErrorKind::CannotEncode, m, Position::None);
    if options.encoding == LdrEncoding::Png16 {
        return Err(bad("8-bit codes cannot be written as a 16-bit PNG".into()));
    }
    let c = codes.channels.count();
    let n = codes.width as usize * codes.height as usize * c;
    if codes.data.len() != n {
        return Err(bad(format!(
            "{} codes for a {} x {} picture of {c} channels",
            codes.data.len(),
            codes.width,
            codes.height
        )));
    }
    if codes.channels == Channels::Rgba && options.encoding == LdrEncoding::Jpeg {
        return Err(bad("JPEG has no alpha channel".into()));
    }
    check_jpeg(codes.width, codes.height, options)?;
    container(
        codes.width,
        codes.height,
        c,
        false,
        &codes.data,
        &codes.header,
        options,
    )
}

/// JPEG's limits on quality and size.
fn check_jpeg(w: u32, h: u32, options: &WriteOptions) -> Result<()> {
    let bad = |m: String| ImageError::new(ErrorKind::CannotEncode, m, Position::None);
    if options.encoding == LdrEncoding::Jpeg {
        if !(1..=100).contains(&options.quality) {
            return Err(bad(format!(
                "JPEG quality {} is outside 1..100",
                options.quality
            )));
        }
        if w > 65535 || h > 65535 {
            return Err(bad(format!(
                "{} x {} is larger than JPEG's 65535 x 65535",
                w, h
            )));
        }
    }
    Ok(())
}

/// The PNG or JPEG stream of encoder-ready samples (`c_out` channels, 16-bit samples in
/// native byte order when `sixteen`).
fn container(
    w: u32,
    h: u32,
    c_out: usize,
    sixteen: bool,
    bytes: &[u8],
    header: &[String],
    options: &WriteOptions,
) -> Result<Vec<u8>> {
    let colour_type = |sixteen: bool| match (c_out, sixteen) {
        (1, false) => ColorType::L8,
        (3, false) => ColorType::Rgb8,
        (4, false) => ColorType::Rgba8,
        (1, true) => ColorType::L16,
        (3, true) => ColorType::Rgb16,
        _ => ColorType::Rgba16,
    };
    let mut out = Vec::new();
    match options.encoding {
        LdrEncoding::Jpeg => {
            JpegEncoder::new_with_quality(&mut out, options.quality)
                .encode(bytes, w, h, colour_type(false))
                .map_err(|e| wrap(e, "writing JPEG"))?;
        }
        LdrEncoding::Png8 | LdrEncoding::Png16 => {
            let mut png = Vec::new();
            PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::Adaptive)
                .write_image(bytes, w, h, colour_type(sixteen))
                .map_err(|e| wrap(e, "writing PNG"))?;
            // Colour and text chunks right after IHDR (8 + 25 bytes).
            let ihdr_end = PNG_SIGNATURE.len() + 25;
            out.extend_from_slice(&png[..ihdr_end]);
            out.extend(png_chunk(b"sRGB", &[0]));
            out.extend(png_chunk(b"gAMA", &45455u32.to_be_bytes()));
            let chrm: Vec<u8> = [31270u32, 32900, 64000, 33000, 30000, 60000, 15000, 6000]
                .iter()
                .flat_map(|v| v.to_be_bytes())
                .collect();
            out.extend(png_chunk(b"cHRM", &chrm));
            if !options.software.is_empty() {
                out.extend(text_chunk("Software", &options.software).unwrap_or_default());
            }
            let comments: Vec<&str> = header
                .iter()
                .map(|l| l.as_str())
                .filter(|l| !l.is_empty() && !l.contains('\n'))
                .collect();
            if !comments.is_empty() {
                out.extend(text_chunk("Comment", &comments.join("\n")).unwrap_or_default());
            }
            out.extend_from_slice(&png[ihdr_end..]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {

    #[test]
    fn eight_bit_table_equals_the_binary_search() {
        let s = Srgb8::new();
        let search = |v: f64| s.midpoints[..255].partition_point(|&t| t <= v) as u8;
        // The premise of the single comparison.
        let gap = s.midpoints[..255].windows(2).map(|m| m[1] - m[0]);
        assert!(gap.fold(f64::INFINITY, f64::min) > 2.0 / Srgb8::CELLS as f64);
        let mut probe: Vec<f64> = vec![0.0, 1.0, 1e-300, 1.0 - 1e-16];
        for &m in &s.midpoints {
            probe.extend([m, m.next_up(), m.next_down()]);
        }
        for i in 0..=200_000 {
            probe.push(i as f64 / 200_000.0);
            probe.push((i as f32 / 200_000.0) as f64);
        }
        for j in 0..=Srgb8::CELLS {
            let e = j as f64 / Srgb8::CELLS as f64;
            probe.extend([e, e.next_up(), e.next_down()]);
        }
        for v in probe.into_iter().filter(|v| (0.0..=1.0).contains(v)) {
            assert_eq!(s.code(v), search(v), "{v:e}");
        }
    }

    #[test]
    fn row_codes_equal_the_single_codes() {
        let s = Srgb8::new();
        let mut probe: Vec<f32> = vec![f32::NAN, -1.0, 0.0, 1.0, 2.0, f32::INFINITY, 1e-40];
        for &m in &s.midpoints[..255] {
            let f = m as f32;
            probe.extend([f, f.next_up(), f.next_down()]);
        }
        probe.extend((0..=100_000).map(|i| i as f32 / 100_000.0));
        let mut codes = vec![0u8; probe.len()];
        s.encode_row(&probe, &mut codes);
        for (&v, &c) in probe.iter().zip(&codes) {
            let want = if v.is_nan() {
                0.0
            } else {
                (v as f64).clamp(0.0, 1.0)
            };
            assert_eq!(c, s.code(want), "{v:e}");
        }
    }

    #[test]
    fn eight_bit_lookup_equals_rounding_the_curve() {
        let n = 40_000u32;
        let data: Vec<f32> = (0..n)
            .flat_map(|i| {
                let v = (i as f32 / n as f32).powi(3) * 1.1;
                [v, v * 0.5, 1.0 - v.min(1.0)]
            })
            .collect();
        let mut img = Image::from_data(n, 1, Channels::Rgb, data.clone()).unwrap();
        img.colorimetry = Colorimetry::srgb();
        let png = encode(&img, &WriteOptions::default()).unwrap();
        let (back, _) = decode(&png).unwrap();
        let code = |v: f64| (Transfer::Srgb.encode(v.clamp(0.0, 1.0)) * 255.0).round();
        for (a, b) in data.iter().zip(back.data()) {
            assert_eq!(code(*a as f64), code(*b as f64), "{a}");
        }
    }

    use super::*;

    /// Linear sRGB values covering 0..1 and a little beyond.
    fn test_image(w: u32, h: u32, channels: Channels) -> Image {
        let n = (w * h) as usize * channels.count();
        let data = (0..n)
            .map(|i| ((i * 7919) % 1000) as f32 / 990.0 - 0.005)
            .collect();
        let mut img = Image::from_data(w, h, channels, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        img
    }

    fn encoded(v: f32) -> f64 {
        Transfer::Srgb.encode((v as f64).clamp(0.0, 1.0))
    }

    #[test]
    fn png16_round_trip_is_within_one_code() {
        for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
            let img = test_image(31, 17, channels);
            let opts = WriteOptions {
                encoding: LdrEncoding::Png16,
                ..Default::default()
            };
            let bytes = encode(&img, &opts).unwrap();
            let (back, info) = decode(&bytes).unwrap();
            assert_eq!(info.bit_depth, 16);
            assert_eq!(info.tag, ColourTag::Srgb);
            assert_eq!(info.alpha, channels == Channels::Rgba);
            assert_eq!(back.channels(), channels);
            assert_eq!(back.colorimetry, Colorimetry::srgb());
            assert_eq!(back.photometric_scale, RADIANCE_SCALE);
            let c = channels.count();
            for (i, (a, b)) in img.data().iter().zip(back.data()).enumerate() {
                let alpha = channels == Channels::Rgba && i % c == 3;
                let (want, got) = if alpha {
                    (a.clamp(0.0, 1.0) as f64, *b as f64)
                } else {
                    (encoded(*a), encoded(*b))
                };
                assert!((want - got).abs() <= 1.0 / 65535.0, "{i}: {a} -> {b}");
            }
        }
    }

    #[test]
    fn png8_and_jpeg_round_trips() {
        let img = test_image(24, 16, Channels::Rgb);
        let (back, info) = decode(&encode(&img, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(info.bit_depth, 8);
        for (a, b) in img.data().iter().zip(back.data()) {
            assert!((encoded(*a) - encoded(*b)).abs() <= 0.5 / 255.0 + 1e-6);
        }
        // JPEG: a smooth image survives within a few codes at high quality.
        let mut smooth = Image::new(64, 32, Channels::Rgb).unwrap();
        smooth.colorimetry = Colorimetry::srgb();
        for y in 0..32 {
            for (x, p) in smooth.row_mut(y).chunks_exact_mut(3).enumerate() {
                let t = x as f32 / 63.0;
                p.copy_from_slice(&[t * t, 0.2 + 0.5 * (y as f32 / 31.0), 0.5]);
            }
        }
        let opts = WriteOptions {
            encoding: LdrEncoding::Jpeg,
            quality: 95,
            ..Default::default()
        };
        let bytes = encode(&smooth, &opts).unwrap();
        assert!(bytes.starts_with(&[0xff, 0xd8, 0xff]));
        let (back, info) = decode(&bytes).unwrap();
        assert_eq!(info.format, LdrFormat::Jpeg);
        assert_eq!(info.tag, ColourTag::Untagged);
        let worst = smooth
            .data()
            .iter()
            .zip(back.data())
            .map(|(a, b)| (encoded(*a) - encoded(*b)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 6.0 / 255.0, "{worst}");
        // RGBA as JPEG drops alpha; quality 0 is refused.
        let rgba = test_image(8, 8, Channels::Rgba);
        assert_eq!(
            decode(&encode(&rgba, &opts).unwrap()).unwrap().0.channels(),
            Channels::Rgb
        );
        let q0 = WriteOptions { quality: 0, ..opts };
        assert_eq!(
            encode(&rgba, &q0).unwrap_err().kind,
            ErrorKind::CannotEncode
        );
    }

    #[test]
    fn writing_converts_to_srgb_exposes_and_clips() {
        // A Radiance-primaries colour is converted, not copied.
        let mut img =
            Image::from_data(2, 1, Channels::Rgb, vec![0.2, 0.4, 0.1, 2.0, -1.0, 0.5]).unwrap();
        img.colorimetry = Colorimetry::radiance();
        let opts = WriteOptions {
            encoding: LdrEncoding::Png16,
            exposure: 0.5,
            ..Default::default()
        };
        let (back, _) = decode(&encode(&img, &opts).unwrap()).unwrap();
        let mut want = img.clone();
        want.convert_colorimetry(Colorimetry::srgb()).unwrap();
        for (a, b) in want.data().iter().zip(back.data()) {
            assert!(
                (encoded(a * 0.5) - encoded(*b)).abs() <= 1.0 / 65535.0,
                "{a} {b}"
            );
        }
        // Out of gamut: negative clips to 0, above 1 to 1.
        assert_eq!(back.rgb(1, 0)[1], 0.0);
        let mut bright =
            Image::from_data(1, 1, Channels::Rgb, vec![5.0, f32::NAN, f32::INFINITY]).unwrap();
        bright.colorimetry = Colorimetry::srgb();
        let (back, _) = decode(&encode(&bright, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.rgb(0, 0), [1.0, 0.0, 1.0]);
    }

    #[test]
    fn auto_exposure_maps_the_99th_percentile_to_white() {
        // 1000 pixels: 990 at 0.1, 10 at 100 (the highlights that may clip).
        let mut data = vec![0.1f32; 3 * 1000];
        for p in data.chunks_exact_mut(3).skip(990) {
            p.copy_from_slice(&[100.0, 50.0, 1.0]);
        }
        let mut img = Image::from_data(100, 10, Channels::Rgb, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        assert!((auto_exposure(&img).unwrap() - 10.0).abs() < 1e-6);
        let opts = WriteOptions {
            auto_exposure: true,
            ..Default::default()
        };
        let (back, _) = decode(&encode(&img, &opts).unwrap()).unwrap();
        assert_eq!(back.rgb(0, 0), [1.0, 1.0, 1.0]);
        // Mostly black: the largest value is used; all black: factor 1.
        let mut sparse = Image::new(10, 10, Channels::Y).unwrap();
        sparse.data_mut()[5] = 4.0;
        assert_eq!(auto_exposure(&sparse).unwrap(), 0.25);
        assert_eq!(
            auto_exposure(&Image::new(3, 3, Channels::Rgb).unwrap()).unwrap(),
            1.0
        );
    }

    /// A PNG whose colour chunks (after IHDR) are replaced by `chunks`.
    fn png_with(chunks: &[Vec<u8>], img: &Image) -> Vec<u8> {
        let opts = WriteOptions {
            encoding: LdrEncoding::Png16,
            software: String::new(),
            ..Default::default()
        };
        let bytes = encode(img, &opts).unwrap();
        let ihdr_end = 33;
        let colour = 13 + 16 + 44; // sRGB, gAMA, cHRM chunks
        let mut out = bytes[..ihdr_end].to_vec();
        for c in chunks {
            out.extend_from_slice(c);
        }
        out.extend_from_slice(&bytes[ihdr_end + colour..]);
        out
    }

    #[test]
    fn png_colour_chunks_choose_the_transfer_function() {
        let img = Image::from_data(1, 1, Channels::Y, vec![0.5]).unwrap();
        let code = (Transfer::Srgb.encode(0.5) * 65535.0).round() / 65535.0;
        // gAMA alone: a pure power with exponent 1/gamma.
        let g = png_with(&[png_chunk(b"gAMA", &50000u32.to_be_bytes())], &img);
        let (back, info) = decode(&g).unwrap();
        assert_eq!(info.tag, ColourTag::Gamma);
        assert_eq!(info.transfer, Transfer::Gamma(2.0));
        assert!((back.data()[0] as f64 - code * code).abs() < 1e-6);
        // gAMA + cHRM: the chromaticities are used.
        let chrm: Vec<u8> = [31270u32, 32900, 70800, 29200, 17000, 79700, 13100, 4600]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let gc = png_with(
            &[
                png_chunk(b"gAMA", &45455u32.to_be_bytes()),
                png_chunk(b"cHRM", &chrm),
            ],
            &img,
        );
        let (back, _) = decode(&gc).unwrap();
        assert!(back
            .colorimetry
            .approx_eq(&Colorimetry::from_space(&candela_color::RgbSpace::rec2020())));
        // sRGB wins over gAMA; iCCP is noted and sRGB assumed; nothing means sRGB.
        let sg = png_with(
            &[
                png_chunk(b"sRGB", &[0]),
                png_chunk(b"gAMA", &50000u32.to_be_bytes()),
            ],
            &img,
        );
        assert_eq!(decode(&sg).unwrap().1.tag, ColourTag::Srgb);
        let icc = png_with(
            &[png_chunk(b"iCCP", b"x\0\0\x78\x9c\x03\0\0\0\0\x01")],
            &img,
        );
        let (back, info) = decode(&icc).unwrap();
        assert_eq!(info.tag, ColourTag::IccAssumedSrgb);
        assert!((back.data()[0] as f64 - 0.5).abs() < 1e-4);
        let none = png_with(&[], &img);
        let (back, info) = decode(&none).unwrap();
        assert_eq!(info.tag, ColourTag::Untagged);
        assert!((back.data()[0] as f64 - 0.5).abs() < 1e-4);
        // HDR cICP (BT.2020 PQ) is refused; BT.709 sRGB is fine.
        let pq = png_with(&[png_chunk(b"cICP", &[9, 16, 0, 1])], &img);
        assert_eq!(decode(&pq).unwrap_err().kind, ErrorKind::Unsupported);
        let sdr = png_with(&[png_chunk(b"cICP", &[1, 13, 0, 1])], &img);
        assert_eq!(decode(&sdr).unwrap().1.tag, ColourTag::Cicp);
    }

    #[test]
    fn provenance_text_survives_in_png() {
        let mut img = test_image(3, 2, Channels::Rgb);
        img.header = vec!["rpict -ab 2 scene.oct".into(), "pcond -h".into()];
        let (back, _) = decode(&encode(&img, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.header, img.header);
        assert_eq!(crc32(&[b"IEND"]), 0xae42_6082);
    }

    #[test]
    fn hostile_inputs_are_errors() {
        assert_eq!(decode(b"GIF89a").unwrap_err().kind, ErrorKind::BadMagic);
        assert_eq!(decode(b"").unwrap_err().kind, ErrorKind::BadMagic);
        for enc in [LdrEncoding::Png8, LdrEncoding::Jpeg] {
            let opts = WriteOptions {
                encoding: enc,
                ..Default::default()
            };
            let good = encode(&test_image(19, 13, Channels::Rgb), &opts).unwrap();
            for cut in (0..good.len()).step_by(7) {
                assert!(decode(&good[..cut]).is_err(), "{enc:?} cut {cut}");
            }
        }
        // A PNG header announcing 2^20 x 2^20 is refused before decoding.
        let mut huge = encode(&test_image(2, 2, Channels::Rgb), &WriteOptions::default()).unwrap();
        huge[16..20].copy_from_slice(&(1u32 << 20).to_be_bytes());
        huge[20..24].copy_from_slice(&(1u32 << 20).to_be_bytes());
        let crc = crc32(&[&huge[12..29]]);
        huge[29..33].copy_from_slice(&crc.to_be_bytes());
        assert_eq!(decode(&huge).unwrap_err().kind, ErrorKind::BadDimensions);
    }

    /// Fixed seed: the same mutations on every run.
    const SEED: u64 = 0x1d7_2026;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 300,
            failure_persistence: None,
            rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
            rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
            ..Default::default()
        })]
        #[test]
        fn mutated_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..16, jpeg in proptest::bool::ANY) {
            let opts = WriteOptions {
                encoding: if jpeg { LdrEncoding::Jpeg } else { LdrEncoding::Png16 },
                ..Default::default()
            };
            let good = encode(&test_image(9, 6, Channels::Rgba), &opts).unwrap();
            crate::test_support::for_each_mutant(&good, seed, flips, |b| {
                let _ = decode(b);
            });
        }
    }
}
