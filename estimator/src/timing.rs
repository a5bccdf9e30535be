//! Sample timing from real logs jitters. The finite-difference estimators
//! divide a speed difference by the sample interval, so an interval far
//! shorter than usual amplifies the speeds' noise by median / dt into a
//! huge acceleration, and one far longer (a dropped stretch of log) pairs
//! two samples that say little about each other.
//!
//! The monitor keeps the median of the last [`WINDOW`] accepted intervals:
//! * dt < median / [`SHORT_INTERVAL_FACTOR`]: the sample is rejected with
//!   `Error::IrregularInterval { dt, median }` and the estimator is left as
//!   it was, so the next sample is differenced against the last accepted
//!   one over a normal interval;
//! * dt > [`GAP_FACTOR`] x median: a gap; differencing restarts at this
//!   sample (no estimate for it, as for a first sample), and the estimator
//!   counts the restart;
//! * [`MIN_HISTORY`] samples in a row arriving faster than median /
//!   [`SHORT_INTERVAL_FACTOR`] after the one before them (taken or not):
//!   the sample rate really changed (a log that switches from 10 Hz to
//!   1 kHz); differencing restarts at the last of them and the monitor
//!   learns the new rate, instead of refusing most samples from then on.
//!
//! Until [`MIN_HISTORY`] intervals are known every positive interval is
//! accepted. Factors of 4 leave ordinary flight-controller jitter (a 1 kHz
//! loop logging at 0.7 to 1.5 ms) untouched.
//!
//! Every sample-by-sample estimator also keeps a [`Clock`], so that one
//! absurd time stamp cannot wedge it: a sample whose time does not follow
//! the last accepted one by an interval in (0, `max_interval`] (the
//! plausibility bound, 1 s by default) is refused (`TimeNotIncreasing` or
//! `TimeJump`). When it lies further than `max_interval` from the last
//! accepted time, either way, its time is remembered: if the next sample
//! follows the remembered time by a plausible interval, the clock really
//! jumped (a pause in the log, a reboot that reset it) and the estimator
//! restarts at that sample; if it follows the last accepted time, the
//! refused one was an outlier and nothing changed. A sample slightly out
//! of order (within `max_interval` before the last) is refused and
//! forgotten.

pub use crate::limits::{
    GAP_FACTOR, INTERVAL_WINDOW as WINDOW, MIN_INTERVAL_HISTORY as MIN_HISTORY, SHORT_INTERVAL_FACTOR,
};
/// The median is recomputed after this many accepted intervals (it moves
/// slowly; sorting 15 numbers on every sample would cost more than the
/// estimate's bookkeeping).
const REFRESH: usize = 4;

/// What a sample's time means to an estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tick {
    /// The first sample (or the first after a reset).
    First,
    /// The next sample, dt after the last accepted one.
    Next(f64),
    /// The clock jumped: the sample follows a refused one; restart here.
    Restart,
}

/// The last accepted sample time and the last refused one; see the module
/// documentation. Every estimator keeps one; a reader that screens a log
/// for an offline pass keeps one to judge times the same way.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clock {
    last: Option<f64>,
    refused: Option<f64>,
}

impl Clock {
    /// How finite time `t` follows the samples so far, or why it is
    /// refused. Changes nothing: the caller calls [`Clock::accept`] once
    /// the sample is taken, [`Clock::refuse`] with the error returned here.
    pub fn judge(&self, t: f64, max_interval: f64) -> Result<Tick, crate::Error> {
        let Some(last) = self.last else { return Ok(Tick::First) };
        let dt = t - last;
        if dt > 0.0 && dt <= max_interval {
            return Ok(Tick::Next(dt));
        }
        if let Some(refused) = self.refused {
            let since = t - refused;
            if since > 0.0 && since <= max_interval {
                return Ok(Tick::Restart);
            }
        }
        if dt > 0.0 {
            Err(crate::Error::TimeJump { previous: last, current: t, limit: max_interval })
        } else {
            Err(crate::Error::TimeNotIncreasing { previous: last, current: t })
        }
    }

    /// Remembers a time [`Clock::judge`] refused, when it lies further
    /// than `max_interval` from the last accepted one (a jump or a reset,
    /// not a sample slightly out of order).
    pub fn refuse(&mut self, t: f64, max_interval: f64) {
        if let Some(last) = self.last {
            if (t - last).abs() > max_interval {
                self.refused = Some(t);
            }
        }
    }

    /// Takes the sample at `t`.
    pub fn accept(&mut self, t: f64) {
        *self = Self { last: Some(t), refused: None };
    }

    /// Forgets every time.
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// How an interval compares with the recent ones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Interval {
    /// Use it.
    Normal,
    /// Far too short: skip the sample.
    Short { median: f64 },
    /// Far too long: restart at the sample.
    Gap,
}

/// The recent sample intervals; allocation-free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct IntervalMonitor {
    recent: [f64; WINDOW],
    len: usize,
    next: usize,
    since_refresh: usize,
    median: f64,
    /// Samples in a row that arrived a short interval after the one before.
    shorts: usize,
}

impl Default for IntervalMonitor {
    fn default() -> Self {
        Self { recent: [0.0; WINDOW], len: 0, next: 0, since_refresh: 0, median: f64::NAN, shorts: 0 }
    }
}

impl IntervalMonitor {
    pub(crate) fn classify(&self, dt: f64) -> Interval {
        if self.len < MIN_HISTORY {
            return Interval::Normal;
        }
        if dt * SHORT_INTERVAL_FACTOR < self.median {
            Interval::Short { median: self.median }
        } else if dt > GAP_FACTOR * self.median {
            Interval::Gap
        } else {
            Interval::Normal
        }
    }

    /// Counts a sample that arrived `arrival` after the one before it
    /// (taken or not); true when [`MIN_HISTORY`] in a row arrived under
    /// median / [`SHORT_INTERVAL_FACTOR`]: the rate has changed, and the
    /// caller restarts.
    pub(crate) fn rate_changed(&mut self, arrival: f64) -> bool {
        if self.len >= MIN_HISTORY && arrival * SHORT_INTERVAL_FACTOR < self.median {
            self.shorts += 1;
        } else {
            self.shorts = 0;
        }
        self.shorts >= MIN_HISTORY
    }

    /// Records an accepted interval.
    pub(crate) fn accept(&mut self, dt: f64) {
        self.recent[self.next] = dt;
        self.next = (self.next + 1) % WINDOW;
        self.len = (self.len + 1).min(WINDOW);
        self.since_refresh += 1;
        if self.len <= MIN_HISTORY || self.since_refresh >= REFRESH {
            self.since_refresh = 0;
            self.median = median(&self.recent[..self.len]);
        }
    }

    /// Forgets every interval.
    pub(crate) fn clear(&mut self) {
        *self = Self::default();
    }
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = [0.0; WINDOW];
    let sorted = &mut sorted[..values.len()];
    sorted.copy_from_slice(values);
    // Insertion sort: at most 15 finite positive numbers.
    for i in 1..sorted.len() {
        let mut j = i;
        while j > 0 && sorted[j - 1] > sorted[j] {
            sorted.swap(j - 1, j);
            j -= 1;
        }
    }
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_is_accepted_and_outliers_are_not() {
        let mut m = IntervalMonitor::default();
        // Until MIN_HISTORY intervals are known, anything goes.
        assert_eq!(m.classify(1e-6), Interval::Normal);
        for k in 0..21 {
            let dt = [0.0009, 0.001, 0.0011][k % 3];
            assert_eq!(m.classify(dt), Interval::Normal, "ordinary jitter at step {k}");
            m.accept(dt);
        }
        assert_eq!(m.classify(0.0002), Interval::Short { median: 0.001 });
        assert_eq!(m.classify(0.0003), Interval::Normal, "a quarter of the median is the limit");
        assert_eq!(m.classify(0.0039), Interval::Normal);
        assert_eq!(m.classify(0.0041), Interval::Gap);
        m.clear();
        assert_eq!(m.classify(0.006), Interval::Normal);
    }

    /// One absurd time refused, the clock unchanged; a jump confirmed by
    /// the next sample restarts; a clock reset to zero restarts too.
    #[test]
    fn an_absurd_time_is_refused_and_a_real_jump_restarts() {
        let mut c = Clock::default();
        assert_eq!(c.judge(0.0, 1.0), Ok(Tick::First));
        c.accept(0.0);
        assert_eq!(c.judge(0.001, 1.0), Ok(Tick::Next(0.001)));
        c.accept(0.001);
        // An outlier: refused, and the next sample continues as before.
        let e = c.judge(1e308, 1.0).unwrap_err();
        assert!(matches!(e, crate::Error::TimeJump { .. }), "{e:?}");
        c.refuse(1e308, 1.0);
        assert_eq!(c.judge(0.002, 1.0), Ok(Tick::Next(0.001)));
        // A real jump: the first sample after it is refused, the next restarts.
        c.refuse(100.0, 1.0);
        assert_eq!(c.judge(100.001, 1.0), Ok(Tick::Restart));
        c.accept(100.001);
        assert!(matches!(c.judge(100.002, 1.0), Ok(Tick::Next(dt)) if (dt - 0.001).abs() < 1e-12));
        // A clock reset to zero.
        assert!(matches!(c.judge(0.0, 1.0), Err(crate::Error::TimeNotIncreasing { .. })));
        c.refuse(0.0, 1.0);
        assert_eq!(c.judge(0.001, 1.0), Ok(Tick::Restart));
        c.accept(0.001);
        // Slightly out of order (a duplicate, a sample 0.5 s back): refused
        // and forgotten, so the duplicate after it is refused too.
        c.accept(1.0);
        c.refuse(0.5, 1.0);
        assert!(matches!(c.judge(1.0, 1.0), Err(crate::Error::TimeNotIncreasing { .. })));
    }

    #[test]
    fn a_rate_that_really_changed_is_learned() {
        let mut m = IntervalMonitor::default();
        for _ in 0..10 {
            m.accept(0.01);
        }
        // 1 kHz after 100 Hz: MIN_HISTORY arrivals in a row say so.
        for k in 1..MIN_HISTORY {
            assert!(!m.rate_changed(0.001), "arrival {k}");
        }
        assert!(m.rate_changed(0.001));
        // One early sample among regular ones says nothing.
        let mut m = IntervalMonitor::default();
        for _ in 0..10 {
            m.accept(0.01);
        }
        for k in 0..20 {
            assert!(!m.rate_changed(if k % 3 == 0 { 0.001 } else { 0.01 }));
        }
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
