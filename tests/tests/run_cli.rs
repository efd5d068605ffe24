//! `hexskin run` end to end on scenario files: a URDF robot without a skin section gets a default
//! skin; bad input (a URDF that does not parse, a patch on a missing link, an object overlapping
//! the robot at the start, an unknown object kind, a bad value) is one line on stderr naming the
//! file and the problem, exit code 2, and no panic.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-run-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(file: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.arg("run").arg(file);
    if !extra.contains(&"--duration") {
        c.args(["--duration", "0.02"]);
    }
    c.args(extra).output().expect("runs")
}

/// Write `text` as a scenario in its own directory and run it; returns (exit code, stderr).
fn run_text(name: &str, text: &str, files: &[(&str, &str)]) -> (i32, String, PathBuf) {
    let dir = scratch(name);
    for (f, body) in files {
        std::fs::write(dir.join(f), body).unwrap();
    }
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let out = run(&path, &[]);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).to_string(),
        dir,
    )
}

/// A bad scenario: exit 2, one line on stderr that names the scenario file and contains every
/// one of `needles`.
fn assert_bad(name: &str, text: &str, files: &[(&str, &str)], needles: &[&str]) {
    let (code, stderr, dir) = run_text(name, text, files);
    assert_eq!(code, 2, "{name}: exit code, stderr {stderr}");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "{name}: one line: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{name}: `{n}` missing from {stderr}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_urdf_that_does_not_parse_is_named() {
    assert_bad(
        "bad-urdf",
        "[robot]\nurdf = \"broken.urdf\"\n",
        &[("broken.urdf", "<robot name=\"x\"><link name=\"a\"></robot")],
        &["broken.urdf", "URDF"],
    );
}

#[test]
fn a_missing_urdf_file_is_named() {
    assert_bad(
        "no-urdf",
        "[robot]\nurdf = \"nowhere.urdf\"\n",
        &[],
        &["nowhere.urdf"],
    );
}

#[test]
fn a_skin_patch_on_a_missing_link_names_the_link_and_the_line() {
    assert_bad(
        "missing-link",
        r#"[robot]
builtin = "hrp2-upper"

[[skin.patches]]
name = "p"
link = "no_such_link"
region = { kind = "face", face = "+x", rows = 2, cols = 2 }
"#,
        &[],
        &[
            "scenario.toml:",
            "skin patch `p`",
            "no_such_link",
            "hrp2-upper",
        ],
    );
}

#[test]
fn an_object_inside_the_robot_at_the_start_is_refused() {
    // The box sits wholly inside the torso: no surface point of the torso is in it, the volume
    // check catches it.
    assert_bad(
        "swallowed",
        r#"[robot]
builtin = "hrp2-upper"

[[world.objects]]
name = "intruder"
shape = { kind = "box", size_m = [0.1, 0.1, 0.1] }
mass_kg = 1.0
stiffness_n_per_m = 5000.0
path = [ { t_s = 0.0, xyz_m = [0.0, 0.0, 1.05] } ]
"#,
        &[],
        &["intruder", "torso", "overlaps"],
    );
    // Half in the right forearm's skin.
    assert_bad(
        "pierced",
        r#"[robot]
builtin = "hrp2-upper"

[[world.objects]]
name = "pole"
shape = { kind = "cylinder", radius_m = 0.03, length_m = 1.5 }
mass_kg = 1.0
stiffness_n_per_m = 5000.0
path = [ { t_s = 0.0, xyz_m = [0.0, -0.25, 0.8] } ]
"#,
        &[],
        &["pole", "overlaps"],
    );
}

#[test]
fn an_unknown_object_kind_is_named_with_its_line() {
    assert_bad(
        "pyramid",
        r#"[robot]
builtin = "hrp2-upper"

[[world.objects]]
name = "pyr"
shape = { kind = "pyramid", size_m = [0.2, 0.2, 0.2] }
mass_kg = 1.0
stiffness_n_per_m = 5000.0
path = [ { t_s = 0.0, xyz_m = [1.0, 0.0, 1.0] } ]
"#,
        &[],
        &["scenario.toml:6", "pyramid"],
    );
}

#[test]
fn bad_values_and_files_are_one_line_errors() {
    assert_bad(
        "unknown-robot",
        "[robot]\nbuiltin = \"r2d2\"\n",
        &[],
        &["r2d2"],
    );
    assert_bad(
        "negative-duration",
        "[robot]\nbuiltin = \"hrp2-upper\"\n[run]\nduration_s = -1.0\n",
        &[],
        &["run.duration_s"],
    );
    assert_bad("not-toml", "[robot\nbuiltin = 3\n", &[], &["scenario.toml"]);
    let out = bin()
        .args(["run", "/nonexistent/scenario.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/scenario.toml"));
}

#[test]
fn a_urdf_robot_without_a_skin_gets_one_cell_per_link_at_least_and_runs() {
    let urdf = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
        .join("configs/urdf/branching_torso.urdf");
    let text = std::fs::read_to_string(&urdf).unwrap();
    let links = text.matches("<link ").count();
    assert!(links >= 3);
    let dir = scratch("urdf-default-skin");
    let path = dir.join("scenario.toml");
    std::fs::write(&path, format!("[robot]\nurdf = \"{}\"\n", urdf.display())).unwrap();
    // 1,355 cells on this robot: organizing takes a few tens of milliseconds.
    let out = run(&path, &["--json", "--duration", "0.15"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = v["cells"].as_u64().unwrap() as usize;
    assert!(cells >= links, "{cells} cells for {links} links");
    assert_eq!(v["organized"], true);
    assert!(v["received"]["samples"].as_u64().unwrap() > 0);
    for k in ["sim_time_s", "wall_time_s", "real_time_factor"] {
        assert!(v[k].as_f64().is_some(), "{k}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// The report without its wall-clock fields, which differ from run to run.
fn report_without_timing(out: &Output) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("a JSON report");
    let o = v.as_object_mut().unwrap();
    for k in [
        "wall_time_s",
        "real_time_factor",
        "cpu_time_s",
        "real_time_factor_cpu",
    ] {
        o.remove(k);
    }
    v
}

/// `hexskin run --threads N`: the skin's seven patches (hrp2-upper) on one thread or on three
/// give the same report and the same recording, byte for byte — while a finger presses both
/// upper arms, so the patches' stimuli come from the shared world during the run.
#[test]
fn any_number_of_threads_same_report_and_recording() {
    let dir = scratch("threads");
    let scenario =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/configs/hrp2_touch.toml");
    let mut runs = Vec::new();
    for threads in ["1", "3"] {
        let file = dir.join(format!("t{threads}.mcap"));
        let out = run(
            &scenario,
            &[
                "--duration",
                "2.3",
                "--seed",
                "4",
                "--json",
                "--threads",
                threads,
                "--record",
                file.to_str().unwrap(),
            ],
        );
        assert!(
            out.status.success(),
            "--threads {threads}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        runs.push((report_without_timing(&out), std::fs::read(&file).unwrap()));
    }
    let (one, three) = (&runs[0], &runs[1]);
    assert!(
        one.0["received"]["force_events"].as_u64().unwrap() > 0,
        "{}",
        one.0
    );
    assert_eq!(one.0, three.0, "the reports differ");
    assert!(one.1 == three.1, "the recordings differ");
    let bad = run(&scenario, &["--threads", "0"]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("--threads 0: must be at least 1"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
