//! Key poses taught by proximity guidance, the robot's side (001 §5.3, §6.2: "All key poses for
//! the grasping application have been taught via the pre-contact sensor").
//!
//! The robot first explores its sensory-motor map alone ([`explore_map`], in the postures of
//! [`crate::explore::key_poses`]: it does not know the key poses yet). In the scene it then runs
//! proximity guidance only: every cell gets the `proximity` gain (force inhibited; the quiet cells
//! nothing), no trajectory, so ω = ω_tactile of 001 eq. 14 through the learnt map, and a hand
//! near a cell makes the arm evade it. The lead cells seek instead (−P_P, 001 eq. 14 "negative
//! inverts") while a pose whose `leads` flag is set is taught: the robot knows which pose it
//! stores next. Each time it is patted on its pat cells (a force event rising to ≥ low, 001
//! Table 3) it stores its encoders under the next pose name.
//!
//! Everything here comes over the [`RobotLink`]: the skin by cell ID, the encoders. The person who
//! teaches is part of the world; the robot tells it when it is ready (state `teach`/`ready`).

use control::reaction::{CellGains, CellReading, ModalityGain, ReactionController};
use control::trajectory::KeyPoses;
use files::CliError;
use robot::{RobotLink, SkinCalibration, Stage, StateChange};

use crate::explore::{LearntBody, explore_map};
use crate::host::{HostView, Ticker, wait_for_network};

/// What the robot needs to be taught: its cells by role (from its touch areas), its gains, and
/// how long it waits to be taught.
#[derive(Debug, Clone)]
pub struct TeachRobot {
    /// A pat here stores the current pose.
    pub pat_cells: Vec<u16>,
    /// Cells that do not react while teaching.
    pub quiet_cells: Vec<u16>,
    /// Cells that seek (−P_P) while a pose with `leads[i]` is taught.
    pub lead_cells: Vec<u16>,
    /// One per pose to teach, in teaching order: whether the lead cells seek while it is taught.
    pub leads: Vec<bool>,
    /// Proximity guidance (t_P, P_P).
    pub proximity: ModalityGain,
    pub omega_limit_rad_s: f64,
    /// The postures the robot explores its map in.
    pub explore: KeyPoses,
    /// The longest the robot waits in the scene for all its poses (s).
    pub duration_s: f64,
}

/// What the robot stored.
#[derive(Debug, Clone, PartialEq)]
pub struct Taught {
    /// Per pose in teaching order: the robot's time of the pat (s) and its encoders (rad).
    pub stored: Vec<(f64, Vec<f64>)>,
    /// Largest commanded joint speed (rad/s).
    pub max_omega_rad_s: f64,
    /// The robot's time spent exploring alone.
    pub explore_time_s: f64,
    /// Scene time when the guidance began and when the robot stopped (s).
    pub start_s: f64,
    pub end_s: f64,
}

/// Explore alone, then be taught in the scene (see the module doc). Not all poses stored within
/// `duration_s` is an error that says how many were.
pub fn teach_poses(
    link: &mut dyn RobotLink,
    cfg: &TeachRobot,
    cal: &SkinCalibration,
) -> Result<Taught, CliError> {
    let LearntBody {
        map,
        view: learnt,
        explore_time_s,
        ..
    } = {
        let mut t = Ticker::start(link, Stage::Alone)?;
        explore_map(&mut t, &cfg.explore, cal)?
    };
    let mut t = Ticker::start(link, Stage::Scene)?;
    let mut view = HostView::default();
    let mut input = wait_for_network(&mut t, &mut view, cal)?;
    view.baseline = learnt.baseline;
    view.tile_baseline = learnt.tile_baseline;
    t.publish(StateChange {
        t_ns: input.t_ns,
        source: "teach".into(),
        state: "ready".into(),
        detail: format!("{} poses", cfg.leads.len()),
    })?;

    let mut reaction =
        ReactionController::new(CellGains::new(ModalityGain::INHIBITED, cfg.proximity));
    // the pat area only signals
    reaction.set_cells(cfg.pat_cells.iter().copied(), CellGains::INHIBITED);
    reaction.set_cells(cfg.quiet_cells.iter().copied(), CellGains::INHIBITED);
    let seek = ModalityGain::new(cfg.proximity.threshold, -cfg.proximity.gain);
    let lead_gains = CellGains::new(ModalityGain::INHIBITED, seek);
    let evade_gains = CellGains::new(ModalityGain::INHIBITED, cfg.proximity);
    let mut leading = None;
    let start_s = input.time_s();
    let mut cmd = vec![0.0; t.dof()];
    let mut max_omega_rad_s: f64 = 0.0;
    let mut pressed = false;
    let mut stored: Vec<(f64, Vec<f64>)> = Vec::new();
    loop {
        let now = input.time_s();
        let q = &input.encoders.q_rad;
        let lead_now = cfg.leads.get(stored.len()).copied().unwrap_or(false);
        if leading != Some(lead_now) {
            let g = if lead_now { lead_gains } else { evade_gains };
            reaction.set_cells(cfg.lead_cells.iter().copied(), g);
            leading = Some(lead_now);
        }
        for ev in view.events.drain(..) {
            let pat = ev.modality == cells::events::Modality::Force
                && cfg.pat_cells.contains(&ev.cell_id)
                && ev.level >= 1;
            if pat && !pressed {
                pressed = true;
                stored.push((now, q.clone()));
            }
        }
        let released = cfg
            .pat_cells
            .iter()
            .all(|c| view.force_level.get(c).copied().unwrap_or(0) == 0);
        if pressed && released {
            pressed = false;
        }
        if stored.len() >= cfg.leads.len() && !pressed {
            break;
        }
        if now - start_s >= cfg.duration_s {
            return Err(CliError::runtime(format!(
                "teaching did not finish within run.duration_s = {} s: {} of {} poses stored",
                cfg.duration_s,
                stored.len(),
                cfg.leads.len()
            )));
        }
        view.tile = map.nearest_tile(q).ok().map(|tile| tile.name.clone());
        let readings: Vec<CellReading> = view.readings.values().copied().collect();
        let omega = reaction
            .omega_tactile(&map, q, &readings)
            .map_err(|e| CliError::runtime(format!("reaction: {e}")))?;
        for (c, w) in cmd.iter_mut().zip(omega.iter()) {
            *c = w.clamp(-cfg.omega_limit_rad_s, cfg.omega_limit_rad_s);
        }
        max_omega_rad_s = max_omega_rad_s.max(omega.amax());
        input = t.velocity(&cmd)?;
        view.take(&input);
    }
    Ok(Taught {
        stored,
        max_omega_rad_s,
        explore_time_s,
        start_s,
        end_s: input.time_s(),
    })
}
