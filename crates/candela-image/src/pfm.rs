//! Portable float maps (`.pfm`): `PF` colour and `Pf` grey, 32-bit IEEE floats, rows
//! stored bottom-to-top.
//!
//! Reference: the Netpbm "PFM Format Description" (pfm(5)), which follows Debevec's
//! HDRShop format. A header of three whitespace-terminated "lines" — the identifier
//! (`PF` / `Pf`), `width height`, and the scale/endianness number — is followed by the
//! raster: `height` rows of `width` pixels of 3 (or 1) floats, the bottom row first,
//! left to right. A negative number means little-endian samples, a positive one
//! big-endian.
//!
//! # Mapping
//!
//! * Scale: pfm(5) says the absolute value "tells the units of the samples": the
//!   physical value is sample × |scale|. Samples are kept as stored (as pfstools,
//!   OpenCV and imageio read them) and |scale| becomes the exposure:
//!   `Image::exposure = 1 / |scale|`, so that sample / exposure = sample × |scale|
//!   exactly as for a Radiance EXPOSURE. Writing stores `|scale| = 1 / exposure`
//!   (1.0 for an unexposed image). [`PfmInfo::scale`] keeps the number as read.
//! * Colorimetry: PFM says nothing; the files in circulation (HDRShop, pbrt, Mitsuba,
//!   OpenCV) hold linear Rec. 709 / sRGB primaries with a D65 white, so that is what
//!   reading assumes. Writing stores the values unchanged, as pvalue, pfstools, OpenCV,
//!   imageio and OpenImageIO do: a Radiance picture keeps its numbers. Converting is
//!   an explicit request ([`WriteOptions::convert_to_srgb`], `candela convert
//!   --primaries srgb`).
//! * Photometric scale: PFM has none; reading leaves the Radiance default
//!   ([`RADIANCE_SCALE`], 179 cd/m² per unit Y).
//! * Alpha is not representable and is dropped on writing; grey images are `Pf`.
//!
//! # Tolerance
//!
//! Tokens may be separated by any whitespace (some writers put width and height on
//! two lines); exactly one whitespace byte ends the scale token, then the raster
//! starts. Bytes after the raster are ignored.

use rayon::prelude::*;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image, RADIANCE_SCALE};

/// Longest header token accepted (digits of a size, characters of the scale).
const MAX_TOKEN: usize = 64;

/// Byte order of the raster.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endian {
    /// Negative scale number.
    Little,
    /// Positive scale number.
    Big,
}

/// What a PFM header said.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PfmInfo {
    /// Raster byte order.
    pub endian: Endian,
    /// |scale| as stored (the image's exposure is its reciprocal).
    pub scale: f64,
    /// `Pf` (grey) rather than `PF` (colour).
    pub grey: bool,
}

/// Options for writing a PFM.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// Raster byte order; little-endian by default (every current machine's order).
    pub endian: Endian,
    /// Convert RGB/XYZ images to linear sRGB primaries first (with the white handling
    /// of [`Image::convert_colorimetry`]: neutrals stay neutral). False by default: the
    /// values are written as they are, whatever their primaries.
    pub convert_to_srgb: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            endian: Endian::Little,
            convert_to_srgb: false,
        }
    }
}

/// Whether `bytes` start like a PFM (`PF` or `Pf` and a whitespace byte).
pub fn sniff(bytes: &[u8]) -> bool {
    bytes.len() >= 3
        && bytes[0] == b'P'
        && (bytes[1] == b'F' || bytes[1] == b'f')
        && bytes[2].is_ascii_whitespace()
}

/// A header token and the byte offset where it starts.
fn token<'a>(bytes: &'a [u8], pos: &mut usize, what: &str) -> Result<(&'a str, usize)> {
    while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
        if *pos - start > MAX_TOKEN {
            return Err(ImageError::malformed(
                format!("PFM {what} is longer than {MAX_TOKEN} characters"),
                Position::Byte(start as u64),
            ));
        }
    }
    if *pos >= bytes.len() {
        // A token must be followed by its whitespace byte.
        return Err(ImageError::truncated(
            &format!("the PFM header ({what})"),
            bytes.len() as u64,
        ));
    }
    let text = std::str::from_utf8(&bytes[start..*pos]).map_err(|_| {
        ImageError::malformed(
            format!("PFM {what} is not text"),
            Position::Byte(start as u64),
        )
    })?;
    Ok((text, start))
}

/// Parse a positive decimal size.
fn size(text: &str, at: usize, what: &str) -> Result<u64> {
    if text.is_empty() || !text.bytes().all(|b| b.is_ascii_digit()) {
        return Err(ImageError::malformed(
            format!("PFM {what} '{text}' is not a positive decimal integer"),
            Position::Byte(at as u64),
        ));
    }
    // Up to 64 digits: saturate instead of overflowing, the limit check refuses it.
    Ok(text.parse::<u64>().unwrap_or(u64::MAX))
}

/// Read a PFM from bytes (Netpbm pfm(5): header of identifier, size and
/// scale/endianness, then the raster bottom row first).
pub fn decode(bytes: &[u8]) -> Result<(Image, PfmInfo)> {
    if !sniff(bytes) {
        return Err(ImageError::new(
            ErrorKind::BadMagic,
            "not a PFM (no 'PF' or 'Pf' identifier line)",
            Position::Byte(0),
        ));
    }
    let grey = bytes[1] == b'f';
    let mut pos = 2;
    let (w_text, w_at) = token(bytes, &mut pos, "width")?;
    let width = size(w_text, w_at, "width")?;
    let (h_text, h_at) = token(bytes, &mut pos, "height")?;
    let height = size(h_text, h_at, "height")?;
    check_dimensions(width, height, Position::Byte(w_at as u64))?;
    let (s_text, s_at) = token(bytes, &mut pos, "scale")?;
    let scale: f64 = s_text
        .parse()
        .ok()
        .filter(|s: &f64| s.is_finite() && *s != 0.0)
        .ok_or_else(|| {
            ImageError::malformed(
                format!("PFM scale '{s_text}' is not a finite nonzero number"),
                Position::Byte(s_at as u64),
            )
        })?;
    let endian = if scale < 0.0 {
        Endian::Little
    } else {
        Endian::Big
    };
    let start = pos + 1; // the single whitespace byte after the scale
    let (w, h) = (width as usize, height as usize);
    let channels = if grey { Channels::Y } else { Channels::Rgb };
    let c = channels.count();
    let row_bytes = w * c * 4;
    let need = row_bytes * h;
    let have = bytes.len() - start;
    if have < need {
        let row = have / row_bytes;
        return Err(ImageError::new(
            ErrorKind::Truncated,
            format!(
                "PFM raster ends after {have} of {need} bytes (inside file row {row}, counted from the bottom)"
            ),
            Position::Byte(bytes.len() as u64),
        ));
    }
    let raster = &bytes[start..start + need];
    let mut data = crate::image::pixel_buffer(w * h * c);
    data.par_chunks_mut(w * c).enumerate().for_each(|(y, row)| {
        // Image row y (top-down) is file row h - 1 - y (bottom-up).
        let src = &raster[(h - 1 - y) * row_bytes..(h - y) * row_bytes];
        for (v, b) in row.iter_mut().zip(src.chunks_exact(4)) {
            let b = [b[0], b[1], b[2], b[3]];
            *v = match endian {
                Endian::Little => f32::from_le_bytes(b),
                Endian::Big => f32::from_be_bytes(b),
            };
        }
    });
    let mut img = Image::from_data(width as u32, height as u32, channels, data)?;
    img.colorimetry = Colorimetry::srgb();
    img.photometric_scale = RADIANCE_SCALE;
    img.exposure = 1.0 / scale.abs();
    Ok((
        img,
        PfmInfo {
            endian,
            scale: scale.abs(),
            grey,
        },
    ))
}

/// Encode an image as a PFM (Netpbm pfm(5)): `PF` for RGB(A) (alpha dropped), `Pf`
/// for grey, each header line ended by a newline, rows bottom-to-top, the scale number
/// `±1/exposure` (negative for little-endian).
pub fn encode(img: &Image, options: &WriteOptions) -> Result<Vec<u8>> {
    let converted;
    let img = if options.convert_to_srgb
        && img.channels() != Channels::Y
        && !img.colorimetry.approx_eq(&Colorimetry::srgb())
    {
        let mut c = img.clone();
        c.convert_colorimetry(Colorimetry::srgb())?;
        converted = c;
        &converted
    } else {
        img
    };
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (id, c_out) = match img.channels() {
        Channels::Y => ("Pf", 1),
        _ => ("PF", 3),
    };
    let scale = if img.exposure.is_finite() && img.exposure > 0.0 {
        1.0 / img.exposure
    } else {
        1.0
    };
    let signed = match options.endian {
        Endian::Little => -scale,
        Endian::Big => scale,
    };
    let header = format!("{id}\n{w} {h}\n{signed:?}\n");
    let row_bytes = w * c_out * 4;
    let mut out = Vec::with_capacity(header.len() + row_bytes * h);
    out.extend_from_slice(header.as_bytes());
    let start = out.len();
    out.resize(start + row_bytes * h, 0);
    let c_in = img.channels().count();
    out[start..]
        .par_chunks_mut(row_bytes)
        .enumerate()
        .for_each(|(r, dst)| {
            // File row r (bottom-up) is image row h - 1 - r.
            let src = img.row((h - 1 - r) as u32);
            for (px, d) in src.chunks_exact(c_in).zip(dst.chunks_exact_mut(c_out * 4)) {
                for (k, b) in d.chunks_exact_mut(4).enumerate() {
                    let v = px[k];
                    b.copy_from_slice(&match options.endian {
                        Endian::Little => v.to_le_bytes(),
                        Endian::Big => v.to_be_bytes(),
                    });
                }
            }
        });
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_image(w: u32, h: u32, channels: Channels) -> Image {
        let n = (w * h) as usize * channels.count();
        let data = (0..n)
            .map(|i| {
                let s = if i % 5 == 2 { -1.0 } else { 1.0 };
                s * (i as f32 + 0.25) * 10f32.powi((i % 9) as i32 - 4)
            })
            .collect();
        let mut img = Image::from_data(w, h, channels, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        img
    }

    #[test]
    fn round_trip_is_exact_in_both_byte_orders() {
        for channels in [Channels::Rgb, Channels::Y] {
            let img = test_image(17, 9, channels);
            for endian in [Endian::Little, Endian::Big] {
                let opts = WriteOptions {
                    endian,
                    ..Default::default()
                };
                let bytes = encode(&img, &opts).unwrap();
                let (back, info) = decode(&bytes).unwrap();
                assert_eq!(info.endian, endian);
                assert_eq!(info.grey, channels == Channels::Y);
                assert_eq!(back.channels(), channels);
                assert_eq!(back.data(), img.data(), "{channels:?} {endian:?}");
                assert_eq!(back.colorimetry, Colorimetry::srgb());
                assert_eq!(back.photometric_scale, RADIANCE_SCALE);
            }
        }
        // Specials survive too.
        let img = Image::from_data(
            3,
            1,
            Channels::Y,
            vec![f32::INFINITY, -0.0, f32::MIN_POSITIVE],
        )
        .unwrap();
        let (back, _) = decode(&encode(&img, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.data()[0], f32::INFINITY);
        assert!(back.data()[1] == 0.0 && back.data()[1].is_sign_negative());
        assert_eq!(back.data()[2], f32::MIN_POSITIVE);
    }

    #[test]
    fn header_and_orientation_are_as_specified() {
        // 2 x 2 grey, little-endian: the first raster row is the image's bottom row.
        let img = Image::from_data(2, 2, Channels::Y, vec![1.0, 2.0, 3.0, 4.0]).unwrap();
        let bytes = encode(&img, &WriteOptions::default()).unwrap();
        let head = b"Pf\n2 2\n-1.0\n";
        assert_eq!(&bytes[..head.len()], head);
        let floats: Vec<f32> = bytes[head.len()..]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        assert_eq!(floats, [3.0, 4.0, 1.0, 2.0]);
        // Big-endian colour file written by hand, bottom row first.
        let mut file = b"PF\n1   2\n2.0\n".to_vec();
        for v in [0.5f32, 0.25, 0.125, 8.0, 16.0, 32.0] {
            file.extend_from_slice(&v.to_be_bytes());
        }
        let (img, info) = decode(&file).unwrap();
        assert_eq!(info.endian, Endian::Big);
        assert_eq!(info.scale, 2.0);
        assert_eq!(img.rgb(0, 0), [8.0, 16.0, 32.0]);
        assert_eq!(img.rgb(0, 1), [0.5, 0.25, 0.125]);
        // |scale| is the unit: exposure = 1/|scale|, written back as its reciprocal.
        assert_eq!(img.exposure, 0.5);
        let again = encode(&img, &WriteOptions::default()).unwrap();
        assert!(again.starts_with(b"PF\n1 2\n-2.0\n"));
        // Width and height on separate lines, CRLF-ish whitespace between tokens.
        let mut file = b"Pf\r\n1\n1\n-1\n".to_vec();
        file.extend_from_slice(&7.5f32.to_le_bytes());
        assert_eq!(decode(&file).unwrap().0.data(), &[7.5]);
    }

    #[test]
    fn values_are_written_unchanged_unless_conversion_is_asked_for() {
        let mut img = test_image(4, 3, Channels::Rgba);
        img.colorimetry = Colorimetry::radiance();
        let (back, _) = decode(&encode(&img, &WriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.channels(), Channels::Rgb);
        for y in 0..3 {
            for x in 0..4 {
                assert_eq!(back.rgb(x, y), img.rgb(x, y));
            }
        }
        let to_srgb = WriteOptions {
            convert_to_srgb: true,
            ..Default::default()
        };
        let (back, _) = decode(&encode(&img, &to_srgb).unwrap()).unwrap();
        let mut want = img.clone();
        want.convert_colorimetry(Colorimetry::srgb()).unwrap();
        assert_eq!(back.rgb(1, 2), want.rgb(1, 2));
        assert_ne!(back.rgb(1, 2), img.rgb(1, 2));
    }

    #[test]
    fn hostile_headers_are_errors_naming_the_place() {
        let kind = |b: &[u8]| decode(b).unwrap_err().kind;
        assert_eq!(kind(b"P6\n1 1\n255\n"), ErrorKind::BadMagic);
        assert_eq!(kind(b"PFX\n1 1\n-1\n"), ErrorKind::BadMagic);
        assert_eq!(kind(b""), ErrorKind::BadMagic);
        let e = decode(b"PF\nten 1\n-1\n").unwrap_err();
        assert_eq!(e.kind, ErrorKind::Malformed);
        assert_eq!(e.position, Position::Byte(3));
        assert!(e.to_string().contains("width 'ten'"), "{e}");
        assert_eq!(kind(b"PF\n-1 1\n-1\n"), ErrorKind::Malformed);
        assert_eq!(kind(b"PF\n1.5 1\n-1\n"), ErrorKind::Malformed);
        assert_eq!(kind(b"PF\n0 1\n-1\n"), ErrorKind::BadDimensions);
        assert_eq!(kind(b"PF\n100000 100000\n-1\n"), ErrorKind::BadDimensions);
        assert_eq!(
            kind(b"PF\n99999999999999999999999 1\n-1\n"),
            ErrorKind::BadDimensions
        );
        let long = format!("PF\n{} 1\n-1\n", "9".repeat(100));
        assert_eq!(kind(long.as_bytes()), ErrorKind::Malformed);
        assert_eq!(kind(b"PF\n1 1\n0\n"), ErrorKind::Malformed);
        assert_eq!(kind(b"PF\n1 1\nnan\n"), ErrorKind::Malformed);
        assert_eq!(kind(b"PF\n1 1\ninf\n"), ErrorKind::Malformed);
        assert_eq!(kind(b"PF\n1 1\n-x\n"), ErrorKind::Malformed);
        assert_eq!(kind(b"PF\n1 1"), ErrorKind::Truncated);
        assert_eq!(kind(b"PF\n1 1\n-1"), ErrorKind::Truncated);
        let e = decode(b"PF\n2 2\n-1\n\0\0\0\0").unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
        assert!(e.to_string().contains("4 of 48 bytes"), "{e}");
        let good = encode(&test_image(5, 4, Channels::Rgb), &WriteOptions::default()).unwrap();
        for cut in 0..good.len() {
            assert!(decode(&good[..cut]).is_err(), "cut {cut}");
        }
    }

    /// Fixed seed: the same mutations on every run.
    const SEED: u64 = 0x0f70_2026;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 400,
            failure_persistence: None,
            rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
            rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
            ..Default::default()
        })]
        #[test]
        fn mutated_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..12) {
            let good = encode(&test_image(7, 3, Channels::Rgb), &WriteOptions::default()).unwrap();
            let mut bytes = good.clone();
            let mut s = seed;
            for _ in 0..flips {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                // Mostly the header, where the parsing is.
                let i = if s % 4 == 0 { (s >> 33) as usize % bytes.len() } else { (s >> 33) as usize % 16 };
                bytes[i] = (s >> 17) as u8;
            }
            let _ = decode(&bytes);
            let _ = decode(&bytes[..(seed as usize) % bytes.len()]);
        }
    }
}
