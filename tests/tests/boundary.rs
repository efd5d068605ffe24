//! The robot/world boundary by construction (docs/ARCHITECTURE.md): no robot-side crate reaches
//! the simulated world (`world`) or the simulated skin network (`network`), directly or through
//! another crate, in its normal dependencies. A controller built on them cannot read the
//! simulator's truth, because it cannot name its types.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// The crates a controller is built from.
const ROBOT_SIDE: [&str; 6] = ["robot", "control", "selforg", "estimator", "apps", "files"];
/// What they must never depend on.
const WORLD_SIDE: [&str; 2] = ["world", "network"];

/// The binary's stack, lowest first: each may depend on those before it, never on those after.
const LAYERS: [&str; 5] = ["files", "apps", "engine", "adapters", "scenarios"];
/// I/O crates the engine (and everything below it) must not reach: the bus, the recorder, the
/// command line and the terminal belong to the adapters and the binary.
const IO_CRATES: [&str; 4] = ["zenoh", "mcap", "clap", "indicatif"];

/// Normal (not dev, not build) dependencies of every workspace package, by name, registry crates
/// included as leaves. A crate from the registry cannot depend on ours, so a path from a
/// robot-side crate to `world` or `network` runs through workspace packages alone
/// (`--no-deps`: no resolution, nothing to download).
fn dependency_graph() -> BTreeMap<String, Vec<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = concat!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"),
        "/../Cargo.toml"
    );
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
            "--manifest-path",
            manifest,
        ])
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata is JSON");
    let packages = meta["packages"].as_array().unwrap();
    packages
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["kind"].is_null())
                .map(|d| d["name"].as_str().unwrap().to_string())
                .collect();
            (p["name"].as_str().unwrap().to_string(), deps)
        })
        .collect()
}

/// Every crate `root` reaches through normal dependencies, with the path to it.
fn reach(graph: &BTreeMap<String, Vec<String>>, root: &str) -> BTreeMap<String, Vec<String>> {
    let mut seen: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut stack = vec![(root.to_string(), vec![root.to_string()])];
    let mut visited = BTreeSet::new();
    while let Some((n, path)) = stack.pop() {
        if !visited.insert(n.clone()) {
            continue;
        }
        for d in graph.get(&n).into_iter().flatten() {
            let mut p = path.clone();
            p.push(d.clone());
            seen.entry(d.clone()).or_insert_with(|| p.clone());
            stack.push((d.clone(), p));
        }
    }
    seen
}

#[test]
fn robot_side_crates_do_not_depend_on_the_world_or_the_sim() {
    let graph = dependency_graph();
    for krate in ROBOT_SIDE {
        assert!(graph.contains_key(krate), "{krate} is not in the workspace");
        let reached = reach(&graph, krate);
        for forbidden in WORLD_SIDE {
            if let Some(path) = reached.get(forbidden) {
                panic!(
                    "robot-side crate `{krate}` depends on `{forbidden}`: {}",
                    path.join(" -> ")
                );
            }
        }
    }
}

/// The check itself can fail: the engine does depend on both, and the binary on the I/O crates.
#[test]
fn the_engine_is_seen_to_depend_on_the_world_and_the_sim() {
    let graph = dependency_graph();
    let reached = reach(&graph, "engine");
    for w in WORLD_SIDE {
        assert!(reached.contains_key(w), "engine does not reach {w}?");
    }
    let reached = reach(&graph, "scenarios");
    for io in IO_CRATES {
        assert!(reached.contains_key(io), "scenarios does not reach {io}?");
    }
}

#[test]
fn the_binary_stack_is_layered() {
    let graph = dependency_graph();
    for (i, krate) in LAYERS.iter().enumerate() {
        let reached = reach(&graph, krate);
        for above in &LAYERS[i + 1..] {
            if let Some(path) = reached.get(*above) {
                panic!(
                    "`{krate}` depends on `{above}`, a layer above it: {}",
                    path.join(" -> ")
                );
            }
        }
    }
}

#[test]
fn the_engine_does_no_io_of_its_own() {
    let graph = dependency_graph();
    for krate in ["files", "apps", "engine"] {
        let reached = reach(&graph, krate);
        for io in IO_CRATES {
            if let Some(path) = reached.get(io) {
                panic!("`{krate}` depends on `{io}`: {}", path.join(" -> "));
            }
        }
    }
}
