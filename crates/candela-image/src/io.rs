//! Reading and writing image files: format from the magic bytes (reading) or the file
//! extension (writing), `-` for stdin/stdout, and atomic writes (temporary file beside
//! the target, then rename) so a failure never leaves a partial file.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{Channels, Colorimetry, Image};
use crate::{ldr, openexr, pfm, radiance, tiff};

/// The file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// Radiance RGBE / XYZE picture (`.hdr`, `.pic`, `.rgbe`, `.xyze`).
    #[default]
    Radiance,
    /// TIFF: LogLuv 32/24, LogL16, float, 16- and 8-bit integer (`.tif`, `.tiff`).
    Tiff,
    /// OpenEXR (`.exr`).
    OpenExr,
    /// Portable float map (`.pfm`).
    Pfm,
    /// PNG, 8 or 16 bit, sRGB (`.png`).
    Png,
    /// JPEG, sRGB (`.jpg`, `.jpeg`).
    Jpeg,
}

/// The names [`Format::from_name`] understands.
pub const FORMAT_NAMES: &str =
    "hdr/pic/xyze (Radiance), tif/tiff (LogLuv, float), exr (OpenEXR), pfm, png, jpg/jpeg";

impl Format {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Format::Radiance => "radiance",
            Format::Tiff => "tiff",
            Format::OpenExr => "openexr",
            Format::Pfm => "pfm",
            Format::Png => "png",
            Format::Jpeg => "jpeg",
        }
    }

    /// The format a file name's extension asks for.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Format::from_name(&ext).ok()
    }

    /// Parse a format name or extension.
    pub fn from_name(name: &str) -> Result<Format> {
        match name.to_ascii_lowercase().as_str() {
            "hdr" | "pic" | "rgbe" | "xyze" | "radiance" => Ok(Format::Radiance),
            "tif" | "tiff" | "logluv" => Ok(Format::Tiff),
            "exr" | "openexr" => Ok(Format::OpenExr),
            "pfm" => Ok(Format::Pfm),
            "png" => Ok(Format::Png),
            "jpg" | "jpeg" => Ok(Format::Jpeg),
            other => Err(ImageError::new(
                ErrorKind::Unsupported,
                format!("unknown image format '{other}' (known: {FORMAT_NAMES})"),
                Position::None,
            )),
        }
    }

    /// The format of file contents, from their first bytes.
    pub fn detect(bytes: &[u8]) -> Option<Format> {
        if radiance::sniff(bytes) {
            Some(Format::Radiance)
        } else if tiff::sniff(bytes) {
            Some(Format::Tiff)
        } else if openexr::sniff(bytes) {
            Some(Format::OpenExr)
        } else if pfm::sniff(bytes) {
            Some(Format::Pfm)
        } else {
            match ldr::detect(bytes) {
                Some(ldr::LdrFormat::Png) => Some(Format::Png),
                Some(ldr::LdrFormat::Jpeg) => Some(Format::Jpeg),
                None => None,
            }
        }
    }
}

/// A decoded file: the image and what the file was.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// The pixels and metadata.
    pub image: Image,
    /// The container format.
    pub format: Format,
    /// The encoding inside it, for people (e.g. "32-bit_rle_rgbe, new RLE, -Y N +X M").
    pub encoding: String,
    /// Where the colorimetry came from: the file, or the format's assumption when the
    /// file records none (for people, e.g. "assumed: PFM records no primaries").
    pub colorimetry_source: String,
}

/// Decode file contents of any known format.
pub fn decode(bytes: &[u8]) -> Result<Decoded> {
    let format = Format::detect(bytes).ok_or_else(|| {
        ImageError::new(
            ErrorKind::BadMagic,
            format!("not an image in a known format ({FORMAT_NAMES})"),
            Position::Byte(0),
        )
    })?;
    let (image, encoding, colorimetry_source) = match format {
        Format::Radiance => {
            let (image, info) = radiance::decode(bytes)?;
            let fmt = match info.format {
                radiance::PixelFormat::Rgbe => "32-bit_rle_rgbe",
                radiance::PixelFormat::Xyze => "32-bit_rle_xyze",
            };
            let res = info
                .orientation
                .resolution_line(image.width(), image.height());
            let text = format!("{fmt}, {:?} scanlines, {res}", info.encoding);
            let source = match (info.format, info.primaries_given) {
                (radiance::PixelFormat::Xyze, _) => "from FORMAT=32-bit_rle_xyze (CIE XYZ)",
                (_, true) => "from the PRIMARIES line",
                (_, false) => "assumed: no PRIMARIES line, Radiance's standard primaries",
            };
            (image, text, source.to_string())
        }
        Format::Tiff => {
            let (image, info) = tiff::decode(bytes)?;
            let mut text = format!(
                "{:?}, compression {:?}, {:?}",
                info.encoding, info.compression, info.byte_order
            );
            if let Some(st) = info.stonits {
                text.push_str(&format!(", STONITS {st}"));
            }
            let source = if image.channels() == Channels::Y {
                "none (grey: luminance only)"
            } else if image.colorimetry == Colorimetry::Xyz {
                "CIE XYZ (LogLuv, or XYZ primaries)"
            } else if info.primaries.is_some() {
                "from the PrimaryChromaticities and WhitePoint tags"
            } else {
                "assumed: no PrimaryChromaticities tag, Rec. 709"
            };
            (image, text, source.to_string())
        }
        Format::OpenExr => {
            let (image, info) = openexr::decode(bytes)?;
            let text = format!(
                "{} {}, channels {}, {:?}",
                if info.tiled { "tiled" } else { "scanline" },
                info.compression,
                info.channels.join(","),
                info.sample_types
            );
            let source = if info.chromaticities.is_some() {
                "from the chromaticities attribute"
            } else {
                "assumed: no chromaticities attribute, Rec. 709 (the OpenEXR default)"
            };
            (image, text, source.to_string())
        }
        Format::Pfm => {
            let (image, info) = pfm::decode(bytes)?;
            let text = format!(
                "{}, {:?} endian, scale {}",
                if info.grey { "Pf grey" } else { "PF colour" },
                info.endian,
                info.scale
            );
            let source = "assumed: PFM records no primaries, linear sRGB / Rec. 709";
            (image, text, source.to_string())
        }
        Format::Png | Format::Jpeg => {
            let (image, info) = ldr::decode(bytes)?;
            let text = format!(
                "{}-bit, transfer {:?} ({:?}){}",
                info.bit_depth,
                info.transfer,
                info.tag,
                if info.alpha { ", alpha" } else { "" }
            );
            let source = match info.tag {
                ldr::ColourTag::Cicp => "from the cICP chunk",
                ldr::ColourTag::Srgb => "from the sRGB chunk",
                ldr::ColourTag::Gamma => {
                    "from the cHRM chunk when present, else sRGB assumed (gAMA)"
                }
                ldr::ColourTag::IccAssumedSrgb => "assumed: ICC profile not read, sRGB",
                ldr::ColourTag::Untagged => "assumed: no colour chunk or profile, sRGB",
            };
            (image, text, source.to_string())
        }
    };
    Ok(Decoded {
        image,
        format,
        encoding,
        colorimetry_source,
    })
}

/// Read and decode a file; `-` reads standard input.
pub fn read(path: &Path) -> Result<Decoded> {
    let bytes = if path == Path::new("-") {
        let mut buf = Vec::new();
        std::io::stdin()
            .read_to_end(&mut buf)
            .map_err(|e| ImageError::io(&e).in_file("<stdin>"))?;
        buf
    } else {
        std::fs::read(path).map_err(|e| ImageError::io(&e).in_file(path))?
    };
    decode(&bytes).map_err(|e| e.in_file(path))
}

/// How to write a file.
#[derive(Debug, Clone, Default)]
pub struct WriteSpec {
    /// Container format.
    pub format: Format,
    /// Format-specific compression / encoding name: Radiance `rle`, `flat`, `old`; TIFF
    /// `logluv` (32-bit, default), `logluv24`, `logl16`, `float`, `half`, `uint16`,
    /// `uint8` (`float`, `uint16` and `uint8` also as `float-deflate`, `float-zip`,
    /// `float-lzw` and so on: compressed, with a predictor); OpenEXR
    /// `[float-|half-]zip|piz|rle|zips|none`; PFM `little`, `big`; PNG `8`, `16`.
    pub compression: Option<String>,
    /// LDR output: scale so the 99th percentile of max(R, G, B) is 1 first.
    pub auto_exposure: bool,
    /// JPEG quality 1..100.
    pub quality: Option<u8>,
}

impl WriteSpec {
    /// The spec for `path` from its extension, or the explicit `format` name.
    pub fn for_path(
        path: &Path,
        format: Option<&str>,
        compression: Option<&str>,
    ) -> Result<WriteSpec> {
        let format = match format {
            Some(f) => Format::from_name(f)?,
            None if path == Path::new("-") => Format::Radiance,
            None => Format::from_path(path).ok_or_else(|| {
                ImageError::new(
                    ErrorKind::Unsupported,
                    format!(
                        "cannot tell the format from the extension; give --format ({FORMAT_NAMES})"
                    ),
                    Position::None,
                )
                .in_file(path)
            })?,
        };
        Ok(WriteSpec {
            format,
            compression: compression.map(str::to_string),
            ..Default::default()
        })
    }
}

/// The Radiance scanline encoding named by a `--compression` value.
pub fn radiance_encoding(name: Option<&str>) -> Result<radiance::Encoding> {
    Ok(match name.map(str::to_ascii_lowercase).as_deref() {
        None | Some("rle") | Some("new") => radiance::Encoding::NewRle,
        Some("flat") | Some("none") => radiance::Encoding::Flat,
        Some("old") | Some("oldrle") => radiance::Encoding::OldRle,
        Some(other) => {
            return Err(ImageError::new(
                ErrorKind::CannotEncode,
                format!("Radiance compression '{other}' (use rle, flat or old)"),
                Position::None,
            ))
        }
    })
}

fn bad_compression(format: Format, name: &str, known: &str) -> ImageError {
    ImageError::new(
        ErrorKind::CannotEncode,
        format!("{} compression '{name}' (use {known})", format.name()),
        Position::None,
    )
}

/// Encode an image to bytes.
pub fn encode(img: &Image, spec: &WriteSpec) -> Result<Vec<u8>> {
    let comp = spec.compression.as_deref().map(str::to_ascii_lowercase);
    let comp = comp.as_deref();
    match spec.format {
        Format::Radiance => {
            let encoding = radiance_encoding(comp)?;
            radiance::encode(
                img,
                &radiance::WriteOptions {
                    encoding,
                    ..Default::default()
                },
            )
        }
        Format::Tiff => {
            use tiff::TiffEncoding as E;
            let grey = img.channels() == crate::image::Channels::Y;
            let (comp, compression) = match comp.and_then(|c| c.rsplit_once('-')) {
                Some((e, "deflate" | "zip")) => (Some(e), Some(tiff::Compression::Deflate)),
                Some((e, "lzw")) => (Some(e), Some(tiff::Compression::Lzw)),
                _ => (comp, None),
            };
            let encoding = match comp {
                None if grey => E::LogL16,
                None | Some("logluv") | Some("logluv32") | Some("sgilog") => E::LogLuv32,
                Some("logluv24") | Some("sgilog24") => E::LogLuv24,
                Some("logl16") | Some("logl") => E::LogL16,
                Some("float") | Some("float32") | Some("none") => E::Float32,
                Some("half") | Some("float16") => E::Float16,
                Some("uint16") | Some("16") => E::Uint16,
                Some("uint8") | Some("8") => E::Uint8,
                Some(other) => {
                    return Err(bad_compression(
                        spec.format,
                        other,
                        "logluv, logluv24, logl16, float, half, uint16, uint8; float-deflate, float-lzw",
                    ))
                }
            };
            tiff::encode(
                img,
                &tiff::TiffWriteOptions {
                    encoding,
                    compression,
                    ..Default::default()
                },
            )
        }
        Format::OpenExr => {
            let name = comp.unwrap_or("float-zip");
            let (pixel, method) = match name.split_once('-') {
                Some((p, m)) => (p, m),
                None => ("float", name),
            };
            let pixel_type = match pixel {
                "float" => openexr::PixelType::Float,
                "half" => openexr::PixelType::Half,
                _ => {
                    return Err(bad_compression(
                        spec.format,
                        name,
                        "[float-|half-]zip|piz|rle|zips|none",
                    ))
                }
            };
            let compression = match method {
                "zip" => openexr::Compression::Zip,
                "piz" => openexr::Compression::Piz,
                "rle" => openexr::Compression::Rle,
                "zips" => openexr::Compression::Zips,
                "none" => openexr::Compression::None,
                _ => {
                    return Err(bad_compression(
                        spec.format,
                        name,
                        "[float-|half-]zip|piz|rle|zips|none",
                    ))
                }
            };
            openexr::encode(
                img,
                &openexr::WriteOptions {
                    pixel_type,
                    compression,
                    ..Default::default()
                },
            )
        }
        Format::Pfm => {
            let endian = match comp {
                None | Some("little") | Some("le") => pfm::Endian::Little,
                Some("big") | Some("be") => pfm::Endian::Big,
                Some(other) => return Err(bad_compression(spec.format, other, "little, big")),
            };
            pfm::encode(
                img,
                &pfm::WriteOptions {
                    endian,
                    convert_to_srgb: false,
                },
            )
        }
        Format::Png | Format::Jpeg => ldr::encode(img, &ldr_options(spec)?),
    }
}

/// The temporary name beside `target` used while writing it (hidden, and ending in the
/// target's extension, for encoders that choose the format from the name).
pub fn temp_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = target
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    target.with_file_name(format!(".{name}.{}.partial{ext}", std::process::id()))
}

/// Move a finished temporary file onto `target`, removing it if that fails.
pub fn commit_temp(temp: &Path, target: &Path) -> Result<()> {
    std::fs::rename(temp, target).map_err(|e| {
        let _ = std::fs::remove_file(temp);
        ImageError::io(&e).in_file(target)
    })
}

/// Write bytes to `target` atomically, or to stdout for `-`.
pub fn write_bytes(target: &Path, bytes: &[u8]) -> Result<()> {
    if target == Path::new("-") {
        let mut out = std::io::stdout().lock();
        return out
            .write_all(bytes)
            .and_then(|_| out.flush())
            .map_err(|e| ImageError::io(&e).in_file("<stdout>"));
    }
    let temp = temp_path(target);
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&temp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&temp, target)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&temp);
        ImageError::io(&e).in_file(target)
    })
}

/// The LDR writer's options for a PNG or JPEG spec.
fn ldr_options(spec: &WriteSpec) -> Result<ldr::WriteOptions> {
    let comp = spec.compression.as_deref().map(str::to_ascii_lowercase);
    let comp = comp.as_deref();
    let encoding = match (spec.format, comp) {
        (Format::Jpeg, None) => ldr::LdrEncoding::Jpeg,
        (Format::Png, None | Some("8")) => ldr::LdrEncoding::Png8,
        (Format::Png, Some("16")) => ldr::LdrEncoding::Png16,
        (format @ (Format::Png | Format::Jpeg), Some(other)) => {
            return Err(bad_compression(
                format,
                other,
                "8 or 16 for PNG, none for JPEG",
            ))
        }
        (format, _) => {
            return Err(ImageError::new(
                ErrorKind::Unsupported,
                format!(
                    "{} is not an 8-bit display format (use PNG or JPEG)",
                    format.name()
                ),
                Position::None,
            ))
        }
    };
    let mut options = ldr::WriteOptions {
        encoding,
        auto_exposure: spec.auto_exposure,
        ..Default::default()
    };
    if let Some(q) = spec.quality {
        options.quality = q;
    }
    Ok(options)
}

/// Write 8-bit sRGB codes as the PNG or JPEG `spec` names (8-bit PNG only; auto exposure
/// does not apply to codes), atomically as [`write`].
pub fn write_codes(target: &Path, codes: &ldr::Codes8, spec: &WriteSpec) -> Result<()> {
    let bytes = ldr::encode_codes(codes, &ldr_options(spec)?).map_err(|e| e.in_file(target))?;
    write_bytes(target, &bytes)
}

/// Encode and write an image.
pub fn write(target: &Path, img: &Image, spec: &WriteSpec) -> Result<()> {
    let bytes = encode(img, spec).map_err(|e| e.in_file(target))?;
    write_bytes(target, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Channels;

    #[test]
    fn write_is_atomic_and_read_detects_format() {
        let dir = std::env::temp_dir().join(format!("candela-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.hdr");
        let img = Image::from_data(9, 2, Channels::Rgb, vec![0.25; 54]).unwrap();
        let spec = WriteSpec::for_path(&path, None, None).unwrap();
        write(&path, &img, &spec).unwrap();
        assert!(!temp_path(&path).exists());
        let d = read(&path).unwrap();
        assert_eq!(d.format, Format::Radiance);
        let q = radiance::rgbe_to_float(radiance::float_to_rgbe([0.25; 3]));
        assert_eq!(d.image.rgb(3, 1), q);
        // A failing write leaves nothing behind.
        let bad = dir.join("missing-dir").join("b.hdr");
        assert!(write(&bad, &img, &spec).is_err());
        assert!(!bad.exists());
        let e = read(&dir.join("nope.hdr")).unwrap_err();
        assert!(e.to_string().contains("nope.hdr"), "{e}");
        assert!(WriteSpec::for_path(Path::new("x.unknown"), None, None).is_err());
        std::fs::write(dir.join("junk.hdr"), b"garbage").unwrap();
        assert_eq!(
            read(&dir.join("junk.hdr")).unwrap_err().kind,
            ErrorKind::BadMagic
        );
    }
}
