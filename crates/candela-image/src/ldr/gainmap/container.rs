//! The JPEG side of a gain-map file: marker segments (ITU-T T.81 B.1), the APP1 XMP
//! and Exif blocks, the APP2 ISO 21496-1 and MPF blocks, and the CIPA DC-007
//! Multi-Picture Format index that says where the second picture (the gain map) starts.
//!
//! MPF (CIPA DC-007-2009 §5.2): APP2 `"MPF\0"`, then a TIFF header (`II*\0` or
//! `MM\0*`, offset of the first IFD), the MP Index IFD with MPFVersion (B000,
//! UNDEFINED[4] `"0100"`), NumberOfImages (B001, LONG) and MPEntry (B002,
//! UNDEFINED[16·n]); each 16-byte MP entry is attribute, size, offset, two dependent
//! entry numbers. Offsets count from the first byte of the TIFF header; the first
//! picture's offset is 0.

use crate::error::{ErrorKind, ImageError, Position, Result};

/// APP1 prefix of an XMP packet (Adobe XMP Specification Part 3, §1.1.3).
pub const XMP_PREFIX: &[u8] = b"http://ns.adobe.com/xap/1.0/\0";
/// APP1 prefix of an Exif block (CIPA DC-008 §4.7.2).
pub const EXIF_PREFIX: &[u8] = b"Exif\0\0";
/// APP2 prefix of ISO 21496-1 gain-map metadata (ISO 21496-1 Annex C, JPEG carriage).
pub const ISO_PREFIX: &[u8] = b"urn:iso:std:iso:ts:21496:-1\0";
/// APP2 prefix of a Multi-Picture Format block (CIPA DC-007 §5.2.1).
pub const MPF_PREFIX: &[u8] = b"MPF\0";

/// One marker segment of a JPEG stream before its first scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// The marker byte after 0xFF (0xE1 for APP1, ...).
    pub marker: u8,
    /// Byte offset of the 0xFF of the marker, from the start of the stream.
    pub start: usize,
    /// Byte range of the payload (after the two length bytes).
    pub payload: (usize, usize),
}

/// The metadata blocks found among the segments of one JPEG picture.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Blocks {
    /// XMP packets (without the APP1 prefix), in file order.
    pub xmp: Vec<(usize, Vec<u8>)>,
    /// Exif payload (after `"Exif\0\0"`), with its byte offset.
    pub exif: Option<(usize, Vec<u8>)>,
    /// ISO 21496-1 payload (after the URN), with its byte offset.
    pub iso: Option<(usize, Vec<u8>)>,
    /// MPF block: byte offset of the TIFF header, and its bytes.
    pub mpf: Option<(usize, Vec<u8>)>,
}

fn malformed(msg: String, at: usize) -> ImageError {
    ImageError::new(ErrorKind::Malformed, msg, Position::Byte(at as u64))
}

/// The marker segments of the JPEG picture starting at `base` (its SOI), up to and
/// excluding the first SOS (T.81 B.2.1: everything before the first scan is marker
/// segments with 2-byte big-endian lengths that count themselves).
pub fn segments(bytes: &[u8], base: usize) -> Result<Vec<Segment>> {
    if bytes.get(base..base + 2) != Some(&[0xff, 0xd8]) {
        return Err(malformed(
            "no JPEG start of image (ff d8) where a picture should begin".into(),
            base,
        ));
    }
    let mut out = Vec::new();
    let mut pos = base + 2;
    loop {
        let Some(&b) = bytes.get(pos) else {
            return Err(ImageError::truncated(
                "the JPEG marker segments",
                pos as u64,
            ));
        };
        if b != 0xff {
            return Err(malformed(
                format!("byte {b:#04x} where a JPEG marker should be"),
                pos,
            ));
        }
        let Some(&marker) = bytes.get(pos + 1) else {
            return Err(ImageError::truncated("a JPEG marker", pos as u64));
        };
        match marker {
            0xff => pos += 1,
            0x01 | 0xd0..=0xd7 => pos += 2,
            0xda | 0xd9 => return Ok(out),
            _ => {
                let Some(len) = bytes.get(pos + 2..pos + 4) else {
                    return Err(ImageError::truncated("a JPEG segment length", pos as u64));
                };
                let len = u16::from_be_bytes([len[0], len[1]]) as usize;
                if len < 2 {
                    return Err(malformed(
                        format!("JPEG segment length {len} is shorter than its own two bytes"),
                        pos + 2,
                    ));
                }
                let end = pos + 2 + len;
                if end > bytes.len() {
                    return Err(ImageError::truncated("a JPEG marker segment", pos as u64));
                }
                out.push(Segment {
                    marker,
                    start: pos,
                    payload: (pos + 4, end),
                });
                pos = end;
            }
        }
    }
}

/// The XMP, Exif, ISO 21496-1 and MPF blocks among `segments`.
pub fn blocks(bytes: &[u8], segments: &[Segment]) -> Blocks {
    let mut b = Blocks::default();
    for s in segments {
        let p = &bytes[s.payload.0..s.payload.1];
        match s.marker {
            0xe1 if p.starts_with(XMP_PREFIX) => {
                b.xmp.push((s.payload.0, p[XMP_PREFIX.len()..].to_vec()))
            }
            0xe1 if p.starts_with(EXIF_PREFIX) && b.exif.is_none() => {
                b.exif = Some((s.payload.0, p[EXIF_PREFIX.len()..].to_vec()))
            }
            0xe2 if p.starts_with(ISO_PREFIX) && b.iso.is_none() => {
                b.iso = Some((s.payload.0, p[ISO_PREFIX.len()..].to_vec()))
            }
            0xe2 if p.starts_with(MPF_PREFIX) && b.mpf.is_none() => {
                b.mpf = Some((
                    s.payload.0 + MPF_PREFIX.len(),
                    p[MPF_PREFIX.len()..].to_vec(),
                ))
            }
            _ => {}
        }
    }
    b
}

/// One picture listed in an MPF index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MpEntry {
    /// The MP entry attribute (CIPA DC-007 §5.2.3.3.1: type code and flags).
    pub attribute: u32,
    /// Size of the picture in bytes.
    pub size: u32,
    /// Offset from the TIFF header of the MPF block (0 for the first picture).
    pub offset: u32,
}

/// Parse the MP entries of an MPF block (`tiff` starts at the TIFF header; `at` is its
/// byte offset in the file, for error positions).
pub fn parse_mpf(tiff: &[u8], at: usize) -> Result<Vec<MpEntry>> {
    let short = |what: &str, off: usize| {
        ImageError::new(
            ErrorKind::Malformed,
            format!("MPF block ends inside {what}"),
            Position::Byte((at + off) as u64),
        )
    };
    let little = match tiff.get(0..4) {
        Some(b"II*\0") => true,
        Some(b"MM\0*") => false,
        _ => {
            return Err(malformed(
                "MPF block without a TIFF byte-order header (II*\\0 or MM\\0*)".into(),
                at,
            ))
        }
    };
    let u16_at = |o: usize| -> Result<u16> {
        let b = tiff
            .get(o..o + 2)
            .ok_or_else(|| short("a 2-byte field", o))?;
        Ok(if little {
            u16::from_le_bytes([b[0], b[1]])
        } else {
            u16::from_be_bytes([b[0], b[1]])
        })
    };
    let u32_at = |o: usize| -> Result<u32> {
        let b = tiff
            .get(o..o + 4)
            .ok_or_else(|| short("a 4-byte field", o))?;
        let a = [b[0], b[1], b[2], b[3]];
        Ok(if little {
            u32::from_le_bytes(a)
        } else {
            u32::from_be_bytes(a)
        })
    };
    let ifd = u32_at(4)? as usize;
    let count = u16_at(ifd)? as usize;
    let mut entries_at = None;
    let mut entries_len = 0usize;
    for i in 0..count {
        let e = ifd + 2 + 12 * i;
        let tag = u16_at(e)?;
        if tag == 0xb002 {
            entries_len = u32_at(e + 4)? as usize;
            entries_at = Some(u32_at(e + 8)? as usize);
        }
    }
    let Some(first) = entries_at else {
        return Err(malformed(
            "MPF index without an MPEntry (B002) tag".into(),
            at + ifd,
        ));
    };
    if !entries_len.is_multiple_of(16) || entries_len == 0 {
        return Err(malformed(
            format!("MPEntry of {entries_len} bytes is not a multiple of 16"),
            at + ifd,
        ));
    }
    (0..entries_len / 16)
        .map(|i| {
            let o = first + 16 * i;
            Ok(MpEntry {
                attribute: u32_at(o)?,
                size: u32_at(o + 4)?,
                offset: u32_at(o + 8)?,
            })
        })
        .collect()
}

/// Bytes of an MPF APP2 payload (`"MPF\0"` and the big-endian TIFF structure) listing
/// a primary picture of `primary_size` bytes at offset 0 and a gain-map picture of
/// `second_size` bytes at `second_offset` from the TIFF header (CIPA DC-007 §5.2).
pub fn mpf_payload(primary_size: u32, second_size: u32, second_offset: u32) -> Vec<u8> {
    let mut v = Vec::with_capacity(MPF_PAYLOAD_LEN);
    v.extend_from_slice(MPF_PREFIX);
    v.extend_from_slice(b"MM\0*");
    v.extend_from_slice(&8u32.to_be_bytes());
    v.extend_from_slice(&3u16.to_be_bytes());
    // MPFVersion, UNDEFINED (7), count 4, "0100".
    v.extend_from_slice(&0xb000u16.to_be_bytes());
    v.extend_from_slice(&7u16.to_be_bytes());
    v.extend_from_slice(&4u32.to_be_bytes());
    v.extend_from_slice(b"0100");
    // NumberOfImages, LONG (4), count 1, 2.
    v.extend_from_slice(&0xb001u16.to_be_bytes());
    v.extend_from_slice(&4u16.to_be_bytes());
    v.extend_from_slice(&1u32.to_be_bytes());
    v.extend_from_slice(&2u32.to_be_bytes());
    // MPEntry, UNDEFINED, 32 bytes at offset 8 + 2 + 3·12 + 4 = 50.
    v.extend_from_slice(&0xb002u16.to_be_bytes());
    v.extend_from_slice(&7u16.to_be_bytes());
    v.extend_from_slice(&32u32.to_be_bytes());
    v.extend_from_slice(&50u32.to_be_bytes());
    // Offset of the next IFD: none.
    v.extend_from_slice(&0u32.to_be_bytes());
    // Primary: baseline MP primary image (type 0x030000), representative flag (bit 29).
    v.extend_from_slice(&0x2003_0000u32.to_be_bytes());
    v.extend_from_slice(&primary_size.to_be_bytes());
    v.extend_from_slice(&0u32.to_be_bytes());
    v.extend_from_slice(&[0; 4]);
    // Second picture: JPEG data, type undefined (the gain map has no MPF type code).
    v.extend_from_slice(&0u32.to_be_bytes());
    v.extend_from_slice(&second_size.to_be_bytes());
    v.extend_from_slice(&second_offset.to_be_bytes());
    v.extend_from_slice(&[0; 4]);
    debug_assert_eq!(v.len(), MPF_PAYLOAD_LEN);
    v
}

/// Length of [`mpf_payload`]'s bytes.
pub const MPF_PAYLOAD_LEN: usize = 4 + 8 + 2 + 36 + 4 + 32;

/// Byte offset just past the end (EOI) of the JPEG picture starting at `base`: the
/// marker segments, then the entropy-coded data, where 0xFF is followed by 0x00
/// (stuffing) or a restart marker, and any other marker is a segment of a later scan
/// (progressive files), up to EOI (T.81 B.1.1.5, F.1.2.3).
pub fn picture_end(bytes: &[u8], base: usize) -> Result<usize> {
    let segs = segments(bytes, base)?;
    let mut pos = segs.last().map(|s| s.payload.1).unwrap_or(base + 2);
    loop {
        let Some(off) = bytes.get(pos..).and_then(memchr_ff) else {
            return Err(ImageError::truncated(
                "the JPEG picture (no end of image marker)",
                bytes.len() as u64,
            ));
        };
        pos += off;
        let Some(&m) = bytes.get(pos + 1) else {
            return Err(ImageError::truncated("a JPEG marker", pos as u64));
        };
        match m {
            0x00 | 0xff | 0x01 | 0xd0..=0xd7 => pos += if m == 0xff { 1 } else { 2 },
            0xd9 => return Ok(pos + 2),
            _ => {
                let Some(len) = bytes.get(pos + 2..pos + 4) else {
                    return Err(ImageError::truncated("a JPEG segment length", pos as u64));
                };
                pos += 2 + u16::from_be_bytes([len[0], len[1]]).max(2) as usize;
            }
        }
    }
}

fn memchr_ff(r: &[u8]) -> Option<usize> {
    r.iter().position(|&b| b == 0xff)
}

/// Wrap `payload` as one APPn marker segment (`n` 0..15), refusing payloads over the
/// 65533 bytes a segment holds.
pub fn app_segment(n: u8, payload: &[u8]) -> Result<Vec<u8>> {
    let len = payload.len() + 2;
    if len > 0xffff || n > 15 {
        return Err(ImageError::new(
            ErrorKind::CannotEncode,
            format!(
                "an APP{n} segment holds at most 65533 bytes, not {}",
                payload.len()
            ),
            Position::None,
        ));
    }
    let mut v = Vec::with_capacity(len + 2);
    v.extend_from_slice(&[0xff, 0xe0 + n]);
    v.extend_from_slice(&(len as u16).to_be_bytes());
    v.extend_from_slice(payload);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mpf_round_trip_and_hostile_blocks() {
        let p = mpf_payload(1000, 200, 900);
        let e = parse_mpf(&p[4..], 10).unwrap();
        assert_eq!(e.len(), 2);
        assert_eq!((e[0].size, e[0].offset), (1000, 0));
        assert_eq!((e[1].size, e[1].offset), (200, 900));
        for cut in 0..p.len() - 4 {
            let _ = parse_mpf(&p[4..4 + cut], 10);
        }
        assert!(parse_mpf(b"XX*\0", 0).is_err());
        // An IFD offset far outside the block.
        let mut bad = p[4..].to_vec();
        bad[4..8].copy_from_slice(&u32::MAX.to_be_bytes());
        assert_eq!(parse_mpf(&bad, 0).unwrap_err().kind, ErrorKind::Malformed);
    }

    #[test]
    fn segments_and_picture_end() {
        let mut f = vec![0xff, 0xd8];
        f.extend(app_segment(1, b"Exif\0\0abc").unwrap());
        f.extend([0xff, 0xda, 0, 2, 1, 0xff, 0, 2, 0xff, 0xd0, 3, 0xff, 0xd9]);
        let end = f.len();
        f.extend([0xff, 0xd8, 0xff, 0xd9]);
        let s = segments(&f, 0).unwrap();
        assert_eq!(s.len(), 1);
        let b = blocks(&f, &s);
        assert_eq!(b.exif.unwrap().1, b"abc");
        assert_eq!(picture_end(&f, 0).unwrap(), end);
        assert!(segments(&f, 1).is_err());
        assert_eq!(
            picture_end(&f[..end - 1], 0).unwrap_err().kind,
            ErrorKind::Truncated
        );
        assert!(app_segment(1, &vec![0; 70000]).is_err());
    }
}
