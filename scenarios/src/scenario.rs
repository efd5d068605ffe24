//! Scenario files (`scenarios/configs/*.toml`): one complete description of a run. Sections are
//! optional where a subcommand does not need them; unknown keys are errors.

use std::path::Path;

use serde::Deserialize;

use crate::{CliError, config, locate};

/// A scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// A short name of the scenario.
    pub name: Option<String>,
    /// What the scenario shows.
    pub description: Option<String>,
    /// The skin's cell network (patches for a bare network; link, stream and faults for a robot).
    pub network: Option<network::NetworkConfig>,
    /// The robot (built-in or URDF).
    pub robot: Option<crate::cosim::RobotSection>,
    /// Skin patches on the robot's links (none: the robot's built-in or default skin).
    pub skin: Option<body::skin::SkinConfig>,
    /// Objects, humans, touches, table.
    pub world: Option<world::WorldConfig>,
    /// Duration and observation settings of `hexskin run`.
    pub run: Option<crate::cosim::RunSection>,
}

/// A scenario file together with its text (for error locations).
pub struct Loaded {
    pub file: ScenarioFile,
    pub text: String,
    pub origin: String,
}

impl Loaded {
    /// An error about `path` (e.g. `network.patches[0].rows`) as `FILE:LINE: path: message`.
    pub fn field_error(&self, path: &str, msg: &str) -> CliError {
        match locate::line_of(&self.text, path) {
            Some(line) => CliError::input(format!("{}:{line}: {path}: {msg}", self.origin)),
            None => CliError::input(format!("{}: {path}: {msg}", self.origin)),
        }
    }
}

impl Loaded {
    /// An error from the body crate, with the line of the first name it quotes (`…`) when found.
    pub fn body_error(&self, e: &body::BodyError) -> CliError {
        let msg = e.to_string();
        let quoted = msg.split('`').nth(1).filter(|q| !q.is_empty());
        let line = quoted.and_then(|q| {
            self.text
                .lines()
                .position(|l| l.contains(&format!("\"{q}\"")))
                .map(|i| i + 1)
        });
        match line {
            Some(l) => CliError::input(format!("{}:{l}: {msg}", self.origin)),
            None => CliError::input(format!("{}: {msg}", self.origin)),
        }
    }
}

/// Read and parse a scenario file.
pub fn load(path: &Path) -> Result<Loaded, CliError> {
    let text = config::read_text(path)?;
    let origin = path.display().to_string();
    let file = config::parse_toml::<ScenarioFile>(&text, &origin)?;
    Ok(Loaded { file, text, origin })
}
