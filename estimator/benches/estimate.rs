//! Estimator speed, every model: the Rust API against the generated C
//! called directly, side by side in one run.
//!
//! `cargo bench -p estimator --bench estimate` runs criterion on every
//! variant, then an interleaved harness that alternates blocks of direct-C
//! and Rust-API calls (and of the dynamic estimator's and the momentum
//! observer's updates, of the Kalman filter's and the fixed-lag
//! smoother's) and reports per-round medians and their ratio, which
//! survives the load bursts of a shared machine better than two separate
//! criterion means. Inputs are seeded random states, cycled so that no call
//! sees the same state twice in a row.

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use estimator::generated::WorkArrays;
use estimator::nalgebra::SVector;
use estimator::spec::FunctionId;
use estimator::{DynamicEstimator, GeneratedModel, Model, MomentumObserver, Parameters, Workspace};
use rand::{RngExt, SeedableRng};

const STATES: usize = 64;
const SEED: u64 = 0x5eed_e571;
/// Room for the outputs of an estimate function with NF <= 3.
const OUT: usize = 17;
const ROUNDS: usize = 301;
const CALLS_PER_ROUND: usize = 2_000;

struct Inputs<const NQ: usize, const NV: usize, const NU: usize> {
    q: Vec<SVector<f64, NQ>>,
    v: Vec<SVector<f64, NV>>,
    vd: Vec<SVector<f64, NV>>,
    u: Vec<SVector<f64, NU>>,
}

/// Seeded random states; a unit quaternion where the model has one (the C
/// called directly gets the same normalised configurations).
fn inputs<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
) -> Inputs<NQ, NV, NU> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(SEED);
    let mut uniform = |scale: f64| scale * (rng.random::<f64>() * 2.0 - 1.0);
    let q = (0..STATES)
        .map(|_| {
            let mut q = SVector::<f64, NQ>::from_fn(|_, _| uniform(1.0));
            if let Some(i) = G::QUATERNION {
                let quat = q.fixed_rows::<4>(i).normalize();
                q.fixed_rows_mut::<4>(i).copy_from(&quat);
            }
            q
        })
        .collect();
    let v = (0..STATES).map(|_| SVector::from_fn(|_, _| uniform(2.0))).collect();
    let vd = (0..STATES).map(|_| SVector::from_fn(|_, _| uniform(5.0))).collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(SEED + 1);
    let u = (0..STATES).map(|_| SVector::<f64, NU>::from_fn(|_, _| 3.0 * rng.random::<f64>())).collect();
    Inputs { q, v, vd, u }
}

/// What a C caller does: fill the pointer arrays, call, read the outputs.
/// `extra` are the outputs after the four of an estimate (the observer's
/// residual, momentum and drift).
fn c_direct<W: WorkArrays, const NF: usize>(
    eval: estimator::generated::CasadiEval,
    work: &mut W,
    inputs: &[&[f64]],
    out: &mut [f64; OUT],
    extra: &mut [&mut [f64]],
) -> i32 {
    let mut arg = [std::ptr::null::<f64>(); 12];
    for (slot, buf) in arg.iter_mut().zip(inputs) {
        *slot = buf.as_ptr();
    }
    // f (NF), gram_eigenvalues (2), jtau (NF), gram (NF x NF), back to back.
    let base = out.as_mut_ptr();
    let mut res = [std::ptr::null_mut::<f64>(); 8];
    // SAFETY: `out` holds all four outputs (asserted NF * (NF + 2) + 2 <= OUT).
    unsafe {
        res[..4].copy_from_slice(&[base, base.add(NF), base.add(NF + 2), base.add(2 * NF + 2)]);
    }
    for (slot, buf) in res[4..].iter_mut().zip(extra.iter_mut()) {
        *slot = buf.as_mut_ptr();
    }
    let (iw, w) = work.arrays();
    // SAFETY: every buffer has the length the function's signature gives.
    unsafe { eval(arg.as_ptr(), res.as_ptr(), iw.as_mut_ptr(), w.as_mut_ptr(), 0) }
}

struct Row {
    name: String,
    c_ns: f64,
    rust_ns: f64,
    ratio: f64,
}

/// Registers `c` and `rust` with criterion, then times them interleaved.
fn compare(crit: &mut Criterion, rows: &mut Vec<Row>, name: String, mut c: impl FnMut(), mut rust: impl FnMut()) {
    let labels = if name.contains("_vs_") { ("dynamic", "momentum") } else { ("c_direct", "rust_api") };
    let mut group = crit.benchmark_group(&name);
    group.bench_function(labels.0, |b| b.iter(&mut c));
    group.bench_function(labels.1, |b| b.iter(&mut rust));
    group.finish();
    let (c_ns, rust_ns, ratio) = interleaved(&mut c, &mut rust);
    rows.push(Row { name, c_ns, rust_ns, ratio });
}

/// Per-round medians of alternating blocks of `a` and `b` calls.
fn interleaved(a: &mut impl FnMut(), b: &mut impl FnMut()) -> (f64, f64, f64) {
    interleaved_with(a, b, ROUNDS, CALLS_PER_ROUND)
}

/// [`interleaved`] with a chosen number of rounds and calls per round.
fn interleaved_with(a: &mut impl FnMut(), b: &mut impl FnMut(), rounds: usize, calls: usize) -> (f64, f64, f64) {
    let time = |f: &mut dyn FnMut()| {
        let start = Instant::now();
        for _ in 0..calls {
            f();
        }
        start.elapsed().as_nanos() as f64 / calls as f64
    };
    let (mut ta, mut tb, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds {
        let (x, y) = if round % 2 == 0 {
            let x = time(a);
            (x, time(b))
        } else {
            let y = time(b);
            (time(a), y)
        };
        ta.push(x);
        tb.push(y);
        ratio.push(y / x);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut ta), median(&mut tb), median(&mut ratio))
}

fn bench_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    crit: &mut Criterion,
    rows: &mut Vec<Row>,
) {
    assert!(NF * (NF + 2) + 2 <= OUT, "the output buffer is too small for NF = {NF}");
    let data = inputs::<G, NQ, NV, NU, NF>();
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let p = model.params().as_slice().to_vec();
    let mut ws = Workspace::<G, NQ, NV, NU, NF>::new();
    let mut work = G::Work::default();
    let mut out = [0.0; OUT];
    let (mut i, mut j) = (0, 0);

    let static_c = G::function(FunctionId::StaticEstimate).eval;
    compare(
        crit,
        rows,
        format!("{}_static_estimate", G::NAME),
        || {
            i = (i + 1) % STATES;
            let ins = [data.q[i].as_slice(), data.u[i].as_slice(), &p];
            black_box(c_direct::<_, NF>(static_c, &mut work, black_box(&ins), &mut out, &mut []));
            black_box(out[0]);
        },
        || {
            j = (j + 1) % STATES;
            black_box(
                estimator::static_estimate(&model, &mut ws, black_box(&data.q[j]), black_box(&data.u[j])).unwrap(),
            );
        },
    );

    let dynamic_c = G::function(FunctionId::DynamicEstimate).eval;
    compare(
        crit,
        rows,
        format!("{}_dynamic_estimate", G::NAME),
        || {
            i = (i + 1) % STATES;
            let ins = [data.q[i].as_slice(), data.v[i].as_slice(), data.vd[i].as_slice(), data.u[i].as_slice(), &p];
            black_box(c_direct::<_, NF>(dynamic_c, &mut work, black_box(&ins), &mut out, &mut []));
            black_box(out[0]);
        },
        || {
            j = (j + 1) % STATES;
            let (q, v, vd, u) = (&data.q[j], &data.v[j], &data.vd[j], &data.u[j]);
            black_box(
                estimator::dynamic_estimate(&model, &mut ws, black_box(q), black_box(v), black_box(vd), black_box(u))
                    .unwrap(),
            );
        },
    );

    // One observer update: the generated observer step called directly
    // (with the previous sample's momentum, drift and residual carried over
    // as a C caller would) against MomentumObserver::update.
    let observer_c = G::function(FunctionId::MomentumObserver).eval;
    let mut observer = MomentumObserver::new(model, 10.0).unwrap();
    let decay = SVector::<f64, NV>::repeat((-2.0 * std::f64::consts::PI * 10.0 * 1e-3).exp());
    let (mut p_prev, mut drift_prev, mut r_prev) =
        (SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros());
    let (mut r, mut momentum, mut drift) =
        (SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros());
    let (mut t1, mut t2) = (0.0, 0.0);
    compare(
        crit,
        rows,
        format!("{}_observer_update", G::NAME),
        || {
            i = (i + 1) % STATES;
            let ins = [
                data.q[i].as_slice(),
                data.v[i].as_slice(),
                data.u[(i + 1) % STATES].as_slice(),
                data.u[i].as_slice(),
                &[1e-3],
                decay.as_slice(),
                p_prev.as_slice(),
                drift_prev.as_slice(),
                r_prev.as_slice(),
                &p,
            ];
            let mut extra = [r.as_mut_slice(), momentum.as_mut_slice(), drift.as_mut_slice()];
            black_box(c_direct::<_, NF>(observer_c, &mut work, black_box(&ins), &mut out, &mut extra));
            (p_prev, drift_prev, r_prev) = (momentum, drift, r);
            black_box(out[0]);
        },
        || {
            j = (j + 1) % STATES;
            t1 += 1e-3;
            black_box(
                observer
                    .update(t1, black_box(&data.q[j]), black_box(&data.v[j]), black_box(&data.u[j]))
                    .unwrap()
                    .copied(),
            );
        },
    );

    // The sample-by-sample estimators side by side: the finite-difference
    // dynamic estimate and the momentum observer (both one generated call
    // per sample). Interleaved timing gives their ratio.
    let mut dynamic = DynamicEstimator::new(model);
    let mut observer = MomentumObserver::new(model, 10.0).unwrap();
    compare(
        crit,
        rows,
        format!("{}_update_dynamic_vs_momentum", G::NAME),
        || {
            i = (i + 1) % STATES;
            t2 += 1e-3;
            black_box(
                dynamic
                    .update(t2, black_box(&data.q[i]), black_box(&data.v[i]), black_box(&data.u[i]))
                    .unwrap()
                    .copied(),
            );
        },
        || {
            j = (j + 1) % STATES;
            t1 += 1e-3;
            black_box(
                observer
                    .update(t1, black_box(&data.q[j]), black_box(&data.v[j]), black_box(&data.u[j]))
                    .unwrap()
                    .copied(),
            );
        },
    );
}

/// A hover at rest: the identity attitude, the arm hanging, the thrusts
/// that hold the base still; measured with the Kalman filter's default
/// noise so that it sees a plausible flight (an equilibrium for planar4
/// and spatial4).
fn hover<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NV, NU, NF>,
) -> Inputs<NQ, NV, NU> {
    let q0 = {
        let mut q = SVector::<f64, NQ>::zeros();
        if let Some(i) = G::QUATERNION {
            q[i] = 1.0;
        }
        q
    };
    // Thrusts that hold the base still: the base rows of A u = G (least squares).
    let mut ws = Workspace::new();
    let g = estimator::compute_generalized_gravity(model, &mut ws, &q0).unwrap();
    let a = estimator::compute_input_matrix(model, &mut ws, &q0).unwrap();
    let rotors: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == estimator::InputKind::Thrust).collect();
    let nb = G::BASE_VELOCITIES;
    let a_base = estimator::nalgebra::DMatrix::from_fn(nb, rotors.len(), |r, c| a[(r, rotors[c])]);
    let g_base = estimator::nalgebra::DVector::from_fn(nb, |r, _| g[r]);
    let thrust = a_base.svd(true, true).solve(&g_base, 1e-12).unwrap();
    let mut u0 = SVector::<f64, NU>::zeros();
    for (k, &i) in rotors.iter().enumerate() {
        u0[i] = thrust[k];
    }
    let settings = estimator::KalmanSettings::defaults::<G, NQ, NU, NF>();
    let mut rng = rand::rngs::StdRng::seed_from_u64(SEED + 2);
    let mut normal = |sigma: f64| {
        // Sum of 12 uniforms: a Gaussian to the third moment, enough here.
        sigma * ((0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0)
    };
    let q = (0..STATES)
        .map(|_| {
            let dq = SVector::<f64, NV>::from_fn(|i, _| normal(settings.sigma_q[i]));
            estimator::manifold::integrate::<G, NQ, NV, NU, NF>(&q0, &dq, 1.0)
        })
        .collect();
    let v = (0..STATES).map(|_| SVector::from_fn(|i, _| normal(settings.sigma_v[i]))).collect();
    Inputs { q, v, vd: vec![SVector::zeros(); STATES], u: vec![u0; STATES] }
}

/// One Kalman-filter update against one momentum-observer update on the
/// same hovering samples: criterion for each, then interleaved medians
/// (fewer calls per round than the other rows: a spatial update is tens of
/// microseconds).
fn bench_kalman<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    crit: &mut Criterion,
    rows: &mut Vec<Row>,
) {
    use estimator::{ForceEstimator, KalmanFilter};
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let data = hover(&model);
    let mut kalman = G::Kalman::with_settings(model, estimator::KalmanSettings::defaults::<G, NQ, NU, NF>()).unwrap();
    let mut observer = MomentumObserver::new(model, 10.0).unwrap();
    let (mut i, mut j, mut t1, mut t2) = (0usize, 0usize, 0.0f64, 0.0f64);
    let mut a = || {
        i = (i + 1) % STATES;
        t1 += 1e-3;
        // planar2 and hexa3 do not hang still at q = 0 (joint rest angles,
        // a sprung wrist), so the constant "hover" is not a trajectory of
        // theirs and their filter diverges now and then: reset it then.
        match kalman.update(t1, black_box(&data.q[i]), black_box(&data.v[i]), black_box(&data.u[i])) {
            Ok(e) => {
                black_box(e.copied());
            }
            Err(_) => kalman.reset(),
        }
    };
    let mut b = || {
        j = (j + 1) % STATES;
        t2 += 1e-3;
        black_box(
            observer.update(t2, black_box(&data.q[j]), black_box(&data.v[j]), black_box(&data.u[j])).unwrap().copied(),
        );
    };
    let name = format!("{}_kalman_update_vs_momentum", G::NAME);
    let mut group = crit.benchmark_group(&name);
    group.sample_size(20);
    group.bench_function("kalman", |bench| bench.iter(&mut a));
    group.bench_function("momentum", |bench| bench.iter(&mut b));
    group.finish();
    let (ta, tb, _) = interleaved_with(&mut a, &mut b, 51, 200);
    rows.push(Row { name, c_ns: ta, rust_ns: tb, ratio: ta / tb });
}

/// One fixed-lag smoother update (its default 50 ms lag at 1 kHz: a
/// window of 50 samples, full) against one Kalman-filter update on the same
/// hovering samples, interleaved.
fn bench_fixed_lag<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    crit: &mut Criterion,
    rows: &mut Vec<Row>,
) {
    use estimator::{FixedLag, ForceEstimator, KalmanFilter, KalmanSmoother};
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let data = hover(&model);
    let settings = estimator::KalmanSettings::defaults::<G, NQ, NU, NF>();
    let mut smoother =
        <G::Kalman as KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag::with_lag(model, settings, estimator::DEFAULT_LAG)
            .unwrap();
    let mut kalman = G::Kalman::with_settings(model, settings).unwrap();
    let (mut i, mut j, mut t1, mut t2) = (0usize, 0usize, 0.0f64, 0.0f64);
    let mut a = || {
        i = (i + 1) % STATES;
        t1 += 1e-3;
        let r =
            smoother.update(t1, black_box(&data.q[i]), black_box(&data.v[i]), black_box(&data.u[i]), None, &mut |e| {
                black_box(e);
            });
        if r.is_err() {
            smoother.reset();
        }
    };
    // The window filled before anything is timed.
    for _ in 0..100 {
        a();
    }
    let mut b = || {
        j = (j + 1) % STATES;
        t2 += 1e-3;
        match kalman.update(t2, black_box(&data.q[j]), black_box(&data.v[j]), black_box(&data.u[j])) {
            Ok(e) => {
                black_box(e.copied());
            }
            Err(_) => kalman.reset(),
        }
    };
    let name = format!("{}_fixed_lag_vs_kalman", G::NAME);
    let mut group = crit.benchmark_group(&name);
    group.sample_size(10);
    group.bench_function("fixed_lag", |bench| bench.iter(&mut a));
    group.bench_function("kalman", |bench| bench.iter(&mut b));
    group.finish();
    let (ta, tb, _) = interleaved_with(&mut a, &mut b, 51, 200);
    rows.push(Row { name, c_ns: ta, rust_ns: tb, ratio: ta / tb });
}

fn main() {
    let mut crit = Criterion::default().configure_from_args();
    let mut rows = Vec::new();
    macro_rules! bench {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            bench_model::<$ty, $nq, $nv, $nu, $nf>(&mut crit, &mut rows);
        };
    }
    estimator::for_each_model!(bench);
    macro_rules! bench_kf {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            bench_kalman::<$ty, $nq, $nv, $nu, $nf>(&mut crit, &mut rows);
        };
    }
    estimator::for_each_model!(bench_kf);
    macro_rules! bench_fl {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            bench_fixed_lag::<$ty, $nq, $nv, $nu, $nf>(&mut crit, &mut rows);
        };
    }
    estimator::for_each_model!(bench_fl);
    crit.final_summary();
    println!("\ninterleaved, median of {ROUNDS} rounds x {CALLS_PER_ROUND} calls; a/b: direct C / Rust API,");
    println!("or for *_vs_momentum: DynamicEstimator::update / MomentumObserver::update;");
    println!(
        "for *_kalman_update_vs_momentum (51 rounds x 200 calls, hover): a Kalman update, b an observer update, a/b"
    );
    println!("for *_fixed_lag_vs_kalman (the same): a fixed-lag update (50 ms at 1 kHz), b a Kalman update, a/b");
    println!("{:<36} {:>10} {:>10} {:>8}", "benchmark", "a ns", "b ns", "b/a");
    for r in rows {
        println!("{:<36} {:>10.1} {:>10.1} {:>8.3}", r.name, r.c_ns, r.rust_ns, r.ratio);
    }
}
