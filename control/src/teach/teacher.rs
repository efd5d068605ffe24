//! Simulated teachers: scripted users at the three abstraction levels 003 §4.2 and §5 found
//! (subjects B/D, A, E; also 002 §5):
//! - [`Level::FixedMapping`]: "a nearly fixed mapping from a small set of sensors to the joints";
//!   one sensor per joint and direction, the context plays no role;
//! - [`Level::ElasticJoints`]: "the joints are imagined to be elastic": the user pushes a face and
//!   means the motion a compliant robot would make, Δq = t·k·C·Jᵀ(−n) (torso held, C a diagonal
//!   compliance, larger for distal joints), which depends on the posture through the Jacobian J;
//!   it may push two faces at once (003 §4.1 footnote 5: "a single touch can consist in multiple
//!   sensors being pushed at the same time");
//! - [`Level::MotionPrimitives`]: "a single touch corresponds to a motion primitive": touching a
//!   shin means "lift this leg", the torso side means "sway", … ([`crate::teach::targets::synergies`]).
//!
//! Every teacher sees the error between the robot's motion and its own target, pushes for a time
//! proportional to the change it wants, judges the robot's guess and, when it is wrong, sets the
//! joints by hand (003 §2.1). Push durations carry a seeded ±10 % human imprecision.

use body::humanoid::Humanoid;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::teach::{TeachError, TouchVector, targets::synergies};

/// The largest joint change a teacher asks for with one touch (norm, rad).
pub const MAX_STEP_RAD: f64 = 0.35;
/// How long a teacher pushes per radian of change wanted.
pub const PUSH_MS_PER_RAD: f64 = 1000.0;
/// The shortest push a teacher makes.
pub const MIN_PUSH_MS: f64 = 20.0;
/// Relative human imprecision of a push duration (uniform ±).
pub const PUSH_JITTER: f64 = 0.1;
/// A guess is good enough when ‖M* − M‖ ≤ ACCEPT_REL·‖M‖ + ACCEPT_ABS_RAD.
pub const ACCEPT_REL: f64 = 0.2;
pub const ACCEPT_ABS_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Joint velocity per newton-metre … per second of pushing of the elastic model (rad/(N·m·s)),
/// with a unit push force: a 5 cm lever moves a joint by about 1 rad per second of pushing.
pub const ELASTIC_GAIN: f64 = 20.0;
/// The elastic teacher pushes two faces at once only when that explains this many times more of
/// the error than one face.
pub const PAIR_GAIN: f64 = 1e9;

/// How a teacher's touches encode what it means (003 §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    FixedMapping,
    ElasticJoints,
    MotionPrimitives,
}

impl Level {
    pub const ALL: [Level; 3] = [
        Level::FixedMapping,
        Level::ElasticJoints,
        Level::MotionPrimitives,
    ];

    /// Short name: `fixed`, `elastic`, `primitive`.
    pub fn name(self) -> &'static str {
        match self {
            Level::FixedMapping => "fixed",
            Level::ElasticJoints => "elastic",
            Level::MotionPrimitives => "primitive",
        }
    }
}

/// What a teacher does with one touch: the push and the modification it means.
#[derive(Debug, Clone, PartialEq)]
pub struct Intention {
    pub touch: TouchVector,
    pub modification_rad: Vec<f64>,
}

#[derive(Debug, Clone)]
struct Primitive {
    /// Sensor for a positive amount, sensor for a negative amount.
    sensors: [usize; 2],
    /// Unit direction in joint space.
    direction: Vec<f64>,
}

/// A scripted user.
#[derive(Debug, Clone)]
pub struct Teacher {
    pub name: String,
    pub level: Level,
    rng: ChaCha8Rng,
    /// Fixed mapping: per DoF, the sensors for a positive and a negative change.
    fixed: Vec<[usize; 2]>,
    primitives: Vec<Primitive>,
    gain: f64,
    /// Elastic model: per-DoF compliance, larger for distal joints.
    compliance: Vec<f64>,
}

fn face_pair(h: &Humanoid, link: &str, a: &str, b: &str) -> Result<[usize; 2], TeachError> {
    let f = |face: &str| {
        let n = format!("{link}/{face}");
        h.sensor_index(&n).ok_or(TeachError::UnknownSensor(n))
    };
    Ok([f(a)?, f(b)?])
}

impl Teacher {
    /// A teacher for the `vision4g` humanoid; `seed` picks its personal variant (which face of a
    /// pair means "plus", which faces stand for which primitive, its elastic gain) and its jitter.
    pub fn new(name: &str, level: Level, h: &Humanoid, seed: u64) -> Result<Self, TeachError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let names = h.robot.dof_names();
        let mut fixed = Vec::new();
        for n in &names {
            let (side, joint) = match n.split_once('_') {
                Some((s @ ("l" | "r"), j)) => (s, j),
                _ => ("", *n),
            };
            let link = |l: &str| {
                if side.is_empty() {
                    l.to_string()
                } else {
                    format!("{side}_{l}")
                }
            };
            let mut pair = match joint {
                "head_yaw" | "yaw" if side.is_empty() => face_pair(h, "head", "right", "left")?,
                "head_pitch" => face_pair(h, "head", "back", "front")?,
                "shoulder_pitch" => face_pair(h, &link("upper_arm"), "front", "back")?,
                "shoulder_roll" => face_pair(h, &link("upper_arm"), "right", "left")?,
                "arm_yaw" => face_pair(h, &link("upper_arm"), "top", "bottom")?,
                "elbow" => face_pair(h, &link("forearm"), "front", "back")?,
                "hip_yaw" => face_pair(h, &link("thigh"), "top", "bottom")?,
                "hip_roll" => face_pair(h, &link("thigh"), "right", "left")?,
                "hip_pitch" => face_pair(h, &link("thigh"), "front", "back")?,
                "knee" => face_pair(h, &link("shin"), "back", "front")?,
                "ankle_pitch" => face_pair(h, &link("foot"), "top", "bottom")?,
                "ankle_roll" => face_pair(h, &link("foot"), "right", "left")?,
                _ => return Err(TeachError::UnknownJoint((*n).to_string())),
            };
            if rng.random_bool(0.5) {
                pair.swap(0, 1);
            }
            fixed.push(pair);
        }
        let mut primitives = Vec::new();
        for s in synergies(&names)? {
            // Each primitive has two ways users touch for it; the seed picks one.
            let options: [(&str, &str, &str); 2] = match s.name.as_str() {
                "crouch" => [("torso", "top", "bottom"), ("torso", "back", "front")],
                "sway" => [("torso", "right", "left"), ("head", "right", "left")],
                "head_nod" => [("head", "back", "front"), ("head", "top", "bottom")],
                n => {
                    let (side, what) = n.split_once('_').unwrap_or(("", n));
                    let l = |x: &str| format!("{side}_{x}");
                    let two =
                        |a: String,
                         af: &'static str,
                         ab: &'static str,
                         b: String,
                         bf: &'static str,
                         bb: &'static str| { [(a, af, ab), (b, bf, bb)] };
                    let [(a, af, ab), (b, bf, bb)] = match what {
                        "lift" => two(l("shin"), "front", "back", l("foot"), "bottom", "top"),
                        "swing" => two(l("thigh"), "back", "front", l("foot"), "back", "front"),
                        "arm_swing" => two(
                            l("upper_arm"),
                            "back",
                            "front",
                            l("forearm"),
                            "back",
                            "front",
                        ),
                        "arm_raise" => two(
                            l("upper_arm"),
                            "left",
                            "right",
                            l("forearm"),
                            "left",
                            "right",
                        ),
                        "elbow" => two(
                            l("forearm"),
                            "top",
                            "bottom",
                            l("upper_arm"),
                            "top",
                            "bottom",
                        ),
                        _ => {
                            return Err(TeachError::Value(format!("no touch for primitive `{n}`")));
                        }
                    };
                    let choice = if rng.random_bool(0.5) {
                        (a, af, ab)
                    } else {
                        (b, bf, bb)
                    };
                    let pair = face_pair(h, &choice.0, choice.1, choice.2)?;
                    let norm = s.joints_rad.iter().map(|x| x * x).sum::<f64>().sqrt();
                    primitives.push(Primitive {
                        sensors: pair,
                        direction: s.joints_rad.iter().map(|x| x / norm).collect(),
                    });
                    continue;
                }
            };
            let c = if rng.random_bool(0.5) {
                options[0]
            } else {
                options[1]
            };
            let pair = face_pair(h, c.0, c.1, c.2)?;
            let norm = s.joints_rad.iter().map(|x| x * x).sum::<f64>().sqrt();
            primitives.push(Primitive {
                sensors: pair,
                direction: s.joints_rad.iter().map(|x| x / norm).collect(),
            });
        }
        let gain = ELASTIC_GAIN * rng.random_range(0.8..1.2);
        // A joint with k DoFs below it on its chain is (k + 1) times stiffer: big proximal joints
        // carry the limb, distal ones give way first.
        let compliance = (0..names.len())
            .map(|d| {
                let below = (0..names.len())
                    .filter(|&e| e != d && h.robot.dof_moves_link(d, h.robot.dof_joint(e).child))
                    .count();
                1.0 / (1.0 + below as f64)
            })
            .collect();
        Ok(Self {
            name: name.into(),
            level,
            rng,
            fixed,
            primitives,
            gain,
            compliance,
        })
    }

    fn push_ms(&mut self, amount_rad: f64) -> f64 {
        let nominal = (amount_rad.abs() * PUSH_MS_PER_RAD).max(MIN_PUSH_MS);
        nominal * (1.0 + self.rng.random_range(-PUSH_JITTER..=PUSH_JITTER))
    }

    /// The touch this teacher makes to reduce `error_rad` (target − posture) at posture `q_rad`,
    /// or None when it sees no way to (nothing left it can express).
    pub fn intend(
        &mut self,
        h: &Humanoid,
        q_rad: &[f64],
        error_rad: &[f64],
    ) -> Result<Option<Intention>, TeachError> {
        let n = h.sensors.len();
        let dof = q_rad.len();
        match self.level {
            Level::FixedMapping => {
                let Some((j, e)) = error_rad
                    .iter()
                    .copied()
                    .enumerate()
                    .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                else {
                    return Ok(None);
                };
                let amount = e.clamp(-MAX_STEP_RAD, MAX_STEP_RAD);
                let mut touch = TouchVector::zeros(n);
                let sensor = self.fixed[j][if amount >= 0.0 { 0 } else { 1 }];
                let ms = self.push_ms(amount);
                touch.set(sensor, ms)?;
                let mut m = vec![0.0; dof];
                m[j] = amount;
                Ok(Some(Intention {
                    touch,
                    modification_rad: m,
                }))
            }
            Level::MotionPrimitives => {
                let best = self
                    .primitives
                    .iter()
                    .enumerate()
                    .map(|(i, p)| {
                        (
                            i,
                            p.direction
                                .iter()
                                .zip(error_rad)
                                .map(|(d, e)| d * e)
                                .sum::<f64>(),
                        )
                    })
                    .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
                let Some((i, c)) = best else { return Ok(None) };
                if c.abs() < 1e-9 {
                    return Ok(None);
                }
                let amount = c.clamp(-MAX_STEP_RAD, MAX_STEP_RAD);
                let p = self.primitives[i].clone();
                let mut touch = TouchVector::zeros(n);
                let ms = self.push_ms(amount);
                touch.set(p.sensors[if amount >= 0.0 { 0 } else { 1 }], ms)?;
                let m = p.direction.iter().map(|d| d * amount).collect();
                Ok(Some(Intention {
                    touch,
                    modification_rad: m,
                }))
            }
            Level::ElasticJoints => {
                let robot = &h.robot;
                let poses = robot.link_poses(q_rad);
                // Joint-space response per second of pushing each face: c ∘ (k Jᵀ(−n)).
                let responses: Vec<Vec<f64>> = h
                    .sensors
                    .iter()
                    .map(|sensor| {
                        let pose = poses[sensor.link];
                        let centre = pose * sensor.centre_m;
                        let push = -(pose.rotation * sensor.normal.into_inner());
                        let jac = robot.point_jacobian(q_rad, sensor.link, &centre);
                        (jac.transpose() * push)
                            .iter()
                            .zip(&self.compliance)
                            .map(|(x, c)| x * c * self.gain)
                            .collect()
                    })
                    .collect();
                let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
                // The face whose response explains most of the error.
                let best_face = |e: &[f64], skip: Option<usize>| {
                    responses
                        .iter()
                        .enumerate()
                        .filter(|(s, r)| Some(*s) != skip && dot(r, r) > 1e-12 && dot(r, e) > 0.0)
                        .map(|(s, r)| (s, dot(r, e).powi(2) / dot(r, r)))
                        .max_by(|a, b| a.1.total_cmp(&b.1))
                        .map(|(s, _)| s)
                };
                let Some(a) = best_face(error_rad, None) else {
                    return Ok(None);
                };
                let ra = &responses[a];
                let ta = dot(ra, error_rad) / dot(ra, ra);
                let residual: Vec<f64> =
                    error_rad.iter().zip(ra).map(|(e, r)| e - ta * r).collect();
                // Push a second face at the same time when the two together explain the error
                // clearly better (least squares on both push times, both positive).
                let mut pushes = vec![(a, ta)];
                if let Some(b) = best_face(&residual, Some(a)) {
                    let rb = &responses[b];
                    let (aa, ab, bb) = (dot(ra, ra), dot(ra, rb), dot(rb, rb));
                    let (ea, eb) = (dot(ra, error_rad), dot(rb, error_rad));
                    let det = aa * bb - ab * ab;
                    if det > 1e-9 * aa * bb {
                        let (t1, t2) = ((ea * bb - eb * ab) / det, (eb * aa - ea * ab) / det);
                        let gain_one = ea * ta;
                        let gain_two = ea * t1 + eb * t2;
                        if t1 > 0.0 && t2 > 0.0 && gain_two > PAIR_GAIN * gain_one {
                            pushes = vec![(a, t1), (b, t2)];
                        }
                    }
                }
                let mut m = vec![0.0; dof];
                for (s, t) in &pushes {
                    for (x, r) in m.iter_mut().zip(&responses[*s]) {
                        *x += t * r;
                    }
                }
                // Within the step limit, and no push shorter than a human makes.
                let norm = dot(&m, &m).sqrt();
                let scale = if norm > MAX_STEP_RAD {
                    MAX_STEP_RAD / norm
                } else {
                    1.0
                };
                let mut touch = TouchVector::zeros(n);
                let mut m = vec![0.0; dof];
                for (s, t) in &pushes {
                    let t_s = (t * scale).max(MIN_PUSH_MS / 1000.0);
                    for (x, r) in m.iter_mut().zip(&responses[*s]) {
                        *x += t_s * r;
                    }
                    let ms =
                        t_s * 1000.0 * (1.0 + self.rng.random_range(-PUSH_JITTER..=PUSH_JITTER));
                    touch.set(*s, ms)?;
                }
                Ok(Some(Intention {
                    touch,
                    modification_rad: m,
                }))
            }
        }
    }

    /// Does the teacher accept guess `guess_rad` for what it meant (`meant_rad`)?
    pub fn accepts(&self, guess_rad: &[f64], meant_rad: &[f64]) -> bool {
        let diff = guess_rad
            .iter()
            .zip(meant_rad)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        let norm = meant_rad.iter().map(|x| x * x).sum::<f64>().sqrt();
        diff <= ACCEPT_REL * norm + ACCEPT_ABS_RAD
    }
}
