//! `am.estimate` (a whole log's arrays, replayed exactly as `am estimate`
//! replays a CSV) and `am.Estimator` (sample by sample, for a node in a
//! control loop).

use estimator::nalgebra::SVector;
use estimator::{AnyEstimator, EstimatorSettings, ForceEstimator, GeneratedModel, KalmanFilter, Method};
use flightlog::csv_log::LogSample;
use flightlog::replay::{Limits, Row};
use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;
use crate::errors::{self, InputError};
use crate::model::{build, Model};

/// The method called `name`, or `InputError` listing them.
fn method_of(name: &str) -> PyResult<Method> {
    Method::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        InputError::new_err(format!("unknown method {name:?} (methods: {})", names.join(", ")))
    })
}

/// The settings `am estimate` takes as flags, by their snake_case names.
const SETTINGS: [&str; 10] = [
    "bandwidth",
    "weights",
    "generalized_force_noise",
    "force_noise",
    "sigma_q",
    "sigma_v",
    "sigma_acc",
    "estimate_thrust_scale",
    "force_rate",
    "lag",
];

/// One value for every speed, or one per speed, each positive (the flags' rule).
fn per_speed<const NV: usize>(name: &str, value: &Bound<'_, PyAny>, speeds: &[&str]) -> PyResult<SVector<f64, NV>> {
    let values: Vec<f64> = match value.extract::<f64>() {
        Ok(x) => vec![x],
        Err(_) => value
            .extract()
            .map_err(|_| InputError::new_err(format!("{name}: expected a number or a sequence of numbers")))?,
    };
    flightlog::settings::per_speed(name, &values, speeds).map_err(InputError::new_err)
}

/// A finite, positive number, or `InputError`.
fn positive(name: &str, value: f64) -> PyResult<f64> {
    flightlog::settings::positive(name, value).map_err(InputError::new_err)
}

/// The estimator settings from keyword arguments named as `am estimate`'s
/// flags (`sigma_q` for `--sigma-q`), with the same defaults and checks.
fn settings_of<const NV: usize>(
    kwargs: Option<&Bound<'_, PyDict>>,
    speeds: &[&str],
) -> PyResult<EstimatorSettings<NV>> {
    // The filter's own default force rate is the flag's (0.05 N/sqrt(s)).
    let mut s = EstimatorSettings::<NV>::default();
    let Some(kwargs) = kwargs else { return Ok(s) };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        let number = || -> PyResult<f64> {
            value.extract::<f64>().map_err(|_| InputError::new_err(format!("{key}: expected a number, got {value}")))
        };
        match key.as_str() {
            "bandwidth" => s.bandwidth = number()?,
            "weights" => {
                let w: Vec<f64> =
                    value.extract().map_err(|_| InputError::new_err("weights: expected a sequence of numbers"))?;
                if w.len() != NV {
                    return Err(InputError::new_err(format!(
                        "weights: {} values given, the model has {NV} speeds ({})",
                        w.len(),
                        speeds.join(", ")
                    )));
                }
                s.weights = Some(SVector::from_column_slice(&w));
            }
            "generalized_force_noise" => s.resolution.generalized_force_noise = positive(&key, number()?)?,
            "force_noise" => s.resolution.force_noise = positive(&key, number()?)?,
            "sigma_q" | "sigma_v" => {
                let v = per_speed::<NV>(&key, &value, speeds)?;
                if key == "sigma_q" {
                    s.kalman.sigma_q = Some(v);
                } else {
                    s.kalman.sigma_v = Some(v);
                }
            }
            "sigma_acc" => s.kalman.sigma_acc = Some(positive(&key, number()?)?),
            "estimate_thrust_scale" => s.kalman.estimate_thrust_scale = value.is_truthy()?,
            "force_rate" => s.kalman.force_rate = Some(positive(&key, number()?)?),
            "lag" => {
                s.kalman.lag = Some(flightlog::settings::nonnegative(&key, number()?).map_err(InputError::new_err)?)
            }
            _ => {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "unknown setting {key:?} (settings: {})",
                    SETTINGS.join(", ")
                )))
            }
        }
    }
    Ok(s)
}

/// What a replay of arrays gives back.
struct Replayed<const NF: usize> {
    rows: Vec<Row<NF>>,
    warnings: Vec<String>,
}

/// The arrays of one log, checked against model G.
struct Log<'a> {
    t: &'a [f64],
    q: &'a [f64],
    v: &'a [f64],
    u: &'a [f64],
    acc: Option<&'a [f64]>,
    n: usize,
}

fn log_of<'a, G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    t: &'a PyReadonlyArrayDyn<'_, f64>,
    q: &'a PyReadonlyArrayDyn<'_, f64>,
    v: &'a PyReadonlyArrayDyn<'_, f64>,
    u: &'a PyReadonlyArrayDyn<'_, f64>,
    acc: Option<&'a PyReadonlyArrayDyn<'_, f64>>,
) -> PyResult<Log<'a>> {
    if t.shape().len() != 1 {
        return Err(InputError::new_err(format!("t has shape {}; expected (N,)", arrays::shape_text(t.shape()))));
    }
    let (t, n) = arrays::rows(t, "t", 1, "t")?;
    let input_names: Vec<&str> = G::INPUTS.iter().map(|i| i.name).collect();
    let (q, nq) = arrays::rows(q, "q", NQ, &G::COORDINATES.join(", "))?;
    let (v, nv) = arrays::rows(v, "v", NV, &G::VELOCITIES.join(", "))?;
    let (u, nu) = arrays::rows(u, "u", NU, &input_names.join(", "))?;
    let axes: Vec<String> = flightlog::format::axes(&G::FORCE_AXES).iter().map(|a| format!("acc_{a}")).collect();
    let acc = acc.map(|a| arrays::rows(a, "acc", NF, &axes.join(", "))).transpose()?;
    for (name, rows) in [("q", nq), ("v", nv), ("u", nu)].into_iter().chain(acc.map(|(_, k)| ("acc", k))) {
        if rows != n {
            return Err(InputError::new_err(format!("{name} has {rows} rows and t {n}; give one row per time")));
        }
    }
    Ok(Log { t, q, v, u, acc: acc.map(|(a, _)| a), n })
}

fn replay_arrays<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: estimator::Model<G, NQ, NV, NU, NF>,
    method: Method,
    settings: &EstimatorSettings<NV>,
    log: &Log<'_>,
) -> Result<Replayed<NF>, Vec<String>> {
    let samples = (0..log.n).map(|k| {
        Ok(LogSample::<NQ, NV, NU, NF> {
            line: k as u64,
            t: log.t[k],
            q: SVector::from_column_slice(&log.q[k * NQ..][..NQ]),
            v: SVector::from_column_slice(&log.v[k * NV..][..NV]),
            u: SVector::from_column_slice(&log.u[k * NU..][..NU]),
            acc: log.acc.map(|a| SVector::from_column_slice(&a[k * NF..][..NF])),
        })
    });
    let mut rows = Vec::with_capacity(log.n);
    let mut warnings = Vec::new();
    flightlog::replay::replay_samples(
        model,
        method,
        settings,
        &Limits::default(),
        log.acc.is_some(),
        "sample",
        samples,
        &mut |row| {
            rows.push(*row);
            Ok(())
        },
        &mut |w| warnings.push(w),
    )?;
    Ok(Replayed { rows, warnings })
}

#[allow(clippy::too_many_arguments)] // estimate()'s arguments, for one model
fn estimate_model<
    'py,
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    py: Python<'py>,
    overrides: &[(String, f64)],
    method: Method,
    t: &PyReadonlyArrayDyn<'py, f64>,
    q: &PyReadonlyArrayDyn<'py, f64>,
    v: &PyReadonlyArrayDyn<'py, f64>,
    u: &PyReadonlyArrayDyn<'py, f64>,
    acc: Option<&PyReadonlyArrayDyn<'py, f64>>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let model = build::<G, NQ, NV, NU, NF>(overrides)?;
    let settings = settings_of::<NV>(kwargs, &G::VELOCITIES)?;
    let log = log_of::<G, NQ, NV, NU, NF>(t, q, v, u, acc)?;
    let replayed = py.detach(|| replay_arrays(model, method, &settings, &log)).map_err(|p| errors::problems(&p))?;
    let n = replayed.rows.len();
    let d = PyDict::new(py);
    d.set_item("t", arrays::array(py, &[n], replayed.rows.iter().map(|r| r.t).collect())?)?;
    let force = replayed.rows.iter().flat_map(|r| r.force.iter().copied()).collect();
    d.set_item("force", arrays::array(py, &[n, NF], force)?)?;
    d.set_item("sigma_min", arrays::array(py, &[n], replayed.rows.iter().map(|r| r.sigma_min).collect())?)?;
    d.set_item("resolved", arrays::flags(py, replayed.rows.iter().map(|r| r.resolved == Some(true)).collect()))?;
    d.set_item("estimated", arrays::flags(py, replayed.rows.iter().map(|r| r.resolved.is_some()).collect()))?;
    if settings.reports_thrust_scale(method) {
        d.set_item("thrust_scale", arrays::array(py, &[n], replayed.rows.iter().map(|r| r.thrust_scale).collect())?)?;
    }
    d.set_item("warnings", replayed.warnings)?;
    Ok(d)
}

/// Replays a whole log through `method` exactly as `am estimate` replays
/// a CSV with these columns: t (N,), q (N, nq), v (N, nv), u (N, nu), acc
/// (N, nf) or None; settings by the flags' snake_case names. Returns a
/// dict: t, force (N, nf), sigma_min, resolved, estimated (whether the
/// row has an estimate), thrust_scale (with estimate_thrust_scale), and
/// warnings. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (model, method, t, q, v, u, acc=None, **settings))]
#[allow(clippy::too_many_arguments)] // the contract's arguments
pub fn estimate<'py>(
    py: Python<'py>,
    model: &Model,
    method: &str,
    t: PyReadonlyArrayDyn<'py, f64>,
    q: PyReadonlyArrayDyn<'py, f64>,
    v: PyReadonlyArrayDyn<'py, f64>,
    u: PyReadonlyArrayDyn<'py, f64>,
    acc: Option<PyReadonlyArrayDyn<'py, f64>>,
    settings: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let method = method_of(method)?;
    estimator::with_model!(
        model.name,
        estimate_model(py, &model.overrides, method, &t, &q, &v, &u, acc.as_ref(), settings)
    )
    .expect("a known model")
}

/// One model's estimator behind a fixed-size interface.
trait Live: Send + Sync {
    /// One sample; the force, or None while it warms up.
    fn update(&mut self, t: f64, q: &[f64], v: &[f64], u: &[f64], acc: Option<&[f64]>) -> PyResult<Option<Vec<f64>>>;
    fn reset(&mut self);
    fn set_parameters(&mut self, overrides: &[(String, f64)]) -> PyResult<()>;
    fn thrust_scale(&self) -> Option<f64>;
}

struct LiveModel<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
{
    estimator: AnyEstimator<G, NQ, NV, NU, NF>,
    method: Method,
    settings: EstimatorSettings<NV>,
    overrides: Vec<(String, f64)>,
    /// Whether the accelerometer was decided (at the first sample, as a
    /// CSV's acc columns decide it for `am estimate`).
    decided: bool,
}

fn vector<const N: usize>(name: &str, values: &[f64], what: impl Fn() -> String) -> PyResult<SVector<f64, N>> {
    if values.len() != N {
        return Err(InputError::new_err(format!("{name} has {} values; expected {N} ({})", values.len(), what())));
    }
    Ok(SVector::from_column_slice(values))
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize> Live
    for LiveModel<G, NQ, NV, NU, NF>
where
    G::Kalman: Send + Sync,
{
    fn update(&mut self, t: f64, q: &[f64], v: &[f64], u: &[f64], acc: Option<&[f64]>) -> PyResult<Option<Vec<f64>>> {
        // The names only for a message: nothing is allocated per sample.
        let q = vector::<NQ>("q", q, || G::COORDINATES.join(", "))?;
        let v = vector::<NV>("v", v, || G::VELOCITIES.join(", "))?;
        let u = vector::<NU>("u", u, || G::INPUTS.map(|i| i.name).join(", "))?;
        let acc = acc.map(|a| vector::<NF>("acc", a, || G::FORCE_AXES.join(", "))).transpose()?;
        if !self.decided {
            let mut settings = self.settings;
            settings.kalman.sigma_acc =
                acc.map(|_| settings.kalman.sigma_acc.unwrap_or_else(flightlog::replay::default_sigma_acc));
            let model = *self.estimator.model();
            self.estimator = AnyEstimator::with_settings(self.method, model, &settings)
                .map_err(|e| errors::of_estimator(self.method.name(), &e))?;
            self.decided = true;
        }
        match self.estimator.update_with_accelerometer(t, &q, &v, &u, acc.as_ref()) {
            Ok(e) => Ok(e.map(|e| e.force.iter().copied().collect())),
            Err(e @ estimator::Error::FilterDiverged { .. }) => {
                self.estimator.reset();
                Err(errors::of_estimator("", &e))
            }
            Err(e) => Err(errors::of_estimator(&format!("t = {t}"), &e)),
        }
    }

    fn reset(&mut self) {
        self.estimator.reset();
    }

    fn set_parameters(&mut self, overrides: &[(String, f64)]) -> PyResult<()> {
        let mut all = self.overrides.clone();
        all.extend_from_slice(overrides);
        let model = build::<G, NQ, NV, NU, NF>(&all)?;
        self.estimator.set_params(*model.params()).map_err(|e| errors::of_estimator("params", &e))?;
        self.overrides = all;
        Ok(())
    }

    fn thrust_scale(&self) -> Option<f64> {
        match &self.estimator {
            AnyEstimator::Kalman(k) if self.settings.reports_thrust_scale(self.method) => Some(k.thrust_scale()),
            _ => None,
        }
    }
}

fn live<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    overrides: &[(String, f64)],
    method: Method,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Box<dyn Live>>
where
    G::Kalman: Send + Sync,
{
    let model = build::<G, NQ, NV, NU, NF>(overrides)?;
    let settings = settings_of::<NV>(kwargs, &G::VELOCITIES)?;
    if !method.is_causal() {
        return Err(InputError::new_err(format!(
            "the {} estimates a sample from the samples after it: use am.estimate(model, {:?}, ...)",
            method.name(),
            method.name()
        )));
    }
    let estimator =
        AnyEstimator::with_settings(method, model, &settings).map_err(|e| errors::of_estimator(method.name(), &e))?;
    Ok(Box::new(LiveModel { estimator, method, settings, overrides: overrides.to_vec(), decided: false }))
}

/// One sample's values: a 1-D contiguous float64 array, read in place,
/// or anything else (a list, a strided view, integers), converted.
enum Held<'py> {
    InPlace(PyReadonlyArrayDyn<'py, f64>),
    Converted(Vec<f64>),
}

impl Held<'_> {
    fn values(&self) -> &[f64] {
        match self {
            Held::InPlace(a) => a.as_slice().unwrap_or(&[]),
            Held::Converted(v) => v,
        }
    }
}

fn sample<'py>(value: &Bound<'py, PyAny>, name: &str) -> PyResult<Held<'py>> {
    let one_dimensional = |shape: &[usize]| {
        if shape.len() == 1 {
            Ok(())
        } else {
            Err(InputError::new_err(format!(
                "{name} has shape {}; expected one sample, 1-D",
                arrays::shape_text(shape)
            )))
        }
    };
    if let Ok(a) = value.extract::<PyReadonlyArrayDyn<'py, f64>>() {
        one_dimensional(a.shape())?;
        if a.as_slice().is_ok() {
            return Ok(Held::InPlace(a));
        }
        return Ok(Held::Converted(a.as_array().iter().copied().collect()));
    }
    let converted = value
        .py()
        .import("numpy")?
        .call_method1("ascontiguousarray", (value, "float64"))
        .map_err(|e| InputError::new_err(format!("{name}: not an array of numbers ({e})")))?;
    let a = converted.extract::<PyReadonlyArrayDyn<'py, f64>>()?;
    one_dimensional(a.shape())?;
    Ok(Held::Converted(a.as_slice().map(<[f64]>::to_vec).unwrap_or_default()))
}

/// `Estimator(model, method, **settings)`: one estimator fed sample by
/// sample (a ROS 2 node, a control loop); `model` an `am.Model` or a
/// name, the settings `am.estimate`'s. `update(t, q, v, u, acc=None)`
/// returns the force (nf,) or None while it warms up; `reset()` forgets
/// every sample; `set_parameters(dict)` changes parameters by name and
/// keeps the state.
#[pyclass(module = "am", name = "Estimator")]
pub struct Estimator {
    live: Box<dyn Live>,
    method: Method,
}

#[pymethods]
impl Estimator {
    #[new]
    #[pyo3(signature = (model, method, **settings))]
    fn new(model: &Bound<'_, PyAny>, method: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let method = method_of(method)?;
        let model = crate::model::of(model)?;
        let live =
            estimator::with_model!(model.name, live(&model.overrides, method, settings)).expect("a known model")?;
        Ok(Self { live, method })
    }

    /// Feeds one sample (t [s], q, v, u and the accelerometer's reading or
    /// None, 1-D arrays); returns the force (nf,) or None while the
    /// estimator warms up. A refused sample raises `InputError` and leaves
    /// the estimator as it was; a diverged filter raises `FilterDiverged`
    /// and restarts at the next sample.
    #[pyo3(signature = (t, q, v, u, acc=None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        acc: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let acc = acc.filter(|a| !a.is_none()).map(|a| sample(a, "acc")).transpose()?;
        let (q, v, u) = (sample(q, "q")?, sample(v, "v")?, sample(u, "u")?);
        let force = self.live.update(t, q.values(), v.values(), u.values(), acc.as_ref().map(Held::values))?;
        force.map(|f| arrays::array(py, &[f.len()], f)).transpose()
    }

    /// Forgets every sample seen (the settings and parameters stay).
    fn reset(&mut self) {
        self.live.reset();
    }

    /// Replaces parameters by name, keeping the estimator's state (a
    /// payload change does not restart it); on error nothing changes.
    fn set_parameters(&mut self, params: &Bound<'_, PyDict>) -> PyResult<()> {
        let pairs = crate::model::pairs(Some(params))?;
        self.live.set_parameters(&pairs)
    }

    /// The method's name.
    #[getter]
    fn method(&self) -> &'static str {
        self.method.name()
    }

    /// The Kalman filter's thrust-scale estimate (with
    /// estimate_thrust_scale), else None.
    #[getter]
    fn thrust_scale(&self) -> Option<f64> {
        self.live.thrust_scale()
    }
}
