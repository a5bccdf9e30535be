//! One module per subcommand, each a generic function of the model that
//! `main.rs` dispatches to by name.

pub mod estimate;
pub mod flight;
pub mod identify;
pub mod simulate;
pub mod study;
pub mod terms;
pub mod verify;
