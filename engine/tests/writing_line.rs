//! The writer of the recognition demo behind the robot's line (`engine::writer`): it writes only
//! on an arm that stands still, the stage ends once everything is written, and a command it
//! cannot take is refused.

use body::builtin::sara::sara;
use engine::writer::{FIRST_SYMBOL_S, PAUSE_S, STILL_S, WritingWorld};
use robot::{LinkError, RobotCommand, RobotLink, Stage};

/// Run `world` with `command(tick)` until the stage ends; the ticks it ran.
fn drive(world: &mut WritingWorld<'_>, command: impl Fn(u64, usize) -> RobotCommand) -> u64 {
    let info = world.start(Stage::Scene).unwrap();
    let mut tick = 0;
    loop {
        match world.exchange(&command(tick, info.dof)) {
            Ok(input) => {
                assert_eq!(input.encoder_samples.len(), input.joint_torques.len());
                assert_eq!(input.wrenches.len(), 2 * input.joint_torques.len());
                assert!(input.skin.samples.is_empty(), "this arm has no skin");
            }
            Err(LinkError::Ended) => return tick,
            Err(e) => panic!("{e}"),
        }
        tick += 1;
        assert!(tick < 60_000, "the stage never ended");
    }
}

#[test]
fn symbols_are_written_one_after_another_on_a_still_arm() {
    let robot = sara().unwrap();
    let mut world = WritingWorld::new(&robot, 2, vec![1, 7], 5, None).unwrap();
    let ticks = drive(&mut world, RobotCommand::hold);
    let (written, _, end_s) = world.finish().unwrap();
    assert_eq!(written.len(), 2);
    assert!((written[0].t_start_s - FIRST_SYMBOL_S).abs() < 1e-9);
    for w in &written {
        assert!(["1", "7"].contains(&w.truth.as_str()), "{}", w.truth);
        assert!(w.t_end_s > w.t_start_s);
        assert!((40.0..=61.0).contains(&w.height_mm), "{}", w.height_mm);
    }
    // the second waits out the pause after the first; the stage ends after the last pause
    let gap = written[1].t_start_s - written[0].t_end_s;
    assert!((PAUSE_S..PAUSE_S + 0.002).contains(&gap), "{gap}");
    assert!(end_s >= written[1].t_end_s + PAUSE_S, "{end_s}");
    assert_eq!(ticks as f64, (end_s * 1e3).ceil());
    // nobody published anything: no estimate to score
    assert!(written.iter().all(|w| w.loc_err_mm.is_none()));
}

#[test]
fn the_writer_waits_for_the_arm_to_stand_still() {
    let robot = sara().unwrap();
    let mut world = WritingWorld::new(&robot, 1, vec![3], 6, None).unwrap();
    // the robot swings joint 1 for its first 1.5 s
    let moving_until_tick = 1500;
    drive(&mut world, |tick, dof| {
        let mut v = vec![0.0; dof];
        if tick < moving_until_tick {
            v[0] = 0.05;
        }
        RobotCommand::velocity(tick, v)
    });
    let (written, q, _) = world.finish().unwrap();
    assert_eq!(written.len(), 1);
    let still_from = moving_until_tick as f64 * 1e-3;
    assert!(
        // the last moving step is one sensor period (125 µs) before the first still one
        written[0].t_start_s >= still_from + STILL_S - 125e-6 - 1e-9,
        "writing began at {} s, the arm stood still from {still_from} s",
        written[0].t_start_s
    );
    // the arm went where it was sent: 0.05 rad/s for 1.5 s from home
    let home = body::builtin::sara::HOME_Q_RAD;
    assert!((q[0] - home[0] - 0.075).abs() < 1e-6, "{}", q[0]);
}

#[test]
fn positions_a_second_start_and_a_wrong_tick_are_refused() {
    let robot = sara().unwrap();
    let mut world = WritingWorld::new(&robot, 1, vec![0], 1, None).unwrap();
    let info = world.start(Stage::Scene).unwrap();
    assert!(world.start(Stage::Scene).is_err());
    let err = world
        .exchange(&RobotCommand {
            tick: 0,
            target: robot::JointTarget::PositionRad(vec![0.0; info.dof]),
            operator: None,
        })
        .unwrap_err()
        .to_string();
    assert!(err.contains("velocities"), "{err}");
    let err = world
        .exchange(&RobotCommand::hold(5, info.dof))
        .unwrap_err()
        .to_string();
    assert!(err.contains("expected tick 0"), "{err}");
    assert!(WritingWorld::new(&robot, 1, vec![], 1, None).is_err());
}
