//! Colour differences in CIE L*a*b*: ΔE*ab 1976, ΔE*94 (the graphic-arts weights App. C
//! uses for Table 1), and CIEDE2000 (Sharma, Wu & Dalal 2005 formulation).

use crate::error::{ColorError, Result};
use crate::Lab;

/// A colour-difference formula.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeltaE {
    /// Euclidean distance in L*a*b* (CIE 1976).
    Cie76,
    /// CIE 1994 with graphic-arts weights kL = 1, K1 = 0.045, K2 = 0.015.
    Cie94,
    /// CIE 1994 with textile weights kL = 2, K1 = 0.048, K2 = 0.014.
    Cie94Textiles,
    /// CIEDE2000 with kL = kC = kH = 1.
    Ciede2000,
}

impl DeltaE {
    /// Parse `76`, `94`, `94t`/`94-textiles`, `2000`/`00`.
    pub fn from_name(name: &str) -> Result<DeltaE> {
        let n = crate::error::name_key(name);
        Ok(match n.trim_start_matches("cie").trim_start_matches("de") {
            "76" | "1976" => DeltaE::Cie76,
            "94" | "1994" => DeltaE::Cie94,
            "94t" | "94textiles" | "1994textiles" => DeltaE::Cie94Textiles,
            "2000" | "00" => DeltaE::Ciede2000,
            _ => {
                return Err(ColorError::UnknownName {
                    kind: "Delta E formula",
                    name: name.into(),
                    known: "76, 94, 94-textiles, 2000".into(),
                })
            }
        })
    }

    /// The difference between reference `lab1` and sample `lab2` (CIE 1994 is not
    /// symmetric: its weights use the reference chroma).
    pub fn between(self, lab1: Lab, lab2: Lab) -> f64 {
        match self {
            DeltaE::Cie76 => cie76(lab1, lab2),
            DeltaE::Cie94 => cie94(lab1, lab2, 1.0, 0.045, 0.015),
            DeltaE::Cie94Textiles => cie94(lab1, lab2, 2.0, 0.048, 0.014),
            DeltaE::Ciede2000 => ciede2000(lab1, lab2),
        }
    }
}

/// ΔE*ab 1976.
pub fn cie76(a: Lab, b: Lab) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn cie94(r: Lab, s: Lab, k_l: f64, k1: f64, k2: f64) -> f64 {
    let c1 = r[1].hypot(r[2]);
    let c2 = s[1].hypot(s[2]);
    let dl = r[0] - s[0];
    let dc = c1 - c2;
    let da = r[1] - s[1];
    let db = r[2] - s[2];
    let dh2 = (da * da + db * db - dc * dc).max(0.0);
    let sc = 1.0 + k1 * c1;
    let sh = 1.0 + k2 * c1;
    ((dl / k_l).powi(2) + (dc / sc).powi(2) + dh2 / (sh * sh)).sqrt()
}

/// CIEDE2000 (kL = kC = kH = 1).
pub fn ciede2000(lab1: Lab, lab2: Lab) -> f64 {
    let [l1, a1, b1] = lab1;
    let [l2, a2, b2] = lab2;
    let c_bar = 0.5 * (a1.hypot(b1) + a2.hypot(b2));
    let c7 = c_bar.powi(7);
    let g = 0.5 * (1.0 - (c7 / (c7 + 25f64.powi(7))).sqrt());
    let a1p = (1.0 + g) * a1;
    let a2p = (1.0 + g) * a2;
    let c1p = a1p.hypot(b1);
    let c2p = a2p.hypot(b2);
    let hue = |b: f64, a: f64| {
        if a == 0.0 && b == 0.0 {
            0.0
        } else {
            b.atan2(a).to_degrees().rem_euclid(360.0)
        }
    };
    let h1p = hue(b1, a1p);
    let h2p = hue(b2, a2p);
    let dlp = l2 - l1;
    let dcp = c2p - c1p;
    let dhp = if c1p * c2p == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d.abs() <= 180.0 {
            d
        } else if d > 180.0 {
            d - 360.0
        } else {
            d + 360.0
        }
    };
    let dhp_big = 2.0 * (c1p * c2p).sqrt() * (dhp.to_radians() / 2.0).sin();
    let lp_bar = 0.5 * (l1 + l2);
    let cp_bar = 0.5 * (c1p + c2p);
    let hp_bar = if c1p * c2p == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= 180.0 {
        0.5 * (h1p + h2p)
    } else if h1p + h2p < 360.0 {
        0.5 * (h1p + h2p + 360.0)
    } else {
        0.5 * (h1p + h2p - 360.0)
    };
    let t = 1.0 - 0.17 * (hp_bar - 30.0).to_radians().cos()
        + 0.24 * (2.0 * hp_bar).to_radians().cos()
        + 0.32 * (3.0 * hp_bar + 6.0).to_radians().cos()
        - 0.20 * (4.0 * hp_bar - 63.0).to_radians().cos();
    let d_theta = 30.0 * (-((hp_bar - 275.0) / 25.0).powi(2)).exp();
    let cp7 = cp_bar.powi(7);
    let r_c = 2.0 * (cp7 / (cp7 + 25f64.powi(7))).sqrt();
    let l50 = (lp_bar - 50.0).powi(2);
    let s_l = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let s_c = 1.0 + 0.045 * cp_bar;
    let s_h = 1.0 + 0.015 * cp_bar * t;
    let r_t = -(2.0 * d_theta).to_radians().sin() * r_c;
    let (tl, tc, th) = (dlp / s_l, dcp / s_c, dhp_big / s_h);
    (tl * tl + tc * tc + th * th + r_t * tc * th).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sharma_test_pairs() {
        // Pairs 1, 7, 17 and 25 of Sharma, Wu & Dalal (2005), Table 1.
        let cases = [
            ([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485], 2.0425),
            ([50.0, 0.0, 0.0], [50.0, -1.0, 2.0], 2.3669),
            ([50.0, 2.5, 0.0], [73.0, 25.0, -18.0], 27.1492),
            (
                [60.2574, -34.0099, 36.2677],
                [60.4626, -34.1751, 39.4387],
                1.2644,
            ),
        ];
        for (a, b, want) in cases {
            let d = ciede2000(a, b);
            assert!((d - want).abs() < 1e-4, "{a:?} {b:?}: {d}");
            assert!((ciede2000(b, a) - want).abs() < 1e-4);
        }
    }

    #[test]
    fn cie94_known_value() {
        // L 50, a 2.6772, b -79.7751 vs 50, 0, -82.7485: ΔE94 = 1.3951 (graphic arts).
        let d = DeltaE::Cie94.between([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485]);
        assert!((d - 1.3951).abs() < 2e-4, "{d}");
        assert_eq!(DeltaE::Cie76.between([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), 0.0);
        assert!((cie76([0.0, 3.0, 0.0], [0.0, 0.0, 4.0]) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn names() {
        assert_eq!(DeltaE::from_name("2000").unwrap(), DeltaE::Ciede2000);
        assert_eq!(DeltaE::from_name("CIE94").unwrap(), DeltaE::Cie94);
        assert!(DeltaE::from_name("1999").is_err());
    }
}
