//! The explored body file (`hexskin explore --save BODY.json`): what the robot learnt about
//! itself, kept so that another run starts from it instead of exploring again — the activity
//! matrix (001 eq. 4), the kinematic tree with its body parts (§4.2.4), the raw sensory-motor map
//! (eq. 12; decoupled with eq. 13 when it is used) and the proximity and force baselines the host
//! learnt in each pose. Everything in it is the robot's own measurement, by cell ID.
//!
//! The format is JSON with a `format` tag and a `version`; a file of another version, of another
//! robot or DoF count, or one whose IDs the skin calibration does not know is a one-line error
//! naming the file. A bare map (the format `explore --save` wrote before this one) is refused with
//! what to do.

use std::collections::BTreeMap;
use std::path::Path;

use files::{CliError, config};
use robot::SkinCalibration;
use selforg::{ActivityMatrix, KinematicTree, SensoryMotorMap};
use serde::{Deserialize, Serialize};

use crate::explore::{Exploration, LearntBody, SUPPRESSION_THRESHOLD};
use crate::host::HostView;

/// The `format` tag of an explored body file.
pub const FORMAT: &str = "hexskin-explored-body";
/// Its version.
pub const VERSION: u32 = 1;

/// One cell's baseline: normalized force ρ_F and proximity ρ_P read at rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    pub force: f64,
    pub proximity: f64,
}

/// The explored body (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExploredBody {
    pub format: String,
    pub version: u32,
    /// The robot's name (its model's).
    pub robot: String,
    pub dof: usize,
    /// The activity matrix, OR-ed over the orientations explored.
    pub activity: ActivityMatrix,
    /// The kinematic tree, or why none came out of the activity matrix.
    pub tree: Result<KinematicTree, String>,
    /// The raw map (eq. 12), absent when the exploration stopped at the structure.
    pub map: Option<SensoryMotorMap>,
    /// Per map tile (pose name), the baselines learnt standing still in it.
    pub tile_baselines: BTreeMap<String, BTreeMap<u16, Baseline>>,
    /// The smallest over every pose.
    pub baseline: BTreeMap<u16, Baseline>,
    /// Calibrated cells that never streamed while exploring.
    pub silent: Vec<u16>,
    /// The robot's time spent exploring (s).
    pub explore_time_s: f64,
}

fn to_baselines(b: &BTreeMap<u16, (f64, f64)>) -> BTreeMap<u16, Baseline> {
    b.iter()
        .map(|(&id, &(force, proximity))| (id, Baseline { force, proximity }))
        .collect()
}

fn from_baselines(b: &BTreeMap<u16, Baseline>) -> BTreeMap<u16, (f64, f64)> {
    b.iter()
        .map(|(&id, b)| (id, (b.force, b.proximity)))
        .collect()
}

impl ExploredBody {
    /// What an exploration of robot `robot` learnt.
    pub fn of(x: &Exploration, robot: &str, dof: usize) -> Self {
        Self {
            format: FORMAT.into(),
            version: VERSION,
            robot: robot.into(),
            dof,
            activity: x.activity.clone(),
            tree: x.tree.clone().map_err(|e| e.to_string()),
            map: x.smm.as_ref().map(|(r, _)| r.map.clone()),
            tile_baselines: x
                .view
                .tile_baseline
                .iter()
                .map(|(k, b)| (k.clone(), to_baselines(b)))
                .collect(),
            baseline: to_baselines(&x.view.baseline),
            silent: x.view.silent.clone(),
            explore_time_s: x.end_s - x.skin.start_s,
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Read an explored body file of robot `robot` with `dof` DoFs.
    pub fn load(path: &Path, robot: &str, dof: usize) -> Result<Self, CliError> {
        let text = config::read_text(path)?;
        let origin = path.display().to_string();
        let value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| CliError::input(format!("{origin}:{}: not JSON: {e}", e.line())))?;
        if value.get("format").is_none() && value.get("tiles").is_some() {
            return Err(CliError::input(format!(
                "{origin}: a bare sensory-motor map, without the activity matrix and baselines \
                 it needs; write the explored body with `hexskin explore --save` again"
            )));
        }
        if value.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
            return Err(CliError::input(format!(
                "{origin}: format: not an explored body file (expected \"{FORMAT}\")"
            )));
        }
        if value.get("version").and_then(|v| v.as_u64()) != Some(u64::from(VERSION)) {
            return Err(CliError::input(format!(
                "{origin}: version: {}, this hexskin reads version {VERSION}",
                value.get("version").unwrap_or(&serde_json::Value::Null)
            )));
        }
        let body: ExploredBody = serde_json::from_str(&text)
            .map_err(|e| CliError::input(format!("{origin}:{}: {e}", e.line())))?;
        if body.robot != robot || body.dof != dof {
            return Err(CliError::input(format!(
                "{origin}: robot: the file is of `{}` ({} DoFs), this robot is `{robot}` ({dof} DoFs)",
                body.robot, body.dof
            )));
        }
        let activity_ok = body.activity.dof_count() == dof;
        let map_ok = body.map.as_ref().is_none_or(|m| m.dof_count == dof);
        if !(activity_ok && map_ok) {
            return Err(CliError::input(format!(
                "{origin}: activity/map: DoF count differs from the file's `dof` ({dof})"
            )));
        }
        Ok(body)
    }

    /// Check the file's cell IDs against the skin calibration: an ID the calibration does not
    /// have means the file is of another skin (or another seed's IDs).
    pub fn check_cells(&self, cal: &SkinCalibration, origin: &str) -> Result<(), CliError> {
        let map_ids = self.map.iter().flat_map(|m| m.cell_ids.iter());
        for &id in self.activity.cell_ids().iter().chain(map_ids) {
            if cal.get(id).is_none() {
                return Err(CliError::input(format!(
                    "{origin}: cell {id} is not in the skin calibration ({}): the file is of \
                     another skin or seed",
                    cal.origin_or_default()
                )));
            }
        }
        Ok(())
    }

    /// What the robot knows from the file, as an exploration would have left it: the map
    /// decoupled (eq. 13) as the controllers use it, a host view with the learnt baselines, the
    /// tree; no time spent.
    pub fn learnt(&self, origin: &str) -> Result<LearntBody, CliError> {
        let raw = self.map.as_ref().ok_or_else(|| {
            CliError::input(format!(
                "{origin}: map: the exploration stopped at the structure (explore --no-smm); \
                 a task needs the sensory-motor map"
            ))
        })?;
        let map = raw
            .decoupled(&self.activity, SUPPRESSION_THRESHOLD)
            .map_err(|e| CliError::input(format!("{origin}: map: {e}")))?;
        let mut view = HostView::default();
        view.baseline = from_baselines(&self.baseline);
        view.tile_baseline = self
            .tile_baselines
            .iter()
            .map(|(k, b)| (k.clone(), from_baselines(b)))
            .collect();
        view.silent = self.silent.clone();
        Ok(LearntBody {
            map,
            view,
            tree: self.tree.clone(),
            explore_time_s: 0.0,
        })
    }

    /// The tree, or the reason there is none, as an error naming the file.
    pub fn tree(&self, origin: &str) -> Result<&KinematicTree, CliError> {
        self.tree
            .as_ref()
            .map_err(|e| CliError::input(format!("{origin}: tree: no tree was explored: {e}")))
    }
}
