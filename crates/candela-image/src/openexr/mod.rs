//! OpenEXR (`.exr`) through the `exr` crate: read any compression, sample type and layout
//! the crate decodes (half / float / uint samples; scanline or tiled, mip/rip-mapped;
//! single or multi-part); write half or float scanline files, uncompressed, RLE, ZIP or
//! PIZ.
//!
//! References: "OpenEXR File Layout" and "Standard Attributes" of the OpenEXR
//! documentation (openexr.com), the "Technical Introduction to OpenEXR" (Kainz, Bogart,
//! Stanczyk) for the meaning of `chromaticities` and `whiteLuminance`.
//!
//! # What is read
//!
//! The first part (layer) holding a usable channel set, and in it the first of these
//! groups, unprefixed names first, then `<layer>.` prefixes in channel-list order:
//! `R G B [A]` (→ [`Channels::Rgb`] / [`Channels::Rgba`]), luminance/chroma
//! `Y RY BY [A]` (→ RGB or RGBA), or `Y [A]` (→ [`Channels::Y`], or grey RGBA when alpha
//! is present). Only the full-resolution level is read. Other channels are listed in
//! [`ExrInfo::ignored_channels`]. Deep data is refused with [`ErrorKind::Unsupported`].
//!
//! Luminance/chroma images (as ILM's tools and OpenEXR's `RgbaOutputFile` write them:
//! `RY`, `BY` sub-sampled 2 x 2) are turned into RGB the way OpenEXR's RGBA interface
//! reads them, to the same half values: chroma reconstructed with its filter, the
//! luminance weights from the `chromaticities` (Rec. 709 when absent), over-saturated
//! ringing removed (see `yca`). A sub-sampled channel elsewhere is read only when it is
//! not one of the channels chosen; parts with sub-sampled channels are read by `sampled`,
//! which explains why (B44/B44A-compressed ones are refused).
//!
//! Compressions: none, RLE, ZIPS, ZIP, PIZ, PXR24, B44, B44A, DWAA and DWAB are decoded.
//! HTJ2K (OpenEXR 3.4) blocks, and the LJ2K and ZSTD methods of later versions, are
//! refused with an error that names the method and says how to re-save the file.
//!
//! # Attribute mapping
//!
//! * `chromaticities` ↔ [`Colorimetry`]. Absent means Rec. ITU-R BT.709 primaries with
//!   a D65 white (the OpenEXR default), i.e. [`Colorimetry::srgb`]. CIE XYZ is stored
//!   as the spec suggests: red (1, 0), green (0, 1), blue (0, 0), white (1/3, 1/3); such
//!   files are read back as [`Colorimetry::Xyz`].
//! * `whiteLuminance` is "the luminance, in cd/m², of the RGB value (1, 1, 1)". The
//!   image's photometric scale is cd/m² per unit of Y, and for any RGB colorimetry the
//!   normalised primary matrix gives (1, 1, 1) the luminance Y = 1 (the white point is
//!   normalised to Y = 1), so the two are the same number: `whiteLuminance` = cd/m² per
//!   unit Y of the stored pixel values. The same holds for XYZ (Y of (1, 1, 1) is 1)
//!   and for a `Y` channel. OpenEXR has no exposure concept, so on writing
//!   `whiteLuminance = photometric_scale / exposure` (= [`Image::cd_per_unit`]): every
//!   OpenEXR reader gets absolute luminance right. The exposure itself is kept in the
//!   custom `double` attribute `candelaExposure`; on reading,
//!   `exposure = candelaExposure` (1 when absent) and
//!   `photometric_scale = whiteLuminance × exposure`. Without `whiteLuminance` the
//!   file has no absolute scale and the Radiance default ([`RADIANCE_SCALE`], 179 cd/m²
//!   per unit Y) is used; [`ExrInfo::white_luminance`] tells whether it was given.
//! * `pixelAspectRatio` is pixel width over height, [`Image::pixel_aspect`] is height
//!   over width (Radiance PIXASPECT): one is the reciprocal of the other.
//! * `comments` ↔ [`Image::header`] (one line each), `software` ← the writer's
//!   software string, the custom string attribute `candelaView` ↔ [`Image::view`].
//!
//! # Hostile input
//!
//! The header is parsed first (the crate reads size-prefixed lists incrementally) and
//! the data window is checked with [`check_dimensions`] (and all channels together
//! against 16 bytes a pixel at [`MAX_PIXELS`]) before pixel memory is allocated; the
//! output buffer is allocated only after every chunk has been read. Chunks are decompressed in parallel on rayon with each call guarded by
//! `catch_unwind`, so a decoder bug shows up as an [`ErrorKind::Malformed`] error, never
//! as a panic or an abort (the crate's own thread pool would abort the process on a
//!
//! # Modules
//!
//! * `read`: [`decode`], the part and channel choice and the block conversion;
//! * `sampled`: parts with sub-sampled channels, which the `exr` crate refuses;
//! * `yca`: luminance/chroma to RGB as OpenEXR's RGBA interface computes it;
//! * `write`: [`encode`];
//! * `attributes`: the header attributes and the image metadata they map to.

mod attributes;
mod read;
mod sampled;
mod write;
mod yca;

pub use read::decode;
pub use write::encode;

/// The four magic bytes of every OpenEXR file (`0x76 0x2f 0x31 0x01`, "File Layout").
pub const MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Name of the custom `double` attribute holding [`Image::exposure`].
pub const EXPOSURE_ATTRIBUTE: &str = "candelaExposure";

/// Name of the custom `string` attribute holding [`Image::view`].
pub const VIEW_ATTRIBUTE: &str = "candelaView";

/// Largest half value; larger finite values are clamped to it when writing half.
pub const HALF_MAX: f32 = 65504.0;

/// Whether `bytes` start with the OpenEXR magic number.
pub fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(&MAGIC)
}

/// Sample type of the written channels ("File Layout": `HALF` = 1, `FLOAT` = 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelType {
    /// IEEE 754 binary16: 11-bit significand, largest value 65504 (lossy for f32 data).
    Half,
    /// IEEE 754 binary32: the image's own values, bit for bit.
    Float,
}

/// Compression of the written file ("Technical Introduction", data compression); all
/// of these are lossless.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// `NO_COMPRESSION`.
    None,
    /// `RLE_COMPRESSION`: run-length, one scanline per block.
    Rle,
    /// `ZIPS_COMPRESSION`: zlib, one scanline per block.
    Zips,
    /// `ZIP_COMPRESSION`: zlib over blocks of 16 scanlines.
    Zip,
    /// `PIZ_COMPRESSION`: wavelet + Huffman over blocks of 32 scanlines.
    Piz,
}

impl Compression {
    fn to_exr(self) -> exr::compression::Compression {
        use exr::compression::Compression as C;
        match self {
            Compression::None => C::Uncompressed,
            Compression::Rle => C::RLE,
            Compression::Zips => C::ZIP1,
            Compression::Zip => C::ZIP16,
            Compression::Piz => C::PIZ,
        }
    }
}

/// Options for writing an OpenEXR file.
///
/// The default is float samples with ZIP compression: float keeps every value of the
/// f32 image exactly (half overflows above 65504, which physical radiance and
/// luminance easily exceed, e.g. the sun, and keeps only 11 significant bits), and
/// ZIP is lossless, read by every OpenEXR implementation and on float data usually
/// compresses as well as PIZ or better (PIZ's wavelet works on 16-bit words and is
/// strongest on half data; choose `Half` + `Piz` for compact display-range images).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriteOptions {
    /// Sample type of the colour and alpha channels.
    pub pixel_type: PixelType,
    /// Compression method.
    pub compression: Compression,
    /// The `software` attribute (left out when empty).
    pub software: String,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            pixel_type: PixelType::Float,
            compression: Compression::Zip,
            software: format!("candela {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// Sample type of a channel in a file that was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleType {
    /// 16-bit float.
    Half,
    /// 32-bit float.
    Float,
    /// 32-bit unsigned integer (converted to the nearest f32).
    Uint,
}

/// What an OpenEXR file held beyond the pixels that were read.
#[derive(Debug, Clone, PartialEq)]
pub struct ExrInfo {
    /// Index of the part (header) that was read.
    pub part: usize,
    /// Number of parts in the file.
    pub part_count: usize,
    /// The part's `name` attribute, when present.
    pub part_name: Option<String>,
    /// Full names of the channels read, in image channel order (e.g. `R G B A`).
    pub channels: Vec<String>,
    /// Their sample types.
    pub sample_types: Vec<SampleType>,
    /// Channels of the part that were not read.
    pub ignored_channels: Vec<String>,
    /// The part's compression, by its OpenEXR name (`zip`, `piz`, `dwaa`, ...).
    pub compression: String,
    /// Whether the part is tiled (otherwise scanlines).
    pub tiled: bool,
    /// Number of resolution levels in the part (1 unless mip/rip-mapped).
    pub levels: usize,
    /// Top-left corner of the data window (the pixels read).
    pub data_window_origin: [i32; 2],
    /// Display window: origin and size.
    pub display_window: ([i32; 2], [usize; 2]),
    /// The `chromaticities` attribute (red, green, blue, white), when present.
    pub chromaticities: Option<[[f64; 2]; 4]>,
    /// The `whiteLuminance` attribute, cd/m² of RGB (1, 1, 1), when present.
    pub white_luminance: Option<f64>,
}
