//! The estimator API: what it returns for known states, how it pairs
//! samples with inputs, and how it rejects bad input without losing state.

use estimator::nalgebra::{SVector, Vector2, Vector4};
use estimator::planar4::{DynamicEstimator, Model, Params, Planar4, Workspace};
use estimator::spec::FunctionId;
use estimator::{Error, GeneratedModel, Parameters};

type Q = SVector<f64, 7>;

fn hover_thrust(params: &Params) -> f64 {
    let mass = params.base_mass + params.link1_mass + params.link2_mass + params.link3_mass + params.link4_mass;
    mass * params.gravity / 2.0
}

#[test]
fn end_effector_hangs_below_the_base_at_rest() {
    // MODEL.md: the arm hangs straight down at q = 0, EE at base + (0, -4 l).
    let model = Model::with_defaults();
    let mut ws = Workspace::new();
    let mut q = Q::zeros();
    q[0] = 1.5;
    q[1] = 2.0;
    let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
    assert!((x - Vector2::new(1.5, 1.6)).norm() < 1e-15, "{x}");
    // Tilting the base by theta swings the whole arm: x_EE = base + 0.4 (sin, -cos).
    q[2] = 0.3;
    let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
    let expected = Vector2::new(1.5 + 0.4 * 0.3f64.sin(), 2.0 - 0.4 * 0.3f64.cos());
    assert!((x - expected).norm() < 1e-15, "{x} vs {expected}");
    // Bending joint 4 alone by +pi/2 points the last link towards +x.
    q[2] = 0.0;
    q[6] = std::f64::consts::FRAC_PI_2;
    let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
    assert!((x - Vector2::new(1.6, 1.7)).norm() < 1e-15, "{x}");
}

#[test]
fn input_matrix_matches_model_md() {
    // MODEL.md: [-sin th (u1+u2), cos th (u1+u2), r_b (u1-u2), 0...] and
    // r_t (tau1 - tau2) on every joint.
    let model = Model::with_defaults();
    let mut ws = Workspace::new();
    let mut q = Q::zeros();
    q[2] = 0.4;
    let a = estimator::compute_input_matrix(&model, &mut ws, &q).unwrap();
    let u = Vector4::new(1.0, 2.0, 3.0, 0.5);
    let g = a * u;
    let (s, c) = 0.4f64.sin_cos();
    let expected = Q::from_column_slice(&[-s * 3.0, c * 3.0, 0.1 * (1.0 - 2.0), 0.125, 0.125, 0.125, 0.125]);
    assert!((g - expected).norm() < 1e-15, "{g} vs {expected}");
}

#[test]
fn static_estimate_is_zero_in_hover_and_reads_a_push() {
    let model = Model::with_defaults();
    let mut ws = Workspace::new();
    let w = hover_thrust(model.params());
    let e = estimator::static_estimate(&model, &mut ws, &Q::zeros(), &Vector4::new(w, w, 0.0, 0.0)).unwrap();
    assert!(e.force.norm() < 1e-14, "{}", e.force);
    assert_eq!(e.rank, 2);
    // Free-flying base: J_EE = [I, ...], so sigma_min(J_EE^T) >= 1.
    assert!(e.sigma_min() >= 1.0);
    // 1 N less total thrust than hover: balancing it takes an upward EE force.
    let e =
        estimator::static_estimate(&model, &mut ws, &Q::zeros(), &Vector4::new(w - 0.5, w - 0.5, 0.0, 0.0)).unwrap();
    assert!((e.force - Vector2::new(0.0, 1.0)).norm() < 1e-12, "{}", e.force);
}

#[test]
fn dynamic_estimator_pairs_each_acceleration_with_the_input_that_caused_it() {
    // Zero-order hold: the u logged with sample k acts from t_k to t_{k+1}.
    // The estimate at t_k must use (qd_k - qd_{k-1}) / dt with u_{k-1}.
    let model = Model::with_defaults();
    let mut ws = Workspace::new();
    let mut est = DynamicEstimator::new(model);
    let q = Q::from_column_slice(&[0.1, 0.2, 0.05, 0.1, -0.2, 0.3, 0.1]);
    let qd0 = Q::from_column_slice(&[0.3, -0.1, 0.2, 0.5, 0.1, -0.4, 0.2]);
    let qdd = Q::from_column_slice(&[1.0, -2.0, 0.5, 3.0, -1.0, 0.7, 2.0]);
    let (u0, u1) = (Vector4::new(2.0, 3.0, 1.0, 0.0), Vector4::new(4.0, 1.0, 0.0, 2.0));
    let dt = 0.01;
    assert_eq!(est.update(0.0, &q, &qd0, &u0).unwrap(), None);
    let got = *est.update(dt, &q, &(qd0 + qdd * dt), &u1).unwrap().unwrap();
    let with_previous = estimator::dynamic_estimate(&model, &mut ws, &q, &(qd0 + qdd * dt), &qdd, &u0).unwrap();
    let with_current = estimator::dynamic_estimate(&model, &mut ws, &q, &(qd0 + qdd * dt), &qdd, &u1).unwrap();
    assert!((got.force - with_previous.force).norm() < 1e-9 * with_previous.force.norm().max(1.0));
    assert!((got.force - with_current.force).norm() > 1e-3, "the two inputs must give different estimates");
}

#[test]
fn bad_samples_are_rejected_and_lose_nothing() {
    let model = Model::with_defaults();
    let mut est = DynamicEstimator::new(model);
    let q = Q::zeros();
    let u = Vector4::new(2.0, 2.0, 0.0, 0.0);
    est.update(1.0, &q, &Q::zeros(), &u).unwrap();
    // time going backwards, then standing still
    assert_eq!(est.update(0.5, &q, &Q::zeros(), &u), Err(Error::TimeNotIncreasing { previous: 1.0, current: 0.5 }));
    assert_eq!(est.update(1.0, &q, &Q::zeros(), &u), Err(Error::TimeNotIncreasing { previous: 1.0, current: 1.0 }));
    // non-finite input, naming field and index
    let mut bad = Q::zeros();
    bad[4] = f64::INFINITY;
    assert!(matches!(est.update(1.1, &q, &bad, &u), Err(Error::NonFinite { field: "qd", index: 4, .. })));
    assert!(matches!(est.update(f64::NAN, &q, &Q::zeros(), &u), Err(Error::NonFinite { field: "t", .. })));
    // a tendon that pushes
    let pushing = Vector4::new(2.0, 2.0, 0.0, -1.0);
    assert_eq!(
        est.update(1.1, &q, &Q::zeros(), &pushing),
        Err(Error::NegativeTension { input: "tau_t2", index: 3, value: -1.0 })
    );
    // Nothing was lost: the next good sample differentiates against t = 1.0.
    let mut qd = Q::zeros();
    qd[1] = 0.2; // 0.2 m/s gained over 0.1 s: 2 m/s^2 upwards
    let e = est.update(1.1, &q, &qd, &u).unwrap().unwrap();
    let mut ws = Workspace::new();
    let mut qdd = Q::zeros();
    qdd[1] = 2.0;
    let expected = estimator::dynamic_estimate(&model, &mut ws, &q, &qd, &qdd, &u).unwrap();
    assert!((e.force - expected.force).norm() < 1e-12);
}

#[test]
fn reset_forgets_the_previous_sample() {
    let mut est = DynamicEstimator::new(Model::with_defaults());
    let u = Vector4::new(2.0, 2.0, 0.0, 0.0);
    est.update(5.0, &Q::zeros(), &Q::zeros(), &u).unwrap();
    est.reset();
    // After a reset an earlier time is a fresh start, not an error.
    assert_eq!(est.update(0.0, &Q::zeros(), &Q::zeros(), &u), Ok(None));
}

#[test]
fn parameters_are_validated_and_settable_by_name() {
    let mut p = Params::default();
    assert_eq!(p.base_mass, 0.5);
    assert_eq!(Params::specs().len(), Planar4::NP);
    p.set("link3_mass", -0.01).unwrap();
    assert_eq!(
        Model::new(p),
        Err(Error::InvalidParameter { name: "link3_mass", value: -0.01, requirement: "finite and positive" })
    );
    assert_eq!(p.set("no_such_parameter", 1.0), Err(Error::UnknownParameter));
    let mut p = Params::default();
    p.set("joint2_stiffness", 0.0).unwrap();
    assert!(Model::new(p).is_ok(), "zero stiffness is allowed");
    p.gravity = f64::NAN;
    assert!(matches!(Model::new(p), Err(Error::InvalidParameter { name: "gravity", .. })));
    assert_eq!(Model::with_defaults().with_pinv_rcond(1.5), Err(Error::InvalidTolerance { value: 1.5 }));
}

#[test]
fn a_changed_parameter_changes_the_physics_without_regenerating() {
    let heavy = Params { base_mass: 1.0, ..Params::default() };
    let (light, heavy) = (Model::with_defaults(), Model::new(heavy).unwrap());
    let mut ws = Workspace::new();
    let m_light = estimator::compute_mass_matrix(&light, &mut ws, &Q::zeros()).unwrap();
    let m_heavy = estimator::compute_mass_matrix(&heavy, &mut ws, &Q::zeros()).unwrap();
    assert!((m_heavy[(0, 0)] - m_light[(0, 0)] - 0.5).abs() < 1e-15);
}

#[test]
fn compiled_work_sizes_fit_the_manifest() {
    // The Rust work arrays are sized from the manifest (queried from the
    // CasADi Function in Python); the compiled C must not ask for more.
    macro_rules! check {
        ($name:ident, $ty:ty, $nq:literal, $nu:literal, $nf:literal) => {
            for id in FunctionId::ALL {
                let f = <$ty as GeneratedModel<$nq, $nu, $nf>>::function(id);
                let [arg, res, iw, w] = f.compiled_work_sizes();
                assert!(arg <= f.sz_arg && res <= f.sz_res && iw <= f.sz_iw && w <= f.sz_w, "{}", f.symbol);
                assert_eq!(arg, f.input_sizes.len(), "{}", f.symbol);
                assert!(f.symbol.starts_with(stringify!($name)), "{} lacks the model prefix", f.symbol);
            }
        };
    }
    estimator::for_each_model!(check);
}

#[test]
fn a_wrong_buffer_length_is_an_error_not_a_write() {
    let mut ws = Workspace::new();
    let q = [0.0; 7];
    let p = Params::default();
    let mut short = [0.0; 48]; // M is 7 x 7 = 49
    let err = ws.call(FunctionId::MassMatrix, [&q, p.as_slice()], [&mut short]).unwrap_err();
    assert_eq!(err, Error::ArgumentSize { function: "M", argument: 2, expected: 49, got: 48 });
}

#[test]
fn only_model_prefixed_symbols_are_global() {
    // Two models link into one binary only if nothing of CasADi's leaks as
    // a global symbol: every defined global must carry a model prefix.
    let archive = env!("AM_GENERATED_ARCHIVE");
    let out = std::process::Command::new("nm")
        .args(["-g", "--defined-only", archive])
        .output()
        .expect("nm (binutils) is needed for this test");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut globals = 0;
    for line in text.lines() {
        let Some(symbol) = line.split_whitespace().nth(2) else { continue };
        globals += 1;
        assert!(
            estimator::MODEL_NAMES.iter().any(|m| symbol.starts_with(&format!("{m}_"))),
            "global symbol {symbol} carries no model prefix"
        );
    }
    assert!(globals > 0, "nm listed no symbols in {archive}");
}
