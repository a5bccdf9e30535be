//! The property tests, one module per file (see each file's own doc).

mod coriolis;
mod energy;
mod fixed_lag;
mod force_recovery;
mod jacobian;
mod kalman;
mod mass_matrix;
mod observer;
mod oracle;
