//! Structural exploration driver (001 §4.2.1, §4.2.5): a sans-IO state machine that moves one DoF
//! at a time by ±Δφ and turns the cells' averaged gravity vectors into the activity matrix (eq. 4).
//!
//! The driver owns no clock and no channel. The host calls [`StructuralExplorer::poll_command`]
//! at its control rate with the measured joint positions and sends the returned joint velocities
//! to the robot, and calls [`StructuralExplorer::handle_sample`] for every accelerometer sample
//! that arrives from the skin network, in any order, at any rate, with gaps.
//!
//! Schedule (times relative to the first poll): settle, average (the reference measurement); then
//! for every run (incremental, decremental, …) and every DoF in index order: move by ±Δφ with a
//! raised-cosine velocity profile, settle, average. Each move is judged by comparing the averages
//! just before and just after it; the runs are OR-ed (P = 2 in 001 §4.2.5).
//!
//! A translation (a prismatic DoF, [`StructuralExplorer::set_translational`]) turns no gravity
//! vector, so eq. 4 cannot see it; its cells feel it while it moves instead. The raised cosine
//! accelerates through the first half of the move and brakes through the second. Over the first
//! quarter a moved cell's mean acceleration exceeds its mean at rest by v(T/4)/(T/4) = √2·Δ·π/T²
//! along the axis (1.78 m/s² for the default Δ = 0.1 m, T = 0.5 s; the joint has then travelled
//! 15 % of Δ, so a short slide is not yet at its limit), an unmoved cell's by nothing but noise.
//! So a translational move is judged by that difference of means against the same lth, with the
//! window before the move as the rest (or by eq. 4, where that is larger: a joint driving a
//! linkage of mimic joints may turn some cells and carry others without turning them).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::activity::ActivityMatrix;
use crate::motion::{JointVelocityCommand, raised_cosine, track};
use crate::progress::{Phase, Progress};

/// Standard gravity (m/s²), the length the normalized gravity vectors are scaled to so that the
/// threshold `lth` is in m/s² as in 001 §4.2.5.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// Direction of one exploration run over all DoFs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunDirection {
    /// Every DoF moves by +Δφ and stays there.
    Incremental,
    /// Every DoF moves by −Δφ and stays there.
    Decremental,
}

impl RunDirection {
    fn sign(self) -> f64 {
        match self {
            RunDirection::Incremental => 1.0,
            RunDirection::Decremental => -1.0,
        }
    }
}

/// A threshold per move: `max(floor_mps2, fraction × the largest change of any cell in that
/// move)`. A rotation changes the normalized gravity vector of every cell behind the DoF by the
/// same amount, 2·sin(Δφ/2)·sin θ with θ the angle between axis and gravity, so all moved cells
/// share one change and the unmoved ones see only noise. A relative cut separates them even
/// when θ is small (an axis a few degrees off vertical), where the fixed lth may split a body
/// part; the floor keeps a truly vertical axis' column empty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelativeThreshold {
    /// Fraction of the move's largest change (0.1 = "10 % of the maximum change", 001 §4.2.5).
    pub fraction: f64,
    /// Lowest threshold (m/s²), a few times the noise of the averaged vectors.
    pub floor_mps2: f64,
}

impl Default for RelativeThreshold {
    fn default() -> Self {
        Self {
            fraction: 0.1,
            floor_mps2: 0.05,
        }
    }
}

/// Parameters of the structural exploration (defaults from 001 §4.2.5 where 001 gives a value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExplorerConfig {
    /// Position step Δφ per move (rad); 0.1 in 001.
    pub step_rad: f64,
    /// Duration of one move (s).
    pub move_s: f64,
    /// Settle time after a move before averaging starts (s); 0.5 in 001.
    pub settle_s: f64,
    /// Averaging window of the gravity vector (s); 1.0 in 001.
    pub averaging_s: f64,
    /// Binarizing threshold lth (m/s²) on the distance of the normalized gravity vectors scaled
    /// to standard gravity; 0.1 in 001 (10 % of the ≈1 m/s² change a 0.1 rad step causes).
    pub threshold_mps2: f64,
    /// Optional per-move threshold relative to the largest change that move caused (see
    /// [`RelativeThreshold`]); `None` keeps the fixed `threshold_mps2` of 001.
    pub relative_threshold: Option<RelativeThreshold>,
    /// The runs, OR-ed; 001 uses one incremental and one decremental run (P = 2).
    pub runs: Vec<RunDirection>,
    /// Proportional gain of the position tracking (1/s).
    pub position_gain_per_s: f64,
    /// Velocity limit of every command (rad/s).
    pub max_velocity_rad_s: f64,
    /// A window with fewer samples of a cell than this leaves the cell's entry unmeasured.
    pub min_samples_per_window: usize,
    /// Extra hold time after the last window, so that late samples can still arrive (s).
    pub drain_s: f64,
}

impl Default for ExplorerConfig {
    fn default() -> Self {
        Self {
            step_rad: 0.1,
            move_s: 0.5,
            settle_s: 0.5,
            averaging_s: 1.0,
            threshold_mps2: 0.1,
            relative_threshold: None,
            runs: vec![RunDirection::Incremental, RunDirection::Decremental],
            position_gain_per_s: 5.0,
            max_velocity_rad_s: 1.0,
            min_samples_per_window: 3,
            drain_s: 0.05,
        }
    }
}

/// Errors of the exploration drivers.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExploreError {
    /// A configuration value is out of range.
    #[error("exploration config: {field} = {value} is invalid ({reason})")]
    BadConfig {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The robot reports no DoF.
    #[error("exploration: the robot has no DoF")]
    NoDofs,
    /// The joint position vector has the wrong length.
    #[error("exploration: got {found} joint positions, expected {expected} (one per DoF)")]
    JointCount { found: usize, expected: usize },
    /// A joint position is NaN or infinite.
    #[error("exploration: joint position of DoF {dof} is not finite")]
    NonFinitePosition { dof: usize },
    /// An accelerometer sample is NaN or infinite.
    #[error("exploration: accelerometer sample of cell {cell_id} at t = {time_s} s is not finite")]
    NonFiniteSample { cell_id: u16, time_s: f64 },
    /// The time went backwards between two polls.
    #[error(
        "exploration: poll at t = {now_s} s is earlier than the previous poll at {previous_s} s"
    )]
    TimeWentBack { now_s: f64, previous_s: f64 },
    /// `finish` was called before the schedule ended.
    #[error("exploration: not finished, {remaining_s:.3} s of the schedule remain")]
    NotDone { remaining_s: f64 },
    /// A pose of the sensory-motor exploration has the wrong length or is not finite.
    #[error("exploration: pose '{name}' is invalid: {reason}")]
    BadPose { name: String, reason: String },
}

pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), ExploreError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ExploreError::BadConfig {
            field,
            value,
            reason: "must be finite and > 0",
        })
    }
}

pub(crate) fn check_non_negative(field: &'static str, value: f64) -> Result<(), ExploreError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ExploreError::BadConfig {
            field,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

pub(crate) fn check_positions(
    joint_positions_rad: &[f64],
    dof_count: usize,
) -> Result<(), ExploreError> {
    if joint_positions_rad.len() != dof_count {
        return Err(ExploreError::JointCount {
            found: joint_positions_rad.len(),
            expected: dof_count,
        });
    }
    if let Some(dof) = joint_positions_rad.iter().position(|q| !q.is_finite()) {
        return Err(ExploreError::NonFinitePosition { dof });
    }
    Ok(())
}

impl ExplorerConfig {
    fn validate(&self) -> Result<(), ExploreError> {
        check_positive("step_rad", self.step_rad)?;
        check_positive("move_s", self.move_s)?;
        check_non_negative("settle_s", self.settle_s)?;
        check_positive("averaging_s", self.averaging_s)?;
        check_positive("threshold_mps2", self.threshold_mps2)?;
        if let Some(r) = self.relative_threshold {
            check_positive("relative_threshold.fraction", r.fraction)?;
            check_positive("relative_threshold.floor_mps2", r.floor_mps2)?;
        }
        check_non_negative("position_gain_per_s", self.position_gain_per_s)?;
        check_positive("max_velocity_rad_s", self.max_velocity_rad_s)?;
        check_non_negative("drain_s", self.drain_s)?;
        if self.runs.is_empty() {
            return Err(ExploreError::BadConfig {
                field: "runs",
                value: 0.0,
                reason: "at least one run is needed",
            });
        }
        if self.min_samples_per_window == 0 {
            return Err(ExploreError::BadConfig {
                field: "min_samples_per_window",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }

    /// Simulated duration of the whole schedule for `dof_count` DoFs (s), drain included:
    /// settle + average + runs·D·(move + settle + average) + drain.
    pub fn schedule_duration_s(&self, dof_count: usize) -> f64 {
        let measure = self.settle_s + self.averaging_s;
        measure + (self.runs.len() * dof_count) as f64 * (self.move_s + measure) + self.drain_s
    }
}

#[derive(Debug, Clone, Copy)]
struct PlannedMove {
    dof: usize,
    delta_rad: f64,
    start_s: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct WindowSum {
    sum_mps2: Vector3<f64>,
    count: usize,
}

/// An activity-matrix entry that a run could not measure (too few samples in a window).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct UnmeasuredEntry {
    pub cell_id: u16,
    pub dof: usize,
}

/// What the structural exploration found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExplorationResult {
    /// The OR of all runs (001 eq. 4).
    pub matrix: ActivityMatrix,
    /// Per cell (rows in `matrix.cell_ids()` order) and DoF: the largest change of the normalized
    /// gravity vector over the runs, scaled to standard gravity (m/s²); the margin to `lth`.
    pub max_change_mps2: Vec<Vec<f64>>,
    /// DoFs no cell noticed: axis aligned with gravity, or no cell behind them.
    pub empty_dofs: Vec<usize>,
    /// Entries that at least one run could not measure (a window held too few samples of the
    /// cell); the entry is the OR of the runs that could.
    pub unmeasured: Vec<UnmeasuredEntry>,
    /// Simulated duration of the schedule (s).
    pub duration_s: f64,
}

impl ExplorationResult {
    /// True when some DoF column stayed empty, so a second orientation of the static body part
    /// should be explored and OR-ed in (001 §4.2.1).
    pub fn needs_second_orientation(&self) -> bool {
        !self.empty_dofs.is_empty()
    }
}

/// Sans-IO driver of the structural self-exploration (001 §4.2.1).
///
/// Commands are joint **velocities** (rad/s) for every DoF: a raised-cosine feed-forward profile
/// for the DoF that moves plus a proportional correction of all DoFs towards their planned
/// positions, which are the positions measured at the first poll plus the steps done so far.
#[derive(Debug, Clone)]
pub struct StructuralExplorer {
    config: ExplorerConfig,
    dof_count: usize,
    start_s: Option<f64>,
    last_poll_s: Option<f64>,
    base_rad: Vec<f64>,
    moves: Vec<PlannedMove>,
    /// Averaging windows: [start, end); window 0 precedes move 0, window m+1 follows move m.
    windows: Vec<(f64, f64)>,
    sums: std::collections::BTreeMap<u16, Vec<WindowSum>>,
    end_s: f64,
    /// Which DoFs translate (judged while they move, module doc).
    translational: Vec<bool>,
    /// The first quarter of every translational move, in time order.
    motion_windows: Vec<(f64, f64)>,
    /// Per move, its index in `motion_windows` if it translates.
    motion_window_of_move: Vec<Option<usize>>,
    motion_sums: std::collections::BTreeMap<u16, Vec<WindowSum>>,
}

impl StructuralExplorer {
    /// A new explorer for a robot with `dof_count` DoFs.
    pub fn new(config: ExplorerConfig, dof_count: usize) -> Result<Self, ExploreError> {
        // a robot without DoFs (a single rigid link) gets the first window and no move: its
        // activity matrix has no column, its tree one body part
        config.validate()?;
        Ok(Self {
            config,
            dof_count,
            start_s: None,
            last_poll_s: None,
            base_rad: Vec::new(),
            moves: Vec::new(),
            windows: Vec::new(),
            sums: Default::default(),
            end_s: f64::INFINITY,
            translational: vec![false; dof_count],
            motion_windows: Vec::new(),
            motion_window_of_move: Vec::new(),
            motion_sums: Default::default(),
        })
    }

    /// Mark the DoFs whose moves may reach cells as a translation (prismatic joints, and joints
    /// that drive a parallel linkage of mimic joints, from the robot's own model): their moves
    /// are judged by the acceleration the cells feel while they move as well as by the turn of
    /// their gravity vectors, the larger of the two (module doc). Call before the first poll;
    /// indices out of range are ignored.
    pub fn set_translational(&mut self, dofs: &[usize]) {
        for &d in dofs {
            if let Some(t) = self.translational.get_mut(d) {
                *t = true;
            }
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ExplorerConfig {
        &self.config
    }

    /// Duration of the schedule (s), drain included.
    pub fn schedule_duration_s(&self) -> f64 {
        self.config.schedule_duration_s(self.dof_count)
    }

    fn plan(&mut self, now_s: f64, joint_positions_rad: &[f64]) {
        let c = &self.config;
        self.start_s = Some(now_s);
        self.base_rad = joint_positions_rad.to_vec();
        let first_window = now_s + c.settle_s;
        self.windows
            .push((first_window, first_window + c.averaging_s));
        let mut t = first_window + c.averaging_s;
        for run in &c.runs {
            for dof in 0..self.dof_count {
                let motion = self.translational[dof].then(|| {
                    self.motion_windows.push((t, t + c.move_s / 4.0));
                    self.motion_windows.len() - 1
                });
                self.motion_window_of_move.push(motion);
                self.moves.push(PlannedMove {
                    dof,
                    delta_rad: run.sign() * c.step_rad,
                    start_s: t,
                });
                let w = t + c.move_s + c.settle_s;
                self.windows.push((w, w + c.averaging_s));
                t = w + c.averaging_s;
            }
        }
        self.end_s = t + c.drain_s;
    }

    /// Next joint velocity command, given the simulated time and the measured joint positions.
    /// The first call starts the schedule (its positions are the reference pose). Returns `None`
    /// once the schedule is over: the host then commands zero velocity or hands over.
    pub fn poll_command(
        &mut self,
        now_s: f64,
        joint_positions_rad: &[f64],
    ) -> Result<Option<JointVelocityCommand>, ExploreError> {
        check_positions(joint_positions_rad, self.dof_count)?;
        if let Some(previous_s) = self.last_poll_s
            && now_s < previous_s
        {
            return Err(ExploreError::TimeWentBack { now_s, previous_s });
        }
        self.last_poll_s = Some(now_s);
        if self.start_s.is_none() {
            self.plan(now_s, joint_positions_rad);
        }
        if now_s >= self.end_s {
            return Ok(None);
        }
        let mut reference = self.base_rad.clone();
        let mut feedforward = vec![0.0; self.dof_count];
        for m in &self.moves {
            if now_s < m.start_s {
                break;
            }
            let (offset, velocity) =
                raised_cosine(m.delta_rad, self.config.move_s, now_s - m.start_s);
            reference[m.dof] += offset;
            feedforward[m.dof] += velocity;
        }
        let velocities_rad_s = (0..self.dof_count)
            .map(|d| {
                track(
                    reference[d],
                    feedforward[d],
                    joint_positions_rad[d],
                    self.config.position_gain_per_s,
                    self.config.max_velocity_rad_s,
                )
            })
            .collect();
        Ok(Some(JointVelocityCommand { velocities_rad_s }))
    }

    /// Take one accelerometer sample of a cell, in the cell frame (m/s²), stamped with the time
    /// it was measured (or received). Samples may come late, out of order or not at all. Returns
    /// whether the sample fell into an averaging window.
    pub fn handle_sample(
        &mut self,
        time_s: f64,
        cell_id: u16,
        accel_cell_frame_mps2: Vector3<f64>,
    ) -> Result<bool, ExploreError> {
        if !time_s.is_finite() || !accel_cell_frame_mps2.iter().all(|v| v.is_finite()) {
            return Err(ExploreError::NonFiniteSample { cell_id, time_s });
        }
        for (windows, sums) in [
            (&self.motion_windows, &mut self.motion_sums),
            (&self.windows, &mut self.sums),
        ] {
            if let Some(k) = window_index(windows, time_s) {
                let n = windows.len();
                let w = &mut sums
                    .entry(cell_id)
                    .or_insert_with(|| vec![WindowSum::default(); n])[k];
                w.sum_mps2 += accel_cell_frame_mps2;
                w.count += 1;
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// True once the schedule (drain included) is over.
    pub fn is_done(&self) -> bool {
        self.last_poll_s.is_some_and(|t| t >= self.end_s)
    }

    /// Simulated time at which the schedule ends, once started.
    pub fn end_time_s(&self) -> Option<f64> {
        self.start_s.map(|_| self.end_s)
    }

    /// What the schedule is doing at the last poll.
    pub fn progress(&self) -> Progress {
        let total_s = self.schedule_duration_s();
        let (Some(start), Some(now)) = (self.start_s, self.last_poll_s) else {
            return Progress::new("structure", 0.0, total_s);
        };
        let mut p = Progress::new("structure", now - start, total_s);
        let c = &self.config;
        p.phase = if now >= self.end_s - c.drain_s {
            Phase::Done
        } else {
            match self.moves.iter().rposition(|m| m.start_s <= now) {
                None => Phase::Reference,
                Some(m) => {
                    let mv = self.moves[m];
                    p.dof = Some(mv.dof);
                    p.run_or_pose = Some(m / self.dof_count);
                    let tau = now - mv.start_s;
                    if tau < c.move_s {
                        Phase::Move
                    } else if tau < c.move_s + c.settle_s {
                        Phase::Settle
                    } else {
                        Phase::Average
                    }
                }
            }
        };
        p
    }

    /// The activity matrix (001 eq. 4), OR-ed over the runs, with diagnostics.
    pub fn finish(&self) -> Result<ExplorationResult, ExploreError> {
        if !self.is_done() {
            let remaining_s = match self.last_poll_s {
                Some(t) if self.end_s.is_finite() => self.end_s - t,
                _ => self.schedule_duration_s(),
            };
            return Err(ExploreError::NotDone { remaining_s });
        }
        let ids: Vec<u16> = self.sums.keys().copied().collect();
        let mut matrix =
            ActivityMatrix::zeros(&ids, self.dof_count).expect("cell IDs are unique keys of a map");
        let min = self.config.min_samples_per_window;
        let direction = |w: &WindowSum| {
            if w.count < min {
                return None;
            }
            (w.sum_mps2 / w.count as f64).try_normalize(1e-9)
        };
        let mean = |w: &WindowSum| (w.count >= min).then(|| w.sum_mps2 / w.count as f64);
        let no_motion = vec![WindowSum::default(); self.motion_windows.len()];
        // 001 eq. 4: distance of the normalized gravity vectors before and after each move,
        // scaled to standard gravity; for a translation, the mean acceleration while it speeds
        // up against the mean before it (module doc). `None` where a window lacks samples.
        let changes: Vec<Vec<Option<f64>>> = self
            .sums
            .iter()
            .map(|(id, sums)| {
                let motion = self.motion_sums.get(id).unwrap_or(&no_motion);
                (0..self.moves.len())
                    .map(|m| {
                        let turned = match (direction(&sums[m]), direction(&sums[m + 1])) {
                            (Some(before), Some(after)) => {
                                Some((before - after).norm() * STANDARD_GRAVITY_MPS2)
                            }
                            _ => None,
                        };
                        let Some(k) = self.motion_window_of_move[m] else {
                            return turned;
                        };
                        // a translational move: what the cell felt while it moved, or the turn
                        // of its gravity vector, whichever is larger
                        let felt = match (mean(&sums[m]), mean(&motion[k])) {
                            (Some(rest), Some(moving)) => Some((moving - rest).norm()),
                            _ => None,
                        };
                        match (turned, felt) {
                            (Some(a), Some(b)) => Some(a.max(b)),
                            (a, b) => a.or(b),
                        }
                    })
                    .collect()
            })
            .collect();
        let thresholds: Vec<f64> = (0..self.moves.len())
            .map(|m| match self.config.relative_threshold {
                None => self.config.threshold_mps2,
                Some(r) => {
                    let largest = changes.iter().filter_map(|c| c[m]).fold(0.0, f64::max);
                    f64::max(r.floor_mps2, r.fraction * largest)
                }
            })
            .collect();
        let mut max_change = vec![vec![0.0; self.dof_count]; ids.len()];
        let mut unmeasured = Vec::new();
        for (row, &cell_id) in ids.iter().enumerate() {
            for (m, mv) in self.moves.iter().enumerate() {
                match changes[row][m] {
                    Some(change) => {
                        let cell = &mut max_change[row][mv.dof];
                        *cell = f64::max(*cell, change);
                        if change > thresholds[m] {
                            matrix
                                .set(cell_id, mv.dof, true)
                                .expect("row and DoF are in range");
                        }
                    }
                    None => {
                        let e = UnmeasuredEntry {
                            cell_id,
                            dof: mv.dof,
                        };
                        if !unmeasured.contains(&e) {
                            unmeasured.push(e);
                        }
                    }
                }
            }
        }
        let empty_dofs = matrix.empty_dofs();
        Ok(ExplorationResult {
            matrix,
            max_change_mps2: max_change,
            empty_dofs,
            unmeasured,
            duration_s: self.schedule_duration_s(),
        })
    }
}

/// Index of the window [start, end) holding `time_s`, windows sorted and disjoint.
pub(crate) fn window_index(windows: &[(f64, f64)], time_s: f64) -> Option<usize> {
    let k = windows.partition_point(|w| w.0 <= time_s);
    if k == 0 {
        return None;
    }
    let (start, end) = windows[k - 1];
    (time_s >= start && time_s < end).then_some(k - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_schedule_for_fourteen_dofs_is_under_seventy_seconds() {
        let c = ExplorerConfig::default();
        let t = c.schedule_duration_s(14);
        // 1.5 s reference + 28 moves × (0.5 + 0.5 + 1.0) s + 0.05 s drain.
        assert!((t - 57.55).abs() < 1e-9, "{t}");
    }

    #[test]
    fn bad_config_and_inputs_are_typed_errors() {
        let c = ExplorerConfig {
            step_rad: -0.1,
            ..Default::default()
        };
        let e = StructuralExplorer::new(c, 3).unwrap_err();
        assert!(e.to_string().contains("step_rad"), "{e}");
        let mut x = StructuralExplorer::new(ExplorerConfig::default(), 2).unwrap();
        assert_eq!(
            x.poll_command(0.0, &[0.0]).unwrap_err(),
            ExploreError::JointCount {
                found: 1,
                expected: 2
            }
        );
        assert!(matches!(
            x.handle_sample(0.0, 3, Vector3::new(f64::NAN, 0.0, 0.0)),
            Err(ExploreError::NonFiniteSample { cell_id: 3, .. })
        ));
        x.poll_command(1.0, &[0.0, 0.0]).unwrap();
        assert!(matches!(
            x.poll_command(0.5, &[0.0, 0.0]),
            Err(ExploreError::TimeWentBack { .. })
        ));
        assert!(matches!(x.finish(), Err(ExploreError::NotDone { .. })));
    }

    /// A slide turns no gravity vector: judged by eq. 4 alone its cell stays 0; marked
    /// translational, the acceleration the cell feels while it speeds up makes it 1, and a cell
    /// that does not move stays 0.
    #[test]
    fn a_translation_is_felt_while_it_moves() {
        let c = ExplorerConfig {
            runs: vec![RunDirection::Incremental],
            ..Default::default()
        };
        let run = |translational: bool| {
            let mut x = StructuralExplorer::new(c.clone(), 1).unwrap();
            if translational {
                x.set_translational(&[0]);
            }
            let (dt, mut t, mut q) = (0.001, 0.0, [0.0]);
            let mut q_prev = [0.0, 0.0];
            let gravity = Vector3::new(0.0, 0.0, 9.81);
            while let Some(cmd) = x.poll_command(t, &q).unwrap() {
                // the slide's cell (1) feels the joint's acceleration along x; cell 2 is still
                let accel = (q[0] - 2.0 * q_prev[1] + q_prev[0]) / (dt * dt);
                x.handle_sample(t, 1, gravity + Vector3::x() * accel)
                    .unwrap();
                x.handle_sample(t, 2, gravity).unwrap();
                q_prev = [q_prev[1], q[0]];
                q[0] += cmd.velocities_rad_s[0] * dt;
                t += dt;
            }
            let r = x.finish().unwrap();
            (
                r.matrix.get(1, 0),
                r.matrix.get(2, 0),
                r.max_change_mps2[0][0],
            )
        };
        let (moved, still, _) = run(false);
        assert_eq!((moved, still), (Some(false), Some(false)), "eq. 4 alone");
        let (moved, still, felt) = run(true);
        assert_eq!((moved, still), (Some(true), Some(false)));
        // √2·π·Δ/T² for Δ = 0.1 m, T = 0.5 s, within the tracking and the first samples
        assert!((felt - 1.78).abs() < 0.3, "{felt}");
    }

    #[test]
    fn commands_follow_the_planned_steps() {
        let c = ExplorerConfig {
            runs: vec![RunDirection::Incremental],
            ..Default::default()
        };
        let mut x = StructuralExplorer::new(c.clone(), 2).unwrap();
        assert_eq!(x.progress().phase, Phase::NotStarted);
        let mut phases = Vec::new();
        // Integrate the commands of a perfect velocity-controlled robot.
        let dt = 0.001;
        let mut q = [0.3, -0.2];
        let mut t = 0.0;
        let mut after_first_move = None;
        while let Some(cmd) = x.poll_command(t, &q).unwrap() {
            for (qi, v) in q.iter_mut().zip(&cmd.velocities_rad_s) {
                *qi += v * dt;
            }
            t += dt;
            let p = x.progress();
            if phases.last() != Some(&(p.phase, p.dof)) {
                phases.push((p.phase, p.dof));
            }
            if after_first_move.is_none() && t > 1.5 + c.move_s + 0.2 {
                after_first_move = Some(q);
            }
        }
        use Phase::*;
        let expected = [
            (Reference, None),
            (Move, Some(0)),
            (Settle, Some(0)),
            (Average, Some(0)),
            (Move, Some(1)),
            (Settle, Some(1)),
            (Average, Some(1)),
            (Done, None),
        ];
        assert_eq!(phases, expected);
        let a = after_first_move.unwrap();
        assert!(
            (a[0] - 0.4).abs() < 1e-3 && (a[1] + 0.2).abs() < 1e-3,
            "{a:?}"
        );
        assert!(
            (q[0] - 0.4).abs() < 1e-3 && (q[1] + 0.1).abs() < 1e-3,
            "{q:?}"
        );
        assert!(x.is_done());
        assert_eq!(x.progress().phase, Phase::Done);
        assert!((x.progress().fraction - 1.0).abs() < 1e-9);
        assert!((t - x.schedule_duration_s()).abs() < 2.0 * dt);
    }

    /// Drive a perfect robot; `gravity` gives a cell's reading from the joint positions.
    fn drive(
        x: &mut StructuralExplorer,
        cells: &[u16],
        gravity: impl Fn(u16, f64, &[f64]) -> Option<Vector3<f64>>,
    ) {
        let dt = 0.005;
        let mut q = vec![0.0; 2];
        let mut t = 0.0;
        while let Some(cmd) = x.poll_command(t, &q).unwrap() {
            for &c in cells {
                if let Some(g) = gravity(c, t, &q) {
                    x.handle_sample(t, c, g).unwrap();
                }
            }
            for (qi, v) in q.iter_mut().zip(&cmd.velocities_rad_s) {
                *qi += v * dt;
            }
            t += dt;
        }
    }

    #[test]
    fn a_planar_chain_gives_its_activity_and_gaps_are_reported() {
        // Two pitch DoFs in a chain: cell 1 on the base, 2 after DoF 0, 3 after DoF 1.
        // Cell 3 goes silent between 4 s and 6 s, losing the window [4.5 s, 5.5 s) that follows
        // the incremental move of DoF 1 and precedes the decremental move of DoF 0.
        let mut x = StructuralExplorer::new(ExplorerConfig::default(), 2).unwrap();
        // A sample before the first poll falls in no window.
        assert!(!x.handle_sample(0.0, 1, Vector3::z()).unwrap());
        let g = |angle: f64| Vector3::new(-angle.sin(), 0.0, angle.cos()) * 9.81;
        drive(&mut x, &[1, 2, 3], |c, now, q| match c {
            1 => Some(g(0.0)),
            2 => Some(g(q[0])),
            _ if (4.0..6.0).contains(&now) => None,
            _ => Some(g(q[0] + q[1])),
        });
        let r = x.finish().unwrap();
        assert_eq!(r.matrix.row_by_cell(1), Some(&[false, false][..]));
        assert_eq!(r.matrix.row_by_cell(2), Some(&[true, false][..]));
        // Both entries are still found by the other run.
        assert_eq!(r.matrix.row_by_cell(3), Some(&[true, true][..]));
        assert_eq!(
            r.unmeasured,
            vec![
                UnmeasuredEntry { cell_id: 3, dof: 1 },
                UnmeasuredEntry { cell_id: 3, dof: 0 }
            ]
        );
        assert!(r.empty_dofs.is_empty() && !r.needs_second_orientation());
        // A 0.1 rad pitch step changes the normalized gravity by 2 sin(0.05) g ≈ 0.98 m/s².
        let row = r.matrix.row_of(2).unwrap();
        assert!(
            (r.max_change_mps2[row][0] - 0.980).abs() < 0.01,
            "{:?}",
            r.max_change_mps2
        );
    }

    #[test]
    fn window_lookup_is_half_open() {
        let w = [(1.0, 2.0), (3.0, 4.0)];
        assert_eq!(window_index(&w, 0.5), None);
        assert_eq!(window_index(&w, 1.0), Some(0));
        assert_eq!(window_index(&w, 2.0), None);
        assert_eq!(window_index(&w, 3.999), Some(1));
        assert_eq!(window_index(&w, 4.0), None);
    }
}
