//! TIFF images for HDR work: LogLuv (seed App. E; Larson 1998, "LogLuv encoding for
//! full-gamut, high-dynamic range images", as libtiff's SGILOG and SGILOG24 codecs store
//! it), 32-bit float, 16-bit and 8-bit integer RGB and grey.
//!
//! A small TIFF 6.0 container is written here rather than taken from a crate: the `tiff`
//! crate has no SGILOG codec, and the LogLuv codings must follow libtiff's `tif_luv.c`
//! exactly (its rounding, its run-length choices, its neutral and out-of-gamut rules) so
//! files decode to the same bits and encode to the same bytes as libtiff with
//! SGILOGENCODE_NODITHER. What the container handles: little- and big-endian classic TIFF,
//! the first image directory, strips (contiguous or separate planes for sample data),
//! Orientation 1-8, compression None, PackBits, SGILOG and SGILOG24. It refuses, with a
//! typed error, BigTIFF, tiles, predictors and other compressions.
//!
//! Colorimetry: LogLuv pixels are CIE XYZ ([`Colorimetry::Xyz`]; LogL16 gives
//! [`Channels::Y`]). Other images take their primaries and white from the TIFF tags
//! PrimaryChromaticities (319) and WhitePoint (318), Rec. 709 / D65 where absent; XYZ
//! float images are written with primaries (1,0), (0,1), (0,0) and white (1/3, 1/3) and
//! read back as XYZ. The StoNits tag (37439, App. E "TIFFTAG_STONITS": candelas per m² per
//! unit of Y) is [`Image::photometric_scale`]; where absent the scale is 1 (uncalibrated,
//! as libvips and pfstools assume). Integer samples are read as linear values
//! v / (2^bits - 1); no transfer function is applied.

pub mod logluv;

use rayon::prelude::*;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image};

const TAG_IMAGE_WIDTH: u16 = 256;
const TAG_IMAGE_LENGTH: u16 = 257;
const TAG_BITS_PER_SAMPLE: u16 = 258;
const TAG_COMPRESSION: u16 = 259;
const TAG_PHOTOMETRIC: u16 = 262;
const TAG_IMAGE_DESCRIPTION: u16 = 270;
const TAG_STRIP_OFFSETS: u16 = 273;
const TAG_ORIENTATION: u16 = 274;
const TAG_SAMPLES_PER_PIXEL: u16 = 277;
const TAG_ROWS_PER_STRIP: u16 = 278;
const TAG_STRIP_BYTE_COUNTS: u16 = 279;
const TAG_X_RESOLUTION: u16 = 282;
const TAG_Y_RESOLUTION: u16 = 283;
const TAG_PLANAR_CONFIG: u16 = 284;
const TAG_RESOLUTION_UNIT: u16 = 296;
const TAG_SOFTWARE: u16 = 305;
const TAG_PREDICTOR: u16 = 317;
const TAG_WHITE_POINT: u16 = 318;
const TAG_PRIMARY_CHROMATICITIES: u16 = 319;
const TAG_TILE_WIDTH: u16 = 322;
const TAG_EXTRA_SAMPLES: u16 = 338;
const TAG_SAMPLE_FORMAT: u16 = 339;
const TAG_STONITS: u16 = 37439;

const COMPRESSION_NONE: u64 = 1;
const COMPRESSION_PACKBITS: u64 = 32773;
const COMPRESSION_SGILOG: u64 = 34676;
const COMPRESSION_SGILOG24: u64 = 34677;

const PHOTOMETRIC_MIN_IS_WHITE: u64 = 0;
const PHOTOMETRIC_MIN_IS_BLACK: u64 = 1;
const PHOTOMETRIC_RGB: u64 = 2;
const PHOTOMETRIC_LOGL: u64 = 32844;
const PHOTOMETRIC_LOGLUV: u64 = 32845;

const SAMPLE_FORMAT_UINT: u64 = 1;
const SAMPLE_FORMAT_INT: u64 = 2;
const SAMPLE_FORMAT_IEEEFP: u64 = 3;
const SAMPLE_FORMAT_VOID: u64 = 4;

const TYPE_BYTE: u16 = 1;
const TYPE_ASCII: u16 = 2;
const TYPE_SHORT: u16 = 3;
const TYPE_LONG: u16 = 4;
const TYPE_RATIONAL: u16 = 5;
const TYPE_SRATIONAL: u16 = 10;
const TYPE_DOUBLE: u16 = 12;

/// Raw row bytes per strip the writer aims for when no rows-per-strip is given.
const TARGET_STRIP_BYTES: usize = 64 * 1024;

/// Byte order of a TIFF file (`II` little-endian or `MM` big-endian header); the SGILOG
/// byte planes of App. E are independent of it, 16/32-bit samples and tags follow it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ByteOrder {
    /// Intel order, `II*\0`.
    LittleEndian,
    /// Motorola order, `MM\0*`.
    BigEndian,
}

/// The pixel encoding of a TIFF image: the LogLuv family of App. E (Larson 1998) as libtiff
/// stores it, or plain float / integer samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TiffEncoding {
    /// 32-bit LogLuv, COMPRESSION_SGILOG: sign, 15-bit log Y, 8-bit u', 8-bit v' per pixel,
    /// run-length coded per byte plane (App. E "32-bit Encoding"; about 0.27 % luminance
    /// steps over 38 orders of magnitude). Photometric LogLuv (32845).
    LogLuv32,
    /// 24-bit LogLuv, COMPRESSION_SGILOG24: 10-bit log Y and a 14-bit (u',v') cell index,
    /// not run-length coded (App. E "24-bit Encoding"; 1.1 % steps over 4.8 orders).
    LogLuv24,
    /// 16-bit log luminance with sign (App. E "Grayscale Images"), photometric LogL
    /// (32844): run-length coded with SGILOG, or raw 16-bit codes when uncompressed.
    LogL16,
    /// Uncompressed LogLuv as libtiff stores it after `tiffcp -c none`: three 16-bit
    /// integers per pixel, the LogL16 code and u', v' times 2^15 (SGILOGDATAFMT_16BIT).
    LogLuv48,
    /// IEEE 32-bit float samples (SampleFormat 3, BitsPerSample 32).
    Float32,
    /// IEEE 16-bit half float samples (read only).
    Float16,
    /// IEEE 64-bit float samples (read only).
    Float64,
    /// Unsigned 16-bit samples, linear, 65535 = 1.
    Uint16,
    /// Unsigned 8-bit samples, linear, 255 = 1.
    Uint8,
}

/// The compression of the image data (TIFF Compression tag; SGILOG and SGILOG24 are the
/// codes libtiff registered for App. E's LogLuv codec).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Uncompressed (1).
    None,
    /// PackBits run-length code (32773; read only).
    PackBits,
    /// SGILOG (34676): LogLuv 32-bit or LogL16 with per-byte-plane run-length code.
    SgiLog,
    /// SGILOG24 (34677): 24-bit LogLuv, no run-length code.
    SgiLog24,
}

/// libtiff's SGILOGDATAFMT pseudo-tag: the form in which the SGILOG codec hands pixels to a
/// libtiff program. It is not stored in the file; libtiff guesses it from BitsPerSample and
/// SampleFormat when the program does not set it. This decoder always produces float XYZ
/// (or Y), libtiff's SGILOGDATAFMT_FLOAT.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SgiLogDataFmt {
    /// SGILOGDATAFMT_FLOAT (0): 32-bit float XYZ or Y.
    Float,
    /// SGILOGDATAFMT_16BIT (1): 16-bit LogL and u', v' times 2^15.
    Bits16,
    /// SGILOGDATAFMT_RAW (2): the 32-bit (or 24-bit) coded pixel.
    Raw,
    /// SGILOGDATAFMT_8BIT (3): 8-bit gamma-2 RGB or grey for display.
    Bits8,
}

/// What a TIFF file said, beyond the pixels: the encoding (App. E LogLuv or samples), the
/// libtiff SGILOG details and the calibration (STONITS).
#[derive(Debug, Clone, PartialEq)]
pub struct TiffInfo {
    /// Pixel encoding.
    pub encoding: TiffEncoding,
    /// Compression of the strips.
    pub compression: Compression,
    /// Byte order of the file.
    pub byte_order: ByteOrder,
    /// For LogLuv and LogL images, the SGILOGDATAFMT libtiff would pick for a program that
    /// does not set it (from BitsPerSample and SampleFormat); None for other images or when
    /// libtiff would refuse the file.
    pub sgilog_data_format: Option<SgiLogDataFmt>,
    /// The StoNits tag: cd/m² per unit of Y (App. E TIFFTAG_STONITS), when present.
    pub stonits: Option<f64>,
    /// The WhitePoint tag (x, y), when present.
    pub white_point: Option<[f64; 2]>,
    /// The PrimaryChromaticities tag (x, y of R, G, B), when present.
    pub primaries: Option<[[f64; 2]; 3]>,
    /// The Orientation tag (1 = top-left; the image is returned top-left whatever it is).
    pub orientation: u16,
    /// Rows per strip.
    pub rows_per_strip: u32,
    /// Samples stored as separate planes (PlanarConfiguration 2).
    pub planar_separate: bool,
    /// ExtraSamples values (0 unspecified, 1 associated alpha, 2 unassociated alpha).
    pub extra_samples: Vec<u16>,
    /// The Software tag, when present.
    pub software: Option<String>,
    /// Whether the file has further image directories (only the first is read).
    pub more_images: bool,
}

/// Options for writing a TIFF file: LogLuv32 (App. E's 32-bit encoding with SGILOG
/// run-length code) by default.
#[derive(Debug, Clone)]
pub struct TiffWriteOptions {
    /// Pixel encoding: LogLuv32, LogLuv24, LogL16, Float32, Uint16 or Uint8.
    pub encoding: TiffEncoding,
    /// Byte order of the file.
    pub byte_order: ByteOrder,
    /// Rows per strip; None picks about 64 KiB of row data per strip.
    pub rows_per_strip: Option<u32>,
    /// Software tag value (omitted when empty).
    pub software: String,
}

impl Default for TiffWriteOptions {
    /// 32-bit LogLuv with SGILOG compression (the HDR default), little-endian.
    fn default() -> Self {
        TiffWriteOptions {
            encoding: TiffEncoding::LogLuv32,
            byte_order: ByteOrder::LittleEndian,
            rows_per_strip: None,
            software: format!("candela {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// Whether `bytes` start like a TIFF (or BigTIFF) file, the container of App. E's LogLuv
/// images.
pub fn sniff(bytes: &[u8]) -> bool {
    bytes.len() >= 4
        && matches!(
            &bytes[..4],
            [b'I', b'I', 42, 0] | [b'M', b'M', 0, 42] | [b'I', b'I', 43, 0] | [b'M', b'M', 0, 43]
        )
}

/// Bounds-checked reads from the file bytes in the file's byte order.
struct Reader<'a> {
    bytes: &'a [u8],
    big: bool,
}

impl<'a> Reader<'a> {
    fn slice(&self, offset: u64, len: u64, what: &str) -> Result<&'a [u8]> {
        let end = offset
            .checked_add(len)
            .filter(|&e| e <= self.bytes.len() as u64);
        match end {
            Some(end) => Ok(&self.bytes[offset as usize..end as usize]),
            None => Err(ImageError::new(
                ErrorKind::Truncated,
                format!(
                    "{what} ({len} bytes at offset {offset}) lies past the end of the {}-byte file",
                    self.bytes.len()
                ),
                Position::Byte(offset),
            )),
        }
    }

    fn u16(&self, b: &[u8]) -> u16 {
        let a = [b[0], b[1]];
        if self.big {
            u16::from_be_bytes(a)
        } else {
            u16::from_le_bytes(a)
        }
    }

    fn u32(&self, b: &[u8]) -> u32 {
        let a = [b[0], b[1], b[2], b[3]];
        if self.big {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        }
    }

    fn u64(&self, b: &[u8]) -> u64 {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[..8]);
        if self.big {
            u64::from_be_bytes(a)
        } else {
            u64::from_le_bytes(a)
        }
    }
}

/// One image-directory entry.
#[derive(Debug, Clone)]
struct Entry {
    tag: u16,
    typ: u16,
    count: u32,
    value: [u8; 4],
    /// File offset of the entry.
    at: u64,
}

/// Bytes per value of a TIFF field type.
fn type_size(typ: u16) -> Option<u64> {
    match typ {
        1 | 2 | 6 | 7 => Some(1),
        3 | 8 => Some(2),
        4 | 9 | 11 | 13 => Some(4),
        5 | 10 | 12 => Some(8),
        _ => None,
    }
}

impl Entry {
    fn bad(&self, what: &str) -> ImageError {
        ImageError::malformed(format!("tag {} {what}", self.tag), Position::Byte(self.at))
    }

    /// The raw value bytes (inline or at the offset), bounds-checked.
    fn data<'a>(&self, r: &Reader<'a>) -> Result<std::borrow::Cow<'a, [u8]>> {
        let size = type_size(self.typ)
            .ok_or_else(|| self.bad(&format!("has unknown field type {}", self.typ)))?
            * self.count as u64;
        if size <= 4 {
            Ok(std::borrow::Cow::Owned(
                self.value[..size as usize].to_vec(),
            ))
        } else {
            let off = r.u32(&self.value) as u64;
            r.slice(off, size, &format!("the value of tag {}", self.tag))
                .map(std::borrow::Cow::Borrowed)
        }
    }

    /// Integer values (BYTE, SHORT, LONG).
    fn uints(&self, r: &Reader) -> Result<Vec<u64>> {
        let d = self.data(r)?;
        Ok(match self.typ {
            TYPE_BYTE => d.iter().map(|&b| b as u64).collect(),
            TYPE_SHORT => d.chunks_exact(2).map(|c| r.u16(c) as u64).collect(),
            TYPE_LONG => d.chunks_exact(4).map(|c| r.u32(c) as u64).collect(),
            t => return Err(self.bad(&format!("has type {t}, not an unsigned integer type"))),
        })
    }

    /// The first integer value.
    fn uint(&self, r: &Reader) -> Result<u64> {
        self.uints(r)?
            .first()
            .copied()
            .ok_or_else(|| self.bad("has no value"))
    }

    /// Numeric values of any type, as f64.
    fn floats(&self, r: &Reader) -> Result<Vec<f64>> {
        let d = self.data(r)?;
        Ok(match self.typ {
            1 => d.iter().map(|&b| b as f64).collect(),
            6 => d.iter().map(|&b| b as i8 as f64).collect(),
            3 => d.chunks_exact(2).map(|c| r.u16(c) as f64).collect(),
            8 => d.chunks_exact(2).map(|c| r.u16(c) as i16 as f64).collect(),
            4 => d.chunks_exact(4).map(|c| r.u32(c) as f64).collect(),
            9 => d.chunks_exact(4).map(|c| r.u32(c) as i32 as f64).collect(),
            5 => d
                .chunks_exact(8)
                .map(|c| r.u32(&c[..4]) as f64 / r.u32(&c[4..]) as f64)
                .collect(),
            10 => d
                .chunks_exact(8)
                .map(|c| r.u32(&c[..4]) as i32 as f64 / r.u32(&c[4..]) as i32 as f64)
                .collect(),
            11 => d
                .chunks_exact(4)
                .map(|c| f32::from_bits(r.u32(c)) as f64)
                .collect(),
            12 => d
                .chunks_exact(8)
                .map(|c| f64::from_bits(r.u64(c)))
                .collect(),
            t => return Err(self.bad(&format!("has type {t}, not a numeric type"))),
        })
    }

    /// ASCII text without the terminating NULs.
    fn ascii(&self, r: &Reader) -> Result<String> {
        if self.typ != TYPE_ASCII && self.typ != 7 && self.typ != TYPE_BYTE {
            return Err(self.bad("is not text"));
        }
        let d = self.data(r)?;
        Ok(String::from_utf8_lossy(&d)
            .trim_end_matches('\0')
            .to_string())
    }
}

/// The first image directory.
struct Directory {
    entries: Vec<Entry>,
    next: u32,
}

impl Directory {
    fn get(&self, tag: u16) -> Option<&Entry> {
        self.entries.iter().find(|e| e.tag == tag)
    }

    fn require(&self, tag: u16, name: &str, at: u64) -> Result<&Entry> {
        self.get(tag).ok_or_else(|| {
            ImageError::malformed(
                format!("required tag {name} ({tag}) is missing"),
                Position::Byte(at),
            )
        })
    }
}

fn read_directory(r: &Reader, offset: u64) -> Result<Directory> {
    if offset < 8 {
        return Err(ImageError::malformed(
            format!("image directory offset {offset} points into the header"),
            Position::Byte(4),
        ));
    }
    let n = r.u16(r.slice(offset, 2, "the image directory")?) as u64;
    if n == 0 {
        return Err(ImageError::malformed(
            "the image directory has no entries",
            Position::Byte(offset),
        ));
    }
    let body = r.slice(offset + 2, n * 12 + 4, "the image directory")?;
    let mut entries = Vec::with_capacity(n as usize);
    for (i, e) in body[..n as usize * 12].chunks_exact(12).enumerate() {
        let tag = r.u16(&e[0..2]);
        if entries.iter().any(|x: &Entry| x.tag == tag) {
            continue; // libtiff also keeps the first of duplicated tags
        }
        entries.push(Entry {
            tag,
            typ: r.u16(&e[2..4]),
            count: r.u32(&e[4..8]),
            value: [e[8], e[9], e[10], e[11]],
            at: offset + 2 + 12 * i as u64,
        });
    }
    let next = r.u32(&body[n as usize * 12..]);
    Ok(Directory { entries, next })
}

/// How the samples of a strip are stored.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SampleKind {
    U8,
    U16,
    F16,
    F32,
    F64,
}

impl SampleKind {
    fn bytes(self) -> usize {
        match self {
            SampleKind::U8 => 1,
            SampleKind::U16 | SampleKind::F16 => 2,
            SampleKind::F32 => 4,
            SampleKind::F64 => 8,
        }
    }
}

/// The decoding path of the strips.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// SGILOG run-length code, 4 byte planes (LogLuv32) or 2 (LogL16).
    Rle { planes: usize },
    /// SGILOG24: 3 bytes per pixel.
    Luv24,
    /// Uncompressed LogLuv: three 16-bit integers per pixel.
    Luv48,
    /// Uncompressed LogL: one 16-bit code per pixel.
    L16Raw,
    /// Ordinary samples, optionally PackBits-compressed.
    Samples { kind: SampleKind, packbits: bool },
}

/// Everything the strip decoder needs.
struct Layout {
    width: usize,
    kind: Kind,
    /// Samples per pixel in the file (for one plane when planes are separate: 1).
    spp: usize,
    /// Output channels per pixel.
    nch: usize,
    big: bool,
}

/// f32 of an IEEE half float.
fn half_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let mant = (h & 0x3ff) as u32;
    let bits = if exp == 0 {
        if mant == 0 {
            sign
        } else {
            // Subnormal: value = mant * 2^-24.
            let v = mant as f32 * (1.0 / 16_777_216.0);
            return if sign != 0 { -v } else { v };
        }
    } else if exp == 31 {
        sign | 0x7f80_0000 | (mant << 13)
    } else {
        sign | ((exp + 112) << 23) | (mant << 13)
    };
    f32::from_bits(bits)
}

/// Decode PackBits into exactly `need` bytes.
fn unpack_bits(src: &[u8], need: usize, base: u64) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(need);
    let mut i = 0;
    while out.len() < need {
        let Some(&n) = src.get(i) else {
            return Err(ImageError::truncated(
                "a PackBits strip",
                base + src.len() as u64,
            ));
        };
        let n = n as i8;
        i += 1;
        if n >= 0 {
            let count = n as usize + 1;
            let lit = src.get(i..i + count).ok_or_else(|| {
                ImageError::truncated("a PackBits literal", base + src.len() as u64)
            })?;
            if out.len() + count > need {
                return Err(ImageError::malformed(
                    "PackBits literal goes past the end of the strip",
                    Position::Byte(base + i as u64 - 1),
                ));
            }
            out.extend_from_slice(lit);
            i += count;
        } else if n != -128 {
            let count = 1 - n as isize;
            let count = count as usize;
            let Some(&b) = src.get(i) else {
                return Err(ImageError::truncated(
                    "a PackBits run",
                    base + src.len() as u64,
                ));
            };
            if out.len() + count > need {
                return Err(ImageError::malformed(
                    "PackBits run goes past the end of the strip",
                    Position::Byte(base + i as u64 - 1),
                ));
            }
            out.resize(out.len() + count, b);
            i += 1;
        }
    }
    Ok(out)
}

/// Decode one strip of `rows` rows into `out` (rows x width x nch values, file order).
/// For separate planes, `plane` is the output channel this strip fills.
fn decode_strip(
    l: &Layout,
    src: &[u8],
    base: u64,
    rows: usize,
    out: &mut [f32],
    plane: Option<usize>,
) -> Result<()> {
    let w = l.width;
    let nch = l.nch;
    let r = Reader {
        bytes: src,
        big: l.big,
    };
    match l.kind {
        Kind::Rle { planes } => {
            let mut px = vec![0u32; w];
            let mut pos = 0;
            for row in out.chunks_exact_mut(w * nch).take(rows) {
                logluv::rle_decode_row(src, &mut pos, &mut px, planes, base)?;
                if planes == 4 {
                    for (d, &p) in row.chunks_exact_mut(3).zip(&px) {
                        d.copy_from_slice(&logluv::logluv32_to_xyz(p));
                    }
                } else {
                    for (d, &p) in row.iter_mut().zip(&px) {
                        *d = logluv::logl16_to_y(p as u16) as f32;
                    }
                }
            }
        }
        Kind::Luv24 => {
            for (row, s) in out
                .chunks_exact_mut(w * 3)
                .zip(src.chunks_exact(w * 3))
                .take(rows)
            {
                for (d, b) in row.chunks_exact_mut(3).zip(s.chunks_exact(3)) {
                    let p = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
                    d.copy_from_slice(&logluv::logluv24_to_xyz(p));
                }
            }
        }
        Kind::Luv48 => {
            for (d, b) in out.chunks_exact_mut(3).zip(src.chunks_exact(6)) {
                let p = [r.u16(&b[0..2]), r.u16(&b[2..4]), r.u16(&b[4..6])];
                d.copy_from_slice(&logluv::luv48_to_xyz(p));
            }
        }
        Kind::L16Raw => {
            for (d, b) in out.iter_mut().zip(src.chunks_exact(2)) {
                *d = logluv::logl16_to_y(r.u16(b)) as f32;
            }
        }
        Kind::Samples { kind, packbits } => {
            let row_bytes = w * l.spp * kind.bytes();
            let need = rows * row_bytes;
            let owned;
            let data: &[u8] = if packbits {
                owned = unpack_bits(src, need, base)?;
                &owned
            } else {
                &src[..need]
            };
            let sb = kind.bytes();
            let value = |b: &[u8]| -> f32 {
                match kind {
                    SampleKind::U8 => b[0] as f32 / 255.0,
                    SampleKind::U16 => r.u16(b) as f32 / 65535.0,
                    SampleKind::F16 => half_to_f32(r.u16(b)),
                    SampleKind::F32 => f32::from_bits(r.u32(b)),
                    SampleKind::F64 => f64::from_bits(r.u64(b)) as f32,
                }
            };
            match plane {
                None => {
                    let take = nch.min(l.spp);
                    for (d, s) in out.chunks_exact_mut(nch).zip(data.chunks_exact(l.spp * sb)) {
                        for c in 0..take {
                            d[c] = value(&s[c * sb..]);
                        }
                    }
                }
                Some(c) => {
                    for (d, s) in out.chunks_exact_mut(nch).zip(data.chunks_exact(sb)) {
                        d[c] = value(s);
                    }
                }
            }
        }
    }
    Ok(())
}

/// The SGILOGDATAFMT libtiff guesses for a LogLuv or LogL directory.
fn guess_data_format(photometric: u64, bps: u64, sf: u64, spp: usize) -> Option<SgiLogDataFmt> {
    let sf = if sf == 0 { SAMPLE_FORMAT_VOID } else { sf };
    if photometric == PHOTOMETRIC_LOGL {
        if spp != 1 {
            return None;
        }
        return match (bps, sf) {
            (32, SAMPLE_FORMAT_IEEEFP) => Some(SgiLogDataFmt::Float),
            (16, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_INT | SAMPLE_FORMAT_UINT) => {
                Some(SgiLogDataFmt::Bits16)
            }
            (8, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_UINT) => Some(SgiLogDataFmt::Bits8),
            _ => None,
        };
    }
    let guess = match (bps, sf) {
        (32, SAMPLE_FORMAT_IEEEFP) => SgiLogDataFmt::Float,
        (32, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_UINT | SAMPLE_FORMAT_INT) => SgiLogDataFmt::Raw,
        (16, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_INT | SAMPLE_FORMAT_UINT) => SgiLogDataFmt::Bits16,
        (8, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_UINT) => SgiLogDataFmt::Bits8,
        _ => return None,
    };
    match (spp, guess) {
        (1, SgiLogDataFmt::Raw) => Some(guess),
        (3, g) if g != SgiLogDataFmt::Raw => Some(g),
        _ => None,
    }
}

/// Read the first image of a TIFF file: LogLuv (32, 24, 48-bit) and LogL16 as float XYZ or
/// Y (App. E, libtiff SGILOGDATAFMT_FLOAT, bit for bit), float and integer RGB, RGBA and
/// grey as they are. Every malformed, truncated or unsupported file is a typed error with
/// the byte offset; sizes are checked against the limits and the file length before any
/// pixel buffer is allocated.
pub fn decode(bytes: &[u8]) -> Result<(Image, TiffInfo)> {
    if !sniff(bytes) {
        return Err(ImageError::new(
            ErrorKind::BadMagic,
            "not a TIFF file (no 'II*\\0' or 'MM\\0*' header)",
            Position::Byte(0),
        ));
    }
    let big = bytes[0] == b'M';
    let r = Reader { bytes, big };
    if r.u16(&bytes[2..4]) == 43 {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            "BigTIFF files are not supported",
            Position::Byte(2),
        ));
    }
    let ifd_offset = r.u32(r.slice(4, 4, "the TIFF header")?) as u64;
    let dir = read_directory(&r, ifd_offset)?;
    let at = ifd_offset;

    let e_width = dir.require(TAG_IMAGE_WIDTH, "ImageWidth", at)?;
    let e_height = dir.require(TAG_IMAGE_LENGTH, "ImageLength", at)?;
    let fw = e_width.uint(&r)?;
    let fh = e_height.uint(&r)?;
    check_dimensions(fw, fh, Position::Byte(e_width.at))?;
    let (fw, fh) = (fw as usize, fh as usize);

    if let Some(e) = dir.get(TAG_TILE_WIDTH) {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            "tiled TIFF images are not supported (only strips)",
            Position::Byte(e.at),
        ));
    }
    let opt_uint = |tag: u16, default: u64| -> Result<(u64, u64)> {
        match dir.get(tag) {
            Some(e) => Ok((e.uint(&r)?, e.at)),
            None => Ok((default, at)),
        }
    };
    let (spp, spp_at) = opt_uint(TAG_SAMPLES_PER_PIXEL, 1)?;
    if spp == 0 || spp > 64 {
        return Err(ImageError::malformed(
            format!("{spp} samples per pixel"),
            Position::Byte(spp_at),
        ));
    }
    let spp = spp as usize;
    let (compression, comp_at) = opt_uint(TAG_COMPRESSION, COMPRESSION_NONE)?;
    let default_photometric = if spp >= 3 {
        PHOTOMETRIC_RGB
    } else {
        PHOTOMETRIC_MIN_IS_BLACK
    };
    let (photometric, phot_at) = opt_uint(TAG_PHOTOMETRIC, default_photometric)?;
    let (bps, bps_at) = match dir.get(TAG_BITS_PER_SAMPLE) {
        Some(e) => {
            let v = e.uints(&r)?;
            let first = *v.first().ok_or_else(|| e.bad("has no value"))?;
            if v.iter().any(|&b| b != first) {
                return Err(ImageError::new(
                    ErrorKind::Unsupported,
                    format!("samples of different sizes {v:?}"),
                    Position::Byte(e.at),
                ));
            }
            (first, e.at)
        }
        None => (1, at),
    };
    let (sample_format, sf_at) = opt_uint(TAG_SAMPLE_FORMAT, SAMPLE_FORMAT_UINT)?;
    let (planar, planar_at) = opt_uint(TAG_PLANAR_CONFIG, 1)?;
    if planar != 1 && planar != 2 {
        return Err(ImageError::malformed(
            format!("PlanarConfiguration {planar}"),
            Position::Byte(planar_at),
        ));
    }
    let planar_separate = planar == 2 && spp > 1;
    let (predictor, pred_at) = opt_uint(TAG_PREDICTOR, 1)?;
    if predictor != 1 {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            format!("predictor {predictor} is not supported"),
            Position::Byte(pred_at),
        ));
    }
    let (rps, rps_at) = opt_uint(TAG_ROWS_PER_STRIP, u32::MAX as u64)?;
    if rps == 0 {
        return Err(ImageError::malformed(
            "RowsPerStrip is 0",
            Position::Byte(rps_at),
        ));
    }
    let rps = (rps as usize).min(fh);
    let (orientation, _) = opt_uint(TAG_ORIENTATION, 1)?;
    let orientation = if (1..=8).contains(&orientation) {
        orientation as u16
    } else {
        1
    };
    let extra_samples: Vec<u16> = match dir.get(TAG_EXTRA_SAMPLES) {
        Some(e) => e.uints(&r)?.iter().map(|&v| v as u16).collect(),
        None => Vec::new(),
    };

    let unsupported = |what: String, pos: u64| {
        Err(ImageError::new(
            ErrorKind::Unsupported,
            what,
            Position::Byte(pos),
        ))
    };
    let compression_kind = match compression {
        COMPRESSION_NONE => Compression::None,
        COMPRESSION_PACKBITS => Compression::PackBits,
        COMPRESSION_SGILOG => Compression::SgiLog,
        COMPRESSION_SGILOG24 => Compression::SgiLog24,
        c => {
            let name = match c {
                2 => "CCITT RLE",
                3 | 4 => "CCITT fax",
                5 => "LZW",
                6 | 7 => "JPEG",
                8 | 32946 => "Deflate",
                34712 => "JPEG 2000",
                50000 => "ZSTD",
                _ => "unknown",
            };
            return unsupported(
                format!("compression {c} ({name}) is not supported"),
                comp_at,
            );
        }
    };

    let sample_kind = |sf: u64, bps: u64| -> Option<SampleKind> {
        match (sf, bps) {
            (SAMPLE_FORMAT_IEEEFP, 16) => Some(SampleKind::F16),
            (SAMPLE_FORMAT_IEEEFP, 32) => Some(SampleKind::F32),
            (SAMPLE_FORMAT_IEEEFP, 64) => Some(SampleKind::F64),
            (SAMPLE_FORMAT_UINT | SAMPLE_FORMAT_VOID, 8) => Some(SampleKind::U8),
            (SAMPLE_FORMAT_UINT | SAMPLE_FORMAT_VOID, 16) => Some(SampleKind::U16),
            _ => None,
        }
    };

    let mut sgilog_data_format = None;
    let (kind, encoding, channels, colour_planes) = match photometric {
        PHOTOMETRIC_LOGLUV | PHOTOMETRIC_LOGL => {
            let logl = photometric == PHOTOMETRIC_LOGL;
            sgilog_data_format = guess_data_format(photometric, bps, sample_format, spp);
            if planar_separate {
                return unsupported(
                    "LogLuv data in separate planes (libtiff refuses it too)".into(),
                    planar_at,
                );
            }
            let ch = if logl { Channels::Y } else { Channels::Rgb };
            match (compression_kind, logl) {
                (Compression::SgiLog | Compression::SgiLog24, true) => {
                    (Kind::Rle { planes: 2 }, TiffEncoding::LogL16, ch, 1)
                }
                (Compression::SgiLog, false) => {
                    (Kind::Rle { planes: 4 }, TiffEncoding::LogLuv32, ch, 1)
                }
                (Compression::SgiLog24, false) => (Kind::Luv24, TiffEncoding::LogLuv24, ch, 1),
                (Compression::None, true) if bps == 16 && spp == 1 => {
                    (Kind::L16Raw, TiffEncoding::LogL16, ch, 1)
                }
                (Compression::None, false) if bps == 16 && spp == 3 => {
                    (Kind::Luv48, TiffEncoding::LogLuv48, ch, 1)
                }
                _ => {
                    return unsupported(
                        format!(
                            "{} data with compression {compression}, {spp} samples of {bps} bits",
                            if logl { "LogL" } else { "LogLuv" }
                        ),
                        comp_at,
                    )
                }
            }
        }
        PHOTOMETRIC_MIN_IS_BLACK | PHOTOMETRIC_RGB => {
            let rgb = photometric == PHOTOMETRIC_RGB;
            if rgb && spp < 3 {
                return Err(ImageError::malformed(
                    format!("RGB image with {spp} samples per pixel"),
                    Position::Byte(spp_at),
                ));
            }
            let packbits = match compression_kind {
                Compression::None => false,
                Compression::PackBits => true,
                _ => {
                    return unsupported(
                        format!("SGILOG compression with photometric {photometric}"),
                        comp_at,
                    )
                }
            };
            let Some(sk) = sample_kind(sample_format, bps) else {
                return unsupported(
                    format!("{bps}-bit samples of sample format {sample_format}"),
                    if dir.get(TAG_SAMPLE_FORMAT).is_some() {
                        sf_at
                    } else {
                        bps_at
                    },
                );
            };
            let encoding = match sk {
                SampleKind::U8 => TiffEncoding::Uint8,
                SampleKind::U16 => TiffEncoding::Uint16,
                SampleKind::F16 => TiffEncoding::Float16,
                SampleKind::F32 => TiffEncoding::Float32,
                SampleKind::F64 => TiffEncoding::Float64,
            };
            let alpha = rgb && spp >= 4 && matches!(extra_samples.first(), Some(1 | 2));
            let (ch, planes) = if !rgb {
                (Channels::Y, 1)
            } else if alpha {
                (Channels::Rgba, 4)
            } else {
                (Channels::Rgb, 3)
            };
            let kind = Kind::Samples { kind: sk, packbits };
            (kind, encoding, ch, planes)
        }
        PHOTOMETRIC_MIN_IS_WHITE => {
            return unsupported(
                "photometric MinIsWhite (inverted grey) is not supported".into(),
                phot_at,
            )
        }
        p => {
            let name = match p {
                3 => "palette",
                4 => "transparency mask",
                5 => "CMYK",
                6 => "YCbCr",
                8 => "CIE L*a*b*",
                32803 => "CFA",
                _ => "unknown",
            };
            return unsupported(
                format!("photometric interpretation {p} ({name}) is not supported"),
                phot_at,
            );
        }
    };
    let nch = channels.count();

    // Strips.
    let strips_per_plane = fh.div_ceil(rps);
    let n_planes = if planar_separate { colour_planes } else { 1 };
    let n_strips_file = strips_per_plane * if planar_separate { spp } else { 1 };
    let e_off = dir.require(TAG_STRIP_OFFSETS, "StripOffsets", at)?;
    let e_cnt = dir.require(TAG_STRIP_BYTE_COUNTS, "StripByteCounts", at)?;
    let offsets = e_off.uints(&r)?;
    let counts = e_cnt.uints(&r)?;
    for (e, v, name) in [
        (e_off, &offsets, "StripOffsets"),
        (e_cnt, &counts, "StripByteCounts"),
    ] {
        if v.len() < n_strips_file {
            return Err(ImageError::malformed(
                format!(
                    "{name} has {} values for {n_strips_file} strips ({fh} rows, {rps} per strip)",
                    v.len()
                ),
                Position::Byte(e.at),
            ));
        }
    }
    let layout = Layout {
        width: fw,
        kind,
        spp: if planar_separate { 1 } else { spp },
        nch,
        big,
    };
    // Check every strip lies in the file and is big enough for its rows, before the
    // pixel buffer is allocated: the buffer is then bounded by the file length.
    let mut strips: Vec<(usize, usize, &[u8], u64)> =
        Vec::with_capacity(n_planes * strips_per_plane);
    for p in 0..n_planes {
        for k in 0..strips_per_plane {
            let idx = p * strips_per_plane + k;
            let rows = rps.min(fh - k * rps);
            let (off, cnt) = (offsets[idx], counts[idx]);
            let src = r.slice(off, cnt, &format!("strip {idx}"))?;
            let min = match layout.kind {
                Kind::Rle { planes } => rows * planes * 2 * fw.div_ceil(129),
                Kind::Luv24 => rows * fw * 3,
                Kind::Luv48 => rows * fw * 6,
                Kind::L16Raw => rows * fw * 2,
                Kind::Samples { kind, packbits } => {
                    let raw = rows * fw * layout.spp * kind.bytes();
                    if packbits {
                        raw.div_ceil(64)
                    } else {
                        raw
                    }
                }
            };
            if src.len() < min {
                return Err(ImageError::new(
                    ErrorKind::Truncated,
                    format!(
                        "strip {idx} holds {} bytes, too few for its {rows} rows of {fw} pixels (at least {min})",
                        src.len()
                    ),
                    Position::Byte(off),
                ));
            }
            strips.push((p, rows, src, off));
        }
    }

    let mut data = crate::image::pixel_buffer(fw * fh * nch);
    let chunk = rps * fw * nch;
    let results: Vec<Result<()>> = if !planar_separate {
        data.par_chunks_mut(chunk)
            .zip(strips.par_iter())
            .map(|(out, &(_, rows, src, off))| decode_strip(&layout, src, off, rows, out, None))
            .collect()
    } else {
        let mut res = Vec::with_capacity(strips.len());
        for (k, &(p, rows, src, off)) in strips.iter().enumerate() {
            let s = k % strips_per_plane;
            let out = &mut data[s * chunk..(s * chunk + rows * fw * nch)];
            res.push(decode_strip(&layout, src, off, rows, out, Some(p)));
        }
        res
    };
    results.into_iter().collect::<Result<Vec<()>>>()?;

    // Associated alpha: colour was premultiplied; Image alpha is not.
    if channels == Channels::Rgba && extra_samples.first() == Some(&1) {
        for p in data.chunks_exact_mut(4) {
            if p[3] > 0.0 {
                let a = p[3];
                p[0] /= a;
                p[1] /= a;
                p[2] /= a;
            }
        }
    }

    let (w, h, data) = reorient(data, fw, fh, nch, orientation);
    let mut img = Image::from_data(w as u32, h as u32, channels, data)?;

    // Colorimetry.
    let floats_n = |tag: u16, n: usize| -> Result<Option<(Vec<f64>, u64)>> {
        match dir.get(tag) {
            Some(e) => {
                let v = e.floats(&r)?;
                if v.len() < n || v[..n].iter().any(|x| !x.is_finite()) {
                    return Err(e.bad(&format!("needs {n} finite values")));
                }
                Ok(Some((v[..n].to_vec(), e.at)))
            }
            None => Ok(None),
        }
    };
    let white = floats_n(TAG_WHITE_POINT, 2)?;
    let prim = floats_n(TAG_PRIMARY_CHROMATICITIES, 6)?;
    let white_point = white.as_ref().map(|(v, _)| [v[0], v[1]]);
    let primaries = prim
        .as_ref()
        .map(|(v, _)| [[v[0], v[1]], [v[2], v[3]], [v[4], v[5]]]);
    img.colorimetry = if matches!(photometric, PHOTOMETRIC_LOGLUV | PHOTOMETRIC_LOGL) {
        Colorimetry::Xyz
    } else {
        let rec709 = candela_color::RgbSpace::srgb();
        let (p709, d65) = (rec709.primaries(), rec709.white());
        match (primaries, white_point) {
            (Some(p), _) if is_xyz_primaries(&p) => Colorimetry::Xyz,
            (None, None) => Colorimetry::srgb(),
            (p, w) => {
                let c = Colorimetry::Rgb {
                    primaries: p.unwrap_or(p709),
                    white: w.unwrap_or(d65),
                };
                if c.to_xyz_matrix().is_err() {
                    let pos = prim.as_ref().or(white.as_ref()).map(|x| x.1).unwrap_or(at);
                    return Err(ImageError::malformed(
                        "PrimaryChromaticities and WhitePoint do not make an RGB space",
                        Position::Byte(pos),
                    ));
                }
                c
            }
        }
    };

    let stonits = match dir.get(TAG_STONITS) {
        Some(e) => e
            .floats(&r)?
            .first()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0),
        None => None,
    };
    img.photometric_scale = stonits.unwrap_or(1.0);
    img.exposure = 1.0;
    if let (Some(x), Some(y)) = (dir.get(TAG_X_RESOLUTION), dir.get(TAG_Y_RESOLUTION)) {
        let (x, y) = (x.floats(&r)?, y.floats(&r)?);
        if let (Some(&x), Some(&y)) = (x.first(), y.first()) {
            let a = x / y;
            if a.is_finite() && a > 0.0 {
                // Pixel height over width; transposing orientations swap the axes.
                img.pixel_aspect = if orientation >= 5 { 1.0 / a } else { a };
            }
        }
    }
    if let Some(e) = dir.get(TAG_IMAGE_DESCRIPTION) {
        for line in e.ascii(&r)?.lines() {
            if let Some(v) = line.strip_prefix("VIEW=") {
                img.view = Some(v.trim().to_string());
            } else if !line.is_empty() {
                img.header.push(line.to_string());
            }
        }
    }
    let software = match dir.get(TAG_SOFTWARE) {
        Some(e) => Some(e.ascii(&r)?),
        None => None,
    };
    Ok((
        img,
        TiffInfo {
            encoding,
            compression: compression_kind,
            byte_order: if big {
                ByteOrder::BigEndian
            } else {
                ByteOrder::LittleEndian
            },
            sgilog_data_format,
            stonits,
            white_point,
            primaries,
            orientation,
            rows_per_strip: rps as u32,
            planar_separate,
            extra_samples,
            software,
            more_images: dir.next != 0,
        },
    ))
}

/// Whether chromaticities are those of the XYZ axes, (1,0), (0,1), (0,0).
fn is_xyz_primaries(p: &[[f64; 2]; 3]) -> bool {
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6;
    close(p[0], [1.0, 0.0]) && close(p[1], [0.0, 1.0]) && close(p[2], [0.0, 0.0])
}

/// Put file-order pixels (fw x fh) into top-left order for TIFF Orientation `o`.
fn reorient(data: Vec<f32>, fw: usize, fh: usize, nch: usize, o: u16) -> (usize, usize, Vec<f32>) {
    if o == 1 {
        return (fw, fh, data);
    }
    let (w, h) = if o >= 5 { (fh, fw) } else { (fw, fh) };
    let mut out = vec![0f32; data.len()];
    for r in 0..fh {
        for c in 0..fw {
            let (x, y) = match o {
                2 => (fw - 1 - c, r),
                3 => (fw - 1 - c, fh - 1 - r),
                4 => (c, fh - 1 - r),
                5 => (r, c),
                6 => (fh - 1 - r, c),
                7 => (fh - 1 - r, fw - 1 - c),
                _ => (r, fw - 1 - c),
            };
            let s = (r * fw + c) * nch;
            let d = (y * w + x) * nch;
            out[d..d + nch].copy_from_slice(&data[s..s + nch]);
        }
    }
    (w, h, out)
}

/// A tag to write: its type, count and value bytes in the file's byte order.
struct TagOut {
    tag: u16,
    typ: u16,
    count: u32,
    bytes: Vec<u8>,
}

/// Byte-order-aware builders for tag values and samples.
#[derive(Clone, Copy)]
struct Writer {
    big: bool,
}

impl Writer {
    fn u16(&self, v: u16) -> [u8; 2] {
        if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    }

    fn u32(&self, v: u32) -> [u8; 4] {
        if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    }

    fn shorts(&self, tag: u16, v: &[u16]) -> TagOut {
        TagOut {
            tag,
            typ: TYPE_SHORT,
            count: v.len() as u32,
            bytes: v.iter().flat_map(|&x| self.u16(x)).collect(),
        }
    }

    fn longs(&self, tag: u16, v: &[u32]) -> TagOut {
        TagOut {
            tag,
            typ: TYPE_LONG,
            count: v.len() as u32,
            bytes: v.iter().flat_map(|&x| self.u32(x)).collect(),
        }
    }

    /// RATIONAL values, or SRATIONAL when one is negative.
    fn rationals(&self, tag: u16, v: &[f64]) -> TagOut {
        let signed = v.iter().any(|&x| x < 0.0);
        let mut bytes = Vec::with_capacity(8 * v.len());
        for &x in v {
            let (n, d) = rational(x, signed);
            bytes.extend_from_slice(&self.u32(n));
            bytes.extend_from_slice(&self.u32(d));
        }
        TagOut {
            tag,
            typ: if signed {
                TYPE_SRATIONAL
            } else {
                TYPE_RATIONAL
            },
            count: v.len() as u32,
            bytes,
        }
    }

    fn ascii(&self, tag: u16, s: &str) -> TagOut {
        let mut bytes: Vec<u8> = s.bytes().filter(|&b| b != 0).collect();
        bytes.push(0);
        TagOut {
            tag,
            typ: TYPE_ASCII,
            count: bytes.len() as u32,
            bytes,
        }
    }

    fn double(&self, tag: u16, v: f64) -> TagOut {
        let b = v.to_bits();
        TagOut {
            tag,
            typ: TYPE_DOUBLE,
            count: 1,
            bytes: if self.big {
                b.to_be_bytes().to_vec()
            } else {
                b.to_le_bytes().to_vec()
            },
        }
    }
}

/// The closest fraction n/d to `x` with d up to 10^6 (continued fractions), as the bit
/// patterns of a RATIONAL (or SRATIONAL when `signed`).
fn rational(x: f64, signed: bool) -> (u32, u32) {
    let limit = if signed {
        i32::MAX as f64
    } else {
        u32::MAX as f64
    };
    let neg = x < 0.0;
    let a = x.abs();
    if !a.is_finite() || a >= limit {
        let n = if a.is_finite() { limit as u32 } else { 0 };
        return if neg {
            ((-(n as i64)) as u32, 1)
        } else {
            (n, 1)
        };
    }
    // Convergents h/k of the continued fraction of a.
    let (mut h0, mut h1, mut k0, mut k1) = (0f64, 1f64, 1f64, 0f64);
    let mut t = a;
    let (mut n, mut d) = (a.round(), 1f64);
    for _ in 0..40 {
        let q = t.floor();
        let h2 = q * h1 + h0;
        let k2 = q * k1 + k0;
        if k2 > 1e6 || h2 > limit {
            break;
        }
        (n, d) = (h2, k2);
        if (h2 / k2 - a).abs() <= a * 1e-12 {
            break;
        }
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        let f = t - q;
        if f < 1e-12 {
            break;
        }
        t = 1.0 / f;
    }
    let n = n as u64;
    if neg {
        ((-(n as i64)) as u32, d as u32)
    } else {
        (n as u32, d as u32)
    }
}

/// Write an image as TIFF (App. E for the LogLuv encodings). RGB images are converted to
/// XYZ for LogLuv (exact matrix, no white adaptation) and grey images become X = Y = Z;
/// LogL16 stores the luminance of colour images. Alpha is kept by Float32, Uint16 and
/// Uint8 (as unassociated alpha) and dropped by the LogLuv encodings. Integer encodings
/// clamp to 0..1. StoNits is written as cd/m² per unit of the stored values (the image's
/// photometric scale over its exposure), so absolute luminance survives; image header
/// lines and the view go into ImageDescription, the pixel aspect into the resolutions.
pub fn encode(img: &Image, opts: &TiffWriteOptions) -> Result<Vec<u8>> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let wr = Writer {
        big: opts.byte_order == ByteOrder::BigEndian,
    };
    // Pixel values to store, channels per pixel, and how.
    enum Src {
        /// XYZ made row by row: from grey, from XYZ as stored, or through a matrix.
        Xyz(Option<candela_color::Mat3>),
        Grey(Vec<f32>),
        /// The image's own samples, this many per pixel.
        Samples(usize),
    }
    let enc = opts.encoding;
    let src = match enc {
        TiffEncoding::LogLuv32 | TiffEncoding::LogLuv24 => {
            let to_xyz = if img.channels() == Channels::Y || img.colorimetry == Colorimetry::Xyz {
                None
            } else {
                Some(img.colorimetry.to_xyz_matrix()?)
            };
            Src::Xyz(to_xyz)
        }
        TiffEncoding::LogL16 => {
            let y = img.luminance_values()?;
            Src::Grey(y.into_iter().map(|v| v as f32).collect())
        }
        TiffEncoding::Float32 | TiffEncoding::Uint16 | TiffEncoding::Uint8 => {
            Src::Samples(img.channels().count())
        }
        other => {
            return Err(ImageError::new(
                ErrorKind::CannotEncode,
                format!("TIFF encoding {other:?} can be read but not written"),
                Position::None,
            ))
        }
    };
    let spp = match &src {
        Src::Xyz(_) => 3,
        Src::Grey(_) => 1,
        Src::Samples(c) => *c,
    };
    let sample_bytes = match enc {
        TiffEncoding::Float32 => 4,
        TiffEncoding::Uint8 => 1,
        _ => 2,
    };
    let row_bytes = w * spp * sample_bytes;
    let rps = opts
        .rows_per_strip
        .map(|r| r.max(1) as usize)
        .unwrap_or_else(|| (TARGET_STRIP_BYTES / row_bytes.max(1)).max(1))
        .min(h);
    let n_strips = h.div_ceil(rps);

    let channels = img.channels();
    let nch = channels.count();
    let strips: Vec<Vec<u8>> = (0..n_strips)
        .into_par_iter()
        .map_init(
            || (vec![[0f32; 3]; w], vec![0u32; w]),
            |(xyz_row, codes), k| {
                let y0 = k * rps;
                let y1 = (y0 + rps).min(h);
                let mut out = Vec::new();
                match &src {
                    Src::Xyz(to_xyz) => {
                        for y in y0..y1 {
                            let row = &img.data()[y * w * nch..(y + 1) * w * nch];
                            // The same arithmetic as Image::convert_colorimetry, per row.
                            for (d, p) in xyz_row.iter_mut().zip(row.chunks_exact(nch)) {
                                *d = match (channels, to_xyz) {
                                    (Channels::Y, _) => [p[0]; 3],
                                    (_, None) => [p[0], p[1], p[2]],
                                    (_, Some(m)) => m
                                        .apply([p[0] as f64, p[1] as f64, p[2] as f64])
                                        .map(|v| v as f32),
                                };
                            }
                            if enc == TiffEncoding::LogLuv32 {
                                for (c, &p) in codes.iter_mut().zip(xyz_row.iter()) {
                                    *c = logluv::logluv32_from_xyz(p);
                                }
                                logluv::rle_encode_row(codes, 4, &mut out);
                            } else {
                                for &p in xyz_row.iter() {
                                    let c = logluv::logluv24_from_xyz(p);
                                    out.extend_from_slice(&[
                                        (c >> 16) as u8,
                                        (c >> 8) as u8,
                                        c as u8,
                                    ]);
                                }
                            }
                        }
                    }
                    Src::Grey(ys) => {
                        for y in y0..y1 {
                            for (c, &v) in codes.iter_mut().zip(&ys[y * w..(y + 1) * w]) {
                                *c = logluv::logl16_from_y(v as f64) as u32;
                            }
                            logluv::rle_encode_row(codes, 2, &mut out);
                        }
                    }
                    Src::Samples(c) => {
                        let (v, c) = (img.data(), *c);
                        out.reserve((y1 - y0) * w * c * sample_bytes);
                        for &s in &v[y0 * w * c..y1 * w * c] {
                            match enc {
                                TiffEncoding::Float32 => {
                                    out.extend_from_slice(&wr.u32(s.to_bits()))
                                }
                                TiffEncoding::Uint16 => {
                                    out.extend_from_slice(&wr.u16(quantise(s, 65535.0) as u16))
                                }
                                _ => out.push(quantise(s, 255.0) as u8),
                            }
                        }
                    }
                }
                out
            },
        )
        .collect();

    // Tags.
    let (compression, photometric, bits, format) = match enc {
        TiffEncoding::LogLuv32 => (
            COMPRESSION_SGILOG,
            PHOTOMETRIC_LOGLUV,
            16,
            SAMPLE_FORMAT_INT,
        ),
        TiffEncoding::LogLuv24 => (
            COMPRESSION_SGILOG24,
            PHOTOMETRIC_LOGLUV,
            16,
            SAMPLE_FORMAT_INT,
        ),
        TiffEncoding::LogL16 => (COMPRESSION_SGILOG, PHOTOMETRIC_LOGL, 16, SAMPLE_FORMAT_INT),
        TiffEncoding::Float32 => (COMPRESSION_NONE, 0, 32, SAMPLE_FORMAT_IEEEFP),
        TiffEncoding::Uint16 => (COMPRESSION_NONE, 0, 16, SAMPLE_FORMAT_UINT),
        _ => (COMPRESSION_NONE, 0, 8, SAMPLE_FORMAT_UINT),
    };
    let photometric = if photometric != 0 {
        photometric
    } else if spp == 1 {
        PHOTOMETRIC_MIN_IS_BLACK
    } else {
        PHOTOMETRIC_RGB
    };
    let mut tags = vec![
        wr.longs(TAG_IMAGE_WIDTH, &[w as u32]),
        wr.longs(TAG_IMAGE_LENGTH, &[h as u32]),
        wr.shorts(TAG_BITS_PER_SAMPLE, &vec![bits; spp]),
        wr.shorts(TAG_COMPRESSION, &[compression as u16]),
        wr.shorts(TAG_PHOTOMETRIC, &[photometric as u16]),
        wr.shorts(TAG_ORIENTATION, &[1]),
        wr.shorts(TAG_SAMPLES_PER_PIXEL, &[spp as u16]),
        wr.longs(TAG_ROWS_PER_STRIP, &[rps as u32]),
        wr.rationals(TAG_X_RESOLUTION, &[72.0]),
        wr.rationals(
            TAG_Y_RESOLUTION,
            &[72.0 / img.pixel_aspect.clamp(1e-6, 1e6)],
        ),
        wr.shorts(TAG_PLANAR_CONFIG, &[1]),
        wr.shorts(TAG_RESOLUTION_UNIT, &[1]),
        wr.shorts(TAG_SAMPLE_FORMAT, &vec![format as u16; spp]),
    ];
    let stonits = img.cd_per_unit();
    if stonits.is_finite() && stonits > 0.0 {
        tags.push(wr.double(TAG_STONITS, stonits));
    }
    let mut description: Vec<String> = img
        .header
        .iter()
        .filter(|l| !l.is_empty() && !l.contains('\n'))
        .cloned()
        .collect();
    if let Some(v) = &img.view {
        description.push(format!("VIEW= {v}"));
    }
    if !description.is_empty() {
        tags.push(wr.ascii(TAG_IMAGE_DESCRIPTION, &description.join("\n")));
    }
    if !opts.software.is_empty() {
        tags.push(wr.ascii(TAG_SOFTWARE, &opts.software));
    }
    if spp == 4 {
        tags.push(wr.shorts(TAG_EXTRA_SAMPLES, &[2]));
    }
    if photometric == PHOTOMETRIC_RGB {
        let (p, wp) = match img.colorimetry {
            Colorimetry::Rgb { primaries, white } => (primaries, white),
            Colorimetry::Xyz => ([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], [1.0 / 3.0, 1.0 / 3.0]),
        };
        tags.push(wr.rationals(TAG_WHITE_POINT, &wp));
        tags.push(wr.rationals(
            TAG_PRIMARY_CHROMATICITIES,
            &[p[0][0], p[0][1], p[1][0], p[1][1], p[2][0], p[2][1]],
        ));
    }
    // Strip offsets and counts are known once the layout is: header, strips, directory.
    let mut offsets = Vec::with_capacity(n_strips);
    let mut pos = 8u64;
    for s in &strips {
        offsets.push(pos);
        pos += s.len() as u64;
    }
    let counts: Vec<u32> = strips.iter().map(|s| s.len() as u32).collect();
    let ifd_offset = pos + (pos & 1);
    if ifd_offset + 4096 > u32::MAX as u64 {
        return Err(ImageError::new(
            ErrorKind::CannotEncode,
            format!("{ifd_offset} bytes of image data do not fit a classic TIFF (4 GiB)"),
            Position::None,
        ));
    }
    tags.push(wr.longs(
        TAG_STRIP_OFFSETS,
        &offsets.iter().map(|&o| o as u32).collect::<Vec<_>>(),
    ));
    tags.push(wr.longs(TAG_STRIP_BYTE_COUNTS, &counts));
    tags.sort_by_key(|t| t.tag);

    let mut out = crate::image::file_buffer(ifd_offset as usize + 1024 + tags.len() * 16);
    out.extend_from_slice(if wr.big { b"MM\0*" } else { b"II*\0" });
    out.extend_from_slice(&wr.u32(ifd_offset as u32));
    for s in &strips {
        out.extend_from_slice(s);
    }
    if out.len() & 1 == 1 {
        out.push(0);
    }
    let mut extra_at = ifd_offset + 2 + 12 * tags.len() as u64 + 4;
    let mut extra: Vec<u8> = Vec::new();
    out.extend_from_slice(&wr.u16(tags.len() as u16));
    for t in &tags {
        out.extend_from_slice(&wr.u16(t.tag));
        out.extend_from_slice(&wr.u16(t.typ));
        out.extend_from_slice(&wr.u32(t.count));
        if t.bytes.len() <= 4 {
            let mut v = [0u8; 4];
            v[..t.bytes.len()].copy_from_slice(&t.bytes);
            out.extend_from_slice(&v);
        } else {
            if extra_at + extra.len() as u64 > u32::MAX as u64 {
                return Err(ImageError::new(
                    ErrorKind::CannotEncode,
                    "tag values do not fit a classic TIFF (4 GiB)",
                    Position::None,
                ));
            }
            out.extend_from_slice(&wr.u32((extra_at + extra.len() as u64) as u32));
            extra.extend_from_slice(&t.bytes);
            if extra.len() & 1 == 1 {
                extra.push(0);
            }
        }
    }
    out.extend_from_slice(&wr.u32(0));
    debug_assert_eq!(out.len() as u64, extra_at);
    out.extend_from_slice(&extra);
    extra_at += extra.len() as u64;
    debug_assert_eq!(out.len() as u64, extra_at);
    Ok(out)
}

/// Round `v` in 0..1 to an integer code of `max` (NaN and negatives 0).
#[inline]
fn quantise(v: f32, max: f32) -> u32 {
    if v.is_nan() || v <= 0.0 {
        0
    } else {
        (v.min(1.0) * max + 0.5) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs, ramps, a wide range of luminance and saturated colours.
    fn test_image(w: u32, h: u32, channels: Channels) -> Image {
        let c = channels.count();
        let mut data = Vec::with_capacity((w * h) as usize * c);
        for y in 0..h {
            for x in 0..w {
                let v = if x < w / 4 {
                    0.5
                } else {
                    (x as f32 + 1.0) * 10f32.powi((y % 9) as i32 - 4)
                };
                let px = [
                    v,
                    v * (0.2 + 0.1 * (x % 5) as f32),
                    v * (0.1 + 0.2 * (y % 4) as f32),
                    0.25 + 0.5 * (x % 2) as f32,
                ];
                data.extend_from_slice(&px[..c.min(3)]);
                if c == 4 {
                    data.push(px[3]);
                }
            }
        }
        Image::from_data(w, h, channels, data).unwrap()
    }

    fn opts(encoding: TiffEncoding, byte_order: ByteOrder) -> TiffWriteOptions {
        TiffWriteOptions {
            encoding,
            byte_order,
            rows_per_strip: Some(3),
            ..Default::default()
        }
    }

    /// u', v' of XYZ.
    fn uv(p: [f32; 3]) -> (f64, f64) {
        let s = p[0] as f64 + 15.0 * p[1] as f64 + 3.0 * p[2] as f64;
        (4.0 * p[0] as f64 / s, 9.0 * p[1] as f64 / s)
    }

    /// Largest relative Y error and largest u'v' error of a LogLuv round trip.
    fn logluv_errors(encoding: TiffEncoding, lo: f64, hi: f64) -> (f64, f64) {
        let mut img = test_image(41, 13, Channels::Rgb);
        img.colorimetry = Colorimetry::srgb();
        img.photometric_scale = 250.0;
        let mut xyz = img.clone();
        xyz.convert_colorimetry(Colorimetry::Xyz).unwrap();
        let (mut ey, mut euv) = (0f64, 0f64);
        for order in [ByteOrder::LittleEndian, ByteOrder::BigEndian] {
            let bytes = encode(&img, &opts(encoding, order)).unwrap();
            let (back, info) = decode(&bytes).unwrap();
            assert_eq!(info.encoding, encoding);
            assert_eq!(info.byte_order, order);
            assert_eq!(info.stonits, Some(250.0));
            assert_eq!(info.sgilog_data_format, Some(SgiLogDataFmt::Bits16));
            assert_eq!(back.colorimetry, Colorimetry::Xyz);
            assert_eq!(back.photometric_scale, 250.0);
            for (a, b) in xyz.data().chunks_exact(3).zip(back.data().chunks_exact(3)) {
                let y = a[1] as f64;
                if y < lo || y > hi {
                    continue;
                }
                ey = ey.max((b[1] as f64 / y - 1.0).abs());
                let (u0, v0) = uv([a[0], a[1], a[2]]);
                let (u1, v1) = uv([b[0], b[1], b[2]]);
                euv = euv.max((u1 - u0).abs().max((v1 - v0).abs()));
            }
        }
        eprintln!("{encoding:?}: max |dY/Y| = {ey:.3e}, max |du'|,|dv'| = {euv:.3e}");
        (ey, euv)
    }

    #[test]
    fn logluv32_round_trip() {
        let (ey, euv) = logluv_errors(TiffEncoding::LogLuv32, 1e-30, 1e30);
        assert!(ey < 0.00136, "{ey}");
        assert!(euv < 0.5 / 410.0 + 1e-5, "{euv}");
    }

    #[test]
    fn logluv24_round_trip() {
        // Within the 24-bit range (2^-12 to 15.7).
        let (ey, euv) = logluv_errors(TiffEncoding::LogLuv24, 3e-4, 15.0);
        assert!(ey < 0.0055, "{ey}");
        assert!(euv < 0.5 * 0.0035 + 1e-5, "{euv}");
    }

    #[test]
    fn logl16_round_trip_and_known_bytes() {
        let img = test_image(37, 11, Channels::Y);
        let mut max = 0f64;
        for order in [ByteOrder::LittleEndian, ByteOrder::BigEndian] {
            let (back, info) =
                decode(&encode(&img, &opts(TiffEncoding::LogL16, order)).unwrap()).unwrap();
            assert_eq!(info.encoding, TiffEncoding::LogL16);
            assert_eq!(info.compression, Compression::SgiLog);
            assert_eq!(back.channels(), Channels::Y);
            for (a, b) in img.data().iter().zip(back.data()) {
                max = max.max((*b as f64 / *a as f64 - 1.0).abs());
            }
        }
        eprintln!("LogL16: max |dY/Y| = {max:.3e}");
        assert!(max < 0.00136);
        // Y = 1 is Le = 16384 = 0x4000: one literal byte in each byte plane.
        let one = Image::from_data(1, 1, Channels::Y, vec![1.0]).unwrap();
        let bytes = encode(&one, &opts(TiffEncoding::LogL16, ByteOrder::LittleEndian)).unwrap();
        assert_eq!(&bytes[8..12], &[1, 0x40, 1, 0x00]);
        // Negative luminance survives LogL16 (with its sign bit).
        let neg = Image::from_data(2, 1, Channels::Y, vec![-2.0, 3.0]).unwrap();
        let (back, _) =
            decode(&encode(&neg, &opts(TiffEncoding::LogL16, ByteOrder::BigEndian)).unwrap())
                .unwrap();
        assert!((back.data()[0] + 2.0).abs() < 0.003 && (back.data()[1] - 3.0).abs() < 0.005);
        // Colour images are stored as their luminance.
        let rgb = Image::from_data(1, 1, Channels::Rgb, vec![1.0, 1.0, 1.0]).unwrap();
        let (back, _) =
            decode(&encode(&rgb, &opts(TiffEncoding::LogL16, ByteOrder::LittleEndian)).unwrap())
                .unwrap();
        assert!((back.data()[0] - 1.0).abs() < 0.002);
    }

    #[test]
    fn float32_round_trip_is_exact_with_colorimetry() {
        let spaces = [
            Colorimetry::srgb(),
            Colorimetry::radiance(),
            Colorimetry::Xyz,
            Colorimetry::from_space(&candela_color::RgbSpace::aces_ap0()),
        ];
        for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
            for cm in spaces {
                for order in [ByteOrder::LittleEndian, ByteOrder::BigEndian] {
                    let mut img = test_image(19, 7, channels);
                    img.data_mut()[3] = -1.5;
                    img.colorimetry = cm;
                    img.photometric_scale = 179.0;
                    img.header = vec!["rpict -ab 2 scene.oct".into(), "second line".into()];
                    img.view = Some("-vtv -vp 0 0 1 -vd 0 1 0".into());
                    img.pixel_aspect = 1.25;
                    let bytes = encode(&img, &opts(TiffEncoding::Float32, order)).unwrap();
                    let (back, info) = decode(&bytes).unwrap();
                    assert_eq!(info.encoding, TiffEncoding::Float32);
                    assert_eq!(back.channels(), channels);
                    assert_eq!(back.data(), img.data());
                    if channels != Channels::Y {
                        assert!(
                            back.colorimetry.approx_eq(&cm),
                            "{cm:?} -> {:?}",
                            back.colorimetry
                        );
                    }
                    assert_eq!(back.photometric_scale, 179.0);
                    assert_eq!(back.header, img.header);
                    assert_eq!(back.view, img.view);
                    assert!((back.pixel_aspect - 1.25).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn uint_round_trips_are_exact_on_codes() {
        for (enc, max) in [
            (TiffEncoding::Uint16, 65535.0f32),
            (TiffEncoding::Uint8, 255.0),
        ] {
            for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
                let mut img = test_image(23, 5, channels);
                for v in img.data_mut() {
                    *v = (*v).clamp(0.0, 1.0);
                }
                let (back, info) =
                    decode(&encode(&img, &opts(enc, ByteOrder::BigEndian)).unwrap()).unwrap();
                assert_eq!(info.encoding, enc);
                for (a, b) in img.data().iter().zip(back.data()) {
                    assert_eq!(*b, (a * max).round() / max);
                }
            }
        }
        // Out-of-range values clamp.
        let img = Image::from_data(1, 1, Channels::Rgb, vec![-1.0, 2.0, f32::NAN]).unwrap();
        let (back, _) =
            decode(&encode(&img, &opts(TiffEncoding::Uint16, ByteOrder::LittleEndian)).unwrap())
                .unwrap();
        assert_eq!(back.data(), &[0.0, 1.0, 0.0]);
    }

    #[test]
    fn exposure_goes_into_stonits() {
        let mut img = test_image(4, 4, Channels::Rgb);
        img.apply_exposure(2.0);
        let (back, info) = decode(&encode(&img, &TiffWriteOptions::default()).unwrap()).unwrap();
        assert_eq!(info.stonits, Some(179.0 / 2.0));
        assert!((back.cd_per_unit() - img.cd_per_unit()).abs() < 1e-12);
        assert_eq!(info.encoding, TiffEncoding::LogLuv32);
        assert_eq!(
            info.software.as_deref(),
            Some(TiffWriteOptions::default().software.as_str())
        );
    }

    #[test]
    fn rational_approximation() {
        assert_eq!(rational(1.0 / 3.0, false), (1, 3));
        assert_eq!(rational(0.3127, false), (3127, 10000));
        assert_eq!(rational(72.0, false), (72, 1));
        assert_eq!(rational(0.0, false), (0, 1));
        let (n, d) = rational(-0.077, true);
        assert_eq!((n as i32, d), (-77, 1000));
        let (n, d) = rational(std::f64::consts::PI, false);
        assert!((n as f64 / d as f64 - std::f64::consts::PI).abs() < 1e-9);
    }

    /// A minimal TIFF from tags (values placed after the data) for hand-made test files.
    fn build(big: bool, tags: Vec<TagOut>, data: &[u8]) -> Vec<u8> {
        let wr = Writer { big };
        let mut tags = tags;
        tags.push(wr.longs(TAG_STRIP_OFFSETS, &[8]));
        tags.sort_by_key(|t| t.tag);
        let mut out = Vec::new();
        out.extend_from_slice(if big { b"MM\0*" } else { b"II*\0" });
        let ifd = 8 + data.len() as u32 + (data.len() as u32 & 1);
        out.extend_from_slice(&wr.u32(ifd));
        out.extend_from_slice(data);
        if out.len() & 1 == 1 {
            out.push(0);
        }
        let mut extra_at = ifd + 2 + 12 * tags.len() as u32 + 4;
        let mut extra = Vec::new();
        out.extend_from_slice(&wr.u16(tags.len() as u16));
        for t in &tags {
            out.extend_from_slice(&wr.u16(t.tag));
            out.extend_from_slice(&wr.u16(t.typ));
            out.extend_from_slice(&wr.u32(t.count));
            if t.bytes.len() <= 4 {
                let mut v = [0u8; 4];
                v[..t.bytes.len()].copy_from_slice(&t.bytes);
                out.extend_from_slice(&v);
            } else {
                out.extend_from_slice(&wr.u32(extra_at));
                extra.extend_from_slice(&t.bytes);
                extra_at += t.bytes.len() as u32;
            }
        }
        out.extend_from_slice(&wr.u32(0));
        out.extend_from_slice(&extra);
        out
    }

    /// Tags of a w x h 8-bit image with one strip of `n` bytes.
    fn basic_tags(big: bool, w: u32, h: u32, spp: u16, n: u32) -> Vec<TagOut> {
        let wr = Writer { big };
        vec![
            wr.longs(TAG_IMAGE_WIDTH, &[w]),
            wr.longs(TAG_IMAGE_LENGTH, &[h]),
            wr.shorts(TAG_BITS_PER_SAMPLE, &vec![8; spp as usize]),
            wr.shorts(TAG_PHOTOMETRIC, &[if spp >= 3 { 2 } else { 1 }]),
            wr.shorts(TAG_SAMPLES_PER_PIXEL, &[spp]),
            wr.longs(TAG_STRIP_BYTE_COUNTS, &[n]),
        ]
    }

    #[test]
    fn orientations_are_undone() {
        // File pixels 0..6 in a 3 x 2 grey image.
        let data = [0u8, 1, 2, 3, 4, 5];
        let want: [(u32, u32, [u8; 6]); 8] = [
            (3, 2, [0, 1, 2, 3, 4, 5]),
            (3, 2, [2, 1, 0, 5, 4, 3]),
            (3, 2, [5, 4, 3, 2, 1, 0]),
            (3, 2, [3, 4, 5, 0, 1, 2]),
            (2, 3, [0, 3, 1, 4, 2, 5]),
            (2, 3, [3, 0, 4, 1, 5, 2]),
            (2, 3, [5, 2, 4, 1, 3, 0]),
            (2, 3, [2, 5, 1, 4, 0, 3]),
        ];
        for (o, (w, h, px)) in want.iter().enumerate() {
            let big = o % 2 == 1;
            let wr = Writer { big };
            let mut tags = basic_tags(big, 3, 2, 1, 6);
            tags.push(wr.shorts(TAG_ORIENTATION, &[o as u16 + 1]));
            let (img, info) = decode(&build(big, tags, &data)).unwrap();
            assert_eq!(info.orientation, o as u16 + 1);
            assert_eq!(
                (img.width(), img.height()),
                (*w, *h),
                "orientation {}",
                o + 1
            );
            let got: Vec<u8> = img
                .data()
                .iter()
                .map(|v| (v * 255.0).round() as u8)
                .collect();
            assert_eq!(got, px, "orientation {}", o + 1);
        }
    }

    #[test]
    fn packbits_and_separate_planes() {
        let wr = Writer { big: false };
        // PackBits: a run of 5 sevens, then a literal 1, 2, 3 (2 x 4 grey).
        let packed = [0xfcu8, 7, 2, 1, 2, 3];
        let mut tags = basic_tags(false, 4, 2, 1, packed.len() as u32);
        tags.push(wr.shorts(TAG_COMPRESSION, &[32773]));
        let (img, info) = decode(&build(false, tags, &packed)).unwrap();
        assert_eq!(info.compression, Compression::PackBits);
        let got: Vec<u8> = img
            .data()
            .iter()
            .map(|v| (v * 255.0).round() as u8)
            .collect();
        assert_eq!(got, [7, 7, 7, 7, 7, 1, 2, 3]);
        // Separate planes: R plane, G plane, B plane of a 2 x 1 image, one strip each.
        let planes = [10u8, 11, 20, 21, 30, 31];
        let mut tags = basic_tags(false, 2, 1, 3, 0);
        tags.retain(|t| t.tag != TAG_STRIP_BYTE_COUNTS);
        tags.push(wr.longs(TAG_STRIP_BYTE_COUNTS, &[2, 2, 2]));
        tags.push(wr.shorts(TAG_PLANAR_CONFIG, &[2]));
        let mut bytes = build(false, tags, &planes);
        // Point the three strip offsets at the planes (build wrote one offset of 8).
        let wrong = decode(&bytes).unwrap_err();
        assert!(
            wrong.to_string().contains("StripOffsets has 1 values"),
            "{wrong}"
        );
        let (img, _) = {
            let mut tags = basic_tags(false, 2, 1, 3, 0);
            tags.retain(|t| t.tag != TAG_STRIP_BYTE_COUNTS);
            tags.push(wr.longs(TAG_STRIP_BYTE_COUNTS, &[2, 2, 2]));
            tags.push(wr.shorts(TAG_PLANAR_CONFIG, &[2]));
            tags.push(wr.longs(TAG_STRIP_OFFSETS, &[8, 10, 12]));
            bytes = build(false, tags, &planes);
            // build() added its own StripOffsets after ours; the first one wins on read.
            decode(&bytes).unwrap()
        };
        let got: Vec<u8> = img
            .data()
            .iter()
            .map(|v| (v * 255.0).round() as u8)
            .collect();
        assert_eq!(got, [10, 20, 30, 11, 21, 31]);
    }

    #[test]
    fn half_floats() {
        assert_eq!(half_to_f32(0x3c00), 1.0);
        assert_eq!(half_to_f32(0xc000), -2.0);
        assert_eq!(half_to_f32(0x7bff), 65504.0);
        assert_eq!(half_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(half_to_f32(0x7c00), f32::INFINITY);
        assert!(half_to_f32(0x7e00).is_nan());
        assert_eq!(half_to_f32(0x8000).to_bits(), (-0.0f32).to_bits());
    }

    #[test]
    fn hostile_inputs_are_typed_errors() {
        let good = encode(
            &test_image(20, 6, Channels::Rgb),
            &opts(TiffEncoding::LogLuv32, ByteOrder::LittleEndian),
        )
        .unwrap();
        assert!(sniff(&good));
        assert_eq!(decode(b"P6\n").unwrap_err().kind, ErrorKind::BadMagic);
        assert_eq!(decode(b"II*").unwrap_err().kind, ErrorKind::BadMagic);
        assert_eq!(
            decode(b"II+\0\x08\0\0\0").unwrap_err().kind,
            ErrorKind::Unsupported
        );
        for cut in [4, 7, 8, 30, good.len() / 2, good.len() - 1, good.len() - 20] {
            let e = decode(&good[..cut]).unwrap_err();
            assert!(
                matches!(e.kind, ErrorKind::Truncated | ErrorKind::Malformed),
                "cut at {cut}: {e}"
            );
        }
        // IFD offset past the end.
        let mut b = good.clone();
        b[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = decode(&b).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
        assert_eq!(e.position, Position::Byte(u32::MAX as u64));

        let wr = Writer { big: false };
        // Huge and zero dimensions are refused before allocation.
        for (w, h) in [(1u32 << 20, 1u32 << 20), (0, 5), (5, 0), (u32::MAX, 1)] {
            let tags = basic_tags(false, w, h, 1, 1);
            let e = decode(&build(false, tags, &[0])).unwrap_err();
            assert_eq!(e.kind, ErrorKind::BadDimensions, "{w} x {h}");
        }
        // A plausible size with a one-byte strip: refused before allocating 4 GB.
        let tags = basic_tags(false, 30000, 30000, 3, 1);
        let e = decode(&build(false, tags, &[0])).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
        assert!(e.to_string().contains("too few"), "{e}");
        // Absurd strip byte count.
        let tags = basic_tags(false, 2, 2, 1, u32::MAX);
        let e = decode(&build(false, tags, &[0; 4])).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
        assert_eq!(e.position, Position::Byte(8));
        // Absurd value count of a tag.
        let mut tags = basic_tags(false, 2, 2, 1, 4);
        tags.push(TagOut {
            tag: TAG_WHITE_POINT,
            typ: TYPE_RATIONAL,
            count: u32::MAX,
            bytes: vec![0; 8],
        });
        assert_eq!(
            decode(&build(false, tags, &[0; 4])).unwrap_err().kind,
            ErrorKind::Truncated
        );
        // Unsupported compression names itself and the entry's offset.
        let mut tags = basic_tags(false, 2, 2, 1, 4);
        tags.push(wr.shorts(TAG_COMPRESSION, &[5]));
        let e = decode(&build(false, tags, &[0; 4])).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(
            e.to_string().contains("LZW") && e.to_string().contains("at byte"),
            "{e}"
        );
        // Tiles.
        let mut tags = basic_tags(false, 2, 2, 1, 4);
        tags.push(wr.longs(TAG_TILE_WIDTH, &[16]));
        assert_eq!(
            decode(&build(false, tags, &[0; 4])).unwrap_err().kind,
            ErrorKind::Unsupported
        );
        // Missing strip offsets (no build() help: write the directory by hand).
        let mut b = b"II*\0\x08\0\0\0\x01\0".to_vec();
        b.extend_from_slice(&256u16.to_le_bytes());
        b.extend_from_slice(&4u16.to_le_bytes());
        b.extend_from_slice(&1u32.to_le_bytes());
        b.extend_from_slice(&1u32.to_le_bytes());
        b.extend_from_slice(&[0; 4]);
        let e = decode(&b).unwrap_err();
        assert!(e.to_string().contains("ImageLength"), "{e}");
        // An SGILOG run past the end of its row.
        let mut tags = vec![
            wr.longs(TAG_IMAGE_WIDTH, &[3]),
            wr.longs(TAG_IMAGE_LENGTH, &[1]),
            wr.shorts(TAG_COMPRESSION, &[34676]),
            wr.shorts(TAG_PHOTOMETRIC, &[32844]),
            wr.longs(TAG_STRIP_BYTE_COUNTS, &[4]),
        ];
        let e = decode(&build(false, tags, &[200, 1, 130, 0])).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Malformed);
        assert_eq!(e.position, Position::Byte(8));
        assert!(e.to_string().contains("past the end"), "{e}");
        tags = vec![
            wr.longs(TAG_IMAGE_WIDTH, &[3]),
            wr.longs(TAG_IMAGE_LENGTH, &[1]),
            wr.shorts(TAG_COMPRESSION, &[34676]),
            wr.shorts(TAG_PHOTOMETRIC, &[32844]),
            wr.longs(TAG_STRIP_BYTE_COUNTS, &[4]),
        ];
        let (img, info) = decode(&build(false, tags, &[129, 0x40, 129, 0])).unwrap();
        assert_eq!(info.encoding, TiffEncoding::LogL16);
        assert_eq!(img.data()[2], logluv::logl16_to_y(0x4000) as f32);
        // LogLuv without an SGILOG compression or in separate planes.
        let tags = vec![
            wr.longs(TAG_IMAGE_WIDTH, &[1]),
            wr.longs(TAG_IMAGE_LENGTH, &[1]),
            wr.shorts(TAG_COMPRESSION, &[32773]),
            wr.shorts(TAG_PHOTOMETRIC, &[32845]),
            wr.shorts(TAG_SAMPLES_PER_PIXEL, &[3]),
            wr.longs(TAG_STRIP_BYTE_COUNTS, &[4]),
        ];
        assert_eq!(
            decode(&build(false, tags, &[0; 4])).unwrap_err().kind,
            ErrorKind::Unsupported
        );
    }

    #[test]
    fn uncompressed_logluv48_and_logl() {
        // What `tiffcp -c none` makes of SGILOG data: 16-bit (L, u*2^15, v*2^15) triples.
        let wr = Writer { big: true };
        let u16s = |v: &[u16]| v.iter().flat_map(|&x| x.to_be_bytes()).collect::<Vec<u8>>();
        let ue = 86u32;
        let ve = 194u32;
        let u16v = |e: u32| ((e as f64 + 0.5) / 410.0 * 32768.0) as u16;
        let px = [0x4000u16, u16v(ue), u16v(ve)];
        let tags = vec![
            wr.longs(TAG_IMAGE_WIDTH, &[1]),
            wr.longs(TAG_IMAGE_LENGTH, &[1]),
            wr.shorts(TAG_BITS_PER_SAMPLE, &[16, 16, 16]),
            wr.shorts(TAG_PHOTOMETRIC, &[32845]),
            wr.shorts(TAG_SAMPLES_PER_PIXEL, &[3]),
            wr.shorts(TAG_SAMPLE_FORMAT, &[2, 2, 2]),
            wr.longs(TAG_STRIP_BYTE_COUNTS, &[6]),
        ];
        let (img, info) = decode(&build(true, tags, &u16s(&px))).unwrap();
        assert_eq!(info.encoding, TiffEncoding::LogLuv48);
        let want = logluv::logluv32_to_xyz((0x4000 << 16) | (ue << 8) | ve);
        assert_eq!(img.data()[1], want[1]);
        for k in [0, 2] {
            assert!((img.data()[k] / want[k] - 1.0).abs() < 2e-4);
        }
        let tags = vec![
            wr.longs(TAG_IMAGE_WIDTH, &[2]),
            wr.longs(TAG_IMAGE_LENGTH, &[1]),
            wr.shorts(TAG_BITS_PER_SAMPLE, &[16]),
            wr.shorts(TAG_PHOTOMETRIC, &[32844]),
            wr.longs(TAG_STRIP_BYTE_COUNTS, &[4]),
        ];
        let (img, _) = decode(&build(true, tags, &u16s(&[0x4000, 0x8000 | 0x4100]))).unwrap();
        assert_eq!(
            img.data(),
            &[
                logluv::logl16_to_y(0x4000) as f32,
                -(logluv::logl16_to_y(0x4100) as f32)
            ]
        );
    }

    #[test]
    fn unwritable_encodings_and_default() {
        let img = test_image(2, 2, Channels::Rgb);
        let o = TiffWriteOptions {
            encoding: TiffEncoding::Float16,
            ..Default::default()
        };
        assert_eq!(encode(&img, &o).unwrap_err().kind, ErrorKind::CannotEncode);
        assert_eq!(TiffWriteOptions::default().encoding, TiffEncoding::LogLuv32);
        // Grey images as LogLuv become neutral X = Y = Z.
        let grey = Image::from_data(1, 1, Channels::Y, vec![2.0]).unwrap();
        let (back, _) = decode(&encode(&grey, &TiffWriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.channels(), Channels::Rgb);
        assert!((back.data()[1] / 2.0 - 1.0).abs() < 0.0014);
    }

    /// `flips` random bytes changed; for a third of the seeds only in the last 300 bytes,
    /// where the writer puts the directory and the tag values.
    fn mutate(good: &[u8], seed: u64, flips: usize) -> Vec<u8> {
        let mut bytes = good.to_vec();
        let from = match seed % 3 {
            0 => bytes.len().saturating_sub(300),
            _ => 0,
        };
        let mut s = seed;
        for _ in 0..flips {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let i = from + (s >> 33) as usize % (bytes.len() - from);
            bytes[i] = (s >> 17) as u8;
        }
        bytes
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 300,
            rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x7469_6666),
            failure_persistence: None,
            ..proptest::prelude::ProptestConfig::default()
        })]
        #[test]
        fn mutated_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..12, which in 0usize..5) {
            let enc = [TiffEncoding::LogLuv32, TiffEncoding::LogLuv24, TiffEncoding::LogL16, TiffEncoding::Float32, TiffEncoding::Uint16][which];
            let order = if seed % 2 == 0 { ByteOrder::LittleEndian } else { ByteOrder::BigEndian };
            let channels = if enc == TiffEncoding::LogL16 { Channels::Y } else { Channels::Rgb };
            let good = encode(&test_image(13, 5, channels), &opts(enc, order)).unwrap();
            let bytes = mutate(&good, seed, flips);
            let _ = decode(&bytes);
            let _ = decode(&bytes[..(seed as usize) % bytes.len()]);
        }
    }
}
