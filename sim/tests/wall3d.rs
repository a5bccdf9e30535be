//! The paper's findings on the spatial wall study (`wall3d`, docs/conventions.md),
//! the friction it adds, the 3-D controller in free flight and the spatial
//! scenario file's errors.
//!
//! Bounds are the measured figures with the margin stated next to each.

use estimator::spatial4::Spatial4;
use sim::scenario::{self, Scenario, Source};
use sim::simulate::{simulate_all, Run};
use sim::summary::{summarize, MethodSummary, Summary};

type Spatial4Scenario = Scenario<Spatial4, 15, 14, 8, 3>;
type Spatial4Run = Run<15, 14, 8, 3>;

fn from_text(text: &str) -> Result<Spatial4Scenario, String> {
    let source = Source { name: "test".into(), origin: "test.toml".into(), text: text.into() };
    scenario::check(&source, source.parse()?, &Default::default())
}

fn wall3d_text() -> String {
    Source::load("wall3d").unwrap().text
}

fn without_friction() -> String {
    let text = wall3d_text();
    assert!(text.contains("friction = 0.3"));
    text.replace("friction = 0.3", "friction = 0.0")
}

fn method<'a>(s: &'a Summary, name: &str) -> &'a MethodSummary {
    s.methods.iter().find(|m| m.method == name).unwrap()
}

fn run(text: &str) -> (Spatial4Run, Summary) {
    let run = simulate_all(&from_text(text).unwrap()).unwrap();
    let summary = summarize("wall3d", &run);
    (run, summary)
}

/// Tilt (angle of body z from world z) and |yaw| [deg] of a sample's attitude.
fn tilt_and_yaw(q: &estimator::nalgebra::SVector<f64, 15>) -> (f64, f64) {
    let (w, x, y, z) = (q[3], q[4], q[5], q[6]);
    let r33 = 1.0 - 2.0 * (x * x + y * y);
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    (r33.clamp(-1.0, 1.0).acos().to_degrees(), yaw.abs().to_degrees())
}

#[test]
fn paper_findings_hold_on_the_wall3d_scenario_without_friction() {
    // Fails on: a wrong sign or frame in the spatial J_EE, the gyroscopic
    // or quaternion-rate terms missing from the dynamic estimate, a wrong
    // contact normal in 3-D.
    let (run, s) = run(&without_friction());
    let (st, dy) = (method(&s, "static"), method(&s, "dynamic"));
    // Contact happens (measured: t = 2.615 s) and ends in a steady push
    // along the wall normal (measured: fx = -0.1508 N, nothing tangential).
    let t_c = s.first_contact.expect("the arm reaches the wall");
    assert!((2.0..3.5).contains(&t_c), "first contact at {t_c}");
    assert!(s.steady_force[0] < -0.05, "{:?}", s.steady_force);
    assert!(s.steady_force[1].abs() < 1e-9 && s.steady_force[2].abs() < 1e-9, "{:?}", s.steady_force);
    // Steady contact: both estimates within 1 % of the true force, the
    // paper's claim (measured: static 0.15 %, dynamic 1.3e-4 %).
    assert!(st.steady_error_percent < 1.0, "static {}", st.steady_error_percent);
    assert!(dy.steady_error_percent < 1.0, "dynamic {}", dy.steady_error_percent);
    // Free flight: the dynamic estimate stays near zero, the static one
    // does not (measured RMSE: dynamic 3.8 mN, static 3.2 N).
    assert!(dy.rmse[0] < 0.01, "dynamic free-flight RMSE {}", dy.rmse[0]);
    assert!(st.rmse[0] > 0.5, "static free-flight RMSE {}", st.rmse[0]);
    // Impact: the dynamic estimate is ahead (measured RMSE over 0.5 s:
    // dynamic 0.16 N, static 0.65 N; median error 0.21 mN vs 0.42 N).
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
fn friction_shows_in_the_tangential_components_of_the_estimates() {
    // Fails on: friction not applied (or applied along the normal), its
    // sign, or estimates blind to forces along the wall (a J_EE that lost
    // its y or z rows).
    let (rough, _) = run(&wall3d_text());
    let (smooth, _) = run(&without_friction());
    let t_c = rough.first_contact().unwrap();
    // RMS over the contact after the 50 ms impact of the true tangential
    // force (y, z) and of each method's error in it.
    let tangential_rms = |r: &Spatial4Run, m: usize| {
        let (mut truth, mut error, mut n) = (0.0, 0.0, 0.0);
        for k in 0..r.samples.len() {
            let Some(e) = r.estimates[m][k] else { continue };
            if r.samples[k].t < t_c + 0.05 {
                continue;
            }
            let f_t = r.samples[k].force.fixed_rows::<2>(1).into_owned();
            truth += f_t.norm_squared();
            error += (e.force.fixed_rows::<2>(1) - f_t).norm_squared();
            n += 1.0;
        }
        ((truth / n).sqrt(), (error / n).sqrt())
    };
    // With mu = 0.3 the EE slides along the wall while the base settles:
    // a tangential force of 41 mN RMS (measured); without, none at all.
    let (rough_truth, _) = tangential_rms(&rough, 0);
    let (smooth_truth, _) = tangential_rms(&smooth, 0);
    assert!(rough_truth > 0.02, "tangential force with friction {rough_truth}");
    assert_eq!(smooth_truth, 0.0);
    for (m, spec) in rough.estimators.iter().enumerate() {
        let name = spec.method.name();
        let (_, error) = tangential_rms(&rough, m);
        let (_, smooth_error) = tangential_rms(&smooth, m);
        // Measured error / tangential RMS: dynamic 0.18 %, arm-only
        // 0.014 %, weighted 0.19 %, filtered 5.3 % and momentum 5.5 % (their
        // 10 Hz lag), Kalman 10.4 % (its 0.05 N/sqrt(s) force model is
        // slower still), smoother 1.2 % (before its force walk was halved),
        // fixed-lag 8.1 %; static 52 % (it ignores the sliding arm's
        // dynamics).
        let bound = match name {
            "static" => continue,
            "dynamic-filtered" | "momentum" => 0.1,
            "kalman" | "smoother" | "fixed-lag" => 0.25,
            _ => 0.01,
        };
        assert!(error < bound * rough_truth, "{name}: tangential error {error} vs force {rough_truth}");
        // And no tangential force read where there is none (measured at
        // most 0.24 mN, momentum; the Kalman filter, whose slow force model
        // trails the slide, 1.7 mN).
        let quiet = if spec.method.is_kalman() { 5e-3 } else { 1e-3 };
        assert!(smooth_error < quiet, "{name}: tangential reading {smooth_error} without friction");
    }
}

#[test]
fn the_smoothers_do_not_carry_the_contact_back_across_the_impact() {
    // Fails on: a backward pass that smooths across a detected jump (the
    // steady force carried back over the 30 ms decay after the spike:
    // impact RMSE 0.57 N against the filter's 0.29 N before the break was
    // made), a fixed-lag smoother that does not break where the offline
    // one does. Measured: impact RMSE kalman 0.290 N, smoother 0.253 N,
    // fixed-lag 0.251 N; free flight 6.6, 3.6 and 4.0 mN.
    let (_, s) = run(&wall3d_text());
    let kalman = method(&s, "kalman");
    for name in ["smoother", "fixed-lag"] {
        let m = method(&s, name);
        assert!(m.rmse[1] <= kalman.rmse[1], "{name}: impact RMSE {} vs the filter's {}", m.rmse[1], kalman.rmse[1]);
        assert!(m.rmse[0] <= kalman.rmse[0], "{name}: free flight {} vs the filter's {}", m.rmse[0], kalman.rmse[0]);
    }
}

#[test]
fn the_controller_keeps_tilt_yaw_and_altitude_bounded_on_the_way_to_the_wall() {
    // Fails on: a broken tilt clamp, yaw left uncontrolled, or altitude
    // lost while the thrust tilts (the collective thrust not divided by
    // the tilt's cosine).
    let (run, s) = run(&wall3d_text());
    let t_c = s.first_contact.unwrap();
    let (mut tilt, mut yaw, mut altitude) = (0.0f64, 0.0f64, 0.0f64);
    for smp in run.samples.iter().filter(|smp| smp.t < t_c) {
        let (t, y) = tilt_and_yaw(&smp.q);
        (tilt, yaw) = (tilt.max(t), yaw.max(y));
        if smp.t > 1.5 {
            altitude = altitude.max((smp.q[2] - 1.0).abs());
        }
    }
    // Measured: tilt 60.2 deg (the 60 deg clamp on the desired attitude,
    // tracked within 0.25 deg), yaw 12.3 deg (yaw is the allocation's last
    // priority while the thrust saturates in the 3 m dash), altitude within
    // 4.1 cm of the reference once climbed.
    assert!(tilt < 61.0, "tilt {tilt} deg");
    assert!(yaw < 15.0, "yaw {yaw} deg");
    assert!(altitude < 0.05, "altitude error {altitude} m");
}

const HOVER_AND_STEP: &str = r#"
model = "spatial4"
duration = 8.0
control_rate = 1000.0
[initial]
q = [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[reference]
waypoints = [{ t = 0.0, position = [0.0, 0.0, 1.0] }, { t = 2.0, position = [0.5, -0.3, 1.2] }]
yaw = 0.0
[tendons]
tension = [4.0, 0.0, 0.0, 0.0]
"#;

#[test]
fn the_controller_holds_attitude_and_altitude_in_hover_and_after_a_step() {
    // Fails on: gains from the wrong inertia (oscillation), a sign error in
    // the attitude error on SO(3), a lost gravity feed-forward (sag), a yaw
    // coupling through the allocation.
    let run = simulate_all(&from_text(HOVER_AND_STEP).unwrap()).unwrap();
    let worst = |from: f64, to: f64, target: [f64; 3]| {
        let mut w = [0.0f64; 4];
        for smp in run.samples.iter().filter(|s| s.t >= from && s.t < to) {
            let (tilt, yaw) = tilt_and_yaw(&smp.q);
            let xy = (smp.q[0] - target[0]).hypot(smp.q[1] - target[1]);
            w = [w[0].max(tilt), w[1].max(yaw), w[2].max((smp.q[2] - target[2]).abs()), w[3].max(xy)];
        }
        w
    };
    // Hover from 0.5 s (measured: tilt 0.054 deg, yaw 1e-15 deg, altitude
    // 0.79 mm, position 3.2 mm: the curled arm moves the centre of mass).
    let [tilt, yaw, z, xy] = worst(0.5, 2.0, [0.0, 0.0, 1.0]);
    assert!(tilt < 0.2 && yaw < 0.01 && z < 3e-3 && xy < 0.01, "hover: {tilt} deg, {yaw} deg, {z} m, {xy} m");
    // 4 s after a step of (0.5, -0.3, 0.2) m (measured: tilt 0.23 deg, yaw
    // 0.0023 deg, altitude 0.047 mm, position 1.4 cm: the lateral loop is
    // a PD, the conventions', without integral action).
    let [tilt, yaw, z, xy] = worst(6.0, 8.0, [0.5, -0.3, 1.2]);
    assert!(tilt < 0.5 && yaw < 0.05 && z < 1e-3 && xy < 0.03, "after the step: {tilt} deg, {yaw} deg, {z} m, {xy} m");
}

#[test]
fn a_bad_spatial_scenario_names_the_key() {
    let text = wall3d_text();
    let q0 = "q = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]";
    assert!(text.contains(q0));
    let cases = [
        (text.replace(q0, "q = [0.0, 0.0, 0.0, 1.0]"), "initial.q: expected 15 values"),
        (text.replace(q0, &q0.replace("1.0, 0.0, 0.0, 0.0, 0.0", "2.0, 0.0, 0.0, 0.0, 0.0")), "initial.q"),
        (text.replace("friction = 0.3", "friction = -0.3"), "walls[0].friction"),
        (text.replace("position = [3.0, 0.5, 1.0]", "position = [3.0, 0.5]"), "reference"),
        (text.replace("yaw = 0.0 ", "yaw = nan "), "reference.yaw"),
        (text.replace("seed = 1 ", "seed = 1\n[controller]\ntilt_limit_deg = 95.0\n"), "controller.tilt_limit_deg"),
        (
            text.replace("seed = 1 ", "seed = 1\n[controller]\npitch_q = [1.0, 1.0]\n"),
            "controller: unknown field `pitch_q`",
        ),
    ];
    for (text, expected) in cases {
        let err = from_text(&text).unwrap_err();
        assert!(err.contains(expected), "expected {expected:?} in {err:?}");
        assert!(err.starts_with("test.toml"), "{err}");
    }
}
