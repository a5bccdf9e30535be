//! J_EE is the derivative of x_EE along the motion: J_EE v = d x_EE/dt.
//!
//! Why: the external force enters the dynamics as J_EE^T f, and every
//! estimate divides by J_EE^T; a Jacobian that disagrees with the position
//! it claims to differentiate (a column for the wrong speed, a missing
//! chain-rule term for the base attitude, the angular velocity taken in
//! the world frame instead of the body frame) misplaces the estimated
//! force. Reference: central differences of x_EE on the manifold,
//! q (+) h e_j, step 1e-6: truncation and rounding about 1e-10.

use estimator::nalgebra::DVector;
use estimator::{GeneratedModel, Model, Workspace};
use modelcheck::fd::manifold;
use property_tests::{configuration, max_abs, runner, test_every_model};

/// 20 times the largest measured error (5e-10, `am verify`): the
/// difference's error, not the Jacobian's.
const TOLERANCE: f64 = 1e-8;

fn jacobian_is_the_derivative_of_the_ee_position<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    runner(256)
        .run(&configuration::<G, NQ, NV, NU, NF>(), |q| {
            let mut ws = Workspace::new();
            let j = estimator::compute_ee_jacobian(&model, &mut ws, &q).unwrap();
            let numeric = manifold::jacobian::<G, estimator::Error, NQ, NV, NU, NF>(&q, |x| {
                estimator::compute_ee_position(&model, &mut ws, x).map(|p| DVector::from_column_slice(p.as_slice()))
            })
            .unwrap();
            let err = max_abs(
                (DVector::from_column_slice(j.as_slice()) - DVector::from_column_slice(numeric.as_slice())).as_slice(),
            );
            proptest::prop_assert!(err <= TOLERANCE, "{j}\nvs\n{numeric}");
            Ok(())
        })
        .unwrap();
}

test_every_model!(jacobian_is_the_derivative_of_the_ee_position);
