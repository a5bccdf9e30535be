//! The simulated aerial manipulator as an ODE: state (q, v), constant
//! input over an integration interval, contact with walls in a frozen mode.
//!
//! q' = N(q) v and v' = M^-1 (A u + J_EE^T f_contact - (C v + D v + G + K)),
//! both from the generated `forward_dynamics` function (Kane's M and bias
//! forces, M solved by an unrolled Cholesky factorisation, one call per
//! right-hand side); the end-effector state for the contact force from
//! `ee_state`. A spatial model's quaternion is renormalised whenever the
//! integrator restarts (every control step and contact event), and every
//! right-hand side sees it normalised.
//!
//! Contact is integrated mode by mode: while a mode is frozen, each wall is
//! either in contact (force max(0, k delta - d <n, xd>) n) or not (no force),
//! so the right-hand side has no jump inside an interval. The switching
//! function tells the integrator when the frozen mode stops describing the
//! state (onset: delta rises through 0; release: delta falls through 0).

pub mod contact;

use std::cell::{Cell, RefCell};

use differential_equations::ode::ODE;
use differential_equations::traits::State;
use estimator::nalgebra::{SMatrix, SVector};
use estimator::{Error, GeneratedModel, Model, Parameters, Workspace};

use contact::Wall;

/// The state: configuration q (dim NQ) and speeds v (dim NV).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState<const NQ: usize, const NV: usize> {
    /// Generalised coordinates.
    pub q: SVector<f64, NQ>,
    /// Generalised speeds.
    pub v: SVector<f64, NV>,
}

impl<const NQ: usize, const NV: usize> PlantState<NQ, NV> {
    /// The state (q, v).
    pub fn new(q: SVector<f64, NQ>, v: SVector<f64, NV>) -> Self {
        Self { q, v }
    }
}

// The ODE crate's state interface: the two vectors back to back.
impl<const NQ: usize, const NV: usize> State<f64> for PlantState<NQ, NV> {
    fn len(&self) -> usize {
        NQ + NV
    }

    fn get_component(&self, index: usize) -> f64 {
        if index < NQ {
            self.q[index]
        } else {
            self.v[index - NQ]
        }
    }

    fn set_component(&mut self, index: usize, value: f64) {
        if index < NQ {
            self.q[index] = value;
        } else {
            self.v[index - NQ] = value;
        }
    }

    fn map_components_mut<F>(&mut self, mut f: F)
    where
        F: FnMut(usize, &mut f64),
    {
        for (i, x) in self.q.iter_mut().enumerate() {
            f(i, x);
        }
        for (i, x) in self.v.iter_mut().enumerate() {
            f(NQ + i, x);
        }
    }

    fn zeros_like(&self) -> Self {
        Self::zeros()
    }

    fn zeros() -> Self {
        Self { q: SVector::zeros(), v: SVector::zeros() }
    }

    fn mul_add_assign(&mut self, alpha: f64, other: &Self) {
        self.q.axpy(alpha, &other.q, 1.0);
        self.v.axpy(alpha, &other.v, 1.0);
    }

    fn scale_mut(&mut self, alpha: f64) {
        self.q *= alpha;
        self.v *= alpha;
    }
}

/// The stiff, linear part of the dynamics at one state, for a linearly
/// implicit integrator: v' = M^-1 (... - D v - K dtheta ...) with dtheta the
/// configuration change in speed coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Linearization<const NQ: usize, const NV: usize> {
    /// M(q).
    pub mass: SMatrix<f64, NV, NV>,
    /// The damping matrix plus the contact's damping (and friction's slope).
    pub damping: SMatrix<f64, NV, NV>,
    /// The joint springs plus the contact's stiffness.
    pub stiffness: SMatrix<f64, NV, NV>,
    /// N(q): q' = N v.
    pub rate_map: SMatrix<f64, NQ, NV>,
}

/// End-effector kinematics and contact at one state.
#[derive(Clone, Copy, Debug)]
pub struct EeState<const NF: usize> {
    /// End-effector position, world frame [m].
    pub position: SVector<f64, NF>,
    /// Its velocity [m/s].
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
    /// Start of the interval [s].
    pub t0: f64,
    /// The input commanded at t0.
    pub commanded: SVector<f64, NU>,
    /// Actual input at t0.
    pub start: SVector<f64, NU>,
    /// First-order rotor time constant [s]; 0: none.
    pub lag: f64,
    /// Which inputs lag (the rotor thrusts).
    pub lagged: [bool; NU],
}

impl<const NU: usize> InputHold<NU> {
    /// The same input at every time, no lag.
    pub fn constant(u: SVector<f64, NU>) -> Self {
        Self { t0: 0.0, commanded: u, start: u, lag: 0.0, lagged: [false; NU] }
    }

    /// Input at time t in [t0, next sample]: the exact solution of
    /// lag * du/dt = commanded - u.
    pub fn at(&self, t: f64) -> SVector<f64, NU> {
        if self.lag <= 0.0 {
            return self.commanded;
        }
        let decay = (-(t - self.t0) / self.lag).exp();
        SVector::from_fn(|i, _| {
            let target = self.commanded[i];
            if self.lagged[i] {
                target + (self.start[i] - target) * decay
            } else {
                target
            }
        })
    }
}

/// The simulated aerial manipulator: the true model, its walls, the contact mode and the input held over the current interval.
pub struct Plant<
    'a,
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    model: &'a Model<G, NQ, NV, NU, NF>,
    ws: RefCell<Workspace<G, NQ, NV, NU, NF>>,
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
    /// The damping matrix and the joint stiffness, constant for a model.
    constant: Cell<Option<(SMatrix<f64, NV, NV>, SMatrix<f64, NV, NV>)>>,
}

impl<'a, G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Plant<'a, G, NQ, NV, NU, NF>
{
    /// The plant of `model` against `walls`, out of contact, with no input.
    pub fn new(model: &'a Model<G, NQ, NV, NU, NF>, walls: &'a [Wall<NF>]) -> Self {
        Self {
            model,
            ws: RefCell::new(Workspace::new()),
            walls,
            input: InputHold::constant(SVector::zeros()),
            external_force: SVector::zeros(),
            contact: vec![false; walls.len()],
            switches: Vec::new(),
            error: Cell::new(None),
            constant: Cell::new(None),
        }
    }

    /// Takes the error raised by a right-hand-side evaluation, if any.
    pub fn take_error(&self) -> Option<Error> {
        self.error.take()
    }

    /// The state with its quaternion renormalised (a spatial model's
    /// attitude drifts off the unit sphere by the integrator's error).
    pub fn normalized(&self, y: &PlantState<NQ, NV>) -> Result<PlantState<NQ, NV>, Error> {
        Ok(PlantState { q: estimator::manifold::normalize::<G, NQ, NV, NU, NF>(&self.on_sphere(&y.q)?)?, v: y.v })
    }

    fn ee_position(&self, y: &PlantState<NQ, NV>) -> Result<SVector<f64, NF>, Error> {
        estimator::compute_ee_position(self.model, &mut self.ws.borrow_mut(), &y.q)
    }

    /// Decides the contact mode from the state at the start `t0` of a run:
    /// a wall is in contact when the end effector is inside it, or on it and
    /// moving in. A contact at the start is recorded as an onset at t0, so
    /// a run that starts in contact says so.
    pub fn start(&mut self, t0: f64, y: &PlantState<NQ, NV>) -> Result<(), Error> {
        let (x, xd) = estimator::compute_ee_state(self.model, &mut self.ws.borrow_mut(), &y.q, &y.v)?;
        for (i, (flag, wall)) in self.contact.iter_mut().zip(self.walls).enumerate() {
            *flag = wall.in_contact(&x, &xd);
            if *flag {
                self.switches.push((t0, i, true));
            }
        }
        Ok(())
    }

    /// Flips the mode of the wall whose switching function is closest to
    /// zero: the one whose crossing ended the last integration at time t.
    pub fn flip_mode_at_event(&mut self, t: f64, y: &PlantState<NQ, NV>) -> Result<(), Error> {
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
    pub fn switching(&self, y: &PlantState<NQ, NV>) -> f64 {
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
    pub fn ee_state(&self, y: &PlantState<NQ, NV>) -> Result<EeState<NF>, Error> {
        let (position, velocity) = estimator::compute_ee_state(self.model, &mut self.ws.borrow_mut(), &y.q, &y.v)?;
        let mut force = SVector::<f64, NF>::zeros();
        for (wall, &c) in self.walls.iter().zip(&self.contact) {
            if c {
                force += wall.force_in_contact(&position, &velocity);
            }
        }
        Ok(EeState { position, velocity, force })
    }

    /// The damping matrix D and the joint stiffness (constant for a model).
    fn constant_terms(&self) -> Result<(SMatrix<f64, NV, NV>, SMatrix<f64, NV, NV>), Error> {
        if let Some(terms) = self.constant.get() {
            return Ok(terms);
        }
        let damping = estimator::compute_damping_matrix(self.model, &mut self.ws.borrow_mut())?;
        let p = self.model.params().as_slice();
        let mut stiffness = SMatrix::<f64, NV, NV>::zeros();
        for link in G::STRUCTURE.links {
            for axis in link.axes {
                stiffness[(axis.velocity, axis.velocity)] += p[axis.stiffness];
            }
        }
        self.constant.set(Some((damping, stiffness)));
        Ok((damping, stiffness))
    }

    /// The right-hand side at (t, y) and the stiff part of the Jacobian
    /// there: M (from the same generated call), the damping and the
    /// stiffness of the joints and of every wall in contact.
    pub fn rates_and_linearization(
        &self,
        t: f64,
        y: &PlantState<NQ, NV>,
    ) -> Result<(PlantState<NQ, NV>, Linearization<NQ, NV>), Error> {
        let y = &PlantState { q: self.on_sphere(&y.q)?, v: y.v };
        let (mut damping, mut stiffness) = self.constant_terms()?;
        let ws = &mut self.ws.borrow_mut();
        let mut force = self.external_force;
        let in_contact = self.contact.iter().any(|&c| c);
        let mut contact = None;
        if in_contact {
            let (x, xd) = estimator::compute_ee_state(self.model, ws, &y.q, &y.v)?;
            for (wall, _) in self.walls.iter().zip(&self.contact).filter(|(_, &c)| c) {
                force += wall.force_in_contact(&x, &xd);
            }
            contact = Some((x, xd));
        }
        let estimator::ForwardDynamics { qd, vd, mass } =
            estimator::compute_forward_dynamics_with_mass(self.model, ws, &y.q, &y.v, &self.input.at(t), &force)?;
        let rate_map = estimator::compute_configuration_rate_matrix(self.model, ws, &y.q)?;
        if let Some((x, xd)) = contact {
            let j = estimator::compute_ee_jacobian(self.model, ws, &y.q)?;
            for (wall, _) in self.walls.iter().zip(&self.contact).filter(|(_, &c)| c) {
                let jn = j.transpose() * wall.normal;
                damping += jn * jn.transpose() * wall.damping;
                stiffness += jn * jn.transpose() * wall.stiffness;
                if wall.friction > 0.0 {
                    let normal_force = wall.force_in_contact(&x, &xd).dot(&wall.normal);
                    let sliding = xd - wall.normal * wall.normal.dot(&xd);
                    let speed = (sliding.norm_squared() + contact::FRICTION_SPEED.powi(2)).sqrt();
                    let tangential = SMatrix::<f64, NF, NF>::identity() - wall.normal * wall.normal.transpose();
                    damping += j.transpose() * tangential * j * (wall.friction * normal_force / speed);
                }
            }
        }
        Ok((PlantState { q: qd, v: vd }, Linearization { mass, damping, stiffness, rate_map }))
    }

    /// The configuration an integration stage evaluates at: as it is while
    /// its quaternion is within the estimator's tolerance of unit norm (the
    /// generated code normalises it then), projected back onto the sphere
    /// when a stage drifted further; refused only when it is far off (the
    /// integration has failed, see `IntegrationError`).
    fn on_sphere(&self, q: &SVector<f64, NQ>) -> Result<SVector<f64, NQ>, Error> {
        let Some(i) = G::QUATERNION else { return Ok(*q) };
        let norm = q.fixed_rows::<4>(i).norm();
        if (norm - 1.0).abs() <= estimator::QUATERNION_TOLERANCE {
            return Ok(*q);
        }
        if !(0.5..2.0).contains(&norm) {
            return Err(Error::QuaternionNotUnit { field: "the integrator's state", norm });
        }
        let mut projected = *q;
        for k in i..i + 4 {
            projected[k] /= norm;
        }
        Ok(projected)
    }

    /// The state's rate at time t in the frozen mode: the right-hand side.
    pub fn rates(&self, t: f64, y: &PlantState<NQ, NV>) -> Result<PlantState<NQ, NV>, Error> {
        let y = &PlantState { q: self.on_sphere(&y.q)?, v: y.v };
        // Without contact there is no wall force, and no need for the EE state.
        let walls = if self.contact.iter().any(|&c| c) { self.ee_state(y)?.force } else { SVector::zeros() };
        let force = walls + self.external_force;
        let (qd, vd) = estimator::compute_forward_dynamics(
            self.model,
            &mut self.ws.borrow_mut(),
            &y.q,
            &y.v,
            &self.input.at(t),
            &force,
        )?;
        Ok(PlantState { q: qd, v: vd })
    }
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    ODE<f64, PlantState<NQ, NV>> for Plant<'_, G, NQ, NV, NU, NF>
{
    fn diff(&self, t: f64, y: &PlantState<NQ, NV>, dydt: &mut PlantState<NQ, NV>) {
        match self.rates(t, y) {
            Ok(rates) => *dydt = rates,
            Err(e) => {
                // NaN makes the step fail; the integrator reports the error.
                if self.error.get().is_none() {
                    self.error.set(Some(e));
                }
                dydt.q.fill(f64::NAN);
                dydt.v.fill(f64::NAN);
            }
        }
    }
}
