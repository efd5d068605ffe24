//! The engine's side of the buttons scenario: what the robot side knows before it starts (its
//! section, its own model, the skin calibration) and the scenario's world to run it against.

use apps::buttons::{ButtonsReport, ButtonsSection, buttons_robot, validate};
use files::CliError;
use robot::{RobotLink, SkinCalibration};

use crate::grasp::{calibration_for, robot_model};
use crate::link::{EngineWorld, ServeConfig};
use crate::observe::ObservationSink;
use crate::scenario::Loaded;

/// Run a buttons scenario; every observation and the `Observation::Button` events go to `sink`.
pub fn run_buttons(
    l: &Loaded,
    seed: u64,
    sink: &mut dyn ObservationSink,
    calibration: Option<&SkinCalibration>,
) -> Result<ButtonsReport, CliError> {
    let (b, robot, cal) = buttons_setup(l, seed, calibration)?;
    let mut world = EngineWorld::new(l, seed, ServeConfig::of(l)?, sink);
    let r = buttons_robot(&mut world, l.source(), b, &robot, &cal, duration_s(l));
    r.map_err(|e| world.take_error().unwrap_or(e))
}

/// What the robot side of a buttons scenario knows before it starts: the section (checked), its
/// own model and the skin calibration.
fn buttons_setup<'l>(
    l: &'l Loaded,
    seed: u64,
    calibration: Option<&SkinCalibration>,
) -> Result<(&'l ButtonsSection, body::Robot, SkinCalibration), CliError> {
    let b = l
        .file
        .buttons
        .as_ref()
        .ok_or_else(|| CliError::input(format!("{}: no [buttons] section", l.origin)))?;
    validate(l.source(), b)?;
    let robot = robot_model(l)?;
    let cal = calibration_for(l, seed, calibration)?;
    cal.check_links(robot.links.iter().map(|k| k.name.as_str()))
        .map_err(|e| CliError::input(e.0))?;
    Ok((b, robot, cal))
}

/// The robot side of a buttons scenario against a world in another process (`--world`).
pub fn run_buttons_remote(
    l: &Loaded,
    seed: u64,
    link: &mut dyn RobotLink,
    calibration: Option<&SkinCalibration>,
) -> Result<ButtonsReport, CliError> {
    let (b, robot, cal) = buttons_setup(l, seed, calibration)?;
    buttons_robot(link, l.source(), b, &robot, &cal, duration_s(l))
}

/// How long the scene runs (`[run] duration_s`).
fn duration_s(l: &Loaded) -> f64 {
    l.file.run.unwrap_or_default().duration_s
}
