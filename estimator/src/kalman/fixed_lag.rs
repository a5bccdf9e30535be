//! The fixed-lag smoother: the smoother's estimate of each sample from the
//! samples up to `lag` seconds after it, sample by sample in bounded
//! memory, for a flight computer that can wait a few tens of milliseconds
//! for a better force (a contact controller's outer loop, a logger).
//!
//! Forward, the filter runs as the offline smoother runs it (the force
//! walked at [`super::SMOOTHER_FORCE_RATE_RATIO`] of its rate), recording
//! each prediction's gain. The window holds the samples of the last `lag`
//! seconds. At every new sample the backward pass runs from it over the
//! whole window (the same step as the offline smoother's, breaking at a
//! detected jump), and each sample that has become `lag` old leaves the
//! window with its smoothed estimate. With a lag as long as the log it is
//! the offline smoother; with a lag of 0, the filter (at the smoother's
//! force rate).
//!
//! Memory is reserved once, at construction, for `capacity` samples (an
//! NX x NX gain most of each sample: 10.7 kB for spatial4, 3.4 kB for
//! planar4; the gains in a ring of capacity + 1, written in place); a
//! sample leaves early when the window is full, and
//! [`FixedLagSmoother::shortened`] counts those. An update allocates
//! nothing. Cost: one backward step (a product with the gain's NX - NV
//! dense rows, in the error state) per sample in the window, on top of the
//! filter's update and the gain's Cholesky solve.

use std::collections::VecDeque;

use nalgebra::{SMatrix, SVector};

use super::smoother::{smoother_settings, GainRecorder, Step};
use super::state::Nominal;
use super::{Fresh, KalmanEstimator, KalmanSettings};
use crate::{Error, Estimate, GeneratedModel, Model};

/// The fixed-lag smoother's default lag [s]: 50 ms. On the planar wall
/// study at realistic noise its impact error is the offline smoother's
/// already, its free-flight and steady errors 1.3x and 1.2x the smoother's
/// (0.6x and 0.5x the filter's); `docs/estimators.md` has the whole curve.
pub const DEFAULT_LAG: f64 = 0.05;

/// The sample rate [`FixedLagSmoother::with_lag`] sizes its window for
/// [Hz]: a lag's worth of samples at 10 kHz, ten times the studies' rate.
pub const MAX_SAMPLE_RATE: f64 = 10_000.0;

/// A sample's smoothed estimate, handed on once it is `lag` old.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothed<const NF: usize> {
    /// The sample's time [s].
    pub t: f64,
    /// Its estimate (the filter's conditioning and resolution, the smoothed
    /// force); `None` where the filter had none (its first sample, a restart).
    pub estimate: Option<Estimate<NF>>,
}

/// One sample in the window.
struct Entry<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> {
    t: f64,
    /// The filter's state and estimate after the sample.
    filtered: Option<(Nominal<NQ, NV, NF>, Estimate<NF>)>,
    /// The filter's update at this sample; the previous sample's gain is
    /// in the smoother's `gains[slot]`.
    step: Option<Step<NX>>,
    slot: usize,
    /// The smoothed state's correction to the filtered one, x^s (-) x+,
    /// from the latest backward pass.
    smoothed: Option<SVector<f64, NX>>,
}

/// The fixed-lag smoother over a model's Kalman filter; see the module
/// documentation.
pub struct FixedLagSmoother<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
    const NX: usize,
> {
    filter: KalmanEstimator<G, NQ, NV, NU, NF, NX>,
    lag: f64,
    capacity: usize,
    window: VecDeque<Entry<NQ, NV, NF, NX>>,
    /// The window's gains, a ring of capacity + 1 written in place by the
    /// recorder (a gain moved into the window by value was copied four
    /// times on its way); the window's entries hold consecutive slots and
    /// the next sample takes `next_slot`, which no entry holds.
    gains: Vec<SMatrix<f64, NX, NX>>,
    next_slot: usize,
    shortened: usize,
    divergences: usize,
}

impl<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    > FixedLagSmoother<G, NQ, NV, NU, NF, NX>
{
    /// A smoother with lag `lag` [s] (finite, >= 0) whose window holds at
    /// most `capacity` samples (>= 1), reserved now: [`Error::TooLarge`]
    /// when it cannot be had. `settings` are the filter's, checked as
    /// [`KalmanEstimator::new`] checks them.
    pub fn new(
        model: Model<G, NQ, NV, NU, NF>,
        settings: KalmanSettings<NV>,
        lag: f64,
        capacity: usize,
    ) -> Result<Self, Error> {
        if !(lag >= 0.0 && lag.is_finite()) {
            return Err(Error::InvalidSetting { name: "lag", value: lag });
        }
        if capacity == 0 {
            return Err(Error::InvalidSetting { name: "capacity", value: 0.0 });
        }
        let filter = KalmanEstimator::new(model, smoother_settings(settings))?;
        let too_large = |_| Error::TooLarge {
            what: "the fixed-lag smoother's window",
            bytes: capacity.saturating_add(1).saturating_mul(<Self as FixedLag<G, NQ, NV, NU, NF>>::BYTES_PER_SAMPLE),
        };
        let mut window = VecDeque::new();
        window.try_reserve_exact(capacity).map_err(too_large)?;
        let mut gains = Vec::new();
        gains.try_reserve_exact(capacity.saturating_add(1)).map_err(too_large)?;
        gains.resize(capacity + 1, SMatrix::zeros());
        Ok(Self { filter, lag, capacity, window, gains, next_slot: 0, shortened: 0, divergences: 0 })
    }

    /// A smoother with lag `lag` [s] and a window for a lag's worth of
    /// samples at up to [`MAX_SAMPLE_RATE`].
    pub fn with_lag(model: Model<G, NQ, NV, NU, NF>, settings: KalmanSettings<NV>, lag: f64) -> Result<Self, Error> {
        let capacity = if lag >= 0.0 && lag.is_finite() { (lag * MAX_SAMPLE_RATE).ceil() as usize + 1 } else { 1 };
        Self::new(model, settings, lag, capacity)
    }

    /// The lag [s].
    pub fn lag(&self) -> f64 {
        self.lag
    }

    /// The most samples the window holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Samples that left the window before they were `lag` old, because it
    /// was full (a sample rate above what it was sized for).
    pub fn shortened(&self) -> usize {
        self.shortened
    }

    /// How often the filter diverged and restarted.
    pub fn divergences(&self) -> usize {
        self.divergences
    }

    /// How often a jump of the clock restarted the filter.
    pub fn restarts(&self) -> usize {
        self.filter.restarts()
    }

    /// The filter's thrust-scale estimate now (at the newest sample).
    pub fn thrust_scale(&self) -> f64 {
        self.filter.thrust_scale()
    }

    /// Replaces the model, keeping the state.
    pub fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        self.filter.set_model(model);
    }

    /// The model it estimates with.
    pub fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        self.filter.model()
    }

    /// Forgets every sample, those still in the window too (call
    /// [`Self::finish`] first to have them).
    pub fn reset(&mut self) {
        self.filter.reset();
        self.window.clear();
    }

    /// Feeds a sample of a uniform-rate log (every q and v component
    /// measured; `acc` the accelerometer when the settings use one) and
    /// hands each sample that has become `lag` old to `out`, oldest first;
    /// see [`Self::update_fresh`].
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        out: &mut impl FnMut(Smoothed<NF>),
    ) -> Result<(), Error> {
        self.update_fresh(t, q, v, u, acc, &Fresh::all(acc.is_some()), out)
    }

    /// Feeds a sample as [`KalmanEstimator::update_fresh`] takes it and
    /// hands each sample that has become `lag` old to `out`, oldest first
    /// (at a uniform rate, one per update once the window is full).
    ///
    /// Errors are the filter's: a sample it refuses is not taken and
    /// changes nothing. [`Error::FilterDiverged`] is the exception: the
    /// sample is taken without an estimate and the filter restarts at the
    /// next one (there is nothing to reset).
    #[allow(clippy::too_many_arguments)] // one sample's parts, as the filter takes them, and the output
    pub fn update_fresh(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        fresh: &Fresh<NV>,
        out: &mut impl FnMut(Smoothed<NF>),
    ) -> Result<(), Error> {
        let slot = self.next_slot;
        let mut recorder = GainRecorder { gain: &mut self.gains[slot], predicted: None };
        let (entry, result) = match self.filter.step(t, q, v, u, acc, fresh, &mut recorder) {
            Ok(e) => {
                let filtered = match (e.copied(), self.filter.nominal()) {
                    (Some(e), Some(x)) => Some((x, e)),
                    _ => None,
                };
                let step = recorder.predicted.zip(filtered).map(|(p, (x, _))| Step::taken::<G, NQ, NV, NU, NF>(p, &x));
                (Entry { t, filtered, step, slot, smoothed: None }, Ok(()))
            }
            Err(e @ Error::FilterDiverged { .. }) => {
                self.filter.reset();
                self.divergences += 1;
                (Entry { t, filtered: None, step: None, slot, smoothed: None }, Err(e))
            }
            Err(e) => return Err(e),
        };
        self.next_slot = (slot + 1) % self.gains.len();
        if self.window.len() == self.capacity {
            self.shortened += 1;
            self.emit_front(out);
        }
        self.window.push_back(entry);
        self.backward();
        while self.window.front().is_some_and(|e| e.t <= t - self.lag) {
            self.emit_front(out);
        }
        result
    }

    /// Hands every sample still in the window to `out`, oldest first,
    /// smoothed with every sample taken (the end of a log).
    pub fn finish(&mut self, out: &mut impl FnMut(Smoothed<NF>)) {
        while !self.window.is_empty() {
            self.emit_front(out);
        }
    }

    /// The backward pass over the window, from the newest sample.
    fn backward(&mut self) {
        let mut next: Option<SVector<f64, NX>> = None;
        let mut next_step: Option<(&Step<NX>, usize)> = None;
        let spatial = G::QUATERNION.is_some();
        for entry in self.window.iter_mut().rev() {
            entry.smoothed = match (entry.filtered.as_ref(), next.as_ref(), next_step) {
                (Some(_), Some(n), Some((step, slot))) => Some(step.back::<NV>(&self.gains[slot], n, spatial)),
                (Some(_), _, _) => Some(SVector::zeros()),
                (None, _, _) => None,
            };
            next = entry.smoothed;
            next_step = entry.step.as_ref().map(|step| (step, entry.slot));
        }
    }

    fn emit_front(&mut self, out: &mut impl FnMut(Smoothed<NF>)) {
        if let Some(e) = self.window.pop_front() {
            let i_f = super::state::Layout::<NV, NF>::F;
            let estimate = match (e.filtered, e.smoothed) {
                (Some((x, est)), Some(c)) => Some(Estimate { force: x.f + c.fixed_rows::<NF>(i_f), ..est }),
                _ => None,
            };
            out(Smoothed { t: e.t, estimate });
        }
    }
}

/// The fixed-lag smoother of a model's Kalman filter, with its error-state
/// dimension fixed by the generated code: what generic code builds through
/// `<G::Kalman as KalmanSmoother>::FixedLag`. See [`FixedLagSmoother`].
pub trait FixedLag<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>: Sized
{
    /// The memory one sample of the window holds [bytes].
    const BYTES_PER_SAMPLE: usize;

    /// See [`FixedLagSmoother::new`].
    fn new(
        model: Model<G, NQ, NV, NU, NF>,
        settings: KalmanSettings<NV>,
        lag: f64,
        capacity: usize,
    ) -> Result<Self, Error>;

    /// See [`FixedLagSmoother::with_lag`].
    fn with_lag(model: Model<G, NQ, NV, NU, NF>, settings: KalmanSettings<NV>, lag: f64) -> Result<Self, Error>;

    /// See [`FixedLagSmoother::update`].
    fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        out: &mut impl FnMut(Smoothed<NF>),
    ) -> Result<(), Error> {
        self.update_fresh(t, q, v, u, acc, &Fresh::all(acc.is_some()), out)
    }

    /// See [`FixedLagSmoother::update_fresh`].
    #[allow(clippy::too_many_arguments)] // as the inherent method
    fn update_fresh(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        fresh: &Fresh<NV>,
        out: &mut impl FnMut(Smoothed<NF>),
    ) -> Result<(), Error>;

    /// See [`FixedLagSmoother::finish`].
    fn finish(&mut self, out: &mut impl FnMut(Smoothed<NF>));

    /// See [`FixedLagSmoother::lag`].
    fn lag(&self) -> f64;

    /// See [`FixedLagSmoother::capacity`].
    fn capacity(&self) -> usize;

    /// See [`FixedLagSmoother::model`].
    fn model(&self) -> &Model<G, NQ, NV, NU, NF>;

    /// See [`FixedLagSmoother::set_model`].
    fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>);

    /// See [`FixedLagSmoother::reset`].
    fn reset(&mut self);

    /// See [`FixedLagSmoother::shortened`].
    fn shortened(&self) -> usize;

    /// See [`FixedLagSmoother::divergences`].
    fn divergences(&self) -> usize;

    /// See [`FixedLagSmoother::restarts`].
    fn restarts(&self) -> usize;

    /// See [`FixedLagSmoother::thrust_scale`].
    fn thrust_scale(&self) -> f64;
}

impl<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    > FixedLag<G, NQ, NV, NU, NF> for FixedLagSmoother<G, NQ, NV, NU, NF, NX>
{
    const BYTES_PER_SAMPLE: usize =
        core::mem::size_of::<Entry<NQ, NV, NF, NX>>() + core::mem::size_of::<SMatrix<f64, NX, NX>>();

    fn new(
        model: Model<G, NQ, NV, NU, NF>,
        settings: KalmanSettings<NV>,
        lag: f64,
        capacity: usize,
    ) -> Result<Self, Error> {
        FixedLagSmoother::new(model, settings, lag, capacity)
    }

    fn with_lag(model: Model<G, NQ, NV, NU, NF>, settings: KalmanSettings<NV>, lag: f64) -> Result<Self, Error> {
        FixedLagSmoother::with_lag(model, settings, lag)
    }

    fn update_fresh(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        fresh: &Fresh<NV>,
        out: &mut impl FnMut(Smoothed<NF>),
    ) -> Result<(), Error> {
        FixedLagSmoother::update_fresh(self, t, q, v, u, acc, fresh, out)
    }

    fn finish(&mut self, out: &mut impl FnMut(Smoothed<NF>)) {
        FixedLagSmoother::finish(self, out)
    }

    fn lag(&self) -> f64 {
        self.lag
    }

    fn capacity(&self) -> usize {
        self.capacity
    }

    fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        self.filter.model()
    }

    fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        self.filter.set_model(model)
    }

    fn reset(&mut self) {
        FixedLagSmoother::reset(self)
    }

    fn shortened(&self) -> usize {
        self.shortened
    }

    fn divergences(&self) -> usize {
        self.divergences
    }

    fn restarts(&self) -> usize {
        self.filter.restarts()
    }

    fn thrust_scale(&self) -> f64 {
        self.filter.thrust_scale()
    }
}
