//! A log read through a map (a ULog, an MCAP, or a CSV with a map file) opened by its format: the first pass that indexes it
//! and the stream of its messages, the same two steps for every format.

use std::collections::HashSet;
use std::path::Path;

use crate::logmap::LogIndex;
use crate::message::{Format, Message};

/// The messages of a log, in file order.
pub type Messages = Box<dyn Iterator<Item = Result<Message, String>>>;

/// Indexes a log: its topics and parameters, and a warning when part of it
/// could not be read.
pub fn scan(path: &Path, format: Format) -> Result<(LogIndex, Option<String>), String> {
    match format {
        Format::ULog => crate::ulog::scan(path),
        Format::Mcap => crate::mcap_log::scan(path),
        Format::Csv => crate::csv_messages::scan(path),
    }
}

/// Streams the messages of `topics`.
pub fn messages(path: &Path, format: Format, topics: &HashSet<String>) -> Result<Messages, String> {
    match format {
        Format::ULog => Ok(Box::new(crate::ulog::ULogMessages::open(path, topics)?)),
        Format::Mcap => Ok(Box::new(crate::mcap_log::McapMessages::open(path, topics)?)),
        Format::Csv => Ok(Box::new(crate::csv_messages::CsvMessages::open(path)?)),
    }
}

/// The preset a format defaults to.
pub fn default_preset(format: Format) -> &'static str {
    match format {
        Format::Mcap => "px4-ros2",
        _ => "px4",
    }
}
