//! What Foxglove's 3D panel draws of a world state: `/tf` (one transform per link) and `/scene`
//! (cells coloured by force and proximity, objects, contact arrows), as the Foxglove SDK's typed
//! well-known messages ([`foxglove::messages`]), protobuf-encoded with the SDK's own schemas.
//!
//! Typed messages rather than hand-written JSON: the schema is Foxglove's, not a copy of it that
//! can drift, and the 3D panel decodes protobuf natively. The encoding is deterministic (prost
//! writes fields in tag order; nothing here has a map), so recordings stay byte-identical for
//! the same observations.

use foxglove::Encode;
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform,
    FrameTransforms, KeyValuePair, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3,
};

use engine::observe::WorldState;

/// How `/scene` draws cells and contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct Style {
    /// Force (N) drawn as full red on a cell. Default 10 N (the force sensors' range).
    pub force_full_scale_n: f64,
    /// Proximity distance (m) at which a cell starts turning blue; full blue at contact.
    /// Default 0.2 m (the proximity sensor's range).
    pub proximity_range_m: f64,
    /// Diameter (m) of the flat cylinder drawn per cell. Default 28 mm.
    pub cell_diameter_m: f64,
    /// Thickness (m) of the flat cylinder drawn per cell. Default 3.3 mm.
    pub cell_thickness_m: f64,
    /// Length (m) per newton of the arrows drawn for contacts. Default 1 cm/N.
    pub contact_arrow_m_per_n: f64,
}

impl Default for Style {
    fn default() -> Self {
        Self {
            force_full_scale_n: 10.0,
            proximity_range_m: 0.2,
            cell_diameter_m: 0.028,
            cell_thickness_m: 0.0033,
            contact_arrow_m_per_n: 0.01,
        }
    }
}

/// Simulated time as a Foxglove timestamp (the file's clock starts at 0, not at a date).
pub fn timestamp(t_ns: u64) -> Timestamp {
    Timestamp::new((t_ns / 1_000_000_000) as u32, (t_ns % 1_000_000_000) as u32)
}

fn vector3(a: [f64; 3]) -> Vector3 {
    Vector3 {
        x: a[0],
        y: a[1],
        z: a[2],
    }
}

fn quaternion(q: [f64; 4]) -> Quaternion {
    Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}

fn pose(p: &engine::observe::Pose) -> Pose {
    Pose {
        position: Some(vector3(p.position)),
        orientation: Some(quaternion(p.orientation)),
    }
}

fn key_value(key: impl Into<String>, value: impl Into<String>) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value: value.into(),
    }
}

/// The protobuf bytes of a message.
pub fn encode<T: Encode>(msg: &T) -> Result<Vec<u8>, files::CliError> {
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
    msg.encode(&mut buf)
        .map_err(|e| files::CliError::runtime(format!("cannot encode a message: {e}")))?;
    Ok(buf)
}

/// `/tf`: one transform per link, parent `world`, child the link's name.
pub fn frame_transforms(w: &WorldState) -> FrameTransforms {
    let transforms = w
        .link_names
        .iter()
        .zip(&w.link_poses)
        .map(|(name, p)| FrameTransform {
            timestamp: Some(timestamp(w.t_ns)),
            parent_frame_id: "world".into(),
            child_frame_id: name.clone(),
            translation: Some(vector3(p.position)),
            rotation: Some(quaternion(p.orientation)),
        })
        .collect();
    FrameTransforms { transforms }
}

/// Colour of a cell: grey when untouched, towards red with force, towards blue as an object
/// comes near.
pub fn cell_color(force_n: f64, proximity_m: Option<f64>, o: &Style) -> Color {
    let f = clamp01(force_n / o.force_full_scale_n);
    let p = proximity_m.map_or(0.0, |d| clamp01(1.0 - d / o.proximity_range_m));
    let base = 0.35;
    Color {
        r: base + (1.0 - base) * f,
        g: base * (1.0 - f.max(p)),
        b: base + (1.0 - base) * p * (1.0 - f),
        a: 1.0,
    }
}

fn clamp01(x: f64) -> f64 {
    if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) }
}

/// An entity in frame `world` at `t_ns` that lives until replaced (lifetime 0).
fn entity(t_ns: u64, id: String) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(t_ns)),
        frame_id: "world".into(),
        id,
        lifetime: Some(Duration::new(0, 0)),
        ..SceneEntity::default()
    }
}

/// `/scene`: entity `link/<name>` per link with collision geometry (one primitive per shape, see
/// [`add_part`]; translucent grey, so the cells on it stay visible), `cell/<index>` per cell (a
/// flat cylinder at the cell pose), `object/<name>` per object (one primitive per convex part),
/// and `contacts` (one arrow per contact, ending at the contact point, along the force on the
/// robot). All in frame `world`.
pub fn scene_update(w: &WorldState, o: &Style) -> SceneUpdate {
    let mut entities =
        Vec::with_capacity(w.link_parts.len() + w.cell_poses.len() + w.objects.len() + 1);
    for (name, parts) in w.link_names.iter().zip(&w.link_parts) {
        if parts.is_empty() {
            continue;
        }
        let mut e = entity(w.t_ns, format!("link/{name}"));
        for part in parts {
            add_part(&mut e, part, LINK_COLOR);
        }
        entities.push(e);
    }
    for (i, p) in w.cell_poses.iter().enumerate() {
        let force = w.cell_force_n.get(i).copied().unwrap_or(0.0);
        let prox = w.cell_proximity_m.get(i).copied().flatten();
        let mut e = entity(w.t_ns, format!("cell/{i}"));
        e.metadata = vec![
            key_value("force_n", format!("{force}")),
            key_value(
                "proximity_m",
                prox.map_or_else(|| "none".to_string(), |d| format!("{d}")),
            ),
        ];
        e.cylinders.push(CylinderPrimitive {
            pose: Some(pose(p)),
            size: Some(Vector3 {
                x: o.cell_diameter_m,
                y: o.cell_diameter_m,
                z: o.cell_thickness_m,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(cell_color(force, prox, o)),
        });
        entities.push(e);
    }
    for obj in &w.objects {
        let mut e = entity(w.t_ns, format!("object/{}", obj.name));
        e.metadata = vec![key_value("kind", obj.kind.clone())];
        let color = object_color(&obj.kind);
        for part in &obj.parts {
            add_part(&mut e, part, color);
        }
        entities.push(e);
    }
    entities.push(contact_arrows(w, o));
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// Entity `contacts`: one arrow per contact, ending at the contact point, along the force on
/// the robot; its metadata names each contact's link.
fn contact_arrows(w: &WorldState, o: &Style) -> SceneEntity {
    let mut contacts = entity(w.t_ns, "contacts".into());
    for c in &w.contacts {
        let f = nalgebra::Vector3::from(c.force_n);
        let mag = f.norm();
        // no arrow for a vanishing force, nor for a NaN one
        if mag.is_nan() || mag <= 1e-9 {
            continue;
        }
        let dir = f / mag;
        let len = (mag * o.contact_arrow_m_per_n).clamp(0.01, 0.3);
        let rot = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::x(), &dir)
            .unwrap_or_else(|| {
                nalgebra::UnitQuaternion::from_axis_angle(
                    &nalgebra::Vector3::z_axis(),
                    std::f64::consts::PI,
                )
            });
        let tail = nalgebra::Vector3::from(c.point_m) - dir * len;
        let q = rot.coords;
        let head = (0.3 * len).min(0.02);
        contacts.arrows.push(ArrowPrimitive {
            pose: Some(Pose {
                position: Some(vector3([tail.x, tail.y, tail.z])),
                orientation: Some(quaternion([q.x, q.y, q.z, q.w])),
            }),
            shaft_length: len - head,
            shaft_diameter: 0.004,
            head_length: head,
            head_diameter: 0.01,
            color: Some(Color {
                r: 1.0,
                g: 0.85,
                b: 0.1,
                a: 1.0,
            }),
        });
        let n = contacts.arrows.len() - 1;
        contacts
            .metadata
            .push(key_value(format!("contact/{n}"), c.link.clone()));
    }
    contacts
}

/// The robot's links: light grey, translucent.
const LINK_COLOR: Color = Color {
    r: 0.78,
    g: 0.78,
    b: 0.8,
    a: 0.35,
};

/// Colour of an object by its kind: people skin-toned, tables brown, other objects grey-green;
/// all translucent so the cells behind stay visible.
pub fn object_color(kind: &str) -> Color {
    let (r, g, b) = match kind {
        "human" => (0.9, 0.7, 0.55),
        "table" => (0.55, 0.4, 0.25),
        _ => (0.55, 0.6, 0.55),
    };
    Color { r, g, b, a: 0.6 }
}

/// One primitive per part (box → cube, sphere → sphere, cylinder → cylinder), a capsule as a
/// cylinder and its two end spheres; an unknown shape is drawn as a box of its extents.
pub fn add_part(e: &mut SceneEntity, part: &engine::observe::PartState, color: Color) {
    let [a, b, c] = part.size_m;
    let size = Some(Vector3 { x: a, y: b, z: c });
    let color = Some(color);
    match part.shape.as_str() {
        "sphere" => e.spheres.push(SpherePrimitive {
            pose: Some(pose(&part.pose)),
            size,
            color,
        }),
        "cylinder" => e.cylinders.push(CylinderPrimitive {
            pose: Some(pose(&part.pose)),
            size,
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        }),
        "capsule" => add_capsule(e, part, color),
        _ => e.cubes.push(CubePrimitive {
            pose: Some(pose(&part.pose)),
            size,
            color,
        }),
    }
}

/// A capsule along its pose's z axis (diameter the larger of x and y, overall length z): a
/// cylinder between two spheres.
fn add_capsule(e: &mut SceneEntity, part: &engine::observe::PartState, color: Option<Color>) {
    let [a, b, c] = part.size_m;
    let d = a.max(b);
    let body = (c - d).max(0.0);
    e.cylinders.push(CylinderPrimitive {
        pose: Some(pose(&part.pose)),
        size: Some(Vector3 {
            x: a,
            y: b,
            z: body,
        }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color,
    });
    let [qx, qy, qz, qw] = part.pose.orientation;
    let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz));
    let axis = rot * nalgebra::Vector3::z();
    for sign in [-1.0, 1.0] {
        let p = nalgebra::Vector3::from(part.pose.position) + axis * (sign * body / 2.0);
        e.spheres.push(SpherePrimitive {
            pose: Some(Pose {
                position: Some(vector3([p.x, p.y, p.z])),
                orientation: Some(quaternion(part.pose.orientation)),
            }),
            size: Some(Vector3 { x: d, y: d, z: d }),
            color,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_color_turns_red_with_force_and_blue_with_proximity() {
        let o = Style::default();
        let idle = cell_color(0.0, None, &o);
        let pressed = cell_color(10.0, None, &o);
        let near = cell_color(0.0, Some(0.0), &o);
        assert!(pressed.r > idle.r + 0.5 && pressed.b <= idle.b);
        assert!(near.b > idle.b + 0.5 && near.r <= idle.r);
        let far = cell_color(0.0, Some(1.0), &o);
        assert_eq!(far, idle);
    }

    #[test]
    fn time_splits_seconds_and_nanoseconds() {
        let t = timestamp(3_000_000_007);
        assert_eq!((t.sec(), t.nsec()), (3, 7));
    }
}
