//! The fixed-lag smoother over a multi-rate log: fed at every instant as
//! the filter is, each output row handed on once the smoother has made its
//! estimate, `lag` later, with the channel ages it had at its own time.
//! The rows wait in [`LaggedRows`], as the CSV replay's do: bounded memory.

use std::collections::VecDeque;
use std::io;

use estimator::{Error, FixedLag, GeneratedModel, Smoothed};

use super::stream::{Held, Instants};
use super::{ages, refused, watch_silence};
use crate::lagged_rows::LaggedRows;
use crate::logmap::Channel;
use crate::replay::Row;

/// The fixed-lag smoother fed at every instant, its rows written in order.
pub(super) struct Lagged<
    'a,
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    smoother: <G::Kalman as estimator::KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag,
    channels: Vec<Channel>,
    rows: &'a mut dyn FnMut(&Row<NF>, &[f64]) -> io::Result<()>,
    warn: &'a mut dyn FnMut(String),
    waiting: LaggedRows,
    /// The ages of the waiting output rows, `channels.len()` each.
    ages: VecDeque<f64>,
    /// What one update handed on.
    handed: Vec<Smoothed<NF>>,
    extra: Vec<f64>,
}

impl<'a, G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Lagged<'a, G, NQ, NV, NU, NF>
{
    pub(super) fn new(
        smoother: <G::Kalman as estimator::KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag,
        channels: Vec<Channel>,
        rows: &'a mut dyn FnMut(&Row<NF>, &[f64]) -> io::Result<()>,
        warn: &'a mut dyn FnMut(String),
    ) -> Self {
        Self {
            smoother,
            channels,
            rows,
            warn,
            waiting: LaggedRows::default(),
            ages: VecDeque::new(),
            handed: Vec::new(),
            extra: Vec::new(),
        }
    }

    /// Writes the waiting rows up to the next one taken, that one with
    /// `smoothed` (every waiting row with `None`, at the end), each with
    /// the ages of its own instant.
    fn hand_on(&mut self, smoothed: Option<Smoothed<NF>>) -> Result<usize, Vec<String>> {
        let (ages, extra, rows, n) = (&mut self.ages, &mut self.extra, &mut self.rows, self.channels.len());
        self.waiting
            .hand_on(smoothed, &mut |row| {
                extra.clear();
                extra.extend(ages.drain(..n));
                rows(row, extra)
            })
            .map_err(|e| vec![format!("writing the estimates: {e}")])
    }

    fn hand_on_all(&mut self) -> Result<usize, Vec<String>> {
        let mut written = 0;
        let handed = core::mem::take(&mut self.handed);
        for s in &handed {
            written += self.hand_on(Some(*s))?;
        }
        self.handed = handed;
        self.handed.clear();
        Ok(written)
    }
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Instants<NQ, NV, NU, NF> for Lagged<'_, G, NQ, NV, NU, NF>
{
    fn instant(&mut self, held: &mut Held<NQ, NV, NU, NF>, t: f64, output: bool) -> Result<usize, Vec<String>> {
        let mut taken = false;
        if held.ready(&self.channels) {
            watch_silence(&self.channels, held, t, self.warn);
            let acc = held.fresh_acc.then_some(held.acc);
            let motors_age = held.last.get(&Channel::Motors).map_or(0.0, |l| t - l);
            held.fresh.accelerometer_extra_variance = held.drift.extra_variance(motors_age);
            let handed = &mut self.handed;
            match self
                .smoother
                .update_fresh(t, &held.q, &held.v, &held.u, acc.as_ref(), &held.fresh, &mut |s| handed.push(s))
            {
                Ok(()) => taken = true,
                // Taken without an estimate; the smoother restarts by itself.
                Err(e @ Error::FilterDiverged { .. }) => {
                    (self.warn)(format!("t = {t} s: {e}; it restarts at the next sample"));
                    taken = true;
                }
                Err(e) => (self.warn)(refused(t, e)?),
            }
        }
        held.clear_fresh();
        if output || taken {
            self.waiting.push(t, output, taken);
            if output {
                self.ages.extend(ages(&self.channels, held, t));
            }
        }
        self.hand_on_all()
    }

    fn warn(&mut self, warning: String) {
        (self.warn)(warning)
    }

    fn finish(&mut self) -> Result<usize, Vec<String>> {
        let handed = &mut self.handed;
        self.smoother.finish(&mut |s| handed.push(s));
        let written = self.hand_on_all()? + self.hand_on(None)?;
        if self.smoother.shortened() > 0 {
            (self.warn)(format!(
                "{} instants were estimated with less than the {} s lag: their rate exceeded the {} Hz the window is \
                 sized for",
                self.smoother.shortened(),
                self.smoother.lag(),
                estimator::MAX_SAMPLE_RATE
            ));
        }
        Ok(written)
    }
}
