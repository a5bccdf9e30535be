//! The `am` command's tests, one module per file (see each file's own
//! doc), in one binary so that the generic study code is compiled once.

mod cli_model;
mod cli_sim;
mod every_model;
mod field_input;
mod flight_logs;
mod identify;
mod kalman;
mod study;
mod terms_input;
