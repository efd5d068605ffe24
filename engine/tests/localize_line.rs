//! The touch experiment across the robot's line (`engine::localize`, `apps::localize`): the robot
//! side, which sees only the `RobotInput` of each tick, gives the same scores as the estimator
//! fed in one loop with nothing between; a robot that says nothing is scored as one that felt
//! nothing; and the world refuses what does not fit the experiment.

use body::builtin::sara::{FtSensorFrames, sara};
use body::skin::default_skin;
use engine::localize::{CELL_REPORT_N, LocalizeWorld};
use estimator::intrinsic::TouchSensing;
use estimator::intrinsic::experiment::{
    ExperimentConfig, Motion, RandomTouches, TouchWorld, random_touches, run_experiment_observed,
    skin_every,
};
use robot::{RobotCommand, RobotLink, Stage};

fn setup(
    n: usize,
    contacts: usize,
    profile: &str,
    seed: u64,
) -> (
    body::Robot,
    Vec<estimator::intrinsic::Touch>,
    ExperimentConfig,
) {
    let robot = sara().unwrap();
    let plan = RandomTouches::new(n, contacts);
    let touches = random_touches(
        &robot,
        &FtSensorFrames::sara(),
        &Motion::sara_rest(),
        &plan,
        seed,
    )
    .unwrap();
    let cfg = ExperimentConfig {
        model_error: profile.into(),
        record_trajectories: true,
        ..ExperimentConfig::default()
    };
    (robot, touches, cfg)
}

fn world(
    robot: &body::Robot,
    touches: &[estimator::intrinsic::Touch],
    cfg: &ExperimentConfig,
    seed: u64,
) -> TouchWorld {
    let skin = default_skin(robot).unwrap();
    let frames = FtSensorFrames::sara();
    TouchWorld::new(
        robot,
        &frames,
        &skin,
        touches,
        &Motion::sara_rest(),
        cfg,
        seed,
    )
    .unwrap()
}

#[test]
fn the_line_gives_the_scores_of_the_single_loop() {
    for (contacts, profile, seed) in [(1, "typical", 7), (2, "none", 8)] {
        let (robot, touches, cfg) = setup(5, contacts, profile, seed);
        let skin = default_skin(&robot).unwrap();
        let direct = run_experiment_observed(
            &robot,
            &FtSensorFrames::sara(),
            &skin,
            &touches,
            &Motion::sara_rest(),
            &cfg,
            seed,
            &mut |_, _| {},
            &mut |_| {},
        )
        .unwrap();
        let w = world(&robot, &touches, &cfg, seed);
        let sensing = TouchSensing::new(w.robot_model(), &skin, &cfg).unwrap();
        let mut line = LocalizeWorld::new(w, &robot, None).unwrap();
        let plan = apps::localize::LocalizePlan {
            sensing,
            skin_every: skin_every(&cfg),
            panel: None,
            ticks: line.ticks(),
        };
        let run = apps::localize::run(&mut line, plan).unwrap();
        let out = line.finish().unwrap();
        assert_eq!(run.incomplete_steps, 0);
        assert_eq!(
            out.result.outcomes, direct.outcomes,
            "{profile}, {contacts}"
        );
        assert_eq!(out.result.report, direct.report);
        assert_eq!(
            out.result.intrinsic_false_reports,
            direct.intrinsic_false_reports
        );
        assert_eq!(out.result.skin_false_reports, direct.skin_false_reports);
        // the trajectories are the robot's; only their time stamps went through nanoseconds
        assert_eq!(run.trajectories.len(), direct.trajectories.len());
        assert!(
            out.result
                .report
                .methods
                .intrinsic
                .detection_rate
                .unwrap_or(0.0)
                > 0.0,
            "the touches were felt"
        );
    }
}

/// What crosses in one tick: eight sensor steps of every force sensor and the encoders, and on
/// skin steps only the cells that feel something.
#[test]
fn a_tick_carries_eight_steps_and_only_the_loaded_cells() {
    let (robot, touches, cfg) = setup(2, 1, "typical", 3);
    let mut line = LocalizeWorld::new(world(&robot, &touches, &cfg, 3), &robot, None).unwrap();
    let info = line.start(Stage::Scene).unwrap();
    assert_eq!(info.tick_ns, 1_000_000);
    let mut loaded_cells = 0;
    for tick in 0..line.ticks() {
        let input = line.exchange(&RobotCommand::hold(tick, info.dof)).unwrap();
        if tick < line.ticks() - 1 {
            assert_eq!(input.encoder_samples.len(), 8);
            assert_eq!(input.joint_torques.len(), 8);
            assert_eq!(input.wrenches.len(), 16);
        }
        assert_eq!(
            input.joint_torques[0].joints,
            vec![1, 2, 4, 5],
            "SARA's four"
        );
        assert!(input.encoders.q_motor_rad.is_some());
        assert_eq!(input.t_ns, (tick + 1) * 1_000_000);
        for s in &input.skin.samples {
            assert!(s.force_n.iter().any(|&f| f > CELL_REPORT_N));
        }
        loaded_cells += input.skin.samples.len();
    }
    assert!(loaded_cells > 0, "the touches loaded some cells");
    let out = line.finish().unwrap();
    // nothing was published: no contact was ever reported, so none was detected
    let i = &out.result.report.methods.intrinsic;
    assert_eq!(i.detection_rate, Some(0.0));
    assert!(out.result.outcomes.iter().all(|o| !o.intrinsic.detected));
}

#[test]
fn the_world_refuses_moves_a_second_start_and_ticks_past_the_end() {
    let (robot, touches, cfg) = setup(1, 1, "none", 4);
    let mut line = LocalizeWorld::new(world(&robot, &touches, &cfg, 4), &robot, None).unwrap();
    assert!(
        line.exchange(&RobotCommand::hold(0, 7)).is_err(),
        "before start"
    );
    let info = line.start(Stage::Scene).unwrap();
    assert!(line.start(Stage::Scene).is_err());
    let moving = RobotCommand::velocity(0, vec![0.1; info.dof]);
    let err = line.exchange(&moving).unwrap_err().to_string();
    assert!(err.contains("must be a hold"), "{err}");
    let ticks = line.ticks();
    for tick in 0..ticks {
        line.exchange(&RobotCommand::hold(tick, info.dof)).unwrap();
    }
    let err = line
        .exchange(&RobotCommand::hold(ticks, info.dof))
        .unwrap_err()
        .to_string();
    assert!(err.contains("ended"), "{err}");
    // a method nobody knows is refused, not scored
    let bad = robot::RobotOutput::Contacts(robot::output::ContactEstimates {
        t_ns: 0,
        method: "telepathy".into(),
        contacts: vec![],
    });
    assert!(line.publish(&bad).is_err());
}
