//! JPEG (ITU-T T.81, JFIF 1.02): files are sRGB by the JFIF convention, so they are
//! linearised with the IEC 61966-2-1 curve; written 8-bit baseline by the `image`
//! crate's encoder (4:2:0 chroma), alpha dropped, within JPEG's 65535 x 65535 limit.

use candela_color::Transfer;
use image::codecs::jpeg::JpegEncoder;
use image::ColorType;

use super::{wrap, ColourTag, FileColour, LdrEncoding, WriteOptions};
use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::Colorimetry;

/// How JPEG samples are linearised: 8-bit, the sRGB curve, sRGB primaries.
pub(super) fn colour() -> FileColour {
    FileColour {
        bit_depth: 8,
        transfer: Transfer::Srgb,
        tag: ColourTag::Untagged,
        colorimetry: Colorimetry::srgb(),
        transparency: false,
        comments: Vec::new(),
    }
}

/// The sampling factors (H, V) of each component in the first frame header (SOFn,
/// ITU-T T.81 B.2.2), or `None` when the marker segments do not lead to one.
fn sampling_factors(bytes: &[u8]) -> Option<Vec<(u64, u64)>> {
    let mut pos = 2;
    loop {
        // Decoders skip stray bytes between marker segments, and so does this walk.
        pos += bytes.get(pos..)?.iter().position(|&b| b == 0xff)?;
        let marker = *bytes.get(pos + 1)?;
        match marker {
            // Fill bytes, and markers without a length.
            0xff => pos += 1,
            0x01 | 0xd0..=0xd8 => pos += 2,
            // Huffman tables (C4), arithmetic conditioning (CC) and JPG (C8) are not frames.
            0xc0..=0xcf if !matches!(marker, 0xc4 | 0xc8 | 0xcc) => {
                let count = *bytes.get(pos + 9)? as usize;
                let factors = bytes.get(pos + 10..pos + 10 + 3 * count)?;
                return Some(
                    factors
                        .chunks(3)
                        .map(|c| ((c[1] >> 4).max(1) as u64, (c[1] & 15).max(1) as u64))
                        .collect(),
                );
            }
            // Scan data before any frame header.
            0xda => return None,
            _ => {
                let len = u16::from_be_bytes([*bytes.get(pos + 2)?, *bytes.get(pos + 3)?]);
                pos += 2 + len as usize;
            }
        }
    }
}

/// Refuse a `w` x `h` JPEG that holds too few bytes to code its picture, before the
/// decoder allocates it: the header alone must not make a small file claim gigabytes.
/// Every 8 x 8 block of every component costs at least one bit of entropy-coded data,
/// the Huffman code of its DC difference (ITU-T T.81 F.1.2.1; a progressive file's first
/// DC scans code every block too), and component `i` has
/// `⌈⌈w·Hᵢ/Hmax⌉/8⌉ · ⌈⌈h·Vᵢ/Vmax⌉/8⌉` blocks (A.1.1). Without a readable frame header,
/// factors of up to 4 leave at least one block per 32 x 32 pixels.
pub(super) fn check_data_size(bytes: &[u8], w: u32, h: u32) -> Result<()> {
    let (w, h) = (w as u64, h as u64);
    let blocks = match sampling_factors(bytes) {
        Some(f) if !f.is_empty() => {
            let h_max = f.iter().map(|c| c.0).max().unwrap_or(1);
            let v_max = f.iter().map(|c| c.1).max().unwrap_or(1);
            f.iter()
                .map(|&(hi, vi)| {
                    (w * hi).div_ceil(h_max).div_ceil(8) * (h * vi).div_ceil(v_max).div_ceil(8)
                })
                .sum()
        }
        _ => w.div_ceil(32) * h.div_ceil(32),
    };
    let bits = bytes.len() as u64 * 8;
    if blocks > bits {
        return Err(ImageError::new(
            ErrorKind::Truncated,
            format!(
                "a {w} x {h} JPEG needs at least {blocks} bits of coded blocks, more than its {} bytes hold",
                bytes.len()
            ),
            Position::Byte(bytes.len() as u64),
        ));
    }
    Ok(())
}

/// JPEG's limits on quality and size.
pub(super) fn check_jpeg(w: u32, h: u32, options: &WriteOptions) -> Result<()> {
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

/// The JPEG stream of 8-bit samples, `channels` 1 (grey) or 3 (RGB), at
/// `options.quality`.
pub(super) fn write(
    w: u32,
    h: u32,
    channels: usize,
    samples: &[u8],
    options: &WriteOptions,
) -> Result<Vec<u8>> {
    let colour_type = match channels {
        1 => ColorType::L8,
        3 => ColorType::Rgb8,
        _ => ColorType::Rgba8,
    };
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, options.quality)
        .encode(samples, w, h, colour_type)
        .map_err(|e| wrap(e, "writing JPEG"))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use crate::ldr::tests::{encoded, test_image};
    use crate::ldr::{decode, encode, ColourTag, LdrEncoding, LdrFormat, WriteOptions};
    use crate::{Channels, Colorimetry, ErrorKind, Image};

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
}
