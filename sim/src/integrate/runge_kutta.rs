//! The explicit reference methods, from the `differential-equations`
//! crate: Dormand-Prince 5(4) (the paper's ode45), 8(5,3) for conservation
//! tests, and Radau IIA 5 for comparison. Each call integrates with the
//! contact mode frozen; a custom output hook watches the plant's switching
//! function after every accepted step (the crate's own event hook skips
//! the first step of a solve, and a 1 ms control interval is often a
//! single step) and, on a sign change, finds the crossing on the step's
//! dense-output interpolant and stops there. The integration restarts from
//! the event in the new mode, so a contact force never spans a step that
//! it only partly belongs to.

use std::cell::Cell;

use differential_equations::interpolate::Interpolation;
use differential_equations::methods::{ExplicitRungeKutta, ImplicitRungeKutta};
use differential_equations::ode::OrdinaryNumericalMethod;
use differential_equations::prelude::*;
use differential_equations::solout::Solout;
use estimator::GeneratedModel;

use crate::integrate::outcome::{IntegrationError, Stats, EVENT_TIME_TOLERANCE, MAX_EVENTS_PER_INTERVAL};
use crate::plant::{Plant, PlantState};

/// Which Runge-Kutta method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tableau {
    Dopri5,
    Dop853,
    Radau5,
}

/// A Runge-Kutta integrator with its tolerances and step memory.
pub(crate) struct RungeKutta {
    pub(crate) tableau: Tableau,
    pub(crate) rtol: f64,
    pub(crate) atol: f64,
    pub(crate) h_max: f64,
    /// Last accepted step, the next solve's first try (0: let the solver choose).
    pub(crate) h_next: Cell<f64>,
    pub(crate) stats: Stats,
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

impl RungeKutta {
    pub(crate) fn new(tableau: Tableau, rtol: f64, atol: f64, h_max: f64) -> Self {
        Self { tableau, rtol, atol, h_max, h_next: Cell::new(0.0), stats: Stats::default() }
    }

    /// Integrates `plant` from (t0, y0) to t1, restarting at every contact
    /// event; returns the state at t1.
    pub(crate) fn advance<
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
        let (rtol, atol, h_max) = (self.rtol, self.atol, self.h_max);
        let h0 = self.h_next.get().min(t1 - t0);
        let watch = SwitchWatch { plant, g_prev: None, h_last: &self.h_next, t_end: t1 };
        let result = match self.tableau {
            Tableau::Dopri5 => {
                run(plant, t0, t1, y0, watch, ExplicitRungeKutta::dopri5().rtol(rtol).atol(atol).h0(h0).h_max(h_max))
            }
            Tableau::Dop853 => {
                run(plant, t0, t1, y0, watch, ExplicitRungeKutta::dop853().rtol(rtol).atol(atol).h0(h0).h_max(h_max))
            }
            Tableau::Radau5 => {
                run(plant, t0, t1, y0, watch, ImplicitRungeKutta::radau5().rtol(rtol).atol(atol).h0(h0).h_max(h_max))
            }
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
