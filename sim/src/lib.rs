//! The `am` tool's library: model checks, term export, simulation and
//! offline estimation for every generated aerial-manipulator model.

pub mod allocation;
pub mod atomic;
pub mod contact;
pub mod controller;
pub mod fd;
pub mod integrate;
pub mod log;
pub mod lqr;
pub mod methods;
pub mod oracle;
pub mod output;
pub mod params;
pub mod plant;
pub mod plot;
pub mod primitives;
pub mod replay;
pub mod rosenbrock;
pub mod scenario;
pub mod simulate;
pub mod spatial_controller;
pub mod study;
pub mod study_report;
pub mod summary;
pub mod terms;
pub mod verify;
