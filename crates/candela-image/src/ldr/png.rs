//! PNG (W3C "Portable Network Graphics (PNG) Specification", third edition): the colour
//! chunks a file is linearised by, in the precedence of §11.3.2 (`cICP`, `iCCP`, `sRGB`,
//! `gAMA` with `cHRM`), its `Comment` text, and the writer, which uses the `png` crate
//! for the container (IHDR, the `sRGB` chunk with the `gAMA` and `cHRM` §11.3.2.5
//! recommends beside it, `tEXt` chunks, IDAT, IEND and their CRCs).

use candela_color::Transfer;

use super::{ColourTag, FileColour};
use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::Colorimetry;

/// The PNG signature (§5.2).
pub(super) const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// Colour chunks and text found in a PNG.
#[derive(Debug, Default)]
struct PngChunks {
    bit_depth: u8,
    colour_type: u8,
    cicp: Option<[u8; 4]>,
    iccp: bool,
    srgb: bool,
    gamma: Option<f64>,
    chrm: Option<[[f64; 2]; 4]>,
    trns: bool,
    comments: Vec<String>,
    /// Bytes of compressed image data (the IDAT chunks, a cut-off last one counted as
    /// far as it goes) and where the first one starts.
    idat_bytes: u64,
    first_idat: Option<usize>,
}

/// Walk the PNG chunk list (lengths checked; a broken list just ends the walk and is
/// left to the decoder to report).
fn png_chunks(bytes: &[u8]) -> PngChunks {
    let mut c = PngChunks::default();
    let mut pos = SIGNATURE.len();
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    while pos + 8 <= bytes.len() {
        let len = be(&bytes[pos..]) as usize;
        let kind = &bytes[pos + 4..pos + 8];
        if kind == b"IDAT" {
            c.idat_bytes += len.min(bytes.len() - (pos + 8)) as u64;
            c.first_idat.get_or_insert(pos);
        }
        let Some(data) = bytes.get(pos + 8..(pos + 8).saturating_add(len)) else {
            break;
        };
        match kind {
            b"IHDR" if len >= 10 => {
                c.bit_depth = data[8];
                c.colour_type = data[9];
            }
            b"cICP" if len == 4 => c.cicp = Some([data[0], data[1], data[2], data[3]]),
            b"iCCP" => c.iccp = true,
            b"sRGB" => c.srgb = true,
            b"gAMA" if len == 4 => {
                let g = be(data) as f64 / 100_000.0;
                // A zero (or absurd) gamma is an error the specification says to ignore.
                if (0.01..=100.0).contains(&g) {
                    c.gamma = Some(g);
                }
            }
            b"cHRM" if len == 32 => {
                let v = |i: usize| be(&data[4 * i..]) as f64 / 100_000.0;
                c.chrm = Some([[v(2), v(3)], [v(4), v(5)], [v(6), v(7)], [v(0), v(1)]]);
            }
            b"tRNS" => c.trns = true,
            b"tEXt" => {
                if let Some(z) = data.iter().position(|&b| b == 0) {
                    if &data[..z] == b"Comment" {
                        // Latin-1 text.
                        let text: String = data[z + 1..].iter().map(|&b| b as char).collect();
                        c.comments.extend(text.lines().map(str::to_string));
                    }
                }
            }
            b"IEND" => break,
            _ => {}
        }
        pos = pos + 12 + len;
    }
    c
}

/// Most bytes one byte of a zlib stream inflates to: a deflate match of 258 bytes costs
/// at least two bits (RFC 1951 §3.2.5), so no stream expands more than 1032 times.
const MAX_INFLATE_RATIO: u64 = 1032;

/// Refuse a `w` x `h` PNG whose image data cannot inflate to the filtered scanlines that
/// size needs, before the decoder allocates them: the header alone must not make a
/// small file claim gigabytes.
pub(super) fn check_data_size(bytes: &[u8], w: u32, h: u32) -> Result<()> {
    let chunks = png_chunks(bytes);
    let samples: u64 = match chunks.colour_type {
        0 | 3 => 1,
        2 => 3,
        4 => 2,
        6 => 4,
        // Invalid colour types are the decoder's to report.
        _ => return Ok(()),
    };
    let bits = w as u64 * h as u64 * samples * chunks.bit_depth.max(1) as u64;
    // The packed samples and at least one filter byte per row, interlaced or not.
    let needed = h as u64 + bits.div_ceil(8);
    let most = chunks.idat_bytes.saturating_mul(MAX_INFLATE_RATIO);
    if needed > most {
        return Err(ImageError::new(
            ErrorKind::Truncated,
            format!(
                "a {w} x {h} PNG needs {needed} bytes of scanlines, more than its {} bytes of IDAT data can hold",
                chunks.idat_bytes
            ),
            Position::Byte(chunks.first_idat.unwrap_or(bytes.len()) as u64),
        ));
    }
    Ok(())
}

/// How the samples of a PNG are to be linearised, from its chunks (module notes; PNG
/// specification §11.3.2): an HDR `cICP` is refused rather than decoded wrongly.
pub(super) fn colour(bytes: &[u8]) -> Result<FileColour> {
    let chunks = png_chunks(bytes);
    let mut transfer = Transfer::Srgb;
    let mut tag = ColourTag::Untagged;
    let mut colorimetry = Colorimetry::srgb();
    if let Some(cicp) = chunks.cicp {
        if cicp[0] != 1 || cicp[1] != 13 || cicp[2] != 0 {
            return Err(ImageError::new(
                ErrorKind::Unsupported,
                format!(
                    "PNG cICP colour primaries {} / transfer {} / matrix {} (only BT.709 with the sRGB curve, 1/13/0, is read; HDR PNGs are not)",
                    cicp[0], cicp[1], cicp[2]
                ),
                Position::None,
            ));
        }
        tag = ColourTag::Cicp;
    } else if chunks.iccp {
        tag = ColourTag::IccAssumedSrgb;
    } else if chunks.srgb {
        tag = ColourTag::Srgb;
    } else if let Some(g) = chunks.gamma {
        tag = ColourTag::Gamma;
        transfer = Transfer::Gamma(1.0 / g);
        if let Some(c) = chunks.chrm {
            let col = Colorimetry::Rgb {
                primaries: [c[0], c[1], c[2]],
                white: c[3],
            };
            if col.to_xyz_matrix().is_ok_and(|m| m.inverse().is_ok()) {
                colorimetry = col;
                if col.approx_eq(&Colorimetry::srgb()) {
                    colorimetry = Colorimetry::srgb();
                }
            }
        }
    }
    Ok(FileColour {
        bit_depth: chunks.bit_depth,
        transfer,
        tag,
        colorimetry,
        transparency: chunks.trns,
        comments: chunks.comments,
    })
}

/// `text` as Latin-1 (the encoding of `tEXt`, §11.3.3.3), if it has no NUL and no
/// character beyond U+00FF; otherwise the chunk is left out.
fn latin1(text: &str) -> Option<String> {
    text.chars()
        .all(|c| c != '\0' && (c as u32) <= 0xff)
        .then(|| text.to_string())
}

/// The PNG stream of encoder-ready samples: `channels` 1 (grey), 3 (RGB) or 4 (RGBA),
/// 8-bit or, when `sixteen`, 16-bit big-endian; tagged sRGB (perceptual intent) with
/// the recommended `gAMA` 45455 and `cHRM` of Rec. 709 / D65, a `Software` text (left
/// out when empty) and the header lines as one `Comment` text.
pub(super) fn write(
    w: u32,
    h: u32,
    channels: usize,
    sixteen: bool,
    samples: &[u8],
    header: &[String],
    software: &str,
) -> Result<Vec<u8>> {
    let fail = |e: png::EncodingError| {
        ImageError::new(
            ErrorKind::CannotEncode,
            format!("writing PNG: {e}"),
            Position::None,
        )
    };
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(match channels {
        1 => png::ColorType::Grayscale,
        3 => png::ColorType::Rgb,
        _ => png::ColorType::Rgba,
    });
    encoder.set_depth(if sixteen {
        png::BitDepth::Sixteen
    } else {
        png::BitDepth::Eight
    });
    // Fast deflate with the adaptive per-row filter choice.
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::FilterType::Sub);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    // sRGB; the encoder writes gAMA and cHRM beside it only when they are these
    // §11.3.2.5 values.
    encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    encoder.set_source_gamma(png::ScaledFloat::from_scaled(45455));
    let xy = |x: u32, y: u32| {
        (
            png::ScaledFloat::from_scaled(x),
            png::ScaledFloat::from_scaled(y),
        )
    };
    encoder.set_source_chromaticities(png::SourceChromaticities {
        white: xy(31270, 32900),
        red: xy(64000, 33000),
        green: xy(30000, 60000),
        blue: xy(15000, 6000),
    });
    if let Some(text) = latin1(software).filter(|t| !t.is_empty()) {
        encoder
            .add_text_chunk("Software".into(), text)
            .map_err(fail)?;
    }
    let comments: Vec<&str> = header
        .iter()
        .map(|l| l.as_str())
        .filter(|l| !l.is_empty() && !l.contains('\n'))
        .collect();
    if let Some(text) = latin1(&comments.join("\n")).filter(|t| !t.is_empty()) {
        encoder
            .add_text_chunk("Comment".into(), text)
            .map_err(fail)?;
    }
    let mut writer = encoder.write_header().map_err(fail)?;
    writer.write_image_data(samples).map_err(fail)?;
    writer.finish().map_err(fail)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::RADIANCE_SCALE;
    use crate::ldr::tests::{encoded, test_image};
    use crate::ldr::{decode, encode, LdrEncoding, WriteOptions};
    use crate::{Channels, Image};

    /// A 16-bit grey PNG of a grey `img` whose only chunks besides IHDR, IDAT and IEND
    /// are `chunks` (type and data; the `png` crate adds lengths and CRCs).
    fn png_with(chunks: &[(&[u8; 4], &[u8])], img: &Image) -> Vec<u8> {
        let samples = crate::ldr::srgb::quantise(img, 1, true, 1.0);
        let mut out = Vec::new();
        let mut encoder = ::png::Encoder::new(&mut out, img.width(), img.height());
        encoder.set_color(::png::ColorType::Grayscale);
        encoder.set_depth(::png::BitDepth::Sixteen);
        let mut writer = encoder.write_header().unwrap();
        for (kind, data) in chunks {
            writer
                .write_chunk(::png::chunk::ChunkType(**kind), data)
                .unwrap();
        }
        writer.write_image_data(&samples).unwrap();
        writer.finish().unwrap();
        out
    }

    #[test]
    fn png16_round_trip_is_within_one_code() {
        for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
            let img = test_image(31, 17, channels);
            let opts = WriteOptions {
                encoding: LdrEncoding::Png16,
                ..Default::default()
            };
            let bytes = encode(&img, &opts).unwrap();
            let (back, info) = decode(&bytes).unwrap();
            assert_eq!(info.bit_depth, 16);
            assert_eq!(info.tag, ColourTag::Srgb);
            assert_eq!(info.alpha, channels == Channels::Rgba);
            assert_eq!(back.channels(), channels);
            assert_eq!(back.colorimetry, Colorimetry::srgb());
            assert_eq!(back.photometric_scale, RADIANCE_SCALE);
            let c = channels.count();
            for (i, (a, b)) in img.data().iter().zip(back.data()).enumerate() {
                let alpha = channels == Channels::Rgba && i % c == 3;
                let (want, got) = if alpha {
                    (a.clamp(0.0, 1.0) as f64, *b as f64)
                } else {
                    (encoded(*a), encoded(*b))
                };
                assert!((want - got).abs() <= 1.0 / 65535.0, "{i}: {a} -> {b}");
            }
        }
    }

    #[test]
    fn png_colour_chunks_choose_the_transfer_function() {
        let img = Image::from_data(1, 1, Channels::Y, vec![0.5]).unwrap();
        let code = (Transfer::Srgb.encode(0.5) * 65535.0).round() / 65535.0;
        // gAMA alone: a pure power with exponent 1/gamma.
        let g = png_with(&[(b"gAMA", &50000u32.to_be_bytes())], &img);
        let (back, info) = decode(&g).unwrap();
        assert_eq!(info.tag, ColourTag::Gamma);
        assert_eq!(info.transfer, Transfer::Gamma(2.0));
        assert!((back.data()[0] as f64 - code * code).abs() < 1e-6);
        // gAMA + cHRM: the chromaticities are used.
        let chrm: Vec<u8> = [31270u32, 32900, 70800, 29200, 17000, 79700, 13100, 4600]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let gc = png_with(
            &[(b"gAMA", &45455u32.to_be_bytes()), (b"cHRM", &chrm)],
            &img,
        );
        let (back, _) = decode(&gc).unwrap();
        assert!(back
            .colorimetry
            .approx_eq(&Colorimetry::from_space(&candela_color::RgbSpace::rec2020())));
        // sRGB wins over gAMA; iCCP is noted and sRGB assumed; nothing means sRGB.
        let sg = png_with(&[(b"sRGB", &[0]), (b"gAMA", &50000u32.to_be_bytes())], &img);
        assert_eq!(decode(&sg).unwrap().1.tag, ColourTag::Srgb);
        let icc = png_with(&[(b"iCCP", b"x\0\0\x78\x9c\x03\0\0\0\0\x01")], &img);
        let (back, info) = decode(&icc).unwrap();
        assert_eq!(info.tag, ColourTag::IccAssumedSrgb);
        assert!((back.data()[0] as f64 - 0.5).abs() < 1e-4);
        let none = png_with(&[], &img);
        let (back, info) = decode(&none).unwrap();
        assert_eq!(info.tag, ColourTag::Untagged);
        assert!((back.data()[0] as f64 - 0.5).abs() < 1e-4);
        // HDR cICP (BT.2020 PQ) is refused; BT.709 sRGB is fine.
        let pq = png_with(&[(b"cICP", &[9, 16, 0, 1])], &img);
        assert_eq!(decode(&pq).unwrap_err().kind, ErrorKind::Unsupported);
        let sdr = png_with(&[(b"cICP", &[1, 13, 0, 1])], &img);
        assert_eq!(decode(&sdr).unwrap().1.tag, ColourTag::Cicp);
    }

    #[test]
    fn provenance_text_survives_in_png() {
        let mut img = test_image(3, 2, Channels::Rgb);
        img.header = vec!["rpict -ab 2 scene.oct".into(), "pcond -h".into()];
        let (back, _) = decode(&encode(&img, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.header, img.header);
    }
}
