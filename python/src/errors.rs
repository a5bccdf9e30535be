//! The package's exceptions, and which one each estimator error raises.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::PyErr;

use estimator::Status;

create_exception!(am, AmError, PyException, "Every error of the am package.");
create_exception!(
    am,
    InputError,
    AmError,
    "Bad input: an array of the wrong shape, a sample the estimators refuse (naming the sample and the field), \
     a setting out of range, a log that cannot be read."
);
create_exception!(
    am,
    ModelError,
    AmError,
    "The model: an unknown name, parameters it refuses, a method it cannot support."
);
create_exception!(
    am,
    FilterDiverged,
    AmError,
    "The Kalman filter diverged; the Estimator restarts at its next sample."
);

/// The exception for an estimator error, its message `context: error`.
pub fn of_estimator(context: &str, e: &estimator::Error) -> PyErr {
    let message = if context.is_empty() { e.to_string() } else { format!("{context}: {e}") };
    match e.status() {
        Status::FilterDiverged => FilterDiverged::new_err(message),
        Status::InvalidParameters | Status::GeneratedCodeFailed => ModelError::new_err(message),
        _ if matches!(e, estimator::Error::MethodUnavailable { .. }) => ModelError::new_err(message),
        _ => InputError::new_err(message),
    }
}

/// An `InputError` with every problem of a replay, one per line.
pub fn problems(problems: &[String]) -> PyErr {
    InputError::new_err(problems.join("\n"))
}
