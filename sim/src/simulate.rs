//! One simulation run: the controller at its own rate with zero-order
//! hold, the plant integrated between control instants (restarting at each
//! and at every contact event), recording at each instant what a flight
//! controller would see: the sensed state (with the scenario's noise) and
//! the commanded input. Every estimator is then fed those records
//! ([`crate::columns`], in parallel).

use std::time::{Duration, Instant};

use estimator::nalgebra::SVector;
use estimator::{Estimate, GeneratedModel, InputKind, Method, Parameters};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use crate::columns::{self, Columns, Failure, Job};
use crate::control::{Controller, ControllerError};
use crate::estimators::EstimatorSpec;
use crate::integrate::{IntegrationError, Integrator, Settings, Stats};
use crate::plant::{InputHold, Plant, PlantState};
pub use crate::sample::Sample;
use crate::scenario::Scenario;

/// A finished run.
pub struct Run<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// One sample per control instant.
    pub samples: Vec<Sample<NQ, NV, NU, NF>>,
    /// The estimators run, in column order.
    pub estimators: Vec<EstimatorSpec<NV>>,
    /// estimates[m][k]: estimator m at sample k (None while it warms up).
    pub estimates: Vec<Vec<Option<Estimate<NF>>>>,
    /// resets[m]: how often estimator m diverged and was reset (the Kalman
    /// filter; what a flight stack does with a diverged filter).
    pub resets: Vec<usize>,
    /// Contact mode switches located by the integrator: (time, wall, now in contact).
    pub switches: Vec<(f64, usize, bool)>,
    /// The integrator's work counts.
    pub stats: Stats,
    /// Wall-clock time of the run, logging excluded.
    pub elapsed: Duration,
    /// What the run did that its caller should know (a method skipped).
    pub notes: Vec<String>,
}

impl<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> Run<NQ, NV, NU, NF> {
    /// Time of the first contact onset, located by the integrator.
    pub fn first_contact(&self) -> Option<f64> {
        self.switches.iter().find(|(_, _, onset)| *onset).map(|(t, _, _)| *t)
    }
}

/// The memory a run may hold [bytes]: 4 GiB, a sixth of this project's
/// 24 GiB machines. A run keeps every sample and every estimate (about
/// 1.1 kB per sample for spatial4 with every method, 0.7 kB for planar4)
/// and the offline smoother its records (11.1 and 2.6 kB more): a 1000 s
/// spatial4 run at 1 kHz fits without the smoother, which it then skips
/// (measured 2026-12-18: `am sim` of wall3d for 1000 s peaked at 1.7 GB
/// with its log and figures, against 11.9 GB before).
pub const MEMORY_LIMIT: usize = 4 << 30;

#[derive(Debug)]
/// Why a run stopped.
pub enum SimError {
    /// The controller could not be built or refused a state.
    Controller(ControllerError),
    /// The integration failed.
    Integration {
        /// The start of the interval that failed [s].
        t: f64,
        /// Why.
        error: IntegrationError,
    },
    /// An estimator refused a sample.
    Estimator {
        /// The method.
        method: &'static str,
        /// The sample's time [s].
        t: f64,
        /// Why.
        error: estimator::Error,
    },
    /// The model refused a state.
    Model(estimator::Error),
    /// The run would need more than [`MEMORY_LIMIT`].
    TooLarge {
        /// What it would need [bytes].
        bytes: usize,
        /// The samples it has.
        samples: usize,
    },
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::Controller(e) => write!(f, "{e}"),
            SimError::Integration { t, error } => write!(f, "integration failed after t = {t} s: {error}"),
            SimError::Estimator { method, t, error } => write!(f, "{method} estimate failed at t = {t} s: {error}"),
            SimError::Model(e) => write!(f, "{e}"),
            SimError::TooLarge { bytes, samples } => write!(
                f,
                "{samples} samples would hold {:.1} GB, over the simulator's {} GiB: shorten the run or lower its rate",
                *bytes as f64 / 1e9,
                MEMORY_LIMIT >> 30
            ),
        }
    }
}

impl std::error::Error for SimError {}

/// Runs every method with the scenario's estimator settings.
pub fn simulate_all<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    scenario: &Scenario<G, NQ, NV, NU, NF>,
) -> Result<Run<NQ, NV, NU, NF>, SimError> {
    simulate(scenario, &EstimatorSpec::all(scenario.estimators))
}

/// Runs `scenario` with the given estimators.
pub fn simulate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    scenario: &Scenario<G, NQ, NV, NU, NF>,
    estimators: &[EstimatorSpec<NV>],
) -> Result<Run<NQ, NV, NU, NF>, SimError> {
    simulate_with(scenario, estimators, Settings::SIMULATION, |_| {})
}

/// Runs `scenario` with the given estimators and integrator settings;
/// `progress` is called with the simulated time after every control step.
pub fn simulate_with<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    scenario: &Scenario<G, NQ, NV, NU, NF>,
    estimators: &[EstimatorSpec<NV>],
    integration: Settings,
    mut progress: impl FnMut(f64),
) -> Result<Run<NQ, NV, NU, NF>, SimError> {
    let started = Instant::now();
    // The controller and the estimators know the nominal model; the plant is the truth.
    let model = scenario.model;
    let mut controller =
        Controller::new(model, &scenario.controller, &scenario.q0, scenario.tensions, scenario.control_rate)
            .map_err(SimError::Controller)?;
    let mut plant = Plant::new(&scenario.truth, &scenario.walls);
    let mut integrator = Integrator::new(integration);
    // The estimators get the accelerometer's noise level when there is one.
    let specs: Vec<EstimatorSpec<NV>> = estimators
        .iter()
        .map(|s| {
            let mut s = *s;
            if let Some(a) = &scenario.accelerometer {
                s.settings.kalman.sigma_acc = Some(a.sigma(scenario.control_rate).max(MIN_ACCELEROMETER_SIGMA));
            }
            s
        })
        .collect();
    let specs = &specs[..];
    // Memory, decided up front: the samples and estimates always, the
    // smoother's records only when they fit too.
    let steps = scenario.steps();
    let per_sample =
        core::mem::size_of::<Sample<NQ, NV, NU, NF>>() + specs.len() * core::mem::size_of::<Option<Estimate<NF>>>();
    let smoother = <G::Kalman as estimator::KalmanSmoother<G, NQ, NV, NU, NF>>::BYTES_PER_SAMPLE;
    let samples_needed = steps + 1;
    let base = samples_needed.saturating_mul(per_sample);
    if base > MEMORY_LIMIT {
        return Err(SimError::TooLarge { bytes: base, samples: samples_needed });
    }
    let smooth_fits = base.saturating_add(samples_needed.saturating_mul(smoother)) <= MEMORY_LIMIT;
    let mut notes = Vec::new();
    if !smooth_fits && specs.iter().any(|s| s.method == Method::Smoother) {
        notes.push(format!(
            "the smoother would hold {:.1} GB more for {samples_needed} samples: skipped (its columns are NaN)",
            samples_needed as f64 * smoother as f64 / 1e9
        ));
    }
    // The estimators are built before the flight, so a bad setting stops
    // the run at once; they run after it (`columns`). A method the model
    // cannot support (the arm-only estimate of a rigid tool) is skipped
    // with a note, its columns NaN.
    let jobs = specs
        .iter()
        .map(|s| match s.method {
            Method::Smoother if smooth_fits => Ok(Job::Smoother),
            Method::Smoother => Ok(Job::Skipped),
            Method::FixedLag => Ok(Job::FixedLag),
            _ => match s.build(model) {
                Ok(e) => Ok(Job::Causal(Box::new(e))),
                Err(error @ estimator::Error::MethodUnavailable { .. }) => {
                    notes.push(format!("{error}: skipped (its columns are NaN)"));
                    Ok(Job::Skipped)
                }
                Err(error) => Err(SimError::Estimator { method: s.method.name(), t: 0.0, error }),
            },
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(scenario.seed);
    // The accelerometer draws from its own stream, so adding one leaves the
    // other sensors' noise (and every other estimate) as it was.
    let mut acc_rng = rand::rngs::StdRng::seed_from_u64(scenario.seed ^ 0xacce1);
    let mut noise = |sigma: &SVector<f64, NV>| {
        SVector::<f64, NV>::from_fn(|i, _| {
            let z: f64 = StandardNormal.sample(&mut rng);
            sigma[i] * z
        })
    };
    let lagged: [bool; NU] = std::array::from_fn(|i| G::INPUTS[i].kind == InputKind::Thrust);
    // What each rotor really produces per unit commanded (a thrust model error).
    let truth = scenario.truth.params().as_slice();
    let mut gain = SVector::<f64, NU>::repeat(1.0);
    for rotor in G::STRUCTURE.rotors {
        gain[rotor.input] = truth[rotor.thrust_scale];
    }

    let dt = 1.0 / scenario.control_rate;
    let mut samples = Vec::with_capacity(steps + 1);
    let mut y = PlantState::new(scenario.q0, scenario.v0);
    plant.start(0.0, &y).map_err(SimError::Model)?;
    let mut u_lagged = None;
    for k in 0..=steps {
        let t = k as f64 * dt;
        let (q, v) = (y.q, y.v);
        let u_commanded =
            controller.update(&q, &v, &scenario.reference_at(t), scenario.yaw).map_err(SimError::Controller)?;
        // The rotors start at the first command (spun up before t = 0).
        let start = u_lagged.unwrap_or(u_commanded);
        plant.input = InputHold { t0: t, commanded: u_commanded, start, lag: scenario.rotor_lag, lagged };
        let ee = plant.ee_state(&y).map_err(SimError::Model)?;
        let q_measured = estimator::manifold::integrate::<G, NQ, NV, NU, NF>(&q, &noise(&scenario.noise_q), 1.0);
        let v_measured = v + noise(&scenario.noise_v);
        let acc = match &scenario.accelerometer {
            Some(a) => {
                let rates = plant.rates(t, &y).map_err(SimError::Model)?;
                let sigma = a.sigma(scenario.control_rate);
                let white = SVector::<f64, NF>::from_fn(|_, _| {
                    let z: f64 = StandardNormal.sample(&mut acc_rng);
                    sigma * z
                });
                Some(estimator::specific_force(&scenario.truth, &q, &rates.v) + a.bias + white)
            }
            None => None,
        };
        let penetration = scenario.walls.iter().map(|w| w.penetration(&ee.position)).fold(f64::NAN, f64::max);
        samples.push(Sample {
            t,
            q,
            v,
            q_measured,
            v_measured,
            u_commanded,
            u_actual: start.component_mul(&gain),
            force: ee.force,
            ee_position: ee.position,
            ee_velocity: ee.velocity,
            penetration,
            acc,
        });
        if k == steps {
            break;
        }
        let t_next = (k + 1) as f64 * dt;
        y = integrator.advance(&mut plant, t, t_next, &y).map_err(|error| SimError::Integration { t, error })?;
        u_lagged = Some(plant.input.at(t_next));
        progress(t_next);
    }
    let Columns { columns: estimates, resets } = columns::run(model, specs, jobs, &samples)
        .map_err(|Failure { method, t, error }| SimError::Estimator { method, t, error })?;
    Ok(Run {
        samples,
        estimators: specs.to_vec(),
        estimates,
        resets,
        notes,
        switches: plant.switches.clone(),
        stats: integrator.stats(),
        elapsed: started.elapsed(),
    })
}

/// Whether a run of `steps` control steps with `estimators` estimators
/// fits `limit` bytes: `Err(TooLarge)` when its samples and estimates do
/// not, `Ok(false)` when they do but the offline smoother's records would
/// not (the run then skips it), `Ok(true)` when everything fits.
pub fn memory_plan<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    steps: usize,
    estimators: usize,
    limit: usize,
) -> Result<bool, SimError> {
    let samples = steps.saturating_add(1);
    let per_sample =
        core::mem::size_of::<Sample<NQ, NV, NU, NF>>() + estimators * core::mem::size_of::<Option<Estimate<NF>>>();
    let smoother = <G::Kalman as estimator::KalmanSmoother<G, NQ, NV, NU, NF>>::BYTES_PER_SAMPLE;
    let base = samples.saturating_mul(per_sample);
    if base > limit {
        return Err(SimError::TooLarge { bytes: base, samples });
    }
    Ok(base.saturating_add(samples.saturating_mul(smoother)) <= limit)
}

/// The accelerometer noise the filter assumes at least [m/s^2]: an ideal
/// (noise-free) simulated accelerometer still has the integration's error.
const MIN_ACCELEROMETER_SIGMA: f64 = 1e-4;
