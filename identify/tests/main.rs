//! The calibration's tests, one module per file (see each file's own doc),
//! in one binary so that the generic fit is compiled once.

mod agreement;
mod common;
mod recovery;
mod static_calibration;
