//! `hexskin run FILE --runtime actors`: the skin's cells as tasks on the wall clock, the world
//! stepping beside them; the touches of the scene reach the host as the world makes them.

use tests::succeeded;

fn hexskin() -> std::process::Command {
    tests::hexskin!()
}

#[test]
fn the_live_runtime_feels_the_worlds_touches() {
    let out = succeeded(
        hexskin()
            .args([
                "run",
                "scenarios/configs/hrp2_touch.toml",
                "--runtime",
                "actors",
                "--time-scale",
                "0.5",
                "--duration",
                "1.3",
                "--json",
            ])
            .output()
            .unwrap(),
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["organized"], true, "{r}");
    assert!(r["received"]["samples"].as_u64() > Some(1000), "{r}");
    // the left upper arm press (4 N from 0.9 s on) is the world's, felt by the cells
    assert!(r["received"]["force_events"].as_u64() >= Some(1), "{r}");
    let max_force = r["per_cell"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["max_force_n"].as_f64())
        .fold(0.0, f64::max);
    assert!((3.0..5.0).contains(&max_force), "{max_force} N: {r}");
    assert!(r["world"]["steps"].as_u64() > Some(1000), "{r}");
    // the cells keep the IDs of a first organization, so the pressed cell is the one the
    // co-simulation names
    let sim = succeeded(
        hexskin()
            .args([
                "run",
                "scenarios/configs/hrp2_touch.toml",
                "--duration",
                "1.3",
                "--json",
            ])
            .output()
            .unwrap(),
    );
    let s: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let pressed = |r: &serde_json::Value| -> Vec<u64> {
        r["per_cell"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["max_force_n"].as_f64() > Some(1.0))
            .map(|c| c["cell_id"].as_u64().unwrap())
            .collect()
    };
    assert!(!pressed(&s).is_empty(), "{s}");
    assert_eq!(pressed(&r), pressed(&s));
}

#[test]
fn time_scale_without_the_live_runtime_is_refused() {
    for args in [
        vec!["--time-scale", "0.5"],
        vec!["--runtime", "actors", "--time-scale", "2"],
    ] {
        let out = hexskin()
            .args(["run", "scenarios/configs/hrp2_touch.toml"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("--time-scale"), "{err}");
    }
}
