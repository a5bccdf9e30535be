//! The numeric limits the input checks apply, in one self-contained file
//! (no `crate::` paths): the C header writer includes it too, so that
//! `am.h` prints these values instead of repeating them.

/// A quaternion whose norm is off 1 by more than this is an input error;
/// within it, it is normalised.
pub const QUATERNION_TOLERANCE: f64 = 1e-3;

/// Sample intervals in the running median of the interval monitor.
pub const INTERVAL_WINDOW: usize = 15;
/// Intervals needed before any is judged.
pub const MIN_INTERVAL_HISTORY: usize = 5;
/// An interval shorter than median / this is rejected.
pub const SHORT_INTERVAL_FACTOR: f64 = 4.0;
/// An interval longer than this x median restarts differencing.
pub const GAP_FACTOR: f64 = 4.0;
