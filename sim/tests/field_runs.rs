//! What a run says of itself when it goes wrong in the field's ways.
//!
//! Fails on: a run that starts in contact summarised as "no contact" next
//! to its contact force; a Kalman filter reset dozens of times in a noisy
//! run with no word of it; a 1000 s run planned to hold its smoother's
//! 10 GB (or refused, when it fits without); an integration that leaves the
//! unit sphere of attitudes blamed on the scenario.

use estimator::planar4::Planar4;
use estimator::spatial4::Spatial4;
use sim::integrate::IntegrationError;
use sim::scenario::{self, Source};
use sim::simulate::{memory_plan, simulate_all, SimError, MEMORY_LIMIT};
use sim::summary::{summarize, table};

fn planar(text: &str) -> sim::scenario::Scenario<Planar4, 7, 7, 4, 2> {
    let source = Source { name: "test".into(), origin: "test.toml".into(), text: text.into() };
    scenario::check(&source, source.parse().unwrap(), &Default::default()).unwrap()
}

#[test]
fn a_run_that_starts_in_contact_says_so() {
    // The base at x = 3.05: the hanging arm's tip 5 cm inside the wall x = 3.
    let text = Source::load("wall")
        .unwrap()
        .text
        .replace("duration = 10.0", "duration = 0.2")
        .replace("q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "q = [3.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]");
    let run = simulate_all(&planar(&text)).unwrap();
    assert!(run.samples[0].force.norm() > 1.0, "in contact at the start: {}", run.samples[0].force);
    assert_eq!(run.first_contact(), Some(0.0));
    let summary = summarize("test", &run);
    let printed = table(&summary, &["fx", "fy"]);
    assert!(printed.contains("the run starts in contact") && !printed.contains("no contact"), "{printed}");
}

#[test]
fn a_kalman_filter_reset_in_a_noisy_run_is_counted_and_said() {
    // Ten times the realistic sensor noise and a 10 % thrust error: the
    // filter (told the realistic deviations) diverges and is reset.
    let q = [5e-4, 5e-4, 2e-3, 4.4e-4, 4.4e-4, 4.4e-4, 4.4e-4].map(|x| x * 10.0);
    let v = [1e-2, 1e-2, 5e-3, 5e-2, 5e-2, 5e-2, 5e-2].map(|x| x * 10.0);
    let text = format!(
        "{}\n[noise]\nq = {q:?}\nqd = {v:?}\n\n[model_error]\nthrust = 0.1\n",
        Source::load("wall").unwrap().text
    );
    let run = simulate_all(&planar(&text)).unwrap();
    let kalman = run.estimators.iter().position(|s| s.method == estimator::Method::Kalman).unwrap();
    assert!(run.resets[kalman] > 0, "the noisy run resets the filter");
    let summary = summarize("test", &run);
    assert_eq!(summary.methods[kalman].resets, run.resets[kalman]);
    let printed = table(&summary, &["fx", "fy"]);
    assert!(printed.contains(&format!("kalman: diverged and was reset {} time(s)", run.resets[kalman])), "{printed}");
}

#[test]
fn a_long_run_skips_the_smoother_rather_than_hold_gigabytes() {
    // 1000 s of spatial4 at 1 kHz, every estimator: 1.1 GB of samples fit,
    // the smoother's 9.8 GB more do not.
    let steps = 1_000_000;
    assert!(!memory_plan::<Spatial4, 15, 14, 8, 3>(steps, 8, MEMORY_LIMIT).unwrap());
    assert!(memory_plan::<Spatial4, 15, 14, 8, 3>(10_000, 8, MEMORY_LIMIT).unwrap());
    let err = memory_plan::<Spatial4, 15, 14, 8, 3>(10 * steps, 8, MEMORY_LIMIT).unwrap_err();
    assert!(matches!(err, SimError::TooLarge { samples: 10_000_001, .. }), "{err}");
    assert!(err.to_string().contains("GB, over the simulator's 4 GiB"), "{err}");
}

#[test]
fn an_integration_that_leaves_the_unit_sphere_is_the_simulations_failure() {
    let e = IntegrationError::Model(estimator::Error::QuaternionNotUnit { field: "the integrator's state", norm: 1.7 });
    let text = e.to_string();
    assert!(text.contains("the integration failed") && text.contains("not a bad input"), "{text}");
    assert!(!text.contains("rejected"), "{text}");
}
