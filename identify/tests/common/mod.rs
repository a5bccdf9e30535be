//! The fixtures of the tests against a known truth: simulated calibration
//! flights of planar4 and spatial4 (the true parameters the models'
//! defaults) as a log holds them.
#![allow(dead_code)] // each test file uses its own part

use estimator::GeneratedModel;
use flightlog::csv_log::LogSample;
use sim::params::Overrides;
use sim::scenario::{self, Source};

pub type P4 = estimator::planar4::Planar4;
pub type S4 = estimator::spatial4::Spatial4;

/// The study's realistic sensor noise, for each model.
pub const PLANAR_NOISE: &str = "\n[noise]\nq = [0.0005, 0.0005, 0.002, 0.00044, 0.00044, 0.00044, 0.00044]\n\
                            v = [0.01, 0.01, 0.005, 0.05, 0.05, 0.05, 0.05]\n";
pub fn spatial_noise() -> String {
    format!(
        "\n[noise]\nq = [0.0005, 0.0005, 0.0005, 0.002, 0.002, 0.002, {j}]\nv = [0.01, 0.01, 0.01, 0.005, 0.005, 0.005, {w}]\n",
        j = ["0.00044"; 8].join(", "),
        w = ["0.05"; 8].join(", ")
    )
}

/// The samples of a scenario run as a log holds them: the sensors'
/// readings (the truth when the scenario has no noise).
pub fn flight<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    text: &str,
) -> Vec<LogSample<NQ, NV, NU, NF>> {
    let source = Source { name: "t".into(), origin: "test".into(), text: text.into() };
    let file = source.parse().unwrap();
    let scenario = scenario::check::<G, NQ, NV, NU, NF>(&source, file, &Overrides::default()).unwrap();
    let run = sim::simulate::simulate(&scenario, &[]).unwrap();
    run.samples
        .iter()
        .enumerate()
        .map(|(k, s)| LogSample {
            line: k as u64 + 2,
            t: s.t,
            q: s.q_measured,
            v: s.v_measured,
            u: s.u_commanded,
            acc: None,
        })
        .collect()
}

/// The built-in calibration flights (10 s of free flight through four
/// waypoints, noise-free): `scenarios/calibration.toml` and
/// `scenarios/calibration3d.toml`.
pub fn planar_calibration() -> String {
    include_str!("../../../scenarios/calibration.toml").to_string()
}

pub fn spatial_calibration() -> String {
    include_str!("../../../scenarios/calibration3d.toml").to_string()
}

/// The planar4 calibration flight with `noise` (a `[noise]` table or "").
pub fn planar_free_flight(noise: &str) -> Vec<LogSample<7, 7, 4, 2>> {
    flight::<P4, 7, 7, 4, 2>(&(planar_calibration() + noise))
}

/// The spatial4 calibration flight with `noise`.
pub fn spatial_free_flight(noise: &str) -> Vec<LogSample<15, 14, 8, 3>> {
    flight::<S4, 15, 14, 8, 3>(&(spatial_calibration() + noise))
}
