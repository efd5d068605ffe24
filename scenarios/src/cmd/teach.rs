//! `hexskin teach`: teaching motions by touching (002, 003, 004; SPEC §6).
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

use crate::{CliError, Common, Output, config};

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
    /// Write the taught motion (JSON) here at the end of a scripted session.
    #[arg(long)]
    pub motion_out: Option<PathBuf>,
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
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
    } else {
        Err(CliError::input("teach: choose --simulate or --script"))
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
        "\nsubset rule: {:.1}x fewer distance evaluations",
        r.subset_speedup
    );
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TouchCmd {
    time_s: f64,
    push_ms: BTreeMap<String, f64>,
}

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

fn named(names: &[&str], values: &[f64]) -> Value {
    Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(n, v)| (n.to_string(), json!(v)))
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

/// Run a scripted session: commands from `input`, answers to `output`; returns the summary.
pub fn run_script(
    args: &Args,
    input: impl BufRead,
    output: &mut impl Write,
) -> Result<Value, CliError> {
    let h = Humanoid::vision4g().map_err(|e| CliError::runtime(format!("teach: {e}")))?;
    let names = h.robot.dof_names();
    let mut set = match &args.examples {
        Some(p) => load_examples(p, &h)?,
        None => ExampleSet::empty(
            &h.robot.name,
            h.sensor_names(),
            names.iter().map(|s| s.to_string()).collect(),
        ),
    };
    let interp = set
        .interpreter(InterpreterConfig::default())
        .map_err(|e| CliError::input(format!("teach: {e}")))?;
    let motion = match args.motion {
        StartMotion::Still => Motion::hold(&vec![0.0; h.robot.dof()], &[0.0, 2.0]),
        StartMotion::Walk => targets::walk(&names),
        StartMotion::Kick => targets::kick(&names),
    }
    .map_err(|e| CliError::runtime(format!("teach: {e}")))?;
    let label = format!("{:?}", args.motion).to_lowercase();
    let mut session = Session::new(h.clone(), motion, interp, &label)
        .map_err(|e| CliError::runtime(format!("teach: {e}")))?;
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
        let answer = (|| -> Result<Value, String> {
            let cmd: Command = serde_json::from_str(&line).map_err(|e| e.to_string())?;
            match cmd {
                Command::Touch(t) => {
                    let pushes: Vec<(String, f64)> = t.push_ms.into_iter().collect();
                    let g = session
                        .touch_named(t.time_s, &pushes)
                        .map_err(|e| e.to_string())?;
                    Ok(json!({"guess": {
                        "time_s": g.time_s,
                        "modification_rad": named(&names, &g.modification_rad),
                        "posture_rad": named(&names, &g.posture_rad),
                        "considered": g.considered,
                    }}))
                }
                Command::Correct(c) => {
                    let joints: Vec<(String, f64)> = c.joints_rad.into_iter().collect();
                    let ex = session.correct_named(&joints).map_err(|e| e.to_string())?;
                    set.examples.push(ex);
                    let saved = match &args.examples {
                        Some(p) => {
                            config::write_atomic(p, set.to_json().as_bytes())
                                .map_err(|e| e.to_string())?;
                            Some(p.display().to_string())
                        }
                        None => None,
                    };
                    Ok(json!({"learned": {"examples": set.examples.len(), "saved": saved}}))
                }
                Command::Motion(_) => Ok(motion_json(session.motion(), &names)),
                Command::Context(t) => {
                    let c = session.context_at(t.time_s).map_err(|e| e.to_string())?;
                    Ok(json!({"context": {
                        "time_s": t.time_s,
                        "joints_rad": named(&names, &c.joints_rad),
                        "orientation_rad": c.orientation_rad.as_slice(),
                        "cog_velocity_m_s": c.cog_velocity_m_s.as_slice(),
                    }}))
                }
            }
        })();
        let v = match answer {
            Ok(v) => v,
            Err(msg) => {
                let msg = format!(
                    "stdin:{}: {}",
                    i + 1,
                    msg.split_whitespace().collect::<Vec<_>>().join(" ")
                );
                errors += 1;
                first_error.get_or_insert(msg.clone());
                json!({ "error": msg })
            }
        };
        write_line(output, &v)?;
    }
    if let Some(p) = &args.motion_out {
        let text = serde_json::to_string_pretty(&motion_json(session.motion(), &names))
            .unwrap_or_default();
        config::write_atomic(p, text.as_bytes())?;
    }
    if let Some(first) = first_error {
        return Err(CliError::input(format!(
            "teach --script: {errors} bad command(s); first {first}"
        )));
    }
    Ok(
        json!({"done": {"touches": session.touches(), "corrections": session.corrections(), "examples": set.examples.len()}}),
    )
}

fn motion_json(m: &Motion, names: &[&str]) -> Value {
    let frames: Vec<Value> = m
        .keyframes()
        .iter()
        .map(|k| json!({"time_s": k.time_s, "joints_rad": named(names, &k.joints_rad)}))
        .collect();
    json!({ "motion": { "keyframes": frames } })
}
