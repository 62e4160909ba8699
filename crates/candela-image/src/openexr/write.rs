//! The OpenEXR writer: a single-part scanline file ("OpenEXR File Layout") made with the
//! `exr` crate, half or float channels `R G B [A]` or `Y`, uncompressed, RLE, ZIPS, ZIP
//! or PIZ, with the attributes of [`super::attributes`].

use std::io::Cursor;

use exr::prelude::{
    f16, AnyChannel, AnyChannels, Blocks, Encoding, FlatSamples, Image as ExrImage, LineOrder,
    SmallVec, WritableImage,
};

use super::attributes::{layer_attributes, set_image_attributes};
use super::{PixelType, WriteOptions, HALF_MAX};
use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::image::{Channels, Image};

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

    let attributes = layer_attributes(img, options);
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
    set_image_attributes(img, &mut image.attributes);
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
pub(super) mod tests {
    use super::*;
    use crate::openexr::{
        decode, encode, Compression, PixelType, SampleType, WriteOptions, HALF_MAX,
    };
    use crate::Channels;

    /// A test image with a wide range, negatives and a distinct value per sample.
    pub(in crate::openexr) fn test_image(w: u32, h: u32, channels: Channels) -> Image {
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
}
