//! The OpenEXR reader ("OpenEXR File Layout": magic number, version field, one header
//! per part, offset tables, then scanline or tile chunks): the choice of part and
//! channels, the chunks of the full-resolution level, their decompression by the `exr`
//! crate in parallel under `catch_unwind`, and the interleaving of the chosen channels
//! into an [`Image`]. See [`super`] for what is read and the checks on hostile input.

use std::collections::HashSet;
use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};

use exr::block::chunk::Chunk;
use exr::block::reader::ChunksReader;
use exr::block::UncompressedBlock;
use exr::meta::attribute::SampleType as ExrSampleType;
use exr::meta::header::Header;
use exr::prelude::{f16, Vec2};
use rayon::prelude::*;

use super::attributes::{compression_name, count_levels, read_metadata, text};
use super::{sampled, yca};
use super::{sniff, ExrInfo, SampleType};
use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Image, MAX_PIXELS};

/// Turn an `exr` crate error into an image error.
fn wrap(e: exr::error::Error, phase: &str) -> ImageError {
    use exr::error::Error as E;
    match e {
        E::Invalid(m) if m.contains("missing bytes") => ImageError::new(
            ErrorKind::Truncated,
            format!("OpenEXR file ends inside {phase}"),
            Position::None,
        ),
        E::Invalid(m) => ImageError::new(
            ErrorKind::Malformed,
            format!("invalid OpenEXR {phase}: {m}"),
            Position::None,
        ),
        E::NotSupported(m) => ImageError::new(
            ErrorKind::Unsupported,
            format!("OpenEXR {phase} uses a feature not supported: {m}"),
            Position::None,
        ),
        E::Aborted => ImageError::new(
            ErrorKind::Malformed,
            format!("reading the OpenEXR {phase} was aborted"),
            Position::None,
        ),
        E::Io(e) => ImageError::new(
            ErrorKind::Io,
            format!("OpenEXR {phase}: {e}"),
            Position::None,
        ),
    }
}

/// Run `f`, turning a panic inside the `exr` crate into a Malformed error.
fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| {
        Err(ImageError::new(
            ErrorKind::Malformed,
            format!("OpenEXR decoder failed on malformed data in {what}"),
            Position::None,
        ))
    })
}
/// Where the offset tables start, and whether the file is multi-part: after the headers,
/// each a list of attributes (name, type name, 4-byte size, value) ended by an empty
/// name, and in a multi-part file one more empty name after the last header ("OpenEXR
/// File Layout"). `None` when the header bytes do not parse (the `exr` crate has already
/// checked them).
fn offset_tables_start(bytes: &[u8]) -> Option<(usize, bool)> {
    const MULTI_PART: u32 = 0x1000;
    let version = u32::from_le_bytes(bytes.get(4..8)?.try_into().ok()?);
    let mut pos = 8;
    let zero_after = |pos: usize| -> Option<usize> {
        Some(pos + bytes.get(pos..)?.iter().position(|&b| b == 0)? + 1)
    };
    loop {
        loop {
            if *bytes.get(pos)? == 0 {
                pos += 1;
                break;
            }
            pos = zero_after(zero_after(pos)?)?;
            let size = i32::from_le_bytes(bytes.get(pos..pos + 4)?.try_into().ok()?);
            pos = pos.checked_add(4 + usize::try_from(size).ok()?)?;
        }
        let multi_part = version & MULTI_PART != 0;
        if !multi_part || *bytes.get(pos)? == 0 {
            return Some((pos + multi_part as usize, multi_part));
        }
    }
}

/// Refuse chunks of `part` whose stated data size runs past the end of the file, before
/// the `exr` crate allocates that size for them: a chunk may state up to the largest
/// block the header allows (gigabytes for a wide image), which a small file cannot hold.
fn check_chunk_sizes(bytes: &[u8], headers: &[Header], part: usize) -> Result<()> {
    let Some((start, multi_part)) = offset_tables_start(bytes) else {
        return Ok(());
    };
    // Offsets come from the file: every sum below is checked.
    let field = |at: usize, n: usize| at.checked_add(n).and_then(|end| bytes.get(at..end));
    let before = headers[..part]
        .iter()
        .try_fold(0usize, |n, h| n.checked_add(h.chunk_count));
    let header = &headers[part];
    // Part number (multi-part files), then the scanline's y or the tile's four
    // coordinates, then the data size.
    let prefix = 4 * multi_part as usize + if header.blocks.has_tiles() { 16 } else { 4 };
    let Some(table) = before
        .and_then(|n| n.checked_mul(8))
        .and_then(|n| n.checked_add(start))
    else {
        return Ok(());
    };
    for k in 0..header.chunk_count {
        let Some(entry) = k
            .checked_mul(8)
            .and_then(|d| table.checked_add(d))
            .and_then(|at| field(at, 8))
        else {
            break;
        };
        let offset = u64::from_le_bytes(entry.try_into().expect("8 bytes"));
        let Some(size_at) = usize::try_from(offset)
            .ok()
            .and_then(|o| o.checked_add(prefix))
        else {
            continue;
        };
        let Some(size) = field(size_at, 4) else {
            // An offset past the end: the `exr` crate reports it.
            continue;
        };
        let size = i32::from_le_bytes(size.try_into().expect("4 bytes"));
        let end = (size_at + 4) as u64 + size.max(0) as u64;
        if end > bytes.len() as u64 {
            return Err(ImageError::new(
                ErrorKind::Truncated,
                format!(
                    "invalid OpenEXR pixel data: block {k} states {size} bytes, past the end of the {}-byte file",
                    bytes.len()
                ),
                Position::Byte(size_at as u64),
            ));
        }
    }
    Ok(())
}

/// Refuse a DWAA/DWAB chunk whose leading counters (eleven little-endian u64: version,
/// then the sizes of its UNKNOWN, AC, DC and RLE sections, compressed and not, and the
/// AC and DC coefficient counts; OpenEXR's `internal_dwa_compressor.h`) state more
/// decompressed data than its block can have, before the `exr` crate allocates buffers
/// of those sizes (an abort, not an error, when the allocation fails). A block of
/// `w` x `h` pixels and `n` channels has at most its raw bytes of UNKNOWN and RLE samples
/// (the RLE tokens at most twice that), and at most one AC and one DC coefficient per
/// pixel and channel of its area padded to 8 x 8.
fn check_dwa_counters(chunk: &Chunk, header: &Header) -> Result<()> {
    use exr::block::chunk::CompressedBlock;
    use exr::compression::Compression;
    if !matches!(
        header.compression,
        Compression::DWAA(_) | Compression::DWAB(_)
    ) {
        return Ok(());
    }
    let data = match &chunk.compressed_block {
        CompressedBlock::ScanLine(b) => &b.compressed_pixels_le,
        CompressedBlock::Tile(b) => &b.compressed_pixels_le,
        _ => return Ok(()),
    };
    let Some(size) = header
        .get_block_data_indices(&chunk.compressed_block)
        .and_then(|tile| header.get_absolute_block_pixel_coordinates(tile))
        .ok()
        .map(|bounds| bounds.size)
    else {
        // The `exr` crate reports blocks outside the data window.
        return Ok(());
    };
    let raw = (size.0 as u64) * (size.1 as u64) * header.channels.bytes_per_pixel as u64;
    // Stored raw, or too short for the counters: nothing is allocated from them.
    if data.len() as u64 == raw || data.len() < 88 {
        return Ok(());
    }
    let counter = |i: usize| u64::from_le_bytes(data[8 * i..8 * i + 8].try_into().expect("8"));
    let padded = (size.0 as u64).next_multiple_of(8) * (size.1 as u64).next_multiple_of(8);
    let coefficients = padded * header.channels.list.len() as u64;
    let limits = [
        (1, "UNKNOWN uncompressed size", raw),
        (6, "RLE uncompressed size", 2 * raw + 64),
        (7, "RLE raw size", raw),
        (8, "AC coefficient count", coefficients),
        (9, "DC coefficient count", coefficients),
    ];
    for (i, what, most) in limits {
        let value = counter(i);
        if value > most {
            return Err(ImageError::malformed(
                format!(
                    "invalid OpenEXR pixel data: the DWA block of {} x {} pixels at row {} gives {value} as its {what}, more than such a block can have ({most})",
                    size.0,
                    size.1,
                    chunk_row(chunk)
                ),
                Position::None,
            ));
        }
    }
    Ok(())
}

/// The first row (scanline blocks) or tile row (tiles) of a chunk, for messages.
fn chunk_row(chunk: &Chunk) -> i64 {
    use exr::block::chunk::CompressedBlock;
    match &chunk.compressed_block {
        CompressedBlock::ScanLine(b) => b.y_coordinate as i64,
        CompressedBlock::Tile(b) => b.coordinates.tile_index.1 as i64,
        _ => 0,
    }
}

/// Which channels of a part to read: (indices in the channel list, [`NO_CHANNEL`] for
/// an absent colour channel that reads as 0; layout).
struct Selection {
    indices: Vec<usize>,
    channels: Channels,
    /// Luminance/chroma: `indices` are Y, RY, BY (and A), [`NO_CHANNEL`] for an absent
    /// chroma channel, and the values are turned into RGB after reading ([`yca`]).
    luma_chroma: bool,
}

/// An index that matches no channel (an absent chroma channel reads as 0).
const NO_CHANNEL: usize = usize::MAX;

/// Pick the channel group of a part (see the module notes); Err(message) when none.
fn select_channels(header: &Header) -> std::result::Result<Selection, String> {
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| String::from_utf8_lossy(c.name.bytes()).into_owned())
        .collect();
    let split = |n: &str| -> (String, String) {
        match n.rfind('.') {
            Some(i) => (n[..i].to_string(), n[i + 1..].to_string()),
            None => (String::new(), n.to_string()),
        }
    };
    let mut prefixes: Vec<String> = vec![String::new()];
    for n in &names {
        let (p, _) = split(n);
        if !prefixes.contains(&p) {
            prefixes.push(p);
        }
    }
    for p in &prefixes {
        let find = |base: &str| {
            names
                .iter()
                .position(|n| split(n) == (p.clone(), base.into()))
        };
        let (r, g, b, a, y) = (find("R"), find("G"), find("B"), find("A"), find("Y"));
        let sel = match (r, g, b, y) {
            (Some(r), Some(g), Some(b), _) => Some(match a {
                Some(a) => Selection {
                    indices: vec![r, g, b, a],
                    channels: Channels::Rgba,
                    luma_chroma: false,
                },
                None => Selection {
                    indices: vec![r, g, b],
                    channels: Channels::Rgb,
                    luma_chroma: false,
                },
            }),
            (_, _, _, Some(y)) if find("RY").is_some() || find("BY").is_some() => {
                let (ry, by) = (find("RY"), find("BY"));
                let chroma = [ry.unwrap_or(NO_CHANNEL), by.unwrap_or(NO_CHANNEL)];
                Some(match a {
                    Some(a) => Selection {
                        indices: vec![y, chroma[0], chroma[1], a],
                        channels: Channels::Rgba,
                        luma_chroma: true,
                    },
                    None => Selection {
                        indices: vec![y, chroma[0], chroma[1]],
                        channels: Channels::Rgb,
                        luma_chroma: true,
                    },
                })
            }
            (_, _, _, Some(y)) => Some(match a {
                Some(a) => Selection {
                    indices: vec![y, y, y, a],
                    channels: Channels::Rgba,
                    luma_chroma: false,
                },
                None => Selection {
                    indices: vec![y],
                    channels: Channels::Y,
                    luma_chroma: false,
                },
            }),
            _ => None,
        };
        if let Some(s) = sel {
            return Ok(s);
        }
    }
    // Some of R, G, B only (a G-only or R-G image): read as OpenEXR's RGBA interface
    // does, the missing colour channels 0.
    for p in &prefixes {
        let find = |base: &str| {
            names
                .iter()
                .position(|n| split(n) == (p.clone(), base.into()))
        };
        let rgb = [find("R"), find("G"), find("B")];
        if rgb.iter().any(Option::is_some) {
            let mut indices: Vec<usize> = rgb.iter().map(|c| c.unwrap_or(NO_CHANNEL)).collect();
            let channels = match find("A") {
                Some(a) => {
                    indices.push(a);
                    Channels::Rgba
                }
                None => Channels::Rgb,
            };
            return Ok(Selection {
                indices,
                channels,
                luma_chroma: false,
            });
        }
    }
    Err(format!(
        "no R G B or Y channels (channels: {})",
        names.join(" ")
    ))
}

/// Read an OpenEXR file from bytes ("OpenEXR File Layout": magic number, version
/// field, one header per part, offset tables, then scanline or tile chunks).
///
/// See the module documentation for the part and channel choice, the attribute
/// mapping ("Standard Attributes") and the checks on hostile input.
pub fn decode(bytes: &[u8]) -> Result<(Image, ExrInfo)> {
    if !sniff(bytes) {
        return Err(ImageError::new(
            ErrorKind::BadMagic,
            "not an OpenEXR file (magic number 76 2f 31 01 missing)",
            Position::Byte(0),
        ));
    }
    guarded("the file", || decode_inner(bytes))
}

fn decode_inner(bytes: &[u8]) -> Result<(Image, ExrInfo)> {
    // Parts with sub-sampled channels are read by `sampled`, all others by the crate.
    let subsampled = sampled::subsampled_meta(bytes);
    let reader = match &subsampled {
        Some(meta) => {
            sampled::validate(meta, |e| wrap(e, "header"))?;
            None
        }
        None => Some(
            exr::block::read(Cursor::new(bytes), false)
                .map_err(|e| explain_header_error(e, bytes))?,
        ),
    };
    let headers: &[Header] = match (&subsampled, &reader) {
        (Some(meta), _) => &meta.headers,
        (None, Some(reader)) => reader.headers(),
        (None, None) => unreachable!("one of the two readers is there"),
    };
    let mut reasons = Vec::new();
    let mut chosen = None;
    for (i, h) in headers.iter().enumerate() {
        if h.deep {
            reasons.push(format!("part {i}: deep data is not supported"));
            continue;
        }
        match select_channels(h) {
            Ok(s) => {
                chosen = Some((i, s));
                break;
            }
            Err(m) => reasons.push(format!("part {i}: {m}")),
        }
    }
    let Some((part, sel)) = chosen else {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            format!(
                "no readable image in the OpenEXR file ({})",
                reasons.join("; ")
            ),
            Position::None,
        ));
    };
    let header = headers[part].clone();
    check_sampling(&header, &sel)?;
    let (w, h) = (header.layer_size.0, header.layer_size.1);
    check_dimensions(w as u64, h as u64, Position::None)?;
    // Blocks decompress with all their channels: bound that as an f32 RGBA image of
    // the largest accepted size is bounded.
    let bytes_per_pixel: u64 = header
        .channels
        .list
        .iter()
        .map(|c| c.sample_type.bytes_per_sample() as u64)
        .sum();
    if bytes_per_pixel.saturating_mul(w as u64 * h as u64) > MAX_PIXELS * 16 {
        return Err(ImageError::new(
            ErrorKind::BadDimensions,
            format!(
                "{} channels of {w} x {h} pixels exceed the limit of {} bytes of samples",
                header.channels.list.len(),
                MAX_PIXELS * 16
            ),
            Position::None,
        ));
    }

    // The image's metadata, from the part's attributes.
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| String::from_utf8_lossy(c.name.bytes()).into_owned())
        .collect();
    let sample_type = |i: usize| match header.channels.list[i].sample_type {
        ExrSampleType::F16 => SampleType::Half,
        ExrSampleType::F32 => SampleType::Float,
        ExrSampleType::U32 => SampleType::Uint,
    };
    let mut read_names = Vec::new();
    let mut sample_types = Vec::new();
    for &i in sel.indices.iter().filter(|&&i| i != NO_CHANNEL) {
        if !read_names.contains(&names[i]) {
            read_names.push(names[i].clone());
            sample_types.push(sample_type(i));
        }
    }
    let ignored: Vec<String> = names
        .iter()
        .filter(|n| !read_names.contains(n))
        .cloned()
        .collect();
    let metadata = read_metadata(&header)?;
    let shared = &header.shared_attributes;
    let own = &header.own_attributes;
    let info = ExrInfo {
        part,
        part_count: headers.len(),
        part_name: own.layer_name.as_ref().map(text),
        channels: read_names,
        sample_types,
        ignored_channels: ignored,
        compression: compression_name(header.compression).to_string(),
        tiled: header.blocks.has_tiles(),
        levels: count_levels(&header),
        data_window_origin: [own.layer_position.0, own.layer_position.1],
        display_window: (
            [
                shared.display_window.position.0,
                shared.display_window.position.1,
            ],
            [shared.display_window.size.0, shared.display_window.size.1],
        ),
        chromaticities: metadata.chromaticities,
        white_luminance: metadata.white_luminance,
    };

    // Read the compressed chunks of the full-resolution level of the chosen part.
    check_chunk_sizes(bytes, headers, part)?;
    let (meta, chunks, variants) = match reader {
        None => {
            let meta = subsampled.expect("the headers were read by `sampled`");
            let chunks = sampled::read_chunks(bytes, &meta, part, wrap)?;
            let variants = sampled::block_headers(&meta.headers[part])?;
            (meta, chunks, Some(variants))
        }
        Some(reader) => {
            let chunks_reader = reader
                .filter_chunks(false, |_, tile, block| {
                    block.layer == part && tile.level_index == Vec2(0, 0)
                })
                .map_err(|e| wrap(e, "offset table"))?;
            let meta = chunks_reader.meta_data().clone();
            let mut chunks: Vec<Chunk> =
                Vec::with_capacity(chunks_reader.expected_chunk_count().min(1 << 16));
            for (k, chunk) in chunks_reader.enumerate() {
                let chunk = chunk.map_err(|e| {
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
                        Position::None,
                    ));
                }
                chunks.push(chunk);
            }
            (meta, chunks, None)
        }
    };

    // Decompress and convert in parallel, a batch of blocks at a time (memory stays
    // bounded by the batch), then copy the rows into place.
    let nc = sel.channels.count();
    let mut data = crate::image::pixel_buffer(w * h * nc);
    let mut seen: HashSet<(usize, usize)> = HashSet::new();
    let mut covered = 0usize;
    let batch = rayon::current_num_threads().max(1) * 4;
    let mut chunks = chunks.into_iter();
    loop {
        let group: Vec<Chunk> = chunks.by_ref().take(batch).collect();
        if group.is_empty() {
            break;
        }
        let blocks: Vec<Result<ConvertedBlock>> = group
            .into_par_iter()
            .map(|c| {
                guarded("a pixel block", || {
                    check_dwa_counters(&c, &header)?;
                    let block = match &variants {
                        None => UncompressedBlock::decompress_chunk(c, &meta, false),
                        Some(v) => sampled::decompress(c, &meta, v),
                    }
                    .map_err(|e| explain_block_error(wrap(e, "pixel block"), header.compression))?;
                    convert_block(&block, &header, &sel, w, h)
                })
            })
            .collect();
        for b in blocks {
            let b = b?;
            if !seen.insert((b.x, b.y)) {
                return Err(ImageError::malformed(
                    format!("OpenEXR block at ({}, {}) appears twice", b.x, b.y),
                    Position::Scanline(b.y),
                ));
            }
            covered += b.w * b.h;
            for (r, src) in b.values.chunks_exact(b.w * nc).enumerate() {
                let start = ((b.y + r) * w + b.x) * nc;
                data[start..start + b.w * nc].copy_from_slice(src);
            }
        }
    }
    if covered != w * h {
        return Err(ImageError::new(
            ErrorKind::Truncated,
            format!("OpenEXR pixel blocks cover {covered} of {} pixels", w * h),
            Position::None,
        ));
    }

    if sel.luma_chroma {
        data = luma_chroma_to_rgb(&data, &header, &sel, w, h)?;
    }
    let mut img = Image::from_data(w as u32, h as u32, sel.channels, data)?;
    metadata.apply(&mut img);
    Ok((img, info))
}

/// One block's pixels as interleaved f32 in image channel order.
struct ConvertedBlock {
    x: usize,
    y: usize,
    w: usize,
    h: usize,
    values: Vec<f32>,
}

/// Interleave the selected channels of a decompressed block.
fn convert_block(
    block: &UncompressedBlock,
    header: &Header,
    sel: &Selection,
    width: usize,
    height: usize,
) -> Result<ConvertedBlock> {
    let (bx, by) = (block.index.pixel_position.0, block.index.pixel_position.1);
    let (bw, bh) = (block.index.pixel_size.0, block.index.pixel_size.1);
    if bw == 0 || bh == 0 || bx.saturating_add(bw) > width || by.saturating_add(bh) > height {
        return Err(ImageError::malformed(
            format!("OpenEXR block {bw} x {bh} at ({bx}, {by}) lies outside the {width} x {height} data window"),
            Position::None,
        ));
    }
    // Row by row, channel by channel, each channel's own samples of the row: those at
    // x % sx == 0 of the rows with y % sy == 0 (every sample without sub-sampling).
    let expected = if sampled::has_subsampling(header) {
        sampled::block_bytes(header, by, bh)
    } else {
        let bytes_per_pixel: usize = header
            .channels
            .list
            .iter()
            .map(|c| c.sample_type.bytes_per_sample())
            .sum();
        bytes_per_pixel * bw * bh
    };
    if block.data.len() != expected {
        return Err(ImageError::malformed(
            format!(
                "OpenEXR block at ({bx}, {by}) decompressed to {} bytes instead of {}",
                block.data.len(),
                expected
            ),
            Position::Scanline(by),
        ));
    }
    let nc = sel.channels.count();
    let mut values = vec![0f32; bw * bh * nc];
    let mut at = 0usize;
    for row in 0..bh {
        for (channel, desc) in header.channels.list.iter().enumerate() {
            let (sx, sy) = (desc.sampling.0.max(1), desc.sampling.1.max(1));
            if (by + row) % sy != 0 {
                continue;
            }
            let n = bw / sx;
            let len = n * desc.sample_type.bytes_per_sample();
            let line = &block.data[at..at + len];
            at += len;
            let slots: Vec<usize> = (0..nc).filter(|&k| sel.indices[k] == channel).collect();
            if slots.is_empty() {
                continue;
            }
            let out = &mut values[row * bw * nc..(row + 1) * bw * nc];
            let put = |out: &mut [f32], i: usize, v: f32| {
                for &k in &slots {
                    out[i * sx * nc + k] = v;
                }
            };
            match desc.sample_type {
                ExrSampleType::F16 => {
                    for (i, b) in line.chunks_exact(2).enumerate() {
                        put(out, i, f16::from_ne_bytes([b[0], b[1]]).to_f32());
                    }
                }
                ExrSampleType::F32 => {
                    for (i, b) in line.chunks_exact(4).enumerate() {
                        put(out, i, f32::from_ne_bytes([b[0], b[1], b[2], b[3]]));
                    }
                }
                ExrSampleType::U32 => {
                    for (i, b) in line.chunks_exact(4).enumerate() {
                        put(out, i, u32::from_ne_bytes([b[0], b[1], b[2], b[3]]) as f32);
                    }
                }
            }
        }
    }
    Ok(ConvertedBlock {
        x: bx,
        y: by,
        w: bw,
        h: bh,
        values,
    })
}

/// What a user can do with a file whose compression cannot be decoded here.
const RECOMPRESS: &str = "re-save it with ZIP or PIZ compression, e.g. \
    `oiiotool in.exr --compression zip -o out.exr` (OpenImageIO), and read that";

/// The value of the first header's `compression` attribute, found by walking its
/// attribute list (name, type name, size, value), when the `exr` crate could not read
/// the header.
fn compression_code(bytes: &[u8]) -> Option<u8> {
    let mut at = 8usize;
    let text = |at: &mut usize| -> Option<&[u8]> {
        let len = bytes.get(*at..)?.iter().take(256).position(|&b| b == 0)?;
        let t = &bytes[*at..*at + len];
        *at += len + 1;
        Some(t)
    };
    loop {
        let name = text(&mut at)?;
        if name.is_empty() {
            return None;
        }
        let kind = text(&mut at)?;
        let size = i32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?);
        at += 4;
        let size = usize::try_from(size).ok()?;
        if name == b"compression" && kind == b"compression" && size == 1 {
            return bytes.get(at).copied();
        }
        at = at.checked_add(size)?;
    }
}

/// The header error, naming the compression and what to do where the `exr` crate does
/// not know the file's compression method (OpenEXR 3.4's HTJ2K is known to it, the
/// later LJ2K and ZSTD are not).
fn explain_header_error(e: exr::error::Error, bytes: &[u8]) -> ImageError {
    let mut err = wrap(e, "header");
    if err.kind == ErrorKind::Unsupported && err.message.contains("unknown compression method") {
        let code = compression_code(bytes);
        let name = match code {
            Some(12) => "lj2k".to_string(),
            Some(13) => "zstd".to_string(),
            Some(c) => format!("number {c}"),
            None => "of the file".to_string(),
        };
        err.message = format!(
            "OpenEXR compression {name} is not supported by this reader (it decodes none, rle, \
             zips, zip, piz, pxr24, b44, b44a, dwaa and dwab); {RECOMPRESS}"
        );
    }
    err
}

/// A block error, naming the part's compression and what to do where the block could
/// not be decoded for want of support (HTJ2K, or a special case of another method).
fn explain_block_error(
    mut err: ImageError,
    compression: exr::compression::Compression,
) -> ImageError {
    if err.kind == ErrorKind::Unsupported {
        use exr::compression::Compression as C;
        let what = match compression {
            C::HTJ2K32 | C::HTJ2K256 => " (High-Throughput JPEG 2000)",
            _ => "",
        };
        err.message = format!(
            "OpenEXR compression {}{what} cannot be decoded by this reader ({}); {RECOMPRESS}",
            compression_name(compression),
            err.message
        );
    }
    err
}

/// Refuse selected channels whose sampling cannot be read: every channel at full
/// resolution, except the chroma of a luminance/chroma image, which must be sampled
/// 2 x 2 (the only layout OpenEXR's RGBA interface reads).
fn check_sampling(header: &Header, sel: &Selection) -> Result<()> {
    for (k, &i) in sel.indices.iter().enumerate() {
        let Some(c) = header.channels.list.get(i) else {
            continue;
        };
        let chroma = sel.luma_chroma && (k == 1 || k == 2);
        let want = if chroma { Vec2(2, 2) } else { Vec2(1, 1) };
        if c.sampling != want {
            let name = String::from_utf8_lossy(c.name.bytes());
            let (sx, sy) = (c.sampling.0, c.sampling.1);
            let message = if chroma {
                format!(
                    "OpenEXR luminance/chroma channel '{name}' is sampled {sx} x {sy}; only chroma sampled 2 x 2 (as OpenEXR's RGBA interface writes and reads it) is supported"
                )
            } else {
                format!(
                    "sub-sampled OpenEXR channel '{name}' ({sx} x {sy}) is not supported (only the RY and BY chroma of a luminance/chroma image may be sub-sampled)"
                )
            };
            return Err(ImageError::new(
                ErrorKind::Unsupported,
                message,
                Position::None,
            ));
        }
    }
    Ok(())
}

/// RGB(A) of the Y, RY, BY (A) values read for a luminance/chroma image (chroma at even
/// x and y), as OpenEXR's RGBA interface computes it ([`yca`]), with the luminance
/// weights of the part's chromaticities (Rec. 709 when absent).
fn luma_chroma_to_rgb(
    data: &[f32],
    header: &Header,
    sel: &Selection,
    w: usize,
    h: usize,
) -> Result<Vec<f32>> {
    let nc = sel.channels.count();
    // The library reads every channel into half buffers.
    let half = |v: f32| f16::from_f32(v).to_f32();
    let y: Vec<f32> = data.chunks_exact(nc).map(|p| half(p[0])).collect();
    let alpha: Option<Vec<f32>> =
        (nc == 4).then(|| data.chunks_exact(4).map(|p| half(p[3])).collect());
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let chroma = |k: usize| -> Option<Vec<f32>> {
        (sel.indices[k] != NO_CHANNEL).then(|| {
            let mut plane = Vec::with_capacity(cw * ch);
            for cy in 0..ch {
                for cx in 0..cw {
                    plane.push(half(data[((2 * cy) * w + 2 * cx) * nc + k]));
                }
            }
            plane
        })
    };
    let (ry, by) = (chroma(1), chroma(2));
    let c = header.shared_attributes.chromaticities;
    let primaries = match c {
        Some(c) => [c.red, c.green, c.blue, c.white].map(|v| [v.0, v.1]),
        None => [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06], [0.3127, 0.3290]],
    };
    let yw = yca::luminance_weights(primaries).ok_or_else(|| {
        ImageError::malformed(
            format!("OpenEXR chromaticities {primaries:?} give no luminance weights"),
            Position::None,
        )
    })?;
    let planes = yca::Planes {
        width: w,
        height: h,
        y: &y,
        ry: ry.as_deref(),
        by: by.as_deref(),
        a: alpha.as_deref(),
    };
    Ok(yca::to_rgb(&planes, yw))
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::openexr::write::tests::test_image;
    use crate::openexr::{encode, Compression, PixelType, WriteOptions};
    use exr::prelude::{
        AnyChannel, AnyChannels, Blocks, Encoding, FlatSamples, Image as ExrImage, ImageAttributes,
        IntegerBounds, Layer, LayerAttributes, Levels, LineOrder, SmallVec, Text, WritableImage,
    };

    /// A layer for [`raw_exr`]: name and (channel name, samples).
    pub(in crate::openexr) type RawLayer = (Option<&'static str>, Vec<(&'static str, FlatSamples)>);

    /// Write a file with the exr crate directly: one layer per entry.
    pub(in crate::openexr) fn raw_exr(
        size: (usize, usize),
        blocks: Blocks,
        compression: exr::compression::Compression,
        layers: Vec<RawLayer>,
    ) -> Vec<u8> {
        let layers: Vec<_> = layers
            .into_iter()
            .map(|(name, chans)| {
                let attrs = LayerAttributes {
                    layer_name: name.map(Text::from),
                    ..Default::default()
                };
                let chans = chans
                    .into_iter()
                    .map(|(n, s)| AnyChannel::new(n, s))
                    .collect::<Vec<_>>();
                Layer::new(
                    size,
                    attrs,
                    Encoding {
                        compression,
                        blocks,
                        line_order: LineOrder::Increasing,
                    },
                    AnyChannels::sort(SmallVec::from_vec(chans)),
                )
            })
            .collect();
        let image = ExrImage::from_layers(
            ImageAttributes::new(IntegerBounds::from_dimensions(size)),
            layers,
        );
        let mut out = Cursor::new(Vec::new());
        image.write().to_buffered(&mut out).unwrap();
        out.into_inner()
    }

    pub(in crate::openexr) fn ramp(n: usize, k: f32) -> Vec<f32> {
        (0..n).map(|i| i as f32 * k).collect()
    }

    #[test]
    fn magic_is_sniffed() {
        let bytes = encode(&test_image(2, 2, Channels::Rgb), &WriteOptions::default()).unwrap();
        assert!(sniff(&bytes));
        assert!(!sniff(b"#?RADIANCE\n"));
        assert_eq!(
            decode(b"PF\n1 1\n-1\n").unwrap_err().kind,
            ErrorKind::BadMagic
        );
    }

    #[test]
    fn tiled_uint_half_and_mixed_files_are_read() {
        let (w, h) = (45, 29);
        let n = w * h;
        let bytes = raw_exr(
            (w, h),
            Blocks::Tiles(Vec2(16, 8)),
            exr::compression::Compression::PIZ,
            vec![(
                None,
                vec![
                    (
                        "R",
                        FlatSamples::F16(ramp(n, 0.5).into_iter().map(f16::from_f32).collect()),
                    ),
                    ("G", FlatSamples::F32(ramp(n, 0.25))),
                    ("B", FlatSamples::U32((0..n as u32).collect())),
                    ("Z", FlatSamples::F32(vec![7.0; n])),
                ],
            )],
        );
        let (img, info) = decode(&bytes).unwrap();
        assert!(info.tiled);
        assert_eq!(img.channels(), Channels::Rgb);
        assert_eq!(info.channels, ["R", "G", "B"]);
        assert_eq!(
            info.sample_types,
            [SampleType::Half, SampleType::Float, SampleType::Uint]
        );
        assert_eq!(info.ignored_channels, ["Z"]);
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as f32;
                let want = [f16::from_f32(i * 0.5).to_f32(), i * 0.25, i];
                assert_eq!(img.rgb(x as u32, y as u32), want);
            }
        }
    }

    #[test]
    fn mip_mapped_files_give_the_full_resolution() {
        let size = Vec2(20, 12);
        let rounding = exr::math::RoundingMode::Down;
        let levels: Vec<_> = exr::meta::mip_map_levels(rounding, size).collect();
        let chan = |name: &'static str, k: f32| {
            AnyChannel::new(
                name,
                Levels::Mip {
                    rounding_mode: rounding,
                    level_data: levels
                        .iter()
                        .enumerate()
                        .map(|(l, (_, s))| FlatSamples::F32(vec![k + l as f32; s.area()]))
                        .collect(),
                },
            )
        };
        let layer = Layer::new(
            size,
            LayerAttributes::default(),
            Encoding {
                compression: exr::compression::Compression::ZIP1,
                blocks: Blocks::Tiles(Vec2(8, 8)),
                line_order: LineOrder::Increasing,
            },
            AnyChannels::sort(SmallVec::from_vec(vec![
                chan("R", 1.0),
                chan("G", 2.0),
                chan("B", 3.0),
            ])),
        );
        let mut out = Cursor::new(Vec::new());
        ExrImage::from_layer(layer)
            .write()
            .to_buffered(&mut out)
            .unwrap();
        let (img, info) = decode(out.get_ref()).unwrap();
        assert_eq!((img.width(), img.height()), (20, 12));
        assert_eq!(info.levels, levels.len());
        assert!(img.data().chunks(3).all(|p| p == [1.0, 2.0, 3.0]));
    }

    #[test]
    fn channel_groups_and_parts_are_chosen_as_documented() {
        let n = 6;
        // Part 0 has only depth; part 1 a prefixed RGBA layer and a grey one.
        let bytes = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::RLE,
            vec![
                (Some("depth"), vec![("Z", FlatSamples::F32(vec![1.0; n]))]),
                (
                    Some("beauty"),
                    vec![
                        ("diffuse.R", FlatSamples::F32(vec![1.0; n])),
                        ("diffuse.G", FlatSamples::F32(vec![2.0; n])),
                        ("diffuse.B", FlatSamples::F32(vec![3.0; n])),
                        ("diffuse.A", FlatSamples::F32(vec![0.5; n])),
                        ("mask.Y", FlatSamples::F32(vec![9.0; n])),
                    ],
                ),
            ],
        );
        let (img, info) = decode(&bytes).unwrap();
        assert_eq!((info.part, info.part_count), (1, 2));
        assert_eq!(info.part_name.as_deref(), Some("beauty"));
        assert_eq!(img.channels(), Channels::Rgba);
        assert_eq!(&img.data()[..4], &[1.0, 2.0, 3.0, 0.5]);
        assert_eq!(info.ignored_channels, ["mask.Y"]);

        // Grey with alpha becomes grey RGBA.
        let ya = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::Uncompressed,
            vec![(
                None,
                vec![
                    ("Y", FlatSamples::F32(vec![4.0; n])),
                    ("A", FlatSamples::F32(vec![0.25; n])),
                ],
            )],
        );
        let (img, _) = decode(&ya).unwrap();
        assert_eq!(img.channels(), Channels::Rgba);
        assert_eq!(&img.data()[..4], &[4.0, 4.0, 4.0, 0.25]);

        // Luminance/chroma and channel sets without colour are refused clearly.
        let yc = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::Uncompressed,
            vec![(
                None,
                vec![
                    ("Y", FlatSamples::F32(vec![4.0; n])),
                    ("RY", FlatSamples::F32(vec![0.0; n])),
                    ("BY", FlatSamples::F32(vec![0.0; n])),
                ],
            )],
        );
        let e = decode(&yc).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(e.message.contains("luminance/chroma"), "{e}");
        let z = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::Uncompressed,
            vec![(None, vec![("Z", FlatSamples::F32(vec![4.0; n]))])],
        );
        let e = decode(&z).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(e.message.contains("channels: Z"), "{e}");
    }

    /// Overwrite the data window (box2i) of the first header and its chunk count
    /// (ZIP: 16 scanlines a chunk) so that the header stays self-consistent.
    fn set_data_window(bytes: &mut [u8], max: (i32, i32)) {
        let key = b"dataWindow\0box2i\0";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
        bytes[at + 8..at + 12].copy_from_slice(&max.0.to_le_bytes());
        bytes[at + 12..at + 16].copy_from_slice(&max.1.to_le_bytes());
        let key = b"chunkCount\0int\0";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
        let chunks = (max.1 + 1 + 15) / 16;
        bytes[at..at + 4].copy_from_slice(&chunks.to_le_bytes());
    }

    #[test]
    fn hostile_inputs_are_errors() {
        let good = encode(&test_image(20, 9, Channels::Rgb), &WriteOptions::default()).unwrap();
        for cut in [3, 4, 10, 100, good.len() / 2, good.len() - 1] {
            let e = decode(&good[..cut]).unwrap_err();
            assert!(
                matches!(
                    e.kind,
                    ErrorKind::Truncated | ErrorKind::Malformed | ErrorKind::BadMagic
                ),
                "cut {cut}: {e:?}"
            );
        }
        let e = decode(&good[..good.len() - 1]).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated, "{e}");
        // Absurd dimensions are refused before any pixel memory is allocated.
        for max in [(1 << 20, 1 << 20), ((1 << 21) - 1, 0), (40_000, 40_000)] {
            let mut huge = good.clone();
            set_data_window(&mut huge, max);
            let e = decode(&huge).unwrap_err();
            assert_eq!(e.kind, ErrorKind::BadDimensions, "{max:?}: {e}");
        }
        // Within the pixel limit, but with too many bytes of channels per pixel.
        let n = 20 * 9;
        let mut wide = raw_exr(
            (20, 9),
            Blocks::ScanLines,
            exr::compression::Compression::ZIP16,
            vec![(
                None,
                ["R", "G", "B", "U", "V"]
                    .iter()
                    .map(|&c| (c, FlatSamples::F32(vec![0.5; n])))
                    .collect(),
            )],
        );
        set_data_window(&mut wide, (32767, 32767));
        let e = decode(&wide).unwrap_err();
        assert_eq!(e.kind, ErrorKind::BadDimensions);
        assert!(e.message.contains("5 channels"), "{e}");
        // A consistent header whose offset table is missing: truncated, not allocated.
        let mut tall = good.clone();
        set_data_window(&mut tall, (19, 100_000));
        assert_eq!(decode(&tall).unwrap_err().kind, ErrorKind::Truncated);
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error_not_a_panic() {
        let opts = WriteOptions {
            pixel_type: PixelType::Half,
            compression: Compression::Piz,
            ..Default::default()
        };
        let good = encode(&test_image(11, 40, Channels::Rgba), &opts).unwrap();
        for cut in 0..good.len() {
            assert!(decode(&good[..cut]).is_err(), "cut {cut}");
        }
    }

    /// Fixed seed: the same mutations on every run.
    const SEED: u64 = 0x0e71_2026;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 300,
            failure_persistence: None,
            rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
            rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
            ..Default::default()
        })]
        #[test]
        fn mutated_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..20, comp in 0usize..5) {
            let compression = [Compression::None, Compression::Rle, Compression::Zips,
                Compression::Zip, Compression::Piz][comp];
            let opts = WriteOptions {
                pixel_type: if seed % 2 == 0 { PixelType::Half } else { PixelType::Float },
                compression,
                ..Default::default()
            };
            let good = encode(&test_image(13, 35, Channels::Rgb), &opts).unwrap();
            crate::test_support::for_each_mutant(&good, seed, flips, |b| {
                let _ = decode(b);
            });
        }
    }
}
