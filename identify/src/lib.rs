//! Model calibration from flight logs (`am identify`).
//!
//! The equations of motion, `M(q) v' = h(q, v, u) + J_EE(q)^T f` (h: the
//! inputs' generalised forces minus the Coriolis, damping, gravity and
//! spring terms), hold at every sample of a log whatever the parameters'
//! true values are; with the contact force f zero (free flight, hover) or
//! known (a calibration weight), the residual `r = M v' - h - J_EE^T f`
//! of every row with a known generalised force is a function of the
//! parameters alone. [`identify`] fits the named parameters to make it
//! small, by Levenberg-Marquardt (MINPACK's, from the `levenberg-marquardt`
//! crate), and says how well the log determines them.
//!
//! * **Acceleration**: a smoothing differentiator, the least-squares slope
//!   of v over consecutive windows of `2 k + 1` samples (k samples =
//!   [`Settings::half_window`] seconds), with the equations of motion
//!   weighted by the same kernel interval by interval, so that the input's
//!   jumps and the state's motion inside a window cost no accuracy (see
//!   `data`). One equation per window; the windows do not overlap, so
//!   their errors are independent.
//! * **Windows**: those inside one of the time windows given, spanning no
//!   gap; at most [`Settings::max_samples`] samples' worth, evenly spread.
//! * **Weights**: each row of the equations (N, N m) is scaled by the
//!   root mean square of its residual: first at the starting point, then,
//!   for a second fit from the first one's result, at that result (a
//!   row's noise).
//! * **Uncertainty**: the cluster-robust covariance at the solution, each
//!   window a cluster (see `uncertainty`); the Jacobian by central
//!   differences in each parameter relative to its starting value.
//! * **What the log cannot separate**: the right singular vectors of the
//!   relative Jacobian whose singular value is zero to working precision,
//!   or whose combination the log determines to worse than 10 %, named by
//!   their parameters ([`Inseparable`]).

#![deny(missing_docs)]

mod data;
mod problem;
mod uncertainty;

use estimator::nalgebra::SVector;
use estimator::{GeneratedModel, Model, Parameters};
use flightlog::csv_log::LogSample;

pub use data::MIN_WINDOWS;

/// The fewest poses a static calibration accepts (and at least two more
/// than the parameters fitted).
pub const MIN_POSES: usize = 5;
use problem::Problem;

/// How the fit runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The parameters to fit, by their manifest names.
    pub fit: Vec<String>,
    /// Time windows [s] in which the contact force is `known_force` (empty:
    /// the whole log).
    pub windows: Vec<(f64, f64)>,
    /// The contact force in those windows [N], world frame (None: zero).
    pub known_force: Option<Vec<f64>>,
    /// Half the differentiator's window [s].
    pub half_window: f64,
    /// The most samples the fit uses (its cost is one evaluation of the
    /// model per sample per residual).
    pub max_samples: usize,
    /// A static arm calibration instead of the flight's dynamics.
    pub static_poses: Option<StaticPoses>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            fit: Vec::new(),
            windows: Vec::new(),
            known_force: None,
            half_window: 0.1,
            max_samples: 100_000,
            static_poses: None,
        }
    }
}

/// A static arm calibration, as the labs do it on the bench: the arm held
/// in quasi-static poses (v close to 0) under known tendon tensions, the
/// base still. Each pose gives the arm's joint rows of the static
/// equations, `G(q) + K(q) = A(q) u + J_EE^T f` (the base's rows are left
/// out: a base clamped to a bench carries unknown reaction forces); the
/// samples of a pose are averaged, each pose is one equation per row and
/// one cluster of the covariance. It determines the springs (stiffness,
/// rest angles), the tendons' offsets and the links' weights as far as
/// the poses differ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticPoses {
    /// The largest mean speed over a sample's window ([`Settings::half_window`]
    /// either side) that counts as still [m/s, rad/s], every speed.
    pub max_speed: f64,
    /// Every sample is a pose of its own (a table of poses, one per row),
    /// rather than runs of still samples in a log.
    pub rows_are_poses: bool,
}

impl Default for StaticPoses {
    fn default() -> Self {
        Self { max_speed: 0.02, rows_are_poses: false }
    }
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    /// Its manifest name.
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Where the fit started.
    pub initial: f64,
    /// The estimate.
    pub estimate: f64,
    /// Its standard deviation.
    pub std: f64,
}

/// One row of the equations of motion: its residual's RMS over the
/// windows (a kernel-weighted generalised force) before and after.
#[derive(Clone, Debug, PartialEq)]
pub struct RowResidual {
    /// The row's speed (`x`, `wz`, `q1`).
    pub speed: &'static str,
    /// RMS at the starting point [N or N m].
    pub before: f64,
    /// RMS at the estimate.
    pub after: f64,
}

/// A combination of parameters the log does not determine.
#[derive(Clone, Debug, PartialEq)]
pub struct Inseparable {
    /// The parameters and their weights in the combination (relative
    /// changes, unit norm; the parameters below 0.1 left out).
    pub parameters: Vec<(&'static str, f64)>,
    /// How well the log determines it: the combination's relative
    /// standard deviation (infinite when it is not determined at all).
    pub relative_std: f64,
}

/// The result of a fit.
#[derive(Clone, Debug)]
pub struct Identified<P> {
    /// The model's parameters with the estimates in.
    pub params: P,
    /// Each fitted parameter.
    pub fitted: Vec<Fitted>,
    /// Each row's residual.
    pub rows: Vec<RowResidual>,
    /// What the log cannot separate.
    pub inseparable: Vec<Inseparable>,
    /// The windows (equations per row) the fit used.
    pub windows: usize,
    /// The samples in them.
    pub samples: usize,
    /// Residual evaluations by the solver (both fits).
    pub evaluations: usize,
    /// Why the fit stopped short of converging, when it did.
    pub stopped: Option<String>,
}

/// Fits `settings.fit` of `model`'s parameters to `log` (see the crate
/// documentation). Errors name the parameter, window or sample.
pub fn identify<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    log: &[LogSample<NQ, NV, NU, NF>],
    settings: &Settings,
) -> Result<Identified<G::Params>, String> {
    let specs = G::Params::specs();
    if settings.fit.is_empty() {
        return Err("--fit: name at least one parameter".into());
    }
    let mut indices = Vec::new();
    for name in &settings.fit {
        let index = G::Params::index_of(name).ok_or_else(|| {
            let known: Vec<&str> = specs.iter().map(|s| s.name).collect();
            format!("--fit: {} has no parameter {name:?} (known: {})", G::NAME, known.join(", "))
        })?;
        if indices.contains(&index) {
            return Err(format!("--fit: {name} is named twice"));
        }
        indices.push(index);
    }
    let force = match &settings.known_force {
        None => SVector::<f64, NF>::zeros(),
        Some(f) if f.len() == NF && f.iter().all(|x| x.is_finite()) => SVector::from_column_slice(f),
        Some(f) => {
            return Err(format!(
                "--known-force: {} values given, {} has {NF} force components ({}), each finite",
                f.len(),
                G::NAME,
                G::FORCE_AXES.join(", ")
            ))
        }
    };
    // The rows with a known generalised force; a static calibration's the
    // arm's alone.
    let first_row = if settings.static_poses.is_some() { G::BASE_VELOCITIES } else { 0 };
    let rows: Vec<usize> = (first_row..NV).filter(|&i| G::ESTIMATE_ROWS[i]).collect();
    if rows.is_empty() {
        return Err(format!("{} has no arm joint with a known torque to calibrate statically", G::NAME));
    }
    let windows = match &settings.static_poses {
        // More poses than parameters, for the deviations' clusters.
        Some(poses) => data::poses::<NQ, NV, NU, NF>(log, settings, poses, &force, (indices.len() + 2).max(MIN_POSES))?,
        None => data::windows::<NQ, NV, NU, NF>(log, settings, &force)?,
    };
    let start = *model.params();
    let mut problem = Problem::<G, NQ, NV, NU, NF>::new(start, indices.clone(), rows.clone(), windows);
    let before = problem.row_rms(&problem.x0()).map_err(|e| format!("at the starting parameters: {e}"))?;
    // First fit: rows weighted by their residual at the start; second: by
    // their residual at the first fit's result (each row's noise).
    problem.set_weights(&before);
    let (first, _) = problem.solve()?;
    let after_first = problem.row_rms(&first).map_err(|e| format!("after the first fit: {e}"))?;
    problem.set_weights(&after_first);
    problem.start_at(&first);
    let (x, stopped) = problem.solve()?;
    let after = problem.row_rms(&x).map_err(|e| format!("after the fit: {e}"))?;

    let jacobian = problem.jacobian_at(&x).map_err(|e| format!("the Jacobian at the estimate: {e}"))?;
    let residual = problem.residuals_at(&x).map_err(|e| format!("at the estimate: {e}"))?;
    let (std_x, combinations) = uncertainty::analyse(&jacobian, &residual, rows.len());
    let inseparable = combinations
        .into_iter()
        .map(|c| {
            let mut parameters: Vec<(&'static str, f64)> = c
                .weights
                .iter()
                .zip(&indices)
                .filter(|(w, _)| w.abs() >= 0.1)
                .map(|(w, &k)| (specs[k].name, *w))
                .collect();
            parameters.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            Inseparable { parameters, relative_std: c.relative_std }
        })
        .collect();
    let params = problem.params(&x);
    let fitted = indices
        .iter()
        .zip(problem.scale())
        .zip(std_x.iter())
        .map(|((&k, scale), std)| {
            let std = std * scale.abs();
            Fitted {
                name: specs[k].name,
                unit: specs[k].unit,
                initial: start.as_slice()[k],
                estimate: params.as_slice()[k],
                std: if std.is_nan() { f64::INFINITY } else { std },
            }
        })
        .collect();
    Model::<G, NQ, NV, NU, NF>::new(params).map_err(|e| format!("the estimated parameters: {e}"))?;
    let rows = rows
        .iter()
        .zip(before.iter().zip(after.iter()))
        .map(|(&r, (&b, &a))| RowResidual { speed: G::VELOCITIES[r], before: b, after: a })
        .collect();
    Ok(Identified {
        params,
        fitted,
        rows,
        inseparable,
        windows: problem.windows(),
        samples: problem.samples(),
        evaluations: problem.evaluations(),
        stopped,
    })
}
