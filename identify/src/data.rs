//! The fit's data: the log cut into windows of `2 k + 1` samples, each a
//! kernel-weighted, integrated form of the equations of motion.
//!
//! The least-squares slope of v over a window, `sum_j c_j v_j` with
//! `c_j = (t_j - t_mean) / sum (t - t_mean)^2`, is by parts
//! `sum_m W_m (v_{m+1} - v_m)` with `W_m = sum_{j > m} c_j` (positive, a
//! parabola over the window, `sum_m W_m dt_m = 1`): v' averaged with the
//! weights `W_m dt_m`. Weighting the equations of motion of every interval
//! the same way gives one equation per window,
//!
//! ```text
//! sum_m W_m [ M_m (v_{m+1} - v_m) - dt_m (h_m + J_m^T f) ] = 0
//! ```
//!
//! with each interval's M, h and J_EE the trapezoid's average of their
//! values at its two ends, both with the interval's own input u_m (held
//! from its sample on). It holds to second order in the interval whatever
//! the window's length: the input may jump at every sample and the
//! attitude turn within the window. (With the interval's start alone the
//! arm's joint rows, whose damping acts in tens of microseconds, biased a
//! joint stiffness by 1.5 %.) The
//! speed differences' noise is averaged by the kernel (its standard
//! deviation falls as the window's length to the power 1.5), which keeps
//! the mass-like parameters, whose regressors are those differences, from
//! the attenuation a noisy regressor causes.

use estimator::nalgebra::SVector;
use flightlog::csv_log::LogSample;

use crate::Settings;

/// The fewest windows a fit accepts.
pub const MIN_WINDOWS: usize = 10;

/// One interval of a window.
#[derive(Clone, Copy, Debug)]
pub struct Interval<const NQ: usize, const NV: usize, const NU: usize> {
    /// The state at the interval's two ends.
    pub q: [SVector<f64, NQ>; 2],
    /// Speeds there.
    pub v: [SVector<f64, NV>; 2],
    /// The input held over the interval.
    pub u: SVector<f64, NU>,
    /// `W_m (v_{m+1} - v_m)`.
    pub dv: SVector<f64, NV>,
    /// `W_m dt_m`.
    pub dt: f64,
}

/// One window: its intervals and the contact force in it.
#[derive(Clone, Debug)]
pub struct Window<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// The kernel-weighted intervals.
    pub intervals: Vec<Interval<NQ, NV, NU>>,
    /// The contact force [N].
    pub f: SVector<f64, NF>,
}

/// A window of samples as kernel-weighted intervals.
fn window<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    samples: &[LogSample<NQ, NV, NU, NF>],
    f: SVector<f64, NF>,
) -> Window<NQ, NV, NU, NF> {
    let n = samples.len() as f64;
    let t_mean = samples.iter().map(|s| s.t).sum::<f64>() / n;
    let den: f64 = samples.iter().map(|s| (s.t - t_mean) * (s.t - t_mean)).sum();
    let mut tail: f64 = samples.iter().map(|s| (s.t - t_mean) / den).sum();
    let mut intervals = Vec::with_capacity(samples.len() - 1);
    for pair in samples.windows(2) {
        tail -= (pair[0].t - t_mean) / den;
        let (s, next) = (&pair[0], &pair[1]);
        intervals.push(Interval {
            q: [s.q, next.q],
            v: [s.v, next.v],
            u: s.u,
            dv: (next.v - s.v) * tail,
            dt: tail * (next.t - s.t),
        });
    }
    Window { intervals, f }
}

/// The fit's windows of `log`: consecutive, `2 k + 1` samples long (k
/// from [`Settings::half_window`] seconds and the log's median interval),
/// inside one of the time windows given, spanning no gap.
pub fn windows<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
    settings: &Settings,
    force: &SVector<f64, NF>,
) -> Result<Vec<Window<NQ, NV, NU, NF>>, String> {
    // (NaN is refused too: the comparisons are written to fail on it.)
    if let Some(w) = log.windows(2).find(|w| w[1].t.partial_cmp(&w[0].t) != Some(std::cmp::Ordering::Greater)) {
        return Err(format!("line {}: t = {} s does not follow t = {} s", w[1].line, w[1].t, w[0].t));
    }
    for &(t0, t1) in &settings.windows {
        if t0.partial_cmp(&t1) != Some(std::cmp::Ordering::Less) {
            return Err(format!("--window {t0}:{t1}: the start must come before the end"));
        }
    }
    let mut intervals: Vec<f64> = log.windows(2).map(|w| w[1].t - w[0].t).collect();
    intervals.sort_by(f64::total_cmp);
    let median = intervals.get(intervals.len() / 2).copied().unwrap_or(f64::NAN);
    let k = ((settings.half_window / median).round() as usize).max(1);
    let span = 2 * k;
    let inside =
        |a: f64, b: f64| settings.windows.is_empty() || settings.windows.iter().any(|&(t0, t1)| a >= t0 && b <= t1);
    let mut out = Vec::new();
    let mut start = 0;
    while start + span < log.len() {
        let samples = &log[start..=start + span];
        let (first, last) = (samples[0].t, samples[span].t);
        if inside(first, last) && last - first <= 1.5 * span as f64 * median {
            out.push(window(samples, *force));
            // The next window starts after this one's last sample: no
            // sample's noise in two windows.
            start += span + 1;
        } else {
            start += 1;
        }
    }
    if out.len() < MIN_WINDOWS {
        return Err(format!(
            "{} windows of {} samples ({} s) fit inside the time windows given with no gap; at least {MIN_WINDOWS} \
             are needed (a longer log, wider --window ranges)",
            out.len(),
            span + 1,
            span as f64 * median
        ));
    }
    // At most max_samples intervals, the windows evenly spread.
    let keep = (settings.max_samples / span).max(MIN_WINDOWS);
    if out.len() > keep {
        let step = out.len() as f64 / keep as f64;
        out = (0..keep).map(|i| out[(i as f64 * step) as usize].clone()).collect();
    }
    Ok(out)
}
