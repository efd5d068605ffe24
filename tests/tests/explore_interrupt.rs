//! A stop from outside while the robot explores its map (issue: nothing lost on interruption):
//! the structure and the tree, which were finished, are kept; the map, which was not, is left
//! out and said to be. Deterministic: the stop is asked for at a point of the robot's own
//! simulated clock (`files::interrupt::request`), not by a signal on the wall clock. Its own test
//! binary, because the stop flag is process-wide.

use apps::explore::{ExploreConfig, Orientation, explore, key_poses, wait_for_skin};
use apps::explored::ExploredBody;
use apps::host::Ticker;
use engine::link::{EngineWorld, ServeConfig};
use engine::observe::NullSink;
use robot::Stage;

fn config(robot: &body::Robot) -> ExploreConfig {
    ExploreConfig {
        orientation: Orientation::Auto,
        explorer: Default::default(),
        pattern: Default::default(),
        poses: Some(key_poses(robot)),
        joint_limits_rad: Vec::new(),
        translational_dofs: Vec::new(),
    }
}

/// Explore `loaded`'s robot, with `stop_at_s` of exploring time asked to stop.
fn run(loaded: &engine::scenario::Loaded, stop_at_s: Option<f64>) -> apps::explore::Exploration {
    let robot = engine::grasp::robot_model(loaded).unwrap();
    let serve = ServeConfig {
        tick_s: 0.005,
        joint_torque: None,
    };
    let mut sink = NullSink;
    let mut world = EngineWorld::new(loaded, 1, serve, &mut sink);
    let mut t = Ticker::start(&mut world, Stage::Scene).unwrap();
    let ready = wait_for_skin(&mut t).unwrap();
    let mut progress = |elapsed_s: f64| {
        if stop_at_s.is_some_and(|s| elapsed_s >= s) {
            files::interrupt::request(2);
        }
    };
    explore(&mut t, &config(&robot), ready, &mut progress).unwrap()
}

#[test]
fn a_stop_while_mapping_keeps_the_structure_and_the_tree() {
    let dir = std::env::temp_dir().join(format!("hexskin-explore-stop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = tests::workspace().join("scenarios/configs/urdf/branching_torso.urdf");
    let urdf = urdf.to_str().unwrap();
    // as `hexskin explore --robot branching_torso.urdf --sparse-skin` runs it
    let model = scenarios::cmd::explore::robot_from_arg(urdf, &[]).unwrap();
    let loaded = scenarios::cmd::explore::scenario_of(urdf, &[], 250.0, true, &model);
    let whole = run(&loaded, None);
    assert!(whole.interrupted.is_none() && whole.smm.is_some());
    // stopped one second into the map
    let stopped = run(&loaded, Some(whole.structure_time_s + 1.0));
    let e = stopped.interrupted.as_ref().expect("the stop is reported");
    assert_eq!(e.code, 130, "{e:?}");
    assert!(stopped.smm.is_none());
    assert_eq!(stopped.activity, whole.activity, "the structure is whole");
    assert_eq!(
        stopped.tree.as_ref().unwrap(),
        whole.tree.as_ref().unwrap(),
        "the tree is whole"
    );
    // what `explore --save` writes then: the tree without a map, which a grasp refuses by name
    let robot = engine::grasp::robot_model(&loaded).unwrap();
    let body = ExploredBody::of(&stopped, &robot.name, robot.dof());
    let path = dir.join("body.json");
    files::config::write_atomic(&path, body.to_json().as_bytes()).unwrap();
    let back = ExploredBody::load(&path, &robot.name, robot.dof()).unwrap();
    assert!(back.map.is_none() && back.tree.is_ok());
    let e = back
        .learnt("body.json")
        .err()
        .expect("no map to grasp with");
    assert!(e.msg.contains("stopped at the structure"), "{}", e.msg);
    std::fs::remove_dir_all(&dir).unwrap();
}
