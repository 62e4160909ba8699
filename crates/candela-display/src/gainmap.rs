//! Writing gain-map JPEGs (ISO 21496-1; Adobe Gain Map Specification 1.0; the
//! Ultra HDR layout of an MPF index, CIPA DC-007, pointing at a second JPEG): the
//! modern form of seed App. E's JPEG extension layer, where a tone-mapped picture that
//! every viewer shows carries the information to restore the HDR.
//!
//! # What the numbers mean
//!
//! The HDR rendition is display-referred linear sRGB (Rec. 709 primaries, D65; other
//! primaries are converted with Bradford adaptation) with SDR white at 1.0: a pixel of
//! luminance `L` cd/m² in the input becomes `L / sdr_white`, with `sdr_white` 203 cd/m²
//! by default (ITU-R BT.2408-7 §2.2, HDR reference white). The value is recorded as
//! `candela:SdrWhite` in both pictures' XMP, and Candela's reader gives the picture
//! that photometric scale back, so a round trip keeps cd/m².
//!
//! The SDR base is Candela's own rendition: histogram adjustment (seed App. F) for a
//! 100 cd/m² sRGB display by default, or a classic operator ([`SdrOperator`]), encoded
//! with the sRGB curve. The gain map is
//! `G = log2((HDR + offset_hdr) / (SDR + offset_sdr))` per pixel (one channel: of
//! luminance with Rec. 709 weights; three channels: per colour), measured against the
//! base as a JPEG decoder returns it (so that the map also undoes the base's
//! compression error); its range over the picture gives the minimum and
//! maximum content boost (clamped to ±16 stops), HDR capacity is 0 to the maximum boost
//! in stops, and the stored value is `((G − min) / (max − min))^gamma` in 8 bits.
//! With a downscale factor `s` each map pixel holds the mean `G` of an `s × s` block.
//! Metadata: one set for all channels (libultrahdr reads no other), written as the ISO
//! 21496-1 record (APP2) and `hdrgm` XMP (APP1) in the gain-map picture, with the ISO
//! version marker, the container directory XMP and the MPF index in the primary.
//! No gain-map crate with a permissive licence and an encoder was at hand (the Rust
//! ones that write the container are AGPL or read-only), so the container is written
//! here from the specifications.

use candela_color::Transfer;
use candela_image::ldr::gainmap::container::{self, app_segment, mpf_payload, MPF_PAYLOAD_LEN};
use candela_image::ldr::gainmap::{GainMapMetadata, CANDELA_NS, SDR_WHITE_BT2408};
use candela_image::ldr::Srgb8;
use candela_image::{Adaptation, Channels, Colorimetry, Image};
use candela_tonemap::operators as ops;
use candela_tonemap::{histogram_adjust, Display, Options};
use rayon::prelude::*;

use crate::error::{DisplayError, Result};

/// Default offsets of both renditions (libultrahdr's and the Adobe spec's 1/64).
pub const DEFAULT_OFFSET: f64 = 1.0 / 64.0;

/// Largest boost written, in stops.
pub const MAX_BOOST_STOPS: f64 = 16.0;

/// The SDR rendition of the base picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdrOperator {
    /// Histogram adjustment with the linear ceiling (seed App. F; pcond without flags).
    Histogram,
    /// Histogram adjustment with all human-vision effects (pcond `-h`).
    HistogramHuman,
    /// Reinhard et al. 2002, global.
    Reinhard,
    /// Reinhard et al. 2002, local dodging and burning.
    ReinhardLocal,
    /// Drago et al. 2003, adaptive logarithmic.
    Drago,
    /// Durand and Dorsey 2002, bilateral base/detail.
    Durand,
}

impl SdrOperator {
    /// The operator of a name (`histogram`, `human`, `reinhard`, `reinhard-local`,
    /// `drago`, `durand`).
    pub fn by_name(name: &str) -> Result<SdrOperator> {
        Ok(match name.to_ascii_lowercase().as_str() {
            "histogram" => SdrOperator::Histogram,
            "human" | "histogram-human" => SdrOperator::HistogramHuman,
            "reinhard" => SdrOperator::Reinhard,
            "reinhard-local" => SdrOperator::ReinhardLocal,
            "drago" => SdrOperator::Drago,
            "durand" => SdrOperator::Durand,
            other => {
                return Err(DisplayError::Option(format!(
                    "unknown SDR operator {other:?}: histogram, human, reinhard, reinhard-local, drago or durand"
                )))
            }
        })
    }

    /// A short description for the XMP and headers.
    pub fn describe(self) -> &'static str {
        match self {
            SdrOperator::Histogram => "histogram adjustment (seed App. F), 100 cd/m2 sRGB display",
            SdrOperator::HistogramHuman => {
                "histogram adjustment with human vision (seed App. F), 100 cd/m2 sRGB display"
            }
            SdrOperator::Reinhard => "Reinhard 2002 global",
            SdrOperator::ReinhardLocal => "Reinhard 2002 local",
            SdrOperator::Drago => "Drago 2003",
            SdrOperator::Durand => "Durand 2002",
        }
    }
}

/// How to write a gain-map JPEG.
#[derive(Debug, Clone, PartialEq)]
pub struct GainMapOptions {
    /// JPEG quality of the base picture, 1..=100.
    pub quality: u8,
    /// JPEG quality of the gain-map picture, 1..=100.
    pub map_quality: u8,
    /// Gain-map channels: 1 (luminance) or 3 (per colour).
    pub channels: u8,
    /// Downscale factor of the map (1: full resolution).
    pub scale: u32,
    /// Gamma of the stored recovery values.
    pub gamma: f64,
    /// Offset of both renditions.
    pub offset: f64,
    /// Luminance of SDR white in cd/m² (HDR value 1.0).
    pub sdr_white: f64,
    /// The SDR rendition.
    pub operator: SdrOperator,
    /// Largest boost in stops (default [`MAX_BOOST_STOPS`]); brighter pixels clip.
    pub max_boost_stops: f64,
    /// Exif payload to keep (after `"Exif\0\0"`), from the input file.
    pub exif: Option<Vec<u8>>,
    /// The input's XMP packet to keep (its properties go into the primary's XMP).
    pub xmp: Option<String>,
}

impl Default for GainMapOptions {
    fn default() -> Self {
        GainMapOptions {
            quality: 95,
            map_quality: 95,
            channels: 3,
            scale: 1,
            gamma: 1.0,
            offset: DEFAULT_OFFSET,
            sdr_white: SDR_WHITE_BT2408,
            operator: SdrOperator::Histogram,
            max_boost_stops: MAX_BOOST_STOPS,
            exif: None,
            xmp: None,
        }
    }
}

impl GainMapOptions {
    fn check(&self) -> Result<()> {
        let bad = |m: String| Err(DisplayError::Option(m));
        if !(1..=100).contains(&self.quality) || !(1..=100).contains(&self.map_quality) {
            return bad(format!(
                "JPEG quality {} / {} outside 1..100",
                self.quality, self.map_quality
            ));
        }
        if self.channels != 1 && self.channels != 3 {
            return bad(format!(
                "a gain map has 1 or 3 channels, not {}",
                self.channels
            ));
        }
        if self.scale == 0 || self.scale > 128 {
            return bad(format!("gain-map downscale {} outside 1..128", self.scale));
        }
        if !(self.gamma.is_finite() && self.gamma > 0.0) {
            return bad(format!("gain-map gamma {} must be positive", self.gamma));
        }
        if !(self.offset.is_finite() && self.offset >= 0.0 && self.offset < 1.0) {
            return bad(format!("gain-map offset {} outside 0..1", self.offset));
        }
        if !(self.sdr_white.is_finite() && self.sdr_white > 0.0) {
            return bad(format!(
                "SDR white {} cd/m2 must be positive",
                self.sdr_white
            ));
        }
        if !(self.max_boost_stops.is_finite()
            && self.max_boost_stops > 0.0
            && self.max_boost_stops <= MAX_BOOST_STOPS)
        {
            return bad(format!(
                "largest boost {} stops outside 0..{MAX_BOOST_STOPS}",
                self.max_boost_stops
            ));
        }
        Ok(())
    }
}

/// A written gain-map JPEG.
#[derive(Debug, Clone)]
pub struct Encoded {
    /// The file.
    pub bytes: Vec<u8>,
    /// Its metadata.
    pub metadata: GainMapMetadata,
    /// Gain-map size.
    pub map_size: (u32, u32),
}

/// The HDR rendition of the module notes: linear sRGB, SDR white 1.0.
pub fn hdr_relative(img: &Image, sdr_white: f64) -> Result<Vec<f32>> {
    let mut work = img.clone();
    if work.channels() == Channels::Y {
        let data: Vec<f32> = work.data().iter().flat_map(|&v| [v, v, v]).collect();
        let mut rgb = Image::from_data(work.width(), work.height(), Channels::Rgb, data)?;
        rgb.colorimetry = work.colorimetry;
        rgb.photometric_scale = work.photometric_scale;
        rgb.exposure = work.exposure;
        work = rgb;
    }
    work.convert_colorimetry_with(Colorimetry::srgb(), Adaptation::default())?;
    // Y of linear sRGB is its luminance relative to the photometric scale.
    let k = (work.photometric_scale / work.exposure / sdr_white) as f32;
    let c = work.channels().count();
    let n = work.width() as usize * work.height() as usize;
    let mut out = candela_image::image::pixel_buffer(n * 3);
    out.par_chunks_mut(3 * 4096)
        .zip(work.data().par_chunks(c * 4096))
        .for_each(|(o, s)| {
            for (o, s) in o.chunks_exact_mut(3).zip(s.chunks_exact(c)) {
                for i in 0..3 {
                    let v = s[i] * k;
                    o[i] = if v.is_finite() { v.max(0.0) } else { 0.0 };
                }
            }
        });
    Ok(out)
}

/// The SDR base as 8-bit sRGB codes (RGB, interleaved).
pub fn sdr_codes(img: &Image, op: SdrOperator) -> Result<Vec<u8>> {
    let display = Display::default();
    let mapped = match op {
        SdrOperator::Histogram => histogram_adjust(img, &Options::default(), &display)?.0,
        SdrOperator::HistogramHuman => histogram_adjust(img, &Options::human(), &display)?.0,
        SdrOperator::Reinhard => ops::reinhard(img, &ops::ReinhardOptions::default(), &display)?,
        SdrOperator::ReinhardLocal => {
            ops::reinhard_local(img, &ops::ReinhardLocalOptions::default(), &display)?
        }
        SdrOperator::Drago => ops::drago(img, &ops::DragoOptions::default(), &display)?,
        SdrOperator::Durand => ops::durand(img, &ops::DurandOptions::default(), &display)?,
    };
    let table = Srgb8::new();
    let c = mapped.channels().count();
    let mut codes = vec![0u8; img.width() as usize * img.height() as usize * 3];
    let w = img.width() as usize;
    if c == 3 {
        codes
            .par_chunks_mut(w * 3)
            .zip(mapped.data().par_chunks(w * 3))
            .for_each(|(o, s)| table.encode_row(s, o));
    } else {
        codes
            .par_chunks_mut(w * 3)
            .zip(mapped.data().par_chunks(w * c))
            .for_each(|(o, s)| {
                for (o, s) in o.chunks_exact_mut(3).zip(s.chunks_exact(c)) {
                    let rgb = if c == 1 {
                        [s[0]; 3]
                    } else {
                        [s[0], s[1], s[2]]
                    };
                    table.encode_row(&rgb, o);
                }
            });
    }
    Ok(codes)
}

/// Write a gain-map JPEG of `img` (any primaries, any photometric scale) with the SDR
/// rendition of `opts.operator`.
pub fn encode(img: &Image, opts: &GainMapOptions) -> Result<Encoded> {
    opts.check()?;
    let (hdr, sdr) = rayon::join(
        || hdr_relative(img, opts.sdr_white),
        || sdr_codes(img, opts.operator),
    );
    encode_with_sdr(
        &hdr?,
        &sdr?,
        img.width(),
        img.height(),
        opts,
        opts.operator.describe(),
    )
}

/// Write a gain-map JPEG from an HDR rendition (linear sRGB, SDR white 1.0,
/// `w · h · 3` values) and an SDR base already encoded as 8-bit sRGB codes;
/// `base_description` says where the base came from (recorded in the XMP).
pub fn encode_with_sdr(
    hdr: &[f32],
    sdr: &[u8],
    w: u32,
    h: u32,
    opts: &GainMapOptions,
    base_description: &str,
) -> Result<Encoded> {
    opts.check()?;
    let n = w as usize * h as usize;
    if hdr.len() != n * 3 || sdr.len() != n * 3 || w == 0 || h == 0 {
        return Err(DisplayError::Option(format!(
            "{} HDR values and {} SDR codes for a {w} x {h} picture",
            hdr.len(),
            sdr.len()
        )));
    }
    if w > 65535 || h > 65535 {
        return Err(DisplayError::Option(format!(
            "{w} x {h} is larger than JPEG's 65535 x 65535"
        )));
    }
    // The gain is measured against the base as a decoder will see it, so the map also
    // undoes the base's compression error.
    let base = jpeg(sdr, w, h, 3, opts.quality)?;
    let decoded = candela_image::ldr::gainmap::decode_jpeg8(&base, 0, false)?;
    let (log_gain, map_w, map_h) = log_gains(hdr, &decoded.data, w as usize, h as usize, opts);
    let mc = opts.channels as usize;
    // Range of the gain, clamped.
    let (lo, hi) = log_gain
        .par_chunks(1 << 16)
        .map(|c| {
            c.iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                })
        })
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let cap = opts.max_boost_stops;
    let mut min = (lo as f64).clamp(-cap, cap);
    let mut max = (hi as f64).clamp(-cap, cap);
    if max - min < 1.0 / 64.0 {
        let mid = 0.5 * (max + min);
        min = mid - 1.0 / 128.0;
        max = mid + 1.0 / 128.0;
    }
    // Snap to the ISO record's denominator so both forms state the same numbers.
    let snap = |x: f64| (x * (1u32 << 20) as f64).round() / (1u32 << 20) as f64;
    let (min, max) = (snap(min), snap(max));
    let capacity_max = snap(max.max(1.0 / 64.0));
    let mut metadata = GainMapMetadata::uniform(
        min,
        max,
        snap(opts.gamma),
        snap(opts.offset),
        (0.0, capacity_max),
    );
    metadata.use_base_colour_space = true;
    let (fmin, span, inv_gamma) = (min as f32, (max - min) as f32, opts.gamma as f32);
    let codes: Vec<u8> = log_gain
        .par_iter()
        .map(|&g| {
            let r = ((g - fmin) / span).clamp(0.0, 1.0);
            let r = if inv_gamma == 1.0 {
                r
            } else {
                r.powf(inv_gamma)
            };
            (r * 255.0 + 0.5) as u8
        })
        .collect();
    let map = jpeg(&codes, map_w as u32, map_h as u32, mc, opts.map_quality)?;
    let bytes = assemble(&base, &map, &metadata, opts, base_description)?;
    Ok(Encoded {
        bytes,
        metadata,
        map_size: (map_w as u32, map_h as u32),
    })
}

/// log2 gains of the map pixels (`channels` per pixel, block means when downscaled).
fn log_gains(
    hdr: &[f32],
    sdr: &[u8],
    w: usize,
    h: usize,
    opts: &GainMapOptions,
) -> (Vec<f32>, usize, usize) {
    let lin: [f32; 256] = std::array::from_fn(|i| Transfer::Srgb.decode(i as f64 / 255.0) as f32);
    let k = opts.offset as f32;
    let mc = opts.channels as usize;
    let s = opts.scale as usize;
    let (mw, mh) = (w.div_ceil(s), h.div_ceil(s));
    let mut out = vec![0f32; mw * mh * mc];
    const Y: [f32; 3] = [0.2126, 0.7152, 0.0722];
    out.par_chunks_mut(mw * mc)
        .enumerate()
        .for_each(|(my, row)| {
            let y0 = my * s;
            let y1 = (y0 + s).min(h);
            let mut count = vec![0u32; mw];
            for y in y0..y1 {
                let hr = &hdr[y * w * 3..(y + 1) * w * 3];
                let sr = &sdr[y * w * 3..(y + 1) * w * 3];
                for x in 0..w {
                    let (hp, sp) = (&hr[x * 3..x * 3 + 3], &sr[x * 3..x * 3 + 3]);
                    let mx = x / s;
                    count[mx] += 1;
                    if mc == 3 {
                        for c in 0..3 {
                            row[mx * 3 + c] += ((hp[c] + k) / (lin[sp[c] as usize] + k)).log2();
                        }
                    } else {
                        let yh = Y[0] * hp[0] + Y[1] * hp[1] + Y[2] * hp[2];
                        let ys = Y[0] * lin[sp[0] as usize]
                            + Y[1] * lin[sp[1] as usize]
                            + Y[2] * lin[sp[2] as usize];
                        row[mx] += ((yh + k) / (ys + k)).log2();
                    }
                }
            }
            if s > 1 {
                for (mx, n) in count.iter().enumerate() {
                    for c in 0..mc {
                        row[mx * mc + c] /= (*n).max(1) as f32;
                    }
                }
            }
        });
    (out, mw, mh)
}

/// One baseline JPEG (4:4:4 at quality 90 and above, as the encoder chooses).
fn jpeg(samples: &[u8], w: u32, h: u32, channels: usize, quality: u8) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(samples.len() / 4 + 1024);
    let ct = if channels == 1 {
        jpeg_encoder::ColorType::Luma
    } else {
        jpeg_encoder::ColorType::Rgb
    };
    let mut enc = jpeg_encoder::Encoder::new(&mut out, quality);
    if channels == 3 {
        // The gain channels are independent: no chroma subsampling for the map.
        if quality >= 90 {
            enc.set_sampling_factor(jpeg_encoder::SamplingFactor::F_1_1);
        }
    }
    enc.encode(samples, w as u16, h as u16, ct)
        .map_err(|e| DisplayError::Encode(e.to_string()))?;
    Ok(out)
}

/// End of the SOI and (when present) the JFIF APP0 segment: where the metadata goes.
fn insertion_point(jpeg: &[u8]) -> Result<usize> {
    let segs = container::segments(jpeg, 0)?;
    Ok(match segs.first() {
        Some(s) if s.marker == 0xe0 => s.payload.1,
        _ => 2,
    })
}

/// Escape text for an XML attribute.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Candela's own XMP properties: the absolute scale and the base rendition.
fn candela_attributes(opts: &GainMapOptions, base: &str) -> String {
    format!(
        "xmlns:candela=\"{CANDELA_NS}\" candela:SdrWhite=\"{}\" candela:SdrWhiteReference=\"{}\" candela:BaseRendition=\"{}\"",
        opts.sdr_white,
        if opts.sdr_white == SDR_WHITE_BT2408 {
            "ITU-R BT.2408 HDR reference white"
        } else {
            "chosen by the writer"
        },
        xml_escape(base)
    )
}

/// An XMP packet around one `rdf:Description` (merged into `user` when it has an
/// `rdf:RDF` and no gain-map properties of its own).
fn xmp_packet(description: &str, user: Option<&str>) -> String {
    if let Some(u) = user {
        let stale = u.contains(candela_image::ldr::gainmap::metadata::HDRGM_NS)
            || u.contains("http://ns.google.com/photos/1.0/container/");
        if !stale {
            if let Some(i) = u.rfind("</rdf:RDF>") {
                return format!("{}{description}{}", &u[..i], &u[i..]);
            }
        }
    }
    format!(
        "<x:xmpmeta xmlns:x=\"adobe:ns:meta/\" x:xmptk=\"candela {}\"><rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\">{description}</rdf:RDF></x:xmpmeta>",
        env!("CARGO_PKG_VERSION")
    )
}

/// The two pictures with their metadata, the MPF index pointing at the second.
fn assemble(
    base: &[u8],
    map: &[u8],
    m: &GainMapMetadata,
    opts: &GainMapOptions,
    base_description: &str,
) -> Result<Vec<u8>> {
    let ns = candela_image::ldr::gainmap::metadata::HDRGM_NS;
    let iso_prefix = container::ISO_PREFIX;
    // The gain-map picture.
    let map_xmp = xmp_packet(
        &format!(
            "<rdf:Description rdf:about=\"\" xmlns:hdrgm=\"{ns}\" {} {}>{}</rdf:Description>",
            m.xmp_attributes(),
            candela_attributes(opts, base_description),
            m.xmp_elements()
        ),
        None,
    );
    let mut map_meta = app_segment(1, &[container::XMP_PREFIX, map_xmp.as_bytes()].concat())?;
    map_meta.extend(app_segment(2, &[iso_prefix, &m.to_iso()].concat())?);
    let mi = insertion_point(map)?;
    let mut second = Vec::with_capacity(map.len() + map_meta.len());
    second.extend_from_slice(&map[..mi]);
    second.extend_from_slice(&map_meta);
    second.extend_from_slice(&map[mi..]);

    // The primary picture.
    let primary_xmp = xmp_packet(
        &format!(
            "<rdf:Description rdf:about=\"\" xmlns:Container=\"http://ns.google.com/photos/1.0/container/\" xmlns:Item=\"http://ns.google.com/photos/1.0/container/item/\" xmlns:hdrgm=\"{ns}\" hdrgm:Version=\"1.0\" {}><Container:Directory><rdf:Seq><rdf:li rdf:parseType=\"Resource\"><Container:Item Item:Semantic=\"Primary\" Item:Mime=\"image/jpeg\"/></rdf:li><rdf:li rdf:parseType=\"Resource\"><Container:Item Item:Semantic=\"GainMap\" Item:Mime=\"image/jpeg\" Item:Length=\"{}\"/></rdf:li></rdf:Seq></Container:Directory></rdf:Description>",
            candela_attributes(opts, base_description),
            second.len()
        ),
        opts.xmp.as_deref(),
    );
    let mut meta = Vec::new();
    if let Some(exif) = &opts.exif {
        meta.extend(app_segment(1, &[container::EXIF_PREFIX, exif].concat())?);
    }
    meta.extend(app_segment(
        1,
        &[container::XMP_PREFIX, primary_xmp.as_bytes()].concat(),
    )?);
    meta.extend(app_segment(2, &[iso_prefix, &[0, 0, 0, 0][..]].concat())?);
    let bi = insertion_point(base)?;
    // MPF segment: marker (2) + length (2) + payload; the TIFF header follows "MPF\0".
    let mpf_at = bi + meta.len();
    let tiff_at = mpf_at + 4 + 4;
    let primary_len = base.len() + meta.len() + 4 + MPF_PAYLOAD_LEN;
    let too_big =
        |_| DisplayError::Option("a gain-map JPEG over 4 GiB cannot be indexed by MPF".into());
    let primary_len32 = u32::try_from(primary_len).map_err(too_big)?;
    let second_len32 = u32::try_from(second.len()).map_err(too_big)?;
    let offset32 = u32::try_from(primary_len - tiff_at).map_err(too_big)?;
    meta.extend(app_segment(
        2,
        &mpf_payload(primary_len32, second_len32, offset32),
    )?);
    let mut out = Vec::with_capacity(primary_len + second.len());
    out.extend_from_slice(&base[..bi]);
    out.extend_from_slice(&meta);
    out.extend_from_slice(&base[bi..]);
    debug_assert_eq!(out.len(), primary_len);
    out.extend_from_slice(&second);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::ldr::gainmap::{self as reader, Locator, MetadataSource};

    /// A picture with a bright window over a dim room, 10^4:1.
    fn scene(w: u32, h: u32) -> Image {
        let mut img = Image::new(w, h, Channels::Rgb).unwrap();
        img.colorimetry = Colorimetry::srgb();
        for y in 0..h {
            for (x, p) in img.row_mut(y).chunks_exact_mut(3).enumerate() {
                let t = x as f32 / w as f32;
                let base = 0.05 + 2.0 * t * (y as f32 / h as f32);
                let win = if (x as u32) > w / 2 && y < h / 3 {
                    60.0
                } else {
                    0.0
                };
                p.copy_from_slice(&[base + win, 0.8 * base + win, 0.6 * base + 0.9 * win]);
            }
        }
        img
    }

    fn rel_errors(a: &[f32], b: &[f32]) -> Vec<f64> {
        let mut e: Vec<f64> = a
            .chunks(3)
            .zip(b.chunks(3))
            .map(|(p, q)| {
                let ya = 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
                let yb = 0.2126 * q[0] + 0.7152 * q[1] + 0.0722 * q[2];
                ((yb - ya).abs() / ya.max(1e-3)) as f64
            })
            .collect();
        e.sort_by(|a, b| a.partial_cmp(b).unwrap());
        e
    }

    #[test]
    fn round_trip_through_the_reader() {
        let img = scene(96, 64);
        for channels in [1u8, 3] {
            let opts = GainMapOptions {
                channels,
                ..Default::default()
            };
            let enc = encode(&img, &opts).unwrap();
            let (back, info) = reader::decode_hdr(&enc.bytes, None).unwrap();
            assert_eq!(info.locator, Locator::Mpf);
            assert_eq!(info.source, MetadataSource::Iso21496);
            assert!(info.has_xmp && info.has_iso && info.sdr_white_recorded);
            assert_eq!(info.map_size.2, channels);
            assert_eq!(back.photometric_scale, SDR_WHITE_BT2408);
            let want = hdr_relative(&img, SDR_WHITE_BT2408).unwrap();
            let e = rel_errors(&want, back.data());
            let median = e[e.len() / 2];
            assert!(median < 0.03, "{channels} channels: median {median}");
            // SDR base alone: the headroom 0 rendition is the base.
            let (sdr, _) = reader::decode_hdr(&enc.bytes, Some(0.0)).unwrap();
            let (plain, _) = candela_image::ldr::decode(&enc.bytes[..info.offset]).unwrap();
            let worst = sdr
                .data()
                .iter()
                .zip(plain.data())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f32::max);
            assert!(worst < 0.03, "{worst}");
        }
    }

    #[test]
    fn xmp_only_files_and_downscaled_maps_read() {
        let img = scene(64, 48);
        let opts = GainMapOptions {
            scale: 4,
            channels: 1,
            ..Default::default()
        };
        let enc = encode(&img, &opts).unwrap();
        assert_eq!(enc.map_size, (16, 12));
        // Remove the gain map's ISO record: the XMP is used.
        let mut b = enc.bytes.clone();
        let at = b
            .windows(container::ISO_PREFIX.len())
            .rposition(|w| w == container::ISO_PREFIX)
            .unwrap();
        b[at] = b'X';
        let (_, info) = reader::decode_hdr(&b, None).unwrap();
        assert_eq!(info.source, MetadataSource::AdobeXmp);
    }

    #[test]
    fn hostile_files_give_errors_or_the_base() {
        let img = scene(48, 32);
        let enc = encode(&img, &GainMapOptions::default()).unwrap();
        // Truncated second picture: an error from the strict reader, the base from read.
        let cut = &enc.bytes[..enc.bytes.len() - 40];
        assert!(reader::decode_hdr(cut, None).is_err());
        let (sdr, info) = candela_image::ldr::decode(cut).unwrap();
        assert!(info.gain_map.is_none());
        assert!(sdr.header.iter().any(|h| h.starts_with("gain map ignored")));
        // Every truncation and mutation: no panic.
        for n in (0..enc.bytes.len()).step_by(97) {
            let _ = candela_image::ldr::decode(&enc.bytes[..n]);
            let mut m = enc.bytes.clone();
            m[n] ^= 0x5a;
            let _ = candela_image::ldr::decode(&m);
        }
        // Gamma 0 in both forms: refused, base returned.
        let bad = GainMapMetadata {
            gamma: [0.0; 3],
            ..enc.metadata
        };
        let mut b = enc.bytes.clone();
        let iso_new = bad.to_iso();
        let iso_old = enc.metadata.to_iso();
        let at = b
            .windows(iso_old.len())
            .rposition(|w| w == &iso_old[..])
            .unwrap();
        b[at..at + iso_new.len()].copy_from_slice(&iso_new);
        let key = b"hdrgm:Gamma=\"1\"";
        let g = b.windows(key.len()).rposition(|w| w == key).unwrap();
        b[g + 13] = b'0';
        let e = reader::decode_hdr(&b, None).unwrap_err();
        assert!(e.to_string().contains("gamma"), "{e}");
        assert!(candela_image::ldr::decode(&b).unwrap().1.gain_map.is_none());
        // Options out of range.
        for o in [
            GainMapOptions {
                channels: 2,
                ..Default::default()
            },
            GainMapOptions {
                gamma: 0.0,
                ..Default::default()
            },
            GainMapOptions {
                scale: 0,
                ..Default::default()
            },
        ] {
            assert!(matches!(encode(&img, &o), Err(DisplayError::Option(_))));
        }
    }

    #[test]
    fn user_xmp_and_exif_are_kept() {
        let img = scene(32, 16);
        let opts = GainMapOptions {
            exif: Some(b"MM\0*\0\0\0\x08\0\0".to_vec()),
            xmp: Some("<x:xmpmeta xmlns:x=\"adobe:ns:meta/\"><rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\"><rdf:Description xmlns:dc=\"http://purl.org/dc/elements/1.1/\" dc:creator=\"someone\"/></rdf:RDF></x:xmpmeta>".into()),
            ..Default::default()
        };
        let enc = encode(&img, &opts).unwrap();
        let file = reader::parse(&enc.bytes).unwrap().unwrap();
        assert_eq!(
            file.primary_blocks.exif.as_ref().unwrap().1,
            opts.exif.unwrap()
        );
        let x = String::from_utf8_lossy(&file.primary_blocks.xmp[0].1).into_owned();
        assert!(x.contains("dc:creator=\"someone\"") && x.contains("Item:Semantic=\"GainMap\""));
    }
}
