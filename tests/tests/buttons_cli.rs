//! `hexskin buttons` (issue 5): bad input, and the shipped teach-and-press demo.

use std::process::Command;

#[test]
fn buttons_file_without_buttons_section_is_an_error() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-buttons-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("b.toml");
    std::fs::write(&p, "[robot]\nbuiltin = \"hrp2-upper\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args(["buttons", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("no [buttons] section"), "{err}");
}

#[test]
fn buttons_unknown_field_names_line_and_field() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-buttons2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("b.toml");
    std::fs::write(
        &p,
        "[robot]\nbuiltin = \"hrp2-upper\"\n[buttons]\nbuttons = []\nbogus = 1\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args(["buttons", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("b.toml:5") && err.contains("bogus"), "{err}");
}

/// The shipped teach-and-press demo (`scenarios/configs/buttons/demo.toml`).
fn demo() -> serde_json::Value {
    let p = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
        .join("configs/buttons/demo.toml");
    let out = tests::succeeded(
        Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
            .args(["buttons", p.to_str().unwrap(), "--json", "--seed", "1"])
            .output()
            .unwrap(),
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn presses(r: &serde_json::Value, name: &str) -> Vec<f64> {
    r["activations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["name"] == name && a["event"] == "pressed")
        .map(|a| a["t"].as_f64().unwrap())
        .collect()
}

#[test]
fn buttons_demo_circle_slider_and_moved_button() {
    let r = demo();
    // every scripted probe holds (circle inside / outside, polygon inside, F4 new / old place)
    assert_eq!(r["probes_ok"], true, "{}", r["probes"]);
    // the circle was taught on the left palm by centre then circumference: radius = one cell
    let taught = r["taught"].as_array().unwrap();
    let circle = taught.iter().find(|t| t["name"] == "circle").unwrap();
    let radius = circle["shape"]["radius_m"].as_f64().unwrap();
    assert!((radius - 0.032).abs() < 0.003, "{circle}");
    // fires only inside its shape: presses at its centre (7 s) and circumference cell (10 s),
    // none for the two taps 63 mm away (8 s, 9 s)
    let c = presses(&r, "circle");
    assert!(c.iter().any(|t| (7.0..7.6).contains(t)), "{c:?}");
    assert!(!c.iter().any(|t| (8.0..9.9).contains(t)), "{c:?}");
    // the slider's level follows the finger along it: the finger slides from its start (10.2 s)
    // to its end (12.2 s) at constant speed; the level (100 … 1000) stays within one cell pitch
    // (31.7 mm of 95 mm, the contact is the centroid of the pressed cells) of the finger and
    // never goes back by more than the noise
    let levels: Vec<(f64, f64)> = r["activations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["name"] == "stiffness" && a["event"] == "level")
        .map(|a| (a["t"].as_f64().unwrap(), a["value"].as_f64().unwrap()))
        .collect();
    assert!(levels.len() > 10, "{levels:?}");
    assert!(
        levels.windows(2).all(|w| w[1].1 >= w[0].1 - 5.0),
        "{levels:?}"
    );
    for &(t, v) in &levels {
        let finger = 100.0 + 900.0 * ((t - 10.2) / 2.0).clamp(0.0, 1.0);
        assert!(
            (v - finger).abs() < 320.0,
            "level {v} at {t} s, finger at {finger}"
        );
    }
    assert!(
        levels[0].1 < 200.0 && levels.last().unwrap().1 > 800.0,
        "{levels:?}"
    );
    // F4 was dragged one cell (31.7 mm) along the palm; it fires at the new place only
    let moved = r["buttons"]["F4"]["moved_m"].as_array().unwrap();
    assert!(
        (moved[2].as_f64().unwrap() - 0.0317).abs() < 0.003,
        "{moved:?}"
    );
    let f4 = presses(&r, "F4");
    assert!(f4.iter().any(|t| (15.0..15.6).contains(t)), "{f4:?}");
    assert!(!f4.iter().any(|t| (16.0..16.6).contains(t)), "{f4:?}");
    // F1–F3 and the arrow fired once each
    for b in ["F1", "F2", "F3", "up", "quad"] {
        assert!(!presses(&r, b).is_empty(), "{b} never pressed");
    }
}

/// Button events are observations: recorded to MCAP on `/buttons` (the same
/// `Observation::Button` the zenoh bus publishes on `hexskin/<robot>/buttons/<name>`), one per
/// reported activation, with the simulated time as log time.
#[test]
fn buttons_demo_events_are_recorded_on_buttons_topic() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-buttons-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("b.mcap");
    let p = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
        .join("configs/buttons/demo.toml");
    let out = tests::succeeded(
        Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
            .args([
                "buttons",
                p.to_str().unwrap(),
                "--json",
                "--seed",
                "1",
                "--record",
            ])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bytes = std::fs::read(&rec).unwrap();
    let mut events = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/buttons" {
            let e: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            assert_eq!(
                m.log_time,
                e["t_ns"].as_u64().unwrap(),
                "simulated log time"
            );
            events.push(e);
        }
    }
    assert_eq!(events.len(), r["activations"].as_array().unwrap().len());
    for (name, kind) in [("F1", "function"), ("stiffness", "slider"), ("up", "arrow")] {
        assert!(
            events
                .iter()
                .any(|e| e["name"] == name && e["kind"] == kind && e["active"] == true),
            "no active {kind} event of {name}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
