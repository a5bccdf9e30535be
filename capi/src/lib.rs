//! The C ABI over the estimator crate: `libam.a`, `libam.so` and
//! `include/am.h`, for C and C++ flight stacks.
//!
//! A thin layer with no estimator logic of its own: every function checks
//! its pointers and its handle, turns C arrays into the estimator's
//! fixed-size vectors, calls the Rust API ([`estimator::AnyEstimator`]) and
//! returns the error's [`Status`] (`am_status`). Every model in
//! `generated/` gets the same set of functions with its own prefix
//! (`am_planar4_*`, `am_spatial4_*`), each defined once from the table in
//! `functions.rs`, which the header writer (`capi/header`, run by `make
//! codegen`) also reads: the header and the library come from one source.
//! No panic unwinds into C: each entry point catches one and returns
//! `AM_INTERNAL`. There is no global mutable state; one estimator must not
//! be used by two threads at once, different estimators may be used by
//! different threads freely.
//!
//! Handles carry a magic word of their model, checked on every call: a
//! NULL, never-initialised, freed (while its memory is not reused) or
//! other model's handle is `AM_INVALID_ARGUMENT`, not undefined behaviour
//! in the estimator.

#![deny(missing_docs)]

use core::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use estimator::nalgebra::SVector;
pub use estimator::Status;
use estimator::{
    AnyEstimator, Estimate, FixedLag, ForceEstimator, GeneratedModel, KalmanSmoother, Method, Model, Parameters,
    Smoothed,
};
use std::collections::VecDeque;

#[macro_use]
mod functions;
mod methods;
mod storage;

pub use storage::{estimator_storage_bound, ESTIMATOR_ALIGN};

/// `am_method` as C passes it: any `int`, checked against [`METHODS`].
#[repr(transparent)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MethodCode(pub c_int);

/// `am_status` as C passes it in (`am_status_message`): any `int`.
#[repr(transparent)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusCode(pub c_int);

pub use methods::METHODS;

/// The message of a status value, `unknown status` for values that are none.
pub fn message(status: c_int) -> &'static CStr {
    Status::from_code(status).map_or(c"unknown status", Status::message)
}

/// Runs `f`, turning a panic into `AM_INTERNAL` (no unwinding into C).
fn guard(f: impl FnOnce() -> Status) -> Status {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(Status::Internal)
}

fn method_of(method: MethodCode) -> Option<Method> {
    usize::try_from(method.0).ok().and_then(|i| METHODS.get(i)).map(|(m, _)| *m)
}

/// The estimator behind a C handle; `repr(C)` puts the magic word first,
/// where a check of a bad pointer reads it.
#[repr(C)]
pub struct Handle<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
{
    /// [`Handle::MAGIC`] while the handle is live, 0 once freed.
    magic: u64,
    /// Made by `_new` (freed by `_free`) rather than `_init` in caller storage.
    on_heap: bool,
    estimator: Kind<G, NQ, NV, NU, NF>,
    /// The time of the sample the last outputs belong to (NaN before any).
    output_time: f64,
}

/// What a handle estimates with (the sample-by-sample methods by value: caller
/// storage holds them without a heap).
#[allow(clippy::large_enum_variant)]
enum Kind<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// A sample-by-sample method, by value (no heap).
    Causal(AnyEstimator<G, NQ, NV, NU, NF>),
    /// The fixed-lag smoother, on the heap: its window is sized by its lag.
    FixedLag(Box<Lagged<G, NQ, NV, NU, NF>>),
}

/// The fixed-lag smoother and the samples it has handed on that the caller
/// has not taken yet (one per update; more only after a rate change, and
/// at the end, through `_flush`).
struct Lagged<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    smoother: <G::Kalman as KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag,
    ready: VecDeque<Smoothed<NF>>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Lagged<G, NQ, NV, NU, NF>
{
    /// The smoother with the filter's defaults and lag `lag` [s]; its
    /// queue reserved so that no update allocates.
    fn new(model: Model<G, NQ, NV, NU, NF>, lag: f64) -> Result<Box<Self>, Status> {
        // The filter's defaults (as AM_METHOD_KALMAN's) and the lag.
        let settings = estimator::EstimatorSettings::<NV> {
            kalman: estimator::KalmanOptions { lag: Some(lag), ..Default::default() },
            ..Default::default()
        };
        let smoother = settings.fixed_lag(model).map_err(|e| e.status())?;
        let mut ready = VecDeque::new();
        ready.try_reserve_exact(smoother.capacity() + 2).map_err(|_| Status::InvalidArgument)?;
        Ok(Box::new(Self { smoother, ready }))
    }
}

/// FNV-1a of a model's name: what makes one model's magic differ from another's.
const fn name_hash(name: &str) -> u64 {
    let bytes = name.as_bytes();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < bytes.len() {
        h = (h ^ bytes[i] as u64).wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Handle<G, NQ, NV, NU, NF>
{
    /// The live handle's magic word: "am_estim" mixed with the model's name.
    const MAGIC: u64 = 0x616d_5f65_7374_696d ^ name_hash(G::NAME);
}

/// Fails the build when an estimator of model `G` would not fit the static
/// storage that the header's `AM_<MODEL>_ESTIMATOR_SIZE` reserves.
const fn check_storage<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    use core::mem::{align_of, size_of};
    let works = [
        size_of::<G::Work>(),
        size_of::<G::StaticWork>(),
        size_of::<G::DynamicWork>(),
        size_of::<G::ObserverWork>(),
        size_of::<G::FilterWork>(),
    ];
    let mut work = 0;
    let mut i = 0;
    while i < works.len() {
        if works[i] > work {
            work = works[i];
        }
        i += 1;
    }
    let np = size_of::<G::Params>() / size_of::<f64>();
    let bound = estimator_storage_bound(NQ, NV, NU, NF, np, work / size_of::<f64>());
    assert!(
        size_of::<Handle<G, NQ, NV, NU, NF>>() <= bound,
        "an estimator outgrew capi/src/storage.rs's bound: raise it, then make codegen"
    );
    assert!(align_of::<Handle<G, NQ, NV, NU, NF>>() <= ESTIMATOR_ALIGN, "an estimator needs more than ESTIMATOR_ALIGN");
}

/// The generic implementation of every C function, one per row of the
/// table in `functions.rs`, under the same name.
mod imp {
    use super::*;

    /// Reads a model's parameter vector (NP values), or its defaults for NULL.
    ///
    /// # Safety
    /// `p` is NULL or points to NP readable doubles.
    unsafe fn model_from<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        p: *const f64,
    ) -> Result<Model<G, NQ, NV, NU, NF>, Status> {
        let mut params = G::Params::default();
        if !p.is_null() {
            let n = params.as_slice().len();
            // SAFETY: the caller provides NP doubles (documented in am.h).
            params.as_mut_slice().copy_from_slice(unsafe { core::slice::from_raw_parts(p, n) });
        }
        Model::new(params).map_err(|e| e.status())
    }

    /// # Safety
    /// `parameters` is NULL or points to NP doubles.
    unsafe fn create<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        method: MethodCode,
        parameters: *const f64,
        bandwidth_hz: f64,
        on_heap: bool,
    ) -> Result<Handle<G, NQ, NV, NU, NF>, Status> {
        let method = method_of(method).ok_or(Status::InvalidArgument)?;
        // SAFETY: forwarded from the caller.
        let model = unsafe { model_from::<G, NQ, NV, NU, NF>(parameters)? };
        let estimator = match method {
            // Caller storage cannot hold a window sized by the lag.
            Method::FixedLag if !on_heap => return Err(Status::InvalidArgument),
            Method::FixedLag => Kind::FixedLag(Lagged::new(model, estimator::DEFAULT_LAG)?),
            _ => Kind::Causal(AnyEstimator::new(method, model, bandwidth_hz).map_err(|e| e.status())?),
        };
        Ok(Handle { magic: Handle::<G, NQ, NV, NU, NF>::MAGIC, estimator, on_heap, output_time: f64::NAN })
    }

    /// Whether `e` points at a live handle of model `G`.
    ///
    /// # Safety
    /// `e` is NULL or points to readable memory of a handle's size.
    unsafe fn live<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *const Handle<G, NQ, NV, NU, NF>,
    ) -> bool {
        if e.is_null() || !e.is_aligned() {
            return false;
        }
        // SAFETY: non-NULL, aligned and readable (caller contract); volatile
        // so that a freed handle's cleared word is really read.
        let magic = unsafe { core::ptr::addr_of!((*e).magic).read_volatile() };
        magic == Handle::<G, NQ, NV, NU, NF>::MAGIC
    }

    /// Runs `f` on the estimator behind a live handle.
    ///
    /// # Safety
    /// `e` is NULL or a handle-sized region (caller contract).
    unsafe fn with<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
        f: impl FnOnce(&mut Handle<G, NQ, NV, NU, NF>) -> Status,
    ) -> Status {
        guard(|| {
            // SAFETY: forwarded from the caller.
            if !unsafe { live(e) } {
                return Status::InvalidArgument;
            }
            // SAFETY: a live handle, used by one thread (caller contract).
            match unsafe { e.as_mut() } {
                Some(handle) => f(handle),
                None => Status::InvalidArgument,
            }
        })
    }

    /// Writes an estimate to the caller's outputs (sigma_min may be NULL).
    ///
    /// # Safety
    /// `force` NF writable doubles, `sigma_min` NULL or writable, `has_estimate` writable.
    unsafe fn write_estimate<const NF: usize>(
        estimate: Option<&Estimate<NF>>,
        force: *mut f64,
        sigma_min: *mut f64,
        has_estimate: *mut c_int,
    ) {
        // SAFETY: the caller's contract.
        unsafe {
            match estimate {
                Some(estimate) => {
                    core::slice::from_raw_parts_mut(force, NF).copy_from_slice(estimate.force.as_slice());
                    if !sigma_min.is_null() {
                        *sigma_min = estimate.sigma_min();
                    }
                    *has_estimate = 1;
                }
                None => *has_estimate = 0,
            }
        }
    }

    fn name_at(names: &[&'static CStr], i: usize) -> *const c_char {
        names.get(i).map_or(core::ptr::null(), |n| n.as_ptr())
    }

    /// # Safety
    /// None: reads static data only.
    pub unsafe fn parameter_name<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        i: usize,
    ) -> *const c_char {
        name_at(G::PARAMETER_CNAMES, i)
    }

    /// # Safety
    /// None: reads static data only.
    pub unsafe fn coordinate_name<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        i: usize,
    ) -> *const c_char {
        name_at(&G::COORDINATE_CNAMES, i)
    }

    /// # Safety
    /// None: reads static data only.
    pub unsafe fn velocity_name<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        i: usize,
    ) -> *const c_char {
        name_at(&G::VELOCITY_CNAMES, i)
    }

    /// # Safety
    /// None: reads static data only.
    pub unsafe fn input_name<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        i: usize,
    ) -> *const c_char {
        name_at(&G::INPUT_CNAMES, i)
    }

    /// # Safety
    /// `p` is NULL or `len` writable doubles.
    pub unsafe fn default_parameters<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        p: *mut f64,
        len: usize,
    ) -> Status {
        guard(|| {
            let defaults = G::Params::default();
            let values = defaults.as_slice();
            if p.is_null() || len < values.len() {
                return Status::InvalidArgument;
            }
            // SAFETY: p has at least len >= NP writable doubles.
            unsafe { core::slice::from_raw_parts_mut(p, values.len()) }.copy_from_slice(values);
            Status::Ok
        })
    }

    /// # Safety
    /// `parameters` NULL or NP doubles, `out` NULL or writable.
    pub unsafe fn estimator_new<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        method: MethodCode,
        parameters: *const f64,
        bandwidth_hz: f64,
        out: *mut *mut Handle<G, NQ, NV, NU, NF>,
    ) -> Status {
        guard(|| {
            if out.is_null() {
                return Status::InvalidArgument;
            }
            // SAFETY: forwarded from the caller.
            match unsafe { create::<G, NQ, NV, NU, NF>(method, parameters, bandwidth_hz, true) } {
                Ok(handle) => {
                    // SAFETY: out is non-NULL and writable.
                    unsafe { *out = Box::into_raw(Box::new(handle)) };
                    Status::Ok
                }
                Err(status) => status,
            }
        })
    }

    /// # Safety
    /// `e` is NULL or a handle-sized region.
    pub unsafe fn estimator_free<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
    ) {
        let _ = guard(|| {
            // SAFETY: forwarded from the caller.
            if !unsafe { live(e) } {
                return Status::InvalidArgument;
            }
            // SAFETY: a live handle (checked above).
            if unsafe { (*e).on_heap } {
                // SAFETY: live, so made by Box::into_raw in `estimator_new`;
                // the cleared word makes a later call with it fail cleanly
                // while the allocator leaves the memory alone.
                unsafe {
                    core::ptr::addr_of_mut!((*e).magic).write_volatile(0);
                    drop(Box::from_raw(e));
                }
            }
            Status::Ok
        });
    }

    /// # Safety
    /// `e` is NULL or a handle-sized region.
    pub unsafe fn estimator_reset<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
    ) -> Status {
        // SAFETY: forwarded from the caller.
        unsafe {
            with(e, |h| {
                match &mut h.estimator {
                    Kind::Causal(est) => est.reset(),
                    Kind::FixedLag(l) => {
                        l.smoother.reset();
                        l.ready.clear();
                    }
                }
                h.output_time = f64::NAN;
                Status::Ok
            })
        }
    }

    /// # Safety
    /// `e` is NULL or a handle-sized region, `parameters` NULL or NP doubles.
    pub unsafe fn estimator_set_parameters<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
        parameters: *const f64,
    ) -> Status {
        if parameters.is_null() {
            return Status::InvalidArgument;
        }
        // SAFETY: forwarded from the caller; parameters is non-NULL.
        unsafe {
            with(e, |h| match model_from::<G, NQ, NV, NU, NF>(parameters) {
                Ok(model) => {
                    match &mut h.estimator {
                        Kind::Causal(est) => est.set_model(model),
                        Kind::FixedLag(l) => l.smoother.set_model(model),
                    }
                    Status::Ok
                }
                Err(status) => status,
            })
        }
    }

    /// # Safety
    /// `e` is NULL or a handle-sized region; q, v, u NULL or NQ, NV, NU
    /// doubles; force NULL or NF writable doubles; sigma_min and
    /// has_estimate NULL or writable.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub unsafe fn estimator_update<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
        t: f64,
        q: *const f64,
        v: *const f64,
        u: *const f64,
        force: *mut f64,
        sigma_min: *mut f64,
        has_estimate: *mut c_int,
    ) -> Status {
        if q.is_null() || v.is_null() || u.is_null() || force.is_null() || has_estimate.is_null() {
            return Status::InvalidArgument;
        }
        // SAFETY: the arrays have the documented lengths (caller contract).
        let (q, v, u) = unsafe {
            (
                SVector::<f64, NQ>::from_column_slice(core::slice::from_raw_parts(q, NQ)),
                SVector::<f64, NV>::from_column_slice(core::slice::from_raw_parts(v, NV)),
                SVector::<f64, NU>::from_column_slice(core::slice::from_raw_parts(u, NU)),
            )
        };
        // SAFETY: forwarded from the caller; the output pointers are
        // non-NULL (sigma_min may be NULL and is then skipped).
        unsafe {
            with(e, |h| match &mut h.estimator {
                Kind::Causal(est) => match est.update(t, &q, &v, &u) {
                    Ok(estimate) => {
                        write_estimate(estimate, force, sigma_min, has_estimate);
                        h.output_time = t;
                        Status::Ok
                    }
                    Err(error) => error.status(),
                },
                Kind::FixedLag(l) => {
                    let ready = &mut l.ready;
                    // A divergence takes the sample (without an estimate) and
                    // restarts the filter: the outputs are written all the same,
                    // one sample out per sample in.
                    let status = match l.smoother.update(t, &q, &v, &u, None, &mut |s| ready.push_back(s)) {
                        Ok(()) => Status::Ok,
                        Err(error @ estimator::Error::FilterDiverged { .. }) => error.status(),
                        Err(error) => return error.status(),
                    };
                    match l.ready.pop_front() {
                        Some(s) => {
                            write_estimate(s.estimate.as_ref(), force, sigma_min, has_estimate);
                            h.output_time = s.t;
                        }
                        None => {
                            *has_estimate = 0;
                            h.output_time = f64::NAN;
                        }
                    }
                    status
                }
            })
        }
    }

    /// # Safety
    /// None.
    pub unsafe fn estimator_size<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >() -> usize {
        core::mem::size_of::<Handle<G, NQ, NV, NU, NF>>()
    }

    /// # Safety
    /// None.
    pub unsafe fn estimator_align<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >() -> usize {
        core::mem::align_of::<Handle<G, NQ, NV, NU, NF>>()
    }

    /// # Safety
    /// `storage` NULL or `size` writable bytes; `parameters` NULL or NP
    /// doubles; `out` NULL or writable.
    pub unsafe fn estimator_init<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        storage: *mut c_void,
        size: usize,
        method: MethodCode,
        parameters: *const f64,
        bandwidth_hz: f64,
        out: *mut *mut Handle<G, NQ, NV, NU, NF>,
    ) -> Status {
        guard(|| {
            let slot = storage.cast::<Handle<G, NQ, NV, NU, NF>>();
            if storage.is_null()
                || out.is_null()
                || size < core::mem::size_of::<Handle<G, NQ, NV, NU, NF>>()
                || !slot.is_aligned()
            {
                return Status::InvalidArgument;
            }
            // SAFETY: forwarded from the caller.
            match unsafe { create::<G, NQ, NV, NU, NF>(method, parameters, bandwidth_hz, false) } {
                Ok(handle) => {
                    // SAFETY: storage is large enough, aligned and writable
                    // (checked above); the handle owns no heap memory, so it
                    // never needs dropping.
                    unsafe {
                        slot.write(handle);
                        *out = slot;
                    }
                    Status::Ok
                }
                Err(status) => status,
            }
        })
    }

    /// # Safety
    /// `e` is NULL or a handle-sized region.
    pub unsafe fn estimator_set_lag<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
        lag_s: f64,
    ) -> Status {
        // SAFETY: forwarded from the caller.
        unsafe {
            with(e, |h| match &mut h.estimator {
                Kind::FixedLag(l) => match Lagged::new(*l.smoother.model(), lag_s) {
                    Ok(new) => {
                        *l = new;
                        h.output_time = f64::NAN;
                        Status::Ok
                    }
                    Err(status) => status,
                },
                Kind::Causal(_) => Status::InvalidArgument,
            })
        }
    }

    /// # Safety
    /// `e` is NULL or a handle-sized region; `t` NULL or writable.
    pub unsafe fn estimator_output_time<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
        t: *mut f64,
    ) -> Status {
        if t.is_null() {
            return Status::InvalidArgument;
        }
        // SAFETY: forwarded from the caller; t is non-NULL and writable.
        unsafe {
            with(e, |h| {
                *t = h.output_time;
                Status::Ok
            })
        }
    }

    /// # Safety
    /// `e` is NULL or a handle-sized region; force NULL or NF writable
    /// doubles; t, sigma_min, has_estimate and held NULL or writable.
    pub unsafe fn estimator_flush<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        e: *mut Handle<G, NQ, NV, NU, NF>,
        t: *mut f64,
        force: *mut f64,
        sigma_min: *mut f64,
        has_estimate: *mut c_int,
        held: *mut c_int,
    ) -> Status {
        if t.is_null() || force.is_null() || has_estimate.is_null() || held.is_null() {
            return Status::InvalidArgument;
        }
        // SAFETY: forwarded from the caller; the outputs are non-NULL and writable.
        unsafe {
            with(e, |h| {
                let next = match &mut h.estimator {
                    Kind::FixedLag(l) => {
                        if l.ready.is_empty() {
                            let ready = &mut l.ready;
                            l.smoother.finish(&mut |s| ready.push_back(s));
                        }
                        l.ready.pop_front()
                    }
                    Kind::Causal(_) => None,
                };
                match next {
                    Some(s) => {
                        write_estimate(s.estimate.as_ref(), force, sigma_min, has_estimate);
                        *t = s.t;
                        h.output_time = s.t;
                        *held = 1;
                    }
                    None => *held = 0,
                }
                Status::Ok
            })
        }
    }

    /// # Safety
    /// None: returns static strings.
    pub unsafe fn status_message(status: StatusCode) -> *const c_char {
        message(status.0).as_ptr()
    }
}

/// Defines one row of the per-model table for one model.
macro_rules! define_model_function {
    ($model:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal;
     doc: $doc:literal, c: ($ret:literal, $params:literal),
     fn $name:ident($($arg:ident: $t:ty),*) -> $r:ty;) => {
        #[doc = concat!("`am_", stringify!($model), "_", stringify!($name), "`: see `include/am.h`.")]
        ///
        /// # Safety
        /// The contract that `include/am.h` states for it.
        #[export_name = concat!("am_", stringify!($model), "_", stringify!($name))]
        pub unsafe extern "C" fn $name($($arg: $t),*) -> $r {
            // SAFETY: forwarded from the caller.
            unsafe { $crate::imp::$name::<$ty, $nq, $nv, $nu, $nf>($($arg),*) }
        }
    };
}

/// Defines one row of the global table.
macro_rules! define_global_function {
    (doc: $doc:literal, c: ($ret:literal, $params:literal), fn $name:ident($($arg:ident: $t:ty),*) -> $r:ty;) => {
        #[doc = concat!("`am_", stringify!($name), "`: see `include/am.h`.")]
        ///
        /// # Safety
        /// The contract that `include/am.h` states for it.
        #[export_name = concat!("am_", stringify!($name))]
        pub unsafe extern "C" fn $name($($arg: $t),*) -> $r {
            // SAFETY: forwarded from the caller.
            unsafe { imp::$name($($arg),*) }
        }
    };
}

am_global_functions!(define_global_function!());

/// The C functions of one model, in a module named after it.
macro_rules! model_api {
    ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
        #[doc = concat!("The C functions of model `", stringify!($name), "` (`am_", stringify!($name), "_*`).")]
        pub mod $name {
            #[allow(unused_imports)]
            use core::ffi::{c_char, c_int, c_void};

            #[allow(unused_imports)]
            use $crate::{MethodCode, Status};

            #[doc = concat!("`am_", stringify!($name), "_estimator`: the model's opaque estimator.")]
            pub type Estimator = $crate::Handle<$ty, $nq, $nv, $nu, $nf>;

            const _: () = $crate::check_storage::<$ty, $nq, $nv, $nu, $nf>();

            am_model_functions!(define_model_function!($name, $ty, $nq, $nv, $nu, $nf;));
        }
    };
}

estimator::for_each_model!(model_api);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_has_its_own_message() {
        let messages: Vec<&str> = Status::ALL.iter().map(|s| message(*s as c_int).to_str().unwrap()).collect();
        for (i, m) in messages.iter().enumerate() {
            assert!(!messages[..i].contains(m), "status {i} shares its message");
        }
        let past = Status::ALL.len() as c_int;
        assert_eq!(message(past).to_str().unwrap(), "unknown status");
        assert_eq!(message(-1).to_str().unwrap(), "unknown status");
    }

    #[test]
    fn unknown_methods_are_refused() {
        assert_eq!(method_of(MethodCode(0)), Some(Method::Static));
        assert_eq!(method_of(MethodCode(5)), Some(Method::Weighted));
        assert_eq!(method_of(MethodCode(6)), Some(Method::Kalman));
        assert_eq!(method_of(MethodCode(7)), Some(Method::FixedLag));
        assert_eq!(method_of(MethodCode(8)), None);
        assert_eq!(method_of(MethodCode(-1)), None);
    }

    #[test]
    fn magic_words_differ_between_models() {
        assert_ne!(
            Handle::<estimator::planar4::Planar4, 7, 7, 4, 2>::MAGIC,
            Handle::<estimator::planar2::Planar2, 5, 5, 4, 2>::MAGIC
        );
    }
}
