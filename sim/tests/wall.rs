//! The paper's findings (section IV-C, Fig. 4), asserted on the shipped
//! `wall` scenario, and the simulator's own promises.
//!
//! Bounds are the measured figures with margin, stated next to each; they
//! are not tuned to pass: where the numbers differ from the paper's wording
//! the README says so.

use estimator::planar4::Planar4;
use estimator::Method;
use sim::scenario::{self, Scenario, Source};
use sim::simulate::{simulate_all, Run};
use sim::summary::{summarize, MethodSummary, Summary};

type Planar4Scenario = Scenario<Planar4, 7, 7, 4, 2>;

fn load(spec: &str) -> Planar4Scenario {
    let source = Source::load(spec).unwrap();
    scenario::check(&source, source.parse().unwrap(), &Default::default()).unwrap()
}

fn from_text(text: &str) -> Result<Planar4Scenario, String> {
    let source = Source { name: "test".into(), origin: "test.toml".into(), text: text.into() };
    scenario::check(&source, source.parse()?, &Default::default())
}

fn wall() -> (Run<7, 7, 4, 2>, Summary) {
    let run = simulate_all(&load("wall")).unwrap();
    let summary = summarize("wall", &run);
    (run, summary)
}

fn method<'a>(s: &'a Summary, name: &str) -> &'a MethodSummary {
    s.methods.iter().find(|m| m.method == name).unwrap()
}

#[test]
fn paper_findings_hold_on_the_wall_scenario() {
    let (run, s) = wall();
    let (st, dy) = (method(&s, "static"), method(&s, "dynamic"));
    // Contact happens (measured: t = 2.445 s) and ends in a steady push
    // (measured: fx = -0.151 N).
    let t_c = s.first_contact.expect("the arm reaches the wall");
    assert!((2.0..3.0).contains(&t_c), "first contact at {t_c}");
    assert!(s.steady_force[0] < -0.05 && s.steady_force[1].abs() < 1e-6, "{:?}", s.steady_force);
    // Steady contact: both estimates within 1 % of the true force
    // (measured: static 0.04 %, dynamic 1e-4 %).
    assert!(st.steady_error_percent < 1.0, "static {}", st.steady_error_percent);
    assert!(dy.steady_error_percent < 1.0, "dynamic {}", dy.steady_error_percent);
    // Free flight: the dynamic estimate stays near zero, the static one
    // does not (measured RMSE: dynamic 2.8 mN, static 1.70 N).
    assert!(dy.rmse[0] < 0.01, "dynamic free-flight RMSE {}", dy.rmse[0]);
    assert!(st.rmse[0] > 0.5, "static free-flight RMSE {}", st.rmse[0]);
    // Impact: the dynamic estimate is closer (measured RMSE over the 0.5 s:
    // dynamic 0.53 N, static 0.93 N; both dominated by the 17.5 N spike
    // that lasts about one sample). Sample by sample it is far closer:
    // median error dynamic 0.2 mN, static 0.41 N.
    assert!(dy.rmse[1] < st.rmse[1], "impact RMSE dynamic {} vs static {}", dy.rmse[1], st.rmse[1]);
    let median_error = |m: usize| {
        let mut e: Vec<f64> = run
            .samples
            .iter()
            .zip(&run.estimates[m])
            .filter(|(smp, _)| smp.t >= t_c && smp.t < t_c + 0.5)
            .map(|(smp, est)| (est.unwrap().force - smp.force).norm())
            .collect();
        e.sort_by(f64::total_cmp);
        e[e.len() / 2]
    };
    let (st_median, dy_median) = (median_error(0), median_error(1));
    assert!(dy_median < 0.01 * st_median, "impact median error dynamic {dy_median} vs static {st_median}");
}

#[test]
fn contact_onset_is_located_by_the_integrator() {
    let (run, s) = wall();
    let t_c = s.first_contact.unwrap();
    // The samples around the event straddle the wall.
    let k = run.samples.iter().position(|smp| smp.t > t_c).unwrap();
    assert!(run.samples[k - 1].penetration < 0.0 && run.samples[k].penetration > 0.0);
    // One onset and no release: the arm stays on the wall.
    assert_eq!(run.switches.len(), 1, "{:?}", run.switches);
    assert!(run.switches[0].2);
    // The force jumps at contact (damping acts at once) and is zero before.
    assert_eq!(run.samples[k - 1].force.norm(), 0.0);
    assert!(run.samples[k].force.norm() > 1.0, "{}", run.samples[k].force);
}

#[test]
fn the_log_has_every_column_and_one_row_per_control_step() {
    let (run, _) = wall();
    let mut buf = Vec::new();
    sim::log::write_csv::<Planar4, 7, 7, 4, 2>(&run, &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "t",
        "x",
        "y",
        "theta",
        "q1",
        "q4",
        "xd",
        "thetad",
        "q4d",
        "x_measured",
        "q4d_measured",
        "u1",
        "u2",
        "tau_t1",
        "tau_t2",
        "u1_actual",
        "tau_t2_actual",
        "fx_true",
        "fy_true",
        "fx_static",
        "fy_static",
        "fx_dynamic",
        "fy_dynamic",
        "x_ee",
        "y_ee",
        "xd_ee",
        "yd_ee",
        "penetration",
        "sigma_min",
    ] {
        assert!(header.contains(&col), "missing column {col}");
    }
    assert_eq!(lines.count(), 10_001, "10 s at 1 kHz, both ends included");
}

#[test]
fn replaying_the_log_reproduces_the_simulators_estimates() {
    let (run, _) = wall();
    let mut buf = Vec::new();
    sim::log::write_csv::<Planar4, 7, 7, 4, 2>(&run, &mut buf).unwrap();
    for (m, method) in Method::ALL.iter().enumerate() {
        let replayed =
            flightlog::replay::replay(load("wall").model, *method, &Default::default(), buf.as_slice()).unwrap();
        assert_eq!(replayed.rows.len(), run.samples.len());
        assert!(replayed.warnings.is_empty(), "{:?}", replayed.warnings);
        for (k, row) in replayed.rows.iter().enumerate() {
            assert_eq!(row.t, run.samples[k].t);
            match run.estimates[m][k] {
                Some(e) => {
                    assert_eq!(e.force, row.force, "{} row {k}: replay must reproduce the run exactly", method.name())
                }
                None => assert!(row.force[0].is_nan()),
            }
        }
    }
}

const CUSTOM: &str = r#"
model = "planar4"
duration = 2.0
control_rate = 500.0
rotor_lag = 0.03
seed = 7
[initial]
q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[reference]
waypoints = [{ t = 0.0, position = [0.0, 0.5] }, { t = 1.0, position = [0.3, 0.5] }]
[tendons]
tension = [1.0, 0.5]
[noise]
q = [0.001, 0.001, 0.002, 0.002, 0.002, 0.002, 0.002]
qd = [0.01, 0.01, 0.02, 0.02, 0.02, 0.02, 0.02]
"#;

#[test]
fn rotor_lag_noise_and_waypoints_behave_as_specified() {
    let sc = from_text(CUSTOM).unwrap();
    assert_eq!(sc.steps(), 1000);
    assert_eq!(sc.reference_at(0.5)[0], 0.0);
    assert_eq!(sc.reference_at(1.5)[0], 0.3);
    let run = simulate_all(&sc).unwrap();
    // Rotor lag: the actual thrust moves towards the previous command by
    // 1 - exp(-dt / tau) per step.
    let decay = (-(1.0 / 500.0) / 0.03_f64).exp();
    for k in 1..run.samples.len() {
        let (prev, now) = (&run.samples[k - 1], &run.samples[k]);
        let expected = prev.u_commanded[0] + (prev.u_actual[0] - prev.u_commanded[0]) * decay;
        assert!((now.u_actual[0] - expected).abs() < 1e-12, "step {k}");
        assert_eq!(now.u_actual[2], now.u_commanded[2], "tendons do not lag");
    }
    assert!(run.samples.iter().any(|s| (s.u_actual[0] - s.u_commanded[0]).abs() > 0.01));
    // Noise reaches only the measurements: the truth is the same as without noise.
    let mut quiet = sc.clone();
    quiet.noise_q = Default::default();
    quiet.noise_v = Default::default();
    let clean = simulate_all(&quiet).unwrap();
    for (a, b) in run.samples.iter().zip(&clean.samples) {
        assert_eq!(a.q, b.q);
    }
    let residual: Vec<f64> = run.samples.iter().map(|s| s.q_measured[2] - s.q[2]).collect();
    let std = (residual.iter().map(|r| r * r).sum::<f64>() / residual.len() as f64).sqrt();
    assert!((std - 0.002).abs() < 0.0003, "noise std {std}");
    // ... and is reproducible from the seed.
    let again = simulate_all(&sc).unwrap();
    assert_eq!(run.samples[500].q_measured, again.samples[500].q_measured);
}

#[test]
fn a_floor_and_a_wall_are_both_felt() {
    // Two planes, each with its own constants: the EE settles on a floor
    // below the base (y = -0.3, normal +y) while pushing a wall at x = 0.25.
    let text = r#"
        model = "planar4"
        duration = 4.0
        control_rate = 1000.0
        [initial]
        q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        [reference]
        position = [0.4, -0.2]
        [tendons]
        tension = [4.0, 0.0]
        [[walls]]
        normal = [0.0, 1.0]
        offset = -0.3
        stiffness = 200.0
        damping = 20.0
        [[walls]]
        normal = [-1.0, 0.0]
        offset = -0.25
        stiffness = 100.0
        damping = 50.0
    "#;
    let run = simulate_all(&from_text(text).unwrap()).unwrap();
    let walls: std::collections::BTreeSet<usize> = run.switches.iter().filter(|s| s.2).map(|s| s.1).collect();
    assert_eq!(walls.len(), 2, "both planes are touched: {:?}", run.switches);
    let last = run.samples.last().unwrap();
    assert!(
        last.force[0] < 0.0 && last.force[1] > 0.0,
        "pushed back by the wall and held up by the floor: {}",
        last.force
    );
}

#[test]
fn a_bad_scenario_names_the_file_key_and_problem() {
    let cases = [
        (
            CUSTOM.replace("duration = 2.0", "duration = -2.0"),
            "test.toml: duration: must be finite and positive, got -2",
        ),
        (
            CUSTOM.replace("q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "q = [0.0, 0.0]"),
            "test.toml: initial.q: expected 7 values",
        ),
        (
            CUSTOM.replace("tension = [1.0, 0.5]", "tension = [1.0, -0.5]"),
            "tendons.tension[1] (tau_t2): must be finite and non-negative",
        ),
        (CUSTOM.replace("seed = 7", "seed = 7\nwals = []"), "unknown field `wals`"),
        (CUSTOM.replace("control_rate = 500.0", "control_rate = 333.3"), "not a whole number of control steps"),
        (
            CUSTOM.replace(
                "[noise]",
                "[[walls]]\nnormal = [2.0, 0.0]\noffset = 1.0\nstiffness = 1.0\ndamping = 1.0\n[noise]",
            ),
            "walls[0].normal: must be a unit vector",
        ),
        (CUSTOM.replace("seed = 7", "seed = 7\n[params]\nbase_mas = 1.0"), "params.base_mas: unknown parameter"),
        (
            CUSTOM.replace("seed = 7", "seed = 7\n[params]\nbase_mass = -1.0"),
            "parameter base_mass = -1 must be positive, in [1e-12, 1e6]",
        ),
        (CUSTOM.replace("[reference]\n", "[reference]\nposition = [1.0, 1.0]\n"), "reference: give exactly one of"),
        (CUSTOM.replace("duration = 2.0\n", ""), "missing field `duration`"),
    ];
    for (text, expected) in cases {
        let err = from_text(&text).unwrap_err();
        assert!(err.contains(expected), "expected {expected:?} in {err:?}");
        assert!(err.starts_with("test.toml"), "{err}");
    }
}

#[test]
fn the_pitch_gains_are_the_closed_form_lqr_of_the_hanging_manipulators_inertia() {
    // For theta'' = tau / I with weights Q = diag(q1, q2), R = r the Riccati
    // equation solves in closed form: K = [sqrt(q1 / r), sqrt(q2 / r + 2 I sqrt(q1 / r))].
    // I is the pitch inertia about the base COM with the arm hanging,
    // computed here by hand from docs/conventions.md: the base rod m_b (2 r_b)^2 / 12
    // plus each link's m l^2 / 12 + m d^2 at its COM distance d. A
    // controller that used the wrong inertia (the base's alone, or M at
    // another configuration), or an LQR solver that drifted, fails this.
    let sc = load("wall");
    let (m_b, r_b, m, l) = (0.5, 0.1, 0.01, 0.1);
    let inertia = m_b * (2.0 * r_b) * (2.0 * r_b) / 12.0
        + (0..4).map(|i| m * l * l / 12.0 + m * (l * (i as f64 + 0.5)).powi(2)).sum::<f64>();
    let sim::control::ControllerSettings::Planar(settings) = &sc.controller else { panic!("wall is planar") };
    let ([q1, q2], r) = (settings.pitch_q, settings.pitch_r);
    let k1 = (q1 / r).sqrt();
    let expected = [k1, (q2 / r + 2.0 * inertia * k1).sqrt()];
    let controller =
        sim::control::PlanarCascade::new(sc.model, settings.clone(), sc.tensions, sc.control_rate).unwrap();
    let k = controller.pitch_gain();
    for i in 0..2 {
        assert!((k[i] - expected[i]).abs() < 1e-9 * expected[i], "gain {i}: {} vs closed form {}", k[i], expected[i]);
    }
}
