//! The mass matrix M(q) is symmetric positive definite everywhere, it is
//! the matrix of the kinetic energy, and Kane's M is the Hessian's M.
//!
//! Why: T = 1/2 v^T M v > 0 for every non-zero speed of a system of
//! positive masses; the simulator's Cholesky solve and the estimators'
//! physics rest on it. A sign error in a body velocity, an inertia added to
//! the wrong speed or a dropped cross term breaks symmetry or definiteness;
//! a mass matrix derived apart from the energy (Kane's form) that drifted
//! from it breaks the equalities.

use estimator::nalgebra::{DMatrix, SVector};
use estimator::{GeneratedModel, Model, Workspace};
use property_tests::{configuration, max_abs, rates, runner, test_every_model, RATE_RANGE};

/// Symmetric to rounding: M is assembled symmetrically by the generator,
/// so anything above a few ulps is a bug (measured: 0).
const SYMMETRY_TOLERANCE: f64 = 1e-14;
/// T against 1/2 v^T M v: two summations of the same terms in different
/// orders (measured 4e-16 relative); 1e-13 is a few hundred ulps.
const ENERGY_TOLERANCE: f64 = 1e-13;

fn mass_matrix_is_symmetric_positive_definite<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    runner(256)
        .run(&configuration::<G, NQ, NV, NU, NF>(), |q| {
            let m = estimator::compute_mass_matrix(&model, &mut Workspace::new(), &q).unwrap();
            let asym = max_abs((m - m.transpose()).as_slice());
            proptest::prop_assert!(asym <= SYMMETRY_TOLERANCE * max_abs(m.as_slice()), "asymmetry {asym}");
            let eig = DMatrix::from_column_slice(NV, NV, m.as_slice()).symmetric_eigenvalues();
            proptest::prop_assert!(eig.min() > 0.0, "eigenvalues {eig}");
            Ok(())
        })
        .unwrap();
}

fn kinetic_energy_is_half_v_m_v<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE));
    runner(256)
        .run(&strategy, |(q, v)| {
            let mut ws = Workspace::new();
            let t = estimator::compute_kinetic_energy(&model, &mut ws, &q, &v).unwrap();
            let m = estimator::compute_mass_matrix(&model, &mut ws, &q).unwrap();
            let quadratic = 0.5 * v.dot(&(m * v));
            proptest::prop_assert!(
                (t - quadratic).abs() <= ENERGY_TOLERANCE * t.abs().max(1e-3),
                "T {t} vs {quadratic}"
            );
            Ok(())
        })
        .unwrap();
}

fn kane_mass_matrix_equals_the_hessian_of_t<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    // The simulator's dynamics use M in Kane's form; the terms use the
    // Hessian of T. Two derivations, one matrix.
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    runner(128)
        .run(&configuration::<G, NQ, NV, NU, NF>(), |q| {
            let mut ws = Workspace::new();
            let m = estimator::compute_mass_matrix(&model, &mut ws, &q).unwrap();
            let (v, u) = (SVector::<f64, NV>::zeros(), SVector::<f64, NU>::zeros());
            let kane = estimator::compute_dynamics(&model, &mut ws, &q, &v, &u).unwrap().mass_matrix;
            proptest::prop_assert!(max_abs((m - kane).as_slice()) <= 1e-14 * max_abs(m.as_slice()));
            Ok(())
        })
        .unwrap();
}

test_every_model!(
    mass_matrix_is_symmetric_positive_definite,
    kinetic_energy_is_half_v_m_v,
    kane_mass_matrix_equals_the_hessian_of_t
);
