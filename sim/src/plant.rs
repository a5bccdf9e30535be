//! The simulated aerial manipulator as an ODE: state [q, qd], constant
//! input over an integration interval, contact with walls in a frozen mode.
//!
//! qdd = M^-1 (A u + J_EE^T f_contact - (C qd + D qd + G + K)), from the
//! generated `forward_dynamics` function (Kane's M and bias forces, M
//! solved by an unrolled Cholesky factorisation, one call per right-hand
//! side); the end-effector state for the contact force from `ee_state`.
//!
//! Contact is integrated mode by mode: while a mode is frozen, each wall is
//! either in contact (force max(0, k delta - d <n, xd>) n) or not (no force),
//! so the right-hand side has no jump inside an interval. The switching
//! function tells the integrator when the frozen mode stops describing the
//! state (onset: delta rises through 0; release: delta falls through 0).

use std::cell::{Cell, RefCell};

use differential_equations::ode::ODE;
use estimator::nalgebra::{SMatrix, SVector};
use estimator::{Error, GeneratedModel, Model, Workspace};

use crate::contact::Wall;

/// [q, qd] as the two columns of one matrix (dim NQ x 2).
pub type State<const NQ: usize> = SMatrix<f64, NQ, 2>;

pub fn state<const NQ: usize>(q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> State<NQ> {
    let mut y = State::<NQ>::zeros();
    y.set_column(0, q);
    y.set_column(1, qd);
    y
}

/// End-effector kinematics and contact at one state.
#[derive(Clone, Copy, Debug)]
pub struct EeState<const NF: usize> {
    pub position: SVector<f64, NF>,
    pub velocity: SVector<f64, NF>,
    /// Total contact force on the end effector in the current mode.
    pub force: SVector<f64, NF>,
}

/// The input acting over one interval: the commanded value, reached by
/// the rotors through a first-order lag (time constant `lag`, 0 for none)
/// from the value they had at the interval's start. Tendon tensions act
/// at once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputHold<const NU: usize> {
    pub t0: f64,
    pub commanded: SVector<f64, NU>,
    /// Actual input at t0.
    pub start: SVector<f64, NU>,
    pub lag: f64,
    /// Which inputs lag (the rotor thrusts).
    pub lagged: [bool; NU],
    /// What each input produces per unit commanded (thrust model errors); 1 when exact.
    pub gain: SVector<f64, NU>,
}

impl<const NU: usize> InputHold<NU> {
    pub fn constant(u: SVector<f64, NU>) -> Self {
        Self { t0: 0.0, commanded: u, start: u, lag: 0.0, lagged: [false; NU], gain: SVector::repeat(1.0) }
    }

    /// Actual input at time t in [t0, next sample]: the exact solution of
    /// lag * du/dt = gain * commanded - u.
    pub fn at(&self, t: f64) -> SVector<f64, NU> {
        let target = self.commanded.component_mul(&self.gain);
        if self.lag <= 0.0 {
            return target;
        }
        let decay = (-(t - self.t0) / self.lag).exp();
        SVector::from_fn(
            |i, _| if self.lagged[i] { target[i] + (self.start[i] - target[i]) * decay } else { target[i] },
        )
    }
}

pub struct Plant<'a, G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> {
    model: &'a Model<G, NQ, NU, NF>,
    ws: RefCell<Workspace<G, NQ, NU, NF>>,
    walls: &'a [Wall<NF>],
    /// The input over the current interval.
    pub input: InputHold<NU>,
    /// A force on the end effector besides the walls' [N], world frame:
    /// a known disturbance for tests and scenarios.
    pub external_force: SVector<f64, NF>,
    /// Frozen contact mode, one flag per wall.
    contact: Vec<bool>,
    /// Every mode switch: (time, wall, now in contact).
    pub switches: Vec<(f64, usize, bool)>,
    /// First error raised inside `diff`, which cannot return one.
    error: Cell<Option<Error>>,
}

impl<'a, G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> Plant<'a, G, NQ, NU, NF> {
    pub fn new(model: &'a Model<G, NQ, NU, NF>, walls: &'a [Wall<NF>]) -> Self {
        Self {
            model,
            ws: RefCell::new(Workspace::new()),
            walls,
            input: InputHold::constant(SVector::zeros()),
            external_force: SVector::zeros(),
            contact: vec![false; walls.len()],
            switches: Vec::new(),
            error: Cell::new(None),
        }
    }

    pub fn model(&self) -> &'a Model<G, NQ, NU, NF> {
        self.model
    }

    pub fn walls(&self) -> &'a [Wall<NF>] {
        self.walls
    }

    pub fn contact_mode(&self) -> &[bool] {
        &self.contact
    }

    /// Takes the error raised by a right-hand-side evaluation, if any.
    pub fn take_error(&self) -> Option<Error> {
        self.error.take()
    }

    fn ee_position(&self, y: &State<NQ>) -> Result<SVector<f64, NF>, Error> {
        estimator::compute_ee_position(self.model, &mut self.ws.borrow_mut(), &y.column(0).into_owned())
    }

    /// Decides the contact mode from the state: a wall is in contact when
    /// the end effector is inside it, or on it and moving in.
    pub fn set_mode_from_state(&mut self, y: &State<NQ>) -> Result<(), Error> {
        let (q, qd) = (y.column(0).into_owned(), y.column(1).into_owned());
        let (x, xd) = estimator::compute_ee_state(self.model, &mut self.ws.borrow_mut(), &q, &qd)?;
        for (flag, wall) in self.contact.iter_mut().zip(self.walls) {
            *flag = wall.in_contact(&x, &xd);
        }
        Ok(())
    }

    /// Flips the mode of the wall whose switching function is closest to
    /// zero: the one whose crossing ended the last integration at time t.
    pub fn flip_mode_at_event(&mut self, t: f64, y: &State<NQ>) -> Result<(), Error> {
        let x = self.ee_position(y)?;
        let closest = self
            .walls
            .iter()
            .enumerate()
            .min_by(|(_, a), (_, b)| a.penetration(&x).abs().total_cmp(&b.penetration(&x).abs()))
            .map(|(i, _)| i);
        if let Some(i) = closest {
            self.contact[i] = !self.contact[i];
            self.switches.push((t, i, self.contact[i]));
        }
        Ok(())
    }

    /// Positive while the frozen mode describes the state; crosses zero at
    /// contact onset (free wall, delta rising through 0) or release (wall in
    /// contact, delta falling through 0). +inf without walls.
    pub fn switching(&self, y: &State<NQ>) -> f64 {
        if self.walls.is_empty() {
            return f64::INFINITY;
        }
        let Ok(x) = self.ee_position(y) else { return f64::NAN };
        self.walls
            .iter()
            .zip(&self.contact)
            .map(|(w, &c)| if c { w.penetration(&x) } else { -w.penetration(&x) })
            .fold(f64::INFINITY, f64::min)
    }

    /// End-effector state and the contact force acting in the frozen mode.
    pub fn ee_state(&self, y: &State<NQ>) -> Result<EeState<NF>, Error> {
        let (q, qd) = (y.column(0).into_owned(), y.column(1).into_owned());
        let (position, velocity) = estimator::compute_ee_state(self.model, &mut self.ws.borrow_mut(), &q, &qd)?;
        let mut force = SVector::<f64, NF>::zeros();
        for (wall, &c) in self.walls.iter().zip(&self.contact) {
            if c {
                force += wall.force_in_contact(&position, &velocity);
            }
        }
        Ok(EeState { position, velocity, force })
    }

    /// Accelerations at time t in the frozen mode: the right-hand side.
    pub fn accelerations(&self, t: f64, y: &State<NQ>) -> Result<SVector<f64, NQ>, Error> {
        // Without contact there is no wall force, and no need for the EE state.
        let walls = if self.contact.iter().any(|&c| c) { self.ee_state(y)?.force } else { SVector::zeros() };
        let force = walls + self.external_force;
        let (q, qd) = (y.column(0).into_owned(), y.column(1).into_owned());
        estimator::compute_forward_dynamics(self.model, &mut self.ws.borrow_mut(), &q, &qd, &self.input.at(t), &force)
    }
}

impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> ODE<f64, State<NQ>>
    for Plant<'_, G, NQ, NU, NF>
{
    fn diff(&self, t: f64, y: &State<NQ>, dydt: &mut State<NQ>) {
        match self.accelerations(t, y) {
            Ok(qdd) => {
                dydt.set_column(0, &y.column(1));
                dydt.set_column(1, &qdd);
            }
            Err(e) => {
                // NaN makes the step fail; the integrator reports the error.
                if self.error.get().is_none() {
                    self.error.set(Some(e));
                }
                dydt.fill(f64::NAN);
            }
        }
    }
}
