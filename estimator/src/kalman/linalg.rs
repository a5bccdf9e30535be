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

/// Solves L L^T X = B for four right-hand sides side by side (entry i of
/// each in `b[i]`, overwritten with X): every step is a fixed four-wide
/// operation, which the compiler vectorises whatever the run-time number
/// of right-hand sides that a caller splits into fours. Only L's lower
/// triangle is read.
pub(crate) fn solve_four<const N: usize>(l: &SMatrix<f64, N, N>, b: &mut [[f64; 4]; N]) {
    for i in 0..N {
        let (done, rest) = b.split_at_mut(i);
        let mut x = rest[0];
        for (j, d) in done.iter().enumerate() {
            let a = l[(i, j)];
            for k in 0..4 {
                x[k] -= a * d[k];
            }
        }
        let inv = 1.0 / l[(i, i)];
        rest[0] = x.map(|v| v * inv);
    }
    for i in (0..N).rev() {
        let (head, later) = b.split_at_mut(i + 1);
        let mut x = head[i];
        for (k, d) in later.iter().enumerate() {
            let a = l[(i + 1 + k, i)];
            for m in 0..4 {
                x[m] -= a * d[m];
            }
        }
        let inv = 1.0 / l[(i, i)];
        head[i] = x.map(|v| v * inv);
    }
}

/// y += a x on slices of one length: the loop the compiler vectorises,
/// where nalgebra's generic axpy on a view keeps its bounds checks
/// (y + (-a) x and y - a x round alike, so results are unchanged).
#[inline(always)]
pub(crate) fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// Four [`axpy`]s into one target in a single pass,
/// y = (((y + a0 x0) + a1 x1) + a2 x2) + a3 x3: the additions in the order
/// of the four separate axpys, so it rounds alike, with a quarter of the
/// target's loads and stores.
#[inline(always)]
pub(crate) fn axpy4(y: &mut [f64], a: [f64; 4], x: [&[f64]; 4]) {
    let [x0, x1, x2, x3] = x;
    for ((((y, x0), x1), x2), x3) in y.iter_mut().zip(x0).zip(x1).zip(x2).zip(x3) {
        *y = (((*y + a[0] * x0) + a[1] * x1) + a[2] * x2) + a[3] * x3;
    }
}

/// Whether every entry is finite. x * 0 is 0 for a finite x and NaN
/// otherwise; four independent sums let the compiler vectorise what one
/// running sum (each add waiting for the last) would serialise.
pub(crate) fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    let entries = m.as_slice();
    let mut lanes = [0.0f64; 4];
    let mut chunks = entries.chunks_exact(4);
    for chunk in &mut chunks {
        for (lane, x) in lanes.iter_mut().zip(chunk) {
            *lane += x * 0.0;
        }
    }
    let tail: f64 = chunks.remainder().iter().map(|x| x * 0.0).sum();
    lanes.iter().sum::<f64>() + tail == 0.0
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

    /// A^-1, every right-hand side at once and transposed: row i of the
    /// solution is column i of `xt`, so each substitution step is an axpy
    /// down a contiguous column of fixed length. Each entry sees the same
    /// operations in the same order as a solve column by column (x_i - l x_j
    /// and x_i + (-l) x_j round alike), so the result is that solve's, at a
    /// third of its instructions.
    pub(crate) fn inverse(&self) -> SMatrix<f64, N, N> {
        let mut xt = SMatrix::<f64, N, N>::identity();
        for k in 0..N {
            xt.swap_columns(k, self.pivots[k]);
        }
        let columns = &mut xt.data.0;
        for i in 0..N {
            let (done, rest) = columns.split_at_mut(i);
            for (j, source) in done.iter().enumerate() {
                axpy(&mut rest[0], -self.lu[(i, j)], source);
            }
        }
        for i in (0..N).rev() {
            let (head, later) = columns.split_at_mut(i + 1);
            for (k, source) in later.iter().enumerate() {
                axpy(&mut head[i], -self.lu[(i, i + 1 + k)], source);
            }
            let d = self.lu[(i, i)];
            if d != 0.0 {
                for x in head[i].iter_mut() {
                    *x /= d;
                }
            }
        }
        xt.transpose()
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

    /// The lane-wise finiteness check sees a NaN or an infinity anywhere,
    /// in the four lanes and in the tail past the last full chunk (19 x 19
    /// has 361 entries: one in the tail), and passes huge finite values
    /// (whose products with 0 are 0, not an overflow).
    #[test]
    fn all_finite_sees_every_entry() {
        let finite = SMatrix::<f64, 19, 19>::from_fn(|i, j| if (i + j) % 2 == 0 { f64::MAX } else { -1e-300 });
        assert!(all_finite(&finite));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..361 {
                let mut m = finite;
                m.as_mut_slice()[k] = bad;
                assert!(!all_finite(&m), "{bad} at entry {k}");
            }
        }
    }

    #[test]
    fn lu_inverse_inverts_a_matrix_that_needs_pivoting() {
        // A zero leading entry: without row exchanges the elimination divides by zero.
        let a = Matrix3::new(0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0);
        let inv = Lu::new(a).inverse();
        assert!((a * inv - Matrix3::identity()).abs().max() < 1e-15, "{}", a * inv);
    }

    #[test]
    fn solve_four_solves_each_right_hand_side() {
        let a = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        let l = a.cholesky().unwrap().l();
        let b = [[1.0, 2.0, 0.0, -3.0], [-1.0, 0.5, 0.0, 1.0], [0.25, 0.0, 0.0, 2.0]];
        let mut x = b;
        solve_four(&l, &mut x);
        for k in 0..4 {
            let (xk, bk) = (Vector3::new(x[0][k], x[1][k], x[2][k]), Vector3::new(b[0][k], b[1][k], b[2][k]));
            assert!((a * xk - bk).norm() < 1e-14, "right-hand side {k}");
        }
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
