//! Touch areas (001 §6.3, Figure 14): pat, contact areas (CA, the arms), chest, and the
//! non-contact areas (NCA) that get every remaining cell, including the wrist cover.
//!
//! Areas are sets of cell IDs; the scenario layer maps links and regions to IDs. Every area
//! kind receives its own reaction parameters from the grasp states ([`AreaDirectives`]).

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::reaction::{CellGains, ReactionController, ReactionError};

/// Name of the implicit NCA holding every cell no area names.
pub const REMAINING_AREA: &str = "remaining";

/// The kind of a touch area (001 §6.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AreaKind {
    /// Launch / emergency / release button (e.g. the shoulder).
    Pat,
    /// Contact area CA: the arms' surfaces that contact and hold the object.
    Contact,
    /// The chest: third contact point, a close contact completes the grasp.
    Chest,
    /// Non-contact area NCA: contacts avoided; a force here cancels the grasp.
    NonContact,
}

impl AreaKind {
    pub const ALL: [AreaKind; 4] = [
        AreaKind::Pat,
        AreaKind::Contact,
        AreaKind::Chest,
        AreaKind::NonContact,
    ];

    pub fn name(self) -> &'static str {
        match self {
            AreaKind::Pat => "pat",
            AreaKind::Contact => "contact",
            AreaKind::Chest => "chest",
            AreaKind::NonContact => "non_contact",
        }
    }
}

/// One configured area.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaSpec {
    pub name: String,
    pub kind: AreaKind,
    pub cells: Vec<u16>,
}

/// Errors building touch areas.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum AreaError {
    #[error("touch area \"{name}\" names no cells")]
    Empty { name: String },
    #[error("cell {cell_id} is in both touch areas \"{first}\" and \"{second}\"")]
    Overlap {
        cell_id: u16,
        first: String,
        second: String,
    },
    #[error("touch area name \"{name}\" is used twice")]
    DuplicateName { name: String },
}

/// The partition of the skin into touch areas.
#[derive(Debug, Clone, PartialEq)]
pub struct TouchAreas {
    areas: Vec<AreaSpec>,
    by_cell: BTreeMap<u16, usize>,
}

impl TouchAreas {
    /// Areas from `specs`; every cell of `all_cells` that no spec names goes to an implicit
    /// NCA named [`REMAINING_AREA`] (001 §6.3: "remaining sensor cells are automatically
    /// allocated to the non-contact areas"). Errors: an area with no cells, a cell in two areas,
    /// a name used twice.
    pub fn new(
        specs: Vec<AreaSpec>,
        all_cells: impl IntoIterator<Item = u16>,
    ) -> Result<Self, AreaError> {
        let mut by_cell = BTreeMap::new();
        for (i, spec) in specs.iter().enumerate() {
            if spec.cells.is_empty() {
                return Err(AreaError::Empty {
                    name: spec.name.clone(),
                });
            }
            if spec.name == REMAINING_AREA || specs[..i].iter().any(|s| s.name == spec.name) {
                return Err(AreaError::DuplicateName {
                    name: spec.name.clone(),
                });
            }
            for &c in &spec.cells {
                if let Some(&j) = by_cell.get(&c) {
                    let first: &AreaSpec = &specs[j];
                    return Err(AreaError::Overlap {
                        cell_id: c,
                        first: first.name.clone(),
                        second: spec.name.clone(),
                    });
                }
                by_cell.insert(c, i);
            }
        }
        let mut areas = specs;
        let remaining: BTreeSet<u16> = all_cells
            .into_iter()
            .filter(|c| !by_cell.contains_key(c))
            .collect();
        if !remaining.is_empty() {
            let i = areas.len();
            for &c in &remaining {
                by_cell.insert(c, i);
            }
            areas.push(AreaSpec {
                name: REMAINING_AREA.into(),
                kind: AreaKind::NonContact,
                cells: remaining.into_iter().collect(),
            });
        }
        Ok(Self { areas, by_cell })
    }

    /// All areas, the implicit remaining NCA last.
    pub fn areas(&self) -> &[AreaSpec] {
        &self.areas
    }

    /// The area a cell belongs to; `None` for a cell unknown at construction.
    pub fn area_of(&self, cell_id: u16) -> Option<&AreaSpec> {
        self.by_cell.get(&cell_id).map(|&i| &self.areas[i])
    }

    /// The kind of a cell's area; a cell no area knows counts as NCA.
    pub fn kind_of(&self, cell_id: u16) -> AreaKind {
        self.area_of(cell_id)
            .map_or(AreaKind::NonContact, |a| a.kind)
    }

    /// Every known cell of a kind, ascending.
    pub fn cells_of(&self, kind: AreaKind) -> Vec<u16> {
        self.by_cell
            .iter()
            .filter(|&(_, &i)| self.areas[i].kind == kind)
            .map(|(&c, _)| c)
            .collect()
    }

    /// Every known cell, ascending.
    pub fn cells(&self) -> impl Iterator<Item = u16> + '_ {
        self.by_cell.keys().copied()
    }
}

/// Reaction parameters per area kind: the "area specific control directives" a grasp state
/// sends as its entry action (001 §6.4, Table 4 columns N and C).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaDirectives {
    pub pat: CellGains,
    pub contact: CellGains,
    pub chest: CellGains,
    pub non_contact: CellGains,
}

impl AreaDirectives {
    /// The same gains everywhere (Table 4 rows without an N/C split).
    pub const fn uniform(g: CellGains) -> Self {
        Self {
            pat: g,
            contact: g,
            chest: g,
            non_contact: g,
        }
    }

    /// Table 4 rows split into N (NCA; also the pat area) and C (CA; also the chest, the third
    /// contact surface).
    pub const fn split(nca: CellGains, ca: CellGains) -> Self {
        Self {
            pat: nca,
            contact: ca,
            chest: ca,
            non_contact: nca,
        }
    }

    pub fn of(&self, kind: AreaKind) -> CellGains {
        match kind {
            AreaKind::Pat => self.pat,
            AreaKind::Contact => self.contact,
            AreaKind::Chest => self.chest,
            AreaKind::NonContact => self.non_contact,
        }
    }

    /// Finite thresholds and gains.
    pub fn validate(&self) -> Result<(), ReactionError> {
        for k in AreaKind::ALL {
            self.of(k).validate(k.name())?;
        }
        Ok(())
    }

    /// Send the directives to the reaction controllers: every cell gets its area's gains,
    /// cells no area knows get the NCA gains.
    pub fn apply(&self, areas: &TouchAreas, controller: &mut ReactionController) {
        controller.set_all(self.non_contact);
        for area in areas.areas() {
            controller.set_cells(area.cells.iter().copied(), self.of(area.kind));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(name: &str, kind: AreaKind, cells: &[u16]) -> AreaSpec {
        AreaSpec {
            name: name.into(),
            kind,
            cells: cells.to_vec(),
        }
    }

    #[test]
    fn remaining_cells_become_nca() {
        let a = TouchAreas::new(
            vec![
                spec("shoulder", AreaKind::Pat, &[1]),
                spec("left_arm", AreaKind::Contact, &[2, 3]),
                spec("wrist", AreaKind::NonContact, &[4]),
            ],
            1..=6,
        )
        .unwrap();
        assert_eq!(a.kind_of(1), AreaKind::Pat);
        assert_eq!(a.kind_of(3), AreaKind::Contact);
        assert_eq!(a.area_of(4).unwrap().name, "wrist");
        assert_eq!(a.area_of(6).unwrap().name, REMAINING_AREA);
        assert_eq!(a.cells_of(AreaKind::NonContact), vec![4, 5, 6]);
        assert_eq!(a.kind_of(200), AreaKind::NonContact);
    }

    #[test]
    fn empty_overlapping_and_duplicate_areas_are_errors() {
        let e = TouchAreas::new(vec![spec("chest", AreaKind::Chest, &[])], 0..3).unwrap_err();
        assert_eq!(e.to_string(), "touch area \"chest\" names no cells");
        let e = TouchAreas::new(
            vec![
                spec("l", AreaKind::Contact, &[1, 2]),
                spec("r", AreaKind::Contact, &[2]),
            ],
            0..3,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "cell 2 is in both touch areas \"l\" and \"r\""
        );
        let e = TouchAreas::new(
            vec![
                spec("l", AreaKind::Contact, &[1]),
                spec("l", AreaKind::Contact, &[2]),
            ],
            0..3,
        )
        .unwrap_err();
        assert!(matches!(e, AreaError::DuplicateName { .. }));
    }

    #[test]
    fn directives_reach_every_cell_of_their_area() {
        let a = TouchAreas::new(vec![spec("arm", AreaKind::Contact, &[2])], 1..=3).unwrap();
        let mut c = ReactionController::default();
        AreaDirectives::split(CellGains::PROXIMITY_GUIDANCE, CellGains::FORCE_GUIDANCE)
            .apply(&a, &mut c);
        assert_eq!(c.gains(2), CellGains::FORCE_GUIDANCE);
        assert_eq!(c.gains(1), CellGains::PROXIMITY_GUIDANCE);
        assert_eq!(c.gains(77), CellGains::PROXIMITY_GUIDANCE);
    }
}
