//! The robot's own model of a link's surface, for symbols written on it: where a flat symbol
//! coordinate lands on a capsule link ([`writing_frame`]) and the strip of that surface around
//! estimated contact points ([`surface_around`]). Used by the recognition demo (`symbols`) and
//! by `localize`'s trajectory files; robot-side, from the model and the encoders only.

use body::Robot;
use body::robot::Shape;
use estimator::recognize::synth::Part;
use estimator::touch::SurfaceMesh;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};

/// Where a flat symbol coordinate lands on a link: the link's capsule, its cylinder part
/// unrolled (u around, v along the axis), turned to azimuth `azimuth` and centred on the
/// capsule's middle. Returns the frame (link → geometry → azimuth) and the radius.
pub fn writing_frame(
    robot: &Robot,
    li: usize,
    azimuth: f64,
) -> Result<(Isometry3<f64>, f64), String> {
    let name = &robot.links[li].name;
    let g = robot.links[li]
        .collision
        .first()
        .ok_or_else(|| format!("{name} has no surface"))?;
    let radius = match g.shape {
        Shape::Capsule { radius_m, .. } | Shape::Cylinder { radius_m, .. } => radius_m,
        _ => return Err(format!("{name} is not a cylinder")),
    };
    let turn = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), azimuth),
    );
    Ok((g.origin * turn, radius))
}

/// The robot's own model of where it was written on: the surface of link `name` (its capsule in
/// the robot's model) around the estimated contact points `points` (base frame), at joint
/// positions `q` from the encoders.
pub fn surface_around(
    robot: &Robot,
    q: &[f64],
    name: &str,
    points: &[[f64; 3]],
) -> Result<SurfaceMesh, String> {
    let li = robot
        .link_index(name)
        .ok_or_else(|| format!("the estimates name `{name}`, which the model lacks"))?;
    let (frame, radius) = writing_frame(robot, li, 0.0)?;
    let to_geom = robot.link_poses(q)[li] * frame;
    let local: Vec<Point3<f64>> = points
        .iter()
        .map(|p| to_geom.inverse_transform_point(&Point3::from(*p)))
        .collect();
    if local.is_empty() {
        return Err("no contact was located on the structure".into());
    }
    // centred on the estimates' mean direction around the axis, so the unrolled strip does
    // not wrap
    let (sx, sy) = local
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.x, y + p.y));
    let (frame, _) = writing_frame(robot, li, sy.atan2(sx))?;
    let to_world = robot.link_poses(q)[li] * frame;
    let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
    for p in points {
        let l = to_world.inverse_transform_point(&Point3::from(*p));
        let flat = Vector2::new(radius * l.y.atan2(l.x), l.z);
        lo = lo.inf(&flat);
        hi = hi.sup(&flat);
    }
    let margin = Vector2::repeat(0.012);
    let mesh = Part::Cylinder { radius_m: radius }.mesh(lo - margin, hi + margin, 0.003);
    Ok(SurfaceMesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|v| {
                let p = to_world * Point3::from(*v);
                [p.x, p.y, p.z]
            })
            .collect(),
        triangles: mesh.triangles,
    })
}
