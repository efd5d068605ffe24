//! Nothing lost on interruption: a run stopped with Ctrl-C (SIGINT) or SIGTERM finishes its
//! recording up to where it stopped and exits 130 / 143 with one line saying what it kept; one
//! killed outright (SIGKILL) leaves `OUT.partial.mcap`, which `hexskin recover` rewrites whole.
//! (These tests send signals to a child process, so they wait a little on the wall clock: the
//! runs are paced with --realtime and signalled after 1.5 s.)

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

fn hexskin() -> Command {
    tests::hexskin!()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hexskin-interrupt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 6 s run of hrp2_touch paced to the wall clock, recording to `out`.
fn recording_run(out: &Path) -> Child {
    hexskin()
        .args([
            "run",
            "scenarios/configs/hrp2_touch.toml",
            "--realtime",
            "--record",
        ])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig}");
}

/// Every message of a recording, and whether it read to its end without an error.
fn messages(path: &Path) -> (Vec<u64>, bool) {
    let bytes = std::fs::read(path).unwrap();
    let mut times = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        match m {
            Ok(m) => times.push(m.log_time),
            Err(_) => return (times, false),
        }
    }
    (times, true)
}

#[test]
fn sigint_and_sigterm_keep_the_recording_up_to_the_stop() {
    let dir = scratch("signals");
    let runs: Vec<(&str, i32, PathBuf)> = vec![
        ("-INT", 130, dir.join("int.mcap")),
        ("-TERM", 143, dir.join("term.mcap")),
    ];
    let children: Vec<Child> = runs.iter().map(|(_, _, p)| recording_run(p)).collect();
    std::thread::sleep(Duration::from_millis(1500));
    for ((sig, _, _), c) in runs.iter().zip(&children) {
        signal(c, sig);
    }
    for ((sig, code, path), c) in runs.iter().zip(children) {
        let out = c.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
        assert_eq!(out.status.code(), Some(*code), "{sig}: {err}");
        assert_eq!(err.lines().count(), 1, "{sig}: {err}");
        assert!(
            err.contains("interrupted by SIG") && err.contains("kept"),
            "{sig}: {err}"
        );
        assert!(err.contains(path.to_str().unwrap()), "{sig}: {err}");
        // a complete file, with what came before the stop and nothing after the 6 s
        let (times, complete) = messages(path);
        assert!(complete, "{sig}: the recording does not read to its end");
        let last = times.iter().max().copied().unwrap_or(0);
        assert!(
            times.len() > 100 && last > 100_000_000,
            "{sig}: {} messages",
            times.len()
        );
        assert!(
            last < 5_900_000_000,
            "{sig}: the run was not stopped ({last} ns)"
        );
    }
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(
        left.len(),
        2,
        "only the two recordings, no partial or hidden files"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_killed_run_leaves_a_partial_recording_that_recover_rewrites_whole() {
    let dir = scratch("kill");
    let out = dir.join("run.mcap");
    let child = recording_run(&out);
    // past the first chunk flushes (one per simulated second)
    std::thread::sleep(Duration::from_millis(2500));
    signal(&child, "-KILL");
    let _ = child.wait_with_output().unwrap();
    let partial = dir.join("run.partial.mcap");
    assert!(
        partial.is_file() && !out.exists(),
        "{:?}",
        std::fs::read_dir(&dir).unwrap().collect::<Vec<_>>()
    );
    let (before, complete) = messages(&partial);
    assert!(!complete, "a killed run has no footer");
    assert!(!before.is_empty(), "the flushed chunks are readable");
    let fixed = dir.join("fixed.mcap");
    let r = hexskin()
        .args(["--json", "recover"])
        .arg(&partial)
        .arg("--out")
        .arg(&fixed)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["recovered"]["complete"], false, "{v}");
    let (after, complete) = messages(&fixed);
    assert!(complete, "the recovered file reads to its end");
    assert_eq!(after.len(), before.len(), "every readable message kept");
    assert!(
        after.iter().max().unwrap() >= &1_000_000_000,
        "at least the first second"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `topology` stopped with Ctrl-C still prints the report of what ran (`stopped_at_s`), then
/// exits 130 saying so.
#[test]
fn an_interrupted_topology_run_reports_what_ran() {
    let child = hexskin()
        .args(["--json", "topology", "--cells", "3000", "--duration", "600"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-INT");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted by SIGINT") && err.contains("report"),
        "{err}"
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let at = r["stopped_at_s"].as_f64().expect("stopped_at_s");
    assert!(at > 0.0 && at < 600.0, "{r}");
    assert_eq!(r["cells"], 3000);
}
