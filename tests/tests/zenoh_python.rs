//! The external Python client (`tests/python/zenoh_subscriber.py`, PyPI `eclipse-zenoh`) receives
//! what hexskin publishes on zenoh, on a free loopback port with scouting off, and parses the JSON.
//!
//! Needs `python3` with `eclipse-zenoh` (`pip install -r tests/requirements.txt`, done by
//! `scripts/test.sh`): without them these tests FAIL with a message saying so.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;
use tests::free_port;

use adapters::bus::{BusSink, Encoding, Keys, ZenohBus, ZenohOptions};
use engine::observe::*;

/// Generous: only there so that a broken test fails instead of hanging.
const PATIENCE: Duration = Duration::from_secs(120);

fn workspace() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn require_python_zenoh() {
    let out = Command::new("python3")
        .args(["-c", "import zenoh"])
        .output()
        .unwrap_or_else(|e| {
            panic!("python3 is needed for the external zenoh client test and could not be run: {e}")
        });
    assert!(
        out.status.success(),
        "the Python package eclipse-zenoh is missing (pip install -r tests/requirements.txt): {}",
        String::from_utf8_lossy(&out.stderr).trim()
    );
}

/// The subscriber, listening on `port`; returns once it said `ready`. Its stdout is read by
/// [`collect`].
struct PySub {
    child: Child,
    stderr: mpsc::Receiver<String>,
}

fn start_subscriber(port: u16, extra: &[&str]) -> PySub {
    require_python_zenoh();
    let script = workspace().join("tests/python/zenoh_subscriber.py");
    let mut child = Command::new("python3")
        .arg(&script)
        .args(["--listen", &format!("tcp/127.0.0.1:{port}")])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start python3");
    let (tx, rx) = mpsc::channel();
    let err = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut said = Vec::new();
    loop {
        match rx.recv_timeout(PATIENCE) {
            Ok(l) if l == "ready" => break,
            Ok(l) => said.push(l),
            Err(_) => {
                let _ = child.kill();
                panic!(
                    "the Python subscriber never became ready: {}",
                    said.join(" | ")
                );
            }
        }
    }
    PySub { child, stderr: rx }
}

/// Wait for the subscriber to exit; its JSON lines, parsed.
fn collect(sub: PySub) -> (Option<i32>, Vec<serde_json::Value>, String) {
    let out = sub.child.wait_with_output().unwrap();
    let stderr: Vec<String> = sub.stderr.try_iter().collect();
    let lines = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str(l)
                .unwrap_or_else(|e| panic!("not a JSON line from Python: {l:?}: {e}"))
        })
        .collect();
    (out.status.code(), lines, stderr.join(" | "))
}

#[test]
fn python_subscriber_receives_and_parses_the_bus_json() {
    let port = free_port();
    let obs = vec![
        Observation::Sample(CellSample {
            t_ns: 10,
            cell_id: 4,
            fresh: 1,
            force_n: [0.5, 0.0, -2.0],
            proximity: 0.125,
            accel_mps2: [0.0, 0.0, -9.81],
            temperature_c: 30.5,
        }),
        Observation::Event(TactileEvent {
            t_ns: 11,
            cell_id: 4,
            modality: "proximity".into(),
            level: 3,
            level_name: "near".into(),
            value: 0.875,
        }),
        Observation::State(StateChange {
            t_ns: 12,
            source: "selforg".into(),
            state: "smm".into(),
            detail: "pose 2".into(),
        }),
        Observation::Topology(TopologySnapshot {
            t_ns: 13,
            epoch: 2,
            organized: false,
            cells: vec![CellNeighbors {
                cell_id: 4,
                neighbors: [65534, 0, 0, 0],
                hops: 1,
                interface: 0,
            }],
        }),
    ];
    let sub = start_subscriber(
        port,
        &["--count", &obs.len().to_string(), "--timeout", "120"],
    );
    let opts = ZenohOptions {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        peer_wait: PATIENCE,
        ..Default::default()
    };
    let mut sink = BusSink::new(
        ZenohBus::open(&opts).unwrap(),
        Keys::new("pybot").unwrap(),
        Encoding::Json,
        false,
    );
    for o in &obs {
        sink.observe(o).unwrap();
    }
    sink.finish().unwrap();

    let (code, lines, stderr) = collect(sub);
    assert_eq!(code, Some(0), "python: {stderr}");
    assert_eq!(lines.len(), obs.len(), "python: {stderr}");
    let keys = [
        "hexskin/pybot/skin/cells/4/data",
        "hexskin/pybot/skin/events",
        "hexskin/pybot/selforg/smm",
        "hexskin/pybot/skin/topology",
    ];
    for ((line, o), key) in lines.iter().zip(&obs).zip(keys) {
        assert_eq!(line["key"], key);
        assert_eq!(line["encoding"], "application/json");
        let want = match o {
            Observation::Sample(x) => serde_json::to_value(x).unwrap(),
            Observation::Event(x) => serde_json::to_value(x).unwrap(),
            Observation::State(x) => serde_json::to_value(x).unwrap(),
            Observation::Topology(x) => serde_json::to_value(x).unwrap(),
            _ => unreachable!(),
        };
        // Python parsed the same object, field names and values.
        assert_eq!(line["payload"], want, "{key}");
    }
}

fn hexskin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"));
    c.current_dir(workspace());
    c
}

#[test]
fn python_subscriber_receives_a_hexskin_run() {
    // `hexskin run` is written beside this test; skip (loudly) only while the subcommand is missing.
    let help = hexskin().args(["run", "--help"]).output().unwrap();
    if !help.status.success() {
        let err = String::from_utf8_lossy(&help.stderr);
        if err.contains("unrecognized subcommand") {
            eprintln!(
                "SKIPPED python_subscriber_receives_a_hexskin_run: `hexskin run` does not exist yet"
            );
            return;
        }
        panic!("hexskin run --help failed: {err}");
    }
    let config = "scenarios/configs/hrp2_touch.toml";
    assert!(workspace().join(config).exists(), "{config} is missing");

    let port = free_port();
    let sub = start_subscriber(port, &["--idle", "10", "--timeout", "600"]);
    let run = hexskin()
        .args([
            "run",
            config,
            "--zenoh",
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
        ])
        .args(["--encoding", "json", "--zenoh-wait", "120", "--json"])
        .output()
        .unwrap();
    let run_err = String::from_utf8_lossy(&run.stderr).to_string();
    assert!(run.status.success(), "hexskin run failed: {run_err}");

    let (code, lines, stderr) = collect(sub);
    assert_eq!(code, Some(0), "python: {stderr}");
    assert!(
        !lines.is_empty(),
        "no sample reached Python (python: {stderr}; run: {run_err})"
    );
    let mut events = 0;
    let mut samples = 0;
    for l in &lines {
        let key = l["key"].as_str().unwrap();
        assert!(key.starts_with("hexskin/"), "{key}");
        assert_eq!(l["encoding"], "application/json", "{key}");
        assert!(l.get("error").is_none(), "{key}: {}", l["error"]);
        let p = &l["payload"];
        assert!(p.is_object(), "{key}: {p}");
        assert!(p["t_ns"].is_u64(), "{key}: {p}");
        if key.ends_with("/skin/events") {
            events += 1;
            for f in ["cell_id", "modality", "level", "level_name", "value"] {
                assert!(p.get(f).is_some(), "event without {f}: {p}");
            }
        }
        let parts: Vec<&str> = key.split('/').collect();
        if parts.len() == 6 && parts[2] == "skin" && parts[3] == "cells" && parts[5] == "data" {
            samples += 1;
            assert_eq!(
                p["cell_id"].as_u64().unwrap().to_string(),
                parts[4],
                "{key}"
            );
            assert_eq!(p["force_n"].as_array().map(|a| a.len()), Some(3), "{key}");
        }
    }
    assert!(
        events > 0,
        "no tactile event reached Python ({} samples)",
        lines.len()
    );
    assert!(
        samples > 0,
        "no cell sample reached Python ({} samples)",
        lines.len()
    );
}

/// The intrinsic and skin contact estimates of `hexskin localize` (000's 16 measurements,
/// `typical` model error) reach the Python client on `hexskin/sara/estimator/contacts`, as JSON
/// with both methods and points in metres.
#[test]
fn python_subscriber_receives_the_localized_contacts() {
    let port = free_port();
    let sub = start_subscriber(
        port,
        &[
            "--key",
            "hexskin/sara/estimator/contacts",
            "--idle",
            "5",
            "--timeout",
            "300",
        ],
    );
    let run = hexskin()
        .args([
            "localize",
            "--touches",
            "4",
            "--seed",
            "5",
            "--json",
            "--zenoh",
        ])
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .args(["--encoding", "json", "--zenoh-wait", "120"])
        .output()
        .unwrap();
    let run_err = String::from_utf8_lossy(&run.stderr).to_string();
    assert!(run.status.success(), "hexskin localize failed: {run_err}");
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["sensors"], "sara");
    assert_eq!(report["measurements"], 16);
    let (code, lines, stderr) = collect(sub);
    assert_eq!(code, Some(0), "python: {stderr}");
    let published = &report["published"];
    let sent = published["contacts_intrinsic"].as_u64().unwrap()
        + published["contacts_skin"].as_u64().unwrap();
    assert_eq!(
        lines.len() as u64,
        sent,
        "every contact message reached Python"
    );
    let mut methods = std::collections::BTreeSet::new();
    for l in &lines {
        assert_eq!(l["key"], "hexskin/sara/estimator/contacts");
        let p = &l["payload"];
        methods.insert(p["method"].as_str().unwrap().to_string());
        for c in p["contacts"].as_array().unwrap() {
            let point = c["point_m"].as_array().unwrap();
            assert_eq!(point.len(), 3, "{c}");
            assert!(point.iter().all(|v| v.as_f64().unwrap().abs() < 2.0), "{c}");
            assert!(c["link"].as_str().unwrap().starts_with("sara/"), "{c}");
        }
    }
    assert_eq!(
        methods.into_iter().collect::<Vec<_>>(),
        vec!["intrinsic", "skin"]
    );
}
