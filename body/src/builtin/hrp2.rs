//! Built-in robot `hrp2-upper`: the upper body of an HRP-2-like humanoid (001 §4.2.5: U = 74
//! cells, D = 14 arm DoF).
//!
//! A static torso (root link, a box) and two 7-DoF arms: shoulder pitch, roll, yaw; elbow; wrist
//! yaw, pitch, roll. Proportions: shoulders 0.5 m apart, upper arm 0.25 m, forearm 0.25 m, hand
//! 0.15 m. At q = 0 the arms hang slightly forward (0.35 rad) and outward (0.25 rad) with the
//! elbows bent (0.6 rad), so no DoF axis — in particular not the first DoF of each arm — is
//! aligned with gravity (001 §4.2.5 relies on this for a single standing posture).
//!
//! Skin (74 cells, see [`hrp2_skin_config`]): chest 14 (2 × 7 on the torso front), each upper
//! arm 10 (2 rows × 5 columns on the front of the capsule), each forearm 10 (one ring wrapped all
//! round the capsule 3 cm wristwards of its middle, wired across the seam), each hand 10 (2 × 5
//! on the palm). The shoulder and wrist links between DoFs carry none.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::BodyError;
use crate::robot::{Geometry, Inertial, Joint, JointKind, JointLimits, Link, Robot, Shape};
use crate::skin::{Face, InterfaceConfig, PatchConfig, Region, SkinConfig};

/// Shoulder half-width (y offset of each shoulder from the torso centre).
pub const SHOULDER_HALF_WIDTH_M: f64 = 0.25;
pub const UPPER_ARM_M: f64 = 0.25;
pub const FOREARM_M: f64 = 0.25;
pub const HAND_M: f64 = 0.15;
/// Height of the torso centre above the floor.
pub const TORSO_HEIGHT_M: f64 = 1.05;

const TORSO_HALF_M: [f64; 3] = [0.12, 0.17, 0.25];
const UPPER_ARM_RADIUS_M: f64 = 0.055;
/// Centre of the forearm's ring of cells along the forearm's axis, from the middle of its straight
/// part (negative: towards the wrist).
pub const FOREARM_RING_CENTER_M: f64 = -0.03;
const FOREARM_RADIUS_M: f64 = 0.045;
const HAND_HALF_M: [f64; 3] = [0.04, 0.02, 0.075];

fn iso(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn link(name: String, inertial: Inertial, collision: Vec<Geometry>) -> Link {
    Link {
        name,
        inertial,
        collision,
    }
}

fn revolute(
    name: String,
    parent: usize,
    child: usize,
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    lower: f64,
    upper: f64,
) -> Joint {
    Joint {
        name,
        parent,
        child,
        origin,
        kind: JointKind::Revolute {
            axis: nalgebra::Unit::new_normalize(axis),
            limits: JointLimits {
                lower_rad: lower,
                upper_rad: upper,
                max_velocity_rad_s: 3.0,
                max_effort_nm: 60.0,
            },
        },
        dof: None,
    }
}

/// The `hrp2-upper` robot (torso centre at [`TORSO_HEIGHT_M`] above the floor, facing +x).
pub fn hrp2_upper() -> Result<Robot, BodyError> {
    let half = Vector3::from(TORSO_HALF_M);
    let mut links = vec![link(
        "torso".into(),
        Inertial::solid_box(30.0, half, Vector3::zeros()),
        vec![Geometry {
            origin: Isometry3::identity(),
            shape: Shape::Box {
                half_extents_m: half,
            },
        }],
    )];
    let mut joints = Vec::new();
    for (side, sy) in [("r", -1.0), ("l", 1.0)] {
        let add =
            |links: &mut Vec<Link>, name: &str, inertial: Inertial, collision: Vec<Geometry>| {
                links.push(link(format!("{side}_{name}"), inertial, collision));
                links.len() - 1
            };
        let sp = add(
            &mut links,
            "shoulder_pitch_link",
            Inertial::solid_cylinder(1.0, 0.05, 0.08, Vector3::zeros()),
            vec![],
        );
        let sr = add(
            &mut links,
            "shoulder_roll_link",
            Inertial::solid_cylinder(1.2, 0.06, 0.08, Vector3::zeros()),
            vec![Geometry {
                origin: Isometry3::identity(),
                shape: Shape::Sphere { radius_m: 0.06 },
            }],
        );
        let capsule = |r: f64, len: f64| Geometry {
            origin: iso([0.0, 0.0, -len / 2.0], [0.0; 3]),
            shape: Shape::Capsule {
                radius_m: r,
                length_m: len - 2.0 * r + 0.03,
            },
        };
        let ua = add(
            &mut links,
            "upper_arm",
            Inertial::solid_cylinder(
                2.5,
                UPPER_ARM_RADIUS_M,
                UPPER_ARM_M,
                Vector3::new(0.0, 0.0, -UPPER_ARM_M / 2.0),
            ),
            vec![capsule(UPPER_ARM_RADIUS_M, UPPER_ARM_M)],
        );
        let fa = add(
            &mut links,
            "forearm",
            Inertial::solid_cylinder(
                1.5,
                FOREARM_RADIUS_M,
                FOREARM_M,
                Vector3::new(0.0, 0.0, -FOREARM_M / 2.0),
            ),
            vec![capsule(FOREARM_RADIUS_M, FOREARM_M)],
        );
        let wy = add(
            &mut links,
            "wrist_yaw_link",
            Inertial::solid_cylinder(0.3, 0.03, 0.04, Vector3::zeros()),
            vec![],
        );
        let wp = add(
            &mut links,
            "wrist_pitch_link",
            Inertial::solid_cylinder(0.3, 0.03, 0.04, Vector3::zeros()),
            vec![],
        );
        let hh = Vector3::from(HAND_HALF_M);
        let hand = add(
            &mut links,
            "hand",
            Inertial::solid_box(0.6, hh, Vector3::new(0.0, 0.0, -HAND_M / 2.0)),
            vec![Geometry {
                origin: iso([0.0, 0.0, -HAND_HALF_M[2] - 0.01], [0.0; 3]),
                shape: Shape::Box { half_extents_m: hh },
            }],
        );
        let j = |n: &str| format!("{side}_{n}");
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        joints.push(revolute(
            j("shoulder_pitch"),
            0,
            sp,
            iso([0.0, sy * SHOULDER_HALF_WIDTH_M, 0.2], [0.0, -0.35, 0.0]),
            y,
            -3.1,
            1.0,
        ));
        joints.push(revolute(
            j("shoulder_roll"),
            sp,
            sr,
            iso([0.0; 3], [sy * 0.25, 0.0, 0.0]),
            x,
            -1.6,
            1.6,
        ));
        joints.push(revolute(
            j("shoulder_yaw"),
            sr,
            ua,
            Isometry3::identity(),
            z,
            -1.6,
            1.6,
        ));
        joints.push(revolute(
            j("elbow"),
            ua,
            fa,
            iso([0.0, 0.0, -UPPER_ARM_M], [0.0, -0.6, 0.0]),
            y,
            -2.3,
            0.5,
        ));
        joints.push(revolute(
            j("wrist_yaw"),
            fa,
            wy,
            iso([0.0, 0.0, -FOREARM_M], [0.0; 3]),
            z,
            -1.6,
            1.6,
        ));
        joints.push(revolute(
            j("wrist_pitch"),
            wy,
            wp,
            Isometry3::identity(),
            y,
            -1.3,
            1.3,
        ));
        joints.push(revolute(
            j("wrist_roll"),
            wp,
            hand,
            Isometry3::identity(),
            x,
            -1.0,
            1.0,
        ));
    }
    let mut robot = Robot::new("hrp2-upper", links, joints)?;
    robot.base_pose = iso([0.0, 0.0, TORSO_HEIGHT_M], [0.0; 3]);
    Ok(robot)
}

/// The 74-cell skin of `hrp2-upper` as patch configs (chest 14, per arm: upper arm 10, forearm 10,
/// hand 10), one interface per patch on its first cell's free port.
pub fn hrp2_skin_config() -> SkinConfig {
    let mut patches = vec![PatchConfig {
        name: "chest".into(),
        link: "torso".into(),
        geometry: 0,
        region: Region::Face {
            face: Face::PosX,
            rows: 2,
            cols: 7,
            center_m: [0.0, 0.08],
        },
        max_cells: None,
        interfaces: Vec::<InterfaceConfig>::new(),
    }];
    for side in ["r", "l"] {
        // Palms face the body's mid-plane: +y for the right hand, −y for the left.
        let palm = if side == "r" { Face::PosY } else { Face::NegY };
        let p = |name: &str, link: &str, region: Region| PatchConfig {
            name: format!("{side}_{name}"),
            link: format!("{side}_{link}"),
            geometry: 0,
            region,
            max_cells: None,
            interfaces: Vec::new(),
        };
        patches.push(p(
            "upper_arm",
            "upper_arm",
            Region::Band {
                rows: 2,
                cols: Some(5),
                center_m: 0.0,
                angle_center_rad: 0.0,
            },
        ));
        // The ring sits 3 cm from the forearm's middle towards the wrist: where an object held
        // between the arms meets the forearm in the hug's closed pose (the computer box's front
        // edge crosses it 0.15 m from the elbow; docs/GRASP.md, "The forearm ring").
        patches.push(p(
            "forearm",
            "forearm",
            Region::Band {
                rows: 1,
                cols: None,
                center_m: FOREARM_RING_CENTER_M,
                angle_center_rad: 0.0,
            },
        ));
        patches.push(p(
            "hand",
            "hand",
            Region::Face {
                face: palm,
                rows: 2,
                cols: 5,
                center_m: [0.0, 0.0],
            },
        ));
    }
    SkinConfig { patches }
}
