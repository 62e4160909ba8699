//! The human-vision functions of seed App. F (Ward Larson, Rushmeier and Piatko 1997):
//! threshold-versus-intensity (Table 1, Eq. 6), scotopic luminance (Eq. 13), the mesopic
//! range (§5.2) and visual acuity (Eq. 15).

/// Lower edge of the mesopic range, cd/m² (below: scotopic grey), App. F §5.2.
pub const BOT_MESOPIC: f64 = 5.62e-3;
/// Upper edge of the mesopic range, cd/m² (above: photopic colour), App. F §5.2.
pub const TOP_MESOPIC: f64 = 5.62;

/// Just-noticeable luminance difference ΔLt(La) in cd/m² at adaptation `la` cd/m²
/// (App. F Table 1, the Ferwerda et al. 1996 fit with the rod and cone branches joined
/// at 10^-0.0184 cd/m²). Below 10^-3.94 cd/m² the threshold is constant, 10^-2.86.
pub fn threshold(la: f64) -> f64 {
    if !(la >= 1.148e-4) {
        return 1.38e-3;
    }
    let l = la.log10();
    let log_dl = if l < -1.44 {
        (0.405 * l + 1.6).powf(2.18) - 2.86
    } else if l < -0.0184 {
        l - 0.395
    } else if l < 1.9 {
        (0.249 * l + 0.65).powf(2.7) - 0.72
    } else {
        l - 1.255
    };
    10f64.powf(log_dl)
}

/// Visual acuity in cycles per degree at adaptation `la` cd/m² (App. F Eq. 15, the fit
/// to Shaler's 1937 data): `17.25 atan(1.4 log10 La + 0.35) + 25.72`.
pub fn acuity(la: f64) -> f64 {
    17.25 * (1.4 * la.log10() + 0.35).atan() + 25.72
}

/// Scotopic luminance from CIE 1931 XYZ (App. F Eq. 13, a least-squares fit over the
/// Macbeth ColorChecker): `Y (1.33 (1 + (Y + Z) / X) - 1.68)`. Zero where X ≤ 0.
pub fn scotopic_luminance(xyz: [f64; 3]) -> f64 {
    let [x, y, z] = xyz;
    if !(x > 0.0) {
        return 0.0;
    }
    y * (1.33 * (1.0 + (y + z) / x) - 1.68)
}

/// Scotopic over photopic luminance for equal-energy white under [`scotopic_luminance`]
/// (X = Y = Z: 1.33·3 − 1.68 = 2.31): the scotopic grey of a pixel is its scotopic
/// luminance over this ratio, so that white stays white in luminance.
pub const SCOTOPIC_WHITE_RATIO_EQ13: f64 = 2.31;

/// Radiance's scotopic/photopic ratio for white (`SWNORM` in pcond) used with its RGB
/// approximation [`scotopic_rgb_radiance`].
pub const SCOTOPIC_WHITE_RATIO_RADIANCE: f64 = 2.26;

/// Radiance pcond's scotopic approximation for RGB in the Radiance standard primaries,
/// in units of photopic white luminance: `2.26 (0.062 R + 0.608 G + 0.330 B)`.
pub fn scotopic_rgb_radiance(rgb: [f64; 3]) -> f64 {
    SCOTOPIC_WHITE_RATIO_RADIANCE * (0.062 * rgb[0] + 0.608 * rgb[1] + 0.330 * rgb[2])
}

/// Share of photopic (colour) response at world luminance `lw` cd/m²: 0 below the
/// mesopic range, 1 above, linear in luminance between (App. F §5.2).
pub fn photopic_share(lw: f64) -> f64 {
    if lw >= TOP_MESOPIC {
        1.0
    } else if lw <= BOT_MESOPIC {
        0.0
    } else {
        (lw - BOT_MESOPIC) / (TOP_MESOPIC - BOT_MESOPIC)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// log10 ΔLt at a few adaptation levels, each branch of Table 1 evaluated by hand.
    #[test]
    fn threshold_follows_table_1() {
        let cases = [
            (1e-5, -2.86),                                     // below the rod range
            (1e-2, (0.405f64 * -2.0 + 1.6).powf(2.18) - 2.86), // rods: 0.79^2.18 - 2.86
            (0.1, -1.0 - 0.395),                               // Weber-like rod/cone joint
            (10.0, (0.249f64 + 0.65).powf(2.7) - 0.72),        // cones
            (1000.0, 3.0 - 1.255),                             // Weber's law
        ];
        for (la, want) in cases {
            // 1.38e-3 is 10^-2.8601.
            assert!((threshold(la).log10() - want).abs() < 2e-4, "La = {la}");
        }
        // 0.79^2.18 = 0.5984..., so log10 ΔL(0.01) = -2.2616
        assert!((threshold(0.01).log10() + 2.2616).abs() < 1e-3);
        // Continuity at the rod/cone crossover 10^-0.0184 (within 1 %).
        let c = 10f64.powf(-0.0184);
        assert!((threshold(c * 0.9999) / threshold(c * 1.0001) - 1.0).abs() < 0.01);
        // Weber branch: ΔL/L constant = 10^-1.255 above 10^1.9.
        assert!((threshold(1e4) / 1e4 - 10f64.powf(-1.255)).abs() < 1e-12);
        assert_eq!(threshold(f64::NAN), 1.38e-3);
    }

    #[test]
    fn acuity_matches_the_papers_examples() {
        // App. F §5.3: about 45 cycles/degree at 25 cd/m², about 9 at 0.05 cd/m².
        assert!((acuity(25.0) - 45.0).abs() < 1.5, "{}", acuity(25.0));
        assert!((acuity(0.05) - 9.0).abs() < 1.5, "{}", acuity(0.05));
        // By hand: La = 1: 17.25 atan(0.35) + 25.72 = 31.53.
        assert!((acuity(1.0) - (17.25 * 0.35f64.atan() + 25.72)).abs() < 1e-12);
        assert!((acuity(1.0) - 31.53).abs() < 0.01);
    }

    #[test]
    fn scotopic_luminance_eq13() {
        // Equal-energy white: 1.33 * 3 - 1.68 = 2.31 times Y.
        assert!((scotopic_luminance([1.0, 1.0, 1.0]) - 2.31).abs() < 1e-12);
        // A bluish colour has more scotopic luminance than a reddish one of equal Y.
        let blue = scotopic_luminance([0.2, 0.25, 0.8]);
        let red = scotopic_luminance([0.5, 0.25, 0.05]);
        assert!(blue > red);
        // By hand: X=0.5, Y=0.25, Z=0.05 -> 0.25 (1.33 (1 + 0.6) - 1.68) = 0.112
        assert!((red - 0.112).abs() < 1e-12);
        assert_eq!(scotopic_luminance([0.0, 1.0, 1.0]), 0.0);
    }

    #[test]
    fn mesopic_ramp() {
        assert_eq!(photopic_share(10.0), 1.0);
        assert_eq!(photopic_share(1e-3), 0.0);
        let mid = 0.5 * (BOT_MESOPIC + TOP_MESOPIC);
        assert!((photopic_share(mid) - 0.5).abs() < 1e-12);
        assert!((scotopic_rgb_radiance([1.0; 3]) - 2.26).abs() < 1e-12);
    }
}
