//! `am sim` and `am estimate` as a user calls them: what they write, and
//! that bad input writes nothing.

use std::path::{Path, PathBuf};
use std::process::Command;

fn am(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_am")).args(args).output().expect("am runs");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("am-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn sim_wall_writes_the_log_the_figure_and_the_summary() {
    let dir = scratch("wall");
    let out = dir.join("out");
    let (code, stdout, stderr) = am(&["sim", "wall", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    for text in ["first contact: t = 2.44", "steady contact force", "static", "dynamic", "real-time factor"] {
        assert!(stdout.contains(text), "missing {text:?} in\n{stdout}");
    }
    assert_eq!(names(&out), ["wall.csv", "wall.png", "wall.svg", "wall_summary.json"], "and no temporary file");
    let png = std::fs::read(out.join("wall.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(out.join("wall.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("(c) fx over the run"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("wall_summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "wall");
    assert_eq!(summary["methods"][1]["method"], "dynamic");

    // The log replays through `am estimate`.
    let forces = dir.join("forces.csv");
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "planar4",
        "--method",
        "dynamic",
        "--input",
        out.join("wall.csv").to_str().unwrap(),
        "--out",
        forces.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&forces).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,fx,fy,sigma_min,resolved"));
    assert_eq!(lines.next(), Some("0.0,NaN,NaN,NaN,NaN"), "no acceleration from a single sample");
    assert_eq!(lines.count(), 10_000);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_scenario_writes_nothing() {
    let dir = scratch("bad");
    let scenario = dir.join("broken.toml");
    let text = include_str!("../../scenarios/wall.toml").replace("stiffness = 100.0", "stiffness = -100.0");
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join("out");
    let (code, _, stderr) = am(&["sim", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(stderr.contains("broken.toml: walls[0].stiffness: must be finite and non-negative, got -100"), "{stderr}");
    assert!(!out.exists(), "nothing is written");
    let (code, _, stderr) = am(&["sim", "no_such_scenario"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("built in: wall"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn estimate_rejects_a_malformed_log_and_leaves_no_output() {
    let dir = scratch("log");
    let cols = "t,x,y,theta,q1,q2,q3,q4,xd,yd,thetad,q1d,q2d,q3d,q4d,u1,u2,tau_t1,tau_t2";
    let row = |t: &str, tau: &str| format!("{t},0,0,0,0,0,0,0,0,0,0,0,0,0,0,2.6,2.6,{tau},0");
    let cases = [
        (format!("{cols}\n{}\n", row("0", "1")).replace(",q3d", ",q3dot"), "missing column(s) q3d"),
        (format!("{cols}\n{}\n{}\n", row("0", "1"), row("0.01", "x")), "line 3, column tau_t1: \"x\" is not a number"),
        (format!("{cols}\n{}\n{}\n", row("0", "1"), row("0.01", "NaN")), "line 3, column tau_t1: NaN is not finite"),
        (
            format!("{cols}\n{}\n{}\n", row("0.01", "1"), row("0.01", "1")),
            "line 3: t = 0.01 s does not follow t = 0.01 s",
        ),
        (format!("{cols}\n{}\n", row("0", "-2")), "line 2, column tau_t1: negative tendon tension -2 N"),
    ];
    for (i, (log, expected)) in cases.iter().enumerate() {
        let input = dir.join(format!("log{i}.csv"));
        std::fs::write(&input, log).unwrap();
        let out = dir.join(format!("forces{i}.csv"));
        let (code, _, stderr) = am(&[
            "estimate",
            "--model",
            "planar4",
            "--method",
            "static",
            "--input",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_ne!(code, 0, "case {i}");
        assert!(stderr.contains(expected), "case {i}: expected {expected:?} in {stderr}");
        assert!(!out.exists(), "case {i}: no output file");
    }
    // Extra columns in any order are fine.
    let input = dir.join("ok.csv");
    std::fs::write(&input, format!("note,{cols}\nhover,{}\n", row("0", "1"))).unwrap();
    let out = dir.join("ok_out.csv");
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "planar4",
        "--method",
        "static",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn study_writes_its_table_figures_and_records() {
    let dir = scratch("study");
    let (code, stdout, stderr) = am(&["study", "--seeds", "1", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("| momentum |") && stdout.contains("| kalman |"), "{stdout}");
    assert!(stdout.contains("simulations x 33 estimators"), "{stdout}");
    let mut expected = vec!["study.csv", "study.md"];
    for stem in ["study_bandwidth", "study_model_error", "study_noise"] {
        expected.push(Box::leak(format!("{stem}.png").into_boxed_str()));
        expected.push(Box::leak(format!("{stem}.svg").into_boxed_str()));
    }
    expected.sort();
    assert_eq!(names(&dir), expected);
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "group",
        "noise_level",
        "accelerometer",
        "method",
        "bandwidth",
        "lag",
        "rmse_total",
        "steady_bias_fx",
        "time_to_90",
        "settling_time",
    ] {
        assert!(header.split(',').any(|h| h == col), "missing column {col} in {header}");
    }
    // 14 simulations (5 noise levels, 2 rotor lags, the accelerometer, 6
    // model errors) x 33 estimators, one record each, and the fixed-lag
    // smoother at 6 more lags at realistic noise
    assert_eq!(csv.lines().count(), 1 + 14 * 33 + 6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn estimate_runs_every_method_on_a_log() {
    let dir = scratch("methods");
    let out = dir.join("out");
    let (code, _, stderr) = am(&["sim", "wall", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let log = out.join("wall.csv");
    for method in ["static", "dynamic", "momentum", "dynamic-filtered", "arm-only", "weighted"] {
        let forces = dir.join(format!("{method}.csv"));
        let (code, _, stderr) = am(&[
            "estimate",
            "--model",
            "planar4",
            "--method",
            method,
            "--bandwidth",
            "5",
            "--input",
            log.to_str().unwrap(),
            "--out",
            forces.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{method}: {stderr}");
        assert_eq!(std::fs::read_to_string(&forces).unwrap().lines().count(), 10_002, "{method}");
    }
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "planar4",
        "--method",
        "weighted",
        "--weights",
        "1,2,3",
        "--input",
        log.to_str().unwrap(),
        "--out",
        dir.join("w.csv").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(stderr.contains("--weights: 3 values given, planar4 has 7 speeds"), "{stderr}");
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "planar4",
        "--method",
        "momentum",
        "--bandwidth=-1",
        "--input",
        log.to_str().unwrap(),
        "--out",
        dir.join("m.csv").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(stderr.contains("bandwidth"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sim_wall3d_writes_spatial_columns_and_estimate_replays_them() {
    // Fails on: a spatial log column named other than docs/conventions.md says (a
    // contract with tools outside the project), or `am estimate` reading
    // a spatial log differently from the simulator's own estimators (the
    // quaternion or body-rate columns mixed up).
    let dir = scratch("wall3d");
    let out = dir.join("out");
    let (code, stdout, stderr) = am(&["sim", "wall3d", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("fz = "), "{stdout}");
    assert_eq!(names(&out), ["wall3d.csv", "wall3d.png", "wall3d.svg", "wall3d_summary.json"]);
    let log = out.join("wall3d.csv");
    let text = std::fs::read_to_string(&log).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let expected = "t,x,y,z,qw,qx,qy,qz,a1,b1,a2,b2,a3,b3,a4,b4,vx,vy,vz,wx,wy,wz,a1d,b1d,a2d,b2d,a3d,b3d,a4d,b4d";
    assert_eq!(header[..30].join(","), expected);
    for col in ["u1", "u4", "tau_t1", "tau_t4", "fx_true", "fy_true", "fz_true", "fz_momentum", "z_ee", "zd_ee"] {
        assert!(header.contains(&col), "missing column {col}");
    }
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let forces = dir.join("momentum.csv");
    let (code, _, stderr) = am(&[
        "estimate",
        "--model",
        "spatial4",
        "--method",
        "momentum",
        "--input",
        log.to_str().unwrap(),
        "--out",
        forces.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let replayed = std::fs::read_to_string(&forces).unwrap();
    let mut lines = replayed.lines();
    assert_eq!(lines.next().unwrap(), "t,fx,fy,fz,sigma_min,resolved");
    let (fx, fz) = (column("fx_momentum"), column("fz_momentum"));
    let mut compared = 0;
    for (row, logged) in lines.zip(text.lines().skip(1)) {
        let r: Vec<&str> = row.split(',').collect();
        let l: Vec<&str> = logged.split(',').collect();
        assert_eq!(r[0], l[0]);
        // Bit for bit: both print the shortest round-trip form.
        assert_eq!((r[1], r[3]), (l[fx], l[fz]), "t = {}", r[0]);
        compared += 1;
    }
    assert_eq!(compared, 10_001);
    std::fs::remove_dir_all(&dir).unwrap();
}
