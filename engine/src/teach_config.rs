//! `[teach]`: key poses taught by a simulated person (`hexskin teach-poses`) — the poses to teach,
//! the robot's guidance gains and areas, and the person (hands, pats, patience).

use std::path::PathBuf;

use apps::areas::AreaConfig;
use control::reaction::ModalityGain;
use serde::Deserialize;

fn rate() -> f64 {
    200.0
}
fn guidance() -> ModalityGain {
    ModalityGain::new(0.01, 1.0)
}
fn omega_limit() -> f64 {
    1.0
}

/// `[teach]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeachSection {
    /// The grasp's machine file (relative to this file): its `[key_poses]` are the teacher's
    /// intention, and only its pose names can be taught.
    pub machine: PathBuf,
    /// The poses to teach, in teaching order (each stored at one pat).
    pub poses: Vec<String>,
    /// Proximity guidance on every cell (t_P, P_P; 001 eq. 14, Table 4: t_P = 0.01). Force off.
    #[serde(default = "guidance")]
    pub proximity: ModalityGain,
    /// Joint speed limit of the commanded ω (rad/s), as the grasp's `omega_limit_rad_s`.
    #[serde(default = "omega_limit")]
    pub omega_limit_rad_s: f64,
    #[serde(default = "rate")]
    pub control_rate_hz: f64,
    /// The robot's pat area: a pat (force ≥ low) there stores the current pose.
    pub pat_area: AreaConfig,
    /// Areas (kind `non_contact`) whose cells do not react while teaching: e.g. the palms, whose
    /// reactions to the other hand or the torso would turn the wrists, and no cell could turn
    /// them back (001 eq. 14 reacts to whatever is near). The teacher does not guide on them.
    #[serde(default)]
    pub quiet_areas: Vec<AreaConfig>,
    /// Areas (kind `contact`) whose cells seek what they see while teaching: proximity gain
    /// −P_P (001 eq. 14, "negative inverts"). A fingertip in front of such a cell draws the arm
    /// towards it and the teacher leads it on, where the cell's evasion could only push the arm
    /// the other way (skin on one side of a link only).
    #[serde(default)]
    pub lead_areas: Vec<AreaConfig>,
    /// The poses whose teaching the lead areas seek in (the robot knows which pose it will store
    /// next); the other poses are taught with every cell evading. Empty: all poses.
    #[serde(default)]
    pub lead_poses: Vec<String>,
    /// The person.
    pub teacher: TeacherConfig,
}

impl TeachSection {
    /// Whether the lead areas seek while the `i`-th pose of `poses` is taught.
    pub fn leads_in(&self, i: usize) -> bool {
        self.poses
            .get(i)
            .is_some_and(|p| self.lead_poses.is_empty() || self.lead_poses.contains(p))
    }
}

fn radius() -> f64 {
    0.012
}
fn period() -> f64 {
    0.1
}
fn tolerance() -> f64 {
    0.03
}
fn max_speed() -> f64 {
    0.3
}
fn min_speed() -> f64 {
    0.03
}
fn gain() -> f64 {
    1.5
}
fn still() -> f64 {
    0.5
}
fn pose_timeout() -> f64 {
    60.0
}
fn patience() -> f64 {
    15.0
}
fn hand_speed() -> f64 {
    0.4
}
fn pat_force() -> f64 {
    3.0
}

/// The teacher: one fingertip per arm, a pat, and how it guides.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeacherConfig {
    /// One fingertip per kinematic chain to guide (e.g. one per arm).
    pub hands: Vec<HandConfig>,
    /// Where the teacher pats when a pose is right.
    pub pat: PatConfig,
    /// Radius of a fingertip (m), the sphere the proximity sensors see.
    #[serde(default = "radius")]
    pub fingertip_radius_m: f64,
    /// Re-planning period (s).
    #[serde(default = "period")]
    pub period_s: f64,
    /// The teacher is satisfied when every DoF of the arm is within this of the target (rad).
    #[serde(default = "tolerance")]
    pub tolerance_rad: f64,
    /// Speed the teacher asks for: gain × remaining error, clipped to [min, max] (rad/s).
    #[serde(default = "max_speed")]
    pub max_speed_rad_s: f64,
    #[serde(default = "min_speed")]
    pub min_speed_rad_s: f64,
    #[serde(default = "gain")]
    pub gain_per_s: f64,
    /// How long both arms must be still (and the fingertips away) before the pat (s).
    #[serde(default = "still")]
    pub still_s: f64,
    /// The teacher gives up on a pose after this long and pats anyway (the report says so).
    #[serde(default = "pose_timeout")]
    pub pose_timeout_s: f64,
    /// ... or when the joint-space distance to the target has not shrunk for this long.
    #[serde(default = "patience")]
    pub patience_s: f64,
    /// Fingertip speed (m/s) when it moves to another cell or away.
    #[serde(default = "hand_speed")]
    pub hand_speed_mps: f64,
}

/// A fingertip that guides the chain of `links` (e.g. upper arm, forearm).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandConfig {
    pub name: String,
    /// The links whose cells the fingertip may hover over.
    pub links: Vec<String>,
    /// Where the fingertip waits when it is not guiding (world frame, m); out of the cells' range.
    pub park_m: [f64; 3],
    /// What the teacher watches: a point of the arm (e.g. the wrist) to bring where it is in the
    /// target pose, instead of every joint. Without it the teacher steers the joints.
    #[serde(default)]
    pub goal: Option<GoalConfig>,
}

/// A point of a link the teacher brings to where it is in the target pose.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalConfig {
    pub link: String,
    /// The point in the link frame (m).
    pub point_m: [f64; 3],
    /// The teacher is satisfied when the point is this near its place in the target pose (m).
    #[serde(default = "goal_tolerance")]
    pub tolerance_m: f64,
}

fn goal_tolerance() -> f64 {
    0.015
}

/// The pat: a fingertip pressing `point_m` (link frame) of `link` with `force_n`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatConfig {
    pub link: String,
    pub point_m: [f64; 3],
    #[serde(default = "pat_force")]
    pub force_n: f64,
}
