//! A humanoid made of boxes standing on flat ground, as the teaching-by-touching seeds model it
//! (002 §2, Fig. 2(b); 003 §3.1): every box face is a virtual touch sensor, and the interface shows
//! the centre of gravity, its velocity and the torso orientation (002 §2, 004 Fig. 3(c)).
//!
//! There is no dynamics here (002 §2: "no dynamics simulation"): a posture is placed on the ground
//! kinematically, either with the lower foot flat on the floor ([`Placement::SupportFoot`]) or with a
//! given torso orientation and its lowest point on the floor ([`Placement::Oriented`]). From the
//! placed posture follow the centre of gravity, the torso roll/pitch/yaw, the links touching the
//! ground, and a coarse class: standing, squatting or lying.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::{BodyError, Robot, Shape};

/// Corners closer to the floor than this touch it.
pub const CONTACT_TOLERANCE_M: f64 = 0.002;
/// The torso counts as upright while its z axis is within this angle of the vertical.
pub const UPRIGHT_MAX_TILT_RAD: f64 = std::f64::consts::FRAC_PI_3;
/// Upright, with the torso centre lower than this fraction of its standing height: squatting.
pub const SQUAT_HEIGHT_FRACTION: f64 = 0.8;

/// One face of a box, named by its outward normal in the box frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Face {
    /// +x
    Front,
    /// −x
    Back,
    /// +y
    Left,
    /// −y
    Right,
    /// +z
    Top,
    /// −z
    Bottom,
}

impl Face {
    pub const ALL: [Face; 6] = [
        Face::Front,
        Face::Back,
        Face::Left,
        Face::Right,
        Face::Top,
        Face::Bottom,
    ];

    /// Lower-case name used in sensor names (`"r_shin/front"`).
    pub fn name(self) -> &'static str {
        match self {
            Face::Front => "front",
            Face::Back => "back",
            Face::Left => "left",
            Face::Right => "right",
            Face::Top => "top",
            Face::Bottom => "bottom",
        }
    }

    /// Outward unit normal in the box frame.
    pub fn normal(self) -> Unit<Vector3<f64>> {
        match self {
            Face::Front => Vector3::x_axis(),
            Face::Back => -Vector3::x_axis(),
            Face::Left => Vector3::y_axis(),
            Face::Right => -Vector3::y_axis(),
            Face::Top => Vector3::z_axis(),
            Face::Bottom => -Vector3::z_axis(),
        }
    }
}

/// A virtual touch sensor: one face of one collision box (003 §3.1: "each of the box faces simulates
/// a single touch sensor").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaceSensor {
    /// `"<link>/<face>"`, e.g. `"r_shin/front"`.
    pub name: String,
    pub link: usize,
    pub face: Face,
    /// Face centre in the link frame.
    pub centre_m: Point3<f64>,
    /// Outward normal in the link frame.
    pub normal: Unit<Vector3<f64>>,
}

/// How a posture is put on the floor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Placement {
    /// The foot that is lower stands flat on the floor, its sole centre at the world origin, and the
    /// torso heading (yaw) is zero.
    SupportFoot,
    /// The torso has this orientation; the lowest point of the body rests on the floor, the torso
    /// centre above the world origin.
    Oriented(UnitQuaternion<f64>),
}

/// A coarse classification of how the body rests on the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PostureClass {
    Standing,
    Squatting,
    Lying,
    /// Upright but resting on something other than a foot (e.g. kneeling).
    Other,
}

/// Which foot carries the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    Left,
    Right,
}

/// A posture placed on the floor and what follows from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Stance {
    /// World pose of every link.
    pub link_poses: Vec<Isometry3<f64>>,
    /// Centre of gravity in the world.
    pub cog_m: Point3<f64>,
    /// Torso roll, pitch, yaw (nalgebra's `euler_angles` order).
    pub torso_rpy_rad: Vector3<f64>,
    /// Links with a box corner on the floor.
    pub contacts: Vec<usize>,
    /// The foot placed flat on the floor, for [`Placement::SupportFoot`].
    pub support: Option<Side>,
    pub class: PostureClass,
}

/// A box-model humanoid: the robot, its face sensors, and which links are feet and torso.
#[derive(Debug, Clone)]
pub struct Humanoid {
    pub robot: Robot,
    pub sensors: Vec<FaceSensor>,
    left_foot: usize,
    right_foot: usize,
    standing_torso_height_m: f64,
}

fn box_corners(half: &Vector3<f64>) -> [Point3<f64>; 8] {
    let mut out = [Point3::origin(); 8];
    for (c, p) in out.iter_mut().enumerate() {
        let sx = if c & 1 == 0 { -1.0 } else { 1.0 };
        let sy = if c & 2 == 0 { -1.0 } else { 1.0 };
        let sz = if c & 4 == 0 { -1.0 } else { 1.0 };
        *p = Point3::new(sx * half.x, sy * half.y, sz * half.z);
    }
    out
}

impl Humanoid {
    /// Wrap a robot whose feet are the links `left_foot` and `right_foot` (by name). Every box face
    /// of every link becomes a sensor, in link order then [`Face::ALL`] order.
    pub fn new(robot: Robot, left_foot: &str, right_foot: &str) -> Result<Self, BodyError> {
        let find = |n: &str| {
            robot.link_index(n).ok_or_else(|| {
                BodyError::Invalid(format!("humanoid `{}`: no foot link `{n}`", robot.name))
            })
        };
        let (left_foot, right_foot) = (find(left_foot)?, find(right_foot)?);
        let mut sensors = Vec::new();
        for (li, link) in robot.links.iter().enumerate() {
            for g in &link.collision {
                if let Shape::Box { half_extents_m: h } = g.shape {
                    for face in Face::ALL {
                        let n = face.normal();
                        let local = Point3::from(n.component_mul(&h));
                        sensors.push(FaceSensor {
                            name: format!("{}/{}", link.name, face.name()),
                            link: li,
                            face,
                            centre_m: g.origin * local,
                            normal: Unit::new_normalize(g.origin.rotation * n.into_inner()),
                        });
                    }
                }
            }
        }
        if sensors.is_empty() {
            return Err(BodyError::Invalid(format!(
                "humanoid `{}` has no box faces to sense touch",
                robot.name
            )));
        }
        let mut h = Self {
            robot,
            sensors,
            left_foot,
            right_foot,
            standing_torso_height_m: 0.0,
        };
        let zero = vec![0.0; h.robot.dof()];
        h.standing_torso_height_m = h.place(&zero, Placement::SupportFoot)?.link_poses[0]
            .translation
            .z;
        Ok(h)
    }

    /// The built-in `vision4g` humanoid (22 DoF, 445 mm, 12 boxes, 72 face sensors).
    pub fn vision4g() -> Result<Self, BodyError> {
        Self::new(crate::builtin::vision4g::vision4g()?, "l_foot", "r_foot")
    }

    /// Index of the sensor called `name`.
    pub fn sensor_index(&self, name: &str) -> Option<usize> {
        self.sensors.iter().position(|s| s.name == name)
    }

    /// Names of the sensors in index order.
    pub fn sensor_names(&self) -> Vec<String> {
        self.sensors.iter().map(|s| s.name.clone()).collect()
    }

    /// Height of the torso centre when standing straight.
    pub fn standing_torso_height_m(&self) -> f64 {
        self.standing_torso_height_m
    }

    fn check_q(&self, q: &[f64]) -> Result<(), BodyError> {
        if q.len() != self.robot.dof() {
            return Err(BodyError::Invalid(format!(
                "posture has {} joint angles, robot `{}` has {} DoF",
                q.len(),
                self.robot.name,
                self.robot.dof()
            )));
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(BodyError::Invalid(format!(
                "joint angle of `{}` is not finite",
                self.robot.dof_names()[i]
            )));
        }
        Ok(())
    }

    /// World corners of every collision box, per link.
    fn corners(&self, poses: &[Isometry3<f64>]) -> Vec<(usize, Point3<f64>)> {
        let mut out = Vec::new();
        for (li, link) in self.robot.links.iter().enumerate() {
            for g in &link.collision {
                if let Shape::Box { half_extents_m: h } = g.shape {
                    for c in box_corners(&h) {
                        out.push((li, poses[li] * g.origin * c));
                    }
                }
            }
        }
        out
    }

    /// Place posture `q` on the floor.
    pub fn place(&self, q: &[f64], placement: Placement) -> Result<Stance, BodyError> {
        self.check_q(q)?;
        let local = self.robot.link_poses(q);
        let (torso_pose, support) = match placement {
            Placement::Oriented(rot) => {
                let rotated: Vec<_> = local
                    .iter()
                    .map(|p| Isometry3::from_parts(Default::default(), rot) * p)
                    .collect();
                let lowest = self
                    .corners(&rotated)
                    .iter()
                    .map(|(_, p)| p.z)
                    .fold(f64::INFINITY, f64::min);
                (
                    Isometry3::from_parts(Translation3::new(0.0, 0.0, -lowest), rot),
                    None,
                )
            }
            Placement::SupportFoot => {
                // Try each foot flat on the floor; the valid one leaves the other foot above the floor.
                let mut best: Option<(f64, Isometry3<f64>, Side)> = None;
                for (side, foot) in [(Side::Left, self.left_foot), (Side::Right, self.right_foot)] {
                    let r0 = local[foot].rotation.inverse();
                    let (_, _, yaw) = r0.euler_angles();
                    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -yaw) * r0;
                    let rotated: Vec<_> = local
                        .iter()
                        .map(|p| Isometry3::from_parts(Default::default(), rot) * p)
                        .collect();
                    let corners = self.corners(&rotated);
                    let sole = corners
                        .iter()
                        .filter(|(l, _)| *l == foot)
                        .map(|(_, p)| p.z)
                        .fold(f64::INFINITY, f64::min);
                    let lowest_other = corners
                        .iter()
                        .map(|(_, p)| p.z)
                        .fold(f64::INFINITY, f64::min);
                    // How far below the sole the rest of the body would reach (0 when this foot is lowest).
                    let penetration = sole - lowest_other;
                    let centre: Vec<_> = corners
                        .iter()
                        .filter(|(l, _)| *l == foot)
                        .map(|(_, p)| p.coords)
                        .collect();
                    let c = centre.iter().sum::<Vector3<f64>>() / centre.len() as f64;
                    let pose = Isometry3::from_parts(Translation3::new(-c.x, -c.y, -sole), rot);
                    if best
                        .as_ref()
                        .is_none_or(|(pen, _, _)| penetration < *pen - 1e-12)
                    {
                        best = Some((penetration, pose, side));
                    }
                }
                let (_, pose, side) = best.expect("two feet tried");
                (pose, Some(side))
            }
        };
        let link_poses: Vec<_> = local.iter().map(|p| torso_pose * p).collect();
        let corners = self.corners(&link_poses);
        let mut contacts: Vec<usize> = corners
            .iter()
            .filter(|(_, p)| p.z < CONTACT_TOLERANCE_M)
            .map(|(l, _)| *l)
            .collect();
        contacts.dedup();
        let mass: f64 = self.robot.links.iter().map(|l| l.inertial.mass_kg).sum();
        let cog = self
            .robot
            .links
            .iter()
            .zip(&link_poses)
            .map(|(l, p)| (p * Point3::from(l.inertial.com_m)).coords * l.inertial.mass_kg)
            .sum::<Vector3<f64>>()
            / mass;
        let (r, p, y) = link_poses[0].rotation.euler_angles();
        let up = link_poses[0].rotation * Vector3::z();
        let feet_down = contacts
            .iter()
            .any(|&l| l == self.left_foot || l == self.right_foot);
        let class = if up.z < UPRIGHT_MAX_TILT_RAD.cos() {
            PostureClass::Lying
        } else if !feet_down {
            PostureClass::Other
        } else if link_poses[0].translation.z
            < SQUAT_HEIGHT_FRACTION * self.standing_torso_height_m.max(1e-9)
            && self.standing_torso_height_m > 0.0
        {
            PostureClass::Squatting
        } else {
            PostureClass::Standing
        };
        Ok(Stance {
            link_poses,
            cog_m: Point3::from(cog),
            torso_rpy_rad: Vector3::new(r, p, y),
            contacts,
            support,
            class,
        })
    }

    /// Centre-of-gravity velocity between two stances `dt_s` apart (finite difference).
    pub fn cog_velocity_m_s(
        before: &Stance,
        after: &Stance,
        dt_s: f64,
    ) -> Result<Vector3<f64>, BodyError> {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return Err(BodyError::Invalid(format!(
                "time step {dt_s} s for the CoG velocity is not positive"
            )));
        }
        Ok((after.cog_m - before.cog_m) / dt_s)
    }

    /// World centre and outward normal of sensor `s` in a stance.
    pub fn sensor_world(
        &self,
        stance: &Stance,
        s: usize,
    ) -> Option<(Point3<f64>, Unit<Vector3<f64>>)> {
        let sensor = self.sensors.get(s)?;
        let pose = stance.link_poses.get(sensor.link)?;
        Some((
            pose * sensor.centre_m,
            Unit::new_normalize(pose.rotation * sensor.normal.into_inner()),
        ))
    }

    /// The sensor whose face centre is nearest to `point_m` (a touch on the body), or None when the
    /// nearest face centre is farther than `within_m`.
    pub fn sensor_at(
        &self,
        stance: &Stance,
        point_m: &Point3<f64>,
        within_m: f64,
    ) -> Option<usize> {
        (0..self.sensors.len())
            .filter_map(|s| {
                self.sensor_world(stance, s)
                    .map(|(c, _)| (s, (c - point_m).norm()))
            })
            .filter(|(_, d)| *d <= within_m)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(s, _)| s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v4g() -> Humanoid {
        Humanoid::vision4g().unwrap()
    }

    fn dof(h: &Humanoid, name: &str) -> usize {
        h.robot.dof_names().iter().position(|n| *n == name).unwrap()
    }

    #[test]
    fn seventy_two_face_sensors_with_unique_names() {
        let h = v4g();
        assert_eq!(h.sensors.len(), 72);
        let mut names = h.sensor_names();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 72);
        assert!(h.sensor_index("r_shin/front").is_some());
        assert!(h.sensor_index("tail/front").is_none());
    }

    #[test]
    fn straight_posture_stands_upright_on_both_feet() {
        let h = v4g();
        let s = h.place(&[0.0; 22], Placement::SupportFoot).unwrap();
        assert_eq!(s.class, PostureClass::Standing);
        assert!(s.torso_rpy_rad.norm() < 1e-9);
        let feet = [
            h.robot.link_index("l_foot").unwrap(),
            h.robot.link_index("r_foot").unwrap(),
        ];
        assert!(
            feet.iter().all(|f| s.contacts.contains(f)),
            "contacts {:?}",
            s.contacts
        );
        assert!(
            (s.link_poses[0].translation.z - crate::builtin::vision4g::TORSO_TO_SOLE_M).abs()
                < 1e-9
        );
        // The CoG is between the feet, above the floor, below the torso top.
        assert!(
            s.cog_m.y.abs() > 0.03 - 1e-9 && s.cog_m.z > 0.15 && s.cog_m.z < 0.35,
            "cog {:?}",
            s.cog_m
        );
    }

    #[test]
    fn bent_knees_squat_and_tilted_torso_lies() {
        let h = v4g();
        let mut q = vec![0.0; 22];
        for side in ["l", "r"] {
            q[dof(&h, &format!("{side}_hip_pitch"))] = -1.0;
            q[dof(&h, &format!("{side}_knee"))] = 2.0;
            q[dof(&h, &format!("{side}_ankle_pitch"))] = -1.0;
        }
        let squat = h.place(&q, Placement::SupportFoot).unwrap();
        assert_eq!(
            squat.class,
            PostureClass::Squatting,
            "torso at {}",
            squat.link_poses[0].translation.z
        );
        assert!(
            squat.torso_rpy_rad.norm() < 1e-6,
            "feet flat keep the torso upright: {:?}",
            squat.torso_rpy_rad
        );

        let on_back =
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2);
        let lying = h.place(&[0.0; 22], Placement::Oriented(on_back)).unwrap();
        assert_eq!(lying.class, PostureClass::Lying);
        assert!(
            lying.contacts.contains(&0),
            "the torso touches the floor when lying"
        );
    }

    #[test]
    fn lifting_one_leg_stands_on_the_other_and_tilting_the_ankle_tilts_the_torso() {
        let h = v4g();
        let mut q = vec![0.0; 22];
        q[dof(&h, "r_hip_pitch")] = -0.6;
        q[dof(&h, "r_knee")] = 1.2;
        q[dof(&h, "l_ankle_pitch")] = 0.2;
        let s = h.place(&q, Placement::SupportFoot).unwrap();
        assert_eq!(s.support, Some(Side::Left));
        assert!(!s.contacts.contains(&h.robot.link_index("r_foot").unwrap()));
        assert!(
            (s.torso_rpy_rad.y.abs() - 0.2).abs() < 1e-9,
            "pitch {}",
            s.torso_rpy_rad.y
        );
    }

    #[test]
    fn cog_moves_when_the_body_leans_and_sensor_lookup_finds_faces() {
        let h = v4g();
        let a = h.place(&[0.0; 22], Placement::SupportFoot).unwrap();
        let mut q = vec![0.0; 22];
        q[dof(&h, "l_ankle_pitch")] = 0.1;
        q[dof(&h, "r_ankle_pitch")] = 0.1;
        let b = h.place(&q, Placement::SupportFoot).unwrap();
        let v = Humanoid::cog_velocity_m_s(&a, &b, 0.1).unwrap();
        assert!(
            v.x.abs() > 0.01,
            "leaning moves the CoG forward or back: {v:?}"
        );
        assert!(Humanoid::cog_velocity_m_s(&a, &b, 0.0).is_err());
        let s = h.sensor_index("head/top").unwrap();
        let (c, n) = h.sensor_world(&a, s).unwrap();
        assert!((c.z - crate::builtin::vision4g::HEIGHT_M).abs() < 1e-9 && n.z > 0.99);
        assert_eq!(h.sensor_at(&a, &c, 0.01), Some(s));
        assert_eq!(h.sensor_at(&a, &Point3::new(5.0, 0.0, 0.0), 0.01), None);
        assert!(h.place(&[0.0; 3], Placement::SupportFoot).is_err());
    }
}
