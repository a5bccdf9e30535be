//! The offline Rauch-Tung-Striebel smoother over the Kalman filter: for
//! post-flight analysis, where every sample of a log is known at once.
//!
//! Forward, the filter runs as on the flight path; a recorder keeps, per
//! sample, its prediction x-_k and the smoother gain of the sample before,
//! C_{k-1} = P+_{k-1} Phi^T (P-_k)^-1 (a Cholesky solve, no inverse).
//! Backward, from the last sample, x^s_k = x+_k (+) C_k (x^s_{k+1} (-) x-_{k+1}),
//! differences taken in the error state (the attitude as a rotation vector).
//! The smoothed force at a sample uses the samples after it too: no lag at
//! contact onset. Memory: one NX x NX matrix per sample (29 MB for 10,000
//! planar4 samples, 98 MB for spatial4), so it allocates, and it is not
//! meant for the flight path; it is reserved up front and refused with
//! [`Error::TooLarge`] when it cannot be had (never an abort). Where the
//! filter diverges, or the clock jumps, it restarts, and the backward pass
//! does not smooth across that break.
//!
//! **Impacts.** Where the filter detects a force jump (the innovations of
//! the arm's channels far outside their covariance after a calm stretch,
//! `KalmanSettings::jump_nis`), the backward pass breaks too: the force
//! before an impact is the filter's, never pulled towards the force after
//! it. Between breaks the force is walked at [`SMOOTHER_FORCE_RATE_RATIO`]
//! of the filter's rate. The same backward step serves the fixed-lag
//! smoother (`fixed_lag.rs`).

use std::vec::Vec;

use nalgebra::{SMatrix, SVector};

use super::fixed_lag::{FixedLag, FixedLagSmoother};
use super::linalg::solve_transposed;
use super::state::Nominal;
use super::{KalmanEstimator, KalmanFilter, KalmanSettings, Prediction, Recorder};
use crate::{Error, Estimate, GeneratedModel, Model};

/// One sample of a log for the smoother: time [s], measured q and v, the
/// input applied from t on, and the accelerometer's specific force in the
/// body frame [m/s^2] when there is one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmootherSample<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// Time [s].
    pub t: f64,
    /// Measured configuration.
    pub q: SVector<f64, NQ>,
    /// Measured speeds.
    pub v: SVector<f64, NV>,
    /// The input applied from t until the next sample.
    pub u: SVector<f64, NU>,
    /// The accelerometer's reading, if any.
    pub acc: Option<SVector<f64, NF>>,
}

/// A sample the smoother could not take: its index in the log and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleError {
    /// Index of the sample in the slice given to the smoother.
    pub sample: usize,
    /// What went wrong.
    pub error: Error,
}

impl std::fmt::Display for SampleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "sample {}: {}", self.sample, self.error)
    }
}

impl std::error::Error for SampleError {}

/// The smoother walks the force at this fraction of the filter's
/// `force_rate`. The filter's rate buys a short lag at contact onset; the
/// smoother has no lag there (it breaks at a detected jump and sees the
/// samples after it), so a slower walk averages more noise where the force
/// is steady. Chosen on the planar and 3-D wall studies at realistic noise
/// (`docs/estimators.md`): a quarter halves the steady error again but
/// settles 6x slower after the impact.
pub const SMOOTHER_FORCE_RATE_RATIO: f64 = 0.5;

/// The filter settings a smoother's forward pass runs with: `settings`
/// with the force walked at [`SMOOTHER_FORCE_RATE_RATIO`] of its rate.
pub(crate) fn smoother_settings<const NV: usize>(settings: KalmanSettings<NV>) -> KalmanSettings<NV> {
    KalmanSettings { force_rate: settings.force_rate * SMOOTHER_FORCE_RATE_RATIO, ..settings }
}

/// What the backward pass needs of one forward step.
pub(super) struct Step<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> {
    /// The prediction to this sample, before its update.
    predicted: Nominal<NQ, NV, NF>,
    /// The smoother gain C = P+_prev Phi^T (P-)^-1 of the previous sample.
    gain: SMatrix<f64, NX, NX>,
    /// The filter detected a force jump over the interval to this sample.
    jump: bool,
}

impl<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> Step<NQ, NV, NF, NX> {
    /// The backward step into the sample before this one: its filtered
    /// state `filtered` corrected by the smoothed state `next` at this
    /// sample, x^s = x+ (+) C (x^s_next (-) x-). At a detected jump it is
    /// a break: the filtered state as it is. The force after an impact
    /// says nothing of the force before it, and the process model, which
    /// holds the force over an interval, would put the interval's impulse
    /// at its start: into the free flight before the contact.
    pub(super) fn back<G: GeneratedModel<NQ, NV, NU, NF>, const NU: usize>(
        &self,
        filtered: &Nominal<NQ, NV, NF>,
        next: &Nominal<NQ, NV, NF>,
    ) -> Nominal<NQ, NV, NF> {
        if self.jump {
            return *filtered;
        }
        let d: SVector<f64, NX> = next.minus::<G, NU, NX>(&self.predicted);
        // Into a vector of its own: `self.gain * d` would copy the gain (9.8
        // kB for spatial4) at every backward step.
        let mut correction = SVector::<f64, NX>::zeros();
        self.gain.mul_to(&d, &mut correction);
        filtered.plus::<G, NU, NX>(&correction)
    }
}

/// Records the gain of every prediction the filter makes.
pub(super) struct GainRecorder<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> {
    pub(super) step: Option<Step<NQ, NV, NF, NX>>,
}

impl<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> Recorder<NQ, NV, NF, NX>
    for GainRecorder<NQ, NV, NF, NX>
{
    fn predicted(&mut self, t: f64, prediction: &Prediction<'_, NQ, NV, NF, NX>) -> Result<(), Error> {
        // C^T = (P-)^-1 (Phi P+), so C is the transposed solve of
        // (Phi P+)^T = P+ Phi^T.
        let mut gain = prediction.transition.p_phi_transposed::<NV, NF>(prediction.prior);
        // States held fixed (the thrust scale when not estimated, the bias
        // without an accelerometer) have zero variance: their rows of the
        // gain are zero, so solve with a unit there.
        let mut definite = *prediction.covariance;
        for i in 0..NX {
            if definite[(i, i)] == 0.0 {
                definite[(i, i)] = 1.0;
            }
        }
        match definite.cholesky() {
            Some(c) => solve_transposed(&c.l(), &mut gain),
            None => return Err(Error::FilterDiverged { at: t }),
        }
        self.step = Some(Step { predicted: prediction.x, gain, jump: prediction.jump });
        Ok(())
    }
}

/// The offline smoother of a model's Kalman filter (std only): what
/// generic code reaches through `G::Kalman`.
pub trait KalmanSmoother<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>: KalmanFilter<G, NQ, NV, NU, NF>
{
    /// The memory the smoother holds per sample [bytes]: the sample, the
    /// gain and prediction it records, the filtered and smoothed states and
    /// the estimate (the covariance-sized gain dominates: 9.8 kB for
    /// spatial4, 1.8 kB for planar4).
    const BYTES_PER_SAMPLE: usize;

    /// The fixed-lag smoother of the same filter (`FixedLagSmoother` at
    /// the model's error-state dimension).
    type FixedLag: FixedLag<G, NQ, NV, NU, NF>;

    /// The offline Rauch-Tung-Striebel smoother over a whole log: the
    /// filter forward, then the smoothed state backward; one estimate per
    /// sample (`None` for the first). It allocates one NX x NX matrix per
    /// sample: it is meant for post-flight analysis, not the flight path.
    fn smooth(
        model: Model<G, NQ, NV, NU, NF>,
        settings: KalmanSettings<NV>,
        samples: &[SmootherSample<NQ, NV, NU, NF>],
    ) -> Result<Vec<Option<Estimate<NF>>>, SampleError>;
}

impl<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    > KalmanSmoother<G, NQ, NV, NU, NF> for KalmanEstimator<G, NQ, NV, NU, NF, NX>
{
    const BYTES_PER_SAMPLE: usize = core::mem::size_of::<SmootherSample<NQ, NV, NU, NF>>()
        + core::mem::size_of::<Option<Step<NQ, NV, NF, NX>>>()
        + core::mem::size_of::<Option<(Nominal<NQ, NV, NF>, Estimate<NF>)>>()
        + core::mem::size_of::<Option<Nominal<NQ, NV, NF>>>()
        + core::mem::size_of::<Option<Estimate<NF>>>();

    type FixedLag = FixedLagSmoother<G, NQ, NV, NU, NF, NX>;

    fn smooth(
        model: Model<G, NQ, NV, NU, NF>,
        settings: KalmanSettings<NV>,
        samples: &[SmootherSample<NQ, NV, NU, NF>],
    ) -> Result<Vec<Option<Estimate<NF>>>, SampleError> {
        smooth::<G, NQ, NV, NU, NF, NX>(model, settings, samples)
    }
}

/// See the module documentation.
fn smooth<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
    const NX: usize,
>(
    model: Model<G, NQ, NV, NU, NF>,
    settings: KalmanSettings<NV>,
    samples: &[SmootherSample<NQ, NV, NU, NF>],
) -> Result<Vec<Option<Estimate<NF>>>, SampleError> {
    let mut filter = KalmanEstimator::<G, NQ, NV, NU, NF, NX>::new(model, smoother_settings(settings))
        .map_err(|error| SampleError { sample: 0, error })?;
    let n = samples.len();
    // Reserved up front, or refused with the size it needed: never an abort.
    let too_large = |_| SampleError {
        sample: n,
        error: Error::TooLarge {
            what: "the smoother's memory",
            bytes: n.saturating_mul(
                core::mem::size_of::<Option<Step<NQ, NV, NF, NX>>>()
                    + 2 * core::mem::size_of::<Option<(Nominal<NQ, NV, NF>, Estimate<NF>)>>(),
            ),
        },
    };
    let mut filtered: Vec<Option<(Nominal<NQ, NV, NF>, Estimate<NF>)>> = Vec::new();
    filtered.try_reserve_exact(n).map_err(too_large)?;
    let mut steps: Vec<Option<Step<NQ, NV, NF, NX>>> = Vec::new();
    steps.try_reserve_exact(n).map_err(too_large)?;
    for (index, sample) in samples.iter().enumerate() {
        let mut recorder = GainRecorder { step: None };
        let estimate = match filter.step(
            sample.t,
            &sample.q,
            &sample.v,
            &sample.u,
            sample.acc.as_ref(),
            &super::Fresh::all(sample.acc.is_some()),
            &mut recorder,
        ) {
            Ok(e) => e.copied(),
            // A divergence restarts the filter there, and so does a jump of
            // the clock (a pause of the log): a new segment starts at this
            // sample; the backward pass does not smooth across the break.
            Err(Error::FilterDiverged { .. }) => {
                filter.reset();
                recorder.step = None;
                None
            }
            Err(Error::TimeJump { .. }) => {
                filter.reset();
                recorder.step = None;
                filter
                    .step(
                        sample.t,
                        &sample.q,
                        &sample.v,
                        &sample.u,
                        sample.acc.as_ref(),
                        &super::Fresh::all(sample.acc.is_some()),
                        &mut recorder,
                    )
                    .map_err(|error| SampleError { sample: index, error })?;
                None
            }
            Err(error) => return Err(SampleError { sample: index, error }),
        };
        steps.push(recorder.step);
        filtered.push(match (estimate, filter.nominal()) {
            (Some(e), Some(x)) => Some((x, e)),
            _ => None,
        });
    }

    // Backward: the last filtered state is already smoothed.
    let mut smoothed: Vec<Option<Nominal<NQ, NV, NF>>> = Vec::new();
    smoothed.try_reserve_exact(n).map_err(too_large)?;
    smoothed.extend(filtered.iter().map(|f| f.map(|(x, _)| x)));
    for k in (0..n.saturating_sub(1)).rev() {
        let (Some(xf), Some(next), Some(step)) = (filtered[k].map(|f| f.0), smoothed[k + 1], steps[k + 1].as_ref())
        else {
            continue;
        };
        smoothed[k] = Some(step.back::<G, NU>(&xf, &next));
    }
    // The filter's conditioning and resolution, the smoothed force.
    let mut out = Vec::new();
    out.try_reserve_exact(n).map_err(too_large)?;
    out.extend(filtered.iter().zip(&smoothed).map(|(f, s)| match (f, s) {
        (Some((_, e)), Some(x)) => Some(Estimate { force: x.f, ..*e }),
        _ => None,
    }));
    Ok(out)
}
