//! The engine's side of a grasp run: the joint torque estimate a position-controlled robot reads
//! (emulated from the world's contacts), the truth the report is judged by ([`GraspTruth`], read
//! by the link's probe, never by the robot), and the wiring of the robot side
//! ([`apps::grasp::grasp_robot`]) to a scenario's world.

use std::collections::BTreeMap;
use std::path::Path;

use apps::areas::{AreaPlan, Areas, need_tree, resolve_areas};
use apps::explored::ExploredBody;
use apps::grasp::{GraspSection, GraspSetup, GraspSide, StateAt, grasp_robot, load_machine};
use control::grasp::{Outcome, ReasonCode};
use files::CliError;
use nalgebra::Vector3;
use robot::SkinCalibration;
use serde::Serialize;

use crate::calibrate;
use crate::cosim::CoSim;
use crate::link::{EngineWorld, ServeConfig};
use crate::observe::ObservationSink;
use crate::scenario::Loaded;

/// What a grasp run did.
#[derive(Debug, Clone, Serialize)]
pub struct GraspReport {
    /// held | cancelled | failed | safe.
    pub outcome: Outcome,
    pub reason: String,
    /// The fixed code of `reason`.
    pub reason_code: ReasonCode,
    pub states: Vec<StateAt>,
    /// Largest total normal force on any cell (N, ground truth, every control step).
    pub max_cell_force_n: f64,
    /// Largest contact force on any link (N, ground truth, every control step): what the skin
    /// feels and what lands on the links' bare, cell-less spots.
    pub max_link_force_n: f64,
    /// Largest single contact force between the reported body and a link (N, ground truth).
    pub max_object_force_n: f64,
    /// Largest |τ_ext,d| the robot read from its joint torque estimate (N·m).
    pub max_external_torque_nm: f64,
    /// From the launch (entering `open`) to entering `hold`, simulated seconds.
    pub time_to_hold_s: Option<f64>,
    /// How far the reported body moved from its start (m, ground truth).
    pub object_displacement_m: Option<f64>,
    pub object: Option<String>,
    pub damage_bound_n: f64,
    /// No cell carried more than the damage bound (`max_cell_force_n`).
    pub cell_damage_ok: bool,
    /// No contact on any link, cell or bare, carried more than the damage bound
    /// (`max_link_force_n`).
    pub link_damage_ok: bool,
    /// Both: no contact force above the damage bound in the run.
    pub damage_ok: bool,
    /// After entering `safe`: joint-space path (rad, Σ of the largest DoF step) and the slowest
    /// commanded speed (rad/s, largest DoF) while some cell still felt a force.
    pub safe_path_rad: Option<f64>,
    pub safe_min_speed_rad_s: Option<f64>,
    /// Simulated time of the grasp run and of the exploration before it.
    pub sim_time_s: f64,
    pub explore_time_s: f64,
    pub cells: usize,
    /// Calibrated cells that never streamed (left out, not fatal).
    pub cells_silent: Vec<u16>,
    pub area_cells: BTreeMap<String, usize>,
}

/// What the grasp run's report takes from the world's truth, read by the link's probe after
/// every control tick of the scene (engine side: the controller never sees it).
#[derive(Debug, Default)]
pub struct GraspTruth {
    object: Option<String>,
    start_pos: Option<Vector3<f64>>,
    end_pos: Option<Vector3<f64>>,
    max_cell_force_n: f64,
    max_link_force_n: f64,
    max_object_force_n: f64,
    stimuli: Vec<world::CellStimulus>,
}

impl GraspTruth {
    fn object_pos(&self, w: &world::physics::World) -> Option<Vector3<f64>> {
        let n = self.object.as_ref()?;
        w.bodies()
            .iter()
            .find(|b| &b.name == n)
            .map(|b| b.world_pose().translation.vector)
    }

    pub fn probe(&mut self, c: &CoSim) {
        self.probe_world(&c.world);
    }

    /// [`Self::probe`] on the world alone (the live runtime's world thread has no `CoSim`).
    pub fn probe_world(&mut self, w: &world::physics::World) {
        w.cell_stimuli(&mut self.stimuli);
        for s in &self.stimuli {
            self.max_cell_force_n = self.max_cell_force_n.max(s.total_force_n());
        }
        let trace = tracing::enabled!(target: "hexskin::grasp::contacts", tracing::Level::DEBUG);
        let (links, poses) = (&w.robot().links, w.link_poses());
        let bodies = w.bodies();
        let on_object = |src: world::ContactSource| match (src, &self.object) {
            (world::ContactSource::Body(i), Some(n)) => bodies.get(i).is_some_and(|b| &b.name == n),
            _ => false,
        };
        for ct in w.contacts() {
            let f = ct.force_n.norm();
            self.max_link_force_n = self.max_link_force_n.max(f);
            if on_object(ct.source) {
                self.max_object_force_n = self.max_object_force_n.max(f);
            }
            if trace {
                let local = poses[ct.link].inverse_transform_point(&ct.point_m);
                tracing::debug!(
                    target: "hexskin::grasp::contacts",
                    "t {:.3} contact {} {:?} at {:.3?} (link frame {:.3?}) {:.2} N",
                    w.time_s(),
                    links[ct.link].name,
                    ct.source,
                    ct.point_m.coords.as_slice(),
                    local.coords.as_slice(),
                    ct.force_n.norm()
                );
            }
        }
        self.end_pos = self.object_pos(w);
    }
}

/// The skin calibration a run uses: the given file, or one exported from the scenario's skin
/// with the default reconstruction error ([`calibrate::CalibrationNoise::default`]) for `seed`
/// — as if the robot's skin had been reconstructed before the run.
pub fn calibration_for(
    l: &Loaded,
    seed: u64,
    given: Option<&SkinCalibration>,
) -> Result<SkinCalibration, CliError> {
    if let Some(c) = given {
        return Ok(c.clone());
    }
    let mut c = CoSim::from_scenario(&l.scenario(true), seed)?;
    let ids = calibrate::organize(&mut c)?;
    let noise = calibrate::CalibrationNoise::default();
    let source = format!(
        "exported from {} (seed {seed}), {}",
        l.origin,
        noise.describe()
    );
    calibrate::export(&c, &ids, noise, seed, source)
}

/// The robot's own model, from the scenario's `[robot]` (a file a user writes).
pub fn robot_model(l: &Loaded) -> Result<body::Robot, CliError> {
    let section = l
        .file
        .robot
        .as_ref()
        .ok_or_else(|| CliError::input(format!("{}: no [robot] section", l.origin)))?;
    crate::cosim::load_robot(section, &l.base_dir(), &l.origin)
}

/// Everything the robot side of a grasp scenario knows, from its file (and `calibration`, else
/// [`calibration_for`]).
pub fn grasp_setup(
    l: &Loaded,
    seed: u64,
    calibration: Option<&SkinCalibration>,
    explored: Option<&Path>,
) -> Result<GraspSetup, CliError> {
    let g = l.grasp_section()?;
    let robot = robot_model(l)?;
    let (poses, machine) = load_machine(l.source(), l.poses_file.as_ref(), g, robot.dof())?;
    let cal = calibration_for(l, seed, calibration)?;
    cal.check_links(robot.links.iter().map(|k| k.name.as_str()))
        .map_err(|e| CliError::input(e.0))?;
    let explored = match explored {
        Some(p) => {
            let body = ExploredBody::load(p, &robot.name, robot.dof())?;
            Some((body, p.display().to_string()))
        }
        None => None,
    };
    let areas = if need_tree(&g.areas) {
        let plan = AreaPlan {
            text: l.text.clone(),
            origin: l.origin.clone(),
            prefix: "grasp.areas".into(),
            configs: g.areas.clone(),
            robot: robot.clone(),
            poses: poses.clone(),
        };
        match &explored {
            // the tree is known now: say what is wrong with the areas before anything runs
            Some((body, _)) => Areas::Resolved(plan.resolve(&cal, Some(&body.tree))?),
            None => Areas::AfterExploring(Box::new(plan)),
        }
    } else {
        let src = l.source();
        Areas::Resolved(resolve_areas(
            src,
            "grasp.areas",
            &g.areas,
            &robot,
            &cal,
            &poses,
            None,
        )?)
    };
    Ok(GraspSetup {
        poses,
        machine,
        areas,
        cal,
        duration_s: l.file.run.unwrap_or_default().duration_s,
        after_outcome_s: g.after_outcome_s,
        explored,
    })
}

/// Run a grasp scenario in-process: the robot side ([`grasp_robot`]) over an [`EngineWorld`] of
/// the scenario, its truth probed for the report. Every observation (with the `grasp` and
/// `reaction` state changes) goes to `sink`.
pub fn run_grasp(
    l: &Loaded,
    seed: u64,
    sink: &mut dyn ObservationSink,
    calibration: Option<&SkinCalibration>,
    explored: Option<&Path>,
) -> Result<GraspReport, CliError> {
    let setup = grasp_setup(l, seed, calibration, explored)?;
    let g = l.grasp_section()?;
    let mut truth = GraspTruth::for_scenario(l, g, seed)?;
    let mut probe = |c: &CoSim| truth.probe(c);
    let mut world = EngineWorld::new(l, seed, ServeConfig::of(l)?, sink).with_probe(&mut probe);
    let side = grasp_robot(&mut world, setup).map_err(|e| world.take_error().unwrap_or(e))?;
    drop(world);
    Ok(truth.report(side, g.damage_bound_n))
}

/// [`run_grasp`] on the live runtime ([`crate::live_link`]): the world and the skin on the
/// scaled wall clock, the truth probed after every world step. Also what the live run measured.
pub fn run_grasp_live(
    l: &Loaded,
    seed: u64,
    time_scale: f64,
    sink: &mut dyn ObservationSink,
    calibration: Option<&SkinCalibration>,
    explored: Option<&Path>,
) -> Result<(GraspReport, crate::live_link::LiveStats), CliError> {
    let setup = grasp_setup(l, seed, calibration, explored)?;
    let g = l.grasp_section()?;
    let truth = std::sync::Arc::new(std::sync::Mutex::new(GraspTruth::for_scenario(l, g, seed)?));
    let t = truth.clone();
    let probe: crate::live_link::LiveProbe =
        std::sync::Arc::new(std::sync::Mutex::new(move |w: &world::physics::World| {
            t.lock().unwrap_or_else(|e| e.into_inner()).probe_world(w);
        }));
    let mut link = crate::live_link::LiveLink::new(l, seed, ServeConfig::of(l)?, time_scale, sink)
        .with_probe(probe);
    let side = grasp_robot(&mut link, setup);
    link.end_stage()?;
    let side = side?;
    let stats = std::mem::take(&mut link.stats);
    drop(link);
    let truth = truth.lock().unwrap_or_else(|e| e.into_inner());
    Ok((truth.report(side, g.damage_bound_n), stats))
}

impl GraspTruth {
    /// The truth a grasp scenario is judged by: which body's displacement, from where.
    pub fn for_scenario(l: &Loaded, g: &GraspSection, seed: u64) -> Result<Self, CliError> {
        let cosim = CoSim::from_scenario(&l.scenario(false), seed)?;
        let mut truth = GraspTruth {
            object: g.object.clone().or_else(|| {
                cosim
                    .world
                    .bodies()
                    .iter()
                    .find(|b| b.kind != world::scene::bodies::BodyKind::Table)
                    .map(|b| b.name.clone())
            }),
            ..Default::default()
        };
        truth.start_pos = truth.object_pos(&cosim.world);
        if let (Some(n), None) = (&g.object, truth.start_pos) {
            return Err(l.field_error("grasp.object", &format!("no body named \"{n}\" in [world]")));
        }
        Ok(truth)
    }

    pub fn max_cell_force_n(&self) -> f64 {
        self.max_cell_force_n
    }

    pub fn max_link_force_n(&self) -> f64 {
        self.max_link_force_n
    }

    pub fn object(&self) -> Option<&str> {
        self.object.as_deref()
    }

    /// How far the reported body moved from its start (m).
    pub fn displacement_m(&self) -> Option<f64> {
        Some((self.end_pos? - self.start_pos?).norm())
    }

    /// The whole report: the robot side's account and the truth's.
    pub fn report(&self, side: GraspSide, damage_bound_n: f64) -> GraspReport {
        let (cell, link) = (self.max_cell_force_n, self.max_link_force_n);
        GraspReport {
            outcome: side.outcome,
            reason: side.reason,
            reason_code: side.reason_code,
            max_object_force_n: self.max_object_force_n,
            states: side.states,
            max_cell_force_n: cell,
            max_link_force_n: link,
            time_to_hold_s: side.time_to_hold_s,
            object_displacement_m: match (self.start_pos, self.end_pos) {
                (Some(a), Some(b)) => Some((b - a).norm()),
                _ => None,
            },
            object: self.object.clone(),
            damage_bound_n,
            max_external_torque_nm: side.max_external_torque_nm,
            cell_damage_ok: cell <= damage_bound_n,
            link_damage_ok: link <= damage_bound_n,
            damage_ok: cell <= damage_bound_n && link <= damage_bound_n,
            safe_path_rad: side.safe_path_rad,
            safe_min_speed_rad_s: side.safe_min_speed_rad_s,
            sim_time_s: side.end_s,
            explore_time_s: side.explore_time_s,
            cells: side.cells,
            cells_silent: side.cells_silent,
            area_cells: side.area_cells,
        }
    }
}

/// One trial of [`run_trials`]: its seed, the offset of the item, and the run's report (or the
/// error that ended it: a trial that breaks is reported, the others go on).
#[derive(Debug, Clone, Serialize)]
pub struct Trial {
    pub trial: usize,
    pub seed: u64,
    pub offset: crate::catalogue::Offset,
    #[serde(serialize_with = "report_or_error")]
    pub report: Result<GraspReport, CliError>,
}

fn report_or_error<S: serde::Serializer>(
    r: &Result<GraspReport, CliError>,
    s: S,
) -> Result<S::Ok, S::Error> {
    match r {
        Ok(g) => g.serialize(s),
        Err(e) => serde_json::json!({ "error": e.msg }).serialize(s),
    }
}

/// Run `trials` independent grasps in-process, trial k with seed `seed + k` and the scenario
/// `build` makes for its offset (`jitter.draw(seed, k)`; `build` returns the offset it applied),
/// on up to `threads` threads at once.
/// Each trial explores, calibrates and grasps on its own, so the trials are in any order the same.
pub fn run_trials(
    build: &(
         dyn Fn(crate::catalogue::Offset) -> Result<(Loaded, crate::catalogue::Offset), CliError>
             + Sync
     ),
    trials: usize,
    jitter: crate::catalogue::Jitter,
    seed: u64,
    threads: usize,
    calibration: Option<&SkinCalibration>,
    explored: Option<&Path>,
) -> Result<Vec<Trial>, CliError> {
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Trial>> = Mutex::new(Vec::with_capacity(trials));
    let work = || {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= trials {
                return;
            }
            let mut offset = jitter.draw(seed, k);
            let trial_seed = seed.wrapping_add(k as u64);
            let report = build(offset).and_then(|(l, applied)| {
                offset = applied;
                run_grasp(
                    &l,
                    trial_seed,
                    &mut crate::observe::NullSink,
                    calibration,
                    explored,
                )
            });
            let t = Trial {
                trial: k,
                seed: trial_seed,
                offset,
                report,
            };
            done.lock().unwrap_or_else(|p| p.into_inner()).push(t);
            if files::interrupt::requested().is_some() {
                next.store(trials, Ordering::Relaxed);
            }
        }
    };
    std::thread::scope(|s| {
        for _ in 1..threads.clamp(1, trials.max(1)) {
            s.spawn(work);
        }
        work();
    });
    let mut out = done.into_inner().unwrap_or_else(|p| p.into_inner());
    out.sort_by_key(|t| t.trial);
    if let Some(sig) = files::interrupt::requested() {
        return Err(files::interrupt::interrupted_error(sig, 0.0));
    }
    if let Some(Err(first)) = out.first().map(|t| &t.report)
        && out.iter().all(|t| t.report.is_err())
    {
        return Err(first.clone());
    }
    Ok(out)
}
