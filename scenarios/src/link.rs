//! The engine's side of the robot/world line: a running [`CoSim`] as a [`robot::RobotLink`].
//!
//! [`EngineLink::exchange`] applies a [`RobotCommand`] for one control period (a whole number of
//! world steps) and hands back what the host decoded during it — samples, tactile events, the
//! host's topology — with the joint encoders and the force sensors the robot has. Every
//! observation still goes to the run's sink (bus, recorder). Ground truth leaves only through
//! the probe ([`EngineLink::with_probe`]), which reports and recordings use and the robot side
//! never sees.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use robot::link::check_command;
use robot::{
    HostStatus, JointTarget, LinkError, OperatorRequest, RobotCommand, RobotInfo, RobotInput,
    RobotLink, RobotOutput, TorqueSample,
};

use crate::CliError;
use crate::control_loop::JointTorqueSensor;
use crate::cosim::CoSim;
use crate::observe::{Observation, ObservationSink};

/// The base pose lying: the standing pose turned 90° about the world y axis at the base origin.
pub fn lying_pose(standing: &Isometry3<f64>) -> Isometry3<f64> {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    Isometry3::from_parts(standing.translation, turn * standing.rotation)
}

/// A probe of the world's truth after every tick (reports only).
pub type Probe<'a> = &'a mut dyn FnMut(&CoSim);

/// A co-simulation seen from the robot side.
pub struct EngineLink<'a> {
    cosim: &'a mut CoSim,
    sink: &'a mut dyn ObservationSink,
    info: RobotInfo,
    steps_per_tick: u64,
    next_tick: u64,
    standing: Isometry3<f64>,
    torque: Option<JointTorqueSensor>,
    probe: Option<Probe<'a>>,
    /// A sink or world error, kept with its exit code for [`EngineLink::take_error`].
    error: Option<CliError>,
    velocity: Vec<f64>,
}

impl<'a> EngineLink<'a> {
    /// A link whose control period is `tick_s` (rounded to whole world steps, at least one).
    pub fn new(cosim: &'a mut CoSim, sink: &'a mut dyn ObservationSink, tick_s: f64) -> Self {
        let step_ns = cosim.step_ns();
        let steps_per_tick = ((tick_s * 1e9) / step_ns as f64).round().max(1.0) as u64;
        let robot = cosim.world.robot();
        let info = RobotInfo {
            robot: robot.name.clone(),
            dof: robot.dof(),
            joint_names: robot.dof_names().iter().map(|s| s.to_string()).collect(),
            tick_ns: steps_per_tick * step_ns,
            force_sensors: vec![],
        };
        let standing = robot.base_pose;
        let dof = info.dof;
        Self {
            cosim,
            sink,
            info,
            steps_per_tick,
            next_tick: 0,
            standing,
            torque: None,
            probe: None,
            error: None,
            velocity: vec![0.0; dof],
        }
    }

    /// Give the robot an external joint-torque estimate (every DoF), read once per tick.
    pub fn with_joint_torque(mut self, sensor: JointTorqueSensor) -> Self {
        self.torque = Some(sensor);
        self.info.force_sensors.push("joint_torque".into());
        self
    }

    /// Call `probe` with the co-simulation after every tick (ground truth, for reports).
    pub fn with_probe(mut self, probe: Probe<'a>) -> Self {
        self.probe = Some(probe);
        self
    }

    /// The error that ended the last exchange, with its exit code (a sink's I/O error stays a
    /// runtime error, a bad command from the robot side stays what it was).
    pub fn take_error(&mut self, e: LinkError) -> CliError {
        self.error
            .take()
            .unwrap_or_else(|| CliError::runtime(format!("robot link: {e}")))
    }

    fn keep(&mut self, e: CliError) -> LinkError {
        let msg = e.msg.clone();
        self.error = Some(e);
        LinkError::World(msg)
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

impl RobotLink for EngineLink<'_> {
    fn info(&self) -> &RobotInfo {
        &self.info
    }

    fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
        check_command(&self.info, self.next_tick, cmd)?;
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
        let errors_before = self.cosim.received.decode_errors;
        for _ in 0..self.steps_per_tick {
            let mut collect = Collect {
                next: &mut *self.sink,
                input: &mut input,
            };
            let v = std::mem::take(&mut self.velocity);
            let r = self.cosim.step(&v, &mut collect);
            self.velocity = v;
            r.map_err(|e| self.keep(e))?;
        }
        let c = &*self.cosim;
        input.t_ns = c.now_ns();
        input.skin.host = HostStatus {
            organized: c.sim.host.view_complete(),
            cells_reporting: c.sim.host.reports().len() as u32,
            epoch: c.sim.host.epoch(),
        };
        input.skin.decode_errors = c.received.decode_errors - errors_before;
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
        if let Some(p) = self.probe.as_mut() {
            p(c);
        }
        self.next_tick += 1;
        Ok(input)
    }

    fn publish(&mut self, output: &RobotOutput) -> Result<(), LinkError> {
        let r = self.sink.observe(&Observation::from(output.clone()));
        r.map_err(|e| self.keep(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observe::NullSink;

    fn hrp2() -> CoSim {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/hrp2_touch.toml");
        let loaded = crate::scenario::load(&path).unwrap();
        CoSim::from_scenario(&loaded, 1).unwrap()
    }

    /// One exchange runs one control period, batches what the host decoded in it, reads the
    /// encoders at its end, and calls the probe once; a command with the wrong tick, length or a
    /// NaN is refused before anything runs.
    #[test]
    fn a_tick_is_one_period_of_decoded_skin_and_encoders() {
        let mut cosim = hrp2();
        let mut sink = NullSink;
        let mut probes = 0;
        let mut probe = |_: &CoSim| probes += 1;
        let mut link = EngineLink::new(&mut cosim, &mut sink, 0.005).with_probe(&mut probe);
        let info = link.info().clone();
        assert_eq!(info.tick_ns, 5_000_000);
        let dof = info.dof;
        let mut samples = 0;
        let mut last = None;
        for tick in 0..40 {
            let input = link.exchange(&RobotCommand::hold(tick, dof)).unwrap();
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
        let e = link.exchange(&RobotCommand::hold(7, dof)).unwrap_err();
        assert!(e.to_string().contains("expected tick 40"), "{e}");
        let e = link.exchange(&RobotCommand::hold(40, dof + 1)).unwrap_err();
        assert!(e.to_string().contains("DoF"), "{e}");
        let mut v = vec![0.0; dof];
        v[0] = f64::NAN;
        let e = link.exchange(&RobotCommand::velocity(40, v)).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        drop(link);
        assert_eq!(probes, 40);
    }

    /// A position target is reached by the joint servo within the period (inside the limits).
    #[test]
    fn position_targets_move_the_joints_there() {
        let mut cosim = hrp2();
        let mut sink = NullSink;
        let mut link = EngineLink::new(&mut cosim, &mut sink, 0.01);
        let dof = link.info().dof;
        let mut q = vec![0.0; dof];
        q[0] = 0.005;
        let cmd = RobotCommand {
            tick: 0,
            target: JointTarget::PositionRad(q.clone()),
            operator: None,
        };
        let input = link.exchange(&cmd).unwrap();
        assert!(
            (input.encoders.q_rad[0] - 0.005).abs() < 1e-4,
            "{:?}",
            input.encoders.q_rad
        );
    }
}
