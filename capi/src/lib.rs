//! The C ABI over the estimator crate: `libam.a`, `libam.so` and
//! `include/am.h`, for C and C++ flight stacks.
//!
//! A thin layer with no estimator logic of its own: every function checks
//! its pointers, turns C arrays into the estimator's fixed-size vectors,
//! calls the Rust API ([`estimator::AnyEstimator`]) and maps its typed
//! errors to `am_status`. Every model in `generated/` gets the same set of
//! functions with its own prefix (`am_planar4_*`, `am_spatial4_*`), written
//! once here by a macro. No panic unwinds into C: each entry point catches
//! one and returns `AM_INTERNAL`. There is no global mutable state; one
//! estimator must not be used by two threads at once, different estimators
//! may be used by different threads freely.
//!
//! The header is generated from the same model data by [`header`]; the
//! `header` test fails when the committed `include/am.h` is stale.

#![allow(non_camel_case_types)]

use core::ffi::{c_char, c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};

use estimator::nalgebra::SVector;
use estimator::{AnyEstimator, Error, ForceEstimator, GeneratedModel, Method, Model, Parameters};

pub mod header;

/// The result of every fallible call (C: `am_status`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum am_status {
    /// Success.
    AM_OK = 0,
    /// An input holds NaN or an infinity.
    AM_NOT_FINITE = 1,
    /// A tendon tension is negative.
    AM_NEGATIVE_TENSION = 2,
    /// A sample's time does not follow the previous one.
    AM_TIME_NOT_INCREASING = 3,
    /// A NULL pointer, an unknown method, a buffer or storage too small, a
    /// bandwidth that is not finite and positive.
    AM_INVALID_ARGUMENT = 4,
    /// Parameters the model refuses (a negative mass, a non-physical inertia).
    AM_INVALID_PARAMETERS = 5,
    /// The generated code failed or produced a non-finite value.
    AM_GENERATED_CODE_FAILED = 6,
    /// A bug: a panic was caught at the boundary.
    AM_INTERNAL = 7,
    /// A spatial model's attitude quaternion has a norm off 1 by more than 1e-3.
    AM_QUATERNION_NOT_UNIT = 8,
    /// A sample interval far shorter than the recent ones; the sample was skipped.
    AM_IRREGULAR_INTERVAL = 9,
    /// The Kalman filter diverged: reset it.
    AM_FILTER_DIVERGED = 10,
}

/// The estimation methods (C: `am_method`), by value: the sample-by-sample ones.
pub const METHODS: [Method; 7] = [
    Method::Static,
    Method::Dynamic,
    Method::DynamicFiltered,
    Method::Momentum,
    Method::ArmOnly,
    Method::Weighted,
    Method::Kalman,
];

fn status_of(e: &Error) -> am_status {
    use estimator::Status;
    match e.status() {
        Status::Ok => am_status::AM_OK,
        Status::NotFinite => am_status::AM_NOT_FINITE,
        Status::NegativeTension => am_status::AM_NEGATIVE_TENSION,
        Status::TimeNotIncreasing => am_status::AM_TIME_NOT_INCREASING,
        Status::InvalidArgument => am_status::AM_INVALID_ARGUMENT,
        Status::InvalidParameters => am_status::AM_INVALID_PARAMETERS,
        Status::GeneratedCodeFailed => am_status::AM_GENERATED_CODE_FAILED,
        Status::Internal => am_status::AM_INTERNAL,
        Status::QuaternionNotUnit => am_status::AM_QUATERNION_NOT_UNIT,
        Status::IrregularInterval => am_status::AM_IRREGULAR_INTERVAL,
        Status::FilterDiverged => am_status::AM_FILTER_DIVERGED,
    }
}

/// A static message for every status (and one for values that are none).
pub fn message(status: c_int) -> &'static core::ffi::CStr {
    match status {
        0 => c"success",
        1 => c"an input holds NaN or an infinity",
        2 => c"a tendon tension is negative: a tendon can only pull",
        3 => c"the sample's time does not follow the previous sample's",
        4 => c"invalid argument: a NULL pointer, an unknown method, a buffer or storage too small, or a bandwidth that is not finite and positive",
        5 => c"invalid parameters: a value outside its constraint (e.g. a negative mass) or an inertia that is not a rigid body's",
        6 => c"the generated code failed or produced a non-finite value",
        7 => c"internal error (a bug): please report it; reset the estimator before using it again",
        8 => c"the attitude quaternion's norm is off 1 by more than 1e-3",
        9 => c"the sample interval is far shorter than the recent ones; the sample was skipped",
        10 => c"the Kalman filter diverged (innovations far outside their covariance): reset it",
        _ => c"unknown status",
    }
}

/// `const char *am_status_message(am_status status)`.
#[no_mangle]
pub extern "C" fn am_status_message(status: c_int) -> *const c_char {
    message(status).as_ptr()
}

/// Runs `f`, turning a panic into `AM_INTERNAL` (no unwinding into C).
fn guard(f: impl FnOnce() -> am_status) -> am_status {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(am_status::AM_INTERNAL)
}

fn method_of(method: c_int) -> Option<Method> {
    usize::try_from(method).ok().and_then(|i| METHODS.get(i).copied())
}

/// The estimator behind a C handle.
pub struct Handle<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
{
    estimator: AnyEstimator<G, NQ, NV, NU, NF>,
    /// Made by `_new` (freed by `_free`) rather than `_init` in caller storage.
    on_heap: bool,
}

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
) -> Result<Model<G, NQ, NV, NU, NF>, am_status> {
    let mut params = G::Params::default();
    if !p.is_null() {
        let n = params.as_slice().len();
        // SAFETY: the caller provides NP doubles (documented in am.h).
        params.as_mut_slice().copy_from_slice(unsafe { core::slice::from_raw_parts(p, n) });
    }
    Model::new(params).map_err(|e| status_of(&e))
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
    method: c_int,
    parameters: *const f64,
    bandwidth_hz: f64,
    on_heap: bool,
) -> Result<Handle<G, NQ, NV, NU, NF>, am_status> {
    let method = method_of(method).ok_or(am_status::AM_INVALID_ARGUMENT)?;
    // SAFETY: forwarded from the caller.
    let model = unsafe { model_from::<G, NQ, NV, NU, NF>(parameters)? };
    let estimator = AnyEstimator::new(method, model, bandwidth_hz).map_err(|e| status_of(&e))?;
    Ok(Handle { estimator, on_heap })
}

/// `_new`: a heap-allocated estimator in `*out`.
///
/// # Safety
/// As documented in am.h: `parameters` NULL or NP doubles, `out` NULL or writable.
pub unsafe fn new<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    method: c_int,
    parameters: *const f64,
    bandwidth_hz: f64,
    out: *mut *mut Handle<G, NQ, NV, NU, NF>,
) -> am_status {
    guard(|| {
        if out.is_null() {
            return am_status::AM_INVALID_ARGUMENT;
        }
        // SAFETY: forwarded from the caller.
        match unsafe { create::<G, NQ, NV, NU, NF>(method, parameters, bandwidth_hz, true) } {
            Ok(handle) => {
                // SAFETY: out is non-NULL and writable.
                unsafe { *out = Box::into_raw(Box::new(handle)) };
                am_status::AM_OK
            }
            Err(status) => status,
        }
    })
}

/// `_init`: an estimator built in caller-provided storage.
///
/// # Safety
/// As documented in am.h: `storage` NULL or `size` writable bytes.
pub unsafe fn init<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    storage: *mut c_void,
    size: usize,
    method: c_int,
    parameters: *const f64,
    bandwidth_hz: f64,
    out: *mut *mut Handle<G, NQ, NV, NU, NF>,
) -> am_status {
    guard(|| {
        let align = core::mem::align_of::<Handle<G, NQ, NV, NU, NF>>();
        if storage.is_null()
            || out.is_null()
            || size < core::mem::size_of::<Handle<G, NQ, NV, NU, NF>>()
            || (storage as usize) % align != 0
        {
            return am_status::AM_INVALID_ARGUMENT;
        }
        // SAFETY: forwarded from the caller.
        match unsafe { create::<G, NQ, NV, NU, NF>(method, parameters, bandwidth_hz, false) } {
            Ok(handle) => {
                let slot = storage.cast::<Handle<G, NQ, NV, NU, NF>>();
                // SAFETY: storage is large enough, aligned and writable (checked
                // above); the handle owns no heap memory, so it never needs dropping.
                unsafe {
                    slot.write(handle);
                    *out = slot;
                }
                am_status::AM_OK
            }
            Err(status) => status,
        }
    })
}

/// `_free`: drops a heap estimator; NULL and storage-initialised handles are left alone.
///
/// # Safety
/// `e` is NULL or a live handle from `_new` or `_init`.
pub unsafe fn free<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    e: *mut Handle<G, NQ, NV, NU, NF>,
) {
    let _ = guard(|| {
        // SAFETY: e is NULL or a live handle (caller contract).
        if let Some(handle) = unsafe { e.as_ref() } {
            if handle.on_heap {
                // SAFETY: made by Box::into_raw in `new`.
                drop(unsafe { Box::from_raw(e) });
            }
        }
        am_status::AM_OK
    });
}

/// # Safety
/// `e` is NULL or a live handle.
unsafe fn with<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    e: *mut Handle<G, NQ, NV, NU, NF>,
    f: impl FnOnce(&mut AnyEstimator<G, NQ, NV, NU, NF>) -> am_status,
) -> am_status {
    guard(|| {
        // SAFETY: e is NULL or a live handle, used by one thread (caller contract).
        match unsafe { e.as_mut() } {
            Some(handle) => f(&mut handle.estimator),
            None => am_status::AM_INVALID_ARGUMENT,
        }
    })
}

/// `_reset`: forgets every sample.
///
/// # Safety
/// `e` is NULL or a live handle.
pub unsafe fn reset<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    e: *mut Handle<G, NQ, NV, NU, NF>,
) -> am_status {
    // SAFETY: forwarded from the caller.
    unsafe {
        with(e, |est| {
            est.reset();
            am_status::AM_OK
        })
    }
}

/// `_set_parameters`: new parameters (NP doubles), validated; the state is kept.
///
/// # Safety
/// `e` is NULL or a live handle, `parameters` NULL or NP doubles.
pub unsafe fn set_parameters<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    e: *mut Handle<G, NQ, NV, NU, NF>,
    parameters: *const f64,
) -> am_status {
    if parameters.is_null() {
        return am_status::AM_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded from the caller; parameters is non-NULL.
    unsafe {
        with(e, |est| match model_from::<G, NQ, NV, NU, NF>(parameters) {
            Ok(model) => {
                est.set_model(model);
                am_status::AM_OK
            }
            Err(status) => status,
        })
    }
}

/// `_update`: one sample.
///
/// # Safety
/// `e` is NULL or a live handle; q, v, u NULL or NQ, NV, NU doubles;
/// force NULL or NF writable doubles; sigma_min and has_estimate NULL or writable.
#[allow(clippy::too_many_arguments)]
#[inline]
pub unsafe fn update<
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
) -> am_status {
    if q.is_null() || v.is_null() || u.is_null() || force.is_null() || has_estimate.is_null() {
        return am_status::AM_INVALID_ARGUMENT;
    }
    // SAFETY: the arrays have the documented lengths (caller contract).
    let (q, v, u) = unsafe {
        (
            SVector::<f64, NQ>::from_column_slice(core::slice::from_raw_parts(q, NQ)),
            SVector::<f64, NV>::from_column_slice(core::slice::from_raw_parts(v, NV)),
            SVector::<f64, NU>::from_column_slice(core::slice::from_raw_parts(u, NU)),
        )
    };
    // SAFETY: forwarded from the caller; the output pointers are non-NULL
    // (sigma_min may be NULL and is then skipped).
    unsafe {
        with(e, |est| match est.update(t, &q, &v, &u) {
            Ok(Some(estimate)) => {
                core::slice::from_raw_parts_mut(force, NF).copy_from_slice(estimate.force.as_slice());
                if !sigma_min.is_null() {
                    *sigma_min = estimate.sigma_min();
                }
                *has_estimate = 1;
                am_status::AM_OK
            }
            Ok(None) => {
                *has_estimate = 0;
                am_status::AM_OK
            }
            Err(error) => status_of(&error),
        })
    }
}

/// `_default_parameters`: the geometry file's parameters into `p` (len >= NP).
///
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
) -> am_status {
    guard(|| {
        let defaults = G::Params::default();
        let values = defaults.as_slice();
        if p.is_null() || len < values.len() {
            return am_status::AM_INVALID_ARGUMENT;
        }
        // SAFETY: p has at least len >= NP writable doubles.
        unsafe { core::slice::from_raw_parts_mut(p, values.len()) }.copy_from_slice(values);
        am_status::AM_OK
    })
}

fn name_at(names: &[&'static core::ffi::CStr], i: usize) -> *const c_char {
    names.get(i).map_or(core::ptr::null(), |n| n.as_ptr())
}

/// The C functions of one model, with its prefix.
macro_rules! model_api {
    ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
        paste::paste! {
            #[doc = concat!("`am_", stringify!($name), "_estimator`: the opaque estimator of model `", stringify!($name), "`.")]
            pub type [<am_ $name _estimator>] = Handle<$ty, $nq, $nv, $nu, $nf>;

            #[doc = "The name of parameter `i`, or NULL past the end."]
            #[no_mangle]
            pub extern "C" fn [<am_ $name _parameter_name>](i: usize) -> *const c_char {
                name_at(<$ty as GeneratedModel<$nq, $nv, $nu, $nf>>::PARAMETER_CNAMES, i)
            }

            #[doc = "The name of coordinate `i` (a log column), or NULL past the end."]
            #[no_mangle]
            pub extern "C" fn [<am_ $name _coordinate_name>](i: usize) -> *const c_char {
                name_at(&<$ty as GeneratedModel<$nq, $nv, $nu, $nf>>::COORDINATE_CNAMES, i)
            }

            #[doc = "The name of speed `i` (a log column), or NULL past the end."]
            #[no_mangle]
            pub extern "C" fn [<am_ $name _velocity_name>](i: usize) -> *const c_char {
                name_at(&<$ty as GeneratedModel<$nq, $nv, $nu, $nf>>::VELOCITY_CNAMES, i)
            }

            #[doc = "The name of input `i` (a log column), or NULL past the end."]
            #[no_mangle]
            pub extern "C" fn [<am_ $name _input_name>](i: usize) -> *const c_char {
                name_at(&<$ty as GeneratedModel<$nq, $nv, $nu, $nf>>::INPUT_CNAMES, i)
            }

            #[doc = "The geometry file's parameters."]
            /// # Safety
            /// `p` is NULL or `len` writable doubles.
            #[no_mangle]
            pub unsafe extern "C" fn [<am_ $name _default_parameters>](p: *mut f64, len: usize) -> am_status {
                // SAFETY: forwarded from the caller.
                unsafe { default_parameters::<$ty, $nq, $nv, $nu, $nf>(p, len) }
            }

            #[doc = "A new heap estimator."]
            /// # Safety
            /// See am.h.
            #[no_mangle]
            pub unsafe extern "C" fn [<am_ $name _estimator_new>](
                method: c_int,
                parameters: *const f64,
                bandwidth_hz: f64,
                out: *mut *mut [<am_ $name _estimator>],
            ) -> am_status {
                // SAFETY: forwarded from the caller.
                unsafe { new::<$ty, $nq, $nv, $nu, $nf>(method, parameters, bandwidth_hz, out) }
            }

            #[doc = "Frees a heap estimator; NULL is a no-op."]
            /// # Safety
            /// See am.h.
            #[no_mangle]
            pub unsafe extern "C" fn [<am_ $name _estimator_free>](e: *mut [<am_ $name _estimator>]) {
                // SAFETY: forwarded from the caller.
                unsafe { free::<$ty, $nq, $nv, $nu, $nf>(e) }
            }

            #[doc = "Forgets every sample."]
            /// # Safety
            /// See am.h.
            #[no_mangle]
            pub unsafe extern "C" fn [<am_ $name _estimator_reset>](e: *mut [<am_ $name _estimator>]) -> am_status {
                // SAFETY: forwarded from the caller.
                unsafe { reset::<$ty, $nq, $nv, $nu, $nf>(e) }
            }

            #[doc = "New parameters, state kept."]
            /// # Safety
            /// See am.h.
            #[no_mangle]
            pub unsafe extern "C" fn [<am_ $name _estimator_set_parameters>](
                e: *mut [<am_ $name _estimator>],
                parameters: *const f64,
            ) -> am_status {
                // SAFETY: forwarded from the caller.
                unsafe { set_parameters::<$ty, $nq, $nv, $nu, $nf>(e, parameters) }
            }

            #[doc = "One sample."]
            /// # Safety
            /// See am.h.
            #[allow(clippy::too_many_arguments)]
            #[no_mangle]
            pub unsafe extern "C" fn [<am_ $name _estimator_update>](
                e: *mut [<am_ $name _estimator>],
                t: f64,
                q: *const f64,
                v: *const f64,
                u: *const f64,
                force: *mut f64,
                sigma_min: *mut f64,
                has_estimate: *mut c_int,
            ) -> am_status {
                // SAFETY: forwarded from the caller.
                unsafe { update::<$ty, $nq, $nv, $nu, $nf>(e, t, q, v, u, force, sigma_min, has_estimate) }
            }

            #[doc = "Bytes of storage `_init` needs."]
            #[no_mangle]
            pub extern "C" fn [<am_ $name _estimator_size>]() -> usize {
                core::mem::size_of::<[<am_ $name _estimator>]>()
            }

            #[doc = "Alignment the storage of `_init` needs."]
            #[no_mangle]
            pub extern "C" fn [<am_ $name _estimator_align>]() -> usize {
                core::mem::align_of::<[<am_ $name _estimator>]>()
            }

            #[doc = "An estimator in caller storage (no heap)."]
            /// # Safety
            /// See am.h.
            #[no_mangle]
            pub unsafe extern "C" fn [<am_ $name _estimator_init>](
                storage: *mut c_void,
                size: usize,
                method: c_int,
                parameters: *const f64,
                bandwidth_hz: f64,
                out: *mut *mut [<am_ $name _estimator>],
            ) -> am_status {
                // SAFETY: forwarded from the caller.
                unsafe { init::<$ty, $nq, $nv, $nu, $nf>(storage, size, method, parameters, bandwidth_hz, out) }
            }
        }
    };
}

estimator::for_each_model!(model_api);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_has_its_own_message() {
        let messages: Vec<&str> = (0..11).map(|s| message(s).to_str().unwrap()).collect();
        for (i, m) in messages.iter().enumerate() {
            assert!(!messages[..i].contains(m), "status {i} shares its message");
        }
        assert_eq!(message(11).to_str().unwrap(), "unknown status");
        assert_eq!(message(-1).to_str().unwrap(), "unknown status");
    }

    #[test]
    fn unknown_methods_are_refused() {
        assert_eq!(method_of(0), Some(Method::Static));
        assert_eq!(method_of(5), Some(Method::Weighted));
        assert_eq!(method_of(6), Some(Method::Kalman));
        assert_eq!(method_of(7), None);
        assert_eq!(method_of(-1), None);
    }
}
