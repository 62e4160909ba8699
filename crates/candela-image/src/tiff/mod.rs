//! TIFF images for HDR work: LogLuv (seed App. E; Larson 1998, "LogLuv encoding for
//! full-gamut, high-dynamic range images", as libtiff's SGILOG and SGILOG24 codecs store
//! it), 16/32/64-bit float and 8/16/32-bit integer RGB, RGBA and grey.
//!
//! A small TIFF 6.0 container is written here rather than taken from a crate: the `tiff`
//! crate has no SGILOG codec, and the LogLuv codings must follow libtiff's `tif_luv.c`
//! exactly (its rounding, its run-length choices, its neutral and out-of-gamut rules) so
//! files decode to the same bits and encode to the same bytes as libtiff with
//! SGILOGENCODE_NODITHER. The general codecs come from crates (`weezl` for LZW, `flate2`
//! for Deflate; see `codec` for why). What the container handles: little- and
//! big-endian classic TIFF, the first image directory, strips and (for sample data)
//! tiles (TIFF 6.0 Sections 3 and 15), contiguous samples or separate planes (Section 8),
//! Orientation 1-8, compression None, PackBits, LZW, Deflate (8 and 32946), SGILOG and
//! SGILOG24, and the horizontal-differencing (Section 14) and floating-point (Adobe TIFF
//! Technical Note 3) predictors. It refuses, with a typed error, BigTIFF, LogLuv in tiles,
//! and other compressions (JPEG, CCITT, ZSTD, ...).
//!
//! Colorimetry: LogLuv pixels are CIE XYZ ([`Colorimetry::Xyz`]; LogL16 gives
//! [`Channels::Y`]). Other images take their primaries and white from the TIFF tags
//! PrimaryChromaticities (319) and WhitePoint (318), Rec. 709 / D65 where absent; XYZ
//! float images are written with primaries (1,0), (0,1), (0,0) and white (1/3, 1/3) and
//! read back as XYZ. The StoNits tag (37439, App. E "TIFFTAG_STONITS": candelas per m² per
//! unit of Y) is [`Image::photometric_scale`]; where absent the scale is 1 (uncalibrated,
//! as libvips and pfstools assume). Integer samples are read as linear values
//! v / (2^bits - 1); no transfer function is applied.
//!
//! # Modules
//!
//! * [`logluv`]: the LogLuv pixel codings of App. E and libtiff's `tif_luv.c`;
//! * `ifd`: the header, the image file directory and its field types (TIFF 6.0
//!   Section 2);
//! * `strips`: strip and tile decoding into samples (Sections 3, 8, 15, 19);
//! * `codec`: none, PackBits, LZW and Deflate (Sections 9, 13; Adobe's Deflate);
//! * `predictor`: the predictors 2 (Section 14) and 3 (Adobe TIFF Technical Note 3);
//! * `sgilog`: the SGILOG / SGILOG24 codec glue between strips and [`logluv`];
//! * `read` and `write`: [`decode`] and [`encode`].

pub mod logluv;

mod codec;
mod ifd;
mod predictor;
mod read;
mod sgilog;
mod strips;
mod write;

pub use read::decode;
pub use write::encode;

/// Byte order of a TIFF file (`II` little-endian or `MM` big-endian header); the SGILOG
/// byte planes of App. E are independent of it, 16/32-bit samples and tags follow it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ByteOrder {
    /// Intel order, `II*\0`.
    LittleEndian,
    /// Motorola order, `MM\0*`.
    BigEndian,
}

/// The pixel encoding of a TIFF image: the LogLuv family of App. E (Larson 1998) as libtiff
/// stores it, or plain float / integer samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TiffEncoding {
    /// 32-bit LogLuv, COMPRESSION_SGILOG: sign, 15-bit log Y, 8-bit u', 8-bit v' per pixel,
    /// run-length coded per byte plane (App. E "32-bit Encoding"; about 0.27 % luminance
    /// steps over 38 orders of magnitude). Photometric LogLuv (32845).
    LogLuv32,
    /// 24-bit LogLuv, COMPRESSION_SGILOG24: 10-bit log Y and a 14-bit (u',v') cell index,
    /// not run-length coded (App. E "24-bit Encoding"; 1.1 % steps over 4.8 orders).
    LogLuv24,
    /// 16-bit log luminance with sign (App. E "Grayscale Images"), photometric LogL
    /// (32844): run-length coded with SGILOG, or raw 16-bit codes when uncompressed.
    LogL16,
    /// Uncompressed LogLuv as libtiff stores it after `tiffcp -c none`: three 16-bit
    /// integers per pixel, the LogL16 code and u', v' times 2^15 (SGILOGDATAFMT_16BIT).
    LogLuv48,
    /// IEEE 32-bit float samples (SampleFormat 3, BitsPerSample 32).
    Float32,
    /// IEEE 16-bit half float samples (read only).
    Float16,
    /// IEEE 64-bit float samples (read only).
    Float64,
    /// Unsigned 16-bit samples, linear, 65535 = 1.
    Uint16,
    /// Unsigned 8-bit samples, linear, 255 = 1.
    Uint8,
    /// Unsigned 32-bit samples, linear, 2^32 - 1 = 1 (read only).
    Uint32,
    /// Signed 8-bit samples (SampleFormat 2), 127 = 1, clamped to -1 (read only).
    Int8,
    /// Signed 16-bit samples, 32767 = 1, clamped to -1 (read only).
    Int16,
    /// Signed 32-bit samples, 2^31 - 1 = 1, clamped to -1 (read only).
    Int32,
}

/// The compression of the image data (TIFF Compression tag, TIFF 6.0 Section 3 and
/// Adobe Photoshop TIFF Technical Notes; SGILOG and SGILOG24 are the codes libtiff
/// registered for App. E's LogLuv codec).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Uncompressed (1).
    None,
    /// PackBits run-length code (32773, Section 9; read only).
    PackBits,
    /// LZW (5, Section 13), most significant bit first; libtiff's old-style
    /// least-significant-bit-first LZW is read too.
    Lzw,
    /// Deflate in a zlib stream: Adobe Deflate (8, written) or the older code 32946
    /// (read).
    Deflate,
    /// SGILOG (34676): LogLuv 32-bit or LogL16 with per-byte-plane run-length code.
    SgiLog,
    /// SGILOG24 (34677): 24-bit LogLuv, no run-length code.
    SgiLog24,
}

/// The Predictor tag (317) in effect: what was subtracted from the samples before
/// LZW or Deflate compression. libtiff, and this reader, ignore the tag for the other
/// compressions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Predictor {
    /// No prediction (1).
    None,
    /// Horizontal differencing (2, TIFF 6.0 Section 14), on sample words of the sample
    /// size, float bit patterns included.
    Horizontal,
    /// The floating-point predictor (3, Adobe Photoshop TIFF Technical Note 3): byte
    /// planes, most significant first, then byte differencing.
    FloatingPoint,
}

/// libtiff's SGILOGDATAFMT pseudo-tag: the form in which the SGILOG codec hands pixels to a
/// libtiff program. It is not stored in the file; libtiff guesses it from BitsPerSample and
/// SampleFormat when the program does not set it. This decoder always produces float XYZ
/// (or Y), libtiff's SGILOGDATAFMT_FLOAT.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SgiLogDataFmt {
    /// SGILOGDATAFMT_FLOAT (0): 32-bit float XYZ or Y.
    Float,
    /// SGILOGDATAFMT_16BIT (1): 16-bit LogL and u', v' times 2^15.
    Bits16,
    /// SGILOGDATAFMT_RAW (2): the 32-bit (or 24-bit) coded pixel.
    Raw,
    /// SGILOGDATAFMT_8BIT (3): 8-bit gamma-2 RGB or grey for display.
    Bits8,
}

/// What a TIFF file said, beyond the pixels: the encoding (App. E LogLuv or samples), the
/// libtiff SGILOG details and the calibration (STONITS).
#[derive(Debug, Clone, PartialEq)]
pub struct TiffInfo {
    /// Pixel encoding.
    pub encoding: TiffEncoding,
    /// Compression of the strips or tiles.
    pub compression: Compression,
    /// The predictor undone after decompression (Section 14; Technical Note 3).
    pub predictor: Predictor,
    /// Byte order of the file.
    pub byte_order: ByteOrder,
    /// For LogLuv and LogL images, the SGILOGDATAFMT libtiff would pick for a program that
    /// does not set it (from BitsPerSample and SampleFormat); None for other images or when
    /// libtiff would refuse the file.
    pub sgilog_data_format: Option<SgiLogDataFmt>,
    /// The StoNits tag: cd/m² per unit of Y (App. E TIFFTAG_STONITS), when present.
    pub stonits: Option<f64>,
    /// The WhitePoint tag (x, y), when present.
    pub white_point: Option<[f64; 2]>,
    /// The PrimaryChromaticities tag (x, y of R, G, B), when present.
    pub primaries: Option<[[f64; 2]; 3]>,
    /// The Orientation tag (1 = top-left; the image is returned top-left whatever it is).
    pub orientation: u16,
    /// Rows per strip (for tiled images, the image height).
    pub rows_per_strip: u32,
    /// TileWidth and TileLength of a tiled image (Section 15); None for strips.
    pub tile_size: Option<[u32; 2]>,
    /// Samples stored as separate planes (PlanarConfiguration 2).
    pub planar_separate: bool,
    /// ExtraSamples values (0 unspecified, 1 associated alpha, 2 unassociated alpha).
    pub extra_samples: Vec<u16>,
    /// The Software tag, when present.
    pub software: Option<String>,
    /// Whether the file has further image directories (only the first is read).
    pub more_images: bool,
}

/// Options for writing a TIFF file: LogLuv32 (App. E's 32-bit encoding with SGILOG
/// run-length code) by default.
#[derive(Debug, Clone)]
pub struct TiffWriteOptions {
    /// Pixel encoding: LogLuv32, LogLuv24, LogL16, Float32, Uint16 or Uint8.
    pub encoding: TiffEncoding,
    /// Compression of the strips: None picks the encoding's own (SGILOG or SGILOG24 for
    /// the LogLuv encodings, uncompressed for samples). Float32, Uint16 and Uint8 may
    /// also be [`Compression::Lzw`] or [`Compression::Deflate`], written with a predictor
    /// as libtiff's tools do: the floating-point predictor (Adobe TIFF Technical Note 3)
    /// for floats, horizontal differencing (TIFF 6.0 Section 14) for integers.
    pub compression: Option<Compression>,
    /// Byte order of the file.
    pub byte_order: ByteOrder,
    /// Rows per strip; None picks about 64 KiB of row data per strip.
    pub rows_per_strip: Option<u32>,
    /// Software tag value (omitted when empty).
    pub software: String,
}

impl Default for TiffWriteOptions {
    /// 32-bit LogLuv with SGILOG compression (the HDR default), little-endian.
    fn default() -> Self {
        TiffWriteOptions {
            encoding: TiffEncoding::LogLuv32,
            compression: None,
            byte_order: ByteOrder::LittleEndian,
            rows_per_strip: None,
            software: format!("candela {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// Whether `bytes` start like a TIFF (or BigTIFF) file, the container of App. E's LogLuv
/// images.
pub fn sniff(bytes: &[u8]) -> bool {
    bytes.len() >= 4
        && matches!(
            &bytes[..4],
            [b'I', b'I', 42, 0] | [b'M', b'M', 0, 42] | [b'I', b'I', 43, 0] | [b'M', b'M', 0, 43]
        )
}
