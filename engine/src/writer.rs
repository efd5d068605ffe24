//! The world of `hexskin recognize --demo`: the `sara` arm with its intrinsic sensors and a
//! simulated writer who writes symbols on its middle links, behind a [`RobotLink`] — so the robot's
//! side (`apps::symbols`) reads them from what it senses alone.
//!
//! One control tick is 1 ms, eight sensor steps at 8 kHz; each [`RobotInput`] carries the steps'
//! joint torques, `base` and `wrist` wrenches and link-side encoders (as `engine::localize` does)
//! and the encoders at the end of the tick. The arm integrates the commanded joint velocities at
//! the sensor rate.
//!
//! The writer: after the tare window, from [`FIRST_SYMBOL_S`], a symbol of a random class (of the
//! plan's classes) on one of [`LINKS`] at a random azimuth and rotation, drawn by the project's
//! stroke generator at 40–60 mm and traced at the sensor rate, pressing along the surface normal.
//! It writes the next one when [`PAUSE_S`] have passed and the arm has stood still for
//! [`STILL_S`] (a person waits for the robot to finish moving). The stage ends when the last
//! symbol has been written and the same wait is over. What was written where (the truth) stays
//! on this side, for the report.

use body::Robot;
use body::builtin::sara::{FtSensorFrames, HOME_Q_RAD};
use body::dynamics::PointForce;
use estimator::intrinsic::{IntrinsicSensors, SensorConfig, SensorLayout};
use estimator::recognize::font;
use estimator::recognize::synth::{Part, TouchNoise, Variation, design, touch_trajectory};
use nalgebra::{Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::link::check_command;
use robot::{
    Encoders, JointTarget, LinkError, RobotCommand, RobotInfo, RobotInput, RobotLink, RobotOutput,
    Stage,
};

use crate::CliError;
use crate::observe::{Observation, ObservationSink};

/// The links written on: the three middle capsules of the arm (radius 65, 65 and 55 mm).
pub const LINKS: [&str; 3] = ["sara/link3", "sara/link4", "sara/link5"];
/// Writing starts after the tare (s).
pub const FIRST_SYMBOL_S: f64 = 0.4;
/// Quiet time after a symbol (s; longer than the robot's end of a symbol).
pub const PAUSE_S: f64 = 1.0;
/// The arm must stand still this long before the next symbol (s).
pub const STILL_S: f64 = 0.3;
/// The control tick (ns).
pub const TICK_NS: u64 = 1_000_000;

/// One symbol as it was written (the truth, for the report).
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    pub truth: String,
    pub link: String,
    pub rotation_deg: f64,
    pub height_mm: f64,
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// Mean distance of the contacts the robot published from the true ones (mm), and how many.
    pub loc_err_mm: Option<f64>,
    pub estimates: usize,
    err_sum_m: f64,
}

enum Writer {
    /// Waiting to write, not before `from_s`.
    Waiting { from_s: f64 },
    /// Tracing the path: the contact of each sensor step (`None`: pen up).
    Writing {
        path: Vec<Option<PointForce>>,
        i: usize,
    },
}

/// The arm and the writer behind a [`RobotLink`].
pub struct WritingWorld<'a> {
    robot: Robot,
    info: RobotInfo,
    sensors: IntrinsicSensors,
    q: Vec<f64>,
    qd: Vec<f64>,
    velocity: Vec<f64>,
    k: u64,
    dt: f64,
    steps_per_tick: u64,
    next_tick: u64,
    started: bool,
    ended: bool,
    still_since_s: f64,
    rng: ChaCha8Rng,
    classes: Vec<usize>,
    symbols_left: usize,
    writer: Writer,
    written: Vec<Written>,
    /// The true contact point of the recent steps (t_ns, point), to score what the robot says.
    recent: std::collections::VecDeque<(u64, Vector3<f64>)>,
    sink: Option<&'a mut dyn ObservationSink>,
    sink_error: Option<CliError>,
}

impl<'a> WritingWorld<'a> {
    /// `symbols` symbols of `classes` (indices into `font::CLASSES`), drawn from `seed`.
    pub fn new(
        robot: &Robot,
        symbols: usize,
        classes: Vec<usize>,
        seed: u64,
        sink: Option<&'a mut dyn ObservationSink>,
    ) -> Result<Self, CliError> {
        if classes.is_empty() {
            return Err(CliError::input("no class of symbols to write"));
        }
        let cfg = SensorConfig::default();
        let dt = cfg.dt_s();
        let dt_ns = (dt * 1e9).round() as u64;
        let rt = |e: estimator::intrinsic::IntrinsicError| CliError::runtime(e.to_string());
        let layout = Self::layout(robot).map_err(rt)?;
        Ok(Self {
            info: RobotInfo {
                robot: robot.name.clone(),
                dof: robot.dof(),
                joint_names: robot.dof_names().iter().map(|s| s.to_string()).collect(),
                tick_ns: TICK_NS,
                force_sensors: vec!["joint_torque".into(), "base".into(), "wrist".into()],
            },
            sensors: IntrinsicSensors::new(layout, cfg, seed).map_err(rt)?,
            robot: robot.clone(),
            q: HOME_Q_RAD.to_vec(),
            qd: vec![0.0; robot.dof()],
            velocity: vec![0.0; robot.dof()],
            k: 0,
            dt,
            steps_per_tick: TICK_NS / dt_ns.max(1),
            next_tick: 0,
            started: false,
            ended: false,
            still_since_s: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xde30_5a7a),
            classes,
            symbols_left: symbols,
            writer: Writer::Waiting {
                from_s: FIRST_SYMBOL_S,
            },
            written: Vec::new(),
            recent: Default::default(),
            sink,
            sink_error: None,
        })
    }

    /// 000's sixteen measurements on `robot`: what the arm has, and what its side is told.
    pub fn layout(robot: &Robot) -> Result<SensorLayout, estimator::intrinsic::IntrinsicError> {
        SensorLayout::new(robot, &FtSensorFrames::sara())?.with_joint_sensors("sara")
    }

    /// The sensor rate (Hz).
    pub fn rate_hz(&self) -> f64 {
        1.0 / self.dt
    }

    fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// The symbols written, the arm's true joint positions at the end, and the simulated time.
    pub fn finish(self) -> Result<(Vec<Written>, Vec<f64>, f64), CliError> {
        if let Some(e) = self.sink_error {
            return Err(e);
        }
        let t = self.t();
        Ok((self.written, self.q, t))
    }

    /// Begin the next symbol: class, link, azimuth, rotation, then its strokes, from the rng.
    fn begin_symbol(&mut self) -> Result<(), LinkError> {
        let rng = &mut self.rng;
        let class = self.classes[rng.random_range(0..self.classes.len())];
        let link = LINKS[rng.random_range(0..LINKS.len())];
        let li = self
            .robot
            .link_index(link)
            .ok_or_else(|| LinkError::World(format!("sara has no {link}")))?;
        let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
        let rotation = rng.random_range(0.0..std::f64::consts::TAU);
        let (frame, radius) =
            apps::symbols::writing_frame(&self.robot, li, azimuth).map_err(LinkError::World)?;
        let part = Part::Cylinder { radius_m: radius };
        let var = Variation {
            height_m: (0.04, 0.06),
            ..Variation::default()
        };
        // no noise in the path itself (the noise is in the sensors), one sample per sensor step
        let noise = TouchNoise {
            rate_hz: 1.0 / self.dt,
            localization_m: 0.0,
            bias_m: 0.0,
            force_n: 0.0,
            ..TouchNoise::default()
        };
        let d = design(class, &var, rng);
        let traced = touch_trajectory(&d, part, rotation, &noise, rng);
        let to_world = self.robot.link_poses(&self.q)[li] * frame;
        let path = traced
            .file
            .samples
            .iter()
            .zip(&traced.intended)
            .map(|(s, q)| {
                let (p, n) = part.map(*q);
                let mag = Vector3::from(s.f).norm();
                (mag > 0.0).then(|| PointForce {
                    link: li,
                    point_m: (to_world * p).coords,
                    force_n: -(to_world.rotation * n) * mag,
                })
            })
            .collect();
        let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
        for q in &traced.intended {
            lo = lo.inf(q);
            hi = hi.sup(q);
        }
        self.written.push(Written {
            truth: font::CLASSES[class].to_string(),
            link: link.into(),
            rotation_deg: rotation.to_degrees(),
            height_mm: 1e3 * (hi.y - lo.y).max(hi.x - lo.x),
            t_start_s: self.t(),
            t_end_s: self.t(),
            loc_err_mm: None,
            estimates: 0,
            err_sum_m: 0.0,
        });
        self.symbols_left -= 1;
        self.writer = Writer::Writing { path, i: 0 };
        Ok(())
    }

    /// The writer's contact at this step (after deciding whether to begin a symbol).
    fn writer_step(&mut self) -> Result<Option<PointForce>, LinkError> {
        let t = self.t();
        if let Writer::Waiting { from_s } = self.writer
            && t >= from_s
            && t - self.still_since_s >= STILL_S
        {
            if self.symbols_left == 0 {
                self.ended = true;
                return Ok(None);
            }
            self.begin_symbol()?;
        }
        let Writer::Writing { path, i } = &mut self.writer else {
            return Ok(None);
        };
        let contact = path.get(*i).cloned().flatten();
        *i += 1;
        if *i >= path.len() {
            if let Some(w) = self.written.last_mut() {
                w.t_end_s = t;
            }
            self.writer = Writer::Waiting {
                from_s: t + PAUSE_S,
            };
        }
        Ok(contact)
    }

    fn step(&mut self, input: &mut RobotInput) -> Result<(), LinkError> {
        let t = self.t();
        let qdd: Vec<f64> = self
            .velocity
            .iter()
            .zip(&self.qd)
            .map(|(w, v)| (w - v) / self.dt)
            .collect();
        for i in 0..self.q.len() {
            self.qd[i] = self.velocity[i];
            self.q[i] += self.velocity[i] * self.dt;
        }
        if self.qd.iter().any(|v| *v != 0.0) {
            self.still_since_s = t;
        }
        let contact = self.writer_step()?;
        let contacts: Vec<PointForce> = contact.into_iter().collect();
        let m = self
            .sensors
            .sample(t, &self.q, &self.qd, &qdd, &contacts)
            .map_err(|e| LinkError::World(e.to_string()))?;
        let t_ns = self.k * (TICK_NS / self.steps_per_tick);
        if let Some(c) = contacts.first() {
            self.recent.push_back((t_ns, c.point_m));
            while self.recent.len() > 4 * self.steps_per_tick as usize {
                self.recent.pop_front();
            }
        }
        let joints: Vec<u16> = self
            .sensors
            .layout
            .observed_joints()
            .iter()
            .map(|&d| d as u16)
            .collect();
        crate::localize::push_sensors(input, t_ns, &m, &joints);
        input.encoders = Encoders {
            q_rad: m.q_rad,
            qd_rad_s: m.qd_rad_s,
            q_motor_rad: Some(self.q.clone()),
        };
        self.k += 1;
        Ok(())
    }
}

impl RobotLink for WritingWorld<'_> {
    fn start(&mut self, stage: Stage) -> Result<RobotInfo, LinkError> {
        if stage != Stage::Scene || self.started {
            return Err(LinkError::World(
                "the writing demo has one stage, the scene, and runs it once".into(),
            ));
        }
        self.started = true;
        Ok(self.info.clone())
    }

    fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
        if !self.started {
            return Err(LinkError::World("exchange before start".into()));
        }
        if self.ended {
            return Err(LinkError::Ended);
        }
        check_command(&self.info, self.next_tick, cmd)?;
        self.velocity = match &cmd.target {
            JointTarget::VelocityRadS(v) => v.clone(),
            JointTarget::PositionRad(_) => {
                return Err(LinkError::BadCommand(
                    "the arm takes joint velocities in this demo".into(),
                ));
            }
        };
        let mut input = RobotInput {
            tick: cmd.tick,
            ..Default::default()
        };
        for _ in 0..self.steps_per_tick {
            self.step(&mut input)?;
            if self.ended {
                break;
            }
        }
        self.next_tick += 1;
        input.t_ns = self.k * (TICK_NS / self.steps_per_tick);
        Ok(input)
    }

    fn publish(&mut self, output: &RobotOutput) -> Result<(), LinkError> {
        match output {
            RobotOutput::Contacts(c) => {
                let truth = self.recent.iter().find(|(t, _)| *t == c.t_ns).map(|x| x.1);
                if let (Some(p), Some(e), Some(w)) =
                    (truth, c.contacts.first(), self.written.last_mut())
                {
                    w.err_sum_m += (Vector3::from(e.point_m) - p).norm();
                    w.estimates += 1;
                    w.loc_err_mm = Some(1e3 * w.err_sum_m / w.estimates as f64);
                }
            }
            RobotOutput::Symbol(s) => {
                if let (Some(sink), None) = (self.sink.as_mut(), &self.sink_error)
                    && let Err(e) = sink.observe(&Observation::Symbol(s.clone()))
                {
                    self.sink_error = Some(e);
                }
            }
            _ => {}
        }
        Ok(())
    }
}
