//! URDFs as real packages have them (issue 25): collision meshes in STL and OBJ under
//! `package://` paths, a visual mesh on a link without collision geometry, an empty `<texture/>`,
//! unknown tags. The robot of this test is written here, in a package layout of its own
//! (`PKG/urdf/robot.urdf` beside `PKG/meshes/…`), unlike the shipped robots; it explores with the
//! skin its meshes get. A mesh that is missing, truncated, huge or not a mesh, and a package that
//! resolves nowhere, are one-line errors naming the URDF's line, exit 2.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
}

/// A box's faces by corner (corner `i` has bit 0 for +x, 1 for +y, 2 for +z), each as a quad
/// counter-clockwise seen from outside, split into two triangles by the writers below.
const BOX_FACES: [[usize; 4]; 6] = [
    [0, 2, 3, 1],
    [4, 5, 7, 6],
    [0, 1, 5, 4],
    [2, 6, 7, 3],
    [0, 4, 6, 2],
    [1, 3, 7, 5],
];

/// A closed box of `x × y × z` metres as a binary STL in millimetres (12 triangles, outward).
fn box_stl_mm(x: f32, y: f32, z: f32) -> Vec<u8> {
    let (x, y, z) = (x * 500.0, y * 500.0, z * 500.0);
    let v = |i: usize| {
        [
            if i & 1 == 0 { -x } else { x },
            if i & 2 == 0 { -y } else { y },
            if i & 4 == 0 { -z } else { z },
        ]
    };
    let mut tris = Vec::new();
    for q in BOX_FACES {
        tris.push([v(q[0]), v(q[1]), v(q[2])]);
        tris.push([v(q[0]), v(q[2]), v(q[3])]);
    }
    let mut b = vec![0u8; 80];
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for p in t {
            for c in p {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

/// The same box as an OBJ in metres.
fn box_obj(x: f64, y: f64, z: f64) -> String {
    let mut s = String::new();
    for i in 0..8 {
        let c = |bit: usize, h: f64| if i & bit == 0 { -h / 2.0 } else { h / 2.0 };
        s += &format!("v {} {} {}\n", c(1, x), c(2, y), c(4, z));
    }
    for q in BOX_FACES {
        s += &format!("f {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1);
        s += &format!("f {} {} {}\n", q[0] + 1, q[2] + 1, q[3] + 1);
    }
    s
}

const URDF: &str = r#"<?xml version="1.0"?>
<robot name="meshbot">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/><texture/></material>
  <link name="base">
    <inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><mesh filename="package://meshbot_description/meshes/base.stl" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <link name="upper">
    <inertial><origin xyz="0 0 0.2"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.2"/><geometry><mesh filename="package://meshbot_description/meshes/upper.stl" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <link name="lower">
    <inertial><origin xyz="0 0 0.15"/><mass value="0.5"/><inertia ixx="0.005" iyy="0.005" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><mesh filename="../meshes/lower.obj"/></geometry><material name="grey"/></visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="50" velocity="1.0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="lower"/><origin xyz="0 0 0.4"/><axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="1.0"/>
  </joint>
  <gazebo reference="lower"><mu1>0.9</mu1></gazebo>
  <transmission name="t"><type>transmission_interface/SimpleTransmission</type></transmission>
</robot>
"#;

/// The package in a fresh folder; the URDF's path.
fn package(name: &str) -> (PathBuf, PathBuf) {
    let root = std::env::temp_dir().join(format!("hexskin-meshes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let pkg = root.join("meshbot_description");
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    std::fs::write(pkg.join("meshes/base.stl"), box_stl_mm(0.3, 0.3, 0.3)).unwrap();
    std::fs::write(pkg.join("meshes/upper.stl"), box_stl_mm(0.12, 0.12, 0.4)).unwrap();
    std::fs::write(pkg.join("meshes/lower.obj"), box_obj(0.1, 0.1, 0.3)).unwrap();
    let urdf = pkg.join("urdf/robot.urdf");
    std::fs::write(&urdf, URDF).unwrap();
    (root, urdf)
}

/// The lines of stderr that are not the leniency warnings.
fn errors(err: &str) -> usize {
    err.lines().filter(|l| !l.contains(" WARN ")).count()
}

fn run(args: &[&str], urdf: &Path) -> (i32, String, String) {
    let out = bin()
        .args(args)
        .arg(urdf)
        .arg("--json")
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_packaged_mesh_robot_loads_gets_a_skin_and_is_explored() {
    let (root, urdf) = package("ok");
    let (code, out, err) = run(&["explore", "--robot"], &urdf);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("<texture> element(s) without a filename ignored"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["dof"], 2, "{v}");
    // every link, the visual-only one too, has cells on its mesh
    assert!(v["cells"].as_u64().unwrap() >= 3, "{v}");
    let uncovered = v["uncovered_links"].as_array().cloned().unwrap_or_default();
    assert!(uncovered.is_empty(), "{v}");
    assert_eq!(v["tree_correct"], true, "{v}");
    std::fs::remove_dir_all(root).unwrap();
}

#[test]
fn the_package_is_found_on_the_package_path_too() {
    let (root, urdf) = package("path");
    // the package under share/, the URDF moved to a folder of its own: no folder above the URDF
    // holds the package, so only --package-path can find the meshes
    std::fs::create_dir_all(root.join("share")).unwrap();
    std::fs::rename(
        root.join("meshbot_description"),
        root.join("share/meshbot_description"),
    )
    .unwrap();
    std::fs::create_dir_all(root.join("elsewhere")).unwrap();
    let alone = root.join("elsewhere/robot.urdf");
    std::fs::write(
        &alone,
        URDF.replace(
            "../meshes/lower.obj",
            "package://meshbot_description/meshes/lower.obj",
        ),
    )
    .unwrap();
    let (code, _, err) = run(&["explore", "--robot"], &alone);
    assert_eq!(code, 2, "{err}");
    assert_eq!(errors(&err), 1, "{err}");
    assert!(
        err.contains("robot.urdf:6") && err.contains("resolves nowhere"),
        "{err}"
    );
    assert!(err.contains("searched"), "{err}");
    let pp = root.join("share").display().to_string();
    let (code, out, err) = run(&["explore", "--package-path", &pp, "--robot"], &alone);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["tree_correct"], true, "{v}");
    drop(urdf);
    std::fs::remove_dir_all(root).unwrap();
}

#[test]
fn broken_meshes_are_one_line_errors_naming_the_urdf_line() {
    let (root, urdf) = package("bad");
    let meshes = root.join("meshbot_description/meshes");
    let mut cut = box_stl_mm(0.3, 0.3, 0.3);
    cut.truncate(300);
    let mut huge = box_stl_mm(0.3, 0.3, 0.3);
    huge[80..84].copy_from_slice(&1_000_000_000u32.to_le_bytes());
    for (what, bytes, want) in [
        ("truncated", cut, "truncated"),
        ("huge", huge, "1000000000 triangles"),
        ("not a mesh", b"GIF89a this is a picture".to_vec(), "mesh"),
    ] {
        std::fs::write(meshes.join("base.stl"), &bytes).unwrap();
        let (code, _, err) = run(&["explore", "--robot"], &urdf);
        assert_eq!(code, 2, "{what}: {err}");
        assert_eq!(errors(&err), 1, "{what}: {err}");
        assert!(
            err.contains("robot.urdf:6") && err.contains(want),
            "{what}: {err}"
        );
    }
    std::fs::remove_file(meshes.join("base.stl")).unwrap();
    let (code, _, err) = run(&["explore", "--robot"], &urdf);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("robot.urdf:6") && err.contains("resolves nowhere"),
        "{err}"
    );
    std::fs::remove_dir_all(root).unwrap();
}

/// A base without skin (issue 25: "no cell stays still for every DoF" stopped the exploration):
/// the root is a body part without cells, the tree below it is exact, and the report says so.
#[test]
fn a_base_without_skin_is_the_root_and_the_tree_is_learned_below_it() {
    let (root, urdf) = package("bare");
    let bare = URDF.replace(
        r#"<collision><geometry><mesh filename="package://meshbot_description/meshes/base.stl" scale="0.001 0.001 0.001"/></geometry></collision>"#,
        "",
    );
    assert_ne!(bare, URDF);
    std::fs::write(&urdf, bare).unwrap();
    let (code, out, err) = run(&["explore", "--robot"], &urdf);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["root_has_cells"], false, "{v}");
    assert_eq!(v["tree_correct"], true, "{v}");
    assert_eq!(v["joints"], 2, "{v}");
    std::fs::remove_dir_all(root).unwrap();
}

/// The test package with `extra` links and joints added to its URDF and an 80 × 80 × 120 mm box
/// mesh written as `meshes/MESH` for them, explored: its folder, the JSON report and stderr.
fn explore_extended(name: &str, mesh: &str, extra: &str) -> (PathBuf, serde_json::Value, String) {
    let (root, urdf) = package(name);
    let meshes = urdf.parent().unwrap().join("../meshes");
    std::fs::write(meshes.join(mesh), box_stl_mm(0.08, 0.08, 0.12)).unwrap();
    std::fs::write(
        &urdf,
        URDF.replace("</robot>", &format!("{extra}\n</robot>")),
    )
    .unwrap();
    let (code, out, err) = run(&["explore", "--robot"], &urdf);
    assert_eq!(code, 0, "{err}");
    (root, serde_json::from_str(&out).unwrap(), err)
}

/// A prismatic finger is felt while it slides and takes its place in the tree; a link too small
/// for any cell is listed as a DoF the skin cannot observe, with its reason; the tree is exact.
#[test]
fn a_prismatic_finger_is_felt_a_bare_link_is_unobservable_and_the_tree_is_exact() {
    let extra = r#"
  <link name="finger">
    <inertial><origin xyz="0 0 0.06"/><mass value="0.2"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.06"/><geometry><mesh filename="package://meshbot_description/meshes/finger.stl" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="lower"/><child link="finger"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.05"/>
  </joint>
  <link name="sensor_mount"/>
  <joint name="tilt" type="revolute">
    <parent link="upper"/><child link="sensor_mount"/><origin xyz="0.06 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1.0"/>
  </joint>"#;
    let (root, v, _) = explore_extended("prismatic", "finger.stl", extra);
    assert_eq!(v["dof"], 4, "{v}");
    let unobservable = v["unobservable_dofs"].as_array().unwrap();
    let named: Vec<(&str, &str)> = unobservable
        .iter()
        .map(|u| (u["dof"].as_str().unwrap(), u["reason"].as_str().unwrap()))
        .collect();
    assert_eq!(named.len(), 1, "{v}");
    assert_eq!(named[0].0, "tilt");
    assert!(named[0].1.starts_with("moves no cell"), "{named:?}");
    assert_eq!(
        v["true_unobservable_dofs"],
        serde_json::json!(["tilt"]),
        "{v}"
    );
    assert_eq!(v["cells_without_id"], 0, "{v}");
    assert_eq!(v["true_tree"], v["tree"], "{v}");
    assert_eq!(v["matrix_error_entries"], serde_json::json!([]), "{v}");
    // shoulder, elbow and the slide, felt while it moved: the finger is a body part of its own
    assert_eq!(v["joints"], 3, "{v}");
    assert_eq!(v["tree_correct"], true, "{v}");
    std::fs::remove_dir_all(root).unwrap();
}

/// Two jaws on one motor: the second `<mimic>`s the first, mirrored. The world moves it only with
/// the first, so explore finds both jaws on one body part behind the first jaw's joint, and lists
/// the mimic as a DoF of its own that only follows.
#[test]
fn a_mimic_jaw_moves_with_its_joint_and_the_tree_is_exact() {
    let jaw = |name: &str, y: f64, mimic: &str| {
        format!(
            r#"
  <link name="{name}">
    <inertial><origin xyz="0 0 0.06"/><mass value="0.2"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.06"/><geometry><mesh filename="package://meshbot_description/meshes/jaw.stl" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <joint name="{name}_joint" type="revolute">
    <parent link="lower"/><child link="{name}"/><origin xyz="0 {y} 0.3"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="20" velocity="1.0"/>{mimic}
  </joint>"#
        )
    };
    let extra = jaw("jaw_a", 0.05, "")
        + &jaw(
            "jaw_b",
            -0.05,
            r#"<mimic joint="jaw_a_joint" multiplier="-1" offset="0"/>"#,
        );
    let (root, v, err) = explore_extended("mimic", "jaw.stl", &extra);
    assert!(
        err.contains("mimic") && err.contains("jaw_b_joint"),
        "the note: {err}"
    );
    assert_eq!(v["dof"], 4, "{v}");
    let unobservable = v["unobservable_dofs"].as_array().unwrap();
    assert_eq!(unobservable.len(), 1, "{v}");
    assert_eq!(unobservable[0]["dof"], "jaw_b_joint", "{v}");
    assert!(
        unobservable[0]["reason"]
            .as_str()
            .unwrap()
            .contains("moves only with `jaw_a_joint`"),
        "{v}"
    );
    assert_eq!(
        v["true_unobservable_dofs"],
        serde_json::json!(["jaw_b_joint"]),
        "{v}"
    );
    assert_eq!(v["matrix_error_entries"], serde_json::json!([]), "{v}");
    // shoulder, elbow, and the jaws' one joint: four body parts, both jaws on the last
    assert_eq!(v["joints"], 3, "{v}");
    assert_eq!(v["tree_correct"], true, "{v}");
    std::fs::remove_dir_all(root).unwrap();
}

/// `hexskin skin` tiles the package's meshes at the cell pitch and writes a scenario file that
/// runs as written (`organized`, the same cells) and as edited (a cell taken out); a cell listed
/// where it cannot land is a one-line error naming the file and the cell.
#[test]
fn the_default_mesh_skin_is_written_out_runs_and_can_be_edited() {
    let (root, urdf) = package("skinout");
    let file = root.join("skin.toml");
    let out = bin()
        .args(["skin", "--robot"])
        .arg(&urdf)
        .arg("--out")
        .arg(&file)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = v["cells"].as_u64().unwrap();
    // three boxes of 0.54, 0.22 and 0.14 m² at one cell per 0.87 dm²: far more than a few
    assert!(cells > 400, "{v}");
    assert_eq!(v["cut_off_cells"], 0, "{v}");
    assert!(
        v["max_cells_served"].as_u64() <= v["cells_per_interface"].as_u64(),
        "{v}"
    );
    assert_eq!(v["uncovered_links"], serde_json::json!([]), "{v}");
    let run_file = |path: &Path| {
        let out = bin()
            .arg("run")
            .arg(path)
            .args(["--duration", "0.3", "--json"])
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, stdout, err) = run_file(&file);
    assert_eq!(code, Some(0), "{err}");
    let r: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(r["cells"].as_u64(), Some(cells), "{r}");
    assert_eq!(r["organized"], true, "{r}");
    // take the last cell out of the first mesh patch
    let text = std::fs::read_to_string(&file).unwrap();
    let mut doc: toml::Table = toml::from_str(&text).unwrap();
    let patches = doc["skin"]["patches"].as_array().unwrap().clone();
    let first = patches[0].as_table().unwrap();
    let list = first["region"]["cells"].as_array().unwrap();
    let (keep, gone) = list.split_at(list.len() - 1);
    let mut edited = patches.clone();
    edited[0]["region"]["cells"] = toml::Value::Array(keep.to_vec());
    // the interfaces named by index may point past the shortened list: let them be placed again
    edited[0].as_table_mut().unwrap().remove("interfaces");
    doc["skin"]["patches"] = toml::Value::Array(edited.clone());
    let fewer = root.join("fewer.toml");
    std::fs::write(&fewer, toml::to_string(&doc).unwrap()).unwrap();
    let (code, stdout, err) = run_file(&fewer);
    assert_eq!(code, Some(0), "{err}");
    let r: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(r["cells"].as_u64(), Some(cells - 1), "{r}");
    // a row taken out of the middle of the largest mesh patch, its one interface kept below:
    // the cells above are cut off from every interface, get no ID, and the run says so
    let biggest = (0..patches.len())
        .max_by_key(|&k| patches[k]["region"]["cells"].as_array().map_or(0, Vec::len))
        .unwrap();
    let rows: Vec<i64> = patches[biggest]["region"]["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c[1].as_integer().unwrap())
        .collect();
    let (lo, hi) = (*rows.iter().min().unwrap(), *rows.iter().max().unwrap());
    assert!(hi - lo >= 2, "{rows:?}");
    let mid = (lo + hi) / 2;
    let mut cut = patches.clone();
    let kept: Vec<toml::Value> = cut[biggest]["region"]["cells"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c[1].as_integer() != Some(mid))
        .cloned()
        .collect();
    let above = kept
        .iter()
        .filter(|c| c[1].as_integer().unwrap() > mid)
        .count();
    cut[biggest]["region"]["cells"] = toml::Value::Array(kept);
    let below_port = toml::toml! { cell = 0
    port = 3 };
    cut[biggest]["interfaces"] = toml::Value::Array(vec![toml::Value::Table(below_port)]);
    let mut cut_doc = doc.clone();
    cut_doc["skin"]["patches"] = toml::Value::Array(cut);
    let cut_file = root.join("cut.toml");
    std::fs::write(&cut_file, toml::to_string(&cut_doc).unwrap()).unwrap();
    let (code, stdout, err) = run_file(&cut_file);
    assert_eq!(code, Some(0), "{err}");
    let r: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(r["organized"], false, "{r}");
    assert_eq!(r["cells_without_id"].as_u64(), Some(above as u64), "{r}");
    // a cell far off the mesh
    let g = gone[0].as_array().unwrap();
    let far = [g[0].as_integer().unwrap() + 500, g[1].as_integer().unwrap()];
    let mut bad = edited;
    bad[0]["region"]["cells"]
        .as_array_mut()
        .unwrap()
        .push(toml::Value::Array(
            far.iter().map(|&x| toml::Value::Integer(x)).collect(),
        ));
    doc["skin"]["patches"] = toml::Value::Array(bad);
    let broken = root.join("broken.toml");
    std::fs::write(&broken, toml::to_string(&doc).unwrap()).unwrap();
    let (code, _, err) = run_file(&broken);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(errors(&err), 1, "{err}");
    assert!(
        err.contains("broken.toml")
            && err.contains(&format!("[{}, {}]", far[0], far[1]))
            && err.contains("does not land"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(root);
}

/// `scripts/humanoid30.py` writes the 30-DoF humanoid of docs/EXPLORATION.md: it loads with 30
/// DoFs (six spherical joints taken as three revolute each), and its default skin reaches every
/// cell from an interface and organizes in a short run.
#[test]
fn the_humanoid_script_writes_a_30_dof_robot_whose_skin_organizes() {
    let root = std::env::temp_dir().join(format!("hexskin-humanoid30-{}", std::process::id()));
    std::fs::create_dir_all(&root).unwrap();
    let urdf = root.join("humanoid30.urdf");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../scripts/humanoid30.py");
    let made = Command::new("python3")
        .arg(script)
        .arg(&urdf)
        .status()
        .unwrap();
    assert!(made.success());
    let (code, out, err) = run(&["skin", "--robot"], &urdf);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("6 spherical joint(s)"), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["cells"].as_u64().unwrap() > 2000, "{v}");
    assert_eq!(v["cut_off_cells"], 0, "{v}");
    let scenario = root.join("scenario.toml");
    std::fs::write(
        &scenario,
        format!("[robot]\nurdf = {:?}\n", urdf.display().to_string()),
    )
    .unwrap();
    let out = bin()
        .arg("run")
        .arg(&scenario)
        .args(["--duration", "0.1", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(r["dof"], 30, "{r}");
    assert_eq!(r["organized"], true, "{r}");
    assert_eq!(r["cells_without_id"], 0, "{r}");
    let _ = std::fs::remove_dir_all(root);
}
