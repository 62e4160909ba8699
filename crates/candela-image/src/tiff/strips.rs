//! Strip and tile decoding: the image data of TIFF 6.0 Section 3 (StripOffsets,
//! StripByteCounts, RowsPerStrip) and Section 15 (TileWidth, TileLength, TileOffsets,
//! TileByteCounts), PlanarConfiguration 1 and 2 (Section 8), decompressed by
//! [`super::codec`] and un-predicted by [`super::predictor`] for ordinary samples, and
//! the LogLuv layouts of libtiff's SGILOG codec (decoded in [`super::sgilog`], strips
//! only). Samples become f32: unsigned integers as v / (2^bits - 1), signed ones as
//! v / (2^(bits-1) - 1) clamped to -1 (the SNORM rule), IEEE floats (Section 19,
//! SampleFormat 3) as they are.
//!
//! A strip is a tile as wide as the image: both are "chunks" of `width` pixels a row
//! here. Tiles at the right and bottom edges are padded in the file: only their rows
//! inside the image are decompressed, and only their columns inside it kept.

use super::codec::{self, Codec};
use super::ifd::Reader;
use super::predictor;
use super::sgilog;
use crate::error::Result;

/// How the samples of a strip are stored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum SampleKind {
    U8,
    U16,
    U32,
    I8,
    I16,
    I32,
    F16,
    F32,
    F64,
}

impl SampleKind {
    /// Bytes per sample.
    pub(super) fn bytes(self) -> usize {
        match self {
            SampleKind::U8 | SampleKind::I8 => 1,
            SampleKind::U16 | SampleKind::I16 | SampleKind::F16 => 2,
            SampleKind::U32 | SampleKind::I32 | SampleKind::F32 => 4,
            SampleKind::F64 => 8,
        }
    }

    /// IEEE float samples.
    pub(super) fn is_float(self) -> bool {
        matches!(self, SampleKind::F16 | SampleKind::F32 | SampleKind::F64)
    }
}

/// The predictor to undo after decompression (Section 14; Technical Note 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Pred {
    None,
    Horizontal,
    Float,
}

/// The decoding path of the strips.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Kind {
    /// SGILOG run-length code, 4 byte planes (LogLuv32) or 2 (LogL16).
    Rle { planes: usize },
    /// SGILOG24: 3 bytes per pixel.
    Luv24,
    /// Uncompressed LogLuv: three 16-bit integers per pixel.
    Luv48,
    /// Uncompressed LogL: one 16-bit code per pixel.
    L16Raw,
    /// Ordinary samples, compressed with `codec`, with a predictor.
    Samples {
        kind: SampleKind,
        codec: Codec,
        pred: Pred,
    },
}

/// Everything the strip decoder needs.
pub(super) struct Layout {
    /// Pixels per row of a strip or tile (the image width for strips, the tile width
    /// for tiles).
    pub(super) width: usize,
    /// The decoding path.
    pub(super) kind: Kind,
    /// Samples per pixel in the file (for one plane when planes are separate: 1).
    pub(super) spp: usize,
    /// Output channels per pixel.
    pub(super) nch: usize,
    /// Big-endian samples.
    pub(super) big: bool,
}

impl Layout {
    /// The fewest bytes a strip or tile of `rows` rows can hold (an SGILOG row codes at
    /// least two bytes per 129 pixels and byte plane; compressed samples at least their
    /// decoded size over the codec's largest expansion).
    pub(super) fn min_strip_bytes(&self, rows: usize) -> usize {
        let fw = self.width;
        match self.kind {
            Kind::Rle { planes } => rows * planes * 2 * fw.div_ceil(129),
            Kind::Luv24 => rows * fw * 3,
            Kind::Luv48 => rows * fw * 6,
            Kind::L16Raw => rows * fw * 2,
            Kind::Samples { kind, codec, .. } => {
                codec.min_input(rows * fw * self.spp * kind.bytes())
            }
        }
    }
}

/// f32 of an IEEE half float.
pub(super) fn half_to_f32(h: u16) -> f32 {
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

/// Decode one strip or tile (`what`, at file offset `base`) into `out`: its first `rows`
/// rows and first `cols` pixels of each row, output rows `stride` values apart (the
/// image width times the output channels). For separate planes, `plane` is the output
/// channel this chunk fills; otherwise the first output channels take the first samples
/// of each pixel. LogLuv strips (always image-wide) go to [`sgilog::decode_strip`].
#[allow(clippy::too_many_arguments)]
pub(super) fn decode_chunk(
    l: &Layout,
    src: &[u8],
    base: u64,
    what: &str,
    rows: usize,
    cols: usize,
    stride: usize,
    out: &mut [f32],
    plane: Option<usize>,
) -> Result<()> {
    let Kind::Samples { kind, codec, pred } = l.kind else {
        return sgilog::decode_strip(l, src, base, rows, out);
    };
    let nch = l.nch;
    let sb = kind.bytes();
    let row_bytes = l.width * l.spp * sb;
    let mut data = codec::decompress(codec, src, rows * row_bytes, base, what)?;
    if pred != Pred::None && codec.has_predictor() {
        let data = data.to_mut();
        let stride_px = l.spp;
        let mut scratch = Vec::new();
        for row in data.chunks_exact_mut(row_bytes) {
            match pred {
                Pred::Horizontal => predictor::undo_horizontal(row, stride_px, sb, l.big),
                _ => predictor::undo_float(row, stride_px, sb, l.big, &mut scratch),
            }
        }
    }
    let r = Reader {
        bytes: &data,
        big: l.big,
    };
    let value = |b: &[u8]| -> f32 {
        match kind {
            SampleKind::U8 => b[0] as f32 / 255.0,
            SampleKind::U16 => r.u16(b) as f32 / 65535.0,
            SampleKind::U32 => (r.u32(b) as f64 / 4_294_967_295.0) as f32,
            SampleKind::I8 => (b[0] as i8 as f32 / 127.0).max(-1.0),
            SampleKind::I16 => (r.u16(b) as i16 as f32 / 32767.0).max(-1.0),
            SampleKind::I32 => ((r.u32(b) as i32 as f64 / 2_147_483_647.0) as f32).max(-1.0),
            SampleKind::F16 => half_to_f32(r.u16(b)),
            SampleKind::F32 => f32::from_bits(r.u32(b)),
            SampleKind::F64 => f64::from_bits(r.u64(b)) as f32,
        }
    };
    let px_bytes = l.spp * sb;
    for (y, srow) in data.chunks_exact(row_bytes).take(rows).enumerate() {
        let Some(drow) = out.get_mut(y * stride..y * stride + cols * nch) else {
            break;
        };
        match plane {
            None => {
                let take = nch.min(l.spp);
                for (d, s) in drow.chunks_exact_mut(nch).zip(srow.chunks_exact(px_bytes)) {
                    for c in 0..take {
                        d[c] = value(&s[c * sb..]);
                    }
                }
            }
            Some(c) => {
                for (d, s) in drow.chunks_exact_mut(nch).zip(srow.chunks_exact(sb)) {
                    d[c] = value(s);
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
