//! The TIFF reader: the first image directory (TIFF 6.0 Section 2) interpreted as
//! Sections 3-8 (baseline image data), 19-21 (SampleFormat, ExtraSamples, Predictor),
//! the colorimetry tags of Section 20 (WhitePoint, PrimaryChromaticities) and libtiff's
//! LogLuv registration (photometric 32844/32845, StoNits 37439; seed App. E), into an
//! [`Image`] turned top-left whatever its Orientation (Section 8).

use rayon::prelude::*;

use super::codec::Codec;
use super::ifd::*;
use super::sgilog;
use super::strips::{decode_chunk, Kind, Layout, Pred, SampleKind};
use super::{sniff, ByteOrder, Compression, Predictor, TiffEncoding, TiffInfo};
use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image};

/// Read the first image of a TIFF file: LogLuv (32, 24, 48-bit) and LogL16 as float XYZ or
/// Y (App. E, libtiff SGILOGDATAFMT_FLOAT, bit for bit), float and integer RGB, RGBA and
/// grey as they are, in strips (TIFF 6.0 Section 3) or tiles (Section 15), chunky or in
/// separate planes (Section 8), uncompressed, PackBits (Section 9), LZW (Section 13) or
/// Deflate (Adobe TIFF Technical Notes), with horizontal differencing (Section 14) or the
/// floating-point predictor (Adobe TIFF Technical Note 3). Every malformed, truncated or
/// unsupported file is a typed error with the byte offset; sizes are checked against the
/// limits, the file length and the codec's largest expansion before any pixel buffer is
/// allocated.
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
    let (predictor, pred_at) = opt_uint(TAG_PREDICTOR, PREDICTOR_NONE)?;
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
        COMPRESSION_LZW => Compression::Lzw,
        COMPRESSION_ADOBE_DEFLATE | COMPRESSION_DEFLATE => Compression::Deflate,
        COMPRESSION_SGILOG => Compression::SgiLog,
        COMPRESSION_SGILOG24 => Compression::SgiLog24,
        c => {
            let name = match c {
                2 => "CCITT RLE",
                3 | 4 => "CCITT fax",
                6 | 7 => "JPEG",
                34712 => "JPEG 2000",
                34887 => "LERC",
                34925 => "LZMA",
                50000 => "ZSTD",
                50001 | 34927 => "WebP",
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
            (SAMPLE_FORMAT_UINT | SAMPLE_FORMAT_VOID, 32) => Some(SampleKind::U32),
            (SAMPLE_FORMAT_INT, 8) => Some(SampleKind::I8),
            (SAMPLE_FORMAT_INT, 16) => Some(SampleKind::I16),
            (SAMPLE_FORMAT_INT, 32) => Some(SampleKind::I32),
            _ => None,
        }
    };

    let mut sgilog_data_format = None;
    let (kind, encoding, channels, colour_planes) = match photometric {
        PHOTOMETRIC_LOGLUV | PHOTOMETRIC_LOGL => {
            let logl = photometric == PHOTOMETRIC_LOGL;
            sgilog_data_format = sgilog::guess_data_format(photometric, bps, sample_format, spp);
            if planar_separate {
                return unsupported(
                    "LogLuv data in separate planes (libtiff refuses it too)".into(),
                    planar_at,
                );
            }
            let ch = if logl { Channels::Y } else { Channels::Rgb };
            let Some((kind, encoding)) = sgilog::strip_kind(compression_kind, logl, bps, spp)
            else {
                return unsupported(
                    format!(
                        "{} data with compression {compression}, {spp} samples of {bps} bits",
                        if logl { "LogL" } else { "LogLuv" }
                    ),
                    comp_at,
                );
            };
            (kind, encoding, ch, 1)
        }
        PHOTOMETRIC_MIN_IS_BLACK | PHOTOMETRIC_RGB => {
            let rgb = photometric == PHOTOMETRIC_RGB;
            if rgb && spp < 3 {
                return Err(ImageError::malformed(
                    format!("RGB image with {spp} samples per pixel"),
                    Position::Byte(spp_at),
                ));
            }
            let codec = match compression_kind {
                Compression::None => Codec::None,
                Compression::PackBits => Codec::PackBits,
                Compression::Lzw => Codec::Lzw,
                Compression::Deflate => Codec::Deflate,
                Compression::SgiLog | Compression::SgiLog24 => {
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
                SampleKind::U32 => TiffEncoding::Uint32,
                SampleKind::I8 => TiffEncoding::Int8,
                SampleKind::I16 => TiffEncoding::Int16,
                SampleKind::I32 => TiffEncoding::Int32,
                SampleKind::F16 => TiffEncoding::Float16,
                SampleKind::F32 => TiffEncoding::Float32,
                SampleKind::F64 => TiffEncoding::Float64,
            };
            // libtiff applies a Predictor only with the codecs that define one and
            // ignores the tag otherwise; so does this reader.
            let pred = match (codec.has_predictor(), predictor) {
                (false, _) | (true, PREDICTOR_NONE) => Pred::None,
                (true, PREDICTOR_HORIZONTAL) => Pred::Horizontal,
                (true, PREDICTOR_FLOATING_POINT) if sk.is_float() => Pred::Float,
                (true, PREDICTOR_FLOATING_POINT) => {
                    return unsupported(
                        format!("the floating-point predictor (3) with {bps}-bit integer samples"),
                        pred_at,
                    )
                }
                (true, p) => {
                    return unsupported(format!("predictor {p} is not supported"), pred_at)
                }
            };
            let alpha = rgb && spp >= 4 && matches!(extra_samples.first(), Some(1 | 2));
            let (ch, planes) = if !rgb {
                (Channels::Y, 1)
            } else if alpha {
                (Channels::Rgba, 4)
            } else {
                (Channels::Rgb, 3)
            };
            let kind = Kind::Samples {
                kind: sk,
                codec,
                pred,
            };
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

    // Strips (Section 3) or tiles (Section 15): chunks `cw` pixels wide and `cl` rows
    // high, `across` x `down` of them per plane. A strip is a tile as wide as the image.
    let tiled = dir.get(TAG_TILE_WIDTH).is_some() || dir.get(TAG_TILE_LENGTH).is_some();
    let (cw, cl, e_off, e_cnt, unit) = if tiled {
        if !matches!(kind, Kind::Samples { .. }) {
            let e = dir.get(TAG_TILE_WIDTH).or(dir.get(TAG_TILE_LENGTH));
            return unsupported(
                "tiled LogLuv images are not supported (only strips)".into(),
                e.map_or(at, |e| e.at),
            );
        }
        let e_tw = dir.require(TAG_TILE_WIDTH, "TileWidth", at)?;
        let e_tl = dir.require(TAG_TILE_LENGTH, "TileLength", at)?;
        let (tw, tl) = (e_tw.uint(&r)?, e_tl.uint(&r)?);
        // Padding may not make a tile more than 4 times the image (or 2^20 pixels).
        let most = (4 * fw as u64 * fh as u64).max(1 << 20);
        if tw == 0 || tl == 0 || tw.saturating_mul(tl) > most {
            return Err(ImageError::malformed(
                format!("tiles of {tw} x {tl} pixels for a {fw} x {fh} image"),
                Position::Byte(if tw == 0 { e_tw.at } else { e_tl.at }),
            ));
        }
        (
            tw as usize,
            tl as usize,
            dir.require(TAG_TILE_OFFSETS, "TileOffsets", at)?,
            dir.require(TAG_TILE_BYTE_COUNTS, "TileByteCounts", at)?,
            "tile",
        )
    } else {
        (
            fw,
            rps,
            dir.require(TAG_STRIP_OFFSETS, "StripOffsets", at)?,
            dir.require(TAG_STRIP_BYTE_COUNTS, "StripByteCounts", at)?,
            "strip",
        )
    };
    let (across, down) = (fw.div_ceil(cw), fh.div_ceil(cl));
    let per_plane = across * down;
    let n_planes = if planar_separate { colour_planes } else { 1 };
    let n_chunks_file = per_plane * if planar_separate { spp } else { 1 };
    let offsets = e_off.uints(&r)?;
    let counts = e_cnt.uints(&r)?;
    let names = if tiled {
        ["TileOffsets", "TileByteCounts"]
    } else {
        ["StripOffsets", "StripByteCounts"]
    };
    for (e, v, name) in [(e_off, &offsets, names[0]), (e_cnt, &counts, names[1])] {
        if v.len() < n_chunks_file {
            let geometry = if tiled {
                format!("{across} x {down} tiles of {cw} x {cl} pixels")
            } else {
                format!("{fh} rows, {rps} per strip")
            };
            return Err(ImageError::malformed(
                format!(
                    "{name} has {} values for {n_chunks_file} {unit}s ({geometry})",
                    v.len()
                ),
                Position::Byte(e.at),
            ));
        }
    }
    let layout = Layout {
        width: cw,
        kind,
        spp: if planar_separate { 1 } else { spp },
        nch,
        big,
    };
    // Check every chunk lies in the file and is big enough for the rows it must give,
    // before the pixel buffer is allocated: the buffer is then bounded by the file
    // length (times the codec's largest expansion).
    struct Chunk<'a> {
        rows: usize,
        cols: usize,
        src: &'a [u8],
        off: u64,
        name: String,
    }
    let mut chunks: Vec<Chunk> = Vec::with_capacity(n_planes * per_plane);
    for p in 0..n_planes {
        for k in 0..per_plane {
            let idx = p * per_plane + k;
            let (band, col) = (k / across, k % across);
            let rows = cl.min(fh - band * cl);
            let cols = cw.min(fw - col * cw);
            let (off, cnt) = (offsets[idx], counts[idx]);
            let name = format!("{unit} {idx}");
            let src = r.slice(off, cnt, &name)?;
            let min = layout.min_strip_bytes(rows);
            if src.len() < min {
                return Err(ImageError::new(
                    ErrorKind::Truncated,
                    format!(
                        "{name} holds {} bytes, too few for its {rows} rows of {cw} pixels (at least {min})",
                        src.len()
                    ),
                    Position::Byte(off),
                ));
            }
            chunks.push(Chunk {
                rows,
                cols,
                src,
                off,
                name,
            });
        }
    }

    // Decode band by band (a row of tiles, or one strip), the bands in parallel.
    let mut data = crate::image::pixel_buffer(fw * fh * nch);
    let stride = fw * nch;
    let results: Vec<Result<()>> = data
        .par_chunks_mut(cl * stride)
        .enumerate()
        .map(|(band, out)| {
            for p in 0..n_planes {
                for col in 0..across {
                    let c = &chunks[p * per_plane + band * across + col];
                    let plane = planar_separate.then_some(p);
                    decode_chunk(
                        &layout,
                        c.src,
                        c.off,
                        &c.name,
                        c.rows,
                        c.cols,
                        stride,
                        &mut out[col * cw * nch..],
                        plane,
                    )?;
                }
            }
            Ok(())
        })
        .collect();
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
            tile_size: tiled.then_some([cw as u32, cl as u32]),
            predictor: match kind {
                Kind::Samples {
                    pred: Pred::Horizontal,
                    ..
                } => Predictor::Horizontal,
                Kind::Samples {
                    pred: Pred::Float, ..
                } => Predictor::FloatingPoint,
                _ => Predictor::None,
            },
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tiff::encode;
    use crate::tiff::logluv;
    use crate::tiff::write::tests::{opts, test_image};
    use crate::tiff::write::{TagOut, Writer};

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
        tags.push(wr.shorts(TAG_COMPRESSION, &[7]));
        let e = decode(&build(false, tags, &[0; 4])).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(
            e.to_string().contains("JPEG") && e.to_string().contains("at byte"),
            "{e}"
        );
        // Tiles: TileLength missing, a zero or absurd tile size.
        let mut tags = basic_tags(false, 2, 2, 1, 4);
        tags.push(wr.longs(TAG_TILE_WIDTH, &[16]));
        let e = decode(&build(false, tags, &[0; 4])).unwrap_err();
        assert!(e.to_string().contains("TileLength"), "{e}");
        for (tw, tl) in [(0, 16), (16, 0), (1 << 16, 1 << 16)] {
            let mut tags = basic_tags(false, 2, 2, 1, 4);
            tags.push(wr.longs(TAG_TILE_WIDTH, &[tw]));
            tags.push(wr.longs(TAG_TILE_LENGTH, &[tl]));
            let e = decode(&build(false, tags, &[0; 4])).unwrap_err();
            assert_eq!(e.kind, ErrorKind::Malformed, "{tw} x {tl}: {e}");
            assert!(e.to_string().contains("tiles of"), "{e}");
        }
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

    /// The files of `testdata/`, written by tifffile (see `testdata/make_testdata.py`).
    fn testdata(name: &str) -> &'static [u8] {
        match name {
            "lzw_pred2_u16_rgb_le" => include_bytes!("testdata/lzw_pred2_u16_rgb_le.tif"),
            "lzw_pred2_u16_rgb_be" => include_bytes!("testdata/lzw_pred2_u16_rgb_be.tif"),
            "deflate_pred3_f32_rgb" => include_bytes!("testdata/deflate_pred3_f32_rgb.tif"),
            "tiled_lzw_pred3_f32_grey_be" => {
                include_bytes!("testdata/tiled_lzw_pred3_f32_grey_be.tif")
            }
            "tiled_planar_deflate_pred3_f16" => {
                include_bytes!("testdata/tiled_planar_deflate_pred3_f16.tif")
            }
            "packbits_i16_grey" => include_bytes!("testdata/packbits_i16_grey.tif"),
            "deflate_pred2_u32_rgb_be" => include_bytes!("testdata/deflate_pred2_u32_rgb_be.tif"),
            "lzw_pred2_u8_rgba" => include_bytes!("testdata/lzw_pred2_u8_rgba.tif"),
            _ => unreachable!("{name}"),
        }
    }

    const TESTDATA: [&str; 8] = [
        "lzw_pred2_u16_rgb_le",
        "lzw_pred2_u16_rgb_be",
        "deflate_pred3_f32_rgb",
        "tiled_lzw_pred3_f32_grey_be",
        "tiled_planar_deflate_pred3_f16",
        "packbits_i16_grey",
        "deflate_pred2_u32_rgb_be",
        "lzw_pred2_u8_rgba",
    ];

    // The sample patterns of make_testdata.py, sample (x, y, channel k).
    fn pattern_u16(x: usize, y: usize, k: usize) -> u16 {
        ((x * 2039 + y * 7919 + k * 20011) * 37 % 65536) as u16
    }

    fn pattern_f32(x: usize, y: usize, k: usize) -> f32 {
        let v = (x as f64 - 7.0) * 0.37 + (y * 3 + k) as f64 * 1.25;
        let e = ((x + y * 5 + k * 3) % 23) as i32 - 11;
        (v * 2f64.powi(e)) as f32
    }

    fn pattern_f16(x: usize, y: usize, k: usize) -> f32 {
        let m = ((x * 5 + y * 3 + k * 7) % 41) as f64 - 20.0;
        (m * 2f64.powi(((x + y + k) % 9) as i32 - 4)) as f32
    }

    /// The integer pattern for a type of range `range` (2^bits) and minimum `min`.
    fn pattern_i(x: usize, y: usize, k: usize, range: i64, min: i64) -> i64 {
        ((x * 977 + y * 3001 + k * 65537) as i64 * 2_654_435_761).rem_euclid(range) + min
    }

    /// Every sample of `img` against `want(x, y, k)`, bit for bit.
    fn check(img: &Image, want: impl Fn(usize, usize, usize) -> f32) {
        let (w, c) = (img.width() as usize, img.channels().count());
        for (i, v) in img.data().iter().enumerate() {
            let (x, y, k) = (i / c % w, i / c / w, i % c);
            let want = want(x, y, k);
            assert_eq!(
                v.to_bits(),
                want.to_bits(),
                "({x}, {y}) channel {k}: {v} != {want}"
            );
        }
    }

    #[test]
    fn lzw_with_horizontal_differencing_16_bit() {
        for (name, order) in [
            ("lzw_pred2_u16_rgb_le", ByteOrder::LittleEndian),
            ("lzw_pred2_u16_rgb_be", ByteOrder::BigEndian),
        ] {
            let (img, info) = decode(testdata(name)).unwrap();
            assert_eq!((img.width(), img.height()), (21, 5));
            assert_eq!(img.channels(), Channels::Rgb);
            assert_eq!(info.encoding, TiffEncoding::Uint16);
            assert_eq!(info.compression, Compression::Lzw);
            assert_eq!(info.predictor, Predictor::Horizontal);
            assert_eq!(info.byte_order, order);
            assert_eq!(info.rows_per_strip, 2);
            check(&img, |x, y, k| pattern_u16(x, y, k) as f32 / 65535.0);
        }
    }

    #[test]
    fn deflate_with_floating_point_predictor() {
        let (img, info) = decode(testdata("deflate_pred3_f32_rgb")).unwrap();
        assert_eq!((img.width(), img.height()), (19, 5));
        assert_eq!(info.encoding, TiffEncoding::Float32);
        assert_eq!(info.compression, Compression::Deflate);
        assert_eq!(info.predictor, Predictor::FloatingPoint);
        check(&img, pattern_f32);
    }

    #[test]
    fn tiles_with_padded_edges() {
        // 40 x 24 in 32 x 16 tiles: the right column of tiles holds 8 of its 32 columns,
        // the lower row 8 of its 16 rows.
        let (img, info) = decode(testdata("tiled_lzw_pred3_f32_grey_be")).unwrap();
        assert_eq!((img.width(), img.height()), (40, 24));
        assert_eq!(img.channels(), Channels::Y);
        assert_eq!(info.tile_size, Some([32, 16]));
        assert_eq!(info.byte_order, ByteOrder::BigEndian);
        assert_eq!(info.predictor, Predictor::FloatingPoint);
        check(&img, pattern_f32);
        // Half floats, separate planes, 16 x 16 tiles of 20 x 18, Deflate code 32946.
        let (img, info) = decode(testdata("tiled_planar_deflate_pred3_f16")).unwrap();
        assert_eq!((img.width(), img.height()), (20, 18));
        assert_eq!(img.channels(), Channels::Rgb);
        assert_eq!(info.encoding, TiffEncoding::Float16);
        assert_eq!(info.compression, Compression::Deflate);
        assert!(info.planar_separate);
        assert_eq!(info.tile_size, Some([16, 16]));
        check(&img, pattern_f16);
    }

    #[test]
    fn more_integer_samples() {
        let (img, info) = decode(testdata("packbits_i16_grey")).unwrap();
        assert_eq!(info.encoding, TiffEncoding::Int16);
        assert_eq!(info.compression, Compression::PackBits);
        check(&img, |x, y, k| {
            (pattern_i(x, y, k, 1 << 16, -(1 << 15)) as f32 / 32767.0).max(-1.0)
        });
        let (img, info) = decode(testdata("deflate_pred2_u32_rgb_be")).unwrap();
        assert_eq!(info.encoding, TiffEncoding::Uint32);
        assert_eq!(info.predictor, Predictor::Horizontal);
        check(&img, |x, y, k| {
            (pattern_i(x, y, k, 1 << 32, 0) as f64 / 4_294_967_295.0) as f32
        });
        let (img, info) = decode(testdata("lzw_pred2_u8_rgba")).unwrap();
        assert_eq!(img.channels(), Channels::Rgba);
        assert_eq!(info.extra_samples, [2]);
        check(&img, |x, y, k| pattern_i(x, y, k, 256, 0) as f32 / 255.0);
    }

    #[test]
    fn compressed_hostile_inputs() {
        let wr = Writer { big: false };
        // A huge image with a few bytes of Deflate: refused before allocating.
        let mut tags = basic_tags(false, 30000, 30000, 3, 16);
        tags.push(wr.shorts(TAG_COMPRESSION, &[8]));
        let e = decode(&build(false, tags, &[0x78; 16])).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
        assert!(e.to_string().contains("too few"), "{e}");
        // Unknown predictor, the floating-point predictor on integers.
        for (pred, want) in [(4u16, "predictor 4"), (3, "floating-point predictor")] {
            let mut tags = basic_tags(false, 2, 2, 1, 4);
            tags.push(wr.shorts(TAG_COMPRESSION, &[5]));
            tags.push(wr.shorts(TAG_PREDICTOR, &[pred]));
            let e = decode(&build(false, tags, &[0x80; 4])).unwrap_err();
            assert_eq!(e.kind, ErrorKind::Unsupported);
            assert!(e.to_string().contains(want), "{e}");
        }
        // A predictor with no compression is ignored, as libtiff does.
        let mut tags = basic_tags(false, 2, 1, 1, 2);
        tags.push(wr.shorts(TAG_PREDICTOR, &[2]));
        let (img, info) = decode(&build(false, tags, &[51, 102])).unwrap();
        assert_eq!(info.predictor, Predictor::None);
        assert_eq!(img.data(), &[0.2, 0.4]);
        // Garbage LZW and zlib data name the strip and a byte inside it.
        for comp in [5u16, 8] {
            let mut tags = basic_tags(false, 8, 8, 1, 16);
            tags.push(wr.shorts(TAG_COMPRESSION, &[comp]));
            let e = decode(&build(false, tags, &[0xff; 16])).unwrap_err();
            assert!(
                matches!(e.kind, ErrorKind::Malformed | ErrorKind::Truncated),
                "{e}"
            );
            assert!(e.to_string().contains("strip 0"), "{e}");
            assert!(matches!(e.position, Position::Byte(p) if (8..=24).contains(&p)));
        }
        // Too few TileOffsets for the tiles.
        let good = testdata("tiled_lzw_pred3_f32_grey_be");
        let (_, info) = decode(good).unwrap();
        assert_eq!(info.tile_size, Some([32, 16]));
        let mut tags = basic_tags(false, 40, 24, 1, 4);
        tags.retain(|t| t.tag != TAG_STRIP_BYTE_COUNTS);
        tags.push(wr.longs(TAG_TILE_WIDTH, &[32]));
        tags.push(wr.longs(TAG_TILE_LENGTH, &[16]));
        tags.push(wr.longs(TAG_TILE_OFFSETS, &[8, 8, 8]));
        tags.push(wr.longs(TAG_TILE_BYTE_COUNTS, &[4, 4, 4]));
        let e = decode(&build(false, tags, &[0; 4])).unwrap_err();
        assert!(
            e.to_string()
                .contains("TileOffsets has 3 values for 4 tiles"),
            "{e}"
        );
        // Every cut of every test file is a typed error.
        for name in TESTDATA {
            let good = testdata(name);
            for cut in (0..good.len()).step_by(7) {
                if let Err(e) = decode(&good[..cut]) {
                    assert!(
                        matches!(
                            e.kind,
                            ErrorKind::Truncated | ErrorKind::Malformed | ErrorKind::BadMagic
                        ),
                        "{name} cut at {cut}: {e}"
                    );
                }
            }
        }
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

        #[test]
        fn mutated_compressed_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..12, which in 0usize..8) {
            let good = testdata(TESTDATA[which]);
            let bytes = mutate(good, seed, flips);
            let _ = decode(&bytes);
            let _ = decode(&bytes[..(seed as usize) % bytes.len()]);
        }
    }
}
