//! Recombination of aligned exposures into one scene-referred linear image.
//!
//! Each code is linearised through the response, `s = f(M)`, and the irradiance is the
//! maximum-likelihood average of the exposures (Robertson et al. 2003; the certainty
//! weighting of Mitsunaga and Nayar 1999):
//!
//! ```text
//! X = Σ_q w_q t_q s_q / Σ_q w_q t_q²,    w_q = h(M_q) / σ²(M_q)
//! σ²(M) = a f(M) + b + (f'(M) Δ)² / 12
//! ```
//!
//! where `t_q` is the frame's relative exposure, `σ²` the variance of the linearised
//! signal (photon noise `a f`, read noise `b`, and quantisation through the slope of
//! the response, `Δ` one code step; [`crate::noise`]), and `h` a taper to zero over the
//! top 8 % of codes, so clipped codes never enter. Code 0 only says that the signal was
//! below the threshold between codes 0 and 1; it enters as the middle of that range,
//! `(3 f(0) + f(1)) / 4`, with that value's noise, so dark pixels read as 0 in some
//! exposures are not biased up by leaving the zeros out, and a pixel black in every
//! exposure is estimated, never zero. A pixel whose channel is clipped in every exposure
//! gets the shortest exposure's clipping level (a lower bound). Pixels that an alignment
//! offset moves outside a frame take no value from that frame.

use candela_image::{Channels, Image};
use rayon::prelude::*;

use crate::error::{PhotoError, Result};
use crate::frame::{Codes, Frame};
use crate::noise;
use crate::response::Response;

/// Per-code tables of one camera: linear value and weight per channel.
#[derive(Debug, Clone)]
pub struct Tables {
    /// `f(M)` per code, per channel; code 0 holds the middle of the signal range that
    /// reads as 0.
    pub lin: [Vec<f32>; 3],
    /// `h(M) / σ²(M)` per code, per channel (0 for clipped codes).
    pub weight: [Vec<f32>; 3],
    /// Number of codes.
    pub levels: u32,
}

impl Tables {
    /// Tables for `levels` codes through `response`.
    pub fn new(response: &Response, levels: u32) -> Tables {
        let lin = response.lut(levels);
        let max = (levels - 1) as f64;
        let step = 1.0 / max;
        let weight: [Vec<f32>; 3] = lin.clone().map(|l| {
            (0..levels as usize)
                .map(|i| {
                    let (a, b) = (i.saturating_sub(1), (i + 1).min(levels as usize - 1));
                    let slope = (l[b] - l[a]) as f64 / ((b - a) as f64 * step);
                    noise::weight(i as f64 / max, l[i] as f64, slope, step) as f32
                })
                .collect()
        });
        // Code 0 says only that the signal was below the threshold between codes 0 and
        // 1, `(f(0) + f(1)) / 2`: it enters as the middle of that range,
        // `(3 f(0) + f(1)) / 4`, with the noise of that value (so the dark pixels of a
        // long exposure are not biased up by leaving their zeros out).
        let mut lin = lin;
        let mut weight = weight;
        for c in 0..3 {
            let black = (3.0 * lin[c][0] + lin[c][1]) / 4.0;
            let slope = (lin[c][1] - lin[c][0]) as f64 / step;
            lin[c][0] = black;
            weight[c][0] = (1.0 / noise::variance(black as f64, slope, step)) as f32;
        }
        Tables {
            lin,
            weight,
            levels,
        }
    }
}

/// The frames' geometry for per-pixel lookups.
pub(crate) struct View<'a> {
    pub shifts: &'a [(i32, i32)],
    pub w: i64,
    pub h: i64,
}

impl View<'_> {
    /// Index of reference pixel (x, y) in frame q's codes, if inside it.
    #[inline]
    pub fn index(&self, q: usize, x: i64, y: i64) -> Option<usize> {
        let (sx, sy) = (x - self.shifts[q].0 as i64, y - self.shifts[q].1 as i64);
        (sx >= 0 && sy >= 0 && sx < self.w && sy < self.h)
            .then(|| ((sy * self.w + sx) * 3) as usize)
    }
}

/// One row's running sums and fallbacks (slices of the same length, 3 per pixel).
struct Accumulators<'a> {
    num: &'a mut [f32],
    den: &'a mut [f32],
    /// The first (shortest) frame in which the channel is clipped.
    clipped: &'a mut [u16],
    /// Whether some frame saw the channel above black and below clipping.
    seen: &'a mut [bool],
}

/// Add one frame's row of codes `src` (exposure `t`, index `q`) to the sums.
#[inline]
fn accumulate<T: Copy + Into<u16>>(
    src: &[T],
    acc: Accumulators<'_>,
    tables: &Tables,
    t: f32,
    q: u16,
) {
    for (j, &code) in src.iter().enumerate() {
        let code: u16 = code.into();
        let c = j % 3;
        let wt = tables.weight[c][code as usize];
        if wt > 0.0 {
            let wt_t = wt * t;
            acc.num[j] += wt_t * tables.lin[c][code as usize];
            acc.den[j] += wt_t * t;
            acc.seen[j] |= code > 0;
        } else if acc.clipped[j] == u16::MAX {
            acc.clipped[j] = q;
        }
    }
}

/// Merge aligned frames (sorted darkest first) with `response`; `exposures` are the
/// relative exposures to use (the frames' own, or a calibration's refined ones).
/// The result is linear RGB in the frames' colorimetry, relative units (value 1 is the
/// irradiance that clips in an exposure of 1), photometric scale left at the default.
pub fn merge(
    frames: &[Frame],
    shifts: &[(i32, i32)],
    response: &Response,
    exposures: &[f64],
) -> Result<Image> {
    if frames.is_empty() || shifts.len() != frames.len() || exposures.len() != frames.len() {
        return Err(PhotoError::Set("no frames to merge".into()));
    }
    let levels = frames[0].levels;
    if frames.iter().any(|f| f.levels != levels) {
        return Err(PhotoError::Set(
            "exposures mix 8-bit and 16-bit files; convert them to one depth".into(),
        ));
    }
    let tables = Tables::new(response, levels);
    let (w, h) = (frames[0].width as i64, frames[0].height as i64);
    let max = (levels - 1) as u16;
    let mut out = vec![0f32; (w * h * 3) as usize];
    if frames.len() > u16::MAX as usize {
        return Err(PhotoError::Set(format!(
            "{} exposures is too many",
            frames.len()
        )));
    }
    let none = u16::MAX;
    let wu = w as usize;
    let valid: u64 = out
        .par_chunks_mut(wu * 3)
        .enumerate()
        .map(|(y, row)| {
            // Per row (not per pixel): sums and the fallbacks, frame by frame over
            // contiguous codes.
            let mut num = vec![0f32; wu * 3];
            let mut den = vec![0f32; wu * 3];
            let mut clipped = vec![none; wu * 3];
            let mut seen = vec![false; wu * 3];
            for (q, f) in frames.iter().enumerate() {
                let (dx, dy) = (shifts[q].0 as i64, shifts[q].1 as i64);
                let sy = y as i64 - dy;
                if sy < 0 || sy >= h {
                    continue;
                }
                let x0 = dx.max(0);
                let x1 = (w + dx).min(w);
                if x1 <= x0 {
                    continue;
                }
                let start = ((sy * w + x0 - dx) * 3) as usize;
                let len = ((x1 - x0) * 3) as usize;
                let o0 = (x0 * 3) as usize;
                let acc = Accumulators {
                    num: &mut num[o0..o0 + len],
                    den: &mut den[o0..o0 + len],
                    clipped: &mut clipped[o0..o0 + len],
                    seen: &mut seen[o0..o0 + len],
                };
                let t = exposures[q] as f32;
                match &f.codes {
                    Codes::Eight(c) => {
                        accumulate(&c[start..start + len], acc, &tables, t, q as u16)
                    }
                    Codes::Sixteen(c) => {
                        accumulate(&c[start..start + len], acc, &tables, t, q as u16)
                    }
                }
            }
            for (o, v) in row.iter_mut().enumerate() {
                let c = o % 3;
                *v = if den[o] > 0.0 {
                    num[o] / den[o]
                } else if clipped[o] != none {
                    tables.lin[c][max as usize] / exposures[clipped[o] as usize] as f32
                } else {
                    0.0
                };
            }
            seen.iter().filter(|&&s| s).count() as u64
        })
        .sum();
    if valid == 0 {
        return Err(PhotoError::Set(
            "every pixel is clipped or black in every exposure: nothing to merge (add shorter or longer exposures)"
                .into(),
        ));
    }
    let mut img = Image::from_data(w as u32, h as u32, Channels::Rgb, out)?;
    img.colorimetry = frames[0].colorimetry;
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::response::{Curve, Method};

    #[test]
    fn linear_camera_merges_exactly_and_clipping_is_excluded() {
        // Linear response; a pixel at irradiance 0.3 and one at 3.0 seen at t = 1 and 0.1.
        let r = Response::uniform(Curve::Polynomial(vec![0.0, 1.0]), Method::Given);
        let code = |x: f64| ((x.min(1.0)) * 255.0).round() as u16;
        let f0 = Frame::from_codes(
            "a",
            2,
            1,
            256,
            vec![code(0.03); 3]
                .into_iter()
                .chain(vec![code(0.3); 3])
                .collect(),
            0.1,
        )
        .unwrap();
        let f1 = Frame::from_codes(
            "b",
            2,
            1,
            256,
            vec![code(0.3); 3]
                .into_iter()
                .chain(vec![code(3.0); 3])
                .collect(),
            1.0,
        )
        .unwrap();
        let img = merge(
            &[f0.clone(), f1.clone()],
            &[(0, 0), (0, 0)],
            &r,
            &[0.1, 1.0],
        )
        .unwrap();
        let d = img.data();
        assert!((d[0] - 0.3).abs() < 0.01, "{}", d[0]);
        // The clipped long exposure is left out: 3.0 from the short one alone.
        assert!((d[3] - 3.0).abs() < 0.02, "{}", d[3]);
        // Everything clipped: refused.
        let c = Frame::from_codes("c", 2, 1, 256, vec![255; 6], 0.1).unwrap();
        let c2 = Frame::from_codes("d", 2, 1, 256, vec![255; 6], 1.0).unwrap();
        assert!(merge(&[c, c2], &[(0, 0), (0, 0)], &r, &[0.1, 1.0]).is_err());
    }
}
