//! `identify` against a known truth: simulated planar4 and spatial4
//! flights (the true parameters the model's defaults) fitted from a
//! deliberately wrong starting model: thrust scales -7 %, base mass +8 %,
//! a joint's stiffness -15 %, a tendon's offset +10 %.
//!
//! Fails on: a residual with a wrong sign or a missing term (the fit would
//! settle away from the truth), an acceleration or an input not weighted
//! alike (a bias of several per cent in the thrust scales, measured before
//! the kernel-weighted form), windows that let contact samples in, a
//! covariance that claims more certainty than the noise allows (the truth
//! outside two deviations), and a separability analysis that misses the
//! mass / thrust-scale ambiguity of a hover.

use crate::common::*;
use estimator::{GeneratedModel, Model, Parameters};
use flightlog::csv_log::LogSample;
use identify::{identify, Settings};

/// Fits `changes` from the model they make.
fn fit<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
    changes: &[(&str, f64)],
    window: (f64, f64),
) -> identify::Identified<G::Params> {
    let mut p = G::Params::default();
    for (name, factor) in changes {
        p.set(name, p.get(name).unwrap() * factor).unwrap();
    }
    let start = Model::<G, NQ, NV, NU, NF>::new(p).unwrap();
    let settings = Settings {
        fit: changes.iter().map(|(n, _)| n.to_string()).collect(),
        windows: vec![window],
        ..Settings::default()
    };
    identify(&start, log, &settings).unwrap()
}

/// Fits `changes` from the model they make, and checks each estimate
/// against the truth: within `tolerance` (relative) and, under noise,
/// within three standard deviations (for seven estimates at once, two
/// would fail a calibrated fit one seed in three; the calibration over
/// seeds is `deviations_are_calibrated_over_seeds`).
fn recovers<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
    changes: &[(&str, f64)],
    window: (f64, f64),
    tolerance: f64,
) {
    let truth = G::Params::default();
    let out = fit::<G, NQ, NV, NU, NF>(log, changes, window);
    // Noise-free, what is left of the residual is the trapezoid's error,
    // not noise: the deviations are then not the measure.
    let noise_free = tolerance <= 0.01;
    for f in &out.fitted {
        let true_value = truth.get(f.name).unwrap();
        let error = f.estimate - true_value;
        assert!(
            error.abs() < tolerance * true_value.abs() && (noise_free || error.abs() < 3.0 * f.std),
            "{}: {}: {} +- {} against the truth {true_value} ({:.3} %)",
            G::NAME,
            f.name,
            f.estimate,
            f.std,
            100.0 * error / true_value
        );
    }
    for row in &out.rows {
        assert!(row.after <= row.before, "{row:?}");
    }
    assert!(out.inseparable.is_empty(), "{:?}", out.inseparable);
}

const PLANAR_CHANGES: [(&str, f64); 5] = [
    ("u1_thrust_scale", 0.93),
    ("u2_thrust_scale", 0.93),
    ("base_mass", 1.08),
    ("joint1_stiffness", 0.85),
    ("tau_t1_offset", 1.10),
];

const SPATIAL_CHANGES: [(&str, f64); 7] = [
    ("u1_thrust_scale", 0.93),
    ("u2_thrust_scale", 0.93),
    ("u3_thrust_scale", 0.93),
    ("u4_thrust_scale", 0.93),
    ("base_mass", 1.08),
    ("a1_stiffness", 0.85),
    ("tau_t1_offset", 1.10),
];

#[test]
fn planar4_noise_free_to_one_per_cent() {
    recovers::<P4, 7, 7, 4, 2>(&planar_free_flight(""), &PLANAR_CHANGES, (0.05, 9.95), 0.01);
}

#[test]
fn planar4_under_realistic_noise_within_three_deviations() {
    recovers::<P4, 7, 7, 4, 2>(&planar_free_flight(PLANAR_NOISE), &PLANAR_CHANGES, (0.05, 9.95), 0.05);
}

#[test]
fn spatial4_noise_free_to_one_per_cent() {
    recovers::<S4, 15, 14, 8, 3>(&spatial_free_flight(""), &SPATIAL_CHANGES, (0.05, 9.95), 0.01);
}

/// Per fitted parameter, over `seeds` noise seeds of one flight: the mean
/// error in units of its standard error (a bias shows as |t| well above
/// 2), the spread of the estimates over the seeds against the deviation
/// the fit states (calibrated: near 1; below 1 the fit is cautious), and
/// the fraction of estimates within two stated deviations.
struct Calibration {
    name: &'static str,
    t: f64,
    spread_over_stated: f64,
    within_two: f64,
}

/// Per time window (each fitted on the same flights, one per seed), per
/// parameter.
fn calibration_over_seeds<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    flight_text: impl Fn(u64) -> String,
    changes: &[(&'static str, f64)],
    seeds: std::ops::Range<u64>,
    windows: &[(f64, f64)],
) -> Vec<Vec<Calibration>> {
    let truth = G::Params::default();
    // (error, stated deviation) per window, parameter and seed.
    let mut per_parameter = vec![vec![Vec::new(); changes.len()]; windows.len()];
    for seed in seeds {
        let log = flight::<G, NQ, NV, NU, NF>(&flight_text(seed));
        for (window, per_parameter) in windows.iter().zip(per_parameter.iter_mut()) {
            let out = fit::<G, NQ, NV, NU, NF>(&log, changes, *window);
            for (samples, f) in per_parameter.iter_mut().zip(&out.fitted) {
                samples.push((f.estimate - truth.get(f.name).unwrap(), f.std));
            }
        }
    }
    let summary = |per_parameter: &Vec<Vec<(f64, f64)>>| {
        changes
            .iter()
            .zip(per_parameter)
            .map(|((name, _), samples)| {
                let n = samples.len() as f64;
                let mean = samples.iter().map(|s| s.0).sum::<f64>() / n;
                let spread = (samples.iter().map(|s| (s.0 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                let stated = (samples.iter().map(|s| s.1 * s.1).sum::<f64>() / n).sqrt();
                Calibration {
                    name,
                    t: mean / (spread / n.sqrt()),
                    spread_over_stated: spread / stated,
                    within_two: samples.iter().filter(|s| s.0.abs() < 2.0 * s.1).count() as f64 / n,
                }
            })
            .collect()
    };
    per_parameter.iter().map(summary).collect()
}

/// A calibration flight's text with its noise seed replaced.
fn seeded(text: String, seed: u64) -> String {
    text.replace("seed = 1", &format!("seed = {seed}"))
}

/// The header of the tables these tests print (docs/identify.md's).
fn print_header(first: &str) {
    println!("| {first} | parameter | mean error / its standard error | spread over seeds / stated deviation | within 2 deviations |");
    println!("| --- | --- | --- | --- | --- |");
}

fn print_row(label: &str, c: &Calibration) {
    println!("| {label} | {} | {:+.2} | {:.2} | {:.0} % |", c.name, c.t, c.spread_over_stated, 100.0 * c.within_two);
}

/// The deviations are calibrated and the estimates unbiased under the
/// study's sensor noise: over 128 seeds of planar4's calibration flight
/// and 48 of spatial4's, no parameter's mean error is more than 3.5 of its
/// standard errors from zero, the spread over seeds is 0.7-1.3 of the
/// stated deviation, and nine in ten estimates lie within two deviations.
/// Fails on a covariance that ignores the windows' shared noise (2-4x too
/// small, see `identify::uncertainty`) and on a noisy regressor's bias.
/// Slow (about 4 min); the table of docs/identify.md:
/// `cargo test --workspace --release --test identify -- --ignored --nocapture calibrated`.
#[test]
#[ignore]
fn deviations_are_calibrated_over_seeds() {
    let whole = [(0.05, 9.95)];
    let planar = calibration_over_seeds::<P4, 7, 7, 4, 2>(
        |seed| seeded(planar_calibration(), seed) + PLANAR_NOISE,
        &PLANAR_CHANGES,
        2..130,
        &whole,
    )
    .remove(0);
    let spatial = calibration_over_seeds::<S4, 15, 14, 8, 3>(
        |seed| seeded(spatial_calibration(), seed) + &spatial_noise(),
        &SPATIAL_CHANGES,
        2..50,
        &whole,
    )
    .remove(0);
    print_header("model");
    for (model, rows) in [("planar4 (128 seeds)", &planar), ("spatial4 (48 seeds)", &spatial)] {
        for c in rows.iter() {
            print_row(model, c);
        }
    }
    for c in planar.iter().chain(&spatial) {
        assert!(c.t.abs() < 3.5, "{}: mean error {:.2} standard errors from zero", c.name, c.t);
        assert!(
            (0.7..1.3).contains(&c.spread_over_stated),
            "{}: spread {:.2} of the stated deviation",
            c.name,
            c.spread_over_stated
        );
    }
    let all: Vec<&Calibration> = planar.iter().chain(&spatial).collect();
    let within = all.iter().map(|c| c.within_two).sum::<f64>() / all.len() as f64;
    assert!(within > 0.9, "{:.0} % within two deviations", 100.0 * within);
}

/// The stated deviations are not understated when the windows are few:
/// planar4's calibration flight under the study's noise, fitted on its
/// first 2.2 s (11 windows, just above `identify::MIN_WINDOWS`), 4.2 s
/// (21) and 10 s (49), over 64 seeds each: for every parameter the spread
/// over seeds is below 1.3 of the stated deviation and more than 85 % of
/// the estimates lie within two. Fails on a covariance whose small-sample
/// correction is wrong (the plain sandwich, each window's leverage not
/// undone, was 1.6x too small with 25 windows: `identify::uncertainty`).
/// Slow (about 35 s); the table of docs/identify.md:
/// `cargo test --workspace --release --test identify -- --ignored --nocapture few_windows`.
#[test]
#[ignore]
fn deviations_hold_with_few_windows() {
    let windows = [(0.05, 2.25), (0.05, 4.25), (0.05, 9.95)];
    let tables = calibration_over_seeds::<P4, 7, 7, 4, 2>(
        |seed| seeded(planar_calibration(), seed) + PLANAR_NOISE,
        &PLANAR_CHANGES,
        2..66,
        &windows,
    );
    print_header("fitted on");
    let mut failures = Vec::new();
    for ((start, end), rows) in windows.iter().zip(&tables) {
        let label = format!("{start}-{end} s");
        for c in rows {
            print_row(&label, c);
            if c.spread_over_stated >= 1.3 || c.within_two <= 0.85 {
                failures.push(format!(
                    "{label}: {}: spread {:.2}, {:.0} % within two",
                    c.name,
                    c.spread_over_stated,
                    100.0 * c.within_two
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn spatial4_under_realistic_noise_within_three_deviations() {
    recovers::<S4, 15, 14, 8, 3>(&spatial_free_flight(&spatial_noise()), &SPATIAL_CHANGES, (0.05, 9.95), 0.05);
}

#[test]
fn a_hover_cannot_separate_the_mass_from_the_thrust_scales() {
    // Hovering where it starts, the arm hanging: thrust balances weight,
    // and nothing tells a heavier base from weaker rotors.
    let hover = include_str!("../../scenarios/wall.toml")
        .replace("duration = 10.0", "duration = 5.0")
        .replace("position = [3.0, 1.0]", "position = [0.0, 0.0]")
        .replace("tension = [4.0, 0.0]", "tension = [0.0, 0.0]");
    let log = flight::<P4, 7, 7, 4, 2>(&hover);
    let mut p = <P4 as GeneratedModel<7, 7, 4, 2>>::Params::default();
    p.set("base_mass", p.get("base_mass").unwrap() * 1.05).unwrap();
    let start = Model::<P4, 7, 7, 4, 2>::new(p).unwrap();
    let settings = Settings {
        fit: ["base_mass", "u1_thrust_scale", "u2_thrust_scale"].map(String::from).to_vec(),
        windows: vec![(0.5, 4.95)],
        ..Settings::default()
    };
    let out = identify(&start, &log, &settings).unwrap();
    let named: Vec<&str> = out.inseparable.iter().flat_map(|c| c.parameters.iter().map(|(n, _)| *n)).collect();
    for name in ["base_mass", "u1_thrust_scale", "u2_thrust_scale"] {
        assert!(named.contains(&name), "{name} not named: {:?}", out.inseparable);
    }
    assert!(out.fitted.iter().all(|f| f.std > 0.1 * f.estimate.abs()), "{:?}", out.fitted);
}

#[test]
fn bad_requests_are_named() {
    let log = planar_free_flight("");
    let model = Model::<P4, 7, 7, 4, 2>::with_defaults();
    let run = |settings: Settings| identify(&model, &log, &settings).unwrap_err();
    let fit = vec!["base_mass".to_string()];
    assert!(run(Settings { fit: vec!["base_mas".into()], ..Settings::default() }).contains("no parameter \"base_mas\""));
    assert!(run(Settings::default()).contains("at least one parameter"));
    assert!(
        run(Settings { fit: fit.clone(), windows: vec![(2.0, 1.0)], ..Settings::default() }).contains("--window 2:1")
    );
    assert!(run(Settings { fit: fit.clone(), windows: vec![(9.9, 20.0)], ..Settings::default() })
        .contains("windows of 201 samples"));
    let known = Some(vec![1.0]);
    assert!(run(Settings { fit, known_force: known, ..Settings::default() }).contains("--known-force: 1 values"));
}

/// A `[noise]` table: the study's realistic set times `factor`.
fn scaled_noise(q: &[f64], v: &[f64], factor: f64) -> String {
    let list = |x: &[f64]| x.iter().map(|x| format!("{:?}", x * factor)).collect::<Vec<_>>().join(", ");
    format!("\n[noise]\nq = [{}]\nv = [{}]\n", list(q), list(v))
}

/// The study table of docs/identify.md: each model's calibration flight
/// at 0, 0.5, 1 and 2 times the study's sensor noise over six seeds, the
/// largest error and the normalised errors' spread. Slow (about 2 min):
/// `cargo test -p identify --release --test recovery -- --ignored --nocapture noise_levels`.
#[test]
#[ignore]
fn study_over_noise_levels() {
    let planar = ([5e-4, 5e-4, 2e-3, 4.4e-4, 4.4e-4, 4.4e-4, 4.4e-4], [1e-2, 1e-2, 5e-3, 5e-2, 5e-2, 5e-2, 5e-2]);
    let spatial_q: Vec<f64> = [5e-4; 3].into_iter().chain([2e-3; 3]).chain([4.4e-4; 8]).collect();
    let spatial_v: Vec<f64> = [1e-2; 3].into_iter().chain([5e-3; 3]).chain([5e-2; 8]).collect();
    println!("| model | noise | estimates | largest error | RMS of error / deviation | within 2 deviations |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for factor in [0.0, 0.5, 1.0, 2.0] {
        let seeds: Vec<u64> = if factor == 0.0 { vec![1] } else { (2..8).collect() };
        for model in ["planar4", "spatial4"] {
            let (mut errors, mut z) = (Vec::new(), Vec::new());
            for &seed in &seeds {
                let noise =
                    |q: &[f64], v: &[f64]| if factor == 0.0 { String::new() } else { scaled_noise(q, v, factor) };
                let (fitted, truth): (Vec<identify::Fitted>, Vec<f64>) = if model == "planar4" {
                    let log =
                        flight::<P4, 7, 7, 4, 2>(&(seeded(planar_calibration(), seed) + &noise(&planar.0, &planar.1)));
                    let out = fit::<P4, 7, 7, 4, 2>(&log, &PLANAR_CHANGES, (0.05, 9.95));
                    let p = <P4 as GeneratedModel<7, 7, 4, 2>>::Params::default();
                    let t = out.fitted.iter().map(|f| p.get(f.name).unwrap()).collect();
                    (out.fitted, t)
                } else {
                    let log = flight::<S4, 15, 14, 8, 3>(
                        &(seeded(spatial_calibration(), seed) + &noise(&spatial_q, &spatial_v)),
                    );
                    let out = fit::<S4, 15, 14, 8, 3>(&log, &SPATIAL_CHANGES, (0.05, 9.95));
                    let p = <S4 as GeneratedModel<15, 14, 8, 3>>::Params::default();
                    let t = out.fitted.iter().map(|f| p.get(f.name).unwrap()).collect();
                    (out.fitted, t)
                };
                for (f, t) in fitted.iter().zip(&truth) {
                    errors.push(((f.estimate - t) / t).abs());
                    z.push((f.estimate - t) / f.std);
                }
            }
            let largest = errors.iter().copied().fold(0.0, f64::max);
            let (rms, within) = if factor == 0.0 {
                ("-".to_string(), "-".to_string())
            } else {
                let rms = (z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64).sqrt();
                let within = z.iter().filter(|z| z.abs() < 2.0).count() as f64 / z.len() as f64;
                (format!("{rms:.2}"), format!("{:.0} %", 100.0 * within))
            };
            println!(
                "| {model} | {factor}x | {} ({} seeds) | {:.3} % | {rms} | {within} |",
                z.len(),
                seeds.len(),
                100.0 * largest
            );
        }
    }
}
