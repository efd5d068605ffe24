//! Test helpers: tree descriptions turned into activity matrices, and a small analytic robot.
#![allow(dead_code)]

pub mod robot;

use selforg::{ActivityMatrix, CanonicalJoint};

/// A hand-made tree robot: body part 0 is the root; part p ≥ 1 hangs from `parent[p]` on a joint
/// with DoFs `joint_dofs[p]`; `cells[p]` are the cell IDs on part p.
#[derive(Debug, Clone)]
pub struct TreeSpec {
    pub parent: Vec<usize>,
    pub joint_dofs: Vec<Vec<usize>>,
    pub cells: Vec<Vec<u16>>,
    pub dof_count: usize,
}

impl TreeSpec {
    /// DoFs that move body part p: those of every joint from the root to p.
    pub fn dofs_moving(&self, mut p: usize) -> Vec<usize> {
        let mut out = Vec::new();
        while p != 0 {
            out.extend(&self.joint_dofs[p]);
            p = self.parent[p];
        }
        out
    }

    /// The ideal activity matrix.
    pub fn activity(&self) -> ActivityMatrix {
        let mut rows = Vec::new();
        for (p, cells) in self.cells.iter().enumerate() {
            let moving = self.dofs_moving(p);
            for &c in cells {
                rows.push((
                    c,
                    (0..self.dof_count).map(|d| moving.contains(&d)).collect(),
                ));
            }
        }
        ActivityMatrix::from_rows(self.dof_count, &rows).expect("valid spec")
    }

    /// The expected tree as canonical joints.
    pub fn canonical(&self) -> Vec<CanonicalJoint> {
        let sorted = |v: &[u16]| {
            let mut v = v.to_vec();
            v.sort_unstable();
            v
        };
        let mut out: Vec<CanonicalJoint> = (1..self.parent.len())
            .map(|p| {
                let mut dofs = self.joint_dofs[p].clone();
                dofs.sort_unstable();
                CanonicalJoint {
                    dofs,
                    parent_cells: sorted(&self.cells[self.parent[p]]),
                    child_cells: sorted(&self.cells[p]),
                }
            })
            .collect();
        out.sort();
        out
    }
}

/// Two HRP-2-like arms on a torso, 14 DoF: shoulder (3 DoF) → upper arm, elbow (1) → forearm,
/// wrist (2) → hand, gripper (1) → finger, per arm. The left arm's DoFs are 7..14.
pub fn hrp2_like() -> TreeSpec {
    let mut parent = vec![0];
    let mut joint_dofs = vec![vec![]];
    let mut cells: Vec<Vec<u16>> = vec![(1..=10).collect()];
    let mut next_cell = 11u16;
    for arm in 0..2 {
        let base = arm * 7;
        let groups = [vec![0, 1, 2], vec![3], vec![4, 5], vec![6]];
        let sizes = [12, 10, 6, 4];
        for (k, (g, n)) in groups.iter().zip(sizes).enumerate() {
            parent.push(if k == 0 { 0 } else { parent.len() - 1 });
            joint_dofs.push(g.iter().map(|d| d + base).collect());
            cells.push((next_cell..next_cell + n).collect());
            next_cell += n;
        }
    }
    TreeSpec {
        parent,
        joint_dofs,
        cells,
        dof_count: 14,
    }
}
