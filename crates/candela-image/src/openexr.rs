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
//! `R G B [A]` (→ [`Channels::Rgb`] / [`Channels::Rgba`]) or `Y [A]` (→ [`Channels::Y`],
//! or grey RGBA when alpha is present). Only the full-resolution level is read. Other
//! channels are listed in [`ExrInfo::ignored_channels`]. Deep data, sub-sampled channels
//! and luminance/chroma (`Y RY BY`) images are refused with [`ErrorKind::Unsupported`].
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
//! panic in a worker, which is why its parallel reader is not used). Every block must
//! lie inside the data window and every pixel must be covered exactly once.

use std::collections::HashSet;
use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};

use exr::block::chunk::Chunk;
use exr::block::reader::ChunksReader;
use exr::block::UncompressedBlock;
use exr::meta::attribute::{Chromaticities, SampleType as ExrSampleType, Text};
use exr::meta::header::Header;
use exr::prelude::{
    f16, AnyChannel, AnyChannels, AttributeValue, Blocks, Encoding, FlatSamples, Image as ExrImage,
    LayerAttributes, LineOrder, SmallVec, Vec2, WritableImage,
};
use rayon::prelude::*;

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{check_dimensions, Channels, Colorimetry, Image, MAX_PIXELS, RADIANCE_SCALE};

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

/// Turn an `exr` crate error into an image error.
fn wrap(e: exr::error::Error, phase: &str) -> ImageError {
    use exr::error::Error as E;
    match e {
        E::Invalid(m) if m.contains("missing bytes") => ImageError::new(
            ErrorKind::Truncated,
            format!("OpenEXR file ends inside {phase}"),
            Position::None,
        ),
        E::Invalid(m) => ImageError::new(
            ErrorKind::Malformed,
            format!("invalid OpenEXR {phase}: {m}"),
            Position::None,
        ),
        E::NotSupported(m) => ImageError::new(
            ErrorKind::Unsupported,
            format!("OpenEXR {phase} uses a feature not supported: {m}"),
            Position::None,
        ),
        E::Aborted => ImageError::new(
            ErrorKind::Malformed,
            format!("reading the OpenEXR {phase} was aborted"),
            Position::None,
        ),
        E::Io(e) => ImageError::new(
            ErrorKind::Io,
            format!("OpenEXR {phase}: {e}"),
            Position::None,
        ),
    }
}

/// Run `f`, turning a panic inside the `exr` crate into a Malformed error.
fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| {
        Err(ImageError::new(
            ErrorKind::Malformed,
            format!("OpenEXR decoder failed on malformed data in {what}"),
            Position::None,
        ))
    })
}

/// An f32 written in a file, as the f64 of its shortest decimal form (0.64f32 → 0.64).
fn f32_to_f64(v: f32) -> f64 {
    format!("{v}").parse().unwrap_or(v as f64)
}

/// The XYZ-as-RGB chromaticities of the OpenEXR documentation.
const XYZ_CHROMATICITIES: [[f64; 2]; 4] =
    [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [1.0 / 3.0, 1.0 / 3.0]];

/// Colorimetry of a `chromaticities` attribute (None: invalid primaries).
fn colorimetry_of(c: [[f64; 2]; 4]) -> Option<Colorimetry> {
    let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
    if c.iter().zip(&XYZ_CHROMATICITIES).all(|(a, b)| near(*a, *b)) {
        return Some(Colorimetry::Xyz);
    }
    let col = Colorimetry::Rgb {
        primaries: [c[0], c[1], c[2]],
        white: c[3],
    };
    let m = col.to_xyz_matrix().ok()?;
    if !m.0.iter().flatten().all(|v| v.is_finite()) || m.inverse().is_err() {
        return None;
    }
    // The file stores f32: snap to a known space's exact chromaticities (E white's
    // 1/3 is not a short decimal).
    use candela_color::RgbSpace;
    let known = [
        RgbSpace::srgb(),
        RgbSpace::radiance(),
        RgbSpace::rec2020(),
        RgbSpace::aces_ap0(),
        RgbSpace::aces_ap1(),
        RgbSpace::display_p3(),
        RgbSpace::adobe_rgb(),
    ];
    let snapped = known
        .iter()
        .map(Colorimetry::from_space)
        .find(|k| k.approx_eq(&col));
    Some(snapped.unwrap_or(col))
}

/// The `chromaticities` attribute for a colorimetry.
fn chromaticities_of(c: &Colorimetry) -> [[f64; 2]; 4] {
    match c {
        Colorimetry::Xyz => XYZ_CHROMATICITIES,
        Colorimetry::Rgb { primaries, white } => [primaries[0], primaries[1], primaries[2], *white],
    }
}

/// Which channels of a part to read: (indices in the channel list, layout).
struct Selection {
    indices: Vec<usize>,
    channels: Channels,
}

/// Pick the channel group of a part (see the module notes); Err(message) when none.
fn select_channels(header: &Header) -> std::result::Result<Selection, String> {
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| String::from_utf8_lossy(c.name.bytes()).into_owned())
        .collect();
    let split = |n: &str| -> (String, String) {
        match n.rfind('.') {
            Some(i) => (n[..i].to_string(), n[i + 1..].to_string()),
            None => (String::new(), n.to_string()),
        }
    };
    let mut prefixes: Vec<String> = vec![String::new()];
    for n in &names {
        let (p, _) = split(n);
        if !prefixes.contains(&p) {
            prefixes.push(p);
        }
    }
    let mut luma_chroma = false;
    for p in &prefixes {
        let find = |base: &str| {
            names
                .iter()
                .position(|n| split(n) == (p.clone(), base.into()))
        };
        let (r, g, b, a, y) = (find("R"), find("G"), find("B"), find("A"), find("Y"));
        let sel = match (r, g, b, y) {
            (Some(r), Some(g), Some(b), _) => Some(match a {
                Some(a) => Selection {
                    indices: vec![r, g, b, a],
                    channels: Channels::Rgba,
                },
                None => Selection {
                    indices: vec![r, g, b],
                    channels: Channels::Rgb,
                },
            }),
            (_, _, _, Some(_)) if find("RY").is_some() || find("BY").is_some() => {
                luma_chroma = true;
                None
            }
            (_, _, _, Some(y)) => Some(match a {
                Some(a) => Selection {
                    indices: vec![y, y, y, a],
                    channels: Channels::Rgba,
                },
                None => Selection {
                    indices: vec![y],
                    channels: Channels::Y,
                },
            }),
            _ => None,
        };
        if let Some(s) = sel {
            return Ok(s);
        }
    }
    Err(if luma_chroma {
        "luminance/chroma (Y RY BY) images are not supported; convert to RGB first".to_string()
    } else {
        format!("no R G B or Y channels (channels: {})", names.join(" "))
    })
}

/// Read an OpenEXR file from bytes ("OpenEXR File Layout": magic number, version
/// field, one header per part, offset tables, then scanline or tile chunks).
///
/// See the module documentation for the part and channel choice, the attribute
/// mapping ("Standard Attributes") and the checks on hostile input.
pub fn decode(bytes: &[u8]) -> Result<(Image, ExrInfo)> {
    if !sniff(bytes) {
        return Err(ImageError::new(
            ErrorKind::BadMagic,
            "not an OpenEXR file (magic number 76 2f 31 01 missing)",
            Position::Byte(0),
        ));
    }
    guarded("the file", || decode_inner(bytes))
}

fn decode_inner(bytes: &[u8]) -> Result<(Image, ExrInfo)> {
    let reader = exr::block::read(Cursor::new(bytes), false).map_err(|e| wrap(e, "header"))?;
    let headers = reader.headers();
    let mut reasons = Vec::new();
    let mut chosen = None;
    for (i, h) in headers.iter().enumerate() {
        if h.deep {
            reasons.push(format!("part {i}: deep data is not supported"));
            continue;
        }
        match select_channels(h) {
            Ok(s) => {
                chosen = Some((i, s));
                break;
            }
            Err(m) => reasons.push(format!("part {i}: {m}")),
        }
    }
    let Some((part, sel)) = chosen else {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            format!(
                "no readable image in the OpenEXR file ({})",
                reasons.join("; ")
            ),
            Position::None,
        ));
    };
    let header = headers[part].clone();
    if let Some(c) = header
        .channels
        .list
        .iter()
        .find(|c| c.sampling != Vec2(1, 1))
    {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            format!(
                "sub-sampled OpenEXR channel '{}' ({} x {}) is not supported",
                String::from_utf8_lossy(c.name.bytes()),
                c.sampling.0,
                c.sampling.1
            ),
            Position::None,
        ));
    }
    let (w, h) = (header.layer_size.0, header.layer_size.1);
    check_dimensions(w as u64, h as u64, Position::None)?;
    // Blocks decompress with all their channels: bound that as an f32 RGBA image of
    // the largest accepted size is bounded.
    let bytes_per_pixel: u64 = header
        .channels
        .list
        .iter()
        .map(|c| c.sample_type.bytes_per_sample() as u64)
        .sum();
    if bytes_per_pixel.saturating_mul(w as u64 * h as u64) > MAX_PIXELS * 16 {
        return Err(ImageError::new(
            ErrorKind::BadDimensions,
            format!(
                "{} channels of {w} x {h} pixels exceed the limit of {} bytes of samples",
                header.channels.list.len(),
                MAX_PIXELS * 16
            ),
            Position::None,
        ));
    }

    // The image's metadata, from the part's attributes.
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| String::from_utf8_lossy(c.name.bytes()).into_owned())
        .collect();
    let sample_type = |i: usize| match header.channels.list[i].sample_type {
        ExrSampleType::F16 => SampleType::Half,
        ExrSampleType::F32 => SampleType::Float,
        ExrSampleType::U32 => SampleType::Uint,
    };
    let mut read_names = Vec::new();
    let mut sample_types = Vec::new();
    for &i in &sel.indices {
        if !read_names.contains(&names[i]) {
            read_names.push(names[i].clone());
            sample_types.push(sample_type(i));
        }
    }
    let ignored: Vec<String> = names
        .iter()
        .filter(|n| !read_names.contains(n))
        .cloned()
        .collect();
    let shared = &header.shared_attributes;
    let own = &header.own_attributes;
    let chroma = shared.chromaticities.map(|c: Chromaticities| {
        [c.red, c.green, c.blue, c.white].map(|v| [f32_to_f64(v.0), f32_to_f64(v.1)])
    });
    let colorimetry = match chroma {
        None => Colorimetry::srgb(),
        Some(c) => colorimetry_of(c).ok_or_else(|| {
            ImageError::malformed(
                format!("OpenEXR chromaticities {c:?} do not define an RGB space"),
                Position::None,
            )
        })?,
    };
    let white_luminance = own.white_luminance.map(f32_to_f64);
    let exposure = match own.other.get(&Text::from(EXPOSURE_ATTRIBUTE)) {
        Some(AttributeValue::F64(v)) if v.is_finite() && *v > 0.0 => *v,
        Some(AttributeValue::F32(v)) if v.is_finite() && *v > 0.0 => f32_to_f64(*v),
        _ => 1.0,
    };
    let photometric_scale = match white_luminance {
        Some(l) if l.is_finite() && l > 0.0 => l * exposure,
        _ => RADIANCE_SCALE,
    };
    let text = |t: &Text| String::from_utf8_lossy(t.bytes()).into_owned();
    let view = match own.other.get(&Text::from(VIEW_ATTRIBUTE)) {
        Some(AttributeValue::Text(t)) => Some(text(t)),
        _ => None,
    };
    let header_lines: Vec<String> = own
        .comments
        .as_ref()
        .map(|c| text(c).lines().map(str::to_string).collect())
        .unwrap_or_default();
    let pixel_aspect = if shared.pixel_aspect.is_finite() && shared.pixel_aspect > 0.0 {
        1.0 / f32_to_f64(shared.pixel_aspect)
    } else {
        1.0
    };
    let info = ExrInfo {
        part,
        part_count: headers.len(),
        part_name: own.layer_name.as_ref().map(text),
        channels: read_names,
        sample_types,
        ignored_channels: ignored,
        compression: compression_name(header.compression).to_string(),
        tiled: header.blocks.has_tiles(),
        levels: count_levels(&header),
        data_window_origin: [own.layer_position.0, own.layer_position.1],
        display_window: (
            [
                shared.display_window.position.0,
                shared.display_window.position.1,
            ],
            [shared.display_window.size.0, shared.display_window.size.1],
        ),
        chromaticities: chroma,
        white_luminance,
    };

    // Read the compressed chunks of the full-resolution level of the chosen part.
    let chunks_reader = reader
        .filter_chunks(false, |_, tile, block| {
            block.layer == part && tile.level_index == Vec2(0, 0)
        })
        .map_err(|e| wrap(e, "offset table"))?;
    let meta = chunks_reader.meta_data().clone();
    let mut chunks: Vec<Chunk> =
        Vec::with_capacity(chunks_reader.expected_chunk_count().min(1 << 16));
    for (k, chunk) in chunks_reader.enumerate() {
        let chunk = chunk.map_err(|e| {
            let mut err = wrap(e, "pixel data");
            err.message = format!("{} (block {k})", err.message);
            err
        })?;
        if chunk.layer_index != part {
            return Err(ImageError::malformed(
                format!(
                    "OpenEXR block {k} belongs to part {} instead of {part}",
                    chunk.layer_index
                ),
                Position::None,
            ));
        }
        chunks.push(chunk);
    }

    // Decompress and convert in parallel, a batch of blocks at a time (memory stays
    // bounded by the batch), then copy the rows into place.
    let nc = sel.channels.count();
    let mut data = crate::image::pixel_buffer(w * h * nc);
    let mut seen: HashSet<(usize, usize)> = HashSet::new();
    let mut covered = 0usize;
    let batch = rayon::current_num_threads().max(1) * 4;
    let mut chunks = chunks.into_iter();
    loop {
        let group: Vec<Chunk> = chunks.by_ref().take(batch).collect();
        if group.is_empty() {
            break;
        }
        let blocks: Vec<Result<ConvertedBlock>> = group
            .into_par_iter()
            .map(|c| {
                guarded("a pixel block", || {
                    let block = UncompressedBlock::decompress_chunk(c, &meta, false)
                        .map_err(|e| wrap(e, "pixel block"))?;
                    convert_block(&block, &header, &sel, w, h)
                })
            })
            .collect();
        for b in blocks {
            let b = b?;
            if !seen.insert((b.x, b.y)) {
                return Err(ImageError::malformed(
                    format!("OpenEXR block at ({}, {}) appears twice", b.x, b.y),
                    Position::Scanline(b.y),
                ));
            }
            covered += b.w * b.h;
            for (r, src) in b.values.chunks_exact(b.w * nc).enumerate() {
                let start = ((b.y + r) * w + b.x) * nc;
                data[start..start + b.w * nc].copy_from_slice(src);
            }
        }
    }
    if covered != w * h {
        return Err(ImageError::new(
            ErrorKind::Truncated,
            format!("OpenEXR pixel blocks cover {covered} of {} pixels", w * h),
            Position::None,
        ));
    }

    let mut img = Image::from_data(w as u32, h as u32, sel.channels, data)?;
    img.colorimetry = colorimetry;
    img.photometric_scale = photometric_scale;
    img.exposure = exposure;
    img.view = view;
    img.pixel_aspect = pixel_aspect;
    img.header = header_lines;
    Ok((img, info))
}

/// The OpenEXR name of a compression method.
fn compression_name(c: exr::compression::Compression) -> &'static str {
    use exr::compression::Compression as C;
    match c {
        C::Uncompressed => "none",
        C::RLE => "rle",
        C::ZIP1 => "zips",
        C::ZIP16 => "zip",
        C::PIZ => "piz",
        C::PXR24 => "pxr24",
        C::B44 => "b44",
        C::B44A => "b44a",
        C::DWAA(_) => "dwaa",
        C::DWAB(_) => "dwab",
        C::HTJ2K32 => "htj2k32",
        C::HTJ2K256 => "htj2k256",
    }
}

/// Number of resolution levels of a part.
fn count_levels(header: &Header) -> usize {
    use exr::meta::attribute::LevelMode;
    match header.blocks {
        exr::meta::BlockDescription::Tiles(t) => match t.level_mode {
            LevelMode::Singular => 1,
            LevelMode::MipMap => {
                let m = header.layer_size.0.max(header.layer_size.1).max(1);
                (usize::BITS - m.leading_zeros()) as usize
            }
            LevelMode::RipMap => {
                let bits = |v: usize| (usize::BITS - v.max(1).leading_zeros()) as usize;
                bits(header.layer_size.0) * bits(header.layer_size.1)
            }
        },
        _ => 1,
    }
}

/// One block's pixels as interleaved f32 in image channel order.
struct ConvertedBlock {
    x: usize,
    y: usize,
    w: usize,
    h: usize,
    values: Vec<f32>,
}

/// Interleave the selected channels of a decompressed block.
fn convert_block(
    block: &UncompressedBlock,
    header: &Header,
    sel: &Selection,
    width: usize,
    height: usize,
) -> Result<ConvertedBlock> {
    let (bx, by) = (block.index.pixel_position.0, block.index.pixel_position.1);
    let (bw, bh) = (block.index.pixel_size.0, block.index.pixel_size.1);
    if bw == 0 || bh == 0 || bx.saturating_add(bw) > width || by.saturating_add(bh) > height {
        return Err(ImageError::malformed(
            format!("OpenEXR block {bw} x {bh} at ({bx}, {by}) lies outside the {width} x {height} data window"),
            Position::None,
        ));
    }
    let bytes_per_line: usize = header
        .channels
        .list
        .iter()
        .map(|c| c.sample_type.bytes_per_sample() * bw)
        .sum();
    if block.data.len() != bytes_per_line * bh {
        return Err(ImageError::malformed(
            format!(
                "OpenEXR block at ({bx}, {by}) decompressed to {} bytes instead of {}",
                block.data.len(),
                bytes_per_line * bh
            ),
            Position::Scanline(by),
        ));
    }
    let nc = sel.channels.count();
    let mut values = vec![0f32; bw * bh * nc];
    for line in block.lines(&header.channels) {
        let loc = line.location;
        let slots: Vec<usize> = (0..nc).filter(|&k| sel.indices[k] == loc.channel).collect();
        if slots.is_empty() {
            continue;
        }
        let row = loc
            .position
            .1
            .checked_sub(by)
            .filter(|&r| r < bh)
            .ok_or_else(|| {
                ImageError::malformed("OpenEXR line outside its block", Position::Scanline(by))
            })?;
        let out = &mut values[row * bw * nc..(row + 1) * bw * nc];
        let st = header.channels.list[loc.channel].sample_type;
        let put = |out: &mut [f32], x: usize, v: f32| {
            for &k in &slots {
                out[x * nc + k] = v;
            }
        };
        match st {
            ExrSampleType::F16 => {
                for (x, b) in line.value.chunks_exact(2).take(bw).enumerate() {
                    put(out, x, f16::from_ne_bytes([b[0], b[1]]).to_f32());
                }
            }
            ExrSampleType::F32 => {
                for (x, b) in line.value.chunks_exact(4).take(bw).enumerate() {
                    put(out, x, f32::from_ne_bytes([b[0], b[1], b[2], b[3]]));
                }
            }
            ExrSampleType::U32 => {
                for (x, b) in line.value.chunks_exact(4).take(bw).enumerate() {
                    put(out, x, u32::from_ne_bytes([b[0], b[1], b[2], b[3]]) as f32);
                }
            }
        }
    }
    Ok(ConvertedBlock {
        x: bx,
        y: by,
        w: bw,
        h: bh,
        values,
    })
}

/// Encode an image as a single-part scanline OpenEXR file ("OpenEXR File Layout";
/// `lineOrder` INCREASING_Y, data window = display window at the origin).
///
/// Channels: `R G B` (+ `A`) for RGB(A) images, `Y` for grey ones; XYZ images are
/// written as `R G B` with the XYZ chromaticities (see the module notes for the
/// attributes). With [`PixelType::Half`], finite values beyond ±65504 are clamped to
/// it (infinities and NaN stay what they are); alpha uses the same sample type.
pub fn encode(img: &Image, options: &WriteOptions) -> Result<Vec<u8>> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let nc = img.channels().count();
    let names: &[&str] = match img.channels() {
        Channels::Rgb => &["R", "G", "B"],
        Channels::Rgba => &["R", "G", "B", "A"],
        Channels::Y => &["Y"],
    };
    let data = img.data();
    let plane = |k: usize| -> Vec<f32> { data.iter().skip(k).step_by(nc).copied().collect() };
    let channels: Vec<AnyChannel<FlatSamples>> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let p = plane(k);
            let samples = match options.pixel_type {
                PixelType::Float => FlatSamples::F32(p),
                PixelType::Half => FlatSamples::F16(
                    p.into_iter()
                        .map(|v| {
                            let v = if v.is_finite() {
                                v.clamp(-HALF_MAX, HALF_MAX)
                            } else {
                                v
                            };
                            f16::from_f32(v)
                        })
                        .collect(),
                ),
            };
            AnyChannel::new(*name, samples)
        })
        .collect();

    let mut attributes = LayerAttributes::default();
    let cd = img.cd_per_unit();
    if cd.is_finite() && cd > 0.0 {
        attributes.white_luminance = Some(cd as f32);
    }
    if img.exposure != 1.0 && img.exposure.is_finite() && img.exposure > 0.0 {
        attributes.other.insert(
            Text::from(EXPOSURE_ATTRIBUTE),
            AttributeValue::F64(img.exposure),
        );
    }
    let to_text = |s: &str| Text::from_slice_unchecked(s.as_bytes());
    if let Some(v) = &img.view {
        attributes
            .other
            .insert(Text::from(VIEW_ATTRIBUTE), AttributeValue::Text(to_text(v)));
    }
    let comments: Vec<&str> = img
        .header
        .iter()
        .map(|l| l.as_str())
        .filter(|l| !l.is_empty() && !l.contains('\n'))
        .collect();
    if !comments.is_empty() {
        attributes.comments = Some(to_text(&comments.join("\n")));
    }
    if !options.software.is_empty() {
        attributes.software_name = Some(to_text(&options.software));
    }
    let encoding = Encoding {
        compression: options.compression.to_exr(),
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = exr::prelude::Layer::new(
        (w, h),
        attributes,
        encoding,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut image = ExrImage::from_layer(layer);
    let c = chromaticities_of(&img.colorimetry).map(|v| Vec2(v[0] as f32, v[1] as f32));
    image.attributes.chromaticities = Some(Chromaticities {
        red: c[0],
        green: c[1],
        blue: c[2],
        white: c[3],
    });
    if img.pixel_aspect.is_finite() && img.pixel_aspect > 0.0 {
        image.attributes.pixel_aspect = (1.0 / img.pixel_aspect) as f32;
    }
    let mut out = Cursor::new(Vec::with_capacity(w * h * nc * 2 + 1024));
    image.write().to_buffered(&mut out).map_err(|e| {
        ImageError::new(
            ErrorKind::CannotEncode,
            format!("cannot write OpenEXR: {e}"),
            Position::None,
        )
    })?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use exr::prelude::{ImageAttributes, IntegerBounds, Layer, Levels};

    /// A test image with a wide range, negatives and a distinct value per sample.
    fn test_image(w: u32, h: u32, channels: Channels) -> Image {
        let n = (w * h) as usize * channels.count();
        let data = (0..n)
            .map(|i| {
                let e = (i % 13) as i32 - 6;
                let s = if i % 7 == 3 { -1.0 } else { 1.0 };
                s * (1.0 + i as f32 * 0.001_234_5) * 10f32.powi(e)
            })
            .collect();
        Image::from_data(w, h, channels, data).unwrap()
    }

    /// A layer for [`raw_exr`]: name and (channel name, samples).
    type RawLayer = (Option<&'static str>, Vec<(&'static str, FlatSamples)>);

    /// Write a file with the exr crate directly: one layer per entry.
    fn raw_exr(
        size: (usize, usize),
        blocks: Blocks,
        compression: exr::compression::Compression,
        layers: Vec<RawLayer>,
    ) -> Vec<u8> {
        let layers: Vec<_> = layers
            .into_iter()
            .map(|(name, chans)| {
                let attrs = LayerAttributes {
                    layer_name: name.map(Text::from),
                    ..Default::default()
                };
                let chans = chans
                    .into_iter()
                    .map(|(n, s)| AnyChannel::new(n, s))
                    .collect::<Vec<_>>();
                Layer::new(
                    size,
                    attrs,
                    Encoding {
                        compression,
                        blocks,
                        line_order: LineOrder::Increasing,
                    },
                    AnyChannels::sort(SmallVec::from_vec(chans)),
                )
            })
            .collect();
        let image = ExrImage::from_layers(
            ImageAttributes::new(IntegerBounds::from_dimensions(size)),
            layers,
        );
        let mut out = Cursor::new(Vec::new());
        image.write().to_buffered(&mut out).unwrap();
        out.into_inner()
    }

    fn ramp(n: usize, k: f32) -> Vec<f32> {
        (0..n).map(|i| i as f32 * k).collect()
    }

    #[test]
    fn magic_is_sniffed() {
        let bytes = encode(&test_image(2, 2, Channels::Rgb), &WriteOptions::default()).unwrap();
        assert!(sniff(&bytes));
        assert!(!sniff(b"#?RADIANCE\n"));
        assert_eq!(
            decode(b"PF\n1 1\n-1\n").unwrap_err().kind,
            ErrorKind::BadMagic
        );
    }

    #[test]
    fn float_round_trip_is_exact_for_every_compression_and_layout() {
        for channels in [Channels::Rgb, Channels::Rgba, Channels::Y] {
            let img = test_image(37, 21, channels);
            for compression in [
                Compression::None,
                Compression::Rle,
                Compression::Zips,
                Compression::Zip,
                Compression::Piz,
            ] {
                let opts = WriteOptions {
                    compression,
                    ..Default::default()
                };
                let (back, info) = decode(&encode(&img, &opts).unwrap()).unwrap();
                assert_eq!(back.channels(), channels);
                assert_eq!((back.width(), back.height()), (37, 21));
                assert_eq!(back.data(), img.data(), "{channels:?} {compression:?}");
                assert!(info.sample_types.iter().all(|&t| t == SampleType::Float));
                assert!(!info.tiled);
            }
        }
    }

    #[test]
    fn half_round_trip_is_within_half_precision() {
        let mut img = test_image(19, 7, Channels::Rgba);
        img.data_mut().iter_mut().for_each(|v| *v *= 0.01);
        for compression in [Compression::Piz, Compression::Zip] {
            let opts = WriteOptions {
                pixel_type: PixelType::Half,
                compression,
                ..Default::default()
            };
            let (back, info) = decode(&encode(&img, &opts).unwrap()).unwrap();
            assert!(info.sample_types.iter().all(|&t| t == SampleType::Half));
            for (a, b) in img.data().iter().zip(back.data()) {
                // Round to nearest: half of one unit in the 11th significant bit, or
                // the subnormal spacing 2^-24 near zero.
                let tol = (a.abs() * 2f32.powi(-11)).max(2f32.powi(-25));
                assert!((a - b).abs() <= tol, "{a} -> {b}");
            }
        }
        // Beyond the half range: clamped, not infinite; specials preserved.
        let big =
            Image::from_data(4, 1, Channels::Y, vec![1e6, -1e6, f32::INFINITY, f32::NAN]).unwrap();
        let opts = WriteOptions {
            pixel_type: PixelType::Half,
            ..Default::default()
        };
        let (back, _) = decode(&encode(&big, &opts).unwrap()).unwrap();
        assert_eq!(&back.data()[..3], &[HALF_MAX, -HALF_MAX, f32::INFINITY]);
        assert!(back.data()[3].is_nan());
    }

    #[test]
    fn attributes_map_to_colorimetry_scale_and_provenance() {
        let mut img = test_image(5, 3, Channels::Rgb);
        img.exposure = 2.0;
        img.photometric_scale = 179.0;
        img.pixel_aspect = 1.25;
        img.view = Some("-vtv -vp 0 0 1 -vd 0 1 0".into());
        img.header = vec!["rpict -ab 2 scene.oct".into(), "pfilt -x /2".into()];
        for colorimetry in [
            Colorimetry::radiance(),
            Colorimetry::srgb(),
            Colorimetry::Xyz,
        ] {
            img.colorimetry = colorimetry;
            let bytes = encode(&img, &WriteOptions::default()).unwrap();
            let (back, info) = decode(&bytes).unwrap();
            assert!(back.colorimetry.approx_eq(&colorimetry), "{colorimetry:?}");
            assert_eq!(
                back.colorimetry, colorimetry,
                "exact after decimal rounding"
            );
            // whiteLuminance is cd/m² of (1,1,1) in the stored values: 179 / 2.
            assert_eq!(info.white_luminance, Some(89.5));
            assert_eq!(back.exposure, 2.0);
            assert!((back.photometric_scale - 179.0).abs() < 1e-9);
            assert!((back.cd_per_unit() - img.cd_per_unit()).abs() < 1e-9);
            assert!((back.pixel_aspect - 1.25).abs() < 1e-6);
            assert_eq!(back.view, img.view);
            assert_eq!(back.header, img.header);
        }
        // The relation whiteLuminance = scale holds because (1,1,1) has Y = 1 in
        // every normalised RGB space.
        for c in [
            Colorimetry::radiance(),
            Colorimetry::srgb(),
            Colorimetry::Xyz,
        ] {
            let k = c.luminance_coefficients().unwrap();
            assert!((k.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn missing_attributes_mean_rec709_and_no_absolute_scale() {
        let bytes = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::ZIP16,
            vec![(
                None,
                vec![
                    ("R", FlatSamples::F32(ramp(6, 1.0))),
                    ("G", FlatSamples::F32(ramp(6, 2.0))),
                    ("B", FlatSamples::F32(ramp(6, 3.0))),
                ],
            )],
        );
        let (img, info) = decode(&bytes).unwrap();
        assert_eq!(img.colorimetry, Colorimetry::srgb());
        assert_eq!(info.chromaticities, None);
        assert_eq!(info.white_luminance, None);
        assert_eq!(img.photometric_scale, RADIANCE_SCALE);
        assert_eq!(img.exposure, 1.0);
        assert_eq!(img.rgb(2, 1), [5.0, 10.0, 15.0]);
    }

    #[test]
    fn tiled_uint_half_and_mixed_files_are_read() {
        let (w, h) = (45, 29);
        let n = w * h;
        let bytes = raw_exr(
            (w, h),
            Blocks::Tiles(Vec2(16, 8)),
            exr::compression::Compression::PIZ,
            vec![(
                None,
                vec![
                    (
                        "R",
                        FlatSamples::F16(ramp(n, 0.5).into_iter().map(f16::from_f32).collect()),
                    ),
                    ("G", FlatSamples::F32(ramp(n, 0.25))),
                    ("B", FlatSamples::U32((0..n as u32).collect())),
                    ("Z", FlatSamples::F32(vec![7.0; n])),
                ],
            )],
        );
        let (img, info) = decode(&bytes).unwrap();
        assert!(info.tiled);
        assert_eq!(img.channels(), Channels::Rgb);
        assert_eq!(info.channels, ["R", "G", "B"]);
        assert_eq!(
            info.sample_types,
            [SampleType::Half, SampleType::Float, SampleType::Uint]
        );
        assert_eq!(info.ignored_channels, ["Z"]);
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as f32;
                let want = [f16::from_f32(i * 0.5).to_f32(), i * 0.25, i];
                assert_eq!(img.rgb(x as u32, y as u32), want);
            }
        }
    }

    #[test]
    fn mip_mapped_files_give_the_full_resolution() {
        let size = Vec2(20, 12);
        let rounding = exr::math::RoundingMode::Down;
        let levels: Vec<_> = exr::meta::mip_map_levels(rounding, size).collect();
        let chan = |name: &'static str, k: f32| {
            AnyChannel::new(
                name,
                Levels::Mip {
                    rounding_mode: rounding,
                    level_data: levels
                        .iter()
                        .enumerate()
                        .map(|(l, (_, s))| FlatSamples::F32(vec![k + l as f32; s.area()]))
                        .collect(),
                },
            )
        };
        let layer = Layer::new(
            size,
            LayerAttributes::default(),
            Encoding {
                compression: exr::compression::Compression::ZIP1,
                blocks: Blocks::Tiles(Vec2(8, 8)),
                line_order: LineOrder::Increasing,
            },
            AnyChannels::sort(SmallVec::from_vec(vec![
                chan("R", 1.0),
                chan("G", 2.0),
                chan("B", 3.0),
            ])),
        );
        let mut out = Cursor::new(Vec::new());
        ExrImage::from_layer(layer)
            .write()
            .to_buffered(&mut out)
            .unwrap();
        let (img, info) = decode(out.get_ref()).unwrap();
        assert_eq!((img.width(), img.height()), (20, 12));
        assert_eq!(info.levels, levels.len());
        assert!(img.data().chunks(3).all(|p| p == [1.0, 2.0, 3.0]));
    }

    #[test]
    fn channel_groups_and_parts_are_chosen_as_documented() {
        let n = 6;
        // Part 0 has only depth; part 1 a prefixed RGBA layer and a grey one.
        let bytes = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::RLE,
            vec![
                (Some("depth"), vec![("Z", FlatSamples::F32(vec![1.0; n]))]),
                (
                    Some("beauty"),
                    vec![
                        ("diffuse.R", FlatSamples::F32(vec![1.0; n])),
                        ("diffuse.G", FlatSamples::F32(vec![2.0; n])),
                        ("diffuse.B", FlatSamples::F32(vec![3.0; n])),
                        ("diffuse.A", FlatSamples::F32(vec![0.5; n])),
                        ("mask.Y", FlatSamples::F32(vec![9.0; n])),
                    ],
                ),
            ],
        );
        let (img, info) = decode(&bytes).unwrap();
        assert_eq!((info.part, info.part_count), (1, 2));
        assert_eq!(info.part_name.as_deref(), Some("beauty"));
        assert_eq!(img.channels(), Channels::Rgba);
        assert_eq!(&img.data()[..4], &[1.0, 2.0, 3.0, 0.5]);
        assert_eq!(info.ignored_channels, ["mask.Y"]);

        // Grey with alpha becomes grey RGBA.
        let ya = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::Uncompressed,
            vec![(
                None,
                vec![
                    ("Y", FlatSamples::F32(vec![4.0; n])),
                    ("A", FlatSamples::F32(vec![0.25; n])),
                ],
            )],
        );
        let (img, _) = decode(&ya).unwrap();
        assert_eq!(img.channels(), Channels::Rgba);
        assert_eq!(&img.data()[..4], &[4.0, 4.0, 4.0, 0.25]);

        // Luminance/chroma and channel sets without colour are refused clearly.
        let yc = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::Uncompressed,
            vec![(
                None,
                vec![
                    ("Y", FlatSamples::F32(vec![4.0; n])),
                    ("RY", FlatSamples::F32(vec![0.0; n])),
                    ("BY", FlatSamples::F32(vec![0.0; n])),
                ],
            )],
        );
        let e = decode(&yc).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(e.message.contains("luminance/chroma"), "{e}");
        let z = raw_exr(
            (3, 2),
            Blocks::ScanLines,
            exr::compression::Compression::Uncompressed,
            vec![(None, vec![("Z", FlatSamples::F32(vec![4.0; n]))])],
        );
        let e = decode(&z).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(e.message.contains("channels: Z"), "{e}");
    }

    /// Overwrite the data window (box2i) of the first header and its chunk count
    /// (ZIP: 16 scanlines a chunk) so that the header stays self-consistent.
    fn set_data_window(bytes: &mut [u8], max: (i32, i32)) {
        let key = b"dataWindow\0box2i\0";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
        bytes[at + 8..at + 12].copy_from_slice(&max.0.to_le_bytes());
        bytes[at + 12..at + 16].copy_from_slice(&max.1.to_le_bytes());
        let key = b"chunkCount\0int\0";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
        let chunks = (max.1 + 1 + 15) / 16;
        bytes[at..at + 4].copy_from_slice(&chunks.to_le_bytes());
    }

    #[test]
    fn hostile_inputs_are_errors() {
        let good = encode(&test_image(20, 9, Channels::Rgb), &WriteOptions::default()).unwrap();
        for cut in [3, 4, 10, 100, good.len() / 2, good.len() - 1] {
            let e = decode(&good[..cut]).unwrap_err();
            assert!(
                matches!(
                    e.kind,
                    ErrorKind::Truncated | ErrorKind::Malformed | ErrorKind::BadMagic
                ),
                "cut {cut}: {e:?}"
            );
        }
        let e = decode(&good[..good.len() - 1]).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated, "{e}");
        // Absurd dimensions are refused before any pixel memory is allocated.
        for max in [(1 << 20, 1 << 20), ((1 << 21) - 1, 0), (40_000, 40_000)] {
            let mut huge = good.clone();
            set_data_window(&mut huge, max);
            let e = decode(&huge).unwrap_err();
            assert_eq!(e.kind, ErrorKind::BadDimensions, "{max:?}: {e}");
        }
        // Within the pixel limit, but with too many bytes of channels per pixel.
        let n = 20 * 9;
        let mut wide = raw_exr(
            (20, 9),
            Blocks::ScanLines,
            exr::compression::Compression::ZIP16,
            vec![(
                None,
                ["R", "G", "B", "U", "V"]
                    .iter()
                    .map(|&c| (c, FlatSamples::F32(vec![0.5; n])))
                    .collect(),
            )],
        );
        set_data_window(&mut wide, (32767, 32767));
        let e = decode(&wide).unwrap_err();
        assert_eq!(e.kind, ErrorKind::BadDimensions);
        assert!(e.message.contains("5 channels"), "{e}");
        // A consistent header whose offset table is missing: truncated, not allocated.
        let mut tall = good.clone();
        set_data_window(&mut tall, (19, 100_000));
        assert_eq!(decode(&tall).unwrap_err().kind, ErrorKind::Truncated);
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error_not_a_panic() {
        let opts = WriteOptions {
            pixel_type: PixelType::Half,
            compression: Compression::Piz,
            ..Default::default()
        };
        let good = encode(&test_image(11, 40, Channels::Rgba), &opts).unwrap();
        for cut in 0..good.len() {
            assert!(decode(&good[..cut]).is_err(), "cut {cut}");
        }
    }

    /// Fixed seed: the same mutations on every run.
    const SEED: u64 = 0x0e71_2026;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 300,
            failure_persistence: None,
            rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
            rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
            ..Default::default()
        })]
        #[test]
        fn mutated_files_never_panic(seed in 0u64..u64::MAX, flips in 1usize..20, comp in 0usize..5) {
            let compression = [Compression::None, Compression::Rle, Compression::Zips,
                Compression::Zip, Compression::Piz][comp];
            let opts = WriteOptions {
                pixel_type: if seed % 2 == 0 { PixelType::Half } else { PixelType::Float },
                compression,
                ..Default::default()
            };
            let good = encode(&test_image(13, 35, Channels::Rgb), &opts).unwrap();
            crate::test_support::for_each_mutant(&good, seed, flips, |b| {
                let _ = decode(b);
            });
        }
    }
}
