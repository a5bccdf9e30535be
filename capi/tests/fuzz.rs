//! Random sequences of C calls against the library, as a hostile embedder
//! makes them: updates with plausible, absurd-but-finite and non-finite
//! values at random times (backwards, duplicated, jumping to 1e308),
//! resets, parameter changes (valid and invalid), default-parameter and
//! caller-storage calls with random lengths and offsets, for every method
//! of a planar and a spatial model. The invariants:
//!
//! * nothing aborts or unwinds, and every status is one the header lists;
//! * no `AM_OK` with a non-finite force or `sigma_min`;
//! * no wedge: after any sequence, a stream of plausible 1 kHz samples
//!   continuing from the last accepted time is taken (`AM_OK`), but for the
//!   documented refusals on the way: fewer than MIN_HISTORY short
//!   intervals while a finite-difference method learns the new rate, one
//!   `AM_FILTER_DIVERGED` of the Kalman filter and then the reset the
//!   header prescribes.
//!
//! Fails on: a sample that poisons an estimator's state, a refused time
//! that blocks every later one, a refusal that writes the outputs, a panic
//! across the boundary. Bounded (a fixed seed, 4,000 sequences of up to 60
//! calls per model) so that it runs in CI in seconds.

use std::ffi::c_int;

use am::{MethodCode, Status};
use proptest::prelude::*;

/// A value of one array element.
#[derive(Clone, Copy, Debug)]
enum Value {
    /// Near a plausible sample's value (hover, small motions).
    Plausible(f64),
    /// Finite and absurd.
    Absurd(f64),
    NonFinite(f64),
}

fn value() -> impl Strategy<Value = Value> {
    prop_oneof![
        8 => (-0.3f64..0.3).prop_map(Value::Plausible),
        2 => prop::sample::select(vec![1e154, -1e154, 1e308, -5.0, 1e9, -1e200, 5e-324]).prop_map(Value::Absurd),
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]).prop_map(Value::NonFinite),
    ]
}

/// How an update's time relates to the last one the harness sent.
#[derive(Clone, Copy, Debug)]
enum Time {
    /// 1 ms after the last.
    Next,
    /// dt after the last: the log's rate changes.
    Every(f64),
    Same,
    Back(f64),
    Jump(f64),
}

fn time() -> impl Strategy<Value = Time> {
    prop_oneof![
        6 => Just(Time::Next),
        3 => prop::sample::select(vec![1e-4, 0.01, 0.1, 0.4]).prop_map(Time::Every),
        1 => Just(Time::Same),
        1 => (1e-4f64..10.0).prop_map(Time::Back),
        1 => prop::sample::select(vec![0.5, 2.0, 1e9, 1e308]).prop_map(Time::Jump),
    ]
}

#[derive(Clone, Debug)]
enum Call {
    /// An update with one element of q, v or u (by index modulo the
    /// model's length) set to a value.
    Update {
        time: Time,
        array: u8,
        index: usize,
        value: Value,
    },
    Reset,
    /// New parameters: the defaults with one scaled (or made absurd).
    SetParameters {
        index: usize,
        value: Value,
    },
    DefaultParameters {
        len: usize,
    },
    InitStorage {
        offset: usize,
        shortfall: usize,
    },
}

fn call() -> impl Strategy<Value = Call> {
    prop_oneof![
        12 => (time(), 0u8..3, 0usize..64, value()).prop_map(|(time, array, index, value)| Call::Update { time, array, index, value }),
        1 => Just(Call::Reset),
        1 => (0usize..128, value()).prop_map(|(index, value)| Call::SetParameters { index, value }),
        1 => (0usize..200).prop_map(|len| Call::DefaultParameters { len }),
        1 => (0usize..16, 0usize..64).prop_map(|(offset, shortfall)| Call::InitStorage { offset, shortfall }),
    ]
}

/// The C functions of one model, and a plausible sample of it.
macro_rules! model_harness {
    ($module:ident, $model:ident, $nq:literal, $nv:literal, $nu:literal, $nf:literal, $np:literal, $quaternion:expr) => {
        mod $module {
            use super::*;
            use am::$model::{self as c, Estimator};

            const NQ: usize = $nq;
            const NV: usize = $nv;
            const NU: usize = $nu;
            const NF: usize = $nf;
            const NP: usize = $np;

            /// Hovering, arm hanging, nearly at rest.
            fn plausible() -> ([f64; NQ], [f64; NV], [f64; NU]) {
                let mut q = [0.0; NQ];
                if let Some(i) = $quaternion {
                    q[i] = 1.0;
                }
                let mut u = [0.0; NU];
                for (i, x) in u.iter_mut().enumerate() {
                    *x = if i < NU / 2 { 1.4 } else { 0.2 };
                }
                (q, [0.0; NV], u)
            }

            fn status_is_listed(s: Status) -> bool {
                Status::from_code(s as c_int).is_some()
            }

            /// One update; checks the outputs of a success.
            fn update(e: *mut Estimator, t: f64, q: &[f64; NQ], v: &[f64; NV], u: &[f64; NU]) -> Status {
                let (mut force, mut sigma, mut has) = ([7.0; NF], 7.0, 7 as c_int);
                // SAFETY: e is a live handle or garbage the library must refuse;
                // the arrays have the model's lengths.
                let s = unsafe {
                    c::estimator_update(
                        e,
                        t,
                        q.as_ptr(),
                        v.as_ptr(),
                        u.as_ptr(),
                        force.as_mut_ptr(),
                        &mut sigma,
                        &mut has,
                    )
                };
                assert!(status_is_listed(s), "status {}", s as c_int);
                if s == Status::Ok && has == 1 {
                    assert!(force.iter().all(|f| f.is_finite()) && sigma.is_finite(), "AM_OK with {force:?}, {sigma}");
                } else if s != Status::Ok {
                    assert!(force == [7.0; NF] && sigma == 7.0 && has == 7, "a refusal wrote its outputs");
                }
                s
            }

            pub fn run(method: c_int, calls: &[Call]) {
                let mut e: *mut Estimator = std::ptr::null_mut();
                // SAFETY: valid arguments.
                assert_eq!(unsafe { c::estimator_new(MethodCode(method), std::ptr::null(), 5.0, &mut e) }, Status::Ok);
                let (mut t, mut last_ok) = (0.0f64, None::<f64>);
                for call in calls {
                    match *call {
                        Call::Update { time, array, index, value } => {
                            t = match time {
                                Time::Next => t + 1e-3,
                                Time::Every(dt) => t + dt,
                                Time::Same => t,
                                Time::Back(d) => t - d,
                                Time::Jump(d) => t + d,
                            };
                            let (mut q, mut v, mut u) = plausible();
                            let x = match value {
                                Value::Plausible(x) | Value::Absurd(x) | Value::NonFinite(x) => x,
                            };
                            match array {
                                0 if $quaternion.map_or(true, |iq: usize| !(iq..iq + 4).contains(&(index % NQ))) => {
                                    q[index % NQ] = x
                                }
                                0 => {}
                                1 => v[index % NV] = x,
                                _ => u[index % NU] += x,
                            }
                            if update(e, t, &q, &v, &u) == Status::Ok {
                                last_ok = Some(t);
                            }
                        }
                        Call::Reset => {
                            // SAFETY: a live handle.
                            assert_eq!(unsafe { c::estimator_reset(e) }, Status::Ok);
                            last_ok = None;
                        }
                        Call::SetParameters { index, value } => {
                            let mut p = [0.0; NP];
                            // SAFETY: NP writable doubles.
                            assert_eq!(unsafe { c::default_parameters(p.as_mut_ptr(), NP) }, Status::Ok);
                            p[index % NP] *= match value {
                                Value::Plausible(x) => 1.0 + x,
                                Value::Absurd(x) | Value::NonFinite(x) => x,
                            };
                            // SAFETY: NP readable doubles.
                            let s = unsafe { c::estimator_set_parameters(e, p.as_ptr()) };
                            assert!(matches!(s, Status::Ok | Status::InvalidParameters), "{s:?}");
                        }
                        Call::DefaultParameters { len } => {
                            let mut p = vec![0.0; len.max(1)];
                            // SAFETY: at least len writable doubles.
                            let s = unsafe { c::default_parameters(p.as_mut_ptr(), len) };
                            assert_eq!(s == Status::Ok, len >= NP, "{s:?} for len {len}");
                        }
                        Call::InitStorage { offset, shortfall } => {
                            // SAFETY: plain size queries.
                            let (size, align) = unsafe { (c::estimator_size(), c::estimator_align()) };
                            let mut storage = vec![0u128; (size + 64) / 16 + 1];
                            let base = storage.as_mut_ptr().cast::<u8>();
                            let given = size.saturating_sub(shortfall);
                            let mut h: *mut Estimator = std::ptr::null_mut();
                            // SAFETY: `given` bytes from base + offset lie inside the buffer.
                            let s = unsafe {
                                c::estimator_init(
                                    base.add(offset).cast(),
                                    given,
                                    MethodCode(method),
                                    std::ptr::null(),
                                    5.0,
                                    &mut h,
                                )
                            };
                            let fits = shortfall == 0 && offset % align == 0;
                            assert_eq!(s == Status::Ok, fits, "{s:?}: offset {offset}, shortfall {shortfall}");
                        }
                    }
                }
                // No wedge: plausible samples continuing from the last accepted time.
                let mut t = last_ok.unwrap_or(0.0) + 1e-3;
                let (q, v, u) = plausible();
                // Documented refusals allowed on the way: a few short intervals
                // while the finite-difference methods learn the new rate (then
                // they restart), one divergence of the filter (then the reset).
                let (mut diverged, mut short) = (false, 0);
                for k in 0..30 {
                    match update(e, t, &q, &v, &u) {
                        Status::Ok => {}
                        Status::IrregularInterval if short + 1 < estimator::timing::MIN_HISTORY => short += 1,
                        Status::FilterDiverged if method == 6 && !diverged => {
                            diverged = true;
                            // SAFETY: a live handle.
                            assert_eq!(unsafe { c::estimator_reset(e) }, Status::Ok);
                        }
                        s => panic!("method {method}: plausible sample {k} after the sequence: {s:?} ({calls:?})"),
                    }
                    t += 1e-3;
                }
                // SAFETY: made by estimator_new.
                unsafe { c::estimator_free(e) };
            }
        }
    };
}

model_harness!(planar, planar4, 7, 7, 4, 2, 40, None::<usize>);
model_harness!(spatial, spatial4, 15, 14, 8, 3, 79, Some(3usize));

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 4000,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_c_calls_never_abort_lie_or_wedge(method in 0i32..7, calls in prop::collection::vec(call(), 0..60)) {
        planar::run(method, &calls);
        spatial::run(method, &calls);
    }
}
