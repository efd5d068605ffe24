//! `hexskin teach`: the simulated report's shape and determinism, the JSON-lines interaction API,
//! and bad input (unknown sensor or joint, corrupt example file) without losing the file.

use std::io::Write;
use std::process::{Command, Stdio};

fn hexskin(args: &[&str], stdin: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run hexskin");
    // The command may exit before reading stdin (e.g. a corrupt example file).
    let _ = child.stdin.take().unwrap().write_all(stdin.as_bytes());
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-teach-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn simulate_json_has_the_contract_fields_and_is_deterministic() {
    let args = [
        "teach",
        "--simulate",
        "--json",
        "--seed",
        "3",
        "--touches",
        "60",
        "--teachers-per-level",
        "1",
    ];
    let (code, out, err) = hexskin(&args, "");
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 1, "one JSON object on stdout");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let teachers = v["teachers"].as_array().unwrap();
    assert_eq!(teachers.len(), 3);
    for t in teachers {
        for key in [
            "name",
            "level",
            "touches",
            "examples",
            "ratio_curve",
            "final_error",
        ] {
            assert!(t.get(key).is_some(), "teacher lacks {key}: {t}");
        }
        assert!(t["touches"].as_u64().unwrap() > 0);
    }
    let levels: Vec<&str> = teachers
        .iter()
        .map(|t| t["level"].as_str().unwrap())
        .collect();
    assert_eq!(levels, ["fixed", "elastic", "primitive"]);
    let row = &v["knn_vs_ridge"][0];
    for key in ["train", "test", "knn_rmsd", "ridge_rmsd"] {
        assert!(row.get(key).is_some(), "row lacks {key}");
    }
    assert!(v["subset_speedup"].as_f64().unwrap() >= 1.0);
    assert_eq!(v["mds"].as_array().unwrap().len(), 3);
    let (_, again, _) = hexskin(&args, "");
    assert_eq!(out, again, "same seed, same bytes");
}

#[test]
fn scripted_session_touches_corrects_saves_and_reloads() {
    let dir = tmp("script");
    let file = dir.join("examples.json");
    let _ = std::fs::remove_file(&file);
    let f = file.to_str().unwrap();
    let script = concat!(
        "{\"touch\": {\"time_s\": 0.5, \"push_ms\": {\"r_shin/back\": 300}}}\n",
        "{\"correct\": {\"joints_rad\": {\"r_knee\": 0.6}}}\n",
        "{\"touch\": {\"time_s\": 1.0, \"push_ms\": {\"r_shin/back\": 150}}}\n",
        "{\"motion\": {}}\n",
    );
    let (code, out, err) = hexskin(&["teach", "--script", "--examples", f], script);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5, "{out}");
    assert_eq!(
        lines[0]["guess"]["modification_rad"]["r_knee"], 0.0,
        "nothing known yet"
    );
    assert_eq!(lines[1]["learned"]["examples"], 1);
    let half = lines[2]["guess"]["modification_rad"]["r_knee"]
        .as_f64()
        .unwrap();
    assert!(
        (half - 0.3).abs() < 0.05,
        "half the push, about half the knee: {half}"
    );
    // the still motion's two ends, the corrected posture at 0.5 s, and the touch at 1.0 s, which
    // edits the posture there and makes it a keyframe (issue 8, item 2)
    let times: Vec<f64> = lines[3]["motion"]["keyframes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["time_s"].as_f64().unwrap())
        .collect();
    assert_eq!(times, [0.0, 0.5, 1.0, 2.0]);
    assert_eq!(lines[4]["done"]["corrections"], 1);
    assert!(file.exists());

    // A new session loads the examples and knows the touch at once.
    let (code, out, err) = hexskin(
        &["teach", "--script", "--examples", f],
        "{\"touch\": {\"time_s\": 0.2, \"push_ms\": {\"r_shin/back\": 300}}}\n",
    );
    assert_eq!(code, 0, "{err}");
    let first: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    assert_eq!(first["guess"]["considered"], 1);
    assert!(
        first["guess"]["modification_rad"]["r_knee"]
            .as_f64()
            .unwrap()
            > 0.3
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_commands_are_answered_with_errors_and_exit_2() {
    let script = concat!(
        "{\"touch\": {\"time_s\": 0.5, \"push_ms\": {\"r_tail/front\": 300}}}\n",
        "{\"touch\": {\"time_s\": 0.5, \"push_ms\": {\"head/top\": 100}}}\n",
        "{\"correct\": {\"joints_rad\": {\"r_wing\": 0.1}}}\n",
        "{\"dance\": {}}\n",
    );
    let (code, out, err) = hexskin(&["teach", "--script"], script);
    assert_eq!(code, 2);
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4, "{out}");
    let e0 = lines[0]["error"].as_str().unwrap();
    assert!(
        e0.starts_with("stdin:1:") && e0.contains("r_tail/front"),
        "{e0}"
    );
    assert!(lines[1].get("guess").is_some());
    let e2 = lines[2]["error"].as_str().unwrap();
    assert!(e2.starts_with("stdin:3:") && e2.contains("r_wing"), "{e2}");
    assert!(lines[3]["error"].as_str().unwrap().starts_with("stdin:4:"));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("3 bad command(s)") && err.contains("stdin:1:"),
        "{err}"
    );
}

#[test]
fn corrupt_example_file_is_an_error_and_stays_untouched() {
    let dir = tmp("corrupt");
    let file = dir.join("examples.json");
    let junk = "{\"version\": 1, \"robot\": \"vision4g\", \"sensors\": [";
    std::fs::write(&file, junk).unwrap();
    let (code, out, err) = hexskin(
        &["teach", "--script", "--examples", file.to_str().unwrap()],
        "{\"touch\": {\"time_s\": 0.5, \"push_ms\": {\"head/top\": 100}}}\n{\"correct\": {\"joints_rad\": {\"head_pitch\": 0.1}}}\n",
    );
    assert_eq!(code, 2);
    assert!(out.is_empty(), "{out}");
    assert!(
        err.contains("examples.json") && err.contains("line"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1);
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        junk,
        "the file on disk is not replaced"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .collect();
    assert_eq!(leftovers.len(), 1, "no temporary files left behind");
    std::fs::remove_dir_all(&dir).unwrap();

    let (code, _, err) = hexskin(&["teach"], "");
    assert_eq!(code, 2);
    assert!(
        err.contains("--simulate, --script, --serve, --web or --replay"),
        "{err}"
    );
}
