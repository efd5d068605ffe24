//! What a new user runs into (issue: "every flag and every file field honoured or refused"): a
//! closed stdout ends the program quietly, a port in use is bad input naming it, oversized or
//! unsupported requests are refused with one line before anything is allocated or run.

use std::process::{Command, Stdio};

fn hexskin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

/// One line on stderr, the exit code.
fn refused(args: &[&str]) -> (i32, String) {
    let out = hexskin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    (out.status.code().unwrap_or(-1), err)
}

/// `hexskin … | head -c 10`: the reader is gone before hexskin writes its report; hexskin ends
/// quietly, exit 0, no panic (a `println!` panicked on the broken pipe: exit 101).
#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    let mut child = hexskin()
        .args(["--json", "teach", "--simulate"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // close the read end at once: the report, written at the end, meets a broken pipe
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(0), "{err}");
}

#[test]
fn a_port_in_use_is_bad_input_naming_it() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let ep = format!("tcp/127.0.0.1:{}", taken.local_addr().unwrap().port());
    let (code, err) = refused(&[
        "run",
        "scenarios/configs/hrp2_touch.toml",
        "--duration",
        "0.05",
        "--zenoh",
        "--listen",
        &ep,
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(&ep) && err.contains("already in use"), "{err}");
    assert!(!err.contains(".rs:"), "a source path in the message: {err}");
}
