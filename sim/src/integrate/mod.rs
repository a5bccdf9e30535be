//! Adaptive integration of a [`Plant`] over one interval with contact
//! events located on the penetration depth.
//!
//! The default is the linearly implicit Rosenbrock-W method of
//! `rosenbrock.rs`, which integrates and locates events itself. The
//! explicit reference is Runge-Kutta from the `differential-equations`
//! crate (`runge_kutta.rs`). Both report through `outcome.rs`, the
//! folder's shared leaf; neither depends on the other.

mod outcome;
mod rosenbrock;
mod runge_kutta;

use estimator::GeneratedModel;

pub use outcome::{IntegrationError, Stats};
use rosenbrock::RosenbrockW;
use runge_kutta::{RungeKutta, Tableau};

use crate::plant::{Plant, PlantState};

/// Integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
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

/// Scheme and tolerances of an [`Integrator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The scheme.
    pub scheme: Scheme,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (positions in m and rad, rates per s).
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
    /// impact (`sim/tests/integrators.rs`).
    pub const SIMULATION: Settings =
        Settings { scheme: Scheme::RosenbrockW, rtol: 1e-4, atol: 1e-6, h_max: f64::INFINITY };

    /// The reference: Dormand-Prince 5(4), explicit and Jacobian-free, with
    /// rtol 1e-6, atol 1e-8. Tighter than ode45's defaults (1e-3, 1e-6),
    /// because the finite-difference dynamic estimate differentiates the
    /// simulated velocities; the arm's stiffness bounds its step anyway
    /// (about 0.23 ms on the wall scenario): 1e-9 / 1e-10 changed no
    /// reported figure beyond its third digit and took 43 % more steps.
    pub const REFERENCE: Settings = Settings { scheme: Scheme::Dopri5, rtol: 1e-6, atol: 1e-8, h_max: f64::INFINITY };
}

/// An integrator of one scheme, carrying its step memory and work counts
/// from one interval to the next.
pub struct Integrator {
    engine: Engine,
}

enum Engine {
    RungeKutta(RungeKutta),
    Rosenbrock(RosenbrockW),
}

impl Integrator {
    /// An integrator with `settings`.
    pub fn new(settings: Settings) -> Self {
        let tableau = match settings.scheme {
            Scheme::RosenbrockW => {
                return Self { engine: Engine::Rosenbrock(RosenbrockW::new(settings.rtol, settings.atol)) }
            }
            Scheme::Dopri5 => Tableau::Dopri5,
            Scheme::Dop853 => Tableau::Dop853,
            Scheme::Radau5 => Tableau::Radau5,
        };
        Self { engine: Engine::RungeKutta(RungeKutta::new(tableau, settings.rtol, settings.atol, settings.h_max)) }
    }

    /// The work counts so far.
    pub fn stats(&self) -> Stats {
        match &self.engine {
            Engine::RungeKutta(rk) => rk.stats,
            Engine::Rosenbrock(w) => w.stats,
        }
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
        match &mut self.engine {
            Engine::RungeKutta(rk) => rk.advance(plant, t0, t1, y0),
            Engine::Rosenbrock(w) => w.advance(plant, t0, t1, y0),
        }
    }
}
