//! Transfer functions between linear light and encoded signal values.

use crate::error::{ColorError, Result};

/// ST 2084 (PQ) constants.
const PQ_M1: f64 = 2610.0 / 16384.0;
const PQ_M2: f64 = 2523.0 / 4096.0 * 128.0;
const PQ_C1: f64 = 3424.0 / 4096.0;
const PQ_C2: f64 = 2413.0 / 4096.0 * 32.0;
const PQ_C3: f64 = 2392.0 / 4096.0 * 32.0;
/// Peak luminance of the PQ signal range, cd/m².
pub const PQ_PEAK_CD_M2: f64 = 10000.0;

/// ITU-R BT.2100 HLG constants.
const HLG_A: f64 = 0.178_832_77;
const HLG_B: f64 = 1.0 - 4.0 * HLG_A;
fn hlg_c() -> f64 {
    0.5 - HLG_A * (4.0 * HLG_A).ln()
}

/// A transfer function (opto-electronic encoding and its inverse).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transfer {
    /// No encoding.
    Linear,
    /// IEC 61966-2-1 sRGB piecewise curve (linear below 0.0031308).
    Srgb,
    /// A pure power law `V = L^(1/gamma)`, sign preserving for negative values.
    Gamma(f64),
    /// SMPTE ST 2084 perceptual quantiser; linear 1.0 is 10000 cd/m².
    Pq,
    /// ITU-R BT.2100 hybrid log-gamma OETF; linear scene light in 0..1.
    Hlg,
}

impl Transfer {
    /// Linear value -> encoded signal.
    pub fn encode(self, l: f64) -> f64 {
        match self {
            Transfer::Linear => l,
            Transfer::Srgb => {
                if l <= 0.003_130_8 {
                    12.92 * l
                } else {
                    1.055 * l.powf(1.0 / 2.4) - 0.055
                }
            }
            Transfer::Gamma(g) => l.signum() * l.abs().powf(1.0 / g),
            Transfer::Pq => {
                let y = l.max(0.0).powf(PQ_M1);
                ((PQ_C1 + PQ_C2 * y) / (1.0 + PQ_C3 * y)).powf(PQ_M2)
            }
            Transfer::Hlg => {
                let e = l.max(0.0);
                if e <= 1.0 / 12.0 {
                    (3.0 * e).sqrt()
                } else {
                    HLG_A * (12.0 * e - HLG_B).ln() + hlg_c()
                }
            }
        }
    }

    /// Encoded signal -> linear value.
    pub fn decode(self, v: f64) -> f64 {
        match self {
            Transfer::Linear => v,
            Transfer::Srgb => {
                if v <= 0.04045 {
                    v / 12.92
                } else {
                    ((v + 0.055) / 1.055).powf(2.4)
                }
            }
            Transfer::Gamma(g) => v.signum() * v.abs().powf(g),
            Transfer::Pq => {
                let p = v.max(0.0).powf(1.0 / PQ_M2);
                ((p - PQ_C1).max(0.0) / (PQ_C2 - PQ_C3 * p)).powf(1.0 / PQ_M1)
            }
            Transfer::Hlg => {
                let e = v.max(0.0);
                if e <= 0.5 {
                    e * e / 3.0
                } else {
                    (((e - hlg_c()) / HLG_A).exp() + HLG_B) / 12.0
                }
            }
        }
    }

    /// Parse `linear`, `srgb`, `gamma2.2` / `2.2`, `pq`, `hlg`.
    pub fn from_name(name: &str) -> Result<Transfer> {
        let n = name.trim().to_ascii_lowercase();
        match n.as_str() {
            "linear" | "none" => return Ok(Transfer::Linear),
            "srgb" => return Ok(Transfer::Srgb),
            "pq" | "st2084" => return Ok(Transfer::Pq),
            "hlg" => return Ok(Transfer::Hlg),
            _ => {}
        }
        let g = n.strip_prefix("gamma").unwrap_or(&n);
        match g.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(Transfer::Gamma(v)),
            _ => Err(ColorError::UnknownName {
                kind: "transfer function",
                name: name.into(),
                known: "linear, srgb, gammaN (e.g. gamma2.2), pq, hlg".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_points() {
        assert!((Transfer::Srgb.encode(0.18) - 0.461_356).abs() < 1e-6);
        assert!((Transfer::Srgb.encode(1.0) - 1.0).abs() < 1e-12);
        // PQ: 100 cd/m² encodes to 0.508078 (ST 2084 reference).
        assert!((Transfer::Pq.encode(100.0 / PQ_PEAK_CD_M2) - 0.508_078).abs() < 1e-5);
        // HLG: 1/12 -> 0.5, 1 -> 1.
        assert!((Transfer::Hlg.encode(1.0 / 12.0) - 0.5).abs() < 1e-12);
        assert!((Transfer::Hlg.encode(1.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn round_trips() {
        for t in [
            Transfer::Srgb,
            Transfer::Gamma(2.2),
            Transfer::Pq,
            Transfer::Hlg,
            Transfer::Linear,
        ] {
            for &l in &[0.0, 0.001, 0.01, 0.18, 0.5, 1.0] {
                let back = t.decode(t.encode(l));
                assert!((back - l).abs() < 1e-9, "{t:?} {l} -> {back}");
            }
        }
        assert!(Transfer::from_name("gamma0").is_err());
        assert_eq!(Transfer::from_name("2.4").unwrap(), Transfer::Gamma(2.4));
    }
}
