//! The instants of a multi-rate log: each message measured through the
//! map, the measurements put back in time order, gathered into instants,
//! every quantity held between its own samples. What an instant is used
//! for (an estimator's update, a resampled sample) is the caller's
//! [`Instants`].

use std::collections::BTreeMap;

use estimator::nalgebra::SVector;
use estimator::{Fresh, GeneratedModel, InputKind};

use super::{reorder, StreamOptions, REORDER_WINDOW, SAME_INSTANT};
use crate::logmap::{Channel, CompiledMap, LogIndex, Measurement};
use crate::message::Message;
use crate::replay::MAX_REPORTED;

/// What is done at each instant of the stream.
pub(super) trait Instants<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// The instant `t`, with every quantity's latest value in `held`;
    /// `output`: whether it is an output row. Returns the rows it wrote.
    fn instant(&mut self, held: &mut Held<NQ, NV, NU, NF>, t: f64, output: bool) -> Result<usize, Vec<String>>;
    /// A warning about the log.
    fn warn(&mut self, warning: String);
    /// The end of the log: what the sink still holds (the fixed-lag
    /// smoother's window). Returns the rows it wrote.
    fn finish(&mut self) -> Result<usize, Vec<String>> {
        Ok(0)
    }
}

/// The latest value of everything, and what arrived at this instant.
pub(super) struct Held<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    pub(super) q: SVector<f64, NQ>,
    pub(super) v: SVector<f64, NV>,
    pub(super) u: SVector<f64, NU>,
    pub(super) acc: SVector<f64, NF>,
    pub(super) fresh: Fresh<NV>,
    pub(super) fresh_acc: bool,
    /// Time of each channel's newest sample.
    pub(super) last: BTreeMap<Channel, f64>,
    /// Each channel's usual interval (a running median-like average) [s].
    pub(super) interval: BTreeMap<Channel, f64>,
    pub(super) silent: BTreeMap<Channel, bool>,
    pub(super) drift: Drift,
}

/// How fast the thrust commands move, so that the accelerometer can be told
/// how wrong a held command may have become: its specific force follows
/// the rotors' real thrust, while the prediction it is compared with holds
/// the last command. The extra variance at an instant is
/// (rate_rms * age / mass)^2, with rate_rms the RMS rate of change of the
/// thrust vector seen so far in the log [N/s], age that of the newest
/// motor sample and mass the vehicle's.
#[derive(Clone, Debug, Default)]
pub(super) struct Drift {
    /// Thrust per unit command, per thrust input (in `thrust_inputs` order).
    pub(super) newtons: Vec<f64>,
    /// The vehicle's mass [kg].
    pub(super) mass: f64,
    /// Mean square rate of change of the thrust vector [N^2/s^2].
    pub(super) rate_squared: Option<f64>,
}

impl Drift {
    pub(super) fn extra_variance(&self, age: f64) -> f64 {
        match self.rate_squared {
            Some(r2) if self.mass > 0.0 => r2 * age * age / (self.mass * self.mass),
            _ => 0.0,
        }
    }
}

impl<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> Held<NQ, NV, NU, NF> {
    pub(super) fn new(quaternion: Option<usize>, accelerometer: bool) -> Self {
        let mut q = SVector::zeros();
        if let Some(i) = quaternion {
            q[i] = 1.0;
        }
        Self {
            q,
            v: SVector::zeros(),
            u: SVector::zeros(),
            acc: SVector::zeros(),
            fresh: Fresh {
                q: [false; NV],
                v: [false; NV],
                accelerometer_channel: accelerometer,
                accelerometer_extra_variance: 0.0,
            },
            fresh_acc: false,
            last: BTreeMap::new(),
            interval: BTreeMap::new(),
            silent: BTreeMap::new(),
            drift: Drift::default(),
        }
    }

    /// Whether every channel but the accelerometer has given a sample.
    pub(super) fn ready(&self, channels: &[Channel]) -> bool {
        channels.iter().all(|c| *c == Channel::Accelerometer || self.last.contains_key(c))
    }

    pub(super) fn clear_fresh(&mut self) {
        self.fresh.q = [false; NV];
        self.fresh.v = [false; NV];
        self.fresh_acc = false;
    }
}

/// Streams `messages` through `map`, each instant to `sink` (see the
/// module documentation of `multirate` for the output instants). Returns
/// the number of rows, or the problems that stopped the run.
pub(super) fn run<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    map: &mut CompiledMap,
    index: &LogIndex,
    options: &StreamOptions,
    messages: impl Iterator<Item = Result<Message, String>>,
    held: &mut Held<NQ, NV, NU, NF>,
    sink: &mut dyn Instants<NQ, NV, NU, NF>,
) -> Result<usize, Vec<String>> {
    let channels = map.channels();
    // The output channel: the state channel with the most messages.
    let output_channel = channels
        .iter()
        .copied()
        .filter(|c| c.is_state())
        .max_by_key(|c| map.topic(*c).and_then(|t| index.topics.get(t)).copied().unwrap_or(0))
        .ok_or_else(|| vec!["the map feeds no state channel".to_string()])?;
    if let Some(rate) = options.rate {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(vec![format!("--rate: must be finite and positive, got {rate}")]);
        }
    }
    let thrust_inputs: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
    let tension_inputs: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Tension).collect();
    let mut reorder = reorder::Reorder::default();
    let mut problems: Vec<String> = Vec::new();
    let mut measured = Vec::new();
    let mut count = 0usize;
    let mut skipped = 0usize;
    // The instant being gathered, whether it is an output, and the grid.
    let mut instant: Option<f64> = None;
    let mut output_now = false;
    let mut next_tick: Option<(f64, u64)> = None;

    let mut messages = messages.fuse();
    loop {
        // Gather measurements, then release what the window has passed.
        let mut flush = false;
        match messages.next() {
            Some(Ok(msg)) => {
                measured.clear();
                if let Err(p) = map.measure(&msg, &mut measured) {
                    problems.push(p);
                    if problems.len() >= MAX_REPORTED {
                        break;
                    }
                }
                for m in measured.drain(..) {
                    let fault = if !m.t.is_finite() || m.values.iter().any(|x| x.is_infinite()) {
                        Some("a value that is not finite")
                    } else if !m.channel.allows_nan() && m.values.iter().any(|x| x.is_nan()) {
                        Some("NaN")
                    } else {
                        None
                    };
                    if let Some(fault) = fault {
                        skipped += 1;
                        if skipped <= 5 {
                            sink.warn(format!(
                                "{} at t = {} s holds {fault}; the sample is left out",
                                m.channel.name(),
                                m.t
                            ));
                        }
                        continue;
                    }
                    reorder.push(m);
                }
            }
            Some(Err(e)) => {
                // A corrupted section ends the read; what came before stands.
                sink.warn(e);
                flush = true;
            }
            None => flush = true,
        }
        while let Some(m) = reorder.pop(flush) {
            if instant.is_some_and(|t| m.t > t + SAME_INSTANT) {
                let t = instant.take().unwrap_or(m.t);
                count += sink.instant(held, t, output_now)?;
                output_now = false;
            }
            if instant.is_none() {
                // Grid ticks before this instant are outputs of their own.
                // The grid is t0 + k / rate (counted, so that it does not drift).
                if let Some(rate) = options.rate {
                    let (t0, k) = next_tick.get_or_insert((m.t, 0u64));
                    let at = |k: u64| *t0 + k as f64 / rate;
                    while at(*k) < m.t - SAME_INSTANT {
                        count += sink.instant(held, at(*k), true)?;
                        *k += 1;
                    }
                    if (at(*k) - m.t).abs() <= SAME_INSTANT {
                        output_now = true;
                        *k += 1;
                    }
                }
                instant = Some(m.t);
            }
            if options.rate.is_none() && m.channel == output_channel {
                output_now = true;
            }
            apply::<G, NQ, NV, NU, NF>(held, &m, &thrust_inputs, &tension_inputs);
        }
        if flush {
            break;
        }
    }
    if let Some(t) = instant {
        count += sink.instant(held, t, output_now)?;
    }
    count += sink.finish()?;
    if reorder.dropped > 0 {
        sink.warn(format!(
            "{} measurement(s) arrived more than the {REORDER_WINDOW} s reorder window late (the latest {:.3} s) \
             and were left out",
            reorder.dropped, reorder.worst_lateness
        ));
    }
    if skipped > 5 {
        sink.warn(format!("{skipped} samples with values that are not numbers were left out in all"));
    }
    let never: Vec<&str> = channels.iter().filter(|c| !held.last.contains_key(c)).map(|c| c.name()).collect();
    if !never.is_empty() {
        problems.push(format!(
            "the log never gave {} (topics {}); no estimate is possible without them",
            never.join(", "),
            channels
                .iter()
                .filter(|c| !held.last.contains_key(c))
                .map(|c| map.topic(*c).unwrap_or("?"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if !problems.is_empty() {
        problems.truncate(MAX_REPORTED);
        return Err(problems);
    }
    Ok(count)
}

/// Takes one measurement into the held values.
fn apply<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    held: &mut Held<NQ, NV, NU, NF>,
    m: &Measurement,
    thrust_inputs: &[usize],
    tension_inputs: &[usize],
) {
    let qi = G::QUATERNION.unwrap_or(3);
    let (bq, bv) = (G::BASE_COORDINATES, G::BASE_VELOCITIES);
    let v = &m.values;
    match m.channel {
        Channel::Position => {
            held.q.as_mut_slice()[..3].copy_from_slice(&v[..3]);
            held.fresh.q[..3].fill(true);
        }
        Channel::Attitude => {
            held.q.as_mut_slice()[qi..qi + 4].copy_from_slice(&v[..4]);
            held.fresh.q[3..6].fill(true);
        }
        Channel::Velocity => {
            held.v.as_mut_slice()[..3].copy_from_slice(&v[..3]);
            held.fresh.v[..3].fill(true);
        }
        Channel::BodyRate => {
            held.v.as_mut_slice()[3..6].copy_from_slice(&v[..3]);
            held.fresh.v[3..6].fill(true);
        }
        Channel::Joints => {
            for (k, x) in v.iter().enumerate().filter(|(_, x)| !x.is_nan()) {
                held.q[bq + k] = *x;
                held.fresh.q[bv + k] = true;
            }
        }
        Channel::JointRates => {
            for (k, x) in v.iter().enumerate().filter(|(_, x)| !x.is_nan()) {
                held.v[bv + k] = *x;
                held.fresh.v[bv + k] = true;
            }
        }
        Channel::Accelerometer => {
            let n = NF.min(3);
            held.acc.as_mut_slice()[..n].copy_from_slice(&v[..n]);
            held.fresh_acc = true;
        }
        Channel::Motors => {
            let mut change = 0.0;
            for (k, &i) in thrust_inputs.iter().enumerate() {
                let newtons = held.drift.newtons.get(k).copied().unwrap_or(1.0);
                change += (newtons * (v[k] - held.u[i])).powi(2);
                held.u[i] = v[k];
            }
            if let Some(dt) = held.last.get(&Channel::Motors).map(|l| m.t - l).filter(|dt| *dt > 0.0) {
                let r2 = change / (dt * dt);
                let mean = held.drift.rate_squared.get_or_insert(r2);
                *mean += 0.05 * (r2 - *mean);
            }
        }
        Channel::Tendons => {
            for (k, &i) in tension_inputs.iter().enumerate().filter(|(k, _)| !v[*k].is_nan()) {
                held.u[i] = v[k];
            }
        }
    }
    if let Some(last) = held.last.insert(m.channel, m.t) {
        let dt = m.t - last;
        if dt > 0.0 {
            let avg = held.interval.entry(m.channel).or_insert(dt);
            *avg += 0.05 * (dt - *avg);
        }
    }
}
