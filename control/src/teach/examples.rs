//! The example set as a file: serde, versioned, validated on load so that a corrupt or foreign file
//! is a clear error rather than a wrong mapping. Writing to disk (atomically) is the CLI's job.

use serde::{Deserialize, Serialize};

use crate::teach::{Example, InterpreterConfig, TeachError, TouchInterpreter};

/// Format version written in every file.
pub const FORMAT_VERSION: u32 = 1;

/// The examples a user taught, with the sensor and joint names they refer to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExampleSet {
    pub version: u32,
    pub robot: String,
    pub sensors: Vec<String>,
    pub joints: Vec<String>,
    pub examples: Vec<Example>,
}

impl ExampleSet {
    /// An empty set for a robot with these sensor and joint names.
    pub fn empty(robot: &str, sensors: Vec<String>, joints: Vec<String>) -> Self {
        Self {
            version: FORMAT_VERSION,
            robot: robot.into(),
            sensors,
            joints,
            examples: Vec::new(),
        }
    }

    /// Check version, names and every example's dimensions and values.
    pub fn validate(&self) -> Result<(), TeachError> {
        if self.version != FORMAT_VERSION {
            return Err(TeachError::Corrupt(format!(
                "version {} is not supported (expected {FORMAT_VERSION})",
                self.version
            )));
        }
        if self.sensors.is_empty() || self.joints.is_empty() {
            return Err(TeachError::Corrupt("no sensor or joint names".into()));
        }
        for (i, e) in self.examples.iter().enumerate() {
            e.check(self.sensors.len(), self.joints.len())
                .map_err(|err| TeachError::Corrupt(format!("example {i}: {err}")))?;
        }
        Ok(())
    }

    /// Check that the set belongs to a robot with these sensors and joints.
    pub fn check_matches(
        &self,
        robot: &str,
        sensors: &[String],
        joints: &[String],
    ) -> Result<(), TeachError> {
        if self.robot != robot || self.sensors != sensors || self.joints != joints {
            return Err(TeachError::Corrupt(format!(
                "taught on robot `{}` with {} sensors and {} joints, not on `{robot}` ({} sensors, {} joints)",
                self.robot,
                self.sensors.len(),
                self.joints.len(),
                sensors.len(),
                joints.len()
            )));
        }
        Ok(())
    }

    /// Parse and validate JSON text.
    pub fn from_json(text: &str) -> Result<Self, TeachError> {
        let set: Self = serde_json::from_str(text).map_err(|e| {
            TeachError::Corrupt(format!("line {} column {}: {e}", e.line(), e.column()))
        })?;
        set.validate()?;
        Ok(set)
    }

    /// Pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("an example set is plain data")
    }

    /// An interpreter holding these examples.
    pub fn interpreter(&self, config: InterpreterConfig) -> Result<TouchInterpreter, TeachError> {
        TouchInterpreter::with_examples(
            self.sensors.len(),
            self.joints.len(),
            config,
            self.examples.clone(),
        )
    }
}
