//! Energy: conserved without damping and inputs, and balanced with them.
//!
//! Why: with D = 0, u = 0 and no contact the equations of motion conserve
//! E = T + V_gravity + V_spring. Under gravity the free fall soon dominates
//! T, so the check is repeated without gravity, where T stays of the size
//! of the arm's motion and a drift of the arm's energy cannot hide. The
//! simulator integrates the dynamics in Kane's form (M and bias forces
//! from body accelerations, a spatial attitude as a unit quaternion
//! renormalised at every restart of the integrator) while E comes from the
//! energies, so conservation also proves that the two derivations describe
//! the same system and that the attitude stays on the manifold. With
//! damping and inputs, dE/dt = v^T (A u - D v): a wrong sign in D, a rotor
//! torque on the wrong speed or a tendon moment arm off by a factor shows
//! up here.

use estimator::nalgebra::SVector;
use estimator::{GeneratedModel, Model, Parameters, Workspace};
use modelcheck::fd::manifold;
use property_tests::{configuration, inputs, max_abs, rates, runner, test_every_model, RATE_RANGE};
use sim::integrate::{Integrator, Scheme, Settings};
use sim::plant::{Plant, PlantState};

/// Simulated time of each conservation run [s].
const DURATION: f64 = 5.0;
/// Energy is sampled (and the integrator restarted) every CHUNK seconds.
const CHUNK: f64 = 0.05;
/// Allowed drift of T + V relative to the largest kinetic energy reached:
/// about a hundred times the largest drift measured over every model and
/// draw (DOP853 at 1e-12: 1.1e-11, planar4 without gravity), so a Kane
/// force off by one part in 1e8 fails.
const DRIFT_TOLERANCE: f64 = 1e-9;
/// A spatial attitude's norm may leave 1 by this much between restarts.
const NORM_TOLERANCE: f64 = 1e-10;
/// High-order integration: Dormand-Prince 8(5,3) at 1e-12.
const CONSERVATIVE: Settings = Settings { scheme: Scheme::Dop853, rtol: 1e-12, atol: 1e-12, h_max: f64::INFINITY };

fn energy<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
) -> (f64, f64) {
    let t = estimator::compute_kinetic_energy(model, ws, q, v).unwrap();
    let e = estimator::compute_gravity_potential(model, ws, q).unwrap()
        + estimator::compute_spring_potential(model, ws, q).unwrap();
    (t, t + e)
}

fn energy_is_conserved_without_damping_and_inputs<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    for gravity in [true, false] {
        conservation::<G, NQ, NV, NU, NF>(gravity);
    }
}

fn conservation<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    gravity: bool,
) {
    let mut params = G::Params::default();
    for (i, spec) in G::Params::specs().iter().enumerate() {
        if spec.name.contains("damping") || (!gravity && spec.name == "gravity") {
            params.as_mut_slice()[i] = 0.0;
        }
    }
    let model = Model::<G, NQ, NV, NU, NF>::new(params).unwrap();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE));
    runner(6)
        .run(&strategy, |(q0, v0)| {
            let mut ws = Workspace::new();
            let mut plant = Plant::new(&model, &[]);
            let mut integrator = Integrator::new(CONSERVATIVE);
            let (t0, e0) = energy(&model, &mut ws, &q0, &v0);
            let (mut t_max, mut drift, mut norm_error) = (t0, 0.0_f64, 0.0_f64);
            let mut y = PlantState::new(q0, v0);
            let steps = (DURATION / CHUNK).round() as usize;
            for k in 0..steps {
                y = integrator.advance(&mut plant, k as f64 * CHUNK, (k + 1) as f64 * CHUNK, &y).unwrap();
                let (t, e) = energy(&model, &mut ws, &y.q, &y.v);
                t_max = t_max.max(t);
                drift = drift.max((e - e0).abs());
                if let Some(i) = G::QUATERNION {
                    norm_error = norm_error.max((y.q.fixed_rows::<4>(i).norm() - 1.0).abs());
                }
            }
            if std::env::var_os("AM_PRINT_MEASURED").is_some() {
                eprintln!("{} gravity {gravity}: drift {:.2e} of max T", G::NAME, drift / t_max);
            }
            proptest::prop_assert!(drift <= DRIFT_TOLERANCE * t_max, "drift {drift} J, max T {t_max} J");
            proptest::prop_assert!(norm_error <= NORM_TOLERANCE, "quaternion norm off by {norm_error}");
            Ok(())
        })
        .unwrap();
}

/// Step of the central difference of E along the flow [s]. Small, because
/// a spatial arm's light links accelerate at up to 1e5 rad/s^2 and the
/// difference's truncation error grows with the acceleration squared
/// (1e-6 s left 3e-7 on spatial4; 1e-7 s leaves rounding, about 1e-9).
const FLOW_STEP: f64 = 1e-7;

fn power_balance_with_damping_and_inputs<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let strategy = (configuration::<G, NQ, NV, NU, NF>(), rates::<NV>(RATE_RANGE), inputs::<G, NQ, NV, NU, NF>());
    runner(128)
        .run(&strategy, |(q, v, u)| {
            let mut ws = Workspace::new();
            let (_, vd) = estimator::compute_forward_dynamics(&model, &mut ws, &q, &v, &u, &SVector::zeros()).unwrap();
            // Along the flow: q (+) h v with v moving by h v'.
            let at = |h: f64, ws: &mut Workspace<G, NQ, NV, NU, NF>| {
                energy(&model, ws, &manifold::step::<G, NQ, NV, NU, NF>(&q, &v, h), &(v + vd * h)).1
            };
            let de_dt = (at(FLOW_STEP, &mut ws) - at(-FLOW_STEP, &mut ws)) / (2.0 * FLOW_STEP);
            let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
            let d = estimator::compute_damping_matrix(&model, &mut ws).unwrap();
            let power = v.dot(&(a * u - d * v));
            let scale = max_abs(&[power, v.dot(&(a * u)), v.dot(&(d * v))]).max(1.0);
            // A hundred times the difference's rounding error (eps |E| / h, about 1e-9 here).
            proptest::prop_assert!((de_dt - power).abs() <= 1e-7 * scale, "dE/dt {de_dt} vs {power}");
            Ok(())
        })
        .unwrap();
}

test_every_model!(energy_is_conserved_without_damping_and_inputs, power_balance_with_damping_and_inputs);
