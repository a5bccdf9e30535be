//! The generalised-momentum observer (De Luca and Mattone 2005; Haddadin,
//! De Luca and Albu-Schaeffer 2017; for aerial robots Tomic and Haddadin,
//! Ruggiero et al. 2014): an estimate of the external force that needs no
//! acceleration.
//!
//! With p = M(q) v and beta = G + K + D v - C^T v, the momentum balance is
//! pdot = A u - beta + tau_ext, tau_ext = J_EE^T f. The continuous observer
//!
//! ```text
//! r(t) = K_O (p(t) - p(0) - integral of (A u - beta + r) dt)
//! ```
//!
//! gives rdot = K_O (tau_ext - r): the residual is tau_ext through a
//! first-order low-pass of corner frequency K_O (per coordinate).
//!
//! Discretisation, exact for an external force that is constant over a
//! sample interval: integrating the balance over [t_{k-1}, t_k] gives the
//! interval's mean external force,
//!
//! ```text
//! tau_k = (p_k - p_{k-1}) / dt - (drift_{k-1} + drift_k) / 2,
//! drift = A(q) u_{k-1} - beta(q, v) at both ends
//! ```
//!
//! (trapezoid; the input is the one held over the interval, zero-order
//! hold), and the low-pass is solved exactly over the interval:
//! r_k = a r_{k-1} + (1 - a) tau_k with a = exp(-K_O dt). The trapezoid is
//! exact when the drift varies linearly over the interval (e.g. at rest in
//! steady contact) and second-order accurate otherwise; then r converges to
//! tau_ext with the first-order response of the continuous observer at
//! every sample. Finally f = pinv(J_EE^T) r, as for the other estimates.
//!
//! One generated call per update; allocates nothing.

use nalgebra::SVector;

use crate::filter::Decay;
use crate::pinv::{self, Estimate, Solved};
use crate::spec::FunctionId;
use crate::timing::{Clock, Tick};
use crate::{validate, Error, GeneratedModel, Model, Parameters};

#[derive(Clone, Copy, Debug, PartialEq)]
struct State<const NQ: usize, const NV: usize, const NU: usize> {
    /// The last sample's configuration and speeds, to re-evaluate its
    /// momentum when the parameters change.
    q: SVector<f64, NQ>,
    v: SVector<f64, NV>,
    u: SVector<f64, NU>,
    momentum: SVector<f64, NV>,
    drift: SVector<f64, NV>,
    residual: SVector<f64, NV>,
}

/// The generalised-momentum observer; see the module documentation.
#[derive(Clone, Debug)]
pub struct MomentumObserver<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    model: Model<G, NQ, NV, NU, NF>,
    work: G::ObserverWork,
    decay: Decay<NV>,
    state: Option<State<NQ, NV, NU>>,
    clock: Clock,
    restarts: usize,
    estimate: Estimate<NF>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    MomentumObserver<G, NQ, NV, NU, NF>
{
    /// Observer of bandwidth `bandwidth_hz` [Hz] on every speed (K_O = 2 pi bandwidth).
    pub fn new(model: Model<G, NQ, NV, NU, NF>, bandwidth_hz: f64) -> Result<Self, Error> {
        Self::with_bandwidths(model, SVector::repeat(bandwidth_hz))
    }

    /// Observer with a bandwidth per speed [Hz] (dim NV).
    pub fn with_bandwidths(model: Model<G, NQ, NV, NU, NF>, bandwidth_hz: SVector<f64, NV>) -> Result<Self, Error> {
        Ok(Self {
            model,
            work: G::ObserverWork::default(),
            decay: Decay::new(&bandwidth_hz)?,
            state: None,
            clock: Clock::default(),
            restarts: 0,
            estimate: Estimate::zero(),
        })
    }

    /// The model it estimates with.
    pub fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        &self.model
    }

    /// The observer gain K_O per speed [1/s].
    pub fn gains(&self) -> &SVector<f64, NV> {
        self.decay.omega()
    }

    /// The residual r: the filtered external generalised force (dim NV) [N, N m].
    pub fn residual(&self) -> SVector<f64, NV> {
        self.state.map_or(SVector::zeros(), |s| s.residual)
    }

    /// Forgets every sample; the next update initialises from its state.
    pub fn reset(&mut self) {
        self.state = None;
        self.clock.clear();
    }

    /// How often a jump of the clock restarted the observer (it integrates
    /// over any interval up to the plausibility bound, so nothing else does).
    pub fn restarts(&self) -> usize {
        self.restarts
    }

    /// Replaces the model (new parameters), keeping the residual: the last
    /// sample's momentum and drift are re-evaluated with the new parameters,
    /// so the momentum the observer integrates does not jump and the change
    /// reads as no force. If that evaluation fails, nothing changes.
    pub fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        if let Some(state) = &self.state {
            match momentum_state(&model, &mut self.work, &state.q, &state.v, &state.u) {
                Ok((momentum, drift)) => {
                    self.state = Some(State { momentum, drift, ..*state });
                }
                Err(_) => return,
            }
        }
        self.model = model;
    }

    /// Feeds sample k (t [s], q, v, and the input u applied from t on).
    /// The first sample after construction or `reset` initialises the
    /// observer (p_0, r_0 = 0) and returns `None`, and so does the sample
    /// after a jump of the clock (`crate::timing`), where it restarts.
    /// Allocates nothing; on error the observer is unchanged (but for the
    /// clock's memory of a refused time). Irregular sample intervals need no
    /// special care: the update integrates the momentum balance over
    /// whatever interval it is given and never divides a noisy difference
    /// by a short one (the residual moves by K_O dt times the mean force).
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let q = validate::sample::<G, NQ, NV, NU, NF>(&self.model, t, q, v, u)?;
        let p = self.model.params().as_slice();
        let tick = match self.clock.judge(t, self.model.plausibility().max_interval) {
            Ok(tick) => tick,
            Err(e) => {
                self.clock.refuse(t, self.model.plausibility().max_interval);
                return Err(e);
            }
        };
        // Borrowed, not copied: the state is several vectors.
        let (Tick::Next(dt), Some(prev)) = (tick, &self.state) else {
            let (momentum, drift) = momentum_state(&self.model, &mut self.work, &q, v, u)?;
            self.state = Some(State { q, v: *v, u: *u, momentum, drift, residual: SVector::zeros() });
            self.restarts += usize::from(tick == Tick::Restart);
            self.clock.accept(t);
            return Ok(None);
        };
        let decay = *self.decay.at(dt);
        let mut s = Solved::<NF>::zeros();
        let (mut residual, mut momentum, mut drift) =
            (SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros());
        let [f, eig, jtau, gram] = s.outputs();
        G::function(FunctionId::MomentumObserver).call(
            &mut self.work,
            [
                q.as_slice(),
                v.as_slice(),
                prev.u.as_slice(),
                u.as_slice(),
                &[dt],
                decay.as_slice(),
                prev.momentum.as_slice(),
                prev.drift.as_slice(),
                prev.residual.as_slice(),
                p,
            ],
            [f, eig, jtau, gram, residual.as_mut_slice(), momentum.as_mut_slice(), drift.as_mut_slice()],
        )?;
        validate::result("momentum_observer", residual.as_slice())?;
        validate::result("momentum_observer", drift.as_slice())?;
        let estimate = pinv::estimate("momentum_observer", &s, self.model.thresholds())?;
        self.state = Some(State { q, v: *v, u: *u, momentum, drift, residual });
        self.clock.accept(t);
        self.estimate = estimate;
        Ok(Some(&self.estimate))
    }
}

/// (p, A u - beta) at one sample.
fn momentum_state<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    work: &mut G::ObserverWork,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<(SVector<f64, NV>, SVector<f64, NV>), Error> {
    let (mut momentum, mut drift) = (SVector::<f64, NV>::zeros(), SVector::<f64, NV>::zeros());
    G::function(FunctionId::MomentumState).call(
        work,
        [q.as_slice(), v.as_slice(), u.as_slice(), model.params().as_slice()],
        [momentum.as_mut_slice(), drift.as_mut_slice()],
    )?;
    validate::result("momentum_state", momentum.as_slice())?;
    validate::result("momentum_state", drift.as_slice())?;
    Ok((momentum, drift))
}

crate::estimate::force_estimator!(MomentumObserver, |_this| "momentum");
