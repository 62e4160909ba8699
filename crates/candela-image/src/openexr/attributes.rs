//! Header attributes and the image's metadata ("Standard Attributes" of the OpenEXR
//! documentation; the "Technical Introduction to OpenEXR" for `chromaticities` and
//! `whiteLuminance`): colorimetry from and to `chromaticities`, the photometric scale and
//! exposure from and to `whiteLuminance` and the custom `candelaExposure`, the pixel
//! aspect, `comments`, `software` and the custom `candelaView`, and the header facts
//! [`super::ExrInfo`] reports (compression name, resolution levels). The mapping is
//! described in the documentation of [`super`].

use exr::meta::attribute::{Chromaticities, Text};
use exr::meta::header::Header;
use exr::prelude::{AttributeValue, ImageAttributes, LayerAttributes, Vec2};

use super::{WriteOptions, EXPOSURE_ATTRIBUTE, VIEW_ATTRIBUTE};
use crate::error::{ImageError, Position, Result};
use crate::image::{Colorimetry, Image, RADIANCE_SCALE};

/// An f32 written in a file, as the f64 of its shortest decimal form (0.64f32 → 0.64).
pub(super) fn f32_to_f64(v: f32) -> f64 {
    format!("{v}").parse().unwrap_or(v as f64)
}

/// The XYZ-as-RGB chromaticities of the OpenEXR documentation.
pub(super) const XYZ_CHROMATICITIES: [[f64; 2]; 4] =
    [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [1.0 / 3.0, 1.0 / 3.0]];

/// Colorimetry of a `chromaticities` attribute (None: invalid primaries).
pub(super) fn colorimetry_of(c: [[f64; 2]; 4]) -> Option<Colorimetry> {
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
pub(super) fn chromaticities_of(c: &Colorimetry) -> [[f64; 2]; 4] {
    match c {
        Colorimetry::Xyz => XYZ_CHROMATICITIES,
        Colorimetry::Rgb { primaries, white } => [primaries[0], primaries[1], primaries[2], *white],
    }
}

/// The text of an attribute (bytes taken as UTF-8, invalid sequences replaced).
pub(super) fn text(t: &Text) -> String {
    String::from_utf8_lossy(t.bytes()).into_owned()
}

/// What a part's attributes say about its image.
pub(super) struct Metadata {
    /// From `chromaticities` (Rec. 709 / D65 when absent).
    pub(super) colorimetry: Colorimetry,
    /// cd/m² per unit Y: `whiteLuminance` × exposure (the Radiance default without it).
    pub(super) photometric_scale: f64,
    /// `candelaExposure` (1 when absent).
    pub(super) exposure: f64,
    /// `candelaView`.
    pub(super) view: Option<String>,
    /// `comments`, one entry a line.
    pub(super) header_lines: Vec<String>,
    /// Pixel height over width (the reciprocal of `pixelAspectRatio`).
    pub(super) pixel_aspect: f64,
    /// The `chromaticities` attribute as stored (red, green, blue, white).
    pub(super) chromaticities: Option<[[f64; 2]; 4]>,
    /// The `whiteLuminance` attribute as stored.
    pub(super) white_luminance: Option<f64>,
}

impl Metadata {
    /// Give `img` this colorimetry, scale, exposure, view, pixel aspect and header.
    pub(super) fn apply(self, img: &mut Image) {
        img.colorimetry = self.colorimetry;
        img.photometric_scale = self.photometric_scale;
        img.exposure = self.exposure;
        img.view = self.view;
        img.pixel_aspect = self.pixel_aspect;
        img.header = self.header_lines;
    }
}

/// The metadata of a part's header; invalid chromaticities are an error.
pub(super) fn read_metadata(header: &Header) -> Result<Metadata> {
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
    Ok(Metadata {
        colorimetry,
        photometric_scale,
        exposure,
        view,
        header_lines,
        pixel_aspect,
        chromaticities: chroma,
        white_luminance,
    })
}

/// The layer attributes written for `img`: `whiteLuminance`, `candelaExposure`,
/// `candelaView`, `comments` and `software`.
pub(super) fn layer_attributes(img: &Image, options: &WriteOptions) -> LayerAttributes {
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
    attributes
}

/// Set the image-wide attributes of `img`: `chromaticities` and `pixelAspectRatio`.
pub(super) fn set_image_attributes(img: &Image, attributes: &mut ImageAttributes) {
    let c = chromaticities_of(&img.colorimetry).map(|v| Vec2(v[0] as f32, v[1] as f32));
    attributes.chromaticities = Some(Chromaticities {
        red: c[0],
        green: c[1],
        blue: c[2],
        white: c[3],
    });
    if img.pixel_aspect.is_finite() && img.pixel_aspect > 0.0 {
        attributes.pixel_aspect = (1.0 / img.pixel_aspect) as f32;
    }
}

/// The OpenEXR name of a compression method.
pub(super) fn compression_name(c: exr::compression::Compression) -> &'static str {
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
pub(super) fn count_levels(header: &Header) -> usize {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::openexr::read::tests::{ramp, raw_exr};
    use crate::openexr::write::tests::test_image;
    use crate::openexr::{decode, encode, WriteOptions};
    use crate::Channels;
    use exr::prelude::{Blocks, FlatSamples};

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
}
