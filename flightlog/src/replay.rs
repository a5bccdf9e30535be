//! `am estimate`: a flight log through an estimator, row by row.
//!
//! Input: CSV with a header; the columns a model needs are found by name
//! (any order, extra columns ignored): `t`, every coordinate (`x, y,
//! theta, q1..`, or `x, y, z, qw, qx, qy, qz, a1, b1, ..`), every speed
//! (`xd, yd, thetad, q1d..`, or `vx, vy, vz, wx, wy, wz, a1d, ..`) and every
//! input (`u1, u2, tau_t1, tau_t2`), names from the model's manifest. A
//! row's inputs act from that row's t until the next row (zero-order hold),
//! as in the simulator's own log. Output: `t`, the force components (`fx,
//! fy[, fz]`), `sigma_min` and `resolved`, one row per input row; NaN where
//! the method has no estimate (the dynamic estimate's first row, a skipped
//! row).
//!
//! Errors (each names its line and column, nothing is written): a missing
//! or duplicated column, a cell that is not a finite number, a row with
//! too few cells, time not strictly increasing, a negative tension, a
//! quaternion off unit norm by more than 1e-3. Warnings (reported, the run
//! goes on): a sample interval far shorter than the recent ones (the row
//! gets no estimate) and a gap (differencing restarts after it).
//!
//! The accelerometer columns `acc_x, acc_y[, acc_z]` (the specific force in
//! the body frame [m/s^2], as the simulator logs it), when all are present,
//! go to the Kalman filter and the smoother, with `--sigma-acc` or the
//! default: the TDK ICM-42688-P's noise density over a 1 kHz log's band.
//! The smoother reads the whole log, then writes every row.

use std::io::Read;

use estimator::nalgebra::SVector;
use estimator::{Error, ForceEstimator, GeneratedModel, InputKind, Model};

use estimator::{EstimatorSettings, Method};

/// At most this many problems are listed before the replay stops.
pub const MAX_REPORTED: usize = 20;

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
}

/// A replay's output: the rows and what was worth saying about them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Replayed<const NF: usize> {
    /// One row per input row.
    pub rows: Vec<Row<NF>>,
    /// What the replay noticed and did (a skipped row, a restart), by line.
    pub warnings: Vec<String>,
}

/// The column index of each quantity the model needs.
struct Columns<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    t: usize,
    q: [usize; NQ],
    v: [usize; NV],
    u: [usize; NU],
    /// The accelerometer's columns, when the log has all of them.
    acc: Option<[usize; NF]>,
}

/// The accelerometer noise `am estimate` assumes without `--sigma-acc`
/// [m/s^2]: the ICM-42688-P's density over the band of a 1 kHz log.
pub fn default_sigma_acc() -> f64 {
    estimator::sample_sigma(estimator::ICM42688P_DENSITY, 1000.0)
}

fn columns<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    header: &csv::StringRecord,
) -> Result<Columns<NQ, NV, NU, NF>, Vec<String>> {
    let mut problems = Vec::new();
    for (i, name) in header.iter().enumerate() {
        if let Some(j) = header.iter().skip(i + 1).position(|other| other.trim() == name.trim()) {
            problems.push(format!(
                "column {:?} appears twice (columns {} and {}): which one to use is ambiguous",
                name.trim(),
                i + 1,
                i + j + 2
            ));
        }
    }
    let find = |name: &str| header.iter().position(|h| h.trim() == name);
    let mut missing = Vec::new();
    let mut need = |name: &str| -> usize {
        find(name).unwrap_or_else(|| {
            missing.push(name.to_string());
            usize::MAX
        })
    };
    let t = need("t");
    let q = std::array::from_fn(|i| need(G::COORDINATES[i]));
    let v = std::array::from_fn(|i| need(G::VELOCITIES[i]));
    let u = std::array::from_fn(|i| need(G::INPUTS[i].name));
    if !missing.is_empty() {
        problems.push(format!(
            "missing column(s) {} (model {} needs t, {}, {}, {})",
            missing.join(", "),
            G::NAME,
            G::COORDINATES.join(", "),
            G::VELOCITIES.join(", "),
            G::INPUTS.iter().map(|i| i.name).collect::<Vec<_>>().join(", ")
        ));
    }
    let axes = crate::format::axes(&G::FORCE_AXES);
    let acc: Vec<Option<usize>> = axes.iter().map(|a| find(&format!("acc_{a}"))).collect();
    let acc = acc.iter().all(Option::is_some).then(|| std::array::from_fn(|k| acc[k].unwrap_or(0)));
    if problems.is_empty() {
        Ok(Columns { t, q, v, u, acc })
    } else {
        Err(problems)
    }
}

/// Replays `input` through `method`; on failure, every problem found (up
/// to [`MAX_REPORTED`]), each naming its line and column.
pub fn replay<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: Model<G, NQ, NV, NU, NF>,
    method: Method,
    settings: &EstimatorSettings<NV>,
    input: impl Read,
) -> Result<Replayed<NF>, Vec<String>> {
    // Not csv's own trimming: it drops the record positions the messages need.
    let mut reader = csv::ReaderBuilder::new().from_reader(input);
    let mut header = reader.headers().map_err(|e| vec![format!("cannot read the header: {e}")])?.clone();
    // A byte-order mark from a spreadsheet export is not part of the first name.
    if let Some(first) = header.get(0).and_then(|h| h.strip_prefix('\u{feff}')) {
        let mut fields: Vec<String> = header.iter().map(str::to_string).collect();
        fields[0] = first.to_string();
        header = csv::StringRecord::from(fields);
    }
    let cols = columns::<G, NQ, NV, NU, NF>(&header)?;
    let mut settings = *settings;
    if cols.acc.is_some() && settings.kalman.sigma_acc.is_none() {
        settings.kalman.sigma_acc = Some(default_sigma_acc());
    }
    if cols.acc.is_none() {
        settings.kalman.sigma_acc = None;
    }
    let settings = &settings;
    // The smoother's settings are checked up front by building its filter.
    let sample_by_sample = if method.is_causal() { method } else { Method::Kalman };
    let mut estimator = estimator::AnyEstimator::with_settings(sample_by_sample, model, settings)
        .map_err(|e| vec![format!("{}: {e}", method.name())])?;
    // The smoother's log, read whole before it runs.
    let mut log: Vec<estimator::SmootherSample<NQ, NV, NU, NF>> = Vec::new();
    let mut out = Replayed::default();
    let mut problems = Vec::new();
    let mut previous_t: Option<f64> = None;
    let mut record = csv::StringRecord::new();
    let nan = Row { t: f64::NAN, force: SVector::from_element(f64::NAN), sigma_min: f64::NAN, resolved: None };
    // Lines are counted here, one record per line after the header: csv's
    // own line numbers drift by one per CRLF line ending.
    for line in 2.. {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                problems.push(format!("line {line}: {e}"));
                break;
            }
        }
        let mut bad = Vec::new();
        let mut cell = |index: usize| -> f64 {
            let name = &header[index];
            match record.get(index).map(|c| c.trim().parse::<f64>()) {
                Some(Ok(v)) if v.is_finite() => v,
                Some(Ok(v)) => {
                    bad.push(format!("line {line}, column {name}: {v} is not finite"));
                    f64::NAN
                }
                Some(Err(_)) => {
                    let text: String = record.get(index).unwrap_or("").chars().take(40).collect();
                    bad.push(format!("line {line}, column {name}: {text:?} is not a number"));
                    f64::NAN
                }
                None => {
                    bad.push(format!("line {line}, column {name}: missing (the row is short)"));
                    f64::NAN
                }
            }
        };
        let t = cell(cols.t);
        let q = SVector::<f64, NQ>::from_fn(|i, _| cell(cols.q[i]));
        let v = SVector::<f64, NV>::from_fn(|i, _| cell(cols.v[i]));
        let u = SVector::<f64, NU>::from_fn(|i, _| cell(cols.u[i]));
        let acc = cols.acc.map(|a| SVector::<f64, NF>::from_fn(|k, _| cell(a[k])));
        if bad.is_empty() {
            if let Some(prev) = previous_t {
                if t <= prev {
                    bad.push(format!(
                        "line {line}: t = {t} s does not follow t = {prev} s (time must increase strictly)"
                    ));
                }
            }
            for (i, spec) in G::INPUTS.iter().enumerate() {
                if spec.kind == InputKind::Tension && u[i] < 0.0 {
                    bad.push(format!(
                        "line {line}, column {}: negative tendon tension {} N (a tendon only pulls)",
                        spec.name, u[i]
                    ));
                }
            }
        }
        if bad.is_empty() && !method.is_causal() {
            // Checked now, so that a bad row is named by its line.
            if let Err(e) = estimator::manifold::normalize::<G, NQ, NV, NU, NF>(&q) {
                let names = &G::COORDINATES[G::QUATERNION.unwrap_or(0)..][..4];
                bad.push(format!("line {line}, columns {}: {e}", names.join(", ")));
            }
            log.push(estimator::SmootherSample { t, q, v, u, acc });
            previous_t = Some(t);
        } else if bad.is_empty() {
            let restarts = estimator.restarts();
            match estimator.update_with_accelerometer(t, &q, &v, &u, acc.as_ref()) {
                Ok(Some(e)) => {
                    out.rows.push(Row { t, force: e.force, sigma_min: e.sigma_min(), resolved: Some(e.resolved()) })
                }
                Ok(None) => {
                    if estimator.restarts() != restarts {
                        out.warnings.push(format!(
                            "line {line}: a gap of {} s in the sample times; differencing restarts here",
                            t - previous_t.unwrap_or(t)
                        ));
                    }
                    out.rows.push(Row { t, ..nan });
                }
                Err(e @ Error::FilterDiverged { .. }) => {
                    out.warnings.push(format!("line {line}: {e}; it restarts at the next row"));
                    estimator.reset();
                    out.rows.push(Row { t, ..nan });
                }
                Err(e @ Error::IrregularInterval { .. }) => {
                    out.warnings.push(format!("line {line}: {e}; the row has no estimate"));
                    out.rows.push(Row { t, ..nan });
                }
                Err(e @ Error::QuaternionNotUnit { .. }) => {
                    let names = &G::COORDINATES[G::QUATERNION.unwrap_or(0)..][..4];
                    bad.push(format!("line {line}, columns {}: {e}", names.join(", ")));
                }
                Err(e) => bad.push(format!("line {line}: {e}")),
            }
            previous_t = Some(t);
        }
        problems.extend(bad);
        if problems.len() >= MAX_REPORTED {
            problems.truncate(MAX_REPORTED);
            problems.push(format!("stopped after {MAX_REPORTED} problems"));
            break;
        }
    }
    if !method.is_causal() && problems.is_empty() {
        match smooth_log(model, settings, &log) {
            Ok(rows) => out.rows = rows,
            // Rows are read one per line after the header.
            Err(e) => problems.push(format!("line {}: {}: {}", e.sample + 2, method.name(), e.error)),
        }
    }
    if out.rows.is_empty() && problems.is_empty() {
        problems.push("the log has no data rows".into());
    }
    if problems.is_empty() {
        Ok(out)
    } else {
        Err(problems)
    }
}

/// Writes the output CSV: t, force components, sigma_min, resolved (1/0, NaN without an estimate).
pub fn write<const NF: usize>(rows: &[Row<NF>], axes: &[&str; NF], out: impl std::io::Write) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    let mut header = vec!["t".to_string()];
    header.extend(axes.iter().map(|a| a.to_string()));
    header.push("sigma_min".into());
    header.push("resolved".into());
    w.write_record(&header)?;
    let mut numbers = crate::format::Numbers::default();
    for row in rows {
        let resolved = row.resolved.map_or(f64::NAN, |r| f64::from(u8::from(r)));
        for v in std::iter::once(row.t).chain(row.force.iter().copied()).chain([row.sigma_min, resolved]) {
            w.write_field(numbers.format(v))?;
        }
        w.write_record(std::iter::empty::<&[u8]>())?;
    }
    w.flush()?;
    Ok(())
}

/// The smoother over a whole log, one row per sample.
fn smooth_log<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: Model<G, NQ, NV, NU, NF>,
    settings: &EstimatorSettings<NV>,
    log: &[estimator::SmootherSample<NQ, NV, NU, NF>],
) -> Result<Vec<Row<NF>>, estimator::SampleError> {
    use estimator::KalmanSmoother;
    let model =
        model.with_resolution(settings.resolution).map_err(|error| estimator::SampleError { sample: 0, error })?;
    let estimates = G::Kalman::smooth(model, settings.kalman.settings::<G, NQ, NU, NF>(), log)?;
    Ok(log
        .iter()
        .zip(estimates)
        .map(|(s, e)| match e {
            Some(e) => Row { t: s.t, force: e.force, sigma_min: e.sigma_min(), resolved: Some(e.resolved()) },
            None => Row { t: s.t, force: SVector::from_element(f64::NAN), sigma_min: f64::NAN, resolved: None },
        })
        .collect())
}
