//! Linear-quadratic regulator gains from the continuous algebraic Riccati
//! equation A^T P + P A - P B R^-1 B^T P + Q = 0, solved in code.
//!
//! Method: the matrix sign function of the Hamiltonian
//! H = [A, -B R^-1 B^T; -Q, -A^T] (Roberts 1971, with determinant scaling,
//! Byers 1987). Its stable invariant subspace gives P from
//! [W12; W22 + I] P = -[W11 + I; W21] with W = sign(H). Robust for the
//! small, well-posed systems of a flight controller; no Schur form needed.

use nalgebra::DMatrix;

/// Why no stabilising solution was found.
#[derive(Clone, Debug, PartialEq)]
pub enum LqrError {
    /// Matrices of mismatched sizes (which ones, in words).
    Dimensions(String),
    /// A matrix in the iteration became singular (e.g. an unstabilisable pair).
    Singular,
    /// The sign iteration did not converge.
    NotConverged {
        /// Iterations run.
        iterations: usize,
    },
}

impl std::fmt::Display for LqrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LqrError::Dimensions(s) => write!(f, "LQR: {s}"),
            LqrError::Singular => write!(f, "LQR: the Hamiltonian iteration became singular (is (A, B) stabilisable?)"),
            LqrError::NotConverged { iterations } => write!(f, "LQR: no convergence in {iterations} iterations"),
        }
    }
}

impl std::error::Error for LqrError {}

const MAX_ITERATIONS: usize = 100;
const CONVERGENCE: f64 = 1e-13;

/// The stabilising solution P of the continuous algebraic Riccati equation.
pub fn care(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, LqrError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(LqrError::Dimensions(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?} do not fit together",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    let r_inv = r.clone().try_inverse().ok_or(LqrError::Singular)?;
    let g = b * r_inv * b.transpose();
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let mut w = h;
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let det = w.clone().lu().determinant().abs();
        if !(det.is_finite() && det > 0.0) {
            return Err(LqrError::Singular);
        }
        let c = det.powf(-1.0 / (2 * n) as f64);
        let inv = w.clone().try_inverse().ok_or(LqrError::Singular)?;
        let next = (&w * c + inv / c) * 0.5;
        let change = (&next - &w).norm() / next.norm();
        w = next;
        if change < CONVERGENCE {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LqrError::NotConverged { iterations: MAX_ITERATIONS });
    }
    let identity = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + &identity));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w.view((0, 0), (n, n)) + &identity)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w.view((n, 0), (n, n))));
    let p = lhs.svd(true, true).solve(&rhs, 1e-14).map_err(|_| LqrError::Singular)?;
    Ok((&p + p.transpose()) * 0.5)
}

/// LQR gain K = R^-1 B^T P for u = -K x.
pub fn lqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, LqrError> {
    let p = care(a, b, q, r)?;
    let r_inv = r.clone().try_inverse().ok_or(LqrError::Singular)?;
    Ok(r_inv * b.transpose() * p)
}

/// Residual of the Riccati equation, for tests and diagnostics.
pub fn riccati_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let r_inv = r.clone().try_inverse().expect("R is invertible");
    a.transpose() * p + p * a - p * b * r_inv * b.transpose() * p + q
}

#[cfg(test)]
mod tests {
    use super::*;

    fn double_integrator(b: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        (DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]), DMatrix::from_row_slice(2, 1, &[0.0, b]))
    }

    #[test]
    fn double_integrator_matches_the_closed_form() {
        // x'' = b u, Q = diag(q1, q2), R = r: K = [sqrt(q1/r), sqrt(q2/r + 2 sqrt(q1/r)/b)]
        let (b_val, q1, q2, r_val) = (263.0, 400.0, 1.0, 4.0);
        let (a, b) = double_integrator(b_val);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&[q1, q2]));
        let r = DMatrix::from_element(1, 1, r_val);
        let k = lqr(&a, &b, &q, &r).unwrap();
        let k1 = (q1 / r_val).sqrt();
        let k2 = (q2 / r_val + 2.0 * k1 / b_val).sqrt();
        assert!((k[0] - k1).abs() < 1e-9 * k1, "{k}");
        assert!((k[1] - k2).abs() < 1e-9 * k2, "{k}");
    }

    #[test]
    fn riccati_residual_vanishes_and_the_loop_is_stable() {
        // Altitude with integral action: states (integral of e, e, ed).
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0 / 0.54]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&[400.0, 100.0, 4.0]));
        let r = DMatrix::from_element(1, 1, 0.25);
        let p = care(&a, &b, &q, &r).unwrap();
        let res = riccati_residual(&a, &b, &q, &r, &p);
        assert!(res.norm() < 1e-9 * p.norm(), "residual {res}");
        assert!(p.clone().symmetric_eigen().eigenvalues.min() > 0.0, "P is positive definite");
        let k = lqr(&a, &b, &q, &r).unwrap();
        let closed = &a - &b * &k;
        for ev in closed.complex_eigenvalues().iter() {
            assert!(ev.re < 0.0, "closed-loop eigenvalue {ev}");
        }
    }

    #[test]
    fn mismatched_dimensions_are_an_error() {
        let (a, b) = double_integrator(1.0);
        let q = DMatrix::identity(3, 3);
        assert!(matches!(lqr(&a, &b, &q, &DMatrix::identity(1, 1)), Err(LqrError::Dimensions(_))));
    }
}
