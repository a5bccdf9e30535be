//! Checking a parsed scenario against the model it names: every problem
//! is reported with the file, the key and what is wrong, before anything
//! runs or is written.

use estimator::nalgebra::SVector;
use estimator::structure::BaseKind;
use estimator::{EstimatorSettings, GeneratedModel, InputKind, Model, Parameters};

use super::file::{ModelErrorFile, ScenarioFile, Source};
use super::{Accelerometer, Scenario, MAX_STEPS};
use crate::control::ControllerSettings;
use crate::params::Overrides;
use crate::plant::contact::Wall;

struct Checker<'a> {
    origin: &'a str,
}

impl Checker<'_> {
    fn err(&self, key: &str, problem: impl std::fmt::Display) -> String {
        format!("{}: {key}: {problem}", self.origin)
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64, String> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be finite, got {v}")))
        }
    }

    fn nonnegative(&self, key: &str, v: f64) -> Result<f64, String> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be finite and non-negative, got {v}")))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, String> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be finite and positive, got {v}")))
        }
    }

    fn vector<const N: usize>(&self, key: &str, v: &[f64], what: &str) -> Result<SVector<f64, N>, String> {
        if v.len() != N {
            return Err(self.err(key, format!("expected {N} values ({what}), got {}", v.len())));
        }
        for (i, x) in v.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), *x)?;
        }
        Ok(SVector::from_column_slice(v))
    }

    fn nonnegative_vector<const N: usize>(&self, key: &str, v: &[f64], what: &str) -> Result<SVector<f64, N>, String> {
        let s = self.vector::<N>(key, v, what)?;
        for (i, x) in s.iter().enumerate() {
            self.nonnegative(&format!("{key}[{i}]"), *x)?;
        }
        Ok(s)
    }

    /// `v`, or its alias `qd` for models whose speeds are coordinate rates.
    fn speeds<'f>(
        &self,
        section: &str,
        v: &'f Option<Vec<f64>>,
        qd: &'f Option<Vec<f64>>,
        rates_allowed: bool,
    ) -> Result<Option<(String, &'f Vec<f64>)>, String> {
        match (v, qd) {
            (Some(_), Some(_)) => Err(self.err(section, "give `v` or its alias `qd`, not both")),
            (Some(v), None) => Ok(Some((format!("{section}.v"), v))),
            (None, Some(qd)) if rates_allowed => Ok(Some((format!("{section}.qd"), qd))),
            (None, Some(_)) => Err(self.err(
                &format!("{section}.qd"),
                "this model's speeds are not coordinate rates (its attitude is a quaternion): give `v`",
            )),
            (None, None) => Ok(None),
        }
    }
}

/// Checks a parsed scenario against model `G`; `overrides` are parameter
/// values from the command line, applied after the file's `[params]`.
pub fn check<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    source: &Source,
    file: ScenarioFile,
    overrides: &Overrides,
) -> Result<Scenario<G, NQ, NV, NU, NF>, String> {
    let c = Checker { origin: &source.origin };
    let coords = G::COORDINATES.join(", ");
    let speeds = G::VELOCITIES.join(", ");
    let rates_are_speeds = G::QUATERNION.is_none();
    let duration = c.positive("duration", file.duration)?;
    let control_rate = c.positive("control_rate", file.control_rate)?;
    let steps = duration * control_rate;
    if steps > MAX_STEPS {
        return Err(c.err(
            "duration",
            format!("{duration} s at {control_rate} Hz is {steps} control steps; at most {MAX_STEPS} are simulated"),
        ));
    }
    if (steps - steps.round()).abs() > 1e-9 * steps.max(1.0) {
        return Err(
            c.err("duration", format!("{duration} s is not a whole number of control steps at {control_rate} Hz"))
        );
    }
    let rotor_lag = c.nonnegative("rotor_lag", file.rotor_lag)?;
    let q0 = c.vector::<NQ>("initial.q", &file.initial.q, &coords)?;
    let q0 = estimator::manifold::normalize::<G, NQ, NV, NU, NF>(&q0).map_err(|e| c.err("initial.q", e))?;
    let v0 = match c.speeds("initial", &file.initial.v, &file.initial.qd, rates_are_speeds)? {
        Some((key, v)) => c.vector::<NV>(&key, v, &speeds)?,
        None => SVector::zeros(),
    };

    let axes = G::FORCE_AXES.iter().map(|a| &a[1..]).collect::<Vec<_>>().join(", ");
    let reference = match (&file.reference.position, &file.reference.waypoints) {
        (Some(p), None) => vec![(0.0, c.vector::<NF>("reference.position", p, &axes)?)],
        (None, Some(w)) if !w.is_empty() => {
            let mut out = Vec::new();
            for (i, wp) in w.iter().enumerate() {
                let t = c.nonnegative(&format!("reference.waypoints[{i}].t"), wp.t)?;
                if let Some((prev, _)) = out.last() {
                    if t <= *prev {
                        return Err(
                            c.err(&format!("reference.waypoints[{i}].t"), format!("{t} s does not follow {prev} s"))
                        );
                    }
                }
                out.push((t, c.vector::<NF>(&format!("reference.waypoints[{i}].position"), &wp.position, &axes)?));
            }
            if out[0].0 > 0.0 {
                return Err(c.err("reference.waypoints[0].t", "the first waypoint must start at t = 0"));
            }
            out
        }
        _ => return Err(c.err("reference", "give exactly one of `position` or a non-empty `waypoints`")),
    };
    let yaw = match file.reference.yaw {
        Some(_) if G::STRUCTURE.base == BaseKind::Planar => {
            return Err(c.err("reference.yaw", "a planar base has no heading"));
        }
        Some(y) => c.finite("reference.yaw", y)?,
        None => 0.0,
    };

    let tendon_inputs: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Tension).collect();
    let names: Vec<&str> = tendon_inputs.iter().map(|&i| G::INPUTS[i].name).collect();
    if file.tendons.tension.len() != tendon_inputs.len() {
        return Err(c.err(
            "tendons.tension",
            format!(
                "expected {} values ({}), got {}",
                tendon_inputs.len(),
                names.join(", "),
                file.tendons.tension.len()
            ),
        ));
    }
    let mut tensions = SVector::<f64, NU>::zeros();
    for (k, (&i, &v)) in tendon_inputs.iter().zip(&file.tendons.tension).enumerate() {
        tensions[i] = c.nonnegative(&format!("tendons.tension[{k}] ({})", names[k]), v)?;
    }

    let mut walls = Vec::new();
    for (i, w) in file.walls.iter().enumerate() {
        let key = format!("walls[{i}]");
        let normal = c.vector::<NF>(&format!("{key}.normal"), &w.normal, &axes)?;
        let norm = normal.norm();
        if (norm - 1.0).abs() > 1e-9 {
            return Err(c.err(&format!("{key}.normal"), format!("must be a unit vector, has norm {norm}")));
        }
        walls.push(Wall {
            normal,
            offset: c.finite(&format!("{key}.offset"), w.offset)?,
            stiffness: c.nonnegative(&format!("{key}.stiffness"), w.stiffness)?,
            damping: c.nonnegative(&format!("{key}.damping"), w.damping)?,
            friction: c.nonnegative(&format!("{key}.friction"), w.friction)?,
        });
    }

    let noise_q = match &file.noise.q {
        Some(v) => c.nonnegative_vector::<NV>("noise.q", v, &format!("one per degree of freedom: {speeds}"))?,
        None => SVector::zeros(),
    };
    let noise_v = match c.speeds("noise", &file.noise.v, &file.noise.qd, rates_are_speeds)? {
        Some((key, v)) => c.nonnegative_vector::<NV>(&key, v, &speeds)?,
        None => SVector::zeros(),
    };
    let accelerometer = match (file.noise.accelerometer_density, &file.noise.accelerometer_bias) {
        (None, None) => None,
        (density, bias) => Some(Accelerometer {
            density: c.nonnegative("noise.accelerometer_density", density.unwrap_or(0.0))?,
            bias: match bias {
                Some(b) => c.vector::<NF>("noise.accelerometer_bias", b, &axes)?,
                None => SVector::zeros(),
            },
        }),
    };
    let controller =
        ControllerSettings::from_table::<G, NQ, NV, NU, NF>(file.controller.as_ref()).map_err(|(key, problem)| {
            let key = if key.is_empty() { "controller".to_string() } else { format!("controller.{key}") };
            c.err(&key, problem)
        })?;

    let mut params = G::Params::default();
    for (name, &value) in &file.params {
        params
            .set(name, value)
            .map_err(|_| c.err(&format!("params.{name}"), crate::params::unknown::<G, NQ, NV, NU, NF>(name)))?;
    }
    overrides.apply::<G, NQ, NV, NU, NF>(&mut params)?;
    let model = Model::new(params).map_err(|e| c.err("params", e))?;

    let bandwidth = match file.estimators.bandwidth {
        Some(b) => c.positive("estimators.bandwidth", b)?,
        None => estimator::DEFAULT_BANDWIDTH,
    };
    let weights = match &file.estimators.weights {
        Some(w) => Some(c.nonnegative_vector::<NV>("estimators.weights", w, &speeds)?),
        None => None,
    };
    let error = file.model_error;
    for (key, v) in [("thrust", error.thrust), ("link_mass", error.link_mass), ("base_mass", error.base_mass)] {
        if !(v.is_finite() && v > -1.0) {
            return Err(
                c.err(&format!("model_error.{key}"), format!("must be a finite relative error above -1, got {v}"))
            );
        }
    }
    let truth = perturbed(&model, &error).map_err(|e| c.err("model_error", e))?;
    let rate = |key: &str, value: Option<f64>| -> Result<f64, String> {
        match value {
            None => Ok(control_rate),
            Some(r) if r.is_finite() && r > 0.0 && r <= control_rate => Ok(r),
            Some(r) => Err(c.err(
                &format!("rates.{key}"),
                format!(
                    "must be in (0, control_rate = {control_rate}] Hz (a sensor samples the simulated steps), got {r}"
                ),
            )),
        }
    };
    let r = file.rates;
    let rates = super::Rates {
        position: rate("position", r.position)?,
        attitude: rate("attitude", r.attitude)?,
        imu: rate("imu", r.imu)?,
        motors: rate("motors", r.motors)?,
        encoders: rate("encoders", r.encoders)?,
    };

    Ok(Scenario {
        name: source.name.clone(),
        description: file.description,
        duration,
        control_rate,
        rotor_lag,
        seed: file.seed,
        q0,
        v0,
        reference,
        yaw,
        tensions,
        walls,
        noise_q,
        noise_v,
        accelerometer,
        controller,
        estimators: EstimatorSettings { bandwidth, weights, ..Default::default() },
        model,
        truth,
        model_error: error,
        rates,
    })
}

/// The model with the thrust scale of every rotor and the masses (with the
/// matching inertias: a heavier body of the same shape) scaled by the
/// scenario's relative errors.
pub fn perturbed<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    error: &ModelErrorFile,
) -> Result<Model<G, NQ, NV, NU, NF>, estimator::Error> {
    let s = G::STRUCTURE;
    let mut params = *model.params();
    let p = params.as_mut_slice();
    let inertia_entries = |i: &estimator::structure::InertiaParams| {
        [i.xx, i.yy, Some(i.zz), i.xy, i.xz, i.yz].into_iter().flatten().collect::<Vec<usize>>()
    };
    for rotor in s.rotors {
        p[rotor.thrust_scale] *= 1.0 + error.thrust;
    }
    for link in s.links {
        for i in std::iter::once(link.mass).chain(inertia_entries(&link.inertia)) {
            p[i] *= 1.0 + error.link_mass;
        }
    }
    for i in std::iter::once(s.base_mass).chain(inertia_entries(&s.base_inertia)) {
        p[i] *= 1.0 + error.base_mass;
    }
    model.with_params(params)
}
