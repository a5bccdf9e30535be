//! Each estimator's column over a run's measured samples. The estimators
//! never feed back into the flight (the controller sees the sensors, not
//! the estimates), so they run after the simulation, each estimator a
//! task of rayon's pool, on what each sample recorded: the measured
//! state, the commanded input and the accelerometer. Each column is the
//! same sequence of updates as on board, so the numbers do not depend on
//! the threads.

use estimator::{AnyEstimator, Estimate, ForceEstimator, GeneratedModel, Method, Model};

use rayon::prelude::*;

use crate::estimators::EstimatorSpec;
use crate::sample::Sample;

/// One estimator's column: an estimate per sample (None while it warms
/// up, after a reset, or when the method was skipped).
pub type Column<const NF: usize> = Vec<Option<Estimate<NF>>>;

/// One estimator's column and how often it was reset, or why it stopped.
type Outcome<const NF: usize> = Result<(Column<NF>, usize), Failure>;

/// What one estimator is to do over the samples.
pub enum Job<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// A causal estimator, fed sample by sample; a diverged filter is
    /// reset and goes on, as a flight stack does.
    Causal(Box<AnyEstimator<G, NQ, NV, NU, NF>>),
    /// The fixed-lag smoother, fed sample by sample.
    FixedLag,
    /// The offline smoother over the whole run.
    Smoother,
    /// Not run (the model cannot support the method, or the smoother's
    /// records would not fit): every entry None.
    Skipped,
}

/// An estimator that refused a sample.
#[derive(Debug)]
pub struct Failure {
    /// The method.
    pub method: &'static str,
    /// The sample's time [s].
    pub t: f64,
    /// Why.
    pub error: estimator::Error,
}

/// The columns of a run and how often each estimator was reset.
pub struct Columns<const NF: usize> {
    /// columns[m][k]: estimator m at sample k.
    pub columns: Vec<Column<NF>>,
    /// resets[m]: how often estimator m diverged and was reset.
    pub resets: Vec<usize>,
}

/// Runs every job over `samples`, each on its own task of rayon's pool
/// (so a run inside a parallel study shares the study's threads), the
/// costly methods first: the smoothers and the filter take most of the
/// time, and one of them started last would finish alone. When estimators
/// fail, the failure reported is the one a sample-by-sample run meets
/// first: the earliest causal one (by time, then column), else the first
/// smoother's.
pub fn run<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: Model<G, NQ, NV, NU, NF>,
    specs: &[EstimatorSpec<NV>],
    jobs: Vec<Job<G, NQ, NV, NU, NF>>,
    samples: &[Sample<NQ, NV, NU, NF>],
) -> Result<Columns<NF>, Failure> {
    let cost = |m: usize, job: &Job<G, NQ, NV, NU, NF>| match job {
        Job::Smoother | Job::FixedLag => 0,
        Job::Causal(_) if specs[m].method == Method::Kalman => 1,
        Job::Causal(_) => 2,
        Job::Skipped => 3,
    };
    let mut jobs: Vec<(usize, Job<G, NQ, NV, NU, NF>)> = jobs.into_iter().enumerate().collect();
    jobs.sort_by_key(|(m, job)| cost(*m, job));
    let mut done: Vec<(usize, Outcome<NF>)> =
        jobs.into_par_iter().with_max_len(1).map(|(m, job)| (m, run_one(model, &specs[m], job, samples))).collect();
    done.sort_by_key(|(m, _)| *m);
    let mut columns = Vec::with_capacity(specs.len());
    let mut resets = Vec::with_capacity(specs.len());
    let mut first: Option<(usize, Failure)> = None;
    // The failure a sample-by-sample run meets first.
    let key = |f: &Failure, m: usize| (!specs[m].method.is_causal(), f.t, m);
    for (m, result) in done {
        match result {
            Ok((column, n)) => {
                columns.push(column);
                resets.push(n);
            }
            Err(failure) => {
                if first.as_ref().is_none_or(|(n, f)| key(&failure, m) < key(f, *n)) {
                    first = Some((m, failure));
                }
            }
        }
    }
    match first {
        Some((_, failure)) => Err(failure),
        None => Ok(Columns { columns, resets }),
    }
}

/// One estimator over the samples.
fn run_one<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: Model<G, NQ, NV, NU, NF>,
    spec: &EstimatorSpec<NV>,
    job: Job<G, NQ, NV, NU, NF>,
    samples: &[Sample<NQ, NV, NU, NF>],
) -> Outcome<NF> {
    let fail = |t: f64| move |error| Failure { method: spec.method.name(), t, error };
    match job {
        Job::Skipped => Ok((vec![None; samples.len()], 0)),
        Job::Smoother => smooth(model, spec, samples)
            .map(|c| (c, 0))
            .map_err(|e| fail(samples.get(e.sample).map_or(0.0, |s| s.t))(e.error)),
        Job::FixedLag => fixed_lag(model, spec, samples).map(|c| (c, 0)).map_err(|(t, e)| fail(t)(e)),
        Job::Causal(mut est) => {
            let mut column = Vec::with_capacity(samples.len());
            let mut resets = 0;
            for s in samples {
                match est.update_with_accelerometer(s.t, &s.q_measured, &s.v_measured, &s.u_commanded, s.acc.as_ref()) {
                    Ok(e) => column.push(e.copied()),
                    // What a flight stack does with a diverged filter: reset
                    // it and go on (the sample has no estimate; the next one
                    // initialises it).
                    Err(estimator::Error::FilterDiverged { .. }) => {
                        est.reset();
                        resets += 1;
                        column.push(None);
                    }
                    Err(error) => return Err(fail(s.t)(error)),
                }
            }
            Ok((column, resets))
        }
    }
}

/// The fixed-lag smoother's estimates over a run's measured samples, fed
/// one at a time as on board and aligned with them; an error names the
/// time of the sample it refused.
pub fn fixed_lag<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: Model<G, NQ, NV, NU, NF>,
    spec: &EstimatorSpec<NV>,
    samples: &[Sample<NQ, NV, NU, NF>],
) -> Result<Column<NF>, (f64, estimator::Error)> {
    use estimator::FixedLag;
    let model = model.with_resolution(spec.settings.resolution).map_err(|e| (0.0, e))?;
    let mut smoother = spec.settings.fixed_lag(model).map_err(|e| (0.0, e))?;
    let mut out = Vec::with_capacity(samples.len());
    for s in samples {
        let fresh = estimator::Fresh::all(s.acc.is_some());
        match smoother.update_fresh(
            s.t,
            &s.q_measured,
            &s.v_measured,
            &s.u_commanded,
            s.acc.as_ref(),
            &fresh,
            &mut |e| out.push(e.estimate),
        ) {
            Ok(()) | Err(estimator::Error::FilterDiverged { .. }) => {}
            Err(e) => return Err((s.t, e)),
        }
    }
    smoother.finish(&mut |e| out.push(e.estimate));
    Ok(out)
}

/// The smoother's estimates over a run's measured samples.
pub fn smooth<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: Model<G, NQ, NV, NU, NF>,
    spec: &EstimatorSpec<NV>,
    samples: &[Sample<NQ, NV, NU, NF>],
) -> Result<Column<NF>, estimator::SampleError> {
    use estimator::KalmanSmoother;
    let model =
        model.with_resolution(spec.settings.resolution).map_err(|error| estimator::SampleError { sample: 0, error })?;
    let log: Vec<estimator::SmootherSample<NQ, NV, NU, NF>> = samples
        .iter()
        .map(|s| estimator::SmootherSample { t: s.t, q: s.q_measured, v: s.v_measured, u: s.u_commanded, acc: s.acc })
        .collect();
    G::Kalman::smooth(model, spec.settings.kalman.settings::<G, NQ, NU, NF>(), &log)
}
