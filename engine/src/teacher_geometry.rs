//! Ground truth the simulated teacher sees (never the robot): the robot's collision geometry as
//! primitives, clearances between the fingertips and the links, and how a cell's proximity
//! evasion would turn the arm.

use body::Robot;
use control::reaction::ModalityGain;
use nalgebra::{DVector, Isometry3, Point3, Vector3};
use world::physics::{World, vcnl4010_signal};
use world::scene::primitive::Primitive;

/// The robot's collision geometry as primitives, per link (the skin height added, as the world's
/// contacts use it).
pub fn link_primitives(robot: &Robot) -> Vec<Vec<(Isometry3<f64>, Primitive)>> {
    robot
        .links
        .iter()
        .map(|l| {
            l.collision
                .iter()
                .filter_map(|g| Some((g.origin, world::physics::inflated(&g.shape, SKIN_M)?)))
                .collect()
        })
        .collect()
}

/// Skin height over the links' geometry the teacher keeps clear of: the cells on their foam,
/// plus 2 mm.
pub const SKIN_M: f64 = body::skin::MOUNT_HEIGHT_M + 0.002;

/// Distance from a world point to the robot's surface (negative inside).
pub fn clearance(
    prims: &[Vec<(Isometry3<f64>, Primitive)>],
    poses: &[Isometry3<f64>],
    p: &Point3<f64>,
) -> f64 {
    clearance_but(prims, poses, p, usize::MAX)
}

/// [`clearance`] to every link but `skip`.
pub fn clearance_but(
    prims: &[Vec<(Isometry3<f64>, Primitive)>],
    poses: &[Isometry3<f64>],
    p: &Point3<f64>,
    skip: usize,
) -> f64 {
    let mut best = f64::INFINITY;
    for (li, parts) in prims.iter().enumerate() {
        if li == skip {
            continue;
        }
        for (origin, prim) in parts {
            let local = (poses[li] * origin).inverse_transform_point(p);
            best = best.min(prim.signed_distance(&local));
        }
    }
    best
}

/// Is the straight segment a → b at least `r` away from the robot everywhere?
pub fn segment_clear(
    prims: &[Vec<(Isometry3<f64>, Primitive)>],
    poses: &[Isometry3<f64>],
    a: &Point3<f64>,
    b: &Point3<f64>,
    r: f64,
) -> bool {
    let n = (((b - a).norm() / 0.005).ceil() as usize).max(1);
    (0..=n).all(|i| {
        let p = a + (b - a) * (i as f64 / n as f64);
        clearance(prims, poses, &p) >= r
    })
}

/// What the teacher expects the robot to do when it hovers in front of cell `ci`: evade along
/// the cell's inward normal, i.e. move the joints along w = −n·J_d / Σ|R^T J_d| (the ground
/// truth of the map's weights, 001 eq. 12), normalized (eq. 13). Zero when no DoF moves the cell.
pub fn evasion_direction(world: &World, ci: usize, q: &[f64]) -> DVector<f64> {
    let robot = world.robot();
    let link = world.skin().cells().nth(ci).map(|c| c.link).unwrap_or(0);
    let axes = robot.dof_axes_world(&robot.link_poses(q));
    evasion_weights(robot, &axes, link, &world.cell_poses()[ci])
}

/// [`evasion_direction`] for a cell on `link` at world pose `pose`, given the DoF axes
/// (`Robot::dof_axes_world`): w_d = −n·J_d / Σ|R^T J_d|, normalized over all DoFs (001 eq. 12–13).
pub fn evasion_weights(
    robot: &Robot,
    axes: &[body::robot::DofAxis],
    link: usize,
    pose: &Isometry3<f64>,
) -> DVector<f64> {
    let p = Point3::from(pose.translation.vector);
    let mut w = DVector::zeros(robot.dof());
    for (d, axis) in axes.iter().enumerate() {
        if !robot.dof_moves_link(d, link) {
            continue;
        }
        let v: Vector3<f64> = pose.rotation.inverse() * axis.velocity_at(&p);
        let sum = v.x.abs() + v.y.abs() + v.z.abs();
        if sum > 1e-9 {
            w[d] = -v.z / sum;
        }
    }
    let n = w.norm();
    if n > 1e-9 { w / n } else { w }
}

/// Distance in front of a cell at which the VCNL4010 response minus the threshold, times the
/// gain, gives `omega_rad_s` (inverse of [`vcnl4010_signal`]).
pub fn distance_for_speed(omega_rad_s: f64, g: &ModalityGain) -> f64 {
    let rho = (g.threshold + omega_rad_s / g.gain).clamp(1e-4, 1.0);
    let d0 = world::physics::sensors::PROXIMITY_HALF_DISTANCE_M;
    let d = d0 * (1.0 / rho.sqrt() - 1.0);
    debug_assert!((vcnl4010_signal(Some(d)) - rho).abs() < 1e-9 || d <= 0.0);
    d
}
