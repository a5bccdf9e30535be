//! PX4 ULog files, read as a stream of [`Message`]s with the `yule_log`
//! crate: each logged data message becomes its topic (`name`, or
//! `name/<multi_id>` for an instance other than 0) and its numeric fields
//! flattened (`q[0]`, `xyz[2]`). Memory does not grow with the file: the
//! parser reads one message at a time.
//!
//! A ULog is read twice: [`scan`] lists its topics (with message counts)
//! and parameters, so that a map can choose among alternative topics and
//! read `THR_MDL_FAC` and `CA_ROTOR*` before the first sample; then
//! [`ULogMessages`] streams the data of the topics the map reads.
//!
//! A corrupted section (a message the parser cannot decode: a truncated
//! file, a damaged write) ends the read there: what came before is kept,
//! and the error says at which byte and how much of the file was left
//! unread. The parser cannot find the next message after damage, so the
//! rest is not guessed at.

use std::cell::Cell;
use std::collections::HashSet;
use std::io::{BufReader, Read};
use std::path::Path;
use std::rc::Rc;

use yule_log::builder::ULogParserBuilder;
use yule_log::model::inst::{FieldValue, Format};
use yule_log::model::msg::UlogMessage;
use yule_log::parser::ULogParser;

use crate::logmap::LogIndex;
use crate::message::Message;

/// Counts the bytes the parser consumed (the parser reads exactly what it
/// decodes, so this is the position of the next message), and notes when
/// a read found the end of the file: the parser hands on a message cut
/// off by the end of the file as if it were whole (zero-filled), so a
/// message that met the end is a truncation, not data.
struct Counting<R> {
    inner: R,
    read: Rc<Cell<u64>>,
    ended: Rc<Cell<bool>>,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n == 0 && !buf.is_empty() {
            self.ended.set(true);
        }
        self.read.set(self.read.get() + n as u64);
        Ok(n)
    }
}

/// The position and end-of-file flag of an open parser.
#[derive(Clone)]
struct Progress {
    read: Rc<Cell<u64>>,
    ended: Rc<Cell<bool>>,
    size: u64,
}

type Parser = ULogParser<Counting<BufReader<std::fs::File>>>;

fn open(path: &Path, topics: Option<&HashSet<String>>) -> Result<(Parser, Progress), String> {
    let origin = path.display();
    let file = std::fs::File::open(path).map_err(|e| format!("{origin}: cannot open: {e}"))?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let progress = Progress { read: Rc::new(Cell::new(0)), ended: Rc::new(Cell::new(false)), size };
    let counting = Counting {
        inner: BufReader::with_capacity(1 << 16, file),
        read: progress.read.clone(),
        ended: progress.ended.clone(),
    };
    let mut builder = ULogParserBuilder::new(counting).include_timestamp(true);
    if let Some(topics) = topics {
        builder = builder.set_subscription_allow_list(topics.iter().cloned());
    }
    let parser = builder.build().map_err(|e| format!("{origin}: not a ULog file: {e}"))?;
    Ok((parser, progress))
}

/// A message the end of the file cut off.
fn truncated(origin: &str, at: u64, size: u64) -> String {
    corrupted(origin, at, size, &"the file ends inside a message: a log cut off while it was written")
}

/// The topic of a data message: its name, `/<multi_id>` for an instance other than 0.
fn topic(format: &Format) -> String {
    match format.multi_id_index {
        Some(id) if id > 0 => format!("{}/{id}", format.name),
        _ => format.name.to_string(),
    }
}

/// A corrupted section: the message for it.
fn corrupted(origin: &str, at: u64, size: u64, e: &dyn std::fmt::Display) -> String {
    format!(
        "{origin}: data corruption at byte {at} ({e}); the log was read up to there and its last {} bytes were not",
        size.saturating_sub(at)
    )
}

/// A ULog's topics (message counts) and parameters, and a warning if it
/// is corrupted (the index then covers the part before the damage).
pub fn scan(path: &Path) -> Result<(LogIndex, Option<String>), String> {
    let origin = path.display().to_string();
    let (mut parser, progress) = open(path, None)?;
    let (read, size) = (progress.read.clone(), progress.size);
    let mut index = LogIndex::default();
    loop {
        // Where the message began: a truncation is reported there, as the
        // second pass reports it.
        let at = read.get();
        let Some(message) = parser.next() else { break };
        if message.is_ok() && progress.ended.get() {
            return Ok((index, Some(truncated(&origin, at, size.max(at)))));
        }
        match message {
            Ok(UlogMessage::LoggedData(d)) => {
                *index.topics.entry(topic(&d.data)).or_default() += 1;
                index.saw_time(d.timestamp as f64 * 1e-6);
            }
            Ok(UlogMessage::Parameter(p)) => {
                let value = match p.value {
                    yule_log::model::inst::ParameterValue::INT32(i) => f64::from(i),
                    yule_log::model::inst::ParameterValue::FLOAT(f) => f64::from(f),
                };
                index.parameters.insert(p.key.clone(), value);
            }
            Ok(_) => {}
            Err(yule_log::errors::ULogError::InvalidHeader) if read.get() <= 16 => {
                return Err(format!("{origin}: not a ULog file (its header is not ULog's)"));
            }
            Err(e) => return Ok((index, Some(corrupted(&origin, read.get(), size, &e)))),
        }
    }
    Ok((index, None))
}

/// The data messages of the topics `topics`, in file order.
pub struct ULogMessages {
    parser: Parser,
    progress: Progress,
    origin: String,
    /// Field names shared by every message of a topic.
    names: std::collections::HashMap<String, (Rc<str>, Vec<Rc<str>>)>,
    done: bool,
}

impl ULogMessages {
    /// Opens `path` for the data of `topics`.
    pub fn open(path: &Path, topics: &HashSet<String>) -> Result<Self, String> {
        // The allow list holds message names (an instance's topic is name/id).
        let names: HashSet<String> = topics.iter().map(|t| t.split('/').next().unwrap_or(t).to_string()).collect();
        let (parser, progress) = open(path, Some(&names))?;
        Ok(Self { parser, progress, origin: path.display().to_string(), names: Default::default(), done: false })
    }
}

/// Appends the numeric fields of `format` under `prefix`.
fn flatten(prefix: &str, format: &Format, out: &mut Vec<(String, f64)>) {
    for field in &format.fields {
        let name = if prefix.is_empty() { field.name.to_string() } else { format!("{prefix}.{}", field.name) };
        value(&name, &field.value, out);
    }
}

fn value(name: &str, v: &FieldValue, out: &mut Vec<(String, f64)>) {
    use FieldValue::*;
    let scalar = |out: &mut Vec<(String, f64)>, x: f64| out.push((name.to_string(), x));
    match v {
        ScalarU8(x) => scalar(out, f64::from(*x)),
        ScalarU16(x) => scalar(out, f64::from(*x)),
        ScalarU32(x) => scalar(out, f64::from(*x)),
        ScalarU64(x) => scalar(out, *x as f64),
        ScalarI8(x) => scalar(out, f64::from(*x)),
        ScalarI16(x) => scalar(out, f64::from(*x)),
        ScalarI32(x) => scalar(out, f64::from(*x)),
        ScalarI64(x) => scalar(out, *x as f64),
        ScalarF32(x) => scalar(out, f64::from(*x)),
        ScalarF64(x) => scalar(out, *x),
        ScalarBool(x) => scalar(out, f64::from(u8::from(*x))),
        ScalarChar(_) | ArrayChar(_) => {}
        ScalarOther(f) => flatten(name, f, out),
        ArrayOther(items) => {
            for (i, f) in items.iter().enumerate() {
                flatten(&format!("{name}[{i}]"), f, out);
            }
        }
        other => {
            if let Some(items) = other.to_scalars() {
                for (i, item) in items.iter().enumerate() {
                    value(&format!("{name}[{i}]"), item, out);
                }
            }
        }
    }
}

impl Iterator for ULogMessages {
    type Item = Result<Message, String>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        loop {
            let at = self.progress.read.get();
            let next = self.parser.next()?;
            if next.is_ok() && self.progress.ended.get() {
                self.done = true;
                return Some(Err(truncated(&self.origin, at, self.progress.size)));
            }
            match next {
                Ok(UlogMessage::LoggedData(d)) => {
                    let topic = topic(&d.data);
                    let mut flat = Vec::with_capacity(d.data.fields.len() + 8);
                    flatten("", &d.data, &mut flat);
                    // One allocation per topic for the names, shared by its messages.
                    let entry = self.names.entry(topic.clone()).or_insert_with(|| {
                        (topic.as_str().into(), flat.iter().map(|(n, _)| Rc::<str>::from(n.as_str())).collect())
                    });
                    if entry.1.len() != flat.len() || entry.1.iter().zip(&flat).any(|(a, (b, _))| **a != **b) {
                        entry.1 = flat.iter().map(|(n, _)| Rc::<str>::from(n.as_str())).collect();
                    }
                    let fields = entry.1.iter().cloned().zip(flat.into_iter().map(|(_, v)| v)).collect();
                    return Some(Ok(Message { topic: entry.0.clone(), fields, position: at }));
                }
                Ok(_) => continue,
                Err(e) => {
                    self.done = true;
                    return Some(Err(corrupted(&self.origin, at, self.progress.size, &e)));
                }
            }
        }
    }
}
