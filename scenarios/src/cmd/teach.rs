//! `hexskin teach`: teaching motions by touching (002, 003, 004).
//!
//! - `--simulate`: scripted teachers at the three abstraction levels teach a walk and a kick; the
//!   report gives touches, examples, the examples/touches ratio over time, the final motion error,
//!   k-NN vs ridge across data sets, the subset rule's saving and the MDS layout of the mappings.
//! - `--script`: the interaction API as JSON lines — one command per stdin line, one answer per
//!   stdout line (the same messages belong on `hexskin/<robot>/teach/{touch,correct,motion}`):
//!   `{"touch": {"time_s": 0.4, "push_ms": {"r_shin/back": 300}}}` → `{"guess": {…}}`,
//!   `{"correct": {"joints_rad": {"r_knee": 0.6}}}` → `{"learned": {…}}`,
//!   `{"motion": {}}` → `{"motion": {"keyframes": […]}}`, `{"context": {"time_s": 0.4}}` → `{"context": {…}}`.
//!   A bad line answers `{"error": "stdin:LINE: …"}` and the session goes on; the command then exits
//!   with code 2 and names the first bad line. With `--examples FILE` the example set is loaded
//!   (if the file exists) and saved after every correction, atomically (temporary file + rename).
//! - `--serve`: the same session over zenoh (docs/TEACHING.md "Over zenoh"): a touch
//!   body `{"time_s", "push_ms"}` on `hexskin/<robot>/teach/touch`, a correction body
//!   `{"joints_rad"}` on `…/teach/correct`, anything on `…/teach/stop` ends the session; every
//!   answer goes to `…/teach/motion` as JSON, tagged with the message number `n`. Bad messages
//!   (not JSON, unknown sensor or joint, unknown stream) get an `{"error": …}` answer and the
//!   session goes on. Loopback only with multicast scouting off unless `--zenoh-config`.
//! - `--web ADDR`: the same session logic behind a page in the browser (`teach_web`), and
//!   `--replay LOG`, which rebuilds what a logged web session taught.

use std::io::{BufRead, Write};
use std::path::PathBuf;

use apps::teach::{self, Teaching, one_line};
use control::teach::{SimulationConfig, SimulationReport, simulate};
use serde_json::{Value, json};

use crate::{CliError, Common, Output};
use adapters::bus::{self, Keys, TeachStream, ZenohOptions};
use files::config;

/// The motion a scripted session starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StartMotion {
    /// The straight posture held from 0 s to 2 s.
    Still,
    /// The simulated teachers' target walk.
    Walk,
    /// The simulated teachers' target kick.
    Kick,
}

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Run the simulated teachers and report.
    #[arg(long, conflicts_with = "script")]
    pub simulate: bool,
    /// Read touch/correct/motion commands as JSON lines on stdin, answer as JSON lines on stdout.
    #[arg(long)]
    pub script: bool,
    /// Simulated teachers per abstraction level.
    #[arg(long, default_value_t = 2)]
    pub teachers_per_level: usize,
    /// Touch budget per taught motion.
    #[arg(long, default_value_t = 500)]
    pub touches: usize,
    /// A keyframe counts as taught below this RMS joint error (degrees).
    #[arg(long, default_value_t = 1.0)]
    pub goal_deg: f64,
    /// Example set file (JSON): loaded if present, saved after every correction.
    #[arg(long)]
    pub examples: Option<PathBuf>,
    /// Motion a scripted session starts from.
    #[arg(long, value_enum, default_value = "still")]
    pub motion: StartMotion,
    /// Write the taught motion (JSON) here at the end of a scripted or served session.
    #[arg(long)]
    pub motion_out: Option<PathBuf>,
    /// Serve the interaction API on zenoh: touches on `hexskin/<robot>/teach/touch`, corrections
    /// on `…/teach/correct`, a stop on `…/teach/stop`; answers on `…/teach/motion` (JSON).
    #[arg(long, conflicts_with_all = ["simulate", "script"])]
    pub serve: bool,
    /// Zenoh endpoint to listen on (repeatable; loopback only unless --zenoh-config; default
    /// tcp/127.0.0.1:7447).
    #[arg(long, value_name = "ENDPOINT", requires = "serve")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to (repeatable; loopback only unless --zenoh-config).
    #[arg(long, value_name = "ENDPOINT", requires = "serve")]
    pub connect: Vec<String>,
    /// A standard zenoh JSON5 config file (its settings stand).
    #[arg(long, value_name = "FILE", requires = "serve")]
    pub zenoh_config: Option<PathBuf>,
    /// Robot name in the keys (`hexskin/<robot>/teach/…`; default `vision4g`).
    #[arg(long, value_name = "NAME", requires = "serve")]
    pub bus_robot: Option<String>,
    /// Stop after this many messages (touch, correct, stop or unknown teach keys).
    #[arg(long, value_name = "N", requires = "serve")]
    pub max_messages: Option<u64>,
    /// Stop after this many seconds without a message.
    #[arg(long, value_name = "S", requires = "serve")]
    pub idle_timeout: Option<f64>,
    /// Serve the teaching page on this loopback address (e.g. 127.0.0.1:8080; port 0 picks a
    /// free one): draw the robot, touch its faces, accept or correct. With `--examples FILE` the
    /// sessions are logged in `FILE.log` and continue after a restart.
    #[arg(long, value_name = "ADDR", conflicts_with_all = ["simulate", "script", "serve"])]
    pub web: Option<String>,
    /// Rebuild what a session log (`FILE.log` of `--web`) taught; `--examples OUT` receives the
    /// example set.
    #[arg(long, value_name = "LOG", conflicts_with_all = ["simulate", "script", "serve", "web"])]
    pub replay: Option<PathBuf>,
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    crate::cmd::at_most("teachers-per-level", args.teachers_per_level, 10_000)?;
    crate::cmd::at_most("touches", args.touches, 100_000)?;
    if args.simulate {
        run_simulate(args, common)
    } else if args.script {
        let stdin = std::io::stdin();
        let stdout = std::io::stdout();
        let summary = run_script(args, stdin.lock(), &mut stdout.lock())?;
        Ok(Output {
            human: serde_json::to_string(&summary).unwrap_or_default(),
            json: summary,
        })
    } else if args.serve {
        let summary = run_serve(args)?;
        Ok(Output {
            human: serde_json::to_string(&summary).unwrap_or_default(),
            json: summary,
        })
    } else if let Some(addr) = &args.web {
        let summary =
            super::teach_web::run_web(addr, args.examples.as_deref(), start_motion(args.motion))?;
        Ok(Output {
            human: serde_json::to_string(&summary).unwrap_or_default(),
            json: summary,
        })
    } else if let Some(log) = &args.replay {
        let summary = super::teach_web::run_replay(log, args.examples.as_deref())?;
        Ok(Output {
            human: serde_json::to_string(&summary).unwrap_or_default(),
            json: summary,
        })
    } else {
        Err(CliError::input(
            "teach: choose --simulate, --script, --serve, --web or --replay",
        ))
    }
}

fn run_simulate(args: &Args, common: &Common) -> Result<Output, CliError> {
    let cfg = SimulationConfig {
        seed: common.seed,
        teachers_per_level: args.teachers_per_level,
        max_touches_per_motion: args.touches,
        goal_deg: args.goal_deg,
    };
    let report = simulate(&cfg).map_err(|e| CliError::input(format!("teach --simulate: {e}")))?;
    let json =
        serde_json::to_value(&report).map_err(|e| CliError::runtime(format!("teach: {e}")))?;
    Ok(Output {
        json,
        human: human_report(&report),
    })
}

fn human_report(r: &SimulationReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "teacher       level      touches examples ratio@10 ratio@end final error (deg)"
    );
    for t in &r.teachers {
        let c = &t.ratio_curve;
        let at10 = c.get(9).copied().unwrap_or(f64::NAN);
        let end = c.last().copied().unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "{:<13} {:<10} {:>7} {:>8} {:>8.2} {:>9.2} {:>8.2}",
            t.name, t.level, t.touches, t.examples, at10, end, t.final_error
        );
    }
    let _ = writeln!(
        s,
        "\ntrain -> test                          k-NN RMSD  ridge RMSD (deg)"
    );
    for row in &r.knn_vs_ridge {
        let _ = writeln!(
            s,
            "{:<38} {:>9.3} {:>11.3}",
            format!("{} -> {}", row.train, row.test),
            row.knn_rmsd,
            row.ridge_rmsd
        );
    }
    let _ = writeln!(
        s,
        "\nsubset rule: {:.1}x fewer distance evaluations (all teachers' examples pooled)",
        r.subset_speedup
    );
    for t in &r.subset_speedup_by_teacher {
        let _ = writeln!(
            s,
            "  {:<13} own {:>3} examples, {:>3} pushed sets: {:.1}x",
            t.name, t.examples, t.pushed_sets, t.speedup
        );
    }
    let _ = writeln!(s, "MDS of the learned mappings:");
    for p in &r.mds {
        let _ = writeln!(s, "  {:<13} {:>7.3} {:>7.3}", p.name, p.x, p.y);
    }
    s
}

/// The start motion of `args` as the session logic names it.
fn start_motion(m: StartMotion) -> teach::StartMotion {
    match m {
        StartMotion::Still => teach::StartMotion::Still,
        StartMotion::Walk => teach::StartMotion::Walk,
        StartMotion::Kick => teach::StartMotion::Kick,
    }
}

/// The single session of `--script` and `--serve` over [`Teaching`] (the logic `--web` serves
/// too): each command in, its answers out, the example set saved atomically after a correction.
pub struct Interaction {
    teaching: Teaching,
    examples_path: Option<PathBuf>,
}

impl Interaction {
    /// The session of `args` (`--examples`, `--motion`) on `vision4g`.
    pub fn new(args: &Args) -> Result<Self, CliError> {
        let set = match &args.examples {
            Some(p) => super::teach_web::load_examples(p)?,
            None => None,
        };
        let mut teaching = Teaching::new(start_motion(args.motion), set).map_err(|e| {
            let file = args.examples.as_ref().map(|p| p.display().to_string());
            CliError::input(format!("{}: {e}", file.unwrap_or_else(|| "teach".into())))
        })?;
        teaching
            .open(Some(teach::MAIN_SESSION))
            .map_err(|e| CliError::runtime(format!("teach: {e}")))?;
        Ok(Self {
            teaching,
            examples_path: args.examples.clone(),
        })
    }

    /// The answers to one command (a guess, a `learned` with `saved`, …, each followed by the
    /// motion where the command changed it), or the error message.
    fn command(&mut self, cmd: teach::Command) -> Result<Vec<Value>, String> {
        let mut reply = self.teaching.command(teach::MAIN_SESSION, cmd);
        if let Some(e) = reply.error_text() {
            return Err(e.to_string());
        }
        if reply.examples_changed {
            let saved = match &self.examples_path {
                Some(p) => {
                    config::write_atomic(p, self.teaching.examples_json().as_bytes())
                        .map_err(|e| e.to_string())?;
                    Some(p.display().to_string())
                }
                None => None,
            };
            for a in &mut reply.answers {
                if let Some(l) = a.get_mut("learned") {
                    l["saved"] = json!(saved);
                }
            }
        }
        Ok(reply.answers)
    }

    /// `{"motion": {"keyframes": [{time_s, joints_rad: {name: rad}}, …]}}`.
    pub fn motion_json(&mut self) -> Value {
        self.teaching
            .motion_json(teach::MAIN_SESSION)
            .unwrap_or_else(|e| json!({ "error": e }))
    }

    /// `{"done": {touches, corrections, examples}}`.
    pub fn summary(&self) -> Value {
        self.teaching.summary(Some(teach::MAIN_SESSION))
    }
}

/// Run a scripted session: commands from `input`, answers to `output`; returns the summary.
pub fn run_script(
    args: &Args,
    input: impl BufRead,
    output: &mut impl Write,
) -> Result<Value, CliError> {
    let mut it = Interaction::new(args)?;
    let mut first_error: Option<String> = None;
    let mut errors = 0usize;
    let write_line = |out: &mut dyn Write, v: &Value| -> Result<(), CliError> {
        writeln!(out, "{v}")
            .and_then(|_| out.flush())
            .map_err(|e| CliError::runtime(format!("stdout: {e}")))
    };
    for (i, line) in input.lines().enumerate() {
        let line = line.map_err(|e| CliError::input(format!("stdin:{}: {e}", i + 1)))?;
        if line.trim().is_empty() {
            continue;
        }
        let answer = serde_json::from_str::<teach::Command>(&line)
            .map_err(|e| e.to_string())
            .and_then(|cmd| it.command(cmd))
            .map(|answers| answers.into_iter().next().unwrap_or(Value::Null));
        let v = match answer {
            Ok(v) => v,
            Err(msg) => {
                let msg = format!("stdin:{}: {}", i + 1, one_line(&msg));
                errors += 1;
                first_error.get_or_insert(msg.clone());
                json!({ "error": msg })
            }
        };
        write_line(output, &v)?;
    }
    if let Some(p) = &args.motion_out {
        let text = serde_json::to_string_pretty(&it.motion_json()).unwrap_or_default();
        config::write_atomic(p, text.as_bytes())?;
    }
    if let Some(first) = first_error {
        return Err(CliError::input(format!(
            "teach --script: {errors} bad command(s); first {first}"
        )));
    }
    Ok(it.summary())
}

// ---------------------------------------------------------------------------------------------
// The interaction API over zenoh (`--serve`)

/// Payloads larger than this are refused with an error answer (network input).
pub use teach::MAX_MESSAGE_BYTES;

/// What a message on the teach keys asks for, by the last segment of its key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inbound {
    Touch,
    Correct,
    Stop,
    /// `…/teach/motion`: the server's own output stream; ignored.
    Motion,
    Other,
}

impl Inbound {
    /// Classify `key` under `prefix` (`hexskin/<robot>`).
    pub fn of(prefix: &str, key: &str) -> Self {
        match key
            .strip_prefix(prefix)
            .and_then(|k| k.strip_prefix("/teach/"))
        {
            Some("touch") => Inbound::Touch,
            Some("correct") => Inbound::Correct,
            Some("stop") => Inbound::Stop,
            Some("motion") => Inbound::Motion,
            _ => Inbound::Other,
        }
    }
}

impl Interaction {
    /// Answer one message from the bus: `key` names what it is, `bytes` is its JSON payload
    /// (a [`TouchCmd`] on `…/teach/touch`, a [`CorrectCmd`] on `…/teach/correct`, anything on
    /// `…/teach/stop`). Returns the answers to publish on `…/teach/motion`, each tagged with
    /// `"n"`, the message's number: a guess then the motion, a `learned` then the motion, the
    /// `done` summary for a stop, or one `{"error": "<key>: …"}`. Never panics on any bytes.
    pub fn handle_message(&mut self, kind: Inbound, key: &str, bytes: &[u8], n: u64) -> Vec<Value> {
        let mut answers = match self.dispatch(kind, bytes) {
            Ok(v) => v,
            Err(msg) => vec![json!({"error": format!("{key}: {}", one_line(&msg))})],
        };
        for a in &mut answers {
            if let Some(o) = a.as_object_mut() {
                o.insert("n".into(), json!(n));
            }
        }
        answers
    }

    fn dispatch(&mut self, kind: Inbound, bytes: &[u8]) -> Result<Vec<Value>, String> {
        if bytes.len() > MAX_MESSAGE_BYTES {
            return Err(format!(
                "message of {} bytes is larger than {MAX_MESSAGE_BYTES}",
                bytes.len()
            ));
        }
        let text = || std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 JSON: {e}"));
        let parse_err = |e: serde_json::Error| format!("not a valid message: {e}");
        match kind {
            Inbound::Touch => {
                let t: teach::TouchCmd = serde_json::from_str(text()?).map_err(parse_err)?;
                self.command(teach::Command::Touch(t))
            }
            Inbound::Correct => {
                let c: teach::CorrectCmd = serde_json::from_str(text()?).map_err(parse_err)?;
                self.command(teach::Command::Correct(c))
            }
            Inbound::Stop => Ok(vec![self.summary()]),
            Inbound::Motion => Ok(Vec::new()),
            Inbound::Other => Err("unknown teach stream (expected touch, correct or stop)".into()),
        }
    }
}

/// Serve the interaction API on zenoh until a stop message or `--max-messages`; returns the
/// summary with the count of messages and of error answers.
pub fn run_serve(args: &Args) -> Result<Value, CliError> {
    use zenoh::Wait;
    let mut it = Interaction::new(args)?;
    let robot = args.bus_robot.as_deref().unwrap_or("vision4g");
    let keys = Keys::new(robot)?;
    if args.max_messages == Some(0) {
        return Err(CliError::input("--max-messages must be at least 1"));
    }
    let opts = ZenohOptions {
        listen: args.listen.clone(),
        connect: args.connect.clone(),
        config_file: args.zenoh_config.clone(),
        default_listen: true,
        default_connect: false,
        ..Default::default()
    };
    let session = bus::open_session(&opts)?;
    let inbound = format!("{}/teach/*", keys.prefix());
    let (tx, rx) = std::sync::mpsc::channel::<(String, Vec<u8>)>();
    let subscriber = session
        .declare_subscriber(inbound.clone())
        .allowed_origin(zenoh::sample::Locality::Remote)
        .callback(move |s| {
            let _ = tx.send((s.key_expr().to_string(), s.payload().to_bytes().to_vec()));
        })
        .wait()
        .map_err(|e| CliError::runtime(format!("cannot subscribe to {inbound}: {e}")))?;
    let motion_key = keys.teach(TeachStream::Motion);
    let publisher = session
        .declare_publisher(motion_key.clone())
        .encoding(bus::Encoding::Json.to_zenoh())
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .map_err(|e| CliError::runtime(format!("cannot publish on {motion_key}: {e}")))?;
    let locators: Vec<String> = if args.listen.is_empty() && args.connect.is_empty() {
        vec![bus::DEFAULT_ENDPOINT.to_string()]
    } else {
        args.listen.iter().chain(&args.connect).cloned().collect()
    };
    eprintln!(
        "hexskin teach: serving on {}: send to {}/teach/{{touch,correct,stop}}, answers on {motion_key}",
        locators.join(", "),
        keys.prefix()
    );
    let idle = match args.idle_timeout {
        Some(s) if !(s.is_finite() && s > 0.0 && s <= 1e9) => {
            return Err(CliError::input(format!(
                "bad --idle-timeout {s}: seconds > 0"
            )));
        }
        Some(s) => Some(std::time::Duration::from_secs_f64(s)),
        None => None,
    };
    let (mut n, mut errors) = (0u64, 0u64);
    let mut stopped = false;
    loop {
        let (key, bytes) = match idle {
            Some(d) => match rx.recv_timeout(d) {
                Ok(m) => m,
                Err(_) => break,
            },
            None => match rx.recv() {
                Ok(m) => m,
                Err(_) => break,
            },
        };
        let kind = Inbound::of(keys.prefix(), &key);
        if kind == Inbound::Motion {
            continue;
        }
        n += 1;
        let answers = it.handle_message(kind, &key, &bytes, n);
        errors += answers.iter().filter(|a| a.get("error").is_some()).count() as u64;
        for a in &answers {
            publisher
                .put(a.to_string().into_bytes())
                .wait()
                .map_err(|e| CliError::runtime(format!("zenoh publish on {motion_key}: {e}")))?;
        }
        if kind == Inbound::Stop {
            stopped = true;
            break;
        }
        if args.max_messages.is_some_and(|m| n >= m) {
            break;
        }
    }
    if !stopped {
        let mut done = it.summary();
        done["n"] = json!(n);
        let _ = publisher.put(done.to_string().into_bytes()).wait();
    }
    if let Some(p) = &args.motion_out {
        let text = serde_json::to_string_pretty(&it.motion_json()).unwrap_or_default();
        config::write_atomic(p, text.as_bytes())?;
    }
    let _ = publisher.undeclare().wait();
    let _ = subscriber.undeclare().wait();
    let _ = session.close().wait();
    let mut summary = it.summary();
    summary["done"]["messages"] = json!(n);
    summary["done"]["errors"] = json!(errors);
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        args: Args,
    }

    fn interaction() -> Interaction {
        Interaction::new(&Wrap::parse_from(["t"]).args).unwrap()
    }

    #[test]
    fn bad_messages_get_one_error_answer() {
        let mut it = interaction();
        let p = "hexskin/vision4g";
        for (key, bytes) in [
            ("hexskin/vision4g/teach/touch", &b"not json"[..]),
            ("hexskin/vision4g/teach/touch", &[0xff, 0xfe, 0x00][..]),
            (
                "hexskin/vision4g/teach/touch",
                br#"{"time_s": 0.4, "push_ms": {"nose/front": 200}}"#,
            ),
            (
                "hexskin/vision4g/teach/correct",
                br#"{"joints_rad": {"r_knee": 0.5}}"#,
            ),
            ("hexskin/vision4g/teach/what", b"{}"),
        ] {
            let a = it.handle_message(Inbound::of(p, key), key, bytes, 1);
            assert_eq!(a.len(), 1, "{a:?}");
            let e = a[0]["error"].as_str().unwrap();
            assert!(e.starts_with(key), "{e}");
        }
    }

    proptest::proptest! {
        #[test]
        fn any_bytes_on_any_stream_never_panic(
            bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..200),
            which in 0usize..4,
        ) {
            let mut it = interaction();
            let key = ["touch", "correct", "stop", "x"][which];
            let key = format!("hexskin/vision4g/teach/{key}");
            let a = it.handle_message(Inbound::of("hexskin/vision4g", &key), &key, &bytes, 7);
            proptest::prop_assert!(!a.is_empty());
            proptest::prop_assert!(a.iter().all(|v| v["n"] == 7));
        }
    }
}
