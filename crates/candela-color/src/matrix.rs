//! 3x3 matrices for colour transforms.
//!
//! Written here rather than taken from a linear-algebra crate: colour work needs only
//! 3x3 products and inverses, in f64, and keeping them local keeps the core free of
//! heavy dependencies.

use crate::error::{ColorError, Result};

/// A row-major 3x3 matrix acting on column vectors (`m * v`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mat3(pub [[f64; 3]; 3]);

impl Mat3 {
    /// The identity matrix.
    pub const IDENTITY: Mat3 = Mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);

    /// A diagonal matrix.
    pub fn diag(d: [f64; 3]) -> Mat3 {
        Mat3([[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]])
    }

    /// Matrix times column vector.
    #[inline]
    pub fn apply(&self, v: [f64; 3]) -> [f64; 3] {
        let m = &self.0;
        [
            m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
        ]
    }

    /// Matrix product `self * rhs` (apply `rhs` first).
    pub fn mul(&self, rhs: &Mat3) -> Mat3 {
        let mut out = [[0.0; 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = (0..3).map(|k| self.0[i][k] * rhs.0[k][j]).sum();
            }
        }
        Mat3(out)
    }

    /// Determinant.
    pub fn determinant(&self) -> f64 {
        let m = &self.0;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }

    /// Inverse by the adjugate; an error when the matrix is (numerically) singular.
    pub fn inverse(&self) -> Result<Mat3> {
        let m = &self.0;
        let det = self.determinant();
        let scale = self
            .0
            .iter()
            .flatten()
            .fold(0.0_f64, |a, &b| a.max(b.abs()));
        if !det.is_finite() || det.abs() <= 1e-14 * scale.powi(3) {
            return Err(ColorError::Singular(format!("determinant {det:e}")));
        }
        let inv_det = 1.0 / det;
        let c = |a: usize, b: usize, c: usize, d: usize| m[a][b] * m[c][d];
        Ok(Mat3([
            [
                (c(1, 1, 2, 2) - c(1, 2, 2, 1)) * inv_det,
                (c(0, 2, 2, 1) - c(0, 1, 2, 2)) * inv_det,
                (c(0, 1, 1, 2) - c(0, 2, 1, 1)) * inv_det,
            ],
            [
                (c(1, 2, 2, 0) - c(1, 0, 2, 2)) * inv_det,
                (c(0, 0, 2, 2) - c(0, 2, 2, 0)) * inv_det,
                (c(0, 2, 1, 0) - c(0, 0, 1, 2)) * inv_det,
            ],
            [
                (c(1, 0, 2, 1) - c(1, 1, 2, 0)) * inv_det,
                (c(0, 1, 2, 0) - c(0, 0, 2, 1)) * inv_det,
                (c(0, 0, 1, 1) - c(0, 1, 1, 0)) * inv_det,
            ],
        ]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_round_trips() {
        let m = Mat3([
            [0.4124, 0.3576, 0.1805],
            [0.2126, 0.7152, 0.0722],
            [0.0193, 0.1192, 0.9505],
        ]);
        let p = m.mul(&m.inverse().unwrap());
        for i in 0..3 {
            for j in 0..3 {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((p.0[i][j] - want).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn singular_is_an_error() {
        let m = Mat3([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 0.0]]);
        assert!(m.inverse().is_err());
    }
}
