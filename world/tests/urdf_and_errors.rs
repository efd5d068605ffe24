//! URDF import and bad input: unparsable URDF, unsupported joints, missing links, overlapping
//! objects, unknown object kinds — each a one-line error naming the culprit, never a panic.

use body::BodyError;
use body::builtin::builtin;
use body::builtin::hrp2::hrp2_skin_config;
use body::robot::{JointKind, Shape};
use body::skin::{default_skin, mount_skin};
use body::urdf::robot_from_urdf;
use nalgebra::{Point3, Vector3};
use world::WorldConfig;
use world::physics::World;

const ARM: &str = r#"
<robot name="two_link">
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="3.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.3"/></inertial>
    <collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
  </link>
  <link name="upper">
    <inertial><origin xyz="0 0 0.15" rpy="0 0 1.5707963267948966"/><mass value="1.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
  </link>
  <link name="lower">
    <collision><origin xyz="0 0 0.1"/><geometry><capsule radius="0.04" length="0.12"/></geometry></collision>
    <collision><origin xyz="0 0 0.25"/><geometry><sphere radius="0.04"/></geometry></collision>
    <collision><geometry><mesh filename="package://x/lower.stl"/></geometry></collision>
  </link>
  <link name="tool"/>
  <joint name="tool_mount" type="fixed">
    <parent link="lower"/><child link="tool"/><origin xyz="0 0 0.3"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper"/><child link="lower"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit effort="10" velocity="2.0"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.1" rpy="0 0 0.5"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.2" effort="40" velocity="1.5"/>
  </joint>
</robot>
"#;

#[test]
fn urdf_import_reads_kinematics_limits_inertials_and_collision() {
    let robot = robot_from_urdf(ARM).unwrap();
    assert_eq!(robot.name, "two_link");
    assert_eq!(robot.links[0].name, "base");
    assert_eq!(robot.dof(), 2);
    assert_eq!(robot.dof_names(), vec!["shoulder", "elbow"]);
    let l = robot.limits(0);
    assert_eq!(
        (
            l.lower_rad,
            l.upper_rad,
            l.max_velocity_rad_s,
            l.max_effort_nm
        ),
        (-1.5, 1.2, 1.5, 40.0)
    );
    assert!(
        robot.limits(1).upper_rad.is_infinite(),
        "continuous joints have no position limit"
    );
    let upper = &robot.links[robot.link_index("upper").unwrap()];
    assert_eq!(upper.inertial.mass_kg, 1.5);
    assert!((upper.inertial.com_m - Vector3::new(0.0, 0.0, 0.15)).norm() < 1e-12);
    // Inertia rotated by 90° about z: ixx and iyy swap.
    assert!((upper.inertial.inertia_kgm2[(0, 0)] - 0.02).abs() < 1e-12);
    assert!((upper.inertial.inertia_kgm2[(1, 1)] - 0.01).abs() < 1e-12);
    assert_eq!(
        upper.collision[0].shape,
        Shape::Cylinder {
            radius_m: 0.05,
            length_m: 0.3
        }
    );
    let base = &robot.links[0];
    assert_eq!(
        base.collision[0].shape,
        Shape::Box {
            half_extents_m: Vector3::new(0.1, 0.1, 0.05)
        }
    );
    let lower = &robot.links[robot.link_index("lower").unwrap()];
    assert_eq!(lower.collision.len(), 2, "the mesh (a file) is left out");
    assert!(matches!(
        robot.joints[robot.joint_index("tool_mount").unwrap()].kind,
        JointKind::Fixed
    ));
    // Forward kinematics: the tool is 0.1 + 0.3 + 0.3 above the base with the arm straight.
    let tool = robot.link_index("tool").unwrap();
    let p = robot.link_poses(&[0.3, 0.0])[tool].translation.vector;
    assert!((p - Vector3::new(0.0, 0.0, 0.7)).norm() < 1e-12);
    // Bend the elbow by 90°: the tool swings 0.3 m sideways in the shoulder's rotated frame.
    let p = robot.link_poses(&[0.0, std::f64::consts::FRAC_PI_2])[tool] * Point3::origin();
    let dir = Vector3::new(0.5f64.cos(), 0.5f64.sin(), 0.0);
    assert!(
        (p.coords - (Vector3::new(0.0, 0.0, 0.4) + dir * 0.3)).norm() < 1e-9,
        "{p}"
    );
    // A URDF with no skin section gets the default skin: ≥ 1 cell on every link with geometry.
    let skin = default_skin(&robot).unwrap();
    for (li, link) in robot.links.iter().enumerate() {
        if !link.collision.is_empty() {
            assert!(
                skin.cells().any(|c| c.link == li),
                "no cell on {}",
                link.name
            );
        }
    }
}

fn one_line(e: &BodyError) -> String {
    let s = e.to_string();
    assert!(!s.contains('\n'), "error spans lines: {s}");
    s
}

#[test]
fn urdf_errors_are_one_line_and_name_the_problem() {
    let e = robot_from_urdf("<robot name=\"x\"><link name=\"a\"></robot").unwrap_err();
    assert!(one_line(&e).contains("URDF does not parse"), "{e}");
    // a prismatic joint without its lower and upper limits (URDF requires them)
    let prismatic = ARM.replace("type=\"continuous\"", "type=\"prismatic\"");
    assert!(one_line(&robot_from_urdf(&prismatic).unwrap_err()).contains("elbow"));
    let missing = ARM.replace("<child link=\"tool\"/>", "<child link=\"gripper\"/>");
    assert!(one_line(&robot_from_urdf(&missing).unwrap_err()).contains("gripper"));
    // a negative velocity limit is an error; 0 is an exporter's "unspecified" (issue 25): the
    // default, with a note naming the joint
    let negative = ARM.replace("velocity=\"1.5\"", "velocity=\"-1\"");
    assert!(one_line(&robot_from_urdf(&negative).unwrap_err()).contains("shoulder"));
    let unspecified = ARM.replace("velocity=\"1.5\"", "velocity=\"0\"");
    let (robot, notes) = body::urdf::robot_from_urdf_noted(&unspecified, |_, _| Ok(None)).unwrap();
    assert!(
        notes.len() == 1 && notes[0].contains("shoulder"),
        "{notes:?}"
    );
    let d = robot
        .dof_names()
        .iter()
        .position(|n| *n == "shoulder")
        .unwrap();
    assert_eq!(
        robot.limits(d).max_velocity_rad_s,
        body::urdf::UNSPECIFIED_VELOCITY_RAD_S
    );
    // a revolute joint whose <limit> gives no range reads as [0, 0]: taken as unlimited, noted
    let no_range = ARM.replace("lower=\"-1.5\" upper=\"1.2\" ", "");
    assert_ne!(no_range, ARM);
    let (robot, notes) = body::urdf::robot_from_urdf_noted(&no_range, |_, _| Ok(None)).unwrap();
    assert!(
        notes.len() == 1 && notes[0].contains("empty range") && notes[0].contains("shoulder"),
        "{notes:?}"
    );
    assert!(robot.limits(d).upper_rad.is_infinite() && robot.limits(d).lower_rad.is_infinite());
    // lower above upper is Bullet's free joint: unlimited, noted (revolute and prismatic alike)
    let reversed = ARM.replace("lower=\"-1.5\" upper=\"1.2\"", "lower=\"1\" upper=\"-1\"");
    assert_ne!(reversed, ARM);
    for text in [
        reversed.clone(),
        reversed.replace("type=\"revolute\"", "type=\"prismatic\""),
    ] {
        let (robot, notes) = body::urdf::robot_from_urdf_noted(&text, |_, _| Ok(None)).unwrap();
        assert!(
            notes.len() == 1 && notes[0].contains("lower > upper") && notes[0].contains("shoulder"),
            "{notes:?}"
        );
        assert!(
            robot.limits(d).lower_rad == f64::NEG_INFINITY
                && robot.limits(d).upper_rad == f64::INFINITY
        );
    }
    // a floating base joint holds the base still: rigid, noted
    let floating = ARM.replace(
        "<link name=\"base\">",
        "<link name=\"world\"/><joint name=\"free\" type=\"floating\"><parent link=\"world\"/><child link=\"base\"/></joint><link name=\"base\">",
    );
    let (robot, notes) = body::urdf::robot_from_urdf_noted(&floating, |_, _| Ok(None)).unwrap();
    assert_eq!(robot.dof(), 2);
    assert!(
        notes
            .iter()
            .any(|n| n.contains("floating") && n.contains("free")),
        "{notes:?}"
    );
    // a spherical joint is three revolute joints about the joint frame's x, y, z
    let ball = ARM.replace("type=\"continuous\"", "type=\"spherical\"");
    let (robot, notes) = body::urdf::robot_from_urdf_noted(&ball, |_, _| Ok(None)).unwrap();
    let names = robot.dof_names();
    assert_eq!(names.len(), 4, "{names:?}");
    for axis in ["elbow_x", "elbow_y", "elbow_z"] {
        assert!(names.contains(&axis), "{names:?}");
    }
    assert!(
        notes
            .iter()
            .any(|n| n.contains("spherical") && n.contains("elbow")),
        "{notes:?}"
    );
    let two_roots = ARM.replace(
        "<link name=\"tool\"/>",
        "<link name=\"tool\"/><link name=\"stray\"/>",
    );
    assert!(one_line(&robot_from_urdf(&two_roots).unwrap_err()).contains("stray"));
}

#[test]
fn branching_torso_urdf_ships_and_loads() {
    let text = include_str!("../../scenarios/configs/urdf/branching_torso.urdf");
    let robot = robot_from_urdf(text).unwrap();
    assert_eq!(robot.links[0].name, "torso");
    let skin = default_skin(&robot).unwrap();
    for (li, link) in robot.links.iter().enumerate() {
        if !link.collision.is_empty() {
            assert!(
                skin.cells().any(|c| c.link == li),
                "no cell on {}",
                link.name
            );
        }
    }
    // Three limbs branch from the torso: head, left arm, right arm.
    assert_eq!(robot.child_joints(0).count(), 3);
    World::new(robot, skin, WorldConfig::default(), 0).unwrap();
}

fn world_from_toml(text: &str) -> Result<World, String> {
    let config: WorldConfig = toml::from_str(text).map_err(|e| e.to_string())?;
    let robot = builtin("hrp2-upper").unwrap();
    let skin = mount_skin(&robot, &hrp2_skin_config()).unwrap();
    World::new(robot, skin, config, 1).map_err(|e| one_line(&e))
}

#[test]
fn unknown_object_kind_names_it() {
    let e = world_from_toml(
        r#"
        [[objects]]
        name = "p"
        shape = { kind = "pyramid", size_m = [0.1, 0.1, 0.1] }
        "#,
    )
    .unwrap_err();
    assert!(e.contains("pyramid") && e.contains("box"), "{e}");
}

#[test]
fn object_overlapping_the_robot_at_start_names_object_and_link() {
    let e = world_from_toml(
        r#"
        [[objects]]
        name = "crate"
        shape = { kind = "box", size_m = [0.3, 0.3, 0.3] }
        pose = { xyz_m = [0.0, 0.0, 1.05] }
        "#,
    )
    .unwrap_err();
    assert!(e.contains("crate") && e.contains("torso"), "{e}");
}

#[test]
fn a_full_world_section_reads_from_toml_and_runs() {
    let mut world = world_from_toml(
        r#"
        step_s = 0.001
        [[objects]]
        name = "bin"
        shape = { kind = "cylinder", radius_m = 0.12, length_m = 0.3 }
        pose = { xyz_m = [0.8, 0.0, 0.95] }
        mass_kg = 0.8
        stiffness_n_per_m = 3000.0

        [[objects]]
        name = "dumbbell"
        shape = { kind = "composite", parts = [
            { shape = { kind = "sphere", radius_m = 0.05 }, pose = { xyz_m = [0.0, -0.1, 0.0] } },
            { shape = { kind = "sphere", radius_m = 0.05 }, pose = { xyz_m = [0.0, 0.1, 0.0] } },
            { shape = { kind = "cylinder", radius_m = 0.01, length_m = 0.2 }, pose = { rpy_rad = [1.5707963, 0.0, 0.0] } },
        ] }
        pose = { xyz_m = [0.9, 0.4, 0.8] }

        [[humans]]
        pose = { xyz_m = [1.6, 0.0, 0.0], rpy_rad = [0.0, 0.0, 3.14159] }

        [[touches]]
        link = "l_forearm"
        keys = [ { t_s = 0.0, force_n = 0.0, point_m = [0.06, 0.0, -0.12], gap_m = 0.05 },
                 { t_s = 0.02, force_n = 2.0 }, { t_s = 0.04, force_n = 0.0 } ]

        [table]
        top_height_m = 0.75
        "#,
    )
    .unwrap();
    let bin_start = world.object_poses()[0].1.translation.vector;
    for _ in 0..300 {
        world.step_default(&[0.0; 14]).unwrap();
    }
    // The bin fell onto the table (top 0.75, half length 0.15) and rests there.
    let bin = world.object_poses()[0].1.translation.vector;
    assert!(
        bin_start.z > 0.95 - 1e-12 && (bin.z - 0.9).abs() < 1e-6,
        "bin at {bin}"
    );
    let dumbbell = world.object_poses()[1].1.translation.vector;
    assert!((dumbbell.z - 0.80).abs() < 1e-6, "dumbbell at {dumbbell}");
    // Misspelled field: serde names it.
    let e = world_from_toml("[table]\ntop_hieght_m = 0.7\n").unwrap_err();
    assert!(e.contains("top_hieght_m"), "{e}");
}

#[test]
fn bad_commands_are_errors_not_panics() {
    let robot = builtin("hrp2-upper").unwrap();
    let skin = mount_skin(&robot, &hrp2_skin_config()).unwrap();
    let mut world = World::new(robot, skin, WorldConfig::default(), 1).unwrap();
    assert!(
        world
            .step(0.001, &[0.0; 3])
            .unwrap_err()
            .to_string()
            .contains("14 DoF")
    );
    let mut cmd = [0.0; 14];
    cmd[4] = f64::NAN;
    assert!(
        world
            .step(0.001, &cmd)
            .unwrap_err()
            .to_string()
            .contains("r_wrist_yaw")
    );
    assert!(world.step(0.0, &[0.0; 14]).is_err());
    // Velocity and position limits hold.
    let mut cmd = [0.0; 14];
    cmd[3] = 100.0;
    for _ in 0..2000 {
        world.step(0.001, &cmd).unwrap();
        assert!(world.qd()[3] <= world.robot().limits(3).max_velocity_rad_s + 1e-12);
    }
    assert!((world.q()[3] - world.robot().limits(3).upper_rad).abs() < 1e-12);
    assert_eq!(world.qd()[3], 0.0);
}

/// A `<mimic>` joint follows its joint in the world whatever it is commanded: `elbow = −0.5 ·
/// shoulder + 0.1`, within its limits; a mimic naming a joint that does not exist, or two
/// joints mimicking each other, is a one-line error naming them.
#[test]
fn a_mimic_joint_follows_its_joint_and_bad_mimics_are_named() {
    let mimic = ARM.replace(
        "<limit effort=\"10\" velocity=\"2.0\"/>",
        "<limit effort=\"10\" velocity=\"2.0\"/><mimic joint=\"shoulder\" multiplier=\"-0.5\" offset=\"0.1\"/>",
    );
    assert_ne!(mimic, ARM);
    let (robot, notes) = body::urdf::robot_from_urdf_noted(&mimic, |_, _| Ok(None)).unwrap();
    assert!(
        notes
            .iter()
            .any(|n| n.contains("mimic") && n.contains("elbow")),
        "{notes:?}"
    );
    let (shoulder, elbow) = (0, 1);
    assert_eq!(robot.mimic_of(elbow).map(|m| m.source), Some(shoulder));
    let skin = default_skin(&robot).unwrap();
    let mut w = World::new(robot, skin, WorldConfig::default(), 1).unwrap();
    assert!(
        (w.q()[elbow] - 0.1).abs() < 1e-12,
        "the offset holds at rest"
    );
    for _ in 0..200 {
        // the elbow is told to turn the other way: ignored
        w.step(0.001, &[1.0, -2.0]).unwrap();
    }
    let q = w.q().to_vec();
    assert!((q[shoulder] - 0.2).abs() < 1e-9, "{q:?}");
    assert!(
        (q[elbow] - (-0.5 * q[shoulder] + 0.1)).abs() < 1e-12,
        "{q:?}"
    );
    assert!((w.qd()[elbow] + 0.5).abs() < 1e-9, "{:?}", w.qd());
    w.set_joint_positions(&[-1.0, 3.0]).unwrap();
    assert!((w.q()[elbow] - 0.6).abs() < 1e-12, "{:?}", w.q());
    let nowhere = mimic.replace("mimic joint=\"shoulder\"", "mimic joint=\"wrist\"");
    let e = robot_from_urdf(&nowhere).unwrap_err().to_string();
    assert!(
        !e.contains('\n') && e.contains("wrist") && e.contains("elbow"),
        "{e}"
    );
    let looped = mimic.replace(
        "<limit lower=\"-1.5\" upper=\"1.2\" effort=\"40\" velocity=\"1.5\"/>",
        "<limit lower=\"-1.5\" upper=\"1.2\" effort=\"40\" velocity=\"1.5\"/><mimic joint=\"elbow\"/>",
    );
    let e = robot_from_urdf(&looped).unwrap_err().to_string();
    assert!(!e.contains('\n') && e.contains("loop"), "{e}");
}
