//! `am verify` and `am terms` as a user calls them.

use std::io::Write;
use std::process::{Command, Stdio};

fn am(args: &[&str], stdin: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_am"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("am runs");
    child.stdin.take().unwrap().write_all(stdin.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn verify_passes_for_every_model_and_prints_the_table() {
    let (code, out, _) = am(&["verify", "--samples", "10"], "");
    assert_eq!(code, 0, "{out}");
    for model in estimator::MODEL_NAMES {
        assert!(out.contains(&format!("model {model}: 10 random states")), "{out}");
    }
    for column in ["term", "reference", "max abs", "max rel", "tolerance", "verdict"] {
        assert!(out.contains(column), "missing column {column}");
    }
    assert!(!out.contains("FAIL"));
}

#[test]
fn verify_rejects_an_unknown_model() {
    let (code, _, err) = am(&["verify", "--model", "planar9"], "");
    assert_ne!(code, 0);
    assert!(err.contains("planar4"), "the message lists the known models: {err}");
}

#[test]
fn terms_answers_every_line_and_names_the_bad_ones() {
    let zero = "[0, 0, 0, 0, 0, 0, 0]";
    let input = format!(
        "{{\"q\": {zero}, \"qd\": {zero}}}\n\
         {{\"q\": [0, 0], \"qd\": {zero}}}\n\
         not json\n\
         \n\
         {{\"q\": {zero}, \"qd\": {zero}, \"params\": {{\"base_mass\": 1.0}}}}\n\
         {{\"q\": {zero}, \"qd\": {zero}, \"params\": {{\"bass_mass\": 1.0}}}}\n"
    );
    let (code, out, err) = am(&["terms", "--model", "planar4"], &input);
    assert_eq!(code, 1, "some lines failed: exit status 1");
    let lines: Vec<serde_json::Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 5, "one answer per non-blank line");
    for key in ["M", "C", "coriolis", "G", "K", "D", "A", "J_EE", "x_EE", "T", "V_gravity", "V_spring"] {
        assert!(lines[0].get(key).is_some(), "missing {key}");
    }
    // docs/conventions.md: the arm hangs 4 x 0.1 m below the base at q = 0
    let x = &lines[0]["x_EE"];
    assert!((x[0].as_f64().unwrap()).abs() < 1e-15 && (x[1].as_f64().unwrap() + 0.4).abs() < 1e-15);
    // matrices are row-major nested lists: J_EE is 2 rows of 7
    assert_eq!(lines[0]["J_EE"].as_array().unwrap().len(), 2);
    assert_eq!(lines[0]["J_EE"][0].as_array().unwrap().len(), 7);
    assert_eq!(lines[1]["line"], 2);
    assert!(lines[1]["error"].as_str().unwrap().contains("has 2 elements"));
    assert_eq!(lines[2]["line"], 3);
    // a parameter override changes the physics
    assert_eq!(lines[3]["M"][0][0].as_f64().unwrap(), lines[0]["M"][0][0].as_f64().unwrap() + 0.5);
    assert_eq!(lines[4]["line"], 6);
    assert!(lines[4]["error"].as_str().unwrap().contains("unknown parameter \"bass_mass\""));
    assert!(err.contains("line 2:") && err.contains("line 3:") && err.contains("line 6:"), "{err}");
}
