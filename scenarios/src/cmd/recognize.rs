//! `hexskin recognize`: read symbols written on the robot surface (000, issue 7).
//!
//! `hexskin recognize FILE.json… [--charset digits|letters|all] [--json]` prints, per file,
//! `{file, label, confidence, top3, symbols}` (with several files, one JSON object per line, in
//! order). `--evaluate N` scores the committed networks on a held-out synthetic test of rotated
//! touch trajectories on curved parts (N symbols per class) and `--distortion N` compares Isomap
//! with a plane projection.

use std::path::{Path, PathBuf};

use estimator::recognize::eval::{TestConfig, distortion_study, score, test_set};
use estimator::recognize::{Charset, Recognizer};
use estimator::touch::{NoBuiltinLinks, TouchFile};
use serde_json::{Value, json};

use crate::{CliError, Common, Output, config};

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
    /// Touch trajectory files (SPEC §7.4).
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
    /// Score both built-in networks on a held-out rotated touch test, N symbols per class.
    #[arg(long)]
    pub evaluate: Option<usize>,
    /// Compare Isomap with plane projection on N noise-free symbols per part.
    #[arg(long)]
    pub distortion: Option<usize>,
    /// Write random symbols on the `sara` arm and read them end to end (needs the intrinsic-touch
    /// simulation, not wired yet).
    #[arg(long)]
    pub demo: bool,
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
    if args.demo {
        return Err(CliError::runtime(
            "--demo needs the intrinsic-touch simulation of the sara arm, which is not wired into recognition yet",
        ));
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
        let cfg = TestConfig {
            per_class: n,
            seed: common.seed,
            ..TestConfig::default()
        };
        let mut results = Vec::new();
        for cs in [Charset::Digits, Charset::Letters] {
            // the images depend only on the pipeline, which both networks share
            let set = test_set(&cfg, cs, &gcnn);
            for (name, rec) in [("gcnn", &gcnn), ("cnn", &cnn)] {
                let sc = score(rec, &set, cs);
                human.push_str(&format!(
                    "{name} {:?}: {:.1} % of {} (cylinder {:.1} %, sphere {:.1} %, refused {})\n",
                    cs,
                    100.0 * sc.accuracy,
                    sc.samples,
                    100.0 * sc.accuracy_cylinder,
                    100.0 * sc.accuracy_sphere,
                    sc.refused
                ));
                human.push_str(&confusion_text(&sc.labels, &sc.confusion));
                results.push(json!({ "model": name, "score": sc }));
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
