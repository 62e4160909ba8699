//! Low-dynamic-range files, PNG and JPEG, through the `image` crate: read and
//! linearised, or written sRGB-encoded for the screen.
//!
//! References: W3C "Portable Network Graphics (PNG) Specification" (third edition),
//! §11.3.2 colour-space chunks (`cICP`, `iCCP`, `sRGB`, `gAMA`, `cHRM` and their
//! precedence); IEC 61966-2-1 (sRGB transfer curve and primaries); ITU-T T.81 / JFIF
//! 1.02 (JPEG; JFIF files are sRGB by convention).
//!
//! # Reading
//!
//! 8- and 16-bit PNG (grey, grey + alpha, RGB, RGBA, palette; lower bit depths are
//! expanded) and baseline/progressive JPEG. Samples are divided by 255 or 65535 and
//! linearised through the file's transfer function, chosen as the PNG specification
//! orders the chunks:
//!
//! 1. `cICP`: only BT.709 primaries with the sRGB curve (1, 13) are accepted; others
//!    (PQ, HLG, BT.2020 HDR PNGs) are refused with [`ErrorKind::Unsupported`] rather
//!    than decoded wrongly;
//! 2. `iCCP`: the profile is not interpreted; sRGB is assumed and
//!    [`LdrInfo::tag`] says [`ColourTag::IccAssumedSrgb`];
//! 3. `sRGB`: the sRGB curve;
//! 4. `gAMA` (file gamma γ, `sample = light^γ`): `light = sample^(1/γ)`, a pure power;
//!    `cHRM` next to it sets the primaries and white;
//! 5. nothing: the sRGB curve (the usual assumption for untagged files; JPEG always).
//!
//! Alpha is linear coverage, only divided by its maximum. Grey files become
//! [`Channels::Y`] (grey with alpha: grey RGBA). Colorimetry: sRGB (Rec. 709, D65)
//! unless `cHRM` said otherwise. An LDR file has no absolute scale: the photometric
//! scale is left at the Radiance default ([`RADIANCE_SCALE`], so display white
//! (1, 1, 1) reads as 179 cd/m²), exposure 1.
//!
//! # Writing
//!
//! The image is converted to linear sRGB primaries ([`Image::convert_colorimetry`]:
//! exact matrix, no white adaptation), every colour value multiplied by
//! `exposure` (× the auto-exposure factor when asked), clipped to [0, 1] (negative and
//! out-of-gamut values, NaN → 0), sRGB-encoded and rounded to 8 or 16 bits. The
//! image's own `exposure` field is not undone: the stored values are what is shown, as
//! Radiance's `ra_ppm -e`. PNG files carry `sRGB` (perceptual), with the `gAMA` 45455
//! and `cHRM` the specification recommends beside it, a `Software` and a `Comment`
//! (header lines) text chunk. JPEG is 8-bit, alpha dropped, `quality` 1–100.
//!
//! Auto exposure: the factor that maps the 99th percentile (nearest rank, over all
//! pixels) of max(R, G, B) in linear sRGB to 1.0, so that at most 1 % of the pixels
//! clip in any channel; if that percentile is 0, the largest value is used instead,
//! and for an all-black image the factor is 1. See [`auto_exposure`].
//!
//! # Modules
//!
//! * `png`: the PNG colour chunks and the PNG writer (the `png` crate);
//! * `jpeg`: the JPEG conventions and writer;
//! * `srgb`: the sRGB transfer, 8/16-bit quantisation and auto exposure both share;
//! * [`gainmap`]: gain-map JPEGs (ISO 21496-1, Adobe `hdrgm`, CIPA DC-007 MPF).
//!
//! # Gain-map JPEG
//!
//! A JPEG whose primary picture announces a gain map (ISO 21496-1 APP2, `hdrgm` XMP,
//! or an MPF second picture with gain-map metadata) decodes to HDR at the file's full
//! headroom ([`gainmap::decode_hdr`], SDR white 1.0, photometric scale the SDR white
//! in cd/m²) and [`LdrInfo::gain_map`] says so. When the gain map cannot be used
//! (truncated, unreadable metadata, absurd parameters such as gamma 0), the SDR base is
//! returned as for any JPEG, with a `gain map ignored: …` header line naming the cause.

pub mod gainmap;
mod jpeg;
mod png;
mod srgb;

pub use srgb::{auto_exposure, Srgb8};

use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};

use candela_color::Transfer;
use image::ImageFormat;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image, RADIANCE_SCALE};

/// Percentile of max(R, G, B) that auto exposure maps to display white.
pub const AUTO_EXPOSURE_PERCENTILE: f64 = 0.99;

/// Default JPEG quality.
pub const DEFAULT_JPEG_QUALITY: u8 = 90;

/// Which LDR container.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LdrFormat {
    /// PNG.
    Png,
    /// JPEG (JFIF / EXIF).
    Jpeg,
}

/// How a file's transfer function was determined (see the module notes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColourTag {
    /// A `cICP` chunk (BT.709 primaries, sRGB curve).
    Cicp,
    /// An `iCCP` profile that was not interpreted; sRGB assumed.
    IccAssumedSrgb,
    /// An `sRGB` chunk.
    Srgb,
    /// A `gAMA` chunk (with or without `cHRM`).
    Gamma,
    /// No colour information (or a JPEG): sRGB assumed.
    Untagged,
}

/// What an LDR file was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LdrInfo {
    /// PNG or JPEG.
    pub format: LdrFormat,
    /// Bits per sample in the file (PNG IHDR; 8 for JPEG).
    pub bit_depth: u8,
    /// The transfer function the samples were linearised with.
    pub transfer: Transfer,
    /// Where it came from.
    pub tag: ColourTag,
    /// Whether the file had an alpha channel (or a transparent palette).
    pub alpha: bool,
    /// The gain map the picture was reconstructed with (gain-map JPEG only).
    pub gain_map: Option<gainmap::GainMapInfo>,
}

/// The encoding to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LdrEncoding {
    /// 8-bit sRGB PNG.
    Png8,
    /// 16-bit sRGB PNG.
    Png16,
    /// 8-bit sRGB JPEG (baseline, 4:2:0 as the `image` crate encodes).
    Jpeg,
}

/// Options for writing PNG or JPEG.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteOptions {
    /// Container and bit depth.
    pub encoding: LdrEncoding,
    /// Multiplier applied to every colour value (after auto exposure, if any).
    pub exposure: f64,
    /// Scale first so the 99th percentile of max(R, G, B) becomes 1 (module notes).
    pub auto_exposure: bool,
    /// JPEG quality, 1 (smallest) to 100 (best).
    pub quality: u8,
    /// PNG `Software` text (left out when empty).
    pub software: String,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            encoding: LdrEncoding::Png8,
            exposure: 1.0,
            auto_exposure: false,
            quality: DEFAULT_JPEG_QUALITY,
            software: format!("candela {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// Whether `bytes` start like a PNG or a JPEG, and which.
pub fn detect(bytes: &[u8]) -> Option<LdrFormat> {
    if bytes.starts_with(&png::SIGNATURE) {
        Some(LdrFormat::Png)
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some(LdrFormat::Jpeg)
    } else {
        None
    }
}

/// Whether `bytes` start like a PNG or a JPEG.
pub fn sniff(bytes: &[u8]) -> bool {
    detect(bytes).is_some()
}

/// How a file's samples are to be linearised, and what else its colour and text
/// chunks said.
struct FileColour {
    /// Bits per sample in the file.
    bit_depth: u8,
    /// The transfer function to linearise with.
    transfer: Transfer,
    /// Where it came from.
    tag: ColourTag,
    /// Primaries and white.
    colorimetry: Colorimetry,
    /// A `tRNS` chunk (transparency without an alpha channel).
    transparency: bool,
    /// `Comment` text lines.
    comments: Vec<String>,
}

/// Turn an `image` crate error into an image error.
fn wrap(e: image::ImageError, what: &str) -> ImageError {
    use image::ImageError as E;
    let text = e.to_string();
    let eof = {
        let t = text.to_ascii_lowercase();
        t.contains("eof") || t.contains("end of file") || t.contains("unexpected end")
    };
    let kind = match &e {
        E::Unsupported(_) => ErrorKind::Unsupported,
        E::Limits(_) => ErrorKind::BadDimensions,
        E::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => ErrorKind::Truncated,
        E::Encoding(_) | E::Parameter(_) if what.starts_with("writing") => ErrorKind::CannotEncode,
        _ if eof => ErrorKind::Truncated,
        _ => ErrorKind::Malformed,
    };
    ImageError::new(kind, format!("{what}: {text}"), Position::None)
}

/// Read a PNG or JPEG from bytes, linearised through the transfer function the PNG
/// colour chunks name (PNG specification §11.3.2; IEC 61966-2-1 sRGB otherwise, and
/// always for JFIF JPEG); see the module notes.
pub fn decode(bytes: &[u8]) -> Result<(Image, LdrInfo)> {
    let Some(format) = detect(bytes) else {
        return Err(ImageError::new(
            ErrorKind::BadMagic,
            "neither a PNG (89 'PNG' 0d 0a 1a 0a) nor a JPEG (ff d8 ff)",
            Position::Byte(0),
        ));
    };
    catch_unwind(AssertUnwindSafe(|| decode_inner(bytes, format))).unwrap_or_else(|_| {
        Err(ImageError::new(
            ErrorKind::Malformed,
            "the PNG/JPEG decoder failed on malformed data",
            Position::None,
        ))
    })
}

/// Refuse a PNG or JPEG whose header claims `w` x `h` pixels that its data cannot hold
/// (the bounds of the `png` and `jpeg` modules: deflate's largest expansion, one bit per
/// coded block), before a decoder allocates the picture; other bytes pass. For readers
/// of PNG and JPEG files that decode through the `image` crate themselves.
pub fn check_data_size(bytes: &[u8], w: u32, h: u32) -> Result<()> {
    match detect(bytes) {
        Some(LdrFormat::Png) => png::check_data_size(bytes, w, h),
        Some(LdrFormat::Jpeg) => jpeg::check_data_size(bytes, w, h),
        None => Ok(()),
    }
}

fn decode_inner(bytes: &[u8], format: LdrFormat) -> Result<(Image, LdrInfo)> {
    let mut note = None;
    if format == LdrFormat::Jpeg {
        let found = gainmap::parse(bytes).and_then(|f| match f {
            Some(f) => gainmap::decode_file(&f, None).map(Some),
            None => Ok(None),
        });
        match found {
            Ok(Some((img, info))) => {
                return Ok((
                    img,
                    LdrInfo {
                        format,
                        bit_depth: 8,
                        transfer: Transfer::Srgb,
                        tag: ColourTag::Untagged,
                        alpha: false,
                        gain_map: Some(info),
                    },
                ))
            }
            Ok(None) => {}
            Err(e) => note = Some(format!("gain map ignored: {e}")),
        }
    }
    let (image_format, name) = match format {
        LdrFormat::Png => (ImageFormat::Png, "PNG"),
        LdrFormat::Jpeg => (ImageFormat::Jpeg, "JPEG"),
    };
    // The header first: refuse absurd sizes before the decoder allocates.
    let (w, h) = image::io::Reader::with_format(Cursor::new(bytes), image_format)
        .into_dimensions()
        .map_err(|e| wrap(e, &format!("{name} header")))?;
    check_dimensions(w as u64, h as u64, Position::None)?;
    check_data_size(bytes, w, h)?;
    let mut reader = image::io::Reader::with_format(Cursor::new(bytes), image_format);
    let mut limits = image::io::Limits::default();
    limits.max_image_width = Some(w);
    limits.max_image_height = Some(h);
    limits.max_alloc = Some(w as u64 * h as u64 * 8 + (64 << 20));
    reader.limits(limits);
    let decoded = reader
        .decode()
        .map_err(|e| wrap(e, &format!("{name} data")))?;

    let colour = match format {
        LdrFormat::Jpeg => jpeg::colour(),
        LdrFormat::Png => png::colour(bytes)?,
    };
    let alpha = decoded.color().has_alpha() || colour.transparency;
    let (channels, values) = srgb::linearise(decoded, colour.transfer)?;
    let mut img = Image::from_data(w, h, channels, values)?;
    img.colorimetry = colour.colorimetry;
    img.photometric_scale = RADIANCE_SCALE;
    img.exposure = 1.0;
    img.header = colour.comments;
    img.header.extend(note);
    Ok((
        img,
        LdrInfo {
            format,
            bit_depth: colour.bit_depth,
            transfer: colour.transfer,
            tag: colour.tag,
            alpha,
            gain_map: None,
        },
    ))
}

/// An 8-bit picture already encoded with the sRGB curve (interleaved, top row first),
/// for writing as PNG or JPEG without a float picture in between.
#[derive(Debug, Clone)]
pub struct Codes8 {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Channels: grey, RGB or RGBA (alpha is linear coverage, as 8-bit).
    pub channels: Channels,
    /// `width · height · channels` codes.
    pub data: Vec<u8>,
    /// Header lines, written as a PNG `Comment` (as [`encode`] does).
    pub header: Vec<String>,
}

/// Encode an image as an sRGB PNG (with the `sRGB`, `gAMA`, `cHRM` chunks of PNG
/// specification §11.3.2) or a baseline JFIF JPEG (ITU-T T.81), values encoded with
/// the IEC 61966-2-1 curve; see the module notes.
pub fn encode(img: &Image, options: &WriteOptions) -> Result<Vec<u8>> {
    let bad = |m: String| ImageError::new(ErrorKind::CannotEncode, m, Position::None);
    if !(options.exposure.is_finite() && options.exposure > 0.0) {
        return Err(bad(format!(
            "exposure multiplier {} must be positive and finite",
            options.exposure
        )));
    }
    jpeg::check_jpeg(img.width(), img.height(), options)?;
    let lin = srgb::in_srgb(img)?;
    let k = options.exposure
        * if options.auto_exposure {
            srgb::auto_factor(&lin)
        } else {
            1.0
        };
    let (w, h) = (img.width(), img.height());
    let c_out = match (img.channels(), options.encoding) {
        (Channels::Y, _) => 1,
        (Channels::Rgba, LdrEncoding::Png8 | LdrEncoding::Png16) => 4,
        _ => 3,
    };
    let sixteen = options.encoding == LdrEncoding::Png16;
    let bytes = srgb::quantise(&lin, c_out, sixteen, k);
    container(w, h, c_out, sixteen, &bytes, &img.header, options)
}

/// Encode 8-bit sRGB codes as PNG or JPEG (`options.encoding` must not be 16-bit PNG;
/// exposure and auto exposure do not apply to codes).
pub fn encode_codes(codes: &Codes8, options: &WriteOptions) -> Result<Vec<u8>> {
    let bad = |m: String| ImageError::new(ErrorKind::CannotEncode, m, Position::None);
    if options.encoding == LdrEncoding::Png16 {
        return Err(bad("8-bit codes cannot be written as a 16-bit PNG".into()));
    }
    let c = codes.channels.count();
    let n = codes.width as usize * codes.height as usize * c;
    if codes.data.len() != n {
        return Err(bad(format!(
            "{} codes for a {} x {} picture of {c} channels",
            codes.data.len(),
            codes.width,
            codes.height
        )));
    }
    if codes.channels == Channels::Rgba && options.encoding == LdrEncoding::Jpeg {
        return Err(bad("JPEG has no alpha channel".into()));
    }
    jpeg::check_jpeg(codes.width, codes.height, options)?;
    container(
        codes.width,
        codes.height,
        c,
        false,
        &codes.data,
        &codes.header,
        options,
    )
}

/// The PNG or JPEG stream of encoder-ready samples (`c_out` channels, 16-bit samples
/// big-endian when `sixteen`).
fn container(
    w: u32,
    h: u32,
    c_out: usize,
    sixteen: bool,
    bytes: &[u8],
    header: &[String],
    options: &WriteOptions,
) -> Result<Vec<u8>> {
    match options.encoding {
        LdrEncoding::Jpeg => jpeg::write(w, h, c_out, bytes, options),
        LdrEncoding::Png8 | LdrEncoding::Png16 => {
            png::write(w, h, c_out, sixteen, bytes, header, &options.software)
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Linear sRGB values covering 0..1 and a little beyond.
    pub(in crate::ldr) fn test_image(w: u32, h: u32, channels: Channels) -> Image {
        let n = (w * h) as usize * channels.count();
        let data = (0..n)
            .map(|i| ((i * 7919) % 1000) as f32 / 990.0 - 0.005)
            .collect();
        let mut img = Image::from_data(w, h, channels, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        img
    }

    pub(in crate::ldr) fn encoded(v: f32) -> f64 {
        Transfer::Srgb.encode((v as f64).clamp(0.0, 1.0))
    }

    #[test]
    fn hostile_inputs_are_errors() {
        assert_eq!(decode(b"GIF89a").unwrap_err().kind, ErrorKind::BadMagic);
        assert_eq!(decode(b"").unwrap_err().kind, ErrorKind::BadMagic);
        for enc in [LdrEncoding::Png8, LdrEncoding::Jpeg] {
            let opts = WriteOptions {
                encoding: enc,
                ..Default::default()
            };
            let good = encode(&test_image(19, 13, Channels::Rgb), &opts).unwrap();
            for cut in (0..good.len()).step_by(7) {
                assert!(decode(&good[..cut]).is_err(), "{enc:?} cut {cut}");
            }
        }
        // A PNG header announcing 2^20 x 2^20 is refused before decoding.
        let mut huge = Vec::new();
        let mut encoder = ::png::Encoder::new(&mut huge, 1 << 20, 1 << 20);
        encoder.set_color(::png::ColorType::Rgb);
        let mut writer = encoder.write_header().unwrap();
        writer.write_chunk(::png::chunk::IDAT, &[]).unwrap();
        drop(writer);
        assert_eq!(decode(&huge).unwrap_err().kind, ErrorKind::BadDimensions);
    }

    /// Fixed seed: the same mutations on every run.
    const SEED: u64 = 0x1d7_2026;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 300,
            failure_persistence: None,
            rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
            rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
            ..Default::default()
        })]
        #[test]
        fn mutated_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..16, jpeg in proptest::bool::ANY) {
            let opts = WriteOptions {
                encoding: if jpeg { LdrEncoding::Jpeg } else { LdrEncoding::Png16 },
                ..Default::default()
            };
            let good = encode(&test_image(9, 6, Channels::Rgba), &opts).unwrap();
            crate::test_support::for_each_mutant(&good, seed, flips, |b| {
                let _ = decode(b);
            });
        }
    }
}
