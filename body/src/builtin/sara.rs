//! Built-in robot `sara`: a 7-DoF torque-sensing arm in the proportions of DLR SARA / KUKA iiwa
//! (000, "Hardware overview": 7 actuated joints, a 6D force-torque sensor in the base and one in the
//! wrist, joint torque sensors).
//!
//! Link chain (all joint frames along the link's z axis, arm straight up at q = 0):
//! `sara/ft_base` (root, massless: the base F/T sensor frame at the mounting flange) → fixed →
//! `sara/base` → `sara/joint1` (z) → `sara/link1` → `sara/joint2` (y) → … → `sara/link7` → fixed →
//! `sara/ft_wrist` (massless: the wrist F/T sensor frame) → fixed → `sara/ee` (a tool flange).
//! The segment lengths are those of an iiwa R800 (0.36 + 0.42 + 0.40 + 0.126 m); the collision
//! geometry is one capsule per link around the segment between its joint and the next joint; the
//! inertials are solid cylinders of plausible masses (≈ 24 kg in total, base housing included).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::robot::{Geometry, Inertial, Joint, JointKind, JointLimits, Link, Shape};
use crate::{BodyError, Robot};

/// Name of the root link: the base force-torque sensor frame (mounting flange).
pub const FT_BASE: &str = "sara/ft_base";
/// Name of the wrist force-torque sensor frame (a massless link after the last joint).
pub const FT_WRIST: &str = "sara/ft_wrist";
/// Name of the end-effector (tool flange) link beyond the wrist sensor.
pub const EE: &str = "sara/ee";

/// Where a robot's two 6D force-torque sensors sit (000 Fig. 7). Each names a link; the sensor
/// measures the wrench transmitted between that link's parent side and the subtree rooted at it,
/// expressed in that link's frame. For the root link the "parent side" is the mounting (world).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FtSensorFrames {
    /// Link whose subtree the base sensor carries (the whole robot): usually the root.
    pub base_link: String,
    /// Link whose subtree the wrist sensor carries (everything beyond the wrist).
    pub wrist_link: String,
}

impl FtSensorFrames {
    /// The sensor frames of the built-in `sara`.
    pub fn sara() -> Self {
        Self {
            base_link: FT_BASE.into(),
            wrist_link: FT_WRIST.into(),
        }
    }
}

/// A joint configuration in which the arm is bent (no two consecutive links collinear), used as
/// the rest pose of the touch experiments.
pub const HOME_Q_RAD: [f64; 7] = [0.3, 0.6, -0.2, -1.3, 0.4, 0.9, 0.0];

/// Per segment: (length from this joint to the next, capsule radius, mass, axis of the joint that
/// starts the segment: 0 = z, 1 = y, limits in deg, max velocity deg/s, max effort Nm).
const SEGMENTS: [(f64, f64, f64, usize, f64, f64, f64); 7] = [
    (0.2025, 0.075, 4.0, 0, 170.0, 85.0, 176.0),
    (0.2045, 0.075, 4.0, 1, 120.0, 85.0, 176.0),
    (0.2155, 0.065, 3.0, 0, 170.0, 100.0, 110.0),
    (0.1845, 0.065, 2.7, 1, 120.0, 75.0, 110.0),
    (0.2155, 0.055, 1.7, 0, 170.0, 130.0, 110.0),
    (0.0810, 0.055, 1.8, 1, 120.0, 135.0, 40.0),
    (0.0450, 0.045, 0.3, 0, 175.0, 135.0, 40.0),
];

/// Height of joint 1 above the mounting flange.
const BASE_HEIGHT_M: f64 = 0.1575;

fn at_z(z_m: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(0.0, 0.0, z_m), UnitQuaternion::identity())
}

fn fixed(name: &str, parent: usize, child: usize, origin: Isometry3<f64>) -> Joint {
    Joint {
        name: name.into(),
        parent,
        child,
        origin,
        kind: JointKind::Fixed,
        dof: None,
    }
}

/// The `sara` robot, mounted upright at the world origin.
pub fn sara() -> Result<Robot, BodyError> {
    let mut links = vec![
        Link {
            name: FT_BASE.into(),
            inertial: Inertial::massless(),
            collision: vec![],
        },
        Link {
            name: "sara/base".into(),
            inertial: Inertial::solid_cylinder(
                5.0,
                0.09,
                BASE_HEIGHT_M,
                Vector3::new(0.0, 0.0, 0.5 * BASE_HEIGHT_M),
            ),
            collision: vec![Geometry {
                origin: at_z(0.5 * BASE_HEIGHT_M),
                shape: Shape::Cylinder {
                    radius_m: 0.09,
                    length_m: BASE_HEIGHT_M,
                },
            }],
        },
    ];
    let mut joints = vec![fixed("sara/base_mount", 0, 1, Isometry3::identity())];
    let mut parent_offset_m = BASE_HEIGHT_M;
    for (i, &(len, radius, mass, axis, lim_deg, vel_deg, effort)) in SEGMENTS.iter().enumerate() {
        let centre = Vector3::new(0.0, 0.0, 0.5 * len);
        // The last segment is a short cylinder (the flange housing), the others are capsules.
        let shape = if i == 6 {
            Shape::Cylinder {
                radius_m: radius,
                length_m: len,
            }
        } else {
            Shape::Capsule {
                radius_m: radius,
                length_m: len,
            }
        };
        links.push(Link {
            name: format!("sara/link{}", i + 1),
            inertial: Inertial::solid_cylinder(mass, radius, len, centre),
            collision: vec![Geometry {
                origin: at_z(0.5 * len),
                shape,
            }],
        });
        let axis = if axis == 0 {
            Vector3::z_axis()
        } else {
            Vector3::y_axis()
        };
        joints.push(Joint {
            name: format!("sara/joint{}", i + 1),
            parent: links.len() - 2,
            child: links.len() - 1,
            origin: at_z(parent_offset_m),
            kind: JointKind::Revolute {
                axis,
                limits: JointLimits {
                    lower_rad: -lim_deg.to_radians(),
                    upper_rad: lim_deg.to_radians(),
                    max_velocity_rad_s: vel_deg.to_radians(),
                    max_effort_nm: effort,
                },
            },
            dof: None,
        });
        parent_offset_m = len;
    }
    let link7 = links.len() - 1;
    links.push(Link {
        name: FT_WRIST.into(),
        inertial: Inertial::massless(),
        collision: vec![],
    });
    joints.push(fixed(
        "sara/wrist_mount",
        link7,
        link7 + 1,
        at_z(parent_offset_m),
    ));
    let (ee_radius, ee_len) = (0.04, 0.06);
    links.push(Link {
        name: EE.into(),
        inertial: Inertial::solid_cylinder(
            0.4,
            ee_radius,
            ee_len,
            Vector3::new(0.0, 0.0, 0.5 * ee_len),
        ),
        collision: vec![Geometry {
            origin: at_z(0.5 * ee_len),
            shape: Shape::Cylinder {
                radius_m: ee_radius,
                length_m: ee_len,
            },
        }],
    });
    joints.push(fixed(
        "sara/tool_mount",
        link7 + 1,
        link7 + 2,
        Isometry3::identity(),
    ));
    Robot::new("sara", links, joints)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sara_has_seven_dof_and_the_ft_frames() {
        let r = sara().unwrap();
        assert_eq!(r.dof(), 7);
        let ft = FtSensorFrames::sara();
        assert_eq!(r.link_index(&ft.base_link), Some(0));
        let w = r.link_index(&ft.wrist_link).unwrap();
        let l7 = r.link_index("sara/link7").unwrap();
        assert!(r.is_ancestor(l7, w));
        assert!(r.is_ancestor(w, r.link_index(EE).unwrap()));
    }

    #[test]
    fn sara_reach_matches_iiwa_proportions() {
        let r = sara().unwrap();
        let poses = r.link_poses(&[0.0; 7]);
        let ee = poses[r.link_index(FT_WRIST).unwrap()].translation.vector;
        // 0.1575 + 0.2025 = 0.36, + 0.42 + 0.40 + 0.126
        assert!((ee.z - 1.3060).abs() < 1e-9, "flange height {}", ee.z);
        let mass: f64 = r.links.iter().map(|l| l.inertial.mass_kg).sum();
        assert!((20.0..30.0).contains(&mass), "total mass {mass}");
    }
}
