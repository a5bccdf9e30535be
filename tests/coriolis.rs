//! Mdot - 2C is skew-symmetric, C(q, 0) = 0, C v is the Coriolis vector, and
//! the observer's beta uses C^T v = Mdot v - C v.
//!
//! Why: the emitted C satisfies Mdot = C + C^T exactly (the Christoffel
//! matrix for planar models, the body-level factorisation for spatial
//! ones), so Mdot - 2C = C^T - C; and C is linear in v. Passivity-based
//! controllers and the momentum observer rely on the first identity. A
//! Christoffel symbol with swapped indices, or a body term J'^T I J without
//! its transpose partner, keeps C v right but breaks skew-symmetry; a
//! speed-independent term breaks C(q, 0) = 0; a beta built from dT/dq on a
//! spatial model (where C^T v is not dT/dq) fails the beta check. Mdot is
//! taken by central differences of M along q (+) h v (step 1e-6 s).

use estimator::nalgebra::SVector;
use estimator::{GeneratedModel, Model, Workspace};
use modelcheck::fd::manifold;
use property_tests::{configuration, max_abs, rates, runner, test_every_model, RATE_RANGE};

const STEP: f64 = 1e-6;
/// Central-difference error of Mdot, relative to |Mdot|: measured up to
/// 5e-10 (`am verify`), so 200 times that.
const DIFFERENCE_TOLERANCE: f64 = 1e-7;

fn mdot<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
) -> estimator::nalgebra::SMatrix<f64, NV, NV> {
    let step = |h| manifold::step::<G, NQ, NV, NU, NF>(q, v, h);
    let m_plus = estimator::compute_mass_matrix(model, ws, &step(STEP)).unwrap();
    let m_minus = estimator::compute_mass_matrix(model, ws, &step(-STEP)).unwrap();
    (m_plus - m_minus) / (2.0 * STEP)
}

fn mdot_minus_2c_is_skew<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE));
    runner(128)
        .run(&strategy, |(q, v)| {
            let mut ws = Workspace::new();
            let m_dot = mdot(&model, &mut ws, &q, &v);
            let c = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &v).unwrap();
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
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE));
    runner(128)
        .run(&strategy, |(q, v)| {
            let mut ws = Workspace::new();
            let c0 = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &SVector::zeros()).unwrap();
            proptest::prop_assert_eq!(max_abs(c0.as_slice()), 0.0);
            let c = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &v).unwrap();
            let vector = estimator::compute_coriolis(&model, &mut ws, &q, &v).unwrap();
            proptest::prop_assert!(max_abs((c * v - vector).as_slice()) <= 1e-13 * max_abs(vector.as_slice()).max(1.0));
            // C is linear in v: C(q, 2 v) = 2 C(q, v)
            let c2 = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &(v * 2.0)).unwrap();
            proptest::prop_assert!(max_abs((c2 - c * 2.0).as_slice()) <= 1e-13 * max_abs(c.as_slice()).max(1.0));
            Ok(())
        })
        .unwrap();
}

/// Step of the central difference of T in q.
const GRADIENT_STEP: f64 = 1e-6;

fn beta_uses_c_transpose_v<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    // The momentum observer's beta = G + K + D v - C^T v with
    // C^T v = Mdot v - C v. Checked against the emitted C matrix and Mdot by
    // differences; where v = q' also against dT/dq by differences (the
    // Lagrangian identity C^T q' = dT/dq); and p = M v.
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE));
    runner(128)
        .run(&strategy, |(q, v)| {
            let mut ws = Workspace::new();
            let c = estimator::compute_coriolis_matrix(&model, &mut ws, &q, &v).unwrap();
            let ct_v = c.transpose() * v;
            let from_mdot = mdot(&model, &mut ws, &q, &v) * v - c * v;
            let scale = max_abs(ct_v.as_slice()).max(1.0);
            proptest::prop_assert!(max_abs((ct_v - from_mdot).as_slice()) <= DIFFERENCE_TOLERANCE * scale);
            if G::QUATERNION.is_none() {
                let q_as_v = |x: &SVector<f64, NQ>| SVector::<f64, NV>::from_fn(|i, _| x[i]);
                let dt_dq = modelcheck::fd::gradient(&q_as_v(&q), GRADIENT_STEP, |x| {
                    let q = SVector::<f64, NQ>::from_fn(|i, _| x[i]);
                    estimator::compute_kinetic_energy(&model, &mut ws, &q, &v)
                })
                .unwrap();
                proptest::prop_assert!(max_abs((ct_v - dt_dq).as_slice()) <= DIFFERENCE_TOLERANCE * scale);
            }
            let g = estimator::compute_generalized_gravity(&model, &mut ws, &q).unwrap();
            let k = estimator::compute_spring_forces(&model, &mut ws, &q).unwrap();
            let d = estimator::compute_damping_matrix(&model, &mut ws).unwrap();
            let beta = estimator::compute_beta(&model, &mut ws, &q, &v).unwrap();
            let expected = g + k + d * v - ct_v;
            proptest::prop_assert!(
                max_abs((beta - expected).as_slice()) <= 1e-12 * max_abs(expected.as_slice()).max(1.0)
            );
            let m = estimator::compute_mass_matrix(&model, &mut ws, &q).unwrap();
            let p = estimator::compute_momentum(&model, &mut ws, &q, &v).unwrap();
            proptest::prop_assert!(max_abs((p - m * v).as_slice()) <= 1e-13 * max_abs(p.as_slice()).max(1.0));
            Ok(())
        })
        .unwrap();
}

test_every_model!(
    mdot_minus_2c_is_skew,
    coriolis_vanishes_at_rest_and_matches_the_vector_form,
    beta_uses_c_transpose_v
);
