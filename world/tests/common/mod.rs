//! Shared helpers for the world tests.
#![allow(dead_code)]

use body::robot::{Geometry, Inertial, Joint, JointKind, JointLimits, Link, Robot, Shape};
use body::skin::{MountedCell, SkinLayout, SkinPatch, force_sensor_points};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// A robot with one revolute joint at the origin about `axis` and a rod along the link's x.
pub fn one_joint_robot(axis: Vector3<f64>) -> Robot {
    let base = Link {
        name: "base".into(),
        inertial: Inertial::massless(),
        collision: vec![],
    };
    let rod = Link {
        name: "rod".into(),
        inertial: Inertial::solid_cylinder(1.0, 0.02, 0.5, Vector3::zeros()),
        collision: vec![Geometry {
            origin: Isometry3::from_parts(
                Translation3::new(0.25, 0.0, 0.0),
                UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
            ),
            shape: Shape::Cylinder {
                radius_m: 0.02,
                length_m: 0.5,
            },
        }],
    };
    let joint = Joint {
        name: "j".into(),
        parent: 0,
        child: 1,
        origin: Isometry3::identity(),
        kind: JointKind::Revolute {
            axis: Unit::new_normalize(axis),
            limits: JointLimits {
                lower_rad: -10.0,
                upper_rad: 10.0,
                max_velocity_rad_s: 10.0,
                max_effort_nm: 10.0,
            },
        },
        dof: None,
    };
    Robot::new("one-joint", vec![base, rod], vec![joint]).expect("valid robot")
}

/// A skin of one cell on link `link` with its frame equal to the link frame shifted to `at`.
pub fn one_cell_skin(link: usize, at: Vector3<f64>) -> SkinLayout {
    SkinLayout {
        patches: vec![SkinPatch {
            name: "probe".into(),
            link,
            geometry: 0,
            wrap_columns: None,
            cells: vec![MountedCell {
                patch: 0,
                axial: (0, 0),
                link,
                pose_in_link: Isometry3::translation(at.x, at.y, at.z),
                force_points_m: force_sensor_points(),
            }],
        }],
        interfaces: vec![],
    }
}
