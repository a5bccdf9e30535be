//! The offline Rauch-Tung-Striebel smoother over the Kalman filter: for
//! post-flight analysis, where every sample of a log is known at once.
//!
//! Forward, the filter runs as on the flight path; a recorder keeps, per
//! sample, its prediction x-_k and the smoother gain of the sample before,
//! C_{k-1} = P+_{k-1} Phi^T (P-_k)^-1, formed as Phi^-1 - Q Phi^T (P-_k)^-1
//! (a Cholesky solve for the rows with process noise, no inverse).
//! Backward, from the last sample, x^s_k = x+_k (+) C_k (x^s_{k+1} (-) x-_{k+1}),
//! differences taken in the error state (the attitude as a rotation vector),
//! run as a linear recursion on the corrections (`Step::back`).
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
use super::linalg::{axpy, solve_four};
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

/// What the backward pass needs of one sample, but its gain (written by
/// the recorder where its owner keeps it): the filter's update there,
/// d = x+ (-) x-, and whether a force jump was detected over the interval
/// to it.
pub(super) struct Step<const NX: usize> {
    update: SVector<f64, NX>,
    jump: bool,
}

impl<const NX: usize> Step<NX> {
    /// The step of a sample the filter took: its prediction and jump as
    /// the recorder saw them, and its filtered state.
    pub(super) fn taken<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        (predicted, jump): (Nominal<NQ, NV, NF>, bool),
        filtered: &Nominal<NQ, NV, NF>,
    ) -> Self {
        Self { update: filtered.minus::<G, NU, NX>(&predicted), jump }
    }

    /// The backward step into the sample before this one, in the error
    /// state: with e_next = x^s (-) x+ the smoothed correction at this
    /// sample, the previous sample's is e = C (d + e_next), C that
    /// sample's smoother gain (`gain`, recorded with this step). That is
    /// x^s = x+ (+) C (x^s_next (-) x-) with x^s_next (-) x- taken as
    /// d + e_next: exact on the vector parts, and on a spatial attitude
    /// to first order in the corrections (a few milliradians at most),
    /// which the error-state smoother is itself; no manifold operation in
    /// the backward pass. At a detected jump it is a break, e = 0: the
    /// force after an impact says nothing of the force before it, and the
    /// process model, which holds the force over an interval, would put the
    /// interval's impulse at its start: into the free flight before the
    /// contact.
    pub(super) fn back<const NV: usize>(
        &self,
        gain: &SMatrix<f64, NX, NX>,
        next: &SVector<f64, NX>,
        spatial: bool,
    ) -> SVector<f64, NX> {
        if self.jump {
            return SVector::zeros();
        }
        correction::<NV, NX>(gain, &(self.update + next), spatial)
    }
}

/// C d for a gain from [`gain`], whose q rows are Phi^-1's, [A, -dt I, 0]
/// (A the identity but for a spatial base's attitude block): those rows
/// take two or five products each, the others a dense product down the
/// columns' lower parts (40 % fewer multiplications than C d on spatial4).
fn correction<const NV: usize, const NX: usize>(
    gain: &SMatrix<f64, NX, NX>,
    d: &SVector<f64, NX>,
    spatial: bool,
) -> SVector<f64, NX> {
    let mut c = SVector::<f64, NX>::zeros();
    let rest = &mut c.as_mut_slice()[NV..];
    // Four columns per pass over the accumulator, a quarter of its loads
    // and stores.
    let mut columns = gain.data.0.chunks_exact(4);
    let mut ds = d.as_slice().chunks_exact(4);
    for (four, dj) in (&mut columns).zip(&mut ds) {
        let (a, b, e, f) = (&four[0][NV..], &four[1][NV..], &four[2][NV..], &four[3][NV..]);
        for (r, y) in rest.iter_mut().enumerate() {
            *y += dj[0] * a[r] + dj[1] * b[r] + dj[2] * e[r] + dj[3] * f[r];
        }
    }
    for (column, &dj) in columns.remainder().iter().zip(ds.remainder()) {
        axpy(rest, dj, &column[NV..]);
    }
    for i in 0..NV {
        c[i] = gain[(i, i)] * d[i] + gain[(i, NV + i)] * d[NV + i];
    }
    if spatial {
        for i in 3..6 {
            c[i] = (3..6).map(|j| gain[(i, j)] * d[j]).sum::<f64>() + gain[(i, NV + i)] * d[NV + i];
        }
    }
    c
}

/// Records a prediction the filter makes (its state and whether the force
/// jumped) and writes its gain into `gain`.
pub(super) struct GainRecorder<'a, const NQ: usize, const NV: usize, const NF: usize, const NX: usize> {
    pub(super) gain: &'a mut SMatrix<f64, NX, NX>,
    pub(super) predicted: Option<(Nominal<NQ, NV, NF>, bool)>,
}

impl<const NQ: usize, const NV: usize, const NF: usize, const NX: usize> Recorder<NQ, NV, NF, NX>
    for GainRecorder<'_, NQ, NV, NF, NX>
{
    fn predicted(&mut self, t: f64, prediction: &Prediction<'_, NQ, NV, NF, NX>) -> Result<(), Error> {
        if !gain(prediction, self.gain) {
            return Err(Error::FilterDiverged { at: t });
        }
        self.predicted = Some((prediction.x, prediction.jump));
        Ok(())
    }
}

/// The smoother gain C = P+ Phi^T (P-)^-1 of a prediction, written into
/// `gain` (false when P- is not positive definite). P- = Phi (P+ + Q) Phi^T, Q the interval's
/// process noise (with a servo's block on the speeds), so
/// C = Phi^-1 - Q Phi^T (P-)^-1: Phi^-1 = I - dt F is at hand, and Q's
/// rows are zero but for the speeds, the force and the thrust scale (and
/// the bias with an accelerometer), so only those rows of Phi^T (P-)^-1
/// are solved for (18 of spatial4's 35 right-hand sides instead of P+
/// Phi^T's 35, and P+ is not needed).
pub(super) fn gain<const NQ: usize, const NV: usize, const NF: usize, const NX: usize>(
    prediction: &Prediction<'_, NQ, NV, NF, NX>,
    gain: &mut SMatrix<f64, NX, NX>,
) -> bool {
    let (phi, noise) = (&prediction.transition.phi, prediction.noise);
    // The rows with process noise, ascending (a servo's block: every speed).
    let mut rows = [0usize; NX];
    let mut m = 0;
    for i in NV..NX {
        if noise[i] != 0.0 || (prediction.servo.is_some() && i < 2 * NV) {
            rows[m] = i;
            m += 1;
        }
    }
    // States held fixed (the thrust scale when not estimated, the bias
    // without an accelerometer) have zero variance and no noise: a unit
    // there leaves their rows of the gain as Phi^-1's, which the backward
    // step multiplies by their zero difference.
    let mut definite = *prediction.covariance;
    for i in 0..NX {
        if definite[(i, i)] == 0.0 {
            definite[(i, i)] = 1.0;
        }
    }
    let Some(cholesky) = definite.cholesky() else {
        return false;
    };
    let l = cholesky.l_dirty();
    prediction.transition.inverse_into(prediction.lin, gain);
    // Four rows at a time: (P-)^-1 Phi e_i for each, then subtracted with
    // its noise from the gain's row i (a servo's block: from every speed's).
    for group in rows[..m].chunks(4) {
        let mut x = [[0.0; 4]; NX];
        for (c, entry) in x.iter_mut().enumerate() {
            for (k, &i) in group.iter().enumerate() {
                entry[k] = phi[(c, i)];
            }
        }
        solve_four(l, &mut x);
        for (column, solved) in gain.data.0.iter_mut().zip(&x) {
            for (k, &i) in group.iter().enumerate() {
                column[i] -= noise[i] * solved[k];
                if let Some(e) = prediction.servo.filter(|_| i < 2 * NV) {
                    for a in 0..NV {
                        column[NV + a] -= e[(a, i - NV)] * solved[k];
                    }
                }
            }
        }
    }
    true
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
        + core::mem::size_of::<Option<Step<NX>>>()
        + core::mem::size_of::<SMatrix<f64, NX, NX>>()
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
                core::mem::size_of::<Option<Step<NX>>>()
                    + core::mem::size_of::<SMatrix<f64, NX, NX>>()
                    + core::mem::size_of::<Option<(Nominal<NQ, NV, NF>, Estimate<NF>)>>()
                    + core::mem::size_of::<Option<SVector<f64, NX>>>(),
            ),
        },
    };
    let mut filtered: Vec<Option<(Nominal<NQ, NV, NF>, Estimate<NF>)>> = Vec::new();
    filtered.try_reserve_exact(n).map_err(too_large)?;
    let mut steps: Vec<Option<Step<NX>>> = Vec::new();
    steps.try_reserve_exact(n).map_err(too_large)?;
    // Each sample's gain written in place by the recorder.
    let mut gains: Vec<SMatrix<f64, NX, NX>> = Vec::new();
    gains.try_reserve_exact(n).map_err(too_large)?;
    for (index, sample) in samples.iter().enumerate() {
        gains.push(SMatrix::zeros());
        let mut recorder = GainRecorder { gain: &mut gains[index], predicted: None };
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
                recorder.predicted = None;
                None
            }
            Err(Error::TimeJump { .. }) => {
                filter.reset();
                recorder.predicted = None;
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
        let taken = match (estimate, filter.nominal()) {
            (Some(e), Some(x)) => Some((x, e)),
            _ => None,
        };
        steps.push(recorder.predicted.zip(taken).map(|(p, (x, _))| Step::taken::<G, NQ, NV, NU, NF>(p, &x)));
        filtered.push(taken);
    }

    // Backward, in the error state: the last filtered state is already
    // smoothed (its correction zero).
    let mut smoothed: Vec<Option<SVector<f64, NX>>> = Vec::new();
    smoothed.try_reserve_exact(n).map_err(too_large)?;
    smoothed.extend(filtered.iter().map(|f| f.map(|_| SVector::zeros())));
    for k in (0..n.saturating_sub(1)).rev() {
        let (Some(_), Some(next), Some(step)) = (filtered[k], smoothed[k + 1], steps[k + 1].as_ref()) else {
            continue;
        };
        smoothed[k] = Some(step.back::<NV>(&gains[k + 1], &next, G::QUATERNION.is_some()));
    }
    // The filter's conditioning and resolution, the smoothed force.
    let i_f = super::state::Layout::<NV, NF>::F;
    let mut out = Vec::new();
    out.try_reserve_exact(n).map_err(too_large)?;
    out.extend(filtered.iter().zip(&smoothed).map(|(f, s)| match (f, s) {
        (Some((x, e)), Some(c)) => Some(Estimate { force: x.f + c.fixed_rows::<NF>(i_f), ..*e }),
        _ => None,
    }));
    Ok(out)
}

#[cfg(test)]
mod tests {
    //! The gain formed as Phi^-1 - Q Phi^T (P-)^-1 against the textbook
    //! P+ Phi^T (P-)^-1 with a dense inverse, applied to a difference by
    //! the backward step's structured product: a noise row left out of the
    //! solved set, a q row of the gain that is not Phi^-1's (the attitude
    //! block), a servo block left out or put on the wrong rows,
    //! or a sign of dt F in Phi^-1 shows as a difference. A state held
    //! fixed (zero variance, no noise) is where the two differ by design:
    //! only its row and column, which the backward step multiplies by its
    //! zero difference, so the products with such a difference must agree.
    use super::*;
    use crate::kalman::process::{propagate_covariance, transition, uniform, Linearization};
    use crate::kalman::state::Layout;

    fn check<const NV: usize, const NF: usize, const NX: usize>(spatial: bool, servo: bool) {
        let mut uniform = uniform(3);
        let lin = Linearization::<NV, NF>::random(&mut uniform);
        let v = SVector::<f64, NV>::from_fn(|_, _| 3.0 * uniform());
        let dt = 1e-3;
        let transition = transition::<NV, NF, NX>(&lin, &v, dt, spatial);
        // The bias held fixed (no accelerometer): zero variance, no noise.
        let fixed = Layout::<NV, NF>::B;
        let root = SMatrix::<f64, NX, NX>::from_fn(|i, j| if i >= fixed || j >= fixed { 0.0 } else { uniform() });
        let prior = root * root.transpose() + SMatrix::from_fn(|i, j| if i == j && i < fixed { 1e-3 } else { 0.0 });
        let noise =
            SVector::<f64, NX>::from_fn(|i, _| if (NV..fixed).contains(&i) { 1e-2 * uniform().abs() } else { 0.0 });
        let e = servo.then(|| {
            let g = SMatrix::<f64, NV, 2>::from_fn(|_, _| uniform());
            g * g.transpose() * 1e-3
        });
        let mut with_servo = prior;
        if let Some(e) = e {
            let block = with_servo.fixed_view::<NV, NV>(NV, NV) + e;
            with_servo.fixed_view_mut::<NV, NV>(NV, NV).copy_from(&block);
        }
        let mut predicted = SMatrix::<f64, NX, NX>::zeros();
        propagate_covariance::<NV, NF, NX>(&transition, &with_servo, &noise, &mut predicted);
        let prediction = Prediction {
            x: Nominal {
                q: SVector::<f64, NV>::zeros(),
                v: SVector::zeros(),
                f: SVector::zeros(),
                s: 1.0,
                b: SVector::zeros(),
            },
            lin: &lin,
            transition: &transition,
            noise: &noise,
            servo: e.as_ref(),
            covariance: &predicted,
            jump: false,
        };
        let mut ours = SMatrix::<f64, NX, NX>::zeros();
        assert!(gain(&prediction, &mut ours));
        let mut definite = predicted;
        for i in fixed..NX {
            definite[(i, i)] = 1.0;
        }
        let textbook = prior * transition.phi.transpose() * definite.try_inverse().unwrap();
        for _ in 0..4 {
            let d = SVector::<f64, NX>::from_fn(|i, _| if i >= fixed { 0.0 } else { uniform() });
            let (a, b) = (correction::<NV, NX>(&ours, &d, spatial), textbook * d);
            let error = (a - b).abs().max() / b.abs().max();
            assert!(error < 1e-11, "spatial {spatial}, servo {servo}: relative error {error:e}");
        }
    }

    #[test]
    fn the_gain_is_p_phi_transposed_over_the_prediction() {
        check::<5, 2, 15>(false, false);
        check::<5, 2, 15>(false, true);
        check::<8, 3, 23>(true, false);
        check::<8, 3, 23>(true, true);
    }
}

#[cfg(test)]
mod backward_tests {
    //! The backward pass takes x^s (-) x- as d + e (d = x+ (-) x-, e =
    //! x^s (-) x+) instead of forming x^s = x+ (+) e on the manifold and
    //! differencing. That must be exact on a planar model and second order
    //! in the corrections on a spatial base's pose: a dropped or mis-signed
    //! term would show as an error of first order, which halving both
    //! corrections would only halve.
    use super::*;
    use crate::planar4::Planar4;
    use crate::spatial4::Spatial4;

    fn error<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
        const NX: usize,
    >(
        predicted: &Nominal<NQ, NV, NF>,
        h: f64,
    ) -> f64 {
        let d = SVector::<f64, NX>::from_fn(|i, _| h * (0.3 + 0.07 * i as f64) * if i % 2 == 0 { 1.0 } else { -1.0 });
        let e = SVector::<f64, NX>::from_fn(|i, _| h * (0.9 - 0.05 * i as f64));
        let filtered = predicted.plus::<G, NU, NX>(&d);
        let smoothed = filtered.plus::<G, NU, NX>(&e);
        let exact: SVector<f64, NX> = smoothed.minus::<G, NU, NX>(predicted);
        (exact - (filtered.minus::<G, NU, NX>(predicted) + e)).abs().max()
    }

    #[test]
    fn the_linear_backward_step_is_the_manifold_one_to_first_order() {
        // spatial4 at a tilted, turned attitude away from the origin.
        let mut q = SVector::<f64, 15>::zeros();
        q[0] = 3.0;
        q[1] = -2.0;
        q[2] = 1.5;
        let (w, x, y, z): (f64, f64, f64, f64) = (0.9, 0.2, -0.3, 0.25);
        let n = (w * w + x * x + y * y + z * z).sqrt();
        for (k, c) in [w, x, y, z].iter().enumerate() {
            q[3 + k] = c / n;
        }
        let spatial =
            Nominal::<15, 14, 3> { q, v: SVector::repeat(0.2), f: SVector::zeros(), s: 1.0, b: SVector::zeros() };
        let (coarse, fine) =
            (error::<Spatial4, 15, 14, 8, 3, 35>(&spatial, 2e-3), error::<Spatial4, 15, 14, 8, 3, 35>(&spatial, 1e-3));
        // Below h^2 (the corrections are up to 2.7 h), and not zero: the pose is coupled.
        assert!(coarse < 2e-3 * 2e-3 && coarse > 0.0, "{coarse:e}");
        let ratio = coarse / fine;
        assert!((3.5..4.5).contains(&ratio), "not second order: {coarse:e} then {fine:e} (ratio {ratio})");
        // planar4: vector states, exact but for rounding.
        let planar = Nominal::<7, 7, 2> {
            q: SVector::repeat(0.4),
            v: SVector::repeat(0.1),
            f: SVector::zeros(),
            s: 1.0,
            b: SVector::zeros(),
        };
        let planar_error = error::<Planar4, 7, 7, 4, 2, 19>(&planar, 2e-3);
        assert!(planar_error < 1e-15, "{planar_error:e}");
    }
}
