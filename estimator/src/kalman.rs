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
//! Allocation-free on fixed-size types. The error-state dimension NX is a
//! const parameter because stable Rust cannot compute 2 NV + 2 NF + 1 in
//! a type; every generated model fixes it (`estimator::planar4::KalmanEstimator`),
//! and a wrong NX fails to compile.

use nalgebra::{ComplexField, Matrix3, SMatrix, SVector, Vector3};

use crate::estimate::ForceEstimator;
use crate::pinv::{symmetric_eigen, Estimate};
use crate::spec::FunctionId;
use crate::structure::BaseKind;
use crate::{validate, Error, GeneratedModel, Model, Parameters};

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

/// What the filter measures and how it models what it does not know.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KalmanSettings<const NV: usize> {
    /// Standard deviation of each measured configuration component, per
    /// tangent coordinate (base position [m], attitude as a body-frame
    /// rotation vector [rad], joint angles [rad]); infinite: not measured.
    pub sigma_q: SVector<f64, NV>,
    /// Standard deviation of each measured speed [m/s, rad/s]; infinite: not measured.
    pub sigma_v: SVector<f64, NV>,
    /// Accelerometer noise per axis at the sample rate [m/s^2] (noise
    /// density times the square root of half the sample rate); `None`: no
    /// accelerometer.
    pub sigma_acc: Option<f64>,
    /// Random-walk intensity of the force [N/sqrt(s)]: how fast the filter
    /// lets the force change. Larger follows contact faster, smaller reads
    /// less noise.
    pub force_rate: f64,
    /// Process noise density on each v' [(m/s^2)/sqrt(Hz), (rad/s^2)/sqrt(Hz)]:
    /// the model's error.
    pub acceleration_noise: SVector<f64, NV>,
    /// The force's random-walk intensity over an interval whose innovations
    /// say the force jumped [N/sqrt(s)] (0: never); see `jump_nis`.
    pub jump_force_rate: f64,
    /// The mean normalised innovation squared of the q and v channels at
    /// the prediction above which an interval counts as a jump (a
    /// consistent filter's mean is 1, its spread about sqrt(2 / channels)).
    pub jump_nis: f64,
    /// Estimate the common thrust-scale factor s (otherwise s = 1).
    pub estimate_thrust_scale: bool,
    /// Random-walk intensity of s [1/sqrt(s)].
    pub thrust_scale_rate: f64,
    /// Random-walk intensity of the accelerometer bias [(m/s^2)/sqrt(s)].
    pub bias_rate: f64,
    /// Prior standard deviations of f [N], s and b [m/s^2].
    pub initial_force_std: f64,
    /// See `initial_force_std`.
    pub initial_thrust_scale_std: f64,
    /// See `initial_force_std`.
    pub initial_bias_std: f64,
}

impl<const NV: usize> KalmanSettings<NV> {
    /// The defaults for model `G`: the realistic sensor set of the
    /// project's study (motion capture and encoders: base position 0.5 mm,
    /// attitude 2 mrad, joint angles 0.44 mrad; base velocity 10 mm/s, body
    /// rate 5 mrad/s, joint rates 50 mrad/s), no accelerometer; the force a
    /// random walk of 0.05 N/sqrt(s) starting at 0 +- 0.02 N (the filter
    /// starts in free flight, as the observer does); process noise 0.0025
    /// m/s^2, 0.025 rad/s^2 and 0.25 rad/s^2 per sqrt(Hz) on base
    /// translation, base rotation and joints; thrust-scale estimation off
    /// (rate 0.02/sqrt(s), prior 0.2 when on); accelerometer bias rate
    /// 0.002 (m/s^2)/sqrt(s), prior 0.3 m/s^2. The force rate and the
    /// prior were chosen on the planar wall study at realistic noise
    /// (`docs/estimators.md`): a faster force model follows contact sooner
    /// and reads more noise.
    pub fn defaults<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>() -> Self {
        let per_kind = |translation: f64, rotation: f64, joint: f64| {
            SVector::<f64, NV>::from_fn(|i, _| match i {
                i if i < NF => translation,
                i if i < G::BASE_VELOCITIES => rotation,
                _ => joint,
            })
        };
        Self {
            sigma_q: per_kind(5e-4, 2e-3, 4.4e-4),
            sigma_v: per_kind(1e-2, 5e-3, 5e-2),
            sigma_acc: None,
            force_rate: 0.05,
            jump_force_rate: 300.0,
            jump_nis: 9.0,
            acceleration_noise: per_kind(0.0025, 0.025, 0.25),
            estimate_thrust_scale: false,
            thrust_scale_rate: 0.02,
            bias_rate: 2e-3,
            initial_force_std: 0.02,
            initial_thrust_scale_std: 0.2,
            initial_bias_std: 0.3,
        }
    }

    fn check(&self) -> Result<(), Error> {
        let positive_or_inf = |x: f64| x > 0.0 && !x.is_nan();
        let nonneg = |x: f64| x >= 0.0 && x.is_finite();
        for (i, &s) in self.sigma_q.iter().chain(self.sigma_v.iter()).enumerate() {
            if !positive_or_inf(s) {
                return Err(Error::InvalidSetting { name: if i < NV { "sigma_q" } else { "sigma_v" }, value: s });
            }
        }
        if let Some(s) = self.sigma_acc {
            if !(s > 0.0 && s.is_finite()) {
                return Err(Error::InvalidSetting { name: "sigma_acc", value: s });
            }
        }
        for (name, value) in [
            ("force_rate", self.force_rate),
            ("jump_force_rate", self.jump_force_rate),
            ("jump_nis", self.jump_nis),
            ("thrust_scale_rate", self.thrust_scale_rate),
            ("bias_rate", self.bias_rate),
            ("initial_force_std", self.initial_force_std),
            ("initial_thrust_scale_std", self.initial_thrust_scale_std),
            ("initial_bias_std", self.initial_bias_std),
        ] {
            if !nonneg(value) {
                return Err(Error::InvalidSetting { name, value });
            }
        }
        if let Some(&a) = self.acceleration_noise.iter().find(|a| !nonneg(**a)) {
            return Err(Error::InvalidSetting { name: "acceleration_noise", value: a });
        }
        Ok(())
    }
}

/// The filter's state after a sample.
#[derive(Clone, Copy, Debug)]
struct FilterState<const NQ: usize, const NV: usize, const NU: usize, const NF: usize, const NX: usize> {
    t: f64,
    q: SVector<f64, NQ>,
    v: SVector<f64, NV>,
    f: SVector<f64, NF>,
    s: f64,
    b: SVector<f64, NF>,
    p: SMatrix<f64, NX, NX>,
    /// The input applied from t on.
    u: SVector<f64, NU>,
    /// Samples in a row with a mean NIS above [`DIVERGENCE_NIS`].
    streak: u32,
    /// Samples in a row whose arm channels were consistent (mean NIS below
    /// [`JUMP_CALM_NIS`]): a jump is believed only after a calm stretch.
    calm: u32,
    /// Samples since a jump event began (0: none), see [`JUMP_EVENT_SAMPLES`].
    event: u32,
}

/// The process model at one state: v' and its error-state Jacobian rows.
struct Linearization<const NV: usize, const NF: usize> {
    vd: SVector<f64, NV>,
    /// dv'/d(dq), dv'/dv, dv'/df, dv'/ds.
    f_vq: SMatrix<f64, NV, NV>,
    f_vv: SMatrix<f64, NV, NV>,
    f_vf: SMatrix<f64, NV, NF>,
    f_vs: SVector<f64, NV>,
    /// J_EE at the state (its Gram matrix conditions the force).
    j_ee: SMatrix<f64, NF, NV>,
}

/// One recorded step, for the offline smoother.
#[cfg(feature = "std")]
#[derive(Clone, Debug)]
pub(crate) struct Step<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> {
    /// The prediction to this sample: (q, v, f, s, b) before the update.
    pub(crate) predicted: (SVector<f64, NQ>, SVector<f64, NV>, SVector<f64, NF>, f64, SVector<f64, NF>),
    /// The smoother gain C = P+_prev Phi^T (P-)^-1 of the previous sample.
    pub(crate) gain: SMatrix<f64, NX, NX>,
}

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
    state: Option<FilterState<NQ, NV, NU, NF, NX>>,
    estimate: Estimate<NF>,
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
    const IV: usize = NV;
    const IF: usize = 2 * NV;
    const IS: usize = 2 * NV + NF;
    const IB: usize = 2 * NV + NF + 1;
    const LAYOUT: () = assert!(NX == 2 * NV + 2 * NF + 1, "NX must be 2 NV + 2 NF + 1");

    /// A filter for `model` with `settings` (checked: every standard
    /// deviation positive or infinite, every rate finite and >= 0).
    pub fn new(model: Model<G, NQ, NV, NU, NF>, settings: KalmanSettings<NV>) -> Result<Self, Error> {
        #[allow(clippy::let_unit_value)]
        let () = Self::LAYOUT;
        settings.check()?;
        Ok(Self { model, settings, work: G::FilterWork::default(), state: None, estimate: Estimate::zero() })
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
    }

    /// The filter never restarts by itself: 0.
    pub fn restarts(&self) -> usize {
        0
    }

    /// The estimated thrust-scale factor s (1 before the first sample).
    pub fn thrust_scale(&self) -> f64 {
        self.state.map_or(1.0, |s| s.s)
    }

    /// The estimated accelerometer bias [m/s^2] (dim NF).
    pub fn accelerometer_bias(&self) -> SVector<f64, NF> {
        self.state.map_or(SVector::zeros(), |s| s.b)
    }

    /// Standard deviation of each force component [N].
    pub fn force_std(&self) -> SVector<f64, NF> {
        match &self.state {
            Some(s) => SVector::from_fn(|i, _| ComplexField::sqrt(s.p[(Self::IF + i, Self::IF + i)])),
            None => SVector::repeat(f64::INFINITY),
        }
    }

    /// The estimated state (q, v) after the last sample.
    pub fn state(&self) -> Option<(SVector<f64, NQ>, SVector<f64, NV>)> {
        self.state.map(|s| (s.q, s.v))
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
    /// filter and returns `None`. Allocates nothing; on error the filter is
    /// unchanged.
    pub fn update_with_accelerometer(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        self.step(t, q, v, u, acc, None)
    }

    fn step(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
        #[cfg(feature = "std")] record: Option<&mut Option<Step<NQ, NV, NF, NX>>>,
        #[cfg(not(feature = "std"))] _record: Option<&mut ()>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        let q = validate::sample::<G, NQ, NV, NU, NF>(t, q, v, u)?;
        if let Some(a) = acc {
            validate::finite("acc", a.as_slice())?;
        }
        let Some(prev) = self.state.as_ref() else {
            self.state = Some(self.initial(t, &q, v, u));
            return Ok(None);
        };
        if t <= prev.t {
            return Err(Error::TimeNotIncreasing { previous: prev.t, current: t });
        }
        let dt = t - prev.t;

        // Predict over the interval with the input that acted during it.
        let lin = Self::linearize(&self.model, &mut self.work, &prev.q, &prev.v, &prev.u, &prev.f, prev.s)?;
        let phi = transition::<NV, NF, NX>(&lin, &prev.v, dt, G::QUATERNION.is_some());
        let mut rate = SVector::<f64, NX>::zeros();
        rate.fixed_rows_mut::<NV>(0).copy_from(&prev.v);
        rate.fixed_rows_mut::<NV>(Self::IV).copy_from(&lin.vd);
        let delta = phi * (rate * dt);
        let mut q_next =
            crate::manifold::integrate::<G, NQ, NV, NU, NF>(&prev.q, &delta.fixed_rows::<NV>(0).into_owned(), 1.0);
        let mut v_next = prev.v + delta.fixed_rows::<NV>(Self::IV);
        let (mut f_next, mut s_next, mut b_next) = (prev.f, prev.s, prev.b);
        let noise = self.process_noise(acc.is_some());
        let mut predicted = prev.p;
        let propagate = |force_rate: f64, predicted: &mut SMatrix<f64, NX, NX>| {
            let mut q = noise * dt;
            for k in 0..NF {
                q[Self::IF + k] += force_rate * force_rate * dt;
            }
            propagate_covariance::<NV, NX>(&phi, &prev.p, &q, predicted);
        };
        propagate(0.0, &mut predicted);
        let dq = crate::manifold::difference::<G, NQ, NV, NU, NF>(&q_next, &q);
        // A force that jumps (an impact, a release) shows as innovations far
        // outside the prediction's covariance on every channel at once: then
        // the force gets the jump rate over this interval, and the filter
        // (and the smoother, which records this prediction) follow the jump
        // at once instead of at the random walk's pace.
        let arm_nis = self.mean_nis(&predicted, &dq, &(v - v_next));
        let calm = if arm_nis < JUMP_CALM_NIS { prev.calm + 1 } else { 0 };
        let starts = prev.calm >= JUMP_CALM_SAMPLES;
        let in_event = prev.event > 0 && prev.event < JUMP_EVENT_SAMPLES;
        let jump = self.settings.jump_force_rate > 0.0 && arm_nis > self.settings.jump_nis && (starts || in_event);
        if jump {
            propagate(self.settings.jump_force_rate, &mut predicted);
        }
        let event = if in_event {
            prev.event + 1
        } else if jump {
            1
        } else {
            0
        };

        #[cfg(feature = "std")]
        if let Some(record) = record {
            // The smoother's gain C = P+ Phi^T (P-)^-1 for the previous
            // sample: C^T = (P-)^-1 (Phi P+), so C is the transposed solve
            // of (Phi P+)^T = P+ Phi^T.
            let mut gain = prev.p * phi.transpose();
            // States held fixed (the thrust scale when not estimated, the
            // bias without an accelerometer) have zero variance: their rows
            // of the gain are zero, so solve with a unit there.
            let mut definite = predicted;
            for i in 0..NX {
                if definite[(i, i)] == 0.0 {
                    definite[(i, i)] = 1.0;
                }
            }
            match definite.cholesky() {
                Some(c) => solve_transposed(&c.l(), &mut gain),
                None => return Err(Error::FilterDiverged { at: t }),
            }
            *record = Some(Step { predicted: (q_next, v_next, f_next, s_next, b_next), gain });
        }
        let prev_streak = prev.streak;

        // Update, one channel at a time, with the correction dx accumulated
        // in the error state at the prediction. Unit channels update the
        // upper triangle; it is mirrored before any dense row and at the end.
        let mut dx = SVector::<f64, NX>::zeros();
        let mut nis_sum = 0.0;
        let mut channels = 0usize;
        for i in 0..NV {
            let sigma = self.settings.sigma_q[i];
            if sigma.is_finite() {
                nis_sum += unit_update(&mut predicted, &mut dx, i, dq[i], sigma * sigma);
                channels += 1;
            }
        }
        for i in 0..NV {
            let sigma = self.settings.sigma_v[i];
            if sigma.is_finite() {
                let residual = v[i] - v_next[i];
                nis_sum += unit_update(&mut predicted, &mut dx, Self::IV + i, residual, sigma * sigma);
                channels += 1;
            }
        }
        mirror_upper(&mut predicted);
        if let (Some(a), Some(sigma)) = (acc, self.settings.sigma_acc) {
            let at = Self::linearize(&self.model, &mut self.work, &q_next, &v_next, u, &f_next, s_next)?;
            let (h, rows) = self.accelerometer(&q_next, &b_next, &at);
            for k in 0..NF {
                let row = rows.row(k).transpose();
                let residual = a[k] - h[k] - row.dot(&dx);
                nis_sum += dense_update(&mut predicted, &mut dx, &row, residual, sigma * sigma);
                channels += 1;
            }
            symmetrize(&mut predicted);
        }
        // x * 0 is 0 for a finite x and NaN otherwise: one vectorised sum
        // checks every entry.
        let probe: f64 = predicted.iter().map(|x| x * 0.0).sum();
        if probe != 0.0 || (0..NX).any(|i| predicted[(i, i)] < 0.0) {
            return Err(Error::FilterDiverged { at: t });
        }

        // Inject the correction into the nominal state.
        q_next = crate::manifold::integrate::<G, NQ, NV, NU, NF>(&q_next, &dx.fixed_rows::<NV>(0).into_owned(), 1.0);
        v_next += dx.fixed_rows::<NV>(Self::IV);
        f_next += dx.fixed_rows::<NF>(Self::IF);
        s_next = (s_next + dx[Self::IS]).clamp(MIN_THRUST_SCALE, 1.0 / MIN_THRUST_SCALE);
        b_next += dx.fixed_rows::<NF>(Self::IB);
        let streak = if channels > 0 && nis_sum / channels as f64 > DIVERGENCE_NIS { prev_streak + 1 } else { 0 };
        if streak >= DIVERGENCE_SAMPLES {
            return Err(Error::FilterDiverged { at: t });
        }
        let estimate = self.estimate_of(&f_next, &predicted, &lin.j_ee);
        self.state = Some(FilterState {
            t,
            q: q_next,
            v: v_next,
            f: f_next,
            s: s_next,
            b: b_next,
            p: predicted,
            u: *u,
            streak,
            calm,
            event,
        });
        self.estimate = estimate;
        Ok(Some(&self.estimate))
    }

    fn initial(
        &self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> FilterState<NQ, NV, NU, NF, NX> {
        let s = &self.settings;
        let mut p = SMatrix::<f64, NX, NX>::zeros();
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
        FilterState {
            t,
            q: *q,
            v: *v,
            f: SVector::zeros(),
            s: 1.0,
            b: SVector::zeros(),
            p,
            u: *u,
            streak: 0,
            calm: 0,
            event: 0,
        }
    }

    /// The mean over the measured joint channels (q and v of the arm) of
    /// innovation^2 / (P_ii + r), each channel on its own at the prediction.
    /// The arm's channels only: an end-effector impact shakes the joints,
    /// while a thrust-model error (a rotor lag) shows in the base's.
    fn mean_nis(&self, p: &SMatrix<f64, NX, NX>, dq: &SVector<f64, NV>, dv: &SVector<f64, NV>) -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for i in G::BASE_VELOCITIES..NV {
            for (sigma, residual, index) in
                [(self.settings.sigma_q[i], dq[i], i), (self.settings.sigma_v[i], dv[i], Self::IV + i)]
            {
                if sigma.is_finite() {
                    sum += residual * residual / (p[(index, index)] + sigma * sigma);
                    n += 1;
                }
            }
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }

    /// Diagonal of the continuous process noise (per second).
    fn process_noise(&self, with_accelerometer: bool) -> SVector<f64, NX> {
        let s = &self.settings;
        let mut n = SVector::<f64, NX>::zeros();
        for i in 0..NV {
            n[Self::IV + i] = s.acceleration_noise[i] * s.acceleration_noise[i];
        }
        for k in 0..NF {
            n[Self::IF + k] = s.force_rate * s.force_rate;
            if with_accelerometer && s.sigma_acc.is_some() {
                n[Self::IB + k] = s.bias_rate * s.bias_rate;
            }
        }
        if s.estimate_thrust_scale {
            n[Self::IS] = s.thrust_scale_rate * s.thrust_scale_rate;
        }
        n
    }

    /// The process model and its Jacobians at (q, v) with input u (thrusts scaled by s) and force f.
    fn linearize(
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
            if spec.kind == crate::InputKind::Thrust {
                scaled[i] *= s;
            }
        }
        let (mut vd, mut m, mut dr_dq, mut dr_dv, mut j_ee, mut thrust) = (
            SVector::<f64, NV>::zeros(),
            SMatrix::<f64, NV, NV>::zeros(),
            SMatrix::<f64, NV, NV>::zeros(),
            SMatrix::<f64, NV, NV>::zeros(),
            SMatrix::<f64, NF, NV>::zeros(),
            SVector::<f64, NV>::zeros(),
        );
        G::function(FunctionId::FilterModel).call(
            work,
            [q.as_slice(), v.as_slice(), scaled.as_slice(), f.as_slice(), model.params().as_slice()],
            [
                vd.as_mut_slice(),
                m.as_mut_slice(),
                dr_dq.as_mut_slice(),
                dr_dv.as_mut_slice(),
                j_ee.as_mut_slice(),
                thrust.as_mut_slice(),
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
        Ok(Linearization {
            vd,
            f_vq: rhs.fixed_view::<NV, NV>(0, 0).transpose(),
            f_vv: rhs.fixed_view::<NV, NV>(NV, 0).transpose(),
            f_vf: rhs.fixed_view::<NF, NV>(2 * NV, 0).transpose(),
            f_vs: rhs.fixed_view::<1, NV>(2 * NV + NF, 0).transpose(),
            j_ee,
        })
    }

    /// The accelerometer's prediction R^T (p'' + g e_up) + b at the state,
    /// and its rows of H (NF x NX).
    fn accelerometer(
        &self,
        q: &SVector<f64, NQ>,
        bias: &SVector<f64, NF>,
        lin: &Linearization<NV, NF>,
    ) -> (SVector<f64, NF>, SMatrix<f64, NF, NX>) {
        let gravity = self.model.params().as_slice()[G::STRUCTURE.gravity];
        let mut world = SVector::<f64, NF>::from_fn(|k, _| lin.vd[k]);
        world[NF - 1] += gravity;
        let mut rows = SMatrix::<f64, NF, NX>::zeros();
        // R^T applied to the base-translation rows of the process Jacobian.
        let rotate = |r: &SMatrix<f64, NF, NF>, rows: &mut SMatrix<f64, NF, NX>| {
            for k in 0..NF {
                for j in 0..NV {
                    let (mut a, mut b) = (0.0, 0.0);
                    for l in 0..NF {
                        a += r[(l, k)] * lin.f_vq[(l, j)];
                        b += r[(l, k)] * lin.f_vv[(l, j)];
                    }
                    rows[(k, j)] = a;
                    rows[(k, Self::IV + j)] = b;
                }
                for j in 0..NF {
                    rows[(k, Self::IF + j)] = (0..NF).map(|l| r[(l, k)] * lin.f_vf[(l, j)]).sum();
                }
                rows[(k, Self::IS)] = (0..NF).map(|l| r[(l, k)] * lin.f_vs[l]).sum();
                rows[(k, Self::IB + k)] = 1.0;
            }
        };
        let r = crate::manifold::base_rotation::<G, NQ, NV, NU, NF>(q);
        rotate(&r, &mut rows);
        let body = r.transpose() * world;
        // The attitude error rotates the reading: d(R^T w)/d(dtheta) = [R^T w]x
        // in space, d/dtheta (R(theta)^T w) in the plane.
        match G::STRUCTURE.base {
            BaseKind::Spatial => {
                let a = Vector3::new(body[0], body[1], body[NF - 1]);
                let skew = Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0);
                for k in 0..NF.min(3) {
                    for j in 0..3 {
                        rows[(k, NF + j)] += skew[(k, j)];
                    }
                }
            }
            BaseKind::Planar => {
                // Planar: the angle is speed index NF (after x, y); R^T w turns by -theta.
                rows[(0, NF)] += body[1];
                rows[(1, NF)] -= body[0];
            }
        }
        (body + bias, rows)
    }

    fn estimate_of(&self, f: &SVector<f64, NF>, p: &SMatrix<f64, NX, NX>, j_ee: &SMatrix<f64, NF, NV>) -> Estimate<NF> {
        let (gram_values, _) = symmetric_eigen(j_ee * j_ee.transpose());
        let lambda_min = gram_values.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
        // A force direction is resolved when its posterior standard deviation
        // is within the model's stated force noise.
        let p_ff: SMatrix<f64, NF, NF> = p.fixed_view::<NF, NF>(Self::IF, Self::IF).into_owned();
        let (variances, _) = symmetric_eigen(p_ff);
        let limit = self.model.resolution().force_noise;
        let rank = variances.iter().filter(|&&var| var <= limit * limit).count();
        Estimate { force: *f, lambda_min, rank }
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
/// and identity on f, s and b. Explicit, so that P- = Phi P Phi^T is two
/// matrix products (nalgebra's, far faster than column-by-column solves).
fn transition<const NV: usize, const NF: usize, const NX: usize>(
    lin: &Linearization<NV, NF>,
    v: &SVector<f64, NV>,
    dt: f64,
    spatial: bool,
) -> SMatrix<f64, NX, NX> {
    // A^-1 is the identity but for a spatial base's attitude block: apply
    // that 3 x 3 block alone instead of NV x NV products.
    let a3_inv = if spatial {
        // The attitude error follows dtheta' = -w x dtheta + dw, w the body
        // rate at speed indices 3..6.
        let w = Vector3::new(v[3], v[4], v[5]) * dt;
        let a = Matrix3::new(1.0, -w[2], w[1], w[2], 1.0, -w[0], -w[1], w[0], 1.0);
        Some(a.try_inverse().unwrap_or_else(Matrix3::identity))
    } else {
        None
    };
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
    let (iv, i_f, is) = (NV, 2 * NV, 2 * NV + NF);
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
    phi
}

/// P- = Phi (P + Q) Phi^T (Q the diagonal process noise over the interval)
/// with Phi's rows for f, s and b the identity's: only
/// the q and v rows (NV each, fixed sizes) are multiplied, 36 % of the
/// work of two full products for spatial4; P- is symmetric by construction.
fn propagate_covariance<const NV: usize, const NX: usize>(
    phi: &SMatrix<f64, NX, NX>,
    p: &SMatrix<f64, NX, NX>,
    noise: &SVector<f64, NX>,
    out: &mut SMatrix<f64, NX, NX>,
) {
    // In the transposed forms, every inner loop runs down a column of
    // length NX (vectorised), none along the short NV side.
    let phi_q_t: SMatrix<f64, NX, NV> = phi.fixed_view::<NV, NX>(0, 0).transpose();
    let phi_v_t: SMatrix<f64, NX, NV> = phi.fixed_view::<NV, NX>(NV, 0).transpose();
    // (P + Q) Phi_x^T with Q diagonal: P's product plus Q_kk on row k.
    let mut t_q: SMatrix<f64, NX, NV> = p * phi_q_t;
    let mut t_v: SMatrix<f64, NX, NV> = p * phi_v_t;
    for i in 0..NV {
        for k in 0..NX {
            t_q[(k, i)] += noise[k] * phi_q_t[(k, i)];
            t_v[(k, i)] += noise[k] * phi_v_t[(k, i)];
        }
    }
    let p_qq: SMatrix<f64, NV, NV> = t_q.tr_mul(&phi_q_t);
    let p_qv: SMatrix<f64, NV, NV> = t_q.tr_mul(&phi_v_t);
    let p_vv: SMatrix<f64, NV, NV> = t_v.tr_mul(&phi_v_t);
    // The f, s, b block is P + Q there; their coupling to q and v is (P + Q) Phi_x^T.
    out.copy_from(p);
    for k in (2 * NV)..NX {
        out[(k, k)] += noise[k];
    }
    out.fixed_view_mut::<NX, NV>(0, 0).copy_from(&t_q);
    out.fixed_view_mut::<NX, NV>(0, NV).copy_from(&t_v);
    out.fixed_view_mut::<NV, NV>(0, 0).copy_from(&p_qq);
    out.fixed_view_mut::<NV, NV>(0, NV).copy_from(&p_qv);
    out.fixed_view_mut::<NV, NV>(NV, 0).copy_from(&p_qv.transpose());
    out.fixed_view_mut::<NV, NV>(NV, NV).copy_from(&p_vv);
    mirror_lower_columns::<NV, NX>(out);
}

/// Rows 0..2 NV of columns 2 NV.. from the columns 0..2 NV's lower part
/// (the f, s, b rows of Phi_x P, written as columns above).
fn mirror_lower_columns<const NV: usize, const NX: usize>(p: &mut SMatrix<f64, NX, NX>) {
    for j in (2 * NV)..NX {
        for i in 0..(2 * NV) {
            p[(i, j)] = p[(j, i)];
        }
    }
}

/// Solves L L^T X = B for every right-hand side at once, given B^T (one
/// right-hand side per row) and overwriting it with X^T: row i of X is a
/// column of X^T, so both substitutions are axpys down contiguous columns.
/// Several times faster than nalgebra's column-by-column `Cholesky::solve`
/// on 14 x 14 with 32 right-hand sides (spatial4's linearisation).
fn solve_transposed<const N: usize, const K: usize>(l: &SMatrix<f64, N, N>, xt: &mut SMatrix<f64, K, N>) {
    for i in 0..N {
        for j in 0..i {
            let (done, mut rest) = xt.columns_range_pair_mut(j, i);
            rest.column_mut(0).axpy(-l[(i, j)], &done.column(0), 1.0);
        }
        xt.column_mut(i).scale_mut(1.0 / l[(i, i)]);
    }
    for i in (0..N).rev() {
        for j in (i + 1)..N {
            let (mut target, source) = xt.columns_range_pair_mut(i, j);
            target.column_mut(0).axpy(-l[(j, i)], &source.column(0), 1.0);
        }
        xt.column_mut(i).scale_mut(1.0 / l[(i, i)]);
    }
}

/// LU factorisation with partial pivoting of a small fixed-size matrix.
/// nalgebra's `LU` needs dimension bounds that const generic code cannot
/// state (`ToTypenum`), so the 20 lines of Gaussian elimination are here.
/// The matrix is I - dt F's Schur complement: diagonally dominant for
/// small dt, never singular for a physical model (a zero pivot is left
/// unit, which an unphysical input would show as a non-finite covariance).
struct Lu<const N: usize> {
    lu: SMatrix<f64, N, N>,
    pivots: [usize; N],
}

impl<const N: usize> Lu<N> {
    fn new(mut a: SMatrix<f64, N, N>) -> Self {
        let mut pivots = [0; N];
        for k in 0..N {
            let mut best = k;
            for i in (k + 1)..N {
                if a[(i, k)].abs() > a[(best, k)].abs() {
                    best = i;
                }
            }
            pivots[k] = best;
            if best != k {
                a.swap_rows(k, best);
            }
            let pivot = a[(k, k)];
            if pivot == 0.0 {
                continue;
            }
            for i in (k + 1)..N {
                let l = a[(i, k)] / pivot;
                a[(i, k)] = l;
                for j in (k + 1)..N {
                    a[(i, j)] -= l * a[(k, j)];
                }
            }
        }
        Self { lu: a, pivots }
    }

    fn inverse(&self) -> SMatrix<f64, N, N> {
        let mut out = SMatrix::<f64, N, N>::identity();
        for j in 0..N {
            let column = self.solve(&out.column(j).into_owned());
            out.set_column(j, &column);
        }
        out
    }

    fn solve(&self, b: &SVector<f64, N>) -> SVector<f64, N> {
        let mut x = *b;
        for k in 0..N {
            x.swap_rows(k, self.pivots[k]);
        }
        for i in 0..N {
            for j in 0..i {
                x[i] -= self.lu[(i, j)] * x[j];
            }
        }
        for i in (0..N).rev() {
            for j in (i + 1)..N {
                x[i] -= self.lu[(i, j)] * x[j];
            }
            let d = self.lu[(i, i)];
            if d != 0.0 {
                x[i] /= d;
            }
        }
        x
    }
}

/// Scalar update of component i by residual `residual` (minus what earlier
/// channels already corrected) with noise variance r; returns the
/// normalised innovation squared.
fn unit_update<const NX: usize>(
    p: &mut SMatrix<f64, NX, NX>,
    dx: &mut SVector<f64, NX>,
    i: usize,
    residual: f64,
    r: f64,
) -> f64 {
    // Column i from the upper triangle (rows above i) and row i (right of it).
    let mut c = SVector::<f64, NX>::zeros();
    c.rows_mut(0, i + 1).copy_from(&p.column(i).rows(0, i + 1));
    for k in (i + 1)..NX {
        c[k] = p[(i, k)];
    }
    let s = c[i] + r;
    let innovation = residual - dx[i];
    *dx += c * (innovation / s);
    // P - c c^T / s: the Joseph form for H = e_i and the optimal gain; the
    // upper triangle only (mirrored later).
    for j in 0..NX {
        let cj = c[j] / s;
        p.column_mut(j).rows_mut(0, j + 1).axpy(-cj, &c.rows(0, j + 1), 1.0);
    }
    innovation * innovation / s
}

/// Copies the upper triangle onto the lower.
fn mirror_upper<const NX: usize>(p: &mut SMatrix<f64, NX, NX>) {
    for j in 0..NX {
        for i in (j + 1)..NX {
            p[(i, j)] = p[(j, i)];
        }
    }
}

/// Scalar update along a dense row h (the residual already net of the
/// earlier corrections) in the Joseph form.
fn dense_update<const NX: usize>(
    p: &mut SMatrix<f64, NX, NX>,
    dx: &mut SVector<f64, NX>,
    h: &SVector<f64, NX>,
    innovation: f64,
    r: f64,
) -> f64 {
    let ph = *p * h;
    let s = h.dot(&ph) + r;
    let k = ph / s;
    *dx += k * innovation;
    // (I - k h^T) P (I - k h^T)^T + r k k^T
    let mut lp = *p;
    lp.ger(-1.0, &k, &ph, 1.0); // (I - k h^T) P, P symmetric
    let lph = lp * h;
    lp.ger(-1.0, &lph, &k, 1.0); // ... (I - h k^T)
    lp.ger(r, &k, &k, 1.0);
    *p = lp;
    innovation * innovation / s
}

fn symmetrize<const NX: usize>(p: &mut SMatrix<f64, NX, NX>) {
    for i in 0..NX {
        for j in (i + 1)..NX {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
}

/// What a base accelerometer reads: the specific force at the base's
/// centre of mass in the body frame, R^T (p'' + g e_up) [m/s^2] (dim NF),
/// from the configuration and the speeds' rate v' (its first NF entries
/// are the base's world-frame acceleration).
pub fn specific_force<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    vd: &SVector<f64, NV>,
) -> SVector<f64, NF> {
    let gravity = model.params().as_slice()[G::STRUCTURE.gravity];
    let mut world = SVector::<f64, NF>::from_fn(|k, _| vd[k]);
    world[NF - 1] += gravity;
    crate::manifold::base_rotation::<G, NQ, NV, NU, NF>(q).transpose() * world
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
        0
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

    /// The offline Rauch-Tung-Striebel smoother over a whole log: the
    /// filter forward, then the smoothed state backward; one estimate per
    /// sample (`None` for the first). It allocates one NX x NX matrix per
    /// sample: it is meant for post-flight analysis, not the flight path.
    #[cfg(feature = "std")]
    fn smooth(
        model: Model<G, NQ, NV, NU, NF>,
        settings: KalmanSettings<NV>,
        samples: &[crate::SmootherSample<NQ, NV, NU, NF>],
    ) -> Result<std::vec::Vec<Option<Estimate<NF>>>, crate::SampleError>;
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

    #[cfg(feature = "std")]
    fn smooth(
        model: Model<G, NQ, NV, NU, NF>,
        settings: KalmanSettings<NV>,
        samples: &[crate::SmootherSample<NQ, NV, NU, NF>],
    ) -> Result<std::vec::Vec<Option<Estimate<NF>>>, crate::SampleError> {
        crate::smoother::smooth::<G, NQ, NV, NU, NF, NX>(model, settings, samples)
    }
}

#[cfg(feature = "std")]
impl<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    > KalmanEstimator<G, NQ, NV, NU, NF, NX>
{
    /// One filter step that also records what the smoother needs.
    pub(crate) fn step_recording(
        &mut self,
        sample: &crate::SmootherSample<NQ, NV, NU, NF>,
        record: &mut Option<Step<NQ, NV, NF, NX>>,
    ) -> Result<Option<Estimate<NF>>, Error> {
        self.step(sample.t, &sample.q, &sample.v, &sample.u, sample.acc.as_ref(), Some(record)).map(|e| e.copied())
    }

    /// The filtered (q, v, f, s, b) and the covariance after the last sample.
    #[allow(clippy::type_complexity)]
    pub(crate) fn filtered(
        &self,
    ) -> Option<((SVector<f64, NQ>, SVector<f64, NV>, SVector<f64, NF>, f64, SVector<f64, NF>), SMatrix<f64, NX, NX>)>
    {
        self.state.map(|s| ((s.q, s.v, s.f, s.s, s.b), s.p))
    }
}
