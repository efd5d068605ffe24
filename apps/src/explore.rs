//! The robot explores its own body (001 §4): which DoF moves which cell, then the sensory-motor
//! map over the key poses, from accelerometer samples by cell ID — one driver over any
//! [`robot::RobotLink`].

use std::collections::BTreeMap;

use control::trajectory::KeyPoses;
use files::CliError;
use nalgebra::Vector3;
use robot::{OperatorRequest, RobotInput, SkinCalibration};
use selforg::{
    ActivityMatrix, ExplorerConfig, NamedPose, PatternConfig, SensoryMotorMap, SmmExplorer,
    StructuralExplorer,
};

use crate::host::{HostView, Ticker, wait_for_network};

/// Reaction vectors shorter than this are cut when the map is decoupled (eq. 13).
pub const SUPPRESSION_THRESHOLD: f64 = 0.2;

/// The accelerometer samples of a tick, for the explorers.
fn accel_samples(input: &RobotInput) -> impl Iterator<Item = (f64, u16, Vector3<f64>)> + '_ {
    input
        .skin
        .samples
        .iter()
        .filter(|s| s.fresh & 0b100 != 0)
        .map(|s| (s.t_ns as f64 * 1e-9, s.cell_id, Vector3::from(s.accel_mps2)))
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

/// The robot explores its sensory-motor map itself (001 §4.3, eq. 5–12: `selforg::SmmExplorer`
/// over the key poses, accelerometer samples by cell ID through the emulated network) over a
/// link to a world without objects. The explorers are polled once per tick (the link's period,
/// 5 ms in the shipped scenarios). Returns the raw map (eq. 12), the smallest readings every cell
/// gave on the way (its baseline: what it sees of the robot itself) and the robot's time spent.
pub fn explore_map(
    t: &mut Ticker,
    poses: &KeyPoses,
    cal: &SkinCalibration,
) -> Result<(SensoryMotorMap, HostView, f64), CliError> {
    let dof = t.dof();
    let named: Vec<NamedPose> = poses
        .poses
        .iter()
        .map(|(name, q)| NamedPose {
            name: name.clone(),
            joints_rad: q.clone(),
        })
        .collect();
    let bad = |e: selforg::ExploreError| CliError::runtime(format!("sensory-motor map: {e}"));
    let mut x = SmmExplorer::new(PatternConfig::default(), dof, named).map_err(bad)?;
    let mut view = HostView::default();
    let mut input = wait_for_network(t, &mut view, cal)?;
    let start = input.time_s();
    let mut view = HostView::default();
    let mut cmd = vec![0.0; dof];
    // 1. Structural exploration (001 §4.2, eq. 4): which DoF moves which cell. Standing; lying
    //    as well when a DoF column stays empty (§4.2.1), the two matrices OR-ed.
    let mut activity: Option<ActivityMatrix> = None;
    for lying in [false, true] {
        let mut s = StructuralExplorer::new(ExplorerConfig::default(), dof).map_err(bad)?;
        let mut lay_down = lying;
        while let Some(v) = s
            .poll_command(input.time_s(), &input.encoders.q_rad)
            .map_err(bad)?
        {
            cmd = v.velocities_rad_s;
            let request = std::mem::take(&mut lay_down).then_some(OperatorRequest::LayDown);
            input = t.command(&cmd, request)?;
            view.take(&input);
            for (ts, id, a) in accel_samples(&input) {
                s.handle_sample(ts, id, a).map_err(bad)?;
            }
        }
        let r = s.finish().map_err(bad)?;
        let again = !lying && r.needs_second_orientation();
        activity = Some(match activity {
            None => r.matrix,
            Some(m) => m.or(&r.matrix).map_err(|e| {
                CliError::runtime(format!("activity matrix: OR of the orientations: {e}"))
            })?,
        });
        if !again {
            break;
        }
    }
    let activity = activity.expect("one orientation explored");
    cmd.iter_mut().for_each(|v| *v = 0.0);
    input = t.command(&cmd, Some(OperatorRequest::StandUp))?;
    view.take(&input);
    // 2. The sensory-motor map over the key poses (eq. 5–12).
    let mut current: Option<String> = None;
    while let Some(v) = x
        .poll_command(input.time_s(), &input.encoders.q_rad)
        .map_err(bad)?
    {
        cmd = v.velocities_rad_s;
        let progress = x.progress();
        // the baseline of a pose: what the cells read while the robot stands still in it
        // (the settle before the patterns; the patterns turn cells towards or away from the
        // robot's own parts, their minimum would under-correct the pose itself)
        view.learning = progress.phase == selforg::Phase::PoseSettle;
        let pose = progress.pose;
        if pose != current {
            if let Some(name) = current.take() {
                view.tile_baseline
                    .insert(name, std::mem::take(&mut view.minimum));
            }
            view.minimum.clear();
            current = pose;
        }
        input = t.velocity(&cmd)?;
        view.take(&input);
        for (ts, id, a) in accel_samples(&input) {
            x.handle_sample(ts, id, a).map_err(bad)?;
        }
    }
    let r = x.finish().map_err(bad)?;
    // 3. Decoupling (eq. 13): W_p ∘ AM, reaction vectors shorter than the suppression threshold
    //    cut, the others normalized. Without it every cell's row holds eq. 12's noise ratio
    //    (about ±1/3 per DoF) for the DoFs that do not move it — the chest cells, on the static
    //    torso, would drive every arm joint.
    let map = r
        .map
        .decoupled(&activity, SUPPRESSION_THRESHOLD)
        .map_err(|e| CliError::runtime(format!("sensory-motor map: {e}")))?;
    if let Some(name) = current.take() {
        let m = std::mem::take(&mut view.minimum);
        view.tile_baseline.insert(name, m);
    }
    // the overall baseline: the smallest over every pose
    let mut all: BTreeMap<u16, (f64, f64)> = BTreeMap::new();
    for b in view.tile_baseline.values() {
        for (&id, &(f, p)) in b {
            let e = all.entry(id).or_insert((f, p));
            e.0 = e.0.min(f);
            e.1 = e.1.min(p);
        }
    }
    view.baseline = all;
    Ok((map, view, input.time_s() - start))
}
