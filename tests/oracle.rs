//! Every generated model against the independent Newton-Euler oracle
//! (`modelcheck::oracle`: forward kinematics and recursive Newton-Euler in plain
//! Rust, from the model's structure and parameters, sharing nothing with
//! the code generator).
//!
//! Why: the other property tests hold the generated code to itself (the
//! forward dynamics and the estimates come from the same symbolic
//! expressions), so a wrong kinematic formula, a misplaced centre of mass
//! or a sign error in J_EE could cancel between them. Here:
//! * M v' + C v + G from the generated terms equals the oracle's RNEA;
//! * x_EE, J_EE and T equal the oracle's kinematics and body energies;
//! * a force injected through the oracle's own dynamics (M by RNEA column
//!   by column, the force's generalised force from the oracle's Jacobian)
//!   is recovered by the generated dynamic estimate.
//!
//! A link length in the wrong column, a rotation composed in the wrong
//! order or an inertia about the wrong point fails all three.

use estimator::nalgebra::{DMatrix, DVector, SVector};
use estimator::{GeneratedModel, Model, Workspace};
use modelcheck::oracle;
use property_tests::{configuration, inputs, max_abs, rates, runner, test_every_model, ACCELERATION_RANGE, RATE_RANGE};

/// The bound on M v' + C v + G against RNEA (measured 4e-16).
const DYNAMICS_TOLERANCE: f64 = 1e-10;
/// Kinematics and energy: the same quantities summed differently (measured 3e-16).
const KINEMATICS_TOLERANCE: f64 = 1e-12;
/// The recovered force, relative (measured 5e-13: the oracle's M is
/// assembled from differences of RNEA calls).
const RECOVERY_TOLERANCE: f64 = 1e-9;

fn generated_dynamics_match_newton_euler<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE), rates::<NV>(ACCELERATION_RANGE));
    runner(256)
        .run(&strategy, |(q, v, vd)| {
            let mut ws = Workspace::new();
            let m = estimator::compute_mass_matrix(&model, &mut ws, &q).unwrap();
            let c = estimator::compute_coriolis(&model, &mut ws, &q, &v).unwrap();
            let g = estimator::compute_generalized_gravity(&model, &mut ws, &q).unwrap();
            let o = oracle::evaluate::<G, NQ, NV, NU, NF>(model.params(), &q, &v, &vd);
            let generated = m * vd + c + g;
            let scale = max_abs(o.inverse_dynamics.as_slice()).max(1.0);
            proptest::prop_assert!(
                max_abs((generated - o.inverse_dynamics).as_slice()) <= DYNAMICS_TOLERANCE * scale,
                "{generated} vs RNEA {}",
                o.inverse_dynamics
            );
            let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
            proptest::prop_assert!(max_abs((x - o.ee_position).as_slice()) <= KINEMATICS_TOLERANCE * x.norm().max(1.0));
            let j = estimator::compute_ee_jacobian(&model, &mut ws, &q).unwrap();
            let jd = DMatrix::from_column_slice(NF, NV, j.as_slice());
            proptest::prop_assert!(max_abs((jd - &o.ee_jacobian).as_slice()) <= KINEMATICS_TOLERANCE);
            let t = estimator::compute_kinetic_energy(&model, &mut ws, &q, &v).unwrap();
            proptest::prop_assert!((t - o.kinetic_energy).abs() <= KINEMATICS_TOLERANCE * t.max(1.0));
            Ok(())
        })
        .unwrap();
}

fn a_force_injected_through_newton_euler_is_recovered<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (
        configuration::<G, NQ, NV, NU, NF>(),
        rates::<NV>(RATE_RANGE),
        inputs::<G, NQ, NV, NU, NF>(),
        rates::<NF>(2.0),
    );
    runner(128)
        .run(&strategy, |(q, v, u, f)| {
            let p = model.params();
            // The oracle's forward dynamics: M from RNEA with unit
            // accelerations, the bias at zero acceleration.
            let zero = SVector::<f64, NV>::zeros();
            let bias = oracle::evaluate::<G, NQ, NV, NU, NF>(p, &q, &v, &zero);
            let m = DMatrix::from_fn(NV, NV, |r, c| {
                let e = SVector::<f64, NV>::from_fn(|i, _| f64::from(u8::from(i == c)));
                oracle::inverse_dynamics::<G, NQ, NV, NU, NF>(estimator::Parameters::as_slice(p), &q, &zero, &e)[r]
                    - oracle::inverse_dynamics::<G, NQ, NV, NU, NF>(
                        estimator::Parameters::as_slice(p),
                        &q,
                        &zero,
                        &zero,
                    )[r]
            });
            let applied = &bias.input_matrix * DVector::from_column_slice(u.as_slice())
                + DVector::from_column_slice(oracle::ee_force::<G, NQ, NV, NU, NF>(p, &q, &f).as_slice())
                - DVector::from_column_slice((bias.inverse_dynamics + bias.passive).as_slice());
            let vd = m.cholesky().unwrap().solve(&applied);
            let vd = SVector::<f64, NV>::from_column_slice(vd.as_slice());
            let e = estimator::dynamic_estimate(&model, &mut Workspace::new(), &q, &v, &vd, &u).unwrap();
            let err = max_abs((e.force - f).as_slice());
            proptest::prop_assert!(
                err <= RECOVERY_TOLERANCE * max_abs(f.as_slice()).max(1.0),
                "error {err} N for f = {f}"
            );
            Ok(())
        })
        .unwrap();
}

test_every_model!(generated_dynamics_match_newton_euler, a_force_injected_through_newton_euler_is_recovered);
