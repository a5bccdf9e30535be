//! A log read through a map (a ULog, an MCAP, or a CSV with a map file) opened by its format: the first pass that indexes it
//! and the stream of its messages, the same two steps for every format.

use std::collections::HashSet;
use std::path::Path;

use estimator::GeneratedModel;

use crate::logmap::{CompiledMap, LogIndex};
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

/// A log opened through a map for a model: the first pass's index and
/// report, and the map compiled against them.
pub struct Mapped {
    /// The log's topics and parameters.
    pub index: LogIndex,
    /// What the first pass could not read, if anything.
    pub damaged: Option<String>,
    /// The map's name (a preset's, or the file given).
    pub map_name: String,
    /// The map, compiled for the model and this log.
    pub map: CompiledMap,
}

/// Indexes `path` and compiles `map` (a preset or a map file; None: the
/// format's default preset) for model G against it.
pub fn open_mapped<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    path: &Path,
    format: Format,
    map: Option<&str>,
) -> Result<Mapped, String> {
    let origin = path.display().to_string();
    let (index, damaged) = scan(path, format)?;
    let map_name = map.unwrap_or_else(|| default_preset(format)).to_string();
    let loaded = crate::logmap::presets::load::<G, NQ, NV, NU, NF>(&map_name)?;
    let map = CompiledMap::compile::<G, NQ, NV, NU, NF>(&loaded, &index, &format!("{origin} with map {map_name}"))
        .map_err(|problems| problems.join("\n"))?;
    Ok(Mapped { index, damaged, map_name, map })
}
