//! LU with partial pivoting of the mechanism's small fixed-size systems (the reduced
//! dynamics, 10 × 10; the Newton matrix, 9 × 9; the coordinate partition, 7 × 7), on
//! the stack.
//!
//! nalgebra's generic `LU` took 4.5 % of the reference cycle's instructions for these
//! (about 3.5 k instructions per 10 × 10 factorisation, session 20): its column views,
//! permutation sequence and generic axpy cost more than the elimination itself. This
//! is the textbook algorithm (Golub and Van Loan, Matrix Computations, alg. 3.4.1): at
//! column k the row of largest |a_ik|, i ≥ k (the first of equals), swapped up whole,
//! multipliers l_ik = a_ik / a_kk stored below the diagonal, the trailing rows updated
//! row by row. Solves are a permuted forward substitution with unit L and a back
//! substitution with U. A zero pivot (a singular matrix) makes [`SmallLu::solve`]
//! return `None`, as nalgebra's does.

use nalgebra::{SMatrix, SVector};

/// The factors P A = L U of one N × N matrix.
#[derive(Debug, Clone, Copy)]
pub struct SmallLu<const N: usize> {
    /// L below the diagonal (unit diagonal not stored), U on and above it; row-major.
    lu: [[f64; N]; N],
    /// Row i of P A is row `perm[i]` of A.
    perm: [usize; N],
    /// Whether every pivot was non-zero.
    invertible: bool,
}

impl<const N: usize> SmallLu<N> {
    /// Factorises `a`; a zero pivot column is skipped and the matrix marked singular.
    pub fn new(a: &SMatrix<f64, N, N>) -> Self {
        let mut lu: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)]));
        let mut perm: [usize; N] = std::array::from_fn(|i| i);
        let mut invertible = true;
        for k in 0..N {
            let mut p = k;
            let mut best = lu[k][k].abs();
            for (i, row) in lu.iter().enumerate().skip(k + 1) {
                let v = row[k].abs();
                if v > best {
                    (p, best) = (i, v);
                }
            }
            // A NaN pivot makes the matrix singular too.
            if best == 0.0 || best.is_nan() {
                invertible = false;
                continue;
            }
            if p != k {
                lu.swap(p, k);
                perm.swap(p, k);
            }
            let (top, rest) = lu.split_at_mut(k + 1);
            let pivot = &top[k];
            let inv = 1.0 / pivot[k];
            for row in rest.iter_mut() {
                let l = row[k] * inv;
                row[k] = l;
                if l != 0.0 {
                    // Every column, the update kept from k + 1 on: a loop of fixed
                    // length, so whole vectors with a blend (the same operations on the
                    // entries it keeps, so the same bits as the loop over k + 1..N).
                    for j in 0..N {
                        let updated = row[j] - l * pivot[j];
                        row[j] = if j > k { updated } else { row[j] };
                    }
                }
            }
        }
        Self {
            lu,
            perm,
            invertible,
        }
    }

    /// x with A x = b; `None` if A is singular (a zero pivot).
    pub fn solve(&self, b: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        if !self.invertible {
            return None;
        }
        let lu = &self.lu;
        let mut x: [f64; N] = std::array::from_fn(|i| b[self.perm[i]]);
        for i in 1..N {
            let mut s = x[i];
            for j in 0..i {
                s -= lu[i][j] * x[j];
            }
            x[i] = s;
        }
        for i in (0..N).rev() {
            let mut s = x[i];
            for j in i + 1..N {
                s -= lu[i][j] * x[j];
            }
            x[i] = s / lu[i][i];
        }
        Some(SVector::from(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A matrix needing pivots (a zero leading entry, a saddle-point block) with a
    /// known solution: the residual of the solve and nalgebra's answer.
    #[test]
    fn solves_a_pivoting_system_as_nalgebra_does() {
        let mut a = SMatrix::<f64, 6, 6>::zeros();
        for i in 0..4 {
            a[(i, i)] = -(1.0 + i as f64);
            for j in 0..4 {
                if i != j {
                    a[(i, j)] = 0.3 / (1.0 + (i + j) as f64);
                }
            }
        }
        a[(0, 0)] = 0.0;
        for (i, j, v) in [(0, 4, 1.0), (1, 4, -2.0), (2, 5, 0.5), (3, 5, 3.0)] {
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
        let x_true = SVector::<f64, 6>::from([1.0, -2.0, 0.5, 3.0, -1.5, 0.25]);
        let b = a * x_true;
        let x = SmallLu::new(&a).solve(&b).unwrap();
        assert!((x - x_true).amax() < 1e-14, "{x}");
        let reference = a.lu().solve(&b).unwrap();
        assert!((x - reference).amax() < 1e-14);
        // The residual, to round-off of the entries' size.
        assert!((a * x - b).amax() < 1e-14 * b.amax());
    }

    #[test]
    fn a_singular_matrix_gives_none() {
        let mut a = SMatrix::<f64, 3, 3>::zeros();
        a[(0, 0)] = 1.0;
        a[(1, 1)] = 2.0;
        // Row 2 = row 0 + row 1.
        a[(2, 0)] = 1.0;
        a[(2, 1)] = 2.0;
        let b = SVector::<f64, 3>::from([1.0, 1.0, 2.0]);
        assert!(SmallLu::new(&a).solve(&b).is_none());
        a[(2, 2)] = f64::NAN;
        assert!(SmallLu::new(&a).solve(&b).is_none());
    }
}
