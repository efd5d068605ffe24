//! Progress of an exploration driver, for a host to publish (e.g. on `hexskin/<robot>/selforg/…`).

use serde::{Deserialize, Serialize};

/// What a driver is doing at the time of its last poll.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Not polled yet.
    NotStarted,
    /// Structural exploration: settling or averaging before the first move.
    Reference,
    /// Moving one DoF by ±Δφ.
    Move,
    /// Waiting for vibrations to fade after a move.
    Settle,
    /// Averaging the gravity vectors.
    Average,
    /// Sensory-motor exploration: moving to a pose.
    PoseMove,
    /// Settling in a pose.
    PoseSettle,
    /// Resting before or after a pattern.
    Rest,
    /// Playing the sine velocity pattern.
    Pattern,
    /// Schedule over (draining late samples, or finished).
    Done,
}

/// Progress report of a driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// "structure" or "smm".
    pub stage: String,
    pub phase: Phase,
    /// Index of the run (structure) or of the pose (smm), if any.
    pub run_or_pose: Option<usize>,
    /// Name of the pose (smm).
    pub pose: Option<String>,
    /// DoF being moved or about to be moved, if any.
    pub dof: Option<usize>,
    /// Simulated time since the first poll (s).
    pub elapsed_s: f64,
    /// Simulated duration of the whole schedule (s).
    pub total_s: f64,
    /// elapsed / total, in [0, 1].
    pub fraction: f64,
}

impl Progress {
    pub(crate) fn new(stage: &str, elapsed_s: f64, total_s: f64) -> Self {
        let fraction = if total_s > 0.0 {
            (elapsed_s / total_s).clamp(0.0, 1.0)
        } else {
            0.0
        };
        Self {
            stage: stage.to_string(),
            phase: Phase::NotStarted,
            run_or_pose: None,
            pose: None,
            dof: None,
            elapsed_s,
            total_s,
            fraction,
        }
    }
}
