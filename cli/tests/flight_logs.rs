//! Flight-stack logs through `am estimate`: a simulated flight written as
//! PX4 ULog and rosbag2 MCAP, in PX4's frames and units, read back by the
//! readers, the presets and the multi-rate filter, against the truth in
//! the CSV written beside them.
//!
//! Fails on: a frame conversion with a wrong sign (the force would flip or
//! leak into other axes), a quaternion read in the wrong order, a motor
//! command not scaled to thrust, a reader that drops or reorders samples,
//! a multi-rate filter that treats held values as fresh measurements
//! (its error would grow far past the single-rate run's), a corrupted log
//! that loses what came before the damage, a format chosen by extension.

use std::path::{Path, PathBuf};
use std::process::Command;

fn am(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_am")).args(args).output().expect("am runs");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("am-logs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A CSV's columns by name.
fn read(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let mut columns = vec![Vec::new(); header.len()];
    for rec in r.records() {
        for (c, cell) in rec.unwrap().iter().enumerate() {
            columns[c].push(cell.parse::<f64>().unwrap());
        }
    }
    (header, columns)
}

fn column<'a>(table: &'a (Vec<String>, Vec<Vec<f64>>), name: &str) -> &'a [f64] {
    let i = table.0.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {:?}", table.0));
    &table.1[i]
}

/// wall3d for 7 s with the study's realistic sensor noise and an
/// accelerometer, and optionally each sensor at its own rate.
fn scenario(dir: &Path, name: &str, rates: bool) -> PathBuf {
    let base = include_str!("../../scenarios/wall3d.toml").replace("duration = 10.0", "duration = 7.0");
    let mut text = format!(
        "{base}\n[noise]\nq = [0.0005, 0.0005, 0.0005, 0.002, 0.002, 0.002, {j}]\nv = [0.01, 0.01, 0.01, 0.005, 0.005, 0.005, {w}]\n\
         accelerometer_density = 0.000686\n",
        j = ["0.00044"; 8].join(", "),
        w = ["0.05"; 8].join(", ")
    );
    if rates {
        // The example rates: position 100 Hz, attitude 250 Hz, IMU 1 kHz, motors 100 Hz, encoders 24 Hz.
        text.push_str("\n[rates]\nposition = 100.0\nattitude = 250.0\nimu = 1000.0\nmotors = 100.0\nencoders = 24.0\n");
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Simulates `scenario` into `dir`, writing the ULog and the MCAP too.
fn simulate(scenario: &Path, dir: &Path) {
    let (code, _, stderr) =
        am(&["sim", scenario.to_str().unwrap(), "--format", "ulog,mcap", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
}

/// The sim's CSV as a log of what the sensors saw: the `_measured`
/// columns under the model's names, the accelerometer and the commands.
fn measured_csv(sim_csv: &Path, out: &Path) {
    let mut r = csv::Reader::from_path(sim_csv).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let names: Vec<&str> = estimator::spatial4::Spatial4::COORDINATES
        .iter()
        .chain(estimator::spatial4::Spatial4::VELOCITIES.iter())
        .copied()
        .collect();
    let inputs = estimator::spatial4::Spatial4::INPUTS.map(|i| i.name);
    let mut pick: Vec<(String, usize)> = vec![("t".into(), 0)];
    for n in &names {
        pick.push((n.to_string(), header.iter().position(|h| *h == format!("{n}_measured")).unwrap()));
    }
    for n in ["acc_x", "acc_y", "acc_z"].iter().chain(inputs.iter()) {
        pick.push((n.to_string(), header.iter().position(|h| h == n).unwrap()));
    }
    let mut w = csv::Writer::from_path(out).unwrap();
    w.write_record(pick.iter().map(|(n, _)| n.as_str())).unwrap();
    for rec in r.records() {
        let rec = rec.unwrap();
        w.write_record(pick.iter().map(|(_, i)| &rec[*i])).unwrap();
    }
    w.flush().unwrap();
}

use estimator::GeneratedModel;

fn estimate(input: &Path, out: &Path, method: &str, extra: &[&str]) -> String {
    let replay = input.with_file_name(format!(
        "{}_replay.toml",
        input.file_stem().unwrap().to_string_lossy().split('.').next().unwrap()
    ));
    let mut args = vec![
        "estimate",
        "--model",
        "spatial4",
        "--method",
        method,
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let replay = replay.to_string_lossy().to_string();
    if input.extension().is_some_and(|e| e != "csv") {
        args.extend(["--params", &replay]);
    }
    args.extend(extra);
    let (code, _, stderr) = am(&args);
    assert_eq!(code, 0, "{stderr}");
    stderr
}

/// RMS of the force error over [t0, t1] against the truth in the sim CSV.
fn rmse(estimate: &Path, truth: &Path, t0: f64, t1: f64) -> f64 {
    let e = read(estimate);
    let truth = read(truth);
    let (tt, te) = (column(&truth, "t"), column(&e, "t"));
    let mut sum = 0.0;
    let mut n = 0usize;
    for (k, &t) in te.iter().enumerate() {
        if t < t0 || t > t1 {
            continue;
        }
        // The truth at the same instant (every output time is a sim step).
        let j = tt.iter().position(|&x| (x - t).abs() < 1e-9).expect("an output time is a simulated step");
        for axis in ["fx", "fy", "fz"] {
            let d = column(&e, axis)[k] - column(&truth, &format!("{axis}_true"))[j];
            assert!(d.is_finite(), "{} at t = {t}: no estimate", estimate.display());
            sum += d * d;
        }
        n += 1;
    }
    (sum / n as f64).sqrt()
}

fn max_difference(a: &Path, b: &Path, columns: &[&str]) -> f64 {
    let (a, b) = (read(a), read(b));
    let (ta, tb) = (column(&a, "t"), column(&b, "t"));
    assert_eq!(ta.len(), tb.len(), "the same number of rows");
    // The sim's clock sums its steps; a flight log's counts microseconds.
    assert!(ta.iter().zip(tb).all(|(x, y)| (x - y).abs() < 1e-9), "the same times");
    let mut worst: f64 = 0.0;
    for c in columns {
        for (x, y) in column(&a, c).iter().zip(column(&b, c)) {
            if x.is_nan() && y.is_nan() {
                continue;
            }
            worst = worst.max((x - y).abs());
        }
    }
    worst
}

/// Single rate: the ULog and the MCAP hold the same samples as the CSV, in
/// PX4's frames and float32 (ULog); replayed, they give the CSV's estimate
/// within float32's rounding, for the filter and the closed-form methods.
#[test]
fn a_ulog_and_an_mcap_replay_to_the_estimate_of_their_csv() {
    let dir = scratch("single");
    simulate(&scenario(&dir, "single", false), &dir);
    measured_csv(&dir.join("single.csv"), &dir.join("measured.csv"));
    for method in ["kalman", "dynamic"] {
        let csv_out = dir.join(format!("{method}_csv.csv"));
        estimate(&dir.join("measured.csv"), &csv_out, method, &[]);
        for ext in ["ulg", "mcap"] {
            let out = dir.join(format!("{method}_{ext}.csv"));
            let said = estimate(&dir.join(format!("single.{ext}")), &out, method, &[]);
            assert!(said.contains(if ext == "ulg" { "ULog log, map px4" } else { "MCAP log, map px4-ros2" }), "{said}");
            let d = max_difference(&out, &csv_out, &["fx", "fy", "fz"]);
            // float32 positions (0.2 um at 3 m) and rates through a 1 kHz difference.
            assert!(d < 2e-3, "{method} {ext}: {d} N from the CSV's estimate");
        }
    }
}

/// Multi-rate: position 100 Hz, attitude 250 Hz, IMU 1 kHz, motors 100 Hz,
/// encoders 24 Hz, as an MCAP bag through the filter. Its steady-contact
/// error stays within twice the single-rate 1 kHz run's, its rows come at
/// the fastest state channel (the 1 kHz gyro) and say each channel's age.
#[test]
fn a_multi_rate_wall3d_stays_within_twice_the_single_rate_error() {
    let dir = scratch("multi");
    simulate(&scenario(&dir, "multi", true), &dir);
    measured_csv(&dir.join("multi.csv"), &dir.join("measured.csv"));
    let single = dir.join("single_rate.csv");
    estimate(&dir.join("measured.csv"), &single, "kalman", &[]);
    let multi = dir.join("multi_rate.csv");
    let said = estimate(&dir.join("multi.mcap"), &multi, "kalman", &[]);
    // Motor commands held 10 ms while the accelerometer reads the real thrust
    // at 1 kHz: without the held command's drift in its noise the filter
    // read take-off as a divergence and restarted.
    assert!(!said.contains("diverged"), "{said}");
    let truth = dir.join("multi.csv");
    let (e1, em) = (rmse(&single, &truth, 5.0, 7.0), rmse(&multi, &truth, 5.0, 7.0));
    eprintln!("steady-contact RMSE: single rate {e1:.5} N, multi-rate {em:.5} N ({:.2}x)", em / e1);
    assert!(em <= 2.0 * e1, "multi-rate {em} N against single-rate {e1} N");
    let out = read(&multi);
    assert_eq!(column(&out, "t").len(), 7001, "a row per gyro sample");
    for (channel, interval) in [("position", 0.01), ("attitude", 0.004), ("joints", 1.0 / 24.0), ("motors", 0.01)] {
        let ages = column(&out, &format!("age_{channel}"));
        let worst = ages.iter().copied().fold(0.0, f64::max);
        // A sensor samples the first 1 ms step at or after its tick.
        assert!(worst < interval + 1e-3 + 1e-9 && worst > 0.5 * interval, "age_{channel}: up to {worst} s");
    }
}

/// The output rate is the user's, and the thrust scale is a column when estimated.
#[test]
fn the_output_rate_and_the_thrust_scale_column() {
    let dir = scratch("rate");
    simulate(&scenario(&dir, "rate", true), &dir);
    let out = dir.join("k.csv");
    estimate(&dir.join("rate.ulg"), &out, "kalman", &["--rate", "50", "--estimate-thrust-scale"]);
    let table = read(&out);
    let t = column(&table, "t");
    assert_eq!(t.len(), 351, "7 s at 50 Hz");
    assert!((t[1] - t[0] - 0.02).abs() < 1e-9);
    let s = column(&table, "thrust_scale");
    let last = s[s.len() - 1];
    assert!((last - 1.0).abs() < 0.05, "no thrust error in the sim: scale {last}");
    // A CSV's Kalman output has the column too.
    measured_csv(&dir.join("rate.csv"), &dir.join("measured.csv"));
    let out = dir.join("k_csv.csv");
    estimate(&dir.join("measured.csv"), &out, "kalman", &["--estimate-thrust-scale"]);
    let table = read(&out);
    assert_eq!(table.0.last().map(String::as_str), Some("thrust_scale"));
    let s = column(&table, "thrust_scale");
    assert!((s[s.len() - 1] - 1.0).abs() < 0.05 && s[0].is_nan());
    // The closed-form methods on the resampled stream.
    let out = dir.join("static.csv");
    estimate(&dir.join("rate.ulg"), &out, "static", &[]);
    let truth = dir.join("rate.csv");
    let e = rmse(&out, &truth, 5.0, 7.0);
    assert!(e < 0.05, "static on the zero-order hold: {e} N");
}

/// A log cut off in the middle (a flight controller that lost power) keeps
/// what came before, says where it stopped, and exits successfully; the
/// format comes from the content, not the extension.
#[test]
fn a_truncated_log_keeps_what_came_before_and_the_format_is_read_from_the_content() {
    let dir = scratch("cut");
    simulate(&scenario(&dir, "cut", true), &dir);
    for ext in ["ulg", "mcap"] {
        let bytes = std::fs::read(dir.join(format!("cut.{ext}"))).unwrap();
        let cut = dir.join(format!("cut_{ext}.csv")); // a misleading extension
        std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10 + 7]).unwrap();
        std::fs::copy(dir.join("cut_replay.toml"), dir.join(format!("cut_{ext}_replay.toml"))).unwrap();
        let out = dir.join(format!("out_{ext}.csv"));
        let (code, _, stderr) = am(&[
            "estimate",
            "--model",
            "spatial4",
            "--method",
            "kalman",
            "--input",
            cut.to_str().unwrap(),
            "--params",
            dir.join("cut_replay.toml").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(stderr.contains("data corruption"), "{stderr}");
        assert!(stderr.contains(if ext == "ulg" { "ULog log" } else { "MCAP log" }), "{stderr}");
        let rows = column(&read(&out), "t").len();
        assert!(rows > 3000 && rows < 5500, "{ext}: {rows} rows of 7001");
    }
}

/// A map file: the same channels from topics the user names. A topic the
/// log lacks is named in the error, with what the log has, and nothing is
/// written.
#[test]
fn a_map_file_feeds_the_model_and_a_missing_topic_is_named() {
    let dir = scratch("map");
    simulate(&scenario(&dir, "map", true), &dir);
    let preset = dir.join("preset.csv");
    estimate(&dir.join("map.ulg"), &preset, "kalman", &[]);
    let map = dir.join("lab.toml");
    let fields = |name: &str, n: usize| (0..n).map(|i| format!("\"{name}[{i}]\"")).collect::<Vec<_>>().join(", ");
    std::fs::write(
        &map,
        format!(
            "[position]\ntopic = \"vehicle_local_position\"\nfields = [\"x\", \"y\", \"z\"]\nframe = \"ned\"\n\n\
             [velocity]\ntopic = \"vehicle_local_position\"\nfields = [\"vx\", \"vy\", \"vz\"]\nframe = \"ned\"\n\n\
             [attitude]\ntopic = \"vehicle_attitude\"\nfields = [{}]\nframe = \"frd-ned\"\n\n\
             [body_rate]\ntopic = \"vehicle_angular_velocity\"\nfields = [{}]\nframe = \"frd\"\n\n\
             [accelerometer]\ntopic = \"sensor_combined\"\nfields = [{}]\nframe = \"frd\"\ntime = \"timestamp\"\n\
             time_offset = \"accelerometer_timestamp_relative\"\n\n\
             [joints]\ntopic = \"arm_joint_state\"\nfields = [{}]\n\n[joint_rates]\ntopic = \"arm_joint_state\"\nfields = [{}]\n\n\
             [motors]\ntopic = \"actuator_motors\"\nfields = [{}]\n\n[tendons]\ntopic = \"arm_tendon_tension\"\nfields = [{}]\n",
            fields("q", 4),
            fields("xyz", 3),
            fields("accelerometer_m_s2", 3),
            fields("position", 8),
            fields("velocity", 8),
            fields("control", 4),
            fields("tension", 4)
        ),
    )
    .unwrap();
    let mapped = dir.join("mapped.csv");
    estimate(&dir.join("map.ulg"), &mapped, "kalman", &["--map", map.to_str().unwrap()]);
    assert_eq!(max_difference(&mapped, &preset, &["fx", "fy", "fz"]), 0.0, "the file says what the preset says");

    let text =
        std::fs::read_to_string(&map).unwrap().replace("\"vehicle_attitude\"", "\"vehicle_attitude_groundtruth\"");
    std::fs::write(&map, text).unwrap();
    let out = dir.join("never.csv");
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "spatial4",
        "--method",
        "kalman",
        "--input",
        dir.join("map.ulg").to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(stderr.contains("[attitude]: the log has no topic vehicle_attitude_groundtruth"), "{stderr}");
    assert!(stderr.contains("vehicle_attitude,"), "lists the log's topics: {stderr}");
    assert!(!out.exists());
}

/// The quick start's log (`examples/wall3d_px4.ulg`, written by `am sim
/// wall3d_px4 --format ulog`: each sensor at a real PX4 log's rate)
/// estimates with the parameters beside it, and without them the rotor
/// check says the thrust scale is wrong, naming the parameter to set.
#[test]
fn the_example_flight_log_estimates_and_a_wrong_thrust_scale_is_named() {
    let dir = scratch("example");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let log = root.join("examples/wall3d_px4.ulg");
    let out = dir.join("forces.csv");
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "spatial4",
        "--method",
        "static",
        "--input",
        log.to_str().unwrap(),
        "--params",
        root.join("examples/wall3d_px4_replay.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stderr.contains("warning"), "{stderr}");
    let table = read(&out);
    let fx = column(&table, "fx");
    // The steady push on the wall x = 3: fx = -0.151 N (the wall3d study).
    let last: Vec<f64> = fx[fx.len() - 100..].to_vec();
    let mean = last.iter().sum::<f64>() / last.len() as f64;
    assert!((mean + 0.151).abs() < 0.02, "steady fx {mean} N");
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "spatial4",
        "--method",
        "static",
        "--input",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    assert!(stderr.contains("u1_thrust_scale is 1, the log's CA_ROTOR0_CT is 5 N"), "{stderr}");
}
