//! The general-purpose compressions of TIFF strips and tiles: none (TIFF 6.0 Section 3),
//! PackBits (Section 9), LZW (Section 13, with libtiff's reading of the pre-6.0
//! "compat" bit order) and Deflate (zlib streams; compression 8 of the Adobe Photoshop
//! TIFF Technical Notes, and the older code 32946 for the same data).
//!
//! The codecs themselves come from crates rather than being written here: `weezl` for
//! LZW (it implements TIFF's early code-width switch and can stop once the output the
//! strip geometry asks for is full, as libtiff does) and `flate2` for zlib, which the
//! workspace already builds for PNG. The `tiff` crate was not used for the whole
//! container because it has no SGILOG codec and the LogLuv paths must follow libtiff
//! exactly (see the module documentation of [`super`]).
//!
//! Decompression never produces more than the bytes the geometry of the strip or tile
//! needs, and a stream that ends short of them is an error naming its byte position.

use std::borrow::Cow;

use crate::error::{ErrorKind, ImageError, Position, Result};

/// How the bytes of one strip or tile are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Codec {
    /// Compression 1.
    None,
    /// Compression 32773, Section 9.
    PackBits,
    /// Compression 5, Section 13.
    Lzw,
    /// Compression 8 or 32946: a zlib stream (RFC 1950 around RFC 1951 Deflate).
    Deflate,
}

/// Most bytes one byte of PackBits input can make: a two-byte run of 128.
const PACKBITS_MAX_RATIO: usize = 64;
/// Most bytes one byte of LZW input can make: a 12-bit code stands for at most 4096
/// bytes (the string table has 4096 entries), 4096 / 1.5 bytes.
const LZW_MAX_RATIO: usize = 2731;
/// Most bytes one byte of Deflate input can make: a 258-byte match coded in two bits
/// (a one-bit length code and a one-bit distance code).
const DEFLATE_MAX_RATIO: usize = 1032;

impl Codec {
    /// Whether the codec takes a Predictor (Section 14: LZW; Deflate by the Technical
    /// Notes). libtiff ignores the Predictor tag for the others, and so does this reader.
    pub(super) fn has_predictor(self) -> bool {
        matches!(self, Codec::Lzw | Codec::Deflate)
    }

    /// The fewest compressed bytes that can decode to `raw` bytes: a strip or tile with
    /// fewer is refused before the pixel buffer is allocated, so that buffer is bounded
    /// by the file length times the codec's largest expansion.
    pub(super) fn min_input(self, raw: usize) -> usize {
        match self {
            Codec::None => raw,
            Codec::PackBits => raw.div_ceil(PACKBITS_MAX_RATIO),
            Codec::Lzw => raw.div_ceil(LZW_MAX_RATIO),
            Codec::Deflate => raw.div_ceil(DEFLATE_MAX_RATIO),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Codec::None => "uncompressed",
            Codec::PackBits => "PackBits",
            Codec::Lzw => "LZW",
            Codec::Deflate => "Deflate",
        }
    }
}

/// Decompress `src` (the bytes of `what`, "strip 3" or "tile 5", which start at file
/// offset `base`) to exactly `need` bytes. Compressed data past them is ignored, as
/// libtiff does; data that ends short of them is an error.
pub(super) fn decompress<'a>(
    codec: Codec,
    src: &'a [u8],
    need: usize,
    base: u64,
    what: &str,
) -> Result<Cow<'a, [u8]>> {
    let (out, filled, used) = match codec {
        Codec::None => {
            return match src.get(..need) {
                Some(s) => Ok(Cow::Borrowed(s)),
                None => Err(ImageError::truncated(what, base + src.len() as u64)),
            }
        }
        Codec::PackBits => return unpack_bits(src, need, base).map(Cow::Owned),
        Codec::Lzw => lzw(src, need, base, what)?,
        Codec::Deflate => inflate(src, need, base, what)?,
    };
    if filled < need {
        return Err(ImageError::new(
            ErrorKind::Truncated,
            format!(
                "the {} data of {what} end after {filled} of its {need} bytes",
                codec.name()
            ),
            Position::Byte(base + used as u64),
        ));
    }
    Ok(Cow::Owned(out))
}

/// LZW as TIFF writes it (Section 13): codes most significant bit first, the code width
/// growing one code early. A stream that starts with the bytes 0, 1|x is libtiff's
/// "old-style" LZW of pre-6.0 writers, least significant bit first with the width growing
/// on time; libtiff reads those too, and so does this. Returns the buffer, the bytes
/// decoded and the input bytes consumed.
fn lzw(src: &[u8], need: usize, base: u64, what: &str) -> Result<(Vec<u8>, usize, usize)> {
    use weezl::{decode::Configuration, BitOrder, LzwStatus};
    let old_style = src.len() >= 2 && src[0] == 0 && src[1] & 1 == 1;
    let config = if old_style {
        Configuration::new(BitOrder::Lsb, 8)
    } else {
        Configuration::with_tiff_size_switch(BitOrder::Msb, 8)
    };
    let mut decoder = config.with_yield_on_full_buffer(true).build();
    let mut out = vec![0u8; need];
    let (mut filled, mut used) = (0, 0);
    while filled < need {
        let r = decoder.decode_bytes(&src[used..], &mut out[filled..]);
        used += r.consumed_in;
        filled += r.consumed_out;
        match r.status {
            Ok(LzwStatus::Ok) => {}
            Ok(LzwStatus::Done | LzwStatus::NoProgress) => break,
            Err(e) => {
                return Err(ImageError::malformed(
                    format!("the LZW data of {what} are corrupt ({e})"),
                    Position::Byte(base + used as u64),
                ))
            }
        }
    }
    Ok((out, filled, used))
}

/// A zlib stream (RFC 1950), decoded until `need` bytes are out or the stream ends.
fn inflate(src: &[u8], need: usize, base: u64, what: &str) -> Result<(Vec<u8>, usize, usize)> {
    use flate2::{Decompress, FlushDecompress, Status};
    let mut z = Decompress::new(true);
    let mut out = vec![0u8; need];
    loop {
        let (i, o) = (z.total_in() as usize, z.total_out() as usize);
        if o >= need {
            break;
        }
        let status = z
            .decompress(&src[i..], &mut out[o..], FlushDecompress::None)
            .map_err(|e| {
                ImageError::malformed(
                    format!("the Deflate data of {what} are corrupt ({e})"),
                    Position::Byte(base + z.total_in()),
                )
            })?;
        let progressed = z.total_in() as usize > i || z.total_out() as usize > o;
        if status == Status::StreamEnd || !progressed {
            break;
        }
    }
    Ok((out, z.total_out() as usize, z.total_in() as usize))
}

/// Decode PackBits (Section 9) into exactly `need` bytes.
pub(super) fn unpack_bits(src: &[u8], need: usize, base: u64) -> Result<Vec<u8>> {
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

/// Compress one strip for the writer: LZW as Section 13 describes it (most significant
/// bit first, early width switch, as libtiff writes it) or a zlib stream at level 6.
pub(super) fn compress(codec: Codec, raw: &[u8]) -> Result<Vec<u8>> {
    let fail = |e: String| {
        ImageError::new(
            ErrorKind::CannotEncode,
            format!("{} compression failed: {e}", codec.name()),
            Position::None,
        )
    };
    match codec {
        Codec::None => Ok(raw.to_vec()),
        Codec::Lzw => weezl::encode::Encoder::with_tiff_size_switch(weezl::BitOrder::Msb, 8)
            .encode(raw)
            .map_err(|e| fail(e.to_string())),
        Codec::Deflate => {
            use std::io::Write;
            let mut z = flate2::write::ZlibEncoder::new(
                Vec::with_capacity(raw.len() / 2 + 64),
                flate2::Compression::new(6),
            );
            z.write_all(raw).map_err(|e| fail(e.to_string()))?;
            z.finish().map_err(|e| fail(e.to_string()))
        }
        Codec::PackBits => Err(fail("PackBits is read only".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_short_streams() {
        let raw: Vec<u8> = (0..5000u32).map(|i| (i * i / 7 % 251) as u8).collect();
        for codec in [Codec::Lzw, Codec::Deflate] {
            let packed = compress(codec, &raw).unwrap();
            assert!(packed.len() >= codec.min_input(raw.len()));
            let back = decompress(codec, &packed, raw.len(), 100, "strip 0").unwrap();
            assert_eq!(&back[..], &raw[..]);
            // Asking for fewer bytes stops early; asking for more is an error.
            let head = decompress(codec, &packed, 10, 100, "strip 0").unwrap();
            assert_eq!(&head[..], &raw[..10]);
            let e = decompress(codec, &packed, raw.len() + 1, 100, "strip 0").unwrap_err();
            assert_eq!(e.kind, ErrorKind::Truncated, "{codec:?}: {e}");
            assert!(e.to_string().contains("of its 5001 bytes"), "{e}");
            // Cut streams and garbage are typed errors, never panics.
            for cut in [0, 1, 2, packed.len() / 2] {
                let e = decompress(codec, &packed[..cut], raw.len(), 100, "tile 2").unwrap_err();
                assert!(matches!(
                    e.kind,
                    ErrorKind::Truncated | ErrorKind::Malformed
                ));
                assert!(e.to_string().contains("tile 2"), "{e}");
            }
            let junk = [0xffu8; 64];
            assert!(decompress(codec, &junk, 100, 0, "strip 1").is_err());
        }
        // Uncompressed data shorter than needed.
        let e = decompress(Codec::None, &raw[..3], 4, 8, "strip 0").unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
    }

    #[test]
    fn lzw_by_hand() {
        // "ABAB" then EOI as Section 13 codes it, 9-bit codes MSB first:
        // Clear 256, 'A' 65, 'B' 66, 258 ("AB"), EOI 257.
        let codes = [256u32, 65, 66, 258, 257];
        let mut bits = 0u64;
        for c in codes {
            bits = bits << 9 | c as u64;
        }
        let n = codes.len() * 9;
        let bits = bits << (48 - n);
        let bytes: Vec<u8> = (0..6).map(|i| (bits >> (40 - 8 * i)) as u8).collect();
        let out = decompress(Codec::Lzw, &bytes, 4, 0, "strip 0").unwrap();
        assert_eq!(&out[..], b"ABAB");
        // The old-style (LSB first) stream of the same codes.
        let mut acc = 0u64;
        for (k, c) in codes.iter().enumerate() {
            acc |= (*c as u64) << (9 * k);
        }
        let old: Vec<u8> = (0..6).map(|i| (acc >> (8 * i)) as u8).collect();
        assert_eq!(old[0], 0);
        assert_eq!(old[1] & 1, 1);
        let out = decompress(Codec::Lzw, &old, 4, 0, "strip 0").unwrap();
        assert_eq!(&out[..], b"ABAB");
    }
}
