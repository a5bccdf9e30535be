//! The `am` command's library: its argument groups, one module per
//! subcommand (`commands/`: verify, terms, estimate, sim, study), the
//! figures and the files `am sim` writes. The binary (`main.rs`) only
//! parses the command line and dispatches.

#![deny(missing_docs)]

pub mod args;
pub mod commands;
pub mod figures;
pub mod output;
