//! Measurements back in time order. A flight stack logs each topic when it
//! is published, so a sample stamped earlier can be written after a later
//! one of another topic (a filter's output lags its input by a few
//! milliseconds). The buffer holds every measurement until the newest one
//! seen is [`REORDER_WINDOW`] later, then releases it in time order; a
//! measurement older than one already released is dropped and counted.

use std::collections::VecDeque;

use crate::logmap::Measurement;

/// How late a measurement may arrive, behind the newest one seen [s].
pub const REORDER_WINDOW: f64 = 0.1;

/// The reorder buffer.
#[derive(Debug, Default)]
pub struct Reorder {
    held: VecDeque<Measurement>,
    newest: f64,
    released: Option<f64>,
    /// Measurements dropped for arriving after the window.
    pub dropped: usize,
    /// The latest arrival dropped, how late [s].
    pub worst_lateness: f64,
}

impl Reorder {
    /// Takes a measurement; false if it came too late and was dropped.
    pub fn push(&mut self, m: Measurement) -> bool {
        if let Some(r) = self.released {
            if m.t < r {
                self.dropped += 1;
                self.worst_lateness = self.worst_lateness.max(self.newest - m.t);
                return false;
            }
        }
        self.newest = self.newest.max(m.t);
        // Nearly in order: insert from the back.
        let at = self.held.iter().rposition(|h| h.t <= m.t).map_or(0, |i| i + 1);
        self.held.insert(at, m);
        true
    }

    /// The next measurement in time order, if the window has passed it
    /// (or, with `flush`, whatever is left).
    pub fn pop(&mut self, flush: bool) -> Option<Measurement> {
        let ready = self.held.front().is_some_and(|m| flush || self.newest - m.t > REORDER_WINDOW);
        if !ready {
            return None;
        }
        let m = self.held.pop_front()?;
        self.released = Some(m.t);
        Some(m)
    }
}

#[cfg(test)]
mod tests {
    //! Fails on: a buffer that releases out of order, holds forever, or
    //! keeps a sample that arrived after its successors were used.
    use super::*;
    use crate::logmap::Channel;

    fn m(t: f64) -> Measurement {
        Measurement { t, channel: Channel::Position, values: vec![] }
    }

    #[test]
    fn late_arrivals_within_the_window_come_out_in_order() {
        let mut r = Reorder::default();
        let mut out = Vec::new();
        for t in [0.0, 0.02, 0.01, 0.05, 0.03, 0.04, 0.2, 0.21, 0.5] {
            r.push(m(t));
            while let Some(x) = r.pop(false) {
                out.push(x.t);
            }
        }
        assert_eq!(out, vec![0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.2, 0.21]);
        assert!(!r.push(m(0.1)), "0.1 arrives after 0.21 was released, 0.4 s late");
        assert_eq!(r.dropped, 1);
        while let Some(x) = r.pop(true) {
            out.push(x.t);
        }
        assert_eq!(out.last(), Some(&0.5));
    }
}
