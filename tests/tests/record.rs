//! The MCAP recorder: determinism, channels, schemas, counts, log times, scene content, bad paths.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use adapters::record::{CHANNELS, McapRecorder, RecordOptions, topics};
use engine::observe::*;
use serde_json::Value;

const MS: u64 = 1_000_000;

fn scratch(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-record-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pose(x: f64, y: f64, z: f64) -> Pose {
    Pose {
        position: [x, y, z],
        orientation: [0.0, 0.0, 0.0, 1.0],
    }
}

fn part(shape: &str, pose: Pose, size_m: [f64; 3]) -> PartState {
    PartState {
        pose,
        shape: shape.into(),
        size_m,
    }
}

fn object(name: &str, kind: &str, pose: Pose, parts: Vec<PartState>) -> ObjectState {
    ObjectState {
        name: name.into(),
        kind: kind.into(),
        pose,
        parts,
    }
}

/// A synthetic run: 100 ms of 1 kHz world states over a 2-link arm with 3 cells and one object
/// of each shape, packets, samples and events every 5 ms, a topology snapshot and state changes.
fn synthetic(seed: u64) -> Vec<Observation> {
    let mut out = Vec::new();
    out.push(Observation::State(StateChange {
        t_ns: 0,
        source: "selforg".into(),
        state: "organizing".into(),
        detail: format!("seed {seed}"),
    }));
    out.push(Observation::Topology(TopologySnapshot {
        t_ns: 0,
        epoch: 1,
        organized: true,
        cells: (1..=3)
            .map(|id| CellNeighbors {
                cell_id: id,
                neighbors: [0, id + 1, 65534, 0],
                hops: id,
                interface: 0,
            })
            .collect(),
    }));
    for k in 0..100u64 {
        let t = k * MS;
        let s = (k as f64 * 0.05 + seed as f64).sin();
        if k % 5 == 0 {
            let body = if k % 10 == 0 {
                cells::Body::Hello
            } else {
                cells::Body::Tree {
                    hops: 2,
                    sink: 0,
                    epoch: 1,
                }
            };
            let mut bytes = cells::Packet::new(1 + (k % 3) as u16, k as u8, body)
                .encode()
                .to_vec();
            if k == 95 {
                bytes[19] ^= 0x5a; // one corrupted packet: still recorded, flagged invalid
            }
            out.push(Observation::Packet(RawPacket {
                t_ns: t + 100,
                interface: (k % 2) as u16,
                bytes,
            }));
            out.push(Observation::Sample(CellSample {
                t_ns: t + 200,
                cell_id: 1 + (k % 3) as u16,
                fresh: 0b1111,
                force_n: [s.abs(), 0.5, 0.25],
                proximity: s.abs(),
                accel_mps2: [0.0, 0.0, 9.81],
                temperature_c: 30.0,
            }));
            out.push(Observation::Event(TactileEvent {
                t_ns: t + 300,
                cell_id: 2,
                modality: if k % 10 == 0 { "force" } else { "proximity" }.into(),
                level: (k / 5 % 5) as u8,
                level_name: "low".into(),
                value: s.abs(),
            }));
        }
        let pressed = k >= 50;
        out.push(Observation::World(WorldState {
            t_ns: t,
            robot: "arm".into(),
            joint_names: vec!["j1".into(), "j2".into()],
            q_rad: vec![s, -s],
            qd_rad_s: vec![0.1, -0.1],
            link_names: vec!["arm/base".into(), "arm/link1".into()],
            link_poses: vec![pose(0.0, 0.0, 0.0), pose(0.0, 0.0, 0.3 + 0.01 * s)],
            // the base has no geometry; link1 is a capsule
            link_parts: vec![
                vec![],
                vec![part("capsule", pose(0.0, 0.0, 0.3), [0.08, 0.08, 0.3])],
            ],
            cell_poses: vec![
                pose(0.05, 0.0, 0.3),
                pose(0.05, 0.03, 0.3),
                pose(0.05, -0.03, 0.3),
            ],
            cell_force_n: vec![if pressed { 4.0 } else { 0.0 }, 0.0, 0.0],
            cell_proximity_m: vec![Some(0.0), Some(0.05), None],
            objects: vec![
                object(
                    "box",
                    "table",
                    pose(0.3, 0.0, 0.2),
                    vec![part("box", pose(0.3, 0.0, 0.2), [0.1, 0.2, 0.3])],
                ),
                object(
                    "ball",
                    "object",
                    pose(0.3, 0.3, 0.2),
                    vec![part("sphere", pose(0.3, 0.3, 0.2), [0.1; 3])],
                ),
                object(
                    "can",
                    "object",
                    pose(0.3, -0.3, 0.2),
                    vec![part("cylinder", pose(0.3, -0.3, 0.2), [0.07, 0.07, 0.12])],
                ),
                object(
                    "hand",
                    "human",
                    pose(0.2, 0.0, 0.5),
                    vec![
                        part("capsule", pose(0.2, 0.0, 0.5), [0.04, 0.04, 0.2]),
                        part("box", pose(0.2, 0.0, 0.62), [0.08, 0.02, 0.05]),
                    ],
                ),
            ],
            contacts: if pressed {
                vec![ContactState {
                    link: "arm/link1".into(),
                    point_m: [0.05, 0.0, 0.3],
                    force_n: [-4.0, 0.0, 0.0],
                }]
            } else {
                vec![]
            },
        }));
        if k == 60 {
            out.push(Observation::State(StateChange {
                t_ns: t + 400,
                source: "grasp".into(),
                state: "contact".into(),
                detail: String::new(),
            }));
        }
    }
    out
}

/// The latest simulated time the default options record: every non-world observation, and the
/// world states kept by the 20 ms decimation (the synthetic ones fall on whole milliseconds).
fn last_recorded(obs: &[Observation]) -> u64 {
    obs.iter()
        .filter(|o| !matches!(o, Observation::World(w) if w.t_ns % (20 * MS) != 0))
        .map(Observation::t_ns)
        .max()
        .unwrap()
}

fn record(path: &Path, obs: &[Observation], options: RecordOptions) -> Vec<u8> {
    let mut rec = McapRecorder::create(path, options).unwrap();
    for o in obs {
        rec.observe(o).unwrap();
    }
    rec.finish().unwrap();
    std::fs::read(path).unwrap()
}

/// Messages per topic: (log_time, publish_time, JSON).
fn read_back(bytes: &[u8]) -> BTreeMap<String, Vec<(u64, u64, Value)>> {
    let mut out: BTreeMap<String, Vec<(u64, u64, Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        let v: Value = match m.channel.message_encoding.as_str() {
            "protobuf" => foxglove_as_json(&m.channel.topic, &m.data),
            _ => serde_json::from_slice(&m.data)
                .unwrap_or_else(|e| panic!("{}: not JSON: {e}", m.channel.topic)),
        };
        out.entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, m.publish_time, v));
    }
    out
}

/// A `/tf` or `/scene` message decoded with the Foxglove SDK's types, as JSON (field names as in
/// Foxglove's schemas), so the checks below read every channel alike.
fn foxglove_as_json(topic: &str, data: &[u8]) -> Value {
    use foxglove::Decode;
    use foxglove::messages::{FrameTransforms, SceneUpdate};
    match topic {
        topics::TF => serde_json::to_value(FrameTransforms::decode(data).unwrap()).unwrap(),
        topics::SCENE => serde_json::to_value(SceneUpdate::decode(data).unwrap()).unwrap(),
        other => panic!("{other}: not a protobuf channel"),
    }
}

/// The schema of each topic: JSON schemas parsed, the SDK's protobuf schemas as `null` (checked
/// to be the SDK's own bytes).
fn schemas_of(bytes: &[u8]) -> BTreeMap<String, (String, Value)> {
    let summary = mcap::Summary::read(bytes)
        .unwrap()
        .expect("a summary section");
    summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("every channel has a schema");
            if s.name.starts_with("foxglove.") {
                assert_eq!(s.encoding, "protobuf", "{}", c.topic);
                assert_eq!(c.message_encoding, "protobuf", "{}", c.topic);
                let sdk = adapters::record::channel_schemas()
                    .into_iter()
                    .find(|x| x.topic == c.topic)
                    .unwrap();
                assert_eq!(&s.data[..], &sdk.schema[..], "{}", c.topic);
                return (c.topic.clone(), (s.name.clone(), Value::Null));
            }
            assert_eq!(s.encoding, "jsonschema", "{}", c.topic);
            assert_eq!(c.message_encoding, "json", "{}", c.topic);
            (
                c.topic.clone(),
                (s.name.clone(), serde_json::from_slice(&s.data).unwrap()),
            )
        })
        .collect()
}

/// A small JSON-schema checker for the keywords the recorder's schemas use (type, properties,
/// required, additionalProperties, items, minItems, maxItems, minimum, maximum, const, oneOf).
fn check(schema: &Value, v: &Value, path: &str, errors: &mut Vec<String>) {
    if let Some(t) = schema.get("type") {
        let types: Vec<&str> = match t {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().map(|x| x.as_str().unwrap()).collect(),
            _ => panic!("bad type keyword at {path}"),
        };
        let ok = types.iter().any(|t| match *t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "boolean" => v.is_boolean(),
            "null" => v.is_null(),
            "number" => v.is_number(),
            "integer" => v.is_u64() || v.is_i64(),
            other => panic!("unknown type {other}"),
        });
        if !ok {
            errors.push(format!("{path}: {v} is not of type {t}"));
            return;
        }
    }
    if let Some(c) = schema.get("const")
        && c != v
    {
        errors.push(format!("{path}: {v} != const {c}"));
    }
    if let Some(alts) = schema.get("oneOf").and_then(Value::as_array) {
        let n = alts
            .iter()
            .filter(|a| {
                let mut e = Vec::new();
                check(a, v, path, &mut e);
                e.is_empty()
            })
            .count();
        if n != 1 {
            errors.push(format!("{path}: {v} matches {n} of oneOf"));
        }
    }
    if let Some(x) = v.as_f64() {
        if let Some(min) = schema.get("minimum").and_then(Value::as_f64)
            && x < min
        {
            errors.push(format!("{path}: {x} < {min}"));
        }
        if let Some(max) = schema.get("maximum").and_then(Value::as_f64)
            && x > max
        {
            errors.push(format!("{path}: {x} > {max}"));
        }
    }
    if let Some(obj) = v.as_object() {
        let props = schema.get("properties").and_then(Value::as_object);
        for r in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if !obj.contains_key(r.as_str().unwrap()) {
                errors.push(format!("{path}: missing required {r}"));
            }
        }
        for (k, x) in obj {
            match props.and_then(|p| p.get(k)) {
                Some(s) => check(s, x, &format!("{path}/{k}"), errors),
                None if schema.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    errors.push(format!("{path}: unexpected field {k}"))
                }
                None => {}
            }
        }
    }
    if let Some(arr) = v.as_array() {
        if let Some(n) = schema.get("minItems").and_then(Value::as_u64)
            && (arr.len() as u64) < n
        {
            errors.push(format!("{path}: {} items < {n}", arr.len()));
        }
        if let Some(n) = schema.get("maxItems").and_then(Value::as_u64)
            && (arr.len() as u64) > n
        {
            errors.push(format!("{path}: {} items > {n}", arr.len()));
        }
        if let Some(items) = schema.get("items") {
            for (i, x) in arr.iter().enumerate() {
                check(items, x, &format!("{path}/{i}"), errors);
            }
        }
    }
}

#[test]
fn same_observations_give_identical_bytes_and_different_ones_do_not() {
    let dir = scratch("det");
    let obs = synthetic(1);
    let a = record(&dir.join("a.mcap"), &obs, RecordOptions::default());
    let b = record(&dir.join("b.mcap"), &obs, RecordOptions::default());
    assert!(a.len() > 1000, "{} bytes", a.len());
    assert!(a == b, "two recordings of the same observations differ");
    let c = record(&dir.join("c.mcap"), &synthetic(2), RecordOptions::default());
    assert!(a != c, "a different run must give a different recording");
    let raw = RecordOptions {
        compress: false,
        ..RecordOptions::default()
    };
    let d1 = record(&dir.join("d1.mcap"), &obs, raw.clone());
    let d2 = record(&dir.join("d2.mcap"), &obs, raw);
    assert!(d1 == d2);
    assert!(
        d1.len() > a.len(),
        "zstd should shrink the messages: {} vs {}",
        d1.len(),
        a.len()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn header_and_statistics_hold_no_wall_clock() {
    let dir = scratch("header");
    let obs = synthetic(1);
    let bytes = record(&dir.join("r.mcap"), &obs, RecordOptions::default());
    let mut header = None;
    for r in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Header(h) = r.unwrap() {
            header = Some(h);
        }
    }
    let h = header.expect("a header record");
    assert_eq!((h.library.as_str(), h.profile.as_str()), ("hexskin", ""));
    let stats = mcap::Summary::read(&bytes).unwrap().unwrap().stats.unwrap();
    let last = last_recorded(&obs);
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(stats.message_end_time, last);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn channels_schemas_and_counts_are_as_written() {
    let dir = scratch("counts");
    let obs = synthetic(3);
    let bytes = record(&dir.join("r.mcap"), &obs, RecordOptions::default());
    let schemas = schemas_of(&bytes);
    let want: BTreeMap<String, String> = CHANNELS
        .iter()
        .map(|(t, s)| (t.to_string(), s.to_string()))
        .collect();
    let got: BTreeMap<String, String> = schemas
        .iter()
        .map(|(t, (s, _))| (t.clone(), s.clone()))
        .collect();
    assert_eq!(got, want);

    let n = |f: fn(&Observation) -> bool| obs.iter().filter(|o| f(o)).count();
    let worlds: Vec<u64> = obs
        .iter()
        .filter_map(|o| {
            if let Observation::World(w) = o {
                Some(w.t_ns)
            } else {
                None
            }
        })
        .collect();
    // 1 kHz world states, one kept every 20 ms of simulated time: t = 0, 20, 40, 60, 80 ms.
    let kept = worlds.iter().filter(|t| *t % (20 * MS) == 0).count();
    assert_eq!(kept, 5);
    let msgs = read_back(&bytes);
    let count = |t: &str| msgs.get(t).map_or(0, Vec::len);
    assert_eq!(
        count(topics::PACKETS),
        n(|o| matches!(o, Observation::Packet(_)))
    );
    assert_eq!(
        count(topics::SAMPLES),
        n(|o| matches!(o, Observation::Sample(_)))
    );
    assert_eq!(
        count(topics::EVENTS),
        n(|o| matches!(o, Observation::Event(_)))
    );
    assert_eq!(count(topics::TOPOLOGY), 1);
    assert_eq!(count(topics::STATE), 2);
    assert_eq!(count(topics::WORLD), kept);
    assert_eq!(count(topics::TF), kept);
    assert_eq!(count(topics::SCENE), kept);
    let kept_times: Vec<u64> = msgs[topics::WORLD].iter().map(|(t, _, _)| *t).collect();
    assert_eq!(kept_times, (0..5).map(|i| i * 20 * MS).collect::<Vec<_>>());

    // The summary's statistics agree with what was read.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    assert_eq!(
        stats.message_count as usize,
        msgs.values().map(Vec::len).sum::<usize>()
    );
    for (id, c) in &summary.channels {
        assert_eq!(
            stats.channel_message_counts.get(id).copied().unwrap_or(0) as usize,
            count(&c.topic),
            "{}",
            c.topic
        );
    }

    // Decimation 0 keeps every world state.
    let all = record(
        &dir.join("all.mcap"),
        &obs,
        RecordOptions {
            world_period_ns: 0,
            ..RecordOptions::default()
        },
    );
    let all = read_back(&all);
    assert_eq!(all[topics::WORLD].len(), worlds.len());
    assert_eq!(all[topics::SCENE].len(), worlds.len());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_message_matches_its_schema_and_the_serde_encoding() {
    let dir = scratch("schemas");
    let obs = synthetic(4);
    let bytes = record(
        &dir.join("r.mcap"),
        &obs,
        RecordOptions {
            world_period_ns: 0,
            ..RecordOptions::default()
        },
    );
    let schemas = schemas_of(&bytes);
    let msgs = read_back(&bytes);
    let mut errors = Vec::new();
    for (topic, list) in &msgs {
        let (_, schema) = &schemas[topic];
        if schema.is_null() {
            continue; // protobuf: decoding it (read_back) is the check
        }
        for (i, (_, _, v)) in list.iter().enumerate() {
            check(schema, v, &format!("{topic}#{i}"), &mut errors);
        }
    }
    assert!(
        errors.is_empty(),
        "{} schema errors, first: {:?}",
        errors.len(),
        &errors[..errors.len().min(5)]
    );

    // The hexskin.* messages are exactly what serde writes for the observe.rs types, in order.
    let expect =
        |f: fn(&Observation) -> Option<Value>| obs.iter().filter_map(f).collect::<Vec<_>>();
    let got = |t: &str| {
        msgs[t]
            .iter()
            .map(|(_, _, v)| v.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        got(topics::SAMPLES),
        expect(|o| if let Observation::Sample(x) = o {
            serde_json::to_value(x).ok()
        } else {
            None
        })
    );
    assert_eq!(
        got(topics::EVENTS),
        expect(|o| if let Observation::Event(x) = o {
            serde_json::to_value(x).ok()
        } else {
            None
        })
    );
    assert_eq!(
        got(topics::TOPOLOGY),
        expect(|o| if let Observation::Topology(x) = o {
            serde_json::to_value(x).ok()
        } else {
            None
        })
    );
    assert_eq!(
        got(topics::STATE),
        expect(|o| if let Observation::State(x) = o {
            serde_json::to_value(x).ok()
        } else {
            None
        })
    );
    assert_eq!(
        got(topics::WORLD),
        expect(|o| if let Observation::World(x) = o {
            serde_json::to_value(x).ok()
        } else {
            None
        })
    );

    // Packets: hex of the bytes, decoded kind, the corrupted one flagged.
    let packets: Vec<&RawPacket> = obs
        .iter()
        .filter_map(|o| {
            if let Observation::Packet(p) = o {
                Some(p)
            } else {
                None
            }
        })
        .collect();
    for ((_, _, v), p) in msgs[topics::PACKETS].iter().zip(&packets) {
        let hex: String = p.bytes.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(v["hex"], hex);
        assert_eq!(v["interface"], p.interface);
        let decoded = cells::Packet::decode(&p.bytes.as_slice().try_into().unwrap());
        match decoded {
            Ok(d) => {
                assert_eq!(v["kind"], format!("{:?}", d.kind()));
                assert_eq!(v["valid"], true);
                assert_eq!(v["addr"], d.addr);
            }
            Err(_) => {
                assert_eq!(v["kind"], "invalid");
                assert_eq!(v["valid"], false);
                assert!(v["error"].is_string());
            }
        }
    }
    assert_eq!(
        msgs[topics::PACKETS]
            .iter()
            .filter(|(_, _, v)| v["valid"] == false)
            .count(),
        1
    );

    // A schema that says a field is required really rejects a message without it.
    let (_, sample_schema) = &schemas[topics::SAMPLES];
    let mut broken = msgs[topics::SAMPLES][0].2.clone();
    broken.as_object_mut().unwrap().remove("cell_id");
    let mut e = Vec::new();
    check(sample_schema, &broken, "broken", &mut e);
    assert!(!e.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn log_times_are_the_simulated_times() {
    let dir = scratch("times");
    let obs = synthetic(5);
    let bytes = record(&dir.join("r.mcap"), &obs, RecordOptions::default());
    let msgs = read_back(&bytes);
    for (topic, list) in &msgs {
        for (log, publish, v) in list {
            assert_eq!(log, publish, "{topic}");
            let t = match topic.as_str() {
                topics::TF => {
                    let ts = &v["transforms"][0]["timestamp"];
                    ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap()
                }
                topics::SCENE => {
                    let ts = &v["entities"][0]["timestamp"];
                    ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap()
                }
                _ => v["t_ns"].as_u64().unwrap(),
            };
            assert_eq!(*log, t, "{topic}");
        }
    }
    // Message log times cover the whole simulated run (up to the last recorded observation).
    let mut all: Vec<u64> = msgs.values().flatten().map(|(t, _, _)| *t).collect();
    all.sort();
    assert_eq!(
        all.first().copied(),
        obs.iter().map(Observation::t_ns).min()
    );
    assert_eq!(all.last().copied(), Some(last_recorded(&obs)));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tf_and_scene_draw_links_cells_objects_and_contacts() {
    let dir = scratch("scene");
    let obs = synthetic(6);
    let bytes = record(&dir.join("r.mcap"), &obs, RecordOptions::default());
    let msgs = read_back(&bytes);
    let tf = &msgs[topics::TF][0].2["transforms"];
    let tf = tf.as_array().unwrap();
    assert_eq!(tf.len(), 2);
    assert_eq!(tf[1]["parent_frame_id"], "world");
    assert_eq!(tf[1]["child_frame_id"], "arm/link1");
    assert_eq!(tf[0]["rotation"]["w"], 1.0);

    let entity = |scene: &Value, id: &str| -> Value {
        scene["entities"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["id"] == id)
            .cloned()
            .unwrap_or_else(|| panic!("no {id}"))
    };
    let before = &msgs[topics::SCENE][0].2; // t = 0: nothing pressed
    let after = &msgs[topics::SCENE].last().unwrap().2; // t = 80 ms: cell 0 pressed with 4 N
    // link1 (the base has no geometry), cells, objects, contacts
    assert_eq!(before["entities"].as_array().unwrap().len(), 1 + 3 + 4 + 1);
    let link = entity(before, "link/arm/link1");
    assert_eq!(link["cylinders"].as_array().unwrap().len(), 1, "{link}");
    assert_eq!(link["spheres"].as_array().unwrap().len(), 2, "{link}");
    assert!(link["cylinders"][0]["color"]["a"].as_f64().unwrap() < 0.5);
    for e in before["entities"].as_array().unwrap() {
        assert_eq!(e["frame_id"], "world");
    }
    let c0 = |s: &Value| entity(s, "cell/0")["cylinders"][0].clone();
    assert!((c0(before)["size"]["x"].as_f64().unwrap() - 0.028).abs() < 1e-12);
    assert!(
        c0(after)["color"]["r"].as_f64().unwrap()
            > c0(before)["color"]["r"].as_f64().unwrap() + 0.2
    );
    // Cell 0 touches (proximity 0 m): blue; cell 1 at 5 cm: less blue; cell 2 out of range: least.
    let blue = |i: usize| {
        entity(before, &format!("cell/{i}"))["cylinders"][0]["color"]["b"]
            .as_f64()
            .unwrap()
    };
    assert!(
        blue(0) > blue(1) && blue(1) > blue(2),
        "{} {} {}",
        blue(0),
        blue(1),
        blue(2)
    );
    assert_eq!(entity(before, "object/box")["cubes"][0]["size"]["z"], 0.3);
    assert_eq!(
        entity(before, "object/ball")["spheres"][0]["size"]["y"],
        0.1
    );
    assert_eq!(
        entity(before, "object/can")["cylinders"][0]["size"]["z"],
        0.12
    );
    // The capsule is a cylinder between two spheres: 20 cm with caps of 4 cm diameter.
    let hand = entity(before, "object/hand");
    assert_eq!(
        hand["cylinders"][0]["size"]["z"].as_f64().unwrap(),
        0.2 - 0.04
    );
    let ends: Vec<f64> = hand["spheres"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["pose"]["position"]["z"].as_f64().unwrap())
        .collect();
    assert!(
        (ends[0] - 0.42).abs() < 1e-12 && (ends[1] - 0.58).abs() < 1e-12,
        "{ends:?}"
    );
    assert_eq!(hand["cubes"].as_array().unwrap().len(), 1);
    assert!(
        hand["cubes"][0]["color"]["r"] != entity(before, "object/box")["cubes"][0]["color"]["r"]
    );
    assert_eq!(
        entity(before, "contacts")["arrows"]
            .as_array()
            .unwrap()
            .len(),
        0
    );
    let arrow = entity(after, "contacts")["arrows"][0].clone();
    // Force on the robot is -x at (0.05, 0, 0.3): the arrow ends there, so its tail is at larger x.
    let total = arrow["shaft_length"].as_f64().unwrap() + arrow["head_length"].as_f64().unwrap();
    assert!((arrow["pose"]["position"]["x"].as_f64().unwrap() - (0.05 + total)).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_directory_is_a_one_line_input_error() {
    let dir = scratch("missing");
    let target = dir.join("no-such-dir").join("out.mcap");
    let err = McapRecorder::create(&target, RecordOptions::default())
        .err()
        .expect("an error");
    assert_eq!(err.code, 2);
    assert!(
        err.msg.contains("no-such-dir") && !err.msg.contains('\n'),
        "{}",
        err.msg
    );
    let err = McapRecorder::create(&dir, RecordOptions::default())
        .err()
        .expect("a directory is not a file");
    assert_eq!(err.code, 2, "{}", err.msg);
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run that fails or is interrupted keeps what it recorded: the recorder dropped without
/// `finish` completes the file and puts it in place; while it runs, the previous file is
/// untouched and the recording is a visible `out.partial.mcap`, not a hidden temporary.
#[test]
fn an_unfinished_run_keeps_its_recording_and_finish_leaves_only_the_file() {
    let dir = scratch("atomic");
    let target = dir.join("out.mcap");
    std::fs::write(&target, b"previous").unwrap();
    {
        let mut rec = McapRecorder::create(&target, RecordOptions::default()).unwrap();
        for o in synthetic(1).iter().take(50) {
            rec.observe(o).unwrap();
        }
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["out.mcap", "out.partial.mcap"]);
        assert_eq!(
            std::fs::read(&target).unwrap(),
            b"previous",
            "untouched while running"
        );
        // dropped without finish: a failed or interrupted run
    }
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, ["out.mcap"]);
    // the same as a recording of the same observations that was finished
    let whole_dir = scratch("atomic-whole");
    let whole = whole_dir.join("out.mcap");
    let mut rec = McapRecorder::create(&whole, RecordOptions::default()).unwrap();
    for o in synthetic(1).iter().take(50) {
        rec.observe(o).unwrap();
    }
    rec.finish().unwrap();
    assert!(!read_back(&std::fs::read(&target).unwrap()).is_empty());
    assert_eq!(
        std::fs::read(&target).unwrap(),
        std::fs::read(&whole).unwrap(),
        "every message kept"
    );
    std::fs::remove_dir_all(&whole_dir).unwrap();

    let mut rec = McapRecorder::create(&target, RecordOptions::default()).unwrap();
    rec.observe(&synthetic(1)[0]).unwrap();
    rec.finish().unwrap();
    rec.finish().unwrap(); // idempotent
    assert!(
        rec.observe(&synthetic(1)[0]).is_err(),
        "no writing after finish"
    );
    drop(rec);
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, ["out.mcap"]);
    let bytes = std::fs::read(&target).unwrap();
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
    assert_eq!(read_back(&bytes)[topics::STATE].len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Why the recorder keeps its own writer rather than the Foxglove SDK's `McapWriter`
/// (docs/RECORDING.md, "Typed Foxglove messages"): fed the same messages through SDK channels,
/// the SDK's writer is byte-deterministic too and holds the same messages — but it adds a
/// channel only with its first message (so channel IDs follow message order and a channel that
/// stayed silent is missing from the file), and its header names the SDK's version.
#[test]
fn the_sdk_mcap_writer_is_deterministic_but_lists_only_channels_that_spoke() {
    use adapters::record::Encoder;
    use foxglove::{Context, McapWriter, PartialMetadata};
    let sdk = |obs: &[Observation]| -> Vec<u8> {
        let ctx = Context::new();
        let channels = adapters::live::sdk_channels(&ctx).unwrap();
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0);
        let writer = McapWriter::with_options(options)
            .context(&ctx)
            .create(std::io::Cursor::new(Vec::new()))
            .unwrap();
        let mut encoder = Encoder::new(RecordOptions::default()).unwrap();
        for o in obs {
            encoder
                .encode(o, &|_| true, &mut |c, t_ns, data| {
                    channels[c].log_with_meta(data, PartialMetadata::with_log_time(t_ns));
                    Ok(())
                })
                .unwrap();
        }
        writer.close().unwrap().into_inner()
    };
    let dir = scratch("sdk");
    let obs = synthetic(7);
    let a = sdk(&obs);
    assert!(a == sdk(&obs), "the SDK writer gave two different files");
    let ours = record(&dir.join("r.mcap"), &obs, RecordOptions::default());

    // the same messages, byte for byte, at the same times
    let messages = |bytes: &[u8]| {
        let mut out: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
        for m in mcap::MessageStream::new(bytes).unwrap() {
            let m = m.unwrap();
            out.entry(m.channel.topic.clone())
                .or_default()
                .push((m.log_time, m.data.to_vec()));
        }
        out
    };
    assert_eq!(messages(&a), messages(&ours));
    // but only the channels that had a message, and a versioned header
    let listed = |bytes: &[u8]| -> Vec<String> {
        let summary = mcap::Summary::read(bytes).unwrap().unwrap();
        summary.channels.values().map(|c| c.topic.clone()).collect()
    };
    let spoke = messages(&ours).len();
    assert!(
        spoke < CHANNELS.len(),
        "the synthetic run must leave a channel silent"
    );
    assert_eq!(listed(&ours).len(), CHANNELS.len());
    assert_eq!(listed(&a).len(), spoke);
    let library = mcap::read::LinearReader::new(&a)
        .unwrap()
        .find_map(|r| match r.unwrap() {
            mcap::records::Record::Header(h) => Some(h.library),
            _ => None,
        })
        .unwrap();
    assert!(library.contains("foxglove"), "{library}");
    std::fs::remove_dir_all(&dir).unwrap();
}
