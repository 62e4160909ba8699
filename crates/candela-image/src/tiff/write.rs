//! The TIFF writer: a classic little- or big-endian TIFF 6.0 file (Section 2) with one
//! image directory, contiguous strips (Section 3), the LogLuv encodings of seed App. E
//! as libtiff's SGILOG codec writes them with SGILOGENCODE_NODITHER, or float / integer
//! samples (Section 19), uncompressed or LZW / Deflate compressed after a predictor
//! (Section 14; Adobe TIFF Technical Note 3 for floats), and the tags that carry the
//! image's colorimetry (Section 20), calibration (StoNits) and provenance
//! (ImageDescription).
//!
//! Layout: the 8-byte header, the strips, the directory (entries sorted by tag), then the
//! values that do not fit an entry.

use rayon::prelude::*;

use super::codec::{self, Codec};
use super::ifd::*;
use super::predictor;
use super::sgilog;
use super::{ByteOrder, Compression, TiffEncoding, TiffWriteOptions};
use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{Channels, Colorimetry, Image};

/// Raw row bytes per strip the writer aims for when no rows-per-strip is given.
const TARGET_STRIP_BYTES: usize = 64 * 1024;

/// A tag to write: its type, count and value bytes in the file's byte order.
pub(super) struct TagOut {
    /// Tag number.
    pub(super) tag: u16,
    /// Field type.
    pub(super) typ: u16,
    /// Number of values.
    pub(super) count: u32,
    /// The values' bytes.
    pub(super) bytes: Vec<u8>,
}

/// Byte-order-aware builders for tag values and samples.
#[derive(Clone, Copy)]
pub(super) struct Writer {
    /// Big-endian (`MM`) byte order.
    pub(super) big: bool,
}

impl Writer {
    pub(super) fn u16(&self, v: u16) -> [u8; 2] {
        if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    }

    pub(super) fn u32(&self, v: u32) -> [u8; 4] {
        if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    }

    pub(super) fn shorts(&self, tag: u16, v: &[u16]) -> TagOut {
        TagOut {
            tag,
            typ: TYPE_SHORT,
            count: v.len() as u32,
            bytes: v.iter().flat_map(|&x| self.u16(x)).collect(),
        }
    }

    pub(super) fn longs(&self, tag: u16, v: &[u32]) -> TagOut {
        TagOut {
            tag,
            typ: TYPE_LONG,
            count: v.len() as u32,
            bytes: v.iter().flat_map(|&x| self.u32(x)).collect(),
        }
    }

    /// RATIONAL values, or SRATIONAL when one is negative.
    pub(super) fn rationals(&self, tag: u16, v: &[f64]) -> TagOut {
        let signed = v.iter().any(|&x| x < 0.0);
        let mut bytes = Vec::with_capacity(8 * v.len());
        for &x in v {
            let (n, d) = rational(x, signed);
            bytes.extend_from_slice(&self.u32(n));
            bytes.extend_from_slice(&self.u32(d));
        }
        TagOut {
            tag,
            typ: if signed {
                TYPE_SRATIONAL
            } else {
                TYPE_RATIONAL
            },
            count: v.len() as u32,
            bytes,
        }
    }

    pub(super) fn ascii(&self, tag: u16, s: &str) -> TagOut {
        let mut bytes: Vec<u8> = s.bytes().filter(|&b| b != 0).collect();
        bytes.push(0);
        TagOut {
            tag,
            typ: TYPE_ASCII,
            count: bytes.len() as u32,
            bytes,
        }
    }

    pub(super) fn double(&self, tag: u16, v: f64) -> TagOut {
        let b = v.to_bits();
        TagOut {
            tag,
            typ: TYPE_DOUBLE,
            count: 1,
            bytes: if self.big {
                b.to_be_bytes().to_vec()
            } else {
                b.to_le_bytes().to_vec()
            },
        }
    }
}

/// The closest fraction n/d to `x` with d up to 10^6 (continued fractions), as the bit
/// patterns of a RATIONAL (or SRATIONAL when `signed`).
fn rational(x: f64, signed: bool) -> (u32, u32) {
    let limit = if signed {
        i32::MAX as f64
    } else {
        u32::MAX as f64
    };
    let neg = x < 0.0;
    let a = x.abs();
    if !a.is_finite() || a >= limit {
        let n = if a.is_finite() { limit as u32 } else { 0 };
        return if neg {
            ((-(n as i64)) as u32, 1)
        } else {
            (n, 1)
        };
    }
    // Convergents h/k of the continued fraction of a.
    let (mut h0, mut h1, mut k0, mut k1) = (0f64, 1f64, 1f64, 0f64);
    let mut t = a;
    let (mut n, mut d) = (a.round(), 1f64);
    for _ in 0..40 {
        let q = t.floor();
        let h2 = q * h1 + h0;
        let k2 = q * k1 + k0;
        if k2 > 1e6 || h2 > limit {
            break;
        }
        (n, d) = (h2, k2);
        if (h2 / k2 - a).abs() <= a * 1e-12 {
            break;
        }
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        let f = t - q;
        if f < 1e-12 {
            break;
        }
        t = 1.0 / f;
    }
    let n = n as u64;
    if neg {
        ((-(n as i64)) as u32, d as u32)
    } else {
        (n as u32, d as u32)
    }
}

/// Write an image as TIFF (App. E for the LogLuv encodings). RGB images are converted to
/// XYZ for LogLuv (exact matrix, no white adaptation) and grey images become X = Y = Z;
/// LogL16 stores the luminance of colour images. Alpha is kept by Float32, Uint16 and
/// Uint8 (as unassociated alpha) and dropped by the LogLuv encodings. Integer encodings
/// clamp to 0..1. Samples may be LZW (TIFF 6.0 Section 13) or Deflate compressed, then
/// with predictor 3 for floats (Adobe TIFF Technical Note 3) and 2 for integers
/// (Section 14). StoNits is written as cd/m² per unit of the stored values (the image's
/// photometric scale over its exposure), so absolute luminance survives; image header
/// lines and the view go into ImageDescription, the pixel aspect into the resolutions.
pub fn encode(img: &Image, opts: &TiffWriteOptions) -> Result<Vec<u8>> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let wr = Writer {
        big: opts.byte_order == ByteOrder::BigEndian,
    };
    // Pixel values to store, channels per pixel, and how.
    enum Src {
        /// XYZ made row by row: from grey, from XYZ as stored, or through a matrix.
        Xyz(Option<candela_color::Mat3>),
        Grey(Vec<f32>),
        /// The image's own samples, this many per pixel.
        Samples(usize),
    }
    let enc = opts.encoding;
    let src = match enc {
        TiffEncoding::LogLuv32 | TiffEncoding::LogLuv24 => {
            let to_xyz = if img.channels() == Channels::Y || img.colorimetry == Colorimetry::Xyz {
                None
            } else {
                Some(img.colorimetry.to_xyz_matrix()?)
            };
            Src::Xyz(to_xyz)
        }
        TiffEncoding::LogL16 => {
            let y = img.luminance_values()?;
            Src::Grey(y.into_iter().map(|v| v as f32).collect())
        }
        TiffEncoding::Float32 | TiffEncoding::Uint16 | TiffEncoding::Uint8 => {
            Src::Samples(img.channels().count())
        }
        other => {
            return Err(ImageError::new(
                ErrorKind::CannotEncode,
                format!("TIFF encoding {other:?} can be read but not written"),
                Position::None,
            ))
        }
    };
    let codec = match (enc, opts.compression) {
        (_, None) => Codec::None,
        (TiffEncoding::LogLuv32 | TiffEncoding::LogL16, Some(Compression::SgiLog)) => Codec::None,
        (TiffEncoding::LogLuv24, Some(Compression::SgiLog24)) => Codec::None,
        (TiffEncoding::Float32 | TiffEncoding::Uint16 | TiffEncoding::Uint8, Some(c)) => {
            match c {
                Compression::None => Codec::None,
                Compression::Lzw => Codec::Lzw,
                Compression::Deflate => Codec::Deflate,
                other => {
                    return Err(ImageError::new(
                        ErrorKind::CannotEncode,
                        format!("TIFF {enc:?} samples cannot be written with {other:?} compression (use none, LZW or Deflate)"),
                        Position::None,
                    ))
                }
            }
        }
        (_, Some(c)) => {
            return Err(ImageError::new(
                ErrorKind::CannotEncode,
                format!("TIFF {enc:?} is written with its own compression, not {c:?}"),
                Position::None,
            ))
        }
    };
    let spp = match &src {
        Src::Xyz(_) => 3,
        Src::Grey(_) => 1,
        Src::Samples(c) => *c,
    };
    let sample_bytes = match enc {
        TiffEncoding::Float32 => 4,
        TiffEncoding::Uint8 => 1,
        _ => 2,
    };
    let row_bytes = w * spp * sample_bytes;
    let rps = opts
        .rows_per_strip
        .map(|r| r.max(1) as usize)
        .unwrap_or_else(|| (TARGET_STRIP_BYTES / row_bytes.max(1)).max(1))
        .min(h);
    let n_strips = h.div_ceil(rps);

    let channels = img.channels();
    let nch = channels.count();
    let strips: Vec<Vec<u8>> = (0..n_strips)
        .into_par_iter()
        .map_init(
            || (vec![[0f32; 3]; w], vec![0u32; w]),
            |(xyz_row, codes), k| {
                let y0 = k * rps;
                let y1 = (y0 + rps).min(h);
                let mut out = Vec::new();
                match &src {
                    Src::Xyz(to_xyz) => {
                        for y in y0..y1 {
                            let row = &img.data()[y * w * nch..(y + 1) * w * nch];
                            // The same arithmetic as Image::convert_colorimetry, per row.
                            for (d, p) in xyz_row.iter_mut().zip(row.chunks_exact(nch)) {
                                *d = match (channels, to_xyz) {
                                    (Channels::Y, _) => [p[0]; 3],
                                    (_, None) => [p[0], p[1], p[2]],
                                    (_, Some(m)) => m
                                        .apply([p[0] as f64, p[1] as f64, p[2] as f64])
                                        .map(|v| v as f32),
                                };
                            }
                            sgilog::encode_xyz_row(enc, xyz_row, codes, &mut out);
                        }
                    }
                    Src::Grey(ys) => {
                        for y in y0..y1 {
                            sgilog::encode_y_row(&ys[y * w..(y + 1) * w], codes, &mut out);
                        }
                    }
                    Src::Samples(c) => {
                        let (v, c) = (img.data(), *c);
                        out.reserve((y1 - y0) * w * c * sample_bytes);
                        for &s in &v[y0 * w * c..y1 * w * c] {
                            match enc {
                                TiffEncoding::Float32 => {
                                    out.extend_from_slice(&wr.u32(s.to_bits()))
                                }
                                TiffEncoding::Uint16 => {
                                    out.extend_from_slice(&wr.u16(quantise(s, 65535.0) as u16))
                                }
                                _ => out.push(quantise(s, 255.0) as u8),
                            }
                        }
                        if codec != Codec::None {
                            let mut scratch = Vec::new();
                            for row in out.chunks_exact_mut(row_bytes.max(1)) {
                                if enc == TiffEncoding::Float32 {
                                    predictor::apply_float(row, c, 4, wr.big, &mut scratch);
                                } else {
                                    predictor::apply_horizontal(row, c, sample_bytes, wr.big);
                                }
                            }
                            return codec::compress(codec, &out);
                        }
                    }
                }
                Ok(out)
            },
        )
        .collect::<Result<_>>()?;

    // Tags.
    let (mut compression, photometric, bits, format) = match enc {
        TiffEncoding::LogLuv32 => (
            COMPRESSION_SGILOG,
            PHOTOMETRIC_LOGLUV,
            16,
            SAMPLE_FORMAT_INT,
        ),
        TiffEncoding::LogLuv24 => (
            COMPRESSION_SGILOG24,
            PHOTOMETRIC_LOGLUV,
            16,
            SAMPLE_FORMAT_INT,
        ),
        TiffEncoding::LogL16 => (COMPRESSION_SGILOG, PHOTOMETRIC_LOGL, 16, SAMPLE_FORMAT_INT),
        TiffEncoding::Float32 => (COMPRESSION_NONE, 0, 32, SAMPLE_FORMAT_IEEEFP),
        TiffEncoding::Uint16 => (COMPRESSION_NONE, 0, 16, SAMPLE_FORMAT_UINT),
        _ => (COMPRESSION_NONE, 0, 8, SAMPLE_FORMAT_UINT),
    };
    compression = match codec {
        Codec::Lzw => COMPRESSION_LZW,
        Codec::Deflate => COMPRESSION_ADOBE_DEFLATE,
        _ => compression,
    };
    let photometric = if photometric != 0 {
        photometric
    } else if spp == 1 {
        PHOTOMETRIC_MIN_IS_BLACK
    } else {
        PHOTOMETRIC_RGB
    };
    let mut tags = vec![
        wr.longs(TAG_IMAGE_WIDTH, &[w as u32]),
        wr.longs(TAG_IMAGE_LENGTH, &[h as u32]),
        wr.shorts(TAG_BITS_PER_SAMPLE, &vec![bits; spp]),
        wr.shorts(TAG_COMPRESSION, &[compression as u16]),
        wr.shorts(TAG_PHOTOMETRIC, &[photometric as u16]),
        wr.shorts(TAG_ORIENTATION, &[1]),
        wr.shorts(TAG_SAMPLES_PER_PIXEL, &[spp as u16]),
        wr.longs(TAG_ROWS_PER_STRIP, &[rps as u32]),
        wr.rationals(TAG_X_RESOLUTION, &[72.0]),
        wr.rationals(
            TAG_Y_RESOLUTION,
            &[72.0 / img.pixel_aspect.clamp(1e-6, 1e6)],
        ),
        wr.shorts(TAG_PLANAR_CONFIG, &[1]),
        wr.shorts(TAG_RESOLUTION_UNIT, &[1]),
        wr.shorts(TAG_SAMPLE_FORMAT, &vec![format as u16; spp]),
    ];
    if codec != Codec::None {
        let p = if enc == TiffEncoding::Float32 {
            PREDICTOR_FLOATING_POINT
        } else {
            PREDICTOR_HORIZONTAL
        };
        tags.push(wr.shorts(TAG_PREDICTOR, &[p as u16]));
    }
    let stonits = img.cd_per_unit();
    if stonits.is_finite() && stonits > 0.0 {
        tags.push(wr.double(TAG_STONITS, stonits));
    }
    let mut description: Vec<String> = img
        .header
        .iter()
        .filter(|l| !l.is_empty() && !l.contains('\n'))
        .cloned()
        .collect();
    if let Some(v) = &img.view {
        description.push(format!("VIEW= {v}"));
    }
    if !description.is_empty() {
        tags.push(wr.ascii(TAG_IMAGE_DESCRIPTION, &description.join("\n")));
    }
    if !opts.software.is_empty() {
        tags.push(wr.ascii(TAG_SOFTWARE, &opts.software));
    }
    if spp == 4 {
        tags.push(wr.shorts(TAG_EXTRA_SAMPLES, &[2]));
    }
    if photometric == PHOTOMETRIC_RGB {
        let (p, wp) = match img.colorimetry {
            Colorimetry::Rgb { primaries, white } => (primaries, white),
            Colorimetry::Xyz => ([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], [1.0 / 3.0, 1.0 / 3.0]),
        };
        tags.push(wr.rationals(TAG_WHITE_POINT, &wp));
        tags.push(wr.rationals(
            TAG_PRIMARY_CHROMATICITIES,
            &[p[0][0], p[0][1], p[1][0], p[1][1], p[2][0], p[2][1]],
        ));
    }
    // Strip offsets and counts are known once the layout is: header, strips, directory.
    let mut offsets = Vec::with_capacity(n_strips);
    let mut pos = 8u64;
    for s in &strips {
        offsets.push(pos);
        pos += s.len() as u64;
    }
    let counts: Vec<u32> = strips.iter().map(|s| s.len() as u32).collect();
    let ifd_offset = pos + (pos & 1);
    if ifd_offset + 4096 > u32::MAX as u64 {
        return Err(ImageError::new(
            ErrorKind::CannotEncode,
            format!("{ifd_offset} bytes of image data do not fit a classic TIFF (4 GiB)"),
            Position::None,
        ));
    }
    tags.push(wr.longs(
        TAG_STRIP_OFFSETS,
        &offsets.iter().map(|&o| o as u32).collect::<Vec<_>>(),
    ));
    tags.push(wr.longs(TAG_STRIP_BYTE_COUNTS, &counts));
    tags.sort_by_key(|t| t.tag);

    let mut out = crate::image::file_buffer(ifd_offset as usize + 1024 + tags.len() * 16);
    out.extend_from_slice(if wr.big { b"MM\0*" } else { b"II*\0" });
    out.extend_from_slice(&wr.u32(ifd_offset as u32));
    for s in &strips {
        out.extend_from_slice(s);
    }
    if out.len() & 1 == 1 {
        out.push(0);
    }
    let mut extra_at = ifd_offset + 2 + 12 * tags.len() as u64 + 4;
    let mut extra: Vec<u8> = Vec::new();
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
            if extra_at + extra.len() as u64 > u32::MAX as u64 {
                return Err(ImageError::new(
                    ErrorKind::CannotEncode,
                    "tag values do not fit a classic TIFF (4 GiB)",
                    Position::None,
                ));
            }
            out.extend_from_slice(&wr.u32((extra_at + extra.len() as u64) as u32));
            extra.extend_from_slice(&t.bytes);
            if extra.len() & 1 == 1 {
                extra.push(0);
            }
        }
    }
    out.extend_from_slice(&wr.u32(0));
    debug_assert_eq!(out.len() as u64, extra_at);
    out.extend_from_slice(&extra);
    extra_at += extra.len() as u64;
    debug_assert_eq!(out.len() as u64, extra_at);
    Ok(out)
}

/// Round `v` in 0..1 to an integer code of `max` (NaN and negatives 0).
#[inline]
fn quantise(v: f32, max: f32) -> u32 {
    if v.is_nan() || v <= 0.0 {
        0
    } else {
        (v.min(1.0) * max + 0.5) as u32
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::tiff::{decode, Compression, SgiLogDataFmt};

    /// Runs, ramps, a wide range of luminance and saturated colours.
    pub(in crate::tiff) fn test_image(w: u32, h: u32, channels: Channels) -> Image {
        let c = channels.count();
        let mut data = Vec::with_capacity((w * h) as usize * c);
        for y in 0..h {
            for x in 0..w {
                let v = if x < w / 4 {
                    0.5
                } else {
                    (x as f32 + 1.0) * 10f32.powi((y % 9) as i32 - 4)
                };
                let px = [
                    v,
                    v * (0.2 + 0.1 * (x % 5) as f32),
                    v * (0.1 + 0.2 * (y % 4) as f32),
                    0.25 + 0.5 * (x % 2) as f32,
                ];
                data.extend_from_slice(&px[..c.min(3)]);
                if c == 4 {
                    data.push(px[3]);
                }
            }
        }
        Image::from_data(w, h, channels, data).unwrap()
    }

    pub(in crate::tiff) fn opts(encoding: TiffEncoding, byte_order: ByteOrder) -> TiffWriteOptions {
        TiffWriteOptions {
            encoding,
            byte_order,
            rows_per_strip: Some(3),
            ..Default::default()
        }
    }

    /// u', v' of XYZ.
    fn uv(p: [f32; 3]) -> (f64, f64) {
        let s = p[0] as f64 + 15.0 * p[1] as f64 + 3.0 * p[2] as f64;
        (4.0 * p[0] as f64 / s, 9.0 * p[1] as f64 / s)
    }

    /// Largest relative Y error and largest u'v' error of a LogLuv round trip.
    fn logluv_errors(encoding: TiffEncoding, lo: f64, hi: f64) -> (f64, f64) {
        let mut img = test_image(41, 13, Channels::Rgb);
        img.colorimetry = Colorimetry::srgb();
        img.photometric_scale = 250.0;
        let mut xyz = img.clone();
        xyz.convert_colorimetry(Colorimetry::Xyz).unwrap();
        let (mut ey, mut euv) = (0f64, 0f64);
        for order in [ByteOrder::LittleEndian, ByteOrder::BigEndian] {
            let bytes = encode(&img, &opts(encoding, order)).unwrap();
            let (back, info) = decode(&bytes).unwrap();
            assert_eq!(info.encoding, encoding);
            assert_eq!(info.byte_order, order);
            assert_eq!(info.stonits, Some(250.0));
            assert_eq!(info.sgilog_data_format, Some(SgiLogDataFmt::Bits16));
            assert_eq!(back.colorimetry, Colorimetry::Xyz);
            assert_eq!(back.photometric_scale, 250.0);
            for (a, b) in xyz.data().chunks_exact(3).zip(back.data().chunks_exact(3)) {
                let y = a[1] as f64;
                if y < lo || y > hi {
                    continue;
                }
                ey = ey.max((b[1] as f64 / y - 1.0).abs());
                let (u0, v0) = uv([a[0], a[1], a[2]]);
                let (u1, v1) = uv([b[0], b[1], b[2]]);
                euv = euv.max((u1 - u0).abs().max((v1 - v0).abs()));
            }
        }
        eprintln!("{encoding:?}: max |dY/Y| = {ey:.3e}, max |du'|,|dv'| = {euv:.3e}");
        (ey, euv)
    }

    #[test]
    fn logluv32_round_trip() {
        let (ey, euv) = logluv_errors(TiffEncoding::LogLuv32, 1e-30, 1e30);
        assert!(ey < 0.00136, "{ey}");
        assert!(euv < 0.5 / 410.0 + 1e-5, "{euv}");
    }

    #[test]
    fn logluv24_round_trip() {
        // Within the 24-bit range (2^-12 to 15.7).
        let (ey, euv) = logluv_errors(TiffEncoding::LogLuv24, 3e-4, 15.0);
        assert!(ey < 0.0055, "{ey}");
        assert!(euv < 0.5 * 0.0035 + 1e-5, "{euv}");
    }

    #[test]
    fn logl16_round_trip_and_known_bytes() {
        let img = test_image(37, 11, Channels::Y);
        let mut max = 0f64;
        for order in [ByteOrder::LittleEndian, ByteOrder::BigEndian] {
            let (back, info) =
                decode(&encode(&img, &opts(TiffEncoding::LogL16, order)).unwrap()).unwrap();
            assert_eq!(info.encoding, TiffEncoding::LogL16);
            assert_eq!(info.compression, Compression::SgiLog);
            assert_eq!(back.channels(), Channels::Y);
            for (a, b) in img.data().iter().zip(back.data()) {
                max = max.max((*b as f64 / *a as f64 - 1.0).abs());
            }
        }
        eprintln!("LogL16: max |dY/Y| = {max:.3e}");
        assert!(max < 0.00136);
        // Y = 1 is Le = 16384 = 0x4000: one literal byte in each byte plane.
        let one = Image::from_data(1, 1, Channels::Y, vec![1.0]).unwrap();
        let bytes = encode(&one, &opts(TiffEncoding::LogL16, ByteOrder::LittleEndian)).unwrap();
        assert_eq!(&bytes[8..12], &[1, 0x40, 1, 0x00]);
        // Negative luminance survives LogL16 (with its sign bit).
        let neg = Image::from_data(2, 1, Channels::Y, vec![-2.0, 3.0]).unwrap();
        let (back, _) =
            decode(&encode(&neg, &opts(TiffEncoding::LogL16, ByteOrder::BigEndian)).unwrap())
                .unwrap();
        assert!((back.data()[0] + 2.0).abs() < 0.003 && (back.data()[1] - 3.0).abs() < 0.005);
        // Colour images are stored as their luminance.
        let rgb = Image::from_data(1, 1, Channels::Rgb, vec![1.0, 1.0, 1.0]).unwrap();
        let (back, _) =
            decode(&encode(&rgb, &opts(TiffEncoding::LogL16, ByteOrder::LittleEndian)).unwrap())
                .unwrap();
        assert!((back.data()[0] - 1.0).abs() < 0.002);
    }

    #[test]
    fn float32_round_trip_is_exact_with_colorimetry() {
        let spaces = [
            Colorimetry::srgb(),
            Colorimetry::radiance(),
            Colorimetry::Xyz,
            Colorimetry::from_space(&candela_color::RgbSpace::aces_ap0()),
        ];
        for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
            for cm in spaces {
                for order in [ByteOrder::LittleEndian, ByteOrder::BigEndian] {
                    let mut img = test_image(19, 7, channels);
                    img.data_mut()[3] = -1.5;
                    img.colorimetry = cm;
                    img.photometric_scale = 179.0;
                    img.header = vec!["rpict -ab 2 scene.oct".into(), "second line".into()];
                    img.view = Some("-vtv -vp 0 0 1 -vd 0 1 0".into());
                    img.pixel_aspect = 1.25;
                    let bytes = encode(&img, &opts(TiffEncoding::Float32, order)).unwrap();
                    let (back, info) = decode(&bytes).unwrap();
                    assert_eq!(info.encoding, TiffEncoding::Float32);
                    assert_eq!(back.channels(), channels);
                    assert_eq!(back.data(), img.data());
                    if channels != Channels::Y {
                        assert!(
                            back.colorimetry.approx_eq(&cm),
                            "{cm:?} -> {:?}",
                            back.colorimetry
                        );
                    }
                    assert_eq!(back.photometric_scale, 179.0);
                    assert_eq!(back.header, img.header);
                    assert_eq!(back.view, img.view);
                    assert!((back.pixel_aspect - 1.25).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn uint_round_trips_are_exact_on_codes() {
        for (enc, max) in [
            (TiffEncoding::Uint16, 65535.0f32),
            (TiffEncoding::Uint8, 255.0),
        ] {
            for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
                let mut img = test_image(23, 5, channels);
                for v in img.data_mut() {
                    *v = (*v).clamp(0.0, 1.0);
                }
                let (back, info) =
                    decode(&encode(&img, &opts(enc, ByteOrder::BigEndian)).unwrap()).unwrap();
                assert_eq!(info.encoding, enc);
                for (a, b) in img.data().iter().zip(back.data()) {
                    assert_eq!(*b, (a * max).round() / max);
                }
            }
        }
        // Out-of-range values clamp.
        let img = Image::from_data(1, 1, Channels::Rgb, vec![-1.0, 2.0, f32::NAN]).unwrap();
        let (back, _) =
            decode(&encode(&img, &opts(TiffEncoding::Uint16, ByteOrder::LittleEndian)).unwrap())
                .unwrap();
        assert_eq!(back.data(), &[0.0, 1.0, 0.0]);
    }

    #[test]
    fn compressed_round_trips_are_exact() {
        for (enc, codec) in [
            (TiffEncoding::Float32, Compression::Deflate),
            (TiffEncoding::Float32, Compression::Lzw),
            (TiffEncoding::Uint16, Compression::Lzw),
            (TiffEncoding::Uint8, Compression::Deflate),
        ] {
            for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
                for order in [ByteOrder::LittleEndian, ByteOrder::BigEndian] {
                    let mut img = test_image(29, 7, channels);
                    if enc != TiffEncoding::Float32 {
                        for v in img.data_mut() {
                            *v = (*v).clamp(0.0, 1.0);
                        }
                    }
                    let plain = decode(&encode(&img, &opts(enc, order)).unwrap()).unwrap().0;
                    let o = TiffWriteOptions {
                        compression: Some(codec),
                        ..opts(enc, order)
                    };
                    let bytes = encode(&img, &o).unwrap();
                    let (back, info) = decode(&bytes).unwrap();
                    assert_eq!(info.compression, codec);
                    let want = if enc == TiffEncoding::Float32 {
                        crate::tiff::Predictor::FloatingPoint
                    } else {
                        crate::tiff::Predictor::Horizontal
                    };
                    assert_eq!(info.predictor, want);
                    assert_eq!(back.data(), plain.data(), "{enc:?} {codec:?} {channels:?}");
                }
            }
        }
        // LogLuv keeps its own codec; PackBits is not written.
        let img = test_image(4, 4, Channels::Rgb);
        for (enc, c) in [
            (TiffEncoding::LogLuv32, Compression::Deflate),
            (TiffEncoding::Float32, Compression::PackBits),
            (TiffEncoding::Float32, Compression::SgiLog),
        ] {
            let o = TiffWriteOptions {
                compression: Some(c),
                ..opts(enc, ByteOrder::LittleEndian)
            };
            assert_eq!(encode(&img, &o).unwrap_err().kind, ErrorKind::CannotEncode);
        }
        let o = TiffWriteOptions {
            compression: Some(Compression::SgiLog),
            ..opts(TiffEncoding::LogLuv32, ByteOrder::LittleEndian)
        };
        assert_eq!(
            encode(&img, &o).unwrap(),
            encode(&img, &opts(TiffEncoding::LogLuv32, ByteOrder::LittleEndian)).unwrap()
        );
    }

    #[test]
    fn exposure_goes_into_stonits() {
        let mut img = test_image(4, 4, Channels::Rgb);
        img.apply_exposure(2.0);
        let (back, info) = decode(&encode(&img, &TiffWriteOptions::default()).unwrap()).unwrap();
        assert_eq!(info.stonits, Some(179.0 / 2.0));
        assert!((back.cd_per_unit() - img.cd_per_unit()).abs() < 1e-12);
        assert_eq!(info.encoding, TiffEncoding::LogLuv32);
        assert_eq!(
            info.software.as_deref(),
            Some(TiffWriteOptions::default().software.as_str())
        );
    }

    #[test]
    fn rational_approximation() {
        assert_eq!(rational(1.0 / 3.0, false), (1, 3));
        assert_eq!(rational(0.3127, false), (3127, 10000));
        assert_eq!(rational(72.0, false), (72, 1));
        assert_eq!(rational(0.0, false), (0, 1));
        let (n, d) = rational(-0.077, true);
        assert_eq!((n as i32, d), (-77, 1000));
        let (n, d) = rational(std::f64::consts::PI, false);
        assert!((n as f64 / d as f64 - std::f64::consts::PI).abs() < 1e-9);
    }

    #[test]
    fn unwritable_encodings_and_default() {
        let img = test_image(2, 2, Channels::Rgb);
        let o = TiffWriteOptions {
            encoding: TiffEncoding::Float16,
            ..Default::default()
        };
        assert_eq!(encode(&img, &o).unwrap_err().kind, ErrorKind::CannotEncode);
        assert_eq!(TiffWriteOptions::default().encoding, TiffEncoding::LogLuv32);
        // Grey images as LogLuv become neutral X = Y = Z.
        let grey = Image::from_data(1, 1, Channels::Y, vec![2.0]).unwrap();
        let (back, _) = decode(&encode(&grey, &TiffWriteOptions::default()).unwrap()).unwrap();
        assert_eq!(back.channels(), Channels::Rgb);
        assert!((back.data()[1] / 2.0 - 1.0).abs() < 0.0014);
    }
}
