//! What a new user runs into (issue: "every flag and every file field honoured or refused"): a
//! closed stdout ends the program quietly, a port in use is bad input naming it, oversized or
//! unsupported requests are refused with one line before anything is allocated or run.

use std::process::{Command, Stdio};

fn hexskin() -> Command {
    tests::hexskin!()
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

/// Sizes and durations beyond the bounds are refused in one line before anything is allocated
/// (these aborted on allocation, exit 134, or ran for hours).
#[test]
fn oversized_skins_and_runs_are_refused_before_they_start() {
    for args in [
        vec!["topology", "--cells", "99999999999"],
        vec!["topology", "--rows", "100000", "--cols", "100000"],
        vec![
            "run",
            "scenarios/configs/hrp2_touch.toml",
            "--duration",
            "1e12",
        ],
        // counts: an OOM kill (exit 137) and runs without end before
        vec!["localize", "--touches", "99999999999"],
        vec!["recognize", "--demo", "--symbols", "99999999999"],
        vec!["recognize", "--evaluate", "99999999999"],
        vec!["train", "--epochs", "99999999999"],
        vec!["teach", "--simulate", "--touches", "99999999999"],
    ] {
        let (code, err) = refused(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("at most") || err.contains("in (0,"),
            "{args:?}: {err}"
        );
    }
}

/// The recognition flags of issue 19 refuse a bad value in one line, before any work.
#[test]
fn bad_writer_sets_curves_and_shapes_are_refused() {
    for (args, want) in [
        (
            vec!["recognize", "--evaluate", "1", "--set", "nobody"],
            "unknown writer set",
        ),
        (
            vec!["recognize", "--evaluate", "1", "--curve", "99999999"],
            "at most",
        ),
        (vec!["train", "--arch", "{not json"], "--arch"),
        (
            vec![
                "train",
                "--arch",
                r#"{"n_theta":8,"theta_support":9,"lift_kernel":5,"lift_channels":8,"group_layers":[[12,3]],"classes":19}"#,
            ],
            "theta_support",
        ),
    ] {
        let (code, err) = refused(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

/// A scenario file's network fields follow the rules the command line does: a negative or huge
/// rate is a FILE:LINE error, not a quietly different run.
#[test]
fn a_scenario_file_with_a_bad_rate_is_refused_with_its_line() {
    let dir = std::env::temp_dir().join(format!("hexskin-rate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/configs/hrp2_touch.toml"
    ))
    .unwrap();
    for (field, value) in [
        ("rate_hz", "-250.0"),
        ("rate_hz", "1e6"),
        ("accel_rate_hz", "100000.0"),
    ] {
        let text = src.replace(
            "[network.stream]",
            &format!("[network.stream]\n{field} = {value}"),
        );
        assert_ne!(text, src, "the scenario has a [network.stream] table");
        // a key given twice is a TOML error of its own: keep only the first
        let mut seen = false;
        let text: String = text
            .lines()
            .filter(|l| {
                let dup = l.trim_start().starts_with(&format!("{field} ="));
                let keep = !(dup && seen);
                seen |= dup;
                keep
            })
            .map(|l| format!("{l}\n"))
            .collect();
        let file = dir.join("bad_rate.toml");
        std::fs::write(&file, &text).unwrap();
        let (code, err) = refused(&["run", file.to_str().unwrap(), "--duration", "0.05"]);
        assert_eq!(code, 2, "{field} = {value}: {err}");
        assert!(err.contains(&format!("network.stream.{field}")), "{err}");
        assert!(err.contains("bad_rate.toml:"), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--time-scale` paces the live runtime only, in (0, 1]: anything else is one line, exit 2.
#[test]
fn a_bad_time_scale_is_refused() {
    for (flags, want) in [
        (
            vec!["--runtime", "actors", "--time-scale", "0"],
            "--time-scale 0",
        ),
        (
            vec!["--runtime", "actors", "--time-scale", "2"],
            "--time-scale 2",
        ),
        (
            vec!["--runtime", "actors", "--time-scale", "NaN"],
            "--time-scale NaN",
        ),
        (vec!["--time-scale", "0.5"], "--runtime actors"),
    ] {
        let mut args = vec!["topology", "--cells", "20"];
        args.extend(flags);
        let (code, err) = refused(&args);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(want), "{want}: {err}");
    }
}

/// Patches without an interface: `organized` is false and the report says how many cells the
/// host can reach.
#[test]
fn a_skin_with_unreachable_patches_is_not_organized() {
    let out = tests::succeeded(
        hexskin()
            .args([
                "--json",
                "topology",
                "--cells",
                "1000",
                "--interfaces",
                "13",
                "--duration",
                "0.05",
            ])
            .output()
            .unwrap(),
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let unreachable = r["unreachable_cells"].as_u64().unwrap();
    assert!(unreachable > 0, "{r}");
    assert_eq!(
        r["reachable_cells"].as_u64().unwrap() + unreachable,
        1000,
        "{r}"
    );
    assert_eq!(r["organized"], false, "{r}");
}

/// `localize`'s intrinsic sensors and touches: an unknown layout, a joint listed twice, a
/// model-error profile that does not exist, a touches file with a point off every link — each a
/// one-line error, exit 2.
#[test]
fn localize_refuses_bad_sensors_profiles_and_touches() {
    let dir = std::env::temp_dir().join(format!("hexskin-localize-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let off = dir.join("off.json");
    std::fs::write(
        &off,
        r#"[{"link": "sara/link3", "p": [3.0, 3.0, 3.0], "f": [1, 0, 0], "t0": 0.4, "duration_s": 0.5}]"#,
    )
    .unwrap();
    let off = off.to_str().unwrap();
    let cfg = dir.join("intrinsic.toml");
    std::fs::write(
        &cfg,
        "[intrinsic]\nmodel_error = \"typical\"\nsensors = \"sarah\"\n",
    )
    .unwrap();
    let cfg = cfg.to_str().unwrap();
    let at_line = format!("{cfg}:3: intrinsic.sensors");
    for (args, want) in [
        (vec!["localize", "--config", cfg], at_line.as_str()),
        (
            vec!["localize", "--sensors", "sarah"],
            "is not a sensor layout",
        ),
        (vec!["localize", "--sensors", "2,4,2"], "listed twice"),
        (vec!["localize", "--model-error", "awful"], "does not exist"),
        (
            vec!["localize", "--touches-file", off],
            "from the link's surface",
        ),
    ] {
        let (code, err) = refused(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
