//! A skin in several processes (docs/NETWORK.md, "Shards"): `hexskin run FILE --shards 3` and
//! three `hexskin shard` processes on loopback give the run of one process, byte for byte in
//! the recording; a shard of another run is refused; a second coordinator is refused; garbage
//! on the shard keys is counted and ignored; a shard that dies ends the run cleanly, naming its
//! patches, with the recording intact.

use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use tests::{finish, free_port, succeeded};
use zenoh::Wait;

const SCENE: &str = "scenarios/configs/hrp2_touch.toml";

fn hexskin() -> Command {
    tests::hexskin!()
}

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

fn spawn(args: &[&str]) -> Child {
    hexskin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("hexskin runs")
}

/// `hexskin run SCENE --shards n` on `port` (the coordinator).
fn coordinator(port: u16, n: usize, extra: &[&str]) -> Child {
    let n = n.to_string();
    let ep = endpoint(port);
    let mut args = vec!["run", SCENE, "--shards", &n, "--listen", &ep, "--json"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--shard-timeout", "60"]);
    spawn(&args)
}

/// `hexskin shard --scenario SCENE --shard k/n` connecting to `port`.
fn shard(port: u16, k: usize, n: usize, extra: &[&str]) -> Child {
    let share = format!("{k}/{n}");
    let ep = endpoint(port);
    let mut args = vec![
        "shard",
        "--scenario",
        SCENE,
        "--shard",
        &share,
        "--connect",
        &ep,
        "--json",
    ];
    args.extend_from_slice(extra);
    spawn(&args)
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

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

const LIMIT: Duration = Duration::from_secs(240);

#[test]
fn three_shards_on_loopback_give_the_run_of_one_process() {
    let dir = std::env::temp_dir().join(format!("hexskin-shards-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (one_mcap, three_mcap) = (dir.join("one.mcap"), dir.join("three.mcap"));
    let one = succeeded(
        hexskin()
            .args(["run", SCENE, "--duration", "0.12", "--json", "--record"])
            .arg(&one_mcap)
            .output()
            .unwrap(),
    );
    let port = free_port();
    let rec = three_mcap.to_string_lossy().into_owned();
    let c = coordinator(port, 3, &["--duration", "0.12", "--record", &rec]);
    let shards: Vec<Child> = (1..=3).map(|k| shard(port, k, 3, &[])).collect();
    let three = finish(c, LIMIT);
    let shard_out: Vec<Output> = shards.into_iter().map(|s| finish(s, LIMIT)).collect();
    assert!(three.status.success(), "{}", stderr(&three));
    let (a, b) = (json_of(&one), json_of(&three));
    assert_eq!(a["organized"], true, "{a}");
    assert!(a["received"]["samples"].as_u64() > Some(100), "{a}");
    for key in [
        "organized",
        "received",
        "observations",
        "per_cell",
        "traffic",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    assert_eq!(b["shards"]["count"], 3);
    assert_eq!(b["shards"]["garbage"], 0);
    let mut cells = 0;
    for s in &shard_out {
        assert!(s.status.success(), "{}", stderr(s));
        let r = json_of(s);
        assert!(r["windows"].as_u64() > Some(0), "{r}");
        assert!(r["stimuli_fetched"].as_u64() > Some(0), "{r}");
        cells += r["cells"].as_u64().unwrap();
    }
    assert_eq!(Some(cells), a["cells"].as_u64());
    let (x, y) = (
        std::fs::read(&one_mcap).unwrap(),
        std::fs::read(&three_mcap).unwrap(),
    );
    assert!(x.len() > 1000);
    assert!(x == y, "the recordings differ");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Raw bytes on a shard key, from a session of the test's own.
fn put_garbage(port: u16) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("scouting/gossip/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{}\"]", endpoint(port)))
        .unwrap();
    let s = zenoh::open(c).wait().unwrap();
    for key in ["up/1", "up/9", "up/x"] {
        let p = s
            .declare_publisher(format!("hexskin/hrp2_touch/shards/{key}"))
            .wait()
            .unwrap();
        // until the coordinator's subscription is known here (else the put goes nowhere)
        let t0 = Instant::now();
        while !p.matching_status().wait().unwrap().matching() {
            assert!(t0.elapsed() < Duration::from_secs(30), "no coordinator");
            std::thread::sleep(Duration::from_millis(10));
        }
        p.put(vec![0xff, 0x00, 0x13, 0x37]).wait().unwrap();
    }
    s
}

#[test]
fn another_runs_shard_is_refused_garbage_is_counted_and_the_right_shard_runs() {
    let port = free_port();
    let c = coordinator(port, 1, &["--duration", "0.05"]);
    // a different seed is a different run
    let wrong = finish(shard(port, 1, 1, &["--seed", "2"]), LIMIT);
    assert_eq!(wrong.status.code(), Some(2), "{}", stderr(&wrong));
    assert!(stderr(&wrong).contains("refused"), "{}", stderr(&wrong));
    assert_eq!(stderr(&wrong).lines().count(), 1, "{}", stderr(&wrong));
    // so is a different shard count
    let count = finish(shard(port, 1, 2, &[]), LIMIT);
    assert_eq!(count.status.code(), Some(2), "{}", stderr(&count));
    let noise = put_garbage(port);
    let right = finish(shard(port, 1, 1, &[]), LIMIT);
    assert!(right.status.success(), "{}", stderr(&right));
    let out = finish(c, LIMIT);
    drop(noise);
    assert!(out.status.success(), "{}", stderr(&out));
    let r = json_of(&out);
    assert_eq!(r["shards"]["refused"], 2, "{r}");
    assert!(r["shards"]["garbage"].as_u64() >= Some(3), "{r}");
    assert_eq!(r["organized"], true, "{r}");
}

#[test]
fn a_second_coordinator_on_the_same_keys_is_refused() {
    let (p1, p2) = (free_port(), free_port());
    let first = coordinator(p1, 1, &["--duration", "0.05"]);
    // the second listens elsewhere but joins the first's zenoh network
    let ep = endpoint(p1);
    let second = finish(coordinator(p2, 1, &["--connect", &ep]), LIMIT);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(
        stderr(&second).contains("another coordinator"),
        "{}",
        stderr(&second)
    );
    // the first still runs with its shard
    let s = finish(shard(p1, 1, 1, &[]), LIMIT);
    assert!(s.status.success(), "{}", stderr(&s));
    assert!(finish(first, LIMIT).status.success());
}

#[test]
fn a_shard_that_dies_ends_the_run_naming_its_patches_with_the_recording_intact() {
    let dir = std::env::temp_dir().join(format!("hexskin-shard-dies-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("run.mcap").to_string_lossy().into_owned();
    let port = free_port();
    let c = coordinator(port, 3, &["--duration", "5", "--record", &rec]);
    let s1 = shard(port, 1, 3, &[]);
    let s2 = shard(port, 2, 3, &["--crash-after-windows", "1500"]);
    let s3 = shard(port, 3, 3, &[]);
    let out = finish(c, LIMIT);
    let dead = finish(s2, LIMIT);
    assert_eq!(dead.status.code(), Some(3), "{}", stderr(&dead));
    let msg = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{msg}");
    assert!(msg.contains("shard 2/3 (patches "), "{msg}");
    assert!(msg.contains("the recording up to then is kept"), "{msg}");
    assert_eq!(msg.lines().count(), 1, "{msg}");
    // the others see the coordinator go, and say so
    for s in [s1, s3] {
        let o = finish(s, LIMIT);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("coordinator"), "{}", stderr(&o));
    }
    let bytes = std::fs::read(&rec).unwrap();
    let mut n = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        m.unwrap();
        n += 1;
    }
    assert!(n > 10, "{n} messages");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_shard_flags_are_one_line_errors() {
    let cases: &[(&[&str], &str)] = &[
        (&["shard", "--scenario", SCENE, "--shard", "0/3"], "K/N"),
        (&["shard", "--scenario", SCENE, "--shard", "4/3"], "K/N"),
        (&["shard", "--scenario", SCENE, "--shard", "two"], "K/N"),
        (
            &[
                "shard",
                "--scenario",
                SCENE,
                "--shard",
                "1/3",
                "--timeout=-1",
            ],
            "--timeout",
        ),
        (
            &["shard", "--scenario", SCENE, "--shard", "1/40"],
            "part(s)",
        ),
        (&["run", SCENE, "--shards", "0"], "--shards 0"),
        (&["run", SCENE, "--shards", "40"], "part(s)"),
        (
            &[
                "run",
                SCENE,
                "--shards",
                "2",
                "--listen",
                "tcp/10.1.2.3:7447",
            ],
            "loopback",
        ),
        (
            &[
                "topology",
                "scenarios/configs/faults_204.toml",
                "--shards",
                "2",
            ],
            "faults",
        ),
    ];
    for (args, says) in cases {
        let out = hexskin().args(*args).output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
