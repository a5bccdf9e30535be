//! A model-based Kalman filter of the contact force: an error-state
//! extended Kalman filter on the whole state, (q, v, f, s, b), with the
//! generated forward dynamics as its process model.
//!
//! * **State**: the configuration q (its error a tangent vector of NV
//!   numbers: a spatial base's attitude error is the body-frame rotation
//!   vector, never a 4-dimensional quaternion covariance), the speeds v,
//!   the end-effector force f (a random walk), a common thrust-scale factor
//!   s (thrust produced per unit commanded, a random walk; held at 1 unless
//!   estimated) and the accelerometer's bias b (a random walk). Error-state
//!   dimension NX = 2 NV + 2 NF + 1.
//! * **Process**: v' = M^-1 (A u_s + J_EE^T f - C v - D v - G - K) with
//!   the commanded thrusts scaled by s and the input held over the interval
//!   (the pairing of every other estimator); q' = N(q) v. Its Jacobians come
//!   from the generated `filter_model` (CasADi differentiates the inverse
//!   dynamics residual r(q, v, v') = 0, so dv'/dx = M^-1 dr/dx: no finite
//!   differences). The arm is stiff (joint damping on 10 g links: about
//!   -16,600 1/s on planar4, -16.6 per 1 ms sample), so an explicit step
//!   would be unstable: state and covariance advance by the linearly
//!   implicit Euler step, x+ = x (+) (I - dt F)^-1 dt x', Phi = (I - dt F)^-1,
//!   L-stable, solved by block elimination through one NV x NV LU
//!   factorisation.
//! * **Measurements**: any subset of the tangent components of q and of v,
//!   each with its own standard deviation, and optionally the base
//!   accelerometer: the specific force at the base's centre of mass in the
//!   body frame, R^T (p'' + g e_up) + b, with v' from the process model at
//!   the sample's own input. Channels are processed one at a time (diagonal
//!   noise), so no matrix is inverted.
//! * **Covariance**: kept symmetric positive definite. A channel that
//!   measures one state component (H = e_i) is updated with
//!   P - c c^T / S, c = P e_i: the Joseph form (I - K H) P (I - K H)^T +
//!   K r K^T reduces to exactly this for the optimal K = c / S, at a third
//!   of the work and symmetric by construction; the accelerometer's dense
//!   rows use the Joseph form itself. After every sample P is symmetrised
//!   and its diagonal checked.
//! * **Divergence**: a channel's normalised innovation squared nu^2 / S is
//!   chi-square with one degree of freedom when the filter is consistent.
//!   When a sample's mean NIS stays above [`DIVERGENCE_NIS`] for
//!   [`DIVERGENCE_SAMPLES`] samples in a row, or the covariance stops being
//!   finite and positive, `update` returns [`Error::FilterDiverged`] and the
//!   filter stays as it was: call `reset()`.
//!
//! Layout: [`settings`](KalmanSettings), the nominal state and its error
//! state (`state.rs`, with x (+) dx and x (-) y), the process model
//! (`process.rs`: linearisation, transition, covariance), the updates
//! (`update.rs`, `accelerometer.rs`), small linear algebra (`linalg.rs`)
//! and, with `std`, the offline smoother (`smoother.rs`) and the fixed-lag
//! smoother (`fixed_lag.rs`), which watch every prediction through a
//! recorder instead of a `cfg` inside the step.
//!
//! Allocation-free on fixed-size types. The error-state dimension NX is a
//! const parameter because stable Rust cannot compute 2 NV + 2 NF + 1 in
//! a type; every generated model fixes it (`estimator::planar4::KalmanEstimator`),
//! and a wrong NX fails to compile.

use nalgebra::{ComplexField, SMatrix, SVector};

use crate::estimate::ForceEstimator;
use crate::pinv::{symmetric_eigen, Estimate};
use crate::timing::{Clock, Tick};
use crate::{validate, Error, GeneratedModel, Model};

mod accelerometer;
#[cfg(feature = "std")]
mod fixed_lag;
mod linalg;
mod process;
mod settings;
#[cfg(feature = "std")]
mod smoother;
mod state;
mod update;

pub use accelerometer::{sample_sigma, specific_force, ICM42688P_DENSITY};
#[cfg(feature = "std")]
pub use fixed_lag::{FixedLag, FixedLagSmoother, Smoothed, DEFAULT_LAG, MAX_SAMPLE_RATE};
pub use settings::{KalmanSettings, SERVO_ACCELERATION_NOISE};
#[cfg(feature = "std")]
pub use smoother::{KalmanSmoother, SampleError, SmootherSample, SMOOTHER_FORCE_RATE_RATIO};
use state::{Layout, Nominal, State};

/// A sample's mean normalised innovation squared above which it counts
/// towards divergence (a consistent filter's mean is 1; 25 is five
/// standard deviations on every channel at once).
pub const DIVERGENCE_NIS: f64 = 25.0;
/// Samples in a row above [`DIVERGENCE_NIS`] that make a divergence (0.2 s
/// at 1 kHz: an impact's transient passes in a few samples).
pub const DIVERGENCE_SAMPLES: u32 = 200;
/// A sample's arm channels count as consistent below this mean NIS...
pub const JUMP_CALM_NIS: f64 = 4.0;
/// ... and a force jump is only believed after this many consistent
/// samples in a row (20 ms at 1 kHz). An impact arrives out of a calm
/// stretch of free flight; a model error (a rotor lag at take-off) builds
/// up over several samples, and explaining it as a jump of the force would
/// read as a large phantom force.
pub const JUMP_CALM_SAMPLES: u32 = 20;
/// Once an event (an impact) has begun out of calm, every sample with a
/// large arm NIS may take the jump rate for this many samples (50 ms at
/// 1 kHz: the spike, the bounce and the slide that follow it).
pub const JUMP_EVENT_SAMPLES: u32 = 50;
/// The thrust-scale estimate is kept in [MIN_THRUST_SCALE, 1 / MIN_THRUST_SCALE].
const MIN_THRUST_SCALE: f64 = 0.2;

/// The model-based Kalman filter; see the module documentation.
#[derive(Clone, Debug)]
pub struct KalmanEstimator<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
    const NX: usize,
> {
    model: Model<G, NQ, NV, NU, NF>,
    settings: KalmanSettings<NV>,
    work: G::FilterWork,
    state: Option<State<NQ, NV, NU, NF>>,
    /// The covariance of the error state after the last sample, and the
    /// buffer the next sample's prediction is written into: a step
    /// propagates from `covariance[current]` into the other and flips
    /// `current` only when it takes the sample, so a refused sample leaves
    /// the filter as it was without a 9.8 kB copy per step (spatial4).
    covariance: [SMatrix<f64, NX, NX>; 2],
    current: usize,
    clock: Clock,
    restarts: usize,
    estimate: Estimate<NF>,
}

/// One prediction, as the filter makes it before a sample's measurements
/// update it: what the offline smoother needs of every sample.
#[cfg_attr(not(feature = "std"), allow(dead_code))] // read by the smoother only
pub(crate) struct Prediction<'a, const NQ: usize, const NV: usize, const NF: usize, const NX: usize> {
    /// The predicted nominal state at the sample.
    pub(crate) x: Nominal<NQ, NV, NF>,
    /// The process model's linearisation over the interval.
    pub(crate) lin: &'a process::Linearization<NV, NF>,
    /// The transition of the interval.
    pub(crate) transition: &'a process::Transition<NX>,
    /// The interval's diagonal process noise Q (the force's at the jump
    /// rate when `jump`)...
    pub(crate) noise: &'a SVector<f64, NX>,
    /// ... and a servo's dense noise on the speeds' block: P- = Phi (P+ +
    /// Q + E) Phi^T.
    pub(crate) servo: Option<&'a SMatrix<f64, NV, NV>>,
    /// The predicted covariance (P-).
    pub(crate) covariance: &'a SMatrix<f64, NX, NX>,
    /// Whether the force took the jump rate over this interval: a detected
    /// impact (or release), which the smoother does not smooth across.
    pub(crate) jump: bool,
}

/// Which measurements a sample brings: the tangent components of q and the
/// components of v measured at this instant (the others are predicted
/// through, whatever value the sample holds for them), and whether the
/// filter is fed an accelerometer at all (its bias is a random walk only
/// then). A uniform-rate log brings everything at every sample
/// ([`Fresh::all`]); a multi-rate log brings each sensor at its own times.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fresh<const NV: usize> {
    /// Measured q components (tangent index: a spatial base's attitude is 3).
    pub q: [bool; NV],
    /// Measured v components.
    pub v: [bool; NV],
    /// Whether the filter has an accelerometer channel (read or not this time).
    pub accelerometer_channel: bool,
    /// Variance added to the accelerometer's noise at this instant
    /// [(m/s^2)^2]: what its prediction cannot know, e.g. how far the held
    /// motor commands have drifted since their last sample.
    pub accelerometer_extra_variance: f64,
}

impl<const NV: usize> Fresh<NV> {
    /// Every q and v component measured.
    pub const fn all(accelerometer_channel: bool) -> Self {
        Self { q: [true; NV], v: [true; NV], accelerometer_channel, accelerometer_extra_variance: 0.0 }
    }

    /// Whether any q or v component is measured.
    pub fn any_state(&self) -> bool {
        self.q.iter().chain(self.v.iter()).any(|&b| b)
    }
}

/// Who watches the filter's predictions: nobody on the flight path (`()`,
/// which compiles to nothing), the smoother offline.
pub(crate) trait Recorder<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> {
    /// Called once per sample after the prediction, before the update; an
    /// error rejects the sample.
    fn predicted(&mut self, t: f64, prediction: &Prediction<'_, NQ, NV, NF, NX>) -> Result<(), Error>;
}

impl<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> Recorder<NQ, NV, NF, NX> for () {
    #[inline(always)]
    fn predicted(&mut self, _: f64, _: &Prediction<'_, NQ, NV, NF, NX>) -> Result<(), Error> {
        Ok(())
    }
}

impl<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    > KalmanEstimator<G, NQ, NV, NU, NF, NX>
{
    const IV: usize = Layout::<NV, NF>::V;
    const IF: usize = Layout::<NV, NF>::F;
    const IS: usize = Layout::<NV, NF>::S;
    const IB: usize = Layout::<NV, NF>::B;
    const LAYOUT: () = assert!(NX == Layout::<NV, NF>::NX, "NX must be 2 NV + 2 NF + 1");

    /// A filter for `model` with `settings` (checked: every standard
    /// deviation positive or infinite, every rate finite and >= 0).
    pub fn new(model: Model<G, NQ, NV, NU, NF>, settings: KalmanSettings<NV>) -> Result<Self, Error> {
        #[allow(clippy::let_unit_value)]
        let () = Self::LAYOUT;
        settings.check()?;
        Ok(Self {
            model,
            settings,
            work: G::FilterWork::default(),
            state: None,
            covariance: [SMatrix::zeros(); 2],
            current: 0,
            clock: Clock::default(),
            restarts: 0,
            estimate: Estimate::zero(),
        })
    }

    /// A filter with [`KalmanSettings::defaults`].
    pub fn with_defaults(model: Model<G, NQ, NV, NU, NF>) -> Result<Self, Error> {
        Self::new(model, KalmanSettings::defaults::<G, NQ, NU, NF>())
    }

    /// The model it estimates with.
    pub fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        &self.model
    }

    /// Its settings.
    pub fn settings(&self) -> &KalmanSettings<NV> {
        &self.settings
    }

    /// Replaces the model, keeping the state.
    pub fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        self.model = model;
    }

    /// Forgets every sample: the next update initialises from its measurement.
    pub fn reset(&mut self) {
        self.state = None;
        self.clock.clear();
    }

    /// How often a jump of the clock restarted the filter (`crate::timing`);
    /// a divergence does not: it is the caller's to reset.
    pub fn restarts(&self) -> usize {
        self.restarts
    }

    /// The covariance after the last sample, if there was one.
    fn covariance(&self) -> Option<&SMatrix<f64, NX, NX>> {
        self.state.as_ref().map(|_| &self.covariance[self.current])
    }

    /// The estimated thrust-scale factor s (1 before the first sample).
    pub fn thrust_scale(&self) -> f64 {
        self.state.as_ref().map_or(1.0, |s| s.x.s)
    }

    /// The standard deviation of the thrust-scale estimate (0 when it is
    /// not estimated, infinite before the first sample).
    pub fn thrust_scale_std(&self) -> f64 {
        self.covariance().map_or(f64::INFINITY, |p| ComplexField::sqrt(p[(Self::IS, Self::IS)]))
    }

    /// The estimated accelerometer bias [m/s^2] (dim NF).
    pub fn accelerometer_bias(&self) -> SVector<f64, NF> {
        self.state.as_ref().map_or(SVector::zeros(), |s| s.x.b)
    }

    /// Standard deviation of each force component [N].
    pub fn force_std(&self) -> SVector<f64, NF> {
        match self.covariance() {
            Some(p) => SVector::from_fn(|i, _| ComplexField::sqrt(p[(Self::IF + i, Self::IF + i)])),
            None => SVector::repeat(f64::INFINITY),
        }
    }

    /// The estimated state (q, v) after the last sample.
    pub fn state(&self) -> Option<(SVector<f64, NQ>, SVector<f64, NV>)> {
        self.state.as_ref().map(|s| (s.x.q, s.x.v))
    }

    /// Feeds sample k without an accelerometer reading; see [`Self::update_with_accelerometer`].
    pub fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        self.update_with_accelerometer(t, q, v, u, None)
    }

    /// Feeds sample k: time t [s], the measured q and v (components whose
    /// standard deviation is infinite are ignored), the input u applied
    /// from t on, and the accelerometer's specific force in the body frame
    /// [m/s^2] if the settings use one. The first sample initialises the
    /// filter and returns `None`, and so does the sample after a jump of the
    /// clock, where it restarts. Allocates nothing; on error the filter is
    /// unchanged (but for the clock's memory of a refused time), and it
    /// never takes a state that is not finite: such an update is a
    /// [`Error::FilterDiverged`].
    pub fn update_with_accelerometer(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        self.step(t, q, v, u, acc, &Fresh::all(acc.is_some()), &mut ())
    }

    /// Feeds a sample of a multi-rate log: only the components `fresh`
    /// marks are measured now (the others in `q` and `v` are ignored but
    /// must be plausible: hold their last values), `u` is the input held
    /// from t on, and `acc` the accelerometer if it was read at t. Between
    /// measurements of a component its covariance grows by the process
    /// noise. The first sample initialises the filter from `q` and `v`
    /// whole: call it once every state channel has been read.
    pub fn update_fresh(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        fresh: &Fresh<NV>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        self.step(t, q, v, u, acc, fresh, &mut ())
    }

    /// The standard deviation of each speed's and each coordinate's
    /// estimate (tangent components) now: what a silent channel's growing
    /// uncertainty looks like (infinite before the first sample).
    pub fn state_std(&self) -> (SVector<f64, NV>, SVector<f64, NV>) {
        match self.covariance() {
            Some(p) => (
                SVector::from_fn(|i, _| ComplexField::sqrt(p[(i, i)])),
                SVector::from_fn(|i, _| ComplexField::sqrt(p[(Self::IV + i, Self::IV + i)])),
            ),
            None => (SVector::repeat(f64::INFINITY), SVector::repeat(f64::INFINITY)),
        }
    }

    /// One sample: predict over the interval with the input that acted
    /// during it, tell `recorder` the prediction, update one channel at a
    /// time, and inject the correction.
    #[allow(clippy::too_many_arguments)] // one sample's parts, as the public updates take them
    pub(crate) fn step<R: Recorder<NQ, NV, NF, NX>>(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        fresh: &Fresh<NV>,
        recorder: &mut R,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let q = validate::sample::<G, NQ, NV, NU, NF>(&self.model, t, q, v, u)?;
        if let Some(a) = acc {
            validate::finite("acc", a.as_slice())?;
            let bound = self.model.plausibility().max_acceleration;
            crate::plausible::within("acc", 0, a.as_slice(), bound, "max_acceleration")?;
        }
        let tick = match self.clock.judge(t, self.model.plausibility().max_interval) {
            Ok(tick) => tick,
            Err(e) => {
                self.clock.refuse(t, self.model.plausibility().max_interval);
                return Err(e);
            }
        };
        let (Tick::Next(dt), Some(prev)) = (tick, self.state.as_ref()) else {
            self.initialize(&q, v, u);
            self.restarts += usize::from(tick == Tick::Restart);
            self.clock.accept(t);
            return Ok(None);
        };

        // Predict over the interval with the input that acted during it. The
        // filter's own state is plausible (checked when it was taken); if the
        // model still cannot be evaluated there, the filter has diverged.
        let lin = process::linearize::<G, NQ, NV, NU, NF, NX>(
            &self.model,
            &mut self.work,
            &prev.x.q,
            &prev.x.v,
            &prev.u,
            &prev.x.f,
            prev.x.s,
        )
        .map_err(|_| Error::FilterDiverged { at: t })?;
        let transition = process::transition::<NV, NF, NX>(&lin, &prev.x.v, dt, G::QUATERNION.is_some());
        let mut rate = SVector::<f64, NX>::zeros();
        rate.fixed_rows_mut::<NV>(0).copy_from(&prev.x.v);
        rate.fixed_rows_mut::<NV>(Self::IV).copy_from(&lin.vd);
        let delta = transition.phi * (rate * dt);
        // f, s and b are random walks: their prediction is where they were.
        let mut x = Nominal {
            q: crate::manifold::integrate::<G, NQ, NV, NU, NF>(&prev.x.q, &delta.fixed_rows::<NV>(0).into_owned(), 1.0),
            v: prev.x.v + delta.fixed_rows::<NV>(Self::IV),
            ..prev.x
        };
        // The interval's diagonal process noise, the force's raised to the
        // jump rate below when an impact is detected.
        let mut noise =
            process::process_noise::<NV, NF, NX>(&self.settings, fresh.accelerometer_channel, &G::ESTIMATE_ROWS) * dt;
        // P+ is read from one buffer and P- written into the other.
        let [first, second] = &mut self.covariance;
        let (prev_p, predicted) = if self.current == 0 { (&*first, second) } else { (&*second, first) };
        // A servo's noise is dense over the speeds (the arm's reaction): it
        // joins P before the transition, like the diagonal noise does.
        let servo =
            G::STRUCTURE.has_servos().then(|| process::servo_noise(&self.settings, &lin, &G::ESTIMATE_ROWS, dt));
        let servo_prior = servo.map(|e| {
            let mut p = *prev_p;
            let block = p.fixed_view::<NV, NV>(Self::IV, Self::IV) + e;
            p.fixed_view_mut::<NV, NV>(Self::IV, Self::IV).copy_from(&block);
            p
        });
        let prior = servo_prior.as_ref().unwrap_or(prev_p);
        process::propagate_covariance::<NV, NF, NX>(&transition, prior, &noise, predicted);
        let dq = crate::manifold::difference::<G, NQ, NV, NU, NF>(&x.q, &q);
        // A force that jumps (an impact, a release) shows as innovations far
        // outside the prediction's covariance on every channel at once: then
        // the force gets the jump rate over this interval, and the filter
        // (and the smoother, which records this prediction) follow the jump
        // at once instead of at the random walk's pace.
        // A sample that measures no arm channel (an IMU reading between two
        // encoder readings) says nothing about a jump: the counts stay.
        let arm_nis = Self::mean_nis(&self.settings, predicted, &dq, &(v - x.v), fresh);
        let calm = match arm_nis {
            Some(nis) if nis < JUMP_CALM_NIS => prev.calm + 1,
            Some(_) => 0,
            None => prev.calm,
        };
        let arm_nis = arm_nis.unwrap_or(0.0);
        let starts = prev.calm >= JUMP_CALM_SAMPLES;
        let in_event = prev.event > 0 && prev.event < JUMP_EVENT_SAMPLES;
        let jump = self.settings.jump_force_rate > 0.0 && arm_nis > self.settings.jump_nis && (starts || in_event);
        if jump {
            let rate = self.settings.jump_force_rate;
            for k in 0..NF {
                noise[Self::IF + k] += rate * rate * dt;
            }
            process::propagate_covariance::<NV, NF, NX>(&transition, prior, &noise, predicted);
        }
        let event = if !fresh.any_state() {
            prev.event
        } else if in_event {
            prev.event + 1
        } else if jump {
            1
        } else {
            0
        };
        let prediction = Prediction {
            x,
            lin: &lin,
            transition: &transition,
            noise: &noise,
            servo: servo.as_ref(),
            covariance: predicted,
            jump,
        };
        recorder.predicted(t, &prediction)?;
        let prev_streak = prev.streak;

        // Update, one channel at a time, with the correction dx accumulated
        // in the error state at the prediction. Unit channels update the
        // upper triangle; it is mirrored before any dense row and at the end.
        let mut dx = SVector::<f64, NX>::zeros();
        let mut units = update::UnitUpdates::new();
        for i in 0..NV {
            let sigma = self.settings.sigma_q[i];
            if sigma.is_finite() && fresh.q[i] {
                units.push(predicted, &mut dx, (i, dq[i], sigma * sigma));
            }
        }
        for i in 0..NV {
            let sigma = self.settings.sigma_v[i];
            if sigma.is_finite() && fresh.v[i] {
                units.push(predicted, &mut dx, (Self::IV + i, v[i] - x.v[i], sigma * sigma));
            }
        }
        let (mut nis_sum, mut channels) = units.finish(predicted, &mut dx);
        linalg::mirror_upper(predicted);
        if let (Some(a), Some(sigma)) = (acc, self.settings.sigma_acc) {
            let at =
                process::linearize::<G, NQ, NV, NU, NF, NX>(&self.model, &mut self.work, &x.q, &x.v, u, &x.f, x.s)?;
            let (h, rows) = accelerometer::predict::<G, NQ, NV, NU, NF, NX>(&self.model, &x.q, &x.b, &at);
            for k in 0..NF {
                let row = rows.row(k).transpose();
                let residual = a[k] - h[k] - row.dot(&dx);
                let r = sigma * sigma + fresh.accelerometer_extra_variance.max(0.0);
                nis_sum += update::dense_update(predicted, &mut dx, &row, residual, r);
                channels += 1;
            }
            linalg::symmetrize(predicted);
        }
        if !linalg::all_finite(predicted) || (0..NX).any(|i| predicted[(i, i)] < 0.0) {
            return Err(Error::FilterDiverged { at: t });
        }

        // Inject the correction into the nominal state; a state that is not
        // finite or not plausible is never taken (it would fail every later
        // sample): the update is a divergence, and the filter stays as it was.
        x = x.plus::<G, NU, NX>(&dx);
        x.s = x.s.clamp(MIN_THRUST_SCALE, 1.0 / MIN_THRUST_SCALE);
        if !x.is_finite() || validate::plausible_state::<G, NQ, NV, NU, NF>(&self.model, &x.q, &x.v, u).is_err() {
            return Err(Error::FilterDiverged { at: t });
        }
        let streak = if channels > 0 && nis_sum / channels as f64 > DIVERGENCE_NIS { prev_streak + 1 } else { 0 };
        if streak >= DIVERGENCE_SAMPLES {
            return Err(Error::FilterDiverged { at: t });
        }
        let estimate = Self::estimate_of(&self.model, &x.f, predicted, &lin.j_ee);
        self.state = Some(State { x, u: *u, streak, calm, event });
        self.current = 1 - self.current;
        self.clock.accept(t);
        self.estimate = estimate;
        Ok(Some(&self.estimate))
    }

    /// Starts the filter at the measured q and v, with its prior covariance.
    fn initialize(&mut self, q: &SVector<f64, NQ>, v: &SVector<f64, NV>, u: &SVector<f64, NU>) {
        let s = &self.settings;
        let p = &mut self.covariance[self.current];
        p.fill(0.0);
        // Unmeasured components start with a wide prior (1 m, 1 rad; 1 m/s, 1 rad/s).
        let variance = |sigma: f64| if sigma.is_finite() { sigma * sigma } else { 1.0 };
        for i in 0..NV {
            p[(i, i)] = variance(s.sigma_q[i]);
            p[(Self::IV + i, Self::IV + i)] = variance(s.sigma_v[i]);
        }
        for k in 0..NF {
            p[(Self::IF + k, Self::IF + k)] = s.initial_force_std * s.initial_force_std;
            if s.sigma_acc.is_some() {
                p[(Self::IB + k, Self::IB + k)] = s.initial_bias_std * s.initial_bias_std;
            }
        }
        if s.estimate_thrust_scale {
            p[(Self::IS, Self::IS)] = s.initial_thrust_scale_std * s.initial_thrust_scale_std;
        }
        let x = Nominal { q: *q, v: *v, f: SVector::zeros(), s: 1.0, b: SVector::zeros() };
        self.state = Some(State { x, u: *u, streak: 0, calm: 0, event: 0 });
    }

    /// The mean over the measured joint channels (q and v of the arm) of
    /// innovation^2 / (P_ii + r), each channel on its own at the prediction.
    /// The arm's channels only: an end-effector impact shakes the joints,
    /// while a thrust-model error (a rotor lag) shows in the base's.
    fn mean_nis(
        settings: &KalmanSettings<NV>,
        p: &SMatrix<f64, NX, NX>,
        dq: &SVector<f64, NV>,
        dv: &SVector<f64, NV>,
        fresh: &Fresh<NV>,
    ) -> Option<f64> {
        let (mut sum, mut n, mut configured) = (0.0, 0usize, 0usize);
        for i in G::BASE_VELOCITIES..NV {
            for (sigma, residual, index, now) in
                [(settings.sigma_q[i], dq[i], i, fresh.q[i]), (settings.sigma_v[i], dv[i], Self::IV + i, fresh.v[i])]
            {
                if sigma.is_finite() {
                    configured += 1;
                    if now {
                        sum += residual * residual / (p[(index, index)] + sigma * sigma);
                        n += 1;
                    }
                }
            }
        }
        match (configured, n) {
            (0, _) => Some(0.0), // no arm channel at all: always calm, as ever
            (_, 0) => None,
            _ => Some(sum / n as f64),
        }
    }

    fn estimate_of(
        model: &Model<G, NQ, NV, NU, NF>,
        f: &SVector<f64, NF>,
        p: &SMatrix<f64, NX, NX>,
        j_ee: &SMatrix<f64, NF, NV>,
    ) -> Estimate<NF> {
        let (gram_values, _) = symmetric_eigen(j_ee * j_ee.transpose());
        let lambda_min = gram_values.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
        // A force direction is resolved when its posterior standard deviation
        // is within the model's stated force noise.
        let p_ff: SMatrix<f64, NF, NF> = p.fixed_view::<NF, NF>(Self::IF, Self::IF).into_owned();
        let (variances, _) = symmetric_eigen(p_ff);
        let limit = model.resolution().force_noise;
        let rank = variances.iter().filter(|&&var| var <= limit * limit).count();
        Estimate { force: *f, lambda_min, rank }
    }

    /// The nominal state after the last sample (the smoother's filtered pass).
    #[cfg(feature = "std")]
    pub(crate) fn nominal(&self) -> Option<Nominal<NQ, NV, NF>> {
        self.state.as_ref().map(|s| s.x)
    }
}

impl<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    > ForceEstimator<NQ, NV, NU, NF> for KalmanEstimator<G, NQ, NV, NU, NF, NX>
{
    fn name(&self) -> &'static str {
        "kalman"
    }

    fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        KalmanEstimator::update(self, t, q, v, u)
    }

    fn update_with_accelerometer(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        KalmanEstimator::update_with_accelerometer(self, t, q, v, u, acc)
    }

    fn reset(&mut self) {
        KalmanEstimator::reset(self)
    }

    fn restarts(&self) -> usize {
        self.restarts
    }

    fn set_parameters(&mut self, p: &[f64]) -> Result<(), Error> {
        let model = crate::estimate::model_from_slice(self.model(), p)?;
        self.set_model(model);
        Ok(())
    }
}

/// The Kalman filter of a model, with its error-state dimension fixed by
/// the generated code: what generic code builds through `G::Kalman`.
pub trait KalmanFilter<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>: ForceEstimator<NQ, NV, NU, NF> + Clone + core::fmt::Debug + Send
{
    /// See [`KalmanEstimator::new`].
    fn with_settings(model: Model<G, NQ, NV, NU, NF>, settings: KalmanSettings<NV>) -> Result<Self, Error>;

    /// The model it estimates with.
    fn model(&self) -> &Model<G, NQ, NV, NU, NF>;

    /// Replaces the model, keeping the state.
    fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>);

    /// See [`KalmanEstimator::update_fresh`].
    fn update_fresh(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        fresh: &Fresh<NV>,
    ) -> Result<Option<&Estimate<NF>>, Error>;

    /// See [`KalmanEstimator::thrust_scale`].
    fn thrust_scale(&self) -> f64;

    /// See [`KalmanEstimator::thrust_scale_std`].
    fn thrust_scale_std(&self) -> f64;

    /// See [`KalmanEstimator::state_std`].
    fn state_std(&self) -> (SVector<f64, NV>, SVector<f64, NV>);
}

impl<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    > KalmanFilter<G, NQ, NV, NU, NF> for KalmanEstimator<G, NQ, NV, NU, NF, NX>
{
    fn with_settings(model: Model<G, NQ, NV, NU, NF>, settings: KalmanSettings<NV>) -> Result<Self, Error> {
        Self::new(model, settings)
    }

    fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        &self.model
    }

    fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        self.model = model;
    }

    fn update_fresh(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        fresh: &Fresh<NV>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        KalmanEstimator::update_fresh(self, t, q, v, u, acc, fresh)
    }

    fn thrust_scale(&self) -> f64 {
        KalmanEstimator::thrust_scale(self)
    }

    fn thrust_scale_std(&self) -> f64 {
        KalmanEstimator::thrust_scale_std(self)
    }

    fn state_std(&self) -> (SVector<f64, NV>, SVector<f64, NV>) {
        KalmanEstimator::state_std(self)
    }
}
