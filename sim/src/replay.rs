//! `am estimate`: a flight log through an estimator, row by row.
//!
//! Input: CSV with a header; the columns a model needs are found by name
//! (any order, extra columns ignored): `t`, every coordinate (`x, y,
//! theta, q1..`), every rate (`xd, yd, thetad, q1d..`) and every input
//! (`u1, u2, tau_t1, tau_t2`), names from the model's manifest. A row's
//! inputs act from that row's t until the next row (zero-order hold), as in
//! the simulator's own log. Output: `t`, the force components (`fx, fy`)
//! and `sigma_min`, one row per input row; NaN where the method has no
//! estimate yet (the dynamic estimate's first row).

use std::io::Read;

use estimator::nalgebra::SVector;
use estimator::{GeneratedModel, InputKind, Model};

use crate::log::rate_column;
use crate::methods::{EstimatorSettings, Method};

/// At most this many problems are listed before the replay stops.
pub const MAX_REPORTED: usize = 20;

/// One output row: t, force (dim NF), sigma_min.
pub type Row<const NF: usize> = (f64, SVector<f64, NF>, f64);

/// The column index of each quantity the model needs.
struct Columns<const NQ: usize, const NU: usize> {
    t: usize,
    q: [usize; NQ],
    qd: [usize; NQ],
    u: [usize; NU],
}

fn columns<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    header: &csv::StringRecord,
) -> Result<Columns<NQ, NU>, String> {
    let find = |name: &str| header.iter().position(|h| h.trim() == name);
    let mut missing = Vec::new();
    let mut need = |name: String| -> usize {
        find(&name).unwrap_or_else(|| {
            missing.push(name);
            usize::MAX
        })
    };
    let t = need("t".into());
    let q = std::array::from_fn(|i| need(G::COORDINATES[i].to_string()));
    let qd = std::array::from_fn(|i| need(rate_column(G::COORDINATES[i])));
    let u = std::array::from_fn(|i| need(G::INPUTS[i].name.to_string()));
    if !missing.is_empty() {
        return Err(format!(
            "missing column(s) {} (model {} needs t, {} and their rates, {})",
            missing.join(", "),
            G::NAME,
            G::COORDINATES.join(", "),
            G::INPUTS.iter().map(|i| i.name).collect::<Vec<_>>().join(", ")
        ));
    }
    Ok(Columns { t, q, qd, u })
}

/// Replays `input` through `method`; on failure, every problem found (up
/// to [`MAX_REPORTED`]), each naming its line and column.
pub fn replay<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: Model<G, NQ, NU, NF>,
    method: Method,
    settings: &EstimatorSettings<NQ>,
    input: impl Read,
) -> Result<Vec<Row<NF>>, Vec<String>> {
    // Not csv's own trimming: it drops the record positions the messages need.
    let mut reader = csv::ReaderBuilder::new().from_reader(input);
    let header = reader.headers().map_err(|e| vec![format!("cannot read the header: {e}")])?.clone();
    let cols = columns::<G, NQ, NU, NF>(&header).map_err(|e| vec![e])?;
    let mut estimator = method.build(model, settings).map_err(|e| vec![format!("{}: {e}", method.name())])?;
    let mut rows = Vec::new();
    let mut problems = Vec::new();
    let mut previous_t: Option<f64> = None;
    let mut record = csv::StringRecord::new();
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
                    bad.push(format!(
                        "line {line}, column {name}: {:?} is not a number",
                        record.get(index).unwrap_or("")
                    ));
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
        let qd = SVector::<f64, NQ>::from_fn(|i, _| cell(cols.qd[i]));
        let u = SVector::<f64, NU>::from_fn(|i, _| cell(cols.u[i]));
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
        if bad.is_empty() {
            match estimator.update(t, &q, &qd, &u) {
                Ok(Some(e)) => rows.push((t, e.force, e.sigma_min())),
                Ok(None) => rows.push((t, SVector::from_element(f64::NAN), f64::NAN)),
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
    if rows.is_empty() && problems.is_empty() {
        problems.push("the log has no data rows".into());
    }
    if problems.is_empty() {
        Ok(rows)
    } else {
        Err(problems)
    }
}

/// Writes the output CSV: t, force components, sigma_min.
pub fn write<const NF: usize>(rows: &[Row<NF>], axes: &[&str; NF], out: impl std::io::Write) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    let mut header = vec!["t".to_string()];
    header.extend(axes.iter().map(|a| a.to_string()));
    header.push("sigma_min".into());
    w.write_record(&header)?;
    let mut buf = ryu::Buffer::new();
    for (t, f, s) in rows {
        for v in std::iter::once(t).chain(f.iter()).chain(std::iter::once(s)) {
            w.write_field(crate::log::format_f64(&mut buf, *v))?;
        }
        w.write_record(std::iter::empty::<&[u8]>())?;
    }
    w.flush()?;
    Ok(())
}
