//! Daylight-coefficient time steps, as Radiance's `dctimestep` computes them with a
//! daylight-coefficient matrix and a sky matrix (`src/util/dctimestep.c`,
//! `cm_multiply()` in `cmatrix.c`): for every sensor s, time step t and colour component
//! c, `result[s, t, c] = Σ_p DC[s, p, c] · sky[p, t, c]` (p: the patches, ground first,
//! in gendaymtx's and `rfluxmtx`'s order).
//!
//! The coefficient matrix is what `rfluxmtx` or `rcontrib` write (read it with
//! [`crate::matrix::read_matrix`]); the sky matrix comes from
//! [`crate::sky_matrix::sky_matrix`] or a gendaymtx file. The product runs as a blocked
//! matrix multiplication per component: the sky is repacked once into blocks of 16 time
//! steps × all patches; each task (rayon, one per 64 sensors) walks these blocks and, for
//! every 4 sensors, keeps a 4 × 16 tile of double-precision sums while it walks the
//! patches, so no memory is allocated per element and the sums are in double precision
//! as in `cm_multiply()`. An AVX2 build
//! of the same loop is chosen at run time where the CPU has it (same arithmetic, no FMA,
//! so results do not depend on the CPU).

use rayon::prelude::*;

use crate::matrix::Matrix;
use crate::sky_matrix::{RGB_LUMINANCE, WHITE_EFFICACY};

/// Sensors per tile.
const SB: usize = 4;
/// Sensors per task.
const SUPER: usize = 64;
/// Time steps per tile.
const HB: usize = 16;

/// Why two matrices cannot be multiplied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimestepError {
    /// The coefficient matrix's columns are not the sky matrix's rows (dctimestep's
    /// "inner dimension mismatch").
    #[error(
        "coefficient matrix has {dc_cols} columns (patches) but the sky matrix has {sky_rows} rows"
    )]
    Patches {
        /// Columns of the coefficient matrix.
        dc_cols: usize,
        /// Rows of the sky matrix.
        sky_rows: usize,
    },
    /// Different numbers of components per element.
    #[error("coefficient matrix has {dc} components per element, the sky matrix {sky}")]
    Components {
        /// Components of the coefficient matrix.
        dc: usize,
        /// Components of the sky matrix.
        sky: usize,
    },
    /// Illuminance needs R, G, B.
    #[error("illuminance needs 3 components (R, G, B), the matrix has {0}")]
    NotRgb(usize),
    /// A [`Matrix`] whose data length does not match its sizes.
    #[error("matrix data length {len} does not match {rows} x {cols} x {comps}")]
    Shape {
        /// Values held.
        len: usize,
        /// Rows claimed.
        rows: usize,
        /// Columns claimed.
        cols: usize,
        /// Components claimed.
        comps: usize,
    },
}

fn check_shape(m: &Matrix) -> Result<(), TimestepError> {
    if m.rows
        .checked_mul(m.cols)
        .and_then(|v| v.checked_mul(m.comps))
        != Some(m.data.len())
    {
        return Err(TimestepError::Shape {
            len: m.data.len(),
            rows: m.rows,
            cols: m.cols,
            comps: m.comps,
        });
    }
    Ok(())
}

/// B (K × H) packed as blocks of HB columns: block b holds, for k = 0..K, the values
/// B[k][b·HB .. b·HB + HB] (zero past H).
struct Packed {
    k: usize,
    blocks: usize,
    data: Vec<f32>,
}

impl Packed {
    /// Packs `value(k, h)` for k < `k`, h < `h`.
    fn new(k: usize, h: usize, value: impl Fn(usize, usize) -> f32 + Sync) -> Packed {
        let blocks = h.div_ceil(HB);
        let mut data = vec![0.0f32; blocks * k * HB];
        data.par_chunks_mut(k * HB)
            .enumerate()
            .for_each(|(b, blk)| {
                for kk in 0..k {
                    let row = &mut blk[kk * HB..(kk + 1) * HB];
                    for (j, v) in row.iter_mut().enumerate() {
                        let t = b * HB + j;
                        if t < h {
                            *v = value(kk, t);
                        }
                    }
                }
            });
        Packed { k, blocks, data }
    }

    fn block(&self, b: usize) -> &[f32] {
        &self.data[b * self.k * HB..(b + 1) * self.k * HB]
    }
}

/// The tile kernel: acc[i][j] = Σ_k a[i][k] · b[k][j] for SB rows of A and one packed block.
#[inline(always)]
fn tile_portable(a: [&[f32]; SB], b: &[f32], acc: &mut [[f64; HB]; SB]) {
    let k = b.len() / HB;
    for (kk, row) in b.chunks_exact(HB).enumerate().take(k) {
        let row: &[f32; HB] = match row.try_into() {
            Ok(r) => r,
            Err(_) => continue,
        };
        let mut r = [0.0f64; HB];
        for j in 0..HB {
            r[j] = row[j] as f64;
        }
        for i in 0..SB {
            let av = a[i][kk] as f64;
            for j in 0..HB {
                acc[i][j] += av * r[j];
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tile_avx2(a: [&[f32]; SB], b: &[f32], acc: &mut [[f64; HB]; SB]) {
    tile_portable(a, b, acc)
}

fn tile(a: [&[f32]; SB], b: &[f32], acc: &mut [[f64; HB]; SB], avx2: bool) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is only true when the CPU was detected to support AVX2.
        unsafe { tile_avx2(a, b, acc) };
        return;
    }
    let _ = avx2;
    tile_portable(a, b, acc)
}

fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// out[(s·H + h)·stride + offset] = Σ_k A[s][k] · B[k][h] for every s, h, with A given as
/// `a` (rows × K, row-major) and B packed. Tasks take 64 sensors (their rows of A stay in
/// the L2 cache) and walk the blocks of B (each stays in L1 while the 16 groups of 4
/// sensors use it).
#[allow(clippy::too_many_arguments)]
fn gemm_into(
    a: &[f32],
    rows: usize,
    b: &Packed,
    h: usize,
    out: &mut [f32],
    stride: usize,
    offset: usize,
    add: bool,
) {
    let k = b.k;
    if rows == 0 || h == 0 {
        return;
    }
    let avx2 = has_avx2();
    let zero = vec![0.0f32; k];
    out.par_chunks_mut(SUPER * h * stride)
        .enumerate()
        .for_each(|(sup, o)| {
            let first = sup * SUPER;
            let count = SUPER.min(rows - first);
            let mut acc = [[0.0f64; HB]; SB];
            for bb in 0..b.blocks {
                let blk = b.block(bb);
                for g in (0..count).step_by(SB) {
                    let n = SB.min(count - g);
                    let a_rows: [&[f32]; SB] = std::array::from_fn(|i| {
                        if i < n {
                            let s = first + g + i;
                            &a[s * k..(s + 1) * k]
                        } else {
                            &zero[..]
                        }
                    });
                    acc.iter_mut().for_each(|r| *r = [0.0; HB]);
                    tile(a_rows, blk, &mut acc, avx2);
                    for (i, row) in acc.iter().enumerate().take(n) {
                        for (j, v) in row.iter().enumerate() {
                            let t = bb * HB + j;
                            if t < h {
                                let dst = &mut o[((g + i) * h + t) * stride + offset];
                                *dst = if add { *dst + *v as f32 } else { *v as f32 };
                            }
                        }
                    }
                }
            }
        });
}

/// dctimestep: the sensor values `dc × sky` per component (`dc`: sensors × patches,
/// `sky`: patches × time steps, the same number of components). The result has one row
/// per sensor and one column per time step (dctimestep writes the transpose's layout
/// only with `rmtxop -t`; rows are sensors as `rfluxmtx` makes them).
pub fn timestep(dc: &Matrix, sky: &Matrix) -> Result<Matrix, TimestepError> {
    check_shape(dc)?;
    check_shape(sky)?;
    if dc.cols != sky.rows {
        return Err(TimestepError::Patches {
            dc_cols: dc.cols,
            sky_rows: sky.rows,
        });
    }
    if dc.comps != sky.comps {
        return Err(TimestepError::Components {
            dc: dc.comps,
            sky: sky.comps,
        });
    }
    let (s, p, h, c) = (dc.rows, dc.cols, sky.cols, dc.comps);
    let mut out = Matrix::zeros(s, h, c);
    for comp in 0..c {
        let a: Vec<f32> = (0..s * p).map(|i| dc.data[i * c + comp]).collect();
        let b = Packed::new(p, h, |k, t| sky.data[(k * h + t) * c + comp]);
        gemm_into(&a, s, &b, h, &mut out.data, c, comp, false);
    }
    Ok(out)
}

/// Illuminance (lux) from an RGB matrix of irradiance in Radiance units:
/// 179 × (0.265 R + 0.670 G + 0.065 B) per element, as `rmtxop -c 47.4 119.9 11.6`.
/// Returns rows × cols values, row-major.
pub fn rgb_to_illuminance(m: &Matrix) -> Result<Vec<f32>, TimestepError> {
    check_shape(m)?;
    if m.comps != 3 {
        return Err(TimestepError::NotRgb(m.comps));
    }
    let w = RGB_LUMINANCE.map(|v| v * WHITE_EFFICACY);
    Ok(m.data
        .chunks_exact(3)
        .map(|v| (w[0] * v[0] as f64 + w[1] * v[1] as f64 + w[2] * v[2] as f64) as f32)
        .collect())
}

/// Illuminance (lux) at every sensor and time step straight from an RGB coefficient
/// matrix and an RGB sky matrix: Σ_c 179 w_c Σ_p DC[s, p, c] sky[p, t, c] (w: Radiance's
/// luminance weights), without storing the three components. Returns sensors × time
/// steps values, row-major.
pub fn timestep_illuminance(dc: &Matrix, sky: &Matrix) -> Result<Vec<f32>, TimestepError> {
    check_shape(dc)?;
    check_shape(sky)?;
    if dc.cols != sky.rows {
        return Err(TimestepError::Patches {
            dc_cols: dc.cols,
            sky_rows: sky.rows,
        });
    }
    if dc.comps != 3 || sky.comps != 3 {
        return Err(TimestepError::NotRgb(if dc.comps != 3 {
            dc.comps
        } else {
            sky.comps
        }));
    }
    let (s, p, h) = (dc.rows, dc.cols, sky.cols);
    let mut out = vec![0.0f32; s * h];
    // One product per component, weighted and summed into the same output.
    for (comp, weight) in RGB_LUMINANCE.iter().enumerate() {
        let w = (weight * WHITE_EFFICACY) as f32;
        let a: Vec<f32> = (0..s * p).map(|i| dc.data[i * 3 + comp] * w).collect();
        let b = Packed::new(p, h, |k, t| sky.data[(k * h + t) * 3 + comp]);
        gemm_into(&a, s, &b, h, &mut out, 1, 0, comp > 0);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pseudo(n: usize, seed: u32) -> Vec<f32> {
        let mut x = seed.wrapping_mul(2654435761).wrapping_add(1);
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                (x % 10_000) as f32 / 1000.0
            })
            .collect()
    }

    fn naive(dc: &Matrix, sky: &Matrix) -> Matrix {
        let mut out = Matrix::zeros(dc.rows, sky.cols, dc.comps);
        for s in 0..dc.rows {
            for t in 0..sky.cols {
                for c in 0..dc.comps {
                    let mut sum = 0.0f64;
                    for p in 0..dc.cols {
                        sum += dc.data[(s * dc.cols + p) * dc.comps + c] as f64
                            * sky.data[(p * sky.cols + t) * sky.comps + c] as f64;
                    }
                    out.data[(s * sky.cols + t) * dc.comps + c] = sum as f32;
                }
            }
        }
        out
    }

    #[test]
    fn blocked_product_equals_naive_product() {
        // Sizes that are not multiples of the blocks.
        for &(s, p, h) in &[(1, 1, 1), (5, 7, 17), (9, 146, 33), (4, 3, 16), (3, 20, 1)] {
            let dc = Matrix {
                rows: s,
                cols: p,
                comps: 3,
                data: pseudo(s * p * 3, 1),
            };
            let sky = Matrix {
                rows: p,
                cols: h,
                comps: 3,
                data: pseudo(p * h * 3, 2),
            };
            let a = timestep(&dc, &sky).unwrap();
            let b = naive(&dc, &sky);
            assert_eq!((a.rows, a.cols, a.comps), (s, h, 3));
            for (x, y) in a.data.iter().zip(&b.data) {
                assert!((x - y).abs() <= 1e-6 * y.abs().max(1.0), "{x} {y}");
            }
            let lux = timestep_illuminance(&dc, &sky).unwrap();
            let lux2 = rgb_to_illuminance(&b).unwrap();
            for (x, y) in lux.iter().zip(&lux2) {
                assert!((x - y).abs() <= 1e-5 * y.abs().max(1.0), "{x} {y}");
            }
        }
    }

    #[test]
    fn mismatches_are_errors() {
        let dc = Matrix::zeros(2, 5, 3);
        let sky = Matrix::zeros(4, 3, 3);
        assert!(matches!(
            timestep(&dc, &sky),
            Err(TimestepError::Patches { .. })
        ));
        let sky1 = Matrix::zeros(5, 3, 1);
        assert!(matches!(
            timestep(&dc, &sky1),
            Err(TimestepError::Components { .. })
        ));
        assert!(rgb_to_illuminance(&sky1).is_err());
        let mut bad = Matrix::zeros(5, 3, 3);
        bad.data.pop();
        assert!(matches!(
            timestep(&dc, &bad),
            Err(TimestepError::Shape { .. })
        ));
    }

    #[test]
    fn single_component_matrices() {
        let dc = Matrix {
            rows: 2,
            cols: 2,
            comps: 1,
            data: vec![1.0, 2.0, 3.0, 4.0],
        };
        let sky = Matrix {
            rows: 2,
            cols: 1,
            comps: 1,
            data: vec![10.0, 100.0],
        };
        assert_eq!(timestep(&dc, &sky).unwrap().data, vec![210.0, 430.0]);
    }
}
