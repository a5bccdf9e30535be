//! A scenario file as written: TOML read with serde into these structs
//! (unknown keys are errors), and where its text comes from (a built-in
//! name or a path). Nothing here checks values against a model: that is
//! `check.rs`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

/// Scenarios shipped with the tool, by name (`am sim wall`).
pub const BUILTIN: &[(&str, &str)] = &[
    ("wall", include_str!("../../../scenarios/wall.toml")),
    ("wall3d", include_str!("../../../scenarios/wall3d.toml")),
    ("wall3d_px4", include_str!("../../../scenarios/wall3d_px4.toml")),
    ("calibration3d_px4", include_str!("../../../scenarios/calibration3d_px4.toml")),
    ("calibration", include_str!("../../../scenarios/calibration.toml")),
    ("calibration3d", include_str!("../../../scenarios/calibration3d.toml")),
];

/// The largest scenario file read [bytes].
pub const MAX_FILE_BYTES: u64 = 1 << 20;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// A scenario file as written.
pub struct ScenarioFile {
    /// The model it flies (a generated model's name).
    pub model: String,
    #[serde(default)]
    /// What it shows.
    pub description: String,
    /// Simulated time [s].
    pub duration: f64,
    /// Controller (and logging) rate [Hz].
    pub control_rate: f64,
    /// First-order time constant between commanded and actual thrust [s]; 0: none.
    #[serde(default)]
    pub rotor_lag: f64,
    /// Seed of the sensor noise.
    #[serde(default)]
    pub seed: u64,
    /// Where it starts.
    pub initial: InitialFile,
    /// Where the base goes.
    pub reference: ReferenceFile,
    /// The tendons' tensions.
    pub tendons: TendonsFile,
    #[serde(default)]
    /// The walls.
    pub walls: Vec<WallFile>,
    #[serde(default)]
    /// Sensor noise.
    pub noise: NoiseFile,
    /// Controller gains and weights; which keys exist depends on the base kind.
    #[serde(default)]
    pub controller: Option<toml::Table>,
    #[serde(default)]
    /// Estimator settings.
    pub estimators: EstimatorsFile,
    #[serde(default)]
    /// Errors of the model the controller and estimators use.
    pub model_error: ModelErrorFile,
    /// Model parameter overrides by name, for the simulated truth and the estimators alike.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// The rate of each sensor in the flight-stack logs (`--format ulog|mcap`).
    #[serde(default)]
    pub rates: RatesFile,
}

/// `[rates]`: each sensor's rate in the ULog and MCAP logs [Hz], at most
/// the control rate (default: the control rate, one sample per step).
#[derive(Debug, Default, Deserialize, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RatesFile {
    /// Base position and velocity (`vehicle_local_position`, `vehicle_odometry`).
    pub position: Option<f64>,
    /// Attitude (`vehicle_attitude`).
    pub attitude: Option<f64>,
    /// The IMU: body rates and accelerometer (`vehicle_angular_velocity`, `sensor_combined`).
    pub imu: Option<f64>,
    /// Motor commands and tendon tensions (`actuator_motors`, the tension topic).
    pub motors: Option<f64>,
    /// Joint encoders, angles and rates (the joint-state topic).
    pub encoders: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// `[initial]`: the starting state.
pub struct InitialFile {
    /// Configuration, one value per coordinate.
    pub q: Vec<f64>,
    /// Generalised speeds; `qd` is accepted for models with v = q'.
    pub v: Option<Vec<f64>>,
    /// Alias of `v` for models whose speeds are coordinate rates.
    pub qd: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// `[reference]`: where the base goes.
pub struct ReferenceFile {
    /// Constant base position reference.
    pub position: Option<Vec<f64>>,
    /// Or timed waypoints: each holds from its time until the next.
    pub waypoints: Option<Vec<WaypointFile>>,
    /// Heading reference of a spatial base [rad] (about world z).
    pub yaw: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// One timed position reference.
pub struct WaypointFile {
    /// Its start [s].
    pub t: f64,
    /// The base position from then on [m].
    pub position: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// `[tendons]`: constant tendon tensions.
pub struct TendonsFile {
    /// Constant tendon tensions [N], one per tendon.
    pub tension: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// `[[walls]]`: one plane.
pub struct WallFile {
    /// Unit normal pointing into free space.
    pub normal: Vec<f64>,
    /// Plane offset p in <n, x> = p [m].
    pub offset: f64,
    /// Contact stiffness [N/m].
    pub stiffness: f64,
    /// Contact damping [N s/m].
    pub damping: f64,
    /// Coulomb friction coefficient (the regularised law of docs/conventions.md); 0 by default.
    #[serde(default)]
    pub friction: f64,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
/// `[estimators]`: settings of the estimators.
pub struct EstimatorsFile {
    /// Bandwidth of the momentum observer and the filtered dynamic estimate [Hz].
    pub bandwidth: Option<f64>,
    /// Row weights of the weighted estimate, one per speed.
    pub weights: Option<Vec<f64>>,
}

/// Differences between the simulated truth and the model that the
/// controller and the estimators use, relative (0.1 = 10 % more).
#[derive(Debug, Default, Deserialize, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModelErrorFile {
    /// Thrust the rotors produce per unit commanded.
    #[serde(default)]
    pub thrust: f64,
    /// Every link's mass (and inertia).
    #[serde(default)]
    pub link_mass: f64,
    /// The base's mass (and inertia).
    #[serde(default)]
    pub base_mass: f64,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
/// `[noise]`: what the sensors add.
pub struct NoiseFile {
    /// Standard deviation per degree of freedom of the measured
    /// configuration [m, rad]: one per speed (an attitude error is a
    /// rotation vector in the body frame).
    pub q: Option<Vec<f64>>,
    /// Standard deviation per speed of the measured v [m/s, rad/s]; `qd` is
    /// accepted for models with v = q'.
    pub v: Option<Vec<f64>>,
    /// Alias of `v` for models whose speeds are coordinate rates.
    pub qd: Option<Vec<f64>>,
    /// A base accelerometer: its white-noise density [(m/s^2)/sqrt(Hz)];
    /// present (even 0) means the log carries `acc_*` columns.
    pub accelerometer_density: Option<f64>,
    /// Its constant bias per axis [m/s^2] (default zero).
    pub accelerometer_bias: Option<Vec<f64>>,
}

/// Where a scenario comes from: its name and text.
pub struct Source {
    /// Its name.
    pub name: String,
    /// Shown in messages: the path, or `builtin:<name>`.
    pub origin: String,
    /// The TOML text.
    pub text: String,
}

impl Source {
    /// A built-in name (`wall`) or a path to a TOML file.
    pub fn load(spec: &str) -> Result<Source, String> {
        if let Some((name, text)) = BUILTIN.iter().find(|(name, _)| *name == spec) {
            return Ok(Source { name: name.to_string(), origin: format!("builtin:{name}"), text: text.to_string() });
        }
        let path = Path::new(spec);
        if path.extension().is_none_or(|e| e != "toml") && !path.exists() {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            return Err(format!(
                "{spec}: no such built-in scenario (built in: {}) and no such .toml file",
                names.join(", ")
            ));
        }
        let size = std::fs::metadata(path).map_err(|e| format!("{spec}: cannot read: {e}"))?.len();
        if size > MAX_FILE_BYTES {
            return Err(format!("{spec}: {size} bytes; a scenario file is at most {MAX_FILE_BYTES} bytes"));
        }
        let bytes = std::fs::read(path).map_err(|e| format!("{spec}: cannot read: {e}"))?;
        let text = String::from_utf8(bytes).map_err(|e| format!("{spec}: not UTF-8 text: {e}"))?;
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scenario".into());
        Ok(Source { name, origin: spec.to_string(), text })
    }

    /// The file parsed (unknown keys are errors), its origin in the message.
    pub fn parse(&self) -> Result<ScenarioFile, String> {
        // A byte-order mark is not TOML; editors on some systems add one.
        let text = self.text.strip_prefix('\u{feff}').unwrap_or(&self.text);
        toml::from_str(text).map_err(|e| format!("{}: {}", self.origin, e.to_string().trim_end()))
    }
}
