//! The aerial-manipulator simulator: the plant (the model's equations with
//! contact against walls), its controllers, the integrators, scenario
//! files, one run with every estimator fed what a flight controller sees,
//! its CSV log and its summary figures. Every model is served by the same
//! generic code.
//!
//! Folders show the parts: `plant/` (the ODE and the contact law),
//! `control/` (the planar and spatial cascades, allocation, LQR),
//! `integrate/` (Rosenbrock-W and the Runge-Kutta reference), `scenario/`
//! (the file, its check). `simulate` flies them together and records each
//! control instant (`sample`); `columns` runs the estimators over the
//! records, in parallel; `log` and `summary` report a run.

#![deny(missing_docs)]

pub mod columns;
pub mod control;
pub mod estimators;
pub mod export;
pub mod integrate;
pub mod log;
pub mod params;
pub mod plant;
pub mod sample;
pub mod scenario;
pub mod simulate;
pub mod summary;
