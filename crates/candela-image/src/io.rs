//! Reading and writing image files: format from the magic bytes (reading) or the file
//! extension (writing), `-` for stdin/stdout, and atomic writes (temporary file beside
//! the target, then rename) so a failure never leaves a partial file.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::Image;
use crate::radiance;

/// The file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Radiance RGBE / XYZE picture (`.hdr`, `.pic`, `.rgbe`, `.xyze`).
    Radiance,
}

/// The names [`Format::from_name`] understands.
pub const FORMAT_NAMES: &str = "hdr (Radiance RGBE/XYZE)";

impl Format {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Format::Radiance => "radiance",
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
            return Some(Format::Radiance);
        }
        None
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
}

/// Decode file contents of any known format.
pub fn decode(bytes: &[u8]) -> Result<Decoded> {
    match Format::detect(bytes) {
        Some(Format::Radiance) => {
            let (image, info) = radiance::decode(bytes)?;
            let fmt = match info.format {
                radiance::PixelFormat::Rgbe => "32-bit_rle_rgbe",
                radiance::PixelFormat::Xyze => "32-bit_rle_xyze",
            };
            let res = info
                .orientation
                .resolution_line(image.width(), image.height());
            Ok(Decoded {
                encoding: format!("{fmt}, {:?} scanlines, {res}", info.encoding),
                image,
                format: Format::Radiance,
            })
        }
        None => Err(ImageError::new(
            ErrorKind::BadMagic,
            format!("not an image in a known format ({FORMAT_NAMES})"),
            Position::Byte(0),
        )),
    }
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
#[derive(Debug, Clone)]
pub struct WriteSpec {
    /// Container format.
    pub format: Format,
    /// Format-specific compression / encoding name (e.g. `rle`, `flat` for Radiance).
    pub compression: Option<String>,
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

/// Encode an image to bytes.
pub fn encode(img: &Image, spec: &WriteSpec) -> Result<Vec<u8>> {
    match spec.format {
        Format::Radiance => {
            let encoding = radiance_encoding(spec.compression.as_deref())?;
            radiance::encode(
                img,
                &radiance::WriteOptions {
                    encoding,
                    ..Default::default()
                },
            )
        }
    }
}

/// The temporary name beside `target` used while writing it.
pub fn temp_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    target.with_file_name(format!(".{name}.{}.partial", std::process::id()))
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
