//! Flight logs in and estimates out: reading a log (a CSV with the model's
//! column names, a PX4 ULog, a rosbag2 MCAP, or a CSV through a log map),
//! replaying it through an estimator (uniform-rate, or sensor by sensor),
//! and writing the estimates, every output file whole or not at all.
//! Shared by the `am` command and the Python package; it knows nothing of
//! the simulator.
//!
//! Layout: `csv_log` (the model-named CSV) and `replay` (its uniform-rate
//! replay); `message`, `ulog`, `mcap_log` + `cdr`, `csv_messages` and
//! `source` (flight-stack logs as streams of messages); `logmap` (maps,
//! presets, frames, the rotor check); `multirate` (the reorder buffer and
//! the sensor-by-sensor replay); `settings` (the estimator settings' checks); `lines`, `format`, `output` (bounded
//! lines, number formatting, safe output files).

#![deny(missing_docs)]

pub mod cdr;
pub mod csv_log;
pub mod csv_messages;
pub mod format;
mod lagged_rows;
pub mod lines;
pub mod logmap;
pub mod mcap_log;
pub mod message;
pub mod multirate;
pub mod output;
pub mod replay;
pub mod settings;
pub mod source;
pub mod ulog;
