//! same seed and same config ⇒ byte-identical recording, at the CLI
//! (`hexskin run FILE.toml --record OUT.mcap --seed N`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-mcap-det-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(config: &Path, out: &Path, seed: u64) -> Vec<u8> {
    let o = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .arg("run")
        .arg(config)
        .arg("--record")
        .arg(out)
        .args(["--seed", &seed.to_string(), "--json"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "hexskin run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::read(out).unwrap()
}

#[test]
fn two_runs_with_the_same_seed_record_identical_bytes() {
    let dir = scratch("same");
    let config = root().join("scenarios/configs/hrp2_touch.toml");
    let a = run(&config, &dir.join("a.mcap"), 11);
    let b = run(&config, &dir.join("b.mcap"), 11);
    assert_eq!(&a[..8], b"\x89MCAP0\r\n");
    assert!(a.len() > 1000, "{} bytes", a.len());
    assert!(
        a == b,
        "same seed, same config: recordings differ ({} vs {} bytes)",
        a.len(),
        b.len()
    );
    // Nothing but the recording is left in the directory (no temporary file).
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["a.mcap", "b.mcap"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn record_into_a_missing_directory_is_a_one_line_error_and_writes_nothing() {
    let dir = scratch("missing");
    let config = root().join("scenarios/configs/hrp2_touch.toml");
    let target = dir.join("nope").join("out.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .arg("run")
        .arg(&config)
        .arg("--record")
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("nope"), "{stderr}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}
