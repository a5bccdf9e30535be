//! `am identify` end to end, the calibrate-then-estimate workflow from a
//! deliberately wrong starting model (thrust scales -7 %, base mass +8 %,
//! joint stiffness -15 %, tendon offset +10 %): the paper's wall log
//! (planar4, noise-free) fitted on its own free flight before contact, and
//! under the study's realistic sensor noise the wall and the 3-D wall logs
//! (planar4, spatial4) with the parameters fitted on a separate noisy
//! calibration flight; then the whole contact log estimated by every
//! method with the written parameter file.
//!
//! Then the same command on PX4 flight-stack logs (a ULog and its MCAP
//! twin) and as a static arm calibration (a table of poses, a log of
//! them).
//!
//! Fails on: a parameter file `--params` cannot read or that leaves out a
//! fitted value, estimates that do not improve on the wrong model's, a
//! calibrated model whose estimates are worse than 1.1x the exact model's
//! (any of the nine methods), a report without the parameters or the
//! residuals, a bad window accepted silently (and each test's own list).

use estimator::{GeneratedModel, Parameters};
use std::path::{Path, PathBuf};
use std::process::Command;

fn am(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_am")).args(args).output().expect("am runs");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("am-identify-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn table(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        rows.push(rec.unwrap().iter().map(|c| c.parse::<f64>().unwrap_or(f64::NAN)).collect());
    }
    (header, rows)
}

fn column(t: &(Vec<String>, Vec<Vec<f64>>), name: &str) -> Vec<f64> {
    let i = t.0.iter().position(|h| h == name).unwrap_or_else(|| panic!("no {name}"));
    t.1.iter().map(|r| r[i]).collect()
}

/// The deliberately wrong start, as factors on the model's true values.
const PLANAR_WRONG: [(&str, f64); 5] = [
    ("u1_thrust_scale", 0.93),
    ("u2_thrust_scale", 0.93),
    ("base_mass", 1.08),
    ("joint1_stiffness", 0.85),
    ("tau_t1_offset", 1.10),
];
const SPATIAL_WRONG: [(&str, f64); 7] = [
    ("u1_thrust_scale", 0.93),
    ("u2_thrust_scale", 0.93),
    ("u3_thrust_scale", 0.93),
    ("u4_thrust_scale", 0.93),
    ("base_mass", 1.08),
    ("a1_stiffness", 0.85),
    ("tau_t1_offset", 1.10),
];

/// Steady contact: from this long after the contact's onset, where every
/// method is accurate with the exact model and a wrong one reads its
/// phantom force.
const SETTLED: f64 = 1.6;

/// What one calibrate-then-estimate run measured.
struct Calibrated {
    /// The parameter file `am identify` wrote.
    file: toml::Table,
    /// Per method: the force's RMS error in steady contact with the exact
    /// model, the calibrated one and (noise-free) the wrong start [N].
    rms: Vec<(&'static str, f64, f64, Option<f64>)>,
}

/// Flies the built-in `scenario` (with the study's realistic sensor noise
/// under `noise_seed`, if given) into `dir`: the simulator's table and the
/// log as a flight holds it (the measured state under the model's names,
/// the inputs).
fn flown<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    scenario: &str,
    noise_seed: Option<u64>,
    dir: &Path,
) -> ((Vec<String>, Vec<Vec<f64>>), PathBuf) {
    let mut text =
        std::fs::read_to_string(format!("{}/../scenarios/{scenario}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    if let Some(seed) = noise_seed {
        let (q, v) = am_cli::commands::study::cases::realistic_noise::<G, NQ, NV, NU, NF>();
        let list = |x: &[f64]| x.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
        assert!(text.contains("seed = 1"), "{scenario}: no seed to replace");
        text = text.replace("seed = 1", &format!("seed = {seed}"));
        text += &format!("\n[noise]\nq = [{}]\nv = [{}]\n", list(q.as_slice()), list(v.as_slice()));
    }
    let scenario_file = dir.join(format!("{scenario}.toml"));
    std::fs::write(&scenario_file, text).unwrap();
    let (code, _, stderr) = am(&["sim", scenario_file.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let sim = table(&dir.join(format!("{scenario}.csv")));

    let state = G::COORDINATES.iter().chain(G::VELOCITIES.iter()).map(|c| (c.to_string(), format!("{c}_measured")));
    let inputs = G::INPUTS.iter().map(|i| (i.name.to_string(), i.name.to_string()));
    let (names, sources): (Vec<String>, Vec<String>) =
        std::iter::once(("t".to_string(), "t".to_string())).chain(state).chain(inputs).unzip();
    let columns: Vec<Vec<f64>> = sources.iter().map(|s| column(&sim, s)).collect();
    let mut log_text = names.join(",") + "\n";
    for k in 0..columns[0].len() {
        log_text += &columns.iter().map(|c| format!("{:?}", c[k])).collect::<Vec<_>>().join(",");
        log_text.push('\n');
    }
    let log = dir.join(format!("{scenario}_log.csv"));
    std::fs::write(&log, log_text).unwrap();
    (sim, log)
}

/// Flies the built-in contact `scenario` (with the study's realistic
/// sensor noise if `noisy`, seed 1), fits `wrong`'s parameters from the
/// wrong start, and estimates the whole log by every method with the
/// exact, the calibrated and the wrong model. The fit reads the built-in
/// `calibration` flight if given (its noise seed 2, its whole 10 s), or
/// else the contact log's own free flight before the contact.
fn calibrate_then_estimate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    scenario: &str,
    calibration: Option<&str>,
    wrong: &[(&str, f64)],
    noisy: bool,
) -> Calibrated {
    let dir = scratch(&format!("{scenario}-{}", if noisy { "noisy" } else { "clean" }));
    let (sim, log) = flown::<G, NQ, NV, NU, NF>(scenario, noisy.then_some(1), &dir);

    let axes = &["fx", "fy", "fz"][..NF];
    let t = column(&sim, "t");
    let truth: Vec<Vec<f64>> = axes.iter().map(|a| column(&sim, &format!("{a}_true"))).collect();
    let onset =
        (0..t.len()).find(|&k| truth.iter().any(|f| f[k] != 0.0)).map(|k| t[k]).expect("the flight meets the wall");

    let true_values = G::Params::default();
    let wrong_params: Vec<String> =
        wrong.iter().map(|(name, factor)| format!("{name}={:?}", true_values.get(name).unwrap() * factor)).collect();
    let calibrated = dir.join("calibrated.toml");
    let fit = wrong.iter().map(|(name, _)| *name).collect::<Vec<_>>().join(",");
    let (fit_log, window) = match calibration {
        Some(flight) => {
            let (cal_sim, cal_log) = flown::<G, NQ, NV, NU, NF>(flight, noisy.then_some(2), &dir);
            let end = column(&cal_sim, "t").last().copied().unwrap();
            (cal_log, format!("0.05:{:?}", end - 0.05))
        }
        None => (log.clone(), format!("0.05:{:?}", onset - 0.05)),
    };
    let mut args = vec!["identify", "--model", G::NAME, "--input", fit_log.to_str().unwrap(), "--fit", &fit];
    args.extend(["--window", &window, "--out", calibrated.to_str().unwrap()]);
    for p in &wrong_params {
        args.extend(["--param", p]);
    }
    let (code, report, stderr) = am(&args);
    assert_eq!(code, 0, "{stderr}");
    // The residual per row names the speeds, the arm's last joint among them.
    for needle in ["base_mass", "tau_t1_offset", "residual RMS", G::VELOCITIES[NV - 1], "separated by this log"] {
        assert!(report.contains(needle), "{needle} missing from\n{report}");
    }
    let file: toml::Table = toml::from_str(&std::fs::read_to_string(&calibrated).unwrap()).unwrap();
    let wrong_file = dir.join("wrong.toml");
    std::fs::write(&wrong_file, wrong_params.iter().map(|p| p.replace('=', " = ")).collect::<Vec<_>>().join("\n"))
        .unwrap();

    let steady_rms = |estimate: &Path| {
        let e = table(estimate);
        let (te, forces) = (column(&e, "t"), axes.iter().map(|a| column(&e, a)).collect::<Vec<_>>());
        assert_eq!(te, t, "{}: the estimate's rows are not the log's", estimate.display());
        let (mut sum, mut n) = (0.0, 0);
        for k in (0..t.len()).filter(|&k| t[k] > onset + SETTLED) {
            for (f, y) in forces.iter().zip(&truth) {
                if f[k].is_finite() {
                    sum += (f[k] - y[k]).powi(2);
                    n += 1;
                }
            }
        }
        assert!(n > 1000, "{}: only {n} finite estimates in steady contact", estimate.display());
        (sum / n as f64).sqrt()
    };
    let rms = estimator::Method::ALL
        .iter()
        .map(|method| {
            let run = |params: Option<&Path>, name: &str| {
                let out = dir.join(format!("{}_{name}.csv", method.name()));
                let mut a = vec!["estimate", "--model", G::NAME, "--method", method.name()];
                a.extend(["--input", log.to_str().unwrap(), "--out", out.to_str().unwrap()]);
                if let Some(p) = params {
                    a.extend(["--params", p.to_str().unwrap()]);
                }
                let (code, _, stderr) = am(&a);
                assert_eq!(code, 0, "{} {}: {stderr}", G::NAME, method.name());
                steady_rms(&out)
            };
            // Under noise the wrong start's error is not asserted (see
            // `assert_calibrated_estimates`), so it is not estimated.
            let wrong = (!noisy).then(|| run(Some(&wrong_file), "wrong"));
            (method.name(), run(None, "exact"), run(Some(&calibrated), "calibrated"), wrong)
        })
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    Calibrated { file, rms }
}

/// Every method's estimate with the calibrated model within 1.1x of the
/// exact model's; noise-free, the wrong start's also far worse (under
/// noise the differentiated speeds' noise can outweigh its phantom force).
fn assert_calibrated_estimates(model: &str, run: &Calibrated) {
    let mut failures = Vec::new();
    for &(method, exact, calibrated, wrong) in &run.rms {
        eprintln!("{model} {method}: exact {exact:.5} N, calibrated {calibrated:.5} N, wrong {wrong:?} N");
        let allowed = 1.1;
        if calibrated > allowed * exact + 1e-6 {
            failures.push(format!("{method}: calibrated {calibrated} N, over {allowed}x the exact model's {exact} N"));
        }
        if wrong.is_some_and(|wrong| wrong <= 1.5 * calibrated) {
            failures.push(format!("{method}: the wrong model ({wrong:?} N) against {calibrated} N"));
        }
    }
    assert!(failures.is_empty(), "{model}:\n{}", failures.join("\n"));
}

#[test]
fn a_wrong_model_is_calibrated_and_its_estimates_match_the_exact_models() {
    let run = calibrate_then_estimate::<estimator::planar4::Planar4, 7, 7, 4, 2>("wall", None, &PLANAR_WRONG, false);
    let truth = <estimator::planar4::Planar4 as GeneratedModel<7, 7, 4, 2>>::Params::default();
    for (name, _) in PLANAR_WRONG {
        let value = run.file[name].as_float().unwrap();
        let true_value = truth.get(name).unwrap();
        assert!((value / true_value - 1.0).abs() < 0.01, "{name} = {value} against {true_value}");
    }
    assert_calibrated_estimates("planar4", &run);
}

#[test]
fn under_realistic_noise_a_calibration_flight_calibrates_planar4_for_every_method() {
    let run = calibrate_then_estimate::<estimator::planar4::Planar4, 7, 7, 4, 2>(
        "wall",
        Some("calibration"),
        &PLANAR_WRONG,
        true,
    );
    assert_calibrated_estimates("planar4", &run);
}

#[test]
fn under_realistic_noise_a_calibration_flight_calibrates_spatial4_for_every_method() {
    let run = calibrate_then_estimate::<estimator::spatial4::Spatial4, 15, 14, 8, 3>(
        "wall3d",
        Some("calibration3d"),
        &SPATIAL_WRONG,
        true,
    );
    assert_calibrated_estimates("spatial4", &run);
}

const SPATIAL_FIT: &str =
    "u1_thrust_scale,u2_thrust_scale,u3_thrust_scale,u4_thrust_scale,base_mass,a1_stiffness,tau_t1_offset";

/// `am identify` of a spatial4 flight-stack log over `window` from the
/// wrong start (the replay's thrust scales of 5 N -7 %, base mass +8 %,
/// a1's stiffness -15 %, tau_t1's offset +10 %): (code, report, stderr,
/// the file).
fn identify_flight_log(log: &Path, window: &str, out: &Path) -> (i32, String, String, Option<toml::Table>) {
    let replay = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/wall3d_px4_replay.toml");
    let mut args = vec!["identify", "--model", "spatial4", "--input", log.to_str().unwrap(), "--params", replay];
    for p in [
        "u1_thrust_scale=4.65",
        "u2_thrust_scale=4.65",
        "u3_thrust_scale=4.65",
        "u4_thrust_scale=4.65",
        "base_mass=0.54",
        "a1_stiffness=0.425",
        "tau_t1_offset=0.055",
    ] {
        args.extend(["--param", p]);
    }
    args.extend(["--fit", SPATIAL_FIT, "--window", window, "--out", out.to_str().unwrap()]);
    let (code, report, stderr) = am(&args);
    let file = std::fs::read_to_string(out).ok().map(|f| toml::from_str(&f).unwrap());
    (code, report, stderr, file)
}

#[test]
fn a_px4_ulog_and_its_mcap_calibrate_alike_and_recover_the_truth() {
    //! Fails on: a flight-stack log refused or read with its states held
    //! (late by their own intervals: the thrust scales off by several per
    //! cent at 100 Hz), NED/FRD not turned into the model's frames (the
    //! thrust would point down), the two readers disagreeing.
    let dir = scratch("px4");
    let (code, _, stderr) = am(&["sim", "calibration3d_px4", "--format", "ulog,mcap", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let truth = [
        ("u1_thrust_scale", 5.0),
        ("u2_thrust_scale", 5.0),
        ("u3_thrust_scale", 5.0),
        ("u4_thrust_scale", 5.0),
        ("base_mass", 0.5),
        ("a1_stiffness", 0.5),
        ("tau_t1_offset", 0.05),
    ];
    let mut files = Vec::new();
    for log in ["calibration3d_px4.ulg", "calibration3d_px4.mcap"] {
        let (code, report, stderr, file) =
            identify_flight_log(&dir.join(log), "0.05:9.95", &dir.join(format!("{log}.toml")));
        assert_eq!(code, 0, "{stderr}");
        assert!(stderr.contains("interpolated"), "{stderr}");
        assert!(
            !stderr.contains("slower than"),
            "the commands are logged at the controller's rate:
{stderr}"
        );
        let file = file.unwrap();
        for (name, value) in truth {
            let estimate = file[name].as_float().unwrap();
            assert!(
                (estimate / value - 1.0).abs() < 0.01,
                "{log}: {name} = {estimate}, truth {value}
{report}"
            );
        }
        files.push(file);
    }
    for (name, _) in truth {
        let (a, b) = (files[0][name].as_float().unwrap(), files[1][name].as_float().unwrap());
        // (The two hold the same float32 values; their clocks differ in the
        // last digits: microseconds, nanoseconds.)
        assert!((a / b - 1.0).abs() < 1e-6, "{name}: ULog {a}, MCAP {b}");
    }
}

#[test]
fn commands_logged_slower_than_the_state_are_warned_of() {
    //! Fails on: a log whose motor commands are logged at PX4's default
    //! 10 Hz calibrated without a word (its thrust scales come out several
    //! times off), bad input accepted silently.
    let ulog = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/wall3d_px4.ulg"));
    let dir = scratch("bad");
    // The free flight before the wall.
    let (_, _, stderr, _) = identify_flight_log(ulog, "0.05:2.0", &dir.join("p.toml"));
    assert!(stderr.contains("motors (actuator_motors) logged at 10 Hz, slower than"), "{stderr}");
    let out = dir.join("p2.toml");
    let csv = dir.join("empty.csv");
    std::fs::write(&csv, "t,x\n").unwrap();
    // Each bad flag named, nothing written.
    for (flags, needles) in [(["--window", "3-4"], ["--window 3-4", ""]), (["--map", "px4"], ["--map px4", "is a CSV"])]
    {
        let mut args = vec!["identify", "--model", "planar4", "--input", csv.to_str().unwrap(), "--fit", "base_mass"];
        args.extend(flags);
        args.extend(["--out", out.to_str().unwrap()]);
        let (code, _, stderr) = am(&args);
        assert_ne!(code, 0);
        assert!(needles.iter().all(|n| stderr.contains(n)), "{stderr}");
        assert!(!out.exists());
    }
}

/// planar4 hovering while its tendons hold `tension`, simulated by `am
/// sim`: the measured state, inputs and time of the last 1.5 s of 4 s
/// (the arm settled).
fn still_pose(dir: &Path, k: usize, tension: [f64; 2]) -> Vec<Vec<f64>> {
    let scenario = include_str!("../../scenarios/wall.toml")
        .replace("duration = 10.0", "duration = 4.0")
        .replace("position = [3.0, 1.0]", "position = [0.0, 0.0]")
        .replace("tension = [4.0, 0.0]", &format!("tension = [{:?}, {:?}]", tension[0], tension[1]))
        .replace("seed = 1", &format!("seed = {}", k + 1));
    let file = dir.join(format!("pose{k}.toml"));
    std::fs::write(&file, scenario).unwrap();
    let out = dir.join(format!("pose{k}"));
    let (code, _, stderr) = am(&["sim", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let sim = table(&out.join(format!("pose{k}.csv")));
    let names: Vec<String> = estimator::planar4::Planar4::COORDINATES
        .iter()
        .chain(estimator::planar4::Planar4::VELOCITIES.iter())
        .map(|c| format!("{c}_measured"))
        .chain(["u1", "u2", "tau_t1", "tau_t2"].map(String::from))
        .collect();
    let t = column(&sim, "t");
    let columns: Vec<Vec<f64>> = names.iter().map(|n| column(&sim, n)).collect();
    (0..t.len())
        .filter(|&i| t[i] >= 2.5)
        .map(|i| std::iter::once(t[i]).chain(columns.iter().map(|c| c[i])).collect())
        .collect()
}

#[test]
fn a_static_calibration_from_a_table_of_poses_and_from_a_log() {
    //! Fails on: --static not reading a table without t or speeds, a
    //! table's rows merged into one pose (with or without times), a log's
    //! poses not found, the base's rows let in (the hover thrust would
    //! then need fitting).
    let dir = scratch("static");
    let tensions = [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [0.0, 3.0], [3.0, 3.0], [5.0, 1.0], [1.0, 5.0]];
    let poses: Vec<Vec<Vec<f64>>> = tensions.iter().enumerate().map(|(k, t)| still_pose(&dir, k, *t)).collect();
    let coordinates = estimator::planar4::Planar4::COORDINATES;
    // The table: each pose's mean coordinates and its inputs; no t, no speeds.
    let mut text =
        coordinates.iter().chain(["u1", "u2", "tau_t1", "tau_t2"].iter()).copied().collect::<Vec<_>>().join(",");
    text.push('\n');
    for pose in &poses {
        let n = pose.len() as f64;
        let mean: Vec<f64> = (1..=coordinates.len()).map(|j| pose.iter().map(|r| r[j]).sum::<f64>() / n).collect();
        let inputs = &pose[0][1 + 2 * coordinates.len()..];
        text += &mean.iter().chain(inputs).map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",");
        text.push('\n');
    }
    let table_file = dir.join("poses.csv");
    std::fs::write(&table_file, &text).unwrap();
    // The same table with the time each pose was taken: still a pose per row.
    let timed: Vec<String> =
        text.lines().enumerate().map(|(k, l)| if k == 0 { format!("t,{l}") } else { format!("{k}.0,{l}") }).collect();
    let timed_file = dir.join("poses_timed.csv");
    std::fs::write(&timed_file, timed.join("\n") + "\n").unwrap();
    // The log: the poses one after the other, 1 s apart, every column.
    let velocities = estimator::planar4::Planar4::VELOCITIES;
    let mut log = std::iter::once("t")
        .chain(coordinates.iter().copied())
        .chain(velocities.iter().copied())
        .chain(["u1", "u2", "tau_t1", "tau_t2"])
        .collect::<Vec<_>>()
        .join(",");
    log.push('\n');
    for (k, pose) in poses.iter().enumerate() {
        for row in pose {
            let mut r = row.clone();
            r[0] += 3.0 * k as f64;
            log += &r.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",");
            log.push('\n');
        }
    }
    let log_file = dir.join("poses_log.csv");
    std::fs::write(&log_file, log).unwrap();

    for input in [&table_file, &timed_file, &log_file] {
        let out = dir.join("static.toml");
        let (code, report, stderr) = am(&[
            "identify",
            "--model",
            "planar4",
            "--input",
            input.to_str().unwrap(),
            "--static",
            "--fit",
            "joint1_stiffness,tau_t1_offset",
            "--param",
            "joint1_stiffness=0.425",
            "--param",
            "tau_t1_offset=0.055",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(report.contains(&format!("in {} windows", tensions.len())), "one pose per tension pair:\n{report}");
        assert!(!report.contains("  x  "), "a base row in a static fit:\n{report}");
        let written: toml::Table = toml::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        for (name, truth) in [("joint1_stiffness", 0.5), ("tau_t1_offset", 0.05)] {
            let value = written[name].as_float().unwrap();
            assert!((value / truth - 1.0).abs() < 0.01, "{}: {name} = {value}\n{report}", input.display());
        }
    }
}
