//! Flight logs in and estimates out: reading a log (a CSV with the model's
//! column names today), replaying it through an estimator, and writing the
//! estimates, every output file whole or not at all. Shared by the `am`
//! command and the Python package; it knows nothing of the simulator.

#![deny(missing_docs)]

pub mod csv_log;
pub mod format;
pub mod lines;
pub mod output;
pub mod replay;
