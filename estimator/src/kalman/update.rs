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
    let c = upper_column(p, i);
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

/// From this error-state dimension on, unit channels are updated in fused
/// pairs ([`unit_update_pair`], the same numbers to the last bit): 6-10 %
/// fewer instructions per filter update on hexa3 (NX = 25), servo3 and
/// spatial4, but 8-18 % more on planar2, planar4 and the tool (NX of 15
/// and 19), whose triangle's columns are too short for the fused loop to
/// pay for itself (callgrind, 2026-12-22).
pub(crate) const PAIRED_FROM_NX: usize = 25;

/// A sample's unit channels, in order: each updated as it comes on a small
/// state, in fused pairs on a large one ([`PAIRED_FROM_NX`]). A channel is
/// (component, residual, noise variance).
pub(crate) struct UnitUpdates {
    pending: Option<(usize, f64, f64)>,
    nis_sum: f64,
    channels: usize,
}

impl UnitUpdates {
    pub(crate) fn new() -> Self {
        Self { pending: None, nis_sum: 0.0, channels: 0 }
    }

    /// Updates P and dx with the channel (or holds it to pair it with the next).
    pub(crate) fn push<const NX: usize>(
        &mut self,
        p: &mut SMatrix<f64, NX, NX>,
        dx: &mut SVector<f64, NX>,
        channel: (usize, f64, f64),
    ) {
        self.channels += 1;
        if NX < PAIRED_FROM_NX {
            self.nis_sum += unit_update(p, dx, channel.0, channel.1, channel.2);
        } else if let Some(first) = self.pending.take() {
            let (a, b) = unit_update_pair(p, dx, first, channel);
            self.nis_sum += a;
            self.nis_sum += b;
        } else {
            self.pending = Some(channel);
        }
    }

    /// Updates with a channel still held; returns the sum of the channels'
    /// normalised innovations squared and their count.
    pub(crate) fn finish<const NX: usize>(
        mut self,
        p: &mut SMatrix<f64, NX, NX>,
        dx: &mut SVector<f64, NX>,
    ) -> (f64, usize) {
        if let Some((i, residual, r)) = self.pending.take() {
            self.nis_sum += unit_update(p, dx, i, residual, r);
        }
        (self.nis_sum, self.channels)
    }
}

/// Two [`unit_update`]s in a row, of components `a.0` and `b.0` (each with
/// its residual and noise variance), with one pass over the triangle: the
/// second channel's column is read as the first update leaves it, and each
/// entry takes P + k_a c_a + k_b c_b in that order, so the result is the
/// two updates' to the last bit at half the triangle's loads and stores.
/// Returns both normalised innovations squared.
pub(crate) fn unit_update_pair<const NX: usize>(
    p: &mut SMatrix<f64, NX, NX>,
    dx: &mut SVector<f64, NX>,
    a: (usize, f64, f64),
    b: (usize, f64, f64),
) -> (f64, f64) {
    let ca = upper_column(p, a.0);
    let sa = ca[a.0] + a.2;
    let innovation_a = a.1 - dx[a.0];
    *dx += ca * (innovation_a / sa);
    // Column b of P - c_a c_a^T / s_a, from its upper triangle as the
    // first update would have written it.
    let i = b.0;
    let mut cb = SVector::<f64, NX>::zeros();
    for r in 0..=i {
        cb[r] = p[(r, i)] + -(ca[i] / sa) * ca[r];
    }
    for k in (i + 1)..NX {
        cb[k] = p[(i, k)] + -(ca[k] / sa) * ca[i];
    }
    let sb = cb[i] + b.2;
    let innovation_b = b.1 - dx[i];
    *dx += cb * (innovation_b / sb);
    for (j, column) in p.as_mut_slice().chunks_exact_mut(NX).enumerate() {
        let (ka, kb) = (-(ca[j] / sa), -(cb[j] / sb));
        // Three slices of one length, indexed: a chain of zips was not
        // reduced to a vector loop.
        let n = j + 1;
        let (y, xa, xb) = (&mut column[..n], &ca.as_slice()[..n], &cb.as_slice()[..n]);
        for m in 0..n {
            y[m] = (y[m] + ka * xa[m]) + kb * xb[m];
        }
    }
    (innovation_a * innovation_a / sa, innovation_b * innovation_b / sb)
}

/// Column i of P from its upper triangle (rows above i, then row i right of it).
fn upper_column<const NX: usize>(p: &SMatrix<f64, NX, NX>, i: usize) -> SVector<f64, NX> {
    let mut c = SVector::<f64, NX>::zeros();
    c.rows_mut(0, i + 1).copy_from(&p.column(i).rows(0, i + 1));
    for k in (i + 1)..NX {
        c[k] = p[(i, k)];
    }
    c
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

    /// The fused pair is the two unit updates in a row, to the last bit
    /// (covariance, correction and both NIS), whichever of the two
    /// components comes first: a second column read before the first
    /// update, or a term added out of order, would differ.
    #[test]
    fn a_pair_of_unit_updates_is_the_two_in_a_row() {
        let root =
            SMatrix::<f64, 6, 6>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 1.7 + if i == j { 3.0 } else { 0.0 });
        let p0 = root * root.transpose();
        for (a, b) in [(1, 4), (4, 1), (0, 5), (2, 3)] {
            let (mut ps, mut pp) = (p0, p0);
            let (mut ds, mut dp) = (SVector::<f64, 6>::zeros(), SVector::<f64, 6>::zeros());
            let na = unit_update(&mut ps, &mut ds, a, 0.3, 0.2);
            let nb = unit_update(&mut ps, &mut ds, b, -0.7, 0.05);
            let (ma, mb) = unit_update_pair(&mut pp, &mut dp, (a, 0.3, 0.2), (b, -0.7, 0.05));
            mirror_upper(&mut ps);
            mirror_upper(&mut pp);
            assert_eq!(ps, pp, "components {a}, {b}");
            assert_eq!(ds, dp, "components {a}, {b}");
            assert_eq!((na, nb), (ma, mb), "components {a}, {b}");
        }
    }
}
