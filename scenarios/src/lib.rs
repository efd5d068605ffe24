//! `scenarios` — the `hexskin` binary: scenario files, the co-simulation loop, the CLI, the bus and
//! the recorder. The only crate that does I/O.
//!
//! Each subcommand lives in `cmd/<name>.rs` and exposes `Args` (clap) and
//! `run(&Args, &Common) -> Result<Output, CliError>`; `cli` parses, dispatches and prints.

pub mod bus;
pub mod buttons_loop;
pub mod calibrate;
pub mod cli;
pub mod cmd;
pub mod config;
pub mod control_loop;
pub mod cosim;
pub mod error;
mod keypose_plan;
pub mod keypose_teach;
pub mod link;
pub mod locate;
pub mod observe;
pub mod outputs;
pub mod progress;
pub mod record;
pub mod remote;
pub mod scenario;

pub use cli::{Common, Output};
pub use error::CliError;
