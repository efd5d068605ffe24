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

use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use body::humanoid::Humanoid;
use control::teach::{
    ExampleSet, InterpreterConfig, Motion, Session, SimulationConfig, SimulationReport, simulate,
    targets,
};
use serde::Deserialize;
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
    } else {
        Err(CliError::input(
            "teach: choose --simulate, --script or --serve",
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

/// One line of the interaction API.
#[derive(Debug, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum Command {
    Touch(TouchCmd),
    Correct(CorrectCmd),
    Motion(Empty),
    Context(TimeCmd),
}

/// A touch: push durations (ms) by sensor name, at `time_s` on the motion's timeline.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TouchCmd {
    time_s: f64,
    push_ms: BTreeMap<String, f64>,
}

/// A correction of the last guess: joint angles (rad) by joint name; the others keep the guess.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CorrectCmd {
    joints_rad: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Empty {}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeCmd {
    time_s: f64,
}

fn named(names: &[String], values: &[f64]) -> Value {
    Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(n, v)| (n.clone(), json!(v)))
            .collect(),
    )
}

fn load_examples(path: &Path, h: &Humanoid) -> Result<ExampleSet, CliError> {
    let joints: Vec<String> = h.robot.dof_names().iter().map(|s| s.to_string()).collect();
    if !path.exists() {
        return Ok(ExampleSet::empty(&h.robot.name, h.sensor_names(), joints));
    }
    let text = config::read_text(path)?;
    let set = ExampleSet::from_json(&text)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    set.check_matches(&h.robot.name, &h.sensor_names(), &joints)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    Ok(set)
}

/// One teaching session behind the interaction API, shared by `--script` (JSON lines) and
/// `--serve` (zenoh): each command in, one JSON answer out (`guess`, `learned`, `motion`,
/// `context`), or an error message.
pub struct Interaction {
    session: Session,
    set: ExampleSet,
    names: Vec<String>,
    examples_path: Option<PathBuf>,
}

impl Interaction {
    /// The session of `args` (`--examples`, `--motion`) on `vision4g`.
    pub fn new(args: &Args) -> Result<Self, CliError> {
        let h = Humanoid::vision4g().map_err(|e| CliError::runtime(format!("teach: {e}")))?;
        let names: Vec<String> = h.robot.dof_names().iter().map(|s| s.to_string()).collect();
        let set = match &args.examples {
            Some(p) => load_examples(p, &h)?,
            None => ExampleSet::empty(&h.robot.name, h.sensor_names(), names.clone()),
        };
        let interp = set
            .interpreter(InterpreterConfig::default())
            .map_err(|e| CliError::input(format!("teach: {e}")))?;
        let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let motion = match args.motion {
            StartMotion::Still => Motion::hold(&vec![0.0; h.robot.dof()], &[0.0, 2.0]),
            StartMotion::Walk => targets::walk(&name_refs),
            StartMotion::Kick => targets::kick(&name_refs),
        }
        .map_err(|e| CliError::runtime(format!("teach: {e}")))?;
        let label = format!("{:?}", args.motion).to_lowercase();
        let session = Session::new(h, motion, interp, &label)
            .map_err(|e| CliError::runtime(format!("teach: {e}")))?;
        Ok(Self {
            session,
            set,
            names,
            examples_path: args.examples.clone(),
        })
    }

    /// A touch → `{"guess": {time_s, modification_rad, posture_rad, considered}}`.
    fn touch(&mut self, t: TouchCmd) -> Result<Value, String> {
        let pushes: Vec<(String, f64)> = t.push_ms.into_iter().collect();
        let g = self
            .session
            .touch_named(t.time_s, &pushes)
            .map_err(|e| e.to_string())?;
        Ok(json!({"guess": {
            "time_s": g.time_s,
            "modification_rad": named(&self.names, &g.modification_rad),
            "posture_rad": named(&self.names, &g.posture_rad),
            "considered": g.considered,
        }}))
    }

    /// A correction → `{"learned": {examples, saved}}`; the example set is saved atomically.
    fn correct(&mut self, c: CorrectCmd) -> Result<Value, String> {
        let joints: Vec<(String, f64)> = c.joints_rad.into_iter().collect();
        let ex = self
            .session
            .correct_named(&joints)
            .map_err(|e| e.to_string())?;
        self.set.examples.push(ex);
        let saved = match &self.examples_path {
            Some(p) => {
                config::write_atomic(p, self.set.to_json().as_bytes())
                    .map_err(|e| e.to_string())?;
                Some(p.display().to_string())
            }
            None => None,
        };
        Ok(json!({"learned": {"examples": self.set.examples.len(), "saved": saved}}))
    }

    fn context(&self, t: TimeCmd) -> Result<Value, String> {
        let c = self
            .session
            .context_at(t.time_s)
            .map_err(|e| e.to_string())?;
        Ok(json!({"context": {
            "time_s": t.time_s,
            "joints_rad": named(&self.names, &c.joints_rad),
            "orientation_rad": c.orientation_rad.as_slice(),
            "cog_velocity_m_s": c.cog_velocity_m_s.as_slice(),
        }}))
    }

    fn command(&mut self, cmd: Command) -> Result<Value, String> {
        match cmd {
            Command::Touch(t) => self.touch(t),
            Command::Correct(c) => self.correct(c),
            Command::Motion(_) => Ok(self.motion_json()),
            Command::Context(t) => self.context(t),
        }
    }

    /// `{"motion": {"keyframes": [{time_s, joints_rad: {name: rad}}, …]}}`.
    pub fn motion_json(&self) -> Value {
        motion_json(self.session.motion(), &self.names)
    }

    /// `{"done": {touches, corrections, examples}}`.
    pub fn summary(&self) -> Value {
        json!({"done": {
            "touches": self.session.touches(),
            "corrections": self.session.corrections(),
            "examples": self.set.examples.len(),
        }})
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
        let answer = serde_json::from_str::<Command>(&line)
            .map_err(|e| e.to_string())
            .and_then(|cmd| it.command(cmd));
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

fn one_line(msg: &str) -> String {
    msg.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn motion_json(m: &Motion, names: &[String]) -> Value {
    let frames: Vec<Value> = m
        .keyframes()
        .iter()
        .map(|k| json!({"time_s": k.time_s, "joints_rad": named(names, &k.joints_rad)}))
        .collect();
    json!({ "motion": { "keyframes": frames } })
}

// ---------------------------------------------------------------------------------------------
// The interaction API over zenoh (`--serve`)

/// Payloads larger than this are refused with an error answer (network input).
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;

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
                let t: TouchCmd = serde_json::from_str(text()?).map_err(parse_err)?;
                Ok(vec![self.touch(t)?, self.motion_json()])
            }
            Inbound::Correct => {
                let c: CorrectCmd = serde_json::from_str(text()?).map_err(parse_err)?;
                Ok(vec![self.correct(c)?, self.motion_json()])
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
