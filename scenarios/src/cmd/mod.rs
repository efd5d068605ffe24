//! One module per subcommand, and the arguments several share.

use std::path::PathBuf;

pub mod buttons;
pub mod calibrate;
pub mod explore;
pub mod grasp;
pub mod localize;
pub mod localize_buttons;
pub mod recognize;
pub mod recover;
pub mod run;
pub mod scenarios;
pub mod serve_robot;
pub mod shard;
pub mod sharding;
pub mod skin;
pub mod teach;
pub mod teach_poses;
pub mod teach_web;
pub mod topology;
pub mod train;
pub mod watch;

/// A count flag's bound, checked before anything is allocated or run: `--NAME N` with N above
/// `max` is a one-line error (exit 2).
pub fn at_most(flag: &str, v: usize, max: usize) -> Result<(), crate::CliError> {
    if v > max {
        return Err(crate::CliError::input(format!(
            "--{flag} {v}: at most {max}"
        )));
    }
    Ok(())
}

/// `--time-scale S` with `--runtime R`: S in (0, 1], and other than 1 only for the live runtime.
pub fn time_scale(s: f64, runtime: topology::Runtime) -> Result<f64, crate::CliError> {
    if !(s.is_finite() && s > 0.0 && s <= 1.0) {
        return Err(crate::CliError::input(format!(
            "bad --time-scale {s}: simulated seconds per wall second in (0, 1]"
        )));
    }
    if runtime == topology::Runtime::Sim && s != 1.0 {
        return Err(crate::CliError::input(
            "--time-scale paces the live runtime: use it with --runtime actors (sim runs in \
             simulated time)",
        ));
    }
    Ok(s)
}

/// `--threads N` for the sim's patches: N ≥ 1 threads, or 0 (every core, fewer for a small
/// skin) when the flag is absent. 0 or less given is a one-line error.
pub fn threads(flag: Option<i64>) -> Result<usize, crate::CliError> {
    match flag {
        Some(n) if n < 1 => Err(crate::CliError::input(format!(
            "--threads {n}: must be at least 1"
        ))),
        Some(n) => Ok(n as usize),
        None => Ok(0),
    }
}

/// What an app on the robot's side of the line (`grasp`, `buttons`) takes besides its scenario:
/// the skin calibration it knows its cells by, and optionally a world in another process.
#[derive(Debug, Clone, clap::Args)]
pub struct RobotSideArgs {
    /// The skin calibration the robot uses (cell ID -> link and pose, `hexskin calibrate
    /// --out`); default: one exported from the scenario's skin with 2 mm / 2 deg RMS error.
    #[arg(long, value_name = "CAL.toml")]
    pub calibration: Option<PathBuf>,
    /// Run the robot side only, against the world of `hexskin run FILE --serve-robot` reached at
    /// this zenoh endpoint (another process); the report then holds what the robot knows.
    #[arg(long, value_name = "ENDPOINT", conflicts_with_all = ["record", "zenoh"])]
    pub world: Option<String>,
    /// With --world: seconds to wait for the world to answer (the first `start` and each reply).
    #[arg(long, value_name = "S", default_value_t = 10.0, requires = "world")]
    pub world_timeout: f64,
}
