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

/// An interval longer than this many times the log's median is a gap,
/// which no window spans.
const GAP: f64 = 5.0;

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
    /// The log's samples it stands for.
    pub samples: usize,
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
    Window { intervals, f, samples: samples.len() }
}

/// Refuses times that do not increase and time windows that end before
/// they start.
fn check_times<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
    settings: &Settings,
) -> Result<(), String> {
    // (NaN is refused too: the comparisons are written to fail on it.)
    if let Some(w) = log.windows(2).find(|w| w[1].t.partial_cmp(&w[0].t) != Some(std::cmp::Ordering::Greater)) {
        return Err(format!("line {}: t = {} s does not follow t = {} s", w[1].line, w[1].t, w[0].t));
    }
    for &(t0, t1) in &settings.windows {
        if t0.partial_cmp(&t1) != Some(std::cmp::Ordering::Less) {
            return Err(format!("--window {t0}:{t1}: the start must come before the end"));
        }
    }
    Ok(())
}

/// k, the samples in `half_window` seconds at the log's typical interval
/// (the mean of those that are not gaps, a gap being more than [`GAP`]
/// times the median: a multi-rate log's instants are uneven, and the
/// kernel takes each one's own time), the median interval and the typical one.
fn half_width<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
    half_window: f64,
) -> (usize, f64, f64) {
    let mut sorted: Vec<f64> = log.windows(2).map(|w| w[1].t - w[0].t).collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    let regular: Vec<f64> = sorted.iter().copied().filter(|dt| *dt <= GAP * median).collect();
    let typical = regular.iter().sum::<f64>() / regular.len() as f64;
    (((half_window / typical).round() as usize).max(1), median, typical)
}

/// The fit's windows of `log`: consecutive, `2 k + 1` samples long (k
/// from [`Settings::half_window`] seconds and the log's typical interval),
/// inside one of the time windows given, spanning no gap.
pub fn windows<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
    settings: &Settings,
    force: &SVector<f64, NF>,
) -> Result<Vec<Window<NQ, NV, NU, NF>>, String> {
    check_times(log, settings)?;
    let (k, median, typical) = half_width(log, settings.half_window);
    let intervals: Vec<f64> = log.windows(2).map(|w| w[1].t - w[0].t).collect();
    let span = 2 * k;
    let inside =
        |a: f64, b: f64| settings.windows.is_empty() || settings.windows.iter().any(|&(t0, t1)| a >= t0 && b <= t1);
    let no_gap = |from: usize| intervals[from..from + span].iter().all(|dt| *dt <= GAP * median);
    let mut out = Vec::new();
    let mut start = 0;
    while start + span < log.len() {
        let samples = &log[start..=start + span];
        let (first, last) = (samples[0].t, samples[span].t);
        if inside(first, last) && last - first <= 1.5 * span as f64 * typical && no_gap(start) {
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
            span as f64 * typical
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

/// A quasi-static pose as a window: the static equations (v = 0, v' = 0)
/// averaged over its samples, each an interval of weight 1 / n whose two
/// ends are the sample itself.
fn pose<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    samples: &[LogSample<NQ, NV, NU, NF>],
    stride: usize,
    f: SVector<f64, NF>,
) -> Window<NQ, NV, NU, NF> {
    let used: Vec<_> = samples.iter().step_by(stride).collect();
    let weight = 1.0 / used.len() as f64;
    let intervals = used
        .iter()
        .map(|s| Interval { q: [s.q, s.q], v: [SVector::zeros(); 2], u: s.u, dv: SVector::zeros(), dt: weight })
        .collect();
    Window { intervals, f, samples: samples.len() }
}

/// The poses of a static arm calibration (see [`crate::StaticPoses`]):
/// every row of a table of poses, or each run of a log's samples inside
/// the time windows, spanning no gap and at least `2 k + 1` samples long,
/// over which every speed's mean over the sample's own `2 k + 1` samples
/// (k from [`Settings::half_window`]) stays within `max_speed`. Beyond
/// [`Settings::max_samples`] in all, every pose is thinned evenly.
pub fn poses<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
    settings: &Settings,
    poses: &crate::StaticPoses,
    force: &SVector<f64, NF>,
    min_poses: usize,
) -> Result<Vec<Window<NQ, NV, NU, NF>>, String> {
    let inside = |t: f64| settings.windows.is_empty() || settings.windows.iter().any(|&(t0, t1)| t >= t0 && t <= t1);
    let ranges: Vec<(usize, usize)> = if poses.rows_are_poses {
        (0..log.len()).filter(|&i| inside(log[i].t)).map(|i| (i, i + 1)).collect()
    } else {
        check_times(log, settings)?;
        let (k, median, _) = half_width(log, settings.half_window);
        // Each speed's running mean over 2k + 1 samples (prefix sums).
        let mut prefix = vec![SVector::<f64, NV>::zeros(); log.len() + 1];
        for (i, s) in log.iter().enumerate() {
            prefix[i + 1] = prefix[i] + s.v;
        }
        let still = |i: usize| {
            let (a, b) = (i.saturating_sub(k), (i + k + 1).min(log.len()));
            let mean = (prefix[b] - prefix[a]) / (b - a) as f64;
            i >= k && i + k < log.len() && mean.amax() <= poses.max_speed && inside(log[i].t)
        };
        let mut out = Vec::new();
        let mut start: Option<usize> = None;
        for i in 0..=log.len() {
            let joined = i < log.len() && still(i) && start.is_none_or(|_| log[i].t - log[i - 1].t <= GAP * median);
            match (start, joined) {
                (None, true) => start = Some(i),
                (Some(a), false) => {
                    if i - a > 2 * k {
                        out.push((a, i));
                    }
                    start = (i < log.len() && still(i)).then_some(i);
                }
                _ => {}
            }
        }
        out
    };
    let total: usize = ranges.iter().map(|(a, b)| b - a).sum();
    let stride = total.div_ceil(settings.max_samples.max(1)).max(1);
    let out: Vec<_> = ranges.iter().map(|&(a, b)| pose(&log[a..b], stride, *force)).collect();
    if out.len() < min_poses {
        return Err(format!(
            "{} quasi-static poses found (every speed's mean within {} over {} s, inside the time windows); at \
             least {min_poses} are needed: hold more poses, each under its own tensions, or raise --static-speed",
            out.len(),
            poses.max_speed,
            2.0 * settings.half_window
        ));
    }
    Ok(out)
}
