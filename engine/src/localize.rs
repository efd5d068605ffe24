//! The touch experiment of `hexskin localize` as a world across the robot's line: the `sara` arm,
//! its touches, its sensors and its skin ([`estimator::intrinsic::experiment::TouchWorld`]) behind
//! a [`RobotLink`], so that the robot's side (`apps::localize`) sees only what a robot sees.
//!
//! # What crosses
//!
//! One control tick is 1 ms: eight sensor steps at 8 kHz. Each [`RobotInput`] carries, per step,
//! one [`TorqueSample`] (the joints that measure a torque: their sensors, and with motor currents
//! the others), two [`WrenchSample`]s (`base` and `wrist`, each in its own frame) and one
//! [`EncoderSample`] (the link-side encoders with the same time stamp); on the skin's sampling
//! steps (250 Hz) a [`CellSample`] for every cell one of whose three force sensors reads above
//! [`CELL_REPORT_N`] (the cells' own threshold: a cell at rest sends nothing); and at the end of
//! the tick the encoders, motor side included.
//!
//! The arm follows the experiment's motion (its joint controller is modelled as tracking it
//! exactly), so the robot's command must be a hold; it is checked like any command and not
//! applied otherwise.
//!
//! # Scoring
//!
//! The robot publishes [`ContactEstimates`] (`method` = `intrinsic` or `skin`) stamped with the
//! sensor step they were made from. A method's estimate holds until the next one of that method;
//! before the first, no contact. The world scores each step of a tick when the robot has
//! answered for it — at the next exchange, or at [`LocalizeWorld::finish`] — and hands the
//! observations (the estimates, decimated, and the arm's true state) to the run's sink then, in
//! time order.

use estimator::intrinsic::Measurement;
use estimator::intrinsic::experiment::{ExperimentResult, Reported, StepTruth, TouchWorld};
use robot::link::check_command;
use robot::output::{ContactEstimate, ContactEstimates};
use robot::{
    CellSample, EncoderSample, Encoders, LinkError, RobotCommand, RobotInfo, RobotInput, RobotLink,
    RobotOutput, Stage, TorqueSample, WrenchSample,
};

use crate::CliError;
use crate::observe::{ContactState, Observation, ObservationSink, Pose, WorldState};

/// The control tick (ns): eight sensor steps of 125 µs.
pub const TICK_NS: u64 = 1_000_000;
/// A cell sends its force readings when one of its sensors reads above this (N); the robot's
/// skin localizer counts a sensor as loaded only above 0.06 N, so nothing it uses is withheld.
pub const CELL_REPORT_N: f64 = 0.03;
/// Simulated time between two world states in the recording (50 Hz, the recorder's default).
const WORLD_PERIOD_NS: u64 = 20_000_000;
const METHODS: [&str; 2] = ["intrinsic", "skin"];

/// One sensor step the robot has not answered for yet.
struct Pending {
    t_ns: u64,
    truth: StepTruth,
    q_rad: Vec<f64>,
    qd_rad_s: Vec<f64>,
    contacts: Vec<body::dynamics::PointForce>,
}

/// Messages handed to the sink.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Published {
    /// Contact estimate messages: intrinsic, skin.
    pub contacts: [u64; 2],
    pub world: u64,
}

/// What the run gave: the scores, and what went to the sink.
pub struct LocalizeOutcome {
    pub result: ExperimentResult,
    pub published: Option<Published>,
    /// Ticks the robot ran.
    pub ticks: u64,
}

/// The touch experiment behind a [`RobotLink`].
pub struct LocalizeWorld<'a> {
    world: TouchWorld,
    info: RobotInfo,
    steps_per_tick: usize,
    next_tick: u64,
    started: bool,
    observed_joints: Vec<u16>,
    pending: Vec<Pending>,
    /// What the robot published since the last scoring, per method, in order.
    published: [Vec<ContactEstimates>; 2],
    /// Each method's estimate in force.
    held: [Vec<ContactEstimate>; 2],
    sink: Option<Decimator<'a>>,
    progress: Option<Box<dyn FnMut(usize, usize) + 'a>>,
}

impl<'a> LocalizeWorld<'a> {
    /// `world`: the experiment; `robot`: the arm as it is (for the recording's link poses);
    /// `sink`: where the observations go, at most `publish_rate_hz` estimates per method.
    pub fn new(
        world: TouchWorld,
        robot: &body::Robot,
        sink: Option<(&'a mut dyn ObservationSink, f64)>,
    ) -> Result<Self, CliError> {
        let dt_ns = (world.dt_s() * 1e9).round() as u64;
        if dt_ns == 0 || !TICK_NS.is_multiple_of(dt_ns) {
            return Err(CliError::input(format!(
                "the sensor period ({dt_ns} ns) must divide the control tick ({TICK_NS} ns)"
            )));
        }
        let layout = world.robot_model();
        let observed_joints = layout.observed_joints().iter().map(|&d| d as u16).collect();
        let info = RobotInfo {
            robot: robot.name.clone(),
            dof: robot.dof(),
            joint_names: robot.dof_names().iter().map(|s| s.to_string()).collect(),
            tick_ns: TICK_NS,
            force_sensors: vec!["joint_torque".into(), "base".into(), "wrist".into()],
        };
        Ok(Self {
            steps_per_tick: (TICK_NS / dt_ns) as usize,
            world,
            info,
            next_tick: 0,
            started: false,
            observed_joints,
            pending: Vec::new(),
            published: [Vec::new(), Vec::new()],
            held: [Vec::new(), Vec::new()],
            sink: sink.map(|(s, hz)| Decimator::new(robot, s, hz)),
            progress: None,
        })
    }

    /// Call `progress(done, total)` in sensor steps, once per 100 ms of simulated time.
    pub fn with_progress(mut self, progress: impl FnMut(usize, usize) + 'a) -> Self {
        self.progress = Some(Box::new(progress));
        self
    }

    /// Ticks that cover the whole experiment (the last one may run fewer steps).
    pub fn ticks(&self) -> u64 {
        self.world.steps().div_ceil(self.steps_per_tick) as u64
    }

    /// Score what is left, and hand back the result.
    pub fn finish(mut self) -> Result<LocalizeOutcome, CliError> {
        self.score_pending();
        let published = self.sink.map(Decimator::finish).transpose()?;
        Ok(LocalizeOutcome {
            result: self.world.finish(),
            published,
            ticks: self.next_tick,
        })
    }

    /// Score the steps of the last tick by the estimates the robot published for them.
    fn score_pending(&mut self) {
        let mut queues = [
            std::mem::take(&mut self.published[0])
                .into_iter()
                .peekable(),
            std::mem::take(&mut self.published[1])
                .into_iter()
                .peekable(),
        ];
        for p in std::mem::take(&mut self.pending) {
            for (m, q) in queues.iter_mut().enumerate() {
                while let Some(e) = q.next_if(|e| e.t_ns <= p.t_ns) {
                    self.held[m] = e.contacts;
                }
            }
            let intrinsic = reported(&self.held[0]);
            let skin = reported(&self.held[1]);
            let sampled = p.truth.skin_sampled;
            self.world
                .score(&p.truth, &intrinsic, sampled.then_some(skin.as_slice()));
            if let Some(d) = self.sink.as_mut() {
                d.contacts(0, p.t_ns, &self.held[0]);
                if sampled {
                    d.contacts(1, p.t_ns, &self.held[1]);
                }
                d.world(&p);
            }
        }
        // estimates stamped later than every step run so far wait for their step
        for (m, q) in queues.into_iter().enumerate() {
            self.published[m] = q.collect();
        }
    }

    fn input_of_step(&mut self, input: &mut RobotInput) -> Result<(), LinkError> {
        let s = self
            .world
            .step()
            .map_err(|e| LinkError::World(e.to_string()))?;
        let t_ns = (s.t_s * 1e9).round() as u64;
        push_sensors(input, t_ns, &s.measurement, &self.observed_joints);
        if let Some(readings) = &s.skin_readings {
            for (i, r) in readings.iter().enumerate() {
                if r.iter().any(|&f| f > CELL_REPORT_N) {
                    input.skin.samples.push(CellSample {
                        t_ns,
                        cell_id: u16::try_from(i + 1).unwrap_or(u16::MAX),
                        fresh: 1,
                        force_n: *r,
                        proximity: 0.0,
                        accel_mps2: [0.0; 3],
                        temperature_c: 0.0,
                    });
                }
            }
        }
        let m = &s.measurement;
        input.encoders = Encoders {
            q_rad: m.q_rad.clone(),
            qd_rad_s: m.qd_rad_s.clone(),
            q_motor_rad: Some(s.q_motor_rad.clone()),
        };
        self.pending.push(Pending {
            t_ns,
            truth: s.truth,
            q_rad: s.q_rad,
            qd_rad_s: s.qd_rad_s,
            contacts: s.contacts,
        });
        Ok(())
    }
}

fn reported(c: &[ContactEstimate]) -> Vec<Reported> {
    c.iter()
        .map(|e| Reported::new(&e.link, e.point_m.into(), e.force_n.into()))
        .collect()
}

/// One sensor step of an arm with joint-torque and base/wrist F/T sensors into `input`: the
/// torques of the joints that measure one (`joints`), both wrenches, and the encoders beside them.
pub fn push_sensors(input: &mut RobotInput, t_ns: u64, m: &Measurement, joints: &[u16]) {
    input.joint_torques.push(TorqueSample {
        t_ns,
        joints: joints.to_vec(),
        tau_nm: joints.iter().map(|&d| m.tau_nm[d as usize]).collect(),
    });
    for (sensor, w) in [("base", &m.base), ("wrist", &m.wrist)] {
        input.wrenches.push(WrenchSample {
            t_ns,
            sensor: sensor.into(),
            force_n: w.force_n.into(),
            torque_nm: w.torque_nm.into(),
        });
    }
    input.encoder_samples.push(EncoderSample {
        t_ns,
        q_rad: m.q_rad.clone(),
        qd_rad_s: m.qd_rad_s.clone(),
    });
}

impl RobotLink for LocalizeWorld<'_> {
    fn start(&mut self, stage: Stage) -> Result<RobotInfo, LinkError> {
        if stage != Stage::Scene || self.started {
            return Err(LinkError::World(
                "the touch experiment has one stage, the scene, and runs it once".into(),
            ));
        }
        self.started = true;
        Ok(self.info.clone())
    }

    fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
        if !self.started {
            return Err(LinkError::World("exchange before start".into()));
        }
        check_command(&self.info, self.next_tick, cmd)?;
        if *cmd != RobotCommand::hold(cmd.tick, self.info.dof) {
            return Err(LinkError::BadCommand(
                "the arm follows the experiment's motion: the command must be a hold".into(),
            ));
        }
        self.score_pending();
        let left = self.world.steps() - self.world.steps_done();
        if left == 0 {
            return Err(LinkError::World(format!(
                "the experiment ended after {} ticks",
                self.next_tick
            )));
        }
        let mut input = RobotInput {
            tick: cmd.tick,
            ..Default::default()
        };
        let every = ((0.1 / self.world.dt_s()) as usize).max(1);
        for _ in 0..left.min(self.steps_per_tick) {
            let k = self.world.steps_done();
            if k.is_multiple_of(every)
                && let Some(p) = self.progress.as_mut()
            {
                p(k, self.world.steps());
            }
            self.input_of_step(&mut input)?;
        }
        self.next_tick += 1;
        input.t_ns = self.next_tick * TICK_NS;
        Ok(input)
    }

    fn publish(&mut self, output: &RobotOutput) -> Result<(), LinkError> {
        if let RobotOutput::Contacts(c) = output {
            let m = METHODS.iter().position(|m| *m == c.method).ok_or_else(|| {
                LinkError::BadCommand(format!("unknown contact method `{}`", c.method))
            })?;
            self.published[m].push(c.clone());
        }
        if let (RobotOutput::Button(b), Some(d)) = (output, self.sink.as_mut()) {
            d.emit(Observation::Button(b.clone()));
        }
        Ok(())
    }
}

/// Thins the observations for the sink: per method, a [`ContactEstimates`] at most every
/// `period_ns` while contacts are seen, and one whenever the touched links change; a
/// [`WorldState`] every [`WORLD_PERIOD_NS`]. The first sink error stops the publishing and is
/// reported by [`Decimator::finish`].
struct Decimator<'a> {
    sink: &'a mut dyn ObservationSink,
    period_ns: u64,
    /// Per method: time of the last message and the links it named.
    last: [(Option<u64>, Vec<String>); 2],
    last_world: Option<u64>,
    robot: body::Robot,
    joint_names: Vec<String>,
    link_names: Vec<String>,
    published: Published,
    error: Option<CliError>,
}

impl<'a> Decimator<'a> {
    fn new(robot: &body::Robot, sink: &'a mut dyn ObservationSink, rate_hz: f64) -> Self {
        Self {
            sink,
            period_ns: (1e9 / rate_hz).round() as u64,
            last: [(None, Vec::new()), (None, Vec::new())],
            last_world: None,
            robot: robot.clone(),
            joint_names: robot.dof_names().iter().map(|s| s.to_string()).collect(),
            link_names: robot.links.iter().map(|l| l.name.clone()).collect(),
            published: Published::default(),
            error: None,
        }
    }

    fn emit(&mut self, o: Observation) {
        if self.error.is_none()
            && let Err(e) = self.sink.observe(&o)
        {
            self.error = Some(e);
        }
    }

    fn contacts(&mut self, method: usize, t_ns: u64, contacts: &[ContactEstimate]) {
        let mut links: Vec<String> = contacts.iter().map(|c| c.link.clone()).collect();
        links.sort();
        let (last_t, last_links) = &self.last[method];
        let changed = &links != last_links;
        let due = !links.is_empty() && last_t.is_none_or(|l| t_ns >= l + self.period_ns);
        if !(changed || due) {
            return;
        }
        self.last[method] = (Some(t_ns), links);
        self.published.contacts[method] += 1;
        self.emit(Observation::Contacts(ContactEstimates {
            t_ns,
            method: METHODS[method].into(),
            contacts: contacts.to_vec(),
        }));
    }

    fn world(&mut self, p: &Pending) {
        if self.error.is_some()
            || self
                .last_world
                .is_some_and(|l| p.t_ns < l + WORLD_PERIOD_NS)
        {
            return;
        }
        self.last_world = Some(p.t_ns);
        self.published.world += 1;
        let v3 = |x: &nalgebra::Vector3<f64>| [x.x, x.y, x.z];
        let poses = self.robot.link_poses(&p.q_rad);
        let world = WorldState {
            t_ns: p.t_ns,
            robot: self.robot.name.clone(),
            joint_names: self.joint_names.clone(),
            q_rad: p.q_rad.clone(),
            qd_rad_s: p.qd_rad_s.clone(),
            link_names: self.link_names.clone(),
            link_poses: poses.iter().map(Pose::from_isometry).collect(),
            link_parts: crate::observe::link_parts(&self.robot, &poses),
            cell_poses: Vec::new(),
            cell_force_n: Vec::new(),
            cell_proximity_m: Vec::new(),
            objects: Vec::new(),
            contacts: p
                .contacts
                .iter()
                .map(|c| ContactState {
                    link: self.link_names[c.link].clone(),
                    point_m: v3(&c.point_m),
                    force_n: v3(&c.force_n),
                })
                .collect(),
        };
        self.emit(Observation::World(world));
    }

    fn finish(self) -> Result<Published, CliError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.published),
        }
    }
}
