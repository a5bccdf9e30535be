//! The command line's shared argument groups and value parsers.

use std::path::PathBuf;

use clap::builder::PossibleValuesParser;
use clap::Args;
use estimator::nalgebra::SVector;
use estimator::Method;
use sim::params::Overrides;

/// `--model`: one of the models this build has.
pub fn model_arg() -> PossibleValuesParser {
    PossibleValuesParser::new(estimator::MODEL_NAMES)
}

/// `--method`: a method's name, each listed with its summary in `--help`.
pub fn method_arg() -> impl clap::builder::TypedValueParser<Value = Method> {
    use clap::builder::{PossibleValue, TypedValueParser};
    PossibleValuesParser::new(Method::ALL.map(|m| PossibleValue::new(m.name()).help(m.summary())))
        .try_map(|name| Method::from_name(&name).ok_or_else(|| format!("unknown method {name:?}")))
}

/// Model parameters at run time.
#[derive(Args, Clone, Debug, Default)]
pub struct ParamArgs {
    /// A model parameter, `name=value` (repeatable; names from the model's manifest).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub param: Vec<String>,
    /// A TOML file of `name = value` parameters (repeatable; applied before --param).
    #[arg(long = "params", value_name = "FILE")]
    pub params: Vec<PathBuf>,
}

impl ParamArgs {
    /// The overrides, files first.
    pub fn overrides(&self) -> Result<Overrides, String> {
        Overrides::parse(&self.params, &self.param)
    }
}

/// The Kalman filter's and the smoother's settings on the command line.
#[derive(clap::Args)]
pub struct KalmanArgs {
    /// Kalman: standard deviation of the measured configuration [m, rad], one value for every
    /// coordinate or one per speed (the attitude as a rotation vector); default: the realistic
    /// set of the study (0.5 mm, 2 mrad, 0.44 mrad per joint).
    #[arg(long, value_delimiter = ',')]
    pub sigma_q: Option<Vec<f64>>,
    /// Kalman: standard deviation of the measured speeds [m/s, rad/s], one value or one per speed;
    /// default: 10 mm/s, 5 mrad/s, 50 mrad/s per joint.
    #[arg(long, value_delimiter = ',')]
    pub sigma_v: Option<Vec<f64>>,
    /// Kalman: accelerometer noise per sample [m/s^2], used when the log has acc_* columns
    /// (default: the TDK ICM-42688-P's 70 ug/sqrt(Hz) over the log's Nyquist band).
    #[arg(long)]
    pub sigma_acc: Option<f64>,
    /// Kalman: estimate a common thrust-scale factor (thrust produced per unit commanded).
    #[arg(long)]
    pub estimate_thrust_scale: bool,
    /// Kalman: the force's random-walk intensity [N/sqrt(s)]; larger follows contact faster and reads more noise.
    #[arg(long, default_value_t = 0.05)]
    pub force_rate: f64,
    /// Fixed-lag smoother: how long after a sample its estimate is made [s]; longer comes
    /// closer to the offline smoother and holds more samples.
    #[arg(long, default_value_t = estimator::DEFAULT_LAG)]
    pub lag: f64,
}

impl KalmanArgs {
    /// The options for a model with `nv` speeds named `names`.
    pub fn options<const NV: usize>(&self, names: &[&str]) -> Result<estimator::KalmanOptions<NV>, String> {
        let vector = |flag: &str, values: &Option<Vec<f64>>| -> Result<Option<SVector<f64, NV>>, String> {
            values.as_deref().map(|v| flightlog::settings::per_speed(flag, v, names)).transpose()
        };
        if let Some(sigma) = self.sigma_acc {
            flightlog::settings::positive("--sigma-acc", sigma)?;
        }
        flightlog::settings::positive("--force-rate", self.force_rate)?;
        flightlog::settings::nonnegative("--lag", self.lag)?;
        Ok(estimator::KalmanOptions {
            sigma_q: vector("--sigma-q", &self.sigma_q)?,
            sigma_v: vector("--sigma-v", &self.sigma_v)?,
            sigma_acc: self.sigma_acc,
            estimate_thrust_scale: self.estimate_thrust_scale,
            force_rate: Some(self.force_rate),
            lag: Some(self.lag),
        })
    }
}
