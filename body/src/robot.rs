//! Kinematic trees of revolute, prismatic and fixed joints: links, joints, inertials, collision
//! geometry, and forward kinematics.
//!
//! Conventions (URDF-like): `links[0]` is the root (the static reference body part: torso or base);
//! every other link has exactly one parent joint; joints are stored in topological order (a joint's
//! parent link is the root or the child of an earlier joint). A joint's `origin` is the pose of the
//! joint frame in the parent link frame at q = 0; the child link frame coincides with the joint frame
//! rotated by `q` (rad) about `axis`, or for a prismatic joint moved by `q` (m) along it. Revolute
//! and prismatic joints are numbered 0..dof in joint order (`Joint::dof`).

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::BodyError;

/// A geometric primitive in its own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A box centred at the origin with the given half extents.
    Box { half_extents_m: Vector3<f64> },
    /// A cylinder along z, centred at the origin.
    Cylinder { radius_m: f64, length_m: f64 },
    /// A capsule along z (cylinder of `length_m` plus two hemispheres), centred at the origin.
    Capsule { radius_m: f64, length_m: f64 },
    /// A sphere centred at the origin.
    Sphere { radius_m: f64 },
    /// A triangle mesh.
    Mesh {
        vertices_m: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    },
}

/// A shape placed in a link frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Geometry {
    /// Pose of the shape frame in the link frame.
    pub origin: Isometry3<f64>,
    pub shape: Shape,
}

/// Mass properties of a link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Inertial {
    pub mass_kg: f64,
    /// Centre of mass in the link frame.
    pub com_m: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in link-frame axes.
    pub inertia_kgm2: Matrix3<f64>,
}

impl Inertial {
    /// A massless link (fixed frames, sensor frames).
    pub fn massless() -> Self {
        Self {
            mass_kg: 0.0,
            com_m: Vector3::zeros(),
            inertia_kgm2: Matrix3::zeros(),
        }
    }

    /// A solid box of `mass_kg` with the given half extents, centred at `com_m`.
    pub fn solid_box(mass_kg: f64, half_extents_m: Vector3<f64>, com_m: Vector3<f64>) -> Self {
        let (a, b, c) = (
            2.0 * half_extents_m.x,
            2.0 * half_extents_m.y,
            2.0 * half_extents_m.z,
        );
        let k = mass_kg / 12.0;
        Self {
            mass_kg,
            com_m,
            inertia_kgm2: Matrix3::from_diagonal(&Vector3::new(
                k * (b * b + c * c),
                k * (a * a + c * c),
                k * (a * a + b * b),
            )),
        }
    }

    /// A solid cylinder along z of `mass_kg`, centred at `com_m`.
    pub fn solid_cylinder(mass_kg: f64, radius_m: f64, length_m: f64, com_m: Vector3<f64>) -> Self {
        let ixx = mass_kg * (3.0 * radius_m * radius_m + length_m * length_m) / 12.0;
        let izz = mass_kg * radius_m * radius_m / 2.0;
        Self {
            mass_kg,
            com_m,
            inertia_kgm2: Matrix3::from_diagonal(&Vector3::new(ixx, ixx, izz)),
        }
    }
}

/// A rigid body part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Link {
    pub name: String,
    pub inertial: Inertial,
    /// Collision geometry in the link frame; the skin is mounted on these surfaces.
    pub collision: Vec<Geometry>,
}

/// Motion limits of a joint. The field names carry the revolute units; for a prismatic joint
/// the same fields hold metres, m/s and newtons (the joint's own position unit, as in URDF).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub max_velocity_rad_s: f64,
    pub max_effort_nm: f64,
}

/// What a joint does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum JointKind {
    /// Rotation by q about `axis` (in the joint frame).
    Revolute {
        axis: Unit<Vector3<f64>>,
        limits: JointLimits,
    },
    /// Translation by q (m) along `axis` (in the joint frame).
    Prismatic {
        axis: Unit<Vector3<f64>>,
        limits: JointLimits,
    },
    /// A rigid connection.
    Fixed,
}

impl JointKind {
    /// The axis and limits of a moving joint (None for a fixed one).
    pub fn moving(&self) -> Option<(Unit<Vector3<f64>>, JointLimits)> {
        match self {
            JointKind::Revolute { axis, limits } | JointKind::Prismatic { axis, limits } => {
                Some((*axis, *limits))
            }
            JointKind::Fixed => None,
        }
    }

    pub fn is_prismatic(&self) -> bool {
        matches!(self, JointKind::Prismatic { .. })
    }
}

/// A DoF's joint axis in world coordinates, and what moving it does to a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DofAxis {
    /// The unit axis.
    pub axis: Unit<Vector3<f64>>,
    /// A point on the axis (the joint frame's origin).
    pub point: Point3<f64>,
    /// Translation along the axis (a prismatic joint) instead of rotation about it.
    pub prismatic: bool,
}

impl DofAxis {
    /// Velocity of a point moved by this DoF at unit rate: the DoF's column of the point's
    /// linear Jacobian (axis × (p − point), or the axis itself for a translation).
    pub fn velocity_at(&self, p: &Point3<f64>) -> Vector3<f64> {
        if self.prismatic {
            self.axis.into_inner()
        } else {
            self.axis.cross(&(p - self.point))
        }
    }

    /// Angular velocity at unit rate (zero for a translation).
    pub fn angular(&self) -> Vector3<f64> {
        if self.prismatic {
            Vector3::zeros()
        } else {
            self.axis.into_inner()
        }
    }

    /// The generalized force (N·m, or N for a translation) of a force `force_n` at `p`: J_dᵀ f.
    pub fn generalized_force(&self, p: &Point3<f64>, force_n: &Vector3<f64>) -> f64 {
        self.velocity_at(p).dot(force_n)
    }
}

/// A joint between a parent and a child link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    /// Pose of the joint frame in the parent link frame at q = 0.
    pub origin: Isometry3<f64>,
    pub kind: JointKind,
    /// Index of this joint's degree of freedom in q (revolute joints only).
    pub dof: Option<usize>,
}

/// A DoF that follows another (URDF `<mimic>`: a linkage or a second finger on one motor):
/// `q[dof] = multiplier · q[source] + offset`. The source is never itself a mimic (chains are
/// resolved when the robot is built), and the world moves the DoF only with its source.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mimic {
    pub dof: usize,
    pub source: usize,
    pub multiplier: f64,
    pub offset: f64,
}

/// A robot: a tree of links connected by joints, mounted at `base_pose` in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// Pose of the root link in the world (the static reference body part).
    pub base_pose: Isometry3<f64>,
    /// Gravity in the world frame.
    pub gravity_mps2: Vector3<f64>,
    /// For each link, the index of its parent joint (None for the root).
    parent_joint: Vec<Option<usize>>,
    dof_joint: Vec<usize>,
    /// The DoFs that follow others, in DoF order ([`Robot::set_mimics`]).
    #[serde(default)]
    mimics: Vec<Mimic>,
}

impl Robot {
    /// Build and validate a robot. Links are referred to by index; `joints[i].dof` is assigned here.
    pub fn new(
        name: impl Into<String>,
        links: Vec<Link>,
        mut joints: Vec<Joint>,
    ) -> Result<Self, BodyError> {
        let name = name.into();
        if links.is_empty() {
            return Err(BodyError::Invalid(format!("robot `{name}` has no links")));
        }
        let mut parent_joint = vec![None; links.len()];
        let mut reached = vec![false; links.len()];
        reached[0] = true;
        let mut dof_joint = Vec::new();
        for (ji, j) in joints.iter_mut().enumerate() {
            if j.parent >= links.len() || j.child >= links.len() {
                return Err(BodyError::Invalid(format!(
                    "joint `{}` names a link that does not exist",
                    j.name
                )));
            }
            if !reached[j.parent] {
                return Err(BodyError::Invalid(format!(
                    "joint `{}`: parent link `{}` is not reached from the root before it (joints must be in tree order)",
                    j.name, links[j.parent].name
                )));
            }
            if j.child == 0 || parent_joint[j.child].is_some() {
                return Err(BodyError::Invalid(format!(
                    "joint `{}`: link `{}` already has a parent (closed loop or second root)",
                    j.name, links[j.child].name
                )));
            }
            parent_joint[j.child] = Some(ji);
            reached[j.child] = true;
            j.dof = match j.kind {
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    dof_joint.push(ji);
                    Some(dof_joint.len() - 1)
                }
                JointKind::Fixed => None,
            };
        }
        if let Some(i) = reached.iter().position(|r| !r) {
            return Err(BodyError::Invalid(format!(
                "link `{}` is not connected to the root",
                links[i].name
            )));
        }
        Ok(Self {
            name,
            links,
            joints,
            base_pose: Isometry3::identity(),
            gravity_mps2: Vector3::new(0.0, 0.0, -9.81),
            parent_joint,
            dof_joint,
            mimics: Vec::new(),
        })
    }

    /// Make DoFs follow others, each given as `(dof, source, multiplier, offset)` with `source`
    /// possibly a mimic itself: chains are resolved to a source that moves on its own. A DoF
    /// that mimics itself, twice, or around a loop is an error naming it.
    pub fn set_mimics(&mut self, given: &[(usize, usize, f64, f64)]) -> Result<(), BodyError> {
        let n = self.dof();
        let names = self
            .dof_names()
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>();
        let mut of: Vec<Option<(usize, f64, f64)>> = vec![None; n];
        for &(d, src, k, o) in given {
            if d >= n || src >= n || d == src || !(k.is_finite() && o.is_finite()) {
                return Err(BodyError::Invalid(format!(
                    "mimic joint `{}`: the joint it follows must be another moving joint, with a \
                     finite multiplier and offset",
                    names.get(d).map_or("?", |s| s.as_str())
                )));
            }
            if of[d].replace((src, k, o)).is_some() {
                return Err(BodyError::Invalid(format!(
                    "joint `{}` mimics twice",
                    names[d]
                )));
            }
        }
        let mut mimics = Vec::new();
        for d in 0..n {
            let Some((mut src, mut k, mut o)) = of[d] else {
                continue;
            };
            let mut steps = 0;
            while let Some((s2, k2, o2)) = of[src] {
                // q_src = k2 q_s2 + o2, so q_d = k (k2 q_s2 + o2) + o
                (src, k, o) = (s2, k * k2, k * o2 + o);
                steps += 1;
                if steps > n {
                    return Err(BodyError::Invalid(format!(
                        "mimic joint `{}`: the joints it follows mimic each other around a loop",
                        names[d]
                    )));
                }
            }
            mimics.push(Mimic {
                dof: d,
                source: src,
                multiplier: k,
                offset: o,
            });
        }
        self.mimics = mimics;
        Ok(())
    }

    /// The DoFs that follow others.
    pub fn mimics(&self) -> &[Mimic] {
        &self.mimics
    }

    /// What DoF `d` follows, if it is a mimic.
    pub fn mimic_of(&self, d: usize) -> Option<&Mimic> {
        self.mimics.iter().find(|m| m.dof == d)
    }

    /// Where mimic `m` stands when its source is at `q[m.source]` (within its limits).
    pub fn mimic_position(&self, m: &Mimic, q: &[f64]) -> f64 {
        let l = self.limits(m.dof);
        (m.multiplier * q[m.source] + m.offset).clamp(l.lower_rad, l.upper_rad)
    }

    /// `q` with every mimic DoF set from its source.
    pub fn follow_mimics(&self, q: &mut [f64]) {
        for m in &self.mimics {
            q[m.dof] = self.mimic_position(m, q);
        }
    }

    /// Number of degrees of freedom (revolute and prismatic joints).
    pub fn dof(&self) -> usize {
        self.dof_joint.len()
    }

    /// The joint that moves DoF `d`.
    pub fn dof_joint(&self, d: usize) -> &Joint {
        &self.joints[self.dof_joint[d]]
    }

    /// The parent joint of a link (None for the root).
    pub fn parent_joint(&self, link: usize) -> Option<usize> {
        self.parent_joint[link]
    }

    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Names of the DoF joints in q order.
    pub fn dof_names(&self) -> Vec<&str> {
        self.dof_joint
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// Limits of DoF `d` (rad, or m for a prismatic DoF).
    pub fn limits(&self, d: usize) -> JointLimits {
        match self.dof_joint(d).kind.moving() {
            Some((_, limits)) => limits,
            None => unreachable!("DoF joints move"),
        }
    }

    /// Is DoF `d` a translation (prismatic joint)?
    pub fn is_prismatic(&self, d: usize) -> bool {
        self.dof_joint(d).kind.is_prismatic()
    }

    /// Is link `ancestor` on the path from the root to `link` (inclusive)?
    pub fn is_ancestor(&self, ancestor: usize, mut link: usize) -> bool {
        loop {
            if link == ancestor {
                return true;
            }
            match self.parent_joint[link] {
                Some(j) => link = self.joints[j].parent,
                None => return false,
            }
        }
    }

    /// Does DoF `d` move link `link` (is its joint, or the joint of a DoF that mimics it, between
    /// the root and the link)?
    pub fn dof_moves_link(&self, d: usize, link: usize) -> bool {
        self.is_ancestor(self.dof_joint(d).child, link)
            || self
                .mimics
                .iter()
                .any(|m| m.source == d && self.is_ancestor(self.dof_joint(m.dof).child, link))
    }

    /// The transform a joint applies at position `q` (joint origin, then the rotation about the
    /// axis or the translation along it).
    pub fn joint_transform(&self, joint: usize, q: &[f64]) -> Isometry3<f64> {
        let j = &self.joints[joint];
        match (&j.kind, j.dof) {
            (JointKind::Revolute { axis, .. }, Some(d)) => {
                j.origin
                    * Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(axis, q[d]),
                    )
            }
            (JointKind::Prismatic { axis, .. }, Some(d)) => {
                j.origin * Translation3::from(axis.into_inner() * q[d])
            }
            _ => j.origin,
        }
    }

    /// World pose of every link for joint positions `q` (length `dof()`).
    pub fn link_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(
            q.len(),
            self.dof(),
            "q has {} entries, robot `{}` has {} DoF",
            q.len(),
            self.name,
            self.dof()
        );
        let mut poses = vec![self.base_pose; self.links.len()];
        for (ji, j) in self.joints.iter().enumerate() {
            poses[j.child] = poses[j.parent] * self.joint_transform(ji, q);
        }
        poses
    }

    /// World axis, a point on it and the kind of motion of every DoF, from link poses computed
    /// by `link_poses`.
    pub fn dof_axes_world(&self, poses: &[Isometry3<f64>]) -> Vec<DofAxis> {
        self.dof_joint
            .iter()
            .map(|&ji| {
                let j = &self.joints[ji];
                let frame = poses[j.child];
                let axis = j.kind.moving().map_or(Vector3::z_axis(), |(a, _)| a);
                DofAxis {
                    axis: Unit::new_normalize(frame.rotation * axis.into_inner()),
                    point: Point3::from(frame.translation.vector),
                    prismatic: j.kind.is_prismatic(),
                }
            })
            .collect()
    }

    /// Linear-velocity Jacobian (3 × dof, column-major rows x,y,z) of a point fixed on `link`, given
    /// in world coordinates, at joint positions `q`.
    pub fn point_jacobian(
        &self,
        q: &[f64],
        link: usize,
        point_world_m: &Point3<f64>,
    ) -> nalgebra::DMatrix<f64> {
        let poses = self.link_poses(q);
        let axes = self.dof_axes_world(&poses);
        let mut jac = nalgebra::DMatrix::zeros(3, self.dof());
        for (d, axis) in axes.iter().enumerate() {
            if self.dof_moves_link(d, link) {
                jac.set_column(d, &axis.velocity_at(point_world_m));
            }
        }
        jac
    }
}

/// Spatial motion of a link frame, in world coordinates: angular velocity and acceleration of the
/// link, linear velocity and acceleration of the link-frame origin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinkMotion {
    pub omega_rad_s: Vector3<f64>,
    pub alpha_rad_s2: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
    pub accel_mps2: Vector3<f64>,
}

impl LinkMotion {
    /// A link at rest.
    pub fn rest() -> Self {
        Self {
            omega_rad_s: Vector3::zeros(),
            alpha_rad_s2: Vector3::zeros(),
            vel_mps: Vector3::zeros(),
            accel_mps2: Vector3::zeros(),
        }
    }

    /// Velocity of a point rigidly attached to the link; `r_m` is the world vector from the link
    /// origin to the point.
    pub fn point_velocity(&self, r_m: &Vector3<f64>) -> Vector3<f64> {
        self.vel_mps + self.omega_rad_s.cross(r_m)
    }

    /// Acceleration of a point rigidly attached to the link (world frame): origin acceleration plus
    /// the tangential term α×r (001 eq. 1) and the centripetal term ω×(ω×r) (001 eq. 2).
    pub fn point_acceleration(&self, r_m: &Vector3<f64>) -> Vector3<f64> {
        self.accel_mps2
            + self.alpha_rad_s2.cross(r_m)
            + self.omega_rad_s.cross(&self.omega_rad_s.cross(r_m))
    }
}

impl Robot {
    /// World pose of every link, written into `out` (no allocation once `out` has capacity).
    pub fn link_poses_into(&self, q: &[f64], out: &mut Vec<Isometry3<f64>>) {
        assert_eq!(
            q.len(),
            self.dof(),
            "q has {} entries, robot `{}` has {} DoF",
            q.len(),
            self.name,
            self.dof()
        );
        out.clear();
        out.resize(self.links.len(), self.base_pose);
        for (ji, j) in self.joints.iter().enumerate() {
            out[j.child] = out[j.parent] * self.joint_transform(ji, q);
        }
    }

    /// World axis of joint `joint` given link poses (the joint frame is the child link frame).
    fn joint_axis_world(&self, joint: usize, poses: &[Isometry3<f64>]) -> Option<Vector3<f64>> {
        let j = &self.joints[joint];
        j.kind
            .moving()
            .map(|(axis, _)| poses[j.child].rotation * axis.into_inner())
    }

    /// Link motions from joint positions, velocities and accelerations, propagated outward from the
    /// static root (recursive Newton–Euler forward pass), written into `out`.
    ///
    /// For a revolute joint with world axis z between parent p and child c, r = o_c − o_p:
    /// ω_c = ω_p + z q̇, α_c = α_p + z q̈ + ω_p × z q̇, v_c = v_p + ω_p × r,
    /// a_c = a_p + α_p × r + ω_p × (ω_p × r). For one moving joint this reduces to 001 eq. 1–2.
    /// A prismatic joint adds z q̇ to v_c and z q̈ + 2 ω_p × z q̇ (Coriolis) to a_c instead.
    pub fn link_motions_into(
        &self,
        poses: &[Isometry3<f64>],
        qd: &[f64],
        qdd: &[f64],
        out: &mut Vec<LinkMotion>,
    ) {
        assert_eq!(
            qd.len(),
            self.dof(),
            "qd has {} entries, robot has {} DoF",
            qd.len(),
            self.dof()
        );
        assert_eq!(
            qdd.len(),
            self.dof(),
            "qdd has {} entries, robot has {} DoF",
            qdd.len(),
            self.dof()
        );
        out.clear();
        out.resize(self.links.len(), LinkMotion::rest());
        for (ji, j) in self.joints.iter().enumerate() {
            let p = out[j.parent];
            let r = poses[j.child].translation.vector - poses[j.parent].translation.vector;
            let mut c = LinkMotion {
                omega_rad_s: p.omega_rad_s,
                alpha_rad_s2: p.alpha_rad_s2,
                vel_mps: p.point_velocity(&r),
                accel_mps2: p.point_acceleration(&r),
            };
            if let (Some(z), Some(d)) = (self.joint_axis_world(ji, poses), j.dof) {
                let rel = z * qd[d];
                if j.kind.is_prismatic() {
                    c.vel_mps += rel;
                    c.accel_mps2 += z * qdd[d] + 2.0 * p.omega_rad_s.cross(&rel);
                } else {
                    c.omega_rad_s += rel;
                    c.alpha_rad_s2 += z * qdd[d] + p.omega_rad_s.cross(&rel);
                }
            }
            out[j.child] = c;
        }
    }

    /// Link motions for `(q, q̇, q̈)`; see [`Robot::link_motions_into`].
    pub fn link_motions(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<LinkMotion> {
        let poses = self.link_poses(q);
        let mut out = Vec::new();
        self.link_motions_into(&poses, qd, qdd, &mut out);
        out
    }

    /// Children joints of a link.
    pub fn child_joints(&self, link: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == link)
            .map(|(i, _)| i)
    }

    /// Clamp a joint position vector into the joint limits.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (d, qi) in q.iter_mut().enumerate() {
            let l = self.limits(d);
            *qi = qi.clamp(l.lower_rad, l.upper_rad);
        }
    }
}
