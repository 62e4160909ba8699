//! Parts with sub-sampled channels ("OpenEXR File Layout", channel `xSampling` and
//! `ySampling`: a channel sampled (sx, sy) has samples only at x % sx == 0 and
//! y % sy == 0, and a scanline block holds, row by row and channel by channel, only the
//! samples of that row).
//!
//! Why this module does part of the `exr` crate's work: the crate (1.74) refuses any
//! sub-sampled channel while validating the header ("channel subsampling not supported
//! yet"), and its block decompression sizes the result as block area × bytes per pixel
//! of full-resolution channels. Its codecs themselves lay sub-sampled rows out by each
//! channel's sampling (PIZ, PXR24, DWA, ZIP, RLE, uncompressed), except B44, which
//! counts a sub-sampled channel's samples wrongly. So the headers are read here without
//! the crate's validation, a copy with every sampling set to 1 is validated by the crate
//! instead, the sampling itself is checked here, the offset table and the chunks are
//! read with the crate's own readers, and each block is decompressed by the crate with
//! `bytes_per_pixel` set to what that block really holds per pixel. B44 and B44A parts
//! with sub-sampled channels are refused.

use std::collections::HashMap;
use std::io::Cursor;

use exr::block::chunk::{Chunk, CompressedBlock};
use exr::block::{BlockIndex, UncompressedBlock};
use exr::io::PeekRead;
use exr::meta::header::Header;
use exr::meta::{MetaData, Requirements};
use exr::prelude::Vec2;

use crate::error::{ErrorKind, ImageError, Position, Result};

/// Whether any channel of the part is sub-sampled.
pub(super) fn has_subsampling(header: &Header) -> bool {
    header
        .channels
        .list
        .iter()
        .any(|c| c.sampling != Vec2(1, 1))
}

/// The file's headers, read without the `exr` crate's validation, when one of them has
/// sub-sampled channels; None otherwise, and when they cannot be read (the crate's
/// ordinary reader then reports why).
pub(super) fn subsampled_meta(bytes: &[u8]) -> Option<MetaData> {
    let mut read = PeekRead::new(Cursor::new(bytes));
    exr::meta::magic_number::validate_exr(&mut read).ok()?;
    let requirements = Requirements::read(&mut read).ok()?;
    requirements.validate().ok()?;
    let headers = Header::read_all(&mut read, &requirements, false).ok()?;
    headers.iter().any(has_subsampling).then_some(MetaData {
        requirements,
        headers,
    })
}

/// Validate headers with sub-sampled channels: everything but the sampling by the `exr`
/// crate, the sampling here (scanline, flat parts only; the data window's origin and
/// size divisible by it; B44 refused).
pub(super) fn validate(
    meta: &MetaData,
    wrap: impl Fn(exr::error::Error) -> ImageError,
) -> Result<()> {
    let mut flat = meta.headers.clone();
    for h in flat.iter_mut() {
        for c in h.channels.list.iter_mut() {
            c.sampling = Vec2(1, 1);
        }
    }
    MetaData::validate(&flat, false).map_err(wrap)?;
    for (part, h) in meta.headers.iter().enumerate() {
        for c in h.channels.list.iter() {
            let (sx, sy) = (c.sampling.0, c.sampling.1);
            if (sx, sy) == (1, 1) {
                continue;
            }
            let name = String::from_utf8_lossy(c.name.bytes()).into_owned();
            let bad = |what: &str| {
                Err(ImageError::malformed(
                    format!("OpenEXR part {part}, channel '{name}' sampled {sx} x {sy}: {what}"),
                    Position::None,
                ))
            };
            if sx == 0 || sy == 0 {
                return bad("a sampling rate of 0");
            }
            if h.deep || h.blocks.has_tiles() {
                return bad("sub-sampling is only allowed in flat scanline parts");
            }
            let (pos, size) = (h.own_attributes.layer_position, h.layer_size);
            if pos.0.rem_euclid(sx as i32) != 0
                || pos.1.rem_euclid(sy as i32) != 0
                || size.0 % sx != 0
                || size.1 % sy != 0
            {
                return bad("the data window's origin and size are not multiples of it");
            }
            use exr::compression::Compression as C;
            if matches!(h.compression, C::B44 | C::B44A) {
                return Err(ImageError::new(
                    ErrorKind::Unsupported,
                    format!(
                        "OpenEXR part {part} is B44-compressed with the sub-sampled channel '{name}', \
                         which this reader cannot decode; re-save it with ZIP or PIZ compression, \
                         e.g. `oiiotool in.exr --compression zip -o out.exr`"
                    ),
                    Position::None,
                ));
            }
        }
    }
    Ok(())
}

/// Bytes of the decompressed block of rows `y0 .. y0 + rows` (relative to the data
/// window), all channels, only their own samples.
pub(super) fn block_bytes(header: &Header, y0: usize, rows: usize) -> usize {
    let width = header.layer_size.0;
    header
        .channels
        .list
        .iter()
        .map(|c| {
            let (sx, sy) = (c.sampling.0.max(1), c.sampling.1.max(1));
            let lines = (y0..y0 + rows).filter(|y| y % sy == 0).count();
            lines * (width / sx) * c.sample_type.bytes_per_sample()
        })
        .sum()
}

/// Per block of `part`, the header to decompress it with: the part's header with
/// `bytes_per_pixel` set to the block's bytes over its pixels (keyed by that number).
/// A block whose bytes are not a whole number a pixel cannot be decompressed this way.
pub(super) fn block_headers(header: &Header) -> Result<HashMap<usize, Header>> {
    let lines = header.compression.scan_lines_per_block();
    let (w, h) = (header.layer_size.0, header.layer_size.1);
    let mut variants = HashMap::new();
    for y0 in (0..h).step_by(lines.max(1)) {
        let rows = lines.min(h - y0);
        let area = w * rows;
        let bytes = block_bytes(header, y0, rows);
        if area == 0 || !bytes.is_multiple_of(area) {
            return Err(ImageError::new(
                ErrorKind::Unsupported,
                format!(
                    "OpenEXR sub-sampled channel layout not supported: the block at row {y0} holds {bytes} bytes for {area} pixels"
                ),
                Position::Scanline(y0),
            ));
        }
        variants.entry(bytes / area).or_insert_with(|| {
            let mut v = header.clone();
            v.channels.bytes_per_pixel = bytes / area;
            v
        });
    }
    Ok(variants)
}

/// The chunks of `part` (offset table, then each chunk where it points), with the
/// metadata to decompress them.
pub(super) fn read_chunks(
    bytes: &[u8],
    meta: &MetaData,
    part: usize,
    wrap: impl Fn(exr::error::Error, &str) -> ImageError,
) -> Result<Vec<Chunk>> {
    let mut read = PeekRead::new(Cursor::new(bytes));
    exr::meta::magic_number::validate_exr(&mut read).map_err(|e| wrap(e, "header"))?;
    Requirements::read(&mut read).map_err(|e| wrap(e, "header"))?;
    Header::read_all(&mut read, &meta.requirements, false).map_err(|e| wrap(e, "header"))?;
    let tables = MetaData::read_offset_tables(&mut read, &meta.headers)
        .map_err(|e| wrap(e, "offset table"))?;
    let offsets = &tables[part];
    let mut chunks = Vec::with_capacity(offsets.len().min(1 << 16));
    for (k, &offset) in offsets.iter().enumerate() {
        let Some(rest) = usize::try_from(offset).ok().and_then(|o| bytes.get(o..)) else {
            return Err(ImageError::new(
                ErrorKind::Truncated,
                format!("OpenEXR block {k} at offset {offset} lies past the end of the file"),
                Position::Byte(offset),
            ));
        };
        let chunk = Chunk::read(&mut Cursor::new(rest), meta).map_err(|e| {
            let mut err = wrap(e, "pixel data");
            err.message = format!("{} (block {k})", err.message);
            err
        })?;
        if chunk.layer_index != part {
            return Err(ImageError::malformed(
                format!(
                    "OpenEXR block {k} belongs to part {} instead of {part}",
                    chunk.layer_index
                ),
                Position::Byte(offset),
            ));
        }
        chunks.push(chunk);
    }
    Ok(chunks)
}

/// Decompress one chunk of a part with sub-sampled channels, with the header variant of
/// its size (see [`block_headers`]).
pub(super) fn decompress(
    chunk: Chunk,
    meta: &MetaData,
    variants: &HashMap<usize, Header>,
) -> exr::error::Result<UncompressedBlock> {
    use exr::error::Error;
    let header = meta
        .headers
        .get(chunk.layer_index)
        .ok_or_else(|| Error::Invalid("chunk layer index".into()))?;
    let tile = header.get_block_data_indices(&chunk.compressed_block)?;
    let rect = header.get_absolute_block_pixel_coordinates(tile)?;
    rect.validate(Some(header.layer_size))?;
    let CompressedBlock::ScanLine(block) = chunk.compressed_block else {
        return Err(Error::Invalid(
            "a sub-sampled part holds a block that is not a scanline block".into(),
        ));
    };
    let (y0, rows) = (rect.position.1.max(0) as usize, rect.size.1);
    let area = rect.size.area().max(1);
    let variant = variants
        .get(&(block_bytes(header, y0, rows) / area))
        .ok_or_else(|| Error::Invalid("scanline block size".into()))?;
    let data = header.compression.decompress_image_section_from_le(
        variant,
        block.compressed_pixels_le,
        rect,
        false,
    )?;
    Ok(UncompressedBlock {
        data,
        index: BlockIndex {
            layer: chunk.layer_index,
            pixel_position: rect.position.to_usize("data indices start")?,
            level: tile.level_index,
            pixel_size: rect.size,
        },
    })
}
