use core::fmt;

/// Everything that can go wrong in the estimator. Variants name the physical
/// cause and carry the offending value; no function of this crate panics on
/// bad input or returns NaN silently.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// An input holds NaN or an infinity: `field` is the argument (`"q"`,
    /// `"v"`, `"vd"`, `"u"`, `"f"`, `"t"`), `index` the element.
    NonFinite {
        /// The argument.
        field: &'static str,
        /// The element.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The attitude quaternion in `field` has a norm off 1 by more than
    /// [`crate::QUATERNION_TOLERANCE`] (within it, it is normalised).
    QuaternionNotUnit {
        /// The argument.
        field: &'static str,
        /// The quaternion's norm.
        norm: f64,
    },
    /// A finite value outside the physical plausibility bounds
    /// ([`crate::Plausibility`]): a unit mistake or a corrupted sample.
    Implausible {
        /// The argument (`"q"`, `"v"`, `"u"`, `"acc"`).
        field: &'static str,
        /// The element.
        index: usize,
        /// Its value.
        value: f64,
        /// The bound it exceeds.
        bound: f64,
        /// Which bound (`"max_position"`, `"thrust range"`, ...).
        limit: &'static str,
    },
    /// A sample's time is further from the previous one than
    /// [`crate::Plausibility::max_interval`]: refused, so that one absurd
    /// time stamp cannot wedge the estimator; when the next sample follows
    /// it, the clock really jumped and the estimator restarts there.
    TimeJump {
        /// The previous sample's time [s].
        previous: f64,
        /// This sample's time [s].
        current: f64,
        /// The longest interval taken [s].
        limit: f64,
    },
    /// A tendon tension is negative: a tendon can only pull.
    NegativeTension {
        /// The input's name.
        input: &'static str,
        /// Its index in u.
        index: usize,
        /// Its value [N].
        value: f64,
    },
    /// A least-squares weight is negative.
    NegativeWeight {
        /// The row.
        index: usize,
        /// The weight.
        value: f64,
    },
    /// A filter or observer bandwidth is not finite and positive [Hz].
    InvalidBandwidth {
        /// The channel.
        index: usize,
        /// The bandwidth [Hz].
        value: f64,
    },
    /// A sample's time is not after the previous one (dt <= 0).
    TimeNotIncreasing {
        /// The previous sample's time [s].
        previous: f64,
        /// This sample's time [s].
        current: f64,
    },
    /// A sample interval is far shorter than the recent median: differencing
    /// the speeds over it would amplify their noise by median / dt. The
    /// sample is not used; the next one is differenced against the last
    /// accepted sample.
    IrregularInterval {
        /// The interval the caller's time stamps give [s].
        dt: f64,
        /// The median of the recent intervals [s].
        median: f64,
    },
    /// A parameter violates its constraint (e.g. a mass that is not positive).
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
    /// An inertia is not a rigid body's: not positive definite, or a
    /// principal moment exceeds the sum of the other two.
    NonPhysicalInertia {
        /// A parameter of the inertia (its zz entry).
        parameter: &'static str,
    },
    /// No parameter of the model has the name given to `Parameters::set`.
    UnknownParameter,
    /// A numerical tolerance must be finite and in range.
    InvalidTolerance {
        /// The value given.
        value: f64,
    },
    /// An estimator setting is out of range (a standard deviation that is
    /// not positive, a rate that is negative or not finite).
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The Kalman filter's innovations stayed far outside their covariance
    /// (see `crate::kalman`), or its covariance stopped being finite and
    /// positive: its estimates cannot be trusted until `reset()`.
    FilterDiverged {
        /// The sample's time [s].
        at: f64,
    },
    /// Generated code returned a non-zero status.
    GeneratedCode {
        /// The function.
        function: &'static str,
        /// Its status.
        status: i32,
    },
    /// A buffer handed to a generated function has the wrong length.
    ArgumentSize {
        /// The function.
        function: &'static str,
        /// The argument (inputs first, then outputs).
        argument: usize,
        /// The length it needs.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A generated function was handed the wrong number of buffers, or
    /// work arrays too small for it.
    ArgumentCount {
        /// The function.
        function: &'static str,
        /// What was miscounted: `"inputs"`, `"outputs"` or `"work arrays"`.
        what: &'static str,
        /// The number (or, for work arrays, the real elements) it needs.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// Memory an offline pass needs could not be had.
    TooLarge {
        /// What needed it.
        what: &'static str,
        /// How much [bytes].
        bytes: usize,
    },
    /// A method whose estimate of a sample needs the samples after it (the
    /// smoothers) was asked to estimate sample by sample.
    OfflineMethod {
        /// The method's name.
        method: &'static str,
    },
    /// The model cannot support this method: the arm-only estimate of a
    /// model with no joint row of known torque (a rigid tool, an arm of
    /// servos).
    MethodUnavailable {
        /// The method's name.
        method: &'static str,
        /// The model's name.
        model: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// Generated code produced NaN or an infinity from finite inputs
    /// (overflow, or a configuration where the formula breaks down).
    NonFiniteResult {
        /// The function.
        function: &'static str,
        /// The output element.
        index: usize,
    },
}

/// An f64 as a message shows it: the shortest digits that read back, in
/// fixed notation for everyday magnitudes and in exponent notation beyond
/// (1e308 is not printed as 309 digits).
pub(crate) struct Num(pub(crate) f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x.is_finite() && x != 0.0 && !(1e-5..1e16).contains(&x.abs()) {
            write!(f, "{x:e}")
        } else {
            write!(f, "{x}")
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::NonFinite { field, index, value } => {
                write!(f, "{field}[{index}] is {value}, expected a finite number")
            }
            Error::QuaternionNotUnit { field, norm } => write!(
                f,
                "the attitude quaternion in {field} has norm {}, more than {} from 1",
                Num(norm),
                crate::QUATERNION_TOLERANCE
            ),
            Error::Implausible { field: "t", value, bound, limit, .. } => write!(
                f,
                "t = {} s is not a physical time: its bound ({limit}) is {} s",
                Num(value),
                Num(bound)
            ),
            Error::Implausible { field, index, value, bound, limit } => write!(
                f,
                "{field}[{index}] = {} is not a physical value: its bound ({limit}) is {}",
                Num(value),
                Num(bound)
            ),
            Error::TimeJump { previous, current, limit } => write!(
                f,
                "t = {} s jumps {} s from t = {} s, more than the {} s a sample interval may be; the sample was refused \
                 (if the next sample follows it, the estimator restarts there)",
                Num(current),
                Num(current - previous),
                Num(previous),
                Num(limit)
            ),
            Error::NegativeTension { input, index, value } => {
                write!(f, "tendon tension {input} (u[{index}]) is {} N: a tendon can only pull (tension >= 0)", Num(value))
            }
            Error::NegativeWeight { index, value } => write!(f, "weight w[{index}] is {}, expected >= 0", Num(value)),
            Error::InvalidBandwidth { index, value } => {
                write!(f, "bandwidth[{index}] is {} Hz, expected a finite positive number", Num(value))
            }
            Error::TimeNotIncreasing { previous, current } => write!(
                f,
                "time must increase strictly: t = {} s follows t = {} s (dt = {} s)",
                Num(current),
                Num(previous),
                Num(current - previous)
            ),
            Error::IrregularInterval { dt, median } => write!(
                f,
                "sample interval dt = {} s is under 1/{} of the recent median {} s; the sample was skipped",
                Num(dt),
                crate::timing::SHORT_INTERVAL_FACTOR,
                Num(median)
            ),
            Error::InvalidParameter { name, value, requirement } => {
                write!(f, "parameter {name} = {} must be {requirement}", Num(value))
            }
            Error::NonPhysicalInertia { parameter } => write!(
                f,
                "the inertia that {parameter} belongs to is not a rigid body's (not positive definite, or a moment \
                 exceeds the sum of the other two)"
            ),
            Error::UnknownParameter => write!(f, "unknown parameter name"),
            Error::InvalidTolerance { value } => write!(f, "tolerance {} is not finite and in range", Num(value)),
            Error::InvalidSetting { name, value } => write!(f, "setting {name} = {} is out of range", Num(value)),
            Error::FilterDiverged { at } => write!(
                f,
                "the Kalman filter diverged at t = {} s (innovations far outside their covariance, or a \
                 non-finite state): reset it",
                Num(at)
            ),
            Error::GeneratedCode { function, status } => {
                write!(f, "generated function {function} returned status {status}")
            }
            Error::ArgumentSize { function, argument, expected, got } => {
                write!(f, "generated function {function}: argument {argument} has {got} elements, expected {expected}")
            }
            Error::ArgumentCount { function, what, expected, got } => {
                write!(f, "generated function {function}: {got} {what} given, expected {expected}")
            }
            Error::TooLarge { what, bytes } => {
                write!(f, "{what} needs {} bytes, which could not be had", Num(bytes as f64))
            }
            Error::OfflineMethod { method } => write!(
                f,
                "the {method} estimates a sample from the samples after it and cannot estimate sample by sample (use KalmanSmoother::smooth or FixedLagSmoother)"
            ),
            Error::MethodUnavailable { method, model, reason } => {
                write!(f, "the {method} estimate is not available for model {model}: {reason}")
            }
            Error::NonFiniteResult { function, index } => {
                write!(f, "generated function {function} produced a non-finite value at output element {index}")
            }
        }
    }
}

impl Error {
    /// The C ABI's status for this error. Exhaustive, so that a new variant
    /// does not compile until it has one.
    pub const fn status(&self) -> crate::Status {
        use crate::Status;
        match self {
            Error::NonFinite { .. } => Status::NotFinite,
            Error::QuaternionNotUnit { .. } => Status::QuaternionNotUnit,
            Error::NegativeTension { .. } => Status::NegativeTension,
            Error::TimeNotIncreasing { .. } => Status::TimeNotIncreasing,
            Error::Implausible { .. } => Status::Implausible,
            Error::TimeJump { .. } => Status::TimeJump,
            Error::IrregularInterval { .. } => Status::IrregularInterval,
            Error::NegativeWeight { .. }
            | Error::InvalidBandwidth { .. }
            | Error::InvalidTolerance { .. }
            | Error::InvalidSetting { .. }
            | Error::ArgumentSize { .. }
            | Error::ArgumentCount { .. }
            | Error::OfflineMethod { .. }
            | Error::MethodUnavailable { .. }
            | Error::TooLarge { .. } => Status::InvalidArgument,
            Error::InvalidParameter { .. } | Error::NonPhysicalInertia { .. } | Error::UnknownParameter => {
                Status::InvalidParameters
            }
            Error::FilterDiverged { .. } => Status::FilterDiverged,
            Error::GeneratedCode { .. } | Error::NonFiniteResult { .. } => Status::GeneratedCodeFailed,
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}
