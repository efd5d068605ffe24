//! End-to-end: `hexskin recognize` on synthetic touch files, and its errors on bad input.

use std::path::PathBuf;
use std::process::Command;

use estimator::recognize::synth::{Part, TouchNoise, Variation, design, touch_trajectory};
use rand::SeedableRng;

fn dir() -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-recognize-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn touch_file(class: usize, seed: u64, path: &PathBuf) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let d = design(class, &Variation::default(), &mut rng);
    let t = touch_trajectory(
        &d,
        Part::Cylinder { radius_m: 0.05 },
        2.0,
        &TouchNoise::default(),
        &mut rng,
    );
    std::fs::write(path, serde_json::to_string(&t.file).unwrap()).unwrap();
}

fn hexskin(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn recognizes_files_one_json_line_each() {
    let d = dir();
    let (a, b) = (d.join("three.json"), d.join("seven.json"));
    touch_file(3, 1, &a);
    touch_file(7, 2, &b);
    let (code, out, err) = hexskin(&[
        "recognize",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--charset",
        "digits",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{out}");
    for (line, want) in lines.iter().zip(["3", "7"]) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["label"], want, "{line}");
        assert!(v["confidence"].as_f64().unwrap() > 0.0);
        assert_eq!(v["top3"].as_array().unwrap().len(), 3);
    }
}

#[test]
fn bad_input_gives_one_clear_line_and_exit_code_2() {
    let d = dir();
    let good = d.join("good.json");
    touch_file(1, 3, &good);
    let text = std::fs::read_to_string(&good).unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty.json", r#"{"samples": []}"#.to_string(), "empty"),
        (
            "nan.json",
            r#"{"samples": [{"t": 0.0, "p": [NaN, 0, 0], "f": [0, 0, -6]}]}"#.to_string(),
            "NaN",
        ),
        (
            "notjson.json",
            "this is not json".to_string(),
            "not valid JSON",
        ),
        (
            "badmesh.json",
            {
                let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
                v["surface"]["triangles"][0] = serde_json::json!([0, 1, 999999]);
                v.to_string()
            },
            "refers to vertex 999999",
        ),
    ];
    for (name, body, want) in cases {
        let p = d.join(name);
        std::fs::write(&p, body).unwrap();
        let (code, out, err) = hexskin(&["recognize", p.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(out.is_empty(), "{name}: {out}");
        assert!(err.contains(want) && err.contains(name), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
    }
}

/// `--evaluate` on the held-out writer, tiny: both networks, three charsets, every class scored,
/// and the committed group CNN's accuracy the same at all 24 angles (the ink frame end to end).
#[test]
fn evaluate_scores_the_held_out_writer_and_the_group_cnn_is_flat_in_angle() {
    let (code, out, err) = hexskin(&[
        "recognize",
        "--evaluate",
        "1",
        "--set",
        "test",
        "--curve",
        "1",
        "--seed",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = v["evaluation"].as_array().unwrap();
    assert_eq!(rows.len(), 6, "2 networks × 3 charsets");
    for r in rows {
        let score = &r["score"];
        let n = score["labels"].as_array().unwrap().len();
        assert_eq!(score["samples"], n, "one symbol per class: {score}");
        assert_eq!(score["per_class"].as_array().unwrap().len(), n);
        let acc = score["accuracy"].as_f64().unwrap();
        assert!(score["top3_accuracy"].as_f64().unwrap() >= acc);
        if score["charset"] == "all" {
            continue;
        }
        let curve = r["rotation_curve"].as_array().unwrap();
        assert_eq!(curve.len(), 24);
        assert_eq!(curve[23]["angle_deg"], 345.0);
        if r["model"] == "gcnn" {
            assert_eq!(r["rotation_spread"], 0.0, "{curve:?}");
        }
    }
}

/// The end-to-end demo: symbols written on the simulated `sara` arm, sensed by the intrinsic sense
/// of touch (observer + localization), turned into touch trajectories and read; recorded to MCAP.
#[test]
fn demo_reads_symbols_written_on_the_arm_and_records_them() {
    let d = dir();
    let mcap = d.join("demo.mcap");
    let args = [
        "recognize",
        "--demo",
        "--symbols",
        "2",
        "--seed",
        "4",
        "--json",
        "--record",
        mcap.to_str().unwrap(),
    ];
    let (code, out, err) = hexskin(&args);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let symbols = v["symbols"].as_array().unwrap();
    assert_eq!(symbols.len(), 2, "{out}");
    for s in symbols {
        assert!(s["truth"].is_string(), "{s}");
        assert!(s["error"].is_null(), "the pipeline refused a symbol: {s}");
        assert!(s["read"].is_string(), "{s}");
        // the intrinsic sense of touch followed the finger: most samples carry an estimate and
        // the estimated contact points lie within a few millimetres of the true ones
        assert!(
            s["estimated"].as_u64().unwrap() * 2 > s["samples"].as_u64().unwrap(),
            "{s}"
        );
        assert!(s["loc_err_mm"].as_f64().unwrap() < 5.0, "{s}");
        // the robot reads the symbol on the link its own estimates name, and they name the
        // link written on
        assert_eq!(s["read_link"], s["link"], "{s}");
    }
    // the recognized symbols are on their MCAP channel
    let bytes = std::fs::read(&mcap).unwrap();
    let has = |pat: &[u8]| bytes.windows(pat.len()).any(|w| w == pat);
    assert!(has(b"/touch/symbols"), "no /touch/symbols channel");
    assert!(has(b"hexskin.RecognizedSymbol"));
    // same seed, same run
    let (_, again, _) = hexskin(&args[..7]);
    let w: serde_json::Value = serde_json::from_str(&again).unwrap();
    assert_eq!(v["symbols"], w["symbols"]);
}

/// The shipped key-pose scenario: a digit read on the arm sends it to the key pose of that digit.
#[test]
fn a_digit_read_on_the_arm_sends_it_to_that_key_pose() {
    let cfg = concat!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"),
        "/configs/keypose_digits.toml"
    );
    let (code, out, err) = hexskin(&[
        "recognize",
        "--demo",
        "--symbols",
        "1",
        "--keyposes",
        cfg,
        "--seed",
        "2",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let s = &v["symbols"][0];
    let read = s["read"].as_str().unwrap();
    assert!(read.parse::<u8>().is_ok(), "only digits are written: {s}");
    assert_eq!(s["moved_to"], read, "{s}");
    assert_eq!(s["arrived"], true, "{s}");
    let poses: toml::Value = toml::from_str(&std::fs::read_to_string(cfg).unwrap()).unwrap();
    let want = poses["poses"][read].as_array().unwrap();
    let q = v["final_q_rad"].as_array().unwrap();
    for (a, b) in q.iter().zip(want) {
        let (a, b) = (a.as_f64().unwrap(), b.as_float().unwrap());
        assert!((a - b).abs() <= 0.011, "joint at {a}, key pose {b}");
    }
    // a key-pose file with a wrong joint count is refused clearly
    let bad = dir().join("bad_keyposes.toml");
    std::fs::write(
        &bad,
        "omega_max_rad_s = 0.8\naccuracy_rad = 0.01\n[poses]\n\"1\" = [0.0, 0.1]\n",
    )
    .unwrap();
    let (code, _, err) = hexskin(&["recognize", "--demo", "--keyposes", bad.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bad_keyposes.toml") && err.contains("joint values"),
        "{err}"
    );
}
