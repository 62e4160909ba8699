//! One bracketed exposure as the camera wrote it: integer codes (not linearised), so the
//! response can be recovered rather than assumed.
//!
//! PNG and JPEG are decoded by the `image` crate straight to their 8- or 16-bit samples
//! (the file's transfer-function tags do not matter: the response is what turns codes
//! into light), with the same size limits and panic guard as [`candela_image::ldr`]; the
//! colorimetry is what [`candela_image::ldr`] reports for such a file (sRGB). 8- and
//! 16-bit integer TIFF is read by [`candela_image::tiff`], whose samples are the codes
//! over their maximum. Grey files are repeated into R, G, B; alpha is dropped.

use std::path::{Path, PathBuf};

use candela_image::image::check_dimensions;
use candela_image::io::Format;
use candela_image::tiff::TiffEncoding;
use candela_image::{Channels, Colorimetry, ErrorKind, Image, ImageError, Position};
use rayon::prelude::*;

use crate::error::{PhotoError, Result};
use crate::exif::ExifExposure;

/// Camera codes at the file's depth (8-bit files keep one byte per sample: half the
/// memory and memory traffic of the merge).
#[derive(Debug, Clone, PartialEq)]
pub enum Codes {
    /// 8-bit samples.
    Eight(Vec<u8>),
    /// 16-bit samples.
    Sixteen(Vec<u16>),
}

impl Codes {
    /// Number of samples.
    pub fn len(&self) -> usize {
        match self {
            Codes::Eight(v) => v.len(),
            Codes::Sixteen(v) => v.len(),
        }
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `i`.
    #[inline]
    pub fn get(&self, i: usize) -> u16 {
        match self {
            Codes::Eight(v) => v[i] as u16,
            Codes::Sixteen(v) => v[i],
        }
    }

    /// All samples as 16-bit values.
    pub fn to_u16(&self) -> Vec<u16> {
        match self {
            Codes::Eight(v) => v.iter().map(|&c| c as u16).collect(),
            Codes::Sixteen(v) => v.clone(),
        }
    }
}

/// A decoded LDR exposure: RGB codes, interleaved, top row first.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The file it came from.
    pub path: PathBuf,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Number of code values (256 for 8-bit files, 65536 for 16-bit).
    pub levels: u32,
    /// R, G, B codes per pixel.
    pub codes: Codes,
    /// Primaries and white of the file (sRGB unless the file said otherwise).
    pub colorimetry: Colorimetry,
    /// Exposure data from the file's Exif block, when it has one.
    pub exif: Option<ExifExposure>,
    /// Relative exposure (seconds × ISO/100 / N², or seconds), set by
    /// [`crate::exposure`].
    pub exposure: f64,
}

impl Frame {
    /// A frame from codes in memory (tests, the simulated camera).
    pub fn from_codes(
        path: impl Into<PathBuf>,
        width: u32,
        height: u32,
        levels: u32,
        codes: Vec<u16>,
        exposure: f64,
    ) -> Result<Frame> {
        let path = path.into();
        if codes.len() != width as usize * height as usize * 3 || width == 0 || height == 0 {
            return Err(PhotoError::input(
                path,
                format!("{} codes for a {width} x {height} RGB frame", codes.len()),
            ));
        }
        if !(2..=65536).contains(&levels) {
            return Err(PhotoError::input(path, format!("{levels} code levels")));
        }
        if let Some(&c) = codes.iter().find(|&&c| c as u32 >= levels) {
            return Err(PhotoError::input(
                path,
                format!("code {c} out of range for {levels} levels"),
            ));
        }
        let codes = if levels <= 256 {
            Codes::Eight(codes.into_iter().map(|c| c as u8).collect())
        } else {
            Codes::Sixteen(codes)
        };
        Ok(Frame {
            path,
            width,
            height,
            levels,
            codes,
            colorimetry: Colorimetry::srgb(),
            exif: None,
            exposure,
        })
    }

    /// Read an exposure from a file (PNG, JPEG, 8/16-bit TIFF).
    pub fn load(path: &Path) -> Result<Frame> {
        let bytes = std::fs::read(path).map_err(|e| ImageError::io(&e).in_file(path))?;
        Frame::decode(path, &bytes)
    }

    /// Decode an exposure from file contents; `path` is for messages and the frame.
    pub fn decode(path: &Path, bytes: &[u8]) -> Result<Frame> {
        let format = Format::detect(bytes);
        let (codes, width, height, levels, colorimetry) = match format {
            Some(Format::Png) | Some(Format::Jpeg) => {
                let (codes, w, h, levels) = decode_ldr(bytes, format == Some(Format::Png))
                    .map_err(|e| e.in_file(path))?;
                (codes, w, h, levels, Colorimetry::srgb())
            }
            Some(Format::Tiff) => {
                let (image, info) =
                    candela_image::tiff::decode(bytes).map_err(|e| e.in_file(path))?;
                let levels = match info.encoding {
                    TiffEncoding::Uint8 => 256,
                    TiffEncoding::Uint16 => 65536,
                    other => {
                        return Err(PhotoError::input(
                            path,
                            format!(
                                "a {other:?} TIFF is already high dynamic range; bracket merging needs 8- or 16-bit exposures"
                            ),
                        ))
                    }
                };
                let codes = codes_of(&image, levels);
                (codes, image.width(), image.height(), levels, image.colorimetry)
            }
            Some(other) => {
                return Err(PhotoError::input(
                    path,
                    format!(
                        "a {} file is already high dynamic range; bracket merging needs 8- or 16-bit PNG, JPEG or TIFF exposures",
                        other.name()
                    ),
                ))
            }
            None => {
                // Let the image crate produce its typed "unknown format" error.
                return Err(candela_image::io::decode(bytes)
                    .err()
                    .unwrap_or_else(|| {
                        ImageError::new(
                            candela_image::ErrorKind::BadMagic,
                            "not an image",
                            candela_image::Position::Byte(0),
                        )
                    })
                    .in_file(path)
                    .into());
            }
        };
        let exif = crate::exif::read_exif(bytes);
        Ok(Frame {
            path: path.to_path_buf(),
            width,
            height,
            levels,
            codes,
            colorimetry,
            exif,
            exposure: 0.0,
        })
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Largest code.
    pub fn max_code(&self) -> u16 {
        (self.levels - 1) as u16
    }

    /// Mean code over all channels, normalised to 0..1 (for ordering by brightness).
    pub fn mean_level(&self) -> f64 {
        fn sum<T: Copy + Into<u64> + Sync>(v: &[T]) -> u64 {
            v.par_chunks(1 << 16)
                .map(|c| c.iter().map(|&v| v.into()).sum::<u64>())
                .sum()
        }
        let sum = match &self.codes {
            Codes::Eight(v) => sum(v),
            Codes::Sixteen(v) => sum(v),
        };
        sum as f64 / self.codes.len().max(1) as f64 / self.max_code() as f64
    }

    /// 8-bit grey per pixel, (54 R + 183 G + 19 B) / 256 as Ward's alignment uses.
    pub fn grey8(&self) -> Vec<u8> {
        fn grey<T: Copy + Into<u32> + Sync>(v: &[T], shift: u32) -> Vec<u8> {
            v.par_chunks_exact(3)
                .map(|p| {
                    let (r, g, b) = (
                        p[0].into() >> shift,
                        p[1].into() >> shift,
                        p[2].into() >> shift,
                    );
                    ((54 * r + 183 * g + 19 * b) >> 8) as u8
                })
                .collect()
        }
        match &self.codes {
            Codes::Eight(v) => grey(v, 0),
            Codes::Sixteen(v) => grey(v, 8),
        }
    }
}

/// Read several exposures in parallel; the first failure (in argument order) is
/// returned.
pub fn load_all(paths: &[PathBuf]) -> Result<Vec<Frame>> {
    paths.par_iter().map(|p| Frame::load(p)).collect()
}

/// Decode a PNG or JPEG to RGB codes: (codes, width, height, levels). Sizes are checked
/// before the decoder allocates, and a decoder panic on hostile data becomes an error.
fn decode_ldr(bytes: &[u8], png: bool) -> std::result::Result<(Codes, u32, u32, u32), ImageError> {
    use image::{DynamicImage, ImageFormat};
    use std::io::Cursor;
    let (format, name) = if png {
        (ImageFormat::Png, "PNG")
    } else {
        (ImageFormat::Jpeg, "JPEG")
    };
    let wrap = |e: image::ImageError, what: &str| {
        let text = e.to_string();
        let kind = if text.to_ascii_lowercase().contains("eof") || text.contains("end of") {
            ErrorKind::Truncated
        } else if matches!(e, image::ImageError::Unsupported(_)) {
            ErrorKind::Unsupported
        } else {
            ErrorKind::Malformed
        };
        ImageError::new(kind, format!("{name} {what}: {text}"), Position::None)
    };
    let run = || -> std::result::Result<(Codes, u32, u32, u32), ImageError> {
        let (w, h) = image::io::Reader::with_format(Cursor::new(bytes), format)
            .into_dimensions()
            .map_err(|e| wrap(e, "header"))?;
        check_dimensions(w as u64, h as u64, Position::None)?;
        // Sizes the data cannot hold are refused before the decoder allocates them.
        candela_image::ldr::check_data_size(bytes, w, h)?;
        let mut reader = image::io::Reader::with_format(Cursor::new(bytes), format);
        let mut limits = image::io::Limits::default();
        limits.max_image_width = Some(w);
        limits.max_image_height = Some(h);
        limits.max_alloc = Some(w as u64 * h as u64 * 8 + (64 << 20));
        reader.limits(limits);
        let decoded = reader.decode().map_err(|e| wrap(e, "data"))?;
        let (codes, levels) = match decoded {
            DynamicImage::ImageLuma8(b) => (
                Codes::Eight(b.as_raw().par_iter().flat_map_iter(|&v| [v; 3]).collect()),
                256,
            ),
            DynamicImage::ImageLumaA8(b) => (
                Codes::Eight(
                    b.as_raw()
                        .par_chunks_exact(2)
                        .flat_map_iter(|p| [p[0]; 3])
                        .collect(),
                ),
                256,
            ),
            DynamicImage::ImageRgb8(b) => (Codes::Eight(b.into_raw()), 256),
            DynamicImage::ImageRgba8(b) => (
                Codes::Eight(
                    b.as_raw()
                        .par_chunks_exact(4)
                        .flat_map_iter(|p| [p[0], p[1], p[2]])
                        .collect(),
                ),
                256,
            ),
            DynamicImage::ImageLuma16(b) => (
                Codes::Sixteen(b.as_raw().par_iter().flat_map_iter(|&v| [v; 3]).collect()),
                65536,
            ),
            DynamicImage::ImageLumaA16(b) => (
                Codes::Sixteen(
                    b.as_raw()
                        .par_chunks_exact(2)
                        .flat_map_iter(|p| [p[0]; 3])
                        .collect(),
                ),
                65536,
            ),
            DynamicImage::ImageRgb16(b) => (Codes::Sixteen(b.into_raw()), 65536),
            DynamicImage::ImageRgba16(b) => (
                Codes::Sixteen(
                    b.as_raw()
                        .par_chunks_exact(4)
                        .flat_map_iter(|p| [p[0], p[1], p[2]])
                        .collect(),
                ),
                65536,
            ),
            other => {
                return Err(ImageError::new(
                    ErrorKind::Unsupported,
                    format!("{name} sample layout {:?}", other.color()),
                    Position::None,
                ))
            }
        };
        Ok((codes, w, h, levels))
    };
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)).unwrap_or_else(|_| {
        Err(ImageError::new(
            ErrorKind::Malformed,
            format!("the {name} decoder failed on malformed data"),
            Position::None,
        ))
    })
}

/// Integer codes of an integer TIFF read as values over the maximum code.
fn codes_of(image: &Image, levels: u32) -> Codes {
    let max = (levels - 1) as f32;
    let c = image.channels().count();
    let grey = image.channels() == Channels::Y;
    let codes: Vec<u16> = image
        .data()
        .par_chunks_exact(c)
        .flat_map_iter(|p| {
            let rgb = if grey { [p[0]; 3] } else { [p[0], p[1], p[2]] };
            rgb.map(|v| (v * max).round().clamp(0.0, max) as u16)
        })
        .collect();
    if levels <= 256 {
        Codes::Eight(codes.into_iter().map(|c| c as u8).collect())
    } else {
        Codes::Sixteen(codes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_color::Transfer;
    use candela_image::io::WriteSpec;

    #[test]
    fn exif_block_is_kept_with_the_frame() {
        let img = Image::new(8, 8, Channels::Rgb).unwrap();
        let spec = WriteSpec {
            format: Format::Jpeg,
            ..Default::default()
        };
        let jpeg = candela_image::io::encode(&img, &spec).unwrap();
        let mut with = jpeg[..2].to_vec();
        with.extend(crate::exif::exif_segment(1, 250, 80, 200));
        with.extend(&jpeg[2..]);
        let f = Frame::decode(Path::new("e.jpg"), &with).unwrap();
        assert_eq!(f.exif, crate::exif::read_exif(&with));
        assert!(f.exif.is_some());
        assert!(Frame::decode(Path::new("plain.jpg"), &jpeg)
            .unwrap()
            .exif
            .is_none());
    }

    #[test]
    fn png_codes_come_back_exactly() {
        let dir = std::env::temp_dir().join(format!("candela-photo-frame-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // Linear values whose sRGB codes are 0..255 in every channel.
        let data: Vec<f32> = (0..256u32)
            .flat_map(|v| {
                let l = Transfer::Srgb.decode(v as f64 / 255.0) as f32;
                [l, l, l]
            })
            .collect();
        let mut img = Image::from_data(16, 16, Channels::Rgb, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        let path = dir.join("ramp.png");
        candela_image::io::write(
            &path,
            &img,
            &WriteSpec::for_path(&path, None, None).unwrap(),
        )
        .unwrap();
        let f = Frame::load(&path).unwrap();
        assert_eq!(f.levels, 256);
        for (i, p) in f.codes.to_u16().chunks_exact(3).enumerate() {
            assert_eq!(p, &[i as u16; 3]);
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn sixteen_bit_png_keeps_sixteen_bit_codes() {
        let dir = std::env::temp_dir().join(format!("candela-photo-f16-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let codes: Vec<u16> = (0..64u32)
            .flat_map(|i| [i as u16 * 1000, 65535 - i as u16 * 900, 7 * i as u16])
            .collect();
        let data: Vec<f32> = codes
            .iter()
            .map(|&c| Transfer::Srgb.decode(c as f64 / 65535.0) as f32)
            .collect();
        let mut img = Image::from_data(8, 8, Channels::Rgb, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        let path = dir.join("deep.png");
        candela_image::io::write(
            &path,
            &img,
            &WriteSpec::for_path(&path, None, Some("16")).unwrap(),
        )
        .unwrap();
        let f = Frame::load(&path).unwrap();
        assert_eq!(f.levels, 65536);
        assert_eq!(f.codes, Codes::Sixteen(codes));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn mutated_files_are_errors_or_frames_never_panics() {
        let img = Image::from_data(
            32,
            24,
            Channels::Rgb,
            (0..32 * 24 * 3).map(|i| (i % 97) as f32 / 97.0).collect(),
        )
        .unwrap();
        for spec in [
            WriteSpec {
                format: candela_image::io::Format::Jpeg,
                ..Default::default()
            },
            WriteSpec {
                format: candela_image::io::Format::Png,
                ..Default::default()
            },
            WriteSpec {
                format: candela_image::io::Format::Tiff,
                compression: Some("uint8".into()),
                ..Default::default()
            },
        ] {
            let good = candela_image::io::encode(&img, &spec).unwrap();
            assert!(Frame::decode(Path::new("good"), &good).is_ok());
            let mut s = 7u64;
            for round in 0..200 {
                let mut bytes = good.clone();
                for _ in 0..1 + round % 8 {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let i = (s >> 33) as usize % bytes.len();
                    bytes[i] = (s >> 17) as u8;
                }
                if let Ok(f) = Frame::decode(Path::new("m"), &bytes) {
                    assert_eq!(f.codes.len(), f.pixels() * 3);
                }
                let cut = (s >> 7) as usize % bytes.len();
                let _ = Frame::decode(Path::new("t"), &bytes[..cut]);
            }
        }
    }

    #[test]
    fn hdr_files_and_garbage_are_refused() {
        let img = Image::new(4, 4, Channels::Rgb).unwrap();
        let bytes = candela_image::io::encode(&img, &WriteSpec::default()).unwrap();
        let e = Frame::decode(Path::new("x.hdr"), &bytes).unwrap_err();
        assert!(e.to_string().contains("high dynamic range"), "{e}");
        let e = Frame::decode(Path::new("x.jpg"), &[0xff, 0xd8, 0xff, 0, 1, 2]).unwrap_err();
        assert!(e.to_string().contains("x.jpg"), "{e}");
        assert!(Frame::decode(Path::new("y"), b"hello").is_err());
    }
}
