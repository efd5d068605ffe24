//! `files` — the files a user writes, read and written the way every `hexskin` layer needs:
//! typed TOML and JSON with one-line `FILE:LINE: field: message` errors, atomic writes (a crash
//! never leaves half a file), and the one error type whose exit code tells bad input (2) from a
//! failed run (1); and the stop asked for from outside (`interrupt`: Ctrl-C, SIGTERM), which
//! every layer's loops poll.
//!
//! It sits below every other crate of the binary's stack (engine, apps, adapters) and depends on
//! none of them.

pub mod config;
pub mod error;
pub mod interrupt;
pub mod locate;
pub mod source;

pub use error::CliError;
pub use source::{Source, field_error};
