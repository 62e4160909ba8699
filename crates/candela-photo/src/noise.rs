//! The camera noise model shared by response recovery and merging: the variance of a
//! linearised code `s = f(M)` is photon (shot) noise proportional to the signal, a
//! constant read-noise floor, and uniform quantisation of one code step through the
//! slope of the response,
//!
//! ```text
//! σ²(M) = a f(M) + b + (f'(M) Δ)² / 12
//! ```
//!
//! (the certainty functions of Mitsunaga and Nayar, "Radiometric self calibration",
//! CVPR 1999, §4, with the signal-dependent noise of Granados, Ajdin, Wand, Theobalt,
//! Seidel and Lensch, "Optimal HDR reconstruction with linear digital cameras", CVPR
//! 2010). A code's certainty weight in a merge is `h(M) / σ²(M)`, with `h` a taper to
//! zero at black and over the top 8 % of codes so clipped codes never count; response
//! fits weight by `1 / σ²(M)` up to the clipping level.

/// Photon-noise coefficient `a` (variance per unit of normalised signal; a full well of
/// 4000 electrons).
pub const PHOTON_NOISE: f64 = 1.0 / 4000.0;

/// Read-noise variance `b` (half an 8-bit code at black).
pub const READ_NOISE: f64 = (0.5 / 255.0) * (0.5 / 255.0);

/// Codes at or above this normalised level count as clipped.
pub const CLIP_LEVEL: f64 = 0.985;

/// Width of the taper below [`CLIP_LEVEL`].
const TAPER: f64 = 0.08;

/// Variance of a linearised code with signal `f` (normalised, 1 = clipping), response
/// slope `slope` (signal per unit of normalised code) and code step `step`.
#[inline]
pub fn variance(f: f64, slope: f64, step: f64) -> f64 {
    PHOTON_NOISE * f.max(0.0) + READ_NOISE + (slope * step).powi(2) / 12.0
}

/// Taper `h(M)` of normalised code `m` for codes `step` apart: 0 at code 0 and from
/// [`CLIP_LEVEL`] up, rising over one code at black and over the top 8 %.
#[inline]
pub fn taper(m: f64, step: f64) -> f64 {
    if m < 0.5 * step || m >= CLIP_LEVEL {
        return 0.0;
    }
    ((CLIP_LEVEL - m) / TAPER).min(1.0) * (m / step).min(1.0)
}

/// Certainty weight `h(M) / σ²(M)` (see the module notes).
#[inline]
pub fn weight(m: f64, f: f64, slope: f64, step: f64) -> f64 {
    let h = taper(m, step);
    if h == 0.0 {
        0.0
    } else {
        h / variance(f, slope, step)
    }
}

/// Weight of code `m` in a response fit: `1 / σ²(M)` for codes above black and below
/// [`CLIP_LEVEL`], without the merge's taper (the codes just below clipping carry the
/// shoulder of the curve, and a fit needs them at full weight).
#[inline]
pub fn fit_weight(m: f64, f: f64, slope: f64, step: f64) -> f64 {
    if m < 0.5 * step || m >= CLIP_LEVEL {
        0.0
    } else {
        1.0 / variance(f, slope, step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_vanish_at_black_and_clipping_and_fall_with_noise() {
        let step = 1.0 / 255.0;
        assert_eq!(weight(0.0, 0.0, 1.0, step), 0.0);
        assert_eq!(weight(1.0, 1.0, 1.0, step), 0.0);
        assert_eq!(weight(0.99, 0.98, 1.0, step), 0.0);
        assert!(weight(0.95, 0.9, 1.0, step) < weight(0.85, 0.8, 1.0, step));
        // More signal, more photon noise: lower weight at equal slope.
        assert!(weight(0.5, 0.6, 1.0, step) < weight(0.5, 0.2, 1.0, step));
        // A steeper response spreads one code over more signal.
        assert!(weight(0.5, 0.2, 3.0, step) < weight(0.5, 0.2, 1.0, step));
        assert!((variance(0.0, 0.0, step) - READ_NOISE).abs() < 1e-18);
        // Fits keep the codes under the taper at full weight.
        assert!(fit_weight(0.95, 0.9, 1.0, step) > weight(0.95, 0.9, 1.0, step));
        assert_eq!(fit_weight(0.99, 0.98, 1.0, step), 0.0);
        assert_eq!(fit_weight(0.0, 0.0, 1.0, step), 0.0);
    }
}
