//! The binary activity matrix AM (001 §4.2.1, eq. 4): one row per skin cell, one column per DoF,
//! `true` where moving the DoF changed the cell's orientation with respect to gravity.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors building or combining activity matrices.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ActivityError {
    /// The same cell ID was given twice (or, when loading, the IDs are not ascending).
    #[error("activity matrix: cell {cell_id} appears twice or out of ascending order")]
    DuplicateCell { cell_id: u16 },
    /// A loaded matrix whose entry count is not cells × DoFs.
    #[error("activity matrix: {found} entries, expected {expected} (cells × DoFs)")]
    EntryCount { found: usize, expected: usize },
    /// A row does not have one entry per DoF.
    #[error(
        "activity matrix: row of cell {cell_id} has {found} entries, expected {expected} (one per DoF)"
    )]
    RowLength {
        cell_id: u16,
        found: usize,
        expected: usize,
    },
    /// A character other than '0' or '1' in a textual row.
    #[error(
        "activity matrix: row of cell {cell_id} has '{found}' at column {column}, expected '0' or '1'"
    )]
    BadCharacter {
        cell_id: u16,
        column: usize,
        found: char,
    },
    /// The cell ID is not a row of this matrix.
    #[error("activity matrix: no row for cell {cell_id}")]
    UnknownCell { cell_id: u16 },
    /// The DoF index is out of range.
    #[error("activity matrix: DoF {dof} out of range (matrix has {dof_count} DoFs)")]
    DofOutOfRange { dof: usize, dof_count: usize },
    /// Two matrices with different DoF counts cannot be OR-ed.
    #[error("activity matrix: cannot OR a {left}-DoF matrix with a {right}-DoF matrix")]
    DofCountMismatch { left: usize, right: usize },
}

/// Binary activity matrix AM ∈ {0,1}^{U×D} (001 eq. 4).
///
/// Rows are identified by network cell IDs (any set of `u16`, kept in ascending order), columns
/// by DoF index `0..dof_count`. The matrix keeps the cell ID ↔ row map. Deserialization checks
/// the shape and the ID order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "RawActivityMatrix")]
pub struct ActivityMatrix {
    cell_ids: Vec<u16>,
    dof_count: usize,
    entries: Vec<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawActivityMatrix {
    cell_ids: Vec<u16>,
    dof_count: usize,
    entries: Vec<bool>,
}

impl TryFrom<RawActivityMatrix> for ActivityMatrix {
    type Error = ActivityError;

    fn try_from(raw: RawActivityMatrix) -> Result<Self, Self::Error> {
        if let Some(w) = raw.cell_ids.windows(2).find(|w| w[0] >= w[1]) {
            return Err(ActivityError::DuplicateCell { cell_id: w[1] });
        }
        if raw.entries.len() != raw.cell_ids.len() * raw.dof_count {
            return Err(ActivityError::EntryCount {
                found: raw.entries.len(),
                expected: raw.cell_ids.len() * raw.dof_count,
            });
        }
        Ok(Self {
            cell_ids: raw.cell_ids,
            dof_count: raw.dof_count,
            entries: raw.entries,
        })
    }
}

impl ActivityMatrix {
    /// An all-zero matrix for the given cells and DoFs.
    pub fn zeros(cell_ids: &[u16], dof_count: usize) -> Result<Self, ActivityError> {
        let mut ids = cell_ids.to_vec();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(ActivityError::DuplicateCell { cell_id: w[0] });
        }
        Ok(Self {
            entries: vec![false; ids.len() * dof_count],
            cell_ids: ids,
            dof_count,
        })
    }

    /// Build from `(cell_id, row)` pairs, each row with one entry per DoF.
    pub fn from_rows(dof_count: usize, rows: &[(u16, Vec<bool>)]) -> Result<Self, ActivityError> {
        let ids: Vec<u16> = rows.iter().map(|(id, _)| *id).collect();
        let mut am = Self::zeros(&ids, dof_count)?;
        for (id, row) in rows {
            if row.len() != dof_count {
                return Err(ActivityError::RowLength {
                    cell_id: *id,
                    found: row.len(),
                    expected: dof_count,
                });
            }
            for (dof, &v) in row.iter().enumerate() {
                am.set(*id, dof, v)?;
            }
        }
        Ok(am)
    }

    /// Build from textual rows such as `(7, "0110")`; handy for hand-made matrices.
    pub fn from_strings(dof_count: usize, rows: &[(u16, &str)]) -> Result<Self, ActivityError> {
        let mut parsed = Vec::with_capacity(rows.len());
        for (id, text) in rows {
            let mut row = Vec::with_capacity(text.len());
            for (column, c) in text.chars().enumerate() {
                match c {
                    '0' => row.push(false),
                    '1' => row.push(true),
                    found => {
                        return Err(ActivityError::BadCharacter {
                            cell_id: *id,
                            column,
                            found,
                        });
                    }
                }
            }
            parsed.push((*id, row));
        }
        Self::from_rows(dof_count, &parsed)
    }

    /// Cell IDs in row order (ascending).
    pub fn cell_ids(&self) -> &[u16] {
        &self.cell_ids
    }

    /// Number of DoF columns D.
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// Number of cell rows U.
    pub fn cell_count(&self) -> usize {
        self.cell_ids.len()
    }

    /// Row index of a cell.
    pub fn row_of(&self, cell_id: u16) -> Option<usize> {
        self.cell_ids.binary_search(&cell_id).ok()
    }

    /// Row by index (one entry per DoF).
    pub fn row(&self, index: usize) -> &[bool] {
        &self.entries[index * self.dof_count..(index + 1) * self.dof_count]
    }

    /// Row of a cell, if the cell is in the matrix.
    pub fn row_by_cell(&self, cell_id: u16) -> Option<&[bool]> {
        self.row_of(cell_id).map(|i| self.row(i))
    }

    /// Entry am_{u,d}; `None` for an unknown cell or DoF.
    pub fn get(&self, cell_id: u16, dof: usize) -> Option<bool> {
        if dof >= self.dof_count {
            return None;
        }
        self.row_of(cell_id)
            .map(|i| self.entries[i * self.dof_count + dof])
    }

    /// Set entry am_{u,d}.
    pub fn set(&mut self, cell_id: u16, dof: usize, value: bool) -> Result<(), ActivityError> {
        if dof >= self.dof_count {
            return Err(ActivityError::DofOutOfRange {
                dof,
                dof_count: self.dof_count,
            });
        }
        let i = self
            .row_of(cell_id)
            .ok_or(ActivityError::UnknownCell { cell_id })?;
        self.entries[i * self.dof_count + dof] = value;
        Ok(())
    }

    /// DoFs whose column is all zero: no cell noticed their motion. Either the DoF axis is aligned
    /// with gravity (001 §4.2.1; explore again in a second orientation of the static part and
    /// [`ActivityMatrix::or`] the result in) or the DoF carries no cell.
    pub fn empty_dofs(&self) -> Vec<usize> {
        (0..self.dof_count)
            .filter(|&d| (0..self.cell_count()).all(|i| !self.row(i)[d]))
            .collect()
    }

    /// Element-wise logical OR of two matrices of the same robot (001 §4.2.1: P runs or two
    /// orientations of the static part). Rows are matched by cell ID; a cell present in only one
    /// matrix keeps its row from that matrix.
    pub fn or(&self, other: &ActivityMatrix) -> Result<ActivityMatrix, ActivityError> {
        if self.dof_count != other.dof_count {
            return Err(ActivityError::DofCountMismatch {
                left: self.dof_count,
                right: other.dof_count,
            });
        }
        let mut ids = self.cell_ids.clone();
        ids.extend(
            other
                .cell_ids
                .iter()
                .filter(|id| self.row_of(**id).is_none()),
        );
        let mut out = ActivityMatrix::zeros(&ids, self.dof_count)?;
        for m in [self, other] {
            for (i, &id) in m.cell_ids.iter().enumerate() {
                for (d, &v) in m.row(i).iter().enumerate() {
                    if v {
                        out.set(id, d, true)?;
                    }
                }
            }
        }
        Ok(out)
    }

    /// The matrix as text, one line per cell: `id: 0110`.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for (i, id) in self.cell_ids.iter().enumerate() {
            s.push_str(&format!("{id:>5}: "));
            for &v in self.row(i) {
                s.push(if v { '1' } else { '0' });
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_kept_by_cell_id_in_ascending_order() {
        let am = ActivityMatrix::from_strings(3, &[(9, "011"), (2, "100")]).unwrap();
        assert_eq!(am.cell_ids(), &[2, 9]);
        assert_eq!(am.get(9, 1), Some(true));
        assert_eq!(am.get(2, 1), Some(false));
        assert_eq!(am.get(5, 0), None);
        assert_eq!(am.get(2, 3), None);
    }

    #[test]
    fn bad_rows_are_typed_errors() {
        assert_eq!(
            ActivityMatrix::from_strings(2, &[(1, "01"), (1, "10")]),
            Err(ActivityError::DuplicateCell { cell_id: 1 })
        );
        assert_eq!(
            ActivityMatrix::from_strings(2, &[(1, "011")]),
            Err(ActivityError::RowLength {
                cell_id: 1,
                found: 3,
                expected: 2
            })
        );
        let e = ActivityMatrix::from_strings(2, &[(4, "0x")]).unwrap_err();
        assert!(e.to_string().contains("cell 4"), "{e}");
    }

    #[test]
    fn json_round_trip_is_validated() {
        let am = ActivityMatrix::from_strings(2, &[(3, "01"), (1, "10")]).unwrap();
        let text = serde_json::to_string(&am).unwrap();
        assert_eq!(serde_json::from_str::<ActivityMatrix>(&text).unwrap(), am);
        let bad = text.replace("\"dof_count\":2", "\"dof_count\":3");
        let e = serde_json::from_str::<ActivityMatrix>(&bad).unwrap_err();
        assert!(e.to_string().contains("expected 6"), "{e}");
        let bad = text.replace("[1,3]", "[3,1]");
        assert!(serde_json::from_str::<ActivityMatrix>(&bad).is_err());
    }

    #[test]
    fn empty_dofs_are_detected_and_or_fills_them() {
        let standing =
            ActivityMatrix::from_strings(3, &[(1, "000"), (2, "011"), (3, "001")]).unwrap();
        assert_eq!(standing.empty_dofs(), vec![0]);
        let lying =
            ActivityMatrix::from_strings(3, &[(1, "000"), (2, "110"), (3, "101"), (4, "100")])
                .unwrap();
        let both = standing.or(&lying).unwrap();
        assert!(both.empty_dofs().is_empty());
        assert_eq!(both.cell_ids(), &[1, 2, 3, 4]);
        assert_eq!(both.row_by_cell(2), Some(&[true, true, true][..]));
        assert_eq!(both.row_by_cell(4), Some(&[true, false, false][..]));
        let other = ActivityMatrix::zeros(&[1], 2).unwrap();
        assert_eq!(
            standing.or(&other),
            Err(ActivityError::DofCountMismatch { left: 3, right: 2 })
        );
    }
}
