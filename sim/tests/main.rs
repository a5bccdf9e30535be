//! The simulator's tests, one module per file (see each file's own doc),
//! in one binary so that the generic simulation code is compiled once.

mod columns;
mod field_runs;
mod hostile_input;
mod integrators;
mod wall;
mod wall3d;
