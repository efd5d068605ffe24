//! Forward kinematics, Jacobians and link motions against finite differences; the hrp2-upper
//! robot's shape.

use body::builtin::builtin;
use body::builtin::hrp2::hrp2_skin_config;
use body::skin::mount_skin;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_q(robot: &body::Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..robot.dof())
        .map(|d| {
            let l = robot.limits(d);
            rng.random_range(l.lower_rad.max(-2.0)..l.upper_rad.min(2.0))
        })
        .collect()
}

#[test]
fn hrp2_upper_has_14_dof_and_74_cells() {
    let robot = builtin("hrp2-upper").unwrap();
    assert_eq!(robot.dof(), 14);
    let skin = mount_skin(&robot, &hrp2_skin_config()).unwrap();
    assert_eq!(skin.cell_count(), 74);
    let count = |link: &str| {
        let li = robot.link_index(link).unwrap();
        skin.cells().filter(|c| c.link == li).count()
    };
    assert_eq!(count("torso"), 14);
    for side in ["l", "r"] {
        for part in ["upper_arm", "forearm", "hand"] {
            assert_eq!(count(&format!("{side}_{part}")), 10, "{side}_{part}");
        }
    }
    // Every link of the robot carrying skin lies on a distinct body part moved by a distinct DoF set.
    assert!(
        robot.links.iter().all(|l| l.inertial.mass_kg > 0.0),
        "plausible masses on every link"
    );
}

#[test]
fn hrp2_default_pose_has_no_dof_axis_along_gravity() {
    let robot = builtin("hrp2-upper").unwrap();
    let poses = robot.link_poses(&vec![0.0; robot.dof()]);
    let g = robot.gravity_mps2.normalize();
    for (d, a) in robot.dof_axes_world(&poses).iter().enumerate() {
        let c = a.axis.dot(&g).abs();
        assert!(
            c < 0.99,
            "DoF {} is aligned with gravity (|cos| = {c})",
            robot.dof_names()[d]
        );
    }
    // The first DoF of each arm is far from vertical.
    for name in ["r_shoulder_pitch", "l_shoulder_pitch"] {
        let d = robot.dof_names().iter().position(|n| *n == name).unwrap();
        assert!(robot.dof_axes_world(&poses)[d].axis.dot(&g).abs() < 0.1);
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let robot = builtin("hrp2-upper").unwrap();
    let hand = robot.link_index("l_hand").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..5 {
        let q = random_q(&robot, &mut rng);
        let local = Point3::new(0.01, 0.02, -0.1);
        let p = robot.link_poses(&q)[hand] * local;
        let jac = robot.point_jacobian(&q, hand, &p);
        let h = 1e-6;
        for d in 0..robot.dof() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[d] += h;
            qm[d] -= h;
            let fd = (robot.link_poses(&qp)[hand] * local - robot.link_poses(&qm)[hand] * local)
                / (2.0 * h);
            let col = jac.column(d);
            let err = (Vector3::new(col[0], col[1], col[2]) - fd).norm();
            assert!(
                err < 1e-6,
                "DoF {d}: Jacobian column differs from finite difference by {err}"
            );
        }
    }
}

#[test]
fn link_motions_match_finite_differences() {
    let robot = builtin("hrp2-upper").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let q0 = random_q(&robot, &mut rng);
    let qd: Vec<f64> = (0..robot.dof())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let qdd: Vec<f64> = (0..robot.dof())
        .map(|_| rng.random_range(-3.0..3.0))
        .collect();
    let q_at = |t: f64| -> Vec<f64> {
        (0..robot.dof())
            .map(|d| q0[d] + qd[d] * t + 0.5 * qdd[d] * t * t)
            .collect()
    };
    let motions = robot.link_motions(&q0, &qd, &qdd);
    let h = 1e-4;
    let (pm, p0, pp) = (
        robot.link_poses(&q_at(-h)),
        robot.link_poses(&q_at(0.0)),
        robot.link_poses(&q_at(h)),
    );
    for (li, m) in motions.iter().enumerate() {
        let point = Point3::new(0.03, -0.02, 0.05);
        let (a, b, c) = (pm[li] * point, p0[li] * point, pp[li] * point);
        let r = b.coords - p0[li].translation.vector;
        let v_fd = (c - a) / (2.0 * h);
        let a_fd = (c.coords - 2.0 * b.coords + a.coords) / (h * h);
        assert!(
            (m.point_velocity(&r) - v_fd).norm() < 1e-6,
            "link {li} velocity"
        );
        assert!(
            (m.point_acceleration(&r) - a_fd).norm() < 1e-3,
            "link {li} acceleration: {} vs {}",
            m.point_acceleration(&r),
            a_fd
        );
        // Angular velocity from the rotation change.
        let w_fd = (pp[li].rotation * pm[li].rotation.inverse()).scaled_axis() / (2.0 * h);
        assert!((m.omega_rad_s - w_fd).norm() < 1e-5, "link {li} omega");
    }
}

/// A URDF that is not a tree says so: a link with two parents, a loop with no root at all, two
/// pieces joined to nothing (the corpus of `tests/fuzz/corpus/urdf` has the loop).
#[test]
fn urdfs_that_are_not_trees_say_why() {
    let link = |n: &str| {
        format!(
            r#"<link name="{n}"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>"#
        )
    };
    let joint = |n: &str, p: &str, c: &str| {
        format!(
            r#"<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
        )
    };
    let robot = |parts: &[String]| format!("<robot name=\"t\">{}</robot>", parts.concat());
    let cases = [
        (
            robot(&[
                link("a"),
                link("b"),
                link("c"),
                joint("ab", "a", "b"),
                joint("cb", "c", "b"),
            ]),
            "link `b` is the child of two joints, `ab` and `cb`",
        ),
        (
            robot(&[
                link("a"),
                link("b"),
                joint("ab", "a", "b"),
                joint("ba", "b", "a"),
            ]),
            "has a kinematic loop: every link is some joint's child",
        ),
        (
            robot(&[link("a"), link("b")]),
            "found 2 (a, b): the others are joined to nothing",
        ),
    ];
    for (text, want) in cases {
        let e = body::urdf::robot_from_urdf(&text).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
        assert_eq!(e.lines().count(), 1);
    }
}
