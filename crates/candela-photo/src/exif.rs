//! Exposure data from a file's Exif block (CIPA DC-008, "Exchangeable image file format
//! for digital still cameras", Exif 2.3): ExposureTime (tag 0x829a), FNumber (0x829d) and
//! PhotographicSensitivity (0x8827), read through the `kamadak-exif` crate from JPEG
//! APP1 segments, TIFF files and PNG eXIf chunks.

/// What a file's Exif block says about its exposure.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExifExposure {
    /// ExposureTime in seconds.
    pub time_s: Option<f64>,
    /// FNumber.
    pub f_number: Option<f64>,
    /// PhotographicSensitivity (ISO speed).
    pub iso: Option<f64>,
}

/// Read exposure time, f-number and ISO from a file's Exif block (JPEG APP1, TIFF, PNG
/// eXIf), through the `kamadak-exif` crate. `None` when there is no readable block.
pub fn read_exif(bytes: &[u8]) -> Option<ExifExposure> {
    let mut cursor = std::io::Cursor::new(bytes);
    let exif = exif::Reader::new().read_from_container(&mut cursor).ok()?;
    let rational = |tag: exif::Tag| -> Option<f64> {
        let f = exif.get_field(tag, exif::In::PRIMARY)?;
        match &f.value {
            exif::Value::Rational(v) => v.first().map(|r| r.to_f64()),
            exif::Value::SRational(v) => v.first().map(|r| r.to_f64()),
            _ => f.value.get_uint(0).map(|u| u as f64),
        }
        .filter(|v| v.is_finite() && *v > 0.0)
    };
    let e = ExifExposure {
        time_s: rational(exif::Tag::ExposureTime),
        f_number: rational(exif::Tag::FNumber),
        iso: exif
            .get_field(exif::Tag::PhotographicSensitivity, exif::In::PRIMARY)
            .and_then(|f| f.value.get_uint(0))
            .map(|v| v as f64)
            .filter(|v| *v > 0.0),
    };
    (e != ExifExposure::default()).then_some(e)
}

/// A JPEG APP1 Exif segment (little-endian TIFF) with ExposureTime `num/den`, FNumber
/// `f/10` and PhotographicSensitivity `iso`: for tests here and in the CLI's.
pub fn exif_segment(num: u32, den: u32, f_tenths: u32, iso: u16) -> Vec<u8> {
    let mut t: Vec<u8> = b"II*\0".to_vec();
    let le32 = |v: u32| v.to_le_bytes();
    let le16 = |v: u16| v.to_le_bytes();
    t.extend(le32(8));
    // IFD0: one entry, the Exif IFD pointer.
    t.extend(le16(1));
    t.extend(le16(0x8769));
    t.extend(le16(4));
    t.extend(le32(1));
    t.extend(le32(26));
    t.extend(le32(0));
    // Exif IFD at 26: three entries, rationals at 68 and 76.
    t.extend(le16(3));
    for (tag, kind, value) in [
        (0x829au16, 5u16, 68u32),
        (0x829d, 5, 76),
        (0x8827, 3, iso as u32),
    ] {
        t.extend(le16(tag));
        t.extend(le16(kind));
        t.extend(le32(1));
        t.extend(le32(value));
    }
    t.extend(le32(0));
    for v in [num, den, f_tenths, 10] {
        t.extend(le32(v));
    }
    let mut seg = vec![0xff, 0xe1];
    seg.extend(((t.len() + 8) as u16).to_be_bytes());
    seg.extend(b"Exif\0\0");
    seg.extend(t);
    seg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exif_exposure_is_read_from_a_jpeg() {
        let img = candela_image::Image::new(8, 8, candela_image::Channels::Rgb).unwrap();
        let spec = candela_image::io::WriteSpec {
            format: candela_image::io::Format::Jpeg,
            ..Default::default()
        };
        let jpeg = candela_image::io::encode(&img, &spec).unwrap();
        let mut with = jpeg[..2].to_vec();
        with.extend(exif_segment(1, 250, 80, 200));
        with.extend(&jpeg[2..]);
        let e = read_exif(&with).expect("exif block");
        assert!((e.time_s.unwrap() - 0.004).abs() < 1e-12, "{e:?}");
        assert_eq!((e.f_number, e.iso), (Some(8.0), Some(200.0)));
        assert!(read_exif(&jpeg).is_none());
    }
}
