//! The Moore-Penrose solve f = pinv(J^T) tau, from what the generated code
//! returns: the full-rank solution, J tau and the Gram matrix J J^T.
//!
//! A direction of the force is resolved when its singular value sigma of
//! J^T is above both the rounding floor (`rcond` sigma_max) and the
//! physical threshold of [`crate::Resolution`] (a stated generalised-force
//! noise would move the force along it by noise / sigma); the components
//! along the other directions are set to zero and the estimate says so.
//!
//! With J^T = U S V^T, pinv(J^T) tau = V S^-2 V^T (J tau), and J J^T = V S^2 V^T.
//! The generated code returns the full-rank solution (J J^T)^-1 J tau and the
//! extreme singular values of J^T in closed form; only when J^T is
//! rank-deficient does this module eigen-decompose the small (NF x NF) Gram
//! matrix to build the truncated pseudo-inverse, without ever forming the
//! NQ x NF SVD.

use nalgebra::{ComplexField, SMatrix, SVector};

use crate::Error;

/// The force estimate and how well the end-effector Jacobian conditions it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate<const NF: usize> {
    /// Estimated end-effector force f [N], world frame (dim NF); zero along
    /// the directions it could not resolve.
    pub force: SVector<f64, NF>,
    /// Smallest eigenvalue of J_EE J_EE^T, i.e. sigma_min(J_EE^T)^2.
    pub lambda_min: f64,
    /// Force directions resolved (NF when all are; see [`crate::Resolution`]).
    pub rank: usize,
}

impl<const NF: usize> Estimate<NF> {
    /// A zero force with nothing resolved (the state before any estimate).
    pub fn zero() -> Self {
        Self { force: SVector::zeros(), lambda_min: 0.0, rank: 0 }
    }

    /// Whether every force direction is resolved at the model's stated
    /// generalised-force noise; when not, `force` holds only the resolved
    /// components.
    pub fn resolved(&self) -> bool {
        self.rank == NF
    }

    /// Smallest singular value of J_EE^T: how strongly the worst-observed
    /// force direction shows in the generalised forces (1 for the base
    /// rows of a free-flying model, whose J_EE holds an identity block).
    /// Computed on demand (one square root), off the estimate's hot path.
    pub fn sigma_min(&self) -> f64 {
        ComplexField::sqrt(self.lambda_min)
    }
}

/// Eigenvalues and eigenvectors (columns) of a symmetric matrix, by cyclic
/// Jacobi rotations: exact after one rotation for 2 x 2, a few sweeps for
/// the 3 x 3 and 6 x 6 Gram matrices of spatial models. Allocation-free and
/// no_std; nalgebra's SymmetricEigen needs dimension bounds that const
/// generic code cannot state.
pub(crate) fn symmetric_eigen<const N: usize>(mut a: SMatrix<f64, N, N>) -> (SVector<f64, N>, SMatrix<f64, N, N>) {
    let mut v = SMatrix::<f64, N, N>::identity();
    const MAX_SWEEPS: usize = 32;
    for _ in 0..MAX_SWEEPS {
        let mut off = 0.0;
        let mut diag = 0.0;
        for i in 0..N {
            diag += a[(i, i)] * a[(i, i)];
            for j in (i + 1)..N {
                off += a[(i, j)] * a[(i, j)];
            }
        }
        if off <= f64::EPSILON * f64::EPSILON * diag || off == 0.0 {
            break;
        }
        for p in 0..N {
            for q in (p + 1)..N {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                // Rotation that zeroes a[p][q] (Golub & Van Loan, sym. Schur 2x2).
                let tau = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = tau.signum() / (tau.abs() + ComplexField::sqrt(1.0 + tau * tau));
                let c = 1.0 / ComplexField::sqrt(1.0 + t * t);
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..N {
                    let (vkp, vkq) = (v[(k, p)], v[(k, q)]);
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    (a.diagonal(), v)
}

/// The outputs of a generated estimate function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Solved<const NF: usize> {
    /// (J J^T)^-1 J tau, meaningful when J^T has full rank.
    pub full_rank: SVector<f64, NF>,
    /// [lambda_min, lambda_max] of J J^T: the squared extreme singular values of J^T.
    pub gram_eigenvalues: [f64; 2],
    pub jtau: SVector<f64, NF>,
    pub gram: SMatrix<f64, NF, NF>,
}

impl<const NF: usize> Solved<NF> {
    pub(crate) fn zeros() -> Self {
        Self { full_rank: SVector::zeros(), gram_eigenvalues: [0.0; 2], jtau: SVector::zeros(), gram: SMatrix::zeros() }
    }

    /// The four estimate outputs of a generated function, in order.
    pub fn outputs(&mut self) -> [&mut [f64]; 4] {
        [self.full_rank.as_mut_slice(), &mut self.gram_eigenvalues, self.jtau.as_mut_slice(), self.gram.as_mut_slice()]
    }
}

/// Evaluates generated estimate function `f` (outputs f, gram_eigenvalues,
/// jtau, gram) and solves for the force.
#[inline(always)]
pub(crate) fn solve<W: crate::generated::WorkArrays, const I: usize, const NF: usize>(
    f: &crate::generated::CasadiFunction,
    work: &mut W,
    inputs: [&[f64]; I],
    thresholds: Thresholds,
) -> Result<Estimate<NF>, Error> {
    let mut s = Solved::<NF>::zeros();
    f.call(work, inputs, s.outputs())?;
    estimate(f.name, &s, thresholds)
}

/// The thresholds of one solve: `rcond` relative to sigma_max (rounding)
/// and `sigma_required` absolute (physics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Thresholds {
    pub rcond: f64,
    pub sigma_required: f64,
}

/// Turns the generated outputs into an [`Estimate`], applying the truncated
/// pseudo-inverse when a direction is not resolved: singular values at or
/// below the thresholds are treated as zero, so their force components are
/// set to zero instead of being divided by a small number.
#[inline(always)]
pub(crate) fn estimate<const NF: usize>(
    function: &'static str,
    s: &Solved<NF>,
    thresholds: Thresholds,
) -> Result<Estimate<NF>, Error> {
    let [lambda_min, lambda_max] = s.gram_eigenvalues;
    let cutoff =
        (thresholds.rcond * thresholds.rcond * lambda_max).max(thresholds.sigma_required * thresholds.sigma_required);
    // sigma_min > threshold  <=>  lambda_min > threshold^2
    if lambda_min > cutoff {
        crate::validate::result(function, s.full_rank.as_slice())?;
        return Ok(Estimate { force: s.full_rank, lambda_min, rank: NF });
    }
    truncated(function, s, cutoff)
}

/// The rank-deficient case, out of the hot path.
#[cold]
#[inline(never)]
fn truncated<const NF: usize>(function: &'static str, s: &Solved<NF>, cutoff: f64) -> Result<Estimate<NF>, Error> {
    let [lambda_min, _] = s.gram_eigenvalues;
    crate::validate::result(function, &s.gram_eigenvalues)?;
    crate::validate::result(function, s.gram.as_slice())?;
    crate::validate::result(function, s.jtau.as_slice())?;
    let (lambda, vectors) = symmetric_eigen(s.gram);
    let mut force = SVector::<f64, NF>::zeros();
    let mut rank = 0;
    for i in 0..NF {
        if lambda[i] > cutoff && lambda[i] > 0.0 {
            let v = vectors.column(i);
            force += v * (v.dot(&s.jtau) / lambda[i]);
            rank += 1;
        }
    }
    Ok(Estimate { force, lambda_min, rank })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Matrix3, Vector2};

    const ROUNDING: Thresholds = Thresholds { rcond: 1e-6, sigma_required: 0.0 };

    #[test]
    fn jacobi_diagonalises_a_3x3() {
        let a = Matrix3::new(4.0, 1.0, -2.0, 1.0, 3.0, 0.5, -2.0, 0.5, 5.0);
        let (l, v) = symmetric_eigen(a);
        let rebuilt = v * Matrix3::from_diagonal(&l) * v.transpose();
        assert!((rebuilt - a).abs().max() < 1e-13, "{rebuilt} vs {a}");
        assert!((v.transpose() * v - Matrix3::identity()).abs().max() < 1e-14);
        // trace and determinant are invariants
        assert!((l.sum() - a.trace()).abs() < 1e-13);
        assert!((l.product() - a.determinant()).abs() < 1e-12);
    }

    fn solved(f: Vector2<f64>, gram: Matrix2<f64>, jtau: Vector2<f64>) -> Solved<2> {
        let (l, _) = symmetric_eigen(gram);
        Solved { full_rank: f, gram_eigenvalues: [l.min().max(0.0), l.max()], jtau, gram }
    }

    #[test]
    fn rank_deficient_gram_uses_the_truncated_pseudo_inverse() {
        // J J^T = [[2, 0], [0, 0]]: only the first force component is
        // observable; the generated full-rank solution is garbage.
        let gram = Matrix2::new(2.0, 0.0, 0.0, 0.0);
        let jtau = Vector2::new(3.0, 0.0);
        let e = estimate("test", &solved(Vector2::new(f64::INFINITY, f64::NAN), gram, jtau), ROUNDING).unwrap();
        assert_eq!(e.rank, 1);
        assert_eq!(e.sigma_min(), 0.0);
        assert!((e.force - Vector2::new(1.5, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn nearly_singular_within_tolerance_is_truncated_not_amplified() {
        // sigma_min = 1e-9 sigma_max: below rcond = 1e-6, so the component
        // along the weak direction is dropped instead of divided by 1e-18.
        let gram = Matrix2::new(1.0, 0.0, 0.0, 1e-18);
        let jtau = Vector2::new(2.0, 1e-12);
        let e = estimate("test", &solved(Vector2::new(2.0, 1e6), gram, jtau), ROUNDING).unwrap();
        assert_eq!(e.rank, 1);
        assert!((e.force - Vector2::new(2.0, 0.0)).norm() < 1e-12, "{}", e.force);
        // With a looser tolerance the same system is solved in full.
        let e = estimate(
            "test",
            &solved(Vector2::new(2.0, 1e6), gram, jtau),
            Thresholds { rcond: 1e-12, sigma_required: 0.0 },
        )
        .unwrap();
        assert_eq!(e.rank, 2);
    }

    #[test]
    fn full_rank_gram_keeps_the_generated_solution() {
        let gram = Matrix2::new(2.0, 0.5, 0.5, 1.0);
        let f = Vector2::new(0.25, -1.0);
        let e = estimate("test", &solved(f, gram, gram * f), ROUNDING).unwrap();
        assert_eq!(e.rank, 2);
        assert_eq!(e.force, f);
        let smallest = (1.5 - (0.25f64 + 0.25).sqrt()).sqrt();
        assert!((e.sigma_min() - smallest).abs() < 1e-14);
    }

    #[test]
    fn non_finite_generated_output_is_an_error() {
        let bad = Vector2::new(f64::NAN, 0.0);
        let err = estimate("test", &solved(bad, Matrix2::identity(), Vector2::zeros()), ROUNDING).unwrap_err();
        assert_eq!(err, Error::NonFiniteResult { function: "test", index: 0 });
    }

    #[test]
    fn a_direction_below_the_physical_threshold_is_not_resolved() {
        // sigma = (1, 0.005): well conditioned for rounding (rcond 5e-3 >> 1e-6),
        // but a 0.01 N m torque error would move the weak component by 2 N.
        let gram = Matrix2::new(1.0, 0.0, 0.0, 0.005 * 0.005);
        let f = Vector2::new(0.3, 40.0);
        let s = solved(f, gram, gram * f);
        let physical = Thresholds { rcond: 1e-6, sigma_required: 0.01 };
        let e = estimate("test", &s, physical).unwrap();
        assert_eq!(e.rank, 1);
        assert!(!e.resolved());
        assert!((e.force - Vector2::new(0.3, 0.0)).norm() < 1e-12, "{}", e.force);
        let e = estimate("test", &s, ROUNDING).unwrap();
        assert!(e.resolved() && (e.force - f).norm() < 1e-9);
    }
}
