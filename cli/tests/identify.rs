//! `am identify` end to end, the calibrate-then-estimate workflow: the
//! paper's wall log (noise-free planar4), a deliberately wrong starting
//! model (thrust scales -7 %, base mass +8 %, joint stiffness -15 %,
//! tendon offset +10 %), the free flight before contact fitted, and every
//! method's estimate of the whole log with the written parameter file.
//!
//! Fails on: a parameter file `--params` cannot read or that leaves out a
//! fitted value, estimates that do not improve on the wrong model's, a
//! calibrated model whose estimates are worse than 1.1x the exact model's,
//! a report without the parameters or the residuals, a flight-stack log
//! or a bad window accepted silently.

use estimator::GeneratedModel;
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

const WRONG: [&str; 5] =
    ["u1_thrust_scale=0.93", "u2_thrust_scale=0.93", "base_mass=0.54", "joint1_stiffness=0.425", "tau_t1_offset=0.055"];

/// RMS of `fx` against the truth in steady contact (after 4 s), where
/// every method is accurate with the exact model and a wrong one reads
/// its phantom force.
fn rms(estimate: &Path, truth: &[f64]) -> f64 {
    let e = table(estimate);
    let (t, fx) = (column(&e, "t"), column(&e, "fx"));
    let pairs: Vec<f64> = t
        .iter()
        .zip(fx.iter().zip(truth))
        .filter(|(t, (f, _))| **t > 4.0 && f.is_finite())
        .map(|(_, (f, y))| f - y)
        .collect();
    (pairs.iter().map(|d| d * d).sum::<f64>() / pairs.len() as f64).sqrt()
}

#[test]
fn a_wrong_model_is_calibrated_and_its_estimates_match_the_exact_models() {
    let dir = scratch("wall");
    let (code, _, stderr) = am(&["sim", "wall", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    // The log as a flight holds it: the measured state under the model's names.
    let sim = table(&dir.join("wall.csv"));
    let model = estimator::planar4::Planar4::COORDINATES
        .iter()
        .chain(estimator::planar4::Planar4::VELOCITIES.iter())
        .map(|c| (c.to_string(), format!("{c}_measured")))
        .chain(["u1", "u2", "tau_t1", "tau_t2"].map(|c| (c.to_string(), c.to_string())));
    let (names, sources): (Vec<String>, Vec<String>) =
        std::iter::once(("t".to_string(), "t".to_string())).chain(model).unzip();
    let columns: Vec<Vec<f64>> = sources.iter().map(|s| column(&sim, s)).collect();
    let mut text = names.join(",") + "\n";
    for k in 0..columns[0].len() {
        text += &columns.iter().map(|c| format!("{:?}", c[k])).collect::<Vec<_>>().join(",");
        text.push('\n');
    }
    let log = dir.join("log.csv");
    std::fs::write(&log, text).unwrap();
    let truth = column(&sim, "fx_true");

    let calibrated = dir.join("calibrated.toml");
    let mut args = vec![
        "identify",
        "--model",
        "planar4",
        "--input",
        log.to_str().unwrap(),
        "--fit",
        "u1_thrust_scale,u2_thrust_scale,base_mass,joint1_stiffness,tau_t1_offset",
        "--window",
        "0.05:2.35",
        "--out",
        calibrated.to_str().unwrap(),
    ];
    for p in &WRONG {
        args.extend(["--param", p]);
    }
    let (code, report, stderr) = am(&args);
    assert_eq!(code, 0, "{stderr}");
    for needle in ["base_mass", "tau_t1_offset", "residual RMS", "q1d", "separated by this log"] {
        assert!(report.contains(needle), "{needle} missing from\n{report}");
    }
    let file = std::fs::read_to_string(&calibrated).unwrap();
    let table: toml::Table = toml::from_str(&file).unwrap();
    for (name, truth) in
        [("u1_thrust_scale", 1.0), ("base_mass", 0.5), ("joint1_stiffness", 0.5), ("tau_t1_offset", 0.05)]
    {
        let value = table[name].as_float().unwrap();
        assert!((value / truth - 1.0).abs() < 0.01, "{name} = {value}\n{file}");
    }

    let wrong_file = dir.join("wrong.toml");
    std::fs::write(&wrong_file, WRONG.map(|p| p.replace('=', " = ")).join("\n")).unwrap();
    for method in ["static", "dynamic", "momentum", "kalman"] {
        let run = |params: Option<&Path>, name: &str| {
            let out = dir.join(format!("{method}_{name}.csv"));
            let mut a = vec!["estimate", "--model", "planar4", "--method", method, "--input", log.to_str().unwrap()];
            let p = params.map(|p| p.to_str().unwrap().to_string());
            if let Some(p) = &p {
                a.extend(["--params", p.as_str()]);
            }
            a.extend(["--out", out.to_str().unwrap()]);
            let (code, _, stderr) = am(&a);
            assert_eq!(code, 0, "{stderr}");
            rms(&out, &truth)
        };
        let (exact, cal, wrong) = (run(None, "exact"), run(Some(&calibrated), "cal"), run(Some(&wrong_file), "wrong"));
        assert!(cal <= 1.1 * exact + 1e-6, "{method}: calibrated {cal} N against the exact model's {exact} N");
        assert!(wrong > 1.5 * cal, "{method}: the wrong model ({wrong} N) should be far worse than {cal} N");
    }
}

#[test]
fn what_am_identify_cannot_read_is_named() {
    let ulog = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/wall3d_px4.ulg");
    let dir = scratch("bad");
    let out = dir.join("p.toml");
    let (code, _, stderr) =
        am(&["identify", "--model", "spatial4", "--input", ulog, "--fit", "base_mass", "--out", out.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(stderr.contains("ULog") && stderr.contains("CSV"), "{stderr}");
    assert!(!out.exists());
    let csv = dir.join("empty.csv");
    std::fs::write(&csv, "t,x\n").unwrap();
    let (code, _, stderr) = am(&[
        "identify",
        "--model",
        "planar4",
        "--input",
        csv.to_str().unwrap(),
        "--fit",
        "base_mass",
        "--window",
        "3-4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(stderr.contains("--window 3-4"), "{stderr}");
}
