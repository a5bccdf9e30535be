//! The small dense linear algebra the filter needs on fixed-size matrices,
//! allocation-free and no_std: an LU factorisation, a Cholesky solve with
//! every right-hand side at once, and the symmetry bookkeeping of a
//! covariance updated one triangle at a time.

use nalgebra::SMatrix;

/// Solves L L^T X = B for every right-hand side at once, given B^T (one
/// right-hand side per row) and overwriting it with X^T: row i of X is a
/// column of X^T, so both substitutions are axpys down contiguous columns.
/// Several times faster than nalgebra's column-by-column `Cholesky::solve`
/// on 14 x 14 with 32 right-hand sides (spatial4's linearisation).
pub(crate) fn solve_transposed<const N: usize, const K: usize>(l: &SMatrix<f64, N, N>, xt: &mut SMatrix<f64, K, N>) {
    for i in 0..N {
        for j in 0..i {
            let (done, mut rest) = xt.columns_range_pair_mut(j, i);
            rest.column_mut(0).axpy(-l[(i, j)], &done.column(0), 1.0);
        }
        xt.column_mut(i).scale_mut(1.0 / l[(i, i)]);
    }
    for i in (0..N).rev() {
        for j in (i + 1)..N {
            let (mut target, source) = xt.columns_range_pair_mut(i, j);
            target.column_mut(0).axpy(-l[(j, i)], &source.column(0), 1.0);
        }
        xt.column_mut(i).scale_mut(1.0 / l[(i, i)]);
    }
}

/// LU factorisation with partial pivoting of a small fixed-size matrix.
/// nalgebra's `LU` needs dimension bounds that const generic code cannot
/// state (`ToTypenum`), so the 20 lines of Gaussian elimination are here.
/// The matrix is I - dt F's Schur complement: diagonally dominant for
/// small dt, never singular for a physical model (a zero pivot is left
/// unit, which an unphysical input would show as a non-finite covariance).
pub(crate) struct Lu<const N: usize> {
    lu: SMatrix<f64, N, N>,
    pivots: [usize; N],
}

impl<const N: usize> Lu<N> {
    pub(crate) fn new(mut a: SMatrix<f64, N, N>) -> Self {
        let mut pivots = [0; N];
        for k in 0..N {
            let mut best = k;
            for i in (k + 1)..N {
                if a[(i, k)].abs() > a[(best, k)].abs() {
                    best = i;
                }
            }
            pivots[k] = best;
            if best != k {
                a.swap_rows(k, best);
            }
            let pivot = a[(k, k)];
            if pivot == 0.0 {
                continue;
            }
            for i in (k + 1)..N {
                let l = a[(i, k)] / pivot;
                a[(i, k)] = l;
                for j in (k + 1)..N {
                    a[(i, j)] -= l * a[(k, j)];
                }
            }
        }
        Self { lu: a, pivots }
    }

    pub(crate) fn inverse(&self) -> SMatrix<f64, N, N> {
        let mut out = SMatrix::<f64, N, N>::identity();
        for j in 0..N {
            let column = self.solve(&out.column(j).into_owned());
            out.set_column(j, &column);
        }
        out
    }

    fn solve(&self, b: &nalgebra::SVector<f64, N>) -> nalgebra::SVector<f64, N> {
        let mut x = *b;
        for k in 0..N {
            x.swap_rows(k, self.pivots[k]);
        }
        for i in 0..N {
            for j in 0..i {
                x[i] -= self.lu[(i, j)] * x[j];
            }
        }
        for i in (0..N).rev() {
            for j in (i + 1)..N {
                x[i] -= self.lu[(i, j)] * x[j];
            }
            let d = self.lu[(i, i)];
            if d != 0.0 {
                x[i] /= d;
            }
        }
        x
    }
}

/// Copies the upper triangle onto the lower.
pub(crate) fn mirror_upper<const NX: usize>(p: &mut SMatrix<f64, NX, NX>) {
    for j in 0..NX {
        for i in (j + 1)..NX {
            p[(i, j)] = p[(j, i)];
        }
    }
}

/// Rows 0..r of columns r.. from the lower part of columns 0..r: the
/// symmetric completion of a matrix whose first r columns were written whole.
pub(crate) fn mirror_lower_columns<const NX: usize>(p: &mut SMatrix<f64, NX, NX>, r: usize) {
    for j in r..NX {
        for i in 0..r {
            p[(i, j)] = p[(j, i)];
        }
    }
}

/// Replaces P by (P + P^T) / 2.
pub(crate) fn symmetrize<const NX: usize>(p: &mut SMatrix<f64, NX, NX>) {
    for i in 0..NX {
        for j in (i + 1)..NX {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn lu_inverse_inverts_a_matrix_that_needs_pivoting() {
        // A zero leading entry: without row exchanges the elimination divides by zero.
        let a = Matrix3::new(0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0);
        let inv = Lu::new(a).inverse();
        assert!((a * inv - Matrix3::identity()).abs().max() < 1e-15, "{}", a * inv);
    }

    #[test]
    fn solve_transposed_solves_every_right_hand_side() {
        let a = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        let l = a.cholesky().unwrap().l();
        let b = nalgebra::Matrix2x3::new(1.0, 2.0, 3.0, -1.0, 0.5, 0.0);
        let mut xt = b;
        solve_transposed(&l, &mut xt);
        for k in 0..2 {
            let x: Vector3<f64> = xt.row(k).transpose();
            assert!((a * x - b.row(k).transpose()).norm() < 1e-14);
        }
    }
}
