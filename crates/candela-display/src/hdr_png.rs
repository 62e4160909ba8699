//! HDR PNG: 16-bit RGB with a `cICP` chunk (PNG specification, third edition,
//! §11.3.2.6; code points of ITU-T H.273): BT.2020 primaries (9), PQ (16, SMPTE ST 2084
//! / ITU-R BT.2100) or HLG (18, ITU-R BT.2100), identity matrix (0), full range (1);
//! PQ files also carry `cLLI` (maximum content and frame-average light level).
//!
//! Values: the picture is converted to BT.2020 primaries (Bradford adaptation to D65)
//! and to absolute luminance, cd/m² = value × photometric scale / exposure.
//!
//! * PQ carries absolute cd/m²: signal = ST 2084 inverse EOTF of `L / 10000`. A pixel
//!   whose largest channel exceeds the declared peak (`peak`, 1000 cd/m² by default)
//!   is scaled down to it, all channels by the same factor, so hue and saturation stay
//!   and only brightness clips; nothing is compressed below the peak.
//! * HLG is display-referred here: the scene's cd/m² are taken as the light of a
//!   nominal display of peak `peak` (BT.2100 Table 5, `L_W = peak`, `L_B = 0`,
//!   system gamma `1.2 + 0.42 log10(L_W / 1000)`), through the inverse OOTF and the
//!   OETF (BT.2100's inverse EOTF). Reference white 203 cd/m² lands near signal 0.75 on
//!   a 1000 cd/m² display, as ITU-R BT.2408 places it. Pixels over the peak clip as
//!   for PQ.
//!
//! Negative values (outside BT.2020) are clipped to 0.

use candela_image::{Adaptation, Channels, Colorimetry, Image};
use rayon::prelude::*;

use crate::error::{DisplayError, Result};

/// The HDR transfer function of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HdrTransfer {
    /// SMPTE ST 2084 perceptual quantiser (H.273 transfer 16).
    Pq,
    /// ITU-R BT.2100 hybrid log-gamma (H.273 transfer 18).
    Hlg,
}

impl HdrTransfer {
    /// H.273 transfer characteristics code point.
    pub fn code(self) -> u8 {
        match self {
            HdrTransfer::Pq => 16,
            HdrTransfer::Hlg => 18,
        }
    }
}

/// SMPTE ST 2084 inverse EOTF: signal of `y = L / 10000` (0..1).
pub fn pq_encode(y: f64) -> f64 {
    const M1: f64 = 2610.0 / 16384.0;
    const M2: f64 = 2523.0 / 4096.0 * 128.0;
    const C1: f64 = 3424.0 / 4096.0;
    const C2: f64 = 2413.0 / 4096.0 * 32.0;
    const C3: f64 = 2392.0 / 4096.0 * 32.0;
    let p = y.clamp(0.0, 1.0).powf(M1);
    ((C1 + C2 * p) / (1.0 + C3 * p)).powf(M2)
}

/// ITU-R BT.2100 HLG OETF of normalised scene light `e` (0..1).
pub fn hlg_oetf(e: f64) -> f64 {
    const A: f64 = 0.178_832_77;
    const B: f64 = 1.0 - 4.0 * A;
    let c = 0.5 - A * (4.0 * A).ln();
    let e = e.max(0.0);
    if e <= 1.0 / 12.0 {
        (3.0 * e).sqrt()
    } else {
        A * (12.0 * e - B).ln() + c
    }
}

/// BT.2100 HLG system gamma for a display of peak `l_w` cd/m² (Table 5, note 5f).
pub fn hlg_gamma(l_w: f64) -> f64 {
    1.2 + 0.42 * (l_w / 1000.0).log10()
}

/// BT.2100 HLG inverse EOTF (`L_B = 0`) of display light `rgb` in cd/m² (BT.2020).
pub fn hlg_encode(rgb: [f64; 3], l_w: f64) -> [f64; 3] {
    let gamma = hlg_gamma(l_w);
    let yd = 0.2627 * rgb[0] + 0.6780 * rgb[1] + 0.0593 * rgb[2];
    if yd <= 0.0 {
        return [0.0; 3];
    }
    let ys = (yd / l_w).powf(1.0 / gamma);
    let k = l_w * ys.powf(gamma - 1.0);
    rgb.map(|f| hlg_oetf(f / k))
}

/// Encode `img` as a 16-bit PNG with `cICP` (and `cLLI` for PQ); see the module notes.
pub fn encode(img: &Image, transfer: HdrTransfer, peak: f64) -> Result<Vec<u8>> {
    if !(peak.is_finite() && peak > 0.0 && peak <= 10000.0) {
        return Err(DisplayError::Option(format!(
            "peak {peak} cd/m2 outside 0..10000"
        )));
    }
    let mut work = img.clone();
    if work.channels() == Channels::Y {
        let d: Vec<f32> = work.data().iter().flat_map(|&v| [v, v, v]).collect();
        let mut rgb = Image::from_data(work.width(), work.height(), Channels::Rgb, d)?;
        rgb.colorimetry = work.colorimetry;
        rgb.photometric_scale = work.photometric_scale;
        rgb.exposure = work.exposure;
        work = rgb;
    }
    let rec2020 = Colorimetry::from_space(
        &candela_color::RgbSpace::by_name("rec2020")
            .map_err(|e| DisplayError::Option(e.to_string()))?,
    );
    work.convert_colorimetry_with(rec2020, Adaptation::default())?;
    let k = work.photometric_scale / work.exposure;
    let c = work.channels().count();
    let (w, h) = (work.width() as usize, work.height() as usize);
    let mut samples = vec![0u8; w * h * 6];
    let (max_cll, sum_fall) = samples
        .par_chunks_mut(w * 6)
        .zip(work.data().par_chunks(w * c))
        .map(|(out, row)| {
            let (mut cll, mut fall) = (0f64, 0f64);
            for (o, p) in out.chunks_exact_mut(6).zip(row.chunks_exact(c)) {
                let mut l = [p[0], p[1], p[2]].map(|v| {
                    let v = v as f64 * k;
                    if v.is_finite() {
                        v.max(0.0)
                    } else {
                        0.0
                    }
                });
                let m = l[0].max(l[1]).max(l[2]);
                if m > peak {
                    l = l.map(|v| v * peak / m);
                }
                let m = m.min(peak);
                cll = cll.max(m);
                fall += m;
                let s = match transfer {
                    HdrTransfer::Pq => l.map(|v| pq_encode(v / 10000.0)),
                    HdrTransfer::Hlg => hlg_encode(l, peak),
                };
                for i in 0..3 {
                    let code = (s[i].clamp(0.0, 1.0) * 65535.0).round() as u16;
                    o[2 * i..2 * i + 2].copy_from_slice(&code.to_be_bytes());
                }
            }
            (cll, fall)
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1 + b.1));
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Sixteen);
        enc.set_compression(png::Compression::Fast);
        let e = |e: png::EncodingError| DisplayError::Encode(e.to_string());
        let mut writer = enc.write_header().map_err(e)?;
        writer
            .write_chunk(png::chunk::ChunkType(*b"cICP"), &[9, transfer.code(), 0, 1])
            .map_err(e)?;
        if transfer == HdrTransfer::Pq {
            // cLLI: MaxCLL and MaxFALL in units of 0.0001 cd/m².
            let fall = sum_fall / (w * h) as f64;
            let mut clli = Vec::with_capacity(8);
            clli.extend_from_slice(&((max_cll * 1e4).round() as u32).to_be_bytes());
            clli.extend_from_slice(&((fall * 1e4).round() as u32).to_be_bytes());
            writer
                .write_chunk(png::chunk::ChunkType(*b"cLLI"), &clli)
                .map_err(e)?;
        }
        writer
            .write_text_chunk(&png::text_metadata::TEXtChunk::new(
                "Software",
                format!("candela {}", env!("CARGO_PKG_VERSION")),
            ))
            .map_err(e)?;
        writer.write_image_data(&samples).map_err(e)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pq_and_hlg_reference_points() {
        // ST 2084: 10000 cd/m² is 1.0, 100 cd/m² is about 0.508.
        assert!((pq_encode(1.0) - 1.0).abs() < 1e-12);
        assert!((pq_encode(0.01) - 0.508_078).abs() < 1e-5);
        // HLG OETF: 1/12 → 0.5, 1 → 1.0.
        assert!((hlg_oetf(1.0 / 12.0) - 0.5).abs() < 1e-12);
        assert!((hlg_oetf(1.0) - 1.0).abs() < 1e-6);
        // Peak white on a 1000 cd/m² display is signal 1; reference white near 0.75.
        let s = hlg_encode([1000.0; 3], 1000.0);
        assert!((s[0] - 1.0).abs() < 1e-6);
        let r = hlg_encode([203.0; 3], 1000.0);
        assert!((r[0] - 0.75).abs() < 0.01, "{}", r[0]);
    }

    #[test]
    fn png_carries_cicp_and_clips_at_the_peak() {
        let mut img = Image::new(4, 2, Channels::Rgb).unwrap();
        img.colorimetry = Colorimetry::srgb();
        img.photometric_scale = 1.0;
        img.data_mut()[..3].copy_from_slice(&[5000.0, 2500.0, 1000.0]);
        let bytes = encode(&img, HdrTransfer::Pq, 1000.0).unwrap();
        let at = bytes.windows(4).position(|w| w == b"cICP").unwrap();
        assert_eq!(&bytes[at + 4..at + 8], &[9, 16, 0, 1]);
        let dec = png::Decoder::new(&bytes[..]);
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        r.next_frame(&mut buf).unwrap();
        let first = u16::from_be_bytes([buf[0], buf[1]]) as f64 / 65535.0;
        // The brightest channel is at the peak (in BT.2020 it is a little below 1000).
        assert!(first <= pq_encode(0.1) + 1e-4, "{first}");
        assert!(encode(&img, HdrTransfer::Hlg, -1.0).is_err());
    }
}
