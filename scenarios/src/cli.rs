//! The `hexskin` command line (README.md): parse, dispatch to `cmd::*`, print, exit.
//!
//! Every subcommand takes `--seed N` and `--json` (one JSON object on stdout and nothing else);
//! bad input is a one-line error on stderr and exit code 2.

use clap::{Parser, Subcommand};

use crate::{CliError, cmd};

/// Options every subcommand shares.
#[derive(Debug, Clone, clap::Args)]
pub struct Common {
    /// Seed of every random draw: the same seed gives the same output.
    #[arg(long, global = true, default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object on stdout and nothing else.
    #[arg(long, global = true)]
    pub json: bool,
}

/// What a subcommand hands back: the JSON report and the human-readable text.
#[derive(Debug, Clone)]
pub struct Output {
    pub json: serde_json::Value,
    pub human: String,
}

#[derive(Debug, Parser)]
#[command(
    name = "hexskin",
    version,
    about = "Emulate a distributed robot skin and control a robot with it"
)]
struct Cli {
    #[command(flatten)]
    common: Common,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Build, self-organize and load a skin network.
    Topology(cmd::topology::Args),
    /// Teach motions by touching: simulated teachers, a scripted session (JSON lines) or the zenoh
    /// interaction API (`--serve`).
    Teach(cmd::teach::Args),
    /// Print what arrives on the zenoh bus, one line per sample.
    Watch(cmd::watch::Args),
    /// Run a scenario file: robot, skin, network and world in one co-simulation.
    Run(cmd::run::Args),
    /// Run one share of a skin's patches for a coordinator (`run`/`topology` with --shards).
    Shard(cmd::shard::Args),
    /// Read symbols written on the robot surface (touch trajectory files).
    Recognize(cmd::recognize::Args),
    /// Train the recognition networks from data (MNIST digits + synthetic letters).
    Train(cmd::train::Args),
    /// Kinematic self-exploration: activity matrix, kinematic tree and sensory-motor map (001 §4).
    Explore(cmd::explore::Args),
    /// Touches on the sara arm localized by the skin and by the intrinsic sense of touch.
    Localize(cmd::localize::Args),
    /// The whole-body hug grasp (001 §6) of a shipped object scenario or a scenario file.
    Grasp(cmd::grasp::Args),
    /// Virtual buttons and sliders on the skin: a scripted teach-and-press sequence (000).
    Buttons(cmd::buttons::Args),
    /// Key poses of the grasp taught kinesthetically by proximity guidance (001 §5.3, §6.2).
    TeachPoses(cmd::teach_poses::Args),
    /// Write a skin calibration file (cell ID -> link and pose in the link) for a scenario's
    /// skin, with a reconstruction's error.
    Calibrate(cmd::calibrate::Args),
    /// List the shipped scenarios and where they are read from, or extract a copy to edit.
    Scenarios(cmd::scenarios::Args),
    /// Rewrite a recording cut off by a crash as a complete MCAP.
    Recover(cmd::recover::Args),
    /// The skin a robot gets (its own, or the default tiling of its links' geometry, meshes
    /// included), summarized and written out as a scenario file to edit.
    Skin(cmd::skin::Args),
}

/// Log lines (`tracing`) go to stderr, filtered by `RUST_LOG` (default: warnings only), e.g.
/// `RUST_LOG=hexskin::grasp=debug` for the grasp's per-step trace.
fn init_logging() {
    use tracing_subscriber::EnvFilter;
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn,zenoh=error"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(true)
        .try_init();
}

/// Write to stdout; a reader that went away (`hexskin … | head`) ends the output quietly instead
/// of a panic.
fn print_quietly(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
}

/// Parse the process arguments, run, print; returns the exit code.
pub fn main() -> i32 {
    init_logging();
    // Ctrl-C / SIGTERM: the loops stop at their next step and what is open is finished
    if let Err(e) = files::interrupt::install() {
        tracing::warn!("cannot install the signal handlers: {e}");
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            if !e.use_stderr() {
                // --help, --version
                let _ = e.print();
                return 0;
            }
            // bad arguments: one line (clap's own text spreads over several)
            eprintln!("hexskin: {}", one_line_clap_error(&e.render().to_string()));
            return 2;
        }
    };
    match dispatch(&cli) {
        Ok(out) => {
            let mut text = String::new();
            if cli.common.json {
                // a JSON array (e.g. `recognize` with several files) prints one element per line
                let items: Vec<&serde_json::Value> = match &out.json {
                    serde_json::Value::Array(a) => a.iter().collect(),
                    v => vec![v],
                };
                for v in items {
                    text.push_str(&serde_json::to_string(v).unwrap_or_else(|_| "{}".into()));
                    text.push('\n');
                }
            } else {
                text.push_str(&out.human);
                if !text.ends_with('\n') {
                    text.push('\n');
                }
            }
            print_quietly(&text);
            0
        }
        Err(e) if e.code > 128 => {
            // interrupted: one line saying what was kept
            let kept = files::interrupt::kept_files();
            let kept = if kept.is_empty() {
                "nothing was open to keep".to_string()
            } else {
                format!("kept {}", kept.join(", "))
            };
            eprintln!("hexskin: {e}; {kept}");
            e.code
        }
        Err(e) => {
            eprintln!("hexskin: error: {e}");
            e.code
        }
    }
}

fn dispatch(cli: &Cli) -> Result<Output, CliError> {
    match &cli.command {
        Command::Localize(a) => cmd::localize::run(a, &cli.common),
        Command::Topology(a) => cmd::topology::run(a, &cli.common),
        Command::Teach(a) => cmd::teach::run(a, &cli.common),
        Command::Watch(a) => cmd::watch::run(a, &cli.common),
        Command::Run(a) if a.serve_robot => cmd::serve_robot::run(a, &cli.common),
        Command::Run(a) => cmd::run::run(a, &cli.common),
        Command::Shard(a) => cmd::shard::run(a, &cli.common),
        Command::Recognize(a) => cmd::recognize::run(a, &cli.common),
        Command::Train(a) => cmd::train::run(a, &cli.common),
        Command::Explore(a) => cmd::explore::run(a, &cli.common),
        Command::Grasp(a) => cmd::grasp::run(a, &cli.common),
        Command::Buttons(a) => cmd::buttons::run(a, &cli.common),
        Command::TeachPoses(a) => cmd::teach_poses::run(a, &cli.common),
        Command::Calibrate(a) => cmd::calibrate::run(a, &cli.common),
        Command::Scenarios(a) => cmd::scenarios::run(a, &cli.common),
        Command::Recover(a) => cmd::recover::run(a, &cli.common),
        Command::Skin(a) => cmd::skin::run(a, &cli.common),
    }
}

/// Fold clap's multi-line usage error into one line, dropping the "--help" hint.
fn one_line_clap_error(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect::<Vec<_>>()
        .join("; ")
}
