//! `hexskin teach --web`: a person's session in a real browser (issue 24). The server runs on a
//! free loopback port with an examples file; `tests/web/teach_browser.mjs` drives Debian's
//! Chromium through playwright-core (touch one face, correct, touch two faces, accept, bad
//! messages, reload). Then: a second server on the same file is refused; SIGTERM ends the first
//! cleanly; the log replays to the same examples file byte for byte; a restarted server
//! continues.
//!
//! Needs `/usr/bin/chromium` and `tests/web/node_modules` (`scripts/test.sh` installs both). When
//! they are missing the test says so and passes, unless `HEXSKIN_BROWSER_TESTS=require` (set by
//! `scripts/test.sh`), which makes a missing browser a failure.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use serde_json::Value;
use tests::{hexskin, workspace};

/// Generous: only there so that a broken test fails instead of hanging.
const PATIENCE: Duration = Duration::from_secs(120);

/// Kills the server if the test fails before it exits.
struct Server {
    child: Option<Child>,
    url: String,
    stderr: mpsc::Receiver<String>,
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn start(examples: &Path) -> Server {
    let mut child = hexskin!()
        .args(["teach", "--web", "127.0.0.1:0", "--examples"])
        .arg(examples)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel();
    let err = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let line = rx
        .recv_timeout(PATIENCE)
        .expect("the server says where it is");
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://127.0.0.1:"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();
    Server {
        child: Some(child),
        url,
        stderr: rx,
    }
}

/// SIGTERM, then the exit code, stdout and the rest of stderr.
fn stop(mut s: Server) -> (i32, String, String) {
    let child = s.child.take().unwrap();
    let ok = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let out = child.wait_with_output().unwrap();
    let rest: Vec<String> = s.stderr.try_iter().collect();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        rest.join("\n"),
    )
}

fn browser_ready(web: &Path) -> bool {
    let ok = Path::new("/usr/bin/chromium").exists()
        && web.join("node_modules/playwright-core").exists();
    if !ok && std::env::var("HEXSKIN_BROWSER_TESTS").as_deref() == Ok("require") {
        panic!(
            "the browser test needs /usr/bin/chromium and tests/web/node_modules: run scripts/test.sh"
        );
    }
    if !ok {
        eprintln!(
            "teach_web: skipped (no /usr/bin/chromium or tests/web/node_modules; scripts/test.sh installs them)"
        );
    }
    ok
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hexskin-web-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_person_teaches_in_the_browser_and_the_log_replays_it() {
    let web = workspace().join("tests/web");
    if !browser_ready(&web) {
        return;
    }
    let dir = tmp("session");
    let examples = dir.join("taught.json");
    let server = start(&examples);

    let out = Command::new("node")
        .arg(web.join("teach_browser.mjs"))
        .arg(&server.url)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "browser: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seen: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(seen["session"], seen["session_after_reload"]);

    // What the person taught is on disk: one example, the 300 ms push and the bent knee.
    let set: Value = serde_json::from_str(&std::fs::read_to_string(&examples).unwrap()).unwrap();
    let ex = set["examples"].as_array().unwrap();
    assert_eq!(ex.len(), 1, "{set}");
    let sensors = set["sensors"].as_array().unwrap();
    let face = sensors.iter().position(|s| s == "r_shin/front").unwrap();
    let pushed: Vec<f64> = ex[0]["touch"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(pushed[face], 300.0);
    assert_eq!(pushed.iter().filter(|&&ms| ms > 0.0).count(), 1);
    let joints = set["joints"].as_array().unwrap();
    let knee = joints.iter().position(|j| j == "r_knee").unwrap();
    let m = ex[0]["modification_rad"][knee].as_f64().unwrap();
    assert!((m - 0.6).abs() < 1e-9, "knee modification {m}");

    // A second server on the same examples file is refused, with the reason.
    let second = hexskin!()
        .args(["teach", "--web", "127.0.0.1:0", "--examples"])
        .arg(&examples)
        .output()
        .unwrap();
    assert_eq!(second.status.code(), Some(2));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(err.contains("in use by another"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");

    // SIGTERM ends the server cleanly; the bad messages were reported on stderr.
    let (code, stdout, stderr) = stop(server);
    assert_eq!(code, 0, "{stderr}");
    let summary: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(summary["done"]["examples"], 1);
    assert_eq!(summary["done"]["touches"], 2);
    // four bad messages of the first page, the second page's accept without a touch
    assert_eq!(summary["done"]["errors"], 5, "{stderr}");
    assert!(stderr.contains("nose/tip"), "{stderr}");
    let other = seen["other_session"].as_str().unwrap();
    assert!(
        stderr.contains(&format!("session {other}: no touch to accept")),
        "{stderr}"
    );

    // The log replays to the same file, byte for byte.
    let log = dir.join("taught.json.log");
    let replayed = dir.join("replayed.json");
    let out = tests::succeeded(
        hexskin!()
            .args(["teach", "--replay"])
            .arg(&log)
            .arg("--examples")
            .arg(&replayed)
            .output()
            .unwrap(),
    );
    assert_eq!(
        std::fs::read(&replayed).unwrap(),
        std::fs::read(&examples).unwrap()
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["done"]["corrections"], 1);

    // A restarted server continues from the log (the same sessions, nothing lost).
    let again = start(&examples);
    let (code, stdout, stderr) = stop(again);
    assert_eq!(code, 0, "{stderr}");
    let summary: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(summary["done"]["touches"], 2, "{summary}");
    assert_eq!(
        summary["done"]["sessions"],
        serde_json::json!([seen["session"]])
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_web_flags_and_a_foreign_log_are_one_line_errors() {
    let dir = tmp("bad");
    let run = |args: &[&str]| {
        let out = hexskin!().args(args).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run(&["teach", "--web", "0.0.0.0:8080"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("not a loopback address"), "{err}");
    let (code, err) = run(&["teach", "--web", "localhost"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("not an address and port"), "{err}");

    // A server without a browser: it starts a log, and SIGTERM ends it cleanly.
    let examples = dir.join("taught.json");
    let log = dir.join("taught.json.log");
    let (code, _, stderr) = stop(start(&examples));
    assert_eq!(code, 0, "{stderr}");
    assert!(
        std::fs::read_to_string(&log)
            .unwrap()
            .starts_with("{\"start\"")
    );
    // An examples file that does not hold what its log gives is refused, and neither is changed.
    let foreign = "{\"not\": \"these examples\"}";
    std::fs::write(&examples, foreign).unwrap();
    let log_before = std::fs::read(&log).unwrap();
    let (code, err) = run(&[
        "teach",
        "--web",
        "127.0.0.1:0",
        "--examples",
        examples.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("does not hold the examples its log"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(std::fs::read_to_string(&examples).unwrap(), foreign);
    assert_eq!(std::fs::read(&log).unwrap(), log_before);
    // A log that is not one: the line is named.
    let bad = dir.join("bad.log");
    std::fs::write(&bad, "{\"start\": {\"motion\": \"still\"}}\n").unwrap();
    let (code, err) = run(&["teach", "--replay", bad.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("bad.log:line 1"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    std::fs::write(
        &bad,
        "{\"step\": {\"session\": \"a\", \"command\": {\"accept\": {}}}}\n",
    )
    .unwrap();
    let (code, err) = run(&["teach", "--replay", bad.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("line 1: a step before the start line"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
