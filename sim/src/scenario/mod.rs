//! Scenario files: what to simulate. TOML, read with serde, then checked
//! against the model it names; every problem is reported with the file,
//! the key and what is wrong, before anything runs or is written.

mod check;
mod file;

use estimator::nalgebra::SVector;
use estimator::{EstimatorSettings, GeneratedModel, Model};

pub use check::{check, perturbed};
pub use file::{
    EstimatorsFile, InitialFile, ModelErrorFile, NoiseFile, ReferenceFile, ScenarioFile, Source, TendonsFile, WallFile,
    WaypointFile, BUILTIN, MAX_FILE_BYTES,
};

use crate::control::ControllerSettings;
use crate::plant::contact::Wall;

/// The longest run a scenario may ask for, in control steps (1000 s at
/// 1 kHz). The run keeps every sample in memory, within
/// `simulate::MEMORY_LIMIT` (about 1.1 kB a sample for spatial4 with every
/// estimator: 1.1 GB at this length, 1.7 GB peak for `am sim` with its log
/// and figures; the offline smoother, 11.1 kB more a sample, is skipped
/// when it would not fit).
pub const MAX_STEPS: f64 = 1_000_000.0;
/// A simulated base accelerometer: the specific force at the base's centre
/// of mass in the body frame, plus a constant bias and white noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accelerometer<const NF: usize> {
    /// Noise density [(m/s^2)/sqrt(Hz)].
    pub density: f64,
    /// Bias per axis [m/s^2].
    pub bias: SVector<f64, NF>,
}

impl<const NF: usize> Accelerometer<NF> {
    /// The standard deviation of one sample at `rate` [Hz]: the density
    /// over the Nyquist band, density sqrt(rate / 2).
    pub fn sigma(&self, rate: f64) -> f64 {
        estimator::sample_sigma(self.density, rate)
    }
}

/// A checked scenario for model `G`.
#[derive(Clone, Debug)]
pub struct Scenario<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    /// Its name (the built-in name or the file stem).
    pub name: String,
    /// What it shows.
    pub description: String,
    /// Simulated time [s].
    pub duration: f64,
    /// Controller and logging rate [Hz].
    pub control_rate: f64,
    /// Rotor time constant [s]; 0: none.
    pub rotor_lag: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Initial configuration.
    pub q0: SVector<f64, NQ>,
    /// Initial speeds.
    pub v0: SVector<f64, NV>,
    /// (start time, base position reference), sorted by time; the first starts at 0.
    pub reference: Vec<(f64, SVector<f64, NF>)>,
    /// Heading reference [rad] (spatial bases).
    pub yaw: f64,
    /// Tension of every input that is a tendon, by input index (0 for thrusts).
    pub tensions: SVector<f64, NU>,
    /// The walls the end effector may touch.
    pub walls: Vec<Wall<NF>>,
    /// Standard deviation of the configuration noise per degree of freedom (dim NV).
    pub noise_q: SVector<f64, NV>,
    /// Standard deviation of the speed noise per speed (dim NV).
    pub noise_v: SVector<f64, NV>,
    /// The base accelerometer, if the scenario has one.
    pub accelerometer: Option<Accelerometer<NF>>,
    /// The controller's gains and weights.
    pub controller: ControllerSettings,
    /// Settings of the estimators it runs.
    pub estimators: EstimatorSettings<NV>,
    /// The model the controller and the estimators use.
    pub model: Model<G, NQ, NV, NU, NF>,
    /// The simulated truth: `model` with the scenario's model errors.
    pub truth: Model<G, NQ, NV, NU, NF>,
    /// The relative errors between truth and model.
    pub model_error: ModelErrorFile,
    /// Each sensor's rate in the flight-stack logs [Hz] (checked: in (0, control_rate]).
    pub rates: Rates,
}

/// Each sensor's rate in the flight-stack logs [Hz].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    /// Base position and velocity.
    pub position: f64,
    /// Attitude.
    pub attitude: f64,
    /// Body rates and accelerometer.
    pub imu: f64,
    /// Motor commands and tendon tensions.
    pub motors: f64,
    /// Joint angles and rates.
    pub encoders: f64,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Scenario<G, NQ, NV, NU, NF>
{
    /// Number of control steps.
    pub fn steps(&self) -> usize {
        (self.duration * self.control_rate).round() as usize
    }

    /// Base position reference at time t.
    pub fn reference_at(&self, t: f64) -> SVector<f64, NF> {
        self.reference.iter().rev().find(|(start, _)| *start <= t).unwrap_or(&self.reference[0]).1
    }
}
