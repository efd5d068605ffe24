//! `hexskin calibrate SCENARIO.toml --out CAL.toml [--error-mm 2] [--error-deg 2]`: the skin
//! calibration file of a scenario's skin — what a real robot's 3D reconstruction of its skin
//! delivers: every cell by ID, its link and its pose in the link, with the reconstruction's
//! error (RMS, drawn per cell from `--seed`). The network is organized first, so the IDs are
//! the ones the host gives out for this seed.

use std::path::{Path, PathBuf};

use robot::SkinCalibration;
use serde_json::json;

use engine::calibrate::{self, CalibrationNoise};

use crate::{CliError, Common, Output};
use engine::cosim::CoSim;
use files::config;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// A scenario file with a `[robot]` (any scenario `run`, `grasp` or `buttons` takes).
    pub scenario: PathBuf,
    /// Where to write the calibration (TOML); written atomically.
    #[arg(long, value_name = "CAL.toml")]
    pub out: PathBuf,
    /// RMS position error of the reconstruction (mm).
    #[arg(long, default_value_t = 2.0)]
    pub error_mm: f64,
    /// RMS rotation error of the reconstruction (degrees).
    #[arg(long, default_value_t = 2.0)]
    pub error_deg: f64,
}

/// Read a calibration file given on the command line, if any.
pub fn load_opt(path: Option<&Path>) -> Result<Option<SkinCalibration>, CliError> {
    let Some(p) = path else { return Ok(None) };
    let text = config::read_text(p)?;
    SkinCalibration::parse(&text, &p.display().to_string())
        .map(Some)
        .map_err(|e| CliError::input(e.0))
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    for (flag, v, max) in [
        ("--error-mm", args.error_mm, 100.0),
        ("--error-deg", args.error_deg, 90.0),
    ] {
        if !(v.is_finite() && (0.0..=max).contains(&v)) {
            return Err(CliError::input(format!(
                "{flag}: a number in [0, {max}], got {v}"
            )));
        }
    }
    let l = engine::scenario::load(&args.scenario)?;
    let mut cosim = CoSim::from_scenario(&l.scenario(true), common.seed)?;
    let ids = calibrate::organize(&mut cosim)?;
    let noise = CalibrationNoise {
        position_rms_m: args.error_mm * 1e-3,
        rotation_rms_rad: args.error_deg.to_radians(),
    };
    let source = format!(
        "hexskin calibrate {} --seed {} ({})",
        args.scenario.display(),
        common.seed,
        noise.describe()
    );
    let cal = calibrate::export(&cosim, &ids, noise, common.seed, source)?;
    let skin_cells = ids.len();
    let without_id = ids.iter().filter(|&&id| id == 0).count();
    config::write_atomic(&args.out, cal.to_toml().as_bytes())?;
    let json = json!({
        "out": args.out.display().to_string(),
        "robot": cal.robot,
        "cells": cal.len(),
        "skin_cells": skin_cells,
        "cells_without_id": without_id,
        "error_mm": args.error_mm,
        "error_deg": args.error_deg,
    });
    let mut human = format!(
        "{}: {} cells of {} calibrated ({})\n",
        args.out.display(),
        cal.len(),
        cal.robot,
        noise.describe()
    );
    if without_id > 0 {
        human.push_str(&format!(
            "  {without_id} of {skin_cells} cells got no ID from the host and are not listed\n"
        ));
    }
    Ok(Output { json, human })
}
