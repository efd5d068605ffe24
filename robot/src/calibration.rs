//! The skin calibration file: cell ID → link and pose of the cell in the link's frame.
//!
//! A real robot gets it from a 3D reconstruction of its skin (or a calibration procedure), with
//! the error such a procedure has; `hexskin calibrate` writes one from the emulated skin with a
//! configurable error. Robot-side code finds its cells' places only here, never in the
//! simulator's mounting.
//!
//! ```toml
//! robot = "hrp2-upper"
//! source = "hexskin calibrate --error-mm 2 --error-deg 2 --seed 1"
//!
//! [[cell]]
//! id = 1
//! link = "r_forearm"
//! position_m = [0.031, 0.002, -0.155]   # cell centre in the link frame
//! rotation_xyzw = [0.0, 0.7071, 0.0, 0.7071]  # cell frame in the link frame; z = outward normal
//! ```
//!
//! Every error names the file, the line and the field on one line (`cal.toml:12: cell[3].id:
//! cell ID 7 is listed twice (first on line 5)`).

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The largest cell ID a host gives out (IDs 65534 and 65535 mark interfaces and "none").
pub const MAX_CELL_ID: u16 = 65533;

/// One calibrated cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellCalibration {
    pub id: u16,
    pub link: String,
    /// Pose of the cell in the link frame (z = outward normal).
    pub pose_in_link: Isometry3<f64>,
    /// 1-based line of the entry in its file (0 when built in memory).
    pub line: usize,
    /// Index of the entry in the file's `[[cell]]` list (errors name it as `cell[i]`).
    pub entry: usize,
}

impl CellCalibration {
    /// The outward normal in the link frame.
    pub fn normal_in_link(&self) -> Vector3<f64> {
        self.pose_in_link.rotation * Vector3::z()
    }
}

/// A skin calibration: every cell the robot knows of, by ID.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinCalibration {
    pub robot: String,
    pub source: String,
    /// Sorted by ID, IDs unique.
    cells: Vec<CellCalibration>,
    /// Where the file came from (for errors that are found later, e.g. an ID the skin lacks).
    pub origin: String,
}

/// A calibration file that cannot be used; the message is one line, `FILE:LINE: field: what`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct CalibrationError(pub String);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    robot: String,
    #[serde(default)]
    source: String,
    #[serde(default)]
    cell: Vec<toml::Spanned<Entry>>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    id: i64,
    link: String,
    position_m: [f64; 3],
    rotation_xyzw: [f64; 4],
}

fn line_at(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl SkinCalibration {
    /// Build from cells (IDs must be unique; they are sorted here).
    pub fn new(
        robot: impl Into<String>,
        source: impl Into<String>,
        mut cells: Vec<CellCalibration>,
    ) -> Result<Self, CalibrationError> {
        cells.sort_by_key(|c| c.id);
        if let Some(w) = cells.windows(2).find(|w| w[0].id == w[1].id) {
            return Err(CalibrationError(format!(
                "cell ID {} is listed twice",
                w[0].id
            )));
        }
        Ok(Self {
            robot: robot.into(),
            source: source.into(),
            cells,
            origin: String::new(),
        })
    }

    /// Parse a calibration file's text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, CalibrationError> {
        let err = |line: usize, msg: String| CalibrationError(format!("{origin}:{line}: {msg}"));
        let f: File = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(1, |s| line_at(text, s.start));
            err(line, e.message().trim().replace('\n', " "))
        })?;
        let mut first_line: BTreeMap<u16, usize> = BTreeMap::new();
        let mut cells = Vec::with_capacity(f.cell.len());
        for (i, spanned) in f.cell.into_iter().enumerate() {
            let line = line_at(text, spanned.span().start);
            let e = spanned.into_inner();
            let at = |field: &str| format!("cell[{i}].{field}");
            let id = u16::try_from(e.id)
                .ok()
                .filter(|id| (1..=MAX_CELL_ID).contains(id))
                .ok_or_else(|| {
                    err(
                        line,
                        format!("{}: a cell ID in 1..={MAX_CELL_ID}, got {}", at("id"), e.id),
                    )
                })?;
            if let Some(first) = first_line.insert(id, line) {
                return Err(err(
                    line,
                    format!(
                        "{}: cell ID {id} is listed twice (first on line {first})",
                        at("id")
                    ),
                ));
            }
            if e.link.trim().is_empty() {
                return Err(err(line, format!("{}: empty link name", at("link"))));
            }
            if !e.position_m.iter().all(|v| v.is_finite()) {
                return Err(err(
                    line,
                    format!("{}: not finite: {:?}", at("position_m"), e.position_m),
                ));
            }
            let [x, y, z, w] = e.rotation_xyzw;
            let q = Quaternion::new(w, x, y, z);
            let n = q.norm();
            if !(n.is_finite() && (n - 1.0).abs() < 0.01) {
                return Err(err(
                    line,
                    format!(
                        "{}: not a unit quaternion: {:?}",
                        at("rotation_xyzw"),
                        e.rotation_xyzw
                    ),
                ));
            }
            let [px, py, pz] = e.position_m;
            cells.push(CellCalibration {
                id,
                link: e.link,
                pose_in_link: Isometry3::from_parts(
                    Translation3::new(px, py, pz),
                    // a file this crate wrote holds unit quaternions: keep them bit for bit
                    if (n - 1.0).abs() < 1e-12 {
                        UnitQuaternion::new_unchecked(q)
                    } else {
                        UnitQuaternion::from_quaternion(q)
                    },
                ),
                line,
                entry: i,
            });
        }
        if cells.is_empty() {
            return Err(err(1, "cell: the file calibrates no cell".into()));
        }
        let mut cal = Self::new(f.robot, f.source, cells).map_err(|e| err(1, e.0))?;
        cal.origin = origin.to_string();
        Ok(cal)
    }

    /// The file's text (TOML); [`SkinCalibration::parse`] reads it back to the same value.
    pub fn to_toml(&self) -> String {
        #[derive(Serialize)]
        struct Out<'a> {
            robot: &'a str,
            source: &'a str,
            cell: Vec<Entry>,
        }
        let cell = self
            .cells
            .iter()
            .map(|c| {
                let t = c.pose_in_link.translation.vector;
                let q = c.pose_in_link.rotation.coords; // (i, j, k, w)
                Entry {
                    id: i64::from(c.id),
                    link: c.link.clone(),
                    position_m: [t.x, t.y, t.z],
                    rotation_xyzw: [q.x, q.y, q.z, q.w],
                }
            })
            .collect();
        let out = Out {
            robot: &self.robot,
            source: &self.source,
            cell,
        };
        let body = toml::to_string(&out).expect("a calibration serializes");
        format!(
            "# hexskin skin calibration: cell ID -> link and pose of the cell in the link frame\n\
             # (position_m: cell centre; rotation_xyzw: cell frame, z = outward normal)\n{body}"
        )
    }

    /// Where the calibration came from: its file, or `source` when it was built in memory.
    pub fn origin_or_default(&self) -> &str {
        if self.origin.is_empty() {
            &self.source
        } else {
            &self.origin
        }
    }

    /// Every calibrated cell, sorted by ID.
    pub fn cells(&self) -> &[CellCalibration] {
        &self.cells
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The cell with ID `id`.
    pub fn get(&self, id: u16) -> Option<&CellCalibration> {
        self.cells
            .binary_search_by_key(&id, |c| c.id)
            .ok()
            .map(|i| &self.cells[i])
    }

    /// The first cell whose link is not in `links` (the robot model's link names), as an error
    /// naming its line.
    pub fn check_links<'a>(
        &self,
        links: impl IntoIterator<Item = &'a str> + Clone,
    ) -> Result<(), CalibrationError> {
        for (i, c) in self.cells.iter().enumerate() {
            if !links.clone().into_iter().any(|l| l == c.link) {
                return Err(self.cell_error(
                    i,
                    "link",
                    &format!(
                        "link \"{}\" does not exist on robot `{}`",
                        c.link, self.robot
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Check the calibration against `ids`, the cells the host's neighbour map holds, and hand
    /// back the calibrated IDs the map lacks: cells the host cannot reach (a dead patch, a patch
    /// cut off from every interface). The file is not this skin's — an error naming its line —
    /// when a cell of the map is not calibrated (the first calibrated ID the map lacks is named,
    /// or else the uncalibrated one), or when the map lacks half of the calibrated IDs or more.
    pub fn check_map(&self, ids: &[u16]) -> Result<Vec<u16>, CalibrationError> {
        let absent: Vec<usize> = (0..self.cells.len())
            .filter(|&i| !ids.contains(&self.cells[i].id))
            .collect();
        let uncalibrated = ids.iter().find(|id| self.get(**id).is_none());
        let not_this_skin = |i: usize| {
            self.cell_error(
                i,
                "id",
                &format!(
                    "cell ID {} is not a cell of this skin (its network has no such ID)",
                    self.cells[i].id
                ),
            )
        };
        match (uncalibrated, absent.first()) {
            (Some(_), Some(&i)) => return Err(not_this_skin(i)),
            (Some(missing), None) => {
                return Err(CalibrationError(format!(
                    "{}: cell ID {missing} streams on the skin but is not calibrated",
                    self.origin_or_default()
                )));
            }
            (None, Some(&i)) if 2 * absent.len() >= self.cells.len() => {
                return Err(not_this_skin(i));
            }
            _ => {}
        }
        Ok(absent.iter().map(|&i| self.cells[i].id).collect())
    }

    fn cell_error(&self, i: usize, field: &str, msg: &str) -> CalibrationError {
        let line = self.cells[i].line;
        let i = self.cells[i].entry;
        let at = if line > 0 {
            format!("{}:{line}", self.origin)
        } else {
            self.origin_or_default().to_string()
        };
        CalibrationError(format!("{at}: cell[{i}].{field}: {msg}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "robot = \"r\"\nsource = \"test\"\n\n[[cell]]\nid = 2\nlink = \"a\"\n\
        position_m = [0.0, 0.01, 0.02]\nrotation_xyzw = [0.0, 0.0, 0.0, 1.0]\n\n[[cell]]\nid = 1\n\
        link = \"b\"\nposition_m = [0.1, 0.0, 0.0]\nrotation_xyzw = [0.0, 0.7071068, 0.0, 0.7071068]\n";

    #[test]
    fn parses_sorts_and_round_trips() {
        let c = SkinCalibration::parse(GOOD, "c.toml").unwrap();
        assert_eq!(
            c.cells().iter().map(|c| c.id).collect::<Vec<_>>(),
            vec![1, 2]
        );
        assert_eq!(c.get(1).unwrap().line, 10);
        let n = c.get(1).unwrap().normal_in_link();
        assert!((n - Vector3::x()).norm() < 1e-6, "{n}");
        let back = SkinCalibration::parse(&c.to_toml(), "c.toml").unwrap();
        for (a, b) in c.cells().iter().zip(back.cells()) {
            assert_eq!(a.id, b.id);
            assert_eq!(a.link, b.link);
            assert!(
                (a.pose_in_link.translation.vector - b.pose_in_link.translation.vector).norm()
                    < 1e-12
            );
            assert!(a.pose_in_link.rotation.angle_to(&b.pose_in_link.rotation) < 1e-9);
        }
    }

    fn one_line_error(text: &str) -> String {
        let e = SkinCalibration::parse(text, "c.toml").unwrap_err().0;
        assert!(!e.contains('\n'), "{e}");
        e
    }

    #[test]
    fn duplicate_id_names_both_lines() {
        let e = one_line_error(&GOOD.replace("id = 1", "id = 2"));
        assert_eq!(
            e,
            "c.toml:10: cell[1].id: cell ID 2 is listed twice (first on line 4)"
        );
    }

    #[test]
    fn nan_and_bad_rotation_and_id_are_errors() {
        let e = one_line_error(&GOOD.replace("[0.0, 0.01, 0.02]", "[nan, 0.01, 0.02]"));
        assert!(
            e.starts_with("c.toml:4: cell[0].position_m: not finite"),
            "{e}"
        );
        let e = one_line_error(&GOOD.replace("[0.0, 0.0, 0.0, 1.0]", "[0.0, 0.0, 0.0, 2.0]"));
        assert!(
            e.starts_with("c.toml:4: cell[0].rotation_xyzw: not a unit quaternion"),
            "{e}"
        );
        let e = one_line_error(&GOOD.replace("id = 2", "id = 0"));
        assert!(
            e.starts_with("c.toml:4: cell[0].id: a cell ID in 1..=65533, got 0"),
            "{e}"
        );
        let e = one_line_error(&GOOD.replace("link = \"a\"", "lnk = \"a\""));
        assert!(e.starts_with("c.toml:"), "{e}");
        assert!(e.contains("lnk"), "{e}");
    }

    #[test]
    fn unknown_links_and_ids_name_the_line() {
        let c = SkinCalibration::parse(GOOD, "c.toml").unwrap();
        assert!(c.check_links(["a", "b"]).is_ok());
        let e = c.check_links(["a"]).unwrap_err().0;
        assert_eq!(
            e,
            "c.toml:10: cell[1].link: link \"b\" does not exist on robot `r`"
        );
        assert_eq!(c.check_map(&[1, 2]).unwrap(), Vec::<u16>::new());
        // half of them missing is more than a dead patch: the file is not this skin's
        let e = c.check_map(&[1]).unwrap_err().0;
        assert!(
            e.starts_with("c.toml:4: cell[0].id: cell ID 2 is not a cell of this skin"),
            "{e}"
        );
        let e = c.check_map(&[1, 2, 3]).unwrap_err().0;
        assert!(
            e.contains("cell ID 3 streams on the skin but is not calibrated"),
            "{e}"
        );
    }
}
