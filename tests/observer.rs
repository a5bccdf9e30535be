//! The momentum observer's residual is the external generalised force
//! through a first-order low-pass, while the manipulator moves, with no
//! acceleration measured, for every model (a spatial base's attitude
//! moving on its quaternion).
//!
//! Why: the residual obeys rdot = K_O (tau_ext - r) with tau_ext =
//! J_EE(q)^T f, because the momentum balance it integrates is exact. The
//! flight is an open-loop hover with a constant force on the EE, simulated
//! by the simulator's integrator; the reference is that low-pass applied
//! exactly to tau_ext(t) sampled along the trajectory (linear between
//! samples). As J_EE(q) changes during the flight, tau_ext changes and the
//! residual lags it by about 1 / K_O, so the comparison is with the
//! filtered tau_ext, not with J_EE^T f itself. A wrong sign in beta, a
//! Coriolis term missing from it, an input paired with the wrong interval
//! or a momentum off by a factor leaves an error that does not shrink.

use estimator::nalgebra::SVector;
use estimator::{GeneratedModel, InputKind, Model, MomentumObserver, Workspace};
use property_tests::{max_abs, test_every_model};
use sim::integrate::{Integrator, Settings};
use sim::plant::{InputHold, Plant, PlantState};

/// Simulated flight [s], observer bandwidth [Hz].
const DURATION: f64 = 2.0;
const BANDWIDTH: f64 = 10.0;
/// Allowed difference from the filtered tau_ext at 1 kHz, relative to
/// |tau_ext|: about three times the largest measured (planar2 4.4e-4,
/// planar4 3.6e-4, hexa3 1.9e-4, spatial4 1.1e-3, whose light links on
/// universal joints move fastest). The discretisation error itself; what
/// rules out a wrong term is the next bound.
const TOLERANCE: f64 = 3e-3;
/// Both the observer's trapezoid and the reference's interpolation are
/// second order: four times the rate must cut the error by about 16
/// (measured 8 to 16); 6 leaves margin and still rules out first order, so
/// an error that does not shrink with the step (a wrong sign in beta, a
/// missing Coriolis term, an input paired with the wrong interval) fails.
const SECOND_ORDER: f64 = 6.0;

fn observer_residual_is_the_filtered_external_force<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let (coarse, scale) = flight::<G, NQ, NV, NU, NF>(1000.0);
    let (fine, _) = flight::<G, NQ, NV, NU, NF>(4000.0);
    if std::env::var_os("AM_PRINT_MEASURED").is_some() {
        eprintln!("{}: {:.2e} relative at 1 kHz, ratio to 4 kHz {:.1}", G::NAME, coarse / scale, coarse / fine);
    }
    assert!(
        coarse <= TOLERANCE * scale,
        "{}: residual off the filtered tau_ext by {coarse} (|tau| up to {scale})",
        G::NAME
    );
    assert!(coarse >= SECOND_ORDER * fine, "{}: error {coarse} at 1 kHz, {fine} at 4 kHz: not second order", G::NAME);
}

/// (largest |r - filtered tau_ext|, largest |tau_ext|) over a flight sampled at `rate` [Hz].
fn flight<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    rate: f64,
) -> (f64, f64) {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    // Joints at rest (a servo at its command), so that only the flight moves the arm.
    let level = sim::estimators::rest_configuration(&model);
    let mut ws = Workspace::new();
    // Thrust a little off hover and the tendons pulling: the base drifts,
    // tilts and the arm swings, so every term of beta is exercised.
    let weight = estimator::compute_generalized_gravity(&model, &mut ws, &level).unwrap().norm();
    let rotors = G::INPUTS.iter().filter(|i| i.kind == InputKind::Thrust).count() as f64;
    let u = SVector::<f64, NU>::from_fn(|i, _| match G::INPUTS[i].kind {
        InputKind::Thrust => weight / rotors * if i == 0 { 1.03 } else { 0.99 },
        InputKind::Tension => 1.0 + i as f64 * 0.5,
    });
    let force = SVector::<f64, NF>::from_fn(|i, _| 0.3 - 0.5 * i as f64);
    let mut plant = Plant::new(&model, &[]);
    plant.input = InputHold::constant(u);
    plant.external_force = force;
    let mut integrator = Integrator::new(Settings { rtol: 1e-11, atol: 1e-12, ..Settings::SIMULATION });
    let mut observer = MomentumObserver::new(model, BANDWIDTH).unwrap();
    let mut y = PlantState::<NQ, NV>::new(level, SVector::zeros());
    let steps = (DURATION * rate) as usize;
    let (h, gain) = (1.0 / rate, observer.gains()[0]);
    let a = (-gain * h).exp();
    let (mut reference, mut tau_prev) = (SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros());
    let (mut worst, mut scale): (f64, f64) = (0.0, 0.0);
    for k in 0..=steps {
        let t = k as f64 * h;
        let q = y.q;
        observer.update(t, &q, &y.v, &u).unwrap();
        let tau = estimator::compute_ee_jacobian(&model, &mut ws, &q).unwrap().transpose() * force;
        if k > 0 {
            // exact response of rdot = K (tau - r) to tau linear over the step
            reference = reference * a + tau - tau_prev * a - (tau - tau_prev) * ((1.0 - a) / (gain * h));
        }
        tau_prev = tau;
        worst = worst.max(max_abs((observer.residual() - reference).as_slice()));
        scale = scale.max(max_abs(tau.as_slice()));
        if k < steps {
            y = integrator.advance(&mut plant, t, t + h, &y).unwrap();
        }
    }
    let moved = max_abs(y.v.as_slice());
    assert!(moved > 0.1, "{}: the flight must move (max rate {moved})", G::NAME);
    (worst, scale)
}

test_every_model!(observer_residual_is_the_filtered_external_force);
