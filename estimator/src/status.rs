//! The result of every fallible call of the C ABI (`am_status` in `am.h`):
//! one list of values, names and messages, read by the C library and by
//! the header writer. [`crate::Error::status`] maps every error variant to
//! one of them by an exhaustive match, so a new variant does not compile
//! until it has a status. Self-contained (no `crate::` paths): the header
//! writer includes this file.

use core::ffi::CStr;

/// A status code. The values are stable; new ones are appended.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// Success.
    Ok = 0,
    /// An input holds NaN or an infinity.
    NotFinite = 1,
    /// A tendon tension is negative.
    NegativeTension = 2,
    /// A sample's time does not follow the previous one.
    TimeNotIncreasing = 3,
    /// A NULL pointer, an unknown method, a buffer or storage too small, a
    /// setting out of range, or a handle that is not a live estimator.
    InvalidArgument = 4,
    /// Parameters the model refuses (a negative mass, a non-physical inertia).
    InvalidParameters = 5,
    /// The generated code failed or produced a non-finite value.
    GeneratedCodeFailed = 6,
    /// A bug: a panic was caught at the boundary.
    Internal = 7,
    /// A spatial model's attitude quaternion is off unit norm.
    QuaternionNotUnit = 8,
    /// A sample interval far shorter than the recent ones; the sample was skipped.
    IrregularInterval = 9,
    /// The Kalman filter diverged: reset it.
    FilterDiverged = 10,
    /// A finite value outside the physical plausibility bounds; the sample was refused.
    Implausible = 11,
    /// A sample interval longer than the plausibility bound; the sample was refused.
    TimeJump = 12,
}

impl Status {
    /// Every status, in value order.
    pub const ALL: [Status; 13] = [
        Status::Ok,
        Status::NotFinite,
        Status::NegativeTension,
        Status::TimeNotIncreasing,
        Status::InvalidArgument,
        Status::InvalidParameters,
        Status::GeneratedCodeFailed,
        Status::Internal,
        Status::QuaternionNotUnit,
        Status::IrregularInterval,
        Status::FilterDiverged,
        Status::Implausible,
        Status::TimeJump,
    ];

    /// The status with value `code`, if there is one.
    pub fn from_code(code: i32) -> Option<Status> {
        Status::ALL.into_iter().find(|s| *s as i32 == code)
    }

    /// Its name in C (`AM_OK`).
    pub const fn c_name(self) -> &'static str {
        match self {
            Status::Ok => "AM_OK",
            Status::NotFinite => "AM_NOT_FINITE",
            Status::NegativeTension => "AM_NEGATIVE_TENSION",
            Status::TimeNotIncreasing => "AM_TIME_NOT_INCREASING",
            Status::InvalidArgument => "AM_INVALID_ARGUMENT",
            Status::InvalidParameters => "AM_INVALID_PARAMETERS",
            Status::GeneratedCodeFailed => "AM_GENERATED_CODE_FAILED",
            Status::Internal => "AM_INTERNAL",
            Status::QuaternionNotUnit => "AM_QUATERNION_NOT_UNIT",
            Status::IrregularInterval => "AM_IRREGULAR_INTERVAL",
            Status::FilterDiverged => "AM_FILTER_DIVERGED",
            Status::Implausible => "AM_IMPLAUSIBLE",
            Status::TimeJump => "AM_TIME_JUMP",
        }
    }

    /// What it means, as `am_status_message` returns it and the header
    /// prints it.
    pub const fn message(self) -> &'static CStr {
        match self {
            Status::Ok => c"success",
            Status::NotFinite => c"an input holds NaN or an infinity",
            Status::NegativeTension => c"a tendon tension is negative: a tendon can only pull",
            Status::TimeNotIncreasing => c"the sample's time does not follow the previous sample's",
            Status::InvalidArgument => {
                c"invalid argument: a NULL pointer, an unknown method, a buffer or storage too small, a setting out of range, or a handle that is not a live estimator"
            }
            Status::InvalidParameters => {
                c"invalid parameters: a value outside its constraint (e.g. a negative mass) or an inertia that is not a rigid body's"
            }
            Status::GeneratedCodeFailed => c"the generated code failed or produced a non-finite value",
            Status::Internal => c"internal error (a bug): please report it; reset the estimator before using it again",
            Status::QuaternionNotUnit => {
                c"the attitude quaternion's norm is off 1 by more than AM_QUATERNION_TOLERANCE"
            }
            Status::IrregularInterval => {
                c"the sample interval is under 1/AM_SHORT_INTERVAL_FACTOR of the recent median; the sample was skipped"
            }
            Status::FilterDiverged => {
                c"the Kalman filter diverged (innovations far outside their covariance): reset it"
            }
            Status::Implausible => {
                c"a value lies outside its physical plausibility bound (a unit mistake or a corrupted sample); the sample was refused"
            }
            Status::TimeJump => {
                c"the sample's time jumps further than a sample interval may; the sample was refused (if the next one follows it, the estimator restarts there)"
            }
        }
    }
}
