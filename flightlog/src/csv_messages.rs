//! A CSV read through a log map: each row one [`Message`] of topic `csv`
//! whose fields are the columns (a cell that is not a number leaves its
//! field out, so a map that needs it names the line). For CSVs whose
//! columns do not carry the model's names, or whose units and frames are
//! not the model's; a CSV with the model's names needs no map.

use std::collections::BTreeMap;
use std::io::BufReader;
use std::path::Path;
use std::rc::Rc;

use crate::lines::{LineNumbers, NumberedRead};
use crate::logmap::LogIndex;
use crate::message::Message;

/// The topic every row of a CSV has.
pub const TOPIC: &str = "csv";

/// The rows of a CSV as messages.
pub struct CsvMessages {
    reader: csv::Reader<NumberedRead<BufReader<std::fs::File>>>,
    lines: LineNumbers,
    header: Vec<Rc<str>>,
    record: csv::StringRecord,
    origin: String,
    done: bool,
}

impl CsvMessages {
    /// Opens `path` and reads its header.
    pub fn open(path: &Path) -> Result<Self, String> {
        let origin = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| format!("{origin}: cannot open: {e}"))?;
        let (numbered, lines) = NumberedRead::new(BufReader::new(file));
        let mut reader = csv::ReaderBuilder::new().from_reader(numbered);
        let header = reader
            .headers()
            .map_err(|e| format!("{origin}: cannot read the header: {e}"))?
            .iter()
            .map(|h| Rc::<str>::from(h.trim_start_matches('\u{feff}').trim()))
            .collect();
        Ok(Self { reader, lines, header, record: csv::StringRecord::new(), origin, done: false })
    }
}

impl Iterator for CsvMessages {
    type Item = Result<Message, String>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        match self.reader.read_record(&mut self.record) {
            Ok(false) => None,
            Ok(true) => {
                let line = self.record.position().map_or(0, |p| self.lines.line_at(p.byte()));
                let fields = self
                    .header
                    .iter()
                    .zip(self.record.iter())
                    .filter_map(|(h, cell)| cell.trim().parse::<f64>().ok().map(|v| (h.clone(), v)))
                    .collect();
                Some(Ok(Message { topic: TOPIC.into(), fields, position: line }))
            }
            Err(e) => {
                self.done = true;
                let line = e.position().map_or(0, |p| self.lines.line_at(p.byte()));
                Some(Err(format!("{}: line {line}: {e}", self.origin)))
            }
        }
    }
}

/// A CSV's index: one topic, its row count.
pub fn scan(path: &Path) -> Result<(LogIndex, Option<String>), String> {
    let mut rows = 0u64;
    let mut damaged = None;
    for m in CsvMessages::open(path)? {
        match m {
            Ok(_) => rows += 1,
            Err(e) => {
                damaged = Some(e);
                break;
            }
        }
    }
    Ok((LogIndex { topics: BTreeMap::from([(TOPIC.to_string(), rows)]), ..Default::default() }, damaged))
}
