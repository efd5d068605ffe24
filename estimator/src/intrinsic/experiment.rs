//! The touch experiment: scripted touches on the arm (at rest or moving), sensed intrinsically
//! (joint torques + base/wrist F/T → observer → localization) and by the skin on the same arm, in
//! simulated time, with per-touch outcomes and the summary of both methods.
//!
//! Timeline: the intrinsic sensors are tared (offsets averaged) from 0.1 s to 0.3 s while nothing
//! touches the robot; touches start at ≥ 0.35 s. Every touch ramps up and down over `ramp_s`
//! (raised cosine). A touch is scored over its steady window, from `settle_s` after its start to
//! `ramp_s` before its end: it is detected when a method reports a contact matched to it in at
//! least half of the window's samples; its localization and force errors are the means over those
//! samples; its latency is the time from its start to the first matched report.

use body::Robot;
use body::builtin::sara::{FtSensorFrames, HOME_Q_RAD};
use body::dynamics::PointForce;
use body::skin::SkinLayout;
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::IntrinsicError;
use super::geometry::{area, contains, sample_surface};
use super::localize::ContactEstimate;
use super::pipeline::IntrinsicConfig;
use super::sensing::TouchSensing;
use super::sensors::{IntrinsicSensors, Measurement, SensorConfig, SensorLayout};
use super::skin::{SkinEstimate, SkinModel, SkinSensing, project_on_link};
use super::trajectory::TrackerConfig;
use crate::touch::TouchFile;

/// One touch (the `--touches-file` format): link, point and force in the base frame at `t0`
/// (the point is projected onto the link's surface), start time and duration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Touch {
    pub link: String,
    pub p: [f64; 3],
    pub f: [f64; 3],
    pub t0: f64,
    pub duration_s: f64,
}

/// How the robot moves during the experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Motion {
    /// Standing still at `q_rad`.
    Rest { q_rad: Vec<f64> },
    /// q_i(t) = q0_i + A_i sin(2π f_i t + φ_i).
    Sines {
        q0_rad: Vec<f64>,
        amplitude_rad: Vec<f64>,
        frequency_hz: Vec<f64>,
        phase_rad: Vec<f64>,
    },
}

impl Motion {
    /// `sara` at rest in its home pose.
    pub fn sara_rest() -> Self {
        Motion::Rest {
            q_rad: HOME_Q_RAD.to_vec(),
        }
    }

    /// `sara` swinging every joint around its home pose (0.15–0.25 rad, 0.2–0.4 Hz; peak joint
    /// speed ≈ 0.4 rad/s).
    pub fn sara_sines() -> Self {
        Motion::Sines {
            q0_rad: HOME_Q_RAD.to_vec(),
            amplitude_rad: vec![0.25, 0.2, 0.25, 0.2, 0.25, 0.2, 0.25],
            frequency_hz: vec![0.2, 0.25, 0.3, 0.22, 0.35, 0.28, 0.4],
            phase_rad: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        }
    }

    fn validate(&self, dof: usize) -> Result<(), IntrinsicError> {
        let lens: Vec<usize> = match self {
            Motion::Rest { q_rad } => vec![q_rad.len()],
            Motion::Sines {
                q0_rad,
                amplitude_rad,
                frequency_hz,
                phase_rad,
            } => {
                vec![
                    q0_rad.len(),
                    amplitude_rad.len(),
                    frequency_hz.len(),
                    phase_rad.len(),
                ]
            }
        };
        if lens.iter().any(|&l| l != dof) {
            return Err(IntrinsicError::BadParameter(format!(
                "motion: every joint vector needs {dof} entries"
            )));
        }
        Ok(())
    }

    /// (q, q̇, q̈) at time `t_s`.
    pub fn state(&self, t_s: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        match self {
            Motion::Rest { q_rad } => (
                q_rad.clone(),
                vec![0.0; q_rad.len()],
                vec![0.0; q_rad.len()],
            ),
            Motion::Sines {
                q0_rad,
                amplitude_rad,
                frequency_hz,
                phase_rad,
            } => {
                let n = q0_rad.len();
                let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                for i in 0..n {
                    let w = 2.0 * std::f64::consts::PI * frequency_hz[i];
                    let a = w * t_s + phase_rad[i];
                    q[i] = q0_rad[i] + amplitude_rad[i] * a.sin();
                    qd[i] = amplitude_rad[i] * w * a.cos();
                    qdd[i] = -amplitude_rad[i] * w * w * a.sin();
                }
                (q, qd, qdd)
            }
        }
    }
}

/// Everything the experiment needs besides the touches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentConfig {
    /// The joints with a torque sensor ([`SensorLayout::with_joint_sensors`]: `sara`,
    /// `all-joints` or a list).
    pub joint_sensors: String,
    /// How far the estimator's model and the sensors stray from the robot
    /// ([`super::model_error::ModelError::profile`]: `none`, `typical`, `poor`).
    pub model_error: String,
    /// Read the joints without a torque sensor from their motor currents (friction included).
    pub motor_currents: bool,
    pub sensors: SensorConfig,
    pub intrinsic: IntrinsicConfig,
    pub skin: SkinSensing,
    /// Skin sampling rate (001: 250 Hz cell data).
    pub skin_rate_hz: f64,
    pub ramp_s: f64,
    pub settle_s: f64,
    pub tracker: TrackerConfig,
    /// Keep the intrinsic contact estimates as touch trajectories.
    pub record_trajectories: bool,
    /// Untouched time after the last touch (s), for the false alarms of a robot at rest.
    pub idle_s: f64,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            joint_sensors: "sara".into(),
            model_error: "none".into(),
            motor_currents: false,
            sensors: SensorConfig::default(),
            intrinsic: IntrinsicConfig::default(),
            skin: SkinSensing::default(),
            skin_rate_hz: 250.0,
            ramp_s: 0.02,
            settle_s: 0.2,
            tracker: TrackerConfig::default(),
            record_trajectories: false,
            idle_s: 0.0,
        }
    }
}

/// A reported contact counts for a touch only this near the true point, on the right link (the
/// gate of honest scoring): anything else is a false localization.
pub const GATE_M: f64 = 0.030;

/// How far a touches file's point may lie from its link's surface and still be projected onto it.
pub const MAX_OFF_LINK_M: f64 = 0.05;

/// Time before which no touch may start (the tare window ends at 0.3 s).
pub const FIRST_TOUCH_S: f64 = 0.35;
/// The tare window at rest (s): the robot tares its intrinsic sensors here.
pub const TARE_S: [f64; 2] = [0.1, 0.3];
/// After a touch ends, reports within this long still count as that touch (not as false reports).
const TAIL_S: f64 = 0.1;

/// Parameters of random touches (the `--touches N` mode).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RandomTouches {
    pub count: usize,
    /// 1: one contact anywhere on the arm; 2: one on the structure and one beyond the wrist at once.
    pub contacts: usize,
    pub force_range_n: [f64; 2],
    pub max_angle_deg: f64,
    pub duration_s: f64,
    pub gap_s: f64,
}

impl RandomTouches {
    pub fn new(count: usize, contacts: usize) -> Self {
        Self {
            count,
            contacts,
            force_range_n: [0.3, 30.0],
            max_angle_deg: 30.0,
            duration_s: 0.5,
            gap_s: 0.15,
        }
    }
}

/// Touchable links: (structure, beyond the wrist), links with collision geometry.
fn touchable(
    robot: &Robot,
    frames: &FtSensorFrames,
) -> Result<(Vec<usize>, Vec<usize>), IntrinsicError> {
    let layout = SensorLayout::new(robot, frames)?;
    let (mut s, mut e) = (Vec::new(), Vec::new());
    for (li, l) in robot.links.iter().enumerate() {
        if !l.collision.is_empty() && robot.is_ancestor(layout.base_link, li) {
            if layout.beyond_wrist(li) {
                e.push(li)
            } else {
                s.push(li)
            }
        }
    }
    Ok((s, e))
}

fn link_area(robot: &Robot, li: usize) -> f64 {
    robot.links[li]
        .collision
        .iter()
        .map(|g| area(&g.shape))
        .sum()
}

/// Is a world point on link `li`'s surface free (not buried in another link, not under the floor)?
fn exposed(robot: &Robot, poses: &[Isometry3<f64>], li: usize, p: &Point3<f64>) -> bool {
    if p.z < 0.02 {
        return false;
    }
    robot.links.iter().enumerate().all(|(lj, l)| {
        lj == li
            || l.collision.iter().all(|g| {
                let frame = poses[lj] * g.origin;
                !contains(&g.shape, &frame.inverse_transform_point(p), -0.002)
            })
    })
}

fn random_surface_point(
    robot: &Robot,
    poses: &[Isometry3<f64>],
    li: usize,
    rng: &mut ChaCha8Rng,
) -> Option<(Point3<f64>, Vector3<f64>)> {
    let geoms = &robot.links[li].collision;
    let total = link_area(robot, li);
    for _ in 0..200 {
        let mut pick = rng.random_range(0.0..total);
        let g = geoms
            .iter()
            .find(|g| {
                let a = area(&g.shape);
                if pick < a {
                    true
                } else {
                    pick -= a;
                    false
                }
            })
            .unwrap_or(&geoms[0]);
        let (p, n) = sample_surface(&g.shape, rng);
        let frame = poses[li] * g.origin;
        let (pw, nw) = (frame * p, frame.rotation * n);
        if exposed(robot, poses, li, &pw) {
            return Some((pw, nw));
        }
    }
    None
}

fn pick_by_area(robot: &Robot, links: &[usize], rng: &mut ChaCha8Rng) -> usize {
    let total: f64 = links.iter().map(|&l| link_area(robot, l)).sum();
    let mut pick = rng.random_range(0.0..total);
    for &l in links {
        let a = link_area(robot, l);
        if pick < a {
            return l;
        }
        pick -= a;
    }
    links[links.len() - 1]
}

/// Random touches anywhere on the arm: points uniform over the exposed surface, force magnitude
/// log-uniform in the range, direction within `max_angle_deg` of the inward normal.
pub fn random_touches(
    robot: &Robot,
    frames: &FtSensorFrames,
    motion: &Motion,
    plan: &RandomTouches,
    seed: u64,
) -> Result<Vec<Touch>, IntrinsicError> {
    if !(1..=2).contains(&plan.contacts) {
        return Err(IntrinsicError::BadParameter(format!(
            "contacts must be 1 or 2, not {}",
            plan.contacts
        )));
    }
    let [lo, hi] = plan.force_range_n;
    if !(lo > 0.0 && hi >= lo) {
        return Err(IntrinsicError::BadParameter(
            "force range must be 0 < low ≤ high".into(),
        ));
    }
    motion.validate(robot.dof())?;
    let (structure, ee) = touchable(robot, frames)?;
    if structure.is_empty() || (plan.contacts == 2 && ee.is_empty()) {
        return Err(IntrinsicError::BadParameter(format!(
            "robot `{}` has no touchable links for this plan",
            robot.name
        )));
    }
    let all: Vec<usize> = structure.iter().chain(&ee).copied().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x07ac_70e5);
    let mut out = Vec::new();
    let mut t0 = FIRST_TOUCH_S + 0.05;
    let cos_max = plan.max_angle_deg.to_radians().cos();
    while out.len() < plan.count {
        let (q, _, _) = motion.state(t0);
        let poses = robot.link_poses(&q);
        let links = if plan.contacts == 2 {
            vec![
                pick_by_area(robot, &structure, &mut rng),
                pick_by_area(robot, &ee, &mut rng),
            ]
        } else {
            vec![pick_by_area(robot, &all, &mut rng)]
        };
        for li in links {
            if out.len() >= plan.count {
                break;
            }
            let Some((p, n)) = random_surface_point(robot, &poses, li, &mut rng) else {
                continue;
            };
            let mag = (lo.ln() + rng.random_range(0.0..=1.0) * (hi.ln() - lo.ln())).exp();
            let cos_t = rng.random_range(cos_max..=1.0);
            let phi = rng.random_range(0.0..2.0 * std::f64::consts::PI);
            let sin_t = (1.0 - cos_t * cos_t).sqrt();
            let inward = -n;
            let u = inward
                .cross(&if inward.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                })
                .normalize();
            let v = inward.cross(&u);
            let dir = inward * cos_t + u * (sin_t * phi.cos()) + v * (sin_t * phi.sin());
            let f = dir * mag;
            out.push(Touch {
                link: robot.links[li].name.clone(),
                p: [p.x, p.y, p.z],
                f: [f.x, f.y, f.z],
                t0,
                duration_s: plan.duration_s,
            });
        }
        t0 += plan.duration_s + plan.gap_s;
    }
    Ok(out)
}

/// A touch bound to its link: point and force in the link frame (they move with the link).
#[derive(Debug, Clone)]
struct Bound {
    link: usize,
    point_link: Point3<f64>,
    force_link: Vector3<f64>,
    t0: f64,
    duration_s: f64,
    magnitude_n: f64,
    simultaneous: usize,
}

fn bind(robot: &Robot, motion: &Motion, touches: &[Touch]) -> Result<Vec<Bound>, IntrinsicError> {
    let mut out = Vec::with_capacity(touches.len());
    for (i, t) in touches.iter().enumerate() {
        let link = robot
            .link_index(&t.link)
            .ok_or_else(|| IntrinsicError::UnknownLink {
                robot: robot.name.clone(),
                link: t.link.clone(),
            })?;
        let bad = |what: String| {
            IntrinsicError::BadParameter(format!("touch {i} (link `{}`): {what}", t.link))
        };
        if robot.links[link].collision.is_empty() {
            return Err(bad("the link has no surface".into()));
        }
        if !(t.p.iter().chain(&t.f).all(|x| x.is_finite())
            && t.t0.is_finite()
            && t.duration_s.is_finite())
        {
            return Err(bad("numbers must be finite".into()));
        }
        if t.t0 < FIRST_TOUCH_S {
            return Err(bad(format!(
                "t0 = {} s is before {FIRST_TOUCH_S} s (the sensors are tared before)",
                t.t0
            )));
        }
        if t.duration_s <= 0.1 {
            return Err(bad(format!(
                "duration_s = {} s must exceed 0.1 s",
                t.duration_s
            )));
        }
        let (q, _, _) = motion.state(t.t0);
        let pose = robot.link_poses(&q)[link];
        let given = Point3::from(t.p);
        let p = project_on_link(robot, link, &pose, &given);
        // a point well off the link is a typing error, not a touch to snap onto it
        let off = (p - given).norm();
        if off > MAX_OFF_LINK_M {
            return Err(bad(format!(
                "p is {:.0} mm from the link's surface (at most {:.0} mm)",
                off * 1000.0,
                MAX_OFF_LINK_M * 1000.0
            )));
        }
        let f = Vector3::from(t.f);
        out.push(Bound {
            link,
            point_link: pose.inverse_transform_point(&p),
            force_link: pose.inverse_transform_vector(&f),
            t0: t.t0,
            duration_s: t.duration_s,
            magnitude_n: f.norm(),
            simultaneous: touches.iter().filter(|o| o.t0 == t.t0).count(),
        });
    }
    Ok(out)
}

/// What one method made of one touch.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MethodOutcome {
    /// A contact within the gate ([`GATE_M`], right link) in at least half of the window.
    pub detected: bool,
    /// Not detected, but a contact reported elsewhere (outside the gate or on another link) in
    /// at least half of the window: a false localization.
    pub mislocalized: bool,
    pub loc_err_m: Option<f64>,
    pub force_err_n: Option<f64>,
    pub latency_s: Option<f64>,
    /// Fraction of the window's samples with the right link reported.
    pub right_link: f64,
}

/// Both methods on one touch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchOutcome {
    pub link: String,
    pub force_n: f64,
    pub contacts: usize,
    pub skin: MethodOutcome,
    pub intrinsic: MethodOutcome,
}

/// p50 and p95 (nearest rank; null when there is nothing to rank).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub p50: Option<f64>,
    pub p95: Option<f64>,
}

impl Percentiles {
    pub fn of(values: &[f64]) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| {
            (!v.is_empty()).then(|| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1])
        };
        Self {
            p50: rank(0.5),
            p95: rank(0.95),
        }
    }
}

/// Per force bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForceBin {
    pub lo_n: f64,
    pub hi_n: Option<f64>,
    pub touches: usize,
    pub detection_rate: Option<f64>,
    /// Touches not detected (1 − detection rate); of them, reported in the wrong place:
    pub miss_rate: Option<f64>,
    pub false_localization_rate: Option<f64>,
    pub loc_err_mm: Percentiles,
}

/// Per number of simultaneous contacts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactsBin {
    pub contacts: usize,
    pub touches: usize,
    pub detection_rate: Option<f64>,
    pub miss_rate: Option<f64>,
    pub false_localization_rate: Option<f64>,
    pub loc_err_mm: Percentiles,
}

/// Summary of one method (the `M` of `hexskin localize --json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodReport {
    pub detection_rate: Option<f64>,
    /// 1 − detection rate: touches with no contact within the gate most of the time.
    pub miss_rate: Option<f64>,
    /// Touches reported in the wrong place (outside the gate or on another link).
    pub false_localization_rate: Option<f64>,
    /// Contacts reported while nothing touched the robot: onsets per minute of untouched time.
    pub false_alarms_per_min: Option<f64>,
    /// Untouched time the false alarms were counted over (s).
    pub untouched_s: f64,
    /// Errors over the detected touches only (within the gate).
    pub loc_err_mm: Percentiles,
    pub force_err_n: Percentiles,
    /// Median latency of the detected touches.
    pub latency_ms: Option<f64>,
    pub by_force: Vec<ForceBin>,
    pub by_contacts: Vec<ContactsBin>,
}

/// Both methods.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Methods {
    pub skin: MethodReport,
    pub intrinsic: MethodReport,
}

/// The summary of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub touches: usize,
    /// The intrinsic sensor layout and how many values it measures (000's SARA: 16).
    pub sensors: String,
    pub measurements: usize,
    /// The model-error profile of the run.
    pub model_error: String,
    /// The joints without a torque sensor were read from their motor currents.
    pub motor_currents: bool,
    /// How many contacts the layout can separate, derived from its sensor equations.
    pub separable: super::sensors::Separable,
    pub methods: Methods,
}

/// Force bin edges of the report (the last bin is open).
pub const FORCE_BINS_N: [f64; 4] = [0.3, 1.0, 3.0, 10.0];

fn summarize(
    outcomes: &[TouchOutcome],
    pick: impl Fn(&TouchOutcome) -> &MethodOutcome,
) -> MethodReport {
    let share = |set: &[&TouchOutcome], f: &dyn Fn(&MethodOutcome) -> bool| {
        (!set.is_empty())
            .then(|| set.iter().filter(|o| f(pick(o))).count() as f64 / set.len() as f64)
    };
    let rate = |set: &[&TouchOutcome]| share(set, &|o| o.detected);
    let miss = |set: &[&TouchOutcome]| share(set, &|o| !o.detected);
    let wrong = |set: &[&TouchOutcome]| share(set, &|o| o.mislocalized);
    let loc = |set: &[&TouchOutcome]| {
        Percentiles::of(
            &set.iter()
                .filter_map(|o| pick(o).loc_err_m.map(|e| e * 1000.0))
                .collect::<Vec<_>>(),
        )
    };
    let all: Vec<&TouchOutcome> = outcomes.iter().collect();
    let mut latencies: Vec<f64> = outcomes
        .iter()
        .filter_map(|o| pick(o).latency_s.map(|l| l * 1000.0))
        .collect();
    latencies.sort_by(f64::total_cmp);
    let by_force = (0..FORCE_BINS_N.len())
        .map(|b| {
            let (lo, hi) = (FORCE_BINS_N[b], FORCE_BINS_N.get(b + 1).copied());
            let set: Vec<&TouchOutcome> = outcomes
                .iter()
                .filter(|o| o.force_n >= lo && hi.is_none_or(|h| o.force_n < h))
                .collect();
            ForceBin {
                lo_n: lo,
                hi_n: hi,
                touches: set.len(),
                detection_rate: rate(&set),
                miss_rate: miss(&set),
                false_localization_rate: wrong(&set),
                loc_err_mm: loc(&set),
            }
        })
        .collect();
    let mut counts: Vec<usize> = outcomes.iter().map(|o| o.contacts).collect();
    counts.sort_unstable();
    counts.dedup();
    let by_contacts = counts
        .into_iter()
        .map(|c| {
            let set: Vec<&TouchOutcome> = outcomes.iter().filter(|o| o.contacts == c).collect();
            ContactsBin {
                contacts: c,
                touches: set.len(),
                detection_rate: rate(&set),
                miss_rate: miss(&set),
                false_localization_rate: wrong(&set),
                loc_err_mm: loc(&set),
            }
        })
        .collect();
    MethodReport {
        detection_rate: rate(&all),
        miss_rate: miss(&all),
        false_localization_rate: wrong(&all),
        false_alarms_per_min: None,
        untouched_s: 0.0,
        loc_err_mm: loc(&all),
        force_err_n: Percentiles::of(
            &outcomes
                .iter()
                .filter_map(|o| pick(o).force_err_n)
                .collect::<Vec<_>>(),
        ),
        latency_ms: Percentiles::of(&latencies).p50,
        by_force,
        by_contacts,
    }
}

/// Everything an experiment produced.
#[derive(Debug, Clone)]
pub struct ExperimentResult {
    pub outcomes: Vec<TouchOutcome>,
    pub report: Report,
    /// The intrinsic contact estimates as touch trajectories (when recorded).
    pub trajectories: Vec<TouchFile>,
    /// Samples at which the intrinsic method reported a contact while nothing touched the robot.
    pub intrinsic_false_reports: usize,
    pub skin_false_reports: usize,
}

/// Contacts reported while nothing touches the robot: the untouched samples and the onsets.
#[derive(Debug, Clone, Copy, Default)]
struct Idle {
    samples: usize,
    onsets: usize,
    reporting: bool,
}

impl Idle {
    /// One scored sample: `touched` (a touch is in progress), `falsely` (a contact reported
    /// while none is).
    fn sample(&mut self, touched: bool, falsely: bool) {
        if touched {
            self.reporting = false;
            return;
        }
        self.samples += 1;
        self.onsets += usize::from(falsely && !self.reporting);
        self.reporting = falsely;
    }

    /// Onsets per minute over the untouched time, at `dt_s` per sample.
    fn fill(&self, report: &mut MethodReport, dt_s: f64) {
        report.untouched_s = self.samples as f64 * dt_s;
        report.false_alarms_per_min =
            (self.samples > 0).then(|| self.onsets as f64 / (report.untouched_s / 60.0));
    }
}

#[derive(Debug, Clone, Default)]
struct Tally {
    window: usize,
    hits: usize,
    /// Window samples with a contact reported for the touch, but outside the gate.
    wrong: usize,
    right_link: usize,
    loc_sum: f64,
    force_sum: f64,
    first: Option<f64>,
}

impl Tally {
    fn outcome(&self) -> MethodOutcome {
        let detected = self.window > 0 && 2 * self.hits >= self.window;
        let mislocalized = !detected && 2 * (self.hits + self.wrong) >= self.window.max(1);
        let mean = |s: f64| (self.hits > 0).then(|| s / self.hits as f64);
        MethodOutcome {
            detected,
            mislocalized,
            loc_err_m: if detected { mean(self.loc_sum) } else { None },
            force_err_n: if detected { mean(self.force_sum) } else { None },
            latency_s: if detected { self.first } else { None },
            right_link: if self.window > 0 {
                self.right_link as f64 / self.window as f64
            } else {
                0.0
            },
        }
    }
}

/// Match estimates to the active touches (at most two: try every assignment), then tally.
#[allow(clippy::too_many_arguments)]
fn score(
    t: f64,
    robot: &Robot,
    active: &[(usize, Vector3<f64>, Vector3<f64>)],
    ests: &[Reported],
    bound: &[Bound],
    tallies: &mut [Tally],
    settle_s: f64,
    ramp_s: f64,
) -> usize {
    if active.is_empty() {
        return usize::from(!ests.is_empty());
    }
    // Greedy by distance (exact for ≤ 2 × 2 when done over all pairs sorted).
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (ai, (_, p, _)) in active.iter().enumerate() {
        for (ei, e) in ests.iter().enumerate() {
            pairs.push(((e.point_m - p).norm(), ai, ei));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut used_a, mut used_e) = (vec![false; active.len()], vec![false; ests.len()]);
    let mut matched: Vec<Option<usize>> = vec![None; active.len()];
    for (_, ai, ei) in pairs {
        if !used_a[ai] && !used_e[ei] {
            used_a[ai] = true;
            used_e[ei] = true;
            matched[ai] = Some(ei);
        }
    }
    for (ai, (ti, p, f)) in active.iter().enumerate() {
        let b = &bound[*ti];
        let tally = &mut tallies[*ti];
        if matched[ai].is_some() && tally.first.is_none() && t <= b.t0 + b.duration_s {
            tally.first = Some(t - b.t0);
        }
        let in_window = t >= b.t0 + settle_s && t <= b.t0 + b.duration_s - ramp_s;
        if !in_window {
            continue;
        }
        tally.window += 1;
        if let Some(ei) = matched[ai] {
            let e = &ests[ei];
            let right_link = e.link == robot.links[b.link].name;
            tally.right_link += usize::from(right_link);
            let err = (e.point_m - p).norm();
            if right_link && err <= GATE_M {
                tally.hits += 1;
                tally.loc_sum += err;
                tally.force_sum += (e.force_n - f).norm();
            } else {
                tally.wrong += 1;
            }
        }
    }
    0
}

/// Run both methods on the same touches.
pub fn run_experiment(
    robot: &Robot,
    frames: &FtSensorFrames,
    skin_layout: &SkinLayout,
    touches: &[Touch],
    motion: &Motion,
    config: &ExperimentConfig,
    seed: u64,
) -> Result<ExperimentResult, IntrinsicError> {
    run_experiment_with_progress(
        robot,
        frames,
        skin_layout,
        touches,
        motion,
        config,
        seed,
        &mut |_, _| {},
    )
}

/// [`run_experiment`], calling `progress(done, total)` with simulated steps every 0.1 s of
/// simulated time.
#[allow(clippy::too_many_arguments)]
pub fn run_experiment_with_progress(
    robot: &Robot,
    frames: &FtSensorFrames,
    skin_layout: &SkinLayout,
    touches: &[Touch],
    motion: &Motion,
    config: &ExperimentConfig,
    seed: u64,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ExperimentResult, IntrinsicError> {
    run_experiment_observed(
        robot,
        frames,
        skin_layout,
        touches,
        motion,
        config,
        seed,
        progress,
        &mut |_| {},
    )
}

/// What one simulated sensor step shows, for publishing or recording (the experiment itself
/// does no I/O): the robot's state, the contacts applied to it (ground truth), the intrinsic
/// estimates of the step (000 eq. 10–11) and, on the steps the skin is sampled, the skin's.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    pub t_s: f64,
    /// The arm's true joint positions (ground truth: for recordings and scoring).
    pub q_rad: &'a [f64],
    /// What the robot knows: its encoders' reading and its own (imperfect) model.
    pub encoders_rad: &'a [f64],
    pub model: &'a Robot,
    pub qd_rad_s: &'a [f64],
    pub contacts: &'a [PointForce],
    pub intrinsic: &'a [ContactEstimate],
    /// `None` on the steps between two skin samples.
    pub skin: Option<&'a [SkinEstimate]>,
}

/// [`run_experiment_with_progress`], also handing every sensor step (8 kHz) to `on_step`: the
/// world ([`TouchWorld`]) and the robot's sensing ([`TouchSensing`]) in one loop, with no line
/// between them (the `hexskin localize` command runs the same two across the robot's line).
#[allow(clippy::too_many_arguments)]
pub fn run_experiment_observed(
    robot: &Robot,
    frames: &FtSensorFrames,
    skin_layout: &SkinLayout,
    touches: &[Touch],
    motion: &Motion,
    config: &ExperimentConfig,
    seed: u64,
    progress: &mut dyn FnMut(usize, usize),
    on_step: &mut dyn FnMut(&StepView<'_>),
) -> Result<ExperimentResult, IntrinsicError> {
    let mut world = TouchWorld::new(robot, frames, skin_layout, touches, motion, config, seed)?;
    let mut sensing = TouchSensing::new(world.robot_model(), skin_layout, config)?;
    let steps = world.steps();
    let progress_every = ((0.1 / world.dt_s()) as usize).max(1);
    for k in 0..steps {
        if k % progress_every == 0 {
            progress(k, steps);
        }
        let s = world.step()?;
        let est = sensing.intrinsic(&s.measurement);
        let sk = s
            .skin_readings
            .as_ref()
            .map(|r| sensing.skin(&s.measurement.q_rad, r));
        on_step(&StepView {
            t_s: s.t_s,
            q_rad: &s.q_rad,
            encoders_rad: &s.measurement.q_rad,
            model: &world.robot_model().robot,
            qd_rad_s: &s.qd_rad_s,
            contacts: &s.contacts,
            intrinsic: &est,
            skin: sk.as_deref(),
        });
        world.score(
            &s.truth,
            &reported(&est),
            sk.as_deref().map(reported_skin).as_deref(),
        );
    }
    let mut result = world.finish();
    result.trajectories = sensing.finish();
    Ok(result)
}

/// What scoring needs of the intrinsic estimates.
pub fn reported(est: &[ContactEstimate]) -> Vec<Reported> {
    est.iter()
        .map(|e| Reported::new(&e.link, e.point_m, e.force_n))
        .collect()
}

/// What scoring needs of the skin's estimates.
pub fn reported_skin(est: &[SkinEstimate]) -> Vec<Reported> {
    est.iter()
        .map(|e| Reported::new(&e.link, e.point_m, e.force_n))
        .collect()
}

/// One contact a method reported, as scoring takes it (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Reported {
    pub link: String,
    pub point_m: Vector3<f64>,
    pub force_n: Vector3<f64>,
}

impl Reported {
    pub fn new(link: &str, point_m: Vector3<f64>, force_n: Vector3<f64>) -> Self {
        Self {
            link: link.into(),
            point_m,
            force_n,
        }
    }
}

/// The truth of one sensor step, kept by whoever scores it later (the touches in progress).
#[derive(Debug, Clone, PartialEq)]
pub struct StepTruth {
    pub t_s: f64,
    /// (touch index, world point, force) of the touches in progress (and in their tail).
    active: Vec<(usize, Vector3<f64>, Vector3<f64>)>,
    /// The skin was sampled at this step.
    pub skin_sampled: bool,
}

/// One sensor step of the world: what the robot's sensors read, and the truth behind it.
#[derive(Debug, Clone)]
pub struct WorldStep {
    pub t_s: f64,
    /// Every intrinsic sensor and the link-side encoders (what the robot receives).
    pub measurement: Measurement,
    /// The motor-side positions (SARA has both; equal to the link side on a rigid arm).
    pub q_motor_rad: Vec<f64>,
    /// Every skin cell's three force readings, on the steps the skin is sampled.
    pub skin_readings: Option<Vec<[f64; 3]>>,
    /// Ground truth, for recordings and scoring only.
    pub q_rad: Vec<f64>,
    pub qd_rad_s: Vec<f64>,
    pub contacts: Vec<PointForce>,
    pub truth: StepTruth,
}

/// The world of the touch experiment: the arm as it is (with the drawn errors), its motion, the
/// touches on it, its intrinsic sensors and its skin, one sensor step (8 kHz) at a time; and the
/// scoring of what a robot reported against the touches. The robot's side is [`TouchSensing`],
/// which sees only the [`WorldStep`]'s measurement and skin readings.
pub struct TouchWorld {
    robot: Robot,
    motion: Motion,
    bound: Vec<Bound>,
    config: ExperimentConfig,
    sensors: IntrinsicSensors,
    elastic: Option<super::model_error::Elastic>,
    skin: SkinModel,
    skin_rng: ChaCha8Rng,
    model_layout: SensorLayout,
    layout_name: String,
    measurements: usize,
    separable: super::sensors::Separable,
    dt: f64,
    skin_every: usize,
    steps: usize,
    k: usize,
    tally_i: Vec<Tally>,
    tally_s: Vec<Tally>,
    false_i: usize,
    false_s: usize,
    idle_i: Idle,
    idle_s: Idle,
}

impl TouchWorld {
    pub fn new(
        robot: &Robot,
        frames: &FtSensorFrames,
        skin_layout: &SkinLayout,
        touches: &[Touch],
        motion: &Motion,
        config: &ExperimentConfig,
        seed: u64,
    ) -> Result<Self, IntrinsicError> {
        motion.validate(robot.dof())?;
        if !(config.skin_rate_hz > 0.0 && config.ramp_s > 0.0 && config.settle_s >= config.ramp_s) {
            return Err(IntrinsicError::BadParameter(
                "experiment: skin_rate_hz > 0 and settle_s ≥ ramp_s > 0".into(),
            ));
        }
        let bound = bind(robot, motion, touches)?;
        let layout = SensorLayout::new(robot, frames)?
            .with_joint_sensors(&config.joint_sensors)?
            .with_motor_currents(config.motor_currents);
        let (layout_name, measurements) = (layout.name.clone(), layout.measurements());
        let separable = layout.separable();
        // the robot as it is (the sensors) and as the estimator models it
        let profile = super::model_error::ModelError::profile(&config.model_error)?;
        let drawn = profile.draw(robot, seed);
        let model_layout = SensorLayout {
            robot: drawn.model.clone(),
            ..layout.clone()
        };
        let mut sensor_config = config.sensors.clone();
        if let Some(noise) = profile.noise {
            sensor_config.noise = noise;
        }
        let elastic = profile
            .joint_stiffness_nm_per_rad
            .map(|k| super::model_error::Elastic::new(k, robot.dof(), config.sensors.dt_s()));
        let mut sensors = IntrinsicSensors::new(layout, sensor_config, seed)?;
        if !profile.is_none() || config.motor_currents {
            sensors = sensors.with_errors(drawn);
        }
        let skin = SkinModel::new(robot, skin_layout, config.skin)?;
        let dt = config.sensors.dt_s();
        let end_s = bound
            .iter()
            .map(|b| b.t0 + b.duration_s)
            .fold(TARE_S[1], f64::max)
            + TAIL_S
            + config.idle_s.max(0.0);
        Ok(Self {
            robot: robot.clone(),
            motion: motion.clone(),
            tally_i: vec![Tally::default(); bound.len()],
            tally_s: vec![Tally::default(); bound.len()],
            bound,
            config: config.clone(),
            sensors,
            elastic,
            skin,
            skin_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5_c1e),
            model_layout,
            layout_name,
            measurements,
            separable,
            dt,
            skin_every: skin_every(config),
            steps: (end_s / dt).ceil() as usize,
            k: 0,
            false_i: 0,
            false_s: 0,
            idle_i: Idle::default(),
            idle_s: Idle::default(),
        })
    }

    /// The robot as its own model describes it (the drawn model errors in it) and the sensors it
    /// has: what a robot knows of itself from its files, handed to its side once.
    pub fn robot_model(&self) -> &SensorLayout {
        &self.model_layout
    }

    /// Sensor steps of the whole experiment.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Steps run so far.
    pub fn steps_done(&self) -> usize {
        self.k
    }

    /// The sensor period (s).
    pub fn dt_s(&self) -> f64 {
        self.dt
    }

    fn ramp(&self, b: &Bound, t: f64) -> f64 {
        let (a, e) = (t - b.t0, b.t0 + b.duration_s - t);
        if a < 0.0 || e < 0.0 {
            0.0
        } else {
            let s = a.min(e).min(self.config.ramp_s) / self.config.ramp_s;
            0.5 * (1.0 - (std::f64::consts::PI * s).cos())
        }
    }

    /// Run the next sensor step (after the last one, an error).
    pub fn step(&mut self) -> Result<WorldStep, IntrinsicError> {
        if self.k >= self.steps {
            return Err(IntrinsicError::BadParameter(format!(
                "the experiment ended after {} sensor steps",
                self.steps
            )));
        }
        let k = self.k;
        self.k += 1;
        let t = k as f64 * self.dt;
        let (q_cmd, qd_cmd, qdd_cmd) = self.motion.state(t);
        // where the arm is: the motion, and with elastic joints the last step's deflection
        let q = match &self.elastic {
            Some(e) => q_cmd
                .iter()
                .zip(e.deflection())
                .map(|(a, b)| a + b)
                .collect(),
            None => q_cmd.clone(),
        };
        let poses = self.robot.link_poses(&q);
        let mut contacts: Vec<PointForce> = Vec::new();
        let mut active: Vec<(usize, Vector3<f64>, Vector3<f64>)> = Vec::new();
        for (ti, b) in self.bound.iter().enumerate() {
            let s = self.ramp(b, t);
            // A touch stays matchable for a short tail after it ends (the observer's filter decays).
            if t >= b.t0 && t <= b.t0 + b.duration_s + TAIL_S {
                let pose = poses[b.link];
                let p = (pose * b.point_link).coords;
                let f = pose.rotation * b.force_link;
                active.push((ti, p, f * s));
                if s > 0.0 {
                    contacts.push(PointForce {
                        link: b.link,
                        point_m: p,
                        force_n: f * s,
                    });
                }
            }
        }
        let q_motor_rad = q_cmd.clone();
        let (q, qd, qdd) = match self.elastic.as_mut() {
            Some(e) => e.apply(&self.robot, (&q_cmd, &qd_cmd, &qdd_cmd), &contacts),
            None => (q_cmd, qd_cmd, qdd_cmd),
        };
        let measurement = self.sensors.sample(t, &q, &qd, &qdd, &contacts)?;
        let skin_sampled = k.is_multiple_of(self.skin_every);
        let skin_readings =
            skin_sampled.then(|| self.skin.readings(&poses, &contacts, &mut self.skin_rng));
        Ok(WorldStep {
            t_s: t,
            measurement,
            q_motor_rad,
            skin_readings,
            q_rad: q,
            qd_rad_s: qd,
            contacts,
            truth: StepTruth {
                t_s: t,
                active,
                skin_sampled,
            },
        })
    }

    /// Score what the robot reported for one step: its intrinsic contacts, and on a step the skin
    /// was sampled, its skin contacts (`None` there: the robot said nothing, no contact).
    pub fn score(&mut self, truth: &StepTruth, intrinsic: &[Reported], skin: Option<&[Reported]>) {
        let (t, settle, ramp) = (truth.t_s, self.config.settle_s, self.config.ramp_s);
        if t > TARE_S[1] {
            let falsely = score(
                t,
                &self.robot,
                &truth.active,
                intrinsic,
                &self.bound,
                &mut self.tally_i,
                settle,
                ramp,
            );
            self.false_i += falsely;
            self.idle_i.sample(!truth.active.is_empty(), falsely > 0);
        }
        if truth.skin_sampled {
            let skin = skin.unwrap_or(&[]);
            let falsely = score(
                t,
                &self.robot,
                &truth.active,
                skin,
                &self.bound,
                &mut self.tally_s,
                settle,
                ramp,
            );
            self.false_s += falsely;
            self.idle_s.sample(!truth.active.is_empty(), falsely > 0);
        }
    }

    /// The outcomes and the summary (without trajectories: those are the robot's).
    pub fn finish(self) -> ExperimentResult {
        let outcomes: Vec<TouchOutcome> = self
            .bound
            .iter()
            .enumerate()
            .map(|(i, b)| TouchOutcome {
                link: self.robot.links[b.link].name.clone(),
                force_n: b.magnitude_n,
                contacts: b.simultaneous,
                skin: self.tally_s[i].outcome(),
                intrinsic: self.tally_i[i].outcome(),
            })
            .collect();
        let mut report = Report {
            touches: outcomes.len(),
            sensors: self.layout_name,
            measurements: self.measurements,
            separable: self.separable,
            model_error: self.config.model_error.clone(),
            motor_currents: self.config.motor_currents,
            methods: Methods {
                skin: summarize(&outcomes, |o| &o.skin),
                intrinsic: summarize(&outcomes, |o| &o.intrinsic),
            },
        };
        self.idle_i.fill(&mut report.methods.intrinsic, self.dt);
        self.idle_s
            .fill(&mut report.methods.skin, self.dt * self.skin_every as f64);
        ExperimentResult {
            outcomes,
            report,
            trajectories: Vec::new(),
            intrinsic_false_reports: self.false_i,
            skin_false_reports: self.false_s,
        }
    }
}

/// Sensor steps per skin sample.
pub fn skin_every(config: &ExperimentConfig) -> usize {
    ((config.sensors.rate_hz / config.skin_rate_hz).round() as usize).max(1)
}
