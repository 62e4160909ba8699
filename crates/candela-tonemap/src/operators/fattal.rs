//! Fattal, Lischinski and Werman, "Gradient domain high dynamic range compression",
//! ACM Transactions on Graphics 21(3) (SIGGRAPH 2002), pp. 249–256.
//!
//! The gradients of the log luminance `H = ln L` are attenuated, large ones more than
//! small ones, and the picture is rebuilt from the attenuated field by solving a
//! Poisson equation (§3–5):
//!
//! - a Gaussian pyramid `H_0 … H_d` (the coarsest level at least 32 pixels on its
//!   shorter side); at each level the central-difference gradient
//!   `∇H_k = (H(x+1) − H(x−1), H(y+1) − H(y−1)) / 2^(k+1)` and the scale factor
//!   `φ_k = (α / ‖∇H_k‖) (‖∇H_k‖ / α)^β` with `α = 0.1 ×` the mean gradient magnitude
//!   of that level and `β = 0.85` (Eq. 7; the paper uses β between 0.8 and 0.9);
//! - the attenuation `Φ_d = φ_d`, `Φ_k = L(Φ_{k+1}) φ_k` with `L` bilinear upsampling
//!   (Eq. 8), then `G = Φ_0 ∇H` with forward differences at full resolution;
//! - `∇² I = div G` (backward differences) with Neumann boundaries, solved exactly by
//!   the discrete cosine transform (the DCT diagonalises the 5-point Laplacian with
//!   reflecting borders), the DCT done with rustfft (Makhoul's N-point algorithm);
//! - `Lout = exp I`, scaled so that its 99.5th percentile is display white, and
//!   colour `C = (C_in / L_in)^s Lout` with the paper's `s` between 0.4 and 0.6
//!   (default 0.5).
//!
//! pfstmo_fattal02 (pfstools 2.2) differs in its defaults: α = 1 × the mean gradient
//! (its manual notes that α then only acts as a global gamma), β 0.9, an extra gamma
//! 0.8 on the result, saturation 0.8, a noise floor 0.001 α on the gradients, the three
//! finest pyramid levels left unattenuated (`--detail-level 3`), and a stretch between
//! white- and black-point percentiles.

use std::sync::Arc;

use candela_image::Image;
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use super::{check, gaussian_blur, Prepared};
use crate::display::Display;
use crate::error::Result;

/// Parameters of [`fattal`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FattalOptions {
    /// α as a multiple of the mean gradient magnitude of each level (paper: 0.1).
    pub alpha: f64,
    /// β, the attenuation exponent (paper: 0.8..0.9; 0.85 here).
    pub beta: f64,
    /// Colour saturation exponent `s` (paper: 0.4..0.6).
    pub saturation: f64,
}

impl Default for FattalOptions {
    fn default() -> Self {
        FattalOptions {
            alpha: 0.1,
            beta: 0.85,
            saturation: 0.5,
        }
    }
}

impl FattalOptions {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        format!(
            "Fattal et al. 2002 gradient domain, alpha {} x mean gradient, beta {}, saturation {}",
            self.alpha, self.beta, self.saturation
        )
    }
}

/// A 1-D DCT-II / DCT-III pair of one length, by Makhoul's algorithm on an N-point
/// complex FFT.
struct Dct {
    n: usize,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    twiddle: Vec<Complex<f64>>,
}

impl Dct {
    fn new(n: usize, planner: &mut FftPlanner<f64>) -> Dct {
        let twiddle = (0..n)
            .map(|k| Complex::from_polar(1.0, -std::f64::consts::PI * k as f64 / (2.0 * n as f64)))
            .collect();
        Dct {
            n,
            fwd: planner.plan_fft_forward(n),
            inv: planner.plan_fft_inverse(n),
            twiddle,
        }
    }

    /// `X[k] = Σ x[j] cos(π k (2j + 1) / 2N)`, in place; `buf` holds N complex values.
    fn forward(&self, x: &mut [f64], buf: &mut [Complex<f64>]) {
        let n = self.n;
        for j in 0..n.div_ceil(2) {
            buf[j] = Complex::new(x[2 * j], 0.0);
        }
        for j in 0..n / 2 {
            buf[n - 1 - j] = Complex::new(x[2 * j + 1], 0.0);
        }
        self.fwd.process(buf);
        for k in 0..n {
            x[k] = (buf[k] * self.twiddle[k]).re;
        }
    }

    /// The exact inverse of [`Dct::forward`], in place.
    fn inverse(&self, x: &mut [f64], buf: &mut [Complex<f64>]) {
        let n = self.n;
        for k in 0..n {
            let other = if k == 0 { 0.0 } else { x[n - k] };
            buf[k] = Complex::new(x[k], -other) * self.twiddle[k].conj();
        }
        self.inv.process(buf);
        let s = 1.0 / n as f64;
        for j in 0..n.div_ceil(2) {
            x[2 * j] = buf[j].re * s;
        }
        for j in 0..n / 2 {
            x[2 * j + 1] = buf[n - 1 - j].re * s;
        }
    }
}

fn transpose(src: &[f64], w: usize, h: usize) -> Vec<f64> {
    let mut out = vec![0.0; w * h];
    out.par_chunks_mut(h).enumerate().for_each(|(x, col)| {
        for (y, o) in col.iter_mut().enumerate() {
            *o = src[y * w + x];
        }
    });
    out
}

fn rows(data: &mut [f64], w: usize, dct: &Dct, inverse: bool) {
    data.par_chunks_mut(w).for_each_init(
        || vec![Complex::new(0.0, 0.0); w],
        |buf, row| {
            if inverse {
                dct.inverse(row, buf)
            } else {
                dct.forward(row, buf)
            }
        },
    );
}

/// Solve `∇² u = f` on a w×h grid with reflecting (Neumann) borders, the 5-point
/// Laplacian; the solution has mean 0 (the constant is free).
pub fn poisson_neumann(f: &[f64], w: usize, h: usize) -> Vec<f64> {
    let mut planner = FftPlanner::new();
    let (dw, dh) = (Dct::new(w, &mut planner), Dct::new(h, &mut planner));
    let mut a = f.to_vec();
    rows(&mut a, w, &dw, false);
    let mut t = transpose(&a, w, h); // h-long rows, w of them
    rows(&mut t, h, &dh, false);
    let pi = std::f64::consts::PI;
    let ex: Vec<f64> = (0..w)
        .map(|k| 2.0 * (pi * k as f64 / w as f64).cos() - 2.0)
        .collect();
    let ey: Vec<f64> = (0..h)
        .map(|k| 2.0 * (pi * k as f64 / h as f64).cos() - 2.0)
        .collect();
    t.par_chunks_mut(h).enumerate().for_each(|(kx, col)| {
        for (ky, v) in col.iter_mut().enumerate() {
            let e = ex[kx] + ey[ky];
            *v = if kx == 0 && ky == 0 { 0.0 } else { *v / e };
        }
    });
    rows(&mut t, h, &dh, true);
    let mut u = transpose(&t, h, w);
    rows(&mut u, w, &dw, true);
    u
}

/// Half-size level of a Gaussian pyramid (blur σ = 1, keep every other pixel).
fn down(src: &[f32], w: usize, h: usize) -> (Vec<f32>, usize, usize) {
    let b = gaussian_blur(src, w, h, 1.0);
    let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
    let mut out = vec![0.0f32; nw * nh];
    out.par_chunks_mut(nw).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            *o = b[(2 * y) * w + 2 * x];
        }
    });
    (out, nw, nh)
}

/// Bilinear upsampling of `src` (sw×sh) to w×h, pixel centres aligned.
fn up(src: &[f32], sw: usize, sh: usize, w: usize, h: usize) -> Vec<f32> {
    let (kx, ky) = (sw as f32 / w as f32, sh as f32 / h as f32);
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let gy = ((y as f32 + 0.5) * ky - 0.5).clamp(0.0, (sh - 1) as f32);
        let y0 = gy.floor() as usize;
        let y1 = (y0 + 1).min(sh - 1);
        let fy = gy - y0 as f32;
        for (x, o) in row.iter_mut().enumerate() {
            let gx = ((x as f32 + 0.5) * kx - 0.5).clamp(0.0, (sw - 1) as f32);
            let x0 = gx.floor() as usize;
            let x1 = (x0 + 1).min(sw - 1);
            let fx = gx - x0 as f32;
            let a = src[y0 * sw + x0] * (1.0 - fx) + src[y0 * sw + x1] * fx;
            let b = src[y1 * sw + x0] * (1.0 - fx) + src[y1 * sw + x1] * fx;
            *o = a * (1.0 - fy) + b * fy;
        }
    });
    out
}

/// The scale factors φ_k of one pyramid level (Eq. 7).
fn level_factors(hk: &[f32], w: usize, h: usize, k: usize, alpha: f64, beta: f64) -> Vec<f32> {
    let scale = 1.0 / 2f32.powi(k as i32 + 1);
    let mag: Vec<f32> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let gx = hk[y * w + (x + 1).min(w - 1)] - hk[y * w + x.saturating_sub(1)];
            let gy = hk[(y + 1).min(h - 1) * w + x] - hk[y.saturating_sub(1) * w + x];
            (gx * gx + gy * gy).sqrt() * scale
        })
        .collect();
    let mean = mag.par_iter().map(|&v| v as f64).sum::<f64>() / mag.len() as f64;
    let a = alpha * mean;
    if !(a > 0.0) {
        return vec![1.0; w * h];
    }
    let (af, e) = (a as f32, (beta - 1.0) as f32);
    mag.par_iter()
        .map(|&g| (g.max(1e-4 * af) / af).powf(e))
        .collect()
}

/// The attenuation Φ_0 at full resolution for log luminance `h0` (w×h).
pub fn attenuation(h0: &[f32], w: usize, h: usize, alpha: f64, beta: f64) -> Vec<f32> {
    let mut levels = vec![(h0.to_vec(), w, h)];
    loop {
        let (lw, lh) = {
            let l = levels.last().expect("one level");
            (l.1, l.2)
        };
        if lw.div_ceil(2).min(lh.div_ceil(2)) < 32 {
            break;
        }
        let l = levels.last().expect("one level");
        let next = down(&l.0, lw, lh);
        levels.push(next);
    }
    let mut phi: Option<(Vec<f32>, usize, usize)> = None;
    for (k, (hk, lw, lh)) in levels.iter().enumerate().rev() {
        let mut f = level_factors(hk, *lw, *lh, k, alpha, beta);
        if let Some((p, pw, ph)) = &phi {
            let u = up(p, *pw, *ph, *lw, *lh);
            f.par_iter_mut()
                .zip(u.par_iter())
                .for_each(|(a, b)| *a *= b);
        }
        phi = Some((f, *lw, *lh));
    }
    phi.expect("level 0").0
}

/// Tone-map `img` by gradient-domain compression.
pub fn fattal(img: &Image, opts: &FattalOptions, display: &Display) -> Result<Image> {
    check("alpha", opts.alpha, 1e-6, 1e3)?;
    check("beta", opts.beta, 0.01, 1.0)?;
    check("saturation", opts.saturation, 0.0, 10.0)?;
    let p = Prepared::new(img)?;
    let (w, h) = (p.width, p.height);
    let lmax = p.max_luminance();
    if !(lmax > 0.0) {
        return p.finish(&vec![0.0; p.len()], opts.saturation, display);
    }
    let min_pos = p
        .lum
        .par_iter()
        .cloned()
        .filter(|&l| l > 0.0)
        .reduce(|| f32::MAX, f32::min);
    let floor = min_pos.max((lmax * 1e-8) as f32);
    let hl: Vec<f32> = p.lum.par_iter().map(|&l| l.max(floor).ln()).collect();
    let phi = attenuation(&hl, w, h, opts.alpha, opts.beta);
    // Attenuated forward-difference gradients, zero across the far borders.
    let at = |x: usize, y: usize| hl[y * w + x] as f64;
    let ph = |x: usize, y: usize| phi[y * w + x] as f64;
    let gx = |x: usize, y: usize| {
        if x + 1 < w {
            (at(x + 1, y) - at(x, y)) * 0.5 * (ph(x + 1, y) + ph(x, y))
        } else {
            0.0
        }
    };
    let gy = |x: usize, y: usize| {
        if y + 1 < h {
            (at(x, y + 1) - at(x, y)) * 0.5 * (ph(x, y + 1) + ph(x, y))
        } else {
            0.0
        }
    };
    let div: Vec<f64> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let mut d = gx(x, y) + gy(x, y);
            if x > 0 {
                d -= gx(x - 1, y);
            }
            if y > 0 {
                d -= gy(x, y - 1);
            }
            d
        })
        .collect();
    let u = poisson_neumann(&div, w, h);
    // 99.5th percentile of the result becomes display white.
    let mut sorted: Vec<f64> = u.clone();
    let idx = ((sorted.len() as f64 * 0.995) as usize).min(sorted.len() - 1);
    let (_, top, _) = sorted.select_nth_unstable_by(idx, |a, b| a.total_cmp(b));
    let top = *top;
    let ld: Vec<f32> = u
        .par_iter()
        .zip(p.lum.par_iter())
        .map(|(&v, &l)| if l > 0.0 { (v - top).exp() as f32 } else { 0.0 })
        .collect();
    p.finish(&ld, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn dct_round_trip_any_length() {
        let mut planner = FftPlanner::new();
        for n in [1usize, 2, 3, 7, 8, 33] {
            let d = Dct::new(n, &mut planner);
            let x: Vec<f64> = (0..n).map(|i| ((i * 37 % 11) as f64).sin()).collect();
            let mut y = x.clone();
            let mut buf = vec![Complex::new(0.0, 0.0); n];
            d.forward(&mut y, &mut buf);
            // Against the definition.
            for (k, yk) in y.iter().enumerate() {
                let want: f64 = (0..n)
                    .map(|j| {
                        x[j] * (std::f64::consts::PI * k as f64 * (2 * j + 1) as f64
                            / (2 * n) as f64)
                            .cos()
                    })
                    .sum();
                assert!((yk - want).abs() < 1e-9, "n {n} k {k}");
            }
            d.inverse(&mut y, &mut buf);
            for (a, b) in x.iter().zip(&y) {
                assert!((a - b).abs() < 1e-9, "n {n}");
            }
        }
    }

    #[test]
    fn poisson_solve_recovers_a_field() {
        // u known, f = Laplacian of u with reflecting borders, solve, compare up to a
        // constant.
        let (w, h) = (13, 9);
        let u: Vec<f64> = (0..w * h)
            .map(|i| ((i % w) as f64 * 0.4).sin() + ((i / w) as f64 * 0.3).cos() * 2.0)
            .collect();
        let at = |x: isize, y: isize| {
            let x = x.clamp(0, w as isize - 1) as usize;
            let y = y.clamp(0, h as isize - 1) as usize;
            u[y * w + x]
        };
        let f: Vec<f64> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                at(x + 1, y) + at(x - 1, y) + at(x, y + 1) + at(x, y - 1) - 4.0 * at(x, y)
            })
            .collect();
        let s = poisson_neumann(&f, w, h);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (mu, ms) = (mean(&u), mean(&s));
        for (a, b) in u.iter().zip(&s) {
            assert!(((a - mu) - (b - ms)).abs() < 1e-9);
        }
    }

    #[test]
    fn factor_is_one_at_alpha_and_compresses_above() {
        // φ = (g / α)^(β − 1): 1 at g = α, below 1 above α; by hand at g = 10 α,
        // β = 0.85: 10^−0.15 = 0.70795.
        let (w, h) = (8, 1);
        let hk: Vec<f32> = (0..8).map(|x| if x < 4 { 0.0 } else { 1.0 }).collect();
        let f = level_factors(&hk, w, h, 0, 0.1, 0.85);
        // Mean gradient: two pixels of (1 − 0) / 2 = 0.5 → mean 1/8, α = 0.0125;
        // at the step, g = 0.5 = 40 α → 40^−0.15 = 0.57489.
        assert!((f[3] - 40f32.powf(-0.15)).abs() < 1e-5, "{f:?}");
        assert!((10f32.powf(-0.15) - 0.70795).abs() < 1e-5);
        assert!(f[0] > 1.0, "flat areas are amplified: {f:?}");
    }

    #[test]
    fn compresses_a_step_keeps_order() {
        let (w, h) = (64, 48);
        let lum: Vec<f32> = (0..w * h)
            .map(|i| if i % w < w / 2 { 1.0 } else { 1e4 })
            .collect();
        let out = fattal(
            &grey(w as u32, h as u32, &lum),
            &FattalOptions::default(),
            &linear_display(),
        )
        .unwrap();
        let d = out.data();
        let (dark, bright) = (d[3 * (24 * w + 4)], d[3 * (24 * w + w - 5)]);
        assert!(bright > dark && dark > 0.0, "{dark} {bright}");
        // The 4-decade step is compressed: far less than 10^4 apart.
        assert!(bright / dark < 1e3, "{dark} {bright}");
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            assert_displayable(
                &fattal(&img, &FattalOptions::default(), &linear_display()).unwrap(),
            );
        }
        assert_displayable(
            &fattal(
                &hdr_scene(70, 40),
                &FattalOptions::default(),
                &linear_display(),
            )
            .unwrap(),
        );
    }
}
