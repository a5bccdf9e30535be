//! The paper's contact-force estimates: f = pinv(J_EE^T) tau_ext.
//!
//! * static (paper eq. 3): all velocities and accelerations zero,
//!   tau_ext = G(q) + K(q) - A(q) u;
//! * dynamic (paper eq. 2): tau_ext = M v' + C v + D v + G + K - A u.
//!
//! Both allocate nothing: inputs are checked, the generated code runs on
//! stack buffers and work arrays sized for it.

use nalgebra::SVector;

use crate::filter::Decay;
use crate::generated::WorkArrays;
use crate::pinv::{self, Estimate};
use crate::spec::FunctionId;
use crate::timing::{Clock, Interval, IntervalMonitor, Tick};
use crate::{validate, Error, GeneratedModel, Model, Parameters, Workspace};

/// Evaluates estimate function `id` of model `G` with `work`.
#[inline(always)]
fn solve<
    G: GeneratedModel<NQ, NV, NU, NF>,
    W: WorkArrays,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
    const I: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    work: &mut W,
    id: FunctionId,
    inputs: [&[f64]; I],
) -> Result<Estimate<NF>, Error> {
    pinv::solve(G::function(id), work, inputs, model.thresholds())
}

/// Static estimate (paper eq. 3): the end-effector force that balances
/// gravity, the joint springs and the inputs at configuration q, ignoring
/// every velocity and acceleration.
///
/// * `q`: generalised coordinates (dim NQ) [m, rad; a unit quaternion for a spatial base]
/// * `u`: inputs (dim NU) [N]: rotor thrusts, then tendon tensions (>= 0)
pub fn static_estimate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    static_with(model, &mut ws.work, q, u)
}

#[inline(always)]
fn static_with<
    G: GeneratedModel<NQ, NV, NU, NF>,
    W: WorkArrays,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    work: &mut W,
    q: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    let q = validate::configuration::<G, NQ, NV, NU, NF>("q", q)?;
    validate::input::<G, NQ, NV, NU, NF>(u.as_slice())?;
    crate::plausible::sample::<G, NQ, NV, NU, NF>(model.plausibility(), q.as_slice(), &[0.0; NV], u.as_slice())?;
    let p = model.params().as_slice();
    solve(model, work, FunctionId::StaticEstimate, [q.as_slice(), u.as_slice(), p])
}

/// Dynamic estimate (paper eq. 2) with the acceleration given.
///
/// * `q`: generalised coordinates (dim NQ)
/// * `v`: generalised speeds (dim NV) [m/s, rad/s]
/// * `vd`: their rates v' (dim NV) [m/s^2, rad/s^2]
/// * `u`: inputs (dim NU) [N] acting at this instant
pub fn dynamic_estimate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    vd: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    rows_with(model, &mut ws.work, &Rows::All, q, v, vd, u)
}

/// Arm-only estimate: the joint rows of paper eq. 2 alone (base rows
/// dropped, inertial coupling to the base kept), so the thrust model plays
/// no part. It cannot resolve a direction the arm cannot push in (e.g.
/// along a straight arm); see [`crate::Resolution`].
pub fn arm_only_estimate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    vd: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    arm_rows_available::<G, NQ, NV, NU, NF>()?;
    rows_with(model, &mut ws.work, &Rows::ArmOnly, q, v, vd, u)
}

/// The arm-only estimate needs at least one joint row of known torque: a
/// rigid tool has no joint, and a servo's row carries its unknown torque.
fn arm_rows_available<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> Result<(), Error> {
    if G::ESTIMATE_ROWS[G::BASE_VELOCITIES..].iter().any(|&row| row) {
        return Ok(());
    }
    Err(Error::MethodUnavailable {
        method: "arm-only",
        model: G::NAME,
        reason: if G::BASE_VELOCITIES == NV {
            "it is a rigid tool, with no joint rows"
        } else {
            "every joint is position-controlled, so no joint row has a known torque"
        },
    })
}

/// Weighted least squares over every row of paper eq. 2:
/// f = argmin sum_i w_i (J_EE^T f - tau)_i^2, so rows in newtons and rows in
/// newton-metres can be put on one scale. `w` (dim NV): finite, >= 0.
#[allow(clippy::too_many_arguments)]
pub fn weighted_estimate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    vd: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
    w: &SVector<f64, NV>,
) -> Result<Estimate<NF>, Error> {
    check_weights::<G, NQ, NV, NU, NF>(w)?;
    rows_with(model, &mut ws.work, &Rows::Weighted(*w), q, v, vd, u)
}

/// The rows of paper eq. 2 that `rows` selects, solved with `work`, for a
/// state not yet checked.
#[inline(always)]
fn rows_with<
    G: GeneratedModel<NQ, NV, NU, NF>,
    W: WorkArrays,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    work: &mut W,
    rows: &Rows<NV>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    vd: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    let q = validate::plausible_state::<G, NQ, NV, NU, NF>(model, q, v, u)?;
    rows_checked(model, work, rows, &q, v, vd, u)
}

/// [`rows_with`] for a state already checked (normalised q, plausible v and u).
#[inline(always)]
fn rows_checked<
    G: GeneratedModel<NQ, NV, NU, NF>,
    W: WorkArrays,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    work: &mut W,
    rows: &Rows<NV>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    vd: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<Estimate<NF>, Error> {
    validate::finite("vd", vd.as_slice())?;
    let p = model.params().as_slice();
    let (q, v, vd, u) = (q.as_slice(), v.as_slice(), vd.as_slice(), u.as_slice());
    match rows {
        Rows::All => solve(model, work, FunctionId::DynamicEstimate, [q, v, vd, u, p]),
        Rows::ArmOnly => solve(model, work, FunctionId::ArmOnlyEstimate, [q, v, vd, u, p]),
        Rows::Weighted(w) => solve(model, work, FunctionId::WeightedEstimate, [q, v, vd, u, w.as_slice(), p]),
    }
}

/// Weights finite and non-negative, and not all zero: a least-squares fit
/// of no row has no solution.
fn check_weights<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    w: &SVector<f64, NV>,
) -> Result<(), Error> {
    validate::finite("w", w.as_slice())?;
    if let Some(index) = w.iter().position(|&v| v < 0.0) {
        return Err(Error::NegativeWeight { index, value: w[index] });
    }
    if w.iter().all(|&v| v == 0.0) {
        return Err(Error::InvalidSetting { name: "weights (all zero)", value: 0.0 });
    }
    // A servo's row leaves the estimate, and its weight with it.
    if w.iter().zip(G::ESTIMATE_ROWS).all(|(&v, row)| v == 0.0 || !row) {
        return Err(Error::InvalidSetting { name: "weights (zero on every row of known torque)", value: 0.0 });
    }
    Ok(())
}

/// Validated parameters of model `G` from a raw parameter vector (dim NP),
/// with the numerics of `like`.
pub(crate) fn model_from_slice<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    like: &Model<G, NQ, NV, NU, NF>,
    p: &[f64],
) -> Result<Model<G, NQ, NV, NU, NF>, Error> {
    let mut params = G::Params::default();
    let expected = params.as_slice().len();
    if p.len() != expected {
        return Err(Error::ArgumentSize { function: "set_parameters", argument: 0, expected, got: p.len() });
    }
    params.as_mut_slice().copy_from_slice(p);
    like.with_params(params)
}

/// Implements [`ForceEstimator`] for an estimator type with inherent
/// `update`, `reset` and `set_model`; `$name` is the method's name given `$this`.
macro_rules! force_estimator {
    ($ty:ident, |$this:ident| $name:expr) => {
        impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
            $crate::estimate::ForceEstimator<NQ, NV, NU, NF> for $ty<G, NQ, NV, NU, NF>
        {
            fn name(&self) -> &'static str {
                let $this = self;
                $name
            }

            fn update(
                &mut self,
                t: f64,
                q: &SVector<f64, NQ>,
                v: &SVector<f64, NV>,
                u: &SVector<f64, NU>,
            ) -> Result<Option<&Estimate<NF>>, Error> {
                $ty::update(self, t, q, v, u)
            }

            fn reset(&mut self) {
                $ty::reset(self)
            }

            fn restarts(&self) -> usize {
                $ty::restarts(self)
            }

            fn set_parameters(&mut self, p: &[f64]) -> Result<(), Error> {
                let model = $crate::estimate::model_from_slice(self.model(), p)?;
                self.set_model(model);
                Ok(())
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
/// replay: time `t` [s], `q` (dim NQ), `v` (dim NV) and the input `u` (dim
/// NU) applied from `t` until the next sample (zero-order hold).
pub trait ForceEstimator<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// The method's name, as on the command line (`static`, `dynamic`).
    fn name(&self) -> &'static str;

    /// Feeds one sample; `None` while the estimator has too few samples.
    /// Allocates nothing; on error the estimator is unchanged.
    fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error>;

    /// [`ForceEstimator::update`] with the base accelerometer's specific
    /// force in the body frame [m/s^2] (dim NF), for the estimators that use
    /// it (the Kalman filter); the others ignore it.
    fn update_with_accelerometer(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let _ = acc;
        self.update(t, q, v, u)
    }

    /// Forgets every sample seen.
    fn reset(&mut self);

    /// How often a gap in the sample times restarted the estimator (see
    /// `crate::timing`); always 0 for the methods that do not difference.
    fn restarts(&self) -> usize;

    /// Replaces the model's parameters (the parameter vector, dim NP, in
    /// the order of the model's `Params`), validated, keeping the
    /// estimator's state: a payload change or a re-identified thrust
    /// coefficient does not restart it. On error nothing changes.
    fn set_parameters(&mut self, p: &[f64]) -> Result<(), Error>;
}

/// The static estimate (paper eq. 3) as a [`ForceEstimator`]: each sample
/// on its own, with the input that sample applies.
#[derive(Clone, Debug)]
pub struct StaticEstimator<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    model: Model<G, NQ, NV, NU, NF>,
    work: G::StaticWork,
    /// The samples' times: they must still come in order.
    clock: Clock,
    restarts: usize,
    estimate: Estimate<NF>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    StaticEstimator<G, NQ, NV, NU, NF>
{
    /// An estimator for `model`.
    pub fn new(model: Model<G, NQ, NV, NU, NF>) -> Self {
        Self { model, work: G::StaticWork::default(), clock: Clock::default(), restarts: 0, estimate: Estimate::zero() }
    }

    /// The model it estimates with.
    pub fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        &self.model
    }

    /// Replaces the model (new parameters); nothing else to keep.
    pub fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        self.model = model;
    }

    /// The static estimate of one sample with the input it applies; `v` is
    /// checked but plays no part, and `t` must follow the last sample's as
    /// for every other estimator. Allocates nothing; on error nothing
    /// changes but the clock's memory of a refused time (`crate::timing`).
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let q = validate::sample::<G, NQ, NV, NU, NF>(&self.model, t, q, v, u)?;
        let tick = match self.clock.judge(t, self.model.plausibility().max_interval) {
            Ok(tick) => tick,
            Err(e) => {
                self.clock.refuse(t, self.model.plausibility().max_interval);
                return Err(e);
            }
        };
        self.estimate = static_with(&self.model, &mut self.work, &q, u)?;
        self.restarts += usize::from(tick == Tick::Restart);
        self.clock.accept(t);
        Ok(Some(&self.estimate))
    }

    /// Forgets the last sample's time (every estimate stands alone).
    pub fn reset(&mut self) {
        self.clock.clear();
    }

    /// How often a jump of the clock restarted it (each estimate stands
    /// alone, so a restart changes nothing but the count).
    pub fn restarts(&self) -> usize {
        self.restarts
    }
}

/// Which rows of paper eq. 2 a finite-difference estimator solves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rows<const NV: usize> {
    /// Every row (the paper's dynamic estimate).
    All,
    /// The arm's joint rows only.
    ArmOnly,
    /// Every row, weighted.
    Weighted(SVector<f64, NV>),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample<const NV: usize, const NU: usize> {
    t: f64,
    v: SVector<f64, NV>,
    u: SVector<f64, NU>,
}

/// The paper's dynamic estimate from sampled states, with the acceleration
/// taken by backward difference between consecutive samples.
///
/// Inputs follow the zero-order-hold convention of flight logs: the `u`
/// passed with sample k is the input applied from t_k until t_{k+1}. The
/// estimate at t_k therefore uses the acceleration of the last interval,
/// (v_k - v_{k-1}) / (t_k - t_{k-1}), with the input that acted during it,
/// u_{k-1}, evaluated at the state (q_k, v_k) that closes it. The
/// difference quotient is the mean acceleration over the interval, so the
/// estimate describes the interval and lags the instant t_k by half a
/// sample (0.5 ms at 1 kHz).
///
/// Sample intervals are watched (`crate::timing`): one far shorter than
/// the recent median is rejected with [`Error::IrregularInterval`], a gap
/// far longer restarts the differencing (see [`DynamicEstimator::restarts`]).
#[derive(Clone, Debug)]
pub struct DynamicEstimator<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    model: Model<G, NQ, NV, NU, NF>,
    work: G::DynamicWork,
    rows: Rows<NV>,
    previous: Option<Sample<NV, NU>>,
    /// The time of the last sample that got as far as the interval check.
    last_arrival: Option<f64>,
    clock: Clock,
    intervals: IntervalMonitor,
    restarts: usize,
    estimate: Estimate<NF>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    DynamicEstimator<G, NQ, NV, NU, NF>
{
    /// The paper's dynamic estimate (every row).
    pub fn new(model: Model<G, NQ, NV, NU, NF>) -> Self {
        Self::with_rows_unchecked(model, Rows::All)
    }

    /// The arm-only estimate, with v' by backward difference
    /// ([`Error::MethodUnavailable`] for a model with no joint row of known torque).
    pub fn arm_only(model: Model<G, NQ, NV, NU, NF>) -> Result<Self, Error> {
        arm_rows_available::<G, NQ, NV, NU, NF>()?;
        Ok(Self::with_rows_unchecked(model, Rows::ArmOnly))
    }

    /// The weighted least-squares estimate, with v' by backward difference.
    pub fn weighted(model: Model<G, NQ, NV, NU, NF>, w: SVector<f64, NV>) -> Result<Self, Error> {
        check_weights::<G, NQ, NV, NU, NF>(&w)?;
        Ok(Self::with_rows_unchecked(model, Rows::Weighted(w)))
    }

    fn with_rows_unchecked(model: Model<G, NQ, NV, NU, NF>, rows: Rows<NV>) -> Self {
        Self {
            model,
            work: G::DynamicWork::default(),
            rows,
            previous: None,
            last_arrival: None,
            clock: Clock::default(),
            intervals: IntervalMonitor::default(),
            restarts: 0,
            estimate: Estimate::zero(),
        }
    }

    /// The model it estimates with.
    pub fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        &self.model
    }

    /// Replaces the model (new parameters), keeping the previous sample.
    pub fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        self.model = model;
    }

    /// How often a gap or a jump in the sample times restarted the differencing.
    pub fn restarts(&self) -> usize {
        self.restarts
    }

    /// Forgets the previous sample; the next update starts afresh.
    pub fn reset(&mut self) {
        self.previous = None;
        self.last_arrival = None;
        self.clock.clear();
        self.intervals.clear();
    }

    /// Feeds sample k: time `t` [s], `q` (dim NQ), `v` (dim NV) and the
    /// input `u` (dim NU) applied from `t` on. Returns `None` for the first
    /// sample (no acceleration yet) and after a gap, else the estimate at `t`.
    ///
    /// Allocates nothing. On error the estimator is unchanged (but for the
    /// clock's memory of a refused time, `crate::timing`), so the next valid
    /// sample continues from the last accepted one.
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let q = validate::sample::<G, NQ, NV, NU, NF>(&self.model, t, q, v, u)?;
        let sample = Sample { t, v: *v, u: *u };
        let tick = match self.clock.judge(t, self.model.plausibility().max_interval) {
            Ok(tick) => tick,
            Err(e) => {
                self.clock.refuse(t, self.model.plausibility().max_interval);
                return Err(e);
            }
        };
        let (previous, dt) = match (tick, self.previous) {
            (Tick::Next(dt), Some(previous)) => (previous, dt),
            (Tick::Restart, _) => {
                self.restart_at(sample);
                return Ok(None);
            }
            _ => {
                self.previous = Some(sample);
                self.last_arrival = Some(t);
                self.clock.accept(t);
                return Ok(None);
            }
        };
        // Since the sample before this one, taken or skipped.
        let arrival = t - self.last_arrival.unwrap_or(previous.t);
        self.last_arrival = Some(t);
        if self.intervals.rate_changed(arrival) {
            // The log's rate changed: differencing starts over at the new one.
            self.restart_at(sample);
            return Ok(None);
        }
        match self.intervals.classify(dt) {
            Interval::Short { median } => return Err(Error::IrregularInterval { dt, median }),
            Interval::Gap => {
                self.restart_at(sample);
                return Ok(None);
            }
            Interval::Normal => {}
        }
        let vd = (v - previous.v) / dt;
        self.estimate = rows_checked(&self.model, &mut self.work, &self.rows, &q, v, &vd, &previous.u)?;
        self.intervals.accept(dt);
        self.previous = Some(sample);
        self.clock.accept(t);
        Ok(Some(&self.estimate))
    }

    /// Differencing starts over at `sample` (a gap or a jump before it).
    fn restart_at(&mut self, sample: Sample<NV, NU>) {
        self.restarts += 1;
        self.last_arrival = Some(sample.t);
        self.intervals.clear();
        self.previous = Some(sample);
        self.clock.accept(sample.t);
    }
}

/// The dynamic estimate through a first-order low-pass of the force, exact
/// discretisation, the same corner frequency the momentum observer uses:
/// the fair finite-difference baseline for it. Like the observer's
/// residual, the filter starts from zero at the first sample.
#[derive(Clone, Debug)]
pub struct FilteredDynamicEstimator<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    inner: DynamicEstimator<G, NQ, NV, NU, NF>,
    decay: Decay<NF>,
    /// Time and filtered estimate of the last sample (zero force at the first).
    last: Option<(f64, Estimate<NF>)>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    FilteredDynamicEstimator<G, NQ, NV, NU, NF>
{
    /// `bandwidth_hz`: corner frequency of the low-pass [Hz].
    pub fn new(model: Model<G, NQ, NV, NU, NF>, bandwidth_hz: f64) -> Result<Self, Error> {
        Ok(Self { inner: DynamicEstimator::new(model), decay: Decay::new(&SVector::repeat(bandwidth_hz))?, last: None })
    }

    /// The model it estimates with.
    pub fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        self.inner.model()
    }

    /// Replaces the model (new parameters), keeping the filter's state.
    pub fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        self.inner.set_model(model);
    }

    /// Feeds one sample as [`DynamicEstimator::update`]. Allocates nothing;
    /// on error nothing changes.
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let restarts = self.inner.restarts();
        let Some(raw) = self.inner.update(t, q, v, u)?.copied() else {
            // The first sample, or a gap: the filter (re)starts from zero here.
            if self.last.is_none() || self.inner.restarts() != restarts {
                self.last = Some((t, Estimate::zero()));
            }
            return Ok(None);
        };
        let Some((t_prev, prev)) = self.last else {
            return Ok(None);
        };
        let a = *self.decay.at(t - t_prev);
        let force = a.component_mul(&prev.force) + (SVector::repeat(1.0) - a).component_mul(&raw.force);
        self.last = Some((t, Estimate { force, ..raw }));
        Ok(self.last.as_ref().map(|(_, e)| e))
    }

    /// Forgets every sample.
    pub fn reset(&mut self) {
        self.inner.reset();
        self.last = None;
    }

    /// How often a gap restarted the differencing.
    pub fn restarts(&self) -> usize {
        self.inner.restarts()
    }
}
