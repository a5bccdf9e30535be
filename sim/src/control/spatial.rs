//! The paper's cascade lifted to three dimensions (docs/conventions.md, scenario
//! "wall3d"), for any spatial model:
//!
//! * position: a PD on x and y gives the desired horizontal acceleration;
//!   an LQR with integral action and anti-windup (the integrator holds
//!   while the allocation saturates) gives the vertical force;
//! * thrust vector F = m a_d + m g e_z, its tilt clamped (60 deg by default:
//!   the horizontal part is shortened, the vertical kept), whose direction
//!   is the desired body z axis; with the yaw reference it fixes the
//!   desired attitude R_d (Lee, Leok and McClamroch 2010);
//! * attitude on SO(3): e_R = vee(R_d^T R - R^T R_d) / 2, e_w = w; per body
//!   axis an LQR on the double integrator of that axis's inertia, with the
//!   arm's gravity torque on the base (from the model's G) and the
//!   gyroscopic term w x J w fed forward;
//! * allocation of collective thrust F . (R e_z) and the torques through
//!   the model's rotor map (`allocation.rs`), rotor limits and priorities.
//!
//! Gains come from the model at the starting configuration, as for the
//! planar cascade: the total mass for the altitude loop, the diagonal of
//! the base's angular block of M (the arm included) for the attitude
//! loops; weights by Bryson's rule, overridable in the scenario's
//! `[controller]` table.

use estimator::nalgebra::{DMatrix, DVector, Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};
use estimator::{GeneratedModel, InputKind, Model, Parameters, Workspace};
use serde::Deserialize;

use crate::control::allocation::Allocator;
use crate::control::lqr::lqr;
use crate::control::settings::{check_settings, ControllerError};

/// Gains and weights of the spatial cascade (Bryson's rule: weight = 1 /
/// largest acceptable value squared).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SpatialSettings {
    /// Horizontal PD: a = kp (p_ref - p) - kd p' [1/s^2].
    pub lateral_kp: f64,
    /// [1/s]
    pub lateral_kd: f64,
    /// Largest tilt of the thrust vector from vertical [deg].
    pub tilt_limit_deg: f64,
    /// Roll and pitch LQR weights on (angle error [rad], rate [rad/s]).
    pub attitude_q: [f64; 2],
    /// Roll and pitch LQR weight on the torque [N m].
    pub attitude_r: f64,
    /// Yaw LQR weights on (angle error [rad], rate [rad/s]).
    pub yaw_q: [f64; 2],
    /// Yaw LQR weight on the torque [N m] (rotor reaction torques are weak).
    pub yaw_r: f64,
    /// Altitude LQR weights on (integral of error [m s], error [m], rate [m/s]).
    pub altitude_q: [f64; 3],
    /// Altitude LQR weight on the force change [N].
    pub altitude_r: f64,
}

impl Default for SpatialSettings {
    fn default() -> Self {
        Self {
            lateral_kp: 1.0,
            lateral_kd: 1.5,
            tilt_limit_deg: 60.0,
            // 0.05 rad, 1 rad/s; 0.5 N m (the planar cascade's pitch weights)
            attitude_q: [400.0, 1.0],
            attitude_r: 4.0,
            // 0.05 rad, 1 rad/s; 0.1 N m (four reaction torques of 0.01 m x 2.5 N)
            yaw_q: [400.0, 1.0],
            yaw_r: 100.0,
            // 0.05 m s, 0.1 m, 0.5 m/s; 2 N
            altitude_q: [400.0, 100.0, 4.0],
            altitude_r: 0.25,
        }
    }
}

impl SpatialSettings {
    /// (key, problem) of the first invalid setting.
    pub fn check(&self) -> Result<(), (String, String)> {
        check_settings(
            &[
                ("lateral_kp", self.lateral_kp),
                ("lateral_kd", self.lateral_kd),
                ("attitude_r", self.attitude_r),
                ("yaw_r", self.yaw_r),
                ("altitude_r", self.altitude_r),
            ],
            ("tilt_limit_deg", self.tilt_limit_deg),
            &[("attitude_q", &self.attitude_q[..]), ("yaw_q", &self.yaw_q[..]), ("altitude_q", &self.altitude_q[..])],
        )
    }
}

fn double_integrator_gain(inertia: f64, q: [f64; 2], r: f64) -> Result<[f64; 2], ControllerError> {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / inertia]);
    let k = lqr(&a, &b, &DMatrix::from_diagonal(&DVector::from_column_slice(&q)), &DMatrix::from_element(1, 1, r))
        .map_err(ControllerError::Lqr)?;
    Ok([k[0], k[1]])
}

/// The 3-D cascade for a spatial model.
pub struct SpatialCascade<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    model: Model<G, NQ, NV, NU, NF>,
    ws: Workspace<G, NQ, NV, NU, NF>,
    settings: SpatialSettings,
    k_attitude: [[f64; 2]; 3],
    k_altitude: [f64; 3],
    /// Diagonal inertia of the base's rotation (arm included) [kg m^2].
    inertia: Vector3<f64>,
    mass: f64,
    gravity: f64,
    rotors: Vec<usize>,
    allocator: Allocator,
    tensions: SVector<f64, NU>,
    dt: f64,
    integral: f64,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    SpatialCascade<G, NQ, NV, NU, NF>
{
    /// `q0`: the configuration the gains are computed at; `tensions`: the
    /// tendon inputs' values (thrust entries ignored); `rate`: control rate [Hz].
    pub fn new(
        model: Model<G, NQ, NV, NU, NF>,
        settings: SpatialSettings,
        q0: &SVector<f64, NQ>,
        tensions: SVector<f64, NU>,
        rate: f64,
    ) -> Result<Self, ControllerError> {
        if G::QUATERNION != Some(3) || NF != 3 {
            return Err(ControllerError::Unsupported(format!(
                "the spatial cascade needs a spatial base (x, y, z, quaternion); {} has {}",
                G::NAME,
                G::COORDINATES.join(", ")
            )));
        }
        let rotors: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
        if rotors.len() < 4 {
            return Err(ControllerError::Unsupported(format!(
                "{} has {} rotors; attitude and thrust need four",
                G::NAME,
                rotors.len()
            )));
        }
        let mut ws = Workspace::new();
        let m = estimator::compute_mass_matrix(&model, &mut ws, q0)?;
        let mass = m[(0, 0)];
        let inertia = Vector3::new(m[(3, 3)], m[(4, 4)], m[(5, 5)]);
        let gravity = model.params().as_slice()[G::STRUCTURE.gravity];
        let s = &settings;
        let k_attitude = [
            double_integrator_gain(inertia[0], s.attitude_q, s.attitude_r)?,
            double_integrator_gain(inertia[1], s.attitude_q, s.attitude_r)?,
            double_integrator_gain(inertia[2], s.yaw_q, s.yaw_r)?,
        ];
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0 / mass]);
        let k = lqr(
            &a,
            &b,
            &DMatrix::from_diagonal(&DVector::from_column_slice(&s.altitude_q)),
            &DMatrix::from_element(1, 1, s.altitude_r),
        )
        .map_err(ControllerError::Lqr)?;
        // Rotors are fixed to the base: the map is the same at every q.
        let allocator = Allocator::new(
            &body_wrench_map(&model, &mut ws, q0, &rotors)?,
            rotors.iter().map(|&i| G::INPUTS[i].min).collect(),
            rotors.iter().map(|&i| G::INPUTS[i].max).collect(),
        );
        let mut t = tensions;
        for &i in &rotors {
            t[i] = 0.0;
        }
        Ok(Self {
            model,
            ws,
            settings,
            k_attitude,
            k_altitude: [k[0], k[1], k[2]],
            inertia,
            mass,
            gravity,
            rotors,
            allocator,
            tensions: t,
            dt: 1.0 / rate,
            integral: 0.0,
        })
    }

    /// Roll, pitch and yaw gains (angle, rate).
    /// The commanded input at (q, v) for the base position `reference` and
    /// heading `yaw` [rad]; advances the altitude integrator by one step.
    pub fn update(
        &mut self,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        reference: &SVector<f64, NF>,
        yaw: f64,
    ) -> Result<SVector<f64, NU>, ControllerError> {
        let s = &self.settings;
        let attitude = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6]));
        let r = *attitude.to_rotation_matrix().matrix();
        let (p, vel, omega) =
            (Vector3::new(q[0], q[1], q[2]), Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
        let target = Vector3::new(reference[0], reference[1], reference[2]);

        // Position: horizontal PD, vertical LQR with integral action.
        let lateral = (target - p) * s.lateral_kp - vel * s.lateral_kd;
        let error = p[2] - target[2];
        let k = self.k_altitude;
        let vertical = self.mass * self.gravity - (k[0] * self.integral + k[1] * error + k[2] * vel[2]);
        let mut force =
            Vector3::new(self.mass * lateral[0], self.mass * lateral[1], vertical.max(1e-3 * self.mass * self.gravity));
        let horizontal = force.xy().norm();
        let limit = force[2] * s.tilt_limit_deg.to_radians().tan();
        if horizontal > limit {
            force[0] *= limit / horizontal;
            force[1] *= limit / horizontal;
        }

        // Desired attitude: body z along the force, heading from the yaw reference.
        let b3 = force.normalize();
        let heading = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
        let b2 = b3.cross(&heading).normalize();
        let b1 = b2.cross(&b3);
        let desired = Matrix3::from_columns(&[b1, b2, b3]);
        let e = desired.transpose() * r - r.transpose() * desired;
        let e_r = Vector3::new(e[(2, 1)], e[(0, 2)], e[(1, 0)]) * 0.5;

        // Attitude: per-axis LQR plus the arm's gravity torque and the gyroscopic term.
        let g = estimator::compute_generalized_gravity(&self.model, &mut self.ws, q)?;
        let spin = Vector3::new(self.inertia[0] * omega[0], self.inertia[1] * omega[1], self.inertia[2] * omega[2]);
        let gyroscopic = omega.cross(&spin);
        let torque: [f64; 3] = std::array::from_fn(|i| {
            -(self.k_attitude[i][0] * e_r[i] + self.k_attitude[i][1] * omega[i]) + g[3 + i] + gyroscopic[i]
        });
        let thrust = force.dot(&r.column(2));

        let allocation = self.allocator.allocate(thrust, torque);
        let mut u = self.tensions;
        for (k, &i) in self.rotors.iter().enumerate() {
            u[i] = allocation.thrusts[k];
        }
        // Anti-windup: hold the integrator while the allocation saturates.
        if !allocation.saturated {
            self.integral += error * self.dt;
        }
        Ok(u)
    }
}

/// The rotor map in the body frame (6 x rotors): the base rows of A(q) for
/// the thrust inputs `rotors`, the force rows rotated into the body frame.
pub fn body_wrench_map<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    rotors: &[usize],
) -> Result<DMatrix<f64>, estimator::Error> {
    let a = estimator::compute_input_matrix(model, ws, q)?;
    let r = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6])).to_rotation_matrix();
    Ok(DMatrix::from_fn(6, rotors.len(), |row, c| {
        let col = rotors[c];
        if row < 3 {
            (0..3).map(|k| r[(k, row)] * a[(k, col)]).sum()
        } else {
            a[(row, col)]
        }
    }))
}

#[cfg(test)]
mod tests {
    //! The allocator factorises the rotor map once, at the start: wrong if
    //! the body-frame map depended on the configuration (a rotor position
    //! taken in the world frame, the arm's pose leaking into the base rows).
    use super::*;
    use estimator::{hexa3::Hexa3, spatial4::Spatial4};

    fn map_is_constant<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >() {
        let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
        let mut ws = Workspace::new();
        let rotors: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
        let mut q0 = SVector::<f64, NQ>::zeros();
        q0[3] = 1.0;
        let reference = body_wrench_map(&model, &mut ws, &q0, &rotors).unwrap();
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..20 {
            let mut q = SVector::<f64, NQ>::from_fn(|_, _| next());
            let norm = (3..7).map(|i| q[i] * q[i]).sum::<f64>().sqrt();
            for i in 3..7 {
                q[i] /= norm;
            }
            let map = body_wrench_map(&model, &mut ws, &q, &rotors).unwrap();
            assert!((&map - &reference).abs().max() < 1e-12, "{} at {q}: {map} vs {reference}", G::NAME);
        }
    }

    #[test]
    fn the_body_frame_rotor_map_does_not_depend_on_the_configuration() {
        map_is_constant::<Spatial4, 15, 14, 8, 3>();
        map_is_constant::<Hexa3, 10, 9, 9, 3>();
    }
}
