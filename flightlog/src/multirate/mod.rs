//! A multi-rate log through an estimator: each sensor at its own times.
//!
//! The readers hand over [`Message`]s; the compiled map turns them into
//! [`Measurement`]s; the [`reorder`] buffer puts them back in time order
//! (within [`REORDER_WINDOW`]). Measurements with the same time form one
//! instant. Between its own samples every quantity holds its last value
//! (the inputs too: a motor command acts from its time until the next).
//!
//! * **The Kalman filter** takes every instant as it comes: it predicts to
//!   it with the inputs held and updates only the components measured
//!   there ([`estimator::Fresh`]); a channel that stays silent is predicted
//!   through, its uncertainty growing, and the run says so.
//! * **The closed-form estimators** (static, dynamic, momentum, ...) see a
//!   uniform log resampled by zero-order hold: at each output time, the
//!   latest sample of every channel. Each quantity is then late by up to
//!   one of its own sample intervals (half of one on average), the
//!   resampling's error; the dynamic estimate differences speeds that hold
//!   between samples, so it needs a state channel as fast as the output.
//! * **Output**: one row per instant of the fastest state channel (by
//!   message count), or on a grid of `rate` Hz. Beside the force,
//!   `age_<channel>` says how old each channel's newest sample was [s],
//!   and `thrust_scale` the filter's estimate when it estimates one.
//!
//! The smoother is not offered here: it needs a uniform-rate log (a CSV).

use std::collections::BTreeMap;
use std::io;

use estimator::nalgebra::SVector;
use estimator::{
    AnyEstimator, Error, EstimatorSettings, Fresh, GeneratedModel, InputKind, KalmanFilter, Method, Model,
    Parameters as _,
};

use crate::logmap::{Channel, CompiledMap, LogIndex, Measurement};
use crate::message::Message;
use crate::replay::{Row, MAX_REPORTED};

pub mod reorder;

pub use reorder::REORDER_WINDOW;

/// Measurements closer in time than this [s] belong to one instant: half
/// of PX4's clock tick (1 us), so that one sample time read through two
/// routes (microseconds, or seconds and nanoseconds) is one instant.
pub const SAME_INSTANT: f64 = 0.5e-6;

/// A channel counts as silent when its newest sample is older than this
/// many of its usual intervals...
pub const SILENT_INTERVALS: f64 = 10.0;
/// ... and older than this [s] (a 10 Hz topic is not silent after 0.2 s).
pub const SILENT_MIN: f64 = 0.25;

/// How a multi-rate replay runs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StreamOptions {
    /// Output rows on a grid of this rate [Hz]; None: at the fastest state channel.
    pub rate: Option<f64>,
}

/// The extra output columns, after `t`, the force, `sigma_min` and
/// `resolved`: `age_<channel>` for every channel the map feeds, then
/// `thrust_scale` when the Kalman filter estimates it.
pub fn extra_columns<const NV: usize>(
    map: &CompiledMap,
    method: Method,
    settings: &EstimatorSettings<NV>,
) -> Vec<String> {
    let mut c: Vec<String> = map.channels().iter().map(|ch| format!("age_{}", ch.name())).collect();
    if settings.reports_thrust_scale(method) {
        c.push("thrust_scale".into());
    }
    c
}

/// The latest value of everything, and what arrived at this instant.
struct Held<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    q: SVector<f64, NQ>,
    v: SVector<f64, NV>,
    u: SVector<f64, NU>,
    acc: SVector<f64, NF>,
    fresh: Fresh<NV>,
    fresh_acc: bool,
    /// Time of each channel's newest sample.
    last: BTreeMap<Channel, f64>,
    /// Each channel's usual interval (a running median-like average) [s].
    interval: BTreeMap<Channel, f64>,
    silent: BTreeMap<Channel, bool>,
    drift: Drift,
}

/// How fast the thrust commands move, so that the accelerometer can be told
/// how wrong a held command may have become: its specific force follows
/// the rotors' real thrust, while the prediction it is compared with holds
/// the last command. The extra variance at an instant is
/// (rate_rms * age / mass)^2, with rate_rms the RMS rate of change of the
/// thrust vector seen so far in the log [N/s], age that of the newest
/// motor sample and mass the vehicle's.
#[derive(Clone, Debug, Default)]
struct Drift {
    /// Thrust per unit command, per thrust input (in `thrust_inputs` order).
    newtons: Vec<f64>,
    /// The vehicle's mass [kg].
    mass: f64,
    /// Mean square rate of change of the thrust vector [N^2/s^2].
    rate_squared: Option<f64>,
}

impl Drift {
    fn extra_variance(&self, age: f64) -> f64 {
        match self.rate_squared {
            Some(r2) if self.mass > 0.0 => r2 * age * age / (self.mass * self.mass),
            _ => 0.0,
        }
    }
}

impl<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> Held<NQ, NV, NU, NF> {
    fn new(quaternion: Option<usize>, accelerometer: bool) -> Self {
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

    fn clear_fresh(&mut self) {
        self.fresh.q = [false; NV];
        self.fresh.v = [false; NV];
        self.fresh_acc = false;
    }
}

/// Replays a multi-rate log: `messages` through `map` into `method`. Every
/// output row goes to `rows` with its extra values (see
/// [`extra_columns`]), every warning to `warn`. Returns the number of
/// rows, or the problems that stopped the run.
#[allow(clippy::too_many_arguments)]
pub fn replay_stream<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: Model<G, NQ, NV, NU, NF>,
    method: Method,
    settings: &EstimatorSettings<NV>,
    options: &StreamOptions,
    map: &mut CompiledMap,
    index: &LogIndex,
    messages: impl Iterator<Item = Result<Message, String>>,
    rows: &mut dyn FnMut(&Row<NF>, &[f64]) -> io::Result<()>,
    warn: &mut dyn FnMut(String),
) -> Result<usize, Vec<String>> {
    if method == Method::Smoother {
        return Err(vec![
            "the smoother needs a uniform-rate log (a CSV); on a flight-stack log use --method kalman, which \
             takes every sensor at its own rate"
                .into(),
        ]);
    }
    let channels = map.channels();
    let mut settings = *settings;
    let has_acc = channels.contains(&Channel::Accelerometer);
    if !has_acc {
        settings.kalman.sigma_acc = None;
    } else if settings.kalman.sigma_acc.is_none() {
        // The default noise over the band of the IMU's own rate.
        let rate = map.topic(Channel::Accelerometer).and_then(|t| index.rate(t)).unwrap_or(1000.0);
        settings.kalman.sigma_acc = Some(estimator::sample_sigma(estimator::ICM42688P_DENSITY, rate));
    }
    let model = model.with_resolution(settings.resolution).map_err(|e| vec![format!("{}: {e}", method.name())])?;
    let mut estimator =
        AnyEstimator::with_settings(method, model, &settings).map_err(|e| vec![format!("{}: {e}", method.name())])?;
    let accelerometer_channel = settings.kalman.sigma_acc.is_some();
    let thrust_scale = settings.reports_thrust_scale(method);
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
    let mut held = Held::<NQ, NV, NU, NF>::new(G::QUATERNION, accelerometer_channel);
    held.drift.newtons = G::STRUCTURE.rotors.iter().map(|r| model.params().as_slice()[r.thrust_scale]).collect();
    let mut ws = estimator::Workspace::new();
    held.drift.mass = estimator::compute_mass_matrix(&model, &mut ws, &held.q).map_or(0.0, |m| m[(0, 0)]);
    let mut reorder = reorder::Reorder::default();
    let mut problems: Vec<String> = Vec::new();
    let mut measured = Vec::new();
    let mut count = 0usize;
    let mut extra = Vec::new();
    let mut skipped = 0usize;
    // The instant being gathered, whether it is an output, and the grid.
    let mut instant: Option<f64> = None;
    let mut output_now = false;
    let mut next_tick: Option<(f64, u64)> = None;
    let mut ctx = Context { channels: channels.iter().copied().collect(), thrust_scale, rows, warn };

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
                            (ctx.warn)(format!(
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
                (ctx.warn)(e);
                flush = true;
            }
            None => flush = true,
        }
        while let Some(m) = reorder.pop(flush) {
            if instant.is_some_and(|t| m.t > t + SAME_INSTANT) {
                let t = instant.take().unwrap_or(m.t);
                count += ctx.instant(&mut estimator, &mut held, t, output_now, &mut extra)?;
                output_now = false;
            }
            if instant.is_none() {
                // Grid ticks before this instant are outputs of their own.
                // The grid is t0 + k / rate (counted, so that it does not drift).
                if let Some(rate) = options.rate {
                    let (t0, k) = next_tick.get_or_insert((m.t, 0u64));
                    let at = |k: u64| *t0 + k as f64 / rate;
                    while at(*k) < m.t - SAME_INSTANT {
                        count += ctx.instant(&mut estimator, &mut held, at(*k), true, &mut extra)?;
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
            apply::<G, NQ, NV, NU, NF>(&mut held, &m, &thrust_inputs, &tension_inputs);
        }
        if flush {
            break;
        }
    }
    if let Some(t) = instant {
        count += ctx.instant(&mut estimator, &mut held, t, output_now, &mut extra)?;
    }
    if reorder.dropped > 0 {
        (ctx.warn)(format!(
            "{} measurement(s) arrived more than the {REORDER_WINDOW} s reorder window late (the latest {:.3} s) \
             and were left out",
            reorder.dropped, reorder.worst_lateness
        ));
    }
    if skipped > 5 {
        (ctx.warn)(format!("{skipped} samples with values that are not numbers were left out in all"));
    }
    let never: Vec<&str> = ctx.channels.iter().filter(|c| !held.last.contains_key(c)).map(|c| c.name()).collect();
    if !never.is_empty() {
        problems.push(format!(
            "the log never gave {} (topics {}); no estimate is possible without them",
            never.join(", "),
            ctx.channels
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

/// What every instant needs beside the estimator and the held values.
struct Context<'a, const NF: usize> {
    channels: Vec<Channel>,
    thrust_scale: bool,
    rows: &'a mut dyn FnMut(&Row<NF>, &[f64]) -> io::Result<()>,
    warn: &'a mut dyn FnMut(String),
}

impl<const NF: usize> Context<'_, NF> {
    /// Processes one instant t; returns the number of rows written (0 or 1).
    fn instant<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize>(
        &mut self,
        estimator: &mut AnyEstimator<G, NQ, NV, NU, NF>,
        held: &mut Held<NQ, NV, NU, NF>,
        t: f64,
        output: bool,
        extra: &mut Vec<f64>,
    ) -> Result<usize, Vec<String>> {
        let ready = self.channels.iter().all(|c| *c == Channel::Accelerometer || held.last.contains_key(c));
        let mut row = Row::empty(t);
        if ready {
            self.watch_silence(held, t);
            let acc = held.fresh_acc.then_some(held.acc);
            let motors_age = held.last.get(&Channel::Motors).map_or(0.0, |l| t - l);
            held.fresh.accelerometer_extra_variance = held.drift.extra_variance(motors_age);
            let result = match &mut *estimator {
                AnyEstimator::Kalman(k) => {
                    Some(k.update_fresh(t, &held.q, &held.v, &held.u, acc.as_ref(), &held.fresh).map(|e| e.copied()))
                }
                // The closed-form estimators see the zero-order-hold resampling.
                other if output => {
                    Some(estimator::ForceEstimator::update(other, t, &held.q, &held.v, &held.u).map(|e| e.copied()))
                }
                _ => None,
            };
            match result {
                Some(Ok(e)) => row = Row::of(t, e.as_ref()),
                Some(Err(e @ Error::FilterDiverged { .. })) => {
                    (self.warn)(format!("t = {t} s: {e}; it restarts at the next sample"));
                    estimator::ForceEstimator::reset(estimator);
                }
                Some(Err(
                    e @ (Error::QuaternionNotUnit { .. }
                    | Error::NegativeTension { .. }
                    | Error::Implausible { .. }
                    | Error::TimeJump { .. }
                    | Error::IrregularInterval { .. }),
                )) => (self.warn)(format!("t = {t} s: {e}; no estimate here")),
                Some(Err(e)) => return Err(vec![format!("t = {t} s: {e}")]),
                None => {}
            }
        }
        held.clear_fresh();
        if !output {
            return Ok(0);
        }
        extra.clear();
        extra.extend(self.channels.iter().map(|c| held.last.get(c).map_or(f64::NAN, |l| t - l)));
        if self.thrust_scale {
            extra.push(match &*estimator {
                AnyEstimator::Kalman(k) if ready => k.thrust_scale(),
                _ => f64::NAN,
            });
        }
        (self.rows)(&row, extra).map_err(|e| vec![format!("writing the estimates: {e}")])?;
        Ok(1)
    }

    /// Says when a channel falls silent (once per silence).
    fn watch_silence<const NQ: usize, const NV: usize, const NU: usize>(
        &mut self,
        held: &mut Held<NQ, NV, NU, NF>,
        t: f64,
    ) {
        for c in &self.channels {
            let (Some(&last), Some(&interval)) = (held.last.get(c), held.interval.get(c)) else { continue };
            let age = t - last;
            let silent = age > (SILENT_INTERVALS * interval).max(SILENT_MIN);
            let was = held.silent.get(c).copied().unwrap_or(false);
            if silent && !was {
                (self.warn)(format!(
                    "t = {t} s: {} silent for {age:.3} s (it usually comes every {interval:.4} s); the filter predicts \
                     through, its uncertainty growing",
                    c.name()
                ));
            }
            held.silent.insert(*c, silent);
        }
    }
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

#[cfg(test)]
mod tests {
    //! A hovering rigid-tool quadrotor, every sensor at its own rate, fed
    //! as messages. Fails on: a filter that treats a silent channel's held
    //! value as fresh (its age would not grow, the silence would not be
    //! reported), an output that stops with the channel, a sample time
    //! rounded into a separate instant.
    use super::*;
    use crate::logmap::{Alternatives, Feed, LogIndex, LogMap};
    use estimator::tool::{Model, Tool};
    use std::rc::Rc;

    fn feed(topic: &str, fields: &[&str]) -> Option<Alternatives> {
        Some(Alternatives::One(Feed {
            topic: topic.into(),
            fields: fields.iter().map(|f| f.to_string()).collect(),
            frame: None,
            scale: None,
            time: Some("t".into()),
            time_offset: None,
            time_unit: Some("s".into()),
            curve: None,
            thr_mdl_fac: None,
            require: Default::default(),
        }))
    }

    fn message(topic: &str, t: f64, values: &[(&str, f64)]) -> Message {
        let mut fields: Vec<(Rc<str>, f64)> = vec![("t".into(), t)];
        fields.extend(values.iter().map(|(n, v)| (Rc::<str>::from(*n), *v)));
        Message { topic: topic.into(), fields, position: 0 }
    }

    #[test]
    fn a_silent_channel_is_predicted_through_and_reported() {
        let map = LogMap {
            position: feed("pos", &["x", "y", "z"]),
            velocity: feed("pos", &["vx", "vy", "vz"]),
            attitude: feed("att", &["w", "i", "j", "k"]),
            body_rate: feed("gyro", &["p", "q", "r"]),
            motors: feed("motors", &["m1", "m2", "m3", "m4"]),
            ..Default::default()
        };
        // 4 s: the gyro at 200 Hz, attitude 100 Hz, position 50 Hz except
        // between 1 and 2 s, motors 50 Hz (hover: m g / 4 each).
        let hover = 0.8 * 9.81 / 4.0;
        let mut messages = Vec::new();
        for k in 0..800 {
            let t = k as f64 * 0.005;
            messages.push(message("gyro", t, &[("p", 0.0), ("q", 0.0), ("r", 0.0)]));
            if k % 2 == 0 {
                messages.push(message("att", t, &[("w", 1.0), ("i", 0.0), ("j", 0.0), ("k", 0.0)]));
            }
            if k % 4 == 0 && !(1.0..2.0).contains(&t) {
                let zero = [("x", 0.0), ("y", 0.0), ("z", 1.0), ("vx", 0.0), ("vy", 0.0), ("vz", 0.0)];
                messages.push(message("pos", t, &zero));
            }
            if k % 4 == 0 {
                messages.push(message("motors", t, &[("m1", hover), ("m2", hover), ("m3", hover), ("m4", hover)]));
            }
        }
        let mut index = LogIndex::default();
        for m in &messages {
            *index.topics.entry(m.topic.to_string()).or_default() += 1;
        }
        let mut compiled = CompiledMap::compile::<Tool, 7, 6, 4, 3>(&map, &index, "test").unwrap();
        let columns = extra_columns::<6>(&compiled, Method::Kalman, &EstimatorSettings::default());
        let age = columns.iter().position(|c| c == "age_position").unwrap();
        let mut rows = Vec::new();
        let mut warnings = Vec::new();
        let n = replay_stream(
            Model::with_defaults(),
            Method::Kalman,
            &EstimatorSettings::default(),
            &StreamOptions::default(),
            &mut compiled,
            &index,
            messages.into_iter().map(Ok),
            &mut |row, extra| {
                rows.push((row.t, row.force, extra[age]));
                Ok(())
            },
            &mut |w| warnings.push(w),
        )
        .unwrap();
        assert_eq!(n, 800, "a row per gyro sample, through the silence");
        let silent: Vec<&String> = warnings.iter().filter(|w| w.contains("position silent")).collect();
        assert_eq!(silent.len(), 1, "{warnings:?}");
        let oldest = rows.iter().map(|r| r.2).fold(0.0, f64::max);
        // The last sample before the silence at 0.98 s, the last row before it ends at 1.995 s.
        assert!((oldest - 1.015).abs() < 1e-9, "the position's age reached {oldest} s");
        // Hovering with no contact: the filter's force stays near zero through it.
        let worst = rows.iter().skip(40).map(|r| r.1.norm()).fold(0.0, f64::max);
        assert!(worst < 0.2, "force {worst} N while the position was silent");
    }
}
