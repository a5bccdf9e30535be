// The methods of `am_method`, by value: the sample-by-sample ones and the
// fixed-lag smoother (the offline smoother has no C entry point), each with the comment the header
// prints beside it. Values are stable: new methods are appended. Read by
// the library and by the header writer, which includes this file.

use estimator::Method;

/// `am_method`'s values, in order, and what the header says of each.
pub const METHODS: [(Method, &str); 8] = [
    (Method::Static, "paper eq. 3: velocities and accelerations taken as zero"),
    (Method::Dynamic, "paper eq. 2: every term, v' by backward difference"),
    (Method::DynamicFiltered, "the dynamic estimate through a first-order low-pass (bandwidth_hz)"),
    (Method::Momentum, "the generalised-momentum observer (bandwidth_hz): no acceleration needed"),
    (Method::ArmOnly, "eq. 2 on the arm's joint rows only: independent of the thrust model"),
    (Method::Weighted, "eq. 2, weighted least squares, each row in newtons"),
    (Method::Kalman, "the model-based Kalman filter, default settings (q and v measured)"),
    (
        Method::FixedLag,
        "the Kalman filter's fixed-lag smoother (lag 0.05 s, am_<model>_estimator_set_lag): each estimate is of the sample the lag back (am_<model>_estimator_output_time); _new only",
    ),
];

/// A method's name in C: `AM_METHOD_DYNAMIC_FILTERED`.
#[allow(dead_code)] // the header writer's
pub fn c_name(method: Method) -> String {
    format!("AM_METHOD_{}", method.name().to_uppercase().replace('-', "_"))
}
