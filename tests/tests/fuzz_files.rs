//! Files a user writes, mutated (issue: fuzzing): shipped scenario files, a URDF, a skin
//! calibration and a touch trajectory, each cut, duplicated, given extreme numbers or stray
//! bytes, then loaded the way `hexskin` loads them. The property: an answer — a value or a
//! one-line error — never a panic, a hang or an allocation beyond the bounds. A proptest harness
//! rather than `cargo fuzz` (which needs a nightly toolchain): it runs in CI in seconds; raise
//! `HEXSKIN_FUZZ_CASES` for a longer run, e.g. `HEXSKIN_FUZZ_CASES=5000 cargo test --release -p
//! tests --test fuzz_files`.

use std::path::Path;

use proptest::prelude::*;

fn cases() -> u32 {
    std::env::var("HEXSKIN_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(48)
}

fn shipped(rel: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios/configs")
        .join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Values that break naive code: zero, negative, huge, not-a-number, just past the u16 range.
const EXTREMES: [&str; 10] = [
    "0",
    "-1",
    "-250.0",
    "1e308",
    "nan",
    "inf",
    "65536",
    "99999999999",
    "1e-320",
    "\"x\"",
];

/// One edit of a text: (kind, where, what).
fn mutate(text: &str, edits: &[(u8, u32, u32)]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for &(kind, at, what) in edits {
        if lines.is_empty() {
            break;
        }
        let i = at as usize % lines.len();
        match kind % 5 {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => {
                // the first number on the line becomes an extreme value
                let l = &lines[i];
                if let Some(s) = l.find(|c: char| c.is_ascii_digit()) {
                    let e = l[s..]
                        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-'))
                        .map_or(l.len(), |k| s + k);
                    let v = EXTREMES[what as usize % EXTREMES.len()];
                    lines[i] = format!("{}{v}{}", &l[..s], &l[e..]);
                }
            }
            3 => {
                // a stray byte
                let l = &mut lines[i];
                let pos = what as usize % (l.len() + 1);
                let c = [b'[', b']', b'{', b'"', b'=', b',', b'<', b'>', b'/', 0xc3]
                    [what as usize % 10];
                let mut bytes = l.as_bytes().to_vec();
                bytes.insert(pos, c);
                *l = String::from_utf8_lossy(&bytes).into_owned();
            }
            _ => lines.truncate(i.max(1)),
        }
    }
    lines.join("\n")
}

/// With `HEXSKIN_FUZZ_STATS` set: how many mutated inputs were accepted (a harness whose inputs
/// all fail at the first parse step tests little), one stderr line per target at the end.
fn tally(what: &str, ok: bool) {
    use std::collections::BTreeMap;
    use std::sync::Mutex;
    static COUNTS: Mutex<BTreeMap<String, (u64, u64)>> = Mutex::new(BTreeMap::new());
    if std::env::var_os("HEXSKIN_FUZZ_STATS").is_none() {
        return;
    }
    let mut c = COUNTS.lock().unwrap_or_else(|e| e.into_inner());
    let e = c.entry(what.to_string()).or_default();
    e.0 += u64::from(ok);
    e.1 += 1;
    if e.1.is_multiple_of(u64::from(cases())) {
        eprintln!("fuzz {what}: {} of {} accepted", e.0, e.1);
    }
}

fn edits() -> impl Strategy<Value = Vec<(u8, u32, u32)>> {
    proptest::collection::vec((any::<u8>(), any::<u32>(), any::<u32>()), 1..6)
}

/// A scenario loaded and its co-simulation built, as `hexskin run` does before the first step.
fn load_scenario(text: &str, origin: &Path) -> Result<(), files::CliError> {
    let file = files::config::parse_toml::<engine::scenario::ScenarioFile>(
        text,
        &origin.display().to_string(),
    )?;
    let loaded = engine::scenario::Loaded {
        file,
        text: text.to_string(),
        origin: origin.display().to_string(),
        poses_file: None,
    };
    engine::cosim::CoSim::from_scenario(&loaded, 1).map(|_| ())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_load_or_say_why(edits in edits(), which in 0usize..3) {
        let (rel, base) = [
            ("hrp2_touch.toml", shipped("hrp2_touch.toml")),
            ("grasp/none.toml", shipped("grasp/none.toml")),
            ("buttons/demo.toml", shipped("buttons/demo.toml")),
        ][which].clone();
        let text = mutate(&base, &edits);
        // relative paths (the machine file) resolve against the shipped folder
        let origin = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/configs").join(rel);
        let r = load_scenario(&text, &origin);
        tally("scenario", r.is_ok());
        if let Err(e) = r {
            prop_assert!(!e.msg.contains('\n'), "{}", e.msg);
            prop_assert!(e.code == 1 || e.code == 2);
        }
    }

    #[test]
    fn mutated_urdfs_load_or_say_why(edits in edits()) {
        let text = mutate(&shipped("urdf/branching_torso.urdf"), &edits);
        // as hexskin reads a URDF: the leniencies first (engine::urdf_files)
        let robot = body::urdf::robot_from_urdf(&body::urdf_text::lenient(&text).0);
        tally("urdf", robot.is_ok());
        if let Ok(robot) = robot {
            // and its default skin mounts, or says why
            tally("urdf skin", engine::cosim::load_skin(&robot, None, 250.0).is_ok());
        }
    }

    #[test]
    fn mutated_calibrations_parse_or_say_why(edits in edits()) {
        let base = calibration_text();
        let text = mutate(&base, &edits);
        let r = robot::SkinCalibration::parse(&text, "cal.toml");
        tally("calibration", r.is_ok());
        if let Err(e) = r {
            prop_assert!(e.0.starts_with("cal.toml"), "{}", e.0);
        }
    }

    #[test]
    fn mutated_touch_files_read_or_say_why(edits in edits()) {
        let text = mutate(&touch_text(), &edits);
        let file = serde_json::from_str::<estimator::touch::TouchFile>(&text);
        tally("touch", file.is_ok());
        if let Ok(file) = file
            && file.validate().is_ok() {
                let rec = estimator::recognize::Recognizer::builtin().unwrap();
                let _ = rec.recognize(&file, &estimator::touch::NoBuiltinLinks, estimator::recognize::Charset::All);
            }
    }
}

/// A small calibration file in the format `hexskin calibrate` writes.
fn calibration_text() -> String {
    let mut s = String::from("robot = \"hrp2-upper\"\nsource = \"fuzz\"\n");
    for id in 1..=6 {
        s.push_str(&format!(
            "\n[[cell]]\nid = {id}\nlink = \"r_forearm\"\nposition_m = [0.0{id}, 0.02, -0.1]\nrotation_xyzw = [0.0, 0.0, 0.0, 1.0]\n"
        ));
    }
    s
}

/// A short touch trajectory (a stroke on a flat patch), one sample per line.
fn touch_text() -> String {
    let mut s = String::from("{\"frame\": \"base\", \"samples\": [\n");
    for k in 0..60 {
        let t = k as f64 * 0.01;
        let f = if (10..50).contains(&k) { 5.0 } else { 0.0 };
        s.push_str(&format!(
            "{{\"t\": {t}, \"p\": [{}, {}, 0.0], \"f\": [0.0, 0.0, {f}]}}{}\n",
            0.02 * (t * 6.0).sin(),
            0.02 * (t * 3.0).cos(),
            if k < 59 { "," } else { "" }
        ));
    }
    s.push_str("]}\n");
    s
}

/// What the fuzzer found first (the process was killed for memory): a URDF box of 1e308 m got a
/// default skin of about 10^600 cells. Sizes are bounded now, and so is a skin.
#[test]
fn an_absurd_geometry_is_refused_not_tiled() {
    let base = shipped("urdf/branching_torso.urdf");
    let text = base.replacen(
        "box size=\"0.24 0.34 0.5\"",
        "box size=\"0.24 1e308 0.5\"",
        1,
    );
    assert_ne!(text, base);
    let e = body::urdf::robot_from_urdf(&text).unwrap_err().to_string();
    assert!(e.contains("50 m"), "{e}");
    // a skin config asking for a patch beyond the bound, on a shipped robot
    let robot = body::builtin::builtin("hrp2-upper").unwrap();
    let mut cfg = body::builtin::builtin_skin("hrp2-upper").unwrap();
    cfg.patches[0].region = body::skin::Region::Band {
        rows: 1_000_000,
        cols: Some(1_000_000),
        center_m: 0.0,
        angle_center_rad: 0.0,
    };
    let e = body::skin::mount_skin(&robot, &cfg)
        .unwrap_err()
        .to_string();
    assert!(e.contains("at most 100000"), "{e}");
}

/// The committed corpus (`tests/fuzz/corpus/<target>/`): hand-written inputs of the kinds real
/// files get wrong — empty, extreme numbers, a kinematic loop, a prismatic finger and an empty
/// `<texture/>`, a duplicated cell ID, an explored body of another version. Each is loaded
/// as-is, and each is a seed the mutations below start from.
fn corpus() -> Vec<(String, std::path::PathBuf, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let mut out = Vec::new();
    for target in ["scenario", "urdf", "calibration", "touch", "explored"] {
        let mut files: Vec<_> = std::fs::read_dir(root.join(target))
            .unwrap_or_else(|e| panic!("{target}: {e}"))
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for p in files {
            let text = std::fs::read_to_string(&p).unwrap();
            out.push((target.to_string(), p, text));
        }
    }
    out
}

/// Load `text` as a `target` file the way `hexskin` does: `Ok` if accepted, else the error line.
fn answer(target: &str, path: &Path, text: &str) -> Result<(), String> {
    match target {
        "scenario" => load_scenario(text, path).map_err(|e| e.msg),
        "urdf" => {
            let robot = body::urdf::robot_from_urdf(&body::urdf_text::lenient(text).0)
                .map_err(|e| e.to_string())?;
            engine::cosim::load_skin(&robot, None, 250.0)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        "calibration" => robot::SkinCalibration::parse(text, "cal.toml")
            .map(|_| ())
            .map_err(|e| e.0),
        "touch" => {
            let file = serde_json::from_str::<estimator::touch::TouchFile>(text)
                .map_err(|e| e.to_string())?;
            file.validate().map_err(|e| e.to_string())
        }
        "explored" => {
            // the loader reads a file: a scratch copy per call
            use std::sync::atomic::{AtomicUsize, Ordering};
            static N: AtomicUsize = AtomicUsize::new(0);
            let p = std::env::temp_dir().join(format!(
                "hexskin-fuzz-explored-{}-{}.json",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            std::fs::write(&p, text).unwrap();
            let r = apps::explored::ExploredBody::load(&p, "hrp2-upper", 14)
                .map(|_| ())
                .map_err(|e| e.msg);
            let _ = std::fs::remove_file(&p);
            r
        }
        other => panic!("no fuzz target {other}"),
    }
}

#[test]
fn the_corpus_answers_in_one_line() {
    let files = corpus();
    assert!(files.len() >= 15, "{} corpus files", files.len());
    for (target, path, text) in &files {
        if let Err(msg) = answer(target, path, text) {
            assert!(!msg.contains('\n'), "{}: {msg}", path.display());
            assert!(!msg.is_empty(), "{}", path.display());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn mutated_corpus_files_answer_or_say_why(edits in edits(), which in any::<usize>()) {
        let files = corpus();
        let (target, path, text) = &files[which % files.len()];
        let r = answer(target, path, &mutate(text, &edits));
        tally(&format!("corpus {target}"), r.is_ok());
        if let Err(msg) = r {
            prop_assert!(!msg.contains('\n'), "{}: {msg}", path.display());
        }
    }
}
