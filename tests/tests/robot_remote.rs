//! The controller in its own process (docs/ARCHITECTURE.md, "The robot/world boundary"): the
//! world served by `hexskin run FILE --serve-robot` on a free loopback port, the robot side in a
//! second process — `hexskin grasp --world`, a raw zenoh client, the Python example controller.

use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use tests::workspace;
use tests::{finish, free_port};

use zenoh::Wait;

fn hexskin() -> Command {
    tests::hexskin!()
}

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// `hexskin run FILE --serve-robot` on `port`, its stdout and stderr piped.
fn serve(file: &str, port: u16, extra: &[&str]) -> Child {
    hexskin()
        .args([
            "run",
            file,
            "--serve-robot",
            "--listen",
            &endpoint(port),
            "--json",
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("hexskin runs")
}

fn json_of(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {text}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// The same grasp in one process and in two gives the same robot-side report, and the world
/// counts every command it served.
#[test]
fn grasp_in_two_processes_matches_one_process() {
    let port = free_port();
    // the controller first: it waits for the world (the handshake, either order)
    let client = hexskin()
        .args([
            "grasp",
            "--object",
            "none",
            "--world",
            &endpoint(port),
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let server = serve("scenarios/configs/grasp/none.toml", port, &[]);
    let client = finish(client, Duration::from_secs(300));
    let server = finish(server, Duration::from_secs(60));
    assert!(
        client.status.success(),
        "{}",
        String::from_utf8_lossy(&client.stderr)
    );
    assert!(
        server.status.success(),
        "{}",
        String::from_utf8_lossy(&server.stderr)
    );
    let two = json_of(&client);
    let world = json_of(&server);
    let one = hexskin()
        .args(["grasp", "--object", "none", "--json"])
        .output()
        .unwrap();
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    let one = json_of(&one);
    for key in [
        "outcome",
        "reason",
        "states",
        "max_external_torque_nm",
        "time_to_hold_s",
        "safe_path_rad",
        "safe_min_speed_rad_s",
        "sim_time_s",
        "explore_time_s",
        "cells",
        "area_cells",
    ] {
        assert_eq!(two[key], one[key], "{key}");
    }
    assert_eq!(two["outcome"], "cancelled", "{two}");
    let served = &world["served"];
    assert_eq!(
        served, &two["served"],
        "the world's counts, as it told the controller"
    );
    assert!(served["commands"].as_u64().unwrap() > 1000, "{served}");
    assert_eq!(served["starts"], 2, "the robot alone, then the scene");
    assert_eq!(served["garbage"], 0);
    assert_eq!(served["ended"], true);
    // the world kept the truth to itself: the controller's report has none
    assert!(two.get("max_cell_force_n").is_none(), "{two}");
    assert!(world["truth"]["max_cell_force_n"].is_number(), "{world}");
    let stderr = String::from_utf8_lossy(&server.stderr);
    assert!(
        stderr.contains("serving the world of `hrp2-upper`"),
        "{stderr}"
    );
}

/// A controller given a world that is not there ends with one clear line, within its timeout.
#[test]
fn a_world_that_is_not_there_is_a_clear_error() {
    let start = Instant::now();
    let out = hexskin()
        .args([
            "grasp",
            "--object",
            "none",
            "--world",
            &endpoint(free_port()),
        ])
        .args(["--world-timeout", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.contains("no world answered on hexskin/hrp2-upper/robot/start within 1.0 s"),
        "{err}"
    );
    assert!(
        start.elapsed() < Duration::from_secs(60),
        "{:?}",
        start.elapsed()
    );
}

/// A world whose controller never comes ends with an error after its timeout, and the
/// recording it made is a complete MCAP file.
#[test]
fn a_controller_that_never_comes_ends_the_world_with_its_recording_kept() {
    let dir = std::env::temp_dir().join(format!("hexskin-remote-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mcap = dir.join("served.mcap");
    let port = free_port();
    let mcap_arg = mcap.display().to_string();
    let server = serve(
        "scenarios/configs/hrp2_touch.toml",
        port,
        &["--robot-timeout", "1", "--record", &mcap_arg],
    );
    let out = finish(server, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.lines()
            .last()
            .unwrap_or_default()
            .contains("no controller request"),
        "{err}"
    );
    let bytes = std::fs::read(&mcap).expect("the recording is there");
    let magic = b"\x89MCAP0\r\n";
    assert!(
        bytes.starts_with(magic) && bytes.ends_with(magic),
        "{} bytes",
        bytes.len()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Garbage on the world's keys (JSON and bincode) is answered with an error and counted, never
/// applied; a bad
/// command is refused; the run goes on.
#[test]
fn garbage_on_the_robot_keys_is_counted_and_the_run_goes_on() {
    let port = free_port();
    let server = serve("scenarios/configs/hrp2_touch.toml", port, &[]);
    let opts = adapters::bus::ZenohOptions {
        listen: vec![],
        connect: vec![endpoint(port)],
        default_listen: false,
        ..Default::default()
    };
    let session = adapters::bus::open_session(&opts).unwrap();
    // only `start` is repeated (the handshake); every other query is sent once, so the world's
    // counts are exact
    let ask = |verb: &str, payload: Vec<u8>| -> Result<Vec<u8>, String> {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let wait = if verb == "start" { 1 } else { 30 };
            let replies = session
                .get(format!("hexskin/hrp2-upper/robot/{verb}"))
                .payload(payload.clone())
                .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
                .timeout(Duration::from_secs(wait))
                .wait()
                .unwrap();
            if let Ok(r) = replies.recv() {
                return match r.result() {
                    Ok(s) => Ok(s.payload().to_bytes().to_vec()),
                    Err(e) => Err(String::from_utf8_lossy(&e.payload().to_bytes()).to_string()),
                };
            }
            assert!(
                verb == "start" && Instant::now() < deadline,
                "no answer on {verb}"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    };
    let info: serde_json::Value =
        serde_json::from_slice(&ask("start", b"\"scene\"".to_vec()).unwrap()).unwrap();
    let dof = info["dof"].as_u64().unwrap() as usize;
    let e = ask("exchange", vec![0xff, 0x00, 0x13]).unwrap_err();
    assert!(e.starts_with("exchange: bad JSON payload"), "{e}");
    // bincode-declared garbage: never decoded into a command
    let replies = session
        .get("hexskin/hrp2-upper/robot/exchange")
        .payload(vec![0xfd; 64])
        .encoding(adapters::bus::Encoding::Bincode.to_zenoh())
        .timeout(Duration::from_secs(30))
        .wait()
        .unwrap();
    let r = replies.recv().expect("an answer");
    let e = String::from_utf8_lossy(&r.result().unwrap_err().payload().to_bytes()).to_string();
    assert!(e.starts_with("exchange: bad bincode payload"), "{e}");
    let e = ask("launch", b"{}".to_vec()).unwrap_err();
    assert!(e.contains("unknown verb"), "{e}");
    let wrong_tick = serde_json::json!({"tick": 5, "target": {"VelocityRadS": vec![0.0; dof]}, "operator": null});
    let e = ask("exchange", wrong_tick.to_string().into_bytes()).unwrap_err();
    assert!(e.contains("expected tick 0"), "{e}");
    for tick in 0..3 {
        let cmd = serde_json::json!({"tick": tick, "target": {"VelocityRadS": vec![0.0; dof]}, "operator": null});
        let input: serde_json::Value =
            serde_json::from_slice(&ask("exchange", cmd.to_string().into_bytes()).unwrap())
                .unwrap();
        assert_eq!(input["tick"], tick);
        assert_eq!(input["encoders"]["q_rad"].as_array().unwrap().len(), dof);
    }
    let counts: serde_json::Value = serde_json::from_slice(&ask("end", vec![]).unwrap()).unwrap();
    assert_eq!(counts["garbage"], 3, "{counts}");
    assert_eq!(counts["refused"], 1, "{counts}");
    assert_eq!(counts["commands"], 3, "{counts}");
    let out = finish(server, Duration::from_secs(60));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The Python example controller (PyPI eclipse-zenoh) drives a shipped scenario: it receives
/// the skin's samples, feels the scripted touch and reverses its joint, and the world served
/// every tick it asked for.
#[test]
fn the_python_example_controller_drives_a_shipped_scenario() {
    let ok = Command::new("python3")
        .args(["-c", "import zenoh"])
        .output();
    assert!(
        ok.as_ref().is_ok_and(|o| o.status.success()),
        "python3 with eclipse-zenoh is needed (pip install -r tests/requirements.txt)"
    );
    let port = free_port();
    let server = serve("scenarios/configs/hrp2_touch.toml", port, &[]);
    let py = Command::new("python3")
        .arg(workspace().join("examples/python_controller.py"))
        .args(["--connect", &endpoint(port), "--ticks", "400"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let py = finish(py, Duration::from_secs(180));
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let r = json_of(&py);
    assert_eq!(r["ticks"], 400);
    assert_eq!(r["tick_ns"], 5_000_000);
    assert!(r["samples"].as_u64().unwrap() > 400, "{r}");
    // hrp2_touch presses 4 N on the right forearm from 0.9 s: the reflex felt it
    assert!(r["max_cell_force_n"].as_f64().unwrap() > 0.5, "{r}");
    assert!(r["reversals"].as_u64().unwrap() >= 1, "{r}");
    let out = finish(server, Duration::from_secs(60));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(json_of(&out)["served"]["commands"], 400);
}

/// A small arm of our own (not a shipped robot): a fixed base and two pitch/roll links.
const TWO_LINK_ARM: &str = r#"<?xml version="1.0"?>
<robot name="two_link_arm">
  <link name="base">
    <inertial><mass value="5.0"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial>
    <collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
  </link>
  <link name="upper">
    <inertial><origin xyz="0 0 0.15"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.045" length="0.2"/></geometry></collision>
  </link>
  <link name="fore">
    <inertial><origin xyz="0 0 0.12"/><mass value="0.6"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 0.12"/><geometry><cylinder radius="0.04" length="0.16"/></geometry></collision>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.05" rpy="0 0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="2.0"/>
  </joint>
  <joint name="elbow_roll" type="revolute">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.3"/><axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="2.0"/>
  </joint>
</robot>
"#;

/// `explore --world`: the robot side of the exploration against a world in another process
/// finds what the in-process run finds (activity matrix, tree, times) for the same seed, on a
/// robot of our own; the world counts the commands.
/// Teaching in two processes: the robot side of `hexskin teach-poses --world`, the person who
/// teaches in the served world (a `[teach]` scenario's world holds the teacher). The robot stores
/// the same poses, to the byte, as in one process; the teacher begins only when the robot says
/// it is ready, and the world reports what it saw (no contact on the arms, one pat per pose).
#[test]
fn teaching_in_two_processes_matches_one_process() {
    let dir = std::env::temp_dir().join(format!("hexskin-teach-world-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = "scenarios/configs/grasp/teach/teach_poses.toml";
    let (one, two) = (dir.join("one.toml"), dir.join("two.toml"));
    let port = free_port();
    let server = serve(file, port, &[]);
    let client = hexskin()
        .args([
            "teach-poses",
            file,
            "--world",
            &endpoint(port),
            // the world sets its teacher up before it listens: time for a loaded machine
            "--world-timeout",
            "120",
            "--json",
            "--out",
        ])
        .arg(&two)
        .output()
        .unwrap();
    let server = finish(server, Duration::from_secs(60));
    assert!(
        client.status.success(),
        "{}",
        String::from_utf8_lossy(&client.stderr)
    );
    assert!(
        server.status.success(),
        "{}",
        String::from_utf8_lossy(&server.stderr)
    );
    let local = hexskin()
        .args(["teach-poses", file, "--json", "--out"])
        .arg(&one)
        .output()
        .unwrap();
    assert!(
        local.status.success(),
        "{}",
        String::from_utf8_lossy(&local.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&two).unwrap(),
        std::fs::read_to_string(&one).unwrap()
    );
    let (remote, local, world) = (json_of(&client), json_of(&local), json_of(&server));
    for (r, l) in remote["poses"]
        .as_array()
        .unwrap()
        .iter()
        .zip(local["poses"].as_array().unwrap())
    {
        assert_eq!(r["stored_at_s"], l["stored_at_s"], "{r} {l}");
    }
    assert_eq!(remote["teach_time_s"], local["teach_time_s"]);
    let teacher = &world["teacher"];
    assert_eq!(teacher["pats"], 4, "{world}");
    assert_eq!(
        teacher["max_arm_force_n"], local["max_arm_force_n"],
        "{world}"
    );
    assert_eq!(
        world["served"]["starts"], 2,
        "the robot alone, then the scene"
    );
    // the robot's report has no ground truth
    assert!(remote.get("max_arm_force_n").is_none(), "{remote}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn explore_in_two_processes_matches_one_process() {
    let dir = std::env::temp_dir().join(format!("hexskin-explore-world-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::write(&urdf, TWO_LINK_ARM).unwrap();
    let scenario = dir.join("arm.toml");
    std::fs::write(
        &scenario,
        "[robot]\nurdf = \"arm.urdf\"\n\n[network.load]\npresses_per_s = 0.0\n",
    )
    .unwrap();
    let port = free_port();
    let server = serve(scenario.to_str().unwrap(), port, &[]);
    let robot = urdf.to_str().unwrap();
    let args = ["--json", "explore", "--robot", robot, "--no-smm"];
    let client = hexskin()
        .args(args)
        .args(["--world", &endpoint(port)])
        .output()
        .unwrap();
    let server = finish(server, Duration::from_secs(60));
    assert!(
        client.status.success(),
        "{}",
        String::from_utf8_lossy(&client.stderr)
    );
    assert!(
        server.status.success(),
        "{}",
        String::from_utf8_lossy(&server.stderr)
    );
    let two = json_of(&client);
    let one = hexskin().args(args).output().unwrap();
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    let one = json_of(&one);
    assert_eq!(one["tree_correct"], true, "{one}");
    for key in [
        "cells_known",
        "cells_silent",
        "empty_dofs",
        "tree",
        "exploration_time_s",
        "sim_time_s",
    ] {
        assert_eq!(two[key], one[key], "{key}: {two} vs {one}");
    }
    // no ground truth on the robot's side of another process's world
    assert!(
        two["tree_correct"].is_null() && two["matrix_errors"].is_null(),
        "{two}"
    );
    let world = json_of(&server);
    assert!(
        world["served"]["commands"].as_u64().unwrap() > 1000,
        "{world}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--serve-robot --realtime`: the world keeps the wall clock's pace instead of waiting. A
/// controller that pauses gets, with its next answer, every tick the world ran meanwhile (its
/// last command held, the ticks counted as late); one that keeps up is answered tick by tick.
#[test]
fn a_realtime_world_keeps_going_when_the_controller_is_late() {
    let port = free_port();
    let server = serve("scenarios/configs/hrp2_touch.toml", port, &["--realtime"]);
    let opts = adapters::bus::ZenohOptions {
        listen: vec![],
        connect: vec![endpoint(port)],
        default_listen: false,
        ..Default::default()
    };
    let session = adapters::bus::open_session(&opts).unwrap();
    let ask = |verb: &str, payload: Vec<u8>| -> serde_json::Value {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let replies = session
                .get(format!("hexskin/hrp2-upper/robot/{verb}"))
                .payload(payload.clone())
                .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
                .timeout(Duration::from_secs(if verb == "start" { 1 } else { 30 }))
                .wait()
                .unwrap();
            if let Ok(r) = replies.recv() {
                let bytes = r
                    .result()
                    .expect("an answer, not an error")
                    .payload()
                    .to_bytes();
                return serde_json::from_slice(&bytes).unwrap();
            }
            assert!(
                verb == "start" && Instant::now() < deadline,
                "no answer on {verb}"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    };
    let info = ask("start", b"\"scene\"".to_vec());
    let (dof, tick_ns) = (
        info["dof"].as_u64().unwrap() as usize,
        info["tick_ns"].as_u64().unwrap(),
    );
    let exchange = |tick: u64| {
        let cmd = serde_json::json!({"tick": tick, "target": {"VelocityRadS": vec![0.0; dof]}, "operator": null});
        ask("exchange", cmd.to_string().into_bytes())
    };
    let first = exchange(0);
    assert_eq!(first["tick"], 0, "{first}");
    let mut last = first["t_ns"].as_u64().unwrap();
    for tick in 1..=5 {
        let input = exchange(tick);
        assert!(input["t_ns"].as_u64().unwrap() > last);
        last = input["t_ns"].as_u64().unwrap();
    }
    // the controller pauses for 20 control periods
    std::thread::sleep(Duration::from_nanos(20 * tick_ns));
    let after = exchange(6);
    let covered = (after["t_ns"].as_u64().unwrap() - last) / tick_ns;
    assert!(
        covered >= 2,
        "the world waited: {covered} tick(s) in one answer"
    );
    // the samples of every tick it ran are in the answer, in time order
    let t: Vec<u64> = after["skin"]["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["t_ns"].as_u64().unwrap())
        .collect();
    assert!(t.windows(2).all(|w| w[0] <= w[1]));
    assert!(
        t.first().is_some_and(|&f| f <= last + tick_ns),
        "{:?}",
        t.first()
    );
    let counts = ask("end", vec![]);
    assert_eq!(counts["commands"], 7, "{counts}");
    assert!(counts["late"].as_u64().unwrap() >= 1, "{counts}");
    let out = finish(server, Duration::from_secs(60));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
