//! Touch areas (001 §6.3) by link, by cell ID, by explored body part and by the direction the
//! cells face in a key pose, resolved to cell IDs through the skin calibration, the robot's own
//! kinematic model and the tree it explored — what the robot knows of its skin, never the
//! simulator's mounting.

use control::areas::{AreaKind, AreaSpec, TouchAreas};
use control::trajectory::KeyPoses;
use files::{CliError, Source};
use nalgebra::{Point3, Vector3};
use robot::SkinCalibration;
use selforg::KinematicTree;
use serde::{Deserialize, Serialize};

/// Keep only the cells whose outward normal, with the robot in key pose `pose`, points within
/// `max_angle_deg` of the direction from the cell to `point_m` (base frame of the world).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Facing {
    pub pose: String,
    pub point_m: [f64; 3],
    pub max_angle_deg: f64,
}

/// One touch area of the scenario (001 §6.3): the cells on `links`, optionally only those that
/// face a point ([`Facing`]); resolved to cell IDs once the network has given them out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaConfig {
    pub name: String,
    pub kind: AreaKind,
    /// The cells on these links (by the skin calibration)…
    #[serde(default)]
    pub links: Vec<String>,
    /// …and these cells, by ID (each must be calibrated; `facing` does not filter them)…
    #[serde(default)]
    pub cells: Vec<u16>,
    /// …and every cell of the explored body part (001 §4.2.4: cells that move with the same
    /// DoFs) that holds each of these cells: the robot's own segmentation of its body, no link
    /// names needed. Needs the explored tree.
    #[serde(default)]
    pub body_part_of: Vec<u16>,
    #[serde(default)]
    pub facing: Option<Facing>,
    /// Leave out the cells of these (earlier) areas.
    #[serde(default)]
    pub except: Vec<String>,
}

/// Whether any area names cells by explored body part (and so can be resolved only once the
/// robot has explored its tree).
pub fn need_tree(areas: &[AreaConfig]) -> bool {
    areas.iter().any(|a| !a.body_part_of.is_empty())
}

/// The cells of the explored body parts that hold the cells of `a.body_part_of`.
fn body_part_cells(
    src: Source<'_>,
    at: &str,
    a: &AreaConfig,
    tree: Option<&Result<KinematicTree, String>>,
) -> Result<Vec<u16>, CliError> {
    if a.body_part_of.is_empty() {
        return Ok(Vec::new());
    }
    let field = format!("{at}.body_part_of");
    let tree = match tree {
        None => {
            return Err(src.field_error(
                &field,
                "body parts are known only after exploring; this run has no explored tree",
            ));
        }
        Some(Err(e)) => {
            return Err(src.field_error(&field, &format!("the exploration found no tree: {e}")));
        }
        Some(Ok(t)) => t,
    };
    let mut out = Vec::new();
    for (j, id) in a.body_part_of.iter().enumerate() {
        let part = tree.body_parts.iter().find(|p| p.cells.contains(id));
        let Some(part) = part else {
            return Err(src.field_error(
                &field,
                &format!("body_part_of[{j}]: cell {id} is on no explored body part"),
            ));
        };
        out.extend(&part.cells);
    }
    Ok(out)
}

/// Resolve the areas to cell IDs by the skin calibration (each cell's link and pose in the link
/// as the robot knows them), the robot's own kinematic model and, for `body_part_of`, the tree it
/// explored (`None`: not explored yet). Errors name the file line and the field: an unknown
/// link, an unknown pose, a cell on no body part, an area with no cells, two areas sharing a cell.
pub fn resolve_areas(
    src: Source<'_>,
    prefix: &str,
    areas: &[AreaConfig],
    robot: &body::Robot,
    cal: &SkinCalibration,
    poses: &KeyPoses,
    tree: Option<&Result<KinematicTree, String>>,
) -> Result<TouchAreas, CliError> {
    let mut specs = Vec::new();
    for (i, a) in areas.iter().enumerate() {
        let at = format!("{prefix}[{i}]");
        let parts = body_part_cells(src, &at, a, tree)?;
        let mut links = Vec::new();
        for name in &a.links {
            let li = robot.link_index(name).ok_or_else(|| {
                src.field_error(
                    &format!("{at}.links"),
                    &format!("link \"{name}\" does not exist on robot `{}`", robot.name),
                )
            })?;
            links.push(li);
        }
        let facing = match &a.facing {
            Some(f) => {
                let q = poses
                    .get(&f.pose)
                    .map_err(|e| src.field_error(&format!("{at}.facing.pose"), &e.to_string()))?;
                if !(f.max_angle_deg.is_finite() && f.max_angle_deg > 0.0) {
                    return Err(src.field_error(
                        &format!("{at}.facing.max_angle_deg"),
                        &format!("must be > 0, got {}", f.max_angle_deg),
                    ));
                }
                Some((robot.link_poses(q), f))
            }
            None => None,
        };
        if a.links.is_empty() && a.cells.is_empty() && a.body_part_of.is_empty() {
            return Err(src.field_error(
                &at,
                "an area names `links`, `cells`, `body_part_of` or several",
            ));
        }
        for (j, id) in a.cells.iter().enumerate() {
            if cal.get(*id).is_none() {
                return Err(src.field_error(
                    &format!("{at}.cells"),
                    &format!(
                        "cells[{j}]: cell {id} is not in the skin calibration ({})",
                        cal.origin_or_default()
                    ),
                ));
            }
        }
        let mut chosen = Vec::new();
        for c in cal.cells() {
            if a.cells.contains(&c.id) {
                if !specs
                    .iter()
                    .any(|s: &AreaSpec| a.except.contains(&s.name) && s.cells.contains(&c.id))
                {
                    chosen.push(c.id);
                }
                continue;
            }
            let link = robot.link_index(&c.link);
            let on_link = link.is_some_and(|li| links.contains(&li));
            let Some(link) = link.filter(|_| on_link || parts.contains(&c.id)) else {
                continue;
            };
            if let Some((lp, f)) = &facing {
                let w = lp[link] * c.pose_in_link;
                let n = w.rotation * Vector3::z();
                let to = Point3::from(f.point_m) - Point3::from(w.translation.vector);
                let cos = n.dot(&to) / to.norm().max(1e-9);
                if cos < f.max_angle_deg.to_radians().cos() {
                    continue;
                }
            }
            if specs
                .iter()
                .any(|s: &AreaSpec| a.except.contains(&s.name) && s.cells.contains(&c.id))
            {
                continue;
            }
            chosen.push(c.id);
        }
        for (j, e) in a.except.iter().enumerate() {
            if !specs.iter().any(|s: &AreaSpec| &s.name == e) {
                return Err(src.field_error(
                    &format!("{at}.except"),
                    &format!("except[{j}]: \"{e}\" is not an area defined before this one"),
                ));
            }
        }
        if chosen.is_empty() {
            return Err(src.field_error(&at, &format!("touch area \"{}\" names no cells", a.name)));
        }
        specs.push(AreaSpec {
            name: a.name.clone(),
            kind: a.kind,
            cells: chosen,
        });
    }
    TouchAreas::new(specs, cal.cells().iter().map(|c| c.id)).map_err(|e| {
        let culprit = match &e {
            control::areas::AreaError::Overlap { second, .. }
            | control::areas::AreaError::DuplicateName { name: second } => {
                areas.iter().position(|a| &a.name == second)
            }
            control::areas::AreaError::Empty { name } => areas.iter().position(|a| &a.name == name),
        };
        match culprit {
            Some(i) => src.field_error(&format!("{prefix}[{i}]"), &e.to_string()),
            None => src.field_error(prefix, &e.to_string()),
        }
    })
}

/// Touch areas to resolve once the robot has explored its tree (some name cells by body part):
/// the file's text for its error lines, and what [`resolve_areas`] needs besides the tree.
#[derive(Debug, Clone)]
pub struct AreaPlan {
    pub text: String,
    pub origin: String,
    pub prefix: String,
    pub configs: Vec<AreaConfig>,
    pub robot: body::Robot,
    pub poses: KeyPoses,
}

impl AreaPlan {
    pub fn resolve(
        &self,
        cal: &SkinCalibration,
        tree: Option<&Result<KinematicTree, String>>,
    ) -> Result<TouchAreas, CliError> {
        let src = Source::new(&self.text, &self.origin);
        let (robot, poses) = (&self.robot, &self.poses);
        resolve_areas(src, &self.prefix, &self.configs, robot, cal, poses, tree)
    }
}

/// A task's touch areas: resolved before it starts, or after exploring.
#[derive(Debug, Clone)]
pub enum Areas {
    Resolved(TouchAreas),
    AfterExploring(Box<AreaPlan>),
}
