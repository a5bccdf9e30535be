//! The offline Rauch-Tung-Striebel smoother over the Kalman filter: for
//! post-flight analysis, where every sample of a log is known at once.
//!
//! Forward, the filter runs as on the flight path and records, per sample,
//! its prediction x-_k and the smoother gain of the sample before,
//! C_{k-1} = P+_{k-1} Phi^T (P-_k)^-1 (a Cholesky solve, no inverse).
//! Backward, from the last sample, x^s_k = x+_k (+) C_k (x^s_{k+1} (-) x-_{k+1}),
//! differences taken in the error state (the attitude as a rotation vector).
//! The smoothed force at a sample uses the samples after it too: no lag at
//! contact onset. Memory: one NX x NX matrix per sample (29 MB for 10,000
//! planar4 samples, 98 MB for spatial4), so it allocates, and it is not
//! meant for the flight path. Where the filter diverges it restarts, and
//! the backward pass does not smooth across that break.

use std::vec::Vec;

use nalgebra::SVector;

use crate::kalman::{KalmanEstimator, KalmanSettings, Step};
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

type Nominal<const NQ: usize, const NV: usize, const NF: usize> =
    (SVector<f64, NQ>, SVector<f64, NV>, SVector<f64, NF>, f64, SVector<f64, NF>);

/// See the module documentation; reached through `KalmanFilter::smooth`.
pub(crate) fn smooth<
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
    let mut filter = KalmanEstimator::<G, NQ, NV, NU, NF, NX>::new(model, settings)
        .map_err(|error| SampleError { sample: 0, error })?;
    let n = samples.len();
    let mut filtered: Vec<Option<(Nominal<NQ, NV, NF>, Estimate<NF>)>> = Vec::with_capacity(n);
    let mut steps: Vec<Option<Step<NQ, NV, NF, NX>>> = Vec::with_capacity(n);
    for (index, sample) in samples.iter().enumerate() {
        let mut step = None;
        let estimate = match filter.step_recording(sample, &mut step) {
            Ok(e) => e,
            // A divergence restarts the filter there; the backward pass
            // does not smooth across the break.
            Err(Error::FilterDiverged { .. }) => {
                filter.reset();
                step = None;
                None
            }
            Err(error) => return Err(SampleError { sample: index, error }),
        };
        steps.push(step);
        filtered.push(match (estimate, filter.filtered()) {
            (Some(e), Some((x, _))) => Some((x, e)),
            _ => None,
        });
    }

    // Backward: the last filtered state is already smoothed.
    let mut smoothed: Vec<Option<Nominal<NQ, NV, NF>>> = filtered.iter().map(|f| f.map(|(x, _)| x)).collect();
    for k in (0..n.saturating_sub(1)).rev() {
        let (Some(xf), Some(next), Some(step)) = (filtered[k].map(|f| f.0), smoothed[k + 1], steps[k + 1].as_ref())
        else {
            continue;
        };
        let predicted = &step.predicted;
        let mut d = SVector::<f64, NX>::zeros();
        let dq = crate::manifold::difference::<G, NQ, NV, NU, NF>(&predicted.0, &next.0);
        d.fixed_rows_mut::<NV>(0).copy_from(&dq);
        d.fixed_rows_mut::<NV>(NV).copy_from(&(next.1 - predicted.1));
        d.fixed_rows_mut::<NF>(2 * NV).copy_from(&(next.2 - predicted.2));
        d[2 * NV + NF] = next.3 - predicted.3;
        d.fixed_rows_mut::<NF>(2 * NV + NF + 1).copy_from(&(next.4 - predicted.4));
        let c = step.gain * d;
        let q = crate::manifold::integrate::<G, NQ, NV, NU, NF>(&xf.0, &c.fixed_rows::<NV>(0).into_owned(), 1.0);
        smoothed[k] = Some((
            q,
            xf.1 + c.fixed_rows::<NV>(NV),
            xf.2 + c.fixed_rows::<NF>(2 * NV),
            xf.3 + c[2 * NV + NF],
            xf.4 + c.fixed_rows::<NF>(2 * NV + NF + 1),
        ));
    }
    // The filter's conditioning and resolution, the smoothed force.
    Ok(filtered
        .iter()
        .zip(&smoothed)
        .map(|(f, s)| match (f, s) {
            (Some((_, e)), Some(x)) => Some(Estimate { force: x.2, ..*e }),
            _ => None,
        })
        .collect())
}
