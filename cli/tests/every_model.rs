//! Every generated model flies a short scenario with sensor noise and an
//! accelerometer, writes its log, and `am estimate`'s replay reads that
//! log back through every method: the Kalman filter and the smoother
//! reproduce the simulator's own columns bit for bit, with the
//! accelerometer's columns used when the log has them.
//!
//! Fails on: a model whose log columns the replay cannot find (a manifest
//! name that differs from the log writer's), acc columns written in one
//! order and read in another, a replay that drops the accelerometer or
//! pairs a row's input with the wrong interval (the filter would differ
//! from the simulator's in the last bits or more), a method that cannot
//! be built for a model (planar2's and hexa3's partial tendons, hexa3's
//! six tilted rotors, servo3's servo row, the rigid tool's missing arm), a
//! method a model cannot support that is not refused with its reason.

use estimator::Method;
use estimator::{GeneratedModel, InputKind};
use sim::scenario::{self, Source};

/// A 0.6 s scenario for model `G`: the base flies from rest towards a
/// point near its start, tendons slightly pulled, realistic noise, an
/// ICM-42688-P.
fn scenario_text<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> String {
    let tendons = G::INPUTS.iter().filter(|i| i.kind == InputKind::Tension).count();
    let list = |x: &[f64]| x.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", ");
    let position = if NF == 2 { list(&[0.2, 0.1]) } else { list(&[0.2, 0.1, 0.1]) };
    let (q, v) = am_cli::commands::study::cases::realistic_noise::<G, NQ, NV, NU, NF>();
    let mut q0 = vec![0.0; NQ];
    if let Some(i) = G::QUATERNION {
        q0[i] = 1.0;
    }
    format!(
        "model = \"{}\"\ndescription = \"every-model replay\"\nduration = 0.6\ncontrol_rate = 1000.0\nseed = 7\n\n[initial]\nq = [{}]\n\n[reference]\nposition = [{position}]\n\n\
         [tendons]\ntension = [{}]\n\n[noise]\nq = [{}]\nv = [{}]\naccelerometer_density = {:e}\n\
         accelerometer_bias = [{}]\n",
        G::NAME,
        list(&q0),
        list(&vec![0.5; tendons]),
        list(q.as_slice()),
        list(v.as_slice()),
        estimator::ICM42688P_DENSITY,
        list(&vec![0.05; NF]),
    )
}

fn replays_its_own_log<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let source =
        Source { name: G::NAME.to_string(), origin: "test".to_string(), text: scenario_text::<G, NQ, NV, NU, NF>() };
    let parsed = source.parse().unwrap_or_else(|e| panic!("{}: {e}", G::NAME));
    let sc = scenario::check::<G, NQ, NV, NU, NF>(&source, parsed, &Default::default())
        .unwrap_or_else(|e| panic!("{}: {e}", G::NAME));
    let run = sim::simulate::simulate_all(&sc).unwrap_or_else(|e| panic!("{}: {e}", G::NAME));
    let mut log = Vec::new();
    sim::log::write_csv::<G, NQ, NV, NU, NF>(&run, &mut log).unwrap();
    // The log holds the truth under the model's names and what the
    // estimators saw as `<name>_measured`: replay what they saw.
    let text = String::from_utf8(log).unwrap();
    let (header, body) = text.split_once('\n').unwrap();
    assert!(header.contains("acc_x,acc_y"), "{}: no accelerometer columns in {header}", G::NAME);
    let names: Vec<&str> = G::COORDINATES.iter().chain(G::VELOCITIES.iter()).copied().collect();
    let header: Vec<String> = header
        .split(',')
        .map(|h| match h.strip_suffix("_measured") {
            Some(name) if names.contains(&name) => name.to_string(),
            _ if names.contains(&h) => format!("{h}_truth"),
            _ => h.to_string(),
        })
        .collect();
    let log = format!("{}\n{body}", header.join(","));

    // Each method with the settings the simulator gave it.
    let arm_rows = G::ESTIMATE_ROWS[G::BASE_VELOCITIES..].iter().any(|&row| row);
    for (m, spec) in run.estimators.iter().enumerate() {
        if spec.method == Method::ArmOnly && !arm_rows {
            // A rigid tool or an arm of servos: refused by both, with a reason.
            let error = flightlog::replay::replay(sc.model, spec.method, &spec.settings, log.as_bytes()).unwrap_err();
            assert!(format!("{error:?}").contains("not available"), "{}: {error:?}", G::NAME);
            assert!(run.notes.iter().any(|n| n.contains("arm-only")), "{}: {:?}", G::NAME, run.notes);
            continue;
        }
        let replayed = flightlog::replay::replay(sc.model, spec.method, &spec.settings, log.as_bytes())
            .unwrap_or_else(|e| panic!("{} {}: {e:?}", G::NAME, spec.method.name()));
        assert_eq!(replayed.rows.len(), run.samples.len(), "{} {}", G::NAME, spec.method.name());
        if !spec.method.is_kalman() {
            continue;
        }
        let mut compared = 0;
        for (row, simulated) in replayed.rows.iter().zip(&run.estimates[m]) {
            let Some(e) = simulated else { continue };
            for k in 0..NF {
                assert_eq!(
                    row.force[k].to_bits(),
                    e.force[k].to_bits(),
                    "{} {} at t = {}: replay {} against simulation {}",
                    G::NAME,
                    spec.method.name(),
                    row.t,
                    row.force[k],
                    e.force[k]
                );
            }
            compared += 1;
        }
        assert!(compared > 500, "{} {}: only {compared} estimates", G::NAME, spec.method.name());
    }
    assert!(Method::ALL.iter().all(|m| run.estimators.iter().any(|s| s.method == *m)));
}

#[test]
fn every_model_simulates_and_replays_through_the_kalman_filter_and_the_smoother() {
    macro_rules! check {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            replays_its_own_log::<$ty, $nq, $nv, $nu, $nf>();
        };
    }
    estimator::for_each_model!(check);
}
