//! A teaching session (003 Fig. 5, 002 Fig. 1): play the motion, pick an instant, touch the robot;
//! the interpreter guesses the intended modification, the posture there changes and becomes a
//! keyframe; when the guess is wrong the user sets the joints directly, and that correction is a
//! new example (003 §2.1). The same calls serve the command line, the bus and simulated teachers.

use body::humanoid::{Humanoid, Placement};
use serde::{Deserialize, Serialize};

use crate::teach::{Context, Example, Motion, TeachError, TouchInterpreter, TouchVector};

/// Half the interval of the central difference that gives the CoG velocity during playback.
pub const VELOCITY_HALF_STEP_S: f64 = 0.01;

/// What the robot did with a touch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Guess {
    pub time_s: f64,
    /// M*, the interpreter's guess.
    pub modification_rad: Vec<f64>,
    /// The posture now at `time_s` (before + M*, within the joint limits).
    pub posture_rad: Vec<f64>,
    /// Examples that contributed to the guess.
    pub considered: usize,
}

#[derive(Debug, Clone)]
struct Pending {
    time_s: f64,
    touch: TouchVector,
    context: Context,
    before: Vec<f64>,
    applied: Vec<f64>,
}

/// A motion being taught to a humanoid.
#[derive(Debug, Clone)]
pub struct Session {
    humanoid: Humanoid,
    motion: Motion,
    interpreter: TouchInterpreter,
    label: String,
    touches: usize,
    corrections: usize,
    pending: Option<Pending>,
}

impl Session {
    /// A session on `humanoid` editing `motion` with what `interpreter` already knows; new examples
    /// are labelled `label` (e.g. the motion's name).
    pub fn new(
        humanoid: Humanoid,
        motion: Motion,
        interpreter: TouchInterpreter,
        label: &str,
    ) -> Result<Self, TeachError> {
        let dof = humanoid.robot.dof();
        if motion.dof() != dof || interpreter.n_joints() != dof {
            return Err(TeachError::Dimension {
                what: "motion or interpreter joints".into(),
                expected: dof,
                got: if motion.dof() != dof {
                    motion.dof()
                } else {
                    interpreter.n_joints()
                },
            });
        }
        if interpreter.n_sensors() != humanoid.sensors.len() {
            return Err(TeachError::Dimension {
                what: "interpreter sensors".into(),
                expected: humanoid.sensors.len(),
                got: interpreter.n_sensors(),
            });
        }
        Ok(Self {
            humanoid,
            motion,
            interpreter,
            label: label.into(),
            touches: 0,
            corrections: 0,
            pending: None,
        })
    }

    pub fn humanoid(&self) -> &Humanoid {
        &self.humanoid
    }

    pub fn motion(&self) -> &Motion {
        &self.motion
    }

    pub fn interpreter(&self) -> &TouchInterpreter {
        &self.interpreter
    }

    /// Give the interpreter back (to carry its examples into the next motion).
    pub fn into_interpreter(self) -> TouchInterpreter {
        self.interpreter
    }

    /// Touches so far.
    pub fn touches(&self) -> usize {
        self.touches
    }

    /// Corrections (new examples) so far.
    pub fn corrections(&self) -> usize {
        self.corrections
    }

    /// Change the label of the examples added from now on.
    pub fn set_label(&mut self, label: &str) {
        self.label = label.into();
    }

    /// Replace the motion being edited (e.g. to start teaching the next one).
    pub fn set_motion(&mut self, motion: Motion) -> Result<(), TeachError> {
        if motion.dof() != self.humanoid.robot.dof() {
            return Err(TeachError::Dimension {
                what: "motion".into(),
                expected: self.humanoid.robot.dof(),
                got: motion.dof(),
            });
        }
        self.motion = motion;
        self.pending = None;
        Ok(())
    }

    /// The context at `time_s` of the playback: posture, torso roll/pitch/yaw with the lower foot
    /// flat on the floor, and the CoG velocity by a central difference (004 §II).
    pub fn context_at(&self, time_s: f64) -> Result<Context, TeachError> {
        if !time_s.is_finite() {
            return Err(TeachError::Value(format!("time {time_s} s is not finite")));
        }
        let q = self.motion.posture_at(time_s);
        let here = self.humanoid.place(&q, Placement::SupportFoot)?;
        let dt = VELOCITY_HALF_STEP_S;
        let a = self
            .humanoid
            .place(&self.motion.posture_at(time_s - dt), Placement::SupportFoot)?;
        let b = self
            .humanoid
            .place(&self.motion.posture_at(time_s + dt), Placement::SupportFoot)?;
        let v = Humanoid::cog_velocity_m_s(&a, &b, 2.0 * dt)?;
        Ok(Context {
            joints_rad: q,
            orientation_rad: here.torso_rpy_rad,
            cog_velocity_m_s: v,
        })
    }

    fn clamp(&self, q: &mut [f64]) {
        for (d, v) in q.iter_mut().enumerate() {
            let l = self.humanoid.robot.limits(d);
            *v = v.clamp(l.lower_rad, l.upper_rad);
        }
    }

    /// Touch the robot at `time_s` of the motion; the guess is applied there and becomes a keyframe.
    pub fn touch(&mut self, time_s: f64, touch: TouchVector) -> Result<Guess, TeachError> {
        if touch.len() != self.humanoid.sensors.len() {
            return Err(TeachError::Dimension {
                what: "touch vector".into(),
                expected: self.humanoid.sensors.len(),
                got: touch.len(),
            });
        }
        if touch.pushed().is_empty() {
            return Err(TeachError::Value(
                "a touch must push at least one sensor".into(),
            ));
        }
        let context = self.context_at(time_s)?;
        let inference = self.interpreter.infer(&touch, &context)?;
        let before = context.joints_rad.clone();
        let mut applied: Vec<f64> = before
            .iter()
            .zip(&inference.modification_rad)
            .map(|(q, m)| q + m)
            .collect();
        self.clamp(&mut applied);
        self.motion.set_keyframe(time_s, applied.clone())?;
        self.touches += 1;
        self.pending = Some(Pending {
            time_s,
            touch,
            context,
            before,
            applied: applied.clone(),
        });
        Ok(Guess {
            time_s,
            modification_rad: inference.modification_rad,
            posture_rad: applied,
            considered: inference.considered,
        })
    }

    /// Touch by sensor names and push durations (ms); an unknown name is an error naming it.
    pub fn touch_named(
        &mut self,
        time_s: f64,
        pushes: &[(String, f64)],
    ) -> Result<Guess, TeachError> {
        let t = TouchVector::from_named(&self.humanoid.sensor_names(), pushes)?;
        self.touch(time_s, t)
    }

    /// Correct the last guess by setting the posture at the touched instant directly (the sliders of
    /// 004 Fig. 4). The example (touch, context, posture − posture before the touch) is learned.
    pub fn correct(&mut self, posture_rad: Vec<f64>) -> Result<Example, TeachError> {
        let p = self
            .pending
            .as_ref()
            .ok_or_else(|| TeachError::State("no touch to correct".into()))?;
        let mut posture = posture_rad;
        if posture.len() != p.before.len() {
            return Err(TeachError::Dimension {
                what: "corrected posture".into(),
                expected: p.before.len(),
                got: posture.len(),
            });
        }
        if posture.iter().any(|v| !v.is_finite()) {
            return Err(TeachError::Value(
                "corrected posture has a joint angle that is not finite".into(),
            ));
        }
        self.clamp(&mut posture);
        let example = Example {
            touch: p.touch.clone(),
            context: p.context.clone(),
            modification_rad: posture.iter().zip(&p.before).map(|(a, b)| a - b).collect(),
            label: self.label.clone(),
        };
        let time_s = p.time_s;
        self.interpreter.add_example(example.clone())?;
        self.motion.set_keyframe(time_s, posture.clone())?;
        if let Some(p) = self.pending.as_mut() {
            p.applied = posture;
        }
        self.corrections += 1;
        Ok(example)
    }

    /// Accept the last guess as it is (003 §2.1: the robot understood): its keyframe stays, nothing
    /// is learned, and there is no touch left to correct. Returns the touched instant.
    pub fn accept(&mut self) -> Result<f64, TeachError> {
        let p = self
            .pending
            .take()
            .ok_or_else(|| TeachError::State("no touch to accept".into()))?;
        Ok(p.time_s)
    }

    /// Learn an example taught elsewhere (another session on the same robot's example set); the
    /// pending touch, the motion and the counters are unchanged.
    pub fn learn(&mut self, example: Example) -> Result<(), TeachError> {
        self.interpreter.add_example(example)
    }

    /// Correct the last guess by setting named joints to angles (rad); the other joints keep the
    /// guessed posture. An unknown joint name is an error naming it, and nothing is learned.
    pub fn correct_named(&mut self, joints: &[(String, f64)]) -> Result<Example, TeachError> {
        let p = self
            .pending
            .as_ref()
            .ok_or_else(|| TeachError::State("no touch to correct".into()))?;
        let names = self.humanoid.robot.dof_names();
        let mut posture = p.applied.clone();
        for (name, v) in joints {
            let d = names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| TeachError::UnknownJoint(name.clone()))?;
            posture[d] = *v;
        }
        self.correct(posture)
    }
}
