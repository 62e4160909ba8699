//! Random single-pixel luminance samples for the adaptation histogram, as Radiance 6
//! pcond adds them (16 per foveal sample, spread over the picture in scan order). The
//! paper's histogram uses foveal samples only; these are used with the Radiance
//! constants, to reproduce pcond.
//!
//! The random numbers are `drand48` from the state glibc starts it in, so that the same
//! pixels are drawn as by pcond (which never seeds it); a hand-written generator
//! because the sequence itself must be `drand48`'s, which no maintained crate promises.
//! glibc starts from X = 0, not from the 0x1234ABCD330E that POSIX gives for
//! `srand48`'s default; the sequence of a pcond run, logged by interposing
//! `drand48`, begins 0xB / 2⁴⁸ (test below).

use std::sync::atomic::{AtomicBool, Ordering};

/// POSIX `drand48`: 48-bit linear congruential generator, a = 0x5DEECE66D, c = 0xB.
#[derive(Debug, Clone)]
pub struct Drand48 {
    state: u64,
}

impl Default for Drand48 {
    /// glibc's state before any `srand48` call: 0.
    fn default() -> Drand48 {
        Drand48 { state: 0 }
    }
}

impl Drand48 {
    /// Next value in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.state =
            (0x5_DEEC_E66D_u64.wrapping_mul(self.state).wrapping_add(0xB)) & ((1 << 48) - 1);
        self.state as f64 / (1u64 << 48) as f64
    }
}

/// Draw `n` pixels at random (without replacement, in scan order, each pixel equally
/// likely) from a `width` × `height` picture and return `luminance(pixel)` for each,
/// stored as f32 (last drawn first, as pcond stores them).
pub fn draw(
    rgb: &[f32],
    width: usize,
    height: usize,
    n: usize,
    rng: &mut Drand48,
    luminance: impl Fn([f32; 3]) -> f64,
) -> Vec<f32> {
    draw_with(rgb, width, height, n, rng, luminance, Skips::Fast, None)
}

/// [`draw`], given up (returning an empty list) as soon as `stop` is seen set: for a
/// draw made before it is known to be needed.
pub fn draw_unless(
    rgb: &[f32],
    width: usize,
    height: usize,
    n: usize,
    rng: &mut Drand48,
    luminance: impl Fn([f32; 3]) -> f64,
    stop: &AtomicBool,
) -> Vec<f32> {
    draw_with(
        rgb,
        width,
        height,
        n,
        rng,
        luminance,
        Skips::Fast,
        Some(stop),
    )
}

/// How the walk finds each skip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Skips {
    /// [`skip_count`].
    Fast,
    /// [`skip_exact`], to check [`skip_count`] against.
    #[cfg(test)]
    Exact,
}

/// [`draw`] with the skips found as `skips` says.
#[allow(clippy::too_many_arguments)]
fn draw_with(
    rgb: &[f32],
    width: usize,
    height: usize,
    n: usize,
    rng: &mut Drand48,
    luminance: impl Fn([f32; 3]) -> f64,
    skips: Skips,
    stop: Option<&AtomicBool>,
) -> Vec<f32> {
    let n = n.min(width * height);
    // Pixel indices first, luminances after: the walk then never waits on a scattered
    // read of the picture, and the reads, independent, overlap.
    let Some((picked, left)) = walk(width, height, n, rng, skips, stop) else {
        return Vec::new();
    };
    // Places the walk did not reach (it ran out of rows) stay 0, as in pcond.
    let mut out = vec![0.0f32; n];
    for (o, &i) in out[left..].iter_mut().zip(&picked[left..]) {
        *o = luminance([rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]]) as f32;
    }
    out
}

candela_image::cpu_dispatch! {
    /// The walk of [`draw`] over a `width` × `height` picture: the indices of the `n`
    /// drawn pixels, last drawn first, valid from the returned `left` on (0 unless the
    /// walk ran out of rows); `None` when `stop` was seen set.
    fn walk(
        width: usize,
        height: usize,
        n: usize,
        rng: &mut Drand48,
        skips: Skips,
        stop: Option<&AtomicBool>
    ) -> Option<(Vec<usize>, usize)> {
        let mut picked = vec![0usize; n];
        let mut left = n;
        let mut pixels_left = (width * height) as f64;
        let mut row = 0usize;
        let mut x = 0usize; // pixels not yet passed in the current row (counting down)
        while left > 0 {
            if x == 0 {
                if row >= height {
                    break;
                }
                if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    return None;
                }
                x = width;
                row += 1;
            }
            let r = rng.next_f64();
            let skip = match skips {
                Skips::Fast => skip_count(r, left as f64, pixels_left),
                #[cfg(test)]
                Skips::Exact => skip_exact(r, left as f64, pixels_left),
            } + 1;
            if x < skip {
                pixels_left -= x as f64;
                x = 0;
                continue;
            }
            x -= skip;
            left -= 1;
            picked[left] = (row - 1) * width + x;
            pixels_left -= skip as f64;
        }
        Some((picked, left))
    }
}

/// pcond's skip before the next drawn pixel, for uniform deviate `r` with `left` pixels
/// still to draw among `pixels`: the first `s` at which the running probability
/// `cum += (1 − cum) · left / (pixels − s)` (from `cum = 0`) reaches `r`, evaluated in
/// exactly this order of f64 operations.
fn skip_exact(r: f64, left: f64, pixels: f64) -> usize {
    let mut skip = 0usize;
    let mut cum = 0.0f64;
    loop {
        cum += (1.0 - cum) * left / (pixels - skip as f64);
        if cum >= r {
            return skip;
        }
        skip += 1;
    }
}

/// [`skip_exact`] found faster, with the same result. The loop's sum is one minus the
/// product `t = Π (1 − left / (pixels − j))`. Its factors do not depend on each other,
/// so blocks of 16 are multiplied out as `Π (dj − left) / Π dj` (`dj = pixels − j`,
/// exact integers) off the dependent chain, which keeps one multiplication per block;
/// only the block where `1 − t` reaches `r` is looked into step by step. The sum and
/// the product differ by rounding only: a step adds at most five units of 2⁻⁵³ to the
/// loop's error and, on average, at most three to the product's, which later steps do
/// not amplify (the factors are at most 1). Where `1 − t` is further than 16 units per
/// step from `r`, the comparison `cum >= r` of the exact loop (whose sum never
/// decreases) has the same outcome at every step, so its first crossing is found;
/// within that window (under 10⁻¹² wide for the usual skips) the exact loop is run.
#[inline(always)]
fn skip_count(r: f64, left: f64, pixels: f64) -> usize {
    const BLOCK: usize = 16;
    // 16 units of 2⁻⁵³ per step, counted from s + 2.
    const K: f64 = 8.0 * f64::EPSILON;
    let product = |v: &[f64; BLOCK]| {
        let eight = |o: usize| {
            ((v[o] * v[o + 1]) * (v[o + 2] * v[o + 3]))
                * ((v[o + 4] * v[o + 5]) * (v[o + 6] * v[o + 7]))
        };
        eight(0) * eight(8)
    };
    let mut t = 1.0f64;
    let mut base = 0usize;
    // pixels − base and base + 2, kept in f64.
    let (mut d0, mut steps) = (pixels, 2.0f64);
    loop {
        let d: [f64; BLOCK] = std::array::from_fn(|i| d0 - i as f64);
        let n: [f64; BLOCK] = std::array::from_fn(|i| d[i] - left);
        let t_end = t * (product(&n) / product(&d));
        // NaN (0 / 0: the block reaches the end of the picture) looks into the block,
        // whose steps stop at the last pixel (dj = left) before dj = 0.
        if !(1.0 - t_end < r - K * (steps + (BLOCK - 1) as f64)) {
            // The crossing may be in this block: each step's value from the running
            // products.
            let (mut pn, mut pd) = (1.0f64, 1.0f64);
            for i in 0..BLOCK {
                pn *= n[i];
                pd *= d[i];
                let cum = 1.0 - t * (pn / pd);
                let margin = K * (steps + i as f64);
                if cum >= r - margin {
                    return if cum >= r + margin {
                        base + i
                    } else {
                        skip_exact(r, left, pixels)
                    };
                }
            }
        }
        t = t_end;
        base += BLOCK;
        d0 -= BLOCK as f64;
        steps += BLOCK as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drand48_matches_an_unseeded_glibc_sequence() {
        // The first three values pcond drew (its drand48 calls logged under glibc).
        let mut r = Drand48::default();
        let a = r.next_f64();
        let b = r.next_f64();
        let c = r.next_f64();
        assert_eq!(a, 3.907985046680551e-14);
        assert_eq!(b, 0.000_985_394_674_650_308_4);
        assert!((c - 0.041_631_001_594_613_08).abs() < 1e-17, "{c}");
        // From POSIX's srand48 default state instead, the familiar 0.3965, 0.8405.
        let mut p = Drand48 {
            state: 0x1234_ABCD_330E,
        };
        assert!((p.next_f64() - 0.396_464_773_760_275).abs() < 1e-15);
        assert!((p.next_f64() - 0.840_485_369_411_425).abs() < 1e-15);
    }

    #[test]
    fn draws_the_requested_number_of_distinct_pixels() {
        let (w, h) = (37, 11);
        let rgb: Vec<f32> = (0..w * h).flat_map(|i| [i as f32, 0.0, 0.0]).collect();
        let mut rng = Drand48::default();
        let s = draw(&rgb, w, h, 100, &mut rng, |c| c[0] as f64);
        assert_eq!(s.len(), 100);
        let mut v: Vec<i64> = s.iter().map(|&x| x as i64).collect();
        v.sort();
        v.dedup();
        assert_eq!(v.len(), 100, "without replacement");
        // Spread over the picture: both halves are sampled.
        assert!(v.iter().any(|&i| i < (w * h / 2) as i64));
        assert!(v.iter().any(|&i| i >= (w * h / 2) as i64));
        // Asking for every pixel returns every pixel.
        let all = draw(&rgb, w, h, w * h, &mut rng, |c| c[0] as f64);
        let mut v: Vec<i64> = all.iter().map(|&x| x as i64).collect();
        v.sort();
        assert_eq!(v, (0..(w * h) as i64).collect::<Vec<_>>());
    }

    #[test]
    fn a_stopped_draw_gives_nothing_and_an_unstopped_one_all() {
        let (w, h) = (64, 32);
        let rgb: Vec<f32> = (0..w * h).flat_map(|i| [i as f32, 0.0, 0.0]).collect();
        let stop = AtomicBool::new(false);
        let (mut a, mut b) = (Drand48::default(), Drand48::default());
        let drawn = draw(&rgb, w, h, 300, &mut a, |c| c[0] as f64);
        assert_eq!(
            draw_unless(&rgb, w, h, 300, &mut b, |c| c[0] as f64, &stop),
            drawn
        );
        stop.store(true, Ordering::Relaxed);
        assert!(draw_unless(&rgb, w, h, 300, &mut b, |c| c[0] as f64, &stop).is_empty());
    }

    #[test]
    fn fast_skips_equal_the_exact_loop() {
        // Whole draws as pcond makes them, from sparse (one pixel in 300) to dense, the
        // generator state carried on as between pcond's two histograms.
        let mut rng = Drand48::default();
        for (w, h, n) in [
            (640, 480, 1024),
            (401, 333, 16 * 700),
            (97, 61, 5000),
            (50, 40, 2000),
        ] {
            let rgb: Vec<f32> = (0..w * h).flat_map(|i| [i as f32, 0.0, 0.0]).collect();
            let mut exact_rng = rng.clone();
            let fast = draw(&rgb, w, h, n, &mut rng, |c| c[0] as f64);
            let exact = draw_with(
                &rgb,
                w,
                h,
                n,
                &mut exact_rng,
                |c| c[0] as f64,
                Skips::Exact,
                None,
            );
            assert_eq!(fast, exact, "{w} x {h}, {n} pixels");
            assert_eq!(rng.next_f64(), exact_rng.next_f64());
        }
        // Deviates on and next to the crossing points of the loop, where only the exact
        // evaluation can tell (these take the fallback).
        let (left, pixels) = (37.0, 5000.0);
        let mut cum = 0.0f64;
        for s in 0..200 {
            cum += (1.0 - cum) * left / (pixels - s as f64);
            for r in [cum, cum.next_up(), cum.next_down()] {
                assert_eq!(
                    skip_count(r, left, pixels),
                    skip_exact(r, left, pixels),
                    "{s} {r}"
                );
            }
        }
        // The last possible pixel is reached when every other was skipped, and every
        // pixel is taken when all that are left must be drawn.
        for (r, left, pixels) in [
            (1.0 - 1e-15, 1.0, 10.0),
            (0.9, 5.0, 5.0),
            (0.999, 3.0, 13.0),
        ] {
            assert_eq!(
                skip_count(r, left, pixels),
                skip_exact(r, left, pixels),
                "{r} {left} {pixels}"
            );
        }
    }
}
