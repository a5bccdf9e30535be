//! A linearly implicit integrator for the stiff arm: the Rosenbrock-W
//! method ROS34PW2 (Rang and Angermann 2005, "New Rosenbrock W-methods of
//! order 3 for partial differential algebraic equations of index 1", BIT
//! 45): four stages,
//!
//! ```text
//! W = I - g h J
//! W k_i = f(t + a_i h, y + h sum_j a_ij k_j) + h J sum_j g_ij k_j
//! y+ = y + h sum_i b_i k_i,  error estimate h sum_i (b_i - bhat_i) k_i
//! ```
//!
//! third order for any matrix J (a W-method), L-stable and stiffly
//! accurate for the exact Jacobian, with an embedded second-order method
//! for step control. (The order conditions are checked in this module's
//! tests.)
//!
//! Why this and what J is: the simulator's stiffness is physical and
//! linear: joint damping on light links (spatial4's universal joints turn
//! links of 1e-7 kg m^2 about their axes), joint springs, and the contact's
//! spring and damper. J holds exactly those:
//!
//! ```text
//! J = [ 0,        N(q)     ]   (q' = N v)
//!     [ -M^-1 K, -M^-1 D   ]   (v' = M^-1 (... - D v - K dtheta ...))
//! ```
//!
//! with M the generated mass matrix, D the damping matrix plus J_EE^T d n n^T
//! J_EE for every wall in contact (and the friction law's slope), K the
//! joint stiffness plus J_EE^T k n n^T J_EE. Measured on planar4's wall
//! start, its eigenvalues match the full Jacobian's stiff ones (-16,572,
//! -5,118, -648 1/s) to 0.1 %. W k = b then reduces to one symmetric
//! positive definite NV x NV system, (M + c D + c^2 K) k_v = M b_v -
//! c K N+ b_q, k_q = b_q + c N k_v (c = g h), one Cholesky factorisation per
//! step; with the v rows multiplied by M, the products J x need no M^-1. The configuration dependence
//! of M, gravity and the Coriolis forces stay explicit: they are slow.
//! The input's time dependence (rotor lag) enters through f only, not
//! through a df/dt term: with a lag the method's order on the rotor states
//! may drop, never its stability.
//!
//! Steps are accepted on the RMS of the error estimate weighted by
//! atol + rtol |y| and resized with its order (h ~ err^-1/3); a spatial
//! attitude is renormalised after every accepted step. A contact event
//! inside a step is located by regula falsi (Illinois) on fresh steps of
//! shorter length from the step's start, so the state at the event is an
//! integration result, not an interpolation.
//!
//! Tried first and measured (wall scenario, planar4): ROS2 (Verwer et al.
//! 1999, order 2). Stable with the same J, but its error estimate compares
//! with linearly implicit Euler, which leaves 6 % of every stiff transient
//! the control steps start in the joint rates; at rtol 1e-4 it took 27,000
//! steps (3x faster than Dormand-Prince), at 1e-6 418,000.

// The coefficient tables keep every digit the paper prints.
#![allow(clippy::excessive_precision)]

use estimator::nalgebra::{SMatrix, SVector};
use estimator::{Error, GeneratedModel};

use crate::integrate::outcome::{IntegrationError, Stats, EVENT_TIME_TOLERANCE, MAX_EVENTS_PER_INTERVAL};
use differential_equations::traits::State as _;

use crate::plant::{Linearization, Plant, PlantState};

// ROS34PW2's coefficients: gamma, a_ij, g_ij (strictly lower), b, bhat,
// with the digits the paper prints (the literals round to the nearest f64).
const GAMMA: f64 = 4.3586652150845900e-01;
const A: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [8.7173304301691801e-01, 0.0, 0.0, 0.0],
    [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
];
const G: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [-8.7173304301691801e-01, 0.0, 0.0, 0.0],
    [-9.0338057013044082e-01, 5.4180672388095326e-02, 0.0, 0.0],
    [2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01, 0.0],
];
const B: [f64; 4] = [2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, 4.3586652150845900e-01];
const B_HAT: [f64; 4] = [3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01];
/// Order of the embedded estimate + 1: the step's error scales as h^3.
const ERROR_ORDER: f64 = 3.0;
/// Step-size controller: safety factor and bounds of the change per step.
const SAFETY: f64 = 0.9;
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 5.0;
/// Rejected steps in a row before giving up.
const MAX_REJECTS: usize = 60;

/// ROS34PW2 with the stiff part of the Jacobian; see the module documentation.
#[derive(Clone, Debug)]
pub struct RosenbrockW {
    pub rtol: f64,
    pub atol: f64,
    /// The next step to try (0: choose from the interval).
    h_next: f64,
    pub stats: Stats,
}

/// One step's result.
struct Step<const NQ: usize, const NV: usize> {
    y: PlantState<NQ, NV>,
    /// RMS of the weighted error estimate (<= 1: accept).
    error: f64,
}

impl RosenbrockW {
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self { rtol, atol, h_next: 0.0, stats: Stats::default() }
    }

    /// One step of length h from (t, y), f0 = f(t, y).
    fn step<G_: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
        &mut self,
        plant: &Plant<'_, G_, NQ, NV, NU, NF>,
        t: f64,
        y: &PlantState<NQ, NV>,
        f0: &PlantState<NQ, NV>,
        lin: &Linearization<NQ, NV>,
        h: f64,
    ) -> Result<Step<NQ, NV>, Error> {
        let singular = Error::NonFiniteResult { function: "Rosenbrock-W matrix", index: 0 };
        let c = GAMMA * h;
        let w = (lin.mass + lin.damping * c + lin.stiffness * (c * c)).cholesky().ok_or(singular)?;
        let n: SMatrix<f64, NQ, NV> = lin.rate_map;
        let tangent = |x: &SVector<f64, NQ>| estimator::manifold::tangent::<G_, NQ, NV, NU, NF>(&y.q, x);
        // W k = b with the v rows multiplied by M, so no M^-1 is formed:
        // b = f + h J g, J g = (N g_v, -M^-1 (D g_v + K N+ g_q)), and
        // (M + c D + c^2 K) k_v = M b_v - c K N+ b_q, k_q = b_q + c N k_v.
        let mut k = [PlantState::<NQ, NV>::zeros(); 4];
        for i in 0..4 {
            let mut stage = *y;
            let mut coupling = PlantState::<NQ, NV>::zeros();
            for j in 0..i {
                stage.q += k[j].q * (h * A[i][j]);
                stage.v += k[j].v * (h * A[i][j]);
                coupling.q += k[j].q * G[i][j];
                coupling.v += k[j].v * G[i][j];
            }
            let f = if i == 0 {
                *f0
            } else {
                self.stats.rhs_evaluations += 1;
                plant.rates(t + A[i].iter().sum::<f64>() * h, &stage)?
            };
            let b_q = f.q + n * coupling.v * h;
            let m_b_v = lin.mass * f.v - (lin.damping * coupling.v + lin.stiffness * tangent(&coupling.q)) * h;
            let k_v = w.solve(&(m_b_v - lin.stiffness * tangent(&b_q) * c));
            k[i] = PlantState { q: b_q + n * k_v * c, v: k_v };
        }
        let mut next = *y;
        let mut estimate = PlantState::<NQ, NV>::zeros();
        for i in 0..4 {
            next.q += k[i].q * (h * B[i]);
            next.v += k[i].v * (h * B[i]);
            estimate.q += k[i].q * (h * (B[i] - B_HAT[i]));
            estimate.v += k[i].v * (h * (B[i] - B_HAT[i]));
        }
        let weight = |e: f64, a: f64, b: f64| e / (self.atol + self.rtol * a.abs().max(b.abs()));
        let mut sum = 0.0;
        for i in 0..NQ {
            sum += weight(estimate.q[i], y.q[i], next.q[i]).powi(2);
        }
        for i in 0..NV {
            sum += weight(estimate.v[i], y.v[i], next.v[i]).powi(2);
        }
        let error = (sum / (NQ + NV) as f64).sqrt();
        Ok(Step { y: next, error: if error.is_finite() { error } else { f64::INFINITY } })
    }

    /// Integrates `plant` from (t0, y0) to t1, restarting at every contact
    /// event; returns the state at t1.
    pub fn advance<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        &mut self,
        plant: &mut Plant<'_, G, NQ, NV, NU, NF>,
        t0: f64,
        t1: f64,
        y0: &PlantState<NQ, NV>,
    ) -> Result<PlantState<NQ, NV>, IntegrationError> {
        let model = IntegrationError::Model;
        let (mut t, mut y) = (t0, *y0);
        let mut events = 0;
        let mut h = if self.h_next > 0.0 { self.h_next } else { t1 - t0 };
        let mut rejects = 0;
        let mut g_prev = plant.switching(&y);
        while t < t1 {
            let last = t + h >= t1 * (1.0 - 1e-15) || t1 - (t + h) < 1e-14;
            let h_try = if last { t1 - t } else { h };
            let (f0, lin) = plant.rates_and_linearization(t, &y).map_err(model)?;
            self.stats.rhs_evaluations += 1;
            let step = self.step(plant, t, &y, &f0, &lin, h_try).map_err(model)?;
            let factor = if step.error > 0.0 {
                (SAFETY * step.error.powf(-1.0 / ERROR_ORDER)).clamp(MIN_FACTOR, MAX_FACTOR)
            } else {
                MAX_FACTOR
            };
            if step.error > 1.0 {
                self.stats.rejected += 1;
                rejects += 1;
                if rejects > MAX_REJECTS {
                    return Err(IntegrationError::Solver(format!(
                        "Rosenbrock-W: {rejects} rejected steps in a row at t = {t} s"
                    )));
                }
                h = h_try * factor;
                continue;
            }
            rejects = 0;
            let candidate = plant.normalized(&step.y).map_err(model)?;
            let g_next = plant.switching(&candidate);
            if g_prev > 0.0 && g_next <= 0.0 {
                // A contact event inside the step: find it, restart in the new mode.
                let (t_event, y_event) =
                    self.locate(plant, t, &y, &f0, &lin, h_try, (g_prev, g_next)).map_err(model)?;
                self.stats.steps += 1;
                self.stats.events += 1;
                events += 1;
                if events > MAX_EVENTS_PER_INTERVAL {
                    return Err(IntegrationError::Chattering { t: t_event, events });
                }
                (t, y) = (t_event, y_event);
                plant.flip_mode_at_event(t, &y).map_err(model)?;
                g_prev = plant.switching(&y);
                continue;
            }
            self.stats.steps += 1;
            (t, y, g_prev) = (if last { t1 } else { t + h_try }, candidate, g_next);
            // The step that lands on t1 is cut short and says little about
            // the step the dynamics allow: keep the one before it.
            if !last {
                h = h_try * factor;
                self.h_next = h;
            } else if factor < 1.0 {
                self.h_next = self.h_next.min(h_try * factor);
            }
        }
        Ok(y)
    }

    /// The first crossing of the switching function in a step of length h
    /// from (t, y), by Illinois regula falsi on steps of shorter length.
    #[allow(clippy::too_many_arguments)]
    fn locate<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
        &mut self,
        plant: &Plant<'_, G, NQ, NV, NU, NF>,
        t: f64,
        y: &PlantState<NQ, NV>,
        f0: &PlantState<NQ, NV>,
        lin: &Linearization<NQ, NV>,
        h: f64,
        (g0, g1): (f64, f64),
    ) -> Result<(f64, PlantState<NQ, NV>), Error> {
        let (mut a, mut fa, mut b, mut fb) = (0.0, g0, h, g1);
        let mut y_b = None;
        let mut side = 0;
        while b - a > EVENT_TIME_TOLERANCE {
            let c = (a * fb - b * fa) / (fb - fa);
            let c = if c.is_finite() && c > a && c < b { c } else { 0.5 * (a + b) };
            let y_c = plant.normalized(&self.step(plant, t, y, f0, lin, c)?.y)?;
            let fc = plant.switching(&y_c);
            if fc > 0.0 {
                (a, fa) = (c, fc);
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            } else {
                (b, fb) = (c, fc);
                y_b = Some(y_c);
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
        }
        let y_b = match y_b {
            Some(y) => y,
            None => plant.normalized(&self.step(plant, t, y, f0, lin, b)?.y)?,
        };
        // Stop on the far side of the crossing, where the new mode holds.
        Ok((t + b, y_b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order conditions of a Rosenbrock-W method up to order 3
    /// (Hairer and Wanner, Solving ODEs II, IV.7), for b and to order 2 for
    /// bhat: a mistyped coefficient fails one of them.
    #[test]
    fn the_coefficients_satisfy_the_w_method_order_conditions() {
        let alpha: [f64; 4] = std::array::from_fn(|i| A[i].iter().sum());
        let gamma: [f64; 4] = std::array::from_fn(|i| G[i].iter().sum());
        let dot = |x: &[f64; 4], y: &[f64; 4]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
        let times = |m: &[[f64; 4]; 4], x: &[f64; 4]| -> [f64; 4] { std::array::from_fn(|i| dot(&m[i], x)) };
        let close = |a: f64, b: f64| (a - b).abs() < 1e-14;
        let g = GAMMA;
        for weights in [&B, &B_HAT] {
            assert!(close(weights.iter().sum(), 1.0));
            assert!(close(dot(weights, &alpha), 0.5));
            assert!(close(dot(weights, &gamma), -g));
        }
        assert!(close(dot(&B, &alpha.map(|a| a * a)), 1.0 / 3.0));
        assert!(close(dot(&B, &times(&A, &alpha)), 1.0 / 6.0));
        assert!(close(dot(&B, &times(&A, &gamma)), -g / 2.0));
        assert!(close(dot(&B, &times(&G, &alpha)), -g / 2.0));
        assert!(close(dot(&B, &times(&G, &gamma)), g * g));
        // Stiffly accurate: the last stage is the step's result.
        for j in 0..3 {
            assert!(close(B[j], A[3][j] + G[3][j]));
        }
        assert!(close(B[3], g));
    }
}
