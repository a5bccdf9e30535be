//! `am verify`: every generated term against an independent numeric
//! computation, on seeded random states.
//!
//! Independent means: the reference is formed from lower-level quantities
//! by finite differences, by a formula evaluated here, or by the
//! Newton-Euler oracle (`oracle.rs`, written from the physics and the
//! model's structure), never from the generated term itself. Finite
//! differences move on the configuration manifold (q (+) h v, the
//! exponential map that keeps a quaternion unit), so every check holds for
//! spatial models as for planar ones. Energies come from the emitted body
//! poses, matrices from finite differences of energies and positions, the
//! Coriolis vector from Lagrange's equations in chart coordinates formed
//! numerically from T, the input matrix from the virtual work of the
//! emitted actuator geometry, the estimates from the paper's formula with
//! nalgebra's SVD, and the whole equation from the oracle.

use estimator::nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector3, Vector4};
use estimator::structure::Structure;
use estimator::{Error, GeneratedModel, InputKind, Model, Parameters, Workspace};
use rand::{RngExt, SeedableRng};

use crate::fd::{self, manifold};
use crate::oracle;
use crate::primitives::{actuators, bodies, body_angular_velocity};

/// Outcome of one check over all samples.
#[derive(Clone, Debug)]
pub struct Check {
    /// The term checked (`M`, `J_EE`, ...).
    pub term: &'static str,
    /// What it is checked against.
    pub reference: &'static str,
    /// Largest max|generated - reference| over the samples.
    pub max_abs: f64,
    /// Largest max|generated - reference| / max|reference|.
    pub max_rel: f64,
    /// Pass when max|generated - reference| <= tolerance * max(1, max|reference|).
    pub tolerance: f64,
    /// Whether it held on every sample.
    pub passed: bool,
}

/// Largest magnitude, NaN if any value is NaN (f64::max would skip it).
fn worst(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m: f64, v| if v.is_nan() || m.is_nan() { f64::NAN } else { m.max(v.abs()) })
}

struct Accumulator {
    term: &'static str,
    reference: &'static str,
    tolerance: f64,
    max_abs: f64,
    max_rel: f64,
    passed: bool,
}

impl Accumulator {
    fn new(term: &'static str, reference: &'static str, tolerance: f64) -> Self {
        Self { term, reference, tolerance, max_abs: 0.0, max_rel: 0.0, passed: true }
    }

    fn add(&mut self, generated: &[f64], reference: &[f64]) {
        assert_eq!(generated.len(), reference.len(), "{}: compared arrays differ in length", self.term);
        let abs = worst(generated.iter().zip(reference).map(|(a, b)| a - b));
        self.record(abs, worst(reference.iter().copied()));
    }

    /// A quantity that should vanish, judged against the size of `scale`.
    fn add_residual(&mut self, residual: &[f64], scale: f64) {
        self.record(worst(residual.iter().copied()), scale);
    }

    fn record(&mut self, abs: f64, scale: f64) {
        let rel = if scale > 0.0 {
            abs / scale
        } else if abs == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
        self.max_abs = worst([self.max_abs, abs].into_iter());
        self.max_rel = worst([self.max_rel, rel].into_iter());
        // NaN anywhere fails the check
        self.passed &= abs <= self.tolerance * scale.max(1.0);
    }

    fn finish(self) -> Check {
        Check {
            term: self.term,
            reference: self.reference,
            max_abs: self.max_abs,
            max_rel: self.max_rel,
            tolerance: self.tolerance,
            passed: self.passed,
        }
    }
}

/// A random state: positions in a few metres, a uniformly random attitude
/// for a spatial base, angles within +-1 rad, speeds within +-2,
/// accelerations within +-5, thrusts within their limits, tensions within
/// 0..5 N.
pub struct RandomState<const NQ: usize, const NV: usize, const NU: usize> {
    /// Configuration.
    pub q: SVector<f64, NQ>,
    /// Speeds.
    pub v: SVector<f64, NV>,
    /// Their rates.
    pub vd: SVector<f64, NV>,
    /// Inputs.
    pub u: SVector<f64, NU>,
}

/// A [`RandomState`] of model `G` drawn from `rng`.
pub fn random_state<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    rng: &mut impl rand::Rng,
) -> RandomState<NQ, NV, NU> {
    let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.random::<f64>();
    let mut q: SVector<f64, NQ> =
        SVector::from_fn(|i, _| if G::COORDINATES[i].len() == 1 { uniform(-3.0, 3.0) } else { uniform(-1.0, 1.0) });
    if let Some(i) = G::QUATERNION {
        // A normalised Gaussian 4-vector is uniform on the rotations.
        let mut gauss = || {
            let (a, b) = (uniform(1e-12, 1.0), uniform(0.0, 1.0));
            (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
        };
        let quat = Vector4::new(gauss(), gauss(), gauss(), gauss()).normalize();
        q.fixed_rows_mut::<4>(i).copy_from(&quat);
    }
    let v = SVector::from_fn(|_, _| uniform(-2.0, 2.0));
    let vd = SVector::from_fn(|_, _| uniform(-5.0, 5.0));
    let u = SVector::from_fn(|i, _| {
        let spec = G::INPUTS[i];
        let hi = if spec.max.is_finite() { spec.max } else { 5.0 };
        uniform(spec.min, hi)
    });
    RandomState { q, v, vd, u }
}

/// pinv(J^T) tau for J^T of full column rank, by Householder QR (nalgebra):
/// f = R^-1 Q^T tau. Accurate to the condition number times rounding;
/// nalgebra's SVD pseudo-inverse of these tall matrices was measured a
/// thousand times less accurate (1e-11 against 1e-15 on spatial4).
/// Only the rows in `known` take part: a position-controlled joint's row
/// carries its servo's unknown torque (a zero row drops out of the
/// least-squares problem exactly).
fn pinv_solve<const NV: usize, const NF: usize>(
    j: &SMatrix<f64, NF, NV>,
    tau: &SVector<f64, NV>,
    known: &[bool; NV],
) -> DVector<f64> {
    let mask = |i: usize| if known[i] { 1.0 } else { 0.0 };
    let jt = DMatrix::from_fn(NV, NF, |r, c| j[(c, r)] * mask(r));
    let qr = jt.qr();
    let tau = DVector::from_fn(NV, |r, _| tau[r] * mask(r));
    let qt_tau = qr.q().transpose() * tau;
    qr.r().solve_upper_triangular(&qt_tau).unwrap_or_else(|| DVector::from_element(NF, f64::NAN))
}

fn dvec<const N: usize>(v: SVector<f64, N>) -> DVector<f64> {
    DVector::from_column_slice(v.as_slice())
}

/// The speeds B(xi) xi' of a configuration in chart coordinates xi around
/// q (q(xi) = q (+) xi): the identity but for a spatial base's attitude,
/// whose body angular velocity is J_r(phi) phi'.
fn chart_speeds<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    xi: &SVector<f64, NV>,
    xi_rate: &SVector<f64, NV>,
) -> SVector<f64, NV> {
    let mut v = *xi_rate;
    if let Some(i) = G::QUATERNION {
        let phi = Vector3::new(xi[i], xi[i + 1], xi[i + 2]);
        let rate = Vector3::new(xi_rate[i], xi_rate[i + 1], xi_rate[i + 2]);
        v.fixed_rows_mut::<3>(i).copy_from(&(manifold::right_jacobian(&phi) * rate));
    }
    v
}

/// Runs every check on `samples` random states drawn from `seed`.
pub fn verify<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    samples: usize,
    seed: u64,
) -> Result<Vec<Check>, Error> {
    if samples == 0 {
        // No state checked is no check passed.
        return Err(Error::InvalidSetting { name: "samples", value: 0.0 });
    }
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let params = *model.params();
    let p = params.as_slice();
    let mut ws = Workspace::<G, NQ, NV, NU, NF>::new();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let gravity = p[G::STRUCTURE.gravity];
    // The rows the estimates solve with, from the structure's joints (not
    // from the generated ESTIMATE_ROWS): every row but a servo's.
    let mut known = [true; NV];
    for axis in G::STRUCTURE.links.iter().flat_map(|l| l.axes) {
        known[axis.velocity] = axis.actuation != estimator::structure::Actuation::Position;
    }
    if known != G::ESTIMATE_ROWS {
        return Err(Error::InvalidSetting { name: "ESTIMATE_ROWS (disagrees with the joints' actuation)", value: 0.0 });
    }

    let mut c_jee = Accumulator::new("J_EE", "central differences of x_EE along q (+) h v", 1e-8);
    let mut c_n = Accumulator::new("N", "d/dh of q (+) h v, the exponential map", 1e-8);
    let mut c_t = Accumulator::new("T", "sum of m|v|^2/2 + w'Iw/2 from body poses", 1e-8);
    let mut c_m = Accumulator::new("M", "Hessian of T in v (exact for a quadratic)", 1e-10);
    let mut c_vg = Accumulator::new("V_gravity", "sum of m g <up, com> from body poses", 1e-12);
    let mut c_g = Accumulator::new("G", "gradient of V_gravity along q (+) h v", 1e-8);
    let mut c_k = Accumulator::new("K", "gradient of V_spring along q (+) h v", 1e-8);
    let mut c_cor = Accumulator::new("coriolis", "Lagrange in chart coordinates, from T alone", 1e-7);
    let mut c_cmat = Accumulator::new("C", "C(q, v) v equals the coriolis vector", 1e-12);
    let mut c_c0 = Accumulator::new("C", "C(q, 0) = 0", 1e-15);
    let mut c_skew = Accumulator::new("C", "Mdot - 2C skew (Mdot by differences of M)", 1e-7);
    let mut c_d = Accumulator::new("D", "symmetric, positive semi-definite", 1e-14);
    let mut c_a = Accumulator::new("A", "virtual work of rotors and tendons", 1e-8);
    let mut c_dyn_m = Accumulator::new("dynamics.M", "Kane's M equals the Hessian-of-T M", 1e-12);
    let mut c_dyn_h = Accumulator::new("dynamics.h", "A u - C v - D v - G - K from the terms", 1e-12);
    let mut c_static = Accumulator::new("static_estimate", "pinv(J_EE^T)(G + K - A u), nalgebra QR", 1e-10);
    let mut c_dynamic = Accumulator::new("dynamic_estimate", "pinv(J_EE^T)(M v' + C v + D v + G + K - A u), QR", 1e-10);
    let mut o_rnea = Accumulator::new("M v' + C v + G", "oracle: recursive Newton-Euler", 1e-10);
    let mut o_x = Accumulator::new("x_EE", "oracle: forward kinematics", 1e-12);
    let mut o_j = Accumulator::new("J_EE", "oracle: EE velocity per unit speed", 1e-12);
    let mut o_t = Accumulator::new("T", "oracle: sum of 1/2 (m|v_c|^2 + w'Iw) over bodies", 1e-12);
    let mut o_a = Accumulator::new("A", "oracle: thrusts, reaction torques, tendon moments", 1e-12);
    let mut o_kd = Accumulator::new("K + D v", "oracle: joint springs and dampers", 1e-12);
    let mut o_fd = Accumulator::new("forward_dynamics", "oracle: residual of the whole equation with J_EE^T f", 1e-9);

    for _ in 0..samples {
        let s = random_state::<G, NQ, NV, NU, NF>(&mut rng);
        let (q, v, vd, u) = (&s.q, &s.v, &s.vd, &s.u);
        let step = |x: &SVector<f64, NQ>, d: &SVector<f64, NV>, h: f64| manifold::step::<G, NQ, NV, NU, NF>(x, d, h);

        let j = estimator::compute_ee_jacobian(&model, &mut ws, q)?;
        let j_num = manifold::jacobian::<G, Error, NQ, NV, NU, NF>(q, |x| {
            estimator::compute_ee_position(&model, &mut ws, x).map(dvec)
        })?;
        c_jee.add(j.as_slice(), j_num.as_slice());

        let n = estimator::compute_configuration_rate_matrix(&model, &mut ws, q)?;
        let qdot = manifold::along::<G, Error, NQ, NV, NU, NF>(q, v, fd::STEP, |x| Ok(dvec(*x)))?;
        c_n.add((n * v).as_slice(), qdot.as_slice());

        // T from body poses: velocities and rotation rates by differences along v.
        let t = estimator::compute_kinetic_energy(&model, &mut ws, q, v)?;
        let (plus, minus) =
            (bodies(&model, &mut ws, &step(q, v, fd::STEP))?, bodies(&model, &mut ws, &step(q, v, -fd::STEP))?);
        let here = bodies(&model, &mut ws, q)?;
        let mut t_num = 0.0;
        let mut v_num = 0.0;
        for b in 0..here.mass.len() {
            let vc = (&plus.com[b] - &minus.com[b]) / (2.0 * fd::STEP);
            let rate = (&plus.rotation[b] - &minus.rotation[b]) / (2.0 * fd::STEP);
            let w = body_angular_velocity(&here.rotation[b], &rate);
            t_num += 0.5 * here.mass[b] * vc.norm_squared() + 0.5 * (w.transpose() * &here.inertia[b] * &w)[0];
            let up = here.com[b][here.com[b].len() - 1];
            v_num += here.mass[b] * gravity * up;
        }
        c_t.add(&[t], &[t_num]);
        c_vg.add(&[estimator::compute_gravity_potential(&model, &mut ws, q)?], &[v_num]);

        let m = estimator::compute_mass_matrix(&model, &mut ws, q)?;
        let m_num = fd::hessian(v, 1.0, |w| estimator::compute_kinetic_energy(&model, &mut ws, q, w))?;
        c_m.add(m.as_slice(), m_num.as_slice());

        let g = estimator::compute_generalized_gravity(&model, &mut ws, q)?;
        let g_num = manifold::jacobian::<G, Error, NQ, NV, NU, NF>(q, |x| {
            estimator::compute_gravity_potential(&model, &mut ws, x).map(|e| DVector::from_element(1, e))
        })?;
        c_g.add(g.as_slice(), g_num.as_slice());
        let k = estimator::compute_spring_forces(&model, &mut ws, q)?;
        let k_num = manifold::jacobian::<G, Error, NQ, NV, NU, NF>(q, |x| {
            estimator::compute_spring_potential(&model, &mut ws, x).map(|e| DVector::from_element(1, e))
        })?;
        c_k.add(k.as_slice(), k_num.as_slice());

        // Lagrange's equations in chart coordinates xi around q, from T alone:
        // T_chart(xi, xi') = T(q (+) xi, B(xi) xi'). At xi = 0 (B = I, and
        // B' v = 0 because w x w = 0) the velocity-product forces are
        // C v = d/ds [dT_chart/dxi'](s v, v) - dT_chart/dxi (0, v). dT/dxi' is
        // exact with h = 1 (T is quadratic in the speeds).
        let mut t_chart = |xi: &SVector<f64, NV>, rate: &SVector<f64, NV>| {
            estimator::compute_kinetic_energy(
                &model,
                &mut ws,
                &step(q, xi, 1.0),
                &chart_speeds::<G, NQ, NV, NU, NF>(xi, rate),
            )
        };
        let momentum_rate = fd::derivative(1e-5, |s| fd::gradient(v, 1.0, |r| t_chart(&(v * s), r)))?;
        let dt_dxi = fd::gradient(&SVector::<f64, NV>::zeros(), fd::STEP, |xi| t_chart(xi, v))?;
        let coriolis = estimator::compute_coriolis(&model, &mut ws, q, v)?;
        c_cor.add(coriolis.as_slice(), (momentum_rate - dt_dxi).as_slice());

        let c = estimator::compute_coriolis_matrix(&model, &mut ws, q, v)?;
        c_cmat.add((c * v).as_slice(), coriolis.as_slice());
        c_c0.add_residual(estimator::compute_coriolis_matrix(&model, &mut ws, q, &SVector::zeros())?.as_slice(), 0.0);
        let m_dot = (estimator::compute_mass_matrix(&model, &mut ws, &step(q, v, fd::STEP))?
            - estimator::compute_mass_matrix(&model, &mut ws, &step(q, v, -fd::STEP))?)
            / (2.0 * fd::STEP);
        let skew = m_dot - c * 2.0;
        c_skew.add_residual((skew + skew.transpose()).as_slice(), m_dot.abs().max());

        let d = estimator::compute_damping_matrix(&model, &mut ws)?;
        let min_eig = DMatrix::from_column_slice(NV, NV, d.as_slice()).symmetric_eigenvalues().min().min(0.0);
        c_d.add_residual(&[(d - d.transpose()).abs().max(), min_eig], d.abs().max());

        // Virtual work: thrust u_i along a_i at r_i(q) gives (dr_i/dv)^T a_i, plus
        // the reaction torque's spin c u_i a_i^body . w_base; a tendon whose
        // length changes by L(q) gives -dL/dv. The rotor's thrust scale and
        // reaction coefficient come from the structure.
        let a = estimator::compute_input_matrix(&model, &mut ws, q)?;
        let here = actuators(&model, &mut ws, q)?;
        let mut a_num = SMatrix::<f64, NV, NU>::zeros();
        let (mut rotor, mut tendon) = (0, 0);
        for (col, spec) in G::INPUTS.iter().enumerate() {
            for i in 0..NV {
                let e = SVector::<f64, NV>::from_fn(|r, _| f64::from(u8::from(r == i)));
                let (pl, mi) = (
                    actuators(&model, &mut ws, &step(q, &e, fd::STEP))?,
                    actuators(&model, &mut ws, &step(q, &e, -fd::STEP))?,
                );
                a_num[(i, col)] = match spec.kind {
                    InputKind::Thrust => {
                        let r = &G::STRUCTURE.rotors[rotor];
                        let dr = (&pl.rotor_position[rotor] - &mi.rotor_position[rotor]) / (2.0 * fd::STEP);
                        let mut work = dr.dot(&here.rotor_axis[rotor]);
                        if G::QUATERNION.is_some() && (3..6).contains(&i) {
                            work += r.spin * Structure::value(p, r.reaction) * r.axis[i - 3];
                        }
                        p[r.thrust_scale] * work
                    }
                    InputKind::Tension => -(pl.tendon_length[tendon] - mi.tendon_length[tendon]) / (2.0 * fd::STEP),
                };
            }
            match spec.kind {
                InputKind::Thrust => rotor += 1,
                InputKind::Tension => tendon += 1,
            }
        }
        c_a.add(a.as_slice(), a_num.as_slice());

        let terms = estimator::compute_dynamics(&model, &mut ws, q, v, u)?;
        c_dyn_m.add(terms.mass_matrix.as_slice(), m.as_slice());
        let spring_gravity = g + k;
        let h = a * u - coriolis - d * v - spring_gravity;
        c_dyn_h.add(terms.bias.as_slice(), h.as_slice());

        let st = estimator::static_estimate(&model, &mut ws, q, u)?;
        c_static.add(st.force.as_slice(), pinv_solve(&j, &(spring_gravity - a * u), &known).as_slice());
        let dy = estimator::dynamic_estimate(&model, &mut ws, q, v, vd, u)?;
        let tau = m * vd + coriolis + d * v + spring_gravity - a * u;
        c_dynamic.add(dy.force.as_slice(), pinv_solve(&j, &tau, &known).as_slice());

        // The oracle: an implementation from the physics that shares nothing
        // with the generated code.
        let o = oracle::evaluate::<G, NQ, NV, NU, NF>(&params, q, v, vd);
        o_rnea.add((m * vd + coriolis + g).as_slice(), o.inverse_dynamics.as_slice());
        o_x.add(estimator::compute_ee_position(&model, &mut ws, q)?.as_slice(), o.ee_position.as_slice());
        o_j.add(j.as_slice(), o.ee_jacobian.as_slice());
        o_t.add(&[t], &[o.kinetic_energy]);
        o_a.add(a.as_slice(), o.input_matrix.as_slice());
        o_kd.add((k + d * v).as_slice(), o.passive.as_slice());
        // The simulator's right-hand side: its acceleration under an EE force
        // must make the oracle's whole equation balance.
        let f = SVector::<f64, NF>::from_fn(|i, _| 0.7 - 0.4 * i as f64);
        let (_, vd_forward) = estimator::compute_forward_dynamics(&model, &mut ws, q, v, u, &f)?;
        let balanced = oracle::evaluate::<G, NQ, NV, NU, NF>(&params, q, v, &vd_forward);
        let u_d = DVector::from_column_slice(u.as_slice());
        let applied = &balanced.input_matrix * u_d + dvec(oracle::ee_force::<G, NQ, NV, NU, NF>(&params, q, &f));
        let residual = dvec(balanced.inverse_dynamics + balanced.passive) - &applied;
        o_fd.add_residual(residual.as_slice(), worst(applied.iter().copied()));
    }
    Ok([
        c_jee, c_n, c_t, c_m, c_vg, c_g, c_k, c_cor, c_cmat, c_c0, c_skew, c_d, c_a, c_dyn_m, c_dyn_h, c_static,
        c_dynamic, o_rnea, o_x, o_j, o_t, o_a, o_kd, o_fd,
    ]
    .into_iter()
    .map(Accumulator::finish)
    .collect())
}

/// The table `am verify` prints.
pub fn table(model: &str, samples: usize, seed: u64, checks: &[Check]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    writeln!(s, "model {model}: {samples} random states (seed {seed})").unwrap();
    writeln!(s, "{:<17} {:<58} {:>10} {:>10} {:>9}  verdict", "term", "reference", "max abs", "max rel", "tolerance")
        .unwrap();
    for c in checks {
        writeln!(
            s,
            "{:<17} {:<58} {:>10.2e} {:>10.2e} {:>9.0e}  {}",
            c.term,
            c.reference,
            c.max_abs,
            c.max_rel,
            c.tolerance,
            if c.passed { "ok" } else { "FAIL" }
        )
        .unwrap();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accumulator_scales_the_tolerance_and_fails_on_nan() {
        let mut a = Accumulator::new("x", "test", 1e-6);
        a.add(&[1000.0 + 1e-4], &[1000.0]); // 1e-7 relative: within 1e-6 of a large value
        assert!(a.passed);
        a.add(&[1e-5], &[0.0]); // small reference: judged against 1, 1e-5 > 1e-6
        assert!(!a.passed);
        let mut b = Accumulator::new("x", "test", 1e-6);
        b.add(&[f64::NAN], &[1.0]);
        assert!(!b.finish().passed);
    }

    #[test]
    fn every_model_passes_with_few_samples() {
        // The full run is `am verify`; this keeps the library path honest
        // for every generated model.
        macro_rules! check {
            ($name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
                let checks = verify::<$ty, $nq, $nv, $nu, $nf>(3, 7).unwrap();
                assert_eq!(checks.len(), 24);
                assert!(checks.iter().all(|c| c.passed), "{}", table(stringify!($name), 3, 7, &checks));
            };
        }
        estimator::for_each_model!(check);
    }
}
