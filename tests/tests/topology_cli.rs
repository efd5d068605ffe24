//! `hexskin topology` end to end: the shipped scenario files reproduce 001 Table 2's figures, the
//! output is deterministic, and bad input gets a one-line error with exit code 2.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
}

fn config(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
        .join("configs")
        .join(name)
}

fn topology(args: &[&str]) -> serde_json::Value {
    let out = bin()
        .arg("topology")
        .args(args)
        .arg("--json")
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn file(name: &str) -> serde_json::Value {
    topology(&[config(name).to_str().unwrap()])
}

#[test]
fn json_has_the_issue_fields() {
    let r = topology(&["--rows", "3", "--cols", "4", "--duration", "0.05"]);
    for k in [
        "cells",
        "interfaces",
        "organized",
        "ids_unique",
        "unreachable_cells",
        "max_depth",
        "organize_time_us",
        "per_hop_worst_us",
        "e2e_latency_us",
        "deadline_us",
        "deadline_met",
        "port_load",
        "delivered",
        "dropped",
        "reorganizations",
        "recovery_time_us",
    ] {
        assert!(r.get(k).is_some(), "missing {k}");
    }
    for k in ["p50", "p99", "max"] {
        assert!(r["e2e_latency_us"][k].is_number());
    }
    assert!(r["port_load"]["max_utilization"].is_number());
    assert!(r["port_load"]["max_cells_per_port"].is_number());
    assert_eq!(r["cells"], 12);
    assert_eq!(r["organized"], true);
}

#[test]
fn hop_stress_measures_the_round_robin_worst_case() {
    let r = file("hop_stress.toml");
    let worst = r["per_hop_worst_us"].as_f64().unwrap();
    assert!(
        (worst - 275.0).abs() <= 0.03 * 275.0,
        "per-hop worst {worst} µs, 001 Table 2 says 275 µs"
    );
    assert_eq!(r["overloaded"], false);
}

#[test]
fn chain_14_meets_the_deadline_and_chain_15_does_not() {
    let a = file("chain_14.toml");
    let b = file("chain_15.toml");
    assert_eq!(a["max_depth"], 14);
    assert_eq!(b["max_depth"], 15);
    assert_eq!(a["deadline_met"], true, "{a}");
    assert_eq!(b["deadline_met"], false, "{b}");
}

#[test]
fn eighty_cells_fit_one_port_and_ninety_overload_it() {
    let a = file("port_80.toml");
    let b = file("port_90.toml");
    assert_eq!(a["overloaded"], false, "{a}");
    assert_eq!(a["port_load"]["max_cells_per_port"], 80);
    let sent = a["traffic"]["data_packets"].as_u64().unwrap();
    let delivered = a["delivered"].as_u64().unwrap();
    assert!(
        delivered + 80 >= sent,
        "80 cells: {delivered} of {sent} delivered"
    );
    assert!(
        a["e2e_latency_us"]["max"].as_f64().unwrap() < 4000.0,
        "bounded latency: {a}"
    );
    assert_eq!(b["overloaded"], true, "{b}");
    assert!(b["port_load"]["demand"].as_f64().unwrap() > 1.0);
    assert!(b["dropped"].as_u64().unwrap() > 0);
}

#[test]
fn events_cut_traffic_against_periodic() {
    let r = topology(&[
        config("upper_body_74.toml").to_str().unwrap(),
        "--mode",
        "events",
        "--duration",
        "0.5",
    ]);
    let ratio = r["traffic"]["ratio"].as_f64().unwrap();
    assert!(ratio > 0.0 && ratio < 0.5, "event traffic ratio {ratio}");
    let p = topology(&[
        config("upper_body_74.toml").to_str().unwrap(),
        "--duration",
        "0.5",
    ]);
    let pr = p["traffic"]["ratio"].as_f64().unwrap();
    assert!((pr - 1.0).abs() < 0.02, "periodic ratio {pr}");
}

#[test]
fn faults_reorganize_and_recover() {
    let r = file("faults_204.toml");
    assert!(r["reorganizations"].as_u64().unwrap() >= 1);
    assert!(r["recovery_time_us"].is_number(), "{r}");
    assert_eq!(r["ids_unique"], true);
    assert_eq!(r["adjacency_correct"], true);
}

/// The report bytes of a run that must succeed.
fn report_bytes(args: &[&str]) -> Vec<u8> {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

#[test]
fn same_seed_same_bytes() {
    let run = |seed: &str| {
        report_bytes(&[
            "topology",
            "--rows",
            "4",
            "--cols",
            "4",
            "--fail-links",
            "0.1",
            "--duration",
            "0.1",
            "--json",
            "--seed",
            seed,
        ])
    };
    assert_eq!(run("7"), run("7"));
}

/// Six patches on one, two and three threads: the same report, byte for byte.
#[test]
fn any_number_of_threads_same_bytes() {
    let run = |threads: &str| {
        report_bytes(&[
            "topology",
            "--cells",
            "300",
            "--patch-cells",
            "50",
            "--fail-links",
            "0.03",
            "--duration",
            "0.06",
            "--json",
            "--threads",
            threads,
        ])
    };
    let one = run("1");
    assert_eq!(run("2"), one);
    assert_eq!(run("3"), one);
}

fn expect_error(args: &[&str], needle: &str) {
    let out = bin().args(args).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
    assert!(out.stdout.is_empty());
}

fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_input_is_a_one_line_error() {
    let unknown = temp_file(
        "unknown.toml",
        "[[network.patches]]\nname = \"a\"\nrows = 2\ncols = 2\nwobble = 1\n",
    );
    expect_error(&["topology", unknown.to_str().unwrap()], "unknown.toml:5");
    expect_error(&["topology", unknown.to_str().unwrap()], "wobble");
    let zero = temp_file(
        "zero.toml",
        "[[network.patches]]\nname = \"a\"\nrows = 0\ncols = 2\n[network.interfaces]\nauto = 1\n",
    );
    expect_error(
        &["topology", zero.to_str().unwrap()],
        "zero.toml:3: network.patches[0].rows",
    );
    let negative = temp_file(
        "neg.toml",
        "[[network.patches]]\nname = \"a\"\nrows = 2\ncols = -3\n[network.interfaces]\nauto = 1\n",
    );
    expect_error(
        &["topology", negative.to_str().unwrap()],
        "neg.toml:4: network.patches[0].cols",
    );
    let none = temp_file(
        "none.toml",
        "[[network.patches]]\nname = \"a\"\nrows = 2\ncols = 2\n",
    );
    expect_error(&["topology", none.to_str().unwrap()], "interfaces");
    let interior = temp_file(
        "interior.toml",
        "[[network.patches]]\nname = \"a\"\nrows = 3\ncols = 3\n[network.interfaces]\nports = [{ patch = \"a\", row = 1, col = 1, port = 0 }]\n",
    );
    expect_error(
        &["topology", interior.to_str().unwrap()],
        "interior.toml:6: network.interfaces.ports[0].port",
    );
    expect_error(
        &["topology", "/nonexistent/skin.toml"],
        "/nonexistent/skin.toml",
    );
    expect_error(&["topology", "--cells", "0"], "--cells");
    expect_error(
        &["topology", "--cells", "10", "--threads", "0"],
        "--threads",
    );
    expect_error(
        &["topology", "--cells", "10", "--fail-links", "2"],
        "--fail-links",
    );
    expect_error(&["topology"], "--cells");
}

/// The verdict follows the measurement: in `port_80` (80 cells behind one port, not overloaded)
/// packets queue behind a cell's own FIFO, a measured hop exceeds the round-robin bound, and the
/// deadline is not vouched for; in `chain_14` every hop stays within it.
#[test]
fn the_deadline_verdict_needs_the_bound_to_hold_in_the_run() {
    let a = file("port_80.toml");
    assert_eq!(a["overloaded"], false, "{a}");
    let (worst, bound) = (
        a["per_hop_worst_us"].as_f64().unwrap(),
        a["per_hop_bound_us"].as_f64().unwrap(),
    );
    assert!(worst > bound + 1.0, "{a}");
    assert_eq!(a["bound_holds"], false, "{a}");
    assert_eq!(a["deadline_met"], false, "{a}");
    let c = file("chain_14.toml");
    assert_eq!(c["bound_holds"], true, "{c}");
    assert!(c["e2e_latency_us"]["max"].as_f64().unwrap() <= c["deadline_us"].as_f64().unwrap());
}
