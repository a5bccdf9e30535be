//! The estimator API: what it returns for known states, how it pairs
//! samples with inputs, how it treats a spatial model's quaternion, and how
//! it rejects bad input without losing state.

use estimator::nalgebra::{SVector, Vector2, Vector3, Vector4};
use estimator::planar4::{DynamicEstimator, Model, Params, Planar4, Workspace};
use estimator::spec::FunctionId;
use estimator::{spatial4, Error, ForceEstimator, GeneratedModel, Parameters};

type Q = SVector<f64, 7>;
type Q15 = SVector<f64, 15>;
type V14 = SVector<f64, 14>;

fn hover_thrust(params: &Params) -> f64 {
    let mass = params.base_mass + params.link1_mass + params.link2_mass + params.link3_mass + params.link4_mass;
    mass * params.gravity / 2.0
}

/// spatial4 at rest with the identity attitude.
fn spatial_rest() -> Q15 {
    let mut q = Q15::zeros();
    q[3] = 1.0;
    q
}

#[test]
fn end_effector_hangs_below_the_base_at_rest() {
    // docs/conventions.md: the arm hangs straight down at q = 0, EE at base + (0, -4 l).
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
fn spatial_arm_hangs_along_minus_z_and_bends_as_model_md_says() {
    // docs/conventions.md: R_i = R_{i-1} Rx(a_i) Ry(b_i), link i along -R_i e_z.
    let model = spatial4::Model::with_defaults();
    let mut ws = spatial4::Workspace::new();
    let mut q = spatial_rest();
    q[0] = 1.0;
    let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
    assert!((x - Vector3::new(1.0, 0.0, -0.4)).norm() < 1e-15, "{x}");
    // b4 = +pi/2 turns the last link about y: -z becomes -x.
    q[14] = std::f64::consts::FRAC_PI_2;
    let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
    assert!((x - Vector3::new(0.9, 0.0, -0.3)).norm() < 1e-15, "{x}");
    // a1 = +pi/2 turns the whole arm about x: -z becomes +y.
    let mut q = spatial_rest();
    q[7] = std::f64::consts::FRAC_PI_2;
    let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
    assert!((x - Vector3::new(0.0, 0.4, 0.0)).norm() < 1e-15, "{x}");
    // A roll of the base by pi/2 about x swings the hanging arm to +y.
    let mut q = spatial_rest();
    let (c, s) = (std::f64::consts::FRAC_PI_4.cos(), std::f64::consts::FRAC_PI_4.sin());
    (q[3], q[4]) = (c, s);
    let x = estimator::compute_ee_position(&model, &mut ws, &q).unwrap();
    assert!((x - Vector3::new(0.0, 0.4, 0.0)).norm() < 1e-15, "{x}");
}

#[test]
fn input_matrix_matches_model_md() {
    // docs/conventions.md: [-sin th (u1+u2), cos th (u1+u2), r_b (u1-u2), 0...] and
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
fn spatial_input_matrix_matches_model_md() {
    // Level base: thrusts push along world z, their moments about the COM
    // are r_i x (0, 0, u_i) in the body frame plus the reaction torques
    // s_i c_tau u_i about z; tendon j acts on a_i with +r_t sin(alpha_j) and
    // on b_i with -r_t cos(alpha_j).
    let model = spatial4::Model::with_defaults();
    let mut ws = spatial4::Workspace::new();
    let a = estimator::compute_input_matrix(&model, &mut ws, &spatial_rest()).unwrap();
    let d = 0.1 * std::f64::consts::FRAC_1_SQRT_2;
    let positions = [(d, d), (-d, d), (-d, -d), (d, -d)];
    let spin = [1.0, -1.0, 1.0, -1.0];
    for i in 0..4 {
        let (x, y) = positions[i];
        let expected = [0.0, 0.0, 1.0, y, -x, 0.01 * spin[i]];
        for (row, e) in expected.iter().enumerate() {
            assert!((a[(row, i)] - e).abs() < 1e-15, "rotor {i}, row {row}: {} vs {e}", a[(row, i)]);
        }
        assert!(a.view((6, i), (8, 1)).norm() < 1e-15, "a rotor exerts no joint torque");
    }
    for j in 0..4 {
        let alpha = std::f64::consts::FRAC_PI_2 * j as f64;
        for link in 0..4 {
            let (ra, rb) = (a[(6 + 2 * link, 4 + j)], a[(7 + 2 * link, 4 + j)]);
            assert!((ra - 0.05 * alpha.sin()).abs() < 1e-15 && (rb + 0.05 * alpha.cos()).abs() < 1e-15, "tendon {j}");
        }
        assert!(a.view((0, 4 + j), (6, 1)).norm() < 1e-15, "a tendon exerts no force on the base");
    }
}

#[test]
fn the_quaternion_sign_does_not_matter_and_its_norm_is_checked() {
    let model = spatial4::Model::with_defaults();
    let mut ws = spatial4::Workspace::new();
    let mut q = Q15::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
    let quat = Vector4::new(0.8, 0.1, -0.4, 0.3).normalize();
    for k in 0..4 {
        q[3 + k] = quat[k];
    }
    let mut flipped = q;
    for k in 3..7 {
        flipped[k] = -q[k];
    }
    let v = V14::from_fn(|i, _| 0.3 * (i as f64).cos());
    let u = SVector::<f64, 8>::from_fn(|i, _| if i < 4 { 1.5 } else { 0.5 * i as f64 });
    let m = estimator::compute_mass_matrix(&model, &mut ws, &q).unwrap();
    let m_flipped = estimator::compute_mass_matrix(&model, &mut ws, &flipped).unwrap();
    assert!((m - m_flipped).abs().max() < 1e-14);
    let vd = V14::from_fn(|i, _| 0.5 - 0.1 * i as f64);
    let e = estimator::dynamic_estimate(&model, &mut ws, &q, &v, &vd, &u).unwrap();
    let e_flipped = estimator::dynamic_estimate(&model, &mut ws, &flipped, &v, &vd, &u).unwrap();
    assert!((e.force - e_flipped.force).norm() < 1e-12 * e.force.norm().max(1.0));
    // Off by 0.5e-3: normalised, same answer; off by 2e-3: an error naming q.
    let mut scaled = q;
    for k in 3..7 {
        scaled[k] *= 1.0005;
    }
    let e_scaled = estimator::dynamic_estimate(&model, &mut ws, &scaled, &v, &vd, &u).unwrap();
    assert!((e.force - e_scaled.force).norm() < 1e-12 * e.force.norm().max(1.0));
    for k in 3..7 {
        scaled[k] = q[k] * 1.002;
    }
    let err = estimator::dynamic_estimate(&model, &mut ws, &scaled, &v, &vd, &u).unwrap_err();
    assert!(matches!(err, Error::QuaternionNotUnit { field: "q", norm } if (norm - 1.002).abs() < 1e-12), "{err:?}");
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
    // The estimate at t_k must use (v_k - v_{k-1}) / dt with u_{k-1}.
    let model = Model::with_defaults();
    let mut ws = Workspace::new();
    let mut est = DynamicEstimator::new(model);
    let q = Q::from_column_slice(&[0.1, 0.2, 0.05, 0.1, -0.2, 0.3, 0.1]);
    let v0 = Q::from_column_slice(&[0.3, -0.1, 0.2, 0.5, 0.1, -0.4, 0.2]);
    let vd = Q::from_column_slice(&[1.0, -2.0, 0.5, 3.0, -1.0, 0.7, 2.0]);
    let (u0, u1) = (Vector4::new(2.0, 3.0, 1.0, 0.0), Vector4::new(4.0, 1.0, 0.0, 2.0));
    let dt = 0.01;
    assert_eq!(est.update(0.0, &q, &v0, &u0).unwrap(), None);
    let got = *est.update(dt, &q, &(v0 + vd * dt), &u1).unwrap().unwrap();
    let with_previous = estimator::dynamic_estimate(&model, &mut ws, &q, &(v0 + vd * dt), &vd, &u0).unwrap();
    let with_current = estimator::dynamic_estimate(&model, &mut ws, &q, &(v0 + vd * dt), &vd, &u1).unwrap();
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
    assert!(matches!(est.update(1.1, &q, &bad, &u), Err(Error::NonFinite { field: "v", index: 4, .. })));
    assert!(matches!(est.update(f64::NAN, &q, &Q::zeros(), &u), Err(Error::NonFinite { field: "t", .. })));
    // a tendon that pushes
    let pushing = Vector4::new(2.0, 2.0, 0.0, -1.0);
    assert_eq!(
        est.update(1.1, &q, &Q::zeros(), &pushing),
        Err(Error::NegativeTension { input: "tau_t2", index: 3, value: -1.0 })
    );
    // Nothing was lost: the next good sample differentiates against t = 1.0.
    let mut v = Q::zeros();
    v[1] = 0.2; // 0.2 m/s gained over 0.1 s: 2 m/s^2 upwards
    let e = est.update(1.1, &q, &v, &u).unwrap().unwrap();
    let mut ws = Workspace::new();
    let mut vd = Q::zeros();
    vd[1] = 2.0;
    let expected = estimator::dynamic_estimate(&model, &mut ws, &q, &v, &vd, &u).unwrap();
    assert!((e.force - expected.force).norm() < 1e-12);
}

#[test]
fn a_jittered_interval_is_rejected_and_a_gap_restarts_the_differencing() {
    // A 1 kHz log; one sample arrives 0.1 ms after the previous one, which
    // would turn speed noise into an acceleration ten times larger.
    let model = Model::with_defaults();
    let mut est = DynamicEstimator::new(model);
    let u = Vector4::new(2.7, 2.7, 0.0, 0.0);
    let noisy = |k: usize| Q::from_fn(|i, _| 1e-3 * ((k * 7 + i) as f64).sin());
    for k in 0..20 {
        est.update(k as f64 * 1e-3, &Q::zeros(), &noisy(k), &u).unwrap();
    }
    let before = est.clone();
    let err = est.update(0.0191, &Q::zeros(), &noisy(99), &u).unwrap_err();
    assert!(
        matches!(err, Error::IrregularInterval { dt, median } if (dt - 1e-4).abs() < 1e-12 && (median - 1e-3).abs() < 1e-12),
        "{err:?}"
    );
    assert!(err.to_string().contains("dt = "), "the message names the caller's dt: {err}");
    // Unchanged: the next regular sample gives what it would have without the bad one.
    let mut reference = before;
    let a = *est.update(0.020, &Q::zeros(), &noisy(20), &u).unwrap().unwrap();
    let b = *reference.update(0.020, &Q::zeros(), &noisy(20), &u).unwrap().unwrap();
    assert_eq!(a, b);
    // A 50 ms hole in the log: no estimate across it, differencing restarts.
    assert_eq!(est.update(0.070, &Q::zeros(), &noisy(21), &u).unwrap(), None);
    assert_eq!(est.restarts(), 1);
    assert!(est.update(0.071, &Q::zeros(), &noisy(22), &u).unwrap().is_some());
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
        Err(Error::InvalidParameter { name: "link3_mass", value: -0.01, requirement: "positive, in [1e-12, 1e6]" })
    );
    // Finite but absurd parameters are refused too (a denormal mass, a
    // length of 1e153 m make the generated code's results non-finite).
    for (name, value) in [("base_mass", 5e-324), ("link1_length", 1e153), ("link1_com_y", -1e7)] {
        let mut p = Params::default();
        p.set(name, value).unwrap();
        assert!(matches!(Model::new(p), Err(Error::InvalidParameter { .. })), "{name} = {value}");
    }
    assert_eq!(p.set("no_such_parameter", 1.0), Err(Error::UnknownParameter));
    let mut p = Params::default();
    p.set("joint2_stiffness", 0.0).unwrap();
    assert!(Model::new(p).is_ok(), "zero stiffness is allowed");
    p.gravity = f64::NAN;
    assert!(matches!(Model::new(p), Err(Error::InvalidParameter { name: "gravity", .. })));
    assert_eq!(Model::with_defaults().with_pinv_rcond(1.5), Err(Error::InvalidTolerance { value: 1.5 }));
}

#[test]
fn a_non_physical_inertia_is_refused() {
    // Each moment must be at most the sum of the other two: a rod's
    // (m l^2/12, m l^2/12, 0) is the limit; more about z is no rigid body.
    let mut p = spatial4::Params::default();
    p.link2_inertia_zz = 2.0 * p.link2_inertia_xx + 1e-9;
    assert_eq!(spatial4::Model::new(p), Err(Error::NonPhysicalInertia { parameter: "link2_inertia_zz" }));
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
fn set_parameters_keeps_the_state_and_is_validated() {
    // A heavier payload on the last link halfway through a log: the dynamic
    // estimator keeps its previous sample, so the next update still has an
    // acceleration; bad parameters are refused and change nothing.
    let model = Model::with_defaults();
    let mut est = DynamicEstimator::new(model);
    let u = Vector4::new(2.7, 2.7, 1.0, 0.0);
    est.update(0.0, &Q::zeros(), &Q::zeros(), &u).unwrap();
    let mut heavier = *model.params();
    heavier.link4_mass *= 1.5;
    ForceEstimator::set_parameters(&mut est, heavier.as_slice()).unwrap();
    assert_eq!(est.model().params().link4_mass, heavier.link4_mass);
    assert!(est.update(1e-3, &Q::zeros(), &Q::zeros(), &u).unwrap().is_some());
    let mut bad = heavier;
    bad.base_mass = -1.0;
    assert!(matches!(
        ForceEstimator::set_parameters(&mut est, bad.as_slice()),
        Err(Error::InvalidParameter { name: "base_mass", .. })
    ));
    assert!(matches!(ForceEstimator::set_parameters(&mut est, &[1.0; 3]), Err(Error::ArgumentSize { got: 3, .. })));
    assert_eq!(est.model().params().base_mass, heavier.base_mass);
}

#[test]
fn compiled_work_sizes_fit_the_manifest() {
    // The Rust work arrays are sized from the manifest (queried from the
    // CasADi Function in Python); the compiled C must not ask for more.
    macro_rules! check {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            for id in FunctionId::ALL {
                let f = <$ty as GeneratedModel<$nq, $nv, $nu, $nf>>::function(id);
                let [arg, res, iw, w] = f.compiled_work_sizes();
                assert!(arg <= f.sz_arg && res <= f.sz_res && iw <= f.sz_iw && w <= f.sz_w, "{}", f.symbol);
                assert_eq!(arg, f.input_sizes.len(), "{}", f.symbol);
                assert!(
                    f.symbol.starts_with(concat!("am_", stringify!($name), "_")),
                    "{} lacks the model prefix",
                    f.symbol
                );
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

/// The function-level symbols CasADi's code generator exports besides the
/// function itself (its C API: memory, sparsity and name queries).
const CASADI_API: &[&str] = &[
    "",
    "_work",
    "_work_bytes",
    "_incref",
    "_decref",
    "_checkout",
    "_release",
    "_alloc_mem",
    "_init_mem",
    "_free_mem",
    "_n_in",
    "_n_out",
    "_name_in",
    "_name_out",
    "_sparsity_in",
    "_sparsity_out",
    "_default_in",
];

#[test]
fn only_the_models_functions_are_global_symbols() {
    // All models link into one binary, beside other code a flight stack
    // links (its own CasADi output among it), and CasADi's runtime helpers
    // (casadi_sq, casadi_fmax, ...) must not leak as global symbols: the
    // generator gives them internal linkage. Every defined global must be a
    // generated function or its CasADi API, named am_<model>_...
    let archive = env!("AM_GENERATED_ARCHIVE");
    let out = std::process::Command::new("nm")
        .args(["-g", "--defined-only", archive])
        .output()
        .expect("nm (binutils) is needed for this test");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut exported = std::collections::BTreeSet::new();
    macro_rules! names {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            for id in FunctionId::ALL {
                let f = <$ty as GeneratedModel<$nq, $nv, $nu, $nf>>::function(id);
                for suffix in CASADI_API {
                    exported.insert(format!("{}{suffix}", f.symbol));
                }
            }
            for info in ["casadi_version", "casadi_int_size", "casadi_real_size"] {
                exported.insert(format!("am_{}_{info}", stringify!($name)));
            }
        };
    }
    estimator::for_each_model!(names);
    let mut globals = 0;
    for line in text.lines() {
        let Some(symbol) = line.split_whitespace().nth(2) else { continue };
        globals += 1;
        assert!(symbol.starts_with("am_"), "global symbol {symbol} lacks the am_ prefix");
        assert!(exported.contains(symbol), "global symbol {symbol} is not a generated function");
    }
    assert!(globals > 4 * FunctionId::ALL.len(), "nm listed only {globals} symbols in {archive}");
}

// Field data: the reproductions of a hostile embedder's findings. No finite
// sample, however absurd, may wedge an estimator: each is refused naming
// its field and bound, and the next plausible sample is taken.

/// Every method of planar4 at hover, with the samples 1 ms apart.
fn every_estimator() -> Vec<estimator::AnyEstimator<Planar4, 7, 7, 4, 2>> {
    estimator::Method::ALL
        .into_iter()
        .filter(|m| m.is_causal())
        .map(|m| estimator::AnyEstimator::new(m, Model::with_defaults(), 10.0).unwrap())
        .collect()
}

fn hover_u() -> Vector4<f64> {
    let w = hover_thrust(Model::with_defaults().params());
    Vector4::new(w, w, 0.5, 0.0)
}

/// Feeds k hover samples from t0 in 1 ms steps; every one must be taken.
fn feed_hover(e: &mut estimator::AnyEstimator<Planar4, 7, 7, 4, 2>, t0: f64, k: usize) {
    let name = e.name();
    for i in 0..k {
        let t = t0 + i as f64 * 1e-3;
        match e.update(t, &Q::zeros(), &Q::zeros(), &hover_u()) {
            Ok(Some(est)) => assert!(est.force.iter().all(|f| f.is_finite()), "{name}: t = {t}: {}", est.force),
            Ok(None) => {}
            Err(err) => panic!("{name}: a plausible sample at t = {t} was refused: {err}"),
        }
    }
}

#[test]
fn an_absurd_finite_state_is_refused_and_the_next_sample_taken() {
    // Fails on: a q or v of 1e154 reaching the generated code (a NaN force
    // returned as a success, then every later sample failing), a
    // plausibility check that blames the wrong field.
    for mut e in every_estimator() {
        feed_hover(&mut e, 0.0, 20);
        let mut q = Q::zeros();
        q[0] = 1e154;
        let err = e.update(0.020, &q, &Q::zeros(), &hover_u()).unwrap_err();
        assert!(matches!(err, Error::Implausible { field: "q", index: 0, limit: "max_position", .. }), "{err:?}");
        let mut v = Q::zeros();
        v[4] = 1e200;
        let err = e.update(0.020, &Q::zeros(), &v, &hover_u()).unwrap_err();
        assert!(matches!(err, Error::Implausible { field: "v", index: 4, limit: "max_rate", .. }), "{err:?}");
        assert_eq!(err.status(), estimator::Status::Implausible);
        feed_hover(&mut e, 0.020, 20);
    }
}

#[test]
fn absurd_inputs_are_refused() {
    // Fails on: a thrust of 1e308 taken (the observer and the filter then
    // refuse every sample), a thrust of -5 N taken, a tension of 1e308
    // read as a 1e305 N force marked resolved.
    for mut e in every_estimator() {
        feed_hover(&mut e, 0.0, 10);
        for (i, value) in [(0, 1e308), (1, -5.0), (2, 1e308)] {
            let mut u = hover_u();
            u[i] = value;
            let err = e.update(0.010, &Q::zeros(), &Q::zeros(), &u).unwrap_err();
            assert!(matches!(err, Error::Implausible { field: "u", index, .. } if index == i), "{}: {err:?}", e.name());
        }
        feed_hover(&mut e, 0.010, 10);
    }
    let p = estimator::Plausibility::for_model::<Planar4, 7, 7, 4, 2>();
    assert_eq!(p.thrust_range::<Planar4, 7, 7, 4, 2>(0), (-2.5, 7.5));
    assert_eq!(p.max_tension, 100.0);
}

#[test]
fn one_absurd_time_cannot_wedge_the_clock() {
    // Fails on: t = 1e9 or 1e308 accepted as a gap, after which every good
    // sample is "time not increasing" until a reset.
    for mut e in every_estimator() {
        feed_hover(&mut e, 0.0, 20);
        let err = e.update(1e9, &Q::zeros(), &Q::zeros(), &hover_u()).unwrap_err();
        assert!(matches!(err, Error::TimeJump { .. }), "{}: {err:?}", e.name());
        let err = e.update(1e308, &Q::zeros(), &Q::zeros(), &hover_u()).unwrap_err();
        assert!(matches!(err, Error::Implausible { field: "t", limit: "max_time", .. }), "{}: {err:?}", e.name());
        assert!(!err.to_string().contains("000000000000"), "{err}");
        feed_hover(&mut e, 0.020, 20);
    }
}

#[test]
fn a_real_jump_of_the_clock_restarts_at_the_next_sample() {
    // Fails on: a genuine pause of the log (or a reboot that reset the
    // clock) wedging the estimator forever.
    for (jump_to, what) in [(100.0, "a pause"), (0.0, "a reset")] {
        for mut e in every_estimator() {
            feed_hover(&mut e, 5.0, 20);
            let restarts = e.restarts();
            assert!(e.update(jump_to, &Q::zeros(), &Q::zeros(), &hover_u()).is_err(), "{what}: the jump is refused");
            feed_hover(&mut e, jump_to + 1e-3, 20);
            assert_eq!(e.restarts(), restarts + 1, "{}: {what} restarts once", e.name());
        }
    }
}

#[test]
fn the_kalman_filter_never_takes_a_state_that_is_not_finite() {
    // With the plausibility bounds opened wide, an absurd but finite sample
    // reaches the filter. Fails on: AM_OK with a NaN force, then
    // GENERATED_CODE_FAILED on every good sample (the wedge).
    let wide = estimator::Plausibility {
        max_position: 1e300,
        max_speed: 1e300,
        max_rate: 1e300,
        max_angle: 1e300,
        ..estimator::Plausibility::for_model::<Planar4, 7, 7, 4, 2>()
    };
    let model = Model::with_defaults().with_plausibility(wide).unwrap();
    let mut kf = estimator::planar4::KalmanEstimator::with_defaults(model).unwrap();
    for k in 0..20 {
        kf.update(k as f64 * 1e-3, &Q::zeros(), &Q::zeros(), &hover_u()).unwrap();
    }
    let mut q = Q::zeros();
    q[3] = 1e154;
    match kf.update(0.020, &q, &Q::zeros(), &hover_u()) {
        Ok(Some(e)) => assert!(e.force.iter().all(|f| f.is_finite()), "success with force {}", e.force),
        Ok(None) => {}
        Err(e) => assert!(
            matches!(e, Error::FilterDiverged { .. } | Error::NonFiniteResult { .. } | Error::GeneratedCode { .. }),
            "{e:?}"
        ),
    }
    for k in 21..60 {
        match kf.update(k as f64 * 1e-3, &Q::zeros(), &Q::zeros(), &hover_u()) {
            Ok(e) => assert!(e.is_none_or(|e| e.force.iter().all(|f| f.is_finite()))),
            Err(Error::FilterDiverged { .. }) => kf.reset(),
            Err(e) => panic!("a good sample after the absurd one: {e}"),
        }
    }
}

#[test]
fn weights_that_are_all_zero_are_refused() {
    // Fails on: a weighted estimate of no row (a singular fit) accepted.
    let err = DynamicEstimator::weighted(Model::with_defaults(), Q::zeros()).unwrap_err();
    assert!(matches!(err, Error::InvalidSetting { .. }), "{err:?}");
}
