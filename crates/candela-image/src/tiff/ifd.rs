//! The TIFF container's image file directory (TIFF 6.0, Section 2 "TIFF Structure"):
//! the 8-byte header's byte order, the directory entries (tag, field type, count, value
//! or offset) and the field types of Section 2 ("Types"), plus the tag and code numbers
//! of Sections 8, 13-15 (LZW, Predictor, tiles) and 19-21, of Deflate (Adobe Photoshop
//! TIFF Technical Notes, 2002), of the floating-point predictor (Adobe TIFF Technical
//! Note 3) and of the LogLuv registration (libtiff's `tif_luv.c`) used by the reader and
//! the writer.
//!
//! Every read is bounds-checked against the file: a value that lies outside it is a
//! [`ErrorKind::Truncated`] error naming the byte offset.

use std::borrow::Cow;

use crate::error::{ErrorKind, ImageError, Position, Result};

pub(super) const TAG_IMAGE_WIDTH: u16 = 256;
pub(super) const TAG_IMAGE_LENGTH: u16 = 257;
pub(super) const TAG_BITS_PER_SAMPLE: u16 = 258;
pub(super) const TAG_COMPRESSION: u16 = 259;
pub(super) const TAG_PHOTOMETRIC: u16 = 262;
pub(super) const TAG_IMAGE_DESCRIPTION: u16 = 270;
pub(super) const TAG_STRIP_OFFSETS: u16 = 273;
pub(super) const TAG_ORIENTATION: u16 = 274;
pub(super) const TAG_SAMPLES_PER_PIXEL: u16 = 277;
pub(super) const TAG_ROWS_PER_STRIP: u16 = 278;
pub(super) const TAG_STRIP_BYTE_COUNTS: u16 = 279;
pub(super) const TAG_X_RESOLUTION: u16 = 282;
pub(super) const TAG_Y_RESOLUTION: u16 = 283;
pub(super) const TAG_PLANAR_CONFIG: u16 = 284;
pub(super) const TAG_RESOLUTION_UNIT: u16 = 296;
pub(super) const TAG_SOFTWARE: u16 = 305;
pub(super) const TAG_PREDICTOR: u16 = 317;
pub(super) const TAG_WHITE_POINT: u16 = 318;
pub(super) const TAG_PRIMARY_CHROMATICITIES: u16 = 319;
pub(super) const TAG_TILE_WIDTH: u16 = 322;
pub(super) const TAG_TILE_LENGTH: u16 = 323;
pub(super) const TAG_TILE_OFFSETS: u16 = 324;
pub(super) const TAG_TILE_BYTE_COUNTS: u16 = 325;
pub(super) const TAG_EXTRA_SAMPLES: u16 = 338;
pub(super) const TAG_SAMPLE_FORMAT: u16 = 339;
pub(super) const TAG_STONITS: u16 = 37439;

pub(super) const COMPRESSION_NONE: u64 = 1;
pub(super) const COMPRESSION_LZW: u64 = 5;
pub(super) const COMPRESSION_ADOBE_DEFLATE: u64 = 8;
pub(super) const COMPRESSION_DEFLATE: u64 = 32946;
pub(super) const COMPRESSION_PACKBITS: u64 = 32773;
pub(super) const COMPRESSION_SGILOG: u64 = 34676;
pub(super) const COMPRESSION_SGILOG24: u64 = 34677;

pub(super) const PREDICTOR_NONE: u64 = 1;
pub(super) const PREDICTOR_HORIZONTAL: u64 = 2;
pub(super) const PREDICTOR_FLOATING_POINT: u64 = 3;

pub(super) const PHOTOMETRIC_MIN_IS_WHITE: u64 = 0;
pub(super) const PHOTOMETRIC_MIN_IS_BLACK: u64 = 1;
pub(super) const PHOTOMETRIC_RGB: u64 = 2;
pub(super) const PHOTOMETRIC_LOGL: u64 = 32844;
pub(super) const PHOTOMETRIC_LOGLUV: u64 = 32845;

pub(super) const SAMPLE_FORMAT_UINT: u64 = 1;
pub(super) const SAMPLE_FORMAT_INT: u64 = 2;
pub(super) const SAMPLE_FORMAT_IEEEFP: u64 = 3;
pub(super) const SAMPLE_FORMAT_VOID: u64 = 4;

pub(super) const TYPE_BYTE: u16 = 1;
pub(super) const TYPE_ASCII: u16 = 2;
pub(super) const TYPE_SHORT: u16 = 3;
pub(super) const TYPE_LONG: u16 = 4;
pub(super) const TYPE_RATIONAL: u16 = 5;
pub(super) const TYPE_SRATIONAL: u16 = 10;
pub(super) const TYPE_DOUBLE: u16 = 12;

/// Bounds-checked reads from the file bytes in the file's byte order.
pub(super) struct Reader<'a> {
    /// The whole file (or, for sample decoding, one strip).
    pub(super) bytes: &'a [u8],
    /// Big-endian (`MM`) byte order.
    pub(super) big: bool,
}

impl<'a> Reader<'a> {
    pub(super) fn slice(&self, offset: u64, len: u64, what: &str) -> Result<&'a [u8]> {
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

    pub(super) fn u16(&self, b: &[u8]) -> u16 {
        let a = [b[0], b[1]];
        if self.big {
            u16::from_be_bytes(a)
        } else {
            u16::from_le_bytes(a)
        }
    }

    pub(super) fn u32(&self, b: &[u8]) -> u32 {
        let a = [b[0], b[1], b[2], b[3]];
        if self.big {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        }
    }

    pub(super) fn u64(&self, b: &[u8]) -> u64 {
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
pub(super) struct Entry {
    /// Tag number.
    pub(super) tag: u16,
    /// Field type (Section 2 "Types").
    pub(super) typ: u16,
    /// Number of values.
    pub(super) count: u32,
    /// The value, or the offset of the values when they do not fit 4 bytes.
    pub(super) value: [u8; 4],
    /// File offset of the entry.
    pub(super) at: u64,
}

/// Bytes per value of a TIFF field type.
pub(super) fn type_size(typ: u16) -> Option<u64> {
    match typ {
        1 | 2 | 6 | 7 => Some(1),
        3 | 8 => Some(2),
        4 | 9 | 11 | 13 => Some(4),
        5 | 10 | 12 => Some(8),
        _ => None,
    }
}

impl Entry {
    pub(super) fn bad(&self, what: &str) -> ImageError {
        ImageError::malformed(format!("tag {} {what}", self.tag), Position::Byte(self.at))
    }

    /// The raw value bytes (inline or at the offset), bounds-checked.
    pub(super) fn data<'a>(&self, r: &Reader<'a>) -> Result<Cow<'a, [u8]>> {
        let size = type_size(self.typ)
            .ok_or_else(|| self.bad(&format!("has unknown field type {}", self.typ)))?
            * self.count as u64;
        if size <= 4 {
            Ok(Cow::Owned(self.value[..size as usize].to_vec()))
        } else {
            let off = r.u32(&self.value) as u64;
            r.slice(off, size, &format!("the value of tag {}", self.tag))
                .map(Cow::Borrowed)
        }
    }

    /// Integer values (BYTE, SHORT, LONG).
    pub(super) fn uints(&self, r: &Reader) -> Result<Vec<u64>> {
        let d = self.data(r)?;
        Ok(match self.typ {
            TYPE_BYTE => d.iter().map(|&b| b as u64).collect(),
            TYPE_SHORT => d.chunks_exact(2).map(|c| r.u16(c) as u64).collect(),
            TYPE_LONG => d.chunks_exact(4).map(|c| r.u32(c) as u64).collect(),
            t => return Err(self.bad(&format!("has type {t}, not an unsigned integer type"))),
        })
    }

    /// The first integer value.
    pub(super) fn uint(&self, r: &Reader) -> Result<u64> {
        self.uints(r)?
            .first()
            .copied()
            .ok_or_else(|| self.bad("has no value"))
    }

    /// Numeric values of any type, as f64.
    pub(super) fn floats(&self, r: &Reader) -> Result<Vec<f64>> {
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
    pub(super) fn ascii(&self, r: &Reader) -> Result<String> {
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
pub(super) struct Directory {
    /// The entries, first of each tag only.
    pub(super) entries: Vec<Entry>,
    /// Offset of the next directory (0: none).
    pub(super) next: u32,
}

impl Directory {
    pub(super) fn get(&self, tag: u16) -> Option<&Entry> {
        self.entries.iter().find(|e| e.tag == tag)
    }

    pub(super) fn require(&self, tag: u16, name: &str, at: u64) -> Result<&Entry> {
        self.get(tag).ok_or_else(|| {
            ImageError::malformed(
                format!("required tag {name} ({tag}) is missing"),
                Position::Byte(at),
            )
        })
    }
}

/// Read the directory at `offset`: its entry count, the 12-byte entries and the offset of
/// the next directory.
pub(super) fn read_directory(r: &Reader, offset: u64) -> Result<Directory> {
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
