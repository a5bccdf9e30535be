//! The simulator's tests, one module per file (see each file's own doc),
//! in one binary so that the generic simulation code is compiled once.

mod cli_model;
mod cli_sim;
mod estimators;
mod every_model;
mod hostile_input;
mod integrators;
mod kalman;
mod wall;
mod wall3d;
