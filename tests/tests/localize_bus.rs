//! `hexskin localize` on the bus and in MCAP (issue 6 item 7): the contact estimates of both
//! methods on `hexskin/sara/estimator/contacts` / `/estimator/contacts`, decimated from 8 kHz
//! (intrinsic) and 250 Hz (skin) to 100 Hz plus one message per change, with the arm's ground
//! truth beside them. In memory (deterministic, decoded and checked against the touches), in a
//! recording, and over zenoh on loopback.

use std::collections::BTreeMap;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tests::free_port;

use adapters::bus::{self, BusSink, Encoding, InMemoryBus, KeyKind, Keys, ZenohOptions};
use engine::observe::{ContactEstimates, WorldState};
use scenarios::Common;
use scenarios::cmd::localize::{Args, run_with_sink};
use serde_json::Value;
use zenoh::Wait;

const PATIENCE: Duration = Duration::from_secs(90);

/// 5.8 N on link 3 from 0.4 s, then 6.7 N on link 7 from 1.1 s, 0.5 s each (points on cells).
const TOUCHES: &str = r#"[
  {"link": "sara/link3", "p": [0.2086, 0.0142, 0.5800], "f": [-3.59, 3.50, 2.92], "t0": 0.4, "duration_s": 0.5},
  {"link": "sara/link7", "p": [-0.0045, 0.1537, 1.0956], "f": [-2.79, -6.06, 0.23], "t0": 1.1, "duration_s": 0.5}
]"#;

fn touches_file() -> std::path::PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-localize-bus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("touches.json");
    std::fs::write(&p, TOUCHES).unwrap();
    p
}

fn args(file: &std::path::Path) -> Args {
    Args {
        touches: None,
        buttons: false,
        touches_file: Some(file.to_path_buf()),
        moving: false,
        contacts: 1,
        sensors: None,
        // the exact model: this test is about what reaches the bus. Under `typical` model error
        // the link-7 touch is placed on another link (docs/LOCALIZATION.md).
        model_error: Some("none".into()),
        drift_tracking_s: None,
        motor_currents: false,
        config: None,
        idle_s: 0.0,
        trajectories: None,
        record: None,
        publish_rate: 100.0,
        bus: bus::BusArgs::default(),
    }
}

fn in_memory(file: &std::path::Path) -> (Value, Vec<bus::Record>) {
    let mut sink = BusSink::new(
        InMemoryBus::new(),
        Keys::new("sara").unwrap(),
        Encoding::Json,
        false,
    );
    let common = Common {
        seed: 1,
        json: true,
    };
    let out = run_with_sink(&args(file), &common, Some(&mut sink)).unwrap();
    (out.json, sink.into_bus().records)
}

#[test]
fn both_methods_publish_decimated_estimates_that_match_the_touches() {
    let file = touches_file();
    let (report, records) = in_memory(&file);
    let mut by_method: BTreeMap<String, Vec<ContactEstimates>> = BTreeMap::new();
    let mut world: Vec<WorldState> = Vec::new();
    for r in &records {
        match bus::classify_key(&r.key) {
            KeyKind::EstimatorContacts => {
                assert_eq!(r.key, "hexskin/sara/estimator/contacts");
                let c: ContactEstimates = bus::decode(&r.bytes, r.encoding).unwrap();
                by_method.entry(c.method.clone()).or_default().push(c);
            }
            KeyKind::WorldState => world.push(bus::decode(&r.bytes, r.encoding).unwrap()),
            other => panic!("unexpected key {} ({other:?})", r.key),
        }
    }
    assert_eq!(
        by_method.keys().collect::<Vec<_>>(),
        ["intrinsic", "skin"],
        "both methods"
    );
    let published = &report["published"];
    assert_eq!(
        published["contacts_intrinsic"],
        by_method["intrinsic"].len() as u64
    );
    assert_eq!(published["contacts_skin"], by_method["skin"].len() as u64);
    assert_eq!(published["world"], world.len() as u64);
    // Ground truth at 50 Hz over the run (1.6 s touches + 0.1 s tail).
    assert!((80..=90).contains(&world.len()), "{}", world.len());

    for (method, msgs) in &by_method {
        // Decimated: ≤ 100 Hz unless the touched links changed.
        for w in msgs.windows(2) {
            fn links(c: &ContactEstimates) -> Vec<&str> {
                let mut l: Vec<&str> = c.contacts.iter().map(|x| x.link.as_str()).collect();
                l.sort();
                l
            }
            let gap = w[1].t_ns - w[0].t_ns;
            assert!(
                gap >= 10_000_000 || links(&w[0]) != links(&w[1]),
                "{method}: {gap} ns between equal messages"
            );
        }
        // Each touch is seen for most of its 0.5 s: about 50 messages at 100 Hz, and ends with
        // an empty list.
        for (link, t0) in [("sara/link3", 0.4), ("sara/link7", 1.1)] {
            let during: Vec<&ContactEstimates> = msgs
                .iter()
                .filter(|c| c.contacts.iter().any(|x| x.link == link))
                .collect();
            assert!(
                (35..=60).contains(&during.len()),
                "{method} {link}: {} messages",
                during.len()
            );
            let mid = during
                .iter()
                .find(|c| c.t_ns as f64 * 1e-9 >= t0 + 0.25)
                .unwrap();
            let est = mid.contacts.iter().find(|x| x.link == link).unwrap();
            let truth = world
                .iter()
                .filter(|w| (w.t_ns as f64 * 1e-9 - (t0 + 0.25)).abs() < 0.05)
                .flat_map(|w| w.contacts.iter())
                .find(|c| c.link == link)
                .expect("ground truth beside the estimates");
            let d = (0..3)
                .map(|k| (est.point_m[k] - truth.point_m[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            let df = (0..3)
                .map(|k| (est.force_n[k] - truth.force_n[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            if method == "intrinsic" {
                assert!(d < 0.005, "{link}: {d} m");
                assert!(df < 0.3, "{link}: {df} N");
            } else {
                assert!(d < 0.015, "{link}: {d} m");
            }
            let after = msgs
                .iter()
                .find(|c| c.t_ns > during.last().unwrap().t_ns)
                .expect("a message after the touch");
            assert!(after.contacts.is_empty(), "{method}: the contact is gone");
        }
    }
    // Same seed, same bytes.
    let (_, again) = in_memory(&file);
    assert_eq!(records, again);
}

#[test]
fn record_writes_the_contacts_channel() {
    let file = touches_file();
    let mcap = file.with_file_name("localize.mcap");
    let out = tests::succeeded(
        Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
            .args(["localize", "--json", "--touches-file"])
            .arg(&file)
            .arg("--record")
            .arg(&mcap)
            .output()
            .unwrap(),
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    let mut topics: BTreeMap<String, u64> = BTreeMap::new();
    let mut methods: BTreeMap<String, u64> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        *topics.entry(m.channel.topic.clone()).or_default() += 1;
        if m.channel.topic == "/estimator/contacts" {
            let c: ContactEstimates = serde_json::from_slice(&m.data).unwrap();
            assert_eq!(m.log_time, c.t_ns, "simulated log time");
            *methods.entry(c.method).or_default() += 1;
        }
    }
    let p = &report["published"];
    assert_eq!(
        topics["/estimator/contacts"],
        p["contacts_intrinsic"].as_u64().unwrap() + p["contacts_skin"].as_u64().unwrap()
    );
    assert_eq!(
        methods["intrinsic"],
        p["contacts_intrinsic"].as_u64().unwrap()
    );
    assert!(methods["skin"] > 50);
    assert!(topics.contains_key("/world/state"), "{topics:?}");
}

#[test]
fn zenoh_subscriber_gets_every_contact_message() {
    let file = touches_file();
    let port = free_port();
    let session = bus::open_session(&ZenohOptions {
        listen: vec![format!("tcp/127.0.0.1:{port}")],
        default_listen: false,
        ..Default::default()
    })
    .unwrap();
    let (tx, rx) = mpsc::channel::<ContactEstimates>();
    let _sub = session
        .declare_subscriber("hexskin/sara/estimator/contacts")
        .callback(move |s| {
            let enc = Encoding::from_zenoh(s.encoding()).expect("declared encoding");
            let _ = tx.send(bus::decode(&s.payload().to_bytes(), enc).unwrap());
        })
        .wait()
        .unwrap();
    let out = tests::succeeded(
        Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
            .args(["localize", "--json", "--touches-file"])
            .arg(&file)
            .args(["--zenoh", "--connect", &format!("tcp/127.0.0.1:{port}")])
            .args(["--zenoh-wait", "60"])
            .stderr(Stdio::piped())
            .output()
            .unwrap(),
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &report["published"];
    let expected = p["contacts_intrinsic"].as_u64().unwrap() + p["contacts_skin"].as_u64().unwrap();
    let deadline = Instant::now() + PATIENCE;
    let mut got = Vec::new();
    while (got.len() as u64) < expected {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(c) => got.push(c),
            Err(_) => panic!("{} of {expected} contact messages arrived", got.len()),
        }
    }
    assert!(got.iter().any(|c| c.method == "intrinsic"));
    assert!(got.iter().any(|c| c.method == "skin"));
    assert!(got.windows(2).all(|w| w[0].t_ns <= w[1].t_ns), "in order");
    session.close().wait().unwrap();
}
