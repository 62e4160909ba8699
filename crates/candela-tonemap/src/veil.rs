//! Veiling glare (seed App. F §5.1): light scattered in the eye from every other
//! direction, after Holladay and Moon & Spencer (Eq. 8), computed over the foveal
//! samples (Eq. 9) with the fast weight of Eq. 10, `cos θ / (2 − 2 cos θ)` in place of
//! `cos θ / θ²`, then added to the picture (Eq. 11) and to the adaptation samples
//! (Eq. 12).
//!
//! The direct sum costs O(n²) in the number of foveal samples; above
//! [`DIRECT_SUM_LIMIT`] samples (very wide views) the sum is done as a convolution by
//! FFT with the weight taken as a function of the angular distance on the foveal grid
//! (1° per sample), which is exact for angular fisheyes and close for others.

use rayon::prelude::*;
use rustfft::{num_complex::Complex, FftPlanner};

use crate::foveal::{FovealImage, FOVEAL_DIAMETER};

/// The share of adaptation due to the periphery in the paper (Eq. 8: 1 − 0.913).
pub const PAPER_VEIL_SHARE: f64 = 0.087;
/// Radiance pcond's share (`VADAPT`).
pub const RADIANCE_VEIL_SHARE: f64 = 0.08;
/// Foveal sample count above which the FFT path is used.
pub const DIRECT_SUM_LIMIT: usize = 40_000;

/// Eq. 10 weight for the cosine of the angle between two samples (0 behind).
fn weight(cos: f64) -> f64 {
    if cos <= 1e-6 {
        0.0
    } else {
        0.5 * cos / (1.0 - cos)
    }
}

/// Lanes of the direct sum.
const LANES: usize = 8;
/// [`LANES`] samples: direction x, y, z and colour r, g, b.
type SampleBlock = [[f32; LANES]; 6];

/// Per-lane running sums `Σ w L` (three channels) and `Σ w`.
type LaneSums = [[f32; LANES]; 4];

candela_image::cpu_dispatch! {
    /// Eq. 9's sums for the pairs of the sample in direction `d` with colour `l` and the
    /// samples of `blocks`, from lane `first` of the first block on: `Σ wj Lj` (three
    /// channels) and `Σ wj` for the sample, returned, and `w Lj`-like terms for the
    /// others, `w · l` and `w`, added to `others` (one per block). Eq. 10's weight is
    /// written through the chord, `1 − cos θ = |d − dj|² / 2`, so that it stays
    /// accurate in f32 between close samples: `w = cos θ / |d − dj|²`, the same for
    /// both samples of a pair. The sample itself (distance 0; distinct samples are over
    /// half a degree apart) and those behind are left out without a branch.
    fn pair_sums(
        d: [f32; 3],
        l: [f32; 3],
        first: usize,
        blocks: &[SampleBlock],
        others: &mut [LaneSums]
    ) -> [f64; 4] {
        #[inline(always)]
        fn block(
            d: [f32; 3],
            l: [f32; 3],
            from: usize,
            blk: &SampleBlock,
            acc: &mut LaneSums,
            other: &mut LaneSums,
        ) {
            for k in 0..LANES {
                let (dx, dy, dz) = (d[0] - blk[0][k], d[1] - blk[1][k], d[2] - blk[2][k]);
                let chord2 = dx * dx + dy * dy + dz * dz;
                let cos = d[0] * blk[0][k] + d[1] * blk[1][k] + d[2] * blk[2][k];
                let w = if cos > 1e-6 && chord2 > 2e-9 && k >= from {
                    cos / chord2
                } else {
                    0.0
                };
                acc[0][k] += w * blk[3][k];
                acc[1][k] += w * blk[4][k];
                acc[2][k] += w * blk[5][k];
                acc[3][k] += w;
                other[0][k] += w * l[0];
                other[1][k] += w * l[1];
                other[2][k] += w * l[2];
                other[3][k] += w;
            }
        }
        let mut acc = [[0.0f32; LANES]; 4];
        let mut pairs = blocks.iter().zip(others.iter_mut());
        if let Some((blk, other)) = pairs.next() {
            block(d, l, first, blk, &mut acc, other);
        }
        for (blk, other) in pairs {
            block(d, l, 0, blk, &mut acc, other);
        }
        acc.map(|a| a.iter().map(|&v| v as f64).sum::<f64>())
    }
}

/// Veil image: Eq. 9 at every foveal sample, `share · Σ Lj wij / Σ wij` over j ≠ i.
pub fn compute(fov: &FovealImage, dirs: &[[f64; 3]], share: f64) -> FovealImage {
    let n = fov.width * fov.height;
    let data = if n > DIRECT_SUM_LIMIT {
        by_fft(fov, share)
    } else {
        direct(fov, dirs, share)
    };
    FovealImage {
        width: fov.width,
        height: fov.height,
        data,
    }
}

/// The direct sum of [`compute`]. Each pair is weighed once (the weight is symmetric)
/// and its terms go to both samples: sample i takes the samples after it as lanes of a
/// block, and adds its own terms to theirs. The samples are split into a fixed number
/// of ranges of equal work (the later a sample, the fewer pairs it starts), summed in
/// parallel, each with its own sums for the later samples, and those are added up in
/// order, so that the result does not depend on the threads.
fn direct(fov: &FovealImage, dirs: &[[f64; 3]], share: f64) -> Vec<[f32; 3]> {
    let n = fov.width * fov.height;
    // Structure of arrays padded to whole lanes, in f32, with one accumulator per lane,
    // so that the inner loop vectorises (a single running sum would force the
    // additions into sequence). Padding lanes have zero direction, so zero weight.
    let blocks: Vec<SampleBlock> = (0..n.div_ceil(LANES))
        .map(|b| {
            let mut blk = [[0.0f32; LANES]; 6];
            for (l, j) in (b * LANES..((b + 1) * LANES).min(n)).enumerate() {
                for k in 0..3 {
                    blk[k][l] = dirs[j][k] as f32;
                    blk[3 + k][l] = fov.data[j][k];
                }
            }
            blk
        })
        .collect();
    const RANGES: usize = 16;
    let bounds: Vec<usize> = (0..=RANGES)
        .map(|k| {
            let left = (1.0 - k as f64 / RANGES as f64).max(0.0).sqrt();
            ((n as f64 * (1.0 - left)).round() as usize).min(n)
        })
        .collect();
    let parts: Vec<(Vec<[f64; 4]>, Vec<LaneSums>)> = bounds
        .par_windows(2)
        .map(|r| {
            let mut others = vec![[[0.0f32; LANES]; 4]; blocks.len()];
            let own = (r[0]..r[1])
                .map(|i| {
                    let (b, first) = (i / LANES, i % LANES + 1);
                    let di = dirs[i].map(|v| v as f32);
                    pair_sums(di, fov.data[i], first, &blocks[b..], &mut others[b..])
                })
                .collect();
            (own, others)
        })
        .collect();
    let mut sums: Vec<[f64; 4]> = parts
        .iter()
        .flat_map(|(own, _)| own.iter().copied())
        .collect();
    for (_, others) in &parts {
        for (i, s) in sums.iter_mut().enumerate() {
            let lanes = &others[i / LANES];
            for c in 0..4 {
                s[c] += lanes[c][i % LANES] as f64;
            }
        }
    }
    sums.iter()
        .map(|&[s0, s1, s2, wsum]| {
            if wsum > 1e-6 {
                let k = share / wsum;
                [(s0 * k) as f32, (s1 * k) as f32, (s2 * k) as f32]
            } else {
                [s0 as f32, s1 as f32, s2 as f32]
            }
        })
        .collect()
}

/// Eq. 12: adaptation samples `(1 − share) L + Lv`.
pub fn add_to_samples(fov: &mut FovealImage, veil: &FovealImage, share: f64) {
    let k = (1.0 - share) as f32;
    for (p, v) in fov.data.iter_mut().zip(&veil.data) {
        for c in 0..3 {
            p[c] = k * p[c] + v[c];
        }
    }
}

/// Bilinear position of picture row/column `i` of `n` on a foveal axis of `m` samples:
/// (lower sample, fraction), extrapolating at the picture edges as pcond does.
pub fn foveal_coordinate(i: usize, n: usize, m: usize) -> (usize, f64) {
    let t = (i as f64 + 0.5) / n as f64 * m as f64 - 0.5;
    let mut k = t as i64; // truncation toward zero, like C
    while k >= m as i64 - 1 {
        k -= 1;
    }
    let k = k.max(0);
    (k as usize, t - k as f64)
}

/// Horizontal interpolation positions for [`row_planes`]: for each picture column the
/// fraction toward the next foveal sample, and the runs of columns that lie between the
/// same two samples (lower sample, first column, end column).
#[derive(Debug, Clone)]
pub struct RowPositions {
    fractions: Vec<f32>,
    runs: Vec<(usize, usize, usize)>,
}

/// [`RowPositions`] of a picture `width` pixels wide over `veil`.
pub fn row_positions(width: usize, veil: &FovealImage) -> RowPositions {
    let mut fractions = Vec::with_capacity(width);
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    for x in 0..width {
        let (k, f) = foveal_coordinate(x, width, veil.width);
        fractions.push(f as f32);
        match runs.last_mut() {
            Some(run) if run.0 == k => run.2 = x + 1,
            _ => runs.push((k, x, x + 1)),
        }
    }
    RowPositions { fractions, runs }
}

/// Eq. 11's veil `Lv` along picture row `y`, interpolated bilinearly between the four
/// nearest foveal samples in f32, into three planes (R, G, B) of the picture's width:
/// the foveal rows are interpolated once, then each run of columns between the same two
/// samples in a loop that vectorises. `line` is scratch space.
#[inline(always)]
pub fn row_planes(
    y: usize,
    height: usize,
    veil: &FovealImage,
    positions: &RowPositions,
    line: &mut Vec<[f32; 3]>,
    out: &mut [Vec<f32>; 3],
) {
    let (vy, dy) = foveal_coordinate(y, height, veil.height);
    line.clear();
    line.extend((0..veil.width).map(|vx| {
        let a = veil.data[vy * veil.width + vx];
        let b = veil.data[(vy + 1) * veil.width + vx];
        std::array::from_fn(|c| ((1.0 - dy) * a[c] as f64 + dy * b[c] as f64) as f32)
    }));
    let width = positions.fractions.len();
    for (c, plane) in out.iter_mut().enumerate() {
        plane.resize(width, 0.0);
        for &(k, start, end) in &positions.runs {
            let (lo, hi) = (line[k][c], line[k + 1][c]);
            for (v, &dx) in plane[start..end]
                .iter_mut()
                .zip(&positions.fractions[start..end])
            {
                *v = (1.0 - dx) * lo + dx * hi;
            }
        }
    }
}

/// The veil sum as a 2-D convolution on the foveal grid (zero padded), with weights
/// from the angular distance `|Δ| · 1°` and the normalisation `Σ w` convolved the same
/// way over the samples that exist.
fn by_fft(fov: &FovealImage, share: f64) -> Vec<[f32; 3]> {
    let (w, h) = (fov.width, fov.height);
    let (pw, ph) = ((2 * w).next_power_of_two(), (2 * h).next_power_of_two());
    let mut planner = FftPlanner::<f64>::new();
    let fwd_row = planner.plan_fft_forward(pw);
    let fwd_col = planner.plan_fft_forward(ph);
    let inv_row = planner.plan_fft_inverse(pw);
    let inv_col = planner.plan_fft_inverse(ph);
    let fft2 = |buf: &mut Vec<Complex<f64>>, inverse: bool| {
        let (r, c) = if inverse {
            (&inv_row, &inv_col)
        } else {
            (&fwd_row, &fwd_col)
        };
        buf.par_chunks_mut(pw).for_each(|row| r.process(row));
        let mut col = vec![Complex::new(0.0, 0.0); ph];
        for x in 0..pw {
            for y in 0..ph {
                col[y] = buf[y * pw + x];
            }
            c.process(&mut col);
            for y in 0..ph {
                buf[y * pw + x] = col[y];
            }
        }
    };
    // Kernel, wrapped: offset (dx, dy) at index (dx mod pw, dy mod ph).
    let mut kernel = vec![Complex::new(0.0, 0.0); pw * ph];
    for dy in -(h as i64 - 1)..=(h as i64 - 1) {
        for dx in -(w as i64 - 1)..=(w as i64 - 1) {
            if dx == 0 && dy == 0 {
                continue;
            }
            let theta = ((dx * dx + dy * dy) as f64).sqrt() * FOVEAL_DIAMETER;
            let kx = dx.rem_euclid(pw as i64) as usize;
            let ky = dy.rem_euclid(ph as i64) as usize;
            kernel[ky * pw + kx] = Complex::new(weight(theta.cos()), 0.0);
        }
    }
    fft2(&mut kernel, false);
    let convolve = |values: &dyn Fn(usize) -> f64| -> Vec<f64> {
        let mut buf = vec![Complex::new(0.0, 0.0); pw * ph];
        for y in 0..h {
            for x in 0..w {
                buf[y * pw + x] = Complex::new(values(y * w + x), 0.0);
            }
        }
        fft2(&mut buf, false);
        for (b, k) in buf.iter_mut().zip(&kernel) {
            *b *= k;
        }
        fft2(&mut buf, true);
        let norm = (pw * ph) as f64;
        let mut out = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                out[y * w + x] = buf[y * pw + x].re / norm;
            }
        }
        out
    };
    let wsum = convolve(&|_| 1.0);
    let chans: Vec<Vec<f64>> = (0..3)
        .map(|c| convolve(&|i| fov.data[i][c] as f64))
        .collect();
    (0..w * h)
        .map(|i| {
            let k = if wsum[i] > 1e-6 { share / wsum[i] } else { 0.0 };
            [
                (chans[0][i] * k).max(0.0) as f32,
                (chans[1][i] * k).max(0.0) as f32,
                (chans[2][i] * k).max(0.0) as f32,
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foveal::sample_directions;
    use candela_image::View;

    fn scene(w: usize, h: usize) -> FovealImage {
        let mut data = vec![[1.0f32; 3]; w * h];
        data[(h / 2) * w + w / 2] = [1000.0; 3]; // one glare source
        FovealImage {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn uniform_field_veil_is_the_share() {
        let v = View {
            horiz: 50.0,
            vert: 30.0,
            ..View::default()
        };
        let p = v.projection().unwrap();
        let fov = FovealImage {
            width: 20,
            height: 12,
            data: vec![[2.0; 3]; 240],
        };
        let veil = compute(&fov, &sample_directions(&p, 20, 12), PAPER_VEIL_SHARE);
        for s in &veil.data {
            assert!((s[0] as f64 - 2.0 * PAPER_VEIL_SHARE).abs() < 1e-5);
        }
        // Eq. 12 then leaves a uniform field unchanged: 0.913 L + 0.087 L.
        let mut f = fov.clone();
        add_to_samples(&mut f, &veil, PAPER_VEIL_SHARE);
        assert!(f.data.iter().all(|s| (s[0] - 2.0).abs() < 1e-5));
    }

    #[test]
    fn veil_falls_off_away_from_a_source() {
        let v = View {
            horiz: 60.0,
            vert: 40.0,
            ..View::default()
        };
        let p = v.projection().unwrap();
        let fov = scene(41, 27);
        let veil = compute(&fov, &sample_directions(&p, 41, 27), PAPER_VEIL_SHARE);
        let at = |x: usize| veil.data[13 * 41 + x][0];
        assert!(at(21) > at(23) && at(23) > at(27) && at(27) > at(35));
        // By Eq. 10 the weight ratio between 1 and 2 samples away is ~4 (1/θ²).
        let near = at(21) - at(40);
        let far = at(22) - at(40);
        assert!((near / far - 4.0).abs() < 0.3, "{}", near / far);
    }

    #[test]
    fn direct_sum_equals_eq_9_pair_by_pair() {
        // 37 x 23 samples (not whole lanes, not whole ranges) of a wide view, colours
        // varying over four decades, against Eq. 9 and 10 summed in f64.
        let v = View {
            horiz: 100.0,
            vert: 70.0,
            ..View::default()
        };
        let p = v.projection().unwrap();
        let (w, h) = (37, 23);
        let dirs = sample_directions(&p, w, h);
        let data: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                let l = 10f32.powf((i * 7919 % 1000) as f32 / 250.0);
                [l, 0.5 * l, 0.1 * l + 1.0]
            })
            .collect();
        let fov = FovealImage {
            width: w,
            height: h,
            data,
        };
        let veil = compute(&fov, &dirs, RADIANCE_VEIL_SHARE);
        let mut worst = 0f64;
        for i in 0..w * h {
            let mut sums = [0f64; 4];
            for j in (0..w * h).filter(|&j| j != i) {
                let cos: f64 = (0..3).map(|k| dirs[i][k] * dirs[j][k]).sum();
                let wt = weight(cos);
                for (s, &l) in sums.iter_mut().zip(&fov.data[j]) {
                    *s += wt * l as f64;
                }
                sums[3] += wt;
            }
            for c in 0..3 {
                let want = RADIANCE_VEIL_SHARE * sums[c] / sums[3];
                worst = worst.max((veil.data[i][c] as f64 - want).abs() / want);
            }
        }
        assert!(worst < 1e-4, "worst relative difference {worst:e}");
    }

    #[test]
    fn fft_path_agrees_with_the_direct_sum_on_an_angular_fisheye() {
        let v = View {
            kind: candela_image::ViewType::Angular,
            horiz: 60.0,
            vert: 60.0,
            ..View::default()
        };
        let p = v.projection().unwrap();
        let (w, h) = crate::foveal::foveal_size(&p);
        let fov = scene(w, h);
        let direct = compute(&fov, &sample_directions(&p, w, h), PAPER_VEIL_SHARE);
        let fft = by_fft(&fov, PAPER_VEIL_SHARE);
        let mut worst: f64 = 0.0;
        for (a, b) in direct.data.iter().zip(&fft) {
            worst = worst.max(((a[0] - b[0]) / a[0]).abs() as f64);
        }
        assert!(worst < 0.05, "worst relative difference {worst}");
    }

    #[test]
    fn edge_coordinates_extrapolate_like_pcond() {
        assert_eq!(foveal_coordinate(0, 100, 10).0, 0);
        let (k, f) = foveal_coordinate(0, 100, 10);
        assert!(k == 0 && f < 0.0);
        let (k, f) = foveal_coordinate(99, 100, 10);
        assert!(k == 8 && f > 1.0);
    }
}
