//! `am verify`: every generated term against an independent numeric
//! computation, on seeded random states.
//!
//! Independent means: the reference is formed from lower-level quantities
//! by finite differences or by a formula evaluated here, never from the
//! generated term itself. Energies come from the emitted body poses,
//! matrices from finite differences of energies and positions, the Coriolis
//! vector from the Euler-Lagrange equation formed numerically from T, the
//! input matrix from the virtual work of the emitted actuator geometry, and
//! the estimates from the paper's formula evaluated with nalgebra's SVD.

use estimator::nalgebra::{DMatrix, DVector, SMatrix, SVector};
use estimator::{Error, GeneratedModel, InputKind, Model, Parameters, Workspace};
use rand::{RngExt, SeedableRng};

use crate::fd;
use crate::primitives::{actuators, bodies, body_angular_velocity};

/// Outcome of one check over all samples.
#[derive(Clone, Debug)]
pub struct Check {
    pub term: &'static str,
    pub reference: &'static str,
    /// Largest max|generated - reference| over the samples.
    pub max_abs: f64,
    /// Largest max|generated - reference| / max|reference|.
    pub max_rel: f64,
    /// Pass when max|generated - reference| <= tolerance * max(1, max|reference|).
    pub tolerance: f64,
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

/// A random state: positions in a few metres, angles within +-1 rad, rates
/// within +-2, thrusts within their limits, tensions within 0..5 N.
pub struct RandomState<const NQ: usize, const NU: usize> {
    pub q: SVector<f64, NQ>,
    pub qd: SVector<f64, NQ>,
    pub qdd: SVector<f64, NQ>,
    pub u: SVector<f64, NU>,
}

pub fn random_state<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    rng: &mut impl rand::Rng,
) -> RandomState<NQ, NU> {
    let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.random::<f64>();
    let q = SVector::from_fn(|i, _| if G::COORDINATES[i].len() == 1 { uniform(-3.0, 3.0) } else { uniform(-1.0, 1.0) });
    let qd = SVector::from_fn(|_, _| uniform(-2.0, 2.0));
    let qdd = SVector::from_fn(|_, _| uniform(-5.0, 5.0));
    let u = SVector::from_fn(|i, _| {
        let spec = G::INPUTS[i];
        let hi = if spec.max.is_finite() { spec.max } else { 5.0 };
        uniform(spec.min, hi)
    });
    RandomState { q, qd, qdd, u }
}

fn pinv_solve<const NQ: usize, const NF: usize>(j: &SMatrix<f64, NF, NQ>, tau: &SVector<f64, NQ>) -> DVector<f64> {
    let jt = DMatrix::from_column_slice(NQ, NF, j.transpose().as_slice());
    let pinv = jt.pseudo_inverse(1e-12).expect("SVD of a finite matrix");
    pinv * DVector::from_column_slice(tau.as_slice())
}

/// Runs every check on `samples` random states drawn from `seed`.
pub fn verify<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    samples: usize,
    seed: u64,
) -> Result<Vec<Check>, Error> {
    let model = Model::<G, NQ, NU, NF>::with_defaults();
    let mut ws = Workspace::<G, NQ, NU, NF>::new();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let gravity = model.params().get("gravity").expect("every model has a gravity parameter");

    let mut c_jee = Accumulator::new("J_EE", "central differences of x_EE", 1e-8);
    let mut c_t = Accumulator::new("T", "sum of m|v|^2/2 + w'Iw/2 from body poses", 1e-8);
    let mut c_m = Accumulator::new("M", "Hessian of T in qd (exact for a quadratic)", 1e-10);
    let mut c_vg = Accumulator::new("V_gravity", "sum of m g <up, com> from body poses", 1e-12);
    let mut c_g = Accumulator::new("G", "gradient of V_gravity", 1e-8);
    let mut c_k = Accumulator::new("K", "gradient of V_spring", 1e-8);
    let mut c_cor = Accumulator::new("coriolis", "d/dt dT/dqd - dT/dq from T alone", 1e-7);
    let mut c_cmat = Accumulator::new("C", "C(q, qd) qd equals the coriolis vector", 1e-12);
    let mut c_c0 = Accumulator::new("C", "C(q, 0) = 0", 1e-15);
    let mut c_skew = Accumulator::new("C", "Mdot - 2C skew (Mdot by differences of M)", 1e-7);
    let mut c_d = Accumulator::new("D", "symmetric, positive semi-definite", 1e-14);
    let mut c_a = Accumulator::new("A", "virtual work of rotors and tendons", 1e-8);
    let mut c_dyn_m = Accumulator::new("dynamics.M", "Kane's M equals the Hessian-of-T M", 1e-12);
    let mut c_dyn_h = Accumulator::new("dynamics.h", "A u - C qd - D qd - G - K from the terms", 1e-12);
    let mut c_static = Accumulator::new("static_estimate", "pinv(J_EE^T)(G + K - A u), nalgebra SVD", 1e-10);
    let mut c_dynamic =
        Accumulator::new("dynamic_estimate", "pinv(J_EE^T)(M qdd + C qd + D qd + G + K - A u), nalgebra", 1e-10);

    for _ in 0..samples {
        let s = random_state::<G, NQ, NU, NF>(&mut rng);
        let (q, qd, qdd, u) = (&s.q, &s.qd, &s.qdd, &s.u);

        let j = estimator::compute_ee_jacobian(&model, &mut ws, q)?;
        let j_num = fd::jacobian(q, fd::STEP, |x| estimator::compute_ee_position(&model, &mut ws, x))?;
        c_jee.add(j.as_slice(), j_num.as_slice());

        // T from body poses: velocities and rotation rates by differences along qd.
        let t = estimator::compute_kinetic_energy(&model, &mut ws, q, qd)?;
        let (plus, minus) =
            (bodies(&model, &mut ws, &(q + qd * fd::STEP))?, bodies(&model, &mut ws, &(q - qd * fd::STEP))?);
        let here = bodies(&model, &mut ws, q)?;
        let mut t_num = 0.0;
        let mut v_num = 0.0;
        for b in 0..here.mass.len() {
            let v = (&plus.com[b] - &minus.com[b]) / (2.0 * fd::STEP);
            let rate = (&plus.rotation[b] - &minus.rotation[b]) / (2.0 * fd::STEP);
            let w = body_angular_velocity(&here.rotation[b], &rate);
            t_num += 0.5 * here.mass[b] * v.norm_squared() + 0.5 * (w.transpose() * &here.inertia[b] * &w)[0];
            let up = here.com[b][here.com[b].len() - 1];
            v_num += here.mass[b] * gravity * up;
        }
        c_t.add(&[t], &[t_num]);
        c_vg.add(&[estimator::compute_gravity_potential(&model, &mut ws, q)?], &[v_num]);

        let m = estimator::compute_mass_matrix(&model, &mut ws, q)?;
        let m_num = fd::hessian(qd, 1.0, |v| estimator::compute_kinetic_energy(&model, &mut ws, q, v))?;
        c_m.add(m.as_slice(), m_num.as_slice());

        let g = estimator::compute_generalized_gravity(&model, &mut ws, q)?;
        c_g.add(
            g.as_slice(),
            fd::gradient(q, fd::STEP, |x| estimator::compute_gravity_potential(&model, &mut ws, x))?.as_slice(),
        );
        let k = estimator::compute_spring_forces(&model, &mut ws, q)?;
        c_k.add(
            k.as_slice(),
            fd::gradient(q, fd::STEP, |x| estimator::compute_spring_potential(&model, &mut ws, x))?.as_slice(),
        );

        // Euler-Lagrange from T alone, along q(s) = q + s qd at constant qd:
        // C qd = d/ds [dT/dqd](q + s qd) - dT/dq. dT/dqd is exact with h = 1
        // (T is quadratic in qd).
        let coriolis = estimator::compute_coriolis(&model, &mut ws, q, qd)?;
        let dt_dqd_rate = fd::derivative(1e-5, |s| {
            fd::gradient(qd, 1.0, |v| estimator::compute_kinetic_energy(&model, &mut ws, &(q + qd * s), v))
        })?;
        let dt_dq = fd::gradient(q, fd::STEP, |x| estimator::compute_kinetic_energy(&model, &mut ws, x, qd))?;
        c_cor.add(coriolis.as_slice(), (dt_dqd_rate - dt_dq).as_slice());

        let c = estimator::compute_coriolis_matrix(&model, &mut ws, q, qd)?;
        c_cmat.add((c * qd).as_slice(), coriolis.as_slice());
        c_c0.add_residual(estimator::compute_coriolis_matrix(&model, &mut ws, q, &SVector::zeros())?.as_slice(), 0.0);
        let m_dot = (estimator::compute_mass_matrix(&model, &mut ws, &(q + qd * fd::STEP))?
            - estimator::compute_mass_matrix(&model, &mut ws, &(q - qd * fd::STEP))?)
            / (2.0 * fd::STEP);
        let n = m_dot - c * 2.0;
        c_skew.add_residual((n + n.transpose()).as_slice(), m_dot.abs().max());

        let d = estimator::compute_damping_matrix(&model, &mut ws)?;
        let min_eig = DMatrix::from_column_slice(NQ, NQ, d.as_slice()).symmetric_eigenvalues().min().min(0.0);
        c_d.add_residual(&[(d - d.transpose()).abs().max(), min_eig], d.abs().max());

        // Virtual work: thrust u_i along a_i at r_i(q) gives (dr_i/dq)^T a_i;
        // a tendon whose length changes by L(q) gives -dL/dq.
        let a = estimator::compute_input_matrix(&model, &mut ws, q)?;
        let here = actuators(&model, &mut ws, q)?;
        let mut a_num = SMatrix::<f64, NQ, NU>::zeros();
        let (mut rotor, mut tendon) = (0, 0);
        for (col, spec) in G::INPUTS.iter().enumerate() {
            for i in 0..NQ {
                let (mut xp, mut xm) = (*q, *q);
                xp[i] += fd::STEP;
                xm[i] -= fd::STEP;
                let (p, mm) = (actuators(&model, &mut ws, &xp)?, actuators(&model, &mut ws, &xm)?);
                a_num[(i, col)] = match spec.kind {
                    InputKind::Thrust => {
                        let dr = (&p.rotor_position[rotor] - &mm.rotor_position[rotor]) / (2.0 * fd::STEP);
                        dr.dot(&here.rotor_axis[rotor])
                    }
                    InputKind::Tension => -(p.tendon_length[tendon] - mm.tendon_length[tendon]) / (2.0 * fd::STEP),
                };
            }
            match spec.kind {
                InputKind::Thrust => rotor += 1,
                InputKind::Tension => tendon += 1,
            }
        }
        c_a.add(a.as_slice(), a_num.as_slice());

        let terms = estimator::compute_dynamics(&model, &mut ws, q, qd, u)?;
        c_dyn_m.add(terms.mass_matrix.as_slice(), m.as_slice());
        let spring_gravity = g + k;
        let h = a * u - coriolis - d * qd - spring_gravity;
        c_dyn_h.add(terms.bias.as_slice(), h.as_slice());

        let st = estimator::static_estimate(&model, &mut ws, q, u)?;
        c_static.add(st.force.as_slice(), pinv_solve(&j, &(spring_gravity - a * u)).as_slice());
        let dy = estimator::dynamic_estimate(&model, &mut ws, q, qd, qdd, u)?;
        let tau = m * qdd + coriolis + d * qd + spring_gravity - a * u;
        c_dynamic.add(dy.force.as_slice(), pinv_solve(&j, &tau).as_slice());
    }
    Ok([c_jee, c_t, c_m, c_vg, c_g, c_k, c_cor, c_cmat, c_c0, c_skew, c_d, c_a, c_dyn_m, c_dyn_h, c_static, c_dynamic]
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
        // The full run is `am verify`; this keeps the library path honest.
        let checks = verify::<estimator::planar4::Planar4, 7, 4, 2>(3, 7).unwrap();
        assert_eq!(checks.len(), 16);
        assert!(checks.iter().all(|c| c.passed), "{}", table("planar4", 3, 7, &checks));
    }
}
