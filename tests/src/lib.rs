//! End-to-end tests that cross crates live in `tests/tests/`; this library holds their shared
//! helpers.
//!
//! Most of them drive the `hexskin` binary. Cargo hands integration tests the binaries of their
//! own package only (`CARGO_BIN_EXE_<name>`), so this package links the binary's `main.rs` once
//! more as `hexskin-e2e` (`src/bin/hexskin-e2e.rs`): the same code, built by the same
//! `cargo test` with the same features and profile — no nested build, never a stale binary.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace")
        .to_path_buf()
}

/// The shipped scenarios' folder (`scenarios/`), holding `configs/`.
pub fn scenarios_dir() -> PathBuf {
    workspace().join("scenarios")
}

/// A command running the `hexskin` binary (integration tests pass their
/// `env!("CARGO_BIN_EXE_hexskin-e2e")`, which only they can name).
pub fn hexskin_at(bin: &str) -> Command {
    Command::new(bin)
}
