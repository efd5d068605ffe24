//! The sensory-motor map (001 §4.3.3, eq. 13): one tile per explored pose, each a U × D matrix
//! of normal-direction weights w^z_{u,d,p} plus the pose it was explored in.
//!
//! Recall picks the tile whose pose is nearest (quadratic distance). Decoupling multiplies every
//! tile element-wise with the activity matrix (W_p,new = AM ∘ W_p, eq. 13), cuts cells whose
//! reaction vector w_u,p is shorter than a suppression threshold and normalizes the others to
//! unit length. The map is saved and loaded as versioned JSON text, validated on load.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::activity::ActivityMatrix;

/// Version of the saved map format.
pub const SMM_FORMAT_VERSION: u32 = 1;

/// Errors of the sensory-motor map; on load they say what in the text is wrong.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SmmError {
    /// The text is not a map (JSON syntax or a field missing / unknown / mistyped).
    #[error("sensory-motor map: cannot parse: {0}")]
    Parse(String),
    /// Saved by an unknown format version.
    #[error("sensory-motor map: format version {found} is not supported (expected {expected})")]
    Version { found: u32, expected: u32 },
    /// The map has no DoF.
    #[error("sensory-motor map: dof_count is 0")]
    NoDofs,
    /// The map has no tile.
    #[error("sensory-motor map: no tile")]
    NoTiles,
    /// Cell IDs not strictly ascending (a duplicate or unsorted list).
    #[error(
        "sensory-motor map: cell_ids must be strictly ascending, cell {cell_id} breaks the order"
    )]
    CellOrder { cell_id: u16 },
    /// Two tiles with the same name.
    #[error("sensory-motor map: two tiles are named '{name}'")]
    DuplicateTile { name: String },
    /// A tile whose matrix or pose has the wrong size.
    #[error("sensory-motor map: tile '{tile}': {what}")]
    Shape { tile: String, what: String },
    /// A weight or pose value is NaN or infinite, or a weight lies outside [−1, 1].
    #[error("sensory-motor map: tile '{tile}': {what} = {value} is not a finite value in range")]
    BadValue {
        tile: String,
        what: String,
        value: f64,
    },
    /// The activity matrix used for decoupling has another DoF count.
    #[error("sensory-motor map: activity matrix has {found} DoFs, the map has {expected}")]
    DofCountMismatch { found: usize, expected: usize },
    /// A pose for recall has the wrong length or is not finite.
    #[error("sensory-motor map: recall pose has {found} finite values, expected {expected}")]
    RecallPose { found: usize, expected: usize },
    /// A suppression threshold that is negative or not finite.
    #[error("sensory-motor map: suppression threshold {0} must be finite and >= 0")]
    BadThreshold(f64),
}

/// Agreement of a map with a ground truth, see [`SensoryMotorMap::score`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmmScores {
    /// Number of compared entries.
    pub entries: usize,
    /// Fraction of compared entries with the true sign (a zero weight counts as wrong).
    pub sign_agreement: f64,
    /// Mean |w − w_true| over the compared entries.
    pub mean_abs_error: f64,
}

/// Processing stage of a map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "stage", deny_unknown_fields)]
pub enum MapStage {
    /// Weights as measured (eq. 12).
    Raw,
    /// After AM ∘ W (eq. 13), suppression of short reaction vectors and normalization.
    Decoupled { suppression_threshold: f64 },
}

/// One tile: the weights explored in one pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tile {
    /// Pose name (e.g. "home", "open", "closed", "pulled").
    pub name: String,
    /// Joint positions the tile was explored in (rad), one per DoF.
    pub pose_rad: Vec<f64>,
    /// Weights w^z_{u,d,p}: one row per cell (in the map's `cell_ids` order), one entry per DoF.
    pub weights: Vec<Vec<f64>>,
}

/// The sensory-motor map: tiles over a common set of cells and DoFs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensoryMotorMap {
    /// Format version, [`SMM_FORMAT_VERSION`].
    pub version: u32,
    /// Number of DoFs D.
    pub dof_count: usize,
    /// Cell IDs of the rows, strictly ascending.
    pub cell_ids: Vec<u16>,
    pub stage: MapStage,
    pub tiles: Vec<Tile>,
}

impl SensoryMotorMap {
    /// A raw map from tiles; validated.
    pub fn new(dof_count: usize, cell_ids: Vec<u16>, tiles: Vec<Tile>) -> Result<Self, SmmError> {
        let map = Self {
            version: SMM_FORMAT_VERSION,
            dof_count,
            cell_ids,
            stage: MapStage::Raw,
            tiles,
        };
        map.validate()?;
        Ok(map)
    }

    /// Check every invariant of the format.
    pub fn validate(&self) -> Result<(), SmmError> {
        if self.version != SMM_FORMAT_VERSION {
            return Err(SmmError::Version {
                found: self.version,
                expected: SMM_FORMAT_VERSION,
            });
        }
        if self.dof_count == 0 {
            return Err(SmmError::NoDofs);
        }
        if self.tiles.is_empty() {
            return Err(SmmError::NoTiles);
        }
        if let Some(w) = self.cell_ids.windows(2).find(|w| w[0] >= w[1]) {
            return Err(SmmError::CellOrder { cell_id: w[1] });
        }
        if let MapStage::Decoupled {
            suppression_threshold,
        } = self.stage
            && !(suppression_threshold.is_finite() && suppression_threshold >= 0.0)
        {
            return Err(SmmError::BadThreshold(suppression_threshold));
        }
        for (i, tile) in self.tiles.iter().enumerate() {
            if self.tiles[..i].iter().any(|t| t.name == tile.name) {
                return Err(SmmError::DuplicateTile {
                    name: tile.name.clone(),
                });
            }
            let shape = |what: String| SmmError::Shape {
                tile: tile.name.clone(),
                what,
            };
            if tile.pose_rad.len() != self.dof_count {
                return Err(shape(format!(
                    "pose has {} values, expected {}",
                    tile.pose_rad.len(),
                    self.dof_count
                )));
            }
            if let Some((d, &v)) = tile
                .pose_rad
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite())
            {
                return Err(SmmError::BadValue {
                    tile: tile.name.clone(),
                    what: format!("pose of DoF {d}"),
                    value: v,
                });
            }
            if tile.weights.len() != self.cell_ids.len() {
                return Err(shape(format!(
                    "{} weight rows, expected {} (one per cell)",
                    tile.weights.len(),
                    self.cell_ids.len()
                )));
            }
            for (row, &cell_id) in tile.weights.iter().zip(&self.cell_ids) {
                if row.len() != self.dof_count {
                    return Err(shape(format!(
                        "row of cell {cell_id} has {} weights, expected {}",
                        row.len(),
                        self.dof_count
                    )));
                }
                if let Some((d, &v)) = row
                    .iter()
                    .enumerate()
                    .find(|(_, v)| !(v.is_finite() && v.abs() <= 1.0 + 1e-9))
                {
                    return Err(SmmError::BadValue {
                        tile: tile.name.clone(),
                        what: format!("weight of cell {cell_id}, DoF {d}"),
                        value: v,
                    });
                }
            }
        }
        Ok(())
    }

    /// Row index of a cell.
    pub fn row_of(&self, cell_id: u16) -> Option<usize> {
        self.cell_ids.binary_search(&cell_id).ok()
    }

    /// The tile with this name.
    pub fn tile(&self, name: &str) -> Option<&Tile> {
        self.tiles.iter().find(|t| t.name == name)
    }

    /// The tile explored nearest to `pose_rad` (quadratic distance, 001 §4.3.3); ties go to the
    /// earlier tile.
    pub fn nearest_tile(&self, pose_rad: &[f64]) -> Result<&Tile, SmmError> {
        if pose_rad.len() != self.dof_count || !pose_rad.iter().all(|v| v.is_finite()) {
            return Err(SmmError::RecallPose {
                found: pose_rad.iter().filter(|v| v.is_finite()).count(),
                expected: self.dof_count,
            });
        }
        let distance = |t: &Tile| -> f64 {
            t.pose_rad
                .iter()
                .zip(pose_rad)
                .map(|(a, b)| (a - b) * (a - b))
                .sum()
        };
        let mut best = &self.tiles[0];
        let mut best_d = distance(best);
        for t in &self.tiles[1..] {
            let d = distance(t);
            if d < best_d {
                best = t;
                best_d = d;
            }
        }
        Ok(best)
    }

    /// Reaction vector w_u,p of a cell in the tile nearest to `pose_rad` (one weight per DoF),
    /// the factor of eq. 14. `None` for a cell not in the map.
    pub fn reaction_vector(
        &self,
        pose_rad: &[f64],
        cell_id: u16,
    ) -> Result<Option<&[f64]>, SmmError> {
        let tile = self.nearest_tile(pose_rad)?;
        Ok(self.row_of(cell_id).map(|i| tile.weights[i].as_slice()))
    }

    /// Decoupled map (eq. 13): W_p,new = AM ∘ W_p for every tile; then every cell's reaction
    /// vector shorter than `suppression_threshold` (Euclidean norm) is cut to zero and the others
    /// are normalized to unit length. Cells absent from the activity matrix have no known
    /// activity and are cut.
    pub fn decoupled(
        &self,
        activity: &ActivityMatrix,
        suppression_threshold: f64,
    ) -> Result<SensoryMotorMap, SmmError> {
        if activity.dof_count() != self.dof_count {
            return Err(SmmError::DofCountMismatch {
                found: activity.dof_count(),
                expected: self.dof_count,
            });
        }
        if !(suppression_threshold.is_finite() && suppression_threshold >= 0.0) {
            return Err(SmmError::BadThreshold(suppression_threshold));
        }
        let mut out = self.clone();
        out.stage = MapStage::Decoupled {
            suppression_threshold,
        };
        for tile in &mut out.tiles {
            for (row, &cell_id) in tile.weights.iter_mut().zip(&self.cell_ids) {
                match activity.row_by_cell(cell_id) {
                    Some(active) => {
                        for (w, &a) in row.iter_mut().zip(active) {
                            if !a {
                                *w = 0.0;
                            }
                        }
                    }
                    None => row.iter_mut().for_each(|w| *w = 0.0),
                }
                let norm = row.iter().map(|w| w * w).sum::<f64>().sqrt();
                if norm < suppression_threshold || norm == 0.0 {
                    row.iter_mut().for_each(|w| *w = 0.0);
                } else {
                    row.iter_mut().for_each(|w| *w /= norm);
                }
            }
        }
        Ok(out)
    }

    /// Compare the weights with a ground truth, one `truth[tile][row][dof]` matrix per tile (rows
    /// in `cell_ids` order), over the entries whose true magnitude exceeds `min_true_magnitude`.
    ///
    /// The truth that matches eq. 10–12 with the eq. 11 sign convention is
    /// w = −J_z / (|J_x| + |J_y| + |J_z|), J = ∂(cell position)/∂q_d in the cell frame (z = normal):
    /// the tangential acceleration J·α is what the pattern makes the accelerometer see.
    pub fn score(
        &self,
        truth: &[Vec<Vec<f64>>],
        min_true_magnitude: f64,
    ) -> Result<SmmScores, SmmError> {
        if truth.len() != self.tiles.len() {
            return Err(SmmError::Shape {
                tile: String::from("(truth)"),
                what: format!("{} truth tiles, expected {}", truth.len(), self.tiles.len()),
            });
        }
        let (mut entries, mut agree, mut abs_error) = (0usize, 0usize, 0.0);
        for (tile, truth) in self.tiles.iter().zip(truth) {
            if truth.len() != tile.weights.len() || truth.iter().any(|r| r.len() != self.dof_count)
            {
                return Err(SmmError::Shape {
                    tile: tile.name.clone(),
                    what: String::from("truth matrix does not match the tile's cells × DoFs"),
                });
            }
            for (row, truth_row) in tile.weights.iter().zip(truth) {
                for (&w, &t) in row.iter().zip(truth_row) {
                    if t.abs() > min_true_magnitude {
                        entries += 1;
                        agree += usize::from(w.signum() == t.signum() && w != 0.0);
                        abs_error += (w - t).abs();
                    }
                }
            }
        }
        Ok(SmmScores {
            entries,
            sign_agreement: if entries > 0 {
                agree as f64 / entries as f64
            } else {
                0.0
            },
            mean_abs_error: if entries > 0 {
                abs_error / entries as f64
            } else {
                0.0
            },
        })
    }

    /// The map as pretty JSON text (the file I/O is the caller's).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Parse and validate a map saved with [`SensoryMotorMap::to_json`].
    pub fn from_json(text: &str) -> Result<Self, SmmError> {
        let map: SensoryMotorMap =
            serde_json::from_str(text).map_err(|e| SmmError::Parse(e.to_string()))?;
        map.validate()?;
        Ok(map)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_map() -> SensoryMotorMap {
        SensoryMotorMap::new(
            2,
            vec![3, 8, 11],
            vec![
                Tile {
                    name: "home".into(),
                    pose_rad: vec![0.0, 0.0],
                    weights: vec![vec![0.3, -0.2], vec![0.9, 0.05], vec![-0.6, 0.6]],
                },
                Tile {
                    name: "open".into(),
                    pose_rad: vec![1.0, 0.5],
                    weights: vec![vec![0.1, 0.1], vec![-0.4, 0.3], vec![0.0, -1.0]],
                },
            ],
        )
        .unwrap()
    }

    #[test]
    fn nearest_tile_is_recalled() {
        let m = sample_map();
        assert_eq!(m.nearest_tile(&[0.2, 0.1]).unwrap().name, "home");
        assert_eq!(m.nearest_tile(&[0.8, 0.2]).unwrap().name, "open");
        assert_eq!(
            m.reaction_vector(&[0.9, 0.6], 11).unwrap(),
            Some(&[0.0, -1.0][..])
        );
        assert_eq!(m.reaction_vector(&[0.9, 0.6], 12).unwrap(), None);
        assert!(matches!(
            m.nearest_tile(&[0.0]),
            Err(SmmError::RecallPose { .. })
        ));
    }

    #[test]
    fn decoupling_masks_cuts_and_normalizes() {
        let m = sample_map();
        // cell 3 is on the static part, cell 8 moves with DoF 0 only, cell 11 with both.
        let am = ActivityMatrix::from_strings(2, &[(3, "00"), (8, "10"), (11, "11")]).unwrap();
        let d = m.decoupled(&am, 0.2).unwrap();
        let home = d.tile("home").unwrap();
        assert_eq!(home.weights[0], vec![0.0, 0.0]);
        assert_eq!(home.weights[1], vec![1.0, 0.0]);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((home.weights[2][0] + s).abs() < 1e-12 && (home.weights[2][1] - s).abs() < 1e-12);
        let open = d.tile("open").unwrap();
        assert_eq!(open.weights[1], vec![-1.0, 0.0]);
        // A threshold above every row cuts everything.
        let all_cut = m.decoupled(&am, 1.5).unwrap();
        assert!(
            all_cut
                .tiles
                .iter()
                .all(|t| t.weights.iter().flatten().all(|w| *w == 0.0))
        );
        let wrong = ActivityMatrix::from_strings(1, &[(3, "0")]).unwrap();
        assert!(matches!(
            m.decoupled(&wrong, 0.2),
            Err(SmmError::DofCountMismatch { .. })
        ));
    }

    #[test]
    fn scores_count_signs_and_errors_above_the_magnitude() {
        let m = sample_map();
        let mut truth: Vec<Vec<Vec<f64>>> = m.tiles.iter().map(|t| t.weights.clone()).collect();
        let s = m.score(&truth, 0.2).unwrap();
        // home: 0.3, −0.2 (not > 0.2), 0.9, −0.6, 0.6; open: −0.4, 0.3, −1.0.
        assert_eq!(s.entries, 7);
        assert_eq!(s.sign_agreement, 1.0);
        assert_eq!(s.mean_abs_error, 0.0);
        truth[0][1][0] = -0.9;
        let s = m.score(&truth, 0.2).unwrap();
        assert!((s.sign_agreement - 6.0 / 7.0).abs() < 1e-12);
        assert!((s.mean_abs_error - 1.8 / 7.0).abs() < 1e-12);
        assert!(matches!(
            m.score(&truth[..1], 0.2),
            Err(SmmError::Shape { .. })
        ));
    }

    #[test]
    fn json_round_trip_and_corrupt_maps() {
        let m = sample_map();
        let text = m.to_json();
        assert_eq!(SensoryMotorMap::from_json(&text).unwrap(), m);
        let e = SensoryMotorMap::from_json(&text.replace("\"version\": 1", "\"version\": 7"))
            .unwrap_err();
        assert_eq!(
            e,
            SmmError::Version {
                found: 7,
                expected: 1
            }
        );
        let e = SensoryMotorMap::from_json(&text[..text.len() / 2]).unwrap_err();
        assert!(matches!(e, SmmError::Parse(_)), "{e}");
        let mut bad = m.clone();
        bad.tiles[1].weights[2][1] = 1.5;
        let e = SensoryMotorMap::from_json(&bad.to_json()).unwrap_err();
        assert!(e.to_string().contains("cell 11, DoF 1"), "{e}");
        let mut bad = m.clone();
        bad.tiles[0].weights.pop();
        assert!(matches!(
            SensoryMotorMap::from_json(&bad.to_json()),
            Err(SmmError::Shape { .. })
        ));
        let mut bad = m.clone();
        bad.cell_ids = vec![3, 3, 11];
        assert_eq!(
            SensoryMotorMap::from_json(&bad.to_json()).unwrap_err(),
            SmmError::CellOrder { cell_id: 3 }
        );
        let mut bad = m.clone();
        bad.tiles[1].name = "home".into();
        assert!(matches!(
            bad.validate(),
            Err(SmmError::DuplicateTile { .. })
        ));
        let mut bad = m;
        bad.tiles[0].pose_rad[1] = f64::NAN;
        assert!(matches!(bad.validate(), Err(SmmError::BadValue { .. })));
    }
}
