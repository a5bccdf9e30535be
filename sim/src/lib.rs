//! The `am` tool's library: model checks, term export, simulation and
//! offline estimation for every generated aerial-manipulator model.

pub mod contact;
pub mod fd;
pub mod integrate;
pub mod plant;
pub mod primitives;
pub mod terms;
pub mod verify;
