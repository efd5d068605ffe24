//! End-to-end checks of the exploration drivers against a small analytic robot written in the
//! test (tests/common/robot.rs): velocity servo with lag, accelerometer noise, 10-bit
//! quantization, random latency, 2 % sample loss, arrival out of sampling order.

mod common;

use common::robot::{
    Robot, SimSettings, hrp2_like_arms, run, sara_like_arm, torso_head_arms,
    vertical_first_axis_arm,
};
use nalgebra::{UnitQuaternion, Vector3};
use selforg::{
    ActivityMatrix, ExplorerConfig, KinematicTree, NamedPose, PatternConfig, RelativeThreshold,
    SensoryMotorMap, SignMethod, SmmExplorer, StructuralExplorer, StructureError, extract_tree,
};

/// Ground truth from the model: which DoF moves which cell, then the same extraction.
fn true_activity(robot: &Robot) -> ActivityMatrix {
    let rows: Vec<(u16, Vec<bool>)> = robot
        .cells
        .iter()
        .map(|c| {
            (
                c.id,
                (0..robot.dofs.len())
                    .map(|d| robot.moves(d, c.link))
                    .collect(),
            )
        })
        .collect();
    ActivityMatrix::from_rows(robot.dofs.len(), &rows).unwrap()
}

fn true_tree(robot: &Robot) -> KinematicTree {
    extract_tree(&true_activity(robot)).unwrap()
}

fn explore(robot: &Robot, seed: u64) -> (selforg::ExplorationResult, f64) {
    explore_with(robot, seed, ExplorerConfig::default())
}

fn explore_with(
    robot: &Robot,
    seed: u64,
    config: ExplorerConfig,
) -> (selforg::ExplorationResult, f64) {
    let n = robot.dofs.len();
    let mut x = StructuralExplorer::new(config, n).unwrap();
    let settings = SimSettings {
        seed,
        ..Default::default()
    };
    let (t_end, _) = run(robot, &vec![0.0; n], &mut x, &settings);
    (x.finish().unwrap(), t_end)
}

#[test]
fn torso_with_head_and_two_arms_is_recovered_exactly() {
    let robot = torso_head_arms(7);
    let truth = true_tree(&robot);
    assert_eq!((truth.body_parts.len(), truth.joints.len()), (7, 6));
    for seed in 1..=3 {
        let (result, t_end) = explore(&robot, seed);
        assert!(
            result.empty_dofs.is_empty(),
            "seed {seed}: {:?}",
            result.empty_dofs
        );
        assert!(
            result.unmeasured.is_empty(),
            "seed {seed}: {:?}",
            result.unmeasured
        );
        assert_eq!(
            result.matrix,
            true_activity(&robot),
            "seed {seed}:\n{}",
            result.matrix.to_text()
        );
        let tree = extract_tree(&result.matrix).unwrap();
        assert!(tree.same_structure(&truth), "seed {seed}:\n{tree}");
        // 1.5 s + 16 moves × 2 s + drain.
        assert!((result.duration_s - 33.55).abs() < 1e-9);
        assert!((t_end - result.duration_s).abs() < 0.01, "{t_end}");
    }
    let tree = truth;
    // The shoulders' two DoFs merge into one joint each; the torso is an inner node.
    assert!(tree.joints.iter().any(|j| j.dofs == vec![2, 3]));
    assert!(tree.joints.iter().any(|j| j.dofs == vec![5, 6]));
    assert_eq!(tree.leaves.len(), 3);
    assert_eq!(tree.inner.len(), 1);
    assert_eq!(tree.limbs.len(), 4);
}

#[test]
fn hrp2_like_upper_body_tree_is_exact_in_ten_seeds_within_seventy_seconds() {
    let robot = hrp2_like_arms(1);
    assert_eq!((robot.cells.len(), robot.dofs.len()), (74, 14));
    let truth = true_tree(&robot);
    // Torso, and per arm: upper arm, forearm, hand; joints {0,1,2} {3} {4,5,6} per arm.
    assert_eq!((truth.body_parts.len(), truth.joints.len()), (7, 6));
    assert!(truth.joints.iter().any(|j| j.dofs == vec![7, 8, 9]));
    let truth_am = true_activity(&robot);
    let mut exact = 0;
    let (mut lowest_moved, mut highest_still) = (f64::INFINITY, 0.0f64);
    for seed in 1..=10 {
        let (result, t_end) = explore(&robot, 100 + seed);
        assert!(t_end <= 70.0, "{t_end}");
        for (row, &id) in result.matrix.cell_ids().iter().enumerate() {
            for d in 0..14 {
                let change = result.max_change_mps2[row][d];
                if truth_am.get(id, d) == Some(true) {
                    lowest_moved = lowest_moved.min(change);
                } else {
                    highest_still = highest_still.max(change);
                }
            }
        }
        let ok = extract_tree(&result.matrix).is_ok_and(|t| t.same_structure(&truth));
        if !ok {
            eprintln!(
                "seed {seed}: {:?}\n{}",
                extract_tree(&result.matrix).err(),
                result.matrix.to_text()
            );
        }
        exact += usize::from(ok);
    }
    eprintln!(
        "hrp2-like: {exact}/10 exact; smallest change of a moved cell {lowest_moved:.3} m/s², largest of a still one {highest_still:.3} m/s² (lth 0.1)"
    );
    assert_eq!(exact, 10);
}

#[test]
fn the_margin_to_the_threshold_is_wide_on_moved_cells_and_small_on_still_ones() {
    let robot = torso_head_arms(7);
    let (result, _) = explore(&robot, 11);
    let truth = true_activity(&robot);
    let (mut lowest_moved, mut highest_still) = (f64::INFINITY, 0.0f64);
    for (row, &id) in result.matrix.cell_ids().iter().enumerate() {
        for d in 0..robot.dofs.len() {
            let change = result.max_change_mps2[row][d];
            if truth.get(id, d) == Some(true) {
                lowest_moved = lowest_moved.min(change);
            } else {
                highest_still = highest_still.max(change);
            }
        }
    }
    // A 0.1 rad step about a horizontal axis changes the gravity direction by ≈ 0.98 m/s².
    assert!(lowest_moved > 0.5, "{lowest_moved}");
    assert!(highest_still < 0.05, "{highest_still}");
}

#[test]
fn a_first_axis_aligned_with_gravity_is_detected_and_solved_by_lying() {
    let mut robot = vertical_first_axis_arm(3);
    let truth = true_tree(&robot);
    let (standing, _) = explore(&robot, 5);
    assert_eq!(standing.empty_dofs, vec![0]);
    assert!(standing.needs_second_orientation());
    assert_eq!(
        extract_tree(&standing.matrix).unwrap_err(),
        StructureError::EmptyColumns { dofs: vec![0] }
    );
    // Lay the static base on its side: now DoF 0 is horizontal, DoFs 1 and 2 are vertical.
    robot.base = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let (lying, _) = explore(&robot, 6);
    // DoF 0 now shows on every cell it moves. (DoFs 1 and 2 are vertical at the start, but the
    // incremental run tilts them by the step of DoF 0, so their columns may be partly filled.)
    assert!(!lying.empty_dofs.contains(&0));
    let truth_am = true_activity(&robot);
    for &id in lying.matrix.cell_ids() {
        assert_eq!(lying.matrix.get(id, 0), truth_am.get(id, 0), "cell {id}");
    }
    let both = standing.matrix.or(&lying.matrix).unwrap();
    assert!(both.empty_dofs().is_empty());
    let tree = extract_tree(&both).unwrap();
    assert!(tree.same_structure(&truth), "{tree}");
    assert_eq!(tree.joints.len(), 3);
    assert_eq!(tree.limbs.len(), 1);
}

#[test]
fn a_relative_threshold_fills_slightly_tilted_columns_cleanly() {
    // Lying, DoFs 1 and 2 are vertical at the start and tilted only by the 0.1 rad step of DoF 0
    // during the incremental run: a change of ≈ 0.1 m/s², right at the fixed lth.
    let mut robot = vertical_first_axis_arm(3);
    robot.base = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let config = ExplorerConfig {
        relative_threshold: Some(RelativeThreshold::default()),
        ..Default::default()
    };
    for seed in 1..=3 {
        let (lying, _) = explore_with(&robot, seed, config.clone());
        assert_eq!(
            lying.matrix,
            true_activity(&robot),
            "seed {seed}:\n{}",
            lying.matrix.to_text()
        );
    }
    // Standing, the floor keeps the truly vertical DoF 0 empty.
    robot.base = UnitQuaternion::identity();
    let (standing, _) = explore_with(&robot, 4, config);
    assert_eq!(standing.empty_dofs, vec![0]);
}

#[test]
fn sara_like_arm_standing_up_is_solved_by_a_lying_run() {
    let mut robot = sara_like_arm(2);
    let truth_am = true_activity(&robot);
    let truth = true_tree(&robot);
    assert_eq!(truth.joints.len(), 7);
    let config = ExplorerConfig {
        relative_threshold: Some(RelativeThreshold::default()),
        ..Default::default()
    };
    // Standing: DoF 0 is vertical; the other columns are found, DoF 2 only through the tilt of
    // the incremental run, a change of ≈ 0.1 m/s² (with the fixed lth its column is partial:
    // 4–9 of its 15 cells in 5 seeds tried), hence the relative threshold here.
    let (standing, _) = explore_with(&robot, 31, config.clone());
    assert_eq!(standing.empty_dofs, vec![0]);
    for &id in standing.matrix.cell_ids() {
        for d in 1..7 {
            assert_eq!(
                standing.matrix.get(id, d),
                truth_am.get(id, d),
                "cell {id} DoF {d}"
            );
        }
    }
    // Lying on the side, about an axis parallel to the pitch axes: every axis is horizontal.
    robot.base = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    let (lying, _) = explore_with(&robot, 32, config);
    assert_eq!(lying.matrix, truth_am);
    let tree = extract_tree(&standing.matrix.or(&lying.matrix).unwrap()).unwrap();
    assert!(tree.same_structure(&truth), "{tree}");
    assert_eq!((tree.leaves.len(), tree.limbs.len()), (1, 1));
}

#[test]
fn the_same_seed_gives_the_same_result() {
    let robot = vertical_first_axis_arm(3);
    let (a, _) = explore(&robot, 9);
    let (b, _) = explore(&robot, 9);
    assert_eq!(a, b);
    let (c, _) = explore(&robot, 10);
    assert_ne!(a.max_change_mps2, c.max_change_mps2);
}

/// Explore the map of the torso robot in two poses; returns the raw map, the sign agreement
/// and the mean absolute error against the Jacobian truth over entries with |truth| > 0.2.
fn explore_map(sign_method: SignMethod) -> (SensoryMotorMap, Robot, f64, f64, usize) {
    let robot = torso_head_arms(7);
    let n = robot.dofs.len();
    let poses = vec![
        NamedPose {
            name: "home".into(),
            joints_rad: vec![0.0; n],
        },
        NamedPose {
            name: "open".into(),
            joints_rad: vec![0.1, 0.2, -0.4, -0.6, -0.5, -0.4, 0.6, -0.5],
        },
    ];
    let config = PatternConfig {
        sign_method,
        ..Default::default()
    };
    let mut x = SmmExplorer::new(config, n, poses).unwrap();
    let settings = SimSettings {
        seed: 21,
        sample_period_s: 0.004,
        ..Default::default()
    };
    run(&robot, &vec![0.0; n], &mut x, &settings);
    let result = x.finish().unwrap();
    assert!(result.unmeasured.is_empty(), "{:?}", result.unmeasured);
    let map = result.map;
    assert_eq!(map.tiles.len(), 2);
    let (mut agree, mut total, mut abs_error) = (0usize, 0usize, 0.0);
    for tile in &map.tiles {
        let truth = robot.true_weights(&tile.pose_rad);
        for (i, cell) in robot.cells.iter().enumerate() {
            let row = map.row_of(cell.id).unwrap();
            for (d, &t) in truth[i].iter().enumerate() {
                if t.abs() > 0.2 {
                    total += 1;
                    let ok = tile.weights[row][d].signum() == t.signum();
                    agree += usize::from(ok);
                    abs_error += (tile.weights[row][d] - t).abs();
                }
            }
        }
    }
    let agreement = agree as f64 / total as f64;
    let mean_abs_error = abs_error / total as f64;
    eprintln!(
        "SMM {sign_method:?}: {agree}/{total} signs agree ({:.1} %), mean |error| {mean_abs_error:.3}",
        100.0 * agreement
    );
    (map, robot, agreement, mean_abs_error, total)
}

#[test]
fn eq_11_sign_is_right_far_from_the_axes_but_flips_near_them() {
    let (_, _, agreement, _, total) = explore_map(SignMethod::FirstExtremum);
    assert!(total > 40, "{total}");
    // Documented weakness: near an axis the rotated gravity term outweighs the tangential one.
    assert!(agreement > 0.8, "{agreement}");
}

#[test]
fn sensory_motor_map_signs_agree_with_the_jacobian() {
    let (map, robot, agreement, mean_abs_error, total) = explore_map(SignMethod::EdgeJump);
    let am = true_activity(&robot);
    assert!(total > 40, "{total}");
    assert!(mean_abs_error < 0.15, "{mean_abs_error}");
    assert!(agreement >= 0.95, "{agreement}");
    // The tile poses are the measured poses, close to the targets.
    let open = map.tile("open").unwrap();
    assert!((open.pose_rad[3] + 0.6).abs() < 0.01, "{:?}", open.pose_rad);
    assert_eq!(map.nearest_tile(&[0.05; 8]).unwrap().name, "home");

    // Decoupled (eq. 13): base cells and cells not moved by a DoF carry no weight for it; every
    // row is cut or has unit length.
    let decoupled = map.decoupled(&am, 0.2).unwrap();
    for tile in &decoupled.tiles {
        for (row, &id) in decoupled.cell_ids.iter().enumerate() {
            let w = &tile.weights[row];
            for (d, &wd) in w.iter().enumerate() {
                if am.get(id, d) == Some(false) {
                    assert_eq!(wd, 0.0);
                }
            }
            let norm = w.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(norm == 0.0 || (norm - 1.0).abs() < 1e-9, "{norm}");
        }
    }
    let text = decoupled.to_json();
    assert_eq!(SensoryMotorMap::from_json(&text).unwrap(), decoupled);
}

#[test]
fn hrp2_like_map_over_four_key_poses_agrees_with_the_jacobian() {
    let robot = hrp2_like_arms(1);
    let arm = |sp: f64, sr: f64, e: f64| [sp, sr, 0.0, e, 0.0, 0.0, 0.0];
    let both =
        |r: [f64; 7], l: [f64; 7]| -> Vec<f64> { r.iter().chain(l.iter()).copied().collect() };
    let poses = vec![
        NamedPose {
            name: "home".into(),
            joints_rad: vec![0.0; 14],
        },
        NamedPose {
            name: "open".into(),
            joints_rad: both(arm(-0.6, -0.5, -0.2), arm(-0.6, 0.5, -0.2)),
        },
        NamedPose {
            name: "closed".into(),
            joints_rad: both(arm(-0.9, 0.3, -0.6), arm(-0.9, -0.3, -0.6)),
        },
        NamedPose {
            name: "pulled".into(),
            joints_rad: both(arm(-0.5, 0.2, -1.2), arm(-0.5, -0.2, -1.2)),
        },
    ];
    let mut x = SmmExplorer::new(PatternConfig::default(), 14, poses).unwrap();
    let settings = SimSettings {
        seed: 5,
        sample_period_s: 0.004,
        ..Default::default()
    };
    run(&robot, &[0.0; 14], &mut x, &settings);
    let result = x.finish().unwrap();
    let map = result.map;
    // Truth rows in the map's cell order (the model's cells are in ascending ID order).
    let ids: Vec<u16> = robot.cells.iter().map(|c| c.id).collect();
    assert_eq!(map.cell_ids, ids);
    let truth: Vec<Vec<Vec<f64>>> = map
        .tiles
        .iter()
        .map(|t| robot.true_weights(&t.pose_rad))
        .collect();
    let scores = map.score(&truth, 0.2).unwrap();
    eprintln!(
        "hrp2-like SMM, 4 poses, {:.1} s: {} entries, sign agreement {:.1} %, mean |error| {:.3}",
        result.duration_s,
        scores.entries,
        100.0 * scores.sign_agreement,
        scores.mean_abs_error
    );
    assert!(scores.entries > 500, "{scores:?}");
    assert!(scores.sign_agreement >= 0.95, "{scores:?}");
}

#[test]
fn the_same_seed_gives_the_same_map_bytes() {
    let (a, ..) = explore_map(SignMethod::EdgeJump);
    let (b, ..) = explore_map(SignMethod::EdgeJump);
    assert_eq!(a.to_json(), b.to_json());
}
