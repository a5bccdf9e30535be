//! The estimates recover a force that is known to act.
//!
//! Dynamic (paper eq. 2): at a random state, input and end-effector force
//! f, the accelerations of the forward dynamics with J_EE^T f added are
//! exactly what the model predicts; handed those accelerations, the
//! dynamic estimate must return f (to 1e-9 relative, where J_EE^T has full
//! rank, which the free-flying base guarantees). The same holds for the
//! weighted estimate with any positive weights, and for the arm-only one
//! where the arm's rows alone resolve the force (the cases that do are
//! counted, so the check cannot pass by skipping them all).
//!
//! Static (paper eq. 3): at a static equilibrium (v = 0, v' = 0) the
//! static and dynamic equations coincide, so the static estimate must
//! return the force that holds the equilibrium. The equilibrium is found by
//! Newton's method on the base attitude, the arm angles and the rotor
//! thrusts.
//!
//! A position-controlled joint (servo3's pitch servo) carries an unknown
//! servo torque on its row: the draws add a random one there, and every
//! estimate must still return f exactly, which fails if a servo's row
//! entered any of them. A model with no joint row of known torque (the
//! rigid tool) must refuse the arm-only estimate.
//!
//! A sign error in J_EE^T f, a pseudo-inverse of the wrong matrix or an
//! input matrix that disagrees with the dynamics fails these. Both the
//! injection and the estimate use the generated code; `oracle.rs` repeats
//! the dynamic case with the force injected through the independent
//! Newton-Euler dynamics.

use std::cell::Cell;

use estimator::nalgebra::{DMatrix, DVector, SVector};
use estimator::{GeneratedModel, InputKind, Model, Workspace};
use modelcheck::fd::manifold;
use property_tests::{configuration, inputs, max_abs, rates, runner, test_every_model, RATE_RANGE};

/// Largest sampled end-effector force component [N].
const FORCE_RANGE: f64 = 2.0;
/// The recovered force, relative: measured 3e-13 (the full rows), so the
/// bound sits three orders above rounding and far below any modelling bug.
const RECOVERY_TOLERANCE: f64 = 1e-9;
/// At least this fraction of the arm-only draws must resolve the force.
const ARM_ONLY_MIN_FRACTION: f64 = 0.5;

fn force<const NF: usize>(range: f64) -> impl proptest::strategy::Strategy<Value = SVector<f64, NF>> {
    rates::<NF>(range)
}

/// Largest sampled servo torque [N m].
const SERVO_TORQUE_RANGE: f64 = 1.0;

/// v' of the forward dynamics with J_EE^T f and the servo torques `servo`
/// (one per speed; only a position-controlled joint's entry is used) acting.
fn accelerations<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
    f: &SVector<f64, NF>,
    servo: &SVector<f64, NV>,
) -> SVector<f64, NV> {
    let mut ws = Workspace::new();
    let fd = estimator::compute_forward_dynamics_with_mass(model, &mut ws, q, v, u, f).unwrap();
    let torque = SVector::<f64, NV>::from_fn(|i, _| if G::ESTIMATE_ROWS[i] { 0.0 } else { servo[i] });
    fd.vd + fd.mass.cholesky().unwrap().solve(&torque)
}

fn has_arm_rows<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> bool {
    G::ESTIMATE_ROWS[G::BASE_VELOCITIES..].iter().any(|&row| row)
}

fn dynamic_estimate_recovers_an_injected_force<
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
        force::<NF>(FORCE_RANGE),
        rates::<NV>(SERVO_TORQUE_RANGE),
    );
    runner(512)
        .run(&strategy, |(q, v, u, f, servo)| {
            let mut ws = Workspace::new();
            let vd = accelerations(&model, &q, &v, &u, &f, &servo);
            let e = estimator::dynamic_estimate(&model, &mut ws, &q, &v, &vd, &u).unwrap();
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
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    // Same construction; the arm's joint rows alone determine f wherever
    // they resolve it, and any positive weights give the same exact f.
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (
        configuration::<G, NQ, NV, NU, NF>(),
        rates::<NV>(RATE_RANGE),
        inputs::<G, NQ, NV, NU, NF>(),
        force::<NF>(FORCE_RANGE),
        rates::<NV>(1.0),
        rates::<NV>(SERVO_TORQUE_RANGE),
    );
    const CASES: u32 = 256;
    let (resolved, ran) = (Cell::new(0u32), Cell::new(0u32));
    let arm = has_arm_rows::<G, NQ, NV, NU, NF>();
    runner(CASES)
        .run(&strategy, |(q, v, u, f, w, servo)| {
            ran.set(ran.get() + 1);
            let mut ws = Workspace::new();
            let vd = accelerations(&model, &q, &v, &u, &f, &servo);
            let scale = max_abs(f.as_slice()).max(1.0);
            let arm_only = estimator::arm_only_estimate(&model, &mut ws, &q, &v, &vd, &u);
            if !arm {
                proptest::prop_assert!(
                    matches!(arm_only, Err(estimator::Error::MethodUnavailable { .. })),
                    "{arm_only:?}"
                );
            }
            if let Some(e) = arm_only.ok().filter(|e| e.resolved()) {
                resolved.set(resolved.get() + 1);
                let err = max_abs((e.force - f).as_slice());
                // The arm rows' conditioning amplifies rounding by 1 / sigma_min.
                proptest::prop_assert!(
                    err <= RECOVERY_TOLERANCE * scale / e.sigma_min().min(1.0),
                    "arm-only error {err}"
                );
            }
            let weights = w.map(|x| x.abs() + 0.1);
            let e = estimator::weighted_estimate(&model, &mut ws, &q, &v, &vd, &u, &weights).unwrap();
            let err = max_abs((e.force - f).as_slice());
            proptest::prop_assert!(err <= RECOVERY_TOLERANCE * scale, "weighted error {err}");
            Ok(())
        })
        .unwrap();
    let fraction = f64::from(resolved.get()) / f64::from(ran.get());
    assert!(
        !arm || fraction >= ARM_ONLY_MIN_FRACTION,
        "{}: the arm-only estimate resolved the force in only {} of {} draws",
        G::NAME,
        resolved.get(),
        ran.get()
    );
}

fn dynamic_estimate_of_free_motion_is_zero<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE), inputs::<G, NQ, NV, NU, NF>());
    runner(256)
        .run(&strategy, |(q, v, u)| {
            let mut ws = Workspace::new();
            let (_, vd) = estimator::compute_forward_dynamics(&model, &mut ws, &q, &v, &u, &SVector::zeros()).unwrap();
            let e = estimator::dynamic_estimate(&model, &mut ws, &q, &v, &vd, &u).unwrap();
            // Zero up to rounding of the generalised forces that cancel.
            let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
            let scale = max_abs((a * u).as_slice()).max(1.0);
            proptest::prop_assert!(max_abs(e.force.as_slice()) <= RECOVERY_TOLERANCE * scale, "{}", e.force);
            Ok(())
        })
        .unwrap();
}

/// Residual of the static equilibrium G + K - A u - J^T f at (q, u).
fn residual<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
    f: &SVector<f64, NF>,
) -> SVector<f64, NV> {
    let mut ws = Workspace::new();
    let zero = SVector::zeros();
    let (_, vd) = estimator::compute_forward_dynamics(model, &mut ws, q, &zero, u, f).unwrap();
    // M v' = A u + J^T f - G - K at v = 0 (and D v = 0): the residual is -M v'.
    -(estimator::compute_mass_matrix(model, &mut ws, q).unwrap() * vd)
}

fn static_estimate_is_exact_at_a_static_equilibrium<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    // Base translation leaves the static equations unchanged: solve for the
    // other degrees of freedom (attitude, joint angles: the speeds past the
    // translations, moved on the manifold) and the rotor thrusts, with
    // tensions and force given.
    let translations = if G::QUATERNION.is_some() { 3 } else { 2 };
    let free: Vec<usize> = (translations..NV).collect();
    let rotors: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
    let level = sim::estimators::zero_configuration::<G, NQ, NV, NU, NF>();
    let strategy = (inputs::<G, NQ, NV, NU, NF>(), force::<NF>(0.5));
    runner(32)
        .run(&strategy, |(mut u, f)| {
            for i in &rotors {
                u[*i] = 0.0;
            }
            // Start level, with the thrusts that balance the rest at the zero
            // configuration (the residual is linear in them); near zero
            // thrust the base attitude has no effect and Newton has no direction.
            let mut q = level;
            let mut ws = Workspace::new();
            let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
            let a_rotors = DMatrix::from_fn(NV, rotors.len(), |r, c| a[(r, rotors[c])]);
            let r0 = residual(&model, &q, &u, &f);
            let thrust = a_rotors.pseudo_inverse(1e-12).unwrap() * DVector::from_column_slice(r0.as_slice());
            for (k, &i) in rotors.iter().enumerate() {
                u[i] = thrust[k];
            }
            // A step z moves the free degrees of freedom on the manifold and the thrusts.
            let apply = |z: &DVector<f64>, q: &SVector<f64, NQ>, u: &SVector<f64, NU>| {
                let mut d = SVector::<f64, NV>::zeros();
                for (k, &i) in free.iter().enumerate() {
                    d[i] = z[k];
                }
                let mut un = *u;
                for (k, &i) in rotors.iter().enumerate() {
                    un[i] += z[free.len() + k];
                }
                (manifold::step::<G, NQ, NV, NU, NF>(q, &d, 1.0), un)
            };
            // Newton with backtracking on |r|, Jacobian by central differences.
            let mut r = residual(&model, &q, &u, &f);
            let n = free.len() + rotors.len();
            for _ in 0..60 {
                if r.norm() < 1e-13 {
                    break;
                }
                let mut jac = DMatrix::<f64>::zeros(NV, n);
                for k in 0..n {
                    let h = 1e-7;
                    let e = DVector::from_fn(n, |i, _| if i == k { h } else { 0.0 });
                    let (qp, up) = apply(&e, &q, &u);
                    let (qm, um) = apply(&(-e), &q, &u);
                    let column = (residual(&model, &qp, &up, &f) - residual(&model, &qm, &um, &f)) / (2.0 * h);
                    jac.set_column(k, &DVector::from_column_slice(column.as_slice()));
                }
                let step = -(jac.pseudo_inverse(1e-12).unwrap() * DVector::from_column_slice(r.as_slice()));
                let mut alpha = 1.0;
                loop {
                    let (qn, un) = apply(&(&step * alpha), &q, &u);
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
