//! Independent checks of a generated model, shared by `am verify` and the
//! property tests: a Newton-Euler oracle written from the physics and the
//! model's structure (`oracle`), central finite differences (`fd`), the
//! primitive kinematics rebuilt into energies (`primitives`), and the
//! table of checks `am verify` prints (`checks`). It shares nothing with
//! the code generator but the parameter vector and the structure it emits.

#![deny(missing_docs)]

pub mod checks;
pub mod fd;
pub mod oracle;
pub mod primitives;
