// Every function of the C ABI, written once: its documentation, its C
// declaration and its Rust signature. Two programs read this table through
// the callback macros below: the library (`lib.rs`), which defines each
// function with its Rust signature and the C symbol
// `am_<model>_<name>`, and the header writer (`header/`), which declares
// each one in `include/am.h` from its C text. The abi test checks that the
// Rust types and the C text agree, and that the library exports exactly
// what the header declares.
//
// In the C text and the docs, `{m}` is the model's name, `{M}` the same in
// capitals and `{e}` its estimator type (`am_{m}_estimator`).
//
// Self-contained (no `crate::` paths): the header writer includes it.

/// Invokes `$callback!` once per function every model has, with the
/// arguments given first, then the function's row of the table.
macro_rules! am_model_functions {
    ($callback:ident!($($arg:tt)*)) => {
        $callback! { $($arg)*
            doc: "The name of parameter i (0 <= i < AM_{M}_NP), a static string; NULL past the end.",
            c: ("const char *", "size_t i"),
            fn parameter_name(i: usize) -> *const c_char;
        }
        $callback! { $($arg)*
            doc: "The log-column name of coordinate i (0 <= i < AM_{M}_NQ); NULL past the end.",
            c: ("const char *", "size_t i"),
            fn coordinate_name(i: usize) -> *const c_char;
        }
        $callback! { $($arg)*
            doc: "The log-column name of speed i (0 <= i < AM_{M}_NV); NULL past the end.",
            c: ("const char *", "size_t i"),
            fn velocity_name(i: usize) -> *const c_char;
        }
        $callback! { $($arg)*
            doc: "The log-column name of input i (0 <= i < AM_{M}_NU); NULL past the end.",
            c: ("const char *", "size_t i"),
            fn input_name(i: usize) -> *const c_char;
        }
        $callback! { $($arg)*
            doc: "Writes the geometry file's AM_{M}_NP parameters into p.\nAM_INVALID_ARGUMENT if p is NULL or len < AM_{M}_NP.",
            c: ("am_status", "double *p, size_t len"),
            fn default_parameters(p: *mut f64, len: usize) -> Status;
        }
        $callback! { $($arg)*
            doc: "Creates an estimator on the heap in *out; release it with am_{m}_estimator_free.\nparameters: AM_{M}_NP values (copied), or NULL for the defaults.\nbandwidth_hz: corner frequency [Hz] of AM_METHOD_DYNAMIC_FILTERED and AM_METHOD_MOMENTUM,\nfinite and > 0 (ignored by the other methods).\nAM_INVALID_ARGUMENT: out NULL, unknown method, bad bandwidth; AM_INVALID_PARAMETERS:\nparameters the model refuses. On error *out is untouched.",
            c: ("am_status", "am_method method, const double *parameters, double bandwidth_hz, {e} **out"),
            fn estimator_new(method: MethodCode, parameters: *const f64, bandwidth_hz: f64, out: *mut *mut Estimator) -> Status;
        }
        $callback! { $($arg)*
            doc: "Releases an estimator made by am_{m}_estimator_new. NULL is a no-op, and so is a\nhandle made by am_{m}_estimator_init (its storage is the caller's) or one that is not\na live estimator. After it, every call with the handle returns AM_INVALID_ARGUMENT as\nlong as its memory has not been reused.",
            c: ("void", "{e} *e"),
            fn estimator_free(e: *mut Estimator) -> ();
        }
        $callback! { $($arg)*
            doc: "Forgets every sample: the next update starts afresh.\nAM_INVALID_ARGUMENT for NULL or a handle that is not a live estimator of this model.",
            c: ("am_status", "{e} *e"),
            fn estimator_reset(e: *mut Estimator) -> Status;
        }
        $callback! { $($arg)*
            doc: "Replaces the parameters (AM_{M}_NP values, copied, validated) and keeps the state:\na payload change does not reset the observer. AM_INVALID_ARGUMENT for NULL,\nAM_INVALID_PARAMETERS (and nothing changes) for values the model refuses.",
            c: ("am_status", "{e} *e, const double *parameters"),
            fn estimator_set_parameters(e: *mut Estimator, parameters: *const f64) -> Status;
        }
        $callback! { $($arg)*
            doc: "Feeds one sample: time t [s] (strictly increasing), q (AM_{M}_NQ), v (AM_{M}_NV),\nand u (AM_{M}_NU), the input applied from t until the next sample (zero-order hold).\nOn an estimate: force (AM_{M}_NF) [N], *sigma_min (smallest singular value of J_EE^T;\nsigma_min may be NULL) and *has_estimate = 1. While the method has no estimate yet\n(the dynamic methods' first sample, after a gap in the times) *has_estimate = 0 and\nforce and *sigma_min are left untouched. q, v, u, force, has_estimate must not be NULL.\nAllocates nothing. On error the estimator is unchanged.\nAM_METHOD_FIXED_LAG: the outputs are of the sample the lag back (am_{m}_estimator_output_time;\n*has_estimate = 0 until the first has come out); at the end of a log, am_{m}_estimator_flush\nhands on the rest. AM_FILTER_DIVERGED from it says that the filter restarted by itself at\nthis sample (it is taken, without an estimate; nothing to reset), the outputs written as on AM_OK.",
            c: ("am_status", "{e} *e, double t, const double *q, const double *v, const double *u, double *force, double *sigma_min, int *has_estimate"),
            fn estimator_update(e: *mut Estimator, t: f64, q: *const f64, v: *const f64, u: *const f64, force: *mut f64, sigma_min: *mut f64, has_estimate: *mut c_int) -> Status;
        }
        $callback! { $($arg)*
            doc: "AM_METHOD_FIXED_LAG: sets the lag [s] (finite, >= 0; 0.05 when made) and starts afresh\n(the samples held are forgotten: flush them first). It allocates the new window, for a\nlag's worth of samples at up to 10 kHz. AM_INVALID_ARGUMENT for another method, a bad lag\nor NULL; then nothing changes.",
            c: ("am_status", "{e} *e, double lag_s"),
            fn estimator_set_lag(e: *mut Estimator, lag_s: f64) -> Status;
        }
        $callback! { $($arg)*
            doc: "Writes to *t the time of the sample that the last update's (or flush's) outputs belong\nto: the update's own t for every method but AM_METHOD_FIXED_LAG, whose estimate is of the\nsample the lag back; NaN while no sample has come out. AM_INVALID_ARGUMENT for NULL.",
            c: ("am_status", "{e} *e, double *t"),
            fn estimator_output_time(e: *mut Estimator, t: *mut f64) -> Status;
        }
        $callback! { $($arg)*
            doc: "AM_METHOD_FIXED_LAG at the end of a log: hands on the next sample still held, smoothed\nwith every sample fed, oldest first: *held = 1, *t its time and force, *sigma_min and\n*has_estimate as am_{m}_estimator_update writes them. *held = 0 when none is left (always,\nfor the other methods); updates may follow, as a continuing stream. t, force,\nhas_estimate and held must not be NULL; sigma_min may be.",
            c: ("am_status", "{e} *e, double *t, double *force, double *sigma_min, int *has_estimate, int *held"),
            fn estimator_flush(e: *mut Estimator, t: *mut f64, force: *mut f64, sigma_min: *mut f64, has_estimate: *mut c_int, held: *mut c_int) -> Status;
        }
        $callback! { $($arg)*
            doc: "For targets without a heap: the bytes of an estimator's storage (at most\nAM_{M}_ESTIMATOR_SIZE, which static storage can be declared with).",
            c: ("size_t", "void"),
            fn estimator_size() -> usize;
        }
        $callback! { $($arg)*
            doc: "The alignment an estimator's storage needs (at most AM_{M}_ESTIMATOR_ALIGN).",
            c: ("size_t", "void"),
            fn estimator_align() -> usize;
        }
        $callback! { $($arg)*
            doc: "Builds an estimator in caller storage (at least am_{m}_estimator_size() bytes, aligned\nto am_{m}_estimator_align()) and points *out at it; arguments as for _new. The storage\nmust outlive every use of *out; there is no free (the estimator holds no heap memory).\nAM_INVALID_ARGUMENT for NULL, too small or misaligned storage, and for\nAM_METHOD_FIXED_LAG, whose window is sized by its lag (use _new).",
            c: ("am_status", "void *storage, size_t size, am_method method, const double *parameters, double bandwidth_hz, {e} **out"),
            fn estimator_init(storage: *mut c_void, size: usize, method: MethodCode, parameters: *const f64, bandwidth_hz: f64, out: *mut *mut Estimator) -> Status;
        }
    };
}

/// Invokes `$callback!` once per function that belongs to no model.
macro_rules! am_global_functions {
    ($callback:ident!($($arg:tt)*)) => {
        $callback! { $($arg)*
            doc: "A static, NUL-terminated message for `status` (\"unknown status\" for other values).",
            c: ("const char *", "am_status status"),
            fn status_message(status: StatusCode) -> *const c_char;
        }
    };
}
