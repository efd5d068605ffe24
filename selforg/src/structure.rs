//! Structure extraction (001 §4.2.2–4.2.4, Figures 9–10): activity matrix → kinematic tree.
//!
//! 1. Merge identical rows into body parts and identical columns into joints (§4.2.2).
//! 2. Sort the merged matrix to strictly lower triangular form: body parts by the number of
//!    joints that move them, each body part bringing exactly one new joint (§4.2.3).
//! 3. Read the connectivity along the secondary diagonal l_(n+1)(n): body part n+1 hangs on
//!    joint n from the body part whose row equals row n+1 without joint n (§4.2.3).
//! 4. Root = the null row (or, when no cell stays still, a body part without cells: the unskinned
//!    base), leaves = body parts on a single joint, inner nodes = body parts on more
//!    than two joints, limbs = chains from a reference (root or inner node) to a leaf or inner node
//!    (§4.2.4).

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::activity::ActivityMatrix;

/// A violated constraint of 001 §4.1.2, named with the cells and DoFs where it shows.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum StructureError {
    /// No cell or no DoF at all.
    #[error("structure: the activity matrix is empty ({cells} cells, {dofs} DoFs)")]
    EmptyMatrix { cells: usize, dofs: usize },
    /// DoF columns without any `1`: the axis is aligned with gravity or no cell sits behind it.
    #[error(
        "structure: DoF(s) {dofs:?} moved no cell (axis aligned with gravity? explore a second orientation; or no cell behind the DoF)"
    )]
    EmptyColumns { dofs: Vec<usize> },
    /// A body part brings two or more new joints at once: a body part without cells lies between them.
    #[error(
        "structure: body part with cells {cells:?} is moved by joints {joints:?} that no body part separates: a body part between them has no cell"
    )]
    BodyPartWithoutCells {
        cells: Vec<u16>,
        joints: Vec<Vec<usize>>,
    },
    /// A body part moved through two or more separate branches; `branches` lists, per branch,
    /// the DoFs of the joints the other branches do not share.
    #[error(
        "structure: closed loop: body part with cells {cells:?} is moved through separate branches with DoFs {branches:?}"
    )]
    ClosedLoop {
        cells: Vec<u16>,
        branches: Vec<Vec<usize>>,
    },
    /// The merged matrix cannot be sorted to strictly lower triangular form.
    #[error(
        "structure: the merged matrix is not sortable to lower triangular form at body part with cells {cells:?} (moved by joints {joints:?})"
    )]
    Unsortable {
        cells: Vec<u16>,
        joints: Vec<Vec<usize>>,
    },
    /// No body part differs from this one by exactly its own joint.
    #[error(
        "structure: body part with cells {cells:?} hangs on joint {joint:?}, but no body part is moved by exactly its other joints {other_joints:?}"
    )]
    NoParent {
        cells: Vec<u16>,
        joint: Vec<usize>,
        other_joints: Vec<Vec<usize>>,
    },
}

/// A rigid body part: cells that saw the same activity (a merged row).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BodyPart {
    /// Cell IDs on this body part, ascending.
    pub cells: Vec<u16>,
}

/// A joint: DoFs that move the same body parts (a merged column), between two body parts.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Joint {
    /// DoF indices of this joint, ascending.
    pub dofs: Vec<usize>,
    /// Index of the body part nearer the root.
    pub parent_part: usize,
    /// Index of the body part the joint moves.
    pub child_part: usize,
}

/// A kinematic chain from a reference body part (root or inner node) to a leaf or inner node.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limb {
    /// Body parts from the reference to the end, both included.
    pub parts: Vec<usize>,
    /// Joints along the chain, `joints[i]` between `parts[i]` and `parts[i + 1]`.
    pub joints: Vec<usize>,
}

/// The explored kinematic tree (001 §4.2.4).
///
/// Body parts are numbered in the order of the lower triangular form: part 0 is the root and
/// joint `k` always moves part `k + 1`. Deserialization checks that every index is in range.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "RawKinematicTree")]
pub struct KinematicTree {
    pub body_parts: Vec<BodyPart>,
    pub joints: Vec<Joint>,
    /// The static reference body part (the null row; a body part without cells when no cell
    /// stays still for every DoF: the base carries no skin, [`KinematicTree::root_has_cells`]).
    pub root: usize,
    /// End-effector body parts: connected to exactly one joint.
    pub leaves: Vec<usize>,
    /// Body parts connected to more than two joints.
    pub inner: Vec<usize>,
    pub limbs: Vec<Limb>,
    /// The merged activity matrix in strictly lower triangular form, rows = body parts,
    /// columns = joints (Figure 9).
    pub merged: Vec<Vec<bool>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKinematicTree {
    body_parts: Vec<BodyPart>,
    joints: Vec<Joint>,
    root: usize,
    leaves: Vec<usize>,
    inner: Vec<usize>,
    limbs: Vec<Limb>,
    merged: Vec<Vec<bool>>,
}

impl TryFrom<RawKinematicTree> for KinematicTree {
    type Error = String;

    fn try_from(r: RawKinematicTree) -> Result<Self, Self::Error> {
        let s = r.body_parts.len();
        let part_ok = |p: &usize| *p < s;
        if s == 0 || r.joints.len() + 1 != s {
            return Err(format!(
                "kinematic tree: {s} body parts and {} joints, expected S = J + 1 >= 1",
                r.joints.len()
            ));
        }
        let joints_ok = r
            .joints
            .iter()
            .all(|j| part_ok(&j.parent_part) && part_ok(&j.child_part));
        let limbs_ok = r
            .limbs
            .iter()
            .all(|l| l.parts.iter().all(part_ok) && l.joints.iter().all(|k| *k < r.joints.len()));
        if !part_ok(&r.root)
            || !joints_ok
            || !limbs_ok
            || !r.leaves.iter().all(part_ok)
            || !r.inner.iter().all(part_ok)
        {
            return Err("kinematic tree: a body part or joint index is out of range".into());
        }
        Ok(Self {
            body_parts: r.body_parts,
            joints: r.joints,
            root: r.root,
            leaves: r.leaves,
            inner: r.inner,
            limbs: r.limbs,
            merged: r.merged,
        })
    }
}

/// A joint described by its DoFs and the cells on both sides: independent of numbering, for
/// comparing two trees (e.g. an explored one with the ground truth).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct CanonicalJoint {
    pub dofs: Vec<usize>,
    pub parent_cells: Vec<u16>,
    pub child_cells: Vec<u16>,
}

fn joint_dofs(columns: &[Vec<usize>], joints: &[usize]) -> Vec<Vec<usize>> {
    joints.iter().map(|&j| columns[j].clone()).collect()
}

/// Extract the kinematic tree from an activity matrix (001 §4.2.2–4.2.4). Every DoF column must
/// hold a `1` ([`StructureError::EmptyColumns`] otherwise; see [`extract_tree_observable`]).
pub fn extract_tree(am: &ActivityMatrix) -> Result<KinematicTree, StructureError> {
    let (u, d) = (am.cell_count(), am.dof_count());
    if u == 0 || d == 0 {
        return Err(StructureError::EmptyMatrix { cells: u, dofs: d });
    }
    let empty = am.empty_dofs();
    if !empty.is_empty() {
        return Err(StructureError::EmptyColumns { dofs: empty });
    }
    extract(am, &[])
}

/// The kinematic tree of the DoFs the skin observed, and the DoFs it did not: a DoF column
/// without any `1` (a DoF that moves no cell, one whose axis stayed along gravity, or a
/// translation, which turns no gravity vector) brings no joint; the tree is learned over the
/// others, and the empty columns are returned beside it (in DoF order). With no DoF, or none
/// observed, the tree is one body part holding every cell; only a matrix without cells is an
/// error.
pub fn extract_tree_observable(
    am: &ActivityMatrix,
) -> Result<(KinematicTree, Vec<usize>), StructureError> {
    let (u, d) = (am.cell_count(), am.dof_count());
    if u == 0 {
        return Err(StructureError::EmptyMatrix { cells: u, dofs: d });
    }
    // no DoF, or none that moved a cell: every cell on one rigid body part, no joint
    let empty = am.empty_dofs();
    extract(am, &empty).map(|t| (t, empty))
}

/// The tree over every DoF column but those in `skip` (which must be empty columns).
fn extract(am: &ActivityMatrix, skip: &[usize]) -> Result<KinematicTree, StructureError> {
    let d = am.dof_count();

    // §4.2.2 merge identical rows (in order of the smallest cell ID) ...
    let mut part_of_row: BTreeMap<&[bool], usize> = BTreeMap::new();
    let mut part_cells: Vec<Vec<u16>> = Vec::new();
    let mut part_rows: Vec<&[bool]> = Vec::new();
    for (i, &id) in am.cell_ids().iter().enumerate() {
        let row = am.row(i);
        let p = *part_of_row.entry(row).or_insert_with(|| {
            part_cells.push(Vec::new());
            part_rows.push(row);
            part_cells.len() - 1
        });
        part_cells[p].push(id);
    }
    // ... and identical columns (over the merged rows, in order of the smallest DoF).
    let mut joint_of_column: BTreeMap<Vec<bool>, usize> = BTreeMap::new();
    let mut joint_dof_lists: Vec<Vec<usize>> = Vec::new();
    for dof in (0..d).filter(|dof| !skip.contains(dof)) {
        let column: Vec<bool> = part_rows.iter().map(|r| r[dof]).collect();
        let j = *joint_of_column.entry(column).or_insert_with(|| {
            joint_dof_lists.push(Vec::new());
            joint_dof_lists.len() - 1
        });
        joint_dof_lists[j].push(dof);
    }
    // Merged rows as joint sets.
    let mut part_joints: Vec<Vec<usize>> = part_rows
        .iter()
        .map(|r| {
            (0..joint_dof_lists.len())
                .filter(|&j| r[joint_dof_lists[j][0]])
                .collect()
        })
        .collect();

    // Root: the null row. Without one no cell stays still for every DoF: the static base
    // carries no skin (a robot's pedestal, a bare torso), so the root is a body part without
    // cells and the tree is learned below it.
    let root_part = match part_joints.iter().position(|js| js.is_empty()) {
        Some(p) => p,
        None => {
            part_cells.push(Vec::new());
            part_joints.push(Vec::new());
            part_cells.len() - 1
        }
    };

    // §4.2.3 sort: by number of joints, ties by smallest cell ID (the merge order).
    let mut order: Vec<usize> = (0..part_cells.len()).collect();
    order.sort_by_key(|&p| (part_joints[p].len(), p));
    debug_assert_eq!(order[0], root_part);
    let mut column_of_joint: Vec<Option<usize>> = vec![None; joint_dof_lists.len()];
    let mut column_joints: Vec<usize> = Vec::new();
    for (n, &p) in order.iter().enumerate().skip(1) {
        let new: Vec<usize> = part_joints[p]
            .iter()
            .copied()
            .filter(|&j| column_of_joint[j].is_none())
            .collect();
        match new.len() {
            1 => {
                column_of_joint[new[0]] = Some(n - 1);
                column_joints.push(new[0]);
            }
            0 => {
                return Err(no_new_joint_error(
                    p,
                    &order[..n],
                    &part_joints,
                    &part_cells,
                    &joint_dof_lists,
                ));
            }
            _ => {
                return Err(StructureError::BodyPartWithoutCells {
                    cells: part_cells[p].clone(),
                    joints: joint_dofs(&joint_dof_lists, &new),
                });
            }
        }
    }
    // Every DoF column is non-empty, so every joint got a column: J = S − 1.
    let s = order.len();
    let merged: Vec<Vec<bool>> = order
        .iter()
        .map(|&p| {
            let mut row = vec![false; s - 1];
            for &j in &part_joints[p] {
                if let Some(c) = column_of_joint[j] {
                    row[c] = true;
                }
            }
            row
        })
        .collect();

    // §4.2.3 connectivity along the secondary diagonal.
    let mut joints = Vec::with_capacity(s - 1);
    for n in 1..s {
        let mut parent_row = merged[n].clone();
        parent_row[n - 1] = false;
        match merged[..n].iter().position(|r| *r == parent_row) {
            Some(parent) => joints.push(Joint {
                dofs: joint_dof_lists[column_joints[n - 1]].clone(),
                parent_part: parent,
                child_part: n,
            }),
            None => {
                let other: Vec<usize> = (0..n - 1)
                    .filter(|&c| parent_row[c])
                    .map(|c| column_joints[c])
                    .collect();
                let cells = part_cells[order[n]].clone();
                if let Some(branches) =
                    loop_branches(&other, &order[..n], &part_joints, &joint_dof_lists)
                {
                    return Err(StructureError::ClosedLoop { cells, branches });
                }
                return Err(StructureError::NoParent {
                    cells,
                    joint: joint_dof_lists[column_joints[n - 1]].clone(),
                    other_joints: joint_dofs(&joint_dof_lists, &other),
                });
            }
        }
    }

    let body_parts: Vec<BodyPart> = order
        .iter()
        .map(|&p| BodyPart {
            cells: part_cells[p].clone(),
        })
        .collect();
    Ok(assemble(body_parts, joints, merged))
}

/// If the joint set `reach` is the union of the joint sets of two or more earlier body parts on
/// separate branches (none containing another), the branches' own joints: a closed loop.
fn loop_branches(
    reach: &[usize],
    earlier: &[usize],
    part_joints: &[Vec<usize>],
    columns: &[Vec<usize>],
) -> Option<Vec<Vec<usize>>> {
    let contains = |big: &[usize], small: &[usize]| small.iter().all(|j| big.contains(j));
    let below: Vec<usize> = earlier
        .iter()
        .copied()
        .filter(|&q| !part_joints[q].is_empty() && contains(reach, &part_joints[q]))
        .collect();
    // Maximal earlier body parts below `reach`: the ends of the branches that reach it.
    let maximal: Vec<usize> = below
        .iter()
        .copied()
        .filter(|&q| {
            !below.iter().any(|&r| {
                r != q
                    && part_joints[r].len() > part_joints[q].len()
                    && contains(&part_joints[r], &part_joints[q])
            })
        })
        .collect();
    let covered = reach
        .iter()
        .all(|j| maximal.iter().any(|&q| part_joints[q].contains(j)));
    if maximal.len() < 2 || !covered {
        return None;
    }
    // Name each branch by the DoFs of its joints that the other branches do not share.
    Some(
        maximal
            .iter()
            .map(|&q| {
                let mut dofs: Vec<usize> = part_joints[q]
                    .iter()
                    .filter(|j| {
                        !maximal
                            .iter()
                            .any(|&r| r != q && part_joints[r].contains(j))
                    })
                    .flat_map(|&j| columns[j].iter().copied())
                    .collect();
                dofs.sort_unstable();
                dofs
            })
            .collect(),
    )
}

/// The error for a body part whose joints were all brought in by earlier body parts.
fn no_new_joint_error(
    p: usize,
    earlier: &[usize],
    part_joints: &[Vec<usize>],
    part_cells: &[Vec<u16>],
    columns: &[Vec<usize>],
) -> StructureError {
    match loop_branches(&part_joints[p], earlier, part_joints, columns) {
        Some(branches) => StructureError::ClosedLoop {
            cells: part_cells[p].clone(),
            branches,
        },
        None => StructureError::Unsortable {
            cells: part_cells[p].clone(),
            joints: joint_dofs(columns, &part_joints[p]),
        },
    }
}

/// Root, leaves, inner nodes and limbs from the connectivity (001 §4.2.4).
fn assemble(
    body_parts: Vec<BodyPart>,
    joints: Vec<Joint>,
    merged: Vec<Vec<bool>>,
) -> KinematicTree {
    let s = body_parts.len();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); s];
    for (k, j) in joints.iter().enumerate() {
        children[j.parent_part].push(k);
    }
    let degree = |p: usize| children[p].len() + usize::from(p != 0);
    let leaves: Vec<usize> = (1..s).filter(|&p| degree(p) == 1).collect();
    let inner: Vec<usize> = (1..s).filter(|&p| degree(p) > 2).collect();
    let mut limbs = Vec::new();
    for reference in std::iter::once(0).chain(inner.iter().copied()) {
        for &k in &children[reference] {
            let mut limb = Limb {
                parts: vec![reference],
                joints: Vec::new(),
            };
            let mut k = k;
            loop {
                limb.joints.push(k);
                let part = joints[k].child_part;
                limb.parts.push(part);
                if children[part].len() == 1 {
                    k = children[part][0];
                } else {
                    break;
                }
            }
            limbs.push(limb);
        }
    }
    KinematicTree {
        body_parts,
        joints,
        root: 0,
        leaves,
        inner,
        limbs,
        merged,
    }
}

/// One joint as a row of a report: `{joint, dofs, parent, child}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TreeRow {
    pub joint: usize,
    pub dofs: Vec<usize>,
    pub parent: usize,
    pub child: usize,
}

impl KinematicTree {
    /// Whether the root body part carries cells (false: the base has no skin, and the tree was
    /// learned below it).
    pub fn root_has_cells(&self) -> bool {
        !self.body_parts[self.root].cells.is_empty()
    }

    /// The joints as report rows, in joint order.
    pub fn rows(&self) -> Vec<TreeRow> {
        self.joints
            .iter()
            .enumerate()
            .map(|(k, j)| TreeRow {
                joint: k,
                dofs: j.dofs.clone(),
                parent: j.parent_part,
                child: j.child_part,
            })
            .collect()
    }

    /// Joints incident to a body part (its parent joint first, if any, then its child joints).
    pub fn joints_of_part(&self, part: usize) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.child_part == part)
            .map(|(k, _)| k)
            .collect();
        out.extend(
            self.joints
                .iter()
                .enumerate()
                .filter(|(_, j)| j.parent_part == part)
                .map(|(k, _)| k),
        );
        out
    }

    /// The tree as a sorted list of joints named by DoFs and cells: equal for equal trees,
    /// whatever the numbering.
    pub fn canonical_joints(&self) -> Vec<CanonicalJoint> {
        let mut out: Vec<CanonicalJoint> = self
            .joints
            .iter()
            .map(|j| CanonicalJoint {
                dofs: j.dofs.clone(),
                parent_cells: self.body_parts[j.parent_part].cells.clone(),
                child_cells: self.body_parts[j.child_part].cells.clone(),
            })
            .collect();
        out.sort();
        out
    }

    /// True when both trees have the same root cells and the same canonical joints.
    pub fn same_structure(&self, other: &KinematicTree) -> bool {
        self.body_parts[self.root] == other.body_parts[other.root]
            && self.canonical_joints() == other.canonical_joints()
    }

    /// The tree as readable text, one body part per line.
    pub fn to_text(&self) -> String {
        self.to_string()
    }

    fn describe_part(&self, p: usize) -> String {
        let cells = &self.body_parts[p].cells;
        let mut role = Vec::new();
        if p == self.root {
            role.push("root");
        }
        if self.leaves.contains(&p) {
            role.push("leaf");
        }
        if self.inner.contains(&p) {
            role.push("inner");
        }
        let role = if role.is_empty() {
            String::new()
        } else {
            format!(" ({})", role.join(", "))
        };
        format!(
            "body part {p}{role}: {} cell{} {}",
            cells.len(),
            if cells.len() == 1 { "" } else { "s" },
            compact_ids(cells)
        )
    }

    fn write_subtree(&self, f: &mut fmt::Formatter<'_>, part: usize, prefix: &str) -> fmt::Result {
        let kids: Vec<usize> = (0..self.joints.len())
            .filter(|&k| self.joints[k].parent_part == part)
            .collect();
        for (i, &k) in kids.iter().enumerate() {
            let last = i + 1 == kids.len();
            let j = &self.joints[k];
            writeln!(
                f,
                "{prefix}{}joint {k} (DoF {}) -> {}",
                if last { "└─ " } else { "├─ " },
                j.dofs
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                self.describe_part(j.child_part)
            )?;
            let next = format!("{prefix}{}", if last { "   " } else { "│  " });
            self.write_subtree(f, j.child_part, &next)?;
        }
        Ok(())
    }
}

impl fmt::Display for KinematicTree {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.describe_part(self.root))?;
        self.write_subtree(f, self.root, "")?;
        write!(
            f,
            "{} body parts, {} joints, {} limb{}",
            self.body_parts.len(),
            self.joints.len(),
            self.limbs.len(),
            if self.limbs.len() == 1 { "" } else { "s" }
        )
    }
}

/// Cell IDs as ranges: `[1-4, 7, 9-10]`.
fn compact_ids(ids: &[u16]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if j == i {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    format!("[{}]", parts.join(", "))
}

/// True when `m` is strictly lower triangular with a full secondary diagonal: row n has ones
/// only in columns < n and a one in column n − 1.
pub fn is_strictly_lower_triangular(m: &[Vec<bool>]) -> bool {
    m.iter().enumerate().all(|(n, row)| {
        row.iter().enumerate().all(|(c, &v)| !v || c < n)
            && (n == 0 || row.get(n - 1) == Some(&true))
    })
}
