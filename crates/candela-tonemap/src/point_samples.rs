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
    let n = n.min(width * height);
    let mut out = vec![0.0f32; n];
    let mut left = n;
    let mut pixels_left = (width * height) as f64;
    let mut row = 0usize;
    let mut x = 0usize; // pixels not yet passed in the current row (counting down)
    while left > 0 {
        if x == 0 {
            if row >= height {
                break;
            }
            x = width;
            row += 1;
        }
        let r = rng.next_f64();
        let mut skip = 0usize;
        let mut cum = 0.0f64;
        loop {
            cum += (1.0 - cum) * left as f64 / (pixels_left - skip as f64);
            if cum >= r {
                break;
            }
            skip += 1;
        }
        skip += 1;
        if x < skip {
            pixels_left -= x as f64;
            x = 0;
            continue;
        }
        x -= skip;
        let i = ((row - 1) * width + x) * 3;
        left -= 1;
        out[left] = luminance([rgb[i], rgb[i + 1], rgb[i + 2]]) as f32;
        pixels_left -= skip as f64;
    }
    out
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
}
