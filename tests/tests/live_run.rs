//! `hexskin run FILE --runtime actors`: the skin's cells as tasks on the wall clock, the world
//! stepping beside them; the touches of the scene reach the host as the world makes them.

use tests::succeeded;

fn hexskin() -> std::process::Command {
    tests::hexskin!()
}

#[test]
fn the_live_runtime_feels_the_worlds_touches() {
    let rec = std::env::temp_dir().join(format!("hexskin-live-{}.mcap", std::process::id()));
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
                "--record",
            ])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    // the recording has the world's truth and the host's map beside the skin's data
    let bytes = std::fs::read(&rec).unwrap();
    let mut topics = std::collections::BTreeMap::<String, usize>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *topics.entry(m.unwrap().channel.topic.clone()).or_default() += 1;
    }
    let _ = std::fs::remove_file(&rec);
    for t in [
        "/world/state",
        "/tf",
        "/skin/topology",
        "/skin/samples",
        "/skin/events",
    ] {
        assert!(topics.get(t) > Some(&0), "{t}: {topics:?}");
    }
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

/// The grasp driven live: the controller's commands hold for their tick of the wall clock, the
/// skin runs as tasks. On the scene without an object it goes through the co-simulation's
/// states to the co-simulation's outcome, each transition within 0.1 s of the simulated one.
#[test]
fn the_grasp_runs_live_through_the_co_simulations_states() {
    let dir = std::env::temp_dir().join(format!("hexskin-live-grasp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let body = tests::explored_body(hexskin(), &dir);
    let grasp = |extra: &[&str]| -> serde_json::Value {
        let out = succeeded(
            hexskin()
                .args(["grasp", "--object", "none", "--json", "--explored"])
                .arg(&body)
                .args(extra)
                .output()
                .unwrap(),
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let sim = grasp(&[]);
    let live = grasp(&["--runtime", "actors"]);
    assert_eq!(live["outcome"], sim["outcome"], "sim {sim}\nlive {live}");
    assert_eq!(
        live["reason_code"], sim["reason_code"],
        "sim {sim}\nlive {live}"
    );
    let states = |r: &serde_json::Value| -> Vec<(String, f64)> {
        r["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["state"].as_str().unwrap().to_string(),
                    s["t"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (a, b) = (states(&sim), states(&live));
    assert!(a.len() >= 3, "{sim}");
    assert_eq!(
        a.iter().map(|s| &s.0).collect::<Vec<_>>(),
        b.iter().map(|s| &s.0).collect::<Vec<_>>()
    );
    for (x, y) in a.iter().zip(&b) {
        assert!(
            (x.1 - y.1).abs() <= 0.1,
            "{} at {} s in sim, {} s live",
            x.0,
            x.1,
            y.1
        );
    }
    assert!(live["live"]["ticks"].as_u64() > Some(1000), "{live}");
    assert_eq!(live["live"]["network"][0]["organized"], true, "{live}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `hexskin run FILE --serve-robot --runtime actors --realtime`: the live world served to a
/// controller in another process (`hexskin grasp --world EP`), which goes through the same
/// states as in one process.
#[test]
fn run_serves_the_live_world_to_a_grasp_in_another_process() {
    let dir = std::env::temp_dir().join(format!("hexskin-live-serve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let body = tests::explored_body(hexskin(), &dir);
    let ep = format!("tcp/127.0.0.1:{}", tests::free_port());
    let server = hexskin()
        .args([
            "run",
            "scenarios/configs/grasp/none.toml",
            "--serve-robot",
            "--runtime",
        ])
        .args(["actors", "--realtime", "--json", "--listen", &ep])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let client = succeeded(
        hexskin()
            .args([
                "grasp",
                "--object",
                "none",
                "--json",
                "--world",
                &ep,
                "--explored",
            ])
            .arg(&body)
            .output()
            .unwrap(),
    );
    let served = succeeded(server.wait_with_output().unwrap());
    let r: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    let s: serde_json::Value = serde_json::from_slice(&served.stdout).unwrap();
    let one = succeeded(
        hexskin()
            .args(["grasp", "--object", "none", "--json", "--explored"])
            .arg(&body)
            .output()
            .unwrap(),
    );
    let one: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    let names = |r: &serde_json::Value| -> Vec<String> {
        r["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["state"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(r["outcome"], one["outcome"], "{r}");
    assert_eq!(names(&r), names(&one), "{r}");
    assert!(s["served"]["commands"].as_u64() > Some(1000), "{s}");
    assert_eq!(s["served"]["ended"], true, "{s}");
    let _ = std::fs::remove_dir_all(&dir);
}
