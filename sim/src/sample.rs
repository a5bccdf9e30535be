//! What a run records at each control instant: the truth, what the sensors
//! report, and the commands.

use estimator::nalgebra::SVector;

/// Everything known at one control instant t_k.
#[derive(Clone, Copy, Debug)]
pub struct Sample<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// Time [s].
    pub t: f64,
    /// The simulated truth.
    pub q: SVector<f64, NQ>,
    /// True speeds.
    pub v: SVector<f64, NV>,
    /// What the sensors report: truth plus the scenario's noise (the
    /// configuration's on the manifold: q (+) noise).
    pub q_measured: SVector<f64, NQ>,
    /// Measured speeds.
    pub v_measured: SVector<f64, NV>,
    /// Input commanded at t_k and held until t_{k+1}.
    pub u_commanded: SVector<f64, NU>,
    /// Input the rotors actually produce at t_k (differs under rotor lag and
    /// a thrust model error).
    pub u_actual: SVector<f64, NU>,
    /// True contact force on the end effector at t_k [N].
    pub force: SVector<f64, NF>,
    /// End-effector position [m].
    pub ee_position: SVector<f64, NF>,
    /// End-effector velocity [m/s].
    pub ee_velocity: SVector<f64, NF>,
    /// Deepest penetration over all walls [m] (negative: distance to the nearest); NaN without walls.
    pub penetration: f64,
    /// The accelerometer's reading at t_k (specific force at the base's
    /// centre of mass, body frame, with the scenario's bias and noise)
    /// [m/s^2]; None without an accelerometer.
    pub acc: Option<SVector<f64, NF>>,
}
