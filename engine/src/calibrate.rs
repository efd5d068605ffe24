//! Skin calibration files from the emulated skin (`hexskin calibrate`): what a real robot gets
//! from a 3D reconstruction of its skin — each cell's link and pose in the link, by cell ID —
//! with that reconstruction's error.
//!
//! The error is drawn per cell from `seed`: the position is offset by a vector of independent
//! normal components (σ = rms/√3 each, so the RMS of the offset's length is `position_rms_m`),
//! and the frame is turned by a rotation vector drawn the same way (RMS angle
//! `rotation_rms_rad`). The default, 2 mm and 2°, is the accuracy issue 17 asks to assume for a
//! reconstruction; zero gives the true mounting (for comparison runs only).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use robot::{CellCalibration, SkinCalibration};

use crate::CliError;
use crate::cosim::CoSim;
use crate::observe::NullSink;

/// The reconstruction's error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationNoise {
    pub position_rms_m: f64,
    pub rotation_rms_rad: f64,
}

impl Default for CalibrationNoise {
    fn default() -> Self {
        Self {
            position_rms_m: 0.002,
            rotation_rms_rad: 2f64.to_radians(),
        }
    }
}

impl CalibrationNoise {
    /// No error: the simulator's mounting itself.
    pub const EXACT: Self = Self {
        position_rms_m: 0.0,
        rotation_rms_rad: 0.0,
    };

    pub fn describe(&self) -> String {
        format!(
            "RMS error {:.2} mm, {:.2} deg",
            self.position_rms_m * 1e3,
            self.rotation_rms_rad.to_degrees()
        )
    }
}

/// Step `cosim` at rest until every cell has an ID from the host (at most 5 s simulated).
/// Returns the network ID of every skin cell in skin order (0: none was given).
pub fn organize(cosim: &mut CoSim) -> Result<Vec<u16>, CliError> {
    let zero = vec![0.0; cosim.world.robot().dof()];
    while cosim.world.time_s() < 5.0 {
        cosim.step(&zero, &mut NullSink)?;
        if cosim.sim.host.view_complete() && cosim.sim.cells.iter().all(|c| c.id() != 0) {
            break;
        }
    }
    let ids: Vec<u16> = cosim.sim.cells.iter().map(|c| c.id()).collect();
    if ids.iter().all(|&id| id == 0) {
        return Err(CliError::runtime(
            "the skin network did not organize within 5 s: no cell got an ID to calibrate",
        ));
    }
    Ok(ids)
}

/// The calibration of `cosim`'s skin: every cell with an ID, its link and its mounting pose with
/// the error of `noise` drawn from `seed`.
pub fn export(
    cosim: &CoSim,
    ids: &[u16],
    noise: CalibrationNoise,
    seed: u64,
    source: String,
) -> Result<SkinCalibration, CliError> {
    let bad = |what: &str, v: f64| {
        CliError::input(format!(
            "calibration error: {what} must be finite and >= 0, got {v}"
        ))
    };
    let pos = Normal::new(0.0, noise.position_rms_m / 3f64.sqrt())
        .map_err(|_| bad("position", noise.position_rms_m))?;
    let rot = Normal::new(0.0, noise.rotation_rms_rad / 3f64.sqrt())
        .map_err(|_| bad("rotation", noise.rotation_rms_rad))?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x6361_6c69_6272_6174);
    let robot = cosim.world.robot();
    let mut cells = Vec::new();
    for (i, c) in cosim.world.skin().cells().enumerate() {
        // drawn for every cell, with or without an ID, so one cell's ID does not move the others'
        let dp = Vector3::new(
            pos.sample(&mut rng),
            pos.sample(&mut rng),
            pos.sample(&mut rng),
        );
        let dr = Vector3::new(
            rot.sample(&mut rng),
            rot.sample(&mut rng),
            rot.sample(&mut rng),
        );
        let Some(&id) = ids.get(i).filter(|&&id| id != 0) else {
            continue;
        };
        let t = c.pose_in_link.translation.vector + dp;
        let r = UnitQuaternion::from_scaled_axis(dr) * c.pose_in_link.rotation;
        cells.push(CellCalibration {
            id,
            link: robot.links[c.link].name.clone(),
            pose_in_link: Isometry3::from_parts(Translation3::from(t), r),
            line: 0,
            entry: cells.len(),
        });
    }
    SkinCalibration::new(robot.name.clone(), source, cells)
        .map_err(|e| CliError::runtime(format!("calibration: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::cosim::testing::hrp2_touch as hrp2;

    /// Without error the calibration is the mounting itself; with the default error the cells'
    /// offsets have about the stated RMS, the same seed gives the same file, and the file reads
    /// back to the same calibration.
    #[test]
    fn export_has_the_stated_error_and_round_trips() {
        let mut c = hrp2();
        let ids = organize(&mut c).unwrap();
        assert!(ids.iter().all(|&id| id != 0), "{ids:?}");
        let exact = export(&c, &ids, CalibrationNoise::EXACT, 1, "t".into()).unwrap();
        assert_eq!(exact.len(), c.world.skin().cell_count());
        let noisy = export(&c, &ids, CalibrationNoise::default(), 1, "t".into()).unwrap();
        let (mut sq_m, mut sq_rad) = (0.0, 0.0);
        for (a, b) in exact.cells().iter().zip(noisy.cells()) {
            assert_eq!((a.id, &a.link), (b.id, &b.link));
            sq_m += (a.pose_in_link.translation.vector - b.pose_in_link.translation.vector)
                .norm_squared();
            sq_rad += a
                .pose_in_link
                .rotation
                .angle_to(&b.pose_in_link.rotation)
                .powi(2);
        }
        let n = exact.len() as f64;
        let (rms_mm, rms_deg) = ((sq_m / n).sqrt() * 1e3, (sq_rad / n).sqrt().to_degrees());
        assert!(
            (1.5..2.5).contains(&rms_mm),
            "RMS {rms_mm} mm over {n} cells"
        );
        assert!(
            (1.5..2.5).contains(&rms_deg),
            "RMS {rms_deg} deg over {n} cells"
        );
        let again = export(&c, &ids, CalibrationNoise::default(), 1, "t".into()).unwrap();
        assert_eq!(again.to_toml(), noisy.to_toml());
        let back = SkinCalibration::parse(&noisy.to_toml(), "cal.toml").unwrap();
        assert_eq!(back.to_toml(), noisy.to_toml());
        // the mounting's IDs are the ones the skin streams with
        assert!(noisy.check_map(&ids).unwrap().is_empty());
    }
}
