//! J_EE is the derivative of x_EE.
//!
//! Why: the external force enters the dynamics as J_EE^T f, and every
//! estimate divides by J_EE^T; a Jacobian that disagrees with the position
//! it claims to differentiate (a column for the wrong coordinate, a missing
//! chain-rule term for the base angle) misplaces the estimated force.
//! Reference: central differences of x_EE, step 1e-6, error about 1e-10.

use estimator::{GeneratedModel, Model, Workspace};
use property_tests::{configuration, max_abs, runner, test_every_model};

const STEP: f64 = 1e-6;
const TOLERANCE: f64 = 1e-8;

fn jacobian_is_the_derivative_of_the_ee_position<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    runner(256)
        .run(&configuration::<G, NQ, NU, NF>(), |q| {
            let mut ws = Workspace::new();
            let j = estimator::compute_ee_jacobian(&model, &mut ws, &q).unwrap();
            let numeric = sim::fd::jacobian(&q, STEP, |x| estimator::compute_ee_position(&model, &mut ws, x)).unwrap();
            proptest::prop_assert!(max_abs((j - numeric).as_slice()) <= TOLERANCE, "{j}\nvs\n{numeric}");
            Ok(())
        })
        .unwrap();
}

test_every_model!(jacobian_is_the_derivative_of_the_ee_position);
