//! Prismatic joints: the pose, the point Jacobian, the link motions and the twists of a DoF that
//! translates, each checked against finite differences of the forward kinematics on a chain where a
//! rotation comes before the slide (so the Coriolis term of the slide shows), and the URDF import.

use body::dynamics::Kinematics;
use body::{Inertial, Joint, JointKind, JointLimits, Link, Robot, robot_from_urdf};
use nalgebra::{Isometry3, Point3, Translation3, Unit, Vector3};

fn limits(lower: f64, upper: f64) -> JointLimits {
    JointLimits {
        lower_rad: lower,
        upper_rad: upper,
        max_velocity_rad_s: 1.0,
        max_effort_nm: 10.0,
    }
}

fn link(name: &str) -> Link {
    Link {
        name: name.into(),
        inertial: Inertial::solid_box(0.5, Vector3::new(0.05, 0.05, 0.05), Vector3::zeros()),
        collision: Vec::new(),
    }
}

/// base → turn (revolute about z) → arm → slide (prismatic along the arm's x) → carriage →
/// tilt (revolute about y) → tip.
fn chain() -> Robot {
    let joint = |name: &str, parent, child, xyz: [f64; 3], kind| Joint {
        name: name.into(),
        parent,
        child,
        origin: Isometry3::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            nalgebra::UnitQuaternion::identity(),
        ),
        kind,
        dof: None,
    };
    Robot::new(
        "slider",
        vec![link("base"), link("arm"), link("carriage"), link("tip")],
        vec![
            joint(
                "turn",
                0,
                1,
                [0.0, 0.0, 0.3],
                JointKind::Revolute {
                    axis: Vector3::z_axis(),
                    limits: limits(-3.0, 3.0),
                },
            ),
            joint(
                "slide",
                1,
                2,
                [0.2, 0.0, 0.0],
                JointKind::Prismatic {
                    axis: Unit::new_normalize(Vector3::new(1.0, 0.0, 0.0)),
                    limits: limits(0.0, 0.4),
                },
            ),
            joint(
                "tilt",
                2,
                3,
                [0.1, 0.0, 0.0],
                JointKind::Revolute {
                    axis: Vector3::y_axis(),
                    limits: limits(-1.0, 1.0),
                },
            ),
        ],
    )
    .unwrap()
}

/// A point fixed on the tip link, in its frame.
const ON_TIP: [f64; 3] = [0.05, 0.02, -0.03];

fn tip_point(robot: &Robot, q: &[f64]) -> Point3<f64> {
    robot.link_poses(q)[3] * Point3::from(Vector3::from(ON_TIP))
}

#[test]
fn the_slide_translates_its_child_along_the_turned_axis() {
    let r = chain();
    assert_eq!(r.dof(), 3);
    assert!(r.is_prismatic(1) && !r.is_prismatic(0));
    let a = r.link_poses(&[0.0, 0.0, 0.0])[2].translation.vector;
    let b = r.link_poses(&[0.0, 0.25, 0.0])[2].translation.vector;
    assert!((b - a - Vector3::new(0.25, 0.0, 0.0)).norm() < 1e-12);
    // turned by 90°, the slide moves along world y, and the rotation of the carriage is unchanged
    let turned = r.link_poses(&[std::f64::consts::FRAC_PI_2, 0.25, 0.0]);
    let base = r.link_poses(&[std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
    let d = turned[2].translation.vector - base[2].translation.vector;
    assert!((d - Vector3::new(0.0, 0.25, 0.0)).norm() < 1e-12, "{d}");
    assert!(turned[2].rotation.angle_to(&base[2].rotation) < 1e-12);
    assert_eq!(r.limits(1).upper_rad, 0.4);
}

#[test]
fn the_point_jacobian_matches_finite_differences() {
    let r = chain();
    let q = [0.7, 0.15, -0.4];
    let p = tip_point(&r, &q);
    let jac = r.point_jacobian(&q, 3, &p);
    let h = 1e-6;
    for d in 0..3 {
        let (mut qp, mut qm) = (q, q);
        qp[d] += h;
        qm[d] -= h;
        let fd = (tip_point(&r, &qp) - tip_point(&r, &qm)) / (2.0 * h);
        let col = jac.column(d);
        assert!(
            (fd - Vector3::new(col[0], col[1], col[2])).norm() < 1e-7,
            "DoF {d}: {fd} vs {col}"
        );
    }
    // the slide's column is its world axis; its generalized force is the force along it
    let axes = r.dof_axes_world(&r.link_poses(&q));
    assert!(axes[1].prismatic);
    let f = Vector3::new(3.0, -2.0, 1.0);
    assert!((axes[1].generalized_force(&p, &f) - axes[1].axis.dot(&f)).abs() < 1e-12);
    assert_eq!(axes[1].angular(), Vector3::zeros());
}

#[test]
fn link_motions_match_finite_differences_coriolis_included() {
    let r = chain();
    let (q0, qd, qdd) = ([0.3, 0.1, 0.2], [1.2, 0.5, -0.7], [0.4, -0.9, 0.6]);
    let at =
        |t: f64| -> [f64; 3] { std::array::from_fn(|d| q0[d] + qd[d] * t + 0.5 * qdd[d] * t * t) };
    let h = 1e-4;
    let (pm, p0, pp) = (
        tip_point(&r, &at(-h)),
        tip_point(&r, &at(0.0)),
        tip_point(&r, &at(h)),
    );
    let vel_fd = (pp - pm) / (2.0 * h);
    let acc_fd = (pp.coords - 2.0 * p0.coords + pm.coords) / (h * h);
    let m = r.link_motions(&q0, &qd, &qdd);
    let tip = r.link_poses(&q0)[3];
    let rel = p0 - Point3::from(tip.translation.vector);
    let vel = m[3].point_velocity(&rel);
    let acc = m[3].point_acceleration(&rel);
    assert!((vel - vel_fd).norm() < 1e-6, "{vel} vs {vel_fd}");
    assert!((acc - acc_fd).norm() < 1e-4, "{acc} vs {acc_fd}");
    // the twists of the dynamics give the same point velocity
    let k = Kinematics::new(&r, &q0, &qd);
    let v = k.velocities[3];
    let w = Vector3::new(v[0], v[1], v[2]);
    let v0 = Vector3::new(v[3], v[4], v[5]);
    assert!((v0 + w.cross(&p0.coords) - vel_fd).norm() < 1e-6);
}

#[test]
fn urdf_prismatic_joints_load_with_their_limits_and_bad_ones_are_named() {
    let urdf = |limit: &str| {
        format!(
            r#"<robot name="g"><link name="palm"/><link name="finger"/>
            <joint name="finger_joint" type="prismatic"><parent link="palm"/><child link="finger"/>
            <axis xyz="0 1 0"/>{limit}</joint></robot>"#
        )
    };
    let r = robot_from_urdf(&urdf(
        r#"<limit lower="0" upper="0.04" effort="20" velocity="0.2"/>"#,
    ))
    .unwrap();
    assert_eq!(r.dof(), 1);
    assert!(r.is_prismatic(0));
    assert_eq!((r.limits(0).lower_rad, r.limits(0).upper_rad), (0.0, 0.04));
    assert_eq!(r.limits(0).max_velocity_rad_s, 0.2);
    // lower above upper is Bullet's free joint: unlimited
    let free = robot_from_urdf(&urdf(
        r#"<limit lower="0.05" upper="0.01" effort="20" velocity="0.2"/>"#,
    ))
    .unwrap();
    assert!(free.limits(0).lower_rad.is_infinite() && free.limits(0).upper_rad.is_infinite());
    // no range at all (a <limit> without lower and upper reads as 0 to 0): refused
    let e = robot_from_urdf(&urdf(r#"<limit effort="20" velocity="0.2"/>"#))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("finger_joint") && e.contains("not a range"),
        "{e}"
    );
}
