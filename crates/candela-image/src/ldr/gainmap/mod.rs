//! Gain-map JPEG (Ultra HDR; ISO 21496-1; Adobe Gain Map Specification 1.0): an
//! ordinary sRGB JPEG, readable by every viewer, followed by a second JPEG, the gain
//! map, whose values say how much to brighten each pixel for an HDR display. This is
//! today's form of the JPEG extension-layer idea of seed App. E ("HDR JPEG": a
//! tone-mapped picture any reader shows, plus a ratio image for those who can use it).
//!
//! # Finding the gain map
//!
//! 1. The primary picture's MPF index (CIPA DC-007): its second MP entry, offset
//!    counted from the MPF block's TIFF header;
//! 2. else the Google container XMP (`Container:Directory`, the `GainMap` item's
//!    `Item:Length`: the last bytes of the file);
//! 3. else the picture that starts right after the primary picture's end of image.
//!
//! The file counts as a gain-map JPEG when the primary carries the ISO 21496-1 APP2
//! marker or `hdrgm` XMP, or the second picture carries gain-map metadata. Metadata:
//! the gain-map picture's ISO 21496-1 record when it is present and valid, else its
//! `hdrgm` XMP (the primary's XMP for older files that keep it there).
//!
//! # Reconstruction
//!
//! Per pixel and channel, with the base linearised by the sRGB curve (IEC 61966-2-1)
//! and the map value `r = code / 255` (bilinearly interpolated when the map is
//! smaller than the base): `HDR = (SDR + offset_sdr) · 2^(weight · log_boost(r)) −
//! offset_hdr` (see [`GainMapMetadata`]). The result is display-referred linear sRGB
//! with SDR white at 1.0; its photometric scale is the SDR white luminance, recorded by
//! Candela's writer as `candela:SdrWhite` and otherwise 203 cd/m² (ITU-R BT.2408 §2.2,
//! HDR reference white), so luminance in cd/m² comes out as for any other image.
//! Negative results (offsets larger than the signal) are clamped to 0.

pub mod container;
pub mod metadata;

use std::panic::{catch_unwind, AssertUnwindSafe};

use rayon::prelude::*;
use zune_core::colorspace::ColorSpace;
use zune_core::options::DecoderOptions;
use zune_jpeg::JpegDecoder;

pub use metadata::GainMapMetadata;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image};
use container::{blocks, parse_mpf, picture_end, segments, Blocks};

/// SDR white in cd/m² assumed for gain-map files that do not say (ITU-R BT.2408-7
/// §2.2: HDR reference white, 203 cd/m²).
pub const SDR_WHITE_BT2408: f64 = 203.0;

/// The XMP namespace of Candela's own gain-map properties (`candela:SdrWhite`: the
/// luminance in cd/m² of SDR white, value 1.0 of the reconstruction).
pub const CANDELA_NS: &str = "urn:candela:xmp:display:1.0/";

/// Where the metadata used for the reconstruction came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MetadataSource {
    /// The ISO 21496-1 binary record in the gain-map picture's APP2.
    Iso21496,
    /// Adobe `hdrgm` XMP.
    AdobeXmp,
}

/// How the gain map was located.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Locator {
    /// The MPF index of the primary picture (CIPA DC-007).
    Mpf,
    /// The `GainMap` item of the container XMP.
    ContainerXmp,
    /// The picture after the primary picture's end of image.
    AfterPrimary,
}

/// What a gain-map JPEG holds (for `info` and provenance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainMapInfo {
    /// The parameters used.
    pub metadata: GainMapMetadata,
    /// Which form they came from.
    pub source: MetadataSource,
    /// Whether an ISO 21496-1 record is present (in either picture).
    pub has_iso: bool,
    /// Whether `hdrgm` XMP is present (in either picture).
    pub has_xmp: bool,
    /// How the gain-map picture was found.
    pub locator: Locator,
    /// Byte offset of the gain-map picture.
    pub offset: usize,
    /// Its length in bytes.
    pub length: usize,
    /// SDR white in cd/m² (`candela:SdrWhite`, else [`SDR_WHITE_BT2408`]).
    pub sdr_white: f64,
    /// Whether the file stated its SDR white.
    pub sdr_white_recorded: bool,
    /// Gain-map picture size and channels (0 until decoded).
    pub map_size: (u32, u32, u8),
}

/// A parsed gain-map JPEG: byte ranges and metadata, nothing decoded yet.
#[derive(Debug, Clone)]
pub struct GainMapFile<'a> {
    /// The whole file.
    pub bytes: &'a [u8],
    /// The primary picture's metadata blocks (XMP, Exif, ISO, MPF).
    pub primary_blocks: Blocks,
    /// End of the primary picture's bytes.
    pub primary_end: usize,
    /// Facts about the map.
    pub info: GainMapInfo,
    /// A note when a locator had to fall back (a broken MPF offset).
    pub note: Option<String>,
}

fn err(kind: ErrorKind, msg: String, at: usize) -> ImageError {
    ImageError::new(kind, msg, Position::Byte(at as u64))
}

/// Whether the primary picture's blocks say the file has a gain map.
fn claims_gain_map(b: &Blocks) -> bool {
    b.iso.is_some()
        || b.xmp.iter().any(|(_, x)| {
            let s = String::from_utf8_lossy(x);
            s.contains(metadata::HDRGM_NS)
        })
}

/// The `GainMap` item length of a container-directory XMP packet.
fn container_length(xmp: &str) -> Option<usize> {
    let i = xmp.find("Item:Semantic=\"GainMap\"")?;
    let start = xmp[..i].rfind('<')?;
    let end = xmp[i..].find('>')? + i;
    let element = &xmp[start..end];
    metadata::xmp_values(element, "Item:Length")?
        .first()?
        .trim()
        .parse()
        .ok()
}

/// Find the gain map of a JPEG file. `Ok(None)`: a plain JPEG (no gain-map marker in
/// the primary picture and no gain-map metadata in a second one). Errors name the byte
/// where the structure breaks: a gain map announced but not found, truncated, or with
/// metadata that cannot be read or makes no sense (gamma 0, maximum below minimum, …).
pub fn parse(bytes: &[u8]) -> Result<Option<GainMapFile<'_>>> {
    let segs = segments(bytes, 0)?;
    let primary_blocks = blocks(bytes, &segs);
    let claims = claims_gain_map(&primary_blocks);
    if !claims && primary_blocks.mpf.is_none() {
        return Ok(None);
    }
    let mut note = None;
    let mut found: Option<(usize, usize, Locator)> = None;
    // 1. MPF.
    if let Some((tiff_at, tiff)) = &primary_blocks.mpf {
        match parse_mpf(tiff, *tiff_at) {
            Ok(entries) if entries.len() >= 2 => {
                let e = entries[1];
                let start = *tiff_at as u64 + e.offset as u64;
                let end = start + e.size as u64;
                if start as usize >= bytes.len()
                    || bytes.get(start as usize..start as usize + 2) != Some(&[0xff, 0xd8])
                {
                    note = Some(format!(
                        "the MPF index places the second picture at byte {start}, where no JPEG starts"
                    ));
                } else if end > bytes.len() as u64 {
                    return Err(err(
                        ErrorKind::Truncated,
                        format!(
                            "the gain-map picture at byte {start} is announced as {} bytes, but the file ends after {}",
                            e.size,
                            bytes.len() as u64 - start
                        ),
                        bytes.len(),
                    ));
                } else {
                    found = Some((start as usize, e.size as usize, Locator::Mpf));
                }
            }
            Ok(_) => {}
            Err(e) => note = Some(format!("unreadable MPF index: {e}")),
        }
    }
    // 2. Container XMP.
    if found.is_none() {
        for (_, x) in &primary_blocks.xmp {
            if let Some(len) = container_length(&String::from_utf8_lossy(x)) {
                if len == 0 || len > bytes.len() {
                    continue;
                }
                let start = bytes.len() - len;
                if bytes.get(start..start + 2) == Some(&[0xff, 0xd8]) {
                    found = Some((start, len, Locator::ContainerXmp));
                }
            }
        }
    }
    // 3. After the primary.
    let primary_end = match picture_end(bytes, 0) {
        Ok(e) => e,
        Err(e) if claims && found.is_none() => return Err(e),
        Err(_) if found.is_none() => return Ok(None),
        Err(_) => found.map(|f| f.0).unwrap_or(bytes.len()),
    };
    if found.is_none() && bytes.get(primary_end..primary_end + 2) == Some(&[0xff, 0xd8]) {
        found = Some((
            primary_end,
            bytes.len() - primary_end,
            Locator::AfterPrimary,
        ));
    }
    let Some((start, length, locator)) = found else {
        if claims {
            return Err(err(
                ErrorKind::Truncated,
                format!(
                    "the file announces a gain map, but no second picture follows the primary one{}",
                    note.map(|n| format!(" ({n})")).unwrap_or_default()
                ),
                primary_end,
            ));
        }
        return Ok(None);
    };
    let map_bytes = &bytes[start..start + length];
    let map_blocks = blocks(
        map_bytes,
        &segments(map_bytes, 0).map_err(|e| shift(e, start))?,
    );
    let xmp_of = |b: &Blocks, base: usize| -> Result<Option<GainMapMetadata>> {
        for (at, x) in &b.xmp {
            if let Some(m) = GainMapMetadata::from_xmp(&String::from_utf8_lossy(x), base + at)? {
                return Ok(Some(m));
            }
        }
        Ok(None)
    };
    let iso = match &map_blocks.iso {
        Some((at, rec)) if rec.len() > 4 => Some(GainMapMetadata::from_iso(rec, start + at)),
        _ => None,
    };
    let xmp = match xmp_of(&map_blocks, start) {
        Ok(Some(m)) => Some(Ok(m)),
        Ok(None) => xmp_of(&primary_blocks, 0).transpose(),
        Err(e) => Some(Err(e)),
    };
    let has_iso = iso.is_some();
    let has_xmp = xmp.is_some();
    if !has_iso && !has_xmp {
        if claims {
            return Err(err(
                ErrorKind::Malformed,
                "the second picture carries no gain-map metadata (neither ISO 21496-1 nor hdrgm XMP)".into(),
                start,
            ));
        }
        return Ok(None);
    }
    let checked = |m: Result<GainMapMetadata>, what: &str| -> Result<GainMapMetadata> {
        let m = m?;
        m.validate().map_err(|e| {
            err(
                ErrorKind::Malformed,
                format!("{what} gain-map metadata: {e}"),
                start,
            )
        })?;
        Ok(m)
    };
    let (metadata, source) = match (iso, xmp) {
        (Some(i), x) => match checked(i, "ISO 21496-1") {
            Ok(m) => (m, MetadataSource::Iso21496),
            Err(e) => match x {
                Some(x) => (checked(x, "XMP")?, MetadataSource::AdobeXmp),
                None => return Err(e),
            },
        },
        (None, Some(x)) => (checked(x, "XMP")?, MetadataSource::AdobeXmp),
        (None, None) => unreachable!("one of them is present"),
    };
    let sdr_white = map_blocks
        .xmp
        .iter()
        .chain(primary_blocks.xmp.iter())
        .find_map(|(_, x)| {
            let s = String::from_utf8_lossy(x);
            metadata::xmp_values(&s, "candela:SdrWhite")?
                .first()?
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
        });
    Ok(Some(GainMapFile {
        bytes,
        primary_end: primary_end.min(start),
        info: GainMapInfo {
            metadata,
            source,
            has_iso: has_iso || primary_blocks.iso.is_some(),
            has_xmp,
            locator,
            offset: start,
            length,
            sdr_white: sdr_white.unwrap_or(SDR_WHITE_BT2408),
            sdr_white_recorded: sdr_white.is_some(),
            map_size: (0, 0, 0),
        },
        primary_blocks,
        note,
    }))
}

/// An error of the gain-map picture, its position moved from the picture to the file.
fn shift(mut e: ImageError, by: usize) -> ImageError {
    if let Position::Byte(b) = e.position {
        e.position = Position::Byte(b + by as u64);
    }
    e
}

/// A decoded 8-bit JPEG picture.
pub struct Decoded8 {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// 1 (grey) or 3 (RGB).
    pub channels: u8,
    /// Interleaved samples.
    pub data: Vec<u8>,
}

/// Decode one JPEG picture to grey or RGB codes with zune-jpeg (ITU-T T.81; YCbCr to
/// RGB by JFIF 1.02), refusing sizes beyond the crate's limits; `at` is the picture's
/// byte offset for error positions.
pub fn decode_jpeg8(bytes: &[u8], at: usize, grey_ok: bool) -> Result<Decoded8> {
    catch_unwind(AssertUnwindSafe(|| decode_jpeg8_inner(bytes, at, grey_ok))).unwrap_or_else(|_| {
        Err(err(
            ErrorKind::Malformed,
            "the JPEG decoder failed on malformed data".into(),
            at,
        ))
    })
}

fn decode_jpeg8_inner(bytes: &[u8], at: usize, grey_ok: bool) -> Result<Decoded8> {
    let wrap = |e: zune_jpeg::errors::DecodeErrors| {
        let text = format!("{e:?}");
        let kind = if text.to_ascii_lowercase().contains("eof")
            || text.to_ascii_lowercase().contains("exhausted")
        {
            ErrorKind::Truncated
        } else {
            ErrorKind::Malformed
        };
        err(kind, format!("JPEG picture at byte {at}: {text}"), at)
    };
    let opts = DecoderOptions::new_fast()
        .set_max_width(65535)
        .set_max_height(65535);
    let mut probe = JpegDecoder::new_with_options(bytes, opts);
    probe.decode_headers().map_err(wrap)?;
    let info = probe.info().ok_or_else(|| {
        err(
            ErrorKind::Malformed,
            "JPEG without a frame header".into(),
            at,
        )
    })?;
    let (w, h) = (info.width as u32, info.height as u32);
    check_dimensions(w as u64, h as u64, Position::Byte(at as u64))?;
    super::check_data_size(bytes, w, h).map_err(|e| shift(e, at))?;
    let grey = grey_ok && probe.get_input_colorspace() == Some(ColorSpace::Luma);
    let out = if grey {
        ColorSpace::Luma
    } else {
        ColorSpace::RGB
    };
    let mut dec = JpegDecoder::new_with_options(bytes, opts.jpeg_set_out_colorspace(out));
    let data = dec.decode().map_err(wrap)?;
    let channels = if grey { 1 } else { 3 };
    if data.len() != w as usize * h as usize * channels as usize {
        return Err(err(
            ErrorKind::Malformed,
            format!("JPEG picture at byte {at} decoded to the wrong number of samples"),
            at,
        ));
    }
    Ok(Decoded8 {
        width: w,
        height: h,
        channels,
        data,
    })
}

/// The sRGB curve (IEC 61966-2-1) of every 8-bit code.
fn srgb_table() -> [f32; 256] {
    std::array::from_fn(|i| candela_color::Transfer::Srgb.decode(i as f64 / 255.0) as f32)
}

/// Decode a gain-map JPEG to display-referred HDR (linear sRGB, SDR white = 1.0, the
/// photometric scale the SDR white luminance) for a display headroom of
/// `headroom_stops` (default: the file's `HDRCapacityMax`, the full rendition).
pub fn decode_hdr(bytes: &[u8], headroom_stops: Option<f64>) -> Result<(Image, GainMapInfo)> {
    let Some(file) = parse(bytes)? else {
        return Err(err(
            ErrorKind::Unsupported,
            "a plain JPEG: no gain map".into(),
            0,
        ));
    };
    decode_file(&file, headroom_stops)
}

/// As [`decode_hdr`], for a file already parsed.
pub fn decode_file(
    file: &GainMapFile<'_>,
    headroom_stops: Option<f64>,
) -> Result<(Image, GainMapInfo)> {
    let m = file.info.metadata;
    let stops = headroom_stops.unwrap_or(m.hdr_capacity_max);
    if !stops.is_finite() || stops < 0.0 {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            format!("display headroom {stops} stops must be 0 or more"),
            Position::None,
        ));
    }
    let weight = m.weight(stops);
    let bytes = file.bytes;
    let map_bytes = &bytes[file.info.offset..file.info.offset + file.info.length];
    let (base, map) = rayon::join(
        || decode_jpeg8(&bytes[..file.primary_end.max(2)], 0, false),
        || decode_jpeg8(map_bytes, file.info.offset, true),
    );
    let (base, map) = (base?, map?);
    if map.width > base.width || map.height > base.height {
        return Err(err(
            ErrorKind::Malformed,
            format!(
                "the gain map ({} x {}) is larger than the picture ({} x {})",
                map.width, map.height, base.width, base.height
            ),
            file.info.offset,
        ));
    }
    let data = apply(&base, &map, &m, weight);
    let mut img = Image::from_data(base.width, base.height, Channels::Rgb, data)?;
    img.colorimetry = Colorimetry::srgb();
    img.photometric_scale = file.info.sdr_white;
    img.exposure = 1.0;
    let mut info = file.info;
    info.map_size = (map.width, map.height, map.channels);
    img.header.push(describe(&info, stops, weight));
    if let Some(n) = &file.note {
        img.header.push(format!("gain map: {n}"));
    }
    Ok((img, info))
}

/// One provenance line for a reconstruction.
pub fn describe(info: &GainMapInfo, stops: f64, weight: f64) -> String {
    let m = &info.metadata;
    format!(
        "GAINMAP= {} metadata{}, {} x {} map of {} channel(s), boost 2^{:.3} to 2^{:.3}, headroom {:.3} stops (weight {:.3}), SDR white {} cd/m2{}",
        match info.source {
            MetadataSource::Iso21496 => "ISO 21496-1",
            MetadataSource::AdobeXmp => "hdrgm XMP",
        },
        match (info.has_iso, info.has_xmp) {
            (true, true) => " (ISO and XMP present)",
            _ => "",
        },
        info.map_size.0,
        info.map_size.1,
        info.map_size.2,
        m.gain_map_min.iter().cloned().fold(f64::INFINITY, f64::min),
        m.gain_map_max.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        stops,
        weight,
        info.sdr_white,
        if info.sdr_white_recorded { "" } else { " (BT.2408, assumed)" }
    )
}

/// The reconstruction of the module notes over every pixel.
fn apply(base: &Decoded8, map: &Decoded8, m: &GainMapMetadata, weight: f64) -> Vec<f32> {
    let srgb = srgb_table();
    // log2 gain × weight of every map code, per channel.
    let log_lut: [[f32; 256]; 3] = std::array::from_fn(|c| {
        std::array::from_fn(|v| {
            let r = (v as f64 / 255.0).powf(1.0 / m.gamma[c]);
            ((m.gain_map_min[c] * (1.0 - r) + m.gain_map_max[c] * r) * weight) as f32
        })
    });
    let gain_lut: [[f32; 256]; 3] =
        std::array::from_fn(|c| std::array::from_fn(|v| log_lut[c][v].exp2()));
    let off_sdr = m.offset_sdr.map(|v| v as f32);
    let off_hdr = m.offset_hdr.map(|v| v as f32);
    let (w, h) = (base.width as usize, base.height as usize);
    let (mw, mh, mc) = (
        map.width as usize,
        map.height as usize,
        map.channels as usize,
    );
    let full = mw == w && mh == h;
    let mut out = crate::image::pixel_buffer(w * h * 3);
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        let src = &base.data[y * w * 3..(y + 1) * w * 3];
        if full {
            let g = &map.data[y * w * mc..(y + 1) * w * mc];
            for x in 0..w {
                for c in 0..3 {
                    let code = g[x * mc + if mc == 3 { c } else { 0 }] as usize;
                    let s = srgb[src[x * 3 + c] as usize];
                    row[x * 3 + c] = ((s + off_sdr[c]) * gain_lut[c][code] - off_hdr[c]).max(0.0);
                }
            }
            return;
        }
        // Bilinear in the map, pixel centres aligned.
        let fy = ((y as f64 + 0.5) * mh as f64 / h as f64 - 0.5).clamp(0.0, (mh - 1) as f64);
        let y0 = fy.floor() as usize;
        let y1 = (y0 + 1).min(mh - 1);
        let ty = (fy - y0 as f64) as f32;
        for x in 0..w {
            let fx = ((x as f64 + 0.5) * mw as f64 / w as f64 - 0.5).clamp(0.0, (mw - 1) as f64);
            let x0 = fx.floor() as usize;
            let x1 = (x0 + 1).min(mw - 1);
            let tx = (fx - x0 as f64) as f32;
            for c in 0..3 {
                let mcx = if mc == 3 { c } else { 0 };
                let at =
                    |xx: usize, yy: usize| log_lut[c][map.data[(yy * mw + xx) * mc + mcx] as usize];
                let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
                let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
                let l = top * (1.0 - ty) + bottom * ty;
                let s = srgb[src[x * 3 + c] as usize];
                row[x * 3 + c] = ((s + off_sdr[c]) * l.exp2() - off_hdr[c]).max(0.0);
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn container_length_reads_the_gain_map_item() {
        let x = r#"<rdf:li><Container:Item Item:Semantic="Primary" Item:Mime="image/jpeg"/></rdf:li><rdf:li><Container:Item Item:Semantic="GainMap" Item:Mime="image/jpeg" Item:Length="1234"/></rdf:li>"#;
        assert_eq!(container_length(x), Some(1234));
        assert_eq!(container_length("<x/>"), None);
    }

    #[test]
    fn apply_follows_the_formula() {
        let base = Decoded8 {
            width: 2,
            height: 1,
            channels: 3,
            data: vec![255, 255, 255, 128, 64, 0],
        };
        let map = Decoded8 {
            width: 2,
            height: 1,
            channels: 1,
            data: vec![255, 0],
        };
        let m = GainMapMetadata::uniform(-1.0, 2.0, 1.0, 0.0, (0.0, 2.0));
        let out = apply(&base, &map, &m, 1.0);
        assert!((out[0] - 4.0).abs() < 1e-5);
        let s = candela_color::Transfer::Srgb.decode(128.0 / 255.0) as f32;
        assert!((out[3] - s * 0.5).abs() < 1e-6);
        let half = apply(&base, &map, &m, 0.5);
        assert!((half[0] - 2.0).abs() < 1e-5);
        // A smaller map is interpolated.
        let small = Decoded8 {
            width: 1,
            height: 1,
            channels: 1,
            data: vec![255],
        };
        let out = apply(&base, &small, &m, 1.0);
        assert!((out[0] - 4.0).abs() < 1e-5 && (out[3] - 4.0 * s).abs() < 1e-5);
    }

    #[test]
    fn plain_and_hostile_files() {
        assert!(parse(b"\xff\xd8\xff\xd9").unwrap().is_none());
        assert!(parse(b"GIF").is_err());
        assert!(decode_hdr(b"\xff\xd8\xff\xd9", None).is_err());
        assert!(decode_jpeg8(b"\xff\xd8\xff\xc0\x00", 0, true).is_err());
    }
}
