//! Lattice wiring invariants and skin mounting on boxes, cylinders, capsules and spheres.

use body::builtin::builtin;
use body::builtin::hrp2::hrp2_skin_config;
use body::robot::{Geometry, Inertial, Link, Robot, Shape};
use body::skin::{
    CELL_PITCH_M, Face, NEIGHBOR_DIRS, PORT_DIRS, PatchConfig, Region, SkinConfig, SkinLayout,
    default_skin, mount_patches, mount_skin, opposite_port,
};
use nalgebra::{Isometry3, Vector3};
use proptest::prelude::*;

fn single_link(shape: Shape) -> Robot {
    let link = Link {
        name: "part".into(),
        inertial: Inertial::massless(),
        collision: vec![Geometry {
            origin: Isometry3::translation(0.1, 0.0, 0.0),
            shape,
        }],
    };
    Robot::new("r", vec![link], vec![]).unwrap()
}

fn patch(region: Region) -> PatchConfig {
    PatchConfig {
        name: "p".into(),
        link: "part".into(),
        geometry: 0,
        region,
        max_cells: None,
        interfaces: vec![],
    }
}

/// The invariants every skin must satisfy.
fn check_wiring(skin: &SkinLayout, max_gap_m: f64) {
    let cells: Vec<_> = skin.cells().cloned().collect();
    let neighbors = skin.neighbors();
    let wires = skin.wires();
    for w in &wires {
        assert!(w.a < w.b);
        assert_eq!(
            w.port_b,
            opposite_port(w.port_a),
            "{w:?}: ports must be opposite"
        );
        assert_eq!(
            cells[w.a].patch, cells[w.b].patch,
            "wires stay within a patch"
        );
        let d = (cells[w.a].pose_in_link.translation.vector
            - cells[w.b].pose_in_link.translation.vector)
            .norm();
        assert!(
            d > 0.5 * CELL_PITCH_M && d < max_gap_m,
            "{w:?}: wired cells {d} m apart"
        );
        // The neighbour lies in the direction of the port edge, as seen in the cell's own frame.
        let local = cells[w.a]
            .pose_in_link
            .inverse_transform_point(&cells[w.b].pose_in_link.translation.vector.into());
        let angle = local.y.atan2(local.x);
        let expected = std::f64::consts::FRAC_PI_3 * PORT_DIRS[w.port_a as usize] as f64;
        let diff = (angle - expected + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(
            diff.abs() < 0.35,
            "{w:?}: neighbour at {angle} rad, port edge at {expected} rad"
        );
    }
    // Symmetric neighbour tables; no port used twice.
    for (a, ports) in neighbors.iter().enumerate() {
        for (p, n) in ports.iter().enumerate() {
            if let Some(b) = *n {
                assert_eq!(neighbors[b][opposite_port(p as u8) as usize], Some(a));
            }
        }
    }
    // Every lattice neighbour across a port edge inside a flat patch is wired.
    for (pi, patch) in skin.patches.iter().enumerate() {
        if patch.wrap_columns.is_some() {
            continue;
        }
        for c in &patch.cells {
            let a = skin.find(pi, c.axial).unwrap();
            for (p, &k) in PORT_DIRS.iter().enumerate() {
                let (dq, dr) = NEIGHBOR_DIRS[k];
                let there = skin.find(pi, (c.axial.0 + dq, c.axial.1 + dr));
                assert_eq!(neighbors[a][p], there, "cell {:?} port {p}", c.axial);
            }
        }
    }
    // Interfaces sit on free ports.
    for i in &skin.interfaces {
        assert_eq!(
            neighbors[i.cell][i.port as usize], None,
            "interface {i:?} on a wired port"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn face_patches_wire_lattice_neighbours(rows in 1u32..5, cols in 1u32..7) {
        let robot = single_link(Shape::Box { half_extents_m: Vector3::new(0.2, 0.2, 0.2) });
        let skin = mount_patches(&robot, &[patch(Region::Face { face: Face::PosZ, rows, cols, center_m: [0.0, 0.0] })]).unwrap();
        prop_assert_eq!(skin.cell_count(), (rows * cols) as usize);
        check_wiring(&skin, CELL_PITCH_M * 1.0001);
        // Flat: every wire is exactly one pitch long.
        let cells: Vec<_> = skin.cells().cloned().collect();
        for w in skin.wires() {
            let d = (cells[w.a].pose_in_link.translation.vector - cells[w.b].pose_in_link.translation.vector).norm();
            prop_assert!((d - CELL_PITCH_M).abs() < 1e-12);
        }
    }

    #[test]
    fn wrapped_bands_close_around_the_seam(radius in 0.03f64..0.12, rows in 1u32..4) {
        let robot = single_link(Shape::Cylinder { radius_m: radius, length_m: 0.3 });
        let skin = mount_patches(&robot, &[patch(Region::Band { rows, cols: None, center_m: 0.0, angle_center_rad: 0.0 })]).unwrap();
        let cols = skin.patches[0].wrap_columns.unwrap() as usize;
        prop_assert_eq!(skin.cell_count(), rows as usize * cols);
        check_wiring(&skin, CELL_PITCH_M * 1.2);
        // Around the ring each cell has both k0 and k3 neighbours, seam included: a closed loop.
        for ports in skin.neighbors() {
            prop_assert!(ports[0].is_some() && ports[2].is_some());
        }
        // Ring wires: cols per row; between rows: two per cell of a lower row (k1 and the k4 of the row above).
        let expected = rows as usize * cols + (rows as usize - 1) * cols;
        prop_assert_eq!(skin.wires().len(), expected);
    }
}

#[test]
fn cell_frames_are_outward_and_on_the_surface() {
    let robot = single_link(Shape::Capsule {
        radius_m: 0.05,
        length_m: 0.2,
    });
    let skin = mount_patches(
        &robot,
        &[
            patch(Region::Band {
                rows: 3,
                cols: None,
                center_m: 0.0,
                angle_center_rad: 0.0,
            }),
            PatchConfig {
                name: "cap".into(),
                ..patch(Region::Cap {
                    rings: 1,
                    pole: Face::PosZ,
                })
            },
        ],
    )
    .unwrap();
    assert_eq!(skin.patches[1].cells.len(), 7);
    for c in skin.cells() {
        let p = c.pose_in_link.translation.vector - Vector3::new(0.1, 0.0, 0.0);
        let n = c.pose_in_link.rotation * Vector3::z();
        // Distance from the capsule axis segment is radius + mount height; normal points away.
        let z = p.z.clamp(-0.1, 0.1);
        let off = p - Vector3::new(0.0, 0.0, z);
        assert!((off.norm() - (0.05 + body::skin::MOUNT_HEIGHT_M)).abs() < 1e-9);
        assert!(off.normalize().dot(&n) > 0.999);
    }
    check_wiring(&skin, CELL_PITCH_M * 1.2);
}

#[test]
fn patch_on_a_missing_link_is_a_clear_error() {
    let robot = builtin("hrp2-upper").unwrap();
    let mut cfg = hrp2_skin_config();
    cfg.patches[1].link = "r_tentacle".into();
    let err = mount_skin(&robot, &cfg).unwrap_err().to_string();
    assert!(
        err.contains("r_tentacle") && err.contains("r_upper_arm"),
        "{err}"
    );
    assert!(!err.contains('\n'));
}

#[test]
fn bad_regions_are_clear_errors() {
    let robot = single_link(Shape::Box {
        half_extents_m: Vector3::new(0.05, 0.05, 0.05),
    });
    let too_big = mount_patches(
        &robot,
        &[patch(Region::Face {
            face: Face::PosX,
            rows: 2,
            cols: 9,
            center_m: [0.0, 0.0],
        })],
    );
    assert!(too_big.unwrap_err().to_string().contains("do not fit"));
    let wrong = mount_patches(
        &robot,
        &[patch(Region::Band {
            rows: 1,
            cols: None,
            center_m: 0.0,
            angle_center_rad: 0.0,
        })],
    );
    assert!(wrong.unwrap_err().to_string().contains("band"));
}

#[test]
fn hrp2_skin_wiring_and_forearm_seam() {
    let robot = builtin("hrp2-upper").unwrap();
    let skin = mount_skin(&robot, &hrp2_skin_config()).unwrap();
    check_wiring(&skin, CELL_PITCH_M * 1.2);
    assert_eq!(skin.interfaces.len(), skin.patches.len());
    let forearm = skin.patches.iter().find(|p| p.name == "l_forearm").unwrap();
    assert_eq!(forearm.wrap_columns, Some(10));
}

#[test]
fn default_skin_puts_a_cell_on_every_link_with_geometry() {
    let robot = builtin("hrp2-upper").unwrap();
    let skin = default_skin(&robot).unwrap();
    for (li, l) in robot.links.iter().enumerate() {
        let n = skin.cells().filter(|c| c.link == li).count();
        if l.collision.is_empty() {
            assert_eq!(n, 0);
        } else {
            assert!(n >= 1, "link {} has no cell", l.name);
        }
    }
    check_wiring(&skin, CELL_PITCH_M * 1.2);
    // An empty skin config means the default skin.
    assert_eq!(mount_skin(&robot, &SkinConfig::default()).unwrap(), skin);
    // A tiny box still gets one cell.
    let tiny = single_link(Shape::Box {
        half_extents_m: Vector3::new(0.005, 0.01, 0.008),
    });
    assert_eq!(default_skin(&tiny).unwrap().cell_count(), 1);
}

#[test]
fn skin_config_reads_from_toml() {
    let text = r#"
        [[patches]]
        name = "front"
        link = "part"
        region = { kind = "face", face = "+x", rows = 2, cols = 2 }
        interfaces = [{ cell = 0, port = 2 }]
    "#;
    let cfg: SkinConfig = toml::from_str(text).unwrap();
    let robot = single_link(Shape::Box {
        half_extents_m: Vector3::new(0.1, 0.1, 0.1),
    });
    let skin = mount_skin(&robot, &cfg).unwrap();
    assert_eq!(skin.cell_count(), 4);
    assert_eq!(skin.interfaces.len(), 1);
    let bad: Result<SkinConfig, _> = toml::from_str(&text.replace("\"face\"", "\"blob\""));
    assert!(bad.unwrap_err().to_string().contains("blob"));
}

/// The default skin spreads interfaces so no port serves too many cells: a patch of n cells
/// gets at least ⌈n / 64⌉ interfaces on distinct cells with free ports, none of them nearest to
/// more than 64 cells; a small patch keeps exactly one.
#[test]
fn default_skin_patches_get_enough_interfaces() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/configs/urdf/branching_torso.urdf"
    ))
    .unwrap();
    let robot = body::urdf::robot_from_urdf(&text).unwrap();
    let skin = body::skin::default_skin(&robot).unwrap();
    let neighbors = skin.neighbors();
    let mut start = 0;
    let mut large = 0;
    for p in &skin.patches {
        let range = start..start + p.cells.len();
        let here: Vec<_> = skin
            .interfaces
            .iter()
            .filter(|i| range.contains(&i.cell))
            .collect();
        let want = p
            .cells
            .len()
            .div_ceil(body::skin::CELLS_PER_DEFAULT_INTERFACE);
        assert!(
            here.len() >= want.max(1),
            "patch {} of {} cells: {} interfaces",
            p.name,
            p.cells.len(),
            here.len()
        );
        if p.cells.len() <= body::skin::CELLS_PER_DEFAULT_INTERFACE {
            assert_eq!(here.len(), 1, "a small patch keeps one: {}", p.name);
        }
        // no interface is nearest (in hops) to more cells than one port serves
        let mut owner = vec![None; skin.cell_count()];
        let mut queue: std::collections::VecDeque<usize> = Default::default();
        for (k, i) in here.iter().enumerate() {
            owner[i.cell].get_or_insert(k);
            queue.push_back(i.cell);
        }
        while let Some(c) = queue.pop_front() {
            for &m in neighbors[c].iter().flatten() {
                if owner[m].is_none() {
                    owner[m] = owner[c];
                    queue.push_back(m);
                }
            }
        }
        for k in 0..here.len() {
            let served = owner.iter().filter(|o| **o == Some(k)).count();
            assert!(
                served <= body::skin::CELLS_PER_DEFAULT_INTERFACE,
                "{}: an interface nearest to {served} cells",
                p.name
            );
        }
        for i in &here {
            assert!(
                neighbors[i.cell][i.port as usize].is_none(),
                "{}: port not free",
                p.name
            );
        }
        let mut cells: Vec<usize> = here.iter().map(|i| i.cell).collect();
        cells.dedup();
        assert_eq!(
            cells.len(),
            here.len(),
            "{}: one interface per cell",
            p.name
        );
        large += usize::from(want > 1);
        start += p.cells.len();
    }
    assert!(large > 0, "the torso's faces are large patches");
}
