//! Low-discrepancy samples: the first two Sobol' dimensions, Owen-scrambled by hashing
//! and padded to any dimension count with independently scrambled and shuffled copies
//! (Burley 2020, "Practical hash-based Owen scrambling"). Every number depends only on
//! the pixel, the sample index and the dimension, so images do not depend on how the
//! work is split over threads.

/// Hash of 32 bits (Wellons' `lowbias32`).
#[inline]
pub fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// Combines two hashes.
#[inline]
pub fn hash_combine(a: u32, b: u32) -> u32 {
    hash32(
        a ^ b
            .wrapping_add(0x9e37_79b9)
            .wrapping_add(a << 6)
            .wrapping_add(a >> 2),
    )
}

/// The Laine–Karras permutation: an Owen scramble of bit-reversed input.
#[inline]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Nested uniform (Owen) scramble of a 32-bit fixed-point number.
#[inline]
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// Sobol' dimension 1 for each value of one byte of the index, per byte position:
/// the generator matrix applied bytewise (dimension 1's direction numbers are
/// v_k = v_{k-1} xor (v_{k-1} >> 1), v_0 = 2^31).
const SOBOL1_BYTES: [[u32; 256]; 4] = {
    let mut dirs = [0u32; 32];
    let mut v = 1u32 << 31;
    let mut k = 0;
    while k < 32 {
        dirs[k] = v;
        v ^= v >> 1;
        k += 1;
    }
    let mut t = [[0u32; 256]; 4];
    let mut byte = 0;
    while byte < 4 {
        let mut b = 0;
        while b < 256 {
            let mut y = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if b & (1 << bit) != 0 {
                    y ^= dirs[byte * 8 + bit];
                }
                bit += 1;
            }
            t[byte][b] = y;
            b += 1;
        }
        byte += 1;
    }
    t
};

/// Sobol' dimensions 0 and 1 of point `i`, as 32-bit fixed point.
#[inline]
pub fn sobol2(i: u32) -> (u32, u32) {
    let t = &SOBOL1_BYTES;
    let y = t[0][(i & 255) as usize]
        ^ t[1][((i >> 8) & 255) as usize]
        ^ t[2][((i >> 16) & 255) as usize]
        ^ t[3][(i >> 24) as usize];
    (i.reverse_bits(), y)
}

#[inline]
fn unit(x: u32) -> f32 {
    // 24 bits so that the result is strictly below 1 in f32.
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Samples for one pixel sample: call `next2`/`next1` in a fixed order per path.
#[derive(Debug, Clone)]
pub struct Sampler {
    seed: u32,
    index: u32,
    dim: u32,
}

impl Sampler {
    /// Sample `index` of the pixel with hash `pixel_seed`.
    #[inline]
    pub fn new(pixel_seed: u32, index: u32) -> Sampler {
        Sampler {
            seed: pixel_seed,
            index,
            dim: 0,
        }
    }

    /// The next two dimensions, in `[0, 1)²`.
    #[inline]
    pub fn next2(&mut self) -> (f32, f32) {
        let d = self.dim;
        self.dim += 1;
        let s = hash_combine(self.seed, d);
        let shuffled = owen_scramble(self.index, hash32(s ^ 0x5bd1_e995));
        let (x, y) = sobol2(shuffled);
        (
            unit(owen_scramble(x, hash32(s ^ 0x68e3_1da4))),
            unit(owen_scramble(y, hash32(s ^ 0xb529_7a4d))),
        )
    }

    /// The next dimension.
    #[inline]
    pub fn next1(&mut self) -> f32 {
        self.next2().0
    }
}

/// Seed of a pixel for a render seed.
#[inline]
pub fn pixel_seed(x: u32, y: u32, seed: u32) -> u32 {
    hash_combine(hash_combine(hash32(x), y), seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_tables_match_the_bitwise_generator() {
        for i in [0u32, 1, 2, 3, 255, 256, 1000, 65_537, 0xdead_beef, u32::MAX] {
            let mut y = 0u32;
            let mut v = 1u32 << 31;
            let mut a = i;
            while a != 0 {
                if a & 1 != 0 {
                    y ^= v;
                }
                a >>= 1;
                v ^= v >> 1;
            }
            assert_eq!(sobol2(i).1, y, "index {i}");
        }
    }

    #[test]
    fn sobol_pairs_are_stratified_in_elementary_intervals() {
        // The first 2^k points of (0, 1) have one point in each 2^a x 2^(k-a) box.
        let k = 6;
        for a in 0..=k {
            let mut seen = vec![false; 1 << k];
            for i in 0..(1u32 << k) {
                let (x, y) = sobol2(i);
                let top = |v: u32, bits: u32| {
                    if bits == 0 {
                        0
                    } else {
                        (v >> (32 - bits)) as usize
                    }
                };
                let (bx, by) = (top(x, a), top(y, k - a));
                let cell = (bx << (k - a)) | by;
                assert!(!seen[cell], "a={a}: two points in cell {cell}");
                seen[cell] = true;
            }
        }
    }

    #[test]
    fn scrambled_samples_keep_stratification_and_are_uniform() {
        let mut s_mean = 0.0;
        let n = 256;
        let mut cells = vec![0; 16];
        for i in 0..n {
            let mut s = Sampler::new(pixel_seed(3, 7, 1), i);
            s.next2();
            let (x, y) = s.next2();
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            s_mean += x as f64;
            cells[(x * 4.0) as usize * 4 + (y * 4.0) as usize] += 1;
        }
        assert!((s_mean / n as f64 - 0.5).abs() < 0.01);
        assert!(cells.iter().all(|&c| c == 16), "{cells:?}");
    }
}
