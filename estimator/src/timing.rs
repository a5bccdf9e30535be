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
//!   counts the restart.
//!
//! Until [`MIN_HISTORY`] intervals are known every positive interval is
//! accepted. Factors of 4 leave ordinary flight-controller jitter (a 1 kHz
//! loop logging at 0.7 to 1.5 ms) untouched.

pub use crate::limits::{
    GAP_FACTOR, INTERVAL_WINDOW as WINDOW, MIN_INTERVAL_HISTORY as MIN_HISTORY, SHORT_INTERVAL_FACTOR,
};
/// The median is recomputed after this many accepted intervals (it moves
/// slowly; sorting 15 numbers on every sample would cost more than the
/// estimate's bookkeeping).
const REFRESH: usize = 4;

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
}

impl Default for IntervalMonitor {
    fn default() -> Self {
        Self { recent: [0.0; WINDOW], len: 0, next: 0, since_refresh: 0, median: f64::NAN }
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

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
