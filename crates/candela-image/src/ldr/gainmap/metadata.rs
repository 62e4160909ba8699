//! Gain-map metadata in its two stored forms: the ISO 21496-1 binary record (§5.2,
//! Annex C) and the Adobe `hdrgm` XMP properties (Adobe "Gain Map Specification"
//! 1.0, §"XMP metadata"), both read into one [`GainMapMetadata`].
//!
//! ISO 21496-1 record (big-endian): `u16 minimum_version` (0), `u16 writer_version`,
//! `u8 flags` (bit 7: three channels of parameters; bit 6: use the base colour space;
//! bit 2: backward direction, the base is the HDR rendition; bit 3: one common
//! denominator), then either `u32 denominator, u32 base_headroom_n,
//! u32 alternate_headroom_n` and per channel `s32 min_n, s32 max_n, u32 gamma_n,
//! s32 base_offset_n, s32 alternate_offset_n`, or every value as its own
//! numerator/denominator pair in the same order. Gain-map minimum and maximum and both
//! headrooms are log2 values; gamma and offsets are linear.
//!
//! XMP (namespace `http://ns.adobe.com/hdr-gain-map/1.0/`): `Version`, `GainMapMin`,
//! `GainMapMax`, `HDRCapacityMin`, `HDRCapacityMax` (log2), `Gamma`, `OffsetSDR`,
//! `OffsetHDR`, `BaseRenditionIsHDR`; per-channel values as an `rdf:Seq` of three.
//! Defaults (Adobe spec): min 0, gamma 1, offsets 1/64, capacity min 0; `GainMapMax` and
//! `HDRCapacityMax` are required.

use crate::error::{ErrorKind, ImageError, Position, Result};

/// The `hdrgm` XMP namespace (Adobe Gain Map Specification 1.0).
pub const HDRGM_NS: &str = "http://ns.adobe.com/hdr-gain-map/1.0/";

/// Largest magnitude accepted for a log2 boost or headroom (2^±32 is far beyond any
/// display; larger values are treated as corrupt).
const MAX_LOG2: f64 = 32.0;

/// How SDR and HDR renditions relate through a gain map (ISO 21496-1 §5.2; Adobe gain
/// map spec): with recovery value `r` in 0..1 from the map,
/// `log_boost = min·(1 − r^(1/γ)) + max·r^(1/γ)` and
/// `HDR = (SDR + offset_sdr) · 2^(log_boost · weight) − offset_hdr`, where
/// `weight = clamp((H − capacity_min) / (capacity_max − capacity_min), 0, 1)` for a
/// display headroom of `H` stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainMapMetadata {
    /// log2 of the minimum content boost, per channel (ISO gain_map_min,
    /// hdrgm:GainMapMin).
    pub gain_map_min: [f64; 3],
    /// log2 of the maximum content boost, per channel (ISO gain_map_max,
    /// hdrgm:GainMapMax).
    pub gain_map_max: [f64; 3],
    /// Gamma of the stored recovery values, per channel (ISO gain_map_gamma,
    /// hdrgm:Gamma); positive.
    pub gamma: [f64; 3],
    /// Offset added to the base (SDR) values, per channel (ISO base_offset,
    /// hdrgm:OffsetSDR).
    pub offset_sdr: [f64; 3],
    /// Offset added to the alternate (HDR) values, per channel (ISO alternate_offset,
    /// hdrgm:OffsetHDR).
    pub offset_hdr: [f64; 3],
    /// log2 of the headroom at which the map starts to apply (ISO
    /// base_hdr_headroom, hdrgm:HDRCapacityMin).
    pub hdr_capacity_min: f64,
    /// log2 of the headroom at which the map applies fully (ISO
    /// alternate_hdr_headroom, hdrgm:HDRCapacityMax).
    pub hdr_capacity_max: f64,
    /// Whether the three channels carry different parameters (ISO flags bit 7).
    pub multichannel: bool,
    /// Whether the map applies in the base picture's colour space (ISO flags bit 6).
    pub use_base_colour_space: bool,
    /// Whether the base picture is the HDR rendition (ISO backward direction,
    /// hdrgm:BaseRenditionIsHDR).
    pub base_is_hdr: bool,
}

impl GainMapMetadata {
    /// One set of parameters for all channels (the usual Ultra HDR file).
    pub fn uniform(min: f64, max: f64, gamma: f64, offset: f64, capacity: (f64, f64)) -> Self {
        GainMapMetadata {
            gain_map_min: [min; 3],
            gain_map_max: [max; 3],
            gamma: [gamma; 3],
            offset_sdr: [offset; 3],
            offset_hdr: [offset; 3],
            hdr_capacity_min: capacity.0,
            hdr_capacity_max: capacity.1,
            multichannel: false,
            use_base_colour_space: true,
            base_is_hdr: false,
        }
    }

    /// Refuse parameters that no rendition can come from: non-finite values, a gamma
    /// of zero or less, a maximum boost below the minimum, a capacity range that runs
    /// backwards or starts below 0 stops, offsets that are negative, magnitudes beyond
    /// 2^32, and an HDR base (which an 8-bit JPEG cannot be).
    pub fn validate(&self) -> std::result::Result<(), String> {
        for c in 0..3 {
            let vals = [
                self.gain_map_min[c],
                self.gain_map_max[c],
                self.gamma[c],
                self.offset_sdr[c],
                self.offset_hdr[c],
            ];
            if vals.iter().any(|v| !v.is_finite()) {
                return Err(format!("channel {c}: a parameter is not a finite number"));
            }
            if self.gamma[c] <= 0.0 {
                return Err(format!(
                    "channel {c}: gamma {} is not positive",
                    self.gamma[c]
                ));
            }
            if self.gain_map_max[c] < self.gain_map_min[c] {
                return Err(format!(
                    "channel {c}: maximum boost 2^{} is below the minimum 2^{}",
                    self.gain_map_max[c], self.gain_map_min[c]
                ));
            }
            if self.gain_map_min[c].abs() > MAX_LOG2 || self.gain_map_max[c].abs() > MAX_LOG2 {
                return Err(format!("channel {c}: boost beyond 2^±{MAX_LOG2}"));
            }
            if self.offset_sdr[c] < 0.0 || self.offset_hdr[c] < 0.0 {
                return Err(format!("channel {c}: negative offset"));
            }
        }
        let (a, b) = (self.hdr_capacity_min, self.hdr_capacity_max);
        if !a.is_finite() || !b.is_finite() || a < 0.0 || b < a || b > MAX_LOG2 {
            return Err(format!(
                "HDR capacity {a} to {b} stops is not a range from 0 stops or more upwards"
            ));
        }
        if self.base_is_hdr {
            return Err("the base picture is declared HDR (backward direction), which an 8-bit JPEG base cannot hold".into());
        }
        Ok(())
    }

    /// The weight of the map for a display headroom of `stops` (ISO 21496-1 §5.3;
    /// Adobe spec "Applying the gain map").
    pub fn weight(&self, stops: f64) -> f64 {
        let (a, b) = (self.hdr_capacity_min, self.hdr_capacity_max);
        if b > a {
            ((stops - a) / (b - a)).clamp(0.0, 1.0)
        } else if stops >= b {
            1.0
        } else {
            0.0
        }
    }

    /// The ISO 21496-1 binary record (common-denominator form when every value fits
    /// denominator 2^20 exactly enough; the separate form otherwise is not needed).
    pub fn to_iso(&self) -> Vec<u8> {
        const D: f64 = (1u32 << 20) as f64;
        let mut v = vec![0, 0, 0, 0];
        let channels = if self.multichannel { 3 } else { 1 };
        let mut flags = 8u8;
        if self.multichannel {
            flags |= 0x80;
        }
        if self.use_base_colour_space {
            flags |= 0x40;
        }
        if self.base_is_hdr {
            flags |= 4;
        }
        v.push(flags);
        let s = |x: f64| (x * D).round().clamp(i32::MIN as f64, i32::MAX as f64) as i32;
        let u = |x: f64| (x * D).round().clamp(0.0, u32::MAX as f64) as u32;
        v.extend_from_slice(&(D as u32).to_be_bytes());
        v.extend_from_slice(&u(self.hdr_capacity_min).to_be_bytes());
        v.extend_from_slice(&u(self.hdr_capacity_max).to_be_bytes());
        for c in 0..channels {
            v.extend_from_slice(&s(self.gain_map_min[c]).to_be_bytes());
            v.extend_from_slice(&s(self.gain_map_max[c]).to_be_bytes());
            v.extend_from_slice(&u(self.gamma[c]).to_be_bytes());
            v.extend_from_slice(&s(self.offset_sdr[c]).to_be_bytes());
            v.extend_from_slice(&s(self.offset_hdr[c]).to_be_bytes());
        }
        v
    }

    /// Read an ISO 21496-1 record (`at`: its byte offset in the file, for errors).
    /// A 4-byte record holds only the versions (the primary picture's marker) and is
    /// refused here with [`ErrorKind::Unsupported`].
    pub fn from_iso(b: &[u8], at: usize) -> Result<GainMapMetadata> {
        let err = |kind: ErrorKind, msg: String, off: usize| {
            ImageError::new(
                kind,
                format!("ISO 21496-1 gain-map metadata: {msg}"),
                Position::Byte((at + off) as u64),
            )
        };
        let head = b
            .get(0..4)
            .ok_or_else(|| err(ErrorKind::Truncated, "ends inside the versions".into(), 0))?;
        let min_version = u16::from_be_bytes([head[0], head[1]]);
        if min_version != 0 {
            return Err(err(
                ErrorKind::Unsupported,
                format!("minimum version {min_version} (only 0 is defined)"),
                0,
            ));
        }
        let Some(&flags) = b.get(4) else {
            return Err(err(
                ErrorKind::Unsupported,
                "versions only, no parameters (the marker of a primary picture)".into(),
                4,
            ));
        };
        let pos = std::cell::Cell::new(5usize);
        let u32_next = |what: &str| -> Result<u32> {
            let p = pos.get();
            let bytes = b
                .get(p..p + 4)
                .ok_or_else(|| err(ErrorKind::Truncated, format!("ends inside {what}"), p))?;
            pos.set(p + 4);
            Ok(u32::from_be_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]))
        };
        let multichannel = flags & 0x80 != 0;
        let channels = if multichannel { 3 } else { 1 };
        let common = flags & 8 != 0;
        let mut m = GainMapMetadata::uniform(0.0, 0.0, 1.0, 0.0, (0.0, 0.0));
        m.multichannel = multichannel;
        m.use_base_colour_space = flags & 0x40 != 0;
        m.base_is_hdr = flags & 4 != 0;
        let frac = |n: f64, d: u32, what: &str, off: usize| -> Result<f64> {
            if d == 0 {
                return Err(err(
                    ErrorKind::Malformed,
                    format!("denominator 0 for {what}"),
                    off,
                ));
            }
            Ok(n / d as f64)
        };
        if common {
            let d = u32_next("the common denominator")?;
            let off = pos.get();
            m.hdr_capacity_min = frac(u32_next("base headroom")? as f64, d, "headroom", off)?;
            m.hdr_capacity_max = frac(u32_next("alternate headroom")? as f64, d, "headroom", off)?;
            for c in 0..channels {
                let off = pos.get();
                m.gain_map_min[c] = frac(
                    u32_next("gain map min")? as i32 as f64,
                    d,
                    "gain map min",
                    off,
                )?;
                m.gain_map_max[c] = frac(
                    u32_next("gain map max")? as i32 as f64,
                    d,
                    "gain map max",
                    off,
                )?;
                m.gamma[c] = frac(u32_next("gamma")? as f64, d, "gamma", off)?;
                m.offset_sdr[c] = frac(
                    u32_next("base offset")? as i32 as f64,
                    d,
                    "base offset",
                    off,
                )?;
                m.offset_hdr[c] = frac(
                    u32_next("alternate offset")? as i32 as f64,
                    d,
                    "alternate offset",
                    off,
                )?;
            }
        } else {
            let pair = |signed: bool, what: &str| -> Result<f64> {
                let off = pos.get();
                let n = u32_next(what)?;
                let d = u32_next(what)?;
                frac(
                    if signed { n as i32 as f64 } else { n as f64 },
                    d,
                    what,
                    off,
                )
            };
            m.hdr_capacity_min = pair(false, "base headroom")?;
            m.hdr_capacity_max = pair(false, "alternate headroom")?;
            for c in 0..channels {
                m.gain_map_min[c] = pair(true, "gain map min")?;
                m.gain_map_max[c] = pair(true, "gain map max")?;
                m.gamma[c] = pair(false, "gamma")?;
                m.offset_sdr[c] = pair(true, "base offset")?;
                m.offset_hdr[c] = pair(true, "alternate offset")?;
            }
        }
        for c in channels..3 {
            m.gain_map_min[c] = m.gain_map_min[0];
            m.gain_map_max[c] = m.gain_map_max[0];
            m.gamma[c] = m.gamma[0];
            m.offset_sdr[c] = m.offset_sdr[0];
            m.offset_hdr[c] = m.offset_hdr[0];
        }
        Ok(m)
    }

    /// The `hdrgm` properties as XMP attributes (`hdrgm:Name="value"` …), each
    /// per-channel property a single value when the channels agree.
    pub fn xmp_attributes(&self) -> String {
        let one = |v: &[f64; 3]| {
            if self.multichannel {
                None
            } else {
                Some(fmt(v[0]))
            }
        };
        let mut s = String::from("hdrgm:Version=\"1.0\"");
        for (name, v) in [
            ("GainMapMin", &self.gain_map_min),
            ("GainMapMax", &self.gain_map_max),
            ("Gamma", &self.gamma),
            ("OffsetSDR", &self.offset_sdr),
            ("OffsetHDR", &self.offset_hdr),
        ] {
            if let Some(x) = one(v) {
                s.push_str(&format!(" hdrgm:{name}=\"{x}\""));
            }
        }
        s.push_str(&format!(
            " hdrgm:HDRCapacityMin=\"{}\" hdrgm:HDRCapacityMax=\"{}\" hdrgm:BaseRenditionIsHDR=\"{}\"",
            fmt(self.hdr_capacity_min),
            fmt(self.hdr_capacity_max),
            if self.base_is_hdr { "True" } else { "False" }
        ));
        s
    }

    /// Per-channel `hdrgm` properties as `rdf:Seq` elements (empty unless
    /// [`GainMapMetadata::multichannel`]), to go inside the `rdf:Description`.
    pub fn xmp_elements(&self) -> String {
        if !self.multichannel {
            return String::new();
        }
        let mut s = String::new();
        for (name, v) in [
            ("GainMapMin", &self.gain_map_min),
            ("GainMapMax", &self.gain_map_max),
            ("Gamma", &self.gamma),
            ("OffsetSDR", &self.offset_sdr),
            ("OffsetHDR", &self.offset_hdr),
        ] {
            s.push_str(&format!("<hdrgm:{name}><rdf:Seq>"));
            for x in v {
                s.push_str(&format!("<rdf:li>{}</rdf:li>", fmt(*x)));
            }
            s.push_str(&format!("</rdf:Seq></hdrgm:{name}>"));
        }
        s
    }

    /// Read the `hdrgm` properties of an XMP packet (attribute, element and
    /// `rdf:Seq` forms); `Ok(None)` when the packet has no `hdrgm:GainMapMax`.
    pub fn from_xmp(xmp: &str, at: usize) -> Result<Option<GainMapMetadata>> {
        if !xmp.contains(HDRGM_NS) {
            return Ok(None);
        }
        let Some(max) = xmp_values(xmp, "hdrgm:GainMapMax") else {
            return Ok(None);
        };
        let bad = |what: &str| {
            ImageError::new(
                ErrorKind::Malformed,
                format!("XMP hdrgm:{what} is not one or three numbers"),
                Position::Byte(at as u64),
            )
        };
        let get = |name: &str, default: Option<f64>| -> Result<[f64; 3]> {
            let full = format!("hdrgm:{name}");
            match xmp_values(xmp, &full) {
                Some(v) => {
                    let nums: Option<Vec<f64>> =
                        v.iter().map(|s| s.trim().parse::<f64>().ok()).collect();
                    match nums.as_deref() {
                        Some([a]) => Ok([*a; 3]),
                        Some([a, b, c]) => Ok([*a, *b, *c]),
                        _ => Err(bad(name)),
                    }
                }
                None => default.map(|d| [d; 3]).ok_or_else(|| {
                    ImageError::new(
                        ErrorKind::Malformed,
                        format!("XMP without the required hdrgm:{name}"),
                        Position::Byte(at as u64),
                    )
                }),
            }
        };
        let _ = max;
        let gain_map_min = get("GainMapMin", Some(0.0))?;
        let gain_map_max = get("GainMapMax", None)?;
        let gamma = get("Gamma", Some(1.0))?;
        let offset_sdr = get("OffsetSDR", Some(1.0 / 64.0))?;
        let offset_hdr = get("OffsetHDR", Some(1.0 / 64.0))?;
        let cap_min = get("HDRCapacityMin", Some(0.0))?[0];
        let cap_max = get("HDRCapacityMax", None)?[0];
        let base_is_hdr = xmp_values(xmp, "hdrgm:BaseRenditionIsHDR")
            .and_then(|v| v.first().map(|s| s.trim().eq_ignore_ascii_case("true")))
            .unwrap_or(false);
        let multichannel = [gain_map_min, gain_map_max, gamma, offset_sdr, offset_hdr]
            .iter()
            .any(|v| v[0] != v[1] || v[0] != v[2]);
        Ok(Some(GainMapMetadata {
            gain_map_min,
            gain_map_max,
            gamma,
            offset_sdr,
            offset_hdr,
            hdr_capacity_min: cap_min,
            hdr_capacity_max: cap_max,
            multichannel,
            use_base_colour_space: true,
            base_is_hdr,
        }))
    }
}

/// A number for XMP: shortest decimal that reads back the same f64.
fn fmt(x: f64) -> String {
    let s = format!("{x}");
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// The value(s) of property `name` in an XMP packet: `name="v"` (or `'v'`),
/// `<name>v</name>`, or `<name><rdf:Seq><rdf:li>v</rdf:li>…</rdf:Seq></name>`.
pub fn xmp_values(xmp: &str, name: &str) -> Option<Vec<String>> {
    // Attribute form.
    let mut from = 0;
    while let Some(i) = xmp[from..].find(name) {
        let at = from + i;
        from = at + name.len();
        let before_ok = at == 0 || {
            let c = xmp.as_bytes()[at - 1];
            c.is_ascii_whitespace()
        };
        let rest = xmp[from..].trim_start();
        if before_ok {
            if let Some(r) = rest.strip_prefix('=') {
                let r = r.trim_start();
                let q = r.chars().next()?;
                if q == '"' || q == '\'' {
                    let end = r[1..].find(q)?;
                    return Some(vec![r[1..1 + end].to_string()]);
                }
            }
        }
        // Element form.
        if at > 0 && xmp.as_bytes()[at - 1] == b'<' && rest.starts_with('>') {
            let close = format!("</{name}>");
            let body_start = from + (xmp[from..].len() - rest.len()) + 1;
            let end = xmp[body_start..].find(&close)? + body_start;
            let body = &xmp[body_start..end];
            if body.contains("<rdf:li") {
                let mut vals = Vec::new();
                let mut b = body;
                while let Some(s) = b.find("<rdf:li") {
                    let open_end = b[s..].find('>')? + s + 1;
                    let close_li = b[open_end..].find("</rdf:li>")? + open_end;
                    vals.push(b[open_end..close_li].to_string());
                    b = &b[close_li + 9..];
                }
                return Some(vals);
            }
            return Some(vec![body.to_string()]);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> GainMapMetadata {
        let mut m = GainMapMetadata::uniform(-1.5, 3.25, 1.0, 1.0 / 64.0, (0.0, 3.25));
        m.gain_map_max = [3.25, 3.0, 2.5];
        m.multichannel = true;
        m
    }

    #[test]
    fn iso_round_trip_both_forms() {
        for m in [
            sample(),
            GainMapMetadata::uniform(0.0, 2.0, 0.5, 0.0, (0.0, 2.0)),
        ] {
            let b = m.to_iso();
            let back = GainMapMetadata::from_iso(&b, 0).unwrap();
            for c in 0..3 {
                assert!((back.gain_map_max[c] - m.gain_map_max[c]).abs() < 1e-6);
                assert!((back.gain_map_min[c] - m.gain_map_min[c]).abs() < 1e-6);
                assert!((back.gamma[c] - m.gamma[c]).abs() < 1e-6);
            }
            assert_eq!(back.multichannel, m.multichannel);
            for cut in 0..b.len() {
                assert!(GainMapMetadata::from_iso(&b[..cut], 0).is_err());
            }
        }
        // The separate-denominator form, written by hand: one channel.
        let mut b = vec![0, 0, 0, 0, 0x40];
        for (n, d) in [
            (0u32, 1u32),
            (2, 1),
            (0, 1),
            (3, 2),
            (1, 1),
            (1, 64),
            (1, 64),
        ] {
            b.extend_from_slice(&n.to_be_bytes());
            b.extend_from_slice(&d.to_be_bytes());
        }
        let m = GainMapMetadata::from_iso(&b, 0).unwrap();
        assert_eq!(m.gain_map_max, [1.5; 3]);
        assert_eq!(m.hdr_capacity_max, 2.0);
        assert_eq!(m.offset_hdr, [1.0 / 64.0; 3]);
        // A zero denominator is an error naming the place.
        let mut z = b.clone();
        z[5 + 8 + 4..5 + 8 + 8].copy_from_slice(&0u32.to_be_bytes());
        assert_eq!(
            GainMapMetadata::from_iso(&z, 100).unwrap_err().kind,
            ErrorKind::Malformed
        );
        assert_eq!(
            GainMapMetadata::from_iso(&[0, 0, 0, 0], 0)
                .unwrap_err()
                .kind,
            ErrorKind::Unsupported
        );
    }

    #[test]
    fn xmp_forms_and_validation() {
        let m = sample();
        let xmp = format!(
            "<rdf:Description xmlns:hdrgm=\"{HDRGM_NS}\" {}>{}</rdf:Description>",
            m.xmp_attributes(),
            m.xmp_elements()
        );
        let back = GainMapMetadata::from_xmp(&xmp, 0).unwrap().unwrap();
        assert_eq!(back.gain_map_max, m.gain_map_max);
        assert_eq!(back.gain_map_min, m.gain_map_min);
        assert!(back.multichannel);
        let el = format!(
            "<x xmlns:hdrgm=\"{HDRGM_NS}\"><hdrgm:GainMapMax>2.5</hdrgm:GainMapMax><hdrgm:HDRCapacityMax>2.5</hdrgm:HDRCapacityMax></x>"
        );
        let e = GainMapMetadata::from_xmp(&el, 0).unwrap().unwrap();
        assert_eq!(e.gain_map_max, [2.5; 3]);
        assert_eq!(e.offset_sdr, [1.0 / 64.0; 3]);
        assert!(GainMapMetadata::from_xmp("<x/>", 0).unwrap().is_none());
        let bad = format!("<x xmlns:hdrgm=\"{HDRGM_NS}\" hdrgm:GainMapMax=\"two\"/>");
        assert!(GainMapMetadata::from_xmp(&bad, 0).is_err());
        // Absurd values are refused by validate.
        let mut g = GainMapMetadata::uniform(0.0, 2.0, 0.0, 0.0, (0.0, 2.0));
        assert!(g.validate().unwrap_err().contains("gamma"));
        g.gamma = [1.0; 3];
        g.gain_map_max = [-3.0; 3];
        assert!(g.validate().is_err());
        g.gain_map_max = [2.0; 3];
        assert!(g.validate().is_ok());
        g.hdr_capacity_min = -1.0;
        assert!(g.validate().is_err());
        assert_eq!(
            GainMapMetadata::uniform(0.0, 2.0, 1.0, 0.0, (0.0, 2.0)).weight(1.0),
            0.5
        );
    }
}
