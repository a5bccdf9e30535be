//! The Python package `am`: a thin binding over the estimator crate, the
//! log readers and the simulator, numpy arrays in and out. Every number it
//! returns is computed by the same code as the `am` command's, so the two
//! agree bit for bit; the pure-Python layer (`python/am/__init__.py`) only
//! turns array-likes into C-contiguous float64 arrays (no copy when they
//! already are) and builds pandas frames.
//!
//! Layout: `errors` (the exceptions and how each estimator error maps to
//! one), `arrays` (shapes checked, numpy arrays made), `model` (`Model`,
//! `terms`), `estimate` (`estimate`, `Estimator`), `logs` (`read_log`),
//! `simulate` (`simulate`).

#![deny(missing_docs)]

use pyo3::prelude::*;

mod arrays;
mod errors;
mod estimate;
mod logs;
mod model;
mod simulate;

/// The names of the models this build has, in alphabetical order.
#[pyfunction]
fn models() -> Vec<&'static str> {
    estimator::MODEL_NAMES.to_vec()
}

/// The extension module `am._am`.
#[pymodule]
fn _am(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(estimate::estimate, m)?)?;
    m.add_function(wrap_pyfunction!(logs::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_class::<model::Model>()?;
    m.add_class::<estimate::Estimator>()?;
    m.add("AmError", py.get_type::<errors::AmError>())?;
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("FilterDiverged", py.get_type::<errors::FilterDiverged>())?;
    m.add("METHODS", estimator::Method::ALL.map(|m| m.name()).to_vec())?;
    Ok(())
}
