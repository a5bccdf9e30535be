//! The rows of a replay through the fixed-lag smoother that wait for its
//! estimates: the smoother hands on the samples it took `lag` late, in
//! order, and every row between them that it did not take (a refused
//! sample, an instant before every channel had arrived) keeps its place.
//! Shared by the CSV replay and the multi-rate one. Bounded: the
//! smoother's window plus the rows it did not take among them.

use std::collections::VecDeque;

use estimator::Smoothed;

use crate::replay::Row;

/// A row or an instant waiting for the smoother.
#[derive(Clone, Copy)]
struct Waiting {
    t: f64,
    /// It gets an output row.
    output: bool,
    /// The smoother took it: its estimate comes out in turn.
    taken: bool,
}

/// The waiting rows, oldest first.
#[derive(Default)]
pub(crate) struct LaggedRows {
    waiting: VecDeque<Waiting>,
}

impl LaggedRows {
    /// A row read at `t`: `output` whether it gets an output row, `taken`
    /// whether the smoother took the sample.
    pub(crate) fn push(&mut self, t: f64, output: bool, taken: bool) {
        self.waiting.push_back(Waiting { t, output, taken });
    }

    /// Hands on the waiting rows up to the next one the smoother took, that
    /// one with `smoothed`'s estimate; with `None` (the end of the log,
    /// after the smoother's last) every row left, without an estimate.
    /// `write` gets each output row; returns how many it got.
    pub(crate) fn hand_on<const NF: usize, E>(
        &mut self,
        smoothed: Option<Smoothed<NF>>,
        write: &mut impl FnMut(&Row<NF>) -> Result<(), E>,
    ) -> Result<usize, E> {
        let mut written = 0;
        while let Some(&w) = self.waiting.front() {
            if w.taken && smoothed.is_none() {
                break;
            }
            self.waiting.pop_front();
            if w.output {
                let row = match (w.taken, smoothed) {
                    (true, Some(s)) => Row::of(s.t, s.estimate.as_ref()),
                    _ => Row::empty(w.t),
                };
                write(&row)?;
                written += 1;
            }
            if w.taken {
                break;
            }
        }
        Ok(written)
    }
}
