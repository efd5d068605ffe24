//! A controller on the live runtime (`hexskin grasp --runtime actors`): [`LiveLink`] is a
//! [`RobotLink`] whose world steps on its own thread at the scaled wall clock
//! ([`crate::live`]) and whose skin runs as `network::actors` tasks. A command holds until the
//! wall clock reaches the end of its tick; the input is what the host decoded meanwhile, with
//! the encoders, the host's map and its state as they are then.
//!
//! Each stage starts a fresh world and skin, as [`crate::link::EngineWorld`]'s do. The cells
//! keep the IDs a first organization of the seed gives them (as in `hexskin run --runtime
//! actors`), so a calibration made for the seed names them right. A tick whose deadline had
//! passed when its command came is counted (`late_ticks`): the controller was slower than the
//! clock, and the world went on with the last command. Not reproducible.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use network::actors::{ActorsOptions, ActorsReport, HostSnapshot, Live};
use network::host::HostOutput;
use robot::link::check_command;
use robot::{
    HostStatus, JointTarget, LinkError, OperatorRequest, RobotCommand, RobotInfo, RobotInput,
    RobotLink, RobotOutput, Stage, TopologySnapshot, TorqueSample,
};
use serde::Serialize;
use world::physics::World;

use crate::CliError;
use crate::cosim::{CoSim, HostObserver};
use crate::link::{ServeConfig, lying_pose, robot_info};
use crate::live::{Drive, WorldFeed, WorldPace, WorldThread};
use crate::observe::{Observation, ObservationSink};
use crate::scenario::Loaded;
use crate::torque_sensor::JointTorqueSensor;

/// The world's truth after every step of the scene (for reports; the robot never sees it).
pub type LiveProbe = Arc<Mutex<dyn FnMut(&World) + Send>>;

/// What the robot reads of its joints, as of the last world step.
#[derive(Debug, Clone, Default)]
struct Joints {
    q_rad: Vec<f64>,
    qd_rad_s: Vec<f64>,
    t_ns: u64,
    tau_nm: Option<Vec<f64>>,
}

/// The live host's map as the robot side and the recorder take it.
pub fn topology_of(view: &HostSnapshot, t_ns: u64) -> TopologySnapshot {
    crate::cosim::topology_of(t_ns, view.epoch, view.view_complete, &view.reports)
}

/// Sends the world's ground truth every `period_ns` of simulated time (for recordings).
pub struct WorldStates {
    tx: std::sync::mpsc::Sender<crate::observe::WorldState>,
    period_ns: u64,
    next_ns: u64,
}

impl WorldStates {
    pub fn new(tx: std::sync::mpsc::Sender<crate::observe::WorldState>, period_s: f64) -> Self {
        Self {
            tx,
            period_ns: (period_s * 1e9).round().max(1.0) as u64,
            next_ns: 0,
        }
    }

    /// After a world step: the state, if one is due.
    pub fn after_step(&mut self, w: &World) {
        let t = (w.time_s() * 1e9).round() as u64;
        if t >= self.next_ns {
            self.next_ns = t + self.period_ns;
            let _ = self.tx.send(crate::cosim::world_state(w, t));
        }
    }
}

/// One stage at work.
struct LiveRun {
    info: RobotInfo,
    start: Instant,
    next_tick: u64,
    world: Option<WorldThread>,
    net: Option<std::thread::JoinHandle<Result<ActorsReport, String>>>,
    stop: Arc<AtomicBool>,
    rx: Receiver<HostOutput>,
    observer: HostObserver,
    velocity: Arc<Mutex<Vec<f64>>>,
    joints: Arc<Mutex<Joints>>,
    host_view: Arc<Mutex<HostSnapshot>>,
    seen_view: u64,
    world_states: Receiver<crate::observe::WorldState>,
    max_velocity: Vec<f64>,
    standing: nalgebra::Isometry3<f64>,
    base_pose: Arc<Mutex<Option<nalgebra::Isometry3<f64>>>>,
}

/// What a live run of a controller measured, per stage.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LiveStats {
    pub time_scale: f64,
    pub ticks: u64,
    /// Commands that came after their tick's deadline.
    pub late_ticks: u64,
    pub world: Vec<WorldPace>,
    pub network: Vec<ActorsReport>,
}

/// A scenario's world and skin, live, as the robot side reaches it.
pub struct LiveLink<'a> {
    l: &'a Loaded,
    seed: u64,
    config: ServeConfig,
    sink: &'a mut dyn ObservationSink,
    probe: Option<LiveProbe>,
    run: Option<LiveRun>,
    stage: Stage,
    pub stats: LiveStats,
}

impl<'a> LiveLink<'a> {
    pub fn new(
        l: &'a Loaded,
        seed: u64,
        config: ServeConfig,
        time_scale: f64,
        sink: &'a mut dyn ObservationSink,
    ) -> Self {
        Self {
            l,
            seed,
            config,
            sink,
            probe: None,
            run: None,
            stage: Stage::Scene,
            stats: LiveStats {
                time_scale,
                ..Default::default()
            },
        }
    }

    /// Call `probe` with the scene's world after every step (ground truth, for reports).
    pub fn with_probe(mut self, probe: LiveProbe) -> Self {
        self.probe = Some(probe);
        self
    }

    /// Stop the stage at work, keeping what it measured.
    pub fn end_stage(&mut self) -> Result<(), CliError> {
        let Some(mut run) = self.run.take() else {
            return Ok(());
        };
        run.stop.store(true, Ordering::Relaxed);
        if let Some(w) = run.world.take() {
            let (_, pace) = w.finish().map_err(CliError::runtime)?;
            self.stats.world.push(pace);
        }
        if let Some(n) = run.net.take() {
            let r = n
                .join()
                .map_err(|_| CliError::runtime("the live runtime panicked"))?
                .map_err(CliError::runtime)?;
            self.stats.network.push(r);
        }
        Ok(())
    }

    fn begin(&mut self, stage: Stage) -> Result<RobotInfo, CliError> {
        self.end_stage()?;
        let cosim = CoSim::from_scenario(&self.l.scenario(stage == Stage::Alone), self.seed)?;
        let (mut info, _) = robot_info(&cosim, self.config.tick_s);
        if self.config.joint_torque.is_some() {
            info.force_sensors.push("joint_torque".into());
        }
        let max_velocity = (0..info.dof)
            .map(|d| cosim.world.robot().limits(d).max_velocity_rad_s)
            .collect();
        let duration_s = self.l.file.run.unwrap_or_default().duration_s;
        let standing = cosim.world.robot().base_pose;
        let base_pose = Arc::new(Mutex::new(None));
        let CoSim { world, mut sim, .. } = cosim;
        let mut cfg = sim.config().clone();
        // the controller decides when the stage ends; this is only the longest it may take
        cfg.stream.duration_s = duration_s + 60.0;
        sim.organize((cfg.stream.organize_timeout_s * 1e9) as u64 + 10_000_000);
        let ids = sim.cells.iter().map(|c| c.id()).collect();
        let topo = sim.topo.clone();
        let scale = self.stats.time_scale;
        let start = Instant::now() + Duration::from_millis(200);
        let feed = Arc::new(WorldFeed::new(world.cell_poses().len()));
        let velocity = Arc::new(Mutex::new(vec![0.0; info.dof]));
        let joints = Arc::new(Mutex::new(Joints::default()));
        let mut torque = self
            .config
            .joint_torque
            .map(|c| JointTorqueSensor::new(c, self.seed));
        let probe = if stage == Stage::Scene {
            self.probe.clone()
        } else {
            None
        };
        let j = joints.clone();
        let (ws_tx, world_states) = std::sync::mpsc::channel();
        let period = self.l.file.run.unwrap_or_default().world_state_period_s;
        let mut states = (stage == Stage::Scene).then(|| WorldStates::new(ws_tx, period));
        let after_step = Box::new(move |w: &World| {
            if let Some(s) = states.as_mut() {
                s.after_step(w);
            }
            let mut g = j.lock().unwrap_or_else(|e| e.into_inner());
            g.q_rad = w.q().to_vec();
            g.qd_rad_s = w.qd().to_vec();
            g.t_ns = (w.time_s() * 1e9).round() as u64;
            g.tau_nm = torque.as_mut().map(|s| s.read(w));
            drop(g);
            if let Some(p) = &probe {
                (p.lock().unwrap_or_else(|e| e.into_inner()))(w);
            }
        });
        let drive = Drive {
            velocity: Some(velocity.clone()),
            after_step,
            base_pose: Some(base_pose.clone()),
        };
        let world = WorldThread::spawn_driven(world, feed.clone(), (start, scale), drive);
        let (tx, rx) = std::sync::mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let host_view = Arc::new(Mutex::new(HostSnapshot::default()));
        let live = Live {
            stimuli: Some(feed),
            outputs: Some(tx),
            start: Some(start),
            ids: Some(ids),
            stop: Some(stop.clone()),
            host_view: Some(host_view.clone()),
        };
        let seed = self.seed;
        let opts = ActorsOptions { time_scale: scale };
        let net = std::thread::spawn(move || {
            network::actors::run_live_blocking(topo, &cfg, seed, opts, live)
        });
        self.stage = stage;
        self.run = Some(LiveRun {
            info: info.clone(),
            start,
            next_tick: 0,
            world: Some(world),
            net: Some(net),
            stop,
            rx,
            observer: HostObserver::default(),
            velocity,
            joints,
            host_view,
            seen_view: 0,
            world_states,
            max_velocity,
            standing,
            base_pose,
        });
        Ok(info)
    }

    fn exchange_live(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
        let scene = self.stage == Stage::Scene;
        let scale = self.stats.time_scale;
        let Some(run) = self.run.as_mut() else {
            return Err(LinkError::BadCommand("no stage started".into()));
        };
        check_command(&run.info, run.next_tick, cmd)?;
        // the operator acts at once, as in the co-simulation
        let pose = match cmd.operator {
            Some(OperatorRequest::LayDown) => Some(lying_pose(&run.standing)),
            Some(OperatorRequest::StandUp) => Some(run.standing),
            None => None,
        };
        if pose.is_some() {
            *run.base_pose.lock().unwrap_or_else(|e| e.into_inner()) = pose;
        }
        let period_s = run.info.tick_ns as f64 * 1e-9;
        let q_now = run
            .joints
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .q_rad
            .clone();
        {
            let mut v = run.velocity.lock().unwrap_or_else(|e| e.into_inner());
            match &cmd.target {
                JointTarget::VelocityRadS(x) => v.copy_from_slice(x),
                JointTarget::PositionRad(q) if q_now.len() == q.len() => {
                    for (d, vd) in v.iter_mut().enumerate() {
                        let limit = run.max_velocity[d];
                        *vd = ((q[d] - q_now[d]) / period_s).clamp(-limit, limit);
                    }
                }
                // before the first world step the joints are not known yet: hold still
                JointTarget::PositionRad(_) => v.iter_mut().for_each(|x| *x = 0.0),
            }
        }
        let deadline =
            run.start + Duration::from_secs_f64((run.next_tick + 1) as f64 * period_s / scale);
        match deadline.checked_duration_since(Instant::now()) {
            Some(wait) => std::thread::sleep(wait),
            None => self.stats.late_ticks += 1,
        }
        let mut input = RobotInput {
            tick: cmd.tick,
            ..Default::default()
        };
        let sink: &mut dyn ObservationSink = &mut *self.sink;
        for o in run.rx.try_iter() {
            if let Some(obs) = run.observer.observe(&o) {
                match &obs {
                    Observation::Sample(s) => input.skin.samples.push(s.clone()),
                    Observation::Event(e) => input.skin.events.push(e.clone()),
                    _ => {}
                }
                if scene {
                    sink.observe(&obs).map_err(|e| LinkError::World(e.msg))?;
                }
                run.observer.reuse(obs);
            }
        }
        let joints = run.joints.lock().unwrap_or_else(|e| e.into_inner()).clone();
        if scene {
            for ws in run.world_states.try_iter() {
                sink.observe(&Observation::World(ws))
                    .map_err(|e| LinkError::World(e.msg))?;
            }
        }
        let view = run
            .host_view
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        if view.started && view.version != run.seen_view {
            run.seen_view = view.version;
            let snap = topology_of(&view, joints.t_ns);
            if scene {
                sink.observe(&Observation::Topology(snap.clone()))
                    .map_err(|e| LinkError::World(e.msg))?;
            }
            input.skin.topology = Some(snap);
        }
        input.t_ns = joints.t_ns;
        input.skin.host = HostStatus {
            organized: view.view_complete,
            cells_reporting: view.reports.len() as u32,
            epoch: view.epoch,
        };
        input.encoders.q_rad = joints.q_rad;
        input.encoders.qd_rad_s = joints.qd_rad_s;
        if let Some(tau_nm) = joints.tau_nm {
            input.joint_torques.push(TorqueSample {
                t_ns: joints.t_ns,
                joints: (0..run.info.dof as u16).collect(),
                tau_nm,
            });
        }
        run.next_tick += 1;
        self.stats.ticks += 1;
        Ok(input)
    }
}

impl Drop for LiveLink<'_> {
    fn drop(&mut self) {
        if let Some(run) = &self.run {
            run.stop.store(true, Ordering::Relaxed);
        }
    }
}

impl crate::link::ServedWorld for LiveLink<'_> {
    fn take_error(&mut self) -> Option<CliError> {
        // the link's errors carry their message in the `LinkError` already
        None
    }
}

impl RobotLink for LiveLink<'_> {
    fn start(&mut self, stage: Stage) -> Result<RobotInfo, LinkError> {
        self.begin(stage).map_err(|e| LinkError::World(e.msg))
    }

    fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
        self.exchange_live(cmd)
    }

    fn publish(&mut self, output: &RobotOutput) -> Result<(), LinkError> {
        if self.stage != Stage::Scene {
            return Ok(());
        }
        self.sink
            .observe(&Observation::from(output.clone()))
            .map_err(|e| LinkError::World(e.msg))
    }
}
