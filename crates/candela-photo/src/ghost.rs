//! Ghost removal for hand-held sets with moving people, leaves or cars: regions where
//! the aligned exposures disagree more than noise allows are filled from one
//! well-exposed frame, as Photosphere does (Ward's "ghost removal" in the seed's HDR
//! photography pipeline; the variance criterion of Reinhard, Ward, Pattanaik and Debevec,
//! "High Dynamic Range Imaging", 2005, §4.7).
//!
//! Per pixel, every unclipped exposure gives an irradiance estimate `X_q = f(M_q)/t_q`;
//! the weighted standard deviation of `ln X_q` (merge weights) above `threshold` marks
//! the pixel. Specks smaller than `min_pixels` are dropped (noise, JPEG ringing), the
//! remaining marks grown by `grow` pixels, split into 4-connected regions, and
//! each region is taken from the single frame with the most unclipped pixels in it (the
//! longest such exposure on ties), so a moving object appears once, sharp.

use candela_image::Image;
use rayon::prelude::*;

use crate::error::Result;
use crate::frame::Frame;
use crate::merge::{Tables, View};
use crate::response::Response;

/// Options of [`deghost`].
#[derive(Debug, Clone, Copy)]
pub struct GhostOptions {
    /// Standard deviation of ln X across exposures that marks a ghost pixel.
    pub threshold: f64,
    /// Dilation of the marks, pixels.
    pub grow: usize,
    /// Marked regions smaller than this (before dilation) are noise or compression
    /// artefacts and are left alone.
    pub min_pixels: usize,
}

impl Default for GhostOptions {
    fn default() -> Self {
        GhostOptions {
            threshold: 0.2,
            grow: 3,
            min_pixels: 20,
        }
    }
}

/// What [`deghost`] did.
#[derive(Debug, Clone, Default)]
pub struct GhostReport {
    /// Number of regions replaced.
    pub regions: usize,
    /// Pixels replaced.
    pub pixels: usize,
}

/// Detect ghost regions and replace them in `merged` (the output of
/// [`crate::merge::merge`] for the same frames and exposures).
pub fn deghost(
    merged: &mut Image,
    frames: &[Frame],
    shifts: &[(i32, i32)],
    response: &Response,
    exposures: &[f64],
    opts: &GhostOptions,
) -> Result<GhostReport> {
    if frames.is_empty()
        || shifts.len() != frames.len()
        || exposures.len() != frames.len()
        || frames.iter().any(|f| f.levels != frames[0].levels)
        || merged.width() != frames[0].width
        || merged.height() != frames[0].height
        || merged.channels() != candela_image::Channels::Rgb
    {
        return Err(crate::error::PhotoError::Set(
            "deghosting needs the merged RGB image and its frames (same size and depth)".into(),
        ));
    }
    let tables = Tables::new(response, frames[0].levels);
    let (w, h) = (frames[0].width as i64, frames[0].height as i64);
    let view = View { shifts, w, h };
    let mut mask = vec![0u8; (w * h) as usize];
    mask.par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..w {
                let mut worst = 0f64;
                for c in 0..3 {
                    let (mut sw, mut s1, mut s2, mut n) = (0f64, 0f64, 0f64, 0);
                    for q in 0..frames.len() {
                        let Some(i) = view.index(q, x, y as i64) else {
                            continue;
                        };
                        let code = frames[q].codes.get(i + c) as usize;
                        let wt = tables.weight[c][code] as f64 * exposures[q] * exposures[q];
                        let lin = tables.lin[c][code] as f64;
                        // Code 0 is a bound, not an estimate: it cannot disagree.
                        if code == 0 || wt <= 0.0 || lin <= 0.0 {
                            continue;
                        }
                        let l = (lin / exposures[q]).ln();
                        sw += wt;
                        s1 += wt * l;
                        s2 += wt * l * l;
                        n += 1;
                    }
                    if n >= 2 {
                        let mean = s1 / sw;
                        let var = (s2 / sw - mean * mean).max(0.0);
                        worst = worst.max(var.sqrt());
                    }
                }
                row[x as usize] = (worst > opts.threshold) as u8;
            }
        });
    let (raw, n_raw) = label(&mask, w as usize, h as usize);
    let mut sizes = vec![0usize; n_raw + 1];
    for &l in &raw {
        sizes[l as usize] += 1;
    }
    for (m, &l) in mask.iter_mut().zip(&raw) {
        if l != 0 && sizes[l as usize] < opts.min_pixels {
            *m = 0;
        }
    }
    let mask = dilate(&mask, w as usize, h as usize, opts.grow);
    let (labels, count) = label(&mask, w as usize, h as usize);
    if count == 0 {
        return Ok(GhostReport::default());
    }
    // Per region and frame: unclipped pixels.
    let nf = frames.len();
    let mut good = vec![0u64; count * nf];
    for (p, &l) in labels.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let (x, y) = ((p as i64) % w, (p as i64) / w);
        for q in 0..nf {
            if let Some(i) = view.index(q, x, y) {
                if (0..3).all(|c| {
                    let code = frames[q].codes.get(i + c) as usize;
                    code > 0 && tables.weight[c][code] > 0.0
                }) {
                    good[(l as usize - 1) * nf + q] += 1;
                }
            }
        }
    }
    let chosen: Vec<usize> = (0..count)
        .map(|r| {
            let g = &good[r * nf..(r + 1) * nf];
            let best = *g.iter().max().unwrap_or(&0);
            // Longest exposure among the best (within 2 %): least noise.
            (0..nf)
                .rev()
                .find(|&q| g[q] as f64 >= best as f64 * 0.98)
                .unwrap_or(nf / 2)
        })
        .collect();
    let max = frames[0].max_code() as usize;
    let data = merged.data_mut();
    let mut pixels = 0;
    for (p, &l) in labels.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let q = chosen[l as usize - 1];
        let (x, y) = ((p as i64) % w, (p as i64) / w);
        let Some(i) = view.index(q, x, y) else {
            continue;
        };
        for c in 0..3 {
            let code = frames[q].codes.get(i + c) as usize;
            // A clipped code keeps the merged value when that is brighter.
            let v = tables.lin[c][code] as f64 / exposures[q];
            if code >= max && (data[p * 3 + c] as f64) > v {
                continue;
            }
            data[p * 3 + c] = v as f32;
        }
        pixels += 1;
    }
    Ok(GhostReport {
        regions: count,
        pixels,
    })
}

/// Square dilation by `r` pixels (separable).
fn dilate(mask: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    if r == 0 {
        return mask.to_vec();
    }
    let mut tmp = vec![0u8; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let src = &mask[y * w..(y + 1) * w];
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
            row[x] = src[a..=b].iter().copied().max().unwrap_or(0);
        }
    });
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
        for (x, v) in row.iter_mut().enumerate() {
            *v = (a..=b).any(|yy| tmp[yy * w + x] != 0) as u8;
        }
    });
    out
}

/// 4-connected components of a mask: labels 1..=count (0 outside), by flood fill with an
/// explicit stack.
fn label(mask: &[u8], w: usize, h: usize) -> (Vec<u32>, usize) {
    let mut labels = vec![0u32; w * h];
    let mut count = 0u32;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if mask[start] == 0 || labels[start] != 0 {
            continue;
        }
        count += 1;
        labels[start] = count;
        stack.push(start);
        while let Some(p) = stack.pop() {
            let (x, y) = (p % w, p / w);
            let mut visit = |n: usize| {
                if mask[n] != 0 && labels[n] == 0 {
                    labels[n] = count;
                    stack.push(n);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < w {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - w);
            }
            if y + 1 < h {
                visit(p + w);
            }
        }
    }
    (labels, count as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_and_dilation() {
        let m = [1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 0];
        let (l, n) = label(&m, 4, 3);
        assert_eq!(n, 2);
        assert_eq!(l[0], l[4]);
        assert_ne!(l[0], l[3]);
        let d = dilate(&[0, 0, 0, 0, 1, 0, 0, 0, 0], 3, 3, 1);
        assert!(d.iter().all(|&v| v == 1));
    }
}
