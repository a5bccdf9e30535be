//! The estimates recover a force that is known to act.
//!
//! Dynamic (paper eq. 2): at a random state, input and end-effector force
//! f, the accelerations of the forward dynamics with J_EE^T f added are
//! exactly what the model predicts; handed those accelerations, the
//! dynamic estimate must return f (to 1e-9 relative, where J_EE^T has full
//! rank, which the free-flying base guarantees).
//!
//! Static (paper eq. 3): at a static equilibrium (qd = 0, qdd = 0) the
//! static and dynamic equations coincide, so the static estimate must
//! return the force that holds the equilibrium. The equilibrium is found by
//! Newton's method on the base orientation, arm angles and rotor thrusts.
//!
//! A sign error in J_EE^T f, a pseudo-inverse of the wrong matrix or an
//! input matrix that disagrees with the dynamics fails these.

use estimator::nalgebra::{DMatrix, DVector, SVector};
use estimator::{GeneratedModel, InputKind, Model, Workspace};
use property_tests::{configuration, inputs, max_abs, rates, runner, test_every_model, RATE_RANGE};

/// Largest sampled end-effector force component [N].
const FORCE_RANGE: f64 = 2.0;
/// The bound on the recovered force.
const RECOVERY_TOLERANCE: f64 = 1e-9;

fn force<const NF: usize>(range: f64) -> impl proptest::strategy::Strategy<Value = SVector<f64, NF>> {
    rates::<NF>(range)
}

fn dynamic_estimate_recovers_an_injected_force<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let strategy = (
        configuration::<G, NQ, NU, NF>(),
        rates::<NQ>(RATE_RANGE),
        inputs::<G, NQ, NU, NF>(),
        force::<NF>(FORCE_RANGE),
    );
    runner(512)
        .run(&strategy, |(q, qd, u, f)| {
            let mut ws = Workspace::new();
            let qdd = estimator::compute_forward_dynamics(&model, &mut ws, &q, &qd, &u, &f).unwrap();
            let e = estimator::dynamic_estimate(&model, &mut ws, &q, &qd, &qdd, &u).unwrap();
            proptest::prop_assert_eq!(e.rank, NF);
            let err = max_abs((e.force - f).as_slice());
            proptest::prop_assert!(
                err <= RECOVERY_TOLERANCE * max_abs(f.as_slice()).max(1.0),
                "error {err} N for f = {f}"
            );
            Ok(())
        })
        .unwrap();
}

fn arm_only_and_weighted_estimates_recover_an_injected_force<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    // Same construction; the arm's joint rows alone determine f wherever
    // J_arm^T has full rank, and any positive weights give the same exact f.
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let strategy = (
        configuration::<G, NQ, NU, NF>(),
        rates::<NQ>(RATE_RANGE),
        inputs::<G, NQ, NU, NF>(),
        force::<NF>(FORCE_RANGE),
        rates::<NQ>(1.0),
    );
    runner(256)
        .run(&strategy, |(q, qd, u, f, w)| {
            let mut ws = Workspace::new();
            let qdd = estimator::compute_forward_dynamics(&model, &mut ws, &q, &qd, &u, &f).unwrap();
            let scale = max_abs(f.as_slice()).max(1.0);
            let e = estimator::arm_only_estimate(&model, &mut ws, &q, &qd, &qdd, &u).unwrap();
            if e.rank == NF && e.sigma_min() > 1e-3 {
                let err = max_abs((e.force - f).as_slice());
                // Conditioning of the arm rows alone amplifies rounding by 1/sigma_min.
                proptest::prop_assert!(
                    err <= RECOVERY_TOLERANCE * scale / e.sigma_min().min(1.0),
                    "arm-only error {err}"
                );
            }
            let weights = w.map(|v| v.abs() + 0.1);
            let e = estimator::weighted_estimate(&model, &mut ws, &q, &qd, &qdd, &u, &weights).unwrap();
            let err = max_abs((e.force - f).as_slice());
            proptest::prop_assert!(err <= RECOVERY_TOLERANCE * scale, "weighted error {err}");
            Ok(())
        })
        .unwrap();
}

fn dynamic_estimate_of_free_motion_is_zero<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NU, NF>(), rates::<NQ>(RATE_RANGE), inputs::<G, NQ, NU, NF>());
    runner(256)
        .run(&strategy, |(q, qd, u)| {
            let mut ws = Workspace::new();
            let qdd = estimator::compute_forward_dynamics(&model, &mut ws, &q, &qd, &u, &SVector::zeros()).unwrap();
            let e = estimator::dynamic_estimate(&model, &mut ws, &q, &qd, &qdd, &u).unwrap();
            // Zero up to rounding of the generalised forces that cancel.
            let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
            let scale = max_abs((a * u).as_slice()).max(1.0);
            proptest::prop_assert!(max_abs(e.force.as_slice()) <= RECOVERY_TOLERANCE * scale, "{}", e.force);
            Ok(())
        })
        .unwrap();
}

/// Residual of the static equilibrium G + K - A u - J^T f at (q, u).
fn residual<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
    f: &SVector<f64, NF>,
) -> SVector<f64, NQ> {
    let mut ws = Workspace::new();
    let zero = SVector::zeros();
    let qdd = estimator::compute_forward_dynamics(model, &mut ws, q, &zero, u, f).unwrap();
    // M qdd = A u + J^T f - G - K at qd = 0 (and D qd = 0): the residual is -M qdd.
    -(estimator::compute_mass_matrix(model, &mut ws, q).unwrap() * qdd)
}

fn static_estimate_is_exact_at_a_static_equilibrium<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    // Base translation leaves the static equations unchanged: solve for the
    // other coordinates and the rotor thrusts, with tensions and force given.
    let free: Vec<usize> = (0..NQ).filter(|&i| G::COORDINATES[i].len() > 1).collect();
    let rotors: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
    let strategy = (inputs::<G, NQ, NU, NF>(), force::<NF>(0.5));
    runner(32)
        .run(&strategy, |(mut u, f)| {
            for i in &rotors {
                u[*i] = 0.0;
            }
            // Start level, with the thrusts that balance the rest at q = 0
            // (the residual is linear in them); near zero thrust the base
            // attitude has no effect and Newton has no direction.
            let mut q = SVector::<f64, NQ>::zeros();
            let mut ws = Workspace::new();
            let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
            let a_rotors = DMatrix::from_fn(NQ, rotors.len(), |r, c| a[(r, rotors[c])]);
            let r0 = residual(&model, &q, &u, &f);
            let thrust = a_rotors.pseudo_inverse(1e-12).unwrap() * DVector::from_column_slice(r0.as_slice());
            for (k, &i) in rotors.iter().enumerate() {
                u[i] = thrust[k];
            }
            let unknowns = |q: &SVector<f64, NQ>, u: &SVector<f64, NU>| {
                DVector::from_iterator(
                    free.len() + rotors.len(),
                    free.iter().map(|&i| q[i]).chain(rotors.iter().map(|&i| u[i])),
                )
            };
            let apply = |z: &DVector<f64>, q: &mut SVector<f64, NQ>, u: &mut SVector<f64, NU>| {
                for (k, &i) in free.iter().enumerate() {
                    q[i] = z[k];
                }
                for (k, &i) in rotors.iter().enumerate() {
                    u[i] = z[free.len() + k];
                }
            };
            // Newton with backtracking on |r|, Jacobian by central differences.
            let mut r = residual(&model, &q, &u, &f);
            for _ in 0..60 {
                if r.norm() < 1e-13 {
                    break;
                }
                let z = unknowns(&q, &u);
                let mut jac = DMatrix::<f64>::zeros(NQ, z.len());
                for k in 0..z.len() {
                    let h = 1e-7;
                    let (mut zp, mut zm) = (z.clone(), z.clone());
                    zp[k] += h;
                    zm[k] -= h;
                    let (mut qp, mut up, mut qm, mut um) = (q, u, q, u);
                    apply(&zp, &mut qp, &mut up);
                    apply(&zm, &mut qm, &mut um);
                    jac.set_column(
                        k,
                        &DVector::from_column_slice(
                            ((residual(&model, &qp, &up, &f) - residual(&model, &qm, &um, &f)) / (2.0 * h)).as_slice(),
                        ),
                    );
                }
                let step = jac.pseudo_inverse(1e-12).unwrap() * DVector::from_column_slice(r.as_slice());
                let mut alpha = 1.0;
                loop {
                    let (mut qn, mut un) = (q, u);
                    apply(&(&z - &step * alpha), &mut qn, &mut un);
                    let rn = residual(&model, &qn, &un, &f);
                    if rn.norm() < r.norm() || alpha < 1e-6 {
                        (q, u, r) = (qn, un, rn);
                        break;
                    }
                    alpha *= 0.5;
                }
            }
            proptest::prop_assert!(r.norm() < 1e-12, "no equilibrium found: |r| = {}", r.norm());
            let mut ws = Workspace::new();
            let e = estimator::static_estimate(&model, &mut ws, &q, &u).unwrap();
            let err = max_abs((e.force - f).as_slice());
            proptest::prop_assert!(err <= RECOVERY_TOLERANCE, "static estimate {} vs the holding force {f}", e.force);
            Ok(())
        })
        .unwrap();
}

test_every_model!(
    dynamic_estimate_recovers_an_injected_force,
    arm_only_and_weighted_estimates_recover_an_injected_force,
    dynamic_estimate_of_free_motion_is_zero,
    static_estimate_is_exact_at_a_static_equilibrium
);
