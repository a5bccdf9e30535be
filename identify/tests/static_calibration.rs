//! Static arm calibration against a known truth: planar4 hovering still
//! while its tendons are held at a series of known tensions, each held
//! long enough for the arm to settle (the simulator's physics, the true
//! parameters the model's defaults), fitted from a wrong start: joint
//! stiffnesses -15 %, tendon offsets +10 %, a rest angle 0.05 rad off.
//!
//! Fails on: base rows let into a static fit (the hovering base's thrust
//! would then need thrust parameters), the still samples of two poses
//! merged (their tensions averaged), samples still moving taken for a
//! pose (the damping torque read as a spring's), a pose table read as one
//! pose, deviations that claim more than the noise allows, and a single
//! tension level's stiffness / offset ambiguity not reported.

use crate::common::*;
use estimator::{GeneratedModel, Model, Parameters};
use flightlog::csv_log::LogSample;
use identify::{identify, Settings, StaticPoses};

type Log = Vec<LogSample<7, 7, 4, 2>>;

/// The tension pairs held, one pose each.
const TENSIONS: [[f64; 2]; 12] = [
    [0.0, 0.0],
    [2.0, 0.0],
    [4.0, 0.0],
    [0.0, 2.0],
    [0.0, 4.0],
    [3.0, 3.0],
    [5.0, 1.0],
    [1.0, 5.0],
    [1.0, 0.0],
    [0.0, 1.0],
    [6.0, 2.0],
    [2.0, 6.0],
];

/// Each tension pair held for 4 s hovering where it starts; the last
/// 1.5 s of each (the arm settled), the runs one after the other with a
/// 1 s gap between.
fn poses_log(noise: &str, tensions: &[[f64; 2]]) -> Log {
    let mut log = Vec::new();
    for (k, [a, b]) in tensions.iter().enumerate() {
        let text = include_str!("../../scenarios/wall.toml")
            .replace("duration = 10.0", "duration = 4.0")
            .replace("position = [3.0, 1.0]", "position = [0.0, 0.0]")
            .replace("tension = [4.0, 0.0]", &format!("tension = [{a:?}, {b:?}]"))
            .replace("seed = 1", &format!("seed = {}", k + 1))
            + noise;
        let offset = 3.0 * k as f64;
        log.extend(flight::<P4, 7, 7, 4, 2>(&text).into_iter().filter(|s| s.t >= 2.5).map(|mut s| {
            s.t += offset;
            s
        }));
    }
    for (i, s) in log.iter_mut().enumerate() {
        s.line = i as u64 + 2;
    }
    log
}

const CHANGES: [(&str, f64); 4] =
    [("joint1_stiffness", 0.85), ("joint2_stiffness", 0.85), ("tau_t1_offset", 1.10), ("tau_t2_offset", 1.10)];

fn fit(
    log: &Log,
    poses: StaticPoses,
    rest_error: f64,
    max_samples: usize,
) -> identify::Identified<<P4 as GeneratedModel<7, 7, 4, 2>>::Params> {
    let mut p = <P4 as GeneratedModel<7, 7, 4, 2>>::Params::default();
    for (name, factor) in CHANGES {
        p.set(name, p.get(name).unwrap() * factor).unwrap();
    }
    p.set("joint1_rest", p.get("joint1_rest").unwrap() + rest_error).unwrap();
    let mut fit: Vec<String> = CHANGES.iter().map(|(n, _)| n.to_string()).collect();
    fit.push("joint1_rest".into());
    let start = Model::<P4, 7, 7, 4, 2>::new(p).unwrap();
    identify(&start, log, &Settings { fit, static_poses: Some(poses), max_samples, ..Settings::default() }).unwrap()
}

/// Each estimate within `tolerance` of the truth (relative; absolute for
/// the rest angle, whose truth is 0) and, under noise, three deviations.
fn check(out: &identify::Identified<<P4 as GeneratedModel<7, 7, 4, 2>>::Params>, tolerance: f64, noisy: bool) {
    let truth = <P4 as GeneratedModel<7, 7, 4, 2>>::Params::default();
    for f in &out.fitted {
        let t = truth.get(f.name).unwrap();
        let error = f.estimate - t;
        let scale = if t != 0.0 { t.abs() } else { 1.0 };
        eprintln!("{}: {} +- {} (truth {t}, z {:.2})", f.name, f.estimate, f.std, error / f.std);
        assert!(
            error.abs() < tolerance * scale && (!noisy || error.abs() < 3.0 * f.std),
            "{}: {} +- {} against the truth {t}",
            f.name,
            f.estimate,
            f.std
        );
    }
    assert!(out.inseparable.is_empty(), "{:?}", out.inseparable);
}

#[test]
fn planar4_arm_from_still_poses_noise_free() {
    let out = fit(&poses_log("", &TENSIONS), StaticPoses::default(), 0.05, 100_000);
    assert_eq!(out.windows, TENSIONS.len(), "one pose per tension pair");
    check(&out, 0.01, false);
}

#[test]
fn planar4_arm_from_still_poses_under_noise() {
    let out = fit(&poses_log(PLANAR_NOISE, &TENSIONS), StaticPoses::default(), 0.05, 100_000);
    assert_eq!(out.windows, TENSIONS.len());
    check(&out, 0.05, true);
}

#[test]
fn a_table_of_poses_is_one_pose_per_row() {
    // What a lab's table holds: each pose's mean, one row each.
    let log = poses_log("", &TENSIONS);
    let mut table: Log = Vec::new();
    for chunk in log.chunk_by(|a, b| b.t - a.t < 0.5) {
        let mut mean = chunk[0];
        mean.q = chunk.iter().map(|s| s.q).sum::<estimator::nalgebra::SVector<f64, 7>>() / chunk.len() as f64;
        mean.v = estimator::nalgebra::SVector::zeros();
        table.push(mean);
    }
    assert_eq!(table.len(), TENSIONS.len());
    let out = fit(&table, StaticPoses { rows_are_poses: true, ..StaticPoses::default() }, 0.05, 100_000);
    assert_eq!(out.windows, TENSIONS.len());
    check(&out, 0.01, false);
}

#[test]
fn one_tension_level_cannot_separate_stiffness_from_offset() {
    // Every pose under the same tensions: a stiffer joint and a shorter
    // moment arm look alike.
    let log = poses_log("", &[[3.0, 0.0]; 8]);
    // (Thinned: the solver wanders along the undetermined combination
    // until it runs out of evaluations, which it then says.)
    let out = fit(&log, StaticPoses::default(), 0.0, 2_000);
    assert!(out.stopped.as_ref().is_none_or(|s| s.contains("cannot separate")), "{:?}", out.stopped);
    let named: Vec<&str> = out.inseparable.iter().flat_map(|c| c.parameters.iter().map(|(n, _)| *n)).collect();
    assert!(named.contains(&"joint1_stiffness") || named.contains(&"tau_t1_offset"), "{:?}", out.inseparable);
}

#[test]
fn too_few_poses_are_named() {
    let log = poses_log("", &TENSIONS[..3]);
    let start = Model::<P4, 7, 7, 4, 2>::with_defaults();
    let settings = Settings {
        fit: vec!["joint1_stiffness".into()],
        static_poses: Some(StaticPoses::default()),
        ..Settings::default()
    };
    let e = identify(&start, &log, &settings).unwrap_err();
    assert!(e.contains("3 quasi-static poses") && e.contains("at least 5"), "{e}");
}
