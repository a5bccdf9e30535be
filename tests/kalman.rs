//! The Kalman filter and its smoother, on every generated model: a known
//! constant force on the end effector, the plant integrated by the
//! simulator (Rosenbrock-W, independent of the filter's own linearly
//! implicit step), the filter fed the sampled state (and, in one run, the
//! accelerometer's specific force).
//!
//! Fails on: a wrong Jacobian in the generated `filter_model` (a sign of
//! dr/dq, the tangent map of a spatial attitude, a column of J_EE^T), a
//! transition matrix that is not (I - dt F)^-1, a measurement row on the
//! wrong state, an accelerometer row without the attitude term, a smoother
//! gain taken at the wrong sample: each moves the converged force away
//! from the one applied, far beyond the bounds below. And on a covariance
//! buffer flipped before a step is taken: a divergence would then leave
//! the rejected prediction behind.

use estimator::nalgebra::{DMatrix, DVector, SVector};
use estimator::{
    Error, ForceEstimator, GeneratedModel, InputKind, KalmanFilter, KalmanSettings, KalmanSmoother, Model, Workspace,
};
use sim::integrate::{Integrator, Settings};
use sim::plant::{InputHold, Plant, PlantState};

/// Samples of a 0.3 s flight at 1 kHz from rest at the zero configuration,
/// thrusts that hold the base still without the force, the force `f`
/// applied throughout: (t, q, v, u, specific force). No controller: the
/// base drifts and turns (hexa3, whose zero configuration is no
/// equilibrium, tumbles within a second), so the flight is kept short.
#[allow(clippy::type_complexity)]
pub(crate) fn flight<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    f: SVector<f64, NF>,
) -> Vec<(f64, SVector<f64, NQ>, SVector<f64, NV>, SVector<f64, NU>, SVector<f64, NF>)> {
    let q0 = sim::estimators::rest_configuration(model);
    let mut ws = Workspace::new();
    let g = estimator::compute_generalized_gravity(model, &mut ws, &q0).unwrap();
    let a = estimator::compute_input_matrix(model, &mut ws, &q0).unwrap();
    let rotors: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
    let nb = G::BASE_VELOCITIES;
    let a_base = DMatrix::from_fn(nb, rotors.len(), |r, c| a[(r, rotors[c])]);
    let thrust = a_base.svd(true, true).solve(&DVector::from_fn(nb, |r, _| g[r]), 1e-12).unwrap();
    let mut u = SVector::<f64, NU>::zeros();
    for (k, &i) in rotors.iter().enumerate() {
        u[i] = thrust[k];
    }
    let mut plant = Plant::new(model, &[]);
    plant.input = InputHold::constant(u);
    plant.external_force = f;
    let mut integrator = Integrator::new(Settings::SIMULATION);
    let mut y = PlantState::new(q0, SVector::zeros());
    let mut out = Vec::new();
    for k in 0..=300 {
        let t = k as f64 * 1e-3;
        let rates = plant.rates(t, &y).unwrap();
        out.push((t, y.q, y.v, u, estimator::specific_force(model, &y.q, &rates.v)));
        if k < 300 {
            y = integrator.advance(&mut plant, t, t + 1e-3, &y).unwrap();
        }
    }
    out
}

/// Settings for a force that is there from the start: a wide prior and a
/// fast force model (the defaults assume free flight at first), tight
/// measurement noise (the samples are exact).
pub(crate) fn settings<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    accelerometer: bool,
) -> KalmanSettings<NV> {
    let mut s = KalmanSettings::defaults::<G, NQ, NU, NF>();
    s.sigma_q *= 0.1;
    s.sigma_v *= 0.1;
    s.initial_force_std = 2.0;
    s.force_rate = 1.0;
    s.jump_force_rate = 0.0;
    if accelerometer {
        s.sigma_acc = Some(0.01);
        s.initial_bias_std = 1e-3;
    }
    s
}

pub(crate) fn force_for<const NF: usize>() -> SVector<f64, NF> {
    SVector::from_fn(|k, _| [0.3, -0.2, 0.15][k])
}

fn recovers_the_force<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let f = force_for::<NF>();
    let samples = flight(&model, f);
    for accelerometer in [false, true] {
        let mut kalman = G::Kalman::with_settings(model, settings::<G, NQ, NV, NU, NF>(accelerometer)).unwrap();
        let mut error = 0.0f64;
        for (t, q, v, u, acc) in &samples {
            let e = kalman.update_with_accelerometer(*t, q, v, u, Some(acc)).unwrap().copied();
            if *t >= 0.15 {
                error = error.max((e.unwrap().force - f).norm());
            }
        }
        // Measured without the accelerometer: 5.3 mN (hexa3), 5.9 mN
        // (planar2), 9.8 mN (planar4), 20.9 mN (spatial4: the first-order
        // prediction's bias while the base turns); with it 0.2 to 0.4 mN,
        // 1.2 mN on spatial4. Bounds about twice the worst.
        let bound = if accelerometer { 2.5e-3 } else { 0.04 };
        assert!(error < bound, "{} (accelerometer {accelerometer}): force off by {error} N", G::NAME);
        println!("{} (accelerometer {accelerometer}): force off by {error:.2e} N", G::NAME);
    }
    // The smoother over the same log: the force from the first samples on.
    let log: Vec<_> = samples
        .iter()
        .map(|(t, q, v, u, _)| estimator::SmootherSample { t: *t, q: *q, v: *v, u: *u, acc: None })
        .collect();
    let smoothed = G::Kalman::smooth(model, settings::<G, NQ, NV, NU, NF>(false), &log).unwrap();
    let error = smoothed.iter().skip(20).map(|e| (e.unwrap().force - f).norm()).fold(0.0, f64::max);
    println!("{}: smoothed force off by {error:.2e} N from 20 ms on", G::NAME);
    // Measured: the filter's worst (it is reached near the end, where the
    // smoother is the filter), 24 mN on spatial4.
    assert!(error < 0.05, "{}: smoothed force off by {error} N from 20 ms on", G::NAME);
}

#[test]
fn the_filter_and_the_smoother_recover_a_constant_force_on_every_model() {
    macro_rules! check {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            recovers_the_force::<$ty, $nq, $nv, $nu, $nf>();
        };
    }
    estimator::for_each_model!(check);
}

fn rejects_bad_input_and_diverges_on_inconsistent_data<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let samples = flight(&model, SVector::zeros());
    let mut kalman = G::Kalman::with_settings(model, KalmanSettings::defaults::<G, NQ, NU, NF>()).unwrap();
    let (t0, q0, v0, u0, _) = samples[0];
    assert!(kalman.update(t0, &q0, &v0, &u0).unwrap().is_none(), "the first sample initialises");
    let (t1, q1, v1, u1, _) = samples[1];
    // The same checks as every estimator, and nothing changes on an error.
    let mut bad_q = q1;
    bad_q[0] = f64::NAN;
    assert!(matches!(kalman.update(t1, &bad_q, &v1, &u1), Err(Error::NonFinite { field: "q", .. })));
    assert!(matches!(kalman.update(t0, &q1, &v1, &u1), Err(Error::TimeNotIncreasing { .. })));
    if let Some(i) = (0..NU).find(|&i| G::INPUTS[i].kind == InputKind::Tension) {
        let mut bad_u = u1;
        bad_u[i] = -1.0;
        assert!(matches!(kalman.update(t1, &q1, &v1, &bad_u), Err(Error::NegativeTension { .. })));
    }
    let nan = SVector::<f64, NF>::from_element(f64::NAN);
    assert!(matches!(
        kalman.update_with_accelerometer(t1, &q1, &v1, &u1, Some(&nan)),
        Err(Error::NonFinite { field: "acc", .. })
    ));
    let mut clean = G::Kalman::with_settings(model, KalmanSettings::defaults::<G, NQ, NU, NF>()).unwrap();
    clean.update(t0, &q0, &v0, &u0).unwrap();
    let a = kalman.update(t1, &q1, &v1, &u1).unwrap().copied();
    let b = clean.update(t1, &q1, &v1, &u1).unwrap().copied();
    assert_eq!(a, b, "{}: the rejected samples left a trace", G::NAME);

    // Speeds that contradict the configuration (the base "moving" at 1 m/s
    // while it stays put) keep the innovations far outside their
    // covariance: a typed divergence, then reset() starts afresh.
    let mut diverged = None;
    let mut before = kalman.clone();
    for (k, (t, q, v, u, _)) in samples.iter().enumerate().skip(2) {
        let mut v = *v;
        v[0] += 1.0;
        before.clone_from(&kalman);
        if let Err(e) = kalman.update(*t, q, &v, u) {
            diverged = Some((k, e));
            break;
        }
    }
    let (k, e) = diverged.unwrap_or_else(|| panic!("{}: inconsistent speeds never diverged", G::NAME));
    assert!(matches!(e, Error::FilterDiverged { .. }), "{}: {e}", G::NAME);
    // The divergence is found after the prediction was formed, and still
    // leaves the filter as it was before the sample (the covariance is
    // double-buffered: a step that is not taken must not have written the
    // one in use): the next sample gives what it gives the filter as it was.
    assert_eq!(kalman.state_std(), before.state_std(), "{}: the covariance moved", G::NAME);
    assert_eq!(kalman.thrust_scale_std(), before.thrust_scale_std(), "{}: the covariance moved", G::NAME);
    let (t, q, v, u, _) = samples[k + 1];
    let after = kalman.clone().update(t, &q, &v, &u).map(|e| e.copied());
    let reference = before.clone().update(t, &q, &v, &u).map(|e| e.copied());
    assert_eq!(format!("{after:?}"), format!("{reference:?}"), "{}: the divergence left a trace", G::NAME);
    // The innovations pass the threshold within a few dozen samples, then
    // the streak runs its DIVERGENCE_SAMPLES.
    assert!(k <= 2 + estimator::DIVERGENCE_SAMPLES as usize + 50, "{}: diverged only at sample {k}", G::NAME);
    kalman.reset();
    let (t, q, v, u, _) = samples[k + 1];
    assert!(kalman.update(t, &q, &v, &u).unwrap().is_none(), "after reset the next sample initialises");
}

#[test]
fn the_filter_checks_its_input_and_reports_divergence_on_every_model() {
    macro_rules! check {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            rejects_bad_input_and_diverges_on_inconsistent_data::<$ty, $nq, $nv, $nu, $nf>();
        };
    }
    estimator::for_each_model!(check);
}

#[test]
fn settings_out_of_range_are_refused() {
    use estimator::planar4::Planar4;
    let model = Model::<Planar4, 7, 7, 4, 2>::with_defaults();
    let mut s = KalmanSettings::defaults::<Planar4, 7, 4, 2>();
    s.sigma_q[3] = 0.0;
    assert!(matches!(
        <Planar4 as GeneratedModel<7, 7, 4, 2>>::Kalman::with_settings(model, s),
        Err(Error::InvalidSetting { name: "sigma_q", .. })
    ));
    let mut s = KalmanSettings::defaults::<Planar4, 7, 4, 2>();
    s.force_rate = -1.0;
    assert!(matches!(
        <Planar4 as GeneratedModel<7, 7, 4, 2>>::Kalman::with_settings(model, s),
        Err(Error::InvalidSetting { name: "force_rate", .. })
    ));
    // An unmeasured channel (infinite deviation) is allowed.
    let mut s = KalmanSettings::defaults::<Planar4, 7, 4, 2>();
    s.sigma_v[0] = f64::INFINITY;
    assert!(<Planar4 as GeneratedModel<7, 7, 4, 2>>::Kalman::with_settings(model, s).is_ok());
}
