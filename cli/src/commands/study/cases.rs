//! `am study`: every estimator on the wall scenario over sensor noise,
//! rotor lag and model error, several seeds each, in parallel.
//!
//! Noise levels are multiples of a realistic sensor set ([`realistic_noise`]);
//! the observer and the filtered dynamic estimate run at every bandwidth of
//! [`BANDWIDTHS`] in the same simulation (estimators do not act on the
//! flight, so one trajectory serves all of them), and the study picks, per
//! noise level, the bandwidth that minimises the observer's whole-run RMSE.

use estimator::nalgebra::SVector;
use estimator::GeneratedModel;
use rayon::prelude::*;
use serde::Serialize;

use estimator::{EstimatorSettings, Method};
use sim::estimators::EstimatorSpec;
use sim::scenario::{perturbed, Accelerometer, ModelErrorFile, Scenario};
use sim::simulate::{simulate, SimError};
use sim::summary::summarize;

/// Noise levels, as multiples of [`realistic_noise`]: none to three times realistic.
pub const NOISE_LEVELS: [f64; 5] = [0.0, 0.1, 0.3, 1.0, 3.0];
/// The level the targets refer to.
pub const REALISTIC: f64 = 1.0;
/// The seeds `am study --seeds N` draws from, in order.
pub const SEEDS: [u64; 4] = [1, 2, 3, 4];
/// Observer and filter bandwidths swept [Hz].
pub const BANDWIDTHS: [f64; 13] = [0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0, 100.0];
/// The fixed-lag smoother's lags swept at realistic noise [s] (the other
/// cases run it at [`estimator::DEFAULT_LAG`] only): from the filter at the
/// smoother's force rate (0) to a tenth of a second.
pub const LAGS: [f64; 7] = [0.0, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1];
/// A realistic first-order rotor lag [s]: small-drone motors with
/// propellers have time constants of 20-90 ms.
pub const ROTOR_LAG: f64 = 0.05;
/// Model errors: thrust coefficient +-10 %, link mass +-20 %, base mass +-5 %.
pub const MODEL_ERRORS: [(&str, f64, f64, f64); 6] = [
    ("thrust -10%", -0.1, 0.0, 0.0),
    ("thrust +10%", 0.1, 0.0, 0.0),
    ("link mass -20%", 0.0, -0.2, 0.0),
    ("link mass +20%", 0.0, 0.2, 0.0),
    ("base mass -5%", 0.0, 0.0, -0.05),
    ("base mass +5%", 0.0, 0.0, 0.05),
];

/// The study's accelerometer: the TDK ICM-42688-P's noise density (70
/// ug/sqrt(Hz), datasheet DS-000347)...
pub const ACCELEROMETER_DENSITY: f64 = estimator::ICM42688P_DENSITY;

/// ... and a constant bias of about 20 mg per axis (the order of a MEMS
/// accelerometer's zero-g offset; assumed, not a datasheet figure), mixed
/// in sign so that no axis is special.
pub fn accelerometer_bias<const NF: usize>() -> SVector<f64, NF> {
    const BIAS: [f64; 3] = [0.2, -0.15, 0.18];
    SVector::from_fn(|k, _| BIAS[k % 3])
}

/// Without sensor noise the Kalman filter still assumes this fraction of
/// the realistic set.
pub const KALMAN_NOISE_FLOOR: f64 = 0.1;

/// Standard deviations (q, qd) of a realistic sensor set, per coordinate:
///
/// * base position: 0.5 mm, optical motion capture in flight;
/// * base attitude: 2 mrad (about 0.1 deg), motion capture or an attitude filter;
/// * joint angles: 0.44 mrad, the quantisation of a 12-bit magnetic encoder
///   (2 pi / 4096 / sqrt(12));
/// * base velocity: 10 mm/s, motion-capture positions differentiated and
///   filtered at 1 kHz (or visual-inertial odometry);
/// * base angular rate: 5 mrad/s, a MEMS gyroscope (0.005 deg/s/sqrt(Hz)
///   over a 500 Hz band gives 2 mrad/s; 5 leaves room for vibration);
/// * joint rates: 50 mrad/s, encoder angles differentiated and low-passed
///   (raw backward differences at 1 kHz would give 0.6 rad/s).
pub fn realistic_noise<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> (SVector<f64, NV>, SVector<f64, NV>) {
    let q = SVector::from_fn(|i, _| match kind::<G, NQ, NV, NU, NF>(i) {
        Kind::BasePosition => 0.5e-3,
        Kind::BaseAngle => 2e-3,
        Kind::Joint => 0.44e-3,
    });
    let qd = SVector::from_fn(|i, _| match kind::<G, NQ, NV, NU, NF>(i) {
        Kind::BasePosition => 10e-3,
        Kind::BaseAngle => 5e-3,
        Kind::Joint => 50e-3,
    });
    (q, qd)
}

enum Kind {
    BasePosition,
    BaseAngle,
    Joint,
}

/// What degree of freedom `i` (an index into v) is.
fn kind<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    i: usize,
) -> Kind {
    let translations = match G::STRUCTURE.base {
        estimator::structure::BaseKind::Planar => 2,
        estimator::structure::BaseKind::Spatial => 3,
    };
    if i >= G::BASE_VELOCITIES {
        Kind::Joint
    } else if i < translations {
        Kind::BasePosition
    } else {
        Kind::BaseAngle
    }
}

/// One simulation of the study.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Case {
    /// "noise", "rotor lag" or "model error".
    pub group: &'static str,
    /// Human-readable condition (e.g. "thrust +10%").
    pub condition: String,
    /// Noise as a multiple of the realistic sensor set.
    pub noise_level: f64,
    /// Rotor time constant [s].
    pub rotor_lag: f64,
    /// Relative thrust error of the truth.
    pub thrust_error: f64,
    /// Relative link-mass error of the truth.
    pub link_mass_error: f64,
    /// Relative base-mass error of the truth.
    pub base_mass_error: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Whether the base carries the study's accelerometer.
    pub accelerometer: bool,
}

/// The study's grid: noise levels x seeds; the rotor lag without and with
/// realistic noise x seeds; each model error, noise-free, one seed.
pub fn cases(seeds: &[u64]) -> Vec<Case> {
    let base = |group, condition: String, noise_level, seed| Case {
        group,
        condition,
        noise_level,
        rotor_lag: 0.0,
        thrust_error: 0.0,
        link_mass_error: 0.0,
        base_mass_error: 0.0,
        seed,
        accelerometer: false,
    };
    let mut out = Vec::new();
    for &level in &NOISE_LEVELS {
        for &seed in seeds {
            out.push(base("noise", format!("noise {level}x"), level, seed));
        }
    }
    for &level in &[0.0, REALISTIC] {
        for &seed in seeds {
            out.push(Case {
                rotor_lag: ROTOR_LAG,
                ..base("rotor lag", format!("lag {} ms, noise {level}x", ROTOR_LAG * 1e3), level, seed)
            });
        }
    }
    for &seed in seeds {
        out.push(Case {
            accelerometer: true,
            ..base("accelerometer", format!("noise {REALISTIC}x, accelerometer"), REALISTIC, seed)
        });
    }
    for (name, thrust, link, base_mass) in MODEL_ERRORS {
        out.push(Case {
            thrust_error: thrust,
            link_mass_error: link,
            base_mass_error: base_mass,
            ..base("model error", name.to_string(), 0.0, seeds[0])
        });
    }
    out
}

/// One estimator's figures in one case.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Record {
    #[serde(flatten)]
    /// The case.
    pub case: Case,
    /// The method's name.
    pub method: &'static str,
    /// Bandwidth [Hz] for the methods that have one.
    pub bandwidth: Option<f64>,
    /// The fixed-lag smoother's lag [s].
    pub lag: Option<f64>,
    /// RMSE in free flight [N].
    pub rmse_free_flight: f64,
    /// RMSE over the impact window [N].
    pub rmse_impact: f64,
    /// RMSE in steady contact [N].
    pub rmse_steady: f64,
    /// RMSE over the whole run [N].
    pub rmse_total: f64,
    /// |mean estimate - mean true force| over steady contact [N].
    pub steady_bias: f64,
    /// Its components [N], one per force axis.
    pub steady_bias_components: Vec<f64>,
    /// Time to 90 % of the contact force after first contact [s].
    pub time_to_90: Option<f64>,
    /// Settling time after first contact [s] (`summary::MethodSummary::settling_time`).
    pub settling_time: Option<f64>,
    /// Largest |estimate| in free flight after the first second [N] (the
    /// true force is zero there).
    pub free_flight_peak_after_1s: f64,
    /// RMSE in free flight from `LEARNED` on [N]: what is left once an
    /// estimator that learns a model error (the Kalman filter's thrust
    /// scale) has had time to; NaN when first contact comes before then.
    pub rmse_free_flight_after_2s: f64,
}

/// Free flight counts from here for the peak, past the take-off transient [s].
pub const FREE_FLIGHT_SETTLED: f64 = 1.0;

/// Free flight counts from here for `rmse_free_flight_after_2s` [s].
pub const LEARNED: f64 = 2.0;

/// The estimators of a case: the methods without a bandwidth once, the
/// two with one at every bandwidth, the fixed-lag smoother at every lag of
/// `lags`; the Kalman filter and the smoothers with `kalman` (the case's
/// sensor noise, thrust-scale estimation on).
pub fn specs<const NV: usize>(
    weights: Option<SVector<f64, NV>>,
    kalman: estimator::KalmanOptions<NV>,
    lags: &[f64],
) -> Vec<EstimatorSpec<NV>> {
    let mut out = Vec::new();
    for method in Method::ALL {
        let bandwidths: &[f64] = if method.has_bandwidth() { &BANDWIDTHS } else { &[estimator::DEFAULT_BANDWIDTH] };
        let lags: &[f64] = if method == Method::FixedLag { lags } else { &[estimator::DEFAULT_LAG] };
        for &bandwidth in bandwidths {
            for &lag in lags {
                let kalman = estimator::KalmanOptions { lag: Some(lag), ..kalman };
                out.push(EstimatorSpec {
                    method,
                    settings: EstimatorSettings { bandwidth, weights, kalman, ..Default::default() },
                });
            }
        }
    }
    out
}

/// The lags the fixed-lag smoother runs at in `case`: every one of [`LAGS`]
/// at realistic noise without the accelerometer, the default elsewhere.
pub fn lags_of(case: &Case) -> &'static [f64] {
    if case.group == "noise" && case.noise_level == REALISTIC {
        &LAGS
    } else {
        &[estimator::DEFAULT_LAG]
    }
}

/// Simulates one case from the base scenario.
pub fn run_case<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    base: &Scenario<G, NQ, NV, NU, NF>,
    case: &Case,
) -> Result<Vec<Record>, SimError> {
    let mut sc = base.clone();
    let (q, v) = realistic_noise::<G, NQ, NV, NU, NF>();
    sc.noise_q = q * case.noise_level;
    sc.noise_v = v * case.noise_level;
    sc.rotor_lag = case.rotor_lag;
    sc.seed = case.seed;
    sc.model_error =
        ModelErrorFile { thrust: case.thrust_error, link_mass: case.link_mass_error, base_mass: case.base_mass_error };
    sc.truth = perturbed(&sc.model, &sc.model_error).map_err(SimError::Model)?;
    sc.accelerometer =
        case.accelerometer.then(|| Accelerometer { density: ACCELEROMETER_DENSITY, bias: accelerometer_bias() });
    // The filter is told the sensors' noise, as the observer gets its best
    // bandwidth; without noise it assumes a tenth of the realistic set (the
    // integration's own error is not zero).
    let level = case.noise_level.max(KALMAN_NOISE_FLOOR);
    let kalman = estimator::KalmanOptions {
        sigma_q: Some(q * level),
        sigma_v: Some(v * level),
        estimate_thrust_scale: true,
        ..Default::default()
    };
    let specs = specs(base.estimators.weights, kalman, lags_of(case));
    let run = simulate(&sc, &specs)?;
    let summary = summarize(&sc.name, &run);
    let t_c = run.first_contact().unwrap_or(f64::INFINITY);
    let peaks = run.estimates.iter().map(|column| {
        let free_flight = |from: f64| run.samples.iter().zip(column).filter(move |(s, _)| s.t >= from && s.t < t_c);
        let peak = free_flight(FREE_FLIGHT_SETTLED).filter_map(|(_, e)| e.map(|e| e.force.norm())).fold(0.0, f64::max);
        let squares: Vec<f64> =
            free_flight(LEARNED).filter_map(|(s, e)| e.map(|e| (e.force - s.force).norm_squared())).collect();
        (peak, (squares.iter().sum::<f64>() / squares.len() as f64).sqrt())
    });
    Ok(summary
        .methods
        .iter()
        .zip(peaks)
        .zip(&specs)
        .map(|((m, (free_flight_peak_after_1s, rmse_free_flight_after_2s)), spec)| Record {
            case: case.clone(),
            method: m.method,
            bandwidth: m.bandwidth,
            lag: (spec.method == Method::FixedLag).then_some(spec.settings.kalman.lag).flatten(),
            rmse_free_flight: m.rmse[0],
            rmse_impact: m.rmse[1],
            rmse_steady: m.rmse[2],
            rmse_total: m.rmse_total,
            steady_bias: m.steady_error,
            steady_bias_components: m.steady_bias.clone(),
            time_to_90: m.time_to_90,
            settling_time: m.settling_time,
            free_flight_peak_after_1s,
            rmse_free_flight_after_2s,
        })
        .collect())
}

/// Runs every case in parallel; `progress` is called once per finished case.
pub fn run<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    base: &Scenario<G, NQ, NV, NU, NF>,
    cases: &[Case],
    progress: impl Fn() + Sync,
) -> Result<Vec<Record>, SimError> {
    let per_case: Vec<Result<Vec<Record>, SimError>> = cases
        .par_iter()
        .map(|case| {
            let r = run_case(base, case);
            progress();
            r
        })
        .collect();
    let mut out = Vec::new();
    for r in per_case {
        out.extend(r?);
    }
    Ok(out)
}

/// Mean of `metric` over the seeds of the records that `keep` selects.
pub fn mean(records: &[Record], keep: impl Fn(&Record) -> bool, metric: impl Fn(&Record) -> f64) -> f64 {
    let values: Vec<f64> = records.iter().filter(|r| keep(r)).map(metric).collect();
    values.iter().sum::<f64>() / values.len() as f64
}

/// The observer bandwidth with the smallest mean whole-run RMSE at a noise
/// level (noise group, no lag, exact model).
pub fn best_bandwidth(records: &[Record], noise_level: f64) -> f64 {
    let rmse = |bw: f64| {
        mean(
            records,
            |r| {
                r.case.group == "noise"
                    && r.case.noise_level == noise_level
                    && r.method == "momentum"
                    && r.bandwidth == Some(bw)
            },
            |r| r.rmse_total,
        )
    };
    BANDWIDTHS.iter().copied().min_by(|a, b| rmse(*a).total_cmp(&rmse(*b))).expect("BANDWIDTHS is not empty")
}

/// Selects `method` in `group` at `noise_level`, at `bandwidth` if it has
/// one, the fixed-lag smoother at its default lag.
pub fn selects(r: &Record, group: &str, noise_level: f64, method: &str, bandwidth: f64) -> bool {
    r.case.group == group
        && r.case.noise_level == noise_level
        && r.method == method
        && r.bandwidth.is_none_or(|b| b == bandwidth)
        && at_default_lag(r)
}

/// Whether a record is not the fixed-lag smoother's, or is it at its default lag.
pub fn at_default_lag(r: &Record) -> bool {
    r.lag.is_none_or(|l| l == estimator::DEFAULT_LAG)
}
