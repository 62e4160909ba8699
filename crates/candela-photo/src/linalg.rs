//! A small dense least-squares solver (normal equations with Cholesky). The systems here
//! are tiny (a polynomial's ≤ 11 coefficients, a spline's ≤ 14 values, or Debevec–Malik's
//! 256 curve values plus a few hundred sample irradiances), so a dependency on a linear-algebra crate would
//! buy nothing; accuracy is kept by scaling the columns before factorising.

/// Accumulates `AᵀA` and `Aᵀb` row by row for a least-squares problem in `n` unknowns.
pub(crate) struct NormalEquations {
    n: usize,
    ata: Vec<f64>,
    atb: Vec<f64>,
}

impl NormalEquations {
    /// An empty system in `n` unknowns.
    pub(crate) fn new(n: usize) -> NormalEquations {
        NormalEquations {
            n,
            ata: vec![0.0; n * n],
            atb: vec![0.0; n],
        }
    }

    /// Add the equation `Σ a[k].1 · x[a[k].0] = b` with weight `w` (squared residual
    /// weight).
    pub(crate) fn add_sparse(&mut self, a: &[(usize, f64)], b: f64, w: f64) {
        for &(i, ai) in a {
            self.atb[i] += w * ai * b;
            for &(j, aj) in a {
                self.ata[i * self.n + j] += w * ai * aj;
            }
        }
    }

    /// Add a dense equation `a · x = b` with weight `w`.
    pub(crate) fn add_dense(&mut self, a: &[f64], b: f64, w: f64) {
        let n = self.n;
        for i in 0..n {
            if a[i] == 0.0 {
                continue;
            }
            self.atb[i] += w * a[i] * b;
            let row = &mut self.ata[i * n..(i + 1) * n];
            for j in 0..n {
                row[j] += w * a[i] * a[j];
            }
        }
    }

    /// Solve; `None` when the system is singular (a column never constrained).
    pub(crate) fn solve(&self) -> Option<Vec<f64>> {
        solve_spd(&self.ata, &self.atb, self.n)
    }
}

/// Solve `A x = b` for a symmetric positive definite `n × n` matrix `A` (row-major) by
/// Cholesky factorisation after Jacobi scaling (unit diagonal); `None` when `A` is
/// singular or not positive definite.
pub(crate) fn solve_spd(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    // Jacobi scaling: unit diagonal.
    let scale: Vec<f64> = (0..n)
        .map(|i| {
            let d = a[i * n + i];
            if d > 0.0 && d.is_finite() {
                1.0 / d.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    if scale.contains(&0.0) {
        return None;
    }
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j] * scale[i] * scale[j];
            if i == j {
                s += 1e-12;
            }
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = b[i] * scale[i];
        for k in 0..i {
            s -= l[i * n + k] * y[k];
        }
        y[i] = s / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
    Some(x.iter().zip(&scale).map(|(v, s)| v * s).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_a_line_and_detects_singular_systems() {
        let mut ne = NormalEquations::new(2);
        for x in 0..10 {
            let x = x as f64;
            ne.add_dense(&[1.0, x], 3.0 + 2.0 * x, 1.0);
        }
        let s = ne.solve().unwrap();
        assert!(
            (s[0] - 3.0).abs() < 1e-9 && (s[1] - 2.0).abs() < 1e-9,
            "{s:?}"
        );
        let mut bad = NormalEquations::new(2);
        bad.add_sparse(&[(0, 1.0)], 1.0, 1.0);
        assert!(bad.solve().is_none());
    }
}
