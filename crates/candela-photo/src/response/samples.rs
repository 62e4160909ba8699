//! Sample pixels for response recovery, as Debevec and Malik 1997 (§2.1) recommend:
//! pixels from smooth regions (low local contrast, so small misalignment and noise
//! matter little), whose codes grow with exposure (moving things are left out), spread
//! over the irradiance range (stratified over 64 bins of a rough log-irradiance
//! estimate, taken in turn).

use rayon::prelude::*;

use crate::error::{PhotoError, Result};
use crate::frame::Frame;

/// Sample pixels for response recovery: `codes[s * frames + q]` is channel `c`'s code of
/// sample `s` in frame `q` (frames sorted darkest first).
#[derive(Debug, Clone)]
pub struct Samples {
    /// Number of frames.
    pub frames: usize,
    /// Codes per channel, sample-major.
    pub codes: [Vec<u16>; 3],
    /// Positions (reference frame coordinates).
    pub positions: Vec<(u32, u32)>,
}

impl Samples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Keep every k-th sample so at most `n` remain.
    pub(crate) fn thin(&self, n: usize) -> Samples {
        let k = self.len().div_ceil(n.max(1)).max(1);
        let keep: Vec<usize> = (0..self.len()).step_by(k).collect();
        self.subset(&keep)
    }

    /// The samples with the given indices.
    pub(crate) fn subset(&self, keep: &[usize]) -> Samples {
        let f = self.frames;
        Samples {
            frames: f,
            codes: self.codes.clone().map(|c| {
                keep.iter()
                    .flat_map(|&s| c[s * f..(s + 1) * f].iter().copied())
                    .collect()
            }),
            positions: keep.iter().map(|&s| self.positions[s]).collect(),
        }
    }
}

/// Choose up to `count` sample pixels (see the module notes). `shifts[q]` is frame `q`'s
/// offset from alignment: frame `q` shows reference pixel `(x, y)` at `(x − dx, y − dy)`.
pub fn select_samples(frames: &[Frame], shifts: &[(i32, i32)], count: usize) -> Result<Samples> {
    let nf = frames.len();
    let (w, h) = (frames[0].width as i64, frames[0].height as i64);
    let reference = nf / 2;
    let max = frames[0].max_code() as f64;
    let margin = shifts
        .iter()
        .map(|s| s.0.abs().max(s.1.abs()) as i64)
        .max()
        .unwrap_or(0)
        + 2;
    let candidates_wanted = (count * 20).max(2000) as f64;
    let area = ((w - 2 * margin).max(1) * (h - 2 * margin).max(1)) as f64;
    let step = ((area / candidates_wanted).sqrt().floor() as i64).max(1);
    let ys: Vec<i64> = (margin..h - margin).step_by(step as usize).collect();
    let code_at = |q: usize, x: i64, y: i64, c: usize| -> u16 {
        let f = &frames[q];
        let (sx, sy) = (x - shifts[q].0 as i64, y - shifts[q].1 as i64);
        f.codes.get(((sy * w + sx) * 3) as usize + c)
    };
    // (contrast, log irradiance estimate, x, y)
    let mut cands: Vec<(f32, f32, u32, u32)> = ys
        .par_iter()
        .flat_map_iter(|&y| {
            (margin..w - margin)
                .step_by(step as usize)
                .filter_map(move |x| {
                    // Local contrast in the reference frame, all channels.
                    let mut contrast = 0f64;
                    for c in 0..3 {
                        let v = code_at(reference, x, y, c) as f64;
                        for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                            let n = code_at(reference, x + dx, y + dy, c) as f64;
                            contrast = contrast.max((n - v).abs() / max);
                        }
                    }
                    // Codes must grow with exposure (tolerance for noise and JPEG).
                    let mut useful = 0;
                    let mut best = (0usize, 0f64);
                    for c in 0..3 {
                        let mut prev = 0f64;
                        for q in 0..nf {
                            let v = code_at(q, x, y, c) as f64 / max;
                            if v + 0.04 < prev {
                                return None;
                            }
                            prev = prev.max(v);
                            if c == 1 && v > 0.02 && v < 0.95 {
                                useful += 1;
                                if (v - 0.5).abs() < (best.1 - 0.5).abs() || best.1 == 0.0 {
                                    best = (q, v);
                                }
                            }
                        }
                    }
                    if useful < 2 {
                        return None;
                    }
                    // Rough log irradiance (gamma 2.2 guess) for stratification.
                    let e = (best.1.powf(2.2) / frames[best.0].exposure.max(1e-30)).ln();
                    Some((contrast as f32, e as f32, x as u32, y as u32))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    if cands.len() < 8 {
        return Err(PhotoError::Response(format!(
            "only {} usable sample pixels (the exposures overlap too little, or the scene moves)",
            cands.len()
        )));
    }
    // Keep the smoother 60 %.
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    cands.truncate((cands.len() * 6 / 10).max(8));
    // Stratify by irradiance: round robin over 64 bins.
    let (lo, hi) = cands
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), c| (l.min(c.1), h.max(c.1)));
    let bins = 64usize;
    let mut binned: Vec<Vec<(u32, u32)>> = vec![Vec::new(); bins];
    for c in &cands {
        let b = (((c.1 - lo) / (hi - lo).max(1e-6)) * (bins as f32 - 1.0)) as usize;
        binned[b.min(bins - 1)].push((c.2, c.3));
    }
    let mut positions = Vec::with_capacity(count);
    let mut round = 0;
    while positions.len() < count {
        let mut any = false;
        for b in &binned {
            if let Some(&p) = b.get(round) {
                positions.push(p);
                any = true;
                if positions.len() == count {
                    break;
                }
            }
        }
        if !any {
            break;
        }
        round += 1;
    }
    let codes = [0, 1, 2].map(|c| {
        positions
            .iter()
            .flat_map(|&(x, y)| (0..nf).map(move |q| code_at(q, x as i64, y as i64, c)))
            .collect()
    });
    Ok(Samples {
        frames: nf,
        codes,
        positions,
    })
}
