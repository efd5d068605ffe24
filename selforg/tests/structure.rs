//! Structure extraction (001 §4.2.2–4.2.4) on hand-made activity matrices, error cases included,
//! and a property test over random tree robots with permuted cells and DoFs.

mod common;

use common::{TreeSpec, hrp2_like};
use proptest::prelude::*;
use selforg::{
    ActivityMatrix, StructureError, extract_tree, extract_tree_observable,
    is_strictly_lower_triangular,
};

#[test]
fn hrp2_like_two_arms_give_nine_body_parts_and_eight_joints() {
    let spec = hrp2_like();
    let am = spec.activity();
    assert_eq!((am.cell_count(), am.dof_count()), (74, 14));
    let tree = extract_tree(&am).unwrap();
    assert_eq!(tree.body_parts.len(), 9);
    assert_eq!(tree.joints.len(), 8);
    assert_eq!(tree.canonical_joints(), spec.canonical());
    assert_eq!(
        tree.body_parts[tree.root].cells,
        (1..=10).collect::<Vec<u16>>()
    );
    assert!(is_strictly_lower_triangular(&tree.merged));
    // Two leaves (the fingers), no inner node, two limbs of four joints from the torso.
    assert_eq!(tree.leaves.len(), 2);
    assert!(tree.inner.is_empty());
    assert_eq!(tree.limbs.len(), 2);
    for limb in &tree.limbs {
        assert_eq!(limb.parts[0], tree.root);
        assert_eq!(limb.joints.len(), 4);
        assert!(tree.leaves.contains(limb.parts.last().unwrap()));
    }
    let shoulder = tree
        .joints
        .iter()
        .find(|j| j.dofs == vec![0, 1, 2])
        .unwrap();
    assert_eq!(shoulder.parent_part, tree.root);
    let text = tree.to_text();
    assert!(
        text.contains("joint") && text.contains("DoF 0, 1, 2") && text.contains("(root)"),
        "{text}"
    );
    assert!(text.contains("9 body parts, 8 joints, 2 limbs"), "{text}");
}

/// Forearm (root) → wrist (2 DoF) → palm → three fingers of two phalanges each.
fn hand() -> TreeSpec {
    TreeSpec {
        parent: vec![0, 0, 1, 2, 1, 4, 1, 6],
        joint_dofs: vec![
            vec![],
            vec![0, 1],
            vec![2],
            vec![3],
            vec![4],
            vec![5],
            vec![6],
            vec![7],
        ],
        cells: vec![
            vec![50, 51],
            vec![10, 11, 12],
            vec![20],
            vec![21],
            vec![30],
            vec![31, 32],
            vec![40],
            vec![41],
        ],
        dof_count: 8,
    }
}

#[test]
fn branching_hand_has_the_palm_as_inner_node_and_four_limbs() {
    let spec = hand();
    let tree = extract_tree(&spec.activity()).unwrap();
    assert_eq!(tree.canonical_joints(), spec.canonical());
    let palm = tree
        .body_parts
        .iter()
        .position(|b| b.cells == vec![10, 11, 12])
        .unwrap();
    assert_eq!(tree.inner, vec![palm]);
    assert_eq!(tree.leaves.len(), 3);
    assert_eq!(tree.joints_of_part(palm).len(), 4);
    assert_eq!(tree.limbs.len(), 4);
    let from_palm: Vec<_> = tree.limbs.iter().filter(|l| l.parts[0] == palm).collect();
    assert_eq!(from_palm.len(), 3);
    assert!(from_palm.iter().all(|l| l.joints.len() == 2));
    let arm = tree.limbs.iter().find(|l| l.parts[0] == tree.root).unwrap();
    assert_eq!(arm.parts, vec![tree.root, palm]);
}

#[test]
fn a_tree_survives_json_and_a_broken_one_is_refused() {
    let tree = extract_tree(&hand().activity()).unwrap();
    let text = serde_json::to_string(&tree).unwrap();
    let back: selforg::KinematicTree = serde_json::from_str(&text).unwrap();
    assert_eq!(back, tree);
    let broken = text.replacen("\"child_part\":1", "\"child_part\":99", 1);
    assert_ne!(broken, text);
    let e = serde_json::from_str::<selforg::KinematicTree>(&broken).unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");
}

#[test]
fn a_body_part_without_cells_is_named() {
    // root --0--> X (no cells) --1--> A, X --2--> B.
    let am = ActivityMatrix::from_strings(3, &[(1, "000"), (2, "110"), (3, "101")]).unwrap();
    let e = extract_tree(&am).unwrap_err();
    assert_eq!(
        e,
        StructureError::BodyPartWithoutCells {
            cells: vec![2],
            joints: vec![vec![0], vec![1]]
        }
    );
    assert!(
        e.to_string().contains("[2]") && e.to_string().contains("no cell"),
        "{e}"
    );
}

#[test]
fn a_closed_loop_is_named_with_its_branches() {
    // A on DoF 0, B on DoF 1, C moves with both: C closes a loop between the two branches.
    let am =
        ActivityMatrix::from_strings(2, &[(1, "00"), (2, "10"), (3, "01"), (4, "11")]).unwrap();
    let e = extract_tree(&am).unwrap_err();
    assert_eq!(
        e,
        StructureError::ClosedLoop {
            cells: vec![4],
            branches: vec![vec![0], vec![1]]
        }
    );
    assert!(e.to_string().contains("closed loop"), "{e}");
    // The same loop with an own joint of C: found at the connectivity step.
    let am =
        ActivityMatrix::from_strings(3, &[(1, "000"), (2, "100"), (3, "010"), (4, "111")]).unwrap();
    assert_eq!(
        extract_tree(&am).unwrap_err(),
        StructureError::ClosedLoop {
            cells: vec![4],
            branches: vec![vec![0], vec![1]]
        }
    );
}

#[test]
fn an_unsortable_matrix_is_named() {
    // DoF 2 moves C (under DoF 0) and E (under DoF 1): no tree has that.
    let am = ActivityMatrix::from_strings(
        3,
        &[(1, "000"), (2, "100"), (3, "010"), (4, "101"), (5, "011")],
    )
    .unwrap();
    let e = extract_tree(&am).unwrap_err();
    assert_eq!(
        e,
        StructureError::Unsortable {
            cells: vec![5],
            joints: vec![vec![1], vec![2]]
        }
    );
    assert!(e.to_string().contains("not sortable"), "{e}");
}

#[test]
fn a_missing_parent_is_named() {
    // C is moved by DoFs 1 and 2, but no body part is moved by DoF 1 alone.
    let am =
        ActivityMatrix::from_strings(3, &[(1, "000"), (2, "100"), (3, "110"), (4, "011")]).unwrap();
    let e = extract_tree(&am).unwrap_err();
    assert!(
        matches!(e, StructureError::NoParent { ref cells, .. } if cells == &vec![4]),
        "{e}"
    );
}

#[test]
fn empty_columns_and_empty_matrix_are_errors() {
    let am = ActivityMatrix::from_strings(3, &[(1, "000"), (2, "100"), (3, "101")]).unwrap();
    assert_eq!(
        extract_tree(&am).unwrap_err(),
        StructureError::EmptyColumns { dofs: vec![1] }
    );
    let am = ActivityMatrix::zeros(&[], 2).unwrap();
    assert_eq!(
        extract_tree(&am).unwrap_err(),
        StructureError::EmptyMatrix { cells: 0, dofs: 2 }
    );
}

#[test]
fn the_observable_tree_leaves_empty_columns_out_and_lists_them() {
    // DoF 1 moved no cell: the tree is the chain of DoFs 0 and 2, as without the column.
    let am = ActivityMatrix::from_strings(3, &[(1, "000"), (2, "100"), (3, "101")]).unwrap();
    let (tree, unobservable) = extract_tree_observable(&am).unwrap();
    assert_eq!(unobservable, vec![1]);
    let without = ActivityMatrix::from_strings(2, &[(1, "00"), (2, "10"), (3, "11")]).unwrap();
    let reference = extract_tree(&without).unwrap();
    assert_eq!(tree.joints.len(), reference.joints.len());
    let dofs: Vec<Vec<usize>> = tree.joints.iter().map(|j| j.dofs.clone()).collect();
    assert_eq!(
        dofs,
        vec![vec![0], vec![2]],
        "DoF indices are the original ones"
    );
    assert!(is_strictly_lower_triangular(&tree.merged));
    // Nothing observed, or no DoF at all (a single rigid link): one body part with every cell.
    let none = ActivityMatrix::from_strings(2, &[(1, "00"), (2, "00")]).unwrap();
    let rigid = ActivityMatrix::from_strings(0, &[(1, ""), (2, "")]).unwrap();
    for (am, listed) in [(none, vec![0, 1]), (rigid, vec![])] {
        let (tree, unobservable) = extract_tree_observable(&am).unwrap();
        assert_eq!(unobservable, listed);
        assert_eq!(tree.body_parts.len(), 1);
        assert!(tree.joints.is_empty() && tree.root_has_cells());
        assert_eq!(tree.body_parts[0].cells, vec![1, 2]);
    }
    let no_cells = ActivityMatrix::zeros(&[], 0).unwrap();
    assert_eq!(
        extract_tree_observable(&no_cells).unwrap_err(),
        StructureError::EmptyMatrix { cells: 0, dofs: 0 }
    );
}

/// A random tree: parents, DoF groups and cells, then DoF indices and cell IDs permuted.
fn random_tree() -> impl Strategy<Value = TreeSpec> {
    (2usize..14)
        .prop_flat_map(|parts| {
            (
                Just(parts),
                proptest::collection::vec(any::<prop::sample::Index>(), parts),
                proptest::collection::vec(1usize..4, parts),
                proptest::collection::vec(1usize..5, parts),
                any::<u64>(),
            )
        })
        .prop_map(
            |(parts, parent_pick, dof_sizes, cell_sizes, shuffle_seed)| {
                use rand::seq::SliceRandom;
                use rand::{Rng, SeedableRng};
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(shuffle_seed);
                let parent: Vec<usize> = (0..parts)
                    .map(|p| if p == 0 { 0 } else { parent_pick[p].index(p) })
                    .collect();
                let dof_count: usize = dof_sizes[1..].iter().sum();
                let mut dof_perm: Vec<usize> = (0..dof_count).collect();
                dof_perm.shuffle(&mut rng);
                let mut next = 0;
                let mut joint_dofs = vec![vec![]];
                for &n in &dof_sizes[1..] {
                    joint_dofs.push(dof_perm[next..next + n].to_vec());
                    next += n;
                }
                let total_cells: usize = cell_sizes.iter().sum();
                let mut ids = std::collections::BTreeSet::new();
                while ids.len() < total_cells {
                    ids.insert(rng.random::<u16>());
                }
                let mut ids: Vec<u16> = ids.into_iter().collect();
                ids.shuffle(&mut rng);
                let mut cells = Vec::new();
                let mut next = 0;
                for &n in &cell_sizes {
                    cells.push(ids[next..next + n].to_vec());
                    next += n;
                }
                TreeSpec {
                    parent,
                    joint_dofs,
                    cells,
                    dof_count,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn random_trees_are_recovered_exactly(spec in random_tree()) {
        let tree = extract_tree(&spec.activity()).unwrap();
        prop_assert_eq!(tree.canonical_joints(), spec.canonical());
        prop_assert!(is_strictly_lower_triangular(&tree.merged));
        prop_assert_eq!(tree.body_parts.len(), tree.joints.len() + 1);
        // Every joint lies on exactly one limb.
        let mut on_limbs: Vec<usize> = tree.limbs.iter().flat_map(|l| l.joints.clone()).collect();
        on_limbs.sort_unstable();
        prop_assert_eq!(on_limbs, (0..tree.joints.len()).collect::<Vec<_>>());
        // Leaves are exactly the non-root parts without children in the spec.
        let spec_leaves = (1..spec.parent.len()).filter(|&p| !spec.parent[1..].contains(&p)).count();
        prop_assert_eq!(tree.leaves.len(), spec_leaves);
    }

    #[test]
    fn removing_the_cells_of_an_inner_body_part_is_an_error(spec in random_tree()) {
        // Drop the cells of a non-root body part that has a child: the tree can no longer be exact.
        let Some(hidden) = (1..spec.parent.len()).find(|&p| spec.parent[1..].contains(&p)) else {
            return Ok(());
        };
        let mut broken = spec.clone();
        broken.cells[hidden].clear();
        match extract_tree(&broken.activity()) {
            Err(StructureError::BodyPartWithoutCells { .. }) => {}
            Ok(tree) => {
                // One child: the two joints merge into one, so the tree differs from the truth.
                prop_assert!(tree.canonical_joints() != spec.canonical());
                prop_assert_eq!(tree.joints.len(), spec.parent.len() - 2);
            }
            Err(e) => prop_assert!(false, "unexpected error {}", e),
        }
    }
}

/// No cell stays still for every DoF: the base carries no skin. The root is a body part without
/// cells, and the tree below it is the one the cells show (cell 2 on joint 0 from the base, cell
/// 3 on joint 1 from cell 2's part).
#[test]
fn a_base_without_cells_becomes_a_root_without_cells() {
    let am = ActivityMatrix::from_strings(2, &[(2, "10"), (3, "11")]).unwrap();
    let tree = extract_tree(&am).unwrap();
    assert!(!tree.root_has_cells());
    assert_eq!(tree.body_parts.len(), 3);
    assert!(tree.body_parts[tree.root].cells.is_empty());
    let rows = tree.rows();
    assert_eq!(rows.len(), 2);
    assert_eq!((rows[0].dofs.clone(), rows[0].parent), (vec![0], tree.root));
    assert_eq!(tree.body_parts[rows[0].child].cells, vec![2]);
    assert_eq!(rows[1].dofs, vec![1]);
    assert_eq!(rows[1].parent, rows[0].child);
    assert_eq!(tree.body_parts[rows[1].child].cells, vec![3]);
    // a skinned base gives the same joints, with its cells on the root
    let skinned = ActivityMatrix::from_strings(2, &[(1, "00"), (2, "10"), (3, "11")]).unwrap();
    let t2 = extract_tree(&skinned).unwrap();
    assert!(t2.root_has_cells());
    assert_eq!(t2.rows(), rows);
}
