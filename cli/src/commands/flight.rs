//! A flight-stack log (a ULog, an MCAP bag, or a CSV through a map file)
//! opened for a model, the same way for every command that reads one:
//! the map compiled against the log, and what the map and the first pass
//! found said on stderr, and the warnings of its replay counted and capped.

use std::path::Path;

use estimator::{GeneratedModel, Model};
use flightlog::message::Format;
use flightlog::source::{Mapped, Messages};

/// Whether `input` (of `format`) is read through a map: a ULog or an MCAP
/// always, a CSV when `--map` names a map file. A preset on a CSV is an
/// error (the presets read flight-stack topics).
pub fn is_mapped(origin: &str, format: Format, map: Option<&str>) -> Result<bool, String> {
    if format == Format::Csv && map.is_some_and(|m| flightlog::logmap::presets::NAMES.contains(&m)) {
        return Err(format!(
            "--map {}: {origin} is a CSV; the presets read a ULog or an MCAP bag. Give a map file whose topics \
             are `csv`, or no map for a CSV with the model's column names",
            map.unwrap_or("")
        ));
    }
    Ok(format != Format::Csv || map.is_some())
}

/// Opens `input` through `map` (None: the format's preset) for `model`:
/// the index, the compiled map, and the stream of the messages it reads.
pub fn open<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    input: &Path,
    format: Format,
    map: Option<&str>,
    model: &Model<G, NQ, NV, NU, NF>,
) -> Result<(Mapped, Messages), String> {
    let origin = input.display().to_string();
    let mapped = flightlog::source::open_mapped::<G, NQ, NV, NU, NF>(input, format, map)?;
    eprintln!("{origin}: {} log, map {}", format.name(), mapped.map_name);
    for note in &mapped.map.notes {
        eprintln!("{origin}: {note}");
    }
    if let Some(w) = &mapped.damaged {
        eprintln!("{origin}: warning: {w}");
    }
    for w in flightlog::logmap::rotors::check(model, &mapped.index) {
        eprintln!("{origin}: warning: {w}");
    }
    let topics = mapped.map.topics().into_iter().collect();
    let messages = flightlog::source::messages(input, format, &topics)?;
    Ok((mapped, messages))
}

/// Warnings printed before the rest are only counted.
pub const MAX_WARNINGS_SHOWN: usize = 50;

/// Prints a warning about `origin`, up to [`MAX_WARNINGS_SHOWN`] of them,
/// and counts it.
pub fn warn(origin: &str, count: &mut usize, w: String) {
    *count += 1;
    if *count <= MAX_WARNINGS_SHOWN {
        eprintln!("{origin}: warning: {w}");
    }
}

/// Says how many of `count` warnings [`warn`] did not print.
pub fn unshown_warnings(origin: &str, count: usize) {
    if count > MAX_WARNINGS_SHOWN {
        eprintln!("{origin}: {} more warning(s) not shown", count - MAX_WARNINGS_SHOWN);
    }
}
