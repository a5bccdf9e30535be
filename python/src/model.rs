//! `am.Model`: a model by name with its parameters, what it is made of,
//! and every term of its equations of motion (`terms`, the keys of
//! `am terms`).

use estimator::nalgebra::{SMatrix, SVector};
use estimator::{GeneratedModel, Parameters, Workspace};
use numpy::PyReadonlyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;
use crate::errors::{self, ModelError};

/// A model of this build, by name, with parameter overrides by name
/// (`params={"base_mass": 0.55}`); unknown names and values the model
/// refuses raise `ModelError`.
#[pyclass(module = "am", name = "Model", frozen)]
pub struct Model {
    pub(crate) name: &'static str,
    pub(crate) overrides: Vec<(String, f64)>,
}

/// What a model is made of, as Python sees it.
struct Info {
    coordinates: Vec<&'static str>,
    velocities: Vec<&'static str>,
    inputs: Vec<&'static str>,
    force_axes: Vec<&'static str>,
    defaults: Vec<(&'static str, f64)>,
    dims: [usize; 4],
}

fn info<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>() -> Info
{
    Info {
        coordinates: G::COORDINATES.to_vec(),
        velocities: G::VELOCITIES.to_vec(),
        inputs: G::INPUTS.iter().map(|i| i.name).collect(),
        force_axes: G::FORCE_AXES.to_vec(),
        defaults: G::Params::specs().iter().map(|s| (s.name, s.default)).collect(),
        dims: [NQ, NV, NU, NF],
    }
}

/// The model G with `overrides` on its defaults, validated.
pub(crate) fn build<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    overrides: &[(String, f64)],
) -> PyResult<estimator::Model<G, NQ, NV, NU, NF>> {
    let mut params = G::Params::default();
    sim::params::Overrides::from_values(overrides.iter().cloned(), "params")
        .apply::<G, NQ, NV, NU, NF>(&mut params)
        .map_err(ModelError::new_err)?;
    estimator::Model::new(params).map_err(|e| errors::of_estimator("params", &e))
}

/// The model's name as this build spells it, or `ModelError`.
pub(crate) fn known(name: &str) -> PyResult<&'static str> {
    estimator::MODEL_NAMES.iter().copied().find(|m| *m == name).ok_or_else(|| {
        ModelError::new_err(format!("unknown model {name:?} (this build has: {})", estimator::MODEL_NAMES.join(", ")))
    })
}

/// `name = value` pairs from a Python dict of numbers.
pub(crate) fn pairs(params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, f64)>> {
    let mut out = Vec::new();
    if let Some(params) = params {
        for (k, v) in params.iter() {
            let name: String = k.extract()?;
            let value: f64 =
                v.extract().map_err(|_| ModelError::new_err(format!("params[{name:?}] is not a number: {v}")))?;
            out.push((name, value));
        }
    }
    Ok(out)
}

/// A model given as an `am.Model` or by name.
pub(crate) fn of(value: &Bound<'_, PyAny>) -> PyResult<Model> {
    if let Ok(m) = value.extract::<PyRef<'_, Model>>() {
        return Ok(Model { name: m.name, overrides: m.overrides.clone() });
    }
    let name: String = value
        .extract()
        .map_err(|_| ModelError::new_err(format!("expected an am.Model or a model's name, got {value}")))?;
    Ok(Model { name: known(&name)?, overrides: Vec::new() })
}

impl Model {
    fn info(&self) -> Info {
        estimator::with_model!(self.name, info()).expect("a known model")
    }
}

/// Every term at each row of q and v, row-major, the keys of `am terms`.
struct Terms {
    keys: Vec<(&'static str, Vec<usize>, Vec<f64>)>,
}

fn push_matrix<const R: usize, const C: usize>(out: &mut Vec<f64>, m: &SMatrix<f64, R, C>) {
    for r in 0..R {
        for c in 0..C {
            out.push(m[(r, c)]);
        }
    }
}

fn terms_of<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: estimator::Model<G, NQ, NV, NU, NF>,
    q: &[f64],
    v: &[f64],
    n: usize,
) -> Result<Terms, (usize, estimator::Error)> {
    let mut ws = Workspace::<G, NQ, NV, NU, NF>::new();
    let keys: [(&'static str, Vec<usize>); 12] = [
        ("M", vec![NV, NV]),
        ("C", vec![NV, NV]),
        ("coriolis", vec![NV]),
        ("G", vec![NV]),
        ("K", vec![NV]),
        ("D", vec![NV, NV]),
        ("A", vec![NV, NU]),
        ("J_EE", vec![NF, NV]),
        ("x_EE", vec![NF]),
        ("T", vec![]),
        ("V_gravity", vec![]),
        ("V_spring", vec![]),
    ];
    let mut out: Vec<Vec<f64>> =
        keys.iter().map(|(_, s)| Vec::with_capacity(n * s.iter().product::<usize>())).collect();
    for k in 0..n {
        let qk = SVector::<f64, NQ>::from_column_slice(&q[k * NQ..][..NQ]);
        let vk = SVector::<f64, NV>::from_column_slice(&v[k * NV..][..NV]);
        let at = |e| (k, e);
        push_matrix(&mut out[0], &estimator::compute_mass_matrix(&model, &mut ws, &qk).map_err(at)?);
        push_matrix(&mut out[1], &estimator::compute_coriolis_matrix(&model, &mut ws, &qk, &vk).map_err(at)?);
        out[2].extend(estimator::compute_coriolis(&model, &mut ws, &qk, &vk).map_err(at)?.iter());
        out[3].extend(estimator::compute_generalized_gravity(&model, &mut ws, &qk).map_err(at)?.iter());
        out[4].extend(estimator::compute_spring_forces(&model, &mut ws, &qk).map_err(at)?.iter());
        push_matrix(&mut out[5], &estimator::compute_damping_matrix(&model, &mut ws).map_err(at)?);
        push_matrix(&mut out[6], &estimator::compute_input_matrix(&model, &mut ws, &qk).map_err(at)?);
        push_matrix(&mut out[7], &estimator::compute_ee_jacobian(&model, &mut ws, &qk).map_err(at)?);
        out[8].extend(estimator::compute_ee_position(&model, &mut ws, &qk).map_err(at)?.iter());
        out[9].push(estimator::compute_kinetic_energy(&model, &mut ws, &qk, &vk).map_err(at)?);
        out[10].push(estimator::compute_gravity_potential(&model, &mut ws, &qk).map_err(at)?);
        out[11].push(estimator::compute_spring_potential(&model, &mut ws, &qk).map_err(at)?);
    }
    Ok(Terms { keys: keys.into_iter().zip(out).map(|((k, s), v)| (k, s, v)).collect() })
}

fn terms_dispatch<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    py: Python<'_>,
    overrides: &[(String, f64)],
    q: &PyReadonlyArrayDyn<'_, f64>,
    v: &PyReadonlyArrayDyn<'_, f64>,
) -> PyResult<(Terms, bool)> {
    let model = build::<G, NQ, NV, NU, NF>(overrides)?;
    let (qs, n) = arrays::rows(q, "q", NQ, &G::COORDINATES.join(", "))?;
    let (vs, nv) = arrays::rows(v, "v", NV, &G::VELOCITIES.join(", "))?;
    if n != nv {
        return Err(errors::InputError::new_err(format!("q has {n} rows and v {nv}; give one v per q")));
    }
    let vectorised = q.shape().len() == 2;
    let terms = py
        .detach(|| terms_of(model, qs, vs, n))
        .map_err(|(k, e)| errors::of_estimator(&if vectorised { format!("state {k}") } else { String::new() }, &e))?;
    Ok((terms, vectorised))
}

use numpy::PyUntypedArrayMethods;

#[pymethods]
impl Model {
    /// `Model(name, params=None)`: the model `name` (see `am.models()`),
    /// `params` a dict of parameter overrides by manifest name.
    #[new]
    #[pyo3(signature = (name, params=None))]
    fn new(name: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let name = known(name)?;
        let overrides = pairs(params)?;
        let checked: PyResult<()> = estimator::with_model!(name, check(&overrides)).expect("a known model");
        checked?;
        Ok(Self { name, overrides })
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.name
    }

    /// The coordinates q, in order (a spatial model's quaternion w first).
    #[getter]
    fn coordinates(&self) -> Vec<&'static str> {
        self.info().coordinates
    }

    /// The speeds v, in order (a spatial base's linear velocity in the
    /// world, its body rates in the body frame).
    #[getter]
    fn velocities(&self) -> Vec<&'static str> {
        self.info().velocities
    }

    /// The inputs u: rotor thrusts [N], then tendon tensions [N].
    #[getter]
    fn inputs(&self) -> Vec<&'static str> {
        self.info().inputs
    }

    /// The contact force's components (`fx`, `fy`[, `fz`]), world frame.
    #[getter]
    fn force_axes(&self) -> Vec<&'static str> {
        self.info().force_axes
    }

    /// Every parameter's default (the geometry file's value), by name.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, value) in self.info().defaults {
            d.set_item(name, value)?;
        }
        Ok(d)
    }

    /// The overrides this model was made with, by name.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, value) in &self.overrides {
            d.set_item(name, value)?;
        }
        Ok(d)
    }

    /// The number of coordinates.
    #[getter]
    fn nq(&self) -> usize {
        self.info().dims[0]
    }

    /// The number of speeds.
    #[getter]
    fn nv(&self) -> usize {
        self.info().dims[1]
    }

    /// The number of inputs.
    #[getter]
    fn nu(&self) -> usize {
        self.info().dims[2]
    }

    /// The number of force components.
    #[getter]
    fn nf(&self) -> usize {
        self.info().dims[3]
    }

    /// Every term of the equations of motion at q, v: a dict with the keys
    /// of `am terms` (M, C, coriolis = C(q, v) v, G, K, D, A, J_EE, x_EE,
    /// T, V_gravity, V_spring). q of shape (N, nq) and v (N, nv) give
    /// arrays with a leading N.
    fn terms<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (terms, vectorised) =
            estimator::with_model!(self.name, terms_dispatch(py, &self.overrides, &q, &v)).expect("a known model")?;
        let n = q.shape()[0];
        let d = PyDict::new(py);
        for (key, shape, values) in terms.keys {
            let mut full = if vectorised { vec![n] } else { Vec::new() };
            full.extend(shape);
            if full.is_empty() {
                d.set_item(key, values[0])?;
            } else {
                d.set_item(key, arrays::array(py, &full, values)?)?;
            }
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        if self.overrides.is_empty() {
            format!("am.Model({:?})", self.name)
        } else {
            let p: Vec<String> = self.overrides.iter().map(|(k, v)| format!("{k:?}: {v}")).collect();
            format!("am.Model({:?}, params={{{}}})", self.name, p.join(", "))
        }
    }
}

fn check<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    overrides: &[(String, f64)],
) -> PyResult<()> {
    build::<G, NQ, NV, NU, NF>(overrides).map(|_| ())
}
