//! `--foxglove ADDR`: a WebSocket client on loopback speaks the Foxglove protocol to a live run
//! — handshake, advertisement, subscription — and every message it gets decodes and is
//! byte-for-byte a message of the same run's recording, on the same channel at the same time.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// Generous: only reached when something is broken (the run waits for the client, not the
/// clock).
const PATIENCE: Duration = Duration::from_secs(120);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-live-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The address a run prints on stderr when it serves; the rest of stderr goes to the receiver.
fn served_address(lines: &mpsc::Receiver<String>) -> String {
    loop {
        let line = lines
            .recv_timeout(PATIENCE)
            .expect("the run never said where it serves");
        if let Some(rest) = line.split("serving the run live on ws://").nth(1) {
            return rest.split_whitespace().next().unwrap().to_string();
        }
    }
}

fn connect(addr: &str) -> WebSocket<TcpStream> {
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(PATIENCE)).unwrap();
    let (ws, response) = tungstenite::client(request, stream).unwrap();
    assert_eq!(
        response.headers()["Sec-WebSocket-Protocol"],
        "foxglove.sdk.v1"
    );
    ws
}

/// One advertised channel.
#[derive(Debug)]
struct Channel {
    topic: String,
    schema_name: String,
    encoding: String,
    /// The JSON schema, parsed; `null` for a protobuf channel.
    schema: Value,
}

/// Read until the server has advertised `n` channels.
fn advertised(ws: &mut WebSocket<TcpStream>, n: usize) -> (Value, BTreeMap<u64, Channel>) {
    let mut info = Value::Null;
    let mut channels = BTreeMap::new();
    while channels.len() < n {
        let Message::Text(text) = ws.read().unwrap() else {
            continue;
        };
        let msg: Value = serde_json::from_str(&text).unwrap();
        match msg["op"].as_str() {
            Some("serverInfo") => info = msg,
            Some("advertise") => {
                for c in msg["channels"].as_array().unwrap() {
                    let encoding = c["encoding"].as_str().unwrap().to_string();
                    let schema = match encoding.as_str() {
                        "json" => {
                            assert_eq!(c["schemaEncoding"], "jsonschema", "{c}");
                            serde_json::from_str(c["schema"].as_str().unwrap()).unwrap()
                        }
                        "protobuf" => {
                            // binary schemas travel base64-encoded
                            assert_eq!(c["schemaEncoding"], "protobuf", "{c}");
                            assert!(!c["schema"].as_str().unwrap().is_empty(), "{c}");
                            Value::Null
                        }
                        other => panic!("unexpected encoding {other}: {c}"),
                    };
                    channels.insert(
                        c["id"].as_u64().unwrap(),
                        Channel {
                            topic: c["topic"].as_str().unwrap().into(),
                            schema_name: c["schemaName"].as_str().unwrap().into(),
                            encoding,
                            schema,
                        },
                    );
                }
            }
            _ => {}
        }
    }
    (info, channels)
}

/// What the client got after subscribing: messages per topic as (log time, bytes), and the
/// server's time broadcasts.
#[derive(Default)]
struct Received {
    messages: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
    times_ns: Vec<u64>,
}

fn receive(ws: &mut WebSocket<TcpStream>, by_subscription: &BTreeMap<u32, String>) -> Received {
    let mut got = Received::default();
    loop {
        let msg = match ws.read() {
            Ok(m) => m,
            // the run ended and the server closed the connection
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => break,
            Err(tungstenite::Error::Protocol(_)) | Err(tungstenite::Error::Io(_)) => break,
            Err(e) => panic!("reading the live view: {e}"),
        };
        match msg {
            Message::Binary(b) => match b[0] {
                // message data: subscription id, log time, payload
                0x01 => {
                    let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                    let t_ns = u64::from_le_bytes(b[5..13].try_into().unwrap());
                    let topic = by_subscription[&sub].clone();
                    got.messages
                        .entry(topic)
                        .or_default()
                        .push((t_ns, b[13..].to_vec()));
                }
                // time
                0x02 => got
                    .times_ns
                    .push(u64::from_le_bytes(b[1..9].try_into().unwrap())),
                op => panic!("unexpected binary opcode {op:#x}"),
            },
            Message::Close(_) => break,
            _ => {}
        }
    }
    got
}

/// A message decodes as its channel says: the SDK's protobuf types for `/tf` and `/scene`
/// (cells, objects and links drawn), JSON objects for the others.
fn decodes(topic: &str, data: &[u8]) {
    use foxglove::Decode;
    match topic {
        "/tf" => {
            let tf = foxglove::messages::FrameTransforms::decode(data).unwrap();
            assert!(!tf.transforms.is_empty());
        }
        "/scene" => {
            let scene = foxglove::messages::SceneUpdate::decode(data).unwrap();
            let cells = scene.entities.iter().filter(|e| e.id.starts_with("cell/"));
            assert_eq!(cells.clone().count(), 74, "hrp2_touch has 74 cells");
            assert!(cells.clone().all(|e| e.cylinders.len() == 1));
        }
        _ => {
            let v: Value =
                serde_json::from_slice(data).unwrap_or_else(|e| panic!("{topic}: not JSON: {e}"));
            assert!(v.is_object(), "{topic}: {v}");
        }
    }
}

/// Every message of a recording, per topic, as (log time, bytes).
fn recorded(file: &std::path::Path) -> BTreeMap<String, BTreeSet<(u64, Vec<u8>)>> {
    let bytes = std::fs::read(file).unwrap();
    let mut out: BTreeMap<String, BTreeSet<(u64, Vec<u8>)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        out.entry(m.channel.topic.clone())
            .or_default()
            .insert((m.log_time, m.data.to_vec()));
    }
    out
}

#[test]
fn a_websocket_client_sees_the_recorded_channels_live() {
    let dir = scratch("run");
    let file = dir.join("hrp2.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .arg("run")
        .arg(root().join("scenarios/configs/hrp2_touch.toml"))
        .args(["--duration", "0.3", "--seed", "3", "--json"])
        .args(["--foxglove", "127.0.0.1:0", "--foxglove-wait", "120"])
        .arg("--record")
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, lines) = mpsc::channel();
    let err = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let addr = served_address(&lines);
    assert!(addr.starts_with("127.0.0.1:"), "{addr}");

    let mut ws = connect(&addr);
    let (info, channels) = advertised(&mut ws, adapters::record::N_CHANNELS);
    assert_eq!(info["name"], "hexskin", "{info}");
    assert!(
        info["capabilities"]
            .as_array()
            .unwrap()
            .contains(&json!("time")),
        "{info}"
    );
    let topics: Vec<(&str, &str)> = channels
        .values()
        .map(|c| (c.topic.as_str(), c.schema_name.as_str()))
        .collect();
    assert_eq!(topics, adapters::record::CHANNELS.to_vec());
    for c in channels.values() {
        let foxglove = c.schema_name.starts_with("foxglove.");
        assert_eq!(c.encoding, if foxglove { "protobuf" } else { "json" });
        assert!(
            foxglove || c.schema["properties"].is_object(),
            "{}: {}",
            c.topic,
            c.schema
        );
    }

    // subscribe to everything: the run waits for this, then starts
    let subscriptions: Vec<Value> = channels
        .keys()
        .enumerate()
        .map(|(i, id)| json!({"id": i as u32 + 1, "channelId": id}))
        .collect();
    let by_subscription: BTreeMap<u32, String> = channels
        .values()
        .enumerate()
        .map(|(i, c)| (i as u32 + 1, c.topic.clone()))
        .collect();
    ws.send(Message::text(
        json!({"op": "subscribe", "subscriptions": subscriptions}).to_string(),
    ))
    .unwrap();
    let got = receive(&mut ws, &by_subscription);

    let out = child.wait_with_output().unwrap();
    let rest: Vec<String> = lines.try_iter().collect();
    assert!(out.status.success(), "{}", rest.join("\n"));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        report["foxglove"]["subscriptions"], 11,
        "{}",
        report["foxglove"]
    );

    // the run's own channels arrived, each message parses and is one of the recording's
    let recording = recorded(&file);
    let end_ns = (report["sim_time_s"].as_f64().unwrap() * 1e9) as u64;
    for topic in ["/skin/samples", "/world/state", "/tf", "/scene"] {
        let live = got.messages.get(topic).map_or(&[][..], |v| v.as_slice());
        assert!(!live.is_empty(), "nothing arrived on {topic}");
        let kept = &recording[topic];
        for (t_ns, data) in live {
            assert!(
                *t_ns <= end_ns,
                "{topic}: log time {t_ns} after the run's end"
            );
            decodes(topic, data);
            assert!(
                kept.contains(&(*t_ns, data.clone())),
                "{topic} at {t_ns} ns: not a message of the recording"
            );
        }
    }
    // Foxglove's clock follows simulated time
    assert!(!got.times_ns.is_empty(), "no time broadcast");
    assert!(got.times_ns.windows(2).all(|w| w[0] <= w[1]));
    assert!(*got.times_ns.last().unwrap() <= end_ns);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `hexskin run hrp2_touch.toml ARGS` fails with one line on stderr containing `needle`.
fn refused(args: &[&str], needle: &str) {
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .arg("run")
        .arg(root().join("scenarios/configs/hrp2_touch.toml"))
        .args(args)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn only_loopback_is_served() {
    refused(
        &["--duration", "0.01", "--foxglove", "0.0.0.0:0"],
        "not a loopback address",
    );
}

#[test]
fn a_bad_wait_is_refused() {
    refused(
        &["--foxglove", "127.0.0.1:0", "--foxglove-wait", "nan"],
        "bad --foxglove-wait NaN",
    );
}

/// The shipped layout (docs/foxglove/hexskin.layout.json) names only channels a run serves and
/// fields their schemas have, so it shows something live and on a recording.
#[test]
fn the_layout_names_only_served_channels_and_fields() {
    let text = std::fs::read_to_string(root().join("docs/foxglove/hexskin.layout.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).unwrap();
    let schemas: BTreeMap<&str, Value> = adapters::record::channel_schemas()
        .into_iter()
        .map(|c| {
            let schema = match c.schema_encoding {
                "jsonschema" => serde_json::from_slice(&c.schema).unwrap(),
                _ => Value::Null,
            };
            (c.topic, schema)
        })
        .collect();
    let mut paths = Vec::new();
    for panel in layout["configById"].as_object().unwrap().values() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            paths.push(p["value"].as_str().unwrap().to_string());
        }
        if let Some(t) = panel["topicPath"].as_str() {
            paths.push(t.to_string());
        }
        for t in panel["topics"]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(t, _)| t)
        {
            paths.push(t.clone());
        }
    }
    assert!(paths.len() >= 5, "{paths:?}");
    for path in &paths {
        let (topic, field) = match path.split_once('.') {
            Some((t, f)) => (t, Some(f)),
            None => (path.as_str(), None),
        };
        let schema = schemas
            .get(topic)
            .unwrap_or_else(|| panic!("layout path {path}: no channel {topic}"));
        if let Some(field) = field {
            let name = field.split('[').next().unwrap();
            assert!(
                !schema.is_null(),
                "layout path {path}: fields of {topic} are not checked"
            );
            assert!(
                schema["properties"].get(name).is_some(),
                "layout path {path}: {topic} has no field {name}"
            );
        }
    }
    // every panel the layout tree places is configured
    fn leaves(node: &Value, out: &mut Vec<String>) {
        match node {
            Value::String(id) => out.push(id.clone()),
            _ => {
                leaves(&node["first"], out);
                leaves(&node["second"], out);
            }
        }
    }
    let mut placed = Vec::new();
    leaves(&layout["layout"], &mut placed);
    for id in &placed {
        assert!(
            layout["configById"].get(id).is_some(),
            "{id} placed but not configured"
        );
    }
    assert_eq!(
        placed.len(),
        layout["configById"].as_object().unwrap().len()
    );
}

/// The live view as a library, without a run: a channel nobody subscribed to is not served (not
/// even serialized), a client gets exactly the messages of the channel it subscribed to, in
/// order and with their times, and garbage from a client neither stops nor breaks the view.
#[test]
fn a_view_serves_exactly_what_was_subscribed_and_shrugs_off_garbage() {
    use adapters::live::{LiveOptions, LiveView};
    use engine::observe::{Observation, ObservationSink, StateChange};
    let state = |t_ns: u64, s: &str| {
        Observation::State(StateChange {
            t_ns,
            source: "test".into(),
            state: s.into(),
            detail: String::new(),
        })
    };
    let mut view = LiveView::start(
        "127.0.0.1:0".parse().unwrap(),
        LiveOptions {
            hold: Duration::from_secs(60),
            ..LiveOptions::default()
        },
    )
    .unwrap();
    view.observe(&state(1, "before anyone listens")).unwrap();
    assert_eq!(view.stats().messages, 0);

    let mut ws = connect(&view.addr().to_string());
    let (_, channels) = advertised(&mut ws, adapters::record::N_CHANNELS);
    let (&id, _) = channels
        .iter()
        .find(|(_, c)| c.topic == "/control/state")
        .unwrap();
    // garbage first: not JSON, an unknown op, a binary frame of nothing known
    ws.send(Message::text("{not json")).unwrap();
    ws.send(Message::text(r#"{"op":"no such op"}"#)).unwrap();
    ws.send(Message::binary(vec![0xff, 1, 2, 3])).unwrap();
    ws.send(Message::text(
        json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": id}]}).to_string(),
    ))
    .unwrap();
    assert!(view.wait_for_subscriber(PATIENCE));
    let sent = ["a", "b", "c"];
    for (i, s) in sent.iter().enumerate() {
        view.observe(&state(10 + i as u64, s)).unwrap();
    }
    // a sample nobody subscribed to is not served
    view.observe(&Observation::Sample(engine::observe::CellSample {
        t_ns: 11,
        cell_id: 1,
        fresh: 1,
        force_n: [0.0; 3],
        proximity: 0.0,
        accel_mps2: [0.0; 3],
        temperature_c: 25.0,
    }))
    .unwrap();
    assert_eq!(view.stats().messages, 3);
    assert_eq!(view.stats().subscriptions, 1);

    let mut got = Vec::new();
    while got.len() < sent.len() {
        if let Message::Binary(b) = ws.read().unwrap()
            && b[0] == 0x01
        {
            assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 7);
            let t_ns = u64::from_le_bytes(b[5..13].try_into().unwrap());
            let v: Value = serde_json::from_slice(&b[13..]).unwrap();
            got.push((t_ns, v["state"].as_str().unwrap().to_string()));
        }
    }
    let want: Vec<(u64, String)> = sent
        .iter()
        .enumerate()
        .map(|(i, s)| (10 + i as u64, s.to_string()))
        .collect();
    assert_eq!(got, want);
    // the client leaves; finish does not wait out its hold
    ws.close(None).unwrap();
    while ws.read().is_ok() {}
    view.finish().unwrap();
}
