//! The engine's side of the robot/world line: the co-simulation as a [`robot::RobotLink`].
//!
//! [`EngineLink`] owns one running [`CoSim`] and applies a [`RobotCommand`] for one control period
//! (a whole number of world steps), handing back what the host decoded during it — samples,
//! tactile events, the host's topology — with the joint encoders and the force sensors the robot
//! has. [`EngineWorld`] is the whole world of a scenario as the robot side reaches it: each
//! [`Stage`] starts a fresh co-simulation of the scenario (alone: without objects, humans and
//! touches; scene: as the file has it), the run's sink sees the scene, and ground truth leaves
//! only through the probe, which reports and recordings use and the robot side never sees.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use robot::link::check_command;
use robot::{
    HostStatus, JointTarget, LinkError, OperatorRequest, RobotCommand, RobotInfo, RobotInput,
    RobotLink, RobotOutput, Stage, TorqueSample,
};

use crate::CliError;
use apps::grasp::JointTorqueSensorConfig;

use crate::cosim::CoSim;
use crate::observe::{NullSink, Observation, ObservationSink};
use crate::scenario::Loaded;
use crate::torque_sensor::JointTorqueSensor;

/// The base pose lying: the standing pose turned 90° about the world y axis at the base origin.
pub fn lying_pose(standing: &Isometry3<f64>) -> Isometry3<f64> {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    Isometry3::from_parts(standing.translation, turn * standing.rotation)
}

/// A probe of the world's truth after every tick of the scene (reports only).
pub type Probe<'a> = &'a mut dyn FnMut(&CoSim);

/// Someone in the world besides the robot — a person who moves a hand near the skin, pats it —
/// who acts before every world step of the scene. An agent may read and change the world (it is
/// the world); the robot side meets it only through the skin.
pub trait WorldAgent {
    fn before_step(&mut self, cosim: &mut CoSim) -> Result<(), CliError>;

    /// What the robot shows (a state it announces, a button it reports), as a person in the
    /// room would see it on a display; called in the scene only.
    fn robot_said(&mut self, _output: &RobotOutput) {}
}

/// A world a server hands a controller in another process (`adapters::remote`): the
/// co-simulation's [`EngineWorld`], or the live runtime's `LiveLink`.
pub trait ServedWorld: RobotLink {
    /// The engine error that ended the last exchange or start, with its exit code.
    fn take_error(&mut self) -> Option<CliError>;
}

impl ServedWorld for EngineWorld<'_> {
    fn take_error(&mut self) -> Option<CliError> {
        EngineWorld::take_error(self)
    }
}

/// The world without agents.
pub struct NoAgent;

impl WorldAgent for NoAgent {
    fn before_step(&mut self, _: &mut CoSim) -> Result<(), CliError> {
        Ok(())
    }
}

/// The robot a co-simulation's world has, controlled every `tick_s` (rounded to whole world
/// steps, at least one): its description and the world steps per tick.
pub fn robot_info(cosim: &CoSim, tick_s: f64) -> (RobotInfo, u64) {
    let step_ns = cosim.step_ns();
    // callers check their rates; the clamp keeps a bad one from overflowing the period
    let steps_per_tick = ((tick_s * 1e9) / step_ns as f64).round().clamp(1.0, 1e6) as u64;
    let robot = cosim.world.robot();
    let info = RobotInfo {
        robot: robot.name.clone(),
        dof: robot.dof(),
        joint_names: robot.dof_names().iter().map(|s| s.to_string()).collect(),
        tick_ns: steps_per_tick * step_ns,
        force_sensors: vec![],
    };
    (info, steps_per_tick)
}

/// One co-simulation seen from the robot side.
pub struct EngineLink {
    cosim: CoSim,
    info: RobotInfo,
    steps_per_tick: u64,
    next_tick: u64,
    standing: Isometry3<f64>,
    torque: Option<JointTorqueSensor>,
    velocity: Vec<f64>,
}

impl EngineLink {
    /// A link whose control period is `tick_s` (rounded to whole world steps, at least one).
    pub fn new(cosim: CoSim, tick_s: f64) -> Self {
        let (info, steps_per_tick) = robot_info(&cosim, tick_s);
        let standing = cosim.world.robot().base_pose;
        let dof = info.dof;
        Self {
            cosim,
            info,
            steps_per_tick,
            next_tick: 0,
            standing,
            torque: None,
            velocity: vec![0.0; dof],
        }
    }

    /// Give the robot an external joint-torque estimate (every DoF), read once per tick.
    pub fn with_joint_torque(mut self, sensor: JointTorqueSensor) -> Self {
        self.torque = Some(sensor);
        self.info.force_sensors.push("joint_torque".into());
        self
    }

    pub fn info(&self) -> &RobotInfo {
        &self.info
    }

    /// The co-simulation (ground truth: for the engine and the reports only).
    pub fn cosim(&self) -> &CoSim {
        &self.cosim
    }

    fn velocity_for(&mut self, target: &JointTarget) {
        match target {
            JointTarget::VelocityRadS(v) => self.velocity.copy_from_slice(v),
            JointTarget::PositionRad(q) => {
                // the joint servo: reach the target within the period, within each joint's limit
                let period_s = self.info.tick_ns as f64 * 1e-9;
                let robot = self.cosim.world.robot();
                let now = self.cosim.world.q();
                for (d, v) in self.velocity.iter_mut().enumerate() {
                    let limit = robot.limits(d).max_velocity_rad_s;
                    *v = ((q[d] - now[d]) / period_s).clamp(-limit, limit);
                }
            }
        }
    }

    /// One control period: `cmd` applied, every observation to `sink`, the robot's input back.
    /// A sink or world error comes back as it is (its exit code kept).
    pub fn exchange_into(
        &mut self,
        cmd: &RobotCommand,
        sink: &mut dyn ObservationSink,
    ) -> Result<RobotInput, LinkFailure> {
        self.exchange_with(cmd, sink, &mut NoAgent)
    }

    /// [`Self::exchange_into`] with `agent` acting before every world step.
    pub fn exchange_with(
        &mut self,
        cmd: &RobotCommand,
        sink: &mut dyn ObservationSink,
        agent: &mut dyn WorldAgent,
    ) -> Result<RobotInput, LinkFailure> {
        check_command(&self.info, self.next_tick, cmd).map_err(LinkFailure::Link)?;
        files::interrupt::check(self.cosim.now_ns() as f64 * 1e-9).map_err(LinkFailure::Engine)?;
        match cmd.operator {
            Some(OperatorRequest::LayDown) => {
                let lying = lying_pose(&self.standing);
                self.cosim.world.set_base_pose(lying);
            }
            Some(OperatorRequest::StandUp) => self.cosim.world.set_base_pose(self.standing),
            None => {}
        }
        self.velocity_for(&cmd.target);
        let mut input = RobotInput {
            tick: cmd.tick,
            ..Default::default()
        };
        let errors_before = self.cosim.received().decode_errors;
        for _ in 0..self.steps_per_tick {
            agent
                .before_step(&mut self.cosim)
                .map_err(LinkFailure::Engine)?;
            let mut collect = Collect {
                next: &mut *sink,
                input: &mut input,
            };
            self.cosim
                .step(&self.velocity, &mut collect)
                .map_err(LinkFailure::Engine)?;
        }
        let c = &self.cosim;
        input.t_ns = c.now_ns();
        input.skin.host = HostStatus {
            organized: c.sim.host.view_complete(),
            cells_reporting: c.sim.host.reports().len() as u32,
            epoch: c.sim.host.epoch(),
        };
        input.skin.decode_errors = c.received().decode_errors - errors_before;
        input.encoders.q_rad = c.world.q().to_vec();
        input.encoders.qd_rad_s = c.world.qd().to_vec();
        if let Some(sensor) = self.torque.as_mut() {
            let tau_nm = sensor.read(&c.world);
            input.joint_torques.push(TorqueSample {
                t_ns: input.t_ns,
                joints: (0..self.info.dof as u16).collect(),
                tau_nm,
            });
        }
        self.next_tick += 1;
        Ok(input)
    }
}

/// Why an engine exchange failed: the robot side's command, or the engine (world, sink).
#[derive(Debug)]
pub enum LinkFailure {
    Link(LinkError),
    Engine(CliError),
}

impl LinkFailure {
    /// As the CLI reports it.
    pub fn into_cli(self) -> CliError {
        match self {
            LinkFailure::Link(e) => CliError::runtime(format!("robot link: {e}")),
            LinkFailure::Engine(e) => e,
        }
    }
}

/// Forwards every observation and keeps the robot-visible ones for the tick's input.
struct Collect<'s> {
    next: &'s mut dyn ObservationSink,
    input: &'s mut RobotInput,
}

impl ObservationSink for Collect<'_> {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        match o {
            Observation::Sample(s) => self.input.skin.samples.push(s.clone()),
            Observation::Event(e) => self.input.skin.events.push(e.clone()),
            Observation::Topology(t) => self.input.skin.topology = Some(t.clone()),
            _ => {}
        }
        self.next.observe(o)
    }
}

/// How the engine runs a scenario for a controller: its control period and the force sensors
/// the robot has, from the scenario's `[grasp]` or `[buttons]` section (a `[teach]` scenario's:
/// `keypose_teach::serve_config`).
#[derive(Debug, Clone, Copy)]
pub struct ServeConfig {
    pub tick_s: f64,
    pub joint_torque: Option<JointTorqueSensorConfig>,
}

impl ServeConfig {
    /// From the scenario file, its section checked: the grasp's rate and joint-torque estimate,
    /// the buttons' rate, or 200 Hz without force sensors.
    pub fn of(l: &Loaded) -> Result<Self, CliError> {
        Ok(match (&l.file.grasp, &l.file.buttons) {
            (Some(_), _) => {
                let g = l.grasp_section()?;
                Self {
                    tick_s: 1.0 / g.control_rate_hz,
                    joint_torque: Some(g.joint_torque_sensor),
                }
            }
            (None, Some(_)) => {
                let b = l.buttons_section()?;
                Self {
                    tick_s: 1.0 / b.rate_hz,
                    joint_torque: None,
                }
            }
            (None, None) => Self {
                tick_s: 1.0 / 200.0,
                joint_torque: None,
            },
        })
    }
}

/// A scenario's world as the robot side reaches it, in-process.
pub struct EngineWorld<'a> {
    l: &'a Loaded,
    seed: u64,
    config: ServeConfig,
    sink: &'a mut dyn ObservationSink,
    probe: Option<Probe<'a>>,
    agent: Option<&'a mut dyn WorldAgent>,
    link: Option<EngineLink>,
    stage: Stage,
    /// An engine error from the last exchange, kept with its exit code.
    error: Option<CliError>,
    /// Commands applied, over every stage.
    pub commands: u64,
}

impl<'a> EngineWorld<'a> {
    pub fn new(
        l: &'a Loaded,
        seed: u64,
        config: ServeConfig,
        sink: &'a mut dyn ObservationSink,
    ) -> Self {
        Self {
            l,
            seed,
            config,
            sink,
            probe: None,
            agent: None,
            link: None,
            stage: Stage::Scene,
            error: None,
            commands: 0,
        }
    }

    /// Call `probe` with the scene's co-simulation after every tick (ground truth, for reports).
    pub fn with_probe(mut self, probe: Probe<'a>) -> Self {
        self.probe = Some(probe);
        self
    }

    /// Let `agent` act in the scene (not in the robot's world alone) before every world step.
    pub fn with_agent(mut self, agent: &'a mut dyn WorldAgent) -> Self {
        self.agent = Some(agent);
        self
    }

    /// The current stage's co-simulation (ground truth: for the engine and the reports only).
    pub fn cosim(&self) -> Option<&CoSim> {
        self.link.as_ref().map(EngineLink::cosim)
    }

    /// The engine error that ended the last exchange or start, with its exit code.
    pub fn take_error(&mut self) -> Option<CliError> {
        self.error.take()
    }

    /// Start `stage` and return the scene's first state for reports (the probe is not called).
    pub fn start_stage(&mut self, stage: Stage) -> Result<&RobotInfo, CliError> {
        let cosim = CoSim::from_scenario(&self.l.scenario(stage == Stage::Alone), self.seed)?;
        let mut link = EngineLink::new(cosim, self.config.tick_s);
        if let Some(cfg) = self.config.joint_torque {
            link = link.with_joint_torque(JointTorqueSensor::new(cfg, self.seed));
        }
        self.stage = stage;
        Ok(self.link.insert(link).info())
    }
}

impl RobotLink for EngineWorld<'_> {
    fn start(&mut self, stage: Stage) -> Result<RobotInfo, LinkError> {
        match self.start_stage(stage) {
            Ok(info) => Ok(info.clone()),
            Err(e) => {
                let msg = e.msg.clone();
                self.error = Some(e);
                Err(LinkError::World(msg))
            }
        }
    }

    fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
        let Some(link) = self.link.as_mut() else {
            return Err(LinkError::BadCommand("no stage started".into()));
        };
        let scene = self.stage == Stage::Scene;
        let mut null = NullSink;
        // the robot alone runs in its own world and clock: its observations stay private
        let sink: &mut dyn ObservationSink = if scene { &mut *self.sink } else { &mut null };
        let mut none = NoAgent;
        let agent: &mut dyn WorldAgent = match (&mut self.agent, scene) {
            (Some(a), true) => &mut **a,
            _ => &mut none,
        };
        match link.exchange_with(cmd, sink, agent) {
            Ok(input) => {
                self.commands += 1;
                if scene && let Some(p) = self.probe.as_mut() {
                    p(link.cosim());
                }
                Ok(input)
            }
            Err(LinkFailure::Link(e)) => Err(e),
            Err(LinkFailure::Engine(e)) => {
                let msg = e.msg.clone();
                self.error = Some(e);
                Err(LinkError::World(msg))
            }
        }
    }

    fn publish(&mut self, output: &RobotOutput) -> Result<(), LinkError> {
        if self.stage != Stage::Scene {
            return Ok(());
        }
        if let Some(a) = self.agent.as_mut() {
            a.robot_said(output);
        }
        self.sink
            .observe(&Observation::from(output.clone()))
            .map_err(|e| {
                let msg = e.msg.clone();
                self.error = Some(e);
                LinkError::World(msg)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observe::NullSink;

    use crate::cosim::testing::hrp2_touch as hrp2;

    /// One exchange runs one control period, batches what the host decoded in it and reads the
    /// encoders at its end; a command with the wrong tick, length or a
    /// NaN is refused before anything runs.
    #[test]
    fn a_tick_is_one_period_of_decoded_skin_and_encoders() {
        let mut link = EngineLink::new(hrp2(), 0.005);
        let info = link.info().clone();
        let mut sink = NullSink;
        assert_eq!(info.tick_ns, 5_000_000);
        let dof = info.dof;
        let mut samples = 0;
        let mut last = None;
        for tick in 0..40 {
            let input = link
                .exchange_into(&RobotCommand::hold(tick, dof), &mut sink)
                .unwrap();
            assert_eq!(input.tick, tick);
            assert_eq!(input.t_ns, (tick + 1) * 5_000_000);
            assert_eq!(input.encoders.q_rad.len(), dof);
            assert!(
                input
                    .skin
                    .samples
                    .windows(2)
                    .all(|w| w[0].t_ns <= w[1].t_ns)
            );
            assert!(input.skin.samples.iter().all(|s| s.t_ns <= input.t_ns));
            samples += input.skin.samples.len();
            last = Some(input);
        }
        assert!(samples > 74, "{samples} samples in 0.2 s");
        assert!(last.unwrap().skin.host.cells_reporting > 0);
        let e = link
            .exchange_into(&RobotCommand::hold(7, dof), &mut sink)
            .unwrap_err();
        assert!(format!("{e:?}").contains("expected tick 40"), "{e:?}");
        let e = link
            .exchange_into(&RobotCommand::hold(40, dof + 1), &mut sink)
            .unwrap_err();
        assert!(format!("{e:?}").contains("DoF"), "{e:?}");
        let mut v = vec![0.0; dof];
        v[0] = f64::NAN;
        let e = link
            .exchange_into(&RobotCommand::velocity(40, v), &mut sink)
            .unwrap_err();
        assert!(format!("{e:?}").contains("not finite"), "{e:?}");
    }

    /// A position target is reached by the joint servo within the period (inside the limits).
    #[test]
    fn position_targets_move_the_joints_there() {
        let mut sink = NullSink;
        let mut link = EngineLink::new(hrp2(), 0.01);
        let dof = link.info().dof;
        let mut q = vec![0.0; dof];
        q[0] = 0.005;
        let cmd = RobotCommand {
            tick: 0,
            target: JointTarget::PositionRad(q.clone()),
            operator: None,
        };
        let input = link.exchange_into(&cmd, &mut sink).unwrap();
        assert!(
            (input.encoders.q_rad[0] - 0.005).abs() < 1e-4,
            "{:?}",
            input.encoders.q_rad
        );
    }
}
