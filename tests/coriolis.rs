//! Mdot - 2C is skew-symmetric, C(q, 0) = 0, and C qd is the Coriolis vector.
//!
//! Why: with C built from Christoffel symbols, Mdot = C + C^T exactly, so
//! Mdot - 2C = C^T - C; and C is linear in qd. Passivity-based controllers
//! and the momentum observer rely on the first identity. A Christoffel
//! symbol with swapped indices keeps C qd right for some states but breaks
//! skew-symmetry; a velocity-independent term in C breaks C(q, 0) = 0.
//! Mdot is taken by central differences of M along qd (step 1e-6 s).

use estimator::nalgebra::SVector;
use estimator::{GeneratedModel, Model, Workspace};
use property_tests::{configuration, max_abs, rates, runner, test_every_model, RATE_RANGE};

const STEP: f64 = 1e-6;
/// Central-difference error of Mdot, relative to |Mdot|.
const DIFFERENCE_TOLERANCE: f64 = 1e-7;

fn mdot_minus_2c_is_skew<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NU, NF>(), rates::<NQ>(RATE_RANGE));
    runner(128)
        .run(&strategy, |(q, qd)| {
            let mut ws = Workspace::new();
            let m_plus = estimator::compute_mass_matrix(&model, &mut ws, &(q + qd * STEP)).unwrap();
            let m_minus = estimator::compute_mass_matrix(&model, &mut ws, &(q - qd * STEP)).unwrap();
            let m_dot = (m_plus - m_minus) / (2.0 * STEP);
            let c = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &qd).unwrap();
            let n = m_dot - c * 2.0;
            let scale = max_abs(m_dot.as_slice()).max(1.0);
            proptest::prop_assert!(max_abs((n + n.transpose()).as_slice()) <= DIFFERENCE_TOLERANCE * scale);
            // Mdot = C + C^T, the identity the momentum observer uses
            proptest::prop_assert!(max_abs((m_dot - c - c.transpose()).as_slice()) <= DIFFERENCE_TOLERANCE * scale);
            Ok(())
        })
        .unwrap();
}

fn coriolis_vanishes_at_rest_and_matches_the_vector_form<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NU, NF>(), rates::<NQ>(RATE_RANGE));
    runner(128)
        .run(&strategy, |(q, qd)| {
            let mut ws = Workspace::new();
            let c0 = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &SVector::zeros()).unwrap();
            proptest::prop_assert_eq!(max_abs(c0.as_slice()), 0.0);
            let c = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &qd).unwrap();
            let vector = estimator::compute_coriolis(&model, &mut ws, &q, &qd).unwrap();
            proptest::prop_assert!(
                max_abs((c * qd - vector).as_slice()) <= 1e-13 * max_abs(vector.as_slice()).max(1.0)
            );
            // C is linear in qd: C(q, 2 qd) = 2 C(q, qd)
            let c2 = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &(qd * 2.0)).unwrap();
            proptest::prop_assert!(max_abs((c2 - c * 2.0).as_slice()) <= 1e-13 * max_abs(c.as_slice()).max(1.0));
            Ok(())
        })
        .unwrap();
}

test_every_model!(mdot_minus_2c_is_skew, coriolis_vanishes_at_rest_and_matches_the_vector_form);

/// Step of the central difference of T in q.
const GRADIENT_STEP: f64 = 1e-6;

fn beta_uses_c_transpose_qd_equal_to_dt_dq<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    // The momentum observer's beta = G + K + D qd - C^T qd relies on
    // C^T qd = dT/dq (true for any C with Mdot = C + C^T). Checked three ways:
    // the Christoffel C against central differences of T, the emitted beta
    // (Kane's form) against the Lagrangian terms, and p = M qd.
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NU, NF>(), rates::<NQ>(RATE_RANGE));
    runner(128)
        .run(&strategy, |(q, qd)| {
            let mut ws = Workspace::new();
            let c = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &qd).unwrap();
            let dt_dq =
                sim::fd::gradient(&q, GRADIENT_STEP, |x| estimator::compute_kinetic_energy(&model, &mut ws, x, &qd))
                    .unwrap();
            let ct_qd = c.transpose() * qd;
            proptest::prop_assert!(
                max_abs((ct_qd - dt_dq).as_slice()) <= DIFFERENCE_TOLERANCE * max_abs(dt_dq.as_slice()).max(1.0)
            );
            let g = estimator::compute_generalized_gravity(&model, &mut ws, &q).unwrap();
            let k = estimator::compute_spring_forces(&model, &mut ws, &q).unwrap();
            let d = estimator::compute_damping_matrix(&model, &mut ws).unwrap();
            let beta = estimator::compute_beta(&model, &mut ws, &q, &qd).unwrap();
            let expected = g + k + d * qd - ct_qd;
            proptest::prop_assert!(
                max_abs((beta - expected).as_slice()) <= 1e-12 * max_abs(expected.as_slice()).max(1.0)
            );
            let m = estimator::compute_mass_matrix(&model, &mut ws, &q).unwrap();
            let p = estimator::compute_momentum(&model, &mut ws, &q, &qd).unwrap();
            proptest::prop_assert!(max_abs((p - m * qd).as_slice()) <= 1e-13 * max_abs(p.as_slice()).max(1.0));
            Ok(())
        })
        .unwrap();
}

test_every_model!(beta_uses_c_transpose_qd_equal_to_dt_dq);
