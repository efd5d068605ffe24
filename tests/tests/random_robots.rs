//! Robots nobody here designed: random kinematic trees of 2–20 links (a static box base, links
//! attached to random earlier links by revolute joints about x, y or z — vertical ones included —
//! with random offsets and tilts; boxes, cylinders and spheres of random size), written as URDF.
//! The property, per robot:
//! 1. its default skin organizes (`hexskin run` of a scenario with the robot, 0.3 s);
//! 2. `hexskin explore --sparse-skin --no-smm` returns the exact kinematic tree, or no tree and
//!    says why (`empty_dofs_after`: the DoFs it could not see; `tree_error`, e.g. a body part
//!    between two joints that has no cell) — never a wrong tree.
//!
//! A handful of seeds run in the suite; `cargo test --release -p tests --test random_robots --
//! --ignored --nocapture` runs 200 (docs/EXPLORATION.md has the figures).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn hexskin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexskin-e2e"))
}

/// A random robot as URDF text (deterministic for `seed`), and its number of DoFs.
fn random_urdf(seed: u64) -> (String, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_0b07);
    let links = rng.random_range(2..=20usize);
    let mut s = format!("<?xml version=\"1.0\"?>\n<robot name=\"random_{seed}\">\n");
    // the length of each link along its own z, where children attach
    let mut reach = Vec::with_capacity(links);
    for i in 0..links {
        let (geometry, along) = if i == 0 {
            let (a, b, c) = (
                rng.random_range(0.15..0.3),
                rng.random_range(0.15..0.3),
                rng.random_range(0.1..0.3),
            );
            (format!("<box size=\"{a:.3} {b:.3} {c:.3}\"/>"), c / 2.0)
        } else {
            match rng.random_range(0..3) {
                0 => {
                    let (a, b, c) = (
                        rng.random_range(0.05..0.15),
                        rng.random_range(0.05..0.15),
                        rng.random_range(0.08..0.25),
                    );
                    (format!("<box size=\"{a:.3} {b:.3} {c:.3}\"/>"), c)
                }
                1 => {
                    let (r, l) = (rng.random_range(0.03..0.07), rng.random_range(0.08..0.25));
                    (
                        format!("<cylinder radius=\"{r:.3}\" length=\"{l:.3}\"/>"),
                        l,
                    )
                }
                _ => {
                    let r = rng.random_range(0.04..0.09);
                    (format!("<sphere radius=\"{r:.3}\"/>"), 2.0 * r)
                }
            }
        };
        // the geometry sits beyond the joint, along the link's z
        let centre = if i == 0 { 0.0 } else { along / 2.0 + 0.02 };
        reach.push(if i == 0 { along } else { along + 0.04 });
        let _ = writeln!(
            s,
            "  <link name=\"l{i}\"><inertial><origin xyz=\"0 0 {centre:.3}\"/><mass value=\"1.0\"/>\
             <inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>\
             <collision><origin xyz=\"0 0 {centre:.3}\"/><geometry>{geometry}</geometry></collision></link>"
        );
        if i > 0 {
            let parent = rng.random_range(0..i);
            let axis = ["1 0 0", "0 1 0", "0 0 1"][rng.random_range(0..3)];
            let (ox, oy) = (rng.random_range(-0.03..0.03), rng.random_range(-0.03..0.03));
            let (rr, rp) = (rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            let _ = writeln!(
                s,
                "  <joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{parent}\"/>\
                 <child link=\"l{i}\"/><origin xyz=\"{ox:.3} {oy:.3} {:.3}\" rpy=\"{rr:.3} {rp:.3} 0\"/>\
                 <axis xyz=\"{axis}\"/><limit lower=\"-1.5\" upper=\"1.5\" effort=\"20\" velocity=\"2\"/></joint>",
                reach[parent]
            );
        }
    }
    s.push_str("</robot>\n");
    (s, links - 1)
}

/// What one robot gave.
#[derive(Debug)]
struct Outcome {
    dofs: usize,
    organized: bool,
    tree_correct: bool,
    /// A tree was returned (`tree` not null).
    tree_given: bool,
    unseen: Vec<u64>,
    tree_error: Option<String>,
    error: Option<String>,
}

impl Outcome {
    /// The property: organized, and the exact tree, or no tree with the reason.
    fn holds(&self) -> bool {
        let says_why = !self.unseen.is_empty() || self.tree_error.is_some();
        self.error.is_none()
            && self.organized
            && (self.tree_correct || (!self.tree_given && says_why))
    }
}

fn try_robot(seed: u64, dir: &Path) -> Outcome {
    let (urdf, dofs) = random_urdf(seed);
    let file = dir.join(format!("random_{seed}.urdf"));
    std::fs::write(&file, urdf).unwrap();
    let scenario = dir.join(format!("random_{seed}.toml"));
    std::fs::write(
        &scenario,
        format!("[robot]\nurdf = \"random_{seed}.urdf\"\n\n[run]\nduration_s = 0.3\n"),
    )
    .unwrap();
    let mut o = Outcome {
        dofs,
        organized: false,
        tree_correct: false,
        tree_given: false,
        unseen: vec![],
        tree_error: None,
        error: None,
    };
    let run = hexskin()
        .args(["--json", "run"])
        .arg(&scenario)
        .output()
        .unwrap();
    if !run.status.success() {
        o.error = Some(format!(
            "run: {}",
            String::from_utf8_lossy(&run.stderr).trim()
        ));
        return o;
    }
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    o.organized = v["organized"] == true;
    let x = hexskin()
        .args([
            "--json",
            "--seed",
            &seed.to_string(),
            "explore",
            "--sparse-skin",
            "--no-smm",
            "--robot",
        ])
        .arg(&file)
        .output()
        .unwrap();
    if !x.status.success() {
        o.error = Some(format!(
            "explore: {}",
            String::from_utf8_lossy(&x.stderr).trim()
        ));
        return o;
    }
    let v: serde_json::Value = serde_json::from_slice(&x.stdout).unwrap();
    o.tree_correct = v["tree_correct"] == true;
    o.tree_given = !v["tree"].is_null();
    o.tree_error = v["tree_error"].as_str().map(str::to_string);
    o.unseen = v["empty_dofs_after"]
        .as_array()
        .map(|a| a.iter().filter_map(|d| d.as_u64()).collect())
        .unwrap_or_default();
    o
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hexskin-random-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The generator is deterministic and gives the sizes it promises.
#[test]
fn random_robots_are_reproducible_trees_of_2_to_20_links() {
    for seed in 0..50 {
        let (a, dofs) = random_urdf(seed);
        assert_eq!(a, random_urdf(seed).0);
        assert!((1..=19).contains(&dofs));
        let robot = body::urdf::robot_from_urdf(&a).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_eq!(robot.dof(), dofs, "seed {seed}");
    }
}

/// A handful of the 200 (small ones, for the suite's time).
#[test]
fn a_handful_of_random_robots_organize_and_explore() {
    let dir = scratch("few");
    let seeds: Vec<u64> = (0..200)
        .filter(|&s| random_urdf(s).1 <= 4)
        .take(4)
        .collect();
    assert_eq!(seeds.len(), 4);
    for seed in seeds {
        let o = try_robot(seed, &dir);
        assert!(o.holds(), "seed {seed}: {o:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The documented run: 200 seeds, one line each, the failures listed at the end.
#[test]
#[ignore = "about 200 explorations; run in release"]
fn two_hundred_random_robots() {
    let dir = scratch("200");
    let mut failed = Vec::new();
    let (mut exact, mut refused, mut dofs) = (0, 0, 0);
    for seed in 0..200 {
        let o = try_robot(seed, &dir);
        eprintln!("seed {seed:3}: {o:?}");
        dofs += o.dofs;
        match (o.holds(), o.tree_correct) {
            (true, true) => exact += 1,
            (true, false) => refused += 1,
            (false, _) => failed.push((seed, o)),
        }
    }
    eprintln!(
        "exact tree {exact}, no tree with the reason {refused}, property broken {} ({:.1} DoFs on average)",
        failed.len(),
        dofs as f64 / 200.0
    );
    for (seed, o) in &failed {
        eprintln!("  seed {seed}: {o:?}");
    }
    assert!(
        failed.is_empty(),
        "{} of 200 robots broke the property",
        failed.len()
    );
}
