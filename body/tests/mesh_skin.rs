//! The default skin on triangle meshes: charts tiled at the cell pitch, cells on the surface and
//! facing out, wired where they touch, written out as config and mounted back the same.

use body::robot::{Geometry, Inertial, Joint, JointKind, Link, Robot, Shape};
use body::skin::{
    CELL_ACROSS_FLATS_M, CELL_PITCH_M, MAX_WIRE_M, MOUNT_HEIGHT_M, PORTS, Region, SkinConfig,
    default_skin, default_skin_config, mount_patches,
};
use nalgebra::{Isometry3, Point3, Vector3};

fn mesh_link(name: &str, vertices_m: Vec<Point3<f64>>, triangles: Vec<[u32; 3]>) -> Link {
    Link {
        name: name.into(),
        inertial: Inertial::massless(),
        collision: vec![Geometry {
            origin: Isometry3::translation(0.0, 0.0, 0.05),
            shape: Shape::Mesh {
                vertices_m,
                triangles,
            },
        }],
    }
}

/// The links in a chain of fixed joints.
fn robot(links: Vec<Link>) -> Robot {
    let joints = (1..links.len())
        .map(|i| Joint {
            name: format!("j{i}"),
            parent: i - 1,
            child: i,
            origin: Isometry3::translation(0.0, 0.0, 0.3),
            kind: JointKind::Fixed,
            dof: None,
        })
        .collect();
    Robot::new("meshes", links, joints).unwrap()
}

/// A closed box mesh, 12 triangles wound outwards.
fn box_mesh(half: [f64; 3]) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let v: Vec<Point3<f64>> = (0..8)
        .map(|i| {
            let s = |b: usize, h: f64| if i & b != 0 { h } else { -h };
            Point3::new(s(1, half[0]), s(2, half[1]), s(4, half[2]))
        })
        .collect();
    let quads = [
        [0, 2, 6, 4], // -x
        [1, 5, 7, 3], // +x
        [0, 4, 5, 1], // -y
        [2, 3, 7, 6], // +y
        [0, 1, 3, 2], // -z
        [4, 6, 7, 5], // +z
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}

/// A closed cylinder about z, `segments` facets around, capped.
fn cylinder_mesh(radius: f64, length: f64, segments: u32) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for k in 0..segments {
        let a = std::f64::consts::TAU * f64::from(k) / f64::from(segments);
        for z in [-length / 2.0, length / 2.0] {
            v.push(Point3::new(radius * a.cos(), radius * a.sin(), z));
        }
    }
    let (bottom, top) = (v.len() as u32, v.len() as u32 + 1);
    v.push(Point3::new(0.0, 0.0, -length / 2.0));
    v.push(Point3::new(0.0, 0.0, length / 2.0));
    let mut t = Vec::new();
    for k in 0..segments {
        let (a0, a1) = (2 * k, 2 * k + 1);
        let (b0, b1) = (2 * ((k + 1) % segments), 2 * ((k + 1) % segments) + 1);
        t.push([a0, b0, b1]);
        t.push([a0, b1, a1]);
        t.push([bottom, b0, a0]);
        t.push([top, a1, b1]);
    }
    (v, t)
}

fn positions(r: &Robot) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    default_skin(r)
        .unwrap()
        .cells()
        .map(|c| {
            let p = c.pose_in_link.translation.vector - Vector3::new(0.0, 0.0, 0.05);
            (p, c.pose_in_link.rotation * Vector3::z())
        })
        .collect()
}

/// Cells a hexagonal packing at the pitch puts on an area.
fn hex_packing(area_m2: f64) -> f64 {
    area_m2 / (CELL_PITCH_M * CELL_PITCH_M * 3f64.sqrt() / 2.0)
}

#[test]
fn a_cylinder_mesh_is_tiled_at_the_pitch_cells_on_its_surface_facing_out() {
    let (radius, length) = (0.06, 0.40);
    let (v, t) = cylinder_mesh(radius, length, 48);
    let r = robot(vec![mesh_link("arm", v, t)]);
    let cells = positions(&r);
    let side = std::f64::consts::TAU * radius * length;
    let caps = 2.0 * std::f64::consts::PI * radius * radius;
    let ideal = hex_packing(side + caps);
    let n = cells.len() as f64;
    // the charts stretch the lattice on the flanks (1/cos of up to 45°) and lose the seams
    assert!(
        n > 0.55 * ideal && n <= 1.02 * ideal,
        "{n} cells, {ideal:.0} ideal"
    );
    for (p, z) in &cells {
        let on_side = p.z.abs() < length / 2.0 - 1e-6;
        if on_side {
            let rho = (p.x * p.x + p.y * p.y).sqrt();
            // the facets are chords: up to r(1 − cos(π/48)) inside the circle
            assert!(
                (rho - radius - MOUNT_HEIGHT_M).abs() < 2e-3,
                "{p:?} at radius {rho}"
            );
            let radial = Vector3::new(p.x, p.y, 0.0).normalize();
            assert!(z.dot(&radial) > 0.95, "{p:?}: normal {z:?}");
        } else {
            assert!(
                (p.z.abs() - length / 2.0 - MOUNT_HEIGHT_M).abs() < 1e-6,
                "{p:?}"
            );
            assert!(z.z * p.z.signum() > 0.99, "{p:?}: normal {z:?}");
        }
    }
    for (i, (a, _)) in cells.iter().enumerate() {
        for (b, _) in &cells[..i] {
            assert!(
                (a - b).norm() >= CELL_ACROSS_FLATS_M - 1e-9,
                "{a:?} and {b:?} overlap"
            );
        }
    }
}

#[test]
fn mesh_cells_are_wired_where_they_touch_and_every_piece_reaches_an_interface() {
    let (v, t) = cylinder_mesh(0.05, 0.30, 32);
    let r = robot(vec![mesh_link("arm", v, t)]);
    let skin = default_skin(&r).unwrap();
    let cells: Vec<_> = skin.cells().cloned().collect();
    let wires = skin.wires();
    assert!(
        wires.len() as f64 > 0.8 * cells.len() as f64,
        "{} wires",
        wires.len()
    );
    for w in &wires {
        let d = (cells[w.a].pose_in_link.translation.vector
            - cells[w.b].pose_in_link.translation.vector)
            .norm();
        assert!(d > 0.9 * CELL_PITCH_M && d <= MAX_WIRE_M, "{w:?}: {d} m");
    }
    // every cell is reachable from an interface over wires
    let neighbors = skin.neighbors();
    let mut seen = vec![false; cells.len()];
    let mut stack: Vec<usize> = skin.interfaces.iter().map(|i| i.cell).collect();
    while let Some(c) = stack.pop() {
        if !std::mem::replace(&mut seen[c], true) {
            stack.extend(neighbors[c].iter().flatten());
        }
    }
    assert!(
        seen.iter().all(|&s| s),
        "cells cut off from every interface"
    );
    for i in &skin.interfaces {
        assert!((i.port as usize) < PORTS && neighbors[i.cell][i.port as usize].is_none());
    }
}

#[test]
fn a_box_mesh_carries_about_as_many_cells_as_the_box_shape() {
    let half = [0.10, 0.075, 0.20];
    let (v, t) = box_mesh(half);
    let mesh = positions(&robot(vec![mesh_link("b", v, t)])).len();
    let shape = robot(vec![Link {
        name: "b".into(),
        inertial: Inertial::massless(),
        collision: vec![Geometry {
            origin: Isometry3::identity(),
            shape: Shape::Box {
                half_extents_m: Vector3::from(half),
            },
        }],
    }]);
    let boxed = default_skin(&shape).unwrap().cell_count();
    assert!(
        mesh as f64 >= 0.8 * boxed as f64 && mesh <= boxed + boxed / 5,
        "mesh {mesh}, box {boxed}"
    );
}

#[test]
fn winding_does_not_matter_and_the_layout_is_deterministic() {
    let (v, t) = cylinder_mesh(0.04, 0.25, 24);
    let flipped: Vec<[u32; 3]> = t.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let a = default_skin(&robot(vec![mesh_link("l", v.clone(), t.clone())])).unwrap();
    let b = default_skin(&robot(vec![mesh_link("l", v.clone(), t)])).unwrap();
    let c = default_skin(&robot(vec![mesh_link("l", v, flipped)])).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.cell_count(), c.cell_count());
    for (x, y) in a.cells().zip(c.cells()) {
        let d = x.pose_in_link.translation.vector - y.pose_in_link.translation.vector;
        assert!(d.norm() < 1e-9);
    }
}

#[test]
fn a_link_too_thin_for_a_cell_gets_none_and_is_listed() {
    // a 6 mm rod, 30 cm long: no face holds the ring of support points
    let (v, t) = box_mesh([0.003, 0.003, 0.15]);
    let (v2, t2) = box_mesh([0.1, 0.1, 0.1]);
    let r = robot(vec![mesh_link("base", v2, t2), mesh_link("rod", v, t)]);
    let skin = default_skin(&r).unwrap();
    assert!(skin.cell_count() > 0);
    assert!(skin.cells().all(|c| c.link == 0));
    let uncovered = skin.uncovered(&r);
    assert_eq!(uncovered.len(), 1, "{uncovered:?}");
    assert_eq!(uncovered[0].link, "rod");
    assert!(uncovered[0].reason.contains("too small or too thin"));
}

#[test]
fn the_written_config_mounts_the_same_skin_and_can_be_edited() {
    let (v, t) = cylinder_mesh(0.05, 0.2, 32);
    let r = robot(vec![mesh_link("arm", v, t)]);
    let config = default_skin_config(&r).unwrap();
    let text = toml::to_string(&config).unwrap();
    let back: SkinConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, config);
    let skin = default_skin(&r).unwrap();
    assert_eq!(mount_patches(&r, &back.patches).unwrap(), skin);
    // delete a cell from the first mesh patch: one cell fewer, the rest where they were
    let mut edited = back.clone();
    let Region::Mesh {
        cells: Some(list), ..
    } = &mut edited.patches[0].region
    else {
        panic!("a mesh patch: {:?}", edited.patches[0].region)
    };
    let gone = list.remove(list.len() / 2);
    let fewer = mount_patches(&r, &edited.patches).unwrap();
    assert_eq!(fewer.cell_count(), skin.cell_count() - 1);
    // a cell that lands nowhere is an error naming it
    let Region::Mesh {
        cells: Some(list), ..
    } = &mut edited.patches[0].region
    else {
        unreachable!()
    };
    list.push([gone[0] + 1000, gone[1]]);
    let e = mount_patches(&r, &edited.patches).unwrap_err().to_string();
    assert!(
        e.contains(&format!("[{}, {}]", gone[0] + 1000, gone[1])) && e.contains("does not land"),
        "{e}"
    );
}

#[test]
fn faster_streaming_gets_more_interfaces_slower_keeps_the_250_hz_layout() {
    use body::skin::{cells_per_interface, default_skin_at};
    assert_eq!(cells_per_interface(250.0), 64);
    assert_eq!(cells_per_interface(50.0), 64);
    assert_eq!(cells_per_interface(1000.0), 16);
    let (v, t) = box_mesh([0.15, 0.15, 0.3]);
    let r = robot(vec![mesh_link("torso", v, t)]);
    let at_250 = default_skin(&r).unwrap();
    assert_eq!(default_skin_at(&r, 50.0).unwrap(), at_250);
    let at_1000 = default_skin_at(&r, 1000.0).unwrap();
    assert_eq!(at_1000.cell_count(), at_250.cell_count());
    assert!(
        at_1000.interfaces.len() >= at_250.interfaces.len() * 2,
        "{} vs {}",
        at_1000.interfaces.len(),
        at_250.interfaces.len()
    );
}
