//! `am estimate`: a flight log through an estimator, row by row.
//!
//! Input: a CSV log ([`crate::csv_log`]): `t`, every coordinate, every
//! speed and every input by the model's names, any order, extra columns
//! ignored. A row's inputs act from that row's t until the next row
//! (zero-order hold), as in the simulator's own log. Output: `t`, the
//! force components (`fx, fy[, fz]`), `sigma_min` and `resolved`, one row
//! per input row; NaN where the method has no estimate (the dynamic
//! estimate's first row, a skipped row).
//!
//! Every causal method streams: each output row is handed on as soon as
//! its input row is read, so memory does not grow with the log. The
//! smoother needs the whole log: it holds every row, within
//! [`SMOOTHER_MEMORY_LIMIT`], and is refused, with the size it would need,
//! beyond it.
//!
//! Errors (each names its line and column; the run stops and its output is
//! not kept): a missing or duplicated column, a cell that is not a finite
//! number, a row with too few cells, a line too long, time not strictly
//! increasing, a negative tension, a quaternion off unit norm by more than
//! `QUATERNION_TOLERANCE`. Warnings (the run goes on; the row gets no
//! estimate): a value outside the model's plausibility bounds (a unit
//! mistake, a corrupted row), a time that jumps further than a sample
//! interval may, a sample interval far shorter than the recent ones, a
//! gap or a jump after which the estimator restarts, a diverged Kalman
//! filter (it restarts at the next row).
//!
//! The accelerometer columns `acc_x, acc_y[, acc_z]` (the specific force in
//! the body frame [m/s^2], as the simulator logs it), when all are present,
//! go to the Kalman filter and the smoother, with `--sigma-acc` or the
//! default: the TDK ICM-42688-P's noise density over a 1 kHz log's band.

use std::io::{self, Read, Write};

use estimator::nalgebra::SVector;
use estimator::{
    AnyEstimator, Error, FixedLag, ForceEstimator, Fresh, GeneratedModel, KalmanSmoother, Model, Smoothed,
    SmootherSample,
};
use estimator::{EstimatorSettings, Method};

use crate::csv_log::{CsvLog, LogSample};
use crate::lagged_rows::LaggedRows;

/// At most this many problems are listed before the replay stops.
pub const MAX_REPORTED: usize = 20;

/// The memory the smoother may hold a log in by default [bytes]: 4 GiB, a
/// sixth of this project's 24 GiB machines. About 10 KB per row for
/// spatial4 (its covariance-sized gain), 2 KB for planar4: 400,000 and
/// 2,000,000 rows.
pub const SMOOTHER_MEMORY_LIMIT: usize = 4 << 30;

/// The bounds of one replay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// The memory the smoother may hold the log in [bytes].
    pub smoother_memory: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self { smoother_memory: SMOOTHER_MEMORY_LIMIT }
    }
}

/// One output row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row<const NF: usize> {
    /// The row's time [s].
    pub t: f64,
    /// The estimate [N]; NaN without one.
    pub force: SVector<f64, NF>,
    /// Smallest singular value of J_EE^T at the row; NaN without an estimate.
    pub sigma_min: f64,
    /// Whether every force direction was resolved (None without an estimate).
    pub resolved: Option<bool>,
    /// The Kalman filter's thrust-scale estimate when it estimates one
    /// (`--estimate-thrust-scale`); NaN otherwise.
    pub thrust_scale: f64,
}

impl<const NF: usize> Row<NF> {
    pub(crate) fn empty(t: f64) -> Self {
        Self { t, force: SVector::from_element(f64::NAN), sigma_min: f64::NAN, resolved: None, thrust_scale: f64::NAN }
    }

    pub(crate) fn of(t: f64, e: Option<&estimator::Estimate<NF>>) -> Self {
        match e {
            Some(e) => Self {
                t,
                force: e.force,
                sigma_min: e.sigma_min(),
                resolved: Some(e.resolved()),
                thrust_scale: f64::NAN,
            },
            None => Self::empty(t),
        }
    }
}

/// A replay's output, collected: the rows and what was worth saying.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Replayed<const NF: usize> {
    /// One row per input row.
    pub rows: Vec<Row<NF>>,
    /// What the replay noticed and did (a skipped row, a restart), by line.
    pub warnings: Vec<String>,
}

/// The accelerometer noise `am estimate` assumes without `--sigma-acc`
/// [m/s^2]: the ICM-42688-P's density over the band of a 1 kHz log.
pub fn default_sigma_acc() -> f64 {
    estimator::sample_sigma(estimator::ICM42688P_DENSITY, 1000.0)
}

/// Replays `input` through `method`, collecting the rows and warnings (for
/// tests and bindings; `am estimate` streams with [`replay_into`]).
pub fn replay<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: Model<G, NQ, NV, NU, NF>,
    method: Method,
    settings: &EstimatorSettings<NV>,
    input: impl Read,
) -> Result<Replayed<NF>, Vec<String>> {
    let mut out = Replayed::default();
    let mut warnings = Vec::new();
    replay_into(
        model,
        method,
        settings,
        &Limits::default(),
        input,
        &mut |row| {
            out.rows.push(*row);
            Ok(())
        },
        &mut |w| warnings.push(w),
    )?;
    out.warnings = warnings;
    Ok(out)
}

/// Replays `input` through `method`, handing every output row to `rows` as
/// it is made (a causal method streams; the smoother hands its rows on at
/// the end) and every warning to `warn`. Returns the number of rows, or
/// every problem found (up to [`MAX_REPORTED`]), each naming its line and
/// column; then the rows handed on must be discarded.
pub fn replay_into<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: Model<G, NQ, NV, NU, NF>,
    method: Method,
    settings: &EstimatorSettings<NV>,
    limits: &Limits,
    input: impl Read,
    rows: &mut dyn FnMut(&Row<NF>) -> io::Result<()>,
    warn: &mut dyn FnMut(String),
) -> Result<usize, Vec<String>> {
    let mut log = CsvLog::<_, G, NQ, NV, NU, NF>::open(input)?;
    let accelerometer = log.has_accelerometer();
    replay_samples(
        model,
        method,
        settings,
        limits,
        accelerometer,
        "line",
        core::iter::from_fn(|| log.next_sample()),
        rows,
        warn,
    )
}

/// Replays samples from any source (a CSV's rows, a binding's arrays)
/// exactly as [`replay_into`] replays a CSV: `noun` names a sample's place
/// in the messages (`line` for a file, `sample` for an array's row index),
/// and `accelerometer` says whether the samples carry its reading.
#[allow(clippy::too_many_arguments)] // replay_into's arguments and the source's two facts
pub fn replay_samples<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: Model<G, NQ, NV, NU, NF>,
    method: Method,
    settings: &EstimatorSettings<NV>,
    limits: &Limits,
    accelerometer: bool,
    noun: &'static str,
    samples: impl Iterator<Item = Result<LogSample<NQ, NV, NU, NF>, Vec<String>>>,
    rows: &mut dyn FnMut(&Row<NF>) -> io::Result<()>,
    warn: &mut dyn FnMut(String),
) -> Result<usize, Vec<String>> {
    let mut settings = *settings;
    if !accelerometer {
        settings.kalman.sigma_acc = None;
    } else if settings.kalman.sigma_acc.is_none() {
        settings.kalman.sigma_acc = Some(default_sigma_acc());
    }
    let model = model.with_resolution(settings.resolution).map_err(|e| vec![format!("{}: {e}", method.name())])?;
    if method == Method::FixedLag {
        return replay_fixed_lag(model, &settings, noun, samples, rows, warn);
    }
    // The smoother's settings are checked up front by building its filter.
    let sample_by_sample = if method.is_causal() { method } else { Method::Kalman };
    let mut estimator = AnyEstimator::with_settings(sample_by_sample, model, &settings)
        .map_err(|e| vec![format!("{}: {e}", method.name())])?;
    let mut problems = Vec::new();
    let mut count = 0usize;
    // The smoother's log, held whole (each row's line beside it), and the
    // rows it leaves out.
    let mut held: Vec<SmootherSample<NQ, NV, NU, NF>> = Vec::new();
    let mut held_lines: Vec<u64> = Vec::new();
    let mut left_out: Vec<(usize, f64)> = Vec::new();
    // The row as read (its line too) and what the smoother holds of it.
    let per_row = core::mem::size_of::<u64>() + <G::Kalman as KalmanSmoother<G, NQ, NV, NU, NF>>::BYTES_PER_SAMPLE;
    // The time of the last row an estimator took (for the restart messages).
    let mut taken_t: Option<f64> = None;
    // The smoother's rows are judged in time as a causal estimator judges them.
    let mut clock = estimator::timing::Clock::default();
    for next in samples {
        let s: LogSample<NQ, NV, NU, NF> = match next {
            Ok(s) => s,
            Err(mut bad) => {
                problems.append(&mut bad);
                if problems.len() >= MAX_REPORTED {
                    break;
                }
                continue;
            }
        };
        let line = Place { noun, number: s.line };
        if !method.is_causal() {
            match smoother_screen(&model, &s, &mut clock) {
                Screen::Take => {
                    if (held.len() + 1).saturating_mul(per_row) > limits.smoother_memory {
                        return Err(vec![format!(
                            "{line}: the smoother holds every row, {per_row} bytes each for {}: {} rows would \
                             exceed its {:.3} GB; smooth a shorter stretch of the log, or use --method kalman, which streams",
                            G::NAME,
                            held.len() + 1,
                            limits.smoother_memory as f64 / 1e9
                        )]);
                    }
                    if held.try_reserve(1).is_err() || held_lines.try_reserve(1).is_err() {
                        return Err(vec![format!(
                            "{line}: out of memory holding {} rows for the smoother",
                            held.len()
                        )]);
                    }
                    held.push(SmootherSample { t: s.t, q: s.q, v: s.v, u: s.u, acc: s.acc });
                    held_lines.push(line.number);
                    taken_t = Some(s.t);
                }
                Screen::Warn(w) => {
                    warn(format!("{line}: {w}; the row has no estimate"));
                    left_out.push((count, s.t));
                }
                Screen::Problem(p) if p.starts_with("column") => problems.push(format!("{line}, {p}")),
                Screen::Problem(p) => problems.push(format!("{line}: {p}")),
            }
            count += 1;
        } else {
            let restarts = estimator.restarts();
            let row = match estimator.update_with_accelerometer(s.t, &s.q, &s.v, &s.u, s.acc.as_ref()) {
                Ok(e) => {
                    let mut row = Row::of(s.t, e);
                    if e.is_none() && estimator.restarts() != restarts {
                        warn(format!(
                            "{line}: a gap of {} s in the sample times; differencing restarts here",
                            s.t - taken_t.unwrap_or(s.t)
                        ));
                    }
                    taken_t = Some(s.t);
                    let estimated = row.resolved.is_some() && settings.reports_thrust_scale(method);
                    if let (AnyEstimator::Kalman(k), true) = (&estimator, estimated) {
                        row.thrust_scale = estimator::KalmanFilter::thrust_scale(k);
                    }
                    Some(row)
                }
                Err(e @ Error::FilterDiverged { .. }) => {
                    warn(format!("{line}: {e}; it restarts at the next row"));
                    estimator.reset();
                    Some(Row::empty(s.t))
                }
                Err(e) => match refusal::<G, NQ, NV, NU, NF>(e, line) {
                    Refusal::Warn(w) => {
                        warn(w);
                        Some(Row::empty(s.t))
                    }
                    Refusal::Problem(p) => {
                        problems.push(p);
                        None
                    }
                },
            };
            if let (Some(row), true) = (row, problems.is_empty()) {
                rows(&row).map_err(|e| vec![format!("writing the estimates: {e}")])?;
            }
            count += 1;
        }
        if problems.len() >= MAX_REPORTED {
            break;
        }
    }
    verdict(problems, count)?;
    if !method.is_causal() {
        smooth_rows(model, &settings, &held, (noun, &held_lines), &left_out, count, rows)?;
    }
    Ok(count)
}

/// The fixed-lag smoother over samples: streaming, each row handed on
/// `lag` after its own (the last ones at the end), in the input's order.
/// The rows waiting for their estimate are the smoother's window plus the
/// refused rows among them: bounded memory.
fn replay_fixed_lag<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: Model<G, NQ, NV, NU, NF>,
    settings: &EstimatorSettings<NV>,
    noun: &'static str,
    samples: impl Iterator<Item = Result<LogSample<NQ, NV, NU, NF>, Vec<String>>>,
    rows: &mut dyn FnMut(&Row<NF>) -> io::Result<()>,
    warn: &mut dyn FnMut(String),
) -> Result<usize, Vec<String>> {
    let mut smoother = settings.fixed_lag(model).map_err(|e| vec![format!("{}: {e}", Method::FixedLag.name())])?;
    let mut waiting = LaggedRows::default();
    let mut problems = Vec::new();
    let mut count = 0usize;
    // What one update hands on (a sample at a time at a uniform rate).
    let mut handed: Vec<Smoothed<NF>> = Vec::new();
    let write_error = |e: io::Error| vec![format!("writing the estimates: {e}")];
    for next in samples {
        let s = match next {
            Ok(s) => s,
            Err(mut bad) => {
                problems.append(&mut bad);
                if problems.len() >= MAX_REPORTED {
                    break;
                }
                continue;
            }
        };
        let line = Place { noun, number: s.line };
        let restarts = smoother.restarts();
        handed.clear();
        let taken =
            match smoother.update_fresh(s.t, &s.q, &s.v, &s.u, s.acc.as_ref(), &Fresh::all(s.acc.is_some()), &mut |e| {
                handed.push(e)
            }) {
                Ok(()) => {
                    if smoother.restarts() != restarts {
                        warn(format!("{line}: a gap in the sample times; the filter restarts here"));
                    }
                    true
                }
                Err(e @ Error::FilterDiverged { .. }) => {
                    warn(format!("{line}: {e}; the row has no estimate and the filter restarts at the next row"));
                    true
                }
                Err(e) => match refusal::<G, NQ, NV, NU, NF>(e, line) {
                    Refusal::Warn(w) => {
                        warn(w);
                        false
                    }
                    Refusal::Problem(p) => {
                        problems.push(p);
                        count += 1;
                        if problems.len() >= MAX_REPORTED {
                            break;
                        }
                        continue;
                    }
                },
            };
        waiting.push(s.t, true, taken);
        // After a problem the rows are not kept: they are still handed on,
        // so that the waiting ones stay bounded.
        let live = problems.is_empty();
        for e in handed.drain(..) {
            waiting.hand_on(Some(e), &mut |row| if live { rows(row) } else { Ok(()) }).map_err(write_error)?;
        }
        count += 1;
    }
    verdict(problems, count)?;
    smoother.finish(&mut |e| handed.push(e));
    for e in handed.drain(..).map(Some).chain([None]) {
        waiting.hand_on(e, &mut |row| rows(row)).map_err(write_error)?;
    }
    if smoother.shortened() > 0 {
        warn(format!(
            "{} rows were estimated with less than the {} s lag: the rate exceeded the {} Hz the window is sized for",
            smoother.shortened(),
            smoother.lag(),
            estimator::MAX_SAMPLE_RATE
        ));
    }
    Ok(count)
}

/// The end of a replay's reading: the problems found (capped, with a
/// note when they were), or one when the log held no data row.
fn verdict(mut problems: Vec<String>, count: usize) -> Result<(), Vec<String>> {
    if problems.len() >= MAX_REPORTED {
        problems.truncate(MAX_REPORTED);
        problems.push(format!("stopped after {MAX_REPORTED} problems"));
    }
    if problems.is_empty() && count == 0 {
        problems.push("the log has no data rows".into());
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems)
    }
}

fn negative_tension(value: f64) -> String {
    format!("negative tendon tension {value} N (a tendon only pulls)")
}

/// What a sample an estimator refused means for the replay.
enum Refusal {
    /// The row gets no estimate; the run goes on (the message to warn).
    Warn(String),
    /// The log's problem: the run stops (the message).
    Problem(String),
}

/// How a replay treats an estimator's refusal of the sample at `line`.
fn refusal<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    e: Error,
    line: Place,
) -> Refusal {
    match e {
        Error::IrregularInterval { .. } | Error::Implausible { .. } | Error::TimeJump { .. } => {
            Refusal::Warn(format!("{line}: {e}; the row has no estimate"))
        }
        Error::TimeNotIncreasing { previous, current } => Refusal::Problem(format!(
            "{line}: t = {current} s does not follow t = {previous} s (time must increase strictly)"
        )),
        Error::QuaternionNotUnit { .. } => {
            let names = &G::COORDINATES[G::QUATERNION.unwrap_or(0)..][..4];
            Refusal::Problem(format!("{line}, columns {}: {e}", names.join(", ")))
        }
        Error::NegativeTension { input, value, .. } => {
            Refusal::Problem(format!("{line}, column {input}: {}", negative_tension(value)))
        }
        e => Refusal::Problem(format!("{line}: {e}")),
    }
}

/// What the smoother's screen says of a row.
enum Screen {
    Take,
    Warn(String),
    Problem(String),
}

/// The checks the causal estimators make of each sample, made before the
/// smoother holds the row: implausible values are left out with a
/// warning; a negative tension, an off-unit quaternion or time going
/// backwards are the log's problems.
fn smoother_screen<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    s: &LogSample<NQ, NV, NU, NF>,
    clock: &mut estimator::timing::Clock,
) -> Screen {
    let checked = estimator::check_sample(model, s.t, &s.q, &s.v, &s.u).and_then(|()| match &s.acc {
        Some(a) => {
            let bound = model.plausibility().max_acceleration;
            match a.iter().position(|x| x.abs() > bound) {
                Some(index) => {
                    Err(Error::Implausible { field: "acc", index, value: a[index], bound, limit: "max_acceleration" })
                }
                None => Ok(()),
            }
        }
        None => Ok(()),
    });
    let max_interval = model.plausibility().max_interval;
    let checked = checked.and_then(|()| match clock.judge(s.t, max_interval) {
        Ok(_) => Ok(()),
        Err(e) => {
            clock.refuse(s.t, max_interval);
            Err(e)
        }
    });
    match checked {
        Ok(()) => {
            clock.accept(s.t);
            Screen::Take
        }
        Err(e @ (Error::Implausible { .. } | Error::TimeJump { .. })) => Screen::Warn(e.to_string()),
        Err(Error::TimeNotIncreasing { previous, current }) => {
            Screen::Problem(format!("t = {current} s does not follow t = {previous} s (time must increase strictly)"))
        }
        Err(e @ Error::QuaternionNotUnit { .. }) => {
            let names = &G::COORDINATES[G::QUATERNION.unwrap_or(0)..][..4];
            Screen::Problem(format!("columns {}: {e}", names.join(", ")))
        }
        Err(Error::NegativeTension { input, value, .. }) => {
            Screen::Problem(format!("column {input}: {}", negative_tension(value)))
        }
        Err(e) => Screen::Problem(e.to_string()),
    }
}

/// The smoother over the rows it held; every input row gets an output row
/// (those left out, none).
fn smooth_rows<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: Model<G, NQ, NV, NU, NF>,
    settings: &EstimatorSettings<NV>,
    held: &[SmootherSample<NQ, NV, NU, NF>],
    (noun, lines): (&'static str, &[u64]),
    left_out: &[(usize, f64)],
    count: usize,
    rows: &mut dyn FnMut(&Row<NF>) -> io::Result<()>,
) -> Result<(), Vec<String>> {
    let estimates = G::Kalman::smooth(model, settings.kalman.settings::<G, NQ, NU, NF>(), held).map_err(|e| {
        let line = Place { noun, number: lines.get(e.sample).copied().unwrap_or(0) };
        vec![format!("{line}: smoother: {}", e.error)]
    })?;
    let (mut next_held, mut skipped) = (0usize, left_out.iter().peekable());
    let write = |e| vec![format!("writing the estimates: {e}")];
    for index in 0..count {
        if let Some(&&(_, t)) = skipped.peek().filter(|(i, _)| *i == index) {
            skipped.next();
            // A row left out keeps its place and its time, with no estimate.
            rows(&Row::empty(t)).map_err(write)?;
            continue;
        }
        rows(&Row::of(held[next_held].t, estimates[next_held].as_ref())).map_err(write)?;
        next_held += 1;
    }
    Ok(())
}

/// Where a sample sits in its source, as the messages name it.
#[derive(Clone, Copy)]
struct Place {
    noun: &'static str,
    number: u64,
}

impl core::fmt::Display for Place {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} {}", self.noun, self.number)
    }
}

/// Writes estimate rows as CSV: `t`, the force components, `sigma_min`,
/// `resolved` (1/0, NaN without an estimate).
pub struct EstimateWriter<W: Write> {
    csv: csv::Writer<W>,
    numbers: crate::format::Numbers,
}

impl<W: Write> EstimateWriter<W> {
    /// A writer of rows with force axes `axes`; writes the header.
    pub fn new<const NF: usize>(out: W, axes: &[&str; NF]) -> Result<Self, csv::Error> {
        Self::with_extra(out, axes, &[])
    }

    /// A writer whose rows carry `extra` columns after `resolved`.
    pub fn with_extra<const NF: usize>(out: W, axes: &[&str; NF], extra: &[String]) -> Result<Self, csv::Error> {
        let mut csv = csv::Writer::from_writer(out);
        let mut header = vec!["t".to_string()];
        header.extend(axes.iter().map(|a| a.to_string()));
        header.push("sigma_min".into());
        header.push("resolved".into());
        header.extend(extra.iter().cloned());
        csv.write_record(&header)?;
        Ok(Self { csv, numbers: crate::format::Numbers::default() })
    }

    /// One row.
    pub fn row<const NF: usize>(&mut self, row: &Row<NF>) -> Result<(), csv::Error> {
        self.row_with(row, &[])
    }

    /// One row with its extra values.
    pub fn row_with<const NF: usize>(&mut self, row: &Row<NF>, extra: &[f64]) -> Result<(), csv::Error> {
        let resolved = row.resolved.map_or(f64::NAN, |r| f64::from(u8::from(r)));
        let fixed = std::iter::once(row.t).chain(row.force.iter().copied()).chain([row.sigma_min, resolved]);
        for v in fixed.chain(extra.iter().copied()) {
            self.csv.write_field(self.numbers.format(v))?;
        }
        self.csv.write_record(std::iter::empty::<&[u8]>())
    }

    /// Flushes what was written.
    pub fn flush(&mut self) -> io::Result<()> {
        self.csv.flush()
    }
}

/// Writes the output CSV of collected rows.
pub fn write<const NF: usize>(rows: &[Row<NF>], axes: &[&str; NF], out: impl Write) -> Result<(), csv::Error> {
    let mut w = EstimateWriter::new(out, axes)?;
    for row in rows {
        w.row(row)?;
    }
    w.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator::planar4::{Model, Planar4};

    fn hover(rows: usize) -> String {
        let cols = "t,x,y,theta,q1,q2,q3,q4,xd,yd,thetad,q1d,q2d,q3d,q4d,u1,u2,tau_t1,tau_t2";
        let mut s = format!("{cols}\n");
        for k in 0..rows {
            s.push_str(&format!("{},0,0,0,0,0,0,0,0,0,0,0,0,0,0,2.65,2.65,0,0\n", k as f64 * 1e-3));
        }
        s
    }

    /// Fails on: a smoother that allocates a long log whole before saying
    /// it does not fit (10 M rows aborted the process), a limit that does
    /// not name the size.
    #[test]
    fn the_smoother_stops_at_its_memory_limit_with_the_size() {
        let log = hover(1000);
        let run = |bytes| {
            replay_into::<Planar4, 7, 7, 4, 2>(
                Model::with_defaults(),
                Method::Smoother,
                &EstimatorSettings::default(),
                &Limits { smoother_memory: bytes },
                log.as_bytes(),
                &mut |_| Ok(()),
                &mut |_| {},
            )
        };
        assert_eq!(run(SMOOTHER_MEMORY_LIMIT), Ok(1000));
        let err = run(100_000).unwrap_err();
        assert_eq!(err.len(), 1);
        assert!(
            err[0].contains("rows would exceed its 0.000 GB") && err[0].contains("bytes each for planar4"),
            "{err:?}"
        );
    }

    /// Fails on: a causal replay that holds its rows (it must hand each on
    /// as it is read, a few lines behind the reader at most, so memory does
    /// not grow with the log).
    #[test]
    fn a_causal_method_hands_each_row_on_as_it_is_read() {
        use std::cell::Cell;
        /// Serves the log one line per read, noting how far it has served.
        struct OneLine<'a> {
            lines: std::str::Lines<'a>,
            served: &'a Cell<usize>,
        }
        impl Read for OneLine<'_> {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                let Some(line) = self.lines.next() else { return Ok(0) };
                self.served.set(self.served.get() + 1);
                let bytes = format!("{line}\n").into_bytes();
                buf[..bytes.len()].copy_from_slice(&bytes);
                Ok(bytes.len())
            }
        }
        let log = hover(5000);
        let served = Cell::new(0);
        let (mut handed, mut most_behind) = (0usize, 0usize);
        replay_into::<Planar4, 7, 7, 4, 2>(
            Model::with_defaults(),
            Method::Momentum,
            &EstimatorSettings::default(),
            &Limits::default(),
            OneLine { lines: log.lines(), served: &served },
            &mut |_| {
                handed += 1;
                // Lines served beyond the header and the rows handed on.
                most_behind = most_behind.max(served.get() - 1 - handed);
                Ok(())
            },
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(handed, 5000);
        assert!(most_behind <= 2, "the replay ran {most_behind} rows ahead of its output");
    }
}
