//! The C and C++ clients, built with the system compilers against
//! `include/am.h` and `libam.a` alone, with `-Wall -Wextra -Werror`:
//!
//! * `examples/replay.c` and `examples/replay.cpp` replay a simulated log
//!   of the paper's wall study through every method and must reproduce
//!   what `am estimate` computes (the same `sim::replay` the command runs)
//!   bit for bit: t, both force components and sigma_min, NaN where there
//!   is no estimate;
//! * `tests/errors.c` drives every error path and checks that a bad call
//!   changes nothing.
//!
//! A C wrapper that paired inputs with the wrong sample, a status mapped to
//! the wrong code, an output written on error or a header that disagreed
//! with the library fails here.

use std::process::{Command, Stdio};

use crate::common::{capi, compile, scratch};

use estimator::planar4::{Model, Planar4};
use estimator::{EstimatorSettings, Method};

/// (t, fx, fy, sigma_min) rows of a replay's output.
fn parse(text: &str) -> Vec<[f64; 4]> {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,fx,fy,sigma_min"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

fn same_bits(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[test]
fn c_and_cpp_replays_reproduce_am_estimate_bit_for_bit() {
    let dir = scratch("replay");
    let (c, cpp) = (dir.join("replay_c"), dir.join("replay_cpp"));
    compile("cc", "-std=c99", &capi().join("examples/replay.c"), &c);
    compile("c++", "-std=c++17", &capi().join("examples/replay.cpp"), &cpp);

    let source = sim::scenario::Source::load("wall").unwrap();
    let scenario =
        sim::scenario::check::<Planar4, 7, 7, 4, 2>(&source, source.parse().unwrap(), &Default::default()).unwrap();
    let run = sim::simulate::simulate_all(&scenario).unwrap();
    let mut log = Vec::new();
    sim::log::write_csv::<Planar4, 7, 7, 4, 2>(&run, &mut log).unwrap();
    let log_path = dir.join("wall.csv");
    std::fs::write(&log_path, &log).unwrap();

    for method in Method::ALL.into_iter().filter(|&m| m != Method::Smoother) {
        let expected =
            flightlog::replay::replay(Model::with_defaults(), method, &EstimatorSettings::default(), log.as_slice())
                .unwrap()
                .rows;
        for program in [&c, &cpp] {
            let out = Command::new(program)
                .args([method.name(), "10"])
                .stdin(std::fs::File::open(&log_path).unwrap())
                .stderr(Stdio::inherit())
                .output()
                .unwrap();
            assert!(out.status.success(), "{} {}", program.display(), method.name());
            let rows = parse(&String::from_utf8(out.stdout).unwrap());
            assert_eq!(rows.len(), expected.len(), "{}", method.name());
            for (k, (got, want)) in rows.iter().zip(&expected).enumerate() {
                let want = [want.t, want.force[0], want.force[1], want.sigma_min];
                assert!(
                    got.iter().zip(&want).all(|(a, b)| same_bits(*a, *b)),
                    "{} {}: row {k}: {got:?} vs am estimate {want:?}",
                    program.display(),
                    method.name()
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn every_error_path_behaves_as_documented_from_c() {
    let dir = scratch("errors");
    let exe = dir.join("errors");
    compile("cc", "-std=c11", &capi().join("tests/errors.c"), &exe);
    let out = Command::new(&exe).output().unwrap();
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).ok();
}
