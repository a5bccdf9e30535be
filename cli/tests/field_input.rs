//! A careless field user's inputs, through the `am` command: each of these
//! once destroyed a file, wedged a replay or buffered gigabytes.
//!
//! Fails on: `--out` equal to `--input` overwriting the log; `--out -`
//! creating a file named `-`; a device replaced by a regular file; one
//! absurd row (t = 1e308, a position of 1e154 m) failing every row after
//! it, or blamed on the rows after it, or printed as 309 digits; a sparse
//! 2 GB file read whole before an error; an error after blank lines named
//! by the wrong line; one invalid UTF-8 line ending `am terms`; weights that
//! are all zero, or `--samples 0`, accepted.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn am_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_am")).args(args).current_dir(dir).output().expect("am runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("am-field-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const COLUMNS: &str = "t,x,y,theta,q1,q2,q3,q4,xd,yd,thetad,q1d,q2d,q3d,q4d,u1,u2,tau_t1,tau_t2";

/// A planar4 log hovering at 1 kHz, `rows` rows; `edit(k, fields)` may
/// change row k's 19 fields.
fn hover_log(rows: usize, edit: impl Fn(usize, &mut Vec<String>)) -> String {
    let w = (0.5 + 4.0 * 0.01) * 9.81 / 2.0;
    let mut s = format!("{COLUMNS}\n");
    for k in 0..rows {
        let mut f: Vec<String> = vec![format!("{}", k as f64 * 1e-3)];
        f.extend(std::iter::repeat_n("0".to_string(), 14));
        f.extend([format!("{w}"), format!("{w}"), "0.5".into(), "0".into()]);
        edit(k, &mut f);
        s.push_str(&f.join(","));
        s.push('\n');
    }
    s
}

fn estimate(dir: &Path, method: &str, input: &str, out: &str) -> (i32, String, String) {
    am_in(dir, &["estimate", "--model", "planar4", "--method", method, "--input", input, "--out", out])
}

#[test]
fn the_output_never_destroys_the_log_or_a_device() {
    let dir = scratch("out");
    let log = hover_log(50, |_, _| {});
    std::fs::write(dir.join("log.csv"), &log).unwrap();
    let (code, _, stderr) = estimate(&dir, "momentum", "log.csv", "log.csv");
    assert_ne!(code, 0);
    assert!(stderr.contains("refusing to overwrite the log being read"), "{stderr}");
    assert_eq!(std::fs::read_to_string(dir.join("log.csv")).unwrap(), log, "the log is intact");
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(dir.join("log.csv"), dir.join("alias.csv")).unwrap();
        let (code, _, stderr) = estimate(&dir, "momentum", "log.csv", "alias.csv");
        assert_ne!(code, 0, "{stderr}");
        assert_eq!(std::fs::read_to_string(dir.join("log.csv")).unwrap(), log);
    }
    // `-` is standard output, not a file named `-`.
    let (code, stdout, stderr) = estimate(&dir, "static", "log.csv", "-");
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.starts_with("t,fx,fy,sigma_min,resolved\n") && stdout.lines().count() == 51, "{stdout}");
    assert!(!dir.join("-").exists());
    // A device is written in place and stays a device.
    let (code, _, stderr) = estimate(&dir, "static", "log.csv", "/dev/null");
    assert_eq!(code, 0, "{stderr}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn one_absurd_row_is_refused_by_its_line_and_the_rest_is_estimated() {
    let dir = scratch("absurd");
    // Row 5 (line 7) at t = 1e308, row 9 (line 11) 1e154 m away, row 12
    // (line 14) a thrust of 1e308 N, row 20 (line 22) at t = 1e9 (a jump of
    // the clock the next row does not confirm).
    let log = hover_log(40, |k, f| match k {
        5 => f[0] = "1e308".into(),
        9 => f[1] = "1e154".into(),
        12 => f[15] = "1e308".into(),
        20 => f[0] = "1e9".into(),
        _ => {}
    });
    std::fs::write(dir.join("log.csv"), &log).unwrap();
    for method in ["momentum", "kalman", "dynamic", "smoother"] {
        let out = format!("{method}.csv");
        let (code, _, stderr) = estimate(&dir, method, "log.csv", &out);
        assert_eq!(code, 0, "{method}: {stderr}");
        for line in [7, 11, 14, 22] {
            assert!(stderr.contains(&format!("line {line}: ")), "{method}: line {line} named in {stderr}");
        }
        assert!(!stderr.contains("line 8:") && !stderr.contains("000000000000000000"), "{method}: {stderr}");
        let text = std::fs::read_to_string(dir.join(&out)).unwrap();
        let rows: Vec<Vec<f64>> =
            text.lines().skip(1).map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 40, "{method}: one row per input row");
        for (k, row) in rows.iter().enumerate().skip(23) {
            assert!(row[1].is_finite() && row[2].is_finite(), "{method}: row {k} after the bad ones: {row:?}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_sparse_gigabyte_and_a_long_line_are_refused_at_once() {
    let dir = scratch("sparse");
    let file = std::fs::File::create(dir.join("sparse.csv")).unwrap();
    file.set_len(2 << 30).unwrap(); // 2 GiB of zeros, none of it on disk
    let started = Instant::now();
    let (code, _, stderr) = estimate(&dir, "momentum", "sparse.csv", "out.csv");
    assert_ne!(code, 0);
    assert!(stderr.contains("longer than"), "{stderr}");
    assert!(started.elapsed() < Duration::from_secs(10), "took {:?}", started.elapsed());
    assert!(!dir.join("out.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_error_after_blank_lines_and_a_quoted_newline_names_its_line() {
    let dir = scratch("lines");
    // A note column whose second row holds a quoted newline.
    let rows = hover_log(3, |_, _| {});
    let mut log = format!("note,{COLUMNS}\n");
    for (k, row) in rows.lines().skip(1).enumerate() {
        log.push_str(if k == 1 { "\"two\nlines\"," } else { "," });
        log.push_str(row);
        log.push('\n');
    }
    log.push_str("\n\n");
    let more = hover_log(2, |k, f| {
        f[0] = format!("{}", 0.01 + k as f64 * 1e-3);
        if k == 1 {
            f[5] = "oops".into();
        }
    });
    for row in more.lines().skip(1) {
        log.push(',');
        log.push_str(row);
        log.push('\n');
    }
    std::fs::write(dir.join("log.csv"), log.replace('\n', "\r\n")).unwrap();
    // Header line 1, rows on lines 2, 3-4 (the quoted newline) and 5, blank
    // 6-7, rows on 8 and 9: the bad cell is on line 9.
    let (code, _, stderr) = estimate(&dir, "static", "log.csv", "out.csv");
    assert_ne!(code, 0);
    assert!(stderr.contains("line 9, column q2: \"oops\" is not a number"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn am_terms_answers_past_a_line_that_is_not_text() {
    let dir = scratch("terms");
    let good = r#"{"q":[0,0,0,0,0,0,0],"v":[0,0,0,0,0,0,0]}"#;
    let mut input = Vec::new();
    input.extend_from_slice(good.as_bytes());
    input.extend_from_slice(b"\n{\"q\": \xff\xfe}\n");
    input.extend(std::iter::repeat_n(b'x', 3 << 20));
    input.push(b'\n');
    input.extend_from_slice(good.as_bytes());
    input.push(b'\n');
    let mut child = Command::new(env!("CARGO_BIN_EXE_am"))
        .args(["terms", "--model", "planar4"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&input).unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 4, "every line answered: {stdout}");
    assert!(lines[0].starts_with("{\"A\"") && lines[3].starts_with("{\"A\""), "{stdout}");
    assert!(stderr.contains("line 2: not UTF-8") && stderr.contains("line 3: longer than"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn settings_that_mean_nothing_are_refused() {
    let dir = scratch("settings");
    std::fs::write(dir.join("log.csv"), hover_log(10, |_, _| {})).unwrap();
    let (code, _, stderr) = am_in(
        &dir,
        &[
            "estimate",
            "--model",
            "planar4",
            "--method",
            "weighted",
            "--weights",
            "0,0,0,0,0,0,0",
            "--input",
            "log.csv",
            "--out",
            "o.csv",
        ],
    );
    assert_ne!(code, 0);
    assert!(stderr.contains("weights (all zero)"), "{stderr}");
    let (code, stdout, stderr) = am_in(&dir, &["verify", "--samples", "0"]);
    assert_ne!(code, 0);
    assert!(!stdout.contains("checks passed") && stderr.contains("--samples"), "{stdout}{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
