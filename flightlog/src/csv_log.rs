//! A CSV log with the model's column names: its header checked (every
//! column the model needs, none twice, a byte-order mark dropped), then one
//! sample per row, each cell parsed and named by its line and column when
//! it is not a finite number. Lines are bounded and numbered by
//! [`crate::lines`]. Reads as it goes: memory does not grow with the log.

use std::io::Read;

use estimator::nalgebra::SVector;
use estimator::GeneratedModel;

use crate::lines::{LineNumbers, NumberedRead};

/// One row of a log, as the model reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogSample<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// The row's line in the file (1-based, the header is line 1).
    pub line: u64,
    /// Time [s].
    pub t: f64,
    /// Coordinates.
    pub q: SVector<f64, NQ>,
    /// Speeds.
    pub v: SVector<f64, NV>,
    /// The input applied from t until the next row.
    pub u: SVector<f64, NU>,
    /// The accelerometer's reading, when the log has its columns.
    pub acc: Option<SVector<f64, NF>>,
}

/// The column index of each quantity the model needs.
struct Columns<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    /// None in a table of poses without times: the row's ordinal.
    t: Option<usize>,
    q: [usize; NQ],
    /// None in a table of poses without speeds: zero.
    v: Option<[usize; NV]>,
    u: [usize; NU],
    /// The accelerometer's columns, when the log has all of them.
    acc: Option<[usize; NF]>,
}

/// A CSV log being read for model `G`.
pub struct CsvLog<R: Read, G, const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    reader: csv::Reader<NumberedRead<R>>,
    lines: LineNumbers,
    header: csv::StringRecord,
    columns: Columns<NQ, NV, NU, NF>,
    record: csv::StringRecord,
    /// Rows read so far.
    rows: u64,
    _model: core::marker::PhantomData<G>,
}

impl<
        R: Read,
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    > CsvLog<R, G, NQ, NV, NU, NF>
{
    /// Reads and checks the header; every problem it has, on failure.
    pub fn open(input: R) -> Result<Self, Vec<String>> {
        Self::open_with(input, false)
    }

    /// A table of static poses: as [`Self::open`], but `t` may be left out
    /// (each row's t is then its ordinal, from 1) and so may the speeds,
    /// all of them (zero: the poses are still).
    pub fn open_poses(input: R) -> Result<Self, Vec<String>> {
        Self::open_with(input, true)
    }

    fn open_with(input: R, poses: bool) -> Result<Self, Vec<String>> {
        let (numbered, lines) = NumberedRead::new(input);
        // Not csv's own trimming: it drops the record positions the messages need.
        let mut reader = csv::ReaderBuilder::new().from_reader(numbered);
        let mut header = reader.headers().map_err(|e| vec![format!("cannot read the header: {e}")])?.clone();
        // A byte-order mark from a spreadsheet export is not part of the first name.
        if let Some(first) = header.get(0).and_then(|h| h.strip_prefix('\u{feff}')) {
            let mut fields: Vec<String> = header.iter().map(str::to_string).collect();
            fields[0] = first.to_string();
            header = csv::StringRecord::from(fields);
        }
        let columns = columns::<G, NQ, NV, NU, NF>(&header, poses)?;
        Ok(Self {
            reader,
            lines,
            header,
            columns,
            record: csv::StringRecord::new(),
            rows: 0,
            _model: core::marker::PhantomData,
        })
    }

    /// Whether the log has a `t` column (a table of poses may not).
    pub fn has_times(&self) -> bool {
        self.columns.t.is_some()
    }

    /// Whether the log has the speeds' columns (a table of poses may not).
    pub fn has_speeds(&self) -> bool {
        self.columns.v.is_some()
    }

    /// Whether the log has the accelerometer's columns.
    pub fn has_accelerometer(&self) -> bool {
        self.columns.acc.is_some()
    }

    /// The next row: `None` at the end; `Err` with every problem of a row
    /// (a cell that is not a finite number, a short row) or of the file (a
    /// line too long, an unreadable record), each naming its line.
    pub fn next_sample(&mut self) -> Option<Result<LogSample<NQ, NV, NU, NF>, Vec<String>>> {
        match self.reader.read_record(&mut self.record) {
            Ok(false) => return None,
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map_or(0, |p| self.lines.line_at(p.byte()));
                let what = match e.kind() {
                    csv::ErrorKind::Io(io) => io.to_string(),
                    _ => e.to_string(),
                };
                return Some(Err(vec![if line > 0 { format!("line {line}: {what}") } else { what }]));
            }
        }
        let line = self.record.position().map_or(0, |p| self.lines.line_at(p.byte()));
        let mut bad = Vec::new();
        let (header, record) = (&self.header, &self.record);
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
        let c = &self.columns;
        let t = c.t.map_or(self.rows as f64 + 1.0, &mut cell);
        self.rows += 1;
        let q = SVector::<f64, NQ>::from_fn(|i, _| cell(c.q[i]));
        let v = c.v.map_or(SVector::zeros(), |v| SVector::<f64, NV>::from_fn(|i, _| cell(v[i])));
        let u = SVector::<f64, NU>::from_fn(|i, _| cell(c.u[i]));
        let acc = c.acc.map(|a| SVector::<f64, NF>::from_fn(|k, _| cell(a[k])));
        Some(if bad.is_empty() { Ok(LogSample { line, t, q, v, u, acc }) } else { Err(bad) })
    }
}

/// The columns of the header; `poses`: a table of poses, whose t and
/// speeds may be left out.
fn columns<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    header: &csv::StringRecord,
    poses: bool,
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
    let t = if poses && find("t").is_none() { None } else { Some(need("t")) };
    let q = std::array::from_fn(|i| need(G::COORDINATES[i]));
    let no_speeds = poses && G::VELOCITIES.iter().all(|v| find(v).is_none());
    let v = if no_speeds { None } else { Some(std::array::from_fn(|i| need(G::VELOCITIES[i]))) };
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
