//! `hexskin recognize`: read symbols written on the robot surface (000, issue 7).
//!
//! `hexskin recognize FILE.json… [--charset digits|letters|all] [--json]` prints, per file,
//! `{file, label, confidence, top3, symbols}` (with several files, one JSON object per line, in
//! order). `--evaluate N` scores the committed networks on a held-out synthetic test of rotated
//! touch trajectories on curved parts (N symbols per class) and `--distortion N` compares Isomap
//! with a plane projection.

use std::path::{Path, PathBuf};

use estimator::recognize::eval::{
    TestConfig, WriterSet, confused_pairs, distortion_study, rotation_curve, score, test_set,
};
use estimator::recognize::{Charset, Recognizer};
use estimator::touch::{NoBuiltinLinks, TouchFile};
use serde_json::{Value, json};

use crate::{CliError, Common, Output};
use files::config;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CharsetArg {
    Digits,
    Letters,
    All,
}

impl From<CharsetArg> for Charset {
    fn from(c: CharsetArg) -> Self {
        match c {
            CharsetArg::Digits => Charset::Digits,
            CharsetArg::Letters => Charset::Letters,
            CharsetArg::All => Charset::All,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelArg {
    Gcnn,
    Cnn,
}

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Touch trajectory files (docs/ARCHITECTURE.md, "Files a user writes").
    pub files: Vec<PathBuf>,
    /// Which answers are allowed.
    #[arg(long, value_enum, default_value = "all")]
    pub charset: CharsetArg,
    /// Use these weights instead of the built-in ones.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// The built-in network to use.
    #[arg(long, value_enum, default_value = "gcnn")]
    pub model: ModelArg,
    /// With --evaluate: the baseline's weights instead of the built-in plain CNN.
    #[arg(long)]
    pub baseline_weights: Option<PathBuf>,
    /// Score both built-in networks on a rotated touch test, N symbols per class, and their
    /// accuracy against rotation angle.
    #[arg(long)]
    pub evaluate: Option<usize>,
    /// With --evaluate: whose writing — `test` (writer B, for reporting), `validation` or
    /// `heldout-a` (the first round's test; both for choosing) or `legacy` (the first,
    /// in-distribution test).
    #[arg(long, default_value = "test")]
    pub set: String,
    /// With --evaluate: designs per class for the accuracy-vs-angle curve (0 = skip).
    #[arg(long, default_value_t = 20)]
    pub curve: usize,
    /// With --evaluate: threads for the touch pipeline (the figures do not depend on it).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Compare Isomap with plane projection on N noise-free symbols per part.
    #[arg(long)]
    pub distortion: Option<usize>,
    /// Write random symbols on the `sara` arm and read them end to end through the intrinsic
    /// sense of touch (joint torques + F/T → momentum observer → localization → touch
    /// trajectory → recognition); prints truth and reading per symbol.
    #[arg(long)]
    pub demo: bool,
    /// With --demo: how many symbols to write.
    #[arg(long, default_value_t = 6)]
    pub symbols: usize,
    /// With --demo: key poses (e.g. `scenarios/configs/keypose_digits.toml`); digits only are
    /// written, and after each one the arm moves to the key pose named by the digit it read.
    #[arg(long)]
    pub keyposes: Option<PathBuf>,
    /// With --demo: record the recognized symbols (`/touch/symbols`) to an MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

fn recognizer(args: &Args) -> Result<Recognizer, CliError> {
    match &args.weights {
        Some(p) => {
            let bytes = std::fs::read(p).map_err(|e| {
                CliError::input(format!("{}: cannot read weights: {e}", p.display()))
            })?;
            Recognizer::from_safetensors(&bytes)
                .map_err(|e| CliError::input(format!("{}: {e}", p.display())))
        }
        None => match args.model {
            ModelArg::Gcnn => Recognizer::builtin(),
            ModelArg::Cnn => Recognizer::builtin_plain(),
        }
        .map_err(|e| CliError::runtime(format!("built-in weights: {e}"))),
    }
}

/// Read a touch file; a JSON error names file, line and column, and says when a number is NaN or
/// infinite (which JSON cannot hold).
pub fn load_touch(path: &Path) -> Result<TouchFile, CliError> {
    let text = config::read_text(path)?;
    let origin = path.display().to_string();
    let file: TouchFile = serde_json::from_str(&text).map_err(|e| {
        let (line, col) = (e.line(), e.column());
        let at = text.lines().nth(line.saturating_sub(1)).map(|l| l.chars().skip(col.saturating_sub(1)).collect::<String>());
        let at = at.unwrap_or_default();
        let bad = ["NaN", "nan", "-NaN", "Infinity", "-Infinity", "inf", "-inf"].iter().find(|t| at.starts_with(*t));
        match bad {
            Some(t) => CliError::input(format!("{origin}:{line}:{col}: `{t}` is not a number (coordinates and forces must be finite)")),
            None if e.is_syntax() || e.is_eof() => CliError::input(format!("{origin}:{line}:{col}: not valid JSON: {e}")),
            None => CliError::input(format!("{origin}:{line}:{col}: {e}")),
        }
    })?;
    file.validate()
        .map_err(|e| CliError::input(format!("{origin}: {e}")))?;
    Ok(file)
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    crate::cmd::at_most("symbols", args.symbols, 10_000)?;
    crate::cmd::at_most("evaluate", args.evaluate.unwrap_or(0), 10_000)?;
    crate::cmd::at_most("curve", args.curve, 10_000)?;
    crate::cmd::at_most("threads", args.threads.max(1), 256)?;
    crate::cmd::at_most("distortion", args.distortion.unwrap_or(0), 10_000)?;
    if args.demo {
        return demo::run(args, common);
    }
    if args.evaluate.is_some() || args.distortion.is_some() {
        return evaluate(args, common);
    }
    if args.files.is_empty() {
        return Err(CliError::input(
            "no touch trajectory file given (or use --evaluate N / --distortion N)",
        ));
    }
    let rec = recognizer(args)?;
    let charset: Charset = args.charset.into();
    let mut objects = Vec::new();
    let mut human = String::new();
    for path in &args.files {
        let file = load_touch(path)?;
        let found = rec
            .recognize(&file, &NoBuiltinLinks, charset)
            .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        let Some(first) = found.first() else {
            return Err(CliError::input(format!(
                "{}: no symbol found",
                path.display()
            )));
        };
        human.push_str(&format!(
            "{}: {} ({:.0} %; then {})\n",
            path.display(),
            first.label,
            100.0 * first.confidence,
            first
                .top3
                .iter()
                .skip(1)
                .map(|c| format!("{} {:.0} %", c.label, 100.0 * c.confidence))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        objects.push(json!({
            "file": path.display().to_string(),
            "label": first.label,
            "confidence": first.confidence,
            "top3": first.top3,
            "symbols": found.len(),
        }));
    }
    let json = if objects.len() == 1 {
        objects.remove(0)
    } else {
        Value::Array(objects)
    };
    Ok(Output { json, human })
}

fn evaluate(args: &Args, common: &Common) -> Result<Output, CliError> {
    let mut out = json!({});
    let mut human = String::new();
    if let Some(n) = args.evaluate {
        let gcnn = recognizer(&Args {
            model: ModelArg::Gcnn,
            ..args.clone()
        })?;
        let cnn = match &args.baseline_weights {
            Some(p) => recognizer(&Args {
                weights: Some(p.clone()),
                ..args.clone()
            })?,
            None => Recognizer::builtin_plain()
                .map_err(|e| CliError::runtime(format!("built-in weights: {e}")))?,
        };
        let set_kind: WriterSet = args.set.parse().map_err(CliError::input)?;
        let cfg = TestConfig {
            per_class: n,
            seed: common.seed,
            set: set_kind,
            threads: args.threads,
            ..TestConfig::default()
        };
        human.push_str(&format!("writer set: {}\n", args.set));
        let mut results = Vec::new();
        // the images depend only on the pipeline, which both networks share
        let set = test_set(&cfg, Charset::All, &gcnn);
        for (name, rec) in [("gcnn", &gcnn), ("cnn", &cnn)] {
            for cs in [Charset::Digits, Charset::Letters, Charset::All] {
                let sc = score(rec, &set, cs);
                human.push_str(&format!(
                    "{name} {:?}: {:.1} % of {} (top 3: {:.1} %; cylinder {:.1} %, sphere {:.1} %, refused {})\n",
                    cs,
                    100.0 * sc.accuracy,
                    sc.samples,
                    100.0 * sc.top3_accuracy,
                    100.0 * sc.accuracy_cylinder,
                    100.0 * sc.accuracy_sphere,
                    sc.refused
                ));
                let pairs = confused_pairs(&sc, 6);
                if cs == Charset::All {
                    let text: Vec<String> = pairs
                        .iter()
                        .map(|(a, b, k)| format!("{a}/{b} {k}"))
                        .collect();
                    human.push_str(&format!("  most confused pairs: {}\n", text.join(", ")));
                } else {
                    human.push_str(&confusion_text(&sc.labels, &sc.confusion));
                }
                let mut r = json!({ "model": name, "score": sc, "confused_pairs": pairs });
                if args.curve > 0 && cs != Charset::All {
                    let curve = rotation_curve(rec, set_kind, cs, args.curve, common.seed);
                    let acc: Vec<f64> = curve.iter().map(|a| a.accuracy).collect();
                    let (lo, hi) = acc
                        .iter()
                        .fold((1f64, 0f64), |(l, h), &a| (l.min(a), h.max(a)));
                    let text: Vec<String> = curve
                        .iter()
                        .map(|a| format!("{:.0}°:{:.1}", a.angle_deg, 100.0 * a.accuracy))
                        .collect();
                    human.push_str(&format!(
                        "  vs angle ({} each): {:.1}–{:.1} % (spread {:.1} points): {}\n",
                        curve.first().map_or(0, |a| a.samples),
                        100.0 * lo,
                        100.0 * hi,
                        100.0 * (hi - lo),
                        text.join(" ")
                    ));
                    r["rotation_curve"] = json!(curve);
                    r["rotation_spread"] = json!(hi - lo);
                }
                results.push(r);
            }
        }
        out["evaluation"] = json!(results);
    }
    if let Some(n) = args.distortion {
        let rows = distortion_study(n, common.seed, 0.05, 0.04);
        for r in &rows {
            human.push_str(&format!(
                "{} {}: stroke length error {:.2} %, angle error {:.2}°, scale {:.3} ({} symbols)\n",
                r.part,
                r.method,
                100.0 * r.stroke_length_error,
                r.angle_error_deg,
                r.scale,
                r.symbols
            ));
        }
        out["distortion"] = json!(rows);
    }
    Ok(Output { json: out, human })
}

fn confusion_text(labels: &[String], m: &[Vec<u32>]) -> String {
    let mut s = String::from("  true\\pred");
    for l in labels {
        s.push_str(&format!("{l:>5}"));
    }
    s.push('\n');
    for (l, row) in labels.iter().zip(m) {
        s.push_str(&format!("  {l:>9}"));
        for v in row {
            s.push_str(&format!("{v:>5}"));
        }
        s.push('\n');
    }
    s
}

/// `--demo`: symbols written on the simulated `sara` arm, sensed intrinsically and read.
pub mod demo {
    use std::collections::BTreeMap;
    use std::path::Path;

    use apps::symbols::{KeyPoseMoves, SymbolRead, SymbolsPlan};
    use body::builtin::sara::sara;
    use control::trajectory::KeyPoses;
    use engine::writer::{WritingWorld, Written};
    use estimator::recognize::{Charset, font};
    use serde::{Deserialize, Serialize};
    use serde_json::json;

    use super::Args;

    use crate::{CliError, Common, Output};
    use engine::observe::{LabelScore, ObservationSink};
    use files::config;

    /// The key-pose file: joint-space targets named by the digit that sends the arm there.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct KeyPoseFile {
        /// Peak joint speed of a move (rad/s).
        pub omega_max_rad_s: f64,
        /// A move has arrived when every joint is this close (rad).
        pub accuracy_rad: f64,
        /// Pose per label (`"0"` … `"8"`), one value per joint of `sara` (rad).
        pub poses: BTreeMap<String, Vec<f64>>,
    }

    /// One written symbol and what was read.
    #[derive(Debug, Clone, PartialEq, Serialize)]
    pub struct DemoSymbol {
        pub truth: String,
        /// `None` when the pipeline refused the trajectory (`error` says why).
        pub read: Option<String>,
        pub confidence: f64,
        pub top3: Vec<LabelScore>,
        pub error: Option<String>,
        /// The link written on (the writer's truth).
        pub link: String,
        /// The link the robot's estimates named most often: the surface it read the symbol on.
        pub read_link: Option<String>,
        pub rotation_deg: f64,
        pub height_mm: f64,
        /// When writing started and when the robot read it (simulated time; `None`: the robot
        /// read nothing for this symbol).
        pub t_start_s: f64,
        pub t_read_s: Option<f64>,
        /// Samples in the touch trajectory built from the intrinsic contact estimates, and how
        /// many of them carried a contact estimate.
        pub samples: usize,
        pub estimated: usize,
        /// Mean distance of the estimated contact points from the true ones (mm).
        pub loc_err_mm: Option<f64>,
        /// With key poses: the pose the arm moved to after reading, and whether it arrived.
        pub moved_to: Option<String>,
        pub arrived: Option<bool>,
    }

    fn rt(e: impl std::fmt::Display) -> CliError {
        CliError::runtime(e.to_string())
    }

    /// Each written symbol with the robot's first read that began while it was being written or
    /// before the next one began.
    fn pair(written: &[Written], reads: &[SymbolRead]) -> Vec<DemoSymbol> {
        written
            .iter()
            .enumerate()
            .map(|(i, w)| {
                let next = written.get(i + 1).map_or(f64::INFINITY, |n| n.t_start_s);
                let r = reads
                    .iter()
                    .find(|r| r.t_first_s >= w.t_start_s && r.t_first_s < next);
                DemoSymbol {
                    truth: w.truth.clone(),
                    read: r.and_then(|r| r.read.clone()),
                    confidence: r.map_or(0.0, |r| r.confidence),
                    top3: r.map(|r| r.top3.clone()).unwrap_or_default(),
                    error: match r {
                        Some(r) => r.error.clone(),
                        None => Some("the robot read nothing while it was written".into()),
                    },
                    link: w.link.clone(),
                    read_link: r.and_then(|r| r.read_link.clone()),
                    rotation_deg: w.rotation_deg,
                    height_mm: w.height_mm,
                    t_start_s: w.t_start_s,
                    t_read_s: r.map(|r| r.t_read_s),
                    samples: r.map_or(0, |r| r.samples),
                    estimated: r.map_or(0, |r| r.estimated),
                    loc_err_mm: w.loc_err_mm,
                    moved_to: r.and_then(|r| r.moved_to.clone()),
                    arrived: r.and_then(|r| r.arrived),
                }
            })
            .collect()
    }

    pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
        let mut outputs =
            adapters::outputs::Outputs::open(args.record.as_deref(), &args.bus, "sara")?;
        if outputs.is_empty() {
            return run_with_sink(args, common, None);
        }
        let out = run_with_sink(args, common, Some(&mut outputs))?;
        outputs.finish()?;
        Ok(out)
    }

    fn load_keyposes(path: &Path, dof: usize) -> Result<(KeyPoses, f64, f64), CliError> {
        let f: KeyPoseFile = config::load_toml(path)?;
        let poses = KeyPoses::new(dof, f.poses)
            .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        for (what, v) in [
            ("omega_max_rad_s", f.omega_max_rad_s),
            ("accuracy_rad", f.accuracy_rad),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CliError::input(format!(
                    "{}: {what} must be a positive number, not {v}",
                    path.display()
                )));
            }
        }
        Ok((poses, f.omega_max_rad_s, f.accuracy_rad))
    }

    /// [`run`] with the recognized symbols going to `sink`.
    pub fn run_with_sink(
        args: &Args,
        common: &Common,
        sink: Option<&mut dyn ObservationSink>,
    ) -> Result<Output, CliError> {
        let robot = sara().map_err(rt)?;
        let keyposes = match &args.keyposes {
            Some(p) => Some(load_keyposes(p, robot.dof())?),
            None => None,
        };
        let rec = super::recognizer(args)?;
        let charset: Charset = args.charset.into();
        // the classes to write: digits only with key poses, else those of --charset
        let classes: Vec<usize> = (0..font::CLASSES.len())
            .filter(|&c| {
                if keyposes.is_some() {
                    Charset::Digits.allows(c)
                } else {
                    charset.allows(c)
                }
            })
            .collect();
        let mut world = WritingWorld::new(&robot, args.symbols, classes, common.seed, sink)?;
        // what the robot knows of itself: its model (here exact) and its sixteen sensors
        let plan = SymbolsPlan {
            model: WritingWorld::layout(&robot).map_err(rt)?,
            rate_hz: world.rate_hz(),
            recognizer: &rec,
            charset,
            keyposes: keyposes.map(|(poses, omega, acc)| KeyPoseMoves {
                poses,
                omega_max_rad_s: omega,
                accuracy_rad: acc,
            }),
        };
        let run = apps::symbols::run(&mut world, plan).map_err(rt)?;
        let (written, final_q, simulated_s) = world.finish()?;
        let out = pair(&written, &run.reads);
        let correct = out
            .iter()
            .filter(|s| s.read.as_deref() == Some(s.truth.as_str()))
            .count();
        let mut human = format!(
            "{} symbols written on sara, read through the intrinsic sense of touch: {correct} right\n",
            out.len()
        );
        for s in &out {
            human.push_str(&format!(
                "  {:<11} truth {}  read {}  ({:.0} %, rotated {:.0}°, {} mm, contact error {})",
                s.link,
                s.truth,
                s.read.as_deref().unwrap_or("-"),
                100.0 * s.confidence,
                s.rotation_deg,
                s.height_mm.round(),
                s.loc_err_mm
                    .map_or("-".to_string(), |e| format!("{e:.1} mm")),
            ));
            if s.read_link.as_deref() != Some(s.link.as_str()) {
                let on = s.read_link.as_deref().unwrap_or("no link");
                human.push_str(&format!("  [read on {on}]"));
            }
            if let Some(e) = &s.error {
                human.push_str(&format!("  [{e}]"));
            }
            if let Some(m) = &s.moved_to {
                human.push_str(&format!(
                    "  → key pose {m}{}",
                    if s.arrived == Some(true) {
                        ""
                    } else {
                        " (not reached)"
                    }
                ));
            }
            human.push('\n');
        }
        Ok(Output {
            json: json!({
                "symbols": out,
                "correct": correct,
                "final_q_rad": final_q,
                "simulated_s": simulated_s,
                "reads_without_a_symbol": run.reads.len().saturating_sub(
                    out.iter().filter(|s| s.t_read_s.is_some()).count()),
            }),
            human,
        })
    }
}
