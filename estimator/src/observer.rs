//! The generalised-momentum observer (De Luca and Mattone 2005; Haddadin,
//! De Luca and Albu-Schaeffer 2017; for aerial robots Tomic and Haddadin,
//! Ruggiero et al. 2014): an estimate of the external force that needs no
//! acceleration.
//!
//! With p = M(q) qd and beta = G + K + D qd - C^T qd, the momentum balance is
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
//! drift = A(q) u_{k-1} - beta(q, qd) at both ends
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
use crate::{validate, Error, GeneratedModel, Model, Parameters, Workspace};

#[derive(Clone, Copy, Debug, PartialEq)]
struct State<const NQ: usize, const NU: usize> {
    t: f64,
    u: SVector<f64, NU>,
    momentum: SVector<f64, NQ>,
    drift: SVector<f64, NQ>,
    residual: SVector<f64, NQ>,
}

#[derive(Clone, Debug)]
pub struct MomentumObserver<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> {
    model: Model<G, NQ, NU, NF>,
    ws: Workspace<G, NQ, NU, NF>,
    decay: Decay<NQ>,
    state: Option<State<NQ, NU>>,
    estimate: Estimate<NF>,
}

impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> MomentumObserver<G, NQ, NU, NF> {
    /// Observer of bandwidth `bandwidth_hz` [Hz] on every coordinate (K_O = 2 pi bandwidth).
    pub fn new(model: Model<G, NQ, NU, NF>, bandwidth_hz: f64) -> Result<Self, Error> {
        Self::with_bandwidths(model, SVector::repeat(bandwidth_hz))
    }

    /// Observer with a bandwidth per coordinate [Hz] (dim NQ).
    pub fn with_bandwidths(model: Model<G, NQ, NU, NF>, bandwidth_hz: SVector<f64, NQ>) -> Result<Self, Error> {
        Ok(Self {
            model,
            ws: Workspace::new(),
            decay: Decay::new(&bandwidth_hz)?,
            state: None,
            estimate: Estimate { force: SVector::zeros(), lambda_min: 0.0, rank: 0 },
        })
    }

    /// The observer gain K_O per coordinate [1/s].
    pub fn gains(&self) -> &SVector<f64, NQ> {
        self.decay.omega()
    }

    /// The residual r: the filtered external generalised force (dim NQ) [N, N m].
    pub fn residual(&self) -> SVector<f64, NQ> {
        self.state.map_or(SVector::zeros(), |s| s.residual)
    }

    /// Forgets every sample; the next update initialises from its state.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Feeds sample k (t [s], q, qd, and the input u applied from t on).
    /// The first sample after construction or `reset` initialises the
    /// observer (p_0, r_0 = 0) and returns `None`. Allocates nothing; on
    /// error the observer is unchanged.
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        validate::sample::<G, NQ, NU, NF>(t, q, qd, u)?;
        let p = self.model.params().as_slice();
        // Borrowed, not copied: the state is four vectors.
        let Some(prev) = &self.state else {
            let (mut momentum, mut drift) = (SVector::<f64, NQ>::zeros(), SVector::<f64, NQ>::zeros());
            self.ws.call(
                FunctionId::MomentumState,
                [q.as_slice(), qd.as_slice(), u.as_slice(), p],
                [momentum.as_mut_slice(), drift.as_mut_slice()],
            )?;
            validate::result("momentum_state", momentum.as_slice())?;
            validate::result("momentum_state", drift.as_slice())?;
            self.state = Some(State { t, u: *u, momentum, drift, residual: SVector::zeros() });
            return Ok(None);
        };
        let dt = t - prev.t;
        if dt <= 0.0 {
            return Err(Error::TimeNotIncreasing { previous: prev.t, current: t });
        }
        let decay = *self.decay.at(dt);
        let mut s = Solved::<NF> {
            full_rank: SVector::zeros(),
            gram_eigenvalues: [0.0; 2],
            jtau: SVector::zeros(),
            gram: nalgebra::SMatrix::zeros(),
        };
        let (mut residual, mut momentum, mut drift) =
            (SVector::<f64, NQ>::zeros(), SVector::<f64, NQ>::zeros(), SVector::<f64, NQ>::zeros());
        self.ws.call(
            FunctionId::MomentumObserver,
            [
                q.as_slice(),
                qd.as_slice(),
                prev.u.as_slice(),
                u.as_slice(),
                &[dt],
                decay.as_slice(),
                prev.momentum.as_slice(),
                prev.drift.as_slice(),
                prev.residual.as_slice(),
                p,
            ],
            [
                s.full_rank.as_mut_slice(),
                &mut s.gram_eigenvalues,
                s.jtau.as_mut_slice(),
                s.gram.as_mut_slice(),
                residual.as_mut_slice(),
                momentum.as_mut_slice(),
                drift.as_mut_slice(),
            ],
        )?;
        validate::result("momentum_observer", residual.as_slice())?;
        validate::result("momentum_observer", drift.as_slice())?;
        let estimate = pinv::estimate("momentum_observer", &s, self.model.pinv_rcond())?;
        self.state = Some(State { t, u: *u, momentum, drift, residual });
        self.estimate = estimate;
        Ok(Some(&self.estimate))
    }
}

crate::estimate::force_estimator!(MomentumObserver, |_this| "momentum");
