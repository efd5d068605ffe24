//! The external Python reader (`tests/python/read_mcap.py`, PyPI `mcap`, `jsonschema` and
//! `protobuf`) opens our recordings and validates every message against its channel's schema. Needs python3 with the
//! packages of `tests/requirements.txt`; without them these tests fail, saying so.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use adapters::record::{CHANNELS, McapRecorder, RecordOptions, canonical_json, schemas};
use engine::observe::*;
use serde_json::Value;

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-mcap-py-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run the reader on `file`: (exit code, stdout JSON, stderr).
fn read_mcap(file: &Path) -> (i32, Value, String) {
    let script = root().join("tests/python/read_mcap.py");
    let out = Command::new("python3").arg(&script).arg(file).output().unwrap_or_else(|e| {
        panic!("cannot run python3 ({e}): install Python 3 and `pip install -r tests/requirements.txt`")
    });
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let code = out.status.code().unwrap_or(-1);
    assert_ne!(code, 3, "Python packages missing: {stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let report: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!("reader printed no JSON ({e}): stdout {stdout:?} stderr {stderr}")
    });
    (code, report, stderr)
}

fn pose(x: f64, y: f64, z: f64) -> Pose {
    Pose {
        position: [x, y, z],
        orientation: [0.0, 0.0, 0.0, 1.0],
    }
}

/// 50 ms of a small synthetic run, every kind of observation.
fn synthetic() -> Vec<Observation> {
    let mut out = vec![
        Observation::State(StateChange {
            t_ns: 0,
            source: "grasp".into(),
            state: "idle".into(),
            detail: String::new(),
        }),
        Observation::Contacts(ContactEstimates {
            t_ns: 1_000_000,
            method: "intrinsic".into(),
            contacts: vec![ContactEstimate {
                link: "link4".into(),
                point_m: [0.1, 0.0, 0.5],
                force_n: [0.0, 0.0, -5.0],
            }],
        }),
        Observation::Symbol(RecognizedSymbol {
            t_ns: 2_000_000,
            label: "3".into(),
            confidence: 0.8,
            top3: vec![
                LabelScore {
                    label: "3".into(),
                    confidence: 0.8,
                },
                LabelScore {
                    label: "5".into(),
                    confidence: 0.1,
                },
                LabelScore {
                    label: "8".into(),
                    confidence: 0.05,
                },
            ],
            charset: "digits".into(),
        }),
        Observation::Button(ButtonEvent {
            t_ns: 3_000_000,
            name: "F1".into(),
            kind: "function".into(),
            active: true,
            value: 1.0,
        }),
        Observation::Topology(TopologySnapshot {
            t_ns: 0,
            epoch: 1,
            organized: true,
            cells: vec![
                CellNeighbors {
                    cell_id: 1,
                    neighbors: [65534, 2, 0, 0],
                    hops: 1,
                    interface: 0,
                },
                CellNeighbors {
                    cell_id: 2,
                    neighbors: [1, 0, 0, 0],
                    hops: 2,
                    interface: 0,
                },
            ],
        }),
    ];
    for k in 0..50u64 {
        let t = k * 1_000_000;
        let x = k as f64 / 50.0;
        if k % 2 == 0 {
            let bytes = cells::Packet::new(1 + (k % 2) as u16, k as u8, cells::Body::Hello)
                .encode()
                .to_vec();
            out.push(Observation::Packet(RawPacket {
                t_ns: t + 10,
                interface: 0,
                bytes,
            }));
            out.push(Observation::Sample(CellSample {
                t_ns: t + 20,
                cell_id: 1,
                fresh: 1,
                force_n: [x, 0.0, 0.0],
                proximity: x,
                accel_mps2: [0.0, 0.0, 9.81],
                temperature_c: 25.0,
            }));
        }
        if k == 25 {
            out.push(Observation::Event(TactileEvent {
                t_ns: t + 30,
                cell_id: 1,
                modality: "force".into(),
                level: 1,
                level_name: "low".into(),
                value: 0.05,
            }));
        }
        out.push(Observation::World(WorldState {
            t_ns: t,
            robot: "arm".into(),
            joint_names: vec!["j1".into()],
            q_rad: vec![x],
            qd_rad_s: vec![1.0],
            link_names: vec!["arm/base".into(), "arm/link1".into()],
            link_poses: vec![pose(0.0, 0.0, 0.0), pose(0.0, 0.0, 0.2)],
            link_parts: vec![
                vec![],
                vec![PartState {
                    pose: pose(0.0, 0.0, 0.3),
                    shape: "cylinder".into(),
                    size_m: [0.08, 0.08, 0.3],
                }],
            ],
            cell_poses: vec![pose(0.03, 0.0, 0.2), pose(0.03, 0.03, 0.2)],
            cell_force_n: vec![10.0 * x, 0.0],
            cell_proximity_m: vec![Some(0.01), None],
            objects: vec![ObjectState {
                name: "ball".into(),
                kind: "object".into(),
                pose: pose(0.1, 0.0, 0.2),
                parts: vec![PartState {
                    pose: pose(0.1, 0.0, 0.2),
                    shape: "sphere".into(),
                    size_m: [0.08; 3],
                }],
            }],
            contacts: vec![ContactState {
                link: "arm/link1".into(),
                point_m: [0.03, 0.0, 0.2],
                force_n: [0.0, 0.0, -2.0],
            }],
        }));
    }
    out
}

fn check_report(report: &Value, counts: &BTreeMap<String, u64>) {
    let channels = report["channels"].as_array().expect("a channel list");
    let listed: Vec<(String, String)> = channels
        .iter()
        .map(|c| {
            (
                c["topic"].as_str().unwrap().to_string(),
                c["schema"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let want: Vec<(String, String)> = CHANNELS
        .iter()
        .map(|(t, s)| (t.to_string(), s.to_string()))
        .collect();
    assert_eq!(listed, want);
    for c in channels {
        let foxglove = c["schema"].as_str().unwrap().starts_with("foxglove.");
        let (message, schema) = if foxglove {
            ("protobuf", "protobuf")
        } else {
            ("json", "jsonschema")
        };
        assert_eq!(c["message_encoding"], message);
        assert_eq!(c["schema_encoding"], schema);
        let topic = c["topic"].as_str().unwrap();
        assert_eq!(
            c["messages"].as_u64(),
            counts.get(topic).copied(),
            "{topic}"
        );
    }
    assert_eq!(
        report["messages"].as_u64().unwrap(),
        counts.values().sum::<u64>()
    );
    assert_eq!(report["error_count"], 0);
}

#[test]
fn python_reader_validates_every_message_of_a_recording() {
    let dir = scratch("synthetic");
    let file = dir.join("run.mcap");
    let mut rec = McapRecorder::create(&file, RecordOptions::default()).unwrap();
    for o in synthetic() {
        rec.observe(&o).unwrap();
    }
    let counts: BTreeMap<String, u64> = rec
        .counts()
        .into_iter()
        .map(|(t, n)| (t.to_string(), n))
        .collect();
    rec.finish().unwrap();
    assert!(
        counts.values().all(|n| *n > 0),
        "every channel has messages: {counts:?}"
    );
    let (code, report, stderr) = read_mcap(&file);
    assert_eq!(code, 0, "reader failed: {stderr}");
    check_report(&report, &counts);
    assert_eq!(report["library"], "hexskin");
    assert_eq!(report["start_time"], 0);
    // The last message: the latest packet / sample / event, or the last world state kept (40 ms).
    let last = synthetic()
        .iter()
        .filter(|o| !matches!(o, Observation::World(_)))
        .map(Observation::t_ns)
        .max()
        .unwrap()
        .max(40_000_000);
    assert_eq!(report["end_time"], last);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn python_reader_fails_on_a_message_its_schema_rejects_and_on_a_broken_file() {
    let dir = scratch("bad");
    // A hand-written MCAP: our StateChange schema, one good and one message missing `state`.
    let file = dir.join("bad.mcap");
    let schema = canonical_json(schemas()[4].as_ref().unwrap());
    let good = br#"{"t_ns":1,"source":"a","state":"b","detail":""}"#;
    let bad = br#"{"t_ns":2,"source":"a","detail":""}"#;
    let state = adapters::record::ChannelSpec {
        topic: "/control/state",
        schema_name: "hexskin.StateChange",
        schema_encoding: "jsonschema",
        schema: schema.into_bytes(),
        message_encoding: "json",
    };
    write_one_channel(&file, &state, &[&good[..], &bad[..]]);
    let (code, report, stderr) = read_mcap(&file);
    assert_eq!(code, 1, "a missing required field must fail: {report}");
    assert_eq!(report["error_count"], 1);
    assert!(stderr.contains("state"), "{stderr}");

    // A protobuf channel with the SDK's SceneUpdate schema: an empty update decodes, bytes that
    // are not a SceneUpdate do not.
    let scene = adapters::record::channel_schemas()
        .into_iter()
        .find(|c| c.topic == "/scene")
        .unwrap();
    let file = dir.join("bad_scene.mcap");
    // field 2 (entities) as a length-delimited record that runs past the end
    let garbage = [0x12, 0x7f, 0x01];
    write_one_channel(&file, &scene, &[&[][..], &garbage[..]]);
    let (code, report, stderr) = read_mcap(&file);
    assert_eq!(
        code, 1,
        "an undecodable protobuf message must fail: {report}"
    );
    assert_eq!(report["error_count"], 1, "{stderr}");
    assert!(stderr.contains("/scene"), "{stderr}");

    // A truncated recording fails too.
    let good = dir.join("good.mcap");
    let mut rec = McapRecorder::create(&good, RecordOptions::default()).unwrap();
    for o in synthetic() {
        rec.observe(&o).unwrap();
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let (code, report, _) = read_mcap(&cut);
    assert_ne!(code, 0, "a truncated file must fail: {report}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A hand-written MCAP: one channel, its messages at log times 1, 2, …
fn write_one_channel(file: &Path, c: &adapters::record::ChannelSpec, messages: &[&[u8]]) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(file).unwrap(),
    ))
    .unwrap();
    let sid = w
        .add_schema(c.schema_name, c.schema_encoding, &c.schema)
        .unwrap();
    let cid = w
        .add_channel(sid, c.topic, c.message_encoding, &BTreeMap::new())
        .unwrap();
    for (i, data) in messages.iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: i as u32,
            log_time: i as u64 + 1,
            publish_time: i as u64 + 1,
        };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
}

/// The documented command (README.md): `hexskin run FILE.toml --record OUT.mcap`.
#[test]
fn python_reader_validates_a_cli_recording() {
    let dir = scratch("cli");
    let file = dir.join("hrp2.mcap");
    let config = root().join("scenarios/configs/hrp2_touch.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .arg("run")
        .arg(&config)
        .arg("--record")
        .arg(&file)
        .args(["--seed", "3", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "hexskin run failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (code, report, stderr) = read_mcap(&file);
    assert_eq!(code, 0, "reader failed: {stderr}");
    let topics: Vec<&str> = report["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    let want: Vec<&str> = CHANNELS.iter().map(|(t, _)| *t).collect();
    assert_eq!(topics, want);
    let count = |t: &str| {
        report["channels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["topic"] == t)
            .unwrap()["messages"]
            .as_u64()
            .unwrap()
    };
    for t in ["/skin/packets", "/world/state", "/tf", "/scene"] {
        assert!(count(t) > 0, "{t} is empty in a real run");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `hexskin localize --record`: the external reader validates every message of the recording
/// against its channel's schema, the contact estimates of both methods on `/estimator/contacts`
/// among them, as many as the run says it published.
#[test]
fn python_reader_validates_a_localize_recording() {
    let dir = scratch("localize");
    let file = dir.join("localize.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args([
            "localize",
            "--touches",
            "4",
            "--seed",
            "5",
            "--json",
            "--record",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "hexskin localize failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (code, report, stderr) = read_mcap(&file);
    assert_eq!(code, 0, "reader failed: {stderr}");
    assert_eq!(report["error_count"], 0, "{report}");
    let contacts = report["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["topic"] == "/estimator/contacts")
        .expect("the contacts channel");
    let published = &run["published"];
    assert_eq!(
        contacts["messages"].as_u64().unwrap(),
        published["contacts_intrinsic"].as_u64().unwrap()
            + published["contacts_skin"].as_u64().unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
