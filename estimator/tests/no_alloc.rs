//! Every estimate path allocates nothing on the heap.
//!
//! Flight controllers run the estimator inside a control loop where an
//! allocation is a latency spike or, on a microcontroller, impossible. A
//! counting global allocator records every allocation made while the
//! estimate paths run, for every generated model; a stray `Vec`, `format!`
//! or boxed error anywhere on those paths makes the count non-zero.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use estimator::nalgebra::SVector;
use estimator::{
    DynamicEstimator, FilteredDynamicEstimator, ForceEstimator, GeneratedModel, KalmanFilter, KalmanSettings, Model,
    MomentumObserver, StaticEstimator, Workspace,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

fn estimate_paths<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    // A valid configuration for every model: a unit quaternion where there is one.
    let mut q = SVector::<f64, NQ>::from_fn(|i, _| 0.1 * i as f64);
    if let Some(i) = G::QUATERNION {
        q.fixed_rows_mut::<4>(i).copy_from(&estimator::nalgebra::Vector4::new(1.0, 0.0, 0.0, 0.0));
    }
    let qd = SVector::<f64, NV>::from_fn(|i, _| -0.05 * i as f64);
    let u = SVector::<f64, NU>::from_element(1.0);
    let mut bad = q;
    bad[1] = f64::NAN;
    // Construction is outside the measured region only because Model and
    // Workspace are plain values; they do not allocate either.
    let count = allocations_during(|| {
        let mut ws = Workspace::<G, NQ, NV, NU, NF>::new();
        let mut estimator = DynamicEstimator::new(model);
        // None for a model with no joint row of known torque (the rigid tool).
        let mut arm_only = DynamicEstimator::arm_only(model).ok();
        let mut weighted = DynamicEstimator::weighted(model, SVector::repeat(2.0)).unwrap();
        let mut observer = MomentumObserver::new(model, 5.0).unwrap();
        let mut filtered = FilteredDynamicEstimator::new(model, 5.0).unwrap();
        let mut stat = StaticEstimator::new(model);
        let mut kalman = G::Kalman::with_settings(model, KalmanSettings::defaults::<G, NQ, NU, NF>()).unwrap();
        let acc = SVector::<f64, NF>::from_element(0.5);
        for k in 0..100 {
            let t = k as f64 * 1e-3;
            let qdk = qd * (1.0 + t);
            std::hint::black_box(estimator::static_estimate(&model, &mut ws, &q, &u).unwrap());
            std::hint::black_box(estimator::dynamic_estimate(&model, &mut ws, &q, &qdk, &qd, &u).unwrap());
            std::hint::black_box(estimator.update(t, &q, &qdk, &u).unwrap().copied());
            if let Some(arm_only) = &mut arm_only {
                std::hint::black_box(arm_only.update(t, &q, &qdk, &u).unwrap().copied());
            }
            std::hint::black_box(weighted.update(t, &q, &qdk, &u).unwrap().copied());
            std::hint::black_box(observer.update(t, &q, &qdk, &u).unwrap().copied());
            std::hint::black_box(filtered.update(t, &q, &qdk, &u).unwrap().copied());
            std::hint::black_box(stat.update(t, &q, &qdk, &u).unwrap().copied());
            std::hint::black_box(kalman.update_with_accelerometer(t, &q, &qdk, &u, Some(&acc)).unwrap().copied());
            std::hint::black_box(kalman.update(t, &q, &qdk, &u).unwrap_err());
            std::hint::black_box(observer.update(t, &q, &qdk, &u).unwrap_err());
            std::hint::black_box(
                estimator::compute_forward_dynamics(&model, &mut ws, &q, &qd, &u, &SVector::zeros()).unwrap(),
            );
            // the error paths must not allocate either
            std::hint::black_box(estimator::static_estimate(&model, &mut ws, &bad, &u).unwrap_err());
            std::hint::black_box(estimator.update(t, &q, &qdk, &u).unwrap_err());
        }
    });
    assert_eq!(count, 0, "{}: the estimate paths allocated {count} times", G::NAME);
}

#[test]
fn estimate_paths_allocate_nothing() {
    macro_rules! check {
        ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
            estimate_paths::<$ty, $nq, $nv, $nu, $nf>();
        };
    }
    estimator::for_each_model!(check);
}

#[test]
fn the_counter_sees_allocations() {
    // Guards the guard: a counter that never counts would pass the test above.
    let count = allocations_during(|| {
        std::hint::black_box(vec![1.0_f64; 16]);
    });
    assert!(count >= 1);
}
