//! The paper's contact-force estimates: f = pinv(J_EE^T) tau_ext.
//!
//! * static (paper eq. 3): all velocities and accelerations zero,
//!   tau_ext = G(q) + K(q) - A(q) u;
//! * dynamic (paper eq. 2): tau_ext = M qdd + C qd + D qd + G + K - A u.
//!
//! Both allocate nothing: inputs are checked, the generated code runs on
//! stack buffers and the workspace's work arrays.

use nalgebra::{SMatrix, SVector};

use crate::filter::Decay;
use crate::pinv::{self, Estimate, Solved};
use crate::spec::FunctionId;
use crate::{validate, Error, GeneratedModel, Model, Parameters, Workspace};

#[inline(always)]
fn solve<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize, const I: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    id: FunctionId,
    inputs: [&[f64]; I],
) -> Result<Estimate<NF>, Error> {
    let mut s = Solved::<NF> {
        full_rank: SVector::zeros(),
        gram_eigenvalues: [0.0; 2],
        jtau: SVector::zeros(),
        gram: SMatrix::zeros(),
    };
    ws.call(
        id,
        inputs,
        [s.full_rank.as_mut_slice(), &mut s.gram_eigenvalues, s.jtau.as_mut_slice(), s.gram.as_mut_slice()],
    )?;
    pinv::estimate(id.signature().name, &s, model.pinv_rcond())
}

/// Static estimate (paper eq. 3): the end-effector force that balances
/// gravity, the joint springs and the inputs at configuration q, ignoring
/// every velocity and acceleration.
///
/// * `q`: generalised coordinates (dim NQ) [m, rad]
/// * `u`: inputs (dim NU) [N]: rotor thrusts, then tendon tensions (>= 0)
pub fn static_estimate<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    validate::finite("q", q.as_slice())?;
    validate::input::<G, NQ, NU, NF>(u.as_slice())?;
    let p = model.params().as_slice();
    solve(model, ws, FunctionId::StaticEstimate, [q.as_slice(), u.as_slice(), p])
}

/// Dynamic estimate (paper eq. 2) with the acceleration given.
///
/// * `q`: generalised coordinates (dim NQ) [m, rad]
/// * `qd`: velocities (dim NQ) [m/s, rad/s]
/// * `qdd`: accelerations (dim NQ) [m/s^2, rad/s^2]
/// * `u`: inputs (dim NU) [N] acting at this instant
pub fn dynamic_estimate<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    qdd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    eq2_rows(model, ws, FunctionId::DynamicEstimate, q, qd, qdd, u)
}

/// Rows of paper eq. 2 solved by generated function `id` (all of them, or the arm's).
#[inline(always)]
fn eq2_rows<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    id: FunctionId,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    qdd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    check_dynamic_inputs::<G, NQ, NU, NF>(q, qd, qdd, u)?;
    let p = model.params().as_slice();
    solve(model, ws, id, [q.as_slice(), qd.as_slice(), qdd.as_slice(), u.as_slice(), p])
}

/// Implements [`ForceEstimator`] for an estimator type with inherent
/// `update` and `reset`; `$name` is the method's name given `$this`.
macro_rules! force_estimator {
    ($ty:ident, |$this:ident| $name:expr) => {
        impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>
            $crate::estimate::ForceEstimator<NQ, NU, NF> for $ty<G, NQ, NU, NF>
        {
            fn name(&self) -> &'static str {
                let $this = self;
                $name
            }

            fn update(
                &mut self,
                t: f64,
                q: &SVector<f64, NQ>,
                qd: &SVector<f64, NQ>,
                u: &SVector<f64, NU>,
            ) -> Result<Option<&Estimate<NF>>, Error> {
                $ty::update(self, t, q, qd, u)
            }

            fn reset(&mut self) {
                $ty::reset(self)
            }
        }
    };
}
pub(crate) use force_estimator;

force_estimator!(StaticEstimator, |_this| "static");
force_estimator!(DynamicEstimator, |this| match this.rows {
    Rows::All => "dynamic",
    Rows::ArmOnly => "arm-only",
    Rows::Weighted(_) => "weighted",
});
force_estimator!(FilteredDynamicEstimator, |_this| "dynamic-filtered");

/// An estimator fed one sample at a time, as in a control loop or a log
/// replay: time `t` [s], `q`, `qd` (dim NQ) and the input `u` (dim NU)
/// applied from `t` until the next sample (zero-order hold).
pub trait ForceEstimator<const NQ: usize, const NU: usize, const NF: usize> {
    /// The method's name, as on the command line (`static`, `dynamic`).
    fn name(&self) -> &'static str;

    /// Feeds one sample; `None` while the estimator has too few samples.
    /// Allocates nothing; on error the estimator is unchanged.
    fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error>;

    /// Forgets every sample seen.
    fn reset(&mut self);
}

/// The static estimate (paper eq. 3) as a [`ForceEstimator`]: each sample
/// on its own, with the input that sample applies.
#[derive(Clone, Debug)]
pub struct StaticEstimator<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> {
    model: Model<G, NQ, NU, NF>,
    ws: Workspace<G, NQ, NU, NF>,
    estimate: Estimate<NF>,
}

impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> StaticEstimator<G, NQ, NU, NF> {
    pub fn new(model: Model<G, NQ, NU, NF>) -> Self {
        Self { model, ws: Workspace::new(), estimate: Estimate { force: SVector::zeros(), lambda_min: 0.0, rank: 0 } }
    }

    /// The static estimate of one sample with the input it applies; `qd` is
    /// checked but plays no part. Allocates nothing.
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        validate::sample::<G, NQ, NU, NF>(t, q, qd, u)?;
        self.estimate = static_estimate(&self.model, &mut self.ws, q, u)?;
        Ok(Some(&self.estimate))
    }

    /// Nothing to forget: every sample stands alone.
    pub fn reset(&mut self) {}
}

/// Arm-only estimate: the joint rows of paper eq. 2 alone (base rows
/// dropped, inertial coupling to the base kept), so the thrust model plays
/// no part. Rank-deficient when the arm cannot push in some direction
/// (e.g. stretched straight); the pseudo-inverse then reports the rank.
pub fn arm_only_estimate<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    qdd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    eq2_rows(model, ws, FunctionId::ArmOnlyEstimate, q, qd, qdd, u)
}

/// Weighted least squares over every row of paper eq. 2:
/// f = argmin sum_i w_i (J_EE^T f - tau)_i^2, so rows in newtons and rows in
/// newton-metres can be put on one scale. `w` (dim NQ): finite, >= 0.
pub fn weighted_estimate<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    qdd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
    w: &SVector<f64, NQ>,
) -> Result<Estimate<NF>, Error> {
    check_dynamic_inputs::<G, NQ, NU, NF>(q, qd, qdd, u)?;
    check_weights(w)?;
    let p = model.params().as_slice();
    let inputs = [q.as_slice(), qd.as_slice(), qdd.as_slice(), u.as_slice(), w.as_slice(), p];
    solve(model, ws, FunctionId::WeightedEstimate, inputs)
}

#[inline(always)]
fn check_dynamic_inputs<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    qdd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<(), Error> {
    validate::state::<G, NQ, NU, NF>(q, qd, u)?;
    validate::finite("qdd", qdd.as_slice())
}

fn check_weights<const NQ: usize>(w: &SVector<f64, NQ>) -> Result<(), Error> {
    validate::finite("w", w.as_slice())?;
    match w.iter().position(|&v| v < 0.0) {
        Some(index) => Err(Error::NegativeWeight { index, value: w[index] }),
        None => Ok(()),
    }
}

/// Which rows of paper eq. 2 a finite-difference estimator solves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rows<const NQ: usize> {
    /// Every row (the paper's dynamic estimate).
    All,
    /// The arm's joint rows only.
    ArmOnly,
    /// Every row, weighted.
    Weighted(SVector<f64, NQ>),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample<const NQ: usize, const NU: usize> {
    t: f64,
    qd: SVector<f64, NQ>,
    u: SVector<f64, NU>,
}

/// The paper's dynamic estimate from sampled states, with the acceleration
/// taken by backward difference between consecutive samples.
///
/// Inputs follow the zero-order-hold convention of flight logs: the `u`
/// passed with sample k is the input applied from t_k until t_{k+1}. The
/// estimate at t_k therefore uses the acceleration of the last interval,
/// (qd_k - qd_{k-1}) / (t_k - t_{k-1}), with the input that acted during
/// it, u_{k-1}, evaluated at the state (q_k, qd_k) that closes it.
#[derive(Clone, Debug)]
pub struct DynamicEstimator<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> {
    model: Model<G, NQ, NU, NF>,
    ws: Workspace<G, NQ, NU, NF>,
    rows: Rows<NQ>,
    previous: Option<Sample<NQ, NU>>,
    estimate: Estimate<NF>,
}

impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> DynamicEstimator<G, NQ, NU, NF> {
    /// The paper's dynamic estimate (every row).
    pub fn new(model: Model<G, NQ, NU, NF>) -> Self {
        Self::with_rows(model, Rows::All).expect("Rows::All needs no weights")
    }

    /// The arm-only estimate, with qdd by backward difference.
    pub fn arm_only(model: Model<G, NQ, NU, NF>) -> Self {
        Self::with_rows(model, Rows::ArmOnly).expect("Rows::ArmOnly needs no weights")
    }

    /// The weighted least-squares estimate, with qdd by backward difference.
    pub fn weighted(model: Model<G, NQ, NU, NF>, w: SVector<f64, NQ>) -> Result<Self, Error> {
        Self::with_rows(model, Rows::Weighted(w))
    }

    fn with_rows(model: Model<G, NQ, NU, NF>, rows: Rows<NQ>) -> Result<Self, Error> {
        if let Rows::Weighted(w) = &rows {
            check_weights(w)?;
        }
        Ok(Self {
            model,
            ws: Workspace::new(),
            rows,
            previous: None,
            estimate: Estimate { force: SVector::zeros(), lambda_min: 0.0, rank: 0 },
        })
    }

    pub fn model(&self) -> &Model<G, NQ, NU, NF> {
        &self.model
    }

    /// Forgets the previous sample; the next update starts afresh.
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// Feeds sample k: time `t` [s], `q`, `qd` (dim NQ) and the input `u`
    /// (dim NU) applied from `t` on. Returns `None` for the first sample
    /// (no acceleration yet), else the estimate at `t`.
    ///
    /// Allocates nothing. On error the estimator is unchanged, so the next
    /// valid sample continues from the last accepted one.
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        validate::sample::<G, NQ, NU, NF>(t, q, qd, u)?;
        let sample = Sample { t, qd: *qd, u: *u };
        let Some(previous) = self.previous else {
            self.previous = Some(sample);
            return Ok(None);
        };
        // Both times are finite (checked on entry), so dt is never NaN.
        let dt = t - previous.t;
        if dt <= 0.0 {
            return Err(Error::TimeNotIncreasing { previous: previous.t, current: t });
        }
        let qdd = (qd - previous.qd) / dt;
        let (model, ws, u) = (&self.model, &mut self.ws, &previous.u);
        self.estimate = match &self.rows {
            Rows::All => dynamic_estimate(model, ws, q, qd, &qdd, u)?,
            Rows::ArmOnly => arm_only_estimate(model, ws, q, qd, &qdd, u)?,
            Rows::Weighted(w) => weighted_estimate(model, ws, q, qd, &qdd, u, w)?,
        };
        self.previous = Some(sample);
        Ok(Some(&self.estimate))
    }
}

/// The dynamic estimate through a first-order low-pass of the force, exact
/// discretisation, the same corner frequency the momentum observer uses:
/// the fair finite-difference baseline for it. Like the observer's
/// residual, the filter starts from zero at the first sample.
#[derive(Clone, Debug)]
pub struct FilteredDynamicEstimator<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> {
    inner: DynamicEstimator<G, NQ, NU, NF>,
    decay: Decay<NF>,
    /// Time and filtered estimate of the last sample (zero force at the first).
    last: Option<(f64, Estimate<NF>)>,
}

impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>
    FilteredDynamicEstimator<G, NQ, NU, NF>
{
    /// `bandwidth_hz`: corner frequency of the low-pass [Hz].
    pub fn new(model: Model<G, NQ, NU, NF>, bandwidth_hz: f64) -> Result<Self, Error> {
        Ok(Self { inner: DynamicEstimator::new(model), decay: Decay::new(&SVector::repeat(bandwidth_hz))?, last: None })
    }

    /// Feeds one sample as [`DynamicEstimator::update`]. Allocates nothing;
    /// on error nothing changes.
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let Some(raw) = self.inner.update(t, q, qd, u)?.copied() else {
            // The first sample: no estimate yet; the filter starts at zero here.
            self.last = Some((t, Estimate { force: SVector::zeros(), lambda_min: 0.0, rank: 0 }));
            return Ok(None);
        };
        let (t_prev, prev) = self.last.expect("set at the first sample");
        let a = *self.decay.at(t - t_prev);
        let force = a.component_mul(&prev.force) + (SVector::repeat(1.0) - a).component_mul(&raw.force);
        self.last = Some((t, Estimate { force, ..raw }));
        Ok(self.last.as_ref().map(|(_, e)| e))
    }

    pub fn reset(&mut self) {
        self.inner.reset();
        self.last = None;
    }
}
