//! `hexskin localize`: the JSON contract, determinism, touch files and bad input.

use std::process::Command;

fn hexskin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args(args)
        .output()
        .expect("run hexskin")
}

fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-localize-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn json_report_has_both_methods_and_is_deterministic() {
    let out = hexskin(&["localize", "--touches", "6", "--seed", "3", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["touches"], 6);
    for m in ["skin", "intrinsic"] {
        let r = &v["methods"][m];
        for key in ["detection_rate", "latency_ms"] {
            assert!(r.get(key).is_some(), "{m}.{key}");
        }
        assert!(r["loc_err_mm"].get("p50").is_some() && r["loc_err_mm"].get("p95").is_some());
        assert!(r["force_err_n"].get("p95").is_some());
        let bins = r["by_force"].as_array().unwrap();
        assert_eq!(bins.len(), 4);
        assert!(bins[3]["hi_n"].is_null(), "the last force bin is open");
        let total: u64 = bins.iter().map(|b| b["touches"].as_u64().unwrap()).sum();
        assert_eq!(total, 6);
        assert_eq!(r["by_contacts"][0]["contacts"], 1);
    }
    let again = hexskin(&["localize", "--touches", "6", "--seed", "3", "--json"]);
    assert_eq!(out.stdout, again.stdout, "same seed, same bytes");
}

#[test]
fn touches_file_with_two_simultaneous_contacts() {
    // Link 4 (structure) and the tool beyond the wrist, pressed at once, 8 N and 3 N.
    let file = temp(
        "two.json",
        r#"[{"link": "sara/link4", "p": [0.45, 0.2, 0.75], "f": [0.0, 0.0, -8.0], "t0": 0.4, "duration_s": 0.5},
            {"link": "sara/ee", "p": [0.6, 0.3, 0.6], "f": [0.0, 0.0, -3.0], "t0": 0.4, "duration_s": 0.5}]"#,
    );
    let traj = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-localize-traj-{}", std::process::id()));
    let out = hexskin(&[
        "localize",
        "--touches-file",
        file.to_str().unwrap(),
        "--trajectories",
        traj.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["touches"], 2);
    assert_eq!(v["methods"]["intrinsic"]["by_contacts"][0]["contacts"], 2);
    assert_eq!(v["methods"]["intrinsic"]["detection_rate"], 1.0);
    let files: Vec<_> = std::fs::read_dir(&traj).unwrap().collect();
    assert!(files.len() >= 2, "one trajectory per contact");
    let first: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(traj.join("touch_000.json")).unwrap())
            .unwrap();
    assert_eq!(first["frame"], "base");
    assert!(first["samples"].as_array().unwrap().len() > 100);
}

#[test]
fn unknown_link_in_a_touches_file_is_a_one_line_error() {
    let file = temp(
        "bad.json",
        r#"[{"link": "sara/link9", "p": [0, 0, 1], "f": [1, 0, 0], "t0": 0.4, "duration_s": 0.5}]"#,
    );
    let out = hexskin(&[
        "localize",
        "--touches-file",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("touch [0]: link `sara/link9` does not exist on robot `sara`"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1);
    assert!(out.stdout.is_empty());
    let typo = temp(
        "typo.json",
        r#"[{"link": "sara/link4", "pos": [0, 0, 1], "f": [1, 0, 0], "t0": 0.4, "duration_s": 0.5}]"#,
    );
    let out = hexskin(&["localize", "--touches-file", typo.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("typo.json:1"),
        "names file and line"
    );
}
