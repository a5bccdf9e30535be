//! The base accelerometer as a measurement: what it reads (the specific
//! force at the base's centre of mass in the body frame, R^T (p'' + g e_up)
//! plus its bias) and that reading's rows of the measurement matrix H.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::process::Linearization;
use super::state::Layout;
use crate::structure::BaseKind;
use crate::{GeneratedModel, Model, Parameters};

/// The TDK ICM-42688-P's accelerometer noise density, 70 ug/sqrt(Hz)
/// (datasheet DS-000347, the part on many current flight controllers), in
/// (m/s^2)/sqrt(Hz): the default of every tool that needs one.
pub const ICM42688P_DENSITY: f64 = 70e-6 * 9.80665;

/// The standard deviation of one sample of white noise of `density`
/// [(m/s^2)/sqrt(Hz)] sampled at `rate` [Hz]: the density over the Nyquist
/// band, density sqrt(rate / 2) [m/s^2].
pub fn sample_sigma(density: f64, rate: f64) -> f64 {
    density * nalgebra::ComplexField::sqrt(0.5 * rate)
}

/// What a base accelerometer reads: the specific force at the base's
/// centre of mass in the body frame, R^T (p'' + g e_up) [m/s^2] (dim NF),
/// from the configuration and the speeds' rate v' (its first NF entries
/// are the base's world-frame acceleration).
pub fn specific_force<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    vd: &SVector<f64, NV>,
) -> SVector<f64, NF> {
    let gravity = model.params().as_slice()[G::STRUCTURE.gravity];
    let mut world = SVector::<f64, NF>::from_fn(|k, _| vd[k]);
    world[NF - 1] += gravity;
    crate::manifold::base_rotation::<G, NQ, NV, NU, NF>(q).transpose() * world
}

/// The accelerometer's prediction R^T (p'' + g e_up) + b at the state,
/// and its rows of H (NF x NX).
pub(crate) fn predict<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
    const NX: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    bias: &SVector<f64, NF>,
    lin: &Linearization<NV, NF>,
) -> (SVector<f64, NF>, SMatrix<f64, NF, NX>) {
    let gravity = model.params().as_slice()[G::STRUCTURE.gravity];
    let mut world = SVector::<f64, NF>::from_fn(|k, _| lin.vd[k]);
    world[NF - 1] += gravity;
    let (iv, i_f, is, ib) = (Layout::<NV, NF>::V, Layout::<NV, NF>::F, Layout::<NV, NF>::S, Layout::<NV, NF>::B);
    let mut rows = SMatrix::<f64, NF, NX>::zeros();
    // R^T applied to the base-translation rows of the process Jacobian.
    let rotate = |r: &SMatrix<f64, NF, NF>, rows: &mut SMatrix<f64, NF, NX>| {
        for k in 0..NF {
            for j in 0..NV {
                let (mut a, mut b) = (0.0, 0.0);
                for l in 0..NF {
                    a += r[(l, k)] * lin.f_vq[(l, j)];
                    b += r[(l, k)] * lin.f_vv[(l, j)];
                }
                rows[(k, j)] = a;
                rows[(k, iv + j)] = b;
            }
            for j in 0..NF {
                rows[(k, i_f + j)] = (0..NF).map(|l| r[(l, k)] * lin.f_vf[(l, j)]).sum();
            }
            rows[(k, is)] = (0..NF).map(|l| r[(l, k)] * lin.f_vs[l]).sum();
            rows[(k, ib + k)] = 1.0;
        }
    };
    let r = crate::manifold::base_rotation::<G, NQ, NV, NU, NF>(q);
    rotate(&r, &mut rows);
    let body = r.transpose() * world;
    // The attitude error rotates the reading: d(R^T w)/d(dtheta) = [R^T w]x
    // in space, d/dtheta (R(theta)^T w) in the plane.
    match G::STRUCTURE.base {
        BaseKind::Spatial => {
            let a = Vector3::new(body[0], body[1], body[NF - 1]);
            let skew = Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0);
            for k in 0..NF.min(3) {
                for j in 0..3 {
                    rows[(k, NF + j)] += skew[(k, j)];
                }
            }
        }
        BaseKind::Planar => {
            // Planar: the angle is speed index NF (after x, y); R^T w turns by -theta.
            rows[(0, NF)] += body[1];
            rows[(1, NF)] -= body[0];
        }
    }
    (body + bias, rows)
}
