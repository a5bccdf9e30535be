//! What every cascade shares: the error a controller reports, the checks
//! its settings pass, and reading settings from a scenario's table. A leaf
//! of the folder: it depends on nothing else here.

use crate::control::lqr::LqrError;

/// The checks every cascade's settings share: gains and input weights
/// finite and positive, the angle limit in (0, 90) degrees, state weights
/// finite and non-negative. (key, problem) of the first that fails.
pub(crate) fn check_settings(
    positive: &[(&str, f64)],
    (limit_key, limit): (&str, f64),
    weights: &[(&str, &[f64])],
) -> Result<(), (String, String)> {
    for &(key, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err((key.into(), format!("must be finite and positive, got {v}")));
        }
    }
    if !(limit > 0.0 && limit < 90.0) {
        return Err((limit_key.into(), format!("must lie in (0, 90), got {limit}")));
    }
    for &(key, values) in weights {
        if let Some(w) = values.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err((key.into(), format!("weights must be finite and non-negative, got {w}")));
        }
    }
    Ok(())
}

/// Why a controller cannot be built for a model.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerError {
    /// The model has no base or rotors this controller can fly.
    Unsupported(String),
    /// The gains could not be computed.
    Lqr(LqrError),
    /// The model refused a state or its parameters.
    Model(estimator::Error),
}

impl std::fmt::Display for ControllerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControllerError::Unsupported(s) => write!(f, "controller: {s}"),
            ControllerError::Lqr(e) => write!(f, "controller: {e}"),
            ControllerError::Model(e) => write!(f, "controller: {e}"),
        }
    }
}

impl std::error::Error for ControllerError {}

impl From<estimator::Error> for ControllerError {
    fn from(e: estimator::Error) -> Self {
        ControllerError::Model(e)
    }
}

/// A settings struct from a TOML table, defaults for what it leaves out.
pub(crate) fn settings_from<T: serde::de::DeserializeOwned + Default>(
    table: Option<&toml::Table>,
) -> Result<T, (String, String)> {
    match table {
        Some(t) => toml::Value::Table(t.clone())
            .try_into()
            .map_err(|e: toml::de::Error| (String::new(), e.message().to_string())),
        None => Ok(T::default()),
    }
}
