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
//! * **The fixed-lag smoother** takes every instant as the filter does,
//!   and hands each row on `lag` later with the ages it had (`lagged.rs`).
//!
//! The offline smoother is not offered here: it needs a uniform-rate log (a CSV).
//!
//! Off line, [`interpolated_samples`] gives a sample at every instant
//! with each state interpolated between its own samples instead of held
//! (calibration, where a held state's lateness biases the fit).

use std::io;

use estimator::{AnyEstimator, Error, EstimatorSettings, GeneratedModel, KalmanFilter, Method, Model, Parameters as _};

use crate::logmap::{Channel, CompiledMap, LogIndex};
use crate::message::Message;
use crate::replay::Row;

mod lagged;
pub mod reorder;
mod resample;
mod stream;

pub use resample::interpolated_samples;
use stream::{Held, Instants};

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
            "the smoother needs a uniform-rate log (a CSV); on a flight-stack log use --method kalman or \
             fixed-lag, which take every sensor at its own rate"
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
    let accelerometer_channel = settings.kalman.sigma_acc.is_some();
    let mut held = Held::<NQ, NV, NU, NF>::new(G::QUATERNION, accelerometer_channel);
    held.drift.newtons = G::STRUCTURE.rotors.iter().map(|r| model.params().as_slice()[r.thrust_scale]).collect();
    let mut ws = estimator::Workspace::new();
    held.drift.mass = estimator::compute_mass_matrix(&model, &mut ws, &held.q).map_or(0.0, |m| m[(0, 0)]);
    if method == Method::FixedLag {
        let smoother = settings.fixed_lag(model).map_err(|e| vec![format!("{}: {e}", method.name())])?;
        let mut sink = lagged::Lagged::<G, NQ, NV, NU, NF>::new(smoother, channels.into_iter().collect(), rows, warn);
        return stream::run::<G, NQ, NV, NU, NF>(map, index, options, messages, &mut held, &mut sink);
    }
    let estimator =
        AnyEstimator::with_settings(method, model, &settings).map_err(|e| vec![format!("{}: {e}", method.name())])?;
    let thrust_scale = settings.reports_thrust_scale(method);
    let mut ctx =
        Context { estimator, channels: channels.into_iter().collect(), thrust_scale, rows, warn, extra: Vec::new() };
    stream::run::<G, NQ, NV, NU, NF>(map, index, options, messages, &mut held, &mut ctx)
}

/// An estimator fed at every instant, its rows written.
struct Context<
    'a,
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    estimator: AnyEstimator<G, NQ, NV, NU, NF>,
    channels: Vec<Channel>,
    thrust_scale: bool,
    rows: &'a mut dyn FnMut(&Row<NF>, &[f64]) -> io::Result<()>,
    warn: &'a mut dyn FnMut(String),
    extra: Vec<f64>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Instants<NQ, NV, NU, NF> for Context<'_, G, NQ, NV, NU, NF>
{
    fn instant(&mut self, held: &mut Held<NQ, NV, NU, NF>, t: f64, output: bool) -> Result<usize, Vec<String>> {
        let ready = held.ready(&self.channels);
        let mut row = Row::empty(t);
        if ready {
            watch_silence(&self.channels, held, t, self.warn);
            let acc = held.fresh_acc.then_some(held.acc);
            let motors_age = held.last.get(&Channel::Motors).map_or(0.0, |l| t - l);
            held.fresh.accelerometer_extra_variance = held.drift.extra_variance(motors_age);
            let result = match &mut self.estimator {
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
                    estimator::ForceEstimator::reset(&mut self.estimator);
                }
                Some(Err(e)) => (self.warn)(refused(t, e)?),
                None => {}
            }
        }
        held.clear_fresh();
        if !output {
            return Ok(0);
        }
        let extra = &mut self.extra;
        extra.clear();
        extra.extend(ages(&self.channels, held, t));
        if self.thrust_scale {
            extra.push(match &self.estimator {
                AnyEstimator::Kalman(k) if ready => k.thrust_scale(),
                _ => f64::NAN,
            });
        }
        (self.rows)(&row, extra).map_err(|e| vec![format!("writing the estimates: {e}")])?;
        Ok(1)
    }

    fn warn(&mut self, warning: String) {
        (self.warn)(warning)
    }
}

/// What an instant an estimator refused means: a warning (no estimate
/// there, the run goes on) for what a field log holds now and then, or the
/// problem that stops the run.
fn refused(t: f64, e: Error) -> Result<String, Vec<String>> {
    match e {
        Error::QuaternionNotUnit { .. }
        | Error::NegativeTension { .. }
        | Error::Implausible { .. }
        | Error::TimeJump { .. }
        | Error::IrregularInterval { .. } => Ok(format!("t = {t} s: {e}; no estimate here")),
        e => Err(vec![format!("t = {t} s: {e}")]),
    }
}

/// Says when a channel falls silent (once per silence).
fn watch_silence<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    channels: &[Channel],
    held: &mut Held<NQ, NV, NU, NF>,
    t: f64,
    warn: &mut dyn FnMut(String),
) {
    for c in channels {
        let (Some(&last), Some(&interval)) = (held.last.get(c), held.interval.get(c)) else { continue };
        let age = t - last;
        let silent = age > (SILENT_INTERVALS * interval).max(SILENT_MIN);
        let was = held.silent.get(c).copied().unwrap_or(false);
        if silent && !was {
            warn(format!(
                "t = {t} s: {} silent for {age:.3} s (it usually comes every {interval:.4} s); the filter predicts \
                 through, its uncertainty growing",
                c.name()
            ));
        }
        held.silent.insert(*c, silent);
    }
}

/// Each channel's age at `t` [s] (NaN before its first sample), in `channels`' order.
fn ages<'a, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    channels: &'a [Channel],
    held: &'a Held<NQ, NV, NU, NF>,
    t: f64,
) -> impl Iterator<Item = f64> + 'a {
    channels.iter().map(move |c| held.last.get(c).map_or(f64::NAN, |l| t - l))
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

    /// A hovering tool quadrotor's 4 s, every sensor at its own rate, the
    /// position silent between 1 and 2 s, through `method`: the extra
    /// columns, every row with its extra values, the warnings.
    #[allow(clippy::type_complexity)]
    fn hover(method: Method, settings: &EstimatorSettings<6>) -> (Vec<String>, Vec<(Row<3>, Vec<f64>)>, Vec<String>) {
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
            // A gyro that reads a few mrad/s of noise (a deterministic
            // stand-in), so that the smoothers have something to smooth.
            let wobble = 3e-3 * (k as f64 * 1.7).sin();
            messages.push(message("gyro", t, &[("p", wobble), ("q", -wobble), ("r", 0.5 * wobble)]));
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
        let columns = extra_columns::<6>(&compiled, method, settings);
        let mut rows = Vec::new();
        let mut warnings = Vec::new();
        let n = replay_stream(
            Model::with_defaults(),
            method,
            settings,
            &StreamOptions::default(),
            &mut compiled,
            &index,
            messages.into_iter().map(Ok),
            &mut |row, extra| {
                rows.push((*row, extra.to_vec()));
                Ok(())
            },
            &mut |w| warnings.push(w),
        )
        .unwrap();
        assert_eq!(n, rows.len());
        (columns, rows, warnings)
    }

    #[test]
    fn a_silent_channel_is_predicted_through_and_reported() {
        let (columns, rows, warnings) = hover(Method::Kalman, &EstimatorSettings::default());
        let age = columns.iter().position(|c| c == "age_position").unwrap();
        let rows: Vec<_> = rows.iter().map(|(row, extra)| (row.t, row.force, extra[age])).collect();
        assert_eq!(rows.len(), 800, "a row per gyro sample, through the silence");
        let silent: Vec<&String> = warnings.iter().filter(|w| w.contains("position silent")).collect();
        assert_eq!(silent.len(), 1, "{warnings:?}");
        let oldest = rows.iter().map(|r| r.2).fold(0.0, f64::max);
        // The last sample before the silence at 0.98 s, the last row before it ends at 1.995 s.
        assert!((oldest - 1.015).abs() < 1e-9, "the position's age reached {oldest} s");
        // Hovering with no contact: the filter's force stays near zero through it.
        let worst = rows.iter().skip(40).map(|r| r.1.norm()).fold(0.0, f64::max);
        assert!(worst < 0.2, "force {worst} N while the position was silent");
    }

    #[test]
    fn the_fixed_lag_smoother_hands_every_row_on_in_order_with_its_own_ages() {
        //! Fails on: rows handed on out of order or with the ages of the
        //! instant they came out at, a window not drained at the end of the
        //! log, instants fed to the smoother that the filter does not take.
        let slow = EstimatorSettings::<6> {
            kalman: estimator::KalmanOptions {
                force_rate: Some(0.05 * estimator::SMOOTHER_FORCE_RATE_RATIO),
                ..Default::default()
            },
            ..Default::default()
        };
        let (columns, filtered, _) = hover(Method::Kalman, &slow);
        // Lag 0: the filter at the smoother's force rate, row for row.
        let now = EstimatorSettings::<6> {
            kalman: estimator::KalmanOptions { lag: Some(0.0), ..Default::default() },
            ..Default::default()
        };
        let (lag_columns, at_once, _) = hover(Method::FixedLag, &now);
        assert_eq!(lag_columns, columns);
        assert_eq!(at_once.len(), filtered.len());
        for (k, (a, b)) in at_once.iter().zip(&filtered).enumerate() {
            assert_eq!(a.0.t, b.0.t, "row {k}");
            assert!(a.0.force.iter().zip(&b.0.force).all(|(x, y)| x.to_bits() == y.to_bits()), "row {k}");
            assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()), "row {k}: ages");
        }
        // 50 ms: every row, in order, with the ages of its own instant, a
        // smoothed force (not the filter's), the last ones at the end.
        let (_, lagged, warnings) = hover(Method::FixedLag, &EstimatorSettings::default());
        assert_eq!(lagged.len(), filtered.len(), "{warnings:?}");
        let mut differs = false;
        for (k, (a, b)) in lagged.iter().zip(&filtered).enumerate() {
            assert_eq!(a.0.t, b.0.t, "row {k}");
            assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()), "row {k}: ages");
            assert_eq!(a.0.resolved.is_some(), b.0.resolved.is_some(), "row {k}");
            differs |= a.0.force != b.0.force && a.0.resolved.is_some();
        }
        assert!(differs);
    }
}
