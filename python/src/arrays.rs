//! Arrays in (shapes checked against the model, read without a copy) and
//! out (numpy arrays of any rank from row-major values).

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::InputError;

/// A C-contiguous float64 array seen as rows of `width` values: shape
/// (N, width), or (width,) for a single row when `single` is allowed.
/// Returns the values and N; the message names `name` and `what`.
pub fn rows<'a>(
    array: &'a PyReadonlyArrayDyn<'_, f64>,
    name: &str,
    width: usize,
    what: &str,
) -> PyResult<(&'a [f64], usize)> {
    let shape = array.shape();
    let n = match shape {
        [n, w] if *w == width => *n,
        [w] if *w == width && width > 1 => 1,
        [n] if width == 1 => *n,
        _ => {
            return Err(InputError::new_err(format!(
                "{name} has shape {}; expected (N, {width}) with columns {what}",
                shape_text(shape)
            )))
        }
    };
    let values = array.as_slice().map_err(|_| InputError::new_err(format!("{name} is not C-contiguous")))?;
    Ok((values, n))
}

/// A numpy array of `shape` from row-major `values`.
pub fn array<'py>(py: Python<'py>, shape: &[usize], values: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), values)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("array shape: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// A boolean numpy array.
pub fn flags<'py>(py: Python<'py>, values: Vec<bool>) -> Bound<'py, PyAny> {
    numpy::PyArray1::from_vec(py, values).into_any()
}

/// A shape as Python prints it: `(3, 7)`, `(3,)`.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")),
    }
}
