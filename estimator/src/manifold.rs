//! Moving on the configuration manifold (Pinocchio's `integrate` and
//! `difference`): a spatial model's attitude is a unit quaternion, so a
//! configuration is never advanced as q + q' dt on its quaternion.
//!
//! For a planar model both are plain vector operations. For a spatial one
//! the base position and the joint angles add, and the attitude composes
//! with the exponential of the body-frame rotation: quat (+) w h =
//! quat * exp(w h / 2), which keeps it exactly unit.

use nalgebra::{ComplexField, RealField, SMatrix, SVector, Vector3, Vector4};

use crate::{Error, GeneratedModel};

/// `q` with its attitude quaternion normalised, or
/// [`Error::QuaternionNotUnit`] when its norm is off 1 by more than
/// [`crate::QUATERNION_TOLERANCE`] (and [`Error::NonFinite`] for NaN).
pub fn normalize<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    q: &SVector<f64, NQ>,
) -> Result<SVector<f64, NQ>, Error> {
    crate::validate::configuration::<G, NQ, NV, NU, NF>("q", q)
}

/// The configuration reached from `q` after moving with constant speeds `v`
/// (body-frame angular velocity for the attitude) for `h` seconds.
pub fn integrate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    h: f64,
) -> SVector<f64, NQ> {
    let mut out = *q;
    match G::QUATERNION {
        None => {
            for i in 0..NQ.min(NV) {
                out[i] += h * v[i];
            }
        }
        Some(iq) => {
            // Coordinates before the quaternion pair with the first speeds,
            // the quaternion with the three angular speeds, the rest shift by one.
            for i in 0..iq {
                out[i] += h * v[i];
            }
            let quat = Vector4::new(q[iq], q[iq + 1], q[iq + 2], q[iq + 3]);
            let omega = Vector3::new(v[iq], v[iq + 1], v[iq + 2]);
            let next = quaternion_multiply(&quat, &quaternion_exp(&(omega * h)));
            for k in 0..4 {
                out[iq + k] = next[k];
            }
            for i in (iq + 4)..NQ {
                out[i] += h * v[i - 1];
            }
        }
    }
    out
}

/// The speeds d with `integrate(q0, d, 1) == q1` (the attitude difference
/// as the body-frame rotation vector from q0 to q1, on the short way round).
pub fn difference<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    q0: &SVector<f64, NQ>,
    q1: &SVector<f64, NQ>,
) -> SVector<f64, NV> {
    let mut d = SVector::<f64, NV>::zeros();
    match G::QUATERNION {
        None => {
            for i in 0..NQ.min(NV) {
                d[i] = q1[i] - q0[i];
            }
        }
        Some(iq) => {
            for i in 0..iq {
                d[i] = q1[i] - q0[i];
            }
            let a = Vector4::new(q0[iq], -q0[iq + 1], -q0[iq + 2], -q0[iq + 3]);
            let b = Vector4::new(q1[iq], q1[iq + 1], q1[iq + 2], q1[iq + 3]);
            let rotation = quaternion_log(&quaternion_multiply(&a, &b));
            for k in 0..3 {
                d[iq + k] = rotation[k];
            }
            for i in (iq + 4)..NQ {
                d[i - 1] = q1[i] - q0[i];
            }
        }
    }
    d
}

/// The speeds whose configuration rate is `dq` at q: the left inverse of
/// N(q), so `tangent(q, N(q) v) == v`. A change dq of a unit quaternion
/// maps to the body-frame rotation vector 2 vec(conj(quat) * dq).
pub fn tangent<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    q: &SVector<f64, NQ>,
    dq: &SVector<f64, NQ>,
) -> SVector<f64, NV> {
    let mut d = SVector::<f64, NV>::zeros();
    match G::QUATERNION {
        None => {
            for i in 0..NQ.min(NV) {
                d[i] = dq[i];
            }
        }
        Some(iq) => {
            for i in 0..iq {
                d[i] = dq[i];
            }
            let conj = Vector4::new(q[iq], -q[iq + 1], -q[iq + 2], -q[iq + 3]);
            let rate = Vector4::new(dq[iq], dq[iq + 1], dq[iq + 2], dq[iq + 3]);
            let w = quaternion_multiply(&conj, &rate);
            for k in 0..3 {
                d[iq + k] = 2.0 * w[k + 1];
            }
            for i in (iq + 4)..NQ {
                d[i - 1] = dq[i];
            }
        }
    }
    d
}

/// The base's body-to-world rotation (NF x NF: 2 x 2 in the plane, 3 x 3 in space).
pub fn base_rotation<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    q: &SVector<f64, NQ>,
) -> SMatrix<f64, NF, NF> {
    let mut r = SMatrix::<f64, NF, NF>::identity();
    match G::QUATERNION {
        Some(i) => {
            let (w, x, y, z) = (q[i], q[i + 1], q[i + 2], q[i + 3]);
            let m = [
                [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
                [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
                [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
            ];
            for a in 0..NF.min(3) {
                for b in 0..NF.min(3) {
                    r[(a, b)] = m[a][b];
                }
            }
        }
        None => {
            // The planar base angle follows x and y.
            let theta = q[NF];
            let (s, c) = (ComplexField::sin(theta), ComplexField::cos(theta));
            r[(0, 0)] = c;
            r[(0, 1)] = -s;
            r[(1, 0)] = s;
            r[(1, 1)] = c;
        }
    }
    r
}

/// Hamilton product a * b of quaternions (w, x, y, z).
pub fn quaternion_multiply(a: &Vector4<f64>, b: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )
}

/// exp(phi / 2) as a unit quaternion: the rotation by the rotation vector phi.
pub fn quaternion_exp(phi: &Vector3<f64>) -> Vector4<f64> {
    let angle = phi.norm();
    let half = 0.5 * angle;
    // sin(x)/x by its series where the division would lose digits.
    let sinc = if angle < 1e-4 { 0.5 - angle * angle / 48.0 } else { ComplexField::sin(half) / angle };
    Vector4::new(ComplexField::cos(half), sinc * phi[0], sinc * phi[1], sinc * phi[2])
}

/// The rotation vector of a unit quaternion, for the representative with
/// w >= 0 (the rotation by at most pi).
pub fn quaternion_log(q: &Vector4<f64>) -> Vector3<f64> {
    let (w, v) =
        if q[0] < 0.0 { (-q[0], -Vector3::new(q[1], q[2], q[3])) } else { (q[0], Vector3::new(q[1], q[2], q[3])) };
    let s = v.norm();
    let angle = 2.0 * RealField::atan2(s, w);
    // angle / sin(angle / 2) -> 2 as the rotation vanishes.
    let scale = if s < 1e-12 { 2.0 / w } else { angle / s };
    v * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_and_log_are_inverse_and_exp_is_unit() {
        for phi in [Vector3::new(0.3, -1.2, 0.5), Vector3::new(1e-9, 2e-9, 0.0), Vector3::new(0.0, 0.0, 3.0)] {
            let q = quaternion_exp(&phi);
            assert!((q.norm() - 1.0).abs() < 1e-15);
            assert!((quaternion_log(&q) - phi).norm() < 1e-14, "{phi}");
        }
    }

    #[test]
    fn a_quarter_turn_about_z_maps_x_to_y() {
        let q = quaternion_exp(&Vector3::new(0.0, 0.0, core::f64::consts::FRAC_PI_2));
        // R x = q * (0, x) * conj(q)
        let x = Vector4::new(0.0, 1.0, 0.0, 0.0);
        let conj = Vector4::new(q[0], -q[1], -q[2], -q[3]);
        let rotated = quaternion_multiply(&quaternion_multiply(&q, &x), &conj);
        assert!((rotated - Vector4::new(0.0, 0.0, 1.0, 0.0)).norm() < 1e-15, "{rotated}");
    }
}
