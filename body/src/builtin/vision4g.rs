//! Built-in robot `vision4g`: the VStone VisiON 4G small humanoid of the teaching-by-touching
//! seeds (002 §5, 003 §3.1, 004 §III): 22 DoF, 445 mm tall, every link a box (002 Fig. 2(b)).
//!
//! Frames: x forward, y left, z up; the torso is the root. At q = 0 the robot stands straight
//! with the arms hanging down; the sole is 0.29 m below the torso centre and the head top 0.155 m
//! above it (0.445 m in all). DoF order (Fig. 3(b) of 004 has the same groups): head yaw, head
//! pitch; left arm (shoulder pitch, shoulder roll, arm yaw, elbow); right arm (same); left leg (hip
//! yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll); right leg (same).
//!
//! Sign conventions follow the right-hand rule about the joint axis: a positive pitch (about +y)
//! swings a hanging limb backwards, so a knee bends with positive angles and a leg lifts forwards
//! with a negative hip pitch; a positive roll (about +x) moves a hanging limb to the left.

use nalgebra::{Isometry3, Translation3, Unit, Vector3};

use crate::{BodyError, Geometry, Inertial, Joint, JointKind, JointLimits, Link, Robot, Shape};

/// Height of the standing robot, sole to head top (002 §5: 445 mm).
pub const HEIGHT_M: f64 = 0.445;
/// Distance from the torso centre down to the sole when standing straight.
pub const TORSO_TO_SOLE_M: f64 = 0.29;

fn boxed(name: &str, mass_kg: f64, half_extents_m: Vector3<f64>, centre_m: Vector3<f64>) -> Link {
    Link {
        name: name.into(),
        inertial: Inertial::solid_box(mass_kg, half_extents_m, centre_m),
        collision: vec![Geometry {
            origin: Isometry3::from_parts(Translation3::from(centre_m), Default::default()),
            shape: Shape::Box { half_extents_m },
        }],
    }
}

fn frame(name: &str) -> Link {
    Link {
        name: name.into(),
        inertial: Inertial::massless(),
        collision: Vec::new(),
    }
}

fn revolute(
    name: &str,
    parent: usize,
    child: usize,
    at_m: Vector3<f64>,
    axis: Unit<Vector3<f64>>,
    (lower_rad, upper_rad): (f64, f64),
) -> Joint {
    Joint {
        name: name.into(),
        parent,
        child,
        origin: Isometry3::from_parts(Translation3::from(at_m), Default::default()),
        kind: JointKind::Revolute {
            axis,
            limits: JointLimits {
                lower_rad,
                upper_rad,
                max_velocity_rad_s: 6.0,
                max_effort_nm: 1.5,
            },
        },
        dof: None,
    }
}

/// The `vision4g` robot: 12 boxes (torso, head, upper arms, forearms, thighs, shins, feet), 22 DoF.
pub fn vision4g() -> Result<Robot, BodyError> {
    let (x, y, z) = (Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis());
    let mut links = vec![boxed(
        "torso",
        0.45,
        Vector3::new(0.04, 0.06, 0.065),
        Vector3::zeros(),
    )];
    let mut joints = Vec::new();
    let add = |links: &mut Vec<Link>, link: Link| {
        links.push(link);
        links.len() - 1
    };

    // Head: yaw then pitch; the head box top is 0.155 m above the torso centre.
    let neck = add(&mut links, frame("neck"));
    let head = add(
        &mut links,
        boxed(
            "head",
            0.08,
            Vector3::new(0.035, 0.035, 0.04),
            Vector3::new(0.0, 0.0, 0.04),
        ),
    );
    joints.push(revolute(
        "head_yaw",
        0,
        neck,
        Vector3::new(0.0, 0.0, 0.065),
        z,
        (-1.6, 1.6),
    ));
    joints.push(revolute(
        "head_pitch",
        neck,
        head,
        Vector3::new(0.0, 0.0, 0.01),
        y,
        (-0.8, 0.8),
    ));

    for (side, s) in [("l", 1.0), ("r", -1.0)] {
        let shoulder = add(&mut links, frame(&format!("{side}_shoulder")));
        let upper = add(
            &mut links,
            boxed(
                &format!("{side}_upper_arm"),
                0.06,
                Vector3::new(0.02, 0.02, 0.04),
                Vector3::new(0.0, 0.0, -0.04),
            ),
        );
        let yaw = add(&mut links, frame(&format!("{side}_arm_yaw")));
        let fore = add(
            &mut links,
            boxed(
                &format!("{side}_forearm"),
                0.06,
                Vector3::new(0.02, 0.02, 0.045),
                Vector3::new(0.0, 0.0, -0.045),
            ),
        );
        joints.push(revolute(
            &format!("{side}_shoulder_pitch"),
            0,
            shoulder,
            Vector3::new(0.0, s * 0.08, 0.045),
            y,
            (-3.1, 3.1),
        ));
        joints.push(revolute(
            &format!("{side}_shoulder_roll"),
            shoulder,
            upper,
            Vector3::zeros(),
            x,
            (-3.0, 3.0),
        ));
        joints.push(revolute(
            &format!("{side}_arm_yaw"),
            upper,
            yaw,
            Vector3::new(0.0, 0.0, -0.08),
            z,
            (-1.6, 1.6),
        ));
        joints.push(revolute(
            &format!("{side}_elbow"),
            yaw,
            fore,
            Vector3::zeros(),
            y,
            (-2.4, 0.1),
        ));
    }

    for (side, s) in [("l", 1.0), ("r", -1.0)] {
        let hip_yaw = add(&mut links, frame(&format!("{side}_hip_yaw")));
        let hip_roll = add(&mut links, frame(&format!("{side}_hip_roll")));
        let thigh = add(
            &mut links,
            boxed(
                &format!("{side}_thigh"),
                0.10,
                Vector3::new(0.025, 0.025, 0.0475),
                Vector3::new(0.0, 0.0, -0.0475),
            ),
        );
        let shin = add(
            &mut links,
            boxed(
                &format!("{side}_shin"),
                0.09,
                Vector3::new(0.025, 0.025, 0.0475),
                Vector3::new(0.0, 0.0, -0.0475),
            ),
        );
        let ankle = add(&mut links, frame(&format!("{side}_ankle")));
        let foot = add(
            &mut links,
            boxed(
                &format!("{side}_foot"),
                0.07,
                Vector3::new(0.05, 0.03, 0.01),
                Vector3::new(0.01, 0.0, -0.02),
            ),
        );
        joints.push(revolute(
            &format!("{side}_hip_yaw"),
            0,
            hip_yaw,
            Vector3::new(0.0, s * 0.035, -0.07),
            z,
            (-0.8, 0.8),
        ));
        joints.push(revolute(
            &format!("{side}_hip_roll"),
            hip_yaw,
            hip_roll,
            Vector3::zeros(),
            x,
            (-0.7, 0.7),
        ));
        joints.push(revolute(
            &format!("{side}_hip_pitch"),
            hip_roll,
            thigh,
            Vector3::zeros(),
            y,
            (-1.9, 1.0),
        ));
        joints.push(revolute(
            &format!("{side}_knee"),
            thigh,
            shin,
            Vector3::new(0.0, 0.0, -0.095),
            y,
            (-0.05, 2.4),
        ));
        joints.push(revolute(
            &format!("{side}_ankle_pitch"),
            shin,
            ankle,
            Vector3::new(0.0, 0.0, -0.095),
            y,
            (-1.3, 1.3),
        ));
        joints.push(revolute(
            &format!("{side}_ankle_roll"),
            ankle,
            foot,
            Vector3::zeros(),
            x,
            (-0.7, 0.7),
        ));
    }

    Robot::new("vision4g", links, joints)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn has_22_dof_and_12_boxes() {
        let r = vision4g().unwrap();
        assert_eq!(r.dof(), 22);
        assert_eq!(
            r.links.iter().filter(|l| !l.collision.is_empty()).count(),
            12
        );
    }

    #[test]
    fn standing_height_is_445_mm() {
        let r = vision4g().unwrap();
        let poses = r.link_poses(&[0.0; 22]);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (link, pose) in r.links.iter().zip(&poses) {
            for g in &link.collision {
                if let Shape::Box { half_extents_m: h } = g.shape {
                    for c in 0..8 {
                        let sx = if c & 1 == 0 { -1.0 } else { 1.0 };
                        let sy = if c & 2 == 0 { -1.0 } else { 1.0 };
                        let sz = if c & 4 == 0 { -1.0 } else { 1.0 };
                        let p =
                            pose * g.origin * nalgebra::Point3::new(sx * h.x, sy * h.y, sz * h.z);
                        lo = lo.min(p.z);
                        hi = hi.max(p.z);
                    }
                }
            }
        }
        assert!((hi - lo - HEIGHT_M).abs() < 1e-9, "height {} m", hi - lo);
        assert!((-lo - TORSO_TO_SOLE_M).abs() < 1e-9, "sole at {lo} m");
    }
}
