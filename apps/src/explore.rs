//! The robot explores its own body (001 §4) — one driver over any [`robot::RobotLink`], used by
//! `hexskin explore` and by the grasp before it hugs:
//! 1. the structural exploration ([`selforg::StructuralExplorer`], ±Δφ runs, eq. 4) standing; when
//!    a DoF column stays empty (an axis aligned with gravity) it asks the operator to lay the
//!    robot down and explores again, OR-ing the two matrices (001 §4.2.1);
//! 2. the tree ([`selforg::extract_tree_observable`], §4.2.2–4.2.4), over the DoFs some cell
//!    noticed; the others are listed as unobservable;
//! 3. the sensory-motor map ([`selforg::SmmExplorer`], eq. 5–12) over key poses, standing, while
//!    the host learns what each cell reads of the robot itself in each pose (its baseline).
//!
//! Everything comes from accelerometer samples by cell ID and the joint encoders; progress and
//! results are published as `StateChange { source: "selforg", state: STAGE }` through the link.

use std::collections::{BTreeMap, BTreeSet};

use control::trajectory::KeyPoses;
use files::CliError;
use nalgebra::Vector3;
use robot::{OperatorRequest, RobotInput, SkinCalibration, StateChange};
use selforg::{
    ActivityMatrix, ExplorationResult, ExplorerConfig, KinematicTree, NamedPose, PatternConfig,
    Progress, SensoryMotorMap, SmmExplorer, SmmResult, StructuralExplorer, StructureError,
    extract_tree_observable,
};

use crate::host::{HostView, Ticker, wait_for_network};

/// Reaction vectors shorter than this are cut when the map is decoupled (eq. 13).
pub const SUPPRESSION_THRESHOLD: f64 = 0.2;

/// Longest wait for the skin network to organize and stream before exploring (robot's clock, s).
pub const ORGANIZE_TIMEOUT_S: f64 = 5.0;
/// Quiet time after every cell streams, before exploring (s).
const WARMUP_S: f64 = 0.2;

/// The accelerometer samples of a tick, for the explorers.
fn accel_samples(input: &RobotInput) -> impl Iterator<Item = (f64, u16, Vector3<f64>)> + '_ {
    input
        .skin
        .samples
        .iter()
        .filter(|s| s.fresh & 0b100 != 0)
        .map(|s| (s.t_ns as f64 * 1e-9, s.cell_id, Vector3::from(s.accel_mps2)))
}

/// How the static base is held for the structural exploration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Orientation {
    /// Standing; a second, lying run only when some DoF column stayed empty.
    Auto,
    /// Standing only.
    Standing,
    /// Lying only (the operator lays the robot down first).
    Lying,
    /// Standing and lying, OR-ed.
    Both,
}

/// What to explore.
#[derive(Debug, Clone)]
pub struct ExploreConfig {
    pub orientation: Orientation,
    pub explorer: ExplorerConfig,
    pub pattern: PatternConfig,
    /// The key poses of the sensory-motor map; `None`: the structure only.
    pub poses: Option<Vec<NamedPose>>,
    /// The robot's joint limits (lower, upper; rad) from its own model, per DoF; empty: not
    /// known. A DoF that stands within a step of a limit is moved inside before the structural
    /// exploration ([`off_limits_pose`]): at a limit one of its two runs is blocked and the other
    /// only returns to it, so the DoF would move nothing.
    pub joint_limits_rad: Vec<(f64, f64)>,
    /// The DoFs that translate (prismatic joints, from the robot's own model): judged by what
    /// the cells feel while they move (`StructuralExplorer::set_translational`).
    pub translational_dofs: Vec<usize>,
}

/// Where each DoF should stand for the structural exploration: `q_rad` itself, unless it lies
/// within `step_rad` (plus 0.05 rad) of a limit; then as near as it can be with that margin, or
/// mid-range for a range too narrow for it. `None` when every DoF may stay.
pub fn off_limits_pose(q_rad: &[f64], limits: &[(f64, f64)], step_rad: f64) -> Option<Vec<f64>> {
    if limits.len() != q_rad.len() {
        return None;
    }
    let margin = step_rad.abs() + 0.05;
    let target: Vec<f64> = q_rad
        .iter()
        .zip(limits)
        .map(|(&q, &(lo, hi))| {
            if !(lo.is_finite() && hi.is_finite()) {
                q
            } else if hi - lo >= 2.0 * margin {
                q.clamp(lo + margin, hi - margin)
            } else {
                0.5 * (lo + hi)
            }
        })
        .collect();
    target
        .iter()
        .zip(q_rad)
        .any(|(t, q)| (t - q).abs() > 1e-6)
        .then_some(target)
}

/// Move to [`off_limits_pose`] (joint velocities at most the explorer's, proportional to the
/// error), at most 20 s; the input of the last tick.
fn move_off_limits(
    t: &mut Ticker,
    cfg: &ExploreConfig,
    mut input: RobotInput,
    view: &mut HostView,
) -> Result<RobotInput, CliError> {
    let e = &cfg.explorer;
    let Some(target) = off_limits_pose(&input.encoders.q_rad, &cfg.joint_limits_rad, e.step_rad)
    else {
        return Ok(input);
    };
    let moved: Vec<usize> = (0..target.len())
        .filter(|&d| (target[d] - input.encoders.q_rad[d]).abs() > 1e-6)
        .collect();
    publish(t, input.t_ns, "off_limits", format!("{moved:?}"))?;
    let end_s = input.time_s() + 20.0;
    loop {
        let q = &input.encoders.q_rad;
        let err: Vec<f64> = target.iter().zip(q).map(|(a, b)| a - b).collect();
        if err.iter().all(|x| x.abs() < 1e-3) || input.time_s() > end_s {
            break;
        }
        let v: Vec<f64> = err
            .iter()
            .map(|x| (x * e.position_gain_per_s).clamp(-e.max_velocity_rad_s, e.max_velocity_rad_s))
            .collect();
        input = t.velocity(&v)?;
        view.take(&input);
    }
    input = t.velocity(&vec![0.0; target.len()])?;
    view.take(&input);
    Ok(input)
}

/// What the skin network gave before the exploration started.
#[derive(Debug, Clone, Default)]
pub struct SkinReady {
    /// Cells in the host's map.
    pub known: usize,
    /// Cells of the map that never sent a sample within [`ORGANIZE_TIMEOUT_S`]: the exploration
    /// goes on without them (reported, not fatal).
    pub silent: Vec<u16>,
    /// The robot's clock when the exploration started (s).
    pub start_s: f64,
}

/// What the exploration found.
#[derive(Debug)]
pub struct Exploration {
    pub skin: SkinReady,
    /// Per orientation explored (`standing`, `lying`), in order.
    pub orientations: Vec<(String, ExplorationResult)>,
    /// The activity matrix, OR-ed over the orientations.
    pub activity: ActivityMatrix,
    pub tree: Result<KinematicTree, StructureError>,
    /// DoFs no cell noticed in any orientation (empty columns of `activity`): the tree is
    /// learned without them ([`selforg::extract_tree_observable`]).
    pub unobservable_dofs: Vec<usize>,
    /// The raw map (eq. 12) and the time it took (s).
    pub smm: Option<(SmmResult, f64)>,
    /// Structural exploration time (s), all orientations.
    pub structure_time_s: f64,
    /// The host's view with the baselines learnt in each key pose.
    pub view: HostView,
    /// The robot's clock at the end (s).
    pub end_s: f64,
    /// A stop asked for from outside (Ctrl-C, SIGTERM) while the map was explored: the structure
    /// and the tree are whole, the map is not (`smm` is `None`). The caller keeps what it can
    /// and ends with this error.
    pub interrupted: Option<CliError>,
}

/// Tick at rest until the host's map is complete and every cell in it has sent an accelerometer
/// sample, then 0.2 s more (`WARMUP_S`). A cell that has not streamed by [`ORGANIZE_TIMEOUT_S`] is
/// left out (in [`SkinReady::silent`], with a warning): one dead patch must not stop a robot from
/// exploring the rest of its body. No cell at all, or no complete map, is an error.
pub fn wait_for_skin(t: &mut Ticker) -> Result<(SkinReady, RobotInput), CliError> {
    let zero = vec![0.0; t.dof()];
    let mut known: BTreeSet<u16> = BTreeSet::new();
    let mut heard: BTreeSet<u16> = BTreeSet::new();
    let mut ready_at: Option<f64> = None;
    loop {
        let input = t.velocity(&zero)?;
        heard.extend(accel_samples(&input).map(|(_, id, _)| id));
        if let Some(topo) = &input.skin.topology {
            known = topo.cells.iter().map(|c| c.cell_id).collect();
        }
        let now = input.time_s();
        let organized = input.skin.host.organized && !known.is_empty();
        if ready_at.is_none() && organized && known.is_subset(&heard) {
            ready_at = Some(now);
        }
        if ready_at.is_some_and(|r| now >= r + WARMUP_S) {
            let ready = SkinReady {
                known: known.len(),
                silent: vec![],
                start_s: now,
            };
            return Ok((ready, input));
        }
        if now > ORGANIZE_TIMEOUT_S {
            let silent: Vec<u16> = known.difference(&heard).copied().collect();
            if !organized || heard.is_empty() {
                return Err(CliError::runtime(format!(
                    "the skin network did not organize within {ORGANIZE_TIMEOUT_S} s: {} of {} cells streamed",
                    heard.intersection(&known).count(),
                    known.len()
                )));
            }
            tracing::warn!(
                target: "hexskin::explore",
                "{} of {} cells never streamed within {ORGANIZE_TIMEOUT_S} s; exploring without them: {silent:?}",
                silent.len(),
                known.len()
            );
            let ready = SkinReady {
                known: known.len(),
                silent,
                start_s: now,
            };
            return Ok((ready, input));
        }
    }
}

fn publish(t: &mut Ticker, t_ns: u64, state: &str, detail: String) -> Result<(), CliError> {
    t.publish(StateChange {
        t_ns,
        source: "selforg".into(),
        state: state.into(),
        detail,
    })
}

/// Poll an explorer once per tick to its end, feeding it the tick's accelerometer samples;
/// publish its progress under `stage` whenever its phase, run or pose, or DoF changes. `request`
/// goes to the operator with the first command (lay the robot down for this run).
/// `each_tick` sees the progress before every command (the baseline learning, a progress bar).
#[allow(clippy::too_many_arguments)]
fn drive<X: Explorer>(
    t: &mut Ticker,
    x: &mut X,
    mut input: RobotInput,
    stage: &str,
    mut request: Option<OperatorRequest>,
    view: &mut HostView,
    each_tick: &mut dyn FnMut(&Progress, &mut HostView, f64),
) -> Result<RobotInput, CliError> {
    let bad = |e: selforg::ExploreError| CliError::runtime(format!("{stage}: {e}"));
    let mut last_key = None;
    while let Some(v) = x.poll(input.time_s(), &input.encoders.q_rad).map_err(bad)? {
        let p = x.progress();
        let key = (p.phase, p.run_or_pose, p.dof);
        if last_key != Some(key) {
            last_key = Some(key);
            let detail = serde_json::to_string(&p).unwrap_or_default();
            publish(t, input.t_ns, stage, detail)?;
        }
        each_tick(&p, view, input.time_s());
        input = t.command(&v, request.take())?;
        view.take(&input);
        for (ts, id, a) in accel_samples(&input) {
            x.sample(ts, id, a).map_err(bad)?;
        }
    }
    Ok(input)
}

/// The two explorers as [`drive`] polls them.
trait Explorer {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Result<Option<Vec<f64>>, selforg::ExploreError>;
    fn sample(&mut self, t_s: f64, id: u16, a: Vector3<f64>) -> Result<(), selforg::ExploreError>;
    fn progress(&self) -> Progress;
}

impl Explorer for StructuralExplorer {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Result<Option<Vec<f64>>, selforg::ExploreError> {
        Ok(self.poll_command(now_s, q)?.map(|c| c.velocities_rad_s))
    }
    fn sample(&mut self, t_s: f64, id: u16, a: Vector3<f64>) -> Result<(), selforg::ExploreError> {
        self.handle_sample(t_s, id, a).map(|_| ())
    }
    fn progress(&self) -> Progress {
        StructuralExplorer::progress(self)
    }
}

impl Explorer for SmmExplorer {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Result<Option<Vec<f64>>, selforg::ExploreError> {
        Ok(self.poll_command(now_s, q)?.map(|c| c.velocities_rad_s))
    }
    fn sample(&mut self, t_s: f64, id: u16, a: Vector3<f64>) -> Result<(), selforg::ExploreError> {
        self.handle_sample(t_s, id, a).map(|_| ())
    }
    fn progress(&self) -> Progress {
        SmmExplorer::progress(self)
    }
}

/// Explore the robot's body over `t` (see the module doc), from the skin as it was found ready
/// (`skin`, `input`: [`wait_for_skin`], or [`wait_for_network`] with a calibration). `progress_s`
/// is called every tick with the robot's time spent exploring so far (for a progress bar).
pub fn explore(
    t: &mut Ticker,
    cfg: &ExploreConfig,
    (skin, mut input): (SkinReady, RobotInput),
    progress_s: &mut dyn FnMut(f64),
) -> Result<Exploration, CliError> {
    let dof = t.dof();
    let start = skin.start_s;
    publish(
        t,
        input.t_ns,
        "start",
        serde_json::json!({"robot": t.info.robot, "dof": dof, "cells": skin.known, "silent": skin.silent})
            .to_string(),
    )?;
    let mut view = HostView::default();
    // 1. Structural exploration, one or two orientations.
    let mut order: Vec<&str> = match cfg.orientation {
        Orientation::Auto | Orientation::Standing => vec!["standing"],
        Orientation::Lying => vec!["lying"],
        Orientation::Both => vec!["standing", "lying"],
    };
    input = move_off_limits(t, cfg, input, &mut view)?;
    let mut orientations: Vec<(String, ExplorationResult)> = Vec::new();
    let mut lying = false;
    let mut i = 0;
    while i < order.len() {
        let name = order[i];
        // the operator lays the robot down with the run's first command (stands it up after)
        let request = (name == "lying" && !lying).then_some(OperatorRequest::LayDown);
        lying |= request.is_some();
        publish(t, input.t_ns, "orientation", name.to_string())?;
        let mut x = StructuralExplorer::new(cfg.explorer.clone(), dof)
            .map_err(|e| CliError::runtime(e.to_string()))?;
        x.set_translational(&cfg.translational_dofs);
        input = drive(
            t,
            &mut x,
            input,
            "structure",
            request,
            &mut view,
            &mut |_, _, now| progress_s(now - start),
        )?;
        let r = x
            .finish()
            .map_err(|e| CliError::runtime(format!("structure: {e}")))?;
        publish(
            t,
            input.t_ns,
            "activity",
            serde_json::json!({"orientation": name, "empty_dofs": r.empty_dofs,
                "unmeasured": r.unmeasured.len(), "matrix": r.matrix.to_text()})
            .to_string(),
        )?;
        if cfg.orientation == Orientation::Auto && i == 0 && r.needs_second_orientation() {
            order.push("lying");
        }
        orientations.push((name.to_string(), r));
        i += 1;
    }
    let structure_time_s = input.time_s() - start;
    // stand still (and up), one tick, before anything else
    input = t.command(&vec![0.0; dof], Some(OperatorRequest::StandUp))?;
    view.take(&input);
    let mut activity = orientations[0].1.matrix.clone();
    for (_, r) in &orientations[1..] {
        activity = activity.or(&r.matrix).map_err(|e| {
            CliError::runtime(format!("activity matrix: OR of the orientations: {e}"))
        })?;
    }
    // 2. The tree.
    let (tree, unobservable_dofs) = match extract_tree_observable(&activity) {
        Ok((tree, unobservable)) => (Ok(tree), unobservable),
        Err(e) => (Err(e), activity.empty_dofs()),
    };
    match &tree {
        Ok(tr) => publish(t, input.t_ns, "tree", tr.to_text())?,
        Err(e) => publish(t, input.t_ns, "tree", format!("no tree: {e}"))?,
    }
    // 3. The sensory-motor map, standing, learning each pose's baseline on the way.
    let mut smm = None;
    if let Some(poses) = &cfg.poses {
        let bad = |e: selforg::ExploreError| CliError::runtime(format!("sensory-motor map: {e}"));
        let mut x = SmmExplorer::new(cfg.pattern.clone(), dof, poses.clone()).map_err(bad)?;
        let smm_start = input.time_s();
        let mut current: Option<String> = None;
        let mapped = drive(
            t,
            &mut x,
            input,
            "smm",
            None,
            &mut view,
            &mut |p, view, now| {
                learn_baseline(view, p, &mut current);
                progress_s(now - start)
            },
        );
        view.learning = false;
        match mapped {
            // stopped from outside while mapping: the structure and the tree are whole
            Err(e) if e.code > 128 => {
                view.minimum.clear();
                overall_baseline(&mut view);
                return Ok(Exploration {
                    skin,
                    orientations,
                    activity,
                    tree,
                    unobservable_dofs,
                    smm: None,
                    structure_time_s,
                    view,
                    end_s: t.time_s(),
                    interrupted: Some(e),
                });
            }
            Err(e) => return Err(e),
            Ok(i) => input = i,
        }
        if let Some(name) = current.take() {
            let m = std::mem::take(&mut view.minimum);
            view.tile_baseline.insert(name, m);
        }
        let r = x.finish().map_err(bad)?;
        // the map itself, as `explore --save` writes it
        publish(t, input.t_ns, "map", r.map.to_json())?;
        smm = Some((r, input.time_s() - smm_start));
    }
    overall_baseline(&mut view);
    publish(t, input.t_ns, "done", String::new())?;
    Ok(Exploration {
        skin,
        orientations,
        activity,
        tree,
        unobservable_dofs,
        smm,
        structure_time_s,
        view,
        end_s: input.time_s(),
        interrupted: None,
    })
}

/// The baseline of a pose is what the cells read while the robot stands still in it (the settle
/// before the patterns; the patterns turn cells towards or away from the robot's own parts, and
/// their minimum would under-correct the pose itself).
fn learn_baseline(view: &mut HostView, p: &Progress, current: &mut Option<String>) {
    view.learning = p.phase == selforg::Phase::PoseSettle;
    if p.pose != *current {
        if let Some(name) = current.take() {
            view.tile_baseline
                .insert(name, std::mem::take(&mut view.minimum));
        }
        view.minimum.clear();
        current.clone_from(&p.pose);
    }
}

/// The overall baseline: the smallest over every pose.
fn overall_baseline(view: &mut HostView) {
    let mut all: BTreeMap<u16, (f64, f64)> = BTreeMap::new();
    for b in view.tile_baseline.values() {
        for (&id, &(f, p)) in b {
            let e = all.entry(id).or_insert((f, p));
            e.0 = e.0.min(f);
            e.1 = e.1.min(p);
        }
    }
    view.baseline = all;
}

/// What the robot knows of its body before a task: the decoupled map (eq. 13), the host view with
/// the baselines learnt per pose, the explored tree (for touch areas by body part), and the
/// robot's time spent exploring.
pub struct LearntBody {
    pub map: SensoryMotorMap,
    pub view: HostView,
    pub tree: Result<KinematicTree, String>,
    pub explore_time_s: f64,
}

/// The grasp's exploration (001 §4.3): the body over a link to a world without objects, the map
/// over `poses` decoupled (eq. 13), after checking the calibration against the host's map.
/// Returns the map, the host view with the baselines learnt per pose, and the robot's time spent.
pub fn explore_map(
    t: &mut Ticker,
    poses: &KeyPoses,
    cal: &SkinCalibration,
) -> Result<LearntBody, CliError> {
    let named: Vec<NamedPose> = poses
        .poses
        .iter()
        .map(|(name, q)| NamedPose {
            name: name.clone(),
            joints_rad: q.clone(),
        })
        .collect();
    let mut view = HostView::default();
    let input = wait_for_network(t, &mut view, cal)?;
    let ready = SkinReady {
        known: cal.len(),
        silent: vec![],
        start_s: input.time_s(),
    };
    let cfg = ExploreConfig {
        orientation: Orientation::Auto,
        explorer: ExplorerConfig::default(),
        pattern: PatternConfig::default(),
        poses: Some(named),
        // the grasp explores from the robot's home, inside its limits
        joint_limits_rad: Vec::new(),
        translational_dofs: Vec::new(),
    };
    let x = explore(t, &cfg, (ready, input), &mut |_| {})?;
    if let Some(e) = x.interrupted {
        return Err(e);
    }
    let (r, _) = x.smm.expect("the map was asked for and not interrupted");
    let mut learnt = x.view;
    learnt.silent = view.silent;
    // 3. Decoupling (eq. 13): W_p ∘ AM, reaction vectors shorter than the suppression threshold
    //    cut, the others normalized. Without it every cell's row holds eq. 12's noise ratio
    //    (about ±1/3 per DoF) for the DoFs that do not move it — the chest cells, on the static
    //    torso, would drive every arm joint.
    let map = r
        .map
        .decoupled(&x.activity, SUPPRESSION_THRESHOLD)
        .map_err(|e| CliError::runtime(format!("sensory-motor map: {e}")))?;
    Ok(LearntBody {
        map,
        view: learnt,
        tree: x.tree.map_err(|e| e.to_string()),
        explore_time_s: x.end_s - x.skin.start_s,
    })
}

/// The key poses of the sensory-motor map. Every robot has `home` (its zero pose);
/// `hrp2-upper` also has `open`, `closed` and `pulled` (see `docs/EXPLORATION.md`).
pub fn key_poses(robot: &body::Robot) -> Vec<NamedPose> {
    let n = robot.dof();
    let mut poses = vec![NamedPose {
        name: "home".into(),
        joints_rad: vec![0.0; n],
    }];
    if robot.name == "hrp2-upper" && n == 14 {
        // Per arm: shoulder pitch, roll, yaw, elbow, wrist yaw, pitch, roll; right arm first.
        // Negative pitch raises the arm forward; the right arm's outward roll is negative.
        let arm = |sp: f64, sr: f64, e: f64| [sp, sr, 0.0, e, 0.0, 0.0, 0.0];
        let both = |r: [f64; 7], l: [f64; 7]| r.iter().chain(l.iter()).copied().collect();
        poses.push(NamedPose {
            name: "open".into(),
            joints_rad: both(arm(-0.6, -0.5, -0.2), arm(-0.6, 0.5, -0.2)),
        });
        poses.push(NamedPose {
            name: "closed".into(),
            joints_rad: both(arm(-0.9, 0.3, -0.6), arm(-0.9, -0.3, -0.6)),
        });
        poses.push(NamedPose {
            name: "pulled".into(),
            joints_rad: both(arm(-0.5, 0.2, -1.2), arm(-0.5, -0.2, -1.2)),
        });
    }
    poses
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::wait_for_network;
    use robot::{
        CellNeighbors, CellSample, LinkError, RobotCommand, RobotInfo, RobotLink, RobotOutput,
        Stage, TopologySnapshot,
    };

    /// A skin of `cells` IDs, of which `streaming` send accelerometer samples; the host's map is
    /// complete from the second tick on.
    struct ScriptedSkin {
        cells: Vec<u16>,
        streaming: Vec<u16>,
        tick: u64,
    }

    impl RobotLink for ScriptedSkin {
        fn start(&mut self, _: Stage) -> Result<RobotInfo, LinkError> {
            self.tick = 0;
            Ok(RobotInfo {
                robot: "scripted".into(),
                dof: 1,
                joint_names: vec!["j".into()],
                tick_ns: 5_000_000,
                force_sensors: vec![],
            })
        }
        fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
            self.tick += 1;
            let t_ns = self.tick * 5_000_000;
            let mut input = RobotInput {
                tick: cmd.tick,
                t_ns,
                ..Default::default()
            };
            input.encoders.q_rad = vec![0.0];
            input.skin.host.organized = self.tick > 1;
            if self.tick == 2 {
                input.skin.topology = Some(TopologySnapshot {
                    t_ns,
                    epoch: 1,
                    organized: true,
                    cells: self
                        .cells
                        .iter()
                        .map(|&cell_id| CellNeighbors {
                            cell_id,
                            neighbors: [0; 4],
                            hops: 1,
                            interface: 0,
                        })
                        .collect(),
                });
            }
            input.skin.samples = self
                .streaming
                .iter()
                .map(|&cell_id| CellSample {
                    t_ns,
                    cell_id,
                    fresh: 0b111,
                    force_n: [0.0; 3],
                    accel_mps2: [0.0, 0.0, 9.81],
                    proximity: 0.0,
                    temperature_c: 25.0,
                })
                .collect();
            Ok(input)
        }
        fn publish(&mut self, _: &RobotOutput) -> Result<(), LinkError> {
            Ok(())
        }
    }

    fn ready(cells: &[u16], streaming: &[u16]) -> Result<SkinReady, CliError> {
        let mut skin = ScriptedSkin {
            cells: cells.to_vec(),
            streaming: streaming.to_vec(),
            tick: 0,
        };
        let mut t = Ticker::start(&mut skin, Stage::Scene)?;
        wait_for_skin(&mut t).map(|(r, _)| r)
    }

    #[test]
    fn a_skin_that_streams_whole_is_ready_after_the_warmup() {
        let r = ready(&[1, 2, 3], &[1, 2, 3]).unwrap();
        assert_eq!(r.known, 3);
        assert!(r.silent.is_empty());
        // organized at the second tick (10 ms), then the warm-up
        assert!(
            (r.start_s - (0.010 + WARMUP_S)).abs() < 0.006,
            "{}",
            r.start_s
        );
    }

    /// Degrade, don't die: cells that never stream are left out and named; the exploration
    /// goes on with the rest.
    #[test]
    fn silent_cells_are_left_out_not_fatal() {
        let r = ready(&[1, 2, 3, 4], &[1, 3]).unwrap();
        assert_eq!(r.known, 4);
        assert_eq!(r.silent, vec![2, 4]);
        assert!(r.start_s > ORGANIZE_TIMEOUT_S);
    }

    #[test]
    fn a_skin_where_nothing_streams_is_an_error() {
        let e = ready(&[1, 2], &[]).unwrap_err();
        assert_eq!(e.code, 1);
        assert!(e.msg.contains("0 of 2 cells streamed"), "{}", e.msg);
    }

    fn calibration(ids: &[u16]) -> SkinCalibration {
        let cells = ids
            .iter()
            .enumerate()
            .map(|(entry, &id)| robot::CellCalibration {
                id,
                link: "base".into(),
                pose_in_link: nalgebra::Isometry3::identity(),
                line: 0,
                entry,
            })
            .collect();
        SkinCalibration::new("scripted", "test", cells).unwrap()
    }

    fn with_calibration(cal: &[u16], map: &[u16], streaming: &[u16]) -> Result<HostView, CliError> {
        let mut skin = ScriptedSkin {
            cells: map.to_vec(),
            streaming: streaming.to_vec(),
            tick: 0,
        };
        let mut t = Ticker::start(&mut skin, Stage::Scene)?;
        let mut view = HostView::default();
        wait_for_network(&mut t, &mut view, &calibration(cal))?;
        Ok(view)
    }

    /// The grasp's and the buttons' wait degrades the same way: calibrated cells that never
    /// stream are left out and named.
    #[test]
    fn calibrated_cells_that_never_stream_are_left_out() {
        let view = with_calibration(&[1, 2, 3, 4], &[1, 2, 3, 4], &[1, 2, 3, 4]).unwrap();
        assert!(view.silent.is_empty());
        let view = with_calibration(&[1, 2, 3, 4], &[1, 2, 3, 4], &[1, 3]).unwrap();
        assert_eq!(view.silent, vec![2, 4]);
    }

    /// A DoF at or near a limit is moved inside by the step and a margin; one well inside, an
    /// unbounded one and a range too narrow for the margin (mid-range) are handled; nothing to
    /// move gives `None`.
    #[test]
    fn the_exploration_starts_a_step_away_from_every_limit() {
        let limits = [
            (-1.0, 1.0),
            (-2.7, -0.92),
            (f64::NEG_INFINITY, f64::INFINITY),
            (0.0, 0.1),
        ];
        let t = off_limits_pose(&[0.0, -0.92, 5.0, 0.1], &limits, 0.1).unwrap();
        assert_eq!(t[0], 0.0);
        assert!((t[1] - (-0.92 - 0.15)).abs() < 1e-12, "{t:?}");
        assert_eq!(t[2], 5.0);
        assert!((t[3] - 0.05).abs() < 1e-12, "{t:?}");
        assert!(off_limits_pose(&[0.0, -1.5], &limits[..2], 0.1).is_none());
        assert!(
            off_limits_pose(&[0.0], &[], 0.1).is_none(),
            "limits not known"
        );
    }

    /// A calibrated ID the host's map lacks is a cell the host cannot reach (a dead patch): left
    /// out and named. A cell of the map the calibration lacks, or a map without half the
    /// calibrated cells, is bad input (the file is not this skin's).
    #[test]
    fn calibrated_cells_the_map_lacks_are_unreachable_and_foreign_files_are_errors() {
        let view = with_calibration(&[1, 2, 3, 4], &[1, 2, 3], &[1, 2, 3]).unwrap();
        assert_eq!(view.unreachable, vec![4]);
        assert_eq!(view.silent, vec![4]);
        let view = with_calibration(&[1, 2, 3, 4, 5], &[1, 2, 4], &[1, 4]).unwrap();
        assert_eq!(view.unreachable, vec![3, 5]);
        assert_eq!(view.silent, vec![2, 3, 5]);
        for (cal, map) in [
            (&[1, 2, 3, 4][..], &[1, 2][..]),
            (&[1, 2, 3], &[1, 2, 3, 7]),
            (&[10, 11, 12], &[1, 2, 3]),
        ] {
            let e = with_calibration(cal, map, map).unwrap_err();
            assert_eq!(e.code, 2, "{}", e.msg);
            assert!(
                e.msg.contains("not a cell of this skin") || e.msg.contains("not calibrated"),
                "{}",
                e.msg
            );
        }
    }
}
