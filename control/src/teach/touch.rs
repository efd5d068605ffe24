//! What the interpreter sees: the touch vector T (push duration per face sensor) and the context —
//! joint angles P, torso orientation O, centre-of-gravity velocity V (004 §II; 003 §2.1) — and
//! what it learns from: examples (T, P, O, V) → M, the intended joint modification.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::teach::TeachError;

/// Push duration of every sensor, in milliseconds (0 = not pushed). 004 §II: "the value of each
/// element represents the duration that each of the tactile sensors … were pushed".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TouchVector {
    push_ms: Vec<f64>,
}

impl TouchVector {
    /// A touch from one duration per sensor; every duration must be finite and non-negative.
    pub fn new(push_ms: Vec<f64>) -> Result<Self, TeachError> {
        if let Some(s) = push_ms.iter().position(|d| !(d.is_finite() && *d >= 0.0)) {
            return Err(TeachError::Value(format!(
                "push duration of sensor {s} is {} ms (must be finite and ≥ 0)",
                push_ms[s]
            )));
        }
        Ok(Self { push_ms })
    }

    /// No sensor pushed.
    pub fn zeros(n_sensors: usize) -> Self {
        Self {
            push_ms: vec![0.0; n_sensors],
        }
    }

    /// A touch from `(sensor name, push ms)` pairs; names are looked up in `sensor_names`.
    pub fn from_named(
        sensor_names: &[String],
        pushes: &[(String, f64)],
    ) -> Result<Self, TeachError> {
        let mut push_ms = vec![0.0; sensor_names.len()];
        for (name, ms) in pushes {
            let s = sensor_names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| TeachError::UnknownSensor(name.clone()))?;
            push_ms[s] += ms;
        }
        Self::new(push_ms)
    }

    /// Number of sensors.
    pub fn len(&self) -> usize {
        self.push_ms.len()
    }

    pub fn is_empty(&self) -> bool {
        self.push_ms.is_empty()
    }

    /// Push duration of sensor `s` (ms).
    pub fn get(&self, s: usize) -> f64 {
        self.push_ms[s]
    }

    /// Set the push duration of sensor `s` (ms); negative or non-finite values are refused.
    pub fn set(&mut self, s: usize, ms: f64) -> Result<(), TeachError> {
        if !(ms.is_finite() && ms >= 0.0) || s >= self.push_ms.len() {
            return Err(TeachError::Value(format!(
                "cannot push sensor {s} for {ms} ms"
            )));
        }
        self.push_ms[s] = ms;
        Ok(())
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.push_ms
    }

    /// Indices of the pushed sensors (duration > 0), ascending.
    pub fn pushed(&self) -> Vec<usize> {
        (0..self.push_ms.len())
            .filter(|&s| self.push_ms[s] > 0.0)
            .collect()
    }
}

/// The context of a touch (004 §II): posture P, torso orientation O (roll, pitch, yaw) and the
/// velocity V of the centre of gravity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Context {
    pub joints_rad: Vec<f64>,
    pub orientation_rad: Vector3<f64>,
    pub cog_velocity_m_s: Vector3<f64>,
}

impl Context {
    /// A context with a posture only (upright, CoG at rest).
    pub fn posture(joints_rad: Vec<f64>) -> Self {
        Self {
            joints_rad,
            orientation_rad: Vector3::zeros(),
            cog_velocity_m_s: Vector3::zeros(),
        }
    }

    pub(crate) fn check(&self, n_joints: usize) -> Result<(), TeachError> {
        if self.joints_rad.len() != n_joints {
            return Err(TeachError::Dimension {
                what: "context joint angles".into(),
                expected: n_joints,
                got: self.joints_rad.len(),
            });
        }
        let all = self
            .joints_rad
            .iter()
            .chain(self.orientation_rad.iter())
            .chain(self.cog_velocity_m_s.iter());
        if all.clone().any(|v| !v.is_finite()) {
            return Err(TeachError::Value(
                "context has a value that is not finite".into(),
            ));
        }
        Ok(())
    }
}

/// One example (x_i, m_i) of 004 §II: a touch, its context, and the joint modification the user
/// meant, set by hand when the robot's guess was wrong (003 §2.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Example {
    pub touch: TouchVector,
    pub context: Context,
    pub modification_rad: Vec<f64>,
    /// Which motion was being taught (e.g. `"walk"`), to split data sets as in 003 Table 1.
    #[serde(default)]
    pub label: String,
}

impl Example {
    /// Check the dimensions and values against a robot with `n_sensors` and `n_joints`.
    pub fn check(&self, n_sensors: usize, n_joints: usize) -> Result<(), TeachError> {
        if self.touch.len() != n_sensors {
            return Err(TeachError::Dimension {
                what: "touch vector".into(),
                expected: n_sensors,
                got: self.touch.len(),
            });
        }
        TouchVector::new(self.touch.as_slice().to_vec())?;
        if self.touch.pushed().is_empty() {
            return Err(TeachError::Value("example has no pushed sensor".into()));
        }
        self.context.check(n_joints)?;
        if self.modification_rad.len() != n_joints {
            return Err(TeachError::Dimension {
                what: "joint modification".into(),
                expected: n_joints,
                got: self.modification_rad.len(),
            });
        }
        if self.modification_rad.iter().any(|v| !v.is_finite()) {
            return Err(TeachError::Value(
                "joint modification has a value that is not finite".into(),
            ));
        }
        Ok(())
    }
}
