//! The process model: the generated forward dynamics and its Jacobians at
//! one state ([`linearize`]), the linearly implicit Euler step's transition
//! matrix ([`transition`]) and the covariance's propagation through it
//! ([`propagate_covariance`]).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::linalg::{axpy, axpy4, solve_transposed, Lu};
use super::settings::KalmanSettings;
use super::state::Layout;
use crate::spec::FunctionId;
use crate::{validate, Error, GeneratedModel, InputKind, Model, Parameters};

/// The process model at one state: v' and its error-state Jacobian rows.
pub(crate) struct Linearization<const NV: usize, const NF: usize> {
    pub(crate) vd: SVector<f64, NV>,
    /// dv'/d(dq), dv'/dv, dv'/df, dv'/ds.
    pub(crate) f_vq: SMatrix<f64, NV, NV>,
    pub(crate) f_vv: SMatrix<f64, NV, NV>,
    pub(crate) f_vf: SMatrix<f64, NV, NF>,
    pub(crate) f_vs: SVector<f64, NV>,
    /// J_EE at the state (its Gram matrix conditions the force).
    pub(crate) j_ee: SMatrix<f64, NF, NV>,
    /// Column s, for each position-controlled joint's speed s: how every
    /// speed's v' moves per unit of that servo's acceleration (1 at s,
    /// -M_rr^-1 M_rs on the known rows); zero columns elsewhere.
    pub(crate) servo_directions: SMatrix<f64, NV, NV>,
}

/// The process model and its Jacobians at (q, v) with input u (thrusts
/// scaled by s) and force f. `NX` sizes the stacked right-hand sides (at
/// least 2 NV + NF + 1; the filter's error-state dimension).
#[allow(clippy::too_many_arguments)]
pub(crate) fn linearize<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
    const NX: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    work: &mut G::FilterWork,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
    f: &SVector<f64, NF>,
    s: f64,
) -> Result<Linearization<NV, NF>, Error> {
    let mut scaled = *u;
    for (i, spec) in G::INPUTS.iter().enumerate() {
        if spec.kind == InputKind::Thrust {
            scaled[i] *= s;
        }
    }
    let (mut vd, mut m, mut dr_dq, mut dr_dv, mut j_ee, mut thrust, mut coupling) = (
        SVector::<f64, NV>::zeros(),
        SMatrix::<f64, NV, NV>::zeros(),
        SMatrix::<f64, NV, NV>::zeros(),
        SMatrix::<f64, NV, NV>::zeros(),
        SMatrix::<f64, NF, NV>::zeros(),
        SVector::<f64, NV>::zeros(),
        SMatrix::<f64, NV, NV>::zeros(),
    );
    let function = G::function(FunctionId::FilterModel);
    // NV x NV with servos, empty without (the table says which).
    let coupling_len = function.output_sizes[6].min(NV * NV);
    function.call(
        work,
        [q.as_slice(), v.as_slice(), scaled.as_slice(), f.as_slice(), model.params().as_slice()],
        [
            vd.as_mut_slice(),
            m.as_mut_slice(),
            dr_dq.as_mut_slice(),
            dr_dv.as_mut_slice(),
            j_ee.as_mut_slice(),
            thrust.as_mut_slice(),
            &mut coupling.as_mut_slice()[..coupling_len],
        ],
    )?;
    validate::result("filter_model", vd.as_slice())?;
    validate::result("filter_model", dr_dq.as_slice())?;
    validate::result("filter_model", dr_dv.as_slice())?;
    let chol = m.cholesky().ok_or(Error::NonFiniteResult { function: "filter_model", index: 0 })?;
    // M^-1 [dr/dq, dr/dv, J_EE^T, thrust / s], every right-hand side at
    // once and transposed (one row each), so that the substitutions run
    // down contiguous columns of length NX.
    let mut rhs = SMatrix::<f64, NX, NV>::zeros();
    rhs.fixed_view_mut::<NV, NV>(0, 0).copy_from(&dr_dq.transpose());
    rhs.fixed_view_mut::<NV, NV>(NV, 0).copy_from(&dr_dv.transpose());
    rhs.fixed_view_mut::<NF, NV>(2 * NV, 0).copy_from(&j_ee);
    rhs.fixed_view_mut::<1, NV>(2 * NV + NF, 0).copy_from(&(thrust / s).transpose());
    solve_transposed(&chol.l(), &mut rhs);
    let mut servo_directions = SMatrix::<f64, NV, NV>::zeros();
    for s in (0..NV).filter(|&s| !G::ESTIMATE_ROWS[s]) {
        // M_f has the identity on the servo rows: its solve gives M_rr^-1 M_rs.
        let mut direction = -chol.solve(&coupling.column(s).into_owned());
        direction[s] = 1.0;
        servo_directions.set_column(s, &direction);
    }
    Ok(Linearization {
        vd,
        f_vq: rhs.fixed_view::<NV, NV>(0, 0).transpose(),
        f_vv: rhs.fixed_view::<NV, NV>(NV, 0).transpose(),
        f_vf: rhs.fixed_view::<NF, NV>(2 * NV, 0).transpose(),
        f_vs: rhs.fixed_view::<1, NV>(2 * NV + NF, 0).transpose(),
        j_ee,
        servo_directions,
    })
}

/// The transition of one interval: Phi, and what its q rows are made of
/// (the covariance's propagation uses that structure instead of
/// multiplying them out).
pub(crate) struct Transition<const NX: usize> {
    /// Phi, whole (the smoother's gain needs it).
    pub(crate) phi: SMatrix<f64, NX, NX>,
    /// The interval [s].
    dt: f64,
    /// A's attitude block on a spatial base (rows 3..6 of q), the identity
    /// elsewhere, and its inverse.
    a3: Option<Matrix3<f64>>,
    a3_inv: Option<Matrix3<f64>>,
}

/// The q and v rows of Phi applied to a symmetric P~: X^T = P~ Phi_q^T and
/// Y^T = P~ Phi_v^T.
struct Halves<const NV: usize, const NX: usize> {
    xt: SMatrix<f64, NX, NV>,
    yt: SMatrix<f64, NX, NV>,
}

impl<const NX: usize> Transition<NX> {
    /// Phi_v's column l (its v rows), where Phi keeps it: can be non-zero
    /// for the q, v, f and s columns.
    fn phi_v_column<const NV: usize>(&self, l: usize) -> &[f64] {
        &self.phi.data.0[l][NV..2 * NV]
    }

    /// [`Halves`] of P~ = P + Q (Q diagonal), from Phi's structure: Y^T's
    /// columns are sums of P's over Phi_v's non-zero columns,
    /// X^T = (P~_q + dt Y^T) A^-T.
    fn halves<const NV: usize, const NF: usize>(
        &self,
        p: &SMatrix<f64, NX, NX>,
        noise: &SVector<f64, NX>,
    ) -> Halves<NV, NX> {
        let k = Layout::<NV, NF>::B;
        let columns = &p.data.0;
        let mut yt = SMatrix::<f64, NX, NV>::zeros();
        // P's q columns copied, not zeroed and then overwritten.
        let mut xt = SMatrix::<f64, NX, NV>::from_data(nalgebra::ArrayStorage(core::array::from_fn(|i| columns[i])));
        // Y^T's column i: sum over l of Phi_v[i, l] (P's column l + the
        // noise at entry l), four l at a time in one pass over the target
        // ([`axpy4`]); the four entries that take a noise term are then
        // redone one term at a time, so every entry's additions come in the
        // order of the plain loop (and round alike).
        let fours = k / 4 * 4;
        for (i, y) in yt.data.0.iter_mut().enumerate() {
            let phi = |l: usize| self.phi.data.0[l][NV + i];
            for l0 in (0..fours).step_by(4) {
                let a: [f64; 4] = core::array::from_fn(|j| phi(l0 + j));
                let saved: [f64; 4] = core::array::from_fn(|j| y[l0 + j]);
                axpy4(y, a, core::array::from_fn(|j| &columns[l0 + j][..]));
                for (j, start) in saved.into_iter().enumerate() {
                    let m = l0 + j;
                    let mut value = start;
                    for (jj, &aj) in a.iter().enumerate() {
                        value += aj * columns[l0 + jj][m];
                        if jj == j {
                            value += noise[m] * aj;
                        }
                    }
                    y[m] = value;
                }
            }
            for (l, column) in columns[..k].iter().enumerate().skip(fours) {
                axpy(y, phi(l), column);
                y[l] += noise[l] * phi(l);
            }
        }
        for (i, (y, x)) in yt.data.0.iter().zip(xt.data.0.iter_mut()).enumerate() {
            axpy(x, self.dt, y);
            x[i] += noise[i];
        }
        if let Some(a) = self.a3_inv {
            let columns = xt.fixed_columns::<3>(3) * a.transpose();
            xt.fixed_columns_mut::<3>(3).copy_from(&columns);
        }
        Halves { xt, yt }
    }

    /// Phi^-1 = I - dt F, the matrix the linearly implicit step solves
    /// with, so no inversion: q rows [A, -dt I, 0], v rows [-dt F_vq,
    /// I - dt F_vv, -dt F_v(f, s), 0], the identity's on f, s and b (`lin`
    /// the linearisation this transition was formed from), written into
    /// `inverse`, where its caller keeps it (a 9.8 kB matrix returned by
    /// value is copied on its way).
    pub(crate) fn inverse_into<const NV: usize, const NF: usize>(
        &self,
        lin: &Linearization<NV, NF>,
        inverse: &mut SMatrix<f64, NX, NX>,
    ) {
        let dt = self.dt;
        let (iv, i_f, is) = (Layout::<NV, NF>::V, Layout::<NV, NF>::F, Layout::<NV, NF>::S);
        // Column by column into the caller's matrix (nalgebra's identity
        // fill and view copies through a reference were 5,000 instructions
        // on planar4, six times this).
        let columns = &mut inverse.data.0;
        for (c, column) in columns.iter_mut().enumerate() {
            column.fill(0.0);
            column[c] = 1.0;
        }
        for c in 0..NV {
            columns[iv + c][c] = -dt;
            for r in 0..NV {
                columns[c][iv + r] = lin.f_vq[(r, c)] * -dt;
                columns[iv + c][iv + r] = (if r == c { 1.0 } else { 0.0 }) - lin.f_vv[(r, c)] * dt;
            }
        }
        if let Some(a) = self.a3 {
            for c in 0..3 {
                for r in 0..3 {
                    columns[3 + c][3 + r] = a[(r, c)];
                }
            }
        }
        for r in 0..NV {
            for k in 0..NF {
                columns[i_f + k][iv + r] = lin.f_vf[(r, k)] * -dt;
            }
            columns[is][iv + r] = lin.f_vs[r] * -dt;
        }
    }
}

/// The linearly implicit Euler step's transition matrix Phi = (I - dt F)^-1,
/// formed by block elimination: F = [[Fqq, I, 0], [F_vq, F_vv, F_v(f, s)],
/// [0, 0, 0]] with Fqq = -[w]x on a spatial attitude (zero elsewhere), so
/// with A = I - dt Fqq and the NV x NV Schur complement
/// S = I - dt F_vv - dt^2 F_vq A^-1, W = S^-1:
///
/// ```text
/// Phi_vq = dt W F_vq A^-1   Phi_vv = W          Phi_v(f,s) = dt W F_v(f,s)
/// Phi_qq = A^-1 + dt A^-1 Phi_vq   Phi_qv = dt A^-1 W   Phi_q(f,s) = dt A^-1 Phi_v(f,s)
/// ```
///
/// and identity on f, s and b: the q rows are A^-1 (E_q + dt Phi_v), E_q
/// the rows of the identity that pick q.
pub(crate) fn transition<const NV: usize, const NF: usize, const NX: usize>(
    lin: &Linearization<NV, NF>,
    v: &SVector<f64, NV>,
    dt: f64,
    spatial: bool,
) -> Transition<NX> {
    // A^-1 is the identity but for a spatial base's attitude block: apply
    // that 3 x 3 block alone instead of NV x NV products.
    let a3 = if spatial {
        // The attitude error follows dtheta' = -w x dtheta + dw, w the body
        // rate at speed indices 3..6.
        let w = Vector3::new(v[3], v[4], v[5]) * dt;
        let a = Matrix3::new(1.0, -w[2], w[1], w[2], 1.0, -w[0], -w[1], w[0], 1.0);
        Some(a)
    } else {
        None
    };
    let a3_inv = a3.map(|a| a.try_inverse().unwrap_or_else(Matrix3::identity));
    let mut f_vq_a = lin.f_vq;
    if let Some(a) = a3_inv {
        let columns = f_vq_a.fixed_columns::<3>(3) * a;
        f_vq_a.fixed_columns_mut::<3>(3).copy_from(&columns);
    }
    let schur = SMatrix::<f64, NV, NV>::identity() - lin.f_vv * dt - f_vq_a * (dt * dt);
    let w = Lu::new(schur).inverse();
    let phi_vq = w * f_vq_a * dt;
    let phi_vf = w * lin.f_vf * dt;
    let phi_vs = w * lin.f_vs * dt;
    let mut phi = SMatrix::<f64, NX, NX>::identity();
    let (iv, i_f, is) = (Layout::<NV, NF>::V, Layout::<NV, NF>::F, Layout::<NV, NF>::S);
    // The q rows, [I + phi_vq dt, w dt, phi_vf dt, phi_vs dt], then A^-1 on the left.
    let mut q_rows = SMatrix::<f64, NV, NX>::zeros();
    q_rows.fixed_view_mut::<NV, NV>(0, 0).copy_from(&(SMatrix::<f64, NV, NV>::identity() + phi_vq * dt));
    q_rows.fixed_view_mut::<NV, NV>(0, iv).copy_from(&(w * dt));
    q_rows.fixed_view_mut::<NV, NF>(0, i_f).copy_from(&(phi_vf * dt));
    q_rows.fixed_view_mut::<NV, 1>(0, is).copy_from(&(phi_vs * dt));
    if let Some(a) = a3_inv {
        let rows = a * q_rows.fixed_rows::<3>(3);
        q_rows.fixed_rows_mut::<3>(3).copy_from(&rows);
    }
    phi.fixed_rows_mut::<NV>(0).copy_from(&q_rows);
    phi.fixed_view_mut::<NV, NV>(iv, 0).copy_from(&phi_vq);
    phi.fixed_view_mut::<NV, NV>(iv, iv).copy_from(&w);
    phi.fixed_view_mut::<NV, NF>(iv, i_f).copy_from(&phi_vf);
    phi.fixed_view_mut::<NV, 1>(iv, is).copy_from(&phi_vs);
    Transition { phi, dt, a3, a3_inv }
}

/// P- = Phi (P + Q) Phi^T (Q the diagonal process noise over the
/// interval), from Phi's structure: its rows for f, s and b are the
/// identity's, its v rows Phi_v have zero columns for b, and its q rows
/// are A^-1 (E_q + dt Phi_v). With P~ = P + Q, Y = Phi_v P~ and
/// X = A^-1 (P~_q + dt Y) (the q rows of Phi P~):
///
/// ```text
/// P-_vv = Y Phi_v^T   P-_vq = Phi_v X^T   P-_qq = (A^-1 (X_q^T + dt P-_vq))^T
/// P-_rest,v = Y_rest^T   P-_rest,q = X_rest^T   P-_rest,rest = P~_rest,rest
/// ```
///
/// (X_q: X's q columns; rest: f, s, b): two NV-row products instead of the
/// four of Phi_q and Phi_v by their transposes, half the multiplications.
/// Every inner loop runs down a contiguous column.
pub(crate) fn propagate_covariance<const NV: usize, const NF: usize, const NX: usize>(
    transition: &Transition<NX>,
    p: &SMatrix<f64, NX, NX>,
    noise: &SVector<f64, NX>,
    out: &mut SMatrix<f64, NX, NX>,
) {
    let (dt, r) = (transition.dt, 2 * NV);
    let k = Layout::<NV, NF>::B;
    let Halves { xt, yt } = transition.halves::<NV, NF>(p, noise);
    // Phi_v Y^T and Phi_v X^T: axpys down Phi_v's columns.
    let (mut p_vv, mut p_vq) = (SMatrix::<f64, NV, NV>::zeros(), SMatrix::<f64, NV, NV>::zeros());
    for (b, (vv, vq)) in p_vv.data.0.iter_mut().zip(p_vq.data.0.iter_mut()).enumerate() {
        let fours = k / 4 * 4;
        for l in (0..fours).step_by(4) {
            let columns = core::array::from_fn(|j| transition.phi_v_column::<NV>(l + j));
            axpy4(vv, core::array::from_fn(|j| yt[(l + j, b)]), columns);
            axpy4(vq, core::array::from_fn(|j| xt[(l + j, b)]), columns);
        }
        for l in fours..k {
            let column = transition.phi_v_column::<NV>(l);
            axpy(vv, yt[(l, b)], column);
            axpy(vq, xt[(l, b)], column);
        }
    }
    let mut z: SMatrix<f64, NV, NV> = xt.fixed_rows::<NV>(0) + p_vq * dt;
    if let Some(a) = transition.a3_inv {
        let rows = a * z.fixed_rows::<3>(3);
        z.fixed_rows_mut::<3>(3).copy_from(&rows);
    }
    // Column by column, each a contiguous array: the q and v columns
    // whole, then the rest's from P~ with the upper rows mirrored.
    let rows = out.data.0.iter_mut();
    for (c, column) in rows.enumerate() {
        if c < NV {
            for i in 0..NV {
                column[i] = z[(c, i)];
            }
            column[NV..r].copy_from_slice(&p_vq.data.0[c]);
            column[r..].copy_from_slice(&xt.data.0[c][r..]);
        } else if c < r {
            for i in 0..NV {
                column[i] = p_vq[(c - NV, i)];
            }
            column[NV..r].copy_from_slice(&p_vv.data.0[c - NV]);
            column[r..].copy_from_slice(&yt.data.0[c - NV][r..]);
        } else {
            for i in 0..NV {
                column[i] = xt[(c, i)];
                column[NV + i] = yt[(c, i)];
            }
            column[r..].copy_from_slice(&p.data.0[c][r..]);
            column[c] += noise[c];
        }
    }
}

/// Diagonal of the continuous process noise (per second). A servo's speed
/// has none here: its noise is [`servo_noise`], along its direction.
pub(crate) fn process_noise<const NV: usize, const NF: usize, const NX: usize>(
    s: &KalmanSettings<NV>,
    with_accelerometer: bool,
    known_rows: &[bool; NV],
) -> SVector<f64, NX> {
    let mut n = SVector::<f64, NX>::zeros();
    for i in (0..NV).filter(|&i| known_rows[i]) {
        n[Layout::<NV, NF>::V + i] = s.acceleration_noise[i] * s.acceleration_noise[i];
    }
    for k in 0..NF {
        n[Layout::<NV, NF>::F + k] = s.force_rate * s.force_rate;
        if with_accelerometer && s.sigma_acc.is_some() {
            n[Layout::<NV, NF>::B + k] = s.bias_rate * s.bias_rate;
        }
    }
    if s.estimate_thrust_scale {
        n[Layout::<NV, NF>::S] = s.thrust_scale_rate * s.thrust_scale_rate;
    }
    n
}

/// The speeds' process noise over `dt` from the servos' unknown
/// accelerations: sum over servos s of sigma_s^2 dt g_s g_s^T, g_s the
/// servo's direction (its own speed and the reaction on the others), so
/// that the filter can explain the base's reaction to a moving arm instead
/// of reading it as a force.
pub(crate) fn servo_noise<const NV: usize, const NF: usize>(
    s: &KalmanSettings<NV>,
    lin: &Linearization<NV, NF>,
    known_rows: &[bool; NV],
    dt: f64,
) -> SMatrix<f64, NV, NV> {
    let mut e = SMatrix::<f64, NV, NV>::zeros();
    for i in (0..NV).filter(|&i| !known_rows[i]) {
        let g = lin.servo_directions.column(i);
        e += g * g.transpose() * (s.acceleration_noise[i] * s.acceleration_noise[i] * dt);
    }
    e
}

/// A uniform(-1, 1) source from a seed, for the tests' random matrices.
#[cfg(test)]
pub(crate) fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut seed = seed;
    move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

#[cfg(test)]
impl<const NV: usize, const NF: usize> Linearization<NV, NF> {
    /// Random Jacobian blocks of a stiff arm's sizes (the damping's
    /// hundreds per second), for tests.
    pub(crate) fn random(uniform: &mut impl FnMut() -> f64) -> Self {
        Self {
            vd: SVector::zeros(),
            f_vq: SMatrix::from_fn(|_, _| 50.0 * uniform()),
            f_vv: SMatrix::from_fn(|_, _| 200.0 * uniform()),
            f_vf: SMatrix::from_fn(|_, _| 10.0 * uniform()),
            f_vs: SVector::from_fn(|_, _| 5.0 * uniform()),
            j_ee: SMatrix::zeros(),
            servo_directions: SMatrix::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    //! The structured propagation and Phi^-1 against what they stand for:
    //! a wrong block (the attitude's A^-1 on the wrong side, a transposed
    //! coupling, the noise on the wrong rows, a column of Phi_v left out, a
    //! sign of dt F) shows as a difference from Phi (P + Q) Phi^T formed
    //! densely, or in Phi^-1 Phi - I.
    use super::*;

    fn check<const NV: usize, const NF: usize, const NX: usize>(spatial: bool) {
        let mut uniform = uniform(7);
        let lin = Linearization::<NV, NF>::random(&mut uniform);
        let v = SVector::<f64, NV>::from_fn(|_, _| 3.0 * uniform());
        let transition = transition::<NV, NF, NX>(&lin, &v, 1e-3, spatial);
        let root = SMatrix::<f64, NX, NX>::from_fn(|_, _| uniform());
        let p = root * root.transpose();
        let noise = SVector::<f64, NX>::from_fn(|i, _| if i >= NV { uniform().abs() } else { 0.0 });
        let mut out = SMatrix::<f64, NX, NX>::zeros();
        propagate_covariance::<NV, NF, NX>(&transition, &p, &noise, &mut out);
        let dense = transition.phi * (p + SMatrix::from_diagonal(&noise)) * transition.phi.transpose();
        let error = (out - dense).abs().max() / dense.abs().max();
        assert!(error < 1e-14, "relative error {error:e}");
        assert!((out - out.transpose()).abs().max() <= 1e-15 * dense.abs().max());
        // Phi^-1 from F's blocks, against the LU-formed Phi.
        let mut inverse = SMatrix::<f64, NX, NX>::zeros();
        transition.inverse_into(&lin, &mut inverse);
        let error = (inverse * transition.phi - SMatrix::<f64, NX, NX>::identity()).abs().max();
        assert!(error < 1e-13, "Phi^-1 Phi - I: {error:e}");
    }

    #[test]
    fn the_structured_propagation_is_phi_p_phi_transposed() {
        check::<5, 2, 15>(false);
        check::<8, 3, 23>(true);
    }
}
