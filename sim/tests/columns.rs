//! The estimators run after the flight, in parallel: each column must be
//! what that estimator gives when fed the run's samples one by one.
//!
//! Fails on: a column written to another method's place (the jobs run in
//! cost order, not column order); a thread count that changes a number;
//! a diverged filter's reset lost or counted in another column; a failing
//! sample reported from the smoother, or from the wrong column, when a
//! causal estimator met it first.

use estimator::planar4::Planar4;
use estimator::{ForceEstimator, KalmanSmoother, Method};
use sim::columns::{self, Job};
use sim::scenario::{self, Source};
use sim::simulate::{simulate_all, Sample};

type Scenario = sim::scenario::Scenario<Planar4, 7, 7, 4, 2>;

/// The wall scenario, 2 s, at ten times the realistic noise with a 10 %
/// thrust error: the filter diverges and is reset now and then.
fn noisy() -> Scenario {
    let q = [5e-4, 5e-4, 2e-3, 4.4e-4, 4.4e-4, 4.4e-4, 4.4e-4].map(|x| x * 10.0);
    let v = [1e-2, 1e-2, 5e-3, 5e-2, 5e-2, 5e-2, 5e-2].map(|x| x * 10.0);
    let text = format!(
        "{}\n[noise]\nq = {q:?}\nqd = {v:?}\n\n[model_error]\nthrust = 0.1\n",
        Source::load("wall").unwrap().text.replace("duration = 10.0", "duration = 2.0")
    );
    let source = Source { name: "test".into(), origin: "test.toml".into(), text };
    scenario::check(&source, source.parse().unwrap(), &Default::default()).unwrap()
}

/// Bit-for-bit equality of two columns (NaN-free estimates compared as bits).
fn same(a: &[Option<estimator::Estimate<2>>], b: &[Option<estimator::Estimate<2>>]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| match (x, y) {
            (None, None) => true,
            (Some(x), Some(y)) => x.force.iter().zip(&y.force).all(|(p, q)| p.to_bits() == q.to_bits()),
            _ => false,
        })
}

/// Each method fed the samples directly through the estimator crate's API.
fn reference(
    scenario: &Scenario,
    spec: &sim::estimators::EstimatorSpec<7>,
    samples: &[Sample<7, 7, 4, 2>],
) -> (Vec<Option<estimator::Estimate<2>>>, usize) {
    let model = scenario.model;
    match spec.method {
        Method::Smoother => {
            let log: Vec<_> = samples
                .iter()
                .map(|s| estimator::SmootherSample {
                    t: s.t,
                    q: s.q_measured,
                    v: s.v_measured,
                    u: s.u_commanded,
                    acc: s.acc,
                })
                .collect();
            let model = model.with_resolution(spec.settings.resolution).unwrap();
            let settings = spec.settings.kalman.settings::<Planar4, 7, 4, 2>();
            (<Planar4 as estimator::GeneratedModel<7, 7, 4, 2>>::Kalman::smooth(model, settings, &log).unwrap(), 0)
        }
        Method::FixedLag => {
            let model = model.with_resolution(spec.settings.resolution).unwrap();
            let settings = spec.settings.kalman.settings::<Planar4, 7, 4, 2>();
            let lag = spec.settings.kalman.lag.unwrap_or(estimator::DEFAULT_LAG);
            let mut smoother = <<Planar4 as estimator::GeneratedModel<7, 7, 4, 2>>::Kalman as KalmanSmoother<
                Planar4,
                7,
                7,
                4,
                2,
            >>::FixedLag::with_lag(model, settings, lag)
            .unwrap();
            let mut column = Vec::new();
            for s in samples {
                match smoother.update(s.t, &s.q_measured, &s.v_measured, &s.u_commanded, s.acc.as_ref(), &mut |e| {
                    column.push(e.estimate)
                }) {
                    Ok(()) | Err(estimator::Error::FilterDiverged { .. }) => {}
                    Err(e) => panic!("fixed-lag: {e}"),
                }
            }
            smoother.finish(&mut |e| column.push(e.estimate));
            (column, 0)
        }
        _ => {
            let mut est = spec.build(model).unwrap();
            let (mut column, mut resets) = (Vec::new(), 0);
            for s in samples {
                match est.update(s.t, &s.q_measured, &s.v_measured, &s.u_commanded) {
                    Ok(e) => column.push(e.copied()),
                    Err(estimator::Error::FilterDiverged { .. }) => {
                        est.reset();
                        resets += 1;
                        column.push(None);
                    }
                    Err(e) => panic!("{}: {e}", spec.method.name()),
                }
            }
            (column, resets)
        }
    }
}

fn jobs(scenario: &Scenario, specs: &[sim::estimators::EstimatorSpec<7>]) -> Vec<Job<Planar4, 7, 7, 4, 2>> {
    specs
        .iter()
        .map(|s| match s.method {
            Method::Smoother => Job::Smoother,
            Method::FixedLag => Job::FixedLag,
            _ => Job::Causal(Box::new(s.build(scenario.model).unwrap())),
        })
        .collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

#[test]
fn every_column_is_its_estimator_fed_the_samples_in_order() {
    let scenario = noisy();
    let run = simulate_all(&scenario).unwrap();
    assert!(run.resets.iter().sum::<usize>() > 0, "the noisy run resets the filter: {:?}", run.resets);
    for (m, spec) in run.estimators.iter().enumerate() {
        let (column, resets) = reference(&scenario, spec, &run.samples);
        assert!(same(&run.estimates[m], &column), "{}: the column differs from its estimator's", spec.method.name());
        assert_eq!(run.resets[m], resets, "{}", spec.method.name());
    }
    // One thread or several: the same numbers.
    for threads in [1, 3] {
        let out = pool(threads)
            .install(|| columns::run(scenario.model, &run.estimators, jobs(&scenario, &run.estimators), &run.samples))
            .unwrap_or_else(|f| panic!("{}: {}", f.method, f.error));
        for (m, spec) in run.estimators.iter().enumerate() {
            assert!(same(&out.columns[m], &run.estimates[m]), "{} on {threads} thread(s)", spec.method.name());
        }
        assert_eq!(out.resets, run.resets);
    }
}

#[test]
fn the_failure_reported_is_the_first_a_sample_by_sample_run_meets() {
    let scenario = noisy();
    let mut run = simulate_all(&scenario).unwrap();
    // A sensor that reports a non-finite angle at sample 300: every
    // estimator refuses it (the smoother too, but only after the flight).
    run.samples[300].q_measured[2] = f64::NAN;
    // The smoother and the filter first in the columns: the first causal
    // column in order is still the one named.
    let mut specs = run.estimators.clone();
    specs.sort_by_key(|s| match s.method {
        Method::Smoother => 0,
        Method::FixedLag => 1,
        Method::Kalman => 2,
        _ => 3,
    });
    let first_causal = specs.iter().find(|s| s.method.is_causal()).unwrap().method;
    for threads in [1, 2, 4] {
        let failure = match pool(threads)
            .install(|| columns::run(scenario.model, &specs, jobs(&scenario, &specs), &run.samples))
        {
            Err(f) => f,
            Ok(_) => panic!("a NaN angle must be refused"),
        };
        assert_eq!(failure.method, first_causal.name(), "{threads} thread(s): {}", failure.error);
        assert_eq!(failure.t, run.samples[300].t);
    }
}
