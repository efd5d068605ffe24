//! Can a proximity-guiding teacher bring an arm to a key pose at all? A weighted A* search in the
//! simulated teacher's own model (`engine::keypose_plan`), and the hand-run analyses behind
//! docs/GRASP.md "Teaching key poses": `cargo test --release -p engine --test teach_reachability
//! -- --ignored --nocapture` (the ignored ones, ~2.5 min in release). The search lives here, not
//! in `src/`: only these analyses use it; `hexskin teach-poses` uses one move of the model.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use body::Robot;
use engine::keypose_plan::{ArmModel, MoveParams, PlanCell};
use nalgebra::{Isometry3, Point3};
use world::scene::primitive::Primitive;

/// How the teacher searches (the analysis only).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlanParams {
    pub moves: MoveParams,
    /// Cost of changing cell (s): the fingertip goes out, round and in again.
    pub switch_cost_s: f64,
    /// Goal: every DoF of the arm within this of the target (rad).
    pub tolerance_rad: f64,
    /// Joint-space grid for the closed set (rad).
    pub grid_rad: f64,
    /// Heuristic weight (> 1: faster, less optimal).
    pub weight: f64,
    pub max_expansions: usize,
}

/// The teacher's plan: the cells to hover over, one per segment, and where it expects the arm.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    pub cells: Vec<usize>,
    /// Largest expected remaining error over the arm's DoFs at the end of the plan (rad).
    pub final_error_rad: f64,
    pub reaches_goal: bool,
    pub expansions: usize,
    /// The posture the teacher expects at the end of the plan.
    pub final_q: Vec<f64>,
}

struct Node {
    q: Vec<f64>,
    g: f64,
    parent: usize,
    /// Index into `ArmModel::cells` of the move that led here (usize::MAX at the root).
    cell: usize,
}

#[derive(PartialEq)]
struct Open {
    f: f64,
    node: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // min-heap on f, ties by node index (deterministic)
        o.f.total_cmp(&self.f).then(o.node.cmp(&self.node))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

fn key(m: &ArmModel, q: &[f64], grid: f64) -> Vec<i32> {
    m.dofs
        .iter()
        .map(|&d| (q[d] / grid).round() as i32)
        .collect()
}

/// Weighted A* from `q0` to `target` over the arm's DoFs (the other DoFs stay as they are).
/// `current`: the cell the fingertip is at now (no switch cost to stay). When the goal is not
/// found within the budget, the plan to the node nearest to it.
fn plan(m: &ArmModel, q0: &[f64], target: &[f64], current: Option<usize>, pp: &PlanParams) -> Plan {
    let mut nodes = vec![Node {
        q: q0.to_vec(),
        g: 0.0,
        parent: usize::MAX,
        cell: current
            .and_then(|c| m.cells.iter().position(|pc| pc.index == c))
            .unwrap_or(usize::MAX),
    }];
    let h = |q: &[f64]| m.error(q, target).0 / pp.moves.max_speed_rad_s;
    let mut open = BinaryHeap::new();
    open.push(Open {
        f: pp.weight * h(q0),
        node: 0,
    });
    let mut best_g: HashMap<Vec<i32>, f64> = HashMap::new();
    best_g.insert(key(m, q0, pp.grid_rad), 0.0);
    let mut nearest = (m.error(q0, target).1, 0usize);
    let mut expansions = 0;
    let mut goal = None;
    while let Some(Open { node, .. }) = open.pop() {
        let (q, g, cell) = (nodes[node].q.clone(), nodes[node].g, nodes[node].cell);
        let (_, emax) = m.error(&q, target);
        if emax < pp.tolerance_rad {
            goal = Some(node);
            break;
        }
        if expansions >= pp.max_expansions {
            break;
        }
        expansions += 1;
        for k in 0..m.cells.len() {
            let Some(q2) = m.step(&q, target, k, &pp.moves) else {
                continue;
            };
            let g2 = g + pp.moves.segment_s + if k == cell { 0.0 } else { pp.switch_cost_s };
            let key = key(m, &q2, pp.grid_rad);
            if best_g.get(&key).is_some_and(|&b| b <= g2) {
                continue;
            }
            best_g.insert(key, g2);
            let e2 = m.error(&q2, target).1;
            nodes.push(Node {
                q: q2,
                g: g2,
                parent: node,
                cell: k,
            });
            let id = nodes.len() - 1;
            if e2 < nearest.0 {
                nearest = (e2, id);
            }
            open.push(Open {
                f: g2 + pp.weight * h(&nodes[id].q),
                node: id,
            });
        }
    }
    let end = goal.unwrap_or(nearest.1);
    let mut cells = Vec::new();
    let mut i = end;
    while i != 0 {
        cells.push(m.cells[nodes[i].cell].index);
        i = nodes[i].parent;
    }
    cells.reverse();
    Plan {
        cells,
        final_error_rad: m.error(&nodes[end].q, target).1,
        reaches_goal: goal.is_some(),
        expansions,
        final_q: nodes[end].q.clone(),
    }
}

/// The grasp's key poses as shipped (`configs/grasp/machine.toml`), the teacher's targets.
fn key_pose(name: &str) -> Vec<f64> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/configs/grasp/machine.toml"
    );
    let text = std::fs::read_to_string(path).expect("machine.toml");
    let v: toml::Value = toml::from_str(&text).expect("parses");
    v["key_poses"][name]
        .as_array()
        .expect("a pose")
        .iter()
        .map(|x| x.as_float().expect("a number"))
        .collect()
}

/// The four legs of the teaching run, each from the exact previous key pose, searched with
/// `m`; one table row per leg on stderr (prefix `label`).
fn print_legs(robot: &Robot, m: &ArmModel, pp: &PlanParams, label: &str) -> [bool; 4] {
    print_legs_from(robot, m, pp, label, false)
}

/// As `print_legs`; `chained`: each leg starts where the previous plan ended (as a teaching
/// run does), not at the exact previous key pose. Returns whether each leg (open, closed,
/// pulled, home) reached its goal.
fn print_legs_from(
    robot: &Robot,
    m: &ArmModel,
    pp: &PlanParams,
    label: &str,
    chained: bool,
) -> [bool; 4] {
    let mut reached = [false; 4];
    let fa = robot.link_index("r_forearm").expect("link");
    let poses = ["home", "open", "closed", "pulled", "home"].map(key_pose);
    let mut start = poses[0].clone();
    for (i, name) in ["open", "closed", "pulled", "home"].iter().enumerate() {
        let (from, to) = (if chained { &start } else { &poses[i] }, &poses[i + 1]);
        let p = plan(m, from, to, None, pp);
        reached[i] = p.reaches_goal;
        start = p.final_q.clone();
        let at = |q: &[f64], pt: &Point3<f64>| robot.link_poses(q)[fa] * pt;
        let cart_m: Vec<f64> = [Point3::origin(), Point3::new(0.0, 0.0, -0.25)]
            .iter()
            .map(|pt| (at(&p.final_q, pt) - at(to, pt)).norm())
            .collect();
        let err: Vec<f64> = m.dofs.iter().map(|&d| to[d] - p.final_q[d]).collect();
        eprintln!(
            "| {label} | {name} | {} | {:.2} | {:.3} / {:.3} | {} | {} | {err:.2?} |",
            p.reaches_goal,
            err.iter().fold(0.0_f64, |a, e| a.max(e.abs())),
            cart_m[0],
            cart_m[1],
            p.cells.len(),
            p.expansions,
        );
    }
    reached
}

/// The what-if layout: the upper arm's ten cells as one ring over 270° with the gap towards
/// the torso, instead of 2 × 5 on the front.
fn upper_arm_ring() -> body::skin::SkinConfig {
    let mut config = body::builtin::builtin_skin("hrp2-upper").expect("skin");
    for p in config.patches.iter_mut() {
        if p.name.ends_with("upper_arm") {
            let toward_torso = if p.name.starts_with('r') { 1.0 } else { -1.0 };
            p.region = body::skin::Region::Band {
                rows: 1,
                cols: Some(10),
                center_m: 0.0,
                angle_center_rad: -toward_torso * std::f64::consts::FRAC_PI_2,
            };
        }
    }
    config
}

/// The right arm of `hrp2-upper` as the shipped teacher guides it (upper arm and forearm).
/// `cartesian`: the goal is the elbow (weight `elbow_weight`) and wrist points, else joints.
fn right_arm<'a>(
    robot: &'a Robot,
    prims: &'a [Vec<(Isometry3<f64>, Primitive)>],
    cartesian: Option<f64>,
) -> ArmModel<'a> {
    right_arm_on(
        robot,
        prims,
        cartesian,
        &body::builtin::builtin_skin("hrp2-upper").expect("built-in skin"),
    )
}

fn right_arm_on<'a>(
    robot: &'a Robot,
    prims: &'a [Vec<(Isometry3<f64>, Primitive)>],
    cartesian: Option<f64>,
    config: &body::skin::SkinConfig,
) -> ArmModel<'a> {
    let skin = body::skin::mount_skin(robot, config).expect("mounts");
    let links: Vec<usize> = ["r_upper_arm", "r_forearm"]
        .iter()
        .map(|n| robot.link_index(n).expect("link"))
        .collect();
    let cells = skin
        .cells()
        .enumerate()
        .filter(|(_, c)| links.contains(&c.link))
        .map(|(index, c)| PlanCell {
            index,
            link: c.link,
            pose_in_link: c.pose_in_link,
            seeks: false,
        })
        .collect();
    let dofs = (0..robot.dof())
        .filter(|&d| links.iter().any(|&l| robot.dof_moves_link(d, l)))
        .collect();
    let goal_points = cartesian.map_or_else(Vec::new, |we| {
        vec![
            (links[1], Point3::origin(), we),
            (links[1], Point3::new(0.0, 0.0, -0.25), 1.0),
        ]
    });
    ArmModel {
        robot,
        cells,
        dofs,
        prims,
        goal_points,
        lever_m: 0.5,
    }
}

fn params(weight: f64, max_expansions: usize) -> PlanParams {
    PlanParams {
        moves: MoveParams {
            max_speed_rad_s: 0.3,
            min_speed_rad_s: 0.03,
            gain_per_s: 1.5,
            segment_s: 0.5,
            substeps: 2,
            fingertip_radius_m: 0.012,
            hover_m: 0.05,
            clear_m: Some(0.01),
            prune_away: true,
        },
        switch_cost_s: 0.3,
        tolerance_rad: 0.03,
        grid_rad: 0.03,
        weight,
        max_expansions,
    }
}

/// Why the greedy teacher gets stuck: at home the forearm's ring of cells (one ring, 10
/// cells) moves the four arm DoFs mostly within a plane (w ≈ −Jᵀn is linear in the normal n,
/// which lies in the plane across the forearm; the per-DoF normalization of eq. 13 bends it a
/// little: singular values 2.31, 2.10, 0.49, 0.10 at home), and the upper arm's cells (front
/// only) never move the shoulder yaw or the elbow.
#[test]
fn the_arm_skin_moves_the_arm_in_few_directions() {
    let robot = body::builtin::builtin("hrp2-upper").expect("robot");
    let prims = engine::teacher_geometry::link_primitives(&robot);
    let m = right_arm(&robot, &prims, None);
    let q = vec![0.0; 14];
    let poses = robot.link_poses(&q);
    let axes = robot.dof_axes_world(&poses);
    let forearm = robot.link_index("r_forearm").expect("link");
    let mut rows = Vec::new();
    for k in 0..m.cells.len() {
        let (g, _) = m
            .evasion(&poses, &axes, k, 0.05)
            .expect("every arm cell moves");
        if m.cells[k].link == forearm {
            rows.push(g);
        } else {
            assert!(
                g[2].abs() < 1e-9 && g[3].abs() < 1e-9,
                "upper arm cell {k}: {g:?}"
            );
        }
    }
    assert_eq!(rows.len(), 10);
    let a = nalgebra::DMatrix::from_fn(rows.len(), 4, |i, j| rows[i][j]);
    let sv = a.singular_values();
    let mut sv: Vec<f64> = sv.iter().copied().collect();
    sv.sort_by(|x, y| y.total_cmp(x));
    assert!(sv[1] > 0.5, "two strong directions: {sv:?}");
    assert!(sv[2] < 0.3 * sv[0], "no strong third direction: {sv:?}");
}

/// The search works where the way exists: closed → pulled is reached (all DoFs within
/// 0.03 rad) in the model, hover points kept clear.
#[test]
fn the_teachers_model_reaches_pulled_from_closed() {
    let robot = body::builtin::builtin("hrp2-upper").expect("robot");
    let prims = engine::teacher_geometry::link_primitives(&robot);
    let m = right_arm(&robot, &prims, None);
    let p = plan(
        &m,
        &key_pose("closed"),
        &key_pose("pulled"),
        None,
        &params(5.0, 30_000),
    );
    assert!(p.reaches_goal, "{p:?}");
    assert!(p.final_error_rad < 0.03);
    assert!(!p.cells.is_empty());
}

/// What-if: the upper arm's ten cells as one ring over 270° (gap towards the torso) instead of
/// 2 × 5 on the front.
#[test]
#[ignore = "analysis"]
fn teach_reachability_upper_arm_ring() {
    let robot = body::builtin::builtin("hrp2-upper").expect("robot");
    let prims = engine::teacher_geometry::link_primitives(&robot);
    let config = upper_arm_ring();
    let mut reached = Vec::new();
    for (label, cart) in [
        ("ring, joints, hover clear", None),
        ("ring, elbow 0.3 + wrist points", Some(0.3)),
    ] {
        let m = right_arm_on(&robot, &prims, cart, &config);
        reached.push(print_legs(&robot, &m, &params(5.0, 30_000), label));
    }
    // docs/GRASP.md: closed and pulled reached, open and home not
    assert_eq!(reached[0], [false, true, true, false]);
}

/// The four legs with the wrist point as the only goal (the elbow point of `right_arm_on`'s
/// cartesian goal dropped), each from where the previous plan ended; tolerance 0.03 × lever
/// 0.5 m: the wrist within 1.5 cm.
fn wrist_legs_chained(robot: &Robot, mut m: ArmModel, label: &str) -> [bool; 4] {
    m.goal_points.retain(|g| g.2 > 0.0);
    print_legs_from(robot, &m, &params(5.0, 30_000), label, true)
}

/// What-if: goals on the wrist point only (a 3-D goal for four DoFs), legs chained, on the
/// shipped skin and with the upper arm as a ring; asserts what docs/GRASP.md states (shipped:
/// open and pulled reached, closed and home not; ring: all four).
#[test]
#[ignore = "analysis, ~7 s in release"]
fn teach_reachability_wrist_goal() {
    let robot = body::builtin::builtin("hrp2-upper").expect("robot");
    let prims = engine::teacher_geometry::link_primitives(&robot);
    let shipped = body::builtin::builtin_skin("hrp2-upper").expect("skin");
    let ring = upper_arm_ring();
    let mut reached = Vec::new();
    for (label, config) in [("shipped, wrist", &shipped), ("ring, wrist", &ring)] {
        let m = right_arm_on(&robot, &prims, Some(0.0), config);
        reached.push(wrist_legs_chained(&robot, m, label));
    }
    assert_eq!(reached[0], [true, false, true, false], "shipped skin");
    assert_eq!(reached[1], [true, true, true, true], "upper arm as a ring");
}

/// What-if behind the lead areas of the teaching file: the shipped skin with the upper arm's
/// cells seeking (a negative proximity gain, 001 eq. 14) while the forearm's evade, and the
/// other way round; the wrist as the goal, legs chained. Asserts what docs/GRASP.md states:
/// with the upper arm seeking every leg but `pulled` is reached (`closed` in 10 expansions,
/// where the evading skin misses it), with the forearm seeking all four.
#[test]
#[ignore = "analysis, ~6 s in release"]
fn teach_reachability_upper_arm_leads() {
    let robot = body::builtin::builtin("hrp2-upper").expect("robot");
    let prims = engine::teacher_geometry::link_primitives(&robot);
    let shipped = body::builtin::builtin_skin("hrp2-upper").expect("skin");
    let mut reached = Vec::new();
    for (label, lead) in [
        ("upper arm seeks, wrist", "r_upper_arm"),
        ("forearm seeks, wrist", "r_forearm"),
    ] {
        let lead = robot.link_index(lead).expect("link");
        let mut m = right_arm_on(&robot, &prims, Some(0.0), &shipped);
        for c in m.cells.iter_mut() {
            c.seeks = c.link == lead;
        }
        reached.push(wrist_legs_chained(&robot, m, label));
    }
    assert_eq!(reached[0], [true, true, false, true], "upper arm seeks");
    assert_eq!(reached[1], [true, true, true, true], "forearm seeks");
}

/// The figures of docs/GRASP.md ("a search in the teacher's model"):
/// `cargo test --release -p engine --test teach_reachability -- --ignored --nocapture`.
#[test]
#[ignore = "analysis, ~2 min in release; prints the table of docs/GRASP.md"]
fn teach_reachability() {
    let robot = body::builtin::builtin("hrp2-upper").expect("robot");
    let prims = engine::teacher_geometry::link_primitives(&robot);
    let runs: [(&str, Option<f64>, PlanParams); 3] = [
        ("joints, hover clear", None, params(5.0, 30_000)),
        ("joints, no clearance, no pruning", None, {
            let p = params(2.0, 300_000);
            PlanParams {
                moves: MoveParams {
                    clear_m: None,
                    prune_away: false,
                    ..p.moves
                },
                ..p
            }
        }),
        ("elbow 0.3 + wrist points", Some(0.3), params(5.0, 30_000)),
    ];
    for (label, cart, pp) in runs {
        // docs/GRASP.md: only pulled (from closed) is reached, whatever the search
        let reached = print_legs(&robot, &right_arm(&robot, &prims, cart), &pp, label);
        assert_eq!(reached, [false, false, true, false], "{label}");
    }
}
