//! The estimator comparison's targets, on the shipped wall scenario with
//! fixed seeds (the same cases `am study` runs):
//!
//! * at realistic sensor noise the momentum observer's whole-run RMSE is at
//!   most a third of the finite-difference dynamic estimate's;
//! * its time to reach 90 % of the steady force after first contact is no
//!   worse than the filtered dynamic estimate's at the same bandwidth, at
//!   the bandwidth the study selects and at the default one (below 2 Hz it
//!   is up to 17 % slower: see the README);
//! * with no noise and an exact model every dynamic method reads below
//!   1 mN in free flight after the first second.
//!
//! Measured figures are in the comments; the bounds are the targets.

use am_cli::commands::study::cases::{best_bandwidth, cases, mean, run, Record, REALISTIC, SEEDS};
use estimator::planar4::Planar4;
use sim::scenario::{self, Scenario, Source};

fn wall() -> Scenario<Planar4, 7, 7, 4, 2> {
    let source = Source::load("wall").unwrap();
    scenario::check(&source, source.parse().unwrap(), &Default::default()).unwrap()
}

fn noise_records(level: f64) -> Vec<Record> {
    let cases: Vec<_> = cases(&SEEDS).into_iter().filter(|c| c.group == "noise" && c.noise_level == level).collect();
    assert_eq!(cases.len(), SEEDS.len());
    run(&wall(), &cases, || {}).unwrap()
}

#[test]
fn momentum_observer_beats_the_dynamic_estimate_under_realistic_noise() {
    let records = noise_records(REALISTIC);
    let bw = best_bandwidth(&records, REALISTIC);
    let rmse = |method: &str, bandwidth: Option<f64>| {
        mean(&records, |r| r.method == method && r.bandwidth == bandwidth, |r| r.rmse_total)
    };
    let dynamic = rmse("dynamic", None);
    // Measured: best bandwidth 1 Hz, momentum 0.188 N against dynamic 9.44 N.
    let momentum = rmse("momentum", Some(bw));
    assert!(momentum <= dynamic / 3.0, "momentum {momentum} N at {bw} Hz vs dynamic {dynamic} N");
    // Not only at the best bandwidth: at the default 10 Hz it is 0.447 N.
    let default = rmse("momentum", Some(estimator::DEFAULT_BANDWIDTH));
    assert!(default <= dynamic / 3.0, "momentum {default} N at 10 Hz vs dynamic {dynamic} N");

    // Time to 90 % of the steady force, every seed, at the selected and the
    // default bandwidth (measured: 3.3 ms and 0.3 ms for both methods).
    for b in [bw, estimator::DEFAULT_BANDWIDTH] {
        for &seed in &SEEDS {
            let t = |method: &str| {
                records
                    .iter()
                    .find(|r| r.case.seed == seed && r.method == method && r.bandwidth == Some(b))
                    .and_then(|r| r.time_to_90)
            };
            // The observer must get there; a filter that never does is
            // beaten by any time.
            let observer = t("momentum").unwrap_or_else(|| panic!("{b} Hz, seed {seed}: momentum never reaches 90 %"));
            let filtered = t("dynamic-filtered").unwrap_or(f64::INFINITY);
            assert!(observer <= filtered + 1e-9, "{b} Hz, seed {seed}: momentum {observer} s, filtered {filtered} s");
        }
    }
}

#[test]
fn without_noise_every_dynamic_method_reads_below_a_millinewton_in_free_flight() {
    let records = noise_records(0.0);
    // Measured peaks after 1 s: dynamic 0.21 mN, filtered <= 0.35 mN,
    // momentum 0.77 uN, arm-only 0.03 mN, weighted 0.18 mN, Kalman 0.36 mN;
    // static 433 mN. Not the smoother: it sees the contact coming (30 mN in
    // the last samples before it), which is what a smoother is for.
    for r in records.iter().filter(|r| r.method != "static" && r.method != "smoother") {
        assert!(
            r.free_flight_peak_after_1s < 1e-3,
            "{} ({:?} Hz, seed {}): {} N in free flight",
            r.method,
            r.bandwidth,
            r.case.seed,
            r.free_flight_peak_after_1s
        );
    }
    let static_peak = records.iter().find(|r| r.method == "static").unwrap().free_flight_peak_after_1s;
    assert!(static_peak > 0.1, "the static estimate does read the flight: {static_peak}");
}

#[test]
fn the_arm_only_estimate_ignores_thrust_errors() {
    // Thrust coefficient 10 % off: every method that uses the base rows reads
    // a phantom force of about the thrust error (measured 0.51 N), the
    // arm-only estimate none (measured 5e-9 N).
    let case = cases(&SEEDS).into_iter().find(|c| c.condition == "thrust -10%").unwrap();
    let records = am_cli::commands::study::cases::run_case(&wall(), &case).unwrap();
    let bias = |m: &str| records.iter().find(|r| r.method == m).unwrap().steady_bias;
    assert!(bias("arm-only") < 1e-6, "{}", bias("arm-only"));
    assert!(bias("dynamic") > 0.1, "{}", bias("dynamic"));
    assert!(bias("weighted") < bias("dynamic"), "weighting the rows reduces the bias");
}
