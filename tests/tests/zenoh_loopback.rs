//! The zenoh bus on loopback (docs/ARCHITECTURE.md, "Bus keys and defaults"): a `ZenohBus` publisher and a subscriber on a free
//! 127.0.0.1 port, multicast and gossip scouting off. Every published sample arrives, in order per
//! key, with the declared encoding; `hexskin watch` prints them; bad input is a one-line error.

use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tests::free_port;

use adapters::bus::{self, BusSink, Encoding, Keys, ZenohBus, ZenohOptions};
use engine::observe::*;
use zenoh::Wait;

/// Generous: only there so that a broken test fails instead of hanging.
const PATIENCE: Duration = Duration::from_secs(90);

fn observations(n_samples: u16) -> Vec<Observation> {
    let mut v = vec![Observation::Topology(TopologySnapshot {
        t_ns: 0,
        epoch: 1,
        organized: true,
        cells: (1..=3)
            .map(|id| CellNeighbors {
                cell_id: id,
                neighbors: [0, id + 1, 0, 65534],
                hops: id,
                interface: 0,
            })
            .collect(),
    })];
    for i in 0..n_samples {
        v.push(Observation::Sample(CellSample {
            t_ns: 1000 * u64::from(i),
            cell_id: 1 + i % 3,
            fresh: 0b1111,
            force_n: [f64::from(i) * 0.01, 0.0, -1.0],
            proximity: f64::from(i % 10) / 10.0,
            accel_mps2: [0.0, 0.0, -9.81],
            temperature_c: 30.0 + f64::from(i) / 100.0,
        }));
        if i % 7 == 0 {
            v.push(Observation::Event(TactileEvent {
                t_ns: 1000 * u64::from(i) + 1,
                cell_id: 1 + i % 3,
                modality: "force".into(),
                level: (i % 5) as u8,
                level_name: format!("level{}", i % 5),
                value: 0.25,
            }));
        }
    }
    v.push(Observation::State(StateChange {
        t_ns: 99_999,
        source: "grasp".into(),
        state: "hug".into(),
        detail: "closing".into(),
    }));
    v.push(Observation::World(WorldState {
        t_ns: 100_000,
        robot: "hrp2".into(),
        joint_names: vec!["a".into(), "b".into()],
        q_rad: vec![0.1, -0.2],
        qd_rad_s: vec![0.0, 0.0],
        link_names: vec![],
        link_poses: vec![],
        link_parts: vec![],
        cell_poses: vec![Pose {
            position: [0.0, 0.1, 0.2],
            orientation: [0.0, 0.0, 0.0, 1.0],
        }],
        cell_force_n: vec![1.5],
        cell_proximity_m: vec![Some(0.01)],
        objects: vec![],
        contacts: vec![],
    }));
    v
}

/// Decode a received sample back to the observation it carries, by its key.
fn decode_by_key(key: &str, enc: Encoding, bytes: &[u8]) -> Observation {
    match bus::classify_key(key) {
        bus::KeyKind::CellData(_) => Observation::Sample(bus::decode(bytes, enc).unwrap()),
        bus::KeyKind::SkinEvents => Observation::Event(bus::decode(bytes, enc).unwrap()),
        bus::KeyKind::SkinTopology => Observation::Topology(bus::decode(bytes, enc).unwrap()),
        bus::KeyKind::ControlState => Observation::State(bus::decode(bytes, enc).unwrap()),
        bus::KeyKind::WorldState => Observation::World(bus::decode(bytes, enc).unwrap()),
        bus::KeyKind::EstimatorContacts => Observation::Contacts(bus::decode(bytes, enc).unwrap()),
        bus::KeyKind::TouchSymbols => Observation::Symbol(bus::decode(bytes, enc).unwrap()),
        bus::KeyKind::Button(_) => Observation::Button(bus::decode(bytes, enc).unwrap()),
        other => panic!("unexpected key {key} ({other:?})"),
    }
}

fn listen_only(port: u16) -> ZenohOptions {
    ZenohOptions {
        listen: vec![format!("tcp/127.0.0.1:{port}")],
        default_listen: false,
        ..Default::default()
    }
}

fn connect_to(port: u16) -> ZenohOptions {
    ZenohOptions {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        peer_wait: PATIENCE,
        ..Default::default()
    }
}

#[test]
fn every_published_sample_arrives_with_its_declared_encoding() {
    let port = free_port();
    let sub_session = bus::open_session(&listen_only(port)).unwrap();
    let (tx, rx) = mpsc::channel::<(String, String, Vec<u8>)>();
    let _sub = sub_session
        .declare_subscriber("hexskin/**")
        .callback(move |s| {
            let _ = tx.send((
                s.key_expr().to_string(),
                s.encoding().to_string(),
                s.payload().to_bytes().to_vec(),
            ));
        })
        .wait()
        .unwrap();

    for (robot, enc) in [("jsonbot", Encoding::Json), ("binbot", Encoding::Bincode)] {
        let obs = observations(200);
        let bus = ZenohBus::open(&connect_to(port)).unwrap();
        let mut sink = BusSink::new(bus, Keys::new(robot).unwrap(), enc, false);
        for o in &obs {
            sink.observe(o).unwrap();
        }
        assert_eq!(sink.published(), obs.len() as u64);
        sink.finish().unwrap();
        assert!(sink.bus().session().is_none(), "finish closes the session");

        let mut got = Vec::new();
        let deadline = Instant::now() + PATIENCE;
        while got.len() < obs.len() {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok(x) => got.push(x),
                Err(_) => panic!("{enc}: {} of {} samples arrived", got.len(), obs.len()),
            }
        }
        assert_eq!(got.len(), obs.len());
        let declared = enc.to_zenoh().to_string();
        let mut received = Vec::new();
        for (key, encoding, bytes) in &got {
            assert!(key.starts_with(&format!("hexskin/{robot}/")), "{key}");
            assert_eq!(encoding, &declared, "{key}");
            assert_eq!(Encoding::from_zenoh_str(encoding), Some(enc));
            received.push(decode_by_key(key, enc, bytes));
        }
        // One session, one link: everything arrives, and in publication order.
        assert_eq!(received, obs, "{enc}");
        assert!(
            got.iter()
                .any(|(k, _, _)| k == &format!("hexskin/{robot}/skin/cells/2/data"))
        );
        assert!(
            got.iter()
                .any(|(k, _, _)| k == &format!("hexskin/{robot}/skin/events"))
        );
    }
    sub_session.close().wait().unwrap();
}

fn hexskin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
}

#[test]
fn watch_prints_and_decodes_what_the_bus_publishes() {
    let port = free_port();
    let obs = observations(20);
    let child = hexskin()
        .args([
            "watch",
            "hexskin/**",
            "--listen",
            &format!("tcp/127.0.0.1:{port}"),
        ])
        .args([
            "--count",
            &obs.len().to_string(),
            "--timeout",
            "120",
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    // The publisher waits (bounded) for the watcher to be connected and subscribed.
    let bus = ZenohBus::open(&connect_to(port)).unwrap();
    let mut sink = BusSink::new(bus, Keys::new("watched").unwrap(), Encoding::Bincode, false);
    for o in &obs {
        sink.observe(o).unwrap();
    }
    sink.finish().unwrap();

    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "watch failed: {stderr}");
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        stdout.lines().count(),
        1,
        "--json prints one object: {stdout}"
    );
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["count"], obs.len());
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), obs.len());
    for (s, o) in samples.iter().zip(&obs) {
        assert_eq!(s["encoding"], "application/octet-stream;bincode");
        // The watcher decoded the bincode payload by its key into the observe.rs struct.
        let want = match o {
            Observation::Sample(x) => {
                assert_eq!(
                    s["key"],
                    format!("hexskin/watched/skin/cells/{}/data", x.cell_id)
                );
                serde_json::to_value(x).unwrap()
            }
            Observation::Event(x) => serde_json::to_value(x).unwrap(),
            Observation::Topology(x) => serde_json::to_value(x).unwrap(),
            Observation::State(x) => serde_json::to_value(x).unwrap(),
            Observation::World(x) => serde_json::to_value(x).unwrap(),
            Observation::Packet(x) => serde_json::to_value(x).unwrap(),
            Observation::Contacts(x) => serde_json::to_value(x).unwrap(),
            Observation::Symbol(x) => serde_json::to_value(x).unwrap(),
            Observation::Button(x) => serde_json::to_value(x).unwrap(),
        };
        assert_eq!(s["payload"], want, "{}", s["key"]);
    }
}

#[test]
fn watch_human_output_is_one_line_per_sample() {
    let port = free_port();
    let obs = observations(5);
    let child = hexskin()
        .args(["watch", "--listen", &format!("tcp/127.0.0.1:{port}")])
        .args(["--count", &obs.len().to_string(), "--timeout", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let bus = ZenohBus::open(&connect_to(port)).unwrap();
    let mut sink = BusSink::new(bus, Keys::new("human").unwrap(), Encoding::Json, false);
    for o in &obs {
        sink.observe(o).unwrap();
    }
    sink.finish().unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().filter(|l| !l.is_empty()).collect();
    assert_eq!(lines.len(), obs.len(), "{stdout}");
    for line in &lines {
        let mut parts = line.splitn(3, ' ');
        let key = parts.next().unwrap();
        assert!(key.starts_with("hexskin/human/"), "{line}");
        assert_eq!(parts.next().unwrap(), "application/json");
        let payload: serde_json::Value = serde_json::from_str(parts.next().unwrap()).unwrap();
        assert!(payload["t_ns"].is_u64(), "{line}");
    }
    assert!(lines[0].starts_with("hexskin/human/skin/topology "));
}

#[test]
fn watch_times_out_cleanly_with_nothing_to_see() {
    let port = free_port();
    let out = tests::succeeded(
        hexskin()
            .args([
                "watch",
                "--listen",
                &format!("tcp/127.0.0.1:{port}"),
                "--timeout",
                "0.5",
                "--json",
            ])
            .output()
            .unwrap(),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["count"], 0);
    assert_eq!(v["samples"], serde_json::json!([]));
}

#[test]
fn watch_refuses_bad_input_with_one_line_and_exit_2() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-watch-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_cfg = dir.join("broken.json5");
    std::fs::write(&bad_cfg, "{ mode: ").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["hexskin//x".into()], "key expression"),
        (
            vec!["--connect".into(), "tcp/192.0.2.1:7447".into()],
            "not a loopback",
        ),
        (
            vec!["--listen".into(), "tcp/0.0.0.0:7447".into()],
            "not a loopback",
        ),
        (
            vec!["--connect".into(), "udp/127.0.0.1:7447".into()],
            "only tcp",
        ),
        (vec!["--connect".into(), "nonsense".into()], "endpoint"),
        (
            vec![
                "--zenoh-config".into(),
                dir.join("nope.json5").display().to_string(),
            ],
            "nope.json5",
        ),
        (
            vec!["--zenoh-config".into(), bad_cfg.display().to_string()],
            "broken.json5",
        ),
        (vec!["--timeout=-1".into()], "--timeout"),
        (vec!["--timeout=0".into()], "--timeout"),
    ];
    for (args, needle) in cases {
        let out = hexskin().arg("watch").args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `watch` with nobody publishing says so on stderr (once), and still ends at its timeout.
#[test]
fn watch_warns_when_nobody_is_there() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args([
            "watch",
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--timeout",
            "3",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let warnings: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("no zenoh peer after 2 s"))
        .collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(
        warnings[0].contains(&format!("connecting to tcp/127.0.0.1:{port}")),
        "{err}"
    );
}

/// State published once is latched: a subscriber that comes after it was published gets the
/// latest with a `get` — the topology, the skin calibration and the explored map; a key that is not
/// latched (the control state) answers nothing.
#[test]
fn state_published_once_stays_available_to_a_late_subscriber() {
    let port = free_port();
    let bus = ZenohBus::open(&listen_only(port)).unwrap();
    let mut sink = BusSink::new(bus, Keys::new("latched").unwrap(), Encoding::Json, false);
    let snap = Observation::Topology(TopologySnapshot {
        t_ns: 7,
        epoch: 1,
        organized: true,
        cells: vec![CellNeighbors {
            cell_id: 3,
            neighbors: [0, 65534, 0, 0],
            hops: 1,
            interface: 0,
        }],
    });
    let state = |source: &str, state: &str, detail: &str| {
        Observation::State(StateChange {
            t_ns: 0,
            source: source.into(),
            state: state.into(),
            detail: detail.into(),
        })
    };
    let old_cal = state("calibration", "skin", "robot = \"old\"");
    let cal = state("calibration", "skin", "robot = \"hrp2-upper\"");
    let map = state("selforg", "map", "{\"version\": 1}");
    for o in [&snap, &old_cal, &cal, &map, &state("grasp", "open", "")] {
        sink.observe(o).unwrap();
    }
    // the late one
    let late = bus::open_session(&connect_to(port)).unwrap();
    let get = |key: &str, patience: Duration| {
        let deadline = Instant::now() + patience;
        loop {
            let replies = late
                .get(key)
                .timeout(Duration::from_millis(500))
                .wait()
                .unwrap();
            if let Ok(r) = replies.recv() {
                return Some(r.result().unwrap().payload().to_bytes().to_vec());
            }
            if Instant::now() > deadline {
                return None;
            }
        }
    };
    let got = get("hexskin/latched/skin/topology", Duration::from_secs(20))
        .expect("no reply to the late subscriber");
    let back: TopologySnapshot = serde_json::from_slice(&got).unwrap();
    assert_eq!(Observation::Topology(back), snap);
    for (key, want) in [
        ("hexskin/latched/skin/calibration", &cal),
        ("hexskin/latched/selforg/map", &map),
    ] {
        let got = get(key, Duration::from_secs(5)).unwrap_or_else(|| panic!("{key}: no reply"));
        let back: StateChange = serde_json::from_slice(&got).unwrap();
        assert_eq!(&Observation::State(back), want, "{key}");
    }
    assert!(get("hexskin/latched/control/state", Duration::from_secs(1)).is_none());
}

/// `hexskin watch | head -3`: once its reader is gone, watch ends (it printed forever before),
/// quietly and with exit 0, while the publisher goes on.
#[test]
fn watch_ends_when_its_reader_goes_away() {
    use std::io::{BufRead, BufReader};
    let port = free_port();
    let mut child = hexskin()
        .args([
            "watch",
            "--listen",
            &format!("tcp/127.0.0.1:{port}"),
            "--timeout",
            "120",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let bus = ZenohBus::open(&connect_to(port)).unwrap();
    let mut sink = BusSink::new(bus, Keys::new("head").unwrap(), Encoding::Json, false);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let publisher = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let obs = observations(5);
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                for o in &obs {
                    sink.observe(o).unwrap();
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            sink.finish().unwrap();
        })
    };
    // read three lines, then close the pipe, as `head -3` does
    let mut reader = BufReader::new(child.stdout.take().unwrap());
    for _ in 0..3 {
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        assert!(line.starts_with("hexskin/head/"), "{line}");
    }
    drop(reader);
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            start.elapsed() < PATIENCE,
            "watch did not end after its reader went away"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    publisher.join().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(status.code(), Some(0), "{err}");
}
