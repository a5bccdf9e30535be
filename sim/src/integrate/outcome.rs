//! What an integration reports, shared by every method of the folder (a
//! leaf: it depends on nothing else here): its work counts, its errors and
//! the limits of event location.

/// Work counts accumulated over all intervals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Contact events located.
    pub events: usize,
}

/// Why an integration failed.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrationError {
    /// The model rejected a state (e.g. non-finite values after a blow-up).
    Model(estimator::Error),
    /// The solver gave up (step size underflow, too many steps).
    Solver(String),
    /// More contact events in one interval than a physical contact makes.
    Chattering {
        /// Where [s].
        t: f64,
        /// Events in the interval.
        events: usize,
    },
}

impl std::fmt::Display for IntegrationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IntegrationError::Model(estimator::Error::QuaternionNotUnit { norm, .. }) => write!(
                f,
                "the integration failed: its state left the unit sphere of attitudes (quaternion norm {norm}), so the \
                 steps were too large for the dynamics (a run that diverges, or a stiffer model than the integrator's \
                 tolerances allow); this is the simulation's failure, not a bad input"
            ),
            IntegrationError::Model(e) => write!(f, "the model refused a state the integration reached: {e}"),
            IntegrationError::Solver(s) => write!(f, "the ODE solver failed: {s}"),
            IntegrationError::Chattering { t, events } => {
                write!(f, "contact chattering at t = {t} s: {events} events in one interval")
            }
        }
    }
}

impl std::error::Error for IntegrationError {}

/// Contact events allowed in one interval before the run is declared chattering.
pub(crate) const MAX_EVENTS_PER_INTERVAL: usize = 50;
/// Width of the bracket that ends the event search [s].
pub(crate) const EVENT_TIME_TOLERANCE: f64 = 1e-13;
