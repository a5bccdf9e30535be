//! The mass matrix M(q) is symmetric positive definite everywhere.
//!
//! Why: M is the Hessian of the kinetic energy T = 1/2 qd^T M qd, and T > 0
//! for every non-zero velocity of a system of positive masses. The
//! simulator's Cholesky solve and the estimators' physics rest on it. A sign
//! error in a body velocity, an inertia added to the wrong coordinate or a
//! dropped cross term breaks symmetry or definiteness.

use estimator::nalgebra::DMatrix;
use estimator::{GeneratedModel, Model, Workspace};
use property_tests::{configuration, max_abs, runner, test_every_model};

/// Symmetric to rounding.
const SYMMETRY_TOLERANCE: f64 = 1e-14;

fn mass_matrix_is_symmetric_positive_definite<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    runner(256)
        .run(&configuration::<G, NQ, NU, NF>(), |q| {
            let m = estimator::compute_mass_matrix(&model, &mut Workspace::new(), &q).unwrap();
            let asym = max_abs((m - m.transpose()).as_slice());
            proptest::prop_assert!(asym <= SYMMETRY_TOLERANCE * max_abs(m.as_slice()), "asymmetry {asym}");
            let eig = DMatrix::from_column_slice(NQ, NQ, m.as_slice()).symmetric_eigenvalues();
            proptest::prop_assert!(eig.min() > 0.0, "eigenvalues {eig}");
            Ok(())
        })
        .unwrap();
}

fn kane_mass_matrix_equals_the_hessian_of_t<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    // The simulator's dynamics use M in Kane's form; the terms use the
    // Hessian of T. Two derivations, one matrix.
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    runner(128)
        .run(&configuration::<G, NQ, NU, NF>(), |q| {
            let mut ws = Workspace::new();
            let m = estimator::compute_mass_matrix(&model, &mut ws, &q).unwrap();
            let (qd, u) = (estimator::nalgebra::SVector::zeros(), estimator::nalgebra::SVector::zeros());
            let kane = estimator::compute_dynamics(&model, &mut ws, &q, &qd, &u).unwrap().mass_matrix;
            proptest::prop_assert!(max_abs((m - kane).as_slice()) <= 1e-14 * max_abs(m.as_slice()));
            Ok(())
        })
        .unwrap();
}

test_every_model!(mass_matrix_is_symmetric_positive_definite, kane_mass_matrix_equals_the_hessian_of_t);
