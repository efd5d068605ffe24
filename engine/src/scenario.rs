//! Scenario files (`scenarios/configs/*.toml`): one complete description of a run, one schema for
//! every subcommand. The world's sections (`[network]`, `[robot]`, `[skin]`, `[world]`, `[run]`)
//! and the apps' sections (`[grasp]`, `[buttons]`, `[teach]`) are all optional; a subcommand says
//! which it needs. Unknown keys are errors.

use std::path::{Path, PathBuf};

use apps::buttons::ButtonsSection;
use apps::grasp::{GraspSection, PosesFile};
use files::{CliError, Source, config};
use serde::{Deserialize, Serialize};

use crate::teach_config::TeachSection;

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
    pub robot: Option<RobotSection>,
    /// Skin patches on the robot's links (none: the robot's built-in or default skin).
    pub skin: Option<body::skin::SkinConfig>,
    /// Objects, humans, touches, table.
    pub world: Option<world::WorldConfig>,
    /// Duration and observation settings of `hexskin run`.
    pub run: Option<RunSection>,
    /// The hug grasp (`hexskin grasp`).
    pub grasp: Option<GraspSection>,
    /// Virtual buttons (`hexskin buttons`).
    pub buttons: Option<ButtonsSection>,
    /// Key poses taught by a simulated person (`hexskin teach-poses`).
    pub teach: Option<TeachSection>,
}

/// `[robot]`: a built-in robot or a URDF file (relative to the scenario file).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    pub builtin: Option<String>,
    pub urdf: Option<PathBuf>,
    /// Folders to look for `package://` meshes in (relative to the scenario file), before
    /// `ROS_PACKAGE_PATH` (`engine::urdf_files`).
    #[serde(default)]
    pub package_path: Vec<PathBuf>,
}

/// `[run]`: how long, and how often to sample the world's ground truth for observers.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSection {
    pub duration_s: f64,
    /// Period of ground-truth world states in the observation stream.
    pub world_state_period_s: f64,
}

impl Default for RunSection {
    fn default() -> Self {
        Self {
            duration_s: 5.0,
            world_state_period_s: 0.02,
        }
    }
}

/// A scenario file together with its text (for error locations).
#[derive(Debug, Clone)]
pub struct Loaded {
    pub file: ScenarioFile,
    pub text: String,
    pub origin: String,
    /// Key poses from a file of their own (`hexskin grasp --poses`): they replace the machine
    /// file's poses of the same names, after `[grasp.overrides]`.
    pub poses_file: Option<PosesFile>,
}

impl Loaded {
    /// The file's text and name, for errors about its fields.
    pub fn source(&self) -> Source<'_> {
        Source::new(&self.text, &self.origin)
    }

    /// An error about `path` (e.g. `network.patches[0].rows`) as `FILE:LINE: path: message`.
    pub fn field_error(&self, path: &str, msg: &str) -> CliError {
        self.source().field_error(path, msg)
    }

    /// Directory that relative paths in the file are relative to.
    pub fn base_dir(&self) -> PathBuf {
        self.source().base_dir()
    }

    /// The same scenario; `bare` drops objects, humans and touches (the world the robot explores
    /// itself in).
    pub fn scenario(&self, bare: bool) -> Loaded {
        let mut l = self.clone();
        if bare && let Some(w) = l.file.world.as_mut() {
            w.objects.clear();
            w.humans.clear();
            w.touches.clear();
        }
        l
    }

    /// The `[grasp]` section, checked.
    pub fn grasp_section(&self) -> Result<&GraspSection, CliError> {
        let g = self
            .file
            .grasp
            .as_ref()
            .ok_or_else(|| CliError::input(format!("{}: no [grasp] section", self.origin)))?;
        apps::grasp::check_grasp_section(self.source(), g)?;
        Ok(g)
    }

    /// The `[buttons]` section, checked.
    pub fn buttons_section(&self) -> Result<&ButtonsSection, CliError> {
        let b = self
            .file
            .buttons
            .as_ref()
            .ok_or_else(|| CliError::input(format!("{}: no [buttons] section", self.origin)))?;
        apps::buttons::validate(self.source(), b)?;
        Ok(b)
    }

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
    Ok(Loaded {
        file,
        text,
        origin,
        poses_file: None,
    })
}
