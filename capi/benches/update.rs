//! One estimator update through the C ABI against the Rust API, side by
//! side in one run (criterion, then an interleaved harness that alternates
//! blocks of both and reports per-round medians and their ratio, robust to
//! the load bursts of a shared machine). The C entry point is called
//! through a function pointer hidden from the optimiser, as a C caller
//! would reach it. `cargo bench -p am-capi --bench update`.

use std::hint::black_box;
use std::time::Instant;

use am::planar4::Estimator as am_planar4_estimator;
use criterion::Criterion;
use estimator::nalgebra::{SVector, Vector4};
use estimator::planar4::{Model, MomentumObserver};

const ROUNDS: usize = 301;
const CALLS_PER_ROUND: usize = 2_000;
const STATES: usize = 64;

type Update = unsafe extern "C" fn(
    *mut am_planar4_estimator,
    f64,
    *const f64,
    *const f64,
    *const f64,
    *mut f64,
    *mut f64,
    *mut core::ffi::c_int,
) -> am::Status;

fn states() -> Vec<(SVector<f64, 7>, SVector<f64, 7>, Vector4<f64>)> {
    (0..STATES)
        .map(|k| {
            let x = k as f64;
            let q = SVector::<f64, 7>::from_fn(|i, _| 0.3 * (x + i as f64).sin());
            let v = SVector::<f64, 7>::from_fn(|i, _| 0.5 * (2.0 * x + i as f64).cos());
            (q, v, Vector4::new(2.6, 2.7, 1.0, 0.5))
        })
        .collect()
}

fn main() {
    let data = states();
    let mut rust = MomentumObserver::new(Model::with_defaults(), 10.0).unwrap();
    let mut handle: *mut am_planar4_estimator = std::ptr::null_mut();
    // SAFETY: valid arguments; the handle is freed at the end.
    let status = unsafe { am::planar4::estimator_new(am::MethodCode(3), std::ptr::null(), 10.0, &mut handle) };
    assert_eq!(status, am::Status::Ok);
    let update: Update = black_box(am::planar4::estimator_update);
    let (mut i, mut j, mut t1, mut t2) = (0, 0, 0.0, 0.0);
    let mut rust_update = || {
        i = (i + 1) % STATES;
        t1 += 1e-3;
        let (q, v, u) = &data[i];
        black_box(rust.update(t1, black_box(q), black_box(v), black_box(u)).unwrap().copied());
    };
    let (mut force, mut sigma, mut has) = ([0.0; 2], 0.0, 0);
    let mut c_update = || {
        j = (j + 1) % STATES;
        t2 += 1e-3;
        let (q, v, u) = &data[j];
        // SAFETY: the arrays have the model's lengths; the handle is live.
        let status =
            unsafe { update(handle, t2, q.as_ptr(), v.as_ptr(), u.as_ptr(), force.as_mut_ptr(), &mut sigma, &mut has) };
        black_box((status, force[0]));
    };
    let mut crit = Criterion::default().configure_from_args();
    let mut group = crit.benchmark_group("planar4_momentum_update");
    group.bench_function("rust_api", |b| b.iter(&mut rust_update));
    group.bench_function("c_abi", |b| b.iter(&mut c_update));
    group.finish();
    crit.final_summary();

    let time = |f: &mut dyn FnMut()| {
        let start = Instant::now();
        for _ in 0..CALLS_PER_ROUND {
            f();
        }
        start.elapsed().as_nanos() as f64 / CALLS_PER_ROUND as f64
    };
    let (mut a, mut b, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..ROUNDS {
        let (x, y) = if round % 2 == 0 {
            let x = time(&mut rust_update);
            (x, time(&mut c_update))
        } else {
            let y = time(&mut c_update);
            (time(&mut rust_update), y)
        };
        a.push(x);
        b.push(y);
        ratio.push(y / x);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "\ninterleaved, median of {ROUNDS} rounds x {CALLS_PER_ROUND} calls: MomentumObserver::update {:.1} ns, \
         am_planar4_estimator_update {:.1} ns, ratio {:.3}",
        median(&mut a),
        median(&mut b),
        median(&mut ratio)
    );
    // SAFETY: made by _new above.
    unsafe { am::planar4::estimator_free(handle) };
}
