//! `scenarios` — the `hexskin` binary: the command line over the engine (`engine`), the
//! robot-side apps (`apps`) and the adapters (`adapters`), and the shipped scenarios
//! (`configs/`). Nothing here is a library other crates build on; `lib.rs` exists so the
//! subcommands can be unit-tested.
//!
//! Each subcommand lives in `cmd/<name>.rs` and exposes `Args` (clap) and
//! `run(&Args, &Common) -> Result<Output, CliError>`; `cli` parses, dispatches and prints.

pub mod cli;
pub mod cmd;
pub mod data;
pub mod progress;

pub use cli::{Common, Output};
pub use files::CliError;
