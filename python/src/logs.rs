//! `am.read_log`: a log as arrays, read by the same readers and maps as
//! `am estimate` (the format from the file's first bytes).

use std::collections::BTreeMap;
use std::ffi::CString;
use std::path::Path;

use estimator::GeneratedModel;
use flightlog::logmap::Channel;
use flightlog::message::Format;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;
use crate::errors::InputError;

/// A CSV's columns by name, every field a number (an empty field NaN).
/// Read as the project's other CSV readers read: lines counted by
/// `NumberedRead` (blank lines and quoted newlines included) and bounded
/// in length, cells trimmed by hand (csv's own trimming drops the record
/// positions the messages need).
fn csv_columns(path: &Path) -> Result<Vec<(String, Vec<f64>)>, String> {
    let origin = path.display();
    let file = std::fs::File::open(path).map_err(|e| format!("{origin}: cannot open: {e}"))?;
    let (numbered, lines) = flightlog::lines::NumberedRead::new(std::io::BufReader::new(file));
    let mut reader = csv::ReaderBuilder::new().from_reader(numbered);
    let header = reader.headers().map_err(|e| format!("{origin}: cannot read the header: {e}"))?.clone();
    let names: Vec<String> = header.iter().map(|h| h.trim_start_matches('\u{feff}').trim().to_string()).collect();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut record = csv::StringRecord::new();
    loop {
        let more = reader.read_record(&mut record).map_err(|e| {
            let line = e.position().map_or(0, |p| lines.line_at(p.byte()));
            format!("{origin}: line {line}: {e}")
        })?;
        if !more {
            break;
        }
        let line = record.position().map_or(0, |p| lines.line_at(p.byte()));
        for ((field, column), name) in record.iter().zip(&mut columns).zip(&names) {
            let field = field.trim();
            let value = if field.is_empty() {
                f64::NAN
            } else {
                field.parse().map_err(|_| format!("{origin}: line {line}, column {name}: {field:?} is not a number"))?
            };
            column.push(value);
        }
    }
    Ok(names.into_iter().zip(columns).collect())
}

/// One channel as it is read: (time, arrival index) pairs, the values in
/// arrival order, and the number of values per sample.
type Reading = (Vec<(f64, usize)>, Vec<f64>, usize);

/// Every channel the map feeds: its times and its values, in time order;
/// what the map chose (which topic of the alternatives) and the reader's
/// report of a damaged log.
struct Channels {
    channels: Vec<(Channel, Vec<f64>, Vec<f64>, usize)>,
    notes: Vec<String>,
    damaged: Option<String>,
}

fn mapped<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    path: &Path,
    format: Format,
    map: Option<&str>,
) -> Result<Channels, String> {
    let origin = path.display().to_string();
    let flightlog::source::Mapped { damaged, map: mut compiled, .. } =
        flightlog::source::open_mapped::<G, NQ, NV, NU, NF>(path, format, map)?;
    let notes = compiled.notes.clone();
    let topics = compiled.topics().into_iter().collect();
    let mut per: BTreeMap<Channel, Reading> = BTreeMap::new();
    let mut out = Vec::new();
    let mut damaged = damaged;
    for message in flightlog::source::messages(path, format, &topics)? {
        // A corrupted section ends the read; what came before stands (the
        // first pass may have reported it already).
        let message = match message {
            Ok(m) => m,
            Err(e) => {
                damaged.get_or_insert(e);
                break;
            }
        };
        out.clear();
        compiled.measure(&message, &mut out).map_err(|e| format!("{origin}: {e}"))?;
        for m in &out {
            let (times, values, width) =
                per.entry(m.channel).or_insert_with(|| (Vec::new(), Vec::new(), m.values.len()));
            if m.values.len() != *width {
                return Err(format!(
                    "{origin}: {} has {} values at t = {} s, {} before",
                    m.channel.name(),
                    m.values.len(),
                    m.t,
                    width
                ));
            }
            times.push((m.t, times.len()));
            values.extend_from_slice(&m.values);
        }
    }
    // Time order, as the replay's reorder buffer restores it.
    let channels = per
        .into_iter()
        .map(|(channel, (mut times, values, width))| {
            times.sort_by(|a, b| a.0.total_cmp(&b.0));
            let sorted = times.iter().flat_map(|&(_, k)| values[k * width..][..width].iter().copied()).collect();
            (channel, times.into_iter().map(|(t, _)| t).collect(), sorted, width)
        })
        .collect();
    Ok(Channels { channels, notes, damaged })
}

/// Reads a log into a dict of numpy arrays. A CSV without a map gives its
/// columns by name. A ULog, an MCAP bag, or a CSV with a map file is read
/// through the map (`px4` for a ULog, `px4-ros2` for a bag by default)
/// for `model`, in the model's frames and units: each channel it feeds
/// (`position`, `attitude`, `joints`, `motors`, ...) as an (N, k) array of
/// values and its times [s] under `<channel>_t`. What the map chose is
/// logged (`logging`, logger `am`, level INFO); a damaged log's report
/// is a `UserWarning`, and what came before the damage is kept.
#[pyfunction]
#[pyo3(signature = (path, map=None, model=None))]
pub fn read_log<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    map: Option<&str>,
    model: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let origin = path.display().to_string();
    let format = Format::of_file(&path).map_err(|e| InputError::new_err(format!("{origin}: cannot open: {e}")))?;
    let d = PyDict::new(py);
    if format == Format::Csv && map.is_none() {
        let columns = py.detach(|| csv_columns(&path)).map_err(InputError::new_err)?;
        for (name, values) in columns {
            let n = values.len();
            d.set_item(name, arrays::array(py, &[n], values)?)?;
        }
        return Ok(d);
    }
    let name = match model {
        Some(m) => crate::model::of(m)?.name,
        None => {
            return Err(InputError::new_err(format!(
                "{origin}: a {} log is read through a map into a model's channels: give model=",
                format.name()
            )))
        }
    };
    let channels = py
        .detach(|| estimator::with_model!(name, mapped(&path, format, map)).expect("a known model"))
        .map_err(InputError::new_err)?;
    let logger = py.import("logging")?.call_method1("getLogger", ("am",))?;
    for note in channels.notes {
        logger.call_method1("info", (format!("{origin}: {note}"),))?;
    }
    if let Some(damaged) = channels.damaged {
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        let text = CString::new(damaged).unwrap_or_default();
        PyErr::warn(py, &category, &text, 1)?;
    }
    for (channel, times, values, width) in channels.channels {
        let n = times.len();
        d.set_item(format!("{}_t", channel.name()), arrays::array(py, &[n], times)?)?;
        d.set_item(channel.name(), arrays::array(py, &[n, width], values)?)?;
    }
    Ok(d)
}
