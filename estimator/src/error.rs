use core::fmt;

/// Everything that can go wrong in the estimator. Variants name the physical
/// cause and carry the offending value; no function of this crate panics on
/// bad input or returns NaN silently.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Error {
    /// An input holds NaN or an infinity: `field` is the argument (`"q"`,
    /// `"qd"`, `"qdd"`, `"u"`, `"f"`, `"t"`), `index` the element.
    NonFinite { field: &'static str, index: usize, value: f64 },
    /// A tendon tension is negative: a tendon can only pull.
    NegativeTension { input: &'static str, index: usize, value: f64 },
    /// A least-squares weight is negative.
    NegativeWeight { index: usize, value: f64 },
    /// A filter or observer bandwidth is not finite and positive [Hz].
    InvalidBandwidth { index: usize, value: f64 },
    /// A sample's time is not after the previous one (dt <= 0).
    TimeNotIncreasing { previous: f64, current: f64 },
    /// A parameter violates its constraint (e.g. a mass that is not positive).
    InvalidParameter { name: &'static str, value: f64, requirement: &'static str },
    /// No parameter of the model has the name given to `Parameters::set`.
    UnknownParameter,
    /// The pseudo-inverse tolerance must be finite and in [0, 1).
    InvalidTolerance { value: f64 },
    /// Generated code returned a non-zero status.
    GeneratedCode { function: &'static str, status: i32 },
    /// A buffer handed to a generated function has the wrong length.
    ArgumentSize { function: &'static str, argument: usize, expected: usize, got: usize },
    /// Generated code produced NaN or an infinity from finite inputs
    /// (overflow, or a configuration where the formula breaks down).
    NonFiniteResult { function: &'static str, index: usize },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::NonFinite { field, index, value } => {
                write!(f, "{field}[{index}] is {value}, expected a finite number")
            }
            Error::NegativeTension { input, index, value } => {
                write!(f, "tendon tension {input} (u[{index}]) is {value} N: a tendon can only pull (tension >= 0)")
            }
            Error::NegativeWeight { index, value } => write!(f, "weight w[{index}] is {value}, expected >= 0"),
            Error::InvalidBandwidth { index, value } => {
                write!(f, "bandwidth[{index}] is {value} Hz, expected a finite positive number")
            }
            Error::TimeNotIncreasing { previous, current } => write!(
                f,
                "time must increase strictly: t = {current} s follows t = {previous} s (dt = {} s)",
                current - previous
            ),
            Error::InvalidParameter { name, value, requirement } => {
                write!(f, "parameter {name} = {value} must be {requirement}")
            }
            Error::UnknownParameter => write!(f, "unknown parameter name"),
            Error::InvalidTolerance { value } => {
                write!(f, "pseudo-inverse tolerance {value} must be finite and in [0, 1)")
            }
            Error::GeneratedCode { function, status } => {
                write!(f, "generated function {function} returned status {status}")
            }
            Error::ArgumentSize { function, argument, expected, got } => {
                write!(f, "generated function {function}: argument {argument} has {got} elements, expected {expected}")
            }
            Error::NonFiniteResult { function, index } => {
                write!(f, "generated function {function} produced a non-finite value at output element {index}")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}
