//! `am.simulate`: a scenario's run as arrays, the columns of `am sim`'s
//! CSV log.

use estimator::GeneratedModel;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sim::params::Overrides;
use sim::scenario;

use crate::arrays;
use crate::errors::{AmError, InputError, ModelError};

fn run_model<
    'py,
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    py: Python<'py>,
    source: &scenario::Source,
    file: scenario::ScenarioFile,
    overrides: &Overrides,
) -> PyResult<Bound<'py, PyDict>> {
    let scenario = scenario::check::<G, NQ, NV, NU, NF>(source, file, overrides).map_err(InputError::new_err)?;
    let specs = sim::estimators::EstimatorSpec::all(scenario.estimators);
    let run = py
        .detach(|| sim::simulate::simulate(&scenario, &specs))
        .map_err(|e| AmError::new_err(format!("{}: {e}", source.origin)))?;
    let header = sim::log::header::<G, NQ, NV, NU, NF>(&run);
    let n = run.samples.len();
    let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(n); header.len()];
    let mut row = Vec::new();
    for k in 0..n {
        sim::log::values(&run, k, &mut row);
        for (column, value) in columns.iter_mut().zip(&row) {
            column.push(*value);
        }
    }
    let d = PyDict::new(py);
    for (name, values) in header.into_iter().zip(columns) {
        d.set_item(name, arrays::array(py, &[n], values)?)?;
    }
    Ok(d)
}

/// Simulates a scenario (a built-in name such as `wall`, or a .toml file)
/// with every estimator, as `am sim` does, and returns its log as a dict
/// of arrays with the CSV's column names (the truth, the measured state,
/// the inputs, every estimate). `params` overrides model parameters by
/// name. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (scenario, params=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: &str,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let overrides = Overrides::from_values(crate::model::pairs(params)?, "params");
    let source = scenario::Source::load(scenario).map_err(InputError::new_err)?;
    let file = source.parse().map_err(InputError::new_err)?;
    let model = file.model.clone();
    estimator::with_model!(model.as_str(), run_model(py, &source, file, &overrides))
        .ok_or_else(|| ModelError::new_err(format!("{}: unknown model {model:?}", source.origin)))?
}
