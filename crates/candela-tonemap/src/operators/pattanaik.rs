//! Pattanaik, Tumblin, Yee and Greenberg, "Time-dependent visual adaptation for fast
//! realistic image display", SIGGRAPH 2000, pp. 47–54.
//!
//! Cones and rods each have an adaptation state: a fast neural adaptation level `A`
//! that follows the frame's adaptation luminance `G` exponentially (time constants
//! 0.08 s for cones, 0.15 s for rods) and a slow pigment-bleaching factor `B` with
//! `dB/dt = (1 − B) / τ − B G / I₀` (cones τ = 110 s, I₀ = 2.2·10⁸; rods τ = 400 s,
//! I₀ = 16; steady states `2·10⁶ / (2·10⁶ + G)` and `0.04 / (0.04 + G)`). Both are
//! integrated exactly over each frame time (the linear equations have closed forms),
//! so long frame times stay stable.
//!
//! The receptor response is `R = B Iⁿ / (Iⁿ + σⁿ)`, n = 0.73, with the half-saturation
//! `σ = 2^(1/n) · 5A / F_L` from Hunt's luminance-adaptation factors
//! (`F_L = 0.2 k⁴ (5A) + 0.1 (1 − k⁴)² (5A)^(1/3)`, `k = 1 / (5A + 1)` for cones;
//! `F_LS = 3800 j² (5A) + 0.2 (1 − j²)⁴ (5A)^(1/6)`, `j = 10⁻⁵ / (5A + 10⁻⁵)` for
//! rods). The cones see the luminance, the rods the scotopic luminance (seed App. F
//! Eq. 13). The appearance model maps the scene's response range between reference
//! black (A / 6.4) and reference white (5 A) linearly onto the display's, at display
//! adaptation `Gd` (default `Ldmax / 5`, so that the display's reference white is its
//! maximum), and inverts the display's response: `Ld = σd (R / (1 − R))^(1/n)`.
//! Colour comes from the cones' share of the response, the rods' share is grey.
//!
//! A single picture is shown in the steady state (adapted to its own log-mean
//! luminances); [`pattanaik_sequence`] runs the time course over frames.
//!
//! pfstmo_pattanaik00 (pfstools 2.2) differs: the rods see Y, not the scotopic
//! luminance; its static adaptation is 5 × the log-mean; its display adapts to 25
//! cd/m² with white at 125 cd/m²; its rod σ uses 2.5874 where Hunt's factor gives
//! 2^(1/n) · 5 = 12.92; and it integrates the bleaching by forward Euler. The constants
//! τ and I₀ above are the ones it uses too; the paper's own table was not available
//! here to check them against.

use candela_image::Image;
use rayon::prelude::*;

use super::{check, Prepared, LOG_DELTA};
use crate::display::Display;
use crate::error::{Result, TonemapError};
use crate::vision::{scotopic_luminance, SCOTOPIC_WHITE_RATIO_EQ13};

/// Receptor response exponent n.
pub const N: f64 = 0.73;
/// Reference white over adaptation.
const WHITE_FACTOR: f64 = 5.0;
/// Adaptation over reference black.
const BLACK_FACTOR: f64 = 32.0 / 5.0;

/// Parameters of [`pattanaik`] and [`pattanaik_sequence`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PattanaikOptions {
    /// Cone adaptation luminance, cd/m²; `None`: log-mean luminance of the frame.
    pub cone_adaptation: Option<f64>,
    /// Rod adaptation luminance, scotopic cd/m²; `None`: log-mean scotopic luminance.
    pub rod_adaptation: Option<f64>,
    /// Display adaptation Gd, cd/m²; `None`: Ldmax / 5.
    pub display_adaptation: Option<f64>,
    /// Colour saturation exponent (cone share).
    pub saturation: f64,
}

impl Default for PattanaikOptions {
    fn default() -> Self {
        PattanaikOptions {
            cone_adaptation: None,
            rod_adaptation: None,
            display_adaptation: None,
            saturation: 1.0,
        }
    }
}

impl PattanaikOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        let show = |v: Option<f64>| v.map_or("log-mean".to_string(), |a| format!("{a} cd/m2"));
        format!(
            "Pattanaik et al. 2000 visual adaptation (steady state), cones {}, rods {}, display adaptation {}, saturation {}",
            show(self.cone_adaptation),
            show(self.rod_adaptation),
            self.display_adaptation
                .map_or("Ldmax/5".to_string(), |a| format!("{a} cd/m2")),
            self.saturation
        )
    }
}

/// Adaptation state of cones and rods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptationState {
    /// Cone adaptation level, cd/m².
    pub a_cone: f64,
    /// Rod adaptation level, scotopic cd/m².
    pub a_rod: f64,
    /// Cone pigment bleaching factor (1 = unbleached).
    pub b_cone: f64,
    /// Rod pigment bleaching factor.
    pub b_rod: f64,
}

const T0_CONE: f64 = 0.08;
const T0_ROD: f64 = 0.15;
const TAU_CONE: f64 = 110.0;
const TAU_ROD: f64 = 400.0;
const I0_CONE: f64 = 2.2e8;
const I0_ROD: f64 = 16.0;

impl AdaptationState {
    /// Fully adapted to cone and rod luminances `gc`, `gr`.
    pub fn steady(gc: f64, gr: f64) -> AdaptationState {
        AdaptationState {
            a_cone: gc,
            a_rod: gr,
            b_cone: I0_CONE / (I0_CONE + TAU_CONE * gc),
            b_rod: I0_ROD / (I0_ROD + TAU_ROD * gr),
        }
    }

    /// Advance by `dt` seconds toward `gc`, `gr` (exact for constant inputs over `dt`).
    pub fn advance(&mut self, gc: f64, gr: f64, dt: f64) {
        self.a_cone += (1.0 - (-dt / T0_CONE).exp()) * (gc - self.a_cone);
        self.a_rod += (1.0 - (-dt / T0_ROD).exp()) * (gr - self.a_rod);
        let bleach = |b: f64, g: f64, tau: f64, i0: f64| {
            let rate = 1.0 / tau + g / i0;
            let inf = (1.0 / tau) / rate;
            inf + (b - inf) * (-dt * rate).exp()
        };
        self.b_cone = bleach(self.b_cone, gc, TAU_CONE, I0_CONE);
        self.b_rod = bleach(self.b_rod, gr, TAU_ROD, I0_ROD);
    }
}

/// Cone half-saturation σ at adaptation `a` cd/m² (Hunt's F_L).
pub fn sigma_cone(a: f64) -> f64 {
    let a = a.max(1e-10);
    let k = 1.0 / (5.0 * a + 1.0);
    let k4 = k.powi(4);
    let fl = 0.2 * k4 * 5.0 * a + 0.1 * (1.0 - k4).powi(2) * (5.0 * a).cbrt();
    2f64.powf(1.0 / N) * 5.0 * a / fl
}

/// Rod half-saturation σ at scotopic adaptation `a` (Hunt's F_LS).
pub fn sigma_rod(a: f64) -> f64 {
    let a = a.max(1e-10);
    let j = 1e-5 / (5.0 * a + 1e-5);
    let j2 = j * j;
    let fls = 3800.0 * j2 * 5.0 * a + 0.2 * (1.0 - j2).powi(4) * (5.0 * a).powf(1.0 / 6.0);
    2f64.powf(1.0 / N) * 5.0 * a / fls
}

/// `Iⁿ / (Iⁿ + σⁿ)`.
pub fn response(i: f64, sigma: f64) -> f64 {
    if !(i > 0.0) {
        return 0.0;
    }
    let r = (sigma / i).powf(N);
    1.0 / (1.0 + r)
}

fn log_mean_of(v: &[f32]) -> f64 {
    super::log_mean(v)
}

fn scotopic_plane(p: &Prepared) -> Vec<f32> {
    let colour = p.colorimetry.is_some();
    (0..p.len())
        .into_par_iter()
        .map(|i| {
            let s = if colour {
                scotopic_luminance(p.xyz(i))
            } else {
                p.lum[i] as f64 * SCOTOPIC_WHITE_RATIO_EQ13
            };
            s.max(0.0) as f32
        })
        .collect()
}

fn map_frame(
    p: &Prepared,
    scot: &[f32],
    st: &AdaptationState,
    opts: &PattanaikOptions,
    display: &Display,
) -> Result<Image> {
    let gd = opts
        .display_adaptation
        .unwrap_or(display.range.ld_max / WHITE_FACTOR);
    let sd = sigma_cone(gd);
    let (dw, dk) = (gd * WHITE_FACTOR, gd / BLACK_FACTOR);
    let (rdw, rdk) = (response(dw, sd), response(dk, sd));
    let (sc, sr) = (sigma_cone(st.a_cone), sigma_rod(st.a_rod));
    let scene = |lc: f64, lr: f64| st.b_cone * response(lc, sc) + st.b_rod * response(lr, sr);
    let rsw = scene(st.a_cone * WHITE_FACTOR, st.a_rod * WHITE_FACTOR);
    let rsk = scene(st.a_cone / BLACK_FACTOR, st.a_rod / BLACK_FACTOR);
    let gain = if rsw > rsk {
        (rdw - rdk) / (rsw - rsk)
    } else {
        1.0
    };
    let ld_max = display.range.ld_max;
    let mut colour = vec![0.0f32; p.len()];
    let mut grey = vec![0.0f32; p.len()];
    colour
        .par_iter_mut()
        .zip(grey.par_iter_mut())
        .enumerate()
        .for_each(|(i, (c, g))| {
            let (l, ls) = (p.lum[i] as f64, scot[i] as f64);
            let rc = st.b_cone * response(l, sc);
            let rr = st.b_rod * response(ls, sr);
            let r = rc + rr;
            if !(r > 0.0) {
                return;
            }
            let ra = (rdk + (r - rsk) * gain).clamp(0.0, 1.0 - 1e-7);
            let ld = if ra > 0.0 {
                sd * (ra / (1.0 - ra)).powf(1.0 / N) / ld_max
            } else {
                0.0
            };
            *c = (ld * rc / r) as f32;
            *g = (ld * rr / r) as f32;
        });
    p.finish_with_grey(&colour, &grey, opts.saturation, display)
}

fn check_opts(opts: &PattanaikOptions) -> Result<()> {
    check("saturation", opts.saturation, 0.0, 10.0)?;
    for (name, v) in [
        ("cone adaptation", opts.cone_adaptation),
        ("rod adaptation", opts.rod_adaptation),
        ("display adaptation", opts.display_adaptation),
    ] {
        if let Some(v) = v {
            check(name, v, 1e-10, 1e12)?;
        }
    }
    Ok(())
}

fn targets(p: &Prepared, scot: &[f32], opts: &PattanaikOptions) -> (f64, f64) {
    (
        opts.cone_adaptation
            .unwrap_or_else(|| (log_mean_of(&p.lum) - LOG_DELTA).max(LOG_DELTA)),
        opts.rod_adaptation
            .unwrap_or_else(|| (log_mean_of(scot) - LOG_DELTA).max(LOG_DELTA)),
    )
}

/// Tone-map one picture in the steady state of adaptation to it.
pub fn pattanaik(img: &Image, opts: &PattanaikOptions, display: &Display) -> Result<Image> {
    check_opts(opts)?;
    let p = Prepared::new(img)?;
    let scot = scotopic_plane(&p);
    let (gc, gr) = targets(&p, &scot, opts);
    map_frame(&p, &scot, &AdaptationState::steady(gc, gr), opts, display)
}

/// Tone-map a sequence of frames `frame_time` seconds apart: the observer starts
/// adapted to `start` (or to the first frame) and adapts over time to each frame's
/// log-mean luminances. Returns the frames and the adaptation state used for each.
pub fn pattanaik_sequence(
    frames: &[Image],
    frame_time: f64,
    start: Option<AdaptationState>,
    opts: &PattanaikOptions,
    display: &Display,
) -> Result<Vec<(Image, AdaptationState)>> {
    check_opts(opts)?;
    if !(frame_time.is_finite() && frame_time >= 0.0) {
        return Err(TonemapError::Invalid(format!(
            "frame time {frame_time} s must be a non-negative number"
        )));
    }
    let mut state = start;
    let mut out = Vec::with_capacity(frames.len());
    for f in frames {
        let p = Prepared::new(f)?;
        let scot = scotopic_plane(&p);
        let (gc, gr) = targets(&p, &scot, opts);
        let st = match state.as_mut() {
            Some(s) => {
                s.advance(gc, gr, frame_time);
                *s
            }
            None => {
                let s = AdaptationState::steady(gc, gr);
                state = Some(s);
                s
            }
        };
        out.push((map_frame(&p, &scot, &st, opts, display)?, st));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn hunt_sigma_by_hand() {
        // A = 1: k = 1/6, k⁴ = 7.716e-4; F_L = 0.2 · 7.716e-4 · 5 + 0.1 · (0.999228)² · 5^(1/3)
        // = 7.716e-4 + 0.170734 = 0.171505; σ = 2^(1/0.73) · 5 / 0.171505 = 75.346.
        let s = sigma_cone(1.0);
        assert!((s - 75.346).abs() < 0.01, "{s}");
        // Response is 1/2 at I = σ.
        assert!((response(s, s) - 0.5).abs() < 1e-12);
        assert_eq!(response(0.0, 1.0), 0.0);
        assert!(sigma_rod(0.01) > 0.0 && sigma_rod(0.01).is_finite());
    }

    #[test]
    fn bleaching_steady_states_and_time_course() {
        let s = AdaptationState::steady(100.0, 100.0);
        assert!((s.b_cone - 2e6 / (2e6 + 100.0)).abs() < 1e-12);
        assert!((s.b_rod - 0.04 / 100.04).abs() < 1e-12);
        // From dark to 1000 cd/m²: after one cone time constant the neural level is
        // at 1 − 1/e of the way.
        let mut t = AdaptationState::steady(0.01, 0.01);
        t.advance(1000.0, 1000.0, T0_CONE);
        let want = 0.01 + (1.0 - (-1f64).exp()) * (1000.0 - 0.01);
        assert!((t.a_cone - want).abs() < 1e-9);
        // A long time later it is the steady state (exact integration, no overshoot).
        t.advance(1000.0, 1000.0, 1e5);
        let s = AdaptationState::steady(1000.0, 1000.0);
        assert!((t.b_rod - s.b_rod).abs() < 1e-12 && (t.a_rod - 1000.0).abs() < 1e-6);
    }

    #[test]
    fn steady_state_is_monotonic_and_sequence_adapts() {
        let lum: Vec<f32> = (0..64)
            .map(|i| 10f32.powf(-2.0 + i as f32 / 10.0))
            .collect();
        let img = grey(64, 1, &lum);
        let out = pattanaik(&img, &PattanaikOptions::default(), &linear_display()).unwrap();
        let g: Vec<f32> = out.data().chunks(3).map(|c| c[1]).collect();
        assert!(g.windows(2).all(|w| w[1] >= w[0]), "{g:?}");
        // Walking from the dark into a bright room: the first bright frame is brighter
        // (not yet adapted) than the steady state.
        let dark = grey(4, 4, &[0.01; 16]);
        let bright = grey(4, 4, &[500.0; 16]);
        let seq = pattanaik_sequence(
            &[dark, bright.clone(), bright.clone()],
            1.0 / 30.0,
            None,
            &PattanaikOptions::default(),
            &linear_display(),
        )
        .unwrap();
        let steady = pattanaik(&bright, &PattanaikOptions::default(), &linear_display()).unwrap();
        let (first, later, end) = (seq[1].0.data()[1], seq[2].0.data()[1], steady.data()[1]);
        assert!(first >= later && later >= end, "{first} {later} {end}");
        assert!(seq[2].1.a_cone > seq[1].1.a_cone);
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            assert_displayable(
                &pattanaik(&img, &PattanaikOptions::default(), &linear_display()).unwrap(),
            );
        }
        let r = pattanaik_sequence(
            &bad_inputs(),
            0.04,
            None,
            &PattanaikOptions::default(),
            &linear_display(),
        )
        .unwrap();
        r.iter().for_each(|(i, _)| assert_displayable(i));
        assert!(pattanaik_sequence(
            &[],
            f64::NAN,
            None,
            &PattanaikOptions::default(),
            &linear_display()
        )
        .is_err());
    }
}
