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
    // Link 3 (structure, a point on a cell) and the top of the tool beyond the wrist, pressed at
    // once, 8 N and 3 N. (The points of this file lay up to 197 mm off their links and were
    // snapped onto them; such a file is an error now, so these are on the surfaces.)
    let file = temp(
        "two.json",
        r#"[{"link": "sara/link3", "p": [0.2086, 0.0142, 0.5800], "f": [-4.95, 4.83, 4.03], "t0": 0.4, "duration_s": 0.5},
            {"link": "sara/ee", "p": [-0.0398, 0.1742, 1.1486], "f": [0.0, 0.0, -3.0], "t0": 0.4, "duration_s": 0.5}]"#,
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
    // the structure's trajectory carries its link's surface (the robot's model at the
    // encoders), so recognize reads it end to end from the file alone
    let mut names: Vec<std::path::PathBuf> =
        files.iter().map(|f| f.as_ref().unwrap().path()).collect();
    names.sort();
    let link3 = names
        .iter()
        .find(|p| {
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
            v["link"] == "sara/link3"
        })
        .expect("a trajectory on sara/link3");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(link3).unwrap()).unwrap();
    let triangles = v["surface"]["triangles"].as_array().map_or(0, Vec::len);
    assert!(
        triangles > 10,
        "{}: {triangles} surface triangles",
        link3.display()
    );
    let read = hexskin(&["recognize", link3.to_str().unwrap(), "--json"]);
    assert!(
        read.status.success(),
        "{}",
        String::from_utf8_lossy(&read.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();
    assert!(r["label"].is_string() || r[0]["label"].is_string(), "{r}");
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

/// Virtual buttons and a slider on `sara` driven by the intrinsic estimates (000 Fig. 4), SARA's
/// 16 measurements and `typical` model error (the defaults), seed 1: every button press lands on
/// its button, the slider reports every press within 0.1 of its level (14 mm of its 140 mm), and
/// the presses where no button is press none.
#[test]
fn intrinsic_buttons_and_slider_on_sara() {
    let out = hexskin(&["localize", "--buttons", "--seed", "1", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["sensors"], "sara");
    assert_eq!(v["model_error"], "typical");
    let b = &v["buttons"];
    assert_eq!(b["button_presses"], 12, "{b}");
    assert_eq!(b["correct"], 12, "{b}");
    assert_eq!(b["false_presses"], 0, "{b}");
    let errors = b["slider_level_errors"].as_array().unwrap();
    assert_eq!(errors.len(), 5);
    for e in errors {
        assert!(e.as_f64().is_some_and(|e| e <= 0.1), "{b}");
    }
}
