//! `hexskin teach --serve`: the interaction API over zenoh on loopback (issue 8). The
//! server listens on a free 127.0.0.1 port with multicast scouting off; a second session in the test
//! publishes touches and corrections on `hexskin/<robot>/teach/{touch,correct}` and reads the
//! guesses and motions back on `…/teach/motion`. Bad messages (unknown sensor, unknown joint, not
//! JSON) get an error answer and the session goes on; a stop message ends it cleanly.

use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tests::free_port;

use adapters::bus::{self, ZenohOptions};
use serde_json::Value;
use zenoh::Wait;

/// Generous: only there so that a broken test fails instead of hanging.
const PATIENCE: Duration = Duration::from_secs(90);

/// Kills the server if the test fails before it exits.
struct Server(Option<Child>);

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

struct Client {
    session: zenoh::Session,
    rx: mpsc::Receiver<(String, String, Value)>,
    _sub: zenoh::pubsub::Subscriber<()>,
    robot: String,
}

impl Client {
    fn connect(port: u16, robot: &str) -> Self {
        let session = bus::open_session(&ZenohOptions {
            connect: vec![format!("tcp/127.0.0.1:{port}")],
            default_listen: false,
            ..Default::default()
        })
        .unwrap();
        let (tx, rx) = mpsc::channel();
        let sub = session
            .declare_subscriber(format!("hexskin/{robot}/teach/motion"))
            .callback(move |s| {
                let bytes = s.payload().to_bytes();
                let v: Value = serde_json::from_slice(&bytes).expect("answers are JSON");
                let _ = tx.send((s.key_expr().to_string(), s.encoding().to_string(), v));
            })
            .wait()
            .unwrap();
        let me = Self {
            session,
            rx,
            _sub: sub,
            robot: robot.into(),
        };
        me.wait_for_server();
        me
    }

    /// Until the server's subscription on the touch key is known here.
    fn wait_for_server(&self) {
        let p = self
            .session
            .declare_publisher(format!("hexskin/{}/teach/touch", self.robot))
            .wait()
            .unwrap();
        let deadline = Instant::now() + PATIENCE;
        while !p.matching_status().wait().unwrap().matching() {
            assert!(Instant::now() < deadline, "the server never subscribed");
            std::thread::sleep(Duration::from_millis(20));
        }
        p.undeclare().wait().unwrap();
    }

    fn send(&self, stream: &str, payload: &[u8]) {
        self.session
            .put(format!("hexskin/{}/teach/{stream}", self.robot), payload)
            .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
            .wait()
            .unwrap();
    }

    /// The next `count` answers.
    fn answers(&self, count: usize) -> Vec<Value> {
        let deadline = Instant::now() + PATIENCE;
        (0..count)
            .map(|i| {
                let left = deadline.saturating_duration_since(Instant::now());
                let (key, enc, v) = self
                    .rx
                    .recv_timeout(left)
                    .unwrap_or_else(|_| panic!("answer {i} of {count} never came"));
                assert_eq!(key, format!("hexskin/{}/teach/motion", self.robot));
                assert_eq!(enc, "application/json");
                v
            })
            .collect()
    }
}

fn serve(port: u16, extra: &[&str]) -> Server {
    let child = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args(["teach", "--serve", "--listen"])
        .arg(format!("tcp/127.0.0.1:{port}"))
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run hexskin");
    Server(Some(child))
}

fn finish(mut server: Server) -> (i32, Value, String) {
    let child = server.0.take().unwrap();
    let deadline = Instant::now() + PATIENCE;
    let mut child = child;
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        assert!(Instant::now() < deadline, "the server did not exit");
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    let summary = serde_json::from_str(stdout.trim()).unwrap_or(Value::Null);
    (
        out.status.code().unwrap_or(-1),
        summary,
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn touches_and_corrections_over_zenoh_come_back_as_guesses_and_motions() {
    let port = free_port();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-teach-zenoh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let examples = dir.join("examples.json");
    let _ = std::fs::remove_file(&examples);
    let server = serve(port, &["--json", "--examples", examples.to_str().unwrap()]);
    let c = Client::connect(port, "vision4g");

    c.send(
        "touch",
        br#"{"time_s": 0.5, "push_ms": {"r_shin/back": 300}}"#,
    );
    let a = c.answers(2);
    assert_eq!(a[0]["n"], 1);
    assert_eq!(
        a[0]["guess"]["modification_rad"]["r_knee"], 0.0,
        "nothing known yet"
    );
    assert_eq!(a[0]["guess"]["considered"], 0);
    assert!(a[1]["motion"]["keyframes"].is_array(), "{}", a[1]);

    c.send("correct", br#"{"joints_rad": {"r_knee": 0.6}}"#);
    let a = c.answers(2);
    assert_eq!(a[0]["n"], 2);
    assert_eq!(a[0]["learned"]["examples"], 1);
    let frames = a[1]["motion"]["keyframes"].as_array().unwrap();
    let at_half = frames
        .iter()
        .find(|k| k["time_s"] == 0.5)
        .expect("the touched instant is a keyframe");
    assert_eq!(at_half["joints_rad"]["r_knee"], 0.6);
    assert!(examples.exists(), "saved after the correction");

    // Bad messages: each gets one error answer naming the stream, and the session goes on.
    for (stream, payload, says) in [
        ("touch", &b"not json {"[..], "not a valid message"),
        (
            "touch",
            &br#"{"time_s": 0.4, "push_ms": {"nose/tip": 200}}"#[..],
            "nose/tip",
        ),
        ("correct", &br#"{"joints_rad": {"tail": 0.1}}"#[..], "tail"),
        ("touch", &[0xff, 0x00, 0xc3][..], "UTF-8"),
        ("banana", &b"{}"[..], "unknown teach stream"),
    ] {
        c.send(stream, payload);
        let a = c.answers(1);
        let e = a[0]["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{stream}: {}", a[0]));
        assert!(
            e.starts_with(&format!("hexskin/vision4g/teach/{stream}: ")),
            "{e}"
        );
        assert!(e.contains(says), "{e}");
        assert!(!e.contains('\n'), "one line: {e}");
    }

    // What was learned still answers: half the push, about half the knee.
    c.send(
        "touch",
        br#"{"time_s": 1.0, "push_ms": {"r_shin/back": 150}}"#,
    );
    let a = c.answers(2);
    assert_eq!(a[0]["n"], 8);
    let half = a[0]["guess"]["modification_rad"]["r_knee"]
        .as_f64()
        .unwrap();
    assert!((half - 0.3).abs() < 0.05, "{half}");

    c.send("stop", b"{}");
    let a = c.answers(1);
    assert_eq!(a[0]["done"]["touches"], 2, "{}", a[0]);
    assert_eq!(a[0]["done"]["corrections"], 1);
    let (code, summary, err) = finish(server);
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary["done"]["messages"], 9, "{summary}");
    assert_eq!(summary["done"]["errors"], 5);
    assert!(err.contains("serving on tcp/127.0.0.1:"), "{err}");
    c.session.close().wait().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn max_messages_ends_the_session_with_a_summary() {
    let port = free_port();
    let server = serve(
        port,
        &["--json", "--bus-robot", "kid", "--max-messages", "1"],
    );
    let c = Client::connect(port, "kid");
    c.send(
        "touch",
        br#"{"time_s": 0.2, "push_ms": {"head/front": 100}}"#,
    );
    let a = c.answers(3);
    assert!(a[0].get("guess").is_some(), "{}", a[0]);
    assert!(a[1].get("motion").is_some());
    assert_eq!(a[2]["done"]["touches"], 1);
    let (code, summary, err) = finish(server);
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary["done"]["messages"], 1);
    c.session.close().wait().unwrap();
}

#[test]
fn serve_refuses_a_non_loopback_endpoint() {
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
        .args(["teach", "--serve", "--listen", "tcp/192.0.2.1:7447"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("not a loopback address"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
