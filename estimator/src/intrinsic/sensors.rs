//! Sensor model of a torque-sensing arm with sensing redundancy (000 "Hardware overview"): a
//! torque sensor in every joint and two 6D force-torque sensors (base and wrist), sampled at 8 kHz
//! with 16-bit quantization, Gaussian noise and constant offsets, fed by the robot's rigid-body
//! dynamics along a prescribed motion and a list of contact forces {link, point, force}.
//!
//! The arm follows its motion exactly (a stiff position controller); the joint torques are the
//! ones that produce it: τ = M q̈ + C q̇ + g − Σ Jᵢᵀ fᵢ (body's inverse dynamics). An F/T sensor on
//! link L reads the wrench that L's subtree exerts on its parent side (the arm on its mounting for
//! the base sensor), force and torque about the sensor origin, in L's frame.

use body::Robot;
use body::builtin::sara::FtSensorFrames;
use body::dynamics::{PointForce, inverse_dynamics};
use nalgebra::{Isometry3, Vector3, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::IntrinsicError;

/// A wrench in some frame: force and torque about the frame origin.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    pub force_n: Vector3<f64>,
    pub torque_nm: Vector3<f64>,
}

impl Wrench {
    /// This wrench, given in `frame` (pose in the world), as a world spatial force `[n; f]` at the
    /// world origin.
    pub fn to_world(&self, frame: &Isometry3<f64>) -> Vector6<f64> {
        let f = frame.rotation * self.force_n;
        let n = frame.rotation * self.torque_nm + frame.translation.vector.cross(&f);
        Vector6::new(n.x, n.y, n.z, f.x, f.y, f.z)
    }

    /// A world spatial force `[n; f]` at the world origin, expressed in `frame`.
    pub fn from_world(w: &Vector6<f64>, frame: &Isometry3<f64>) -> Self {
        let (n, f) = (
            Vector3::new(w[0], w[1], w[2]),
            Vector3::new(w[3], w[4], w[5]),
        );
        let n_o = n - frame.translation.vector.cross(&f);
        Self {
            force_n: frame.rotation.inverse() * f,
            torque_nm: frame.rotation.inverse() * n_o,
        }
    }

    /// `[force; torque]` as one vector (the generalized force of a 6D virtual joint, 000 eq. 5).
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.force_n.x,
            self.force_n.y,
            self.force_n.z,
            self.torque_nm.x,
            self.torque_nm.y,
            self.torque_nm.z,
        )
    }

    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Self {
            force_n: Vector3::new(v[0], v[1], v[2]),
            torque_nm: Vector3::new(v[3], v[4], v[5]),
        }
    }
}

/// The joints of `sara` with a torque sensor in the `"sara"` layout (DoF indices; joints 2, 3, 5
/// and 6 counted from 1). 000 gives "four in total" and not which; these four detected the most
/// validation touches of the 35 choices (`scripts/choose_sara_joints.py`, docs/LOCALIZATION.md,
/// "Which four joints").
pub const SARA_TORQUE_JOINTS: [usize; 4] = [1, 2, 4, 5];

/// Which links carry the two F/T sensors and which joints a torque sensor, resolved and checked
/// against a robot.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorLayout {
    pub robot: Robot,
    /// Link carried by the base sensor (its subtree holds every joint).
    pub base_link: usize,
    /// Link carried by the wrist sensor.
    pub wrist_link: usize,
    /// Per DoF: the joint has a torque sensor.
    pub joint_sensed: Vec<bool>,
    /// The joints without a torque sensor are read from their motor currents instead (the
    /// motor's torque, friction included: see `model_error`), and used like the sensed ones.
    pub motor_currents: bool,
    /// The layout's name (`sara`, `all-joints`, or the list it was given).
    pub name: String,
}

/// How many contacts a layout can tell apart ([`SensorLayout::separable`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Separable {
    pub beyond_wrist: usize,
    /// 2 when some pair of structure links has four sensed joints between them, else 1.
    pub on_structure: usize,
    /// The most at once: beyond the wrist and on the structure.
    pub at_once: usize,
    /// Ordered pairs of touchable structure links (one beyond the other)…
    pub structure_pairs: usize,
    /// …and those with at least four sensed joints between them: two contacts there separate.
    pub separable_pairs: Vec<[String; 2]>,
}

impl SensorLayout {
    /// How many values the layout measures: 6 per F/T sensor and one per joint torque sensor.
    pub fn measurements(&self) -> usize {
        12 + self.joint_sensed.iter().filter(|&&s| s).count()
    }

    /// How many contacts the layout can separate (000 eq. 10 and the count of the stacked sensor
    /// equations; docs/LOCALIZATION.md, "How many contacts"). A touch is a pure force: 5 unknowns
    /// (its line of action 4, its magnitude 1). Beyond the wrist only the wrist sensor's 6
    /// equations see it: one contact there. On the structure the base wrench minus the wrist's
    /// (eq. 10) gives 6 equations, enough for one; a second contact B on link b beyond A's link
    /// a adds 5 unknowns, and only the sensed joints between a and b add equations that the
    /// first six do not already hold (the joints before a see the same wrench, those beyond b
    /// nothing): two on the structure need at least 4 sensed joints between their links.
    pub fn separable(&self) -> Separable {
        let r = &self.robot;
        let structure: Vec<usize> = (0..r.links.len())
            .filter(|&li| {
                !r.links[li].collision.is_empty()
                    && r.is_ancestor(self.base_link, li)
                    && !self.beyond_wrist(li)
            })
            .collect();
        let mut pairs = 0;
        let mut separable = Vec::new();
        for &a in &structure {
            for &b in &structure {
                if a == b || !r.is_ancestor(a, b) {
                    continue;
                }
                pairs += 1;
                let between = (0..r.dof())
                    .filter(|&d| {
                        self.observed(d) && r.dof_moves_link(d, b) && !r.dof_moves_link(d, a)
                    })
                    .count();
                if between >= 4 {
                    separable.push([r.links[a].name.clone(), r.links[b].name.clone()]);
                }
            }
        }
        let on_structure = if separable.is_empty() { 1 } else { 2 };
        Separable {
            beyond_wrist: 1,
            on_structure,
            at_once: 1 + on_structure,
            structure_pairs: pairs,
            separable_pairs: separable,
        }
    }

    /// DoF indices of the joints with a torque sensor.
    pub fn sensed_joints(&self) -> Vec<usize> {
        (0..self.joint_sensed.len())
            .filter(|&d| self.joint_sensed[d])
            .collect()
    }

    /// Does the estimator have a torque for DoF `d` (a sensor, or its motor current)?
    pub fn observed(&self, d: usize) -> bool {
        self.joint_sensed[d] || self.motor_currents
    }

    /// DoF indices of the joints the estimator has a torque for.
    pub fn observed_joints(&self) -> Vec<usize> {
        (0..self.joint_sensed.len())
            .filter(|&d| self.observed(d))
            .collect()
    }

    /// Read the joints without a torque sensor from their motor currents.
    pub fn with_motor_currents(mut self, on: bool) -> Self {
        self.motor_currents = on;
        self
    }

    /// The layout named `spec`: `all-joints` (a torque sensor in every joint), `sara` (the four of
    /// [`SARA_TORQUE_JOINTS`], on a 7-DoF arm), or a comma-separated list of joints by name or by
    /// number counted from 1 (`2,4,6` or `sara/joint2,sara/joint4`). An unknown joint, one listed
    /// twice or an empty list is an error.
    pub fn with_joint_sensors(mut self, spec: &str) -> Result<Self, IntrinsicError> {
        let dof = self.robot.dof();
        let bad =
            |what: String| IntrinsicError::BadParameter(format!("sensors \"{spec}\": {what}"));
        let joints: Vec<usize> = match spec.trim() {
            "all-joints" => (0..dof).collect(),
            "sara" if dof == SARA_TORQUE_JOINTS.len() + 3 => SARA_TORQUE_JOINTS.to_vec(),
            "sara" => {
                return Err(bad(format!(
                    "the sara layout is for a 7-DoF arm, not {dof} DoFs"
                )));
            }
            list => {
                let mut out = Vec::new();
                for item in list.split(',').map(str::trim) {
                    let d = match item.parse::<usize>() {
                        Ok(k) if (1..=dof).contains(&k) => k - 1,
                        Ok(k) => return Err(bad(format!("joint {k}: the robot has joints 1 to {dof}"))),
                        Err(_) => (0..dof)
                            .find(|&d| self.robot.dof_joint(d).name == item)
                            .ok_or_else(|| bad(format!(
                                "`{item}` is not a sensor layout (sara, all-joints) nor a joint of `{}`",
                                self.robot.name
                            )))?,
                    };
                    if out.contains(&d) {
                        return Err(bad(format!("joint `{item}` is listed twice")));
                    }
                    out.push(d);
                }
                out
            }
        };
        if joints.is_empty() {
            return Err(bad("no joint".into()));
        }
        self.joint_sensed = (0..dof).map(|d| joints.contains(&d)).collect();
        self.name = spec.trim().to_string();
        Ok(self)
    }
}

impl SensorLayout {
    /// Check that both sensor frames exist, that the base sensor carries every joint and that the
    /// wrist sensor lies beyond the base sensor.
    pub fn new(robot: &Robot, frames: &FtSensorFrames) -> Result<Self, IntrinsicError> {
        let find = |link: &str, sensor: &'static str| {
            robot
                .link_index(link)
                .ok_or_else(|| IntrinsicError::MissingFtFrame {
                    robot: robot.name.clone(),
                    sensor,
                    link: link.to_string(),
                })
        };
        let base_link = find(&frames.base_link, "base")?;
        let wrist_link = find(&frames.wrist_link, "wrist")?;
        if let Some(d) =
            (0..robot.dof()).find(|&d| !robot.is_ancestor(base_link, robot.dof_joint(d).child))
        {
            return Err(IntrinsicError::BadSensorLayout {
                robot: robot.name.clone(),
                what: format!(
                    "base F/T frame `{}` does not carry joint `{}`",
                    frames.base_link,
                    robot.dof_joint(d).name
                ),
            });
        }
        if wrist_link == base_link || !robot.is_ancestor(base_link, wrist_link) {
            return Err(IntrinsicError::BadSensorLayout {
                robot: robot.name.clone(),
                what: format!(
                    "wrist F/T frame `{}` is not beyond the base F/T frame",
                    frames.wrist_link
                ),
            });
        }
        Ok(Self {
            robot: robot.clone(),
            base_link,
            wrist_link,
            joint_sensed: vec![true; robot.dof()],
            motor_currents: false,
            name: "all-joints".into(),
        })
    }

    /// Is `link` carried by the wrist sensor (beyond the wrist)?
    pub fn beyond_wrist(&self, link: usize) -> bool {
        self.robot.is_ancestor(self.wrist_link, link)
    }

    /// Resolve contact sources by link name.
    pub fn resolve(&self, contacts: &[ContactSource]) -> Result<Vec<PointForce>, IntrinsicError> {
        contacts
            .iter()
            .map(|c| {
                let link =
                    self.robot
                        .link_index(&c.link)
                        .ok_or_else(|| IntrinsicError::UnknownLink {
                            robot: self.robot.name.clone(),
                            link: c.link.clone(),
                        })?;
                Ok(PointForce {
                    link,
                    point_m: c.point_m,
                    force_n: c.force_n,
                })
            })
            .collect()
    }
}

/// A force applied to the robot: on `link`, at `point_m`, both in world coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactSource {
    pub link: String,
    pub point_m: Vector3<f64>,
    pub force_n: Vector3<f64>,
}

/// Standard deviations of the white measurement noise and of the constant offsets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChannelNoise {
    pub joint_torque_nm: f64,
    pub base_force_n: f64,
    pub base_torque_nm: f64,
    pub wrist_force_n: f64,
    pub wrist_torque_nm: f64,
}

/// Sampling, range, quantization and noise of the intrinsic sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorConfig {
    /// Sample rate (000: 8 kHz).
    pub rate_hz: f64,
    /// ADC resolution over the symmetric range (000: 16 bit).
    pub bits: u32,
    /// Full scale of every joint torque sensor (± this), one per DoF; None = the joint's max effort.
    pub joint_range_nm: Option<Vec<f64>>,
    pub base_force_range_n: f64,
    pub base_torque_range_nm: f64,
    pub wrist_force_range_n: f64,
    pub wrist_torque_range_nm: f64,
    /// White noise per sample (σ).
    pub noise: ChannelNoise,
    /// Constant offsets, drawn once per sensor channel (σ); the estimator tares them at start.
    pub offsets: ChannelNoise,
}

impl Default for SensorConfig {
    /// The default noise: ~0.1 N force resolution at the base (000: "resolution ~0.1 N").
    fn default() -> Self {
        Self {
            rate_hz: 8000.0,
            bits: 16,
            joint_range_nm: None,
            base_force_range_n: 1000.0,
            base_torque_range_nm: 300.0,
            wrist_force_range_n: 200.0,
            wrist_torque_range_nm: 20.0,
            noise: ChannelNoise {
                joint_torque_nm: 0.03,
                base_force_n: 0.1,
                base_torque_nm: 0.02,
                wrist_force_n: 0.05,
                wrist_torque_nm: 0.005,
            },
            offsets: ChannelNoise {
                joint_torque_nm: 0.3,
                base_force_n: 2.0,
                base_torque_nm: 0.5,
                wrist_force_n: 0.5,
                wrist_torque_nm: 0.05,
            },
        }
    }
}

impl SensorConfig {
    /// No noise and no offsets (quantization stays).
    pub fn noiseless() -> Self {
        let zero = ChannelNoise {
            joint_torque_nm: 0.0,
            base_force_n: 0.0,
            base_torque_nm: 0.0,
            wrist_force_n: 0.0,
            wrist_torque_nm: 0.0,
        };
        Self {
            noise: zero,
            offsets: zero,
            ..Self::default()
        }
    }

    pub fn dt_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    fn validate(&self, dof: usize) -> Result<(), IntrinsicError> {
        let bad = |what: &str| {
            Err(IntrinsicError::BadParameter(format!(
                "sensor config: {what}"
            )))
        };
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return bad("rate_hz must be positive");
        }
        if !(2..=32).contains(&self.bits) {
            return bad("bits must be in 2..=32");
        }
        if let Some(r) = &self.joint_range_nm
            && r.len() != dof
        {
            return bad(&format!(
                "joint_range_nm has {} entries, the robot has {dof} DoF",
                r.len()
            ));
        }
        let all = [
            self.base_force_range_n,
            self.base_torque_range_nm,
            self.wrist_force_range_n,
            self.wrist_torque_range_nm,
        ];
        if all.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
            return bad("every range must be positive");
        }
        Ok(())
    }
}

/// One sample of every intrinsic sensor, plus the link-side joint positions and velocities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    pub t_s: f64,
    pub q_rad: Vec<f64>,
    pub qd_rad_s: Vec<f64>,
    /// Joint torque sensors (the torque each joint applies to its child side), one per DoF; for a
    /// joint without a sensor its motor-current torque with `motor_currents`, else 0 (see
    /// [`SensorLayout::joint_sensed`]).
    pub tau_nm: Vec<f64>,
    /// Base F/T sensor (the arm's wrench on its mounting, in the base sensor frame).
    pub base: Wrench,
    /// Wrist F/T sensor (the wrench of everything beyond the wrist on the wrist, in its frame).
    pub wrist: Wrench,
}

/// The intrinsic sensors of one robot: layout, config, per-channel offsets and a seeded noise source.
#[derive(Debug, Clone)]
pub struct IntrinsicSensors {
    pub layout: SensorLayout,
    pub config: SensorConfig,
    joint_range_nm: Vec<f64>,
    joint_offset_nm: Vec<f64>,
    base_offset: Wrench,
    wrist_offset: Wrench,
    rng: ChaCha8Rng,
    /// Scale errors, drift and encoder errors of an imperfect robot (none: exact).
    errors: Option<super::model_error::Drawn>,
}

fn normal(sigma: f64) -> Normal<f64> {
    Normal::new(0.0, sigma.max(0.0))
        .unwrap_or_else(|_| Normal::new(0.0, 0.0).expect("zero sigma is valid"))
}

fn quantize(value: f64, range: f64, bits: u32) -> f64 {
    let lsb = 2.0 * range / 2f64.powi(bits as i32);
    (value.clamp(-range, range) / lsb).round() * lsb
}

impl IntrinsicSensors {
    pub fn new(
        layout: SensorLayout,
        config: SensorConfig,
        seed: u64,
    ) -> Result<Self, IntrinsicError> {
        let dof = layout.robot.dof();
        config.validate(dof)?;
        let joint_range_nm = config.joint_range_nm.clone().unwrap_or_else(|| {
            (0..dof)
                .map(|d| layout.robot.limits(d).max_effort_nm.max(1.0))
                .collect()
        });
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let o = config.offsets;
        let v3 = |s: f64, rng: &mut ChaCha8Rng| {
            let n = normal(s);
            Vector3::new(n.sample(rng), n.sample(rng), n.sample(rng))
        };
        let base_offset = Wrench {
            force_n: v3(o.base_force_n, &mut rng),
            torque_nm: v3(o.base_torque_nm, &mut rng),
        };
        let wrist_offset = Wrench {
            force_n: v3(o.wrist_force_n, &mut rng),
            torque_nm: v3(o.wrist_torque_nm, &mut rng),
        };
        let joint_offset_nm = (0..dof)
            .map(|_| normal(o.joint_torque_nm).sample(&mut rng))
            .collect();
        Ok(Self {
            layout,
            config,
            joint_range_nm,
            joint_offset_nm,
            base_offset,
            wrist_offset,
            rng,
            errors: None,
        })
    }

    /// Sensors with the scale errors, drift and encoder errors of `errors`.
    pub fn with_errors(mut self, errors: super::model_error::Drawn) -> Self {
        self.errors = Some(errors);
        self
    }

    /// Sample every sensor at time `t_s` for the motion state (q, q̇, q̈) and the contact forces.
    pub fn sample(
        &mut self,
        t_s: f64,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        contacts: &[PointForce],
    ) -> Result<Measurement, IntrinsicError> {
        let id = inverse_dynamics(&self.layout.robot, q, qd, qdd, contacts)?;
        let (c, bits) = (&self.config, self.config.bits);
        let n = c.noise;
        let drift = self.errors.as_ref().map(|e| e.drift_at(t_s));
        // per channel: (1 + scale error) × value + drift
        let err = |scale: Option<f64>, drift: Option<f64>, v: f64| {
            v * (1.0 + scale.unwrap_or(0.0)) + drift.unwrap_or(0.0)
        };
        let errors = self.errors.as_ref();
        let tau_nm = id
            .tau_nm
            .iter()
            .enumerate()
            .map(|(d, &t)| {
                let t = err(
                    errors.map(|e| e.scale.joints[d]),
                    drift.as_ref().map(|x| x.joints[d]),
                    t,
                );
                let noisy =
                    t + self.joint_offset_nm[d] + normal(n.joint_torque_nm).sample(&mut self.rng);
                if self.layout.joint_sensed[d] {
                    quantize(noisy, self.joint_range_nm[d], bits)
                } else if self.layout.motor_currents {
                    // the motor's torque: the link's plus the friction in the motor and gear,
                    // which no link-side sensor sees
                    let motor = errors.map_or(0.0, |e| e.motor_friction_nm(d, qd[d]));
                    let sigma = errors.map_or(0.0, |e| e.motor_current_noise_nm);
                    let noise = normal(sigma).sample(&mut self.rng);
                    quantize(id.tau_nm[d] + motor + noise, self.joint_range_nm[d], bits)
                } else {
                    0.0
                }
            })
            .collect();
        let read = |link: usize,
                    off: &Wrench,
                    sf: f64,
                    st: f64,
                    rf: f64,
                    rt: f64,
                    rng: &mut ChaCha8Rng,
                    imperfect: Option<([f64; 6], [f64; 6])>| {
            // The subtree's wrench on its parent is minus what the parent transmits to it.
            let mut w = Wrench::from_world(&(-id.transmitted[link]), &id.kinematics.poses[link]);
            if let Some((scale, drift)) = imperfect {
                for k in 0..3 {
                    w.force_n[k] = w.force_n[k] * (1.0 + scale[k]) + drift[k];
                    w.torque_nm[k] = w.torque_nm[k] * (1.0 + scale[k + 3]) + drift[k + 3];
                }
            }
            let (nf, nt) = (normal(sf), normal(st));
            let f = w.force_n + off.force_n + Vector3::from_fn(|_, _| nf.sample(rng));
            let t = w.torque_nm + off.torque_nm + Vector3::from_fn(|_, _| nt.sample(rng));
            Wrench {
                force_n: f.map(|x| quantize(x, rf, bits)),
                torque_nm: t.map(|x| quantize(x, rt, bits)),
            }
        };
        let base = read(
            self.layout.base_link,
            &self.base_offset,
            n.base_force_n,
            n.base_torque_nm,
            c.base_force_range_n,
            c.base_torque_range_nm,
            &mut self.rng,
            errors
                .zip(drift.as_ref())
                .map(|(e, d)| (e.scale.base, d.base)),
        );
        let wrist = read(
            self.layout.wrist_link,
            &self.wrist_offset,
            n.wrist_force_n,
            n.wrist_torque_nm,
            c.wrist_force_range_n,
            c.wrist_torque_range_nm,
            &mut self.rng,
            errors
                .zip(drift.as_ref())
                .map(|(e, d)| (e.scale.wrist, d.wrist)),
        );
        Ok(Measurement {
            t_s,
            q_rad: errors.map_or_else(|| q.to_vec(), |e| e.encoders(q)),
            qd_rad_s: qd.to_vec(),
            tau_nm,
            base,
            wrist,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use body::builtin::sara::{FT_WRIST, sara};

    #[test]
    fn base_sensor_reads_the_weight_and_the_push() {
        let robot = sara().unwrap();
        let layout = SensorLayout::new(&robot, &FtSensorFrames::sara()).unwrap();
        let mut s = IntrinsicSensors::new(layout.clone(), SensorConfig::noiseless(), 1).unwrap();
        let q = [0.0, 0.4, 0.0, -1.0, 0.0, 0.5, 0.0];
        let z = [0.0; 7];
        let m0 = s.sample(0.0, &q, &z, &z, &[]).unwrap();
        let mass: f64 = robot.links.iter().map(|l| l.inertial.mass_kg).sum();
        assert!(
            (m0.base.force_n.z + mass * 9.81).abs() < 0.05,
            "{:?}",
            m0.base
        );
        let link = robot.link_index("sara/link4").unwrap();
        let push = Vector3::new(0.0, 5.0, 0.0);
        let at = robot.link_poses(&q)[link] * nalgebra::Point3::new(0.0, -0.065, 0.1);
        let m1 = s
            .sample(
                0.0,
                &q,
                &z,
                &z,
                &[PointForce {
                    link,
                    point_m: at.coords,
                    force_n: push,
                }],
            )
            .unwrap();
        // The arm passes the push on to its mounting.
        assert!(((m1.base.force_n - m0.base.force_n) - push).norm() < 0.05);
        // Nothing beyond the wrist changed.
        assert!((m1.wrist.force_n - m0.wrist.force_n).norm() < 0.01);
    }

    #[test]
    fn missing_frames_and_unknown_links_are_errors() {
        let robot = sara().unwrap();
        let frames = FtSensorFrames {
            base_link: "sara/ft_base".into(),
            wrist_link: "sara/no_wrist".into(),
        };
        let err = SensorLayout::new(&robot, &frames).unwrap_err();
        assert_eq!(
            err.to_string(),
            "robot `sara` has no wrist force-torque sensor frame `sara/no_wrist`"
        );
        let layout = SensorLayout::new(&robot, &FtSensorFrames::sara()).unwrap();
        let bad = ContactSource {
            link: "sara/link9".into(),
            point_m: Vector3::zeros(),
            force_n: Vector3::x(),
        };
        let err = layout.resolve(&[bad]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "link `sara/link9` does not exist on robot `sara`"
        );
        let swapped = FtSensorFrames {
            base_link: FT_WRIST.into(),
            wrist_link: "sara/ft_base".into(),
        };
        assert!(matches!(
            SensorLayout::new(&robot, &swapped),
            Err(IntrinsicError::BadSensorLayout { .. })
        ));
    }

    #[test]
    fn quantization_has_sixteen_bit_steps() {
        let lsb = 2.0 * 1000.0 / 65536.0;
        let v = quantize(1.234, 1000.0, 16);
        assert!((v / lsb - (v / lsb).round()).abs() < 1e-9);
        assert!((v - 1.234).abs() <= lsb / 2.0);
        assert_eq!(quantize(5000.0, 1000.0, 16), 1000.0);
    }
}
