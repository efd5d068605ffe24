//! `hexskin grasp` end to end (issue 5): shipped object scenarios through the co-simulation, and
//! bad input. Each run first explores the sensory-motor map (about 133 s simulated), so the runs
//! are few.

use std::path::{Path, PathBuf};
use std::process::Command;

fn hexskin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
}

/// A shipped object scenario, run from a folder that is not the source tree: the binary finds its
/// shipped scenarios wherever it is started.
fn grasp(object: &str) -> serde_json::Value {
    grasp_with(object, &[])
}

/// [`grasp`] with more flags (e.g. `--extras all`).
fn grasp_with(object: &str, flags: &[&str]) -> serde_json::Value {
    let out = hexskin()
        .current_dir(std::env::temp_dir())
        .args(["grasp", "--object", object, "--json", "--seed", "1"])
        .args(flags)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{object}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A scene of `scenarios/configs/grasp/tuned/`: the first wave's object estimates, changed until
/// the grasp passed — regression scenes of the controller's behaviour, not results.
fn tuned(name: &str) -> String {
    tests::workspace()
        .join(format!("scenarios/configs/grasp/tuned/{name}.toml"))
        .display()
        .to_string()
}

fn states(r: &serde_json::Value) -> Vec<String> {
    r["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["state"].as_str().unwrap().to_string())
        .collect()
}

/// No contact force above the damage bound: on the cells, and on any link (cells and bare,
/// cell-less spots together, ground truth).
fn damage_ok(r: &serde_json::Value) {
    let bound = r["damage_bound_n"].as_f64().unwrap();
    let cell = r["max_cell_force_n"].as_f64().unwrap();
    assert!(
        cell <= bound,
        "largest cell force {cell} N above the bound {bound} N"
    );
    let link = r["max_link_force_n"].as_f64().unwrap();
    assert!(
        link <= bound,
        "largest link contact force {link} N above the bound {bound} N"
    );
    assert_eq!(r["cell_damage_ok"], true);
    assert_eq!(r["link_damage_ok"], true);
    assert_eq!(r["damage_ok"], true);
}

/// A post under the right wrist: on the paper's terms the wrist cover's own cells cancel the
/// grasp (001 §6.5's mechanism); with our joint torque the unfelt contact cancels it first, under
/// the damage bound. (On the paper's terms the hand's bare spots press the post harder than the
/// bound before the cover's cells feel it: docs/GRASP.md.)
#[test]
fn grasp_wrist_touch_cancels() {
    let paper = grasp("wrist-touch");
    assert_eq!(paper["outcome"], "cancelled", "{paper}");
    assert_eq!(paper["reason_code"], "nca_force", "{paper}");
    assert_eq!(paper["extras"], serde_json::json!([]), "{paper}");
    let r = grasp_with("wrist-touch", &["--extras", "all"]);
    assert_eq!(r["outcome"], "cancelled", "{r}");
    assert!(r["reason"].as_str().unwrap().contains("non-contact"), "{r}");
    assert_eq!(r["reason_code"], "extra_joint_torque", "{r}");
    let s = states(&r);
    assert_eq!(s.last().unwrap(), "cancelled");
    assert!(s.contains(&"approach".to_string()), "{s:?}");
    damage_ok(&r);
}

#[test]
fn grasp_pain_push_goes_safe_and_keeps_moving() {
    let r = grasp("pain-push");
    assert_eq!(r["outcome"], "safe", "{r}");
    assert_eq!(r["reason"], "pain");
    // never a hard stop: while the push lasts the arms keep evading
    let slowest = r["safe_min_speed_rad_s"].as_f64().unwrap();
    assert!(
        slowest > 0.01,
        "slowest commanded speed in safe {slowest} rad/s"
    );
    assert!(r["safe_path_rad"].as_f64().unwrap() > 0.05, "{r}");
    damage_ok(&r);
}

#[test]
fn grasp_computer_box_is_held() {
    let r = grasp(&tuned("computer-box"));
    assert_eq!(r["outcome"], "held", "{r}");
    let s = states(&r);
    for want in ["contact", "load", "pull", "hold"] {
        assert!(s.contains(&want.to_string()), "{want} missing in {s:?}");
    }
    assert!(r["time_to_hold_s"].as_f64().is_some(), "{r}");
    // pulled to the chest, not pushed away
    assert!(r["object_displacement_m"].as_f64().unwrap() > 0.01, "{r}");
    damage_ok(&r);
}

/// The skin cannot see the bare forearm spots that meet the person first in the hug; the external
/// joint torque can. With it the grasp is cancelled as a contact on a non-contact area and no
/// contact carries more than the damage bound; the same run with the joint-torque path switched
/// off (no admittance, thresholds out of reach) keeps pressing with the bare spots and exceeds the
/// bound on a link.
#[test]
fn grasp_joint_torque_keeps_bare_link_forces_under_the_bound() {
    let r = grasp(&tuned("human"));
    assert_eq!(r["outcome"], "cancelled", "{r}");
    assert!(
        r["reason"].as_str().unwrap().contains("joint torque"),
        "{r}"
    );
    damage_ok(&r);

    let p = edited_from(
        "tuned/human.toml",
        "notorque",
        |t| t,
        |m| {
            let off = m
                .replace("gain_rad_s_per_nm = 0.05", "gain_rad_s_per_nm = 0.0")
                .replace("torque_nm = 2.0", "torque_nm = 1000.0")
                .replace("torque_nm = 8.0", "torque_nm = 1000.0");
            assert_ne!(off, m);
            off
        },
    );
    let out = tests::succeeded(
        hexskin()
            .args([
                "grasp",
                "--object",
                p.to_str().unwrap(),
                "--json",
                "--seed",
                "1",
            ])
            .output()
            .unwrap(),
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bound = r["damage_bound_n"].as_f64().unwrap();
    assert!(r["max_link_force_n"].as_f64().unwrap() > bound, "{r}");
    assert_eq!(r["link_damage_ok"], false, "{r}");
    assert_eq!(r["damage_ok"], false, "{r}");
}

#[test]
fn grasp_sponge_rock_is_held() {
    let r = grasp(&tuned("sponge-rock"));
    assert_eq!(r["outcome"], "held", "{r}");
    assert!(r["time_to_hold_s"].as_f64().is_some(), "{r}");
    damage_ok(&r);
}

#[test]
fn grasp_no_object_cancels() {
    let r = grasp("none");
    assert_eq!(r["outcome"], "cancelled", "{r}");
    assert_eq!(r["reason"], "no object between the arms", "{r}");
    damage_ok(&r);
}

/// A scenario copied from a shipped one with `edit` applied, in a temporary directory next to a
/// copy of the machine file.
fn edited(
    name: &str,
    edit: impl Fn(String) -> String,
    machine_edit: impl Fn(String) -> String,
) -> PathBuf {
    edited_from("tuned/computer-box.toml", name, edit, machine_edit)
}

fn edited_from(
    source: &str,
    name: &str,
    edit: impl Fn(String) -> String,
    machine_edit: impl Fn(String) -> String,
) -> PathBuf {
    let src =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios")).join("configs/grasp");
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-grasp-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(src.join(source)).unwrap().replace(
        "machine = \"../machine.toml\"",
        "machine = \"machine.toml\"",
    );
    std::fs::write(dir.join("s.toml"), edit(text)).unwrap();
    let m = std::fs::read_to_string(src.join("machine.toml")).unwrap();
    std::fs::write(dir.join("machine.toml"), machine_edit(m)).unwrap();
    dir.join("s.toml")
}

fn bad(path: &std::path::Path, want: &[&str]) {
    let out = hexskin()
        .args(["grasp", "--object", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for w in want {
        assert!(err.contains(w), "missing {w:?} in {err}");
    }
}

#[test]
fn grasp_area_naming_no_cells_is_an_error() {
    let p = edited(
        "empty",
        |t| t.replace("links = [\"torso\"]", "links = [\"r_shoulder_roll_link\"]"),
        |m| m,
    );
    bad(&p, &["s.toml:", "grasp.areas[3]", "names no cells"]);
}

#[test]
fn grasp_area_naming_a_cell_the_skin_lacks_is_an_error() {
    let p = edited(
        "nocell",
        |t| t.replace("links = [\"torso\"]", "cells = [999]"),
        |m| m,
    );
    bad(
        &p,
        &[
            "s.toml:",
            "grasp.areas[3].cells",
            "cell 999 is not in the skin calibration",
        ],
    );
}

#[test]
fn grasp_overlapping_areas_are_an_error() {
    let p = edited(
        "overlap",
        |t| t.replace("links = [\"torso\"]", "links = [\"torso\", \"r_forearm\"]"),
        |m| m,
    );
    bad(&p, &["s.toml:", "grasp.areas[3]", "in both touch areas"]);
}

#[test]
fn grasp_machine_with_unknown_state_is_an_error() {
    let p = edited(
        "unknown",
        |t| t,
        |m| m.replacen("to = \"approach\"", "to = \"aproach\"", 1),
    );
    bad(&p, &["machine.toml:", "unknown state \"aproach\""]);
}

/// `--poses`: each pose of a key poses file (`hexskin teach-poses --out`'s format) needs one
/// number per DoF; anything else is one line naming the file (and line and pose), exit 2, before
/// any simulation.
#[test]
fn grasp_bad_poses_file_is_an_error() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hexskin-grasp-poses-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |text: &str| {
        let f = dir.join("poses.toml");
        std::fs::write(&f, text).unwrap();
        let out = hexskin()
            .args(["grasp", "--object", "none", "--poses"])
            .arg(&f)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{text}");
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        err
    };
    let home = vec!["0.0"; 14].join(", ");
    let err = run(&format!(
        "# taught\n[key_poses]\nhome = [{home}]\nclosed = [0.1, 0.2]\n"
    ));
    for w in ["poses.toml:4:", "key_poses.closed", "2 values", "14 DoFs"] {
        assert!(err.contains(w), "missing {w:?} in {err}");
    }
    let err = run("[poses]\nclosed = [0.1]\n");
    assert!(
        err.contains("poses.toml:1:") && err.contains("key_poses"),
        "{err}"
    );
    let err = run("[key_poses]\nclosed = \"x\"\n");
    assert!(err.contains("poses.toml:2:"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn grasp_unknown_object_is_an_error() {
    let out = hexskin()
        .args(["grasp", "--object", "teapot"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("teapot"));
}

/// `HEXSKIN_DATA` names where the shipped scenarios are: a folder without them is a one-line
/// error naming the file it looked for.
#[test]
fn grasp_shipped_scenarios_come_from_hexskin_data() {
    let out = hexskin()
        .env("HEXSKIN_DATA", "/nonexistent-hexskin-data")
        .args(["grasp", "--object", "none"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("/nonexistent-hexskin-data/configs/grasp/none.toml"),
        "{err}"
    );
}

/// An installed binary needs no source tree: `hexskin scenarios --extract DIR` writes the
/// embedded scenarios, and `grasp --object none` runs on that copy from any folder, with the
/// outcome the shipped file expects (`expect`; the in-tree run of the same file is
/// `grasp_no_object_cancels`). A second extraction to the same folder is refused.
#[test]
fn grasp_runs_on_an_extracted_copy_from_any_folder() {
    let dir = std::env::temp_dir().join(format!("hexskin-data-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = hexskin()
        .current_dir(&dir)
        .args(["--json", "scenarios", "--extract", "."])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["files"].as_u64().unwrap() >= 20, "{v}");
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/configs"));
    for rel in ["grasp/none.toml", "grasp/machine.toml", "hrp2_touch.toml"] {
        assert_eq!(
            std::fs::read(dir.join("configs").join(rel)).unwrap(),
            std::fs::read(src.join(rel)).unwrap(),
            "{rel}"
        );
    }
    let again = hexskin()
        .current_dir(&dir)
        .args(["scenarios", "--extract", "."])
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    let out = hexskin()
        .current_dir(&dir)
        .env("HEXSKIN_DATA", &dir)
        .args(["--json", "grasp", "--object", "none"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let shipped: toml::Table =
        toml::from_str(&std::fs::read_to_string(src.join("grasp/none.toml")).unwrap()).unwrap();
    assert_eq!(
        v["outcome"].as_str(),
        shipped["grasp"]["expect"].as_str(),
        "{v}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A calibration file that cannot be right is a one-line error naming its file, line and field:
/// a duplicated cell ID, a NaN position, a cell ID the skin does not have.
#[test]
fn grasp_bad_calibration_file_is_an_error() {
    let dir = std::env::temp_dir().join(format!("hexskin-badcal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.toml");
    tests::succeeded(
        hexskin()
            .arg("calibrate")
            .arg(
                Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios"))
                    .join("configs/grasp/none.toml"),
            )
            .arg("--out")
            .arg(&good)
            .output()
            .unwrap(),
    );
    let text = std::fs::read_to_string(&good).unwrap();
    let cases = [
        (
            "dup.toml",
            text.replacen("id = 2\n", "id = 1\n", 1),
            "cell ID 1 is listed twice",
        ),
        (
            "nan.toml",
            text.replacen("position_m = [", "position_m = [nan, ", 1)
                .replacen("[nan, ", "[nan, 0.0, 0.0] # ", 1),
            "position_m: not finite",
        ),
        (
            "extra.toml",
            text.replacen("id = 74\n", "id = 999\n", 1),
            "cell ID 999 is not a cell of this skin",
        ),
    ];
    for (name, body, want) in cases {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        let args = ["--object", "none", "--calibration"].map(std::ffi::OsStr::new);
        let err = refused_naming(&[&args[..], &[p.as_os_str()]].concat(), &p);
        assert!(err.contains(want), "{name}: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A folder of its own for a test, emptied first.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexskin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The shipped sponge-rock scenario with its chest and wrist areas named by explored body part
/// (a torso cell, a cell of each hand, their IDs from the skin calibration) instead of by link;
/// its machine path made absolute. Returns the file and the calibration.
fn body_part_scenario(dir: &Path) -> (PathBuf, PathBuf) {
    let cal = dir.join("cal.toml");
    let src = tests::workspace().join("scenarios/configs/grasp/tuned/sponge-rock.toml");
    tests::succeeded(
        hexskin()
            .arg("calibrate")
            .arg(&src)
            .arg("--out")
            .arg(&cal)
            .output()
            .unwrap(),
    );
    let cal_text: toml::Table = toml::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    let first_on = |link: &str| {
        cal_text["cell"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["link"].as_str() == Some(link))
            .map(|c| c["id"].as_integer().unwrap())
            .unwrap()
    };
    let machine = tests::workspace().join("scenarios/configs/grasp/machine.toml");
    let text = std::fs::read_to_string(&src)
        .unwrap()
        .replace(
            "links = [\"torso\"]",
            &format!("body_part_of = [{}]", first_on("torso")),
        )
        .replace(
            "links = [\"r_hand\", \"l_hand\"]",
            &format!(
                "body_part_of = [{}, {}]",
                first_on("r_hand"),
                first_on("l_hand")
            ),
        )
        .replace(
            "machine = \"../machine.toml\"",
            &format!("machine = {:?}", machine.display().to_string()),
        );
    assert!(text.contains("body_part_of"));
    let file = dir.join("sponge-rock-parts.toml");
    std::fs::write(&file, text).unwrap();
    (file, cal)
}

/// What the robot learnt in `hexskin explore --save` carries over: the grasp starts from the
/// explored body file instead of exploring alone (no time spent exploring), its touch areas
/// named by explored body part hold the same cells as the shipped file's link areas (chest 14,
/// wrists 20 on hrp2-upper), and the sponge rock is held. Then bad explored files, each a
/// one-line error naming the file: a bare map (the old `--save`), another robot, an ID the
/// calibration lacks, a body part named by a cell on no part.
#[test]
fn grasp_starts_from_an_explored_body_and_names_areas_by_body_part() {
    let dir = scratch("explored");
    let body = tests::explored_body(hexskin(), &dir);
    let (scenario, cal) = body_part_scenario(&dir);
    let out = tests::succeeded(
        hexskin()
            .args(["grasp", "--json", "--object"])
            .arg(&scenario)
            .arg("--explored")
            .arg(&body)
            .arg("--calibration")
            .arg(&cal)
            .output()
            .unwrap(),
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["outcome"], "held", "{r}");
    assert_eq!(r["explore_time_s"], 0.0, "{r}");
    assert_eq!(r["area_cells"]["chest"], 14, "{r}");
    assert_eq!(r["area_cells"]["wrists"], 20, "{r}");
    damage_ok(&r);

    let text = std::fs::read_to_string(&body).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut other = v.clone();
    other["robot"] = "sara".into();
    let mut foreign = v.clone();
    let ids = foreign["activity"]["cell_ids"].as_array_mut().unwrap();
    *ids.last_mut().unwrap() = 9999.into();
    let bad = [
        ("bare.json", v["map"].to_string(), "bare sensory-motor map"),
        (
            "other.json",
            other.to_string(),
            "robot: the file is of `sara`",
        ),
        (
            "foreign.json",
            foreign.to_string(),
            "cell 9999 is not in the skin calibration",
        ),
    ];
    // `grasp --object SCENARIO --explored BODY`, expected to refuse: its stderr
    let refused = |scenario: &Path, body: &Path| {
        let out = hexskin()
            .args(["grasp", "--object"])
            .arg(scenario)
            .arg("--explored")
            .arg(body)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(2), "{err}");
        err
    };
    for (name, contents, want) in bad {
        let p = dir.join(name);
        std::fs::write(&p, contents).unwrap();
        let err = refused(&scenario, &p);
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(&p.display().to_string()), "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}");
    }
    // a cell on no body part: the areas are checked against the file before anything runs
    let unknown = std::fs::read_to_string(&scenario).unwrap().replacen(
        "body_part_of = [",
        "body_part_of = [9999, ",
        1,
    );
    let p = dir.join("unknown-part.toml");
    std::fs::write(&p, unknown).unwrap();
    let err = refused(&p, &body);
    assert!(err.contains(&format!("{}:", p.display())), "{err}");
    assert!(err.contains("body_part_of"), "{err}");
    assert!(
        err.contains("cell 9999 is on no explored body part"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `grasp` with `args` refused as bad input naming `file`: exit 2, one line; its stderr.
fn refused_naming(args: &[&std::ffi::OsStr], file: &Path) -> String {
    let out = hexskin().arg("grasp").args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(&format!("{}:", file.display())), "{err}");
    err
}

/// The reason codes a report may carry (`control::grasp::ReasonCode`).
const CODES: [&str; 11] = [
    "held",
    "pat",
    "nca_force",
    "object_lost",
    "no_object",
    "pose_reached",
    "timeout",
    "pain",
    "extra_joint_torque",
    "extra_collision",
    "extra_timeout",
];

/// `--trials`: independent runs of a catalogue item, each shifted and turned within the jitter
/// by its own seeded draw; the summary adds up the outcomes. The same seed gives the same trials.
#[test]
fn grasp_trials_report_a_success_rate_with_reason_codes() {
    let run = || {
        let out = tests::succeeded(
            hexskin()
                .args(["grasp", "--object", "sponge-rock", "--trials", "2"])
                .args(["--json", "--seed", "5"])
                .output()
                .unwrap(),
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let r = run();
    assert_eq!(r["object"], "sponge-rock", "{r}");
    assert_eq!(r["trials"], 2);
    let outcomes = r["outcomes"].as_array().unwrap();
    assert_eq!(outcomes.len(), 2);
    let limit = r["damage_force_n"].as_f64().unwrap();
    let mut held = 0;
    for (k, o) in outcomes.iter().enumerate() {
        assert_eq!(o["trial"], k);
        assert_eq!(o["seed"], 5 + k as u64);
        let code = o["reason_code"].as_str().unwrap();
        assert!(CODES.contains(&code), "{o}");
        assert_eq!(o["outcome"] == "held", code == "held", "{o}");
        held += usize::from(code == "held");
        for (i, s) in o["shift_m"].as_array().unwrap().iter().enumerate() {
            let s = s.as_f64().unwrap();
            assert!(s.abs() <= 0.05, "{o}");
            assert_ne!(s, 0.0, "trial {k} axis {i}: no shift drawn");
        }
        assert!(o["yaw_deg"].as_f64().unwrap().abs() <= 15.0, "{o}");
        let f = o["max_object_force_n"].as_f64().unwrap();
        assert_eq!(o["damaged"], f > limit, "{o}");
    }
    assert_eq!(r["held"], held);
    assert_eq!(r["success_rate"].as_f64().unwrap(), held as f64 / 2.0);
    let counted: u64 = r["reason_codes"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(counted, 2, "{r}");
    // the two shifts differ: each trial has its own draw
    assert_ne!(outcomes[0]["shift_m"], outcomes[1]["shift_m"]);
    let again = run();
    assert_eq!(again["outcomes"], r["outcomes"]);
}

/// Each catalogue item once on seed 1, where the catalogue's rule places it, with every option of
/// ours: the report names the item's damage limit and a reason code, no item is damaged, and the
/// sponge rock is held. (On 001's terms, the default, the moving box and the paper lid are damaged
/// on this seed: docs/GRASP.md; the rates over 10 trials are a documented command there.)
#[test]
fn grasp_catalogue_items_with_our_extras_are_not_damaged() {
    for item in [
        "trash-bin",
        "sponge-rock",
        "moving-box",
        "paper-lid",
        "computer-box",
        "human",
    ] {
        let r = grasp_with(item, &["--extras", "all"]);
        assert_eq!(r["object"], item, "{r}");
        assert_eq!(
            r["extras"],
            serde_json::json!(["joint_torque", "timeouts", "contact_gain"]),
            "{r}"
        );
        assert!(CODES.contains(&r["reason_code"].as_str().unwrap()), "{r}");
        let limit = r["damage_force_n"].as_f64().unwrap();
        let f = r["max_object_force_n"].as_f64().unwrap();
        assert!(f <= limit, "{item}: {f} N on it, limit {limit} N");
        assert_eq!(r["damaged"], false, "{r}");
        if item == "sponge-rock" {
            assert_eq!(r["outcome"], "held", "{r}");
        }
    }
}

/// An object file: one catalogue entry in a file of its own, placed by the shipped rule.
fn object_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    let text = format!(
        "[[object]]\nname = \"thing\"\n{body}\n[object.sources]\nsize = \"estimate: a test\"\n\
         mass = \"estimate\"\nstiffness = \"estimate\"\nfriction = \"estimate\"\ndamage = \"estimate\"\n"
    );
    std::fs::write(&p, text).unwrap();
    p
}

/// Bad object files, `--trials` and `--jitter`: one line naming the file, line and field (or
/// the flag), exit 2, before anything runs.
#[test]
fn grasp_bad_object_files_trials_and_jitter_are_errors() {
    let dir = scratch("objects");
    let good = "shape = { kind = \"box\", size_m = [0.2, 0.2, 0.2] }\nmass_kg = 0.5\n\
                stiffness_n_per_m = 5000.0\nfriction = 0.5\ndamage_force_n = 50.0";
    let cases = [
        (
            "negative-mass",
            good.replace("mass_kg = 0.5", "mass_kg = -1.0"),
            "mass_kg",
        ),
        (
            "zero-size",
            good.replace("[0.2, 0.2, 0.2]", "[0.2, 0.0, 0.2]"),
            "size_m",
        ),
        (
            "cone",
            good.replace(
                "\"box\", size_m = [0.2, 0.2, 0.2]",
                "\"cone\", radius_m = 0.1",
            ),
            "cone",
        ),
        (
            "no-damage",
            good.replace("damage_force_n = 50.0", ""),
            "damage_force_n",
        ),
    ];
    for (name, body, want) in cases {
        let p = object_file(&dir, name, &body);
        let err = refused_naming(&[std::ffi::OsStr::new("--object"), p.as_os_str()], &p);
        assert!(err.contains(want), "{name}: missing {want:?} in {err}");
    }
    let ok = object_file(&dir, "ok", good);
    for (flags, want) in [
        (vec!["--trials", "0"], "--trials 0"),
        (vec!["--trials", "2", "--jitter", "0.05"], "--jitter 0.05"),
        (vec!["--trials", "2", "--jitter", "a,b"], "--jitter a,b"),
        (
            vec!["--trials", "2", "--jitter", "0.05,15,3"],
            "--jitter 0.05,15,3",
        ),
        (
            vec!["--trials", "2", "--jitter", "-0.1,15"],
            "--jitter -0.1,15",
        ),
        (vec!["--trials", "2", "--record", "x.mcap"], "--record"),
        (vec!["--extras", "teleport"], "\"teleport\""),
        (
            vec!["--trials", "2", "--extras", "joint_torque,"],
            "--extras joint_torque,",
        ),
    ] {
        let out = hexskin()
            .args(["grasp", "--object"])
            .arg(&ok)
            .args(&flags)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{flags:?}: {err}");
        assert!(err.contains(want), "{flags:?}: {err}");
    }
}
