//! The paper's cascade controller for a planar base (docs/conventions.md, scenario
//! "wall"): a lateral PD gives the desired pitch (clamped to +-60 deg), an
//! LQR regulates pitch with the arm's gravity torque on the base fed
//! forward, an LQR with integral action and anti-windup regulates altitude,
//! and the rotor thrusts saturate to their limits. Tendon tensions come from
//! the scenario.
//!
//! The LQR gains are computed from the model at construction (CARE solved
//! in code, `lqr.rs`): the pitch loop sees the base pitch inertia
//! M_theta,theta at q = 0, the altitude loop the total mass M_x,x.

use estimator::nalgebra::{DMatrix, DVector, SVector};
use estimator::{GeneratedModel, InputKind, Model, Parameters, Workspace};
use serde::Deserialize;

use crate::control::lqr::lqr;
use crate::control::settings::{check_settings, ControllerError};

/// Gains and weights, with defaults from Bryson's rule (weight = 1 / largest
/// acceptable value squared).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PlanarSettings {
    /// Lateral PD: desired acceleration a = kp (x_ref - x) - kd xd [1/s^2].
    pub lateral_kp: f64,
    /// [1/s]
    pub lateral_kd: f64,
    /// Largest commanded pitch [deg].
    pub pitch_limit_deg: f64,
    /// Pitch LQR state weights on (pitch error [rad], pitch rate [rad/s]).
    pub pitch_q: [f64; 2],
    /// Pitch LQR weight on the torque [N m].
    pub pitch_r: f64,
    /// Altitude LQR state weights on (integral of error [m s], error [m], rate [m/s]).
    pub altitude_q: [f64; 3],
    /// Altitude LQR weight on the thrust change [N].
    pub altitude_r: f64,
}

impl Default for PlanarSettings {
    fn default() -> Self {
        Self {
            lateral_kp: 1.0,
            lateral_kd: 1.5,
            pitch_limit_deg: 60.0,
            // 0.05 rad, 1 rad/s; 0.5 N m (one rotor at full thrust on r_b = 0.1 m)
            pitch_q: [400.0, 1.0],
            pitch_r: 4.0,
            // 0.05 m s, 0.1 m, 0.5 m/s; 2 N
            altitude_q: [400.0, 100.0, 4.0],
            altitude_r: 0.25,
        }
    }
}

impl PlanarSettings {
    /// (key, problem) of the first invalid setting.
    pub fn check(&self) -> Result<(), (String, String)> {
        check_settings(
            &[
                ("lateral_kp", self.lateral_kp),
                ("lateral_kd", self.lateral_kd),
                ("pitch_r", self.pitch_r),
                ("altitude_r", self.altitude_r),
            ],
            ("pitch_limit_deg", self.pitch_limit_deg),
            &[("pitch_q", &self.pitch_q[..]), ("altitude_q", &self.altitude_q[..])],
        )
    }
}

/// The cascade for a base with coordinates (x, y, theta) and rotors whose
/// thrusts act along the base's up axis.
pub struct PlanarCascade<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    model: Model<G, NQ, NV, NU, NF>,
    ws: Workspace<G, NQ, NV, NU, NF>,
    settings: PlanarSettings,
    k_pitch: [f64; 2],
    k_altitude: [f64; 3],
    mass: f64,
    gravity: f64,
    rotors: Vec<usize>,
    tensions: SVector<f64, NU>,
    dt: f64,
    integral: f64,
}

const X: usize = 0;
const Y: usize = 1;
const THETA: usize = 2;

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    PlanarCascade<G, NQ, NV, NU, NF>
{
    /// `tensions`: the tendon inputs' values (thrust entries ignored);
    /// `rate`: control rate [Hz].
    pub fn new(
        model: Model<G, NQ, NV, NU, NF>,
        settings: PlanarSettings,
        tensions: SVector<f64, NU>,
        rate: f64,
    ) -> Result<Self, ControllerError> {
        if NQ < 3 || NV != NQ || G::COORDINATES[..3] != ["x", "y", "theta"] || NF != 2 {
            return Err(ControllerError::Unsupported(format!(
                "the planar cascade needs base coordinates x, y, theta and a planar force; {} has {}",
                G::NAME,
                G::COORDINATES.join(", ")
            )));
        }
        let rotors: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
        if rotors.len() < 2 {
            return Err(ControllerError::Unsupported(format!(
                "{} has {} rotors; pitch control needs two",
                G::NAME,
                rotors.len()
            )));
        }
        let mut ws = Workspace::new();
        let m = estimator::compute_mass_matrix(&model, &mut ws, &SVector::<f64, NQ>::zeros())?;
        let (mass, inertia) = (m[(X, X)], m[(THETA, THETA)]);
        let gravity = model.params().get("gravity").unwrap_or(9.81);

        let s = &settings;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / inertia]);
        let k = lqr(
            &a,
            &b,
            &DMatrix::from_diagonal(&DVector::from_column_slice(&s.pitch_q)),
            &DMatrix::from_element(1, 1, s.pitch_r),
        )
        .map_err(ControllerError::Lqr)?;
        let k_pitch = [k[0], k[1]];
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0 / mass]);
        let k = lqr(
            &a,
            &b,
            &DMatrix::from_diagonal(&DVector::from_column_slice(&s.altitude_q)),
            &DMatrix::from_element(1, 1, s.altitude_r),
        )
        .map_err(ControllerError::Lqr)?;
        let k_altitude = [k[0], k[1], k[2]];
        let mut t = tensions;
        for &i in &rotors {
            t[i] = 0.0;
        }
        Ok(Self {
            model,
            ws,
            settings,
            k_pitch,
            k_altitude,
            mass,
            gravity,
            rotors,
            tensions: t,
            dt: 1.0 / rate,
            integral: 0.0,
        })
    }

    /// The pitch loop's LQR gains on (pitch error, pitch rate).
    pub fn pitch_gain(&self) -> [f64; 2] {
        self.k_pitch
    }

    /// The commanded input at state (q, qd) for base position reference
    /// `reference` (x, y); advances the altitude integrator by one step.
    pub fn update(
        &mut self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NV>,
        reference: &SVector<f64, NF>,
    ) -> Result<SVector<f64, NU>, ControllerError> {
        let s = &self.settings;
        let limit = s.pitch_limit_deg.to_radians();
        // Lateral PD -> pitch reference: thrust along (-sin theta, cos theta).
        let accel = s.lateral_kp * (reference[X] - q[X]) - s.lateral_kd * qd[X];
        let pitch_ref = (-accel.atan2(self.gravity)).clamp(-limit, limit);
        // Pitch LQR plus the gravity torque of the arm on the base.
        let gravity_torque = estimator::compute_generalized_gravity(&self.model, &mut self.ws, q)?[THETA];
        let torque = -(self.k_pitch[0] * (q[THETA] - pitch_ref) + self.k_pitch[1] * qd[THETA]) + gravity_torque;
        // Altitude LQR with integral action.
        let error = q[Y] - reference[Y];
        let k = self.k_altitude;
        let delta = -(k[0] * self.integral + k[1] * error + k[2] * qd[Y]);
        let thrust = (self.mass * self.gravity + delta) / q[THETA].cos().max(limit.cos());

        // Mix (total thrust, pitch torque) into rotor thrusts from the
        // model's input matrix: thrust = sum u_i, torque = (A u)_theta.
        let a = estimator::compute_input_matrix(&self.model, &mut self.ws, q)?;
        let n = self.rotors.len();
        let mix = DMatrix::from_fn(2, n, |r, c| if r == 0 { 1.0 } else { a[(THETA, self.rotors[c])] });
        let rotor_thrusts = mix
            .pseudo_inverse(1e-12)
            .map_err(|_| ControllerError::Unsupported("rotor mixing matrix has no pseudo-inverse".into()))?
            * DVector::from_column_slice(&[thrust, torque]);
        let mut u = self.tensions;
        let mut saturated = false;
        for (k, &i) in self.rotors.iter().enumerate() {
            let spec = G::INPUTS[i];
            let v = rotor_thrusts[k].clamp(spec.min, spec.max);
            saturated |= v != rotor_thrusts[k];
            u[i] = v;
        }
        // Anti-windup: hold the integrator while a rotor is saturated.
        if !saturated {
            self.integral += error * self.dt;
        }
        Ok(u)
    }
}
