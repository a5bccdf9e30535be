//! Adaptive integration of a [`Plant`] over one interval with contact
//! events located on the penetration depth.
//!
//! The default is the linearly implicit Rosenbrock-W method of
//! `rosenbrock.rs`, which integrates and locates events itself. The
//! explicit reference is Runge-Kutta from the `differential-equations`
//! crate (Dormand-Prince 5(4), as the paper's ode45, or 8(5,3) for
//! conservation tests; Radau IIA 5 for comparison). For those, each call
//! integrates with the contact mode frozen; a custom output hook watches
//! the plant's switching function after every accepted step (the crate's
//! own event hook skips the first step of a solve, and a 1 ms control
//! interval is often a single step) and, on a sign change, finds the
//! crossing on the step's dense-output interpolant and stops there. The
//! integration restarts from the event in the new mode, so a contact force
//! never spans a step that it only partly belongs to.

use std::cell::Cell;

use differential_equations::interpolate::Interpolation;
use differential_equations::methods::{ExplicitRungeKutta, ImplicitRungeKutta};
use differential_equations::ode::OrdinaryNumericalMethod;
use differential_equations::prelude::*;
use differential_equations::solout::Solout;
use estimator::GeneratedModel;

use crate::plant::{Plant, PlantState};
use crate::rosenbrock::RosenbrockW;

/// Integration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Dormand-Prince 5(4), MATLAB's ode45.
    Dopri5,
    /// Dormand-Prince 8(5,3), for long conservation runs.
    Dop853,
    /// Radau IIA of order 5, implicit: kept for the benchmark that shows
    /// it slower than Dormand-Prince 5(4) on the wall scenario.
    Radau5,
    /// The linearly implicit Rosenbrock-W method ROS34PW2 with the stiff
    /// part of the Jacobian (`rosenbrock.rs`).
    RosenbrockW,
}

/// Method and tolerances of an [`Integrator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub method: Method,
    pub rtol: f64,
    pub atol: f64,
    /// Largest step [s]; infinite when the restarts bound the step anyway.
    pub h_max: f64,
}

impl Settings {
    /// The simulator's default: the Rosenbrock-W method ROS34PW2 with the
    /// stiff part of the Jacobian (`rosenbrock.rs`), rtol 1e-4, atol 1e-6
    /// (positions in m and rad, rates per s). Its steps are not bounded by
    /// the arm's stiff modes, so the control rate's restarts (one step per
    /// 1 ms) bound them on the wall scenario; against [`Settings::REFERENCE`]
    /// the true force and every estimate agree to 5e-5 N outside the
    /// impact (`tests/integrators.rs`).
    pub const SIMULATION: Settings =
        Settings { method: Method::RosenbrockW, rtol: 1e-4, atol: 1e-6, h_max: f64::INFINITY };

    /// The reference: Dormand-Prince 5(4), explicit and Jacobian-free, with
    /// rtol 1e-6, atol 1e-8. Tighter than ode45's defaults (1e-3, 1e-6),
    /// because the finite-difference dynamic estimate differentiates the
    /// simulated velocities; the arm's stiffness bounds its step anyway
    /// (about 0.23 ms on the wall scenario): 1e-9 / 1e-10 changed no
    /// reported figure beyond its third digit and took 43 % more steps.
    pub const REFERENCE: Settings = Settings { method: Method::Dopri5, rtol: 1e-6, atol: 1e-8, h_max: f64::INFINITY };
}

/// Work counts accumulated over all intervals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    pub steps: usize,
    pub rejected: usize,
    pub rhs_evaluations: usize,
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
    Chattering { t: f64, events: usize },
}

impl std::fmt::Display for IntegrationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IntegrationError::Model(e) => write!(f, "the model rejected a state: {e}"),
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

pub struct Integrator {
    settings: Settings,
    /// Last accepted step, the next solve's first try (0: let the solver choose).
    h_next: Cell<f64>,
    pub stats: Stats,
    /// The linearly implicit method's own state, when it is the method.
    rosenbrock: Option<RosenbrockW>,
}

/// Output hook: keeps the last point and stops at the first crossing of the
/// switching function from positive to non-positive.
struct SwitchWatch<
    'p,
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    plant: &'p Plant<'p, G, NQ, NV, NU, NF>,
    g_prev: Option<f64>,
    h_last: &'p Cell<f64>,
    /// End of the interval: the step that lands on it is cut short and
    /// says nothing about the step size the dynamics allow.
    t_end: f64,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Solout<f64, PlantState<NQ, NV>> for SwitchWatch<'_, G, NQ, NV, NU, NF>
{
    fn solout<I>(
        &mut self,
        t_curr: f64,
        t_prev: f64,
        y_curr: &PlantState<NQ, NV>,
        y_prev: &PlantState<NQ, NV>,
        interpolator: &mut I,
        solution: &mut Solution<f64, PlantState<NQ, NV>>,
    ) -> ControlFlag<f64, PlantState<NQ, NV>>
    where
        I: Interpolation<f64, PlantState<NQ, NV>> + ?Sized,
    {
        let g_curr = self.plant.switching(y_curr);
        let g_prev = *self.g_prev.get_or_insert_with(|| self.plant.switching(y_prev));
        self.g_prev = Some(g_curr);
        if t_curr > t_prev && t_curr < self.t_end {
            self.h_last.set(t_curr - t_prev);
        }
        if g_prev > 0.0 && g_curr <= 0.0 {
            // Illinois (modified regula falsi) on the step's interpolant.
            let (mut a, mut fa, mut b, mut fb) = (t_prev, g_prev, t_curr, g_curr);
            let mut side = 0;
            while b - a > EVENT_TIME_TOLERANCE {
                let c = (a * fb - b * fa) / (fb - fa);
                let c = if c.is_finite() && c > a && c < b { c } else { 0.5 * (a + b) };
                let Ok(yc) = interpolator.interpolate(c) else { break };
                let fc = self.plant.switching(&yc);
                if fc > 0.0 {
                    (a, fa) = (c, fc);
                    if side == -1 {
                        fb *= 0.5;
                    }
                    side = -1;
                } else {
                    (b, fb) = (c, fc);
                    if side == 1 {
                        fa *= 0.5;
                    }
                    side = 1;
                }
            }
            // Stop on the far side of the crossing, where the new mode holds.
            let y = interpolator.interpolate(b).unwrap_or(*y_curr);
            solution.push(b, y);
            return ControlFlag::Terminate;
        }
        solution.t.clear();
        solution.y.clear();
        solution.push(t_curr, *y_curr);
        ControlFlag::Continue
    }
}

impl Integrator {
    pub fn new(settings: Settings) -> Self {
        let rosenbrock =
            (settings.method == Method::RosenbrockW).then(|| RosenbrockW::new(settings.rtol, settings.atol));
        Self { settings, h_next: Cell::new(0.0), stats: Stats::default(), rosenbrock }
    }

    /// Integrates `plant` from (t0, y0) to t1, restarting at every contact
    /// event; returns the state at t1.
    pub fn advance<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        &mut self,
        plant: &mut Plant<'_, G, NQ, NV, NU, NF>,
        t0: f64,
        t1: f64,
        y0: &PlantState<NQ, NV>,
    ) -> Result<PlantState<NQ, NV>, IntegrationError> {
        if let Some(rosenbrock) = &mut self.rosenbrock {
            let y = rosenbrock.advance(plant, t0, t1, y0);
            self.stats = rosenbrock.stats;
            return y;
        }
        let (mut t, mut y) = (t0, *y0);
        let mut events = 0;
        while t < t1 {
            let (t_end, y_end, interrupted) = self.solve_frozen(plant, t, t1, &y)?;
            // The restart is an accepted point: the attitude goes back onto the unit sphere.
            (t, y) = (t_end, plant.normalized(&y_end).map_err(IntegrationError::Model)?);
            if !interrupted {
                break;
            }
            events += 1;
            self.stats.events += 1;
            if events > MAX_EVENTS_PER_INTERVAL {
                return Err(IntegrationError::Chattering { t, events });
            }
            plant.flip_mode_at_event(t, &y).map_err(IntegrationError::Model)?;
        }
        Ok(y)
    }

    fn solve_frozen<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        &mut self,
        plant: &Plant<'_, G, NQ, NV, NU, NF>,
        t0: f64,
        t1: f64,
        y0: &PlantState<NQ, NV>,
    ) -> Result<(f64, PlantState<NQ, NV>, bool), IntegrationError> {
        let s = self.settings;
        let h0 = self.h_next.get().min(t1 - t0);
        let watch = SwitchWatch { plant, g_prev: None, h_last: &self.h_next, t_end: t1 };
        let result = match s.method {
            Method::Dopri5 => run(
                plant,
                t0,
                t1,
                y0,
                watch,
                ExplicitRungeKutta::dopri5().rtol(s.rtol).atol(s.atol).h0(h0).h_max(s.h_max),
            ),
            Method::Dop853 => run(
                plant,
                t0,
                t1,
                y0,
                watch,
                ExplicitRungeKutta::dop853().rtol(s.rtol).atol(s.atol).h0(h0).h_max(s.h_max),
            ),
            Method::RosenbrockW => unreachable!("the Rosenbrock-W method integrates in `advance`"),
            Method::Radau5 => run(
                plant,
                t0,
                t1,
                y0,
                watch,
                ImplicitRungeKutta::radau5().rtol(s.rtol).atol(s.atol).h0(h0).h_max(s.h_max),
            ),
        };
        if let Some(e) = plant.take_error() {
            return Err(IntegrationError::Model(e));
        }
        let solution = result.map_err(|e| IntegrationError::Solver(format!("{e:?}")))?;
        self.stats.steps += solution.steps.accepted;
        self.stats.rejected += solution.steps.rejected;
        self.stats.rhs_evaluations += solution.evals.function;
        let (Some(&t), Some(y)) = (solution.t.last(), solution.y.last()) else {
            return Err(IntegrationError::Solver("the solver returned no point".into()));
        };
        let interrupted = matches!(solution.status, Status::Interrupted);
        // A solve that ends within rounding of t1 has reached it.
        let t = if interrupted { t } else { t1 };
        Ok((t, *y, interrupted))
    }
}

fn run<G, M, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    plant: &Plant<'_, G, NQ, NV, NU, NF>,
    t0: f64,
    t1: f64,
    y0: &PlantState<NQ, NV>,
    watch: SwitchWatch<'_, G, NQ, NV, NU, NF>,
    method: M,
) -> Result<Solution<f64, PlantState<NQ, NV>>, differential_equations::error::Error<f64, PlantState<NQ, NV>>>
where
    G: GeneratedModel<NQ, NV, NU, NF>,
    M: OrdinaryNumericalMethod<f64, PlantState<NQ, NV>> + Interpolation<f64, PlantState<NQ, NV>>,
{
    IVP::ode(plant, t0, t1, *y0).method(method).solout(watch).solve()
}
