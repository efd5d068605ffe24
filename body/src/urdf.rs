//! URDF import (via `urdf-rs`): kinematics, joint limits, inertials and collision geometry.
//!
//! The text is parsed from a string (the `scenarios` crate reads the file). Supported joints:
//! revolute, continuous (revolute without position limits) and fixed; other types are an error.
//! Collision meshes name files this crate cannot read: [`robot_from_urdf`] leaves them out, and
//! [`robot_from_urdf_with_meshes`] asks the caller to supply them.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::BodyError;
use crate::robot::{Geometry, Inertial, Joint, JointKind, JointLimits, Link, Robot, Shape};

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn first_line(s: &str) -> &str {
    s.lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .unwrap_or("")
}

/// A robot from URDF text; collision meshes are left out (see [`robot_from_urdf_with_meshes`]).
pub fn robot_from_urdf(text: &str) -> Result<Robot, BodyError> {
    robot_from_urdf_with_meshes(text, |_, _| Ok(None))
}

/// The velocity limit of a joint whose URDF gives none (no `<limit>`, as continuous joints may
/// have, or `velocity="0"`, an exporter's "unspecified"): rad/s, slow enough for any robot's
/// exploration moves.
pub const UNSPECIFIED_VELOCITY_RAD_S: f64 = 1.0;
/// The same for a prismatic joint (m/s): a gripper finger's pace.
pub const UNSPECIFIED_VELOCITY_M_S: f64 = 0.1;

/// A robot from URDF text. `mesh(filename, scale)` supplies the shape of a collision mesh (e.g.
/// read by the caller), or None to leave it out.
pub fn robot_from_urdf_with_meshes(
    text: &str,
    mesh: impl FnMut(&str, Vector3<f64>) -> Result<Option<Shape>, BodyError>,
) -> Result<Robot, BodyError> {
    robot_from_urdf_noted(text, mesh).map(|(r, _)| r)
}

/// [`robot_from_urdf_with_meshes`], and the leniencies the import applied, one note each
/// (joints without a velocity limit, taken as [`UNSPECIFIED_VELOCITY_RAD_S`]).
pub fn robot_from_urdf_noted(
    text: &str,
    mut mesh: impl FnMut(&str, Vector3<f64>) -> Result<Option<Shape>, BodyError>,
) -> Result<(Robot, Vec<String>), BodyError> {
    let mut unspecified_velocity: Vec<&str> = Vec::new();
    let mut empty_range: Vec<&str> = Vec::new();
    let mut reversed_range: Vec<&str> = Vec::new();
    let u = urdf_rs::read_from_string(text).map_err(|e| {
        let msg = e.to_string();
        let msg = first_line(&msg).trim_start_matches("custom: ");
        let hint = if msg == "No elements found" {
            " (the XML is malformed or has no <robot> element)"
        } else {
            ""
        };
        match crate::urdf_text::first_bad_number(text) {
            Some(place) => BodyError::Urdf(format!("URDF does not parse: {place}")),
            None => BodyError::Urdf(format!("URDF does not parse: {msg}{hint}")),
        }
    })?;
    let bad = |m: String| BodyError::Urdf(format!("URDF robot `{}`: {m}", u.name));
    if u.links.is_empty() {
        return Err(bad("has no links".into()));
    }
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    for (i, l) in u.links.iter().enumerate() {
        if by_name.insert(l.name.as_str(), i).is_some() {
            return Err(bad(format!("link `{}` is defined twice", l.name)));
        }
    }
    // the joint that makes each link a child
    let mut parent_joint: Vec<Option<&str>> = vec![None; u.links.len()];
    for j in &u.joints {
        for end in [&j.parent.link, &j.child.link] {
            if !by_name.contains_key(end.as_str()) {
                return Err(bad(format!(
                    "joint `{}` names link `{end}`, which does not exist",
                    j.name
                )));
            }
        }
        let child = by_name[j.child.link.as_str()];
        if let Some(first) = parent_joint[child] {
            return Err(bad(format!(
                "link `{}` is the child of two joints, `{first}` and `{}`: a kinematic loop, \
                 which a URDF tree cannot have",
                j.child.link, j.name
            )));
        }
        parent_joint[child] = Some(j.name.as_str());
    }
    let roots: Vec<usize> = (0..u.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    if roots.is_empty() {
        return Err(bad(
            "has a kinematic loop: every link is some joint's child, so none is the root".into(),
        ));
    }
    if roots.len() > 1 {
        let names: Vec<&str> = roots.iter().map(|&i| u.links[i].name.as_str()).collect();
        return Err(bad(format!(
            "needs exactly one root link, found {} ({}): the others are joined to nothing",
            roots.len(),
            names.join(", ")
        )));
    }
    // Order links root first, joints in tree order (breadth first from the root).
    let mut link_order = vec![roots[0]];
    let mut joint_order = Vec::new();
    let mut k = 0;
    while k < link_order.len() {
        let l = &u.links[link_order[k]].name;
        for (ji, j) in u.joints.iter().enumerate() {
            if &j.parent.link == l {
                joint_order.push(ji);
                link_order.push(by_name[j.child.link.as_str()]);
            }
        }
        k += 1;
        if link_order.len() > u.links.len() {
            return Err(bad("has a kinematic loop".into()));
        }
    }
    let mut new_index = vec![usize::MAX; u.links.len()];
    for (n, &o) in link_order.iter().enumerate() {
        new_index[o] = n;
    }
    let mut links = Vec::with_capacity(link_order.len());
    for &o in &link_order {
        let l = &u.links[o];
        let i = &l.inertial;
        let rot =
            UnitQuaternion::from_euler_angles(i.origin.rpy[0], i.origin.rpy[1], i.origin.rpy[2]);
        let r = rot.to_rotation_matrix().into_inner();
        let it = &i.inertia;
        let local = Matrix3::new(
            it.ixx, it.ixy, it.ixz, it.ixy, it.iyy, it.iyz, it.ixz, it.iyz, it.izz,
        );
        if i.mass.value < 0.0 || !i.mass.value.is_finite() {
            return Err(bad(format!(
                "link `{}` has mass {} kg",
                l.name, i.mass.value
            )));
        }
        let inertial = Inertial {
            mass_kg: i.mass.value,
            com_m: Vector3::new(i.origin.xyz[0], i.origin.xyz[1], i.origin.xyz[2]),
            inertia_kgm2: r * local * r.transpose(),
        };
        let mut collision = Vec::new();
        // a link without collision geometry is touched where it is drawn
        let sources: Vec<(&urdf_rs::Geometry, &urdf_rs::Pose)> = if l.collision.is_empty() {
            l.visual.iter().map(|v| (&v.geometry, &v.origin)).collect()
        } else {
            l.collision
                .iter()
                .map(|c| (&c.geometry, &c.origin))
                .collect()
        };
        for (geometry, origin) in sources {
            let shape = match geometry {
                urdf_rs::Geometry::Box { size } => Some(Shape::Box {
                    half_extents_m: Vector3::new(size[0], size[1], size[2]) / 2.0,
                }),
                urdf_rs::Geometry::Cylinder { radius, length } => Some(Shape::Cylinder {
                    radius_m: *radius,
                    length_m: *length,
                }),
                urdf_rs::Geometry::Capsule { radius, length } => Some(Shape::Capsule {
                    radius_m: *radius,
                    length_m: *length,
                }),
                urdf_rs::Geometry::Sphere { radius } => Some(Shape::Sphere { radius_m: *radius }),
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let s = scale
                        .as_ref()
                        .map(|s| Vector3::new(s[0], s[1], s[2]))
                        .unwrap_or(Vector3::repeat(1.0));
                    mesh(filename, s)?
                }
            };
            if let Some(shape) = shape {
                check_shape(&shape)
                    .map_err(|m| bad(format!("link `{}`: collision {m}", l.name)))?;
                collision.push(Geometry {
                    origin: pose(origin),
                    shape,
                });
            }
        }
        links.push(Link {
            name: l.name.clone(),
            inertial,
            collision,
        });
    }
    let mut joints = Vec::with_capacity(joint_order.len());
    let mut spherical: Vec<&str> = Vec::new();
    let mut floating: Vec<&str> = Vec::new();
    for &ji in &joint_order {
        let j = &u.joints[ji];
        let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
        if j.joint_type == urdf_rs::JointType::Spherical {
            spherical.push(&j.name);
            let parent = new_index[by_name[j.parent.link.as_str()]];
            let child = new_index[by_name[j.child.link.as_str()]];
            push_spherical(
                &mut links,
                &mut joints,
                &j.name,
                parent,
                child,
                pose(&j.origin),
            );
            continue;
        }
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            // a free-flying base (`world` to the trunk): the robot is explored and simulated with
            // its base held still, so the joint is rigid, noted
            urdf_rs::JointType::Floating => {
                floating.push(&j.name);
                JointKind::Fixed
            }
            urdf_rs::JointType::Prismatic => {
                if axis.norm() < 1e-9 {
                    return Err(bad(format!("joint `{}` has a zero axis", j.name)));
                }
                let lim = &j.limit;
                // URDF requires the limits of a prismatic joint; a missing one reads as 0, so
                // an empty range is refused rather than taken as a joint that cannot move.
                // Lower above upper is Bullet's way to write a free joint: unlimited, noted.
                if !(lim.lower.is_finite() && lim.upper.is_finite()) || lim.lower == lim.upper {
                    return Err(bad(format!(
                        "prismatic joint `{}`: limits {} m to {} m are not a range (give <limit lower upper>)",
                        j.name, lim.lower, lim.upper
                    )));
                }
                let (lower, upper) = if lim.lower > lim.upper {
                    reversed_range.push(&j.name);
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (lim.lower, lim.upper)
                };
                let velocity =
                    velocity_limit(j, UNSPECIFIED_VELOCITY_M_S, &mut unspecified_velocity)
                        .map_err(bad)?;
                JointKind::Prismatic {
                    axis: Unit::new_normalize(axis),
                    limits: JointLimits {
                        lower_rad: lower,
                        upper_rad: upper,
                        max_velocity_rad_s: velocity,
                        max_effort_nm: lim.effort,
                    },
                }
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                if axis.norm() < 1e-9 {
                    return Err(bad(format!("joint `{}` has a zero axis", j.name)));
                }
                let lim = &j.limit;
                let continuous = j.joint_type == urdf_rs::JointType::Continuous;
                // A revolute joint whose <limit> gives no lower and upper reads as [0, 0]: a joint
                // that cannot move, which no one means (simulators that read such files let it
                // turn freely); it is taken as unlimited, with a note.
                let empty = !continuous && lim.lower == lim.upper;
                if empty {
                    empty_range.push(&j.name);
                }
                let reversed = !continuous && lim.lower > lim.upper;
                if reversed {
                    reversed_range.push(&j.name);
                }
                let (lower_rad, upper_rad) = if continuous || empty || reversed {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (lim.lower, lim.upper)
                };
                let velocity =
                    velocity_limit(j, UNSPECIFIED_VELOCITY_RAD_S, &mut unspecified_velocity)
                        .map_err(bad)?;
                JointKind::Revolute {
                    axis: Unit::new_normalize(axis),
                    limits: JointLimits {
                        lower_rad,
                        upper_rad,
                        max_velocity_rad_s: velocity,
                        max_effort_nm: lim.effort,
                    },
                }
            }
            ref other => {
                return Err(bad(format!(
                    "joint `{}` is {other:?}, which is not supported (revolute, continuous, prismatic, spherical, floating, fixed)",
                    j.name
                )));
            }
        };
        joints.push(Joint {
            name: j.name.clone(),
            parent: new_index[by_name[j.parent.link.as_str()]],
            child: new_index[by_name[j.child.link.as_str()]],
            origin: pose(&j.origin),
            kind,
            dof: None,
        });
    }
    let mut robot = Robot::new(u.name.clone(), links, joints).map_err(|e| bad(e.to_string()))?;
    let mut notes = Vec::new();
    let mimics = mimics_of(&u, &robot).map_err(bad)?;
    if !mimics.is_empty() {
        robot.set_mimics(&mimics).map_err(|e| bad(e.to_string()))?;
        let names = robot.dof_names();
        notes.push(format!(
            "URDF: {} mimic joint(s) moved only with the joint they follow: {}",
            mimics.len(),
            mimics
                .iter()
                .map(|m| names[m.0])
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if !floating.is_empty() {
        notes.push(format!(
            "URDF: {} floating joint(s) taken as fixed (the base is held still): {}",
            floating.len(),
            floating.join(", ")
        ));
    }
    if !spherical.is_empty() {
        notes.push(format!(
            "URDF: {} spherical joint(s) taken as three unlimited revolute joints about the \
             joint frame's x, y and z (named NAME_x, NAME_y, NAME_z): {}",
            spherical.len(),
            spherical.join(", ")
        ));
    }
    if !empty_range.is_empty() {
        notes.push(format!(
            "URDF: {} revolute joint(s) with an empty range (lower = upper, as when <limit> gives \
             neither) taken as unlimited: {}",
            empty_range.len(),
            empty_range.join(", ")
        ));
    }
    if !reversed_range.is_empty() {
        notes.push(format!(
            "URDF: {} joint(s) with lower > upper (Bullet's way to write a free joint) taken as \
             unlimited: {}",
            reversed_range.len(),
            reversed_range.join(", ")
        ));
    }
    if !unspecified_velocity.is_empty() {
        notes.push(format!(
            "URDF: {} joint(s) without a velocity limit (no <limit>, or velocity=\"0\") taken as \
             {UNSPECIFIED_VELOCITY_RAD_S} rad/s ({UNSPECIFIED_VELOCITY_M_S} m/s if prismatic): {}",
            unspecified_velocity.len(),
            unspecified_velocity.join(", ")
        ));
    }
    Ok((robot, notes))
}

/// A joint's velocity limit: `default` (and the joint noted in `unspecified`) when the URDF gives
/// 0, an exporter's "unspecified"; an error when it is negative or not a number.
fn velocity_limit<'a>(
    j: &'a urdf_rs::Joint,
    default: f64,
    unspecified: &mut Vec<&'a str>,
) -> Result<f64, String> {
    let v = j.limit.velocity;
    if v == 0.0 {
        unspecified.push(&j.name);
        return Ok(default);
    }
    if !v.is_finite() || v < 0.0 {
        return Err(format!(
            "joint `{}`: velocity limit must be > 0 (got {v})",
            j.name
        ));
    }
    Ok(v)
}

/// A spherical joint as three revolute joints about the joint frame's x, y and z, through two
/// massless links without geometry (`NAME_x`, `NAME_y`; the last joint is `NAME_z`).
fn push_spherical(
    links: &mut Vec<Link>,
    joints: &mut Vec<Joint>,
    name: &str,
    parent: usize,
    child: usize,
    origin: Isometry3<f64>,
) {
    let unlimited = JointLimits {
        lower_rad: f64::NEG_INFINITY,
        upper_rad: f64::INFINITY,
        max_velocity_rad_s: UNSPECIFIED_VELOCITY_RAD_S,
        max_effort_nm: 0.0,
    };
    let axes = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()];
    let mut from = parent;
    for (k, (axis, suffix)) in axes.into_iter().zip(["x", "y", "z"]).enumerate() {
        let to = if k == 2 {
            child
        } else {
            links.push(Link {
                name: format!("{name}_{suffix}"),
                inertial: Inertial::massless(),
                collision: Vec::new(),
            });
            links.len() - 1
        };
        joints.push(Joint {
            name: format!("{name}_{suffix}"),
            parent: from,
            child: to,
            origin: if k == 0 {
                origin
            } else {
                Isometry3::identity()
            },
            kind: JointKind::Revolute {
                axis,
                limits: unlimited,
            },
            dof: None,
        });
        from = to;
    }
}

/// The largest size (m) a link's geometry may have: a robot, not a building.
pub const MAX_SHAPE_M: f64 = 50.0;

fn check_shape(s: &Shape) -> Result<(), String> {
    let pos = |v: f64| v.is_finite() && v > 0.0 && v <= MAX_SHAPE_M;
    let ok = match s {
        Shape::Box { half_extents_m } => half_extents_m.iter().all(|&v| pos(v)),
        Shape::Cylinder { radius_m, length_m } => pos(*radius_m) && pos(*length_m),
        Shape::Capsule { radius_m, length_m } => {
            pos(*radius_m) && *length_m >= 0.0 && *length_m <= MAX_SHAPE_M
        }
        Shape::Sphere { radius_m } => pos(*radius_m),
        Shape::Mesh {
            vertices_m,
            triangles,
        } => {
            triangles
                .iter()
                .all(|t| t.iter().all(|&i| (i as usize) < vertices_m.len()))
                && vertices_m
                    .iter()
                    .all(|p: &Point3<f64>| p.coords.iter().all(|v| v.is_finite()))
        }
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "geometry has a non-positive, invalid or larger than {MAX_SHAPE_M} m size"
        ))
    }
}

/// The `<mimic>` tags as `(dof, source dof, multiplier, offset)`; one naming a joint that does
/// not exist or does not move, or sitting on a joint that does not move, is an error.
fn mimics_of(u: &urdf_rs::Robot, robot: &Robot) -> Result<Vec<(usize, usize, f64, f64)>, String> {
    let dof_of = |name: &str| robot.joint_index(name).and_then(|ji| robot.joints[ji].dof);
    let mut out = Vec::new();
    for j in &u.joints {
        let Some(m) = &j.mimic else {
            continue;
        };
        let d = dof_of(&j.name)
            .ok_or_else(|| format!("joint `{}` mimics `{}` but does not move", j.name, m.joint))?;
        let src = dof_of(&m.joint).ok_or_else(|| {
            format!(
                "joint `{}` mimics `{}`, which is not a moving joint of the robot",
                j.name, m.joint
            )
        })?;
        out.push((d, src, m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0)));
    }
    Ok(out)
}
