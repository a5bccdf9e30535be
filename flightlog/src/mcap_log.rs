//! rosbag2 MCAP files, read as a stream of [`Message`]s with the `mcap`
//! crate's sans-io linear reader (chunks decompressed as they come, zstd
//! included; nothing held but the current chunk). Each channel's
//! `ros2msg` schema, carried in the file, decodes its CDR messages
//! ([`crate::cdr`]).
//!
//! Like a ULog, an MCAP is read twice: [`scan`] counts each topic's
//! messages (a map chooses among alternative topics by them), then
//! [`McapMessages`] streams the topics the map reads. A damaged file (a
//! bad record, a truncated chunk, a recording that was cut off) ends the
//! read there with a message saying where; what came before is kept.

use std::collections::{HashMap, HashSet};
use std::io::Read;
use std::path::Path;
use std::rc::Rc;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::cdr::Schema;
use crate::logmap::LogIndex;
use crate::message::Message;

/// A message record, as the stream yields it between the records it reads
/// for itself (schemas, channels); its data and schema only when its topic
/// is decoded.
struct Event {
    topic: Rc<str>,
    log_time: u64,
    data: Vec<u8>,
    schema: Option<Rc<Schema>>,
}

/// The records of an MCAP file, schemas and channels tracked.
struct Records {
    file: std::fs::File,
    reader: LinearReader,
    read: u64,
    size: u64,
    origin: String,
    /// Which topics to decode (None: every one, counting only).
    topics: Option<HashSet<String>>,
    schemas: HashMap<u16, Result<Rc<Schema>, String>>,
    channels: HashMap<u16, (Rc<str>, u16, String)>,
    done: bool,
}

impl Records {
    fn open(path: &Path, topics: Option<HashSet<String>>) -> Result<Self, String> {
        let origin = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| format!("{origin}: cannot open: {e}"))?;
        let size = file.metadata().map(|m| m.len()).unwrap_or(0);
        // A truncated recording (no footer) is read up to its end.
        let options = LinearReaderOptions::default().with_skip_end_magic(false);
        Ok(Self {
            file,
            reader: LinearReader::new_with_options(options),
            read: 0,
            size,
            origin,
            topics,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            done: false,
        })
    }

    fn damaged(&self, e: &dyn std::fmt::Display) -> String {
        format!(
            "{}: data corruption near byte {} ({e}); the log was read up to there and its last {} bytes were not",
            self.origin,
            self.read,
            self.size.saturating_sub(self.read)
        )
    }

    /// The next message record, or an error that ends the read.
    fn next_event(&mut self) -> Option<Result<Event, String>> {
        if self.done {
            return None;
        }
        loop {
            let event = match self.reader.next_event()? {
                Ok(e) => e,
                Err(e) => {
                    self.done = true;
                    return Some(Err(self.damaged(&e)));
                }
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = self.reader.insert(need.max(1 << 16));
                    match self.file.read(buf) {
                        Ok(n) => {
                            self.read += n as u64;
                            self.reader.notify_read(n);
                        }
                        Err(e) => {
                            self.done = true;
                            return Some(Err(format!("{}: read error: {e}", self.origin)));
                        }
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    let record = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            self.done = true;
                            return Some(Err(self.damaged(&e)));
                        }
                    };
                    match record {
                        Record::Schema { header, data } => {
                            let parsed = if header.encoding == "ros2msg" {
                                Schema::parse(&header.name, &String::from_utf8_lossy(&data)).map(Rc::new)
                            } else {
                                Err(format!("schema {} is {}, not ros2msg", header.name, header.encoding))
                            };
                            self.schemas.insert(header.id, parsed);
                        }
                        Record::Channel(c) => {
                            self.channels.insert(c.id, (c.topic.as_str().into(), c.schema_id, c.message_encoding));
                        }
                        Record::Message { header, data } => {
                            let Some((topic, schema_id, encoding)) = self.channels.get(&header.channel_id) else {
                                self.done = true;
                                let e = format!("a message on channel {} before the channel", header.channel_id);
                                return Some(Err(self.damaged(&e)));
                            };
                            let wanted = self.topics.as_ref().map(|t| t.contains(&**topic));
                            let schema = match wanted {
                                None | Some(false) => None,
                                Some(true) => {
                                    if encoding != "cdr" {
                                        self.done = true;
                                        return Some(Err(format!(
                                            "{}: topic {topic} is encoded as {encoding}; a rosbag2 bag's messages are cdr",
                                            self.origin
                                        )));
                                    }
                                    match self.schemas.get(schema_id) {
                                        Some(Ok(s)) => Some(s.clone()),
                                        Some(Err(e)) => {
                                            self.done = true;
                                            return Some(Err(format!("{}: topic {topic}: {e}", self.origin)));
                                        }
                                        None => {
                                            self.done = true;
                                            return Some(Err(format!(
                                                "{}: topic {topic}: its schema {schema_id} is missing",
                                                self.origin
                                            )));
                                        }
                                    }
                                }
                            };
                            if wanted == Some(false) {
                                continue;
                            }
                            let data = if schema.is_some() { data.into_owned() } else { Vec::new() };
                            return Some(Ok(Event { topic: topic.clone(), log_time: header.log_time, data, schema }));
                        }
                        _ => {}
                    }
                }
            }
        }
    }
}

/// An MCAP's topics with their message counts, and a warning if part of it
/// could not be read. An MCAP has no PX4 parameters.
pub fn scan(path: &Path) -> Result<(LogIndex, Option<String>), String> {
    let mut head = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    if head != crate::message::Format::MCAP_MAGIC {
        return Err(format!("{}: not an MCAP file", path.display()));
    }
    let mut records = Records::open(path, None)?;
    let mut index = LogIndex::default();
    while let Some(event) = records.next_event() {
        match event {
            Ok(Event { topic, log_time, .. }) => {
                *index.topics.entry(topic.to_string()).or_default() += 1;
                index.saw_time(log_time as f64 * 1e-9);
            }
            Err(e) => return Ok((index, Some(e))),
        }
    }
    Ok((index, None))
}

/// The messages of the chosen topics, decoded, in file order.
pub struct McapMessages {
    records: Records,
}

impl McapMessages {
    /// Opens `path` for `topics`.
    pub fn open(path: &Path, topics: &HashSet<String>) -> Result<Self, String> {
        Ok(Self { records: Records::open(path, Some(topics.clone()))? })
    }
}

impl Iterator for McapMessages {
    type Item = Result<Message, String>;

    fn next(&mut self) -> Option<Self::Item> {
        match self.records.next_event()? {
            Ok(Event { topic, log_time, data, schema }) => {
                let schema = schema?;
                let mut fields = Vec::new();
                if let Err(e) = schema.decode(&data, &mut fields) {
                    return Some(Err(format!(
                        "{}: topic {topic}, message logged at {} ns: {e}",
                        self.records.origin, log_time
                    )));
                }
                // The bag's own clock, for a message with no time of its own.
                fields.push(("log_time".into(), log_time as f64 * 1e-3));
                Some(Ok(Message { topic, fields, position: self.records.read }))
            }
            Err(e) => Some(Err(e)),
        }
    }
}
