//! Energy: conserved without damping and inputs, and balanced with them.
//!
//! Why: with D = 0, u = 0 and no contact the Euler-Lagrange equations
//! conserve E = T + V_gravity + V_spring. Under gravity the free fall soon
//! dominates T, so the check is repeated without gravity, where T stays of
//! the size of the arm's motion and a drift of the arm's energy cannot hide. The simulator integrates the
//! dynamics in Kane's form (M and bias forces from body accelerations)
//! while E comes from the Lagrangian energies, so conservation also proves
//! the two derivations describe the same system. With damping and inputs,
//! dE/dt = qd^T (A u - D qd): a wrong sign in D, a rotor torque on the wrong
//! coordinate or a tendon moment arm off by a factor shows up here.

use estimator::nalgebra::SVector;
use estimator::{GeneratedModel, Model, Parameters, Workspace};
use property_tests::{configuration, inputs, max_abs, rates, runner, test_every_model, RATE_RANGE};
use sim::integrate::{Integrator, Method, Settings};
use sim::plant::{state, Plant};

/// Simulated time of each conservation run [s] (the 5 s).
const DURATION: f64 = 5.0;
/// Energy is sampled every CHUNK seconds.
const CHUNK: f64 = 0.05;
/// Allowed drift of T + V, relative to the largest kinetic energy reached
/// (the bound; measured drift is about 1e-14 of it).
const DRIFT_TOLERANCE: f64 = 1e-6;
/// High-order integration: Dormand-Prince 8(5,3) at 1e-12.
const CONSERVATIVE: Settings = Settings { method: Method::Dop853, rtol: 1e-12, atol: 1e-12, h_max: f64::INFINITY };

fn energy<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> (f64, f64) {
    let t = estimator::compute_kinetic_energy(model, ws, q, qd).unwrap();
    let v = estimator::compute_gravity_potential(model, ws, q).unwrap()
        + estimator::compute_spring_potential(model, ws, q).unwrap();
    (t, t + v)
}

fn energy_is_conserved_without_damping_and_inputs<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    for gravity in [true, false] {
        conservation::<G, NQ, NU, NF>(gravity);
    }
}

fn conservation<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(gravity: bool) {
    let mut params = G::Params::default();
    for (i, spec) in G::Params::specs().iter().enumerate() {
        if spec.name.contains("damping") || (!gravity && spec.name == "gravity") {
            params.as_mut_slice()[i] = 0.0;
        }
    }
    let model = Model::<G, NQ, NU, NF>::new(params).unwrap();
    let strategy = (configuration::<G, NQ, NU, NF>(), rates::<NQ>(RATE_RANGE));
    runner(6)
        .run(&strategy, |(q0, qd0)| {
            let mut ws = Workspace::new();
            let mut plant = Plant::new(&model, &[]);
            let mut integrator = Integrator::new(CONSERVATIVE);
            let (t0, e0) = energy(&model, &mut ws, &q0, &qd0);
            let (mut t_max, mut drift) = (t0, 0.0_f64);
            let mut y = state(&q0, &qd0);
            let steps = (DURATION / CHUNK).round() as usize;
            for k in 0..steps {
                y = integrator.advance(&mut plant, k as f64 * CHUNK, (k + 1) as f64 * CHUNK, &y).unwrap();
                let (t, e) = energy(&model, &mut ws, &y.column(0).into_owned(), &y.column(1).into_owned());
                t_max = t_max.max(t);
                drift = drift.max((e - e0).abs());
            }
            proptest::prop_assert!(drift <= DRIFT_TOLERANCE * t_max, "drift {drift} J, max T {t_max} J");
            Ok(())
        })
        .unwrap();
}

/// Step of the central difference of E along the flow [s].
const FLOW_STEP: f64 = 1e-6;

fn power_balance_with_damping_and_inputs<
    G: GeneratedModel<NQ, NU, NF>,
    const NQ: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NU, NF>(), rates::<NQ>(RATE_RANGE), inputs::<G, NQ, NU, NF>());
    runner(128)
        .run(&strategy, |(q, qd, u)| {
            let mut ws = Workspace::new();
            let qdd = estimator::compute_forward_dynamics(&model, &mut ws, &q, &qd, &u, &SVector::zeros()).unwrap();
            let (_, e_plus) = energy(&model, &mut ws, &(q + qd * FLOW_STEP), &(qd + qdd * FLOW_STEP));
            let (_, e_minus) = energy(&model, &mut ws, &(q - qd * FLOW_STEP), &(qd - qdd * FLOW_STEP));
            let de_dt = (e_plus - e_minus) / (2.0 * FLOW_STEP);
            let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
            let d = estimator::compute_damping_matrix(&model, &mut ws).unwrap();
            let power = qd.dot(&(a * u - d * qd));
            let scale = max_abs(&[power, qd.dot(&(a * u)), qd.dot(&(d * qd))]).max(1.0);
            proptest::prop_assert!((de_dt - power).abs() <= 1e-7 * scale, "dE/dt {de_dt} vs {power}");
            Ok(())
        })
        .unwrap();
}

test_every_model!(energy_is_conserved_without_damping_and_inputs, power_balance_with_damping_and_inputs);
