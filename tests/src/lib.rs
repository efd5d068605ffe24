//! End-to-end tests that cross crates live in `tests/tests/`; this library holds their shared
//! helpers.
//!
//! Most of them drive the `hexskin` binary. Cargo hands integration tests the binaries of their
//! own package only (`CARGO_BIN_EXE_<name>`), so this package links the binary's `main.rs` once
//! more as `hexskin-e2e` (`src/bin/hexskin-e2e.rs`): the same code, built by the same
//! `cargo test` with the same features and profile — no nested build, never a stale binary.

use std::path::{Path, PathBuf};

/// The workspace root (where relative scenario paths such as `scenarios/configs/…` start).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace")
        .to_path_buf()
}

/// A free TCP port on loopback, for a zenoh endpoint of one test.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The output of a command that had to succeed; its stderr is the panic message otherwise.
pub fn succeeded(out: std::process::Output) -> std::process::Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Wait for `child` and take its output, at most `limit` (a broken test fails instead of hanging:
/// the child is killed and the test panics).
pub fn finish(mut child: std::process::Child, limit: std::time::Duration) -> std::process::Output {
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("the process did not end within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// A `Command` running the `hexskin` binary (`hexskin-e2e`) in the workspace root. A macro, not
/// a function: `CARGO_BIN_EXE_hexskin-e2e` exists only while an integration test compiles.
#[macro_export]
macro_rules! hexskin {
    () => {{
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"));
        c.current_dir($crate::workspace());
        c
    }};
}

/// `hexskin explore --robot hrp2-upper --poses P --save BODY.json` in the grasp machine's key
/// poses (written to `dir/poses.toml` from the shipped machine file): the explored body a user
/// keeps for later grasps. `hexskin` is the test's command for the binary.
pub fn explored_body(mut hexskin: std::process::Command, dir: &Path) -> PathBuf {
    let machine = workspace().join("scenarios/configs/grasp/machine.toml");
    let table: toml::Table = toml::from_str(&std::fs::read_to_string(machine).unwrap()).unwrap();
    let mut poses = toml::Table::new();
    poses.insert("key_poses".into(), table["key_poses"].clone());
    let poses_file = dir.join("poses.toml");
    std::fs::write(&poses_file, toml::to_string(&poses).unwrap()).unwrap();
    let body = dir.join("body.json");
    succeeded(
        hexskin
            .args(["explore", "--robot", "hrp2-upper", "--poses"])
            .arg(&poses_file)
            .arg("--save")
            .arg(&body)
            .output()
            .unwrap(),
    );
    body
}
