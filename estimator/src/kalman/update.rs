//! Measurement updates, one scalar channel at a time (diagonal noise, so no
//! matrix is inverted): a channel that measures one error-state component
//! ([`unit_update`]) and one along a dense row ([`dense_update`]).

use nalgebra::{SMatrix, SVector};

use super::linalg::axpy;

/// Scalar update of component i by residual `residual` (minus what earlier
/// channels already corrected) with noise variance r; returns the
/// normalised innovation squared.
pub(crate) fn unit_update<const NX: usize>(
    p: &mut SMatrix<f64, NX, NX>,
    dx: &mut SVector<f64, NX>,
    i: usize,
    residual: f64,
    r: f64,
) -> f64 {
    // Column i from the upper triangle (rows above i) and row i (right of it).
    let mut c = SVector::<f64, NX>::zeros();
    c.rows_mut(0, i + 1).copy_from(&p.column(i).rows(0, i + 1));
    for k in (i + 1)..NX {
        c[k] = p[(i, k)];
    }
    let s = c[i] + r;
    let innovation = residual - dx[i];
    *dx += c * (innovation / s);
    // P - c c^T / s: the Joseph form for H = e_i and the optimal gain; the
    // upper triangle only (mirrored later).
    for (j, column) in p.as_mut_slice().chunks_exact_mut(NX).enumerate() {
        axpy(&mut column[..=j], -(c[j] / s), &c.as_slice()[..=j]);
    }
    innovation * innovation / s
}

/// Scalar update along a dense row h (the residual already net of the
/// earlier corrections) in the Joseph form.
pub(crate) fn dense_update<const NX: usize>(
    p: &mut SMatrix<f64, NX, NX>,
    dx: &mut SVector<f64, NX>,
    h: &SVector<f64, NX>,
    innovation: f64,
    r: f64,
) -> f64 {
    let ph = *p * h;
    let s = h.dot(&ph) + r;
    let k = ph / s;
    *dx += k * innovation;
    // (I - k h^T) P (I - k h^T)^T + r k k^T
    let mut lp = *p;
    lp.ger(-1.0, &k, &ph, 1.0); // (I - k h^T) P, P symmetric
    let lph = lp * h;
    lp.ger(-1.0, &lph, &k, 1.0); // ... (I - h k^T)
    lp.ger(r, &k, &k, 1.0);
    *p = lp;
    innovation * innovation / s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kalman::linalg::mirror_upper;
    use nalgebra::{Matrix3, Vector3};

    /// The unit update is the textbook Kalman update for H = e_i: the same
    /// posterior covariance and correction as the dense Joseph form.
    #[test]
    fn unit_and_dense_updates_agree_for_a_unit_row() {
        let p0 = Matrix3::new(2.0, 0.3, -0.1, 0.3, 1.0, 0.2, -0.1, 0.2, 0.5);
        let (mut pu, mut pd) = (p0, p0);
        let (mut du, mut dd) = (Vector3::zeros(), Vector3::zeros());
        let nis_u = unit_update(&mut pu, &mut du, 1, 0.4, 0.25);
        mirror_upper(&mut pu);
        let nis_d = dense_update(&mut pd, &mut dd, &Vector3::new(0.0, 1.0, 0.0), 0.4, 0.25);
        assert!((pu - pd).abs().max() < 1e-15 && (du - dd).norm() < 1e-15);
        assert!((nis_u - nis_d).abs() < 1e-15 && (nis_u - 0.16 / 1.25).abs() < 1e-15);
    }
}
