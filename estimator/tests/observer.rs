//! The momentum observer and the filtered dynamic estimate: exactness of
//! the discretisation for a constant external force, and error handling.

use estimator::nalgebra::{SVector, Vector4};
use estimator::planar4::{Model, Params, Workspace};
use estimator::{Error, FilteredDynamicEstimator, ForceEstimator, MomentumObserver, Parameters};

type Q = SVector<f64, 7>;

/// A configuration held still: v = 0 at every sample, so p is constant and
/// the whole imbalance G + K - A u is an external generalised force that
/// does not change. The continuous observer's response to it is
/// r(t) = (1 - exp(-K t)) tau; the discrete update must land on it exactly.
#[test]
fn held_still_the_residual_is_the_exact_first_order_response() {
    let model = Model::with_defaults();
    let mut ws = Workspace::new();
    let q = Q::from_column_slice(&[0.3, 1.0, 0.1, 0.2, 0.3, 0.1, -0.2]);
    let u = Vector4::new(2.0, 3.0, 1.0, 0.5);
    let bandwidth = 4.0;
    let mut obs = MomentumObserver::new(model, bandwidth).unwrap();
    let g = estimator::compute_generalized_gravity(&model, &mut ws, &q).unwrap();
    let k = estimator::compute_spring_forces(&model, &mut ws, &q).unwrap();
    let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
    let tau = g + k - a * u;
    let fixed = estimator::static_estimate(&model, &mut ws, &q, &u).unwrap();
    let dt = 0.002;
    assert_eq!(obs.update(0.0, &q, &Q::zeros(), &u).unwrap(), None);
    for step in 1..=400 {
        let t = step as f64 * dt;
        let e = *obs.update(t, &q, &Q::zeros(), &u).unwrap().unwrap();
        let fraction = 1.0 - (-2.0 * std::f64::consts::PI * bandwidth * t).exp();
        let err = (obs.residual() - tau * fraction).abs().max();
        assert!(err < 1e-12 * tau.abs().max(), "step {step}: residual off by {err}");
        assert!((e.force - fixed.force * fraction).norm() < 1e-10, "step {step}");
    }
}

#[test]
fn gains_are_two_pi_times_the_bandwidth() {
    let obs = MomentumObserver::new(Model::with_defaults(), 5.0).unwrap();
    assert!((obs.gains()[3] - 10.0 * std::f64::consts::PI).abs() < 1e-12);
    let mut bw = Q::repeat(5.0);
    bw[0] = -1.0;
    assert_eq!(
        MomentumObserver::with_bandwidths(Model::with_defaults(), bw).unwrap_err(),
        Error::InvalidBandwidth { index: 0, value: -1.0 }
    );
    assert!(FilteredDynamicEstimator::new(Model::with_defaults(), f64::INFINITY).is_err());
}

#[test]
fn observer_rejects_bad_samples_and_loses_nothing() {
    let mut obs = MomentumObserver::new(Model::with_defaults(), 5.0).unwrap();
    let u = Vector4::new(2.6, 2.6, 0.0, 0.0);
    obs.update(1.0, &Q::zeros(), &Q::zeros(), &u).unwrap();
    assert_eq!(
        obs.update(1.0, &Q::zeros(), &Q::zeros(), &u),
        Err(Error::TimeNotIncreasing { previous: 1.0, current: 1.0 })
    );
    let mut bad = Q::zeros();
    bad[2] = f64::NAN;
    assert!(matches!(obs.update(1.1, &bad, &Q::zeros(), &u), Err(Error::NonFinite { field: "q", index: 2, .. })));
    assert!(matches!(
        obs.update(1.1, &Q::zeros(), &Q::zeros(), &Vector4::new(2.6, 2.6, -1.0, 0.0)),
        Err(Error::NegativeTension { .. })
    ));
    // A fresh observer fed only the good samples agrees exactly.
    let mut fresh = MomentumObserver::new(Model::with_defaults(), 5.0).unwrap();
    fresh.update(1.0, &Q::zeros(), &Q::zeros(), &u).unwrap();
    let a = *obs.update(1.1, &Q::zeros(), &Q::zeros(), &u).unwrap().unwrap();
    let b = *fresh.update(1.1, &Q::zeros(), &Q::zeros(), &u).unwrap().unwrap();
    assert_eq!(a, b);
    obs.reset();
    assert_eq!(obs.update(0.0, &Q::zeros(), &Q::zeros(), &u).unwrap(), None, "reset re-initialises");
}

#[test]
fn filtered_dynamic_estimate_is_the_dynamic_estimate_low_passed() {
    // Held still, the raw dynamic estimate is constant (the static one); the
    // filter starts from zero, like the observer, and follows the
    // first-order step response towards it.
    let model = Model::new(Params { joint1_stiffness: 0.7, ..Params::default() }).unwrap();
    let mut ws = Workspace::new();
    let q = Q::from_column_slice(&[0.0, 0.0, 0.05, 0.2, 0.1, 0.0, 0.3]);
    let u = Vector4::new(2.0, 3.0, 1.0, 0.5);
    let fixed = estimator::static_estimate(&model, &mut ws, &q, &u).unwrap();
    let mut est = FilteredDynamicEstimator::new(model, 5.0).unwrap();
    assert_eq!(est.update(0.0, &q, &Q::zeros(), &u).unwrap(), None);
    for k in 1..=50 {
        let t = k as f64 * 1e-3;
        let e = *est.update(t, &q, &Q::zeros(), &u).unwrap().unwrap();
        let fraction = 1.0 - (-2.0 * std::f64::consts::PI * 5.0 * t).exp();
        assert!((e.force - fixed.force * fraction).norm() < 1e-12, "sample {k}");
    }
    let settled = fixed.force * (1.0 - (-2.0 * std::f64::consts::PI * 5.0 * 0.05_f64).exp());
    // A step in the input: the filtered estimate moves by 1 - exp(-w dt) per sample.
    let u2 = Vector4::new(2.5, 3.0, 1.0, 0.5);
    let target = estimator::static_estimate(&model, &mut ws, &q, &u2).unwrap();
    est.update(0.051, &q, &Q::zeros(), &u2).unwrap(); // still pairs the old input
    let e = *est.update(0.052, &q, &Q::zeros(), &u2).unwrap().unwrap();
    let a = (-2.0 * std::f64::consts::PI * 5.0 * 1e-3).exp();
    let before = settled * a + fixed.force * (1.0 - a);
    let expected = before * a + target.force * (1.0 - a);
    assert!((e.force - expected).norm() < 1e-12, "{} vs {expected}", e.force);
}

#[test]
fn a_parameter_change_keeps_the_residual_and_reads_as_no_force() {
    // A base gliding at 1 m/s with no gravity, damping or input: nothing
    // acts, and the residual stays zero. A heavier base from then on
    // (a payload picked up) changes p = M v; the observer re-evaluates its
    // last momentum with the new mass, so the change is not read as an
    // impulse (integrated naively it would be 0.3 N s over 1 ms).
    let mut p = Params::default();
    for (i, spec) in Params::specs().iter().enumerate() {
        if spec.name.contains("damping") || spec.name == "gravity" {
            p.as_mut_slice()[i] = 0.0;
        }
    }
    let mut obs = MomentumObserver::new(Model::new(p).unwrap(), 5.0).unwrap();
    let mut v = Q::zeros();
    v[0] = 1.0;
    let u = Vector4::zeros();
    for k in 0..10 {
        obs.update(k as f64 * 1e-3, &Q::zeros(), &v, &u).unwrap();
    }
    assert!(obs.residual().norm() < 1e-12);
    let mut heavier = p;
    heavier.base_mass += 0.3;
    ForceEstimator::set_parameters(&mut obs, heavier.as_slice()).unwrap();
    for k in 10..20 {
        let e = *obs.update(k as f64 * 1e-3, &Q::zeros(), &v, &u).unwrap().unwrap();
        assert!(e.force.norm() < 1e-9, "sample {k}: {}", e.force);
    }
    // An invalid set is refused and keeps the old parameters.
    let mut bad = heavier;
    bad.link1_length = 0.0;
    assert!(ForceEstimator::set_parameters(&mut obs, bad.as_slice()).is_err());
    assert_eq!(obs.model().params().base_mass, heavier.base_mass);
}
