//! Keyframes, playback context and the touch → guess → correction cycle on `vision4g`
//! (003 §2.1, 004 §II).

use body::humanoid::Humanoid;
use control::teach::{
    InterpreterConfig, Keyframe, Motion, Session, TeachError, TouchInterpreter, targets,
};

fn session() -> Session {
    let h = Humanoid::vision4g().unwrap();
    let motion = Motion::hold(&[0.0; 22], &[0.0, 1.0]).unwrap();
    let interp = TouchInterpreter::new(h.sensors.len(), 22, InterpreterConfig::default());
    Session::new(h, motion, interp, "test").unwrap()
}

#[test]
fn keyframes_interpolate_linearly_and_hold_at_the_ends() {
    let m = Motion::new(
        2,
        vec![
            Keyframe {
                time_s: 1.0,
                joints_rad: vec![1.0, -1.0],
            },
            Keyframe {
                time_s: 0.0,
                joints_rad: vec![0.0, 0.0],
            },
        ],
    )
    .unwrap();
    assert_eq!(m.posture_at(0.25), vec![0.25, -0.25]);
    assert_eq!(m.posture_at(-3.0), vec![0.0, 0.0]);
    assert_eq!(m.posture_at(9.0), vec![1.0, -1.0]);
    let mut m2 = m.clone();
    m2.set_keyframe(0.5, vec![2.0, 2.0]).unwrap();
    assert_eq!(m2.keyframes().len(), 3);
    assert_eq!(m2.posture_at(0.75), vec![1.5, 0.5]);
    m2.set_keyframe(0.5, vec![0.5, -0.5]).unwrap();
    assert_eq!(m2.keyframes().len(), 3, "same time replaces");
    assert!(m2.rms_error_deg(&m, 0.01).unwrap() < 1e-9);
    assert!(
        Motion::new(
            2,
            vec![Keyframe {
                time_s: 0.0,
                joints_rad: vec![0.0]
            }]
        )
        .is_err()
    );
    assert!(m2.set_keyframe(f64::NAN, vec![0.0, 0.0]).is_err());
}

#[test]
fn a_touch_edits_the_posture_there_and_a_correction_teaches_the_next_touch() {
    let mut s = session();
    let knee = s
        .humanoid()
        .robot
        .dof_names()
        .iter()
        .position(|n| *n == "r_knee")
        .unwrap();
    let push = vec![("r_shin/back".to_string(), 300.0)];
    let first = s.touch_named(0.5, &push).unwrap();
    assert_eq!(first.modification_rad, vec![0.0; 22], "nothing known yet");
    assert_eq!(
        s.motion().keyframes().len(),
        3,
        "the touched instant became a keyframe"
    );
    let ex = s.correct_named(&[("r_knee".into(), 0.6)]).unwrap();
    assert!((ex.modification_rad[knee] - 0.6).abs() < 1e-12);
    assert!((s.motion().posture_at(0.5)[knee] - 0.6).abs() < 1e-12);
    assert_eq!((s.touches(), s.corrections()), (1, 1));

    // Same sensor pushed twice as long at another instant: α = 2, so more knee than taught.
    let second = s
        .touch_named(0.9, &[("r_shin/back".into(), 600.0)])
        .unwrap();
    let before = 0.6 * (1.0 - 0.9) / 0.5; // linear between 0.5 s (0.6) and 1.0 s (0.0)
    assert!(
        second.modification_rad[knee] > 0.6,
        "{}",
        second.modification_rad[knee]
    );
    assert!(
        (second.posture_rad[knee] - (before + second.modification_rad[knee]).min(2.4)).abs() < 1e-9
    );
}

#[test]
fn context_reports_orientation_and_cog_velocity_of_the_playback() {
    let h = Humanoid::vision4g().unwrap();
    let names = h.robot.dof_names();
    let walk = targets::walk(&names).unwrap();
    let interp = TouchInterpreter::new(h.sensors.len(), 22, InterpreterConfig::default());
    let s = Session::new(h, walk, interp, "walk").unwrap();
    let c = s.context_at(0.2).unwrap();
    assert!(
        c.cog_velocity_m_s.norm() > 1e-3,
        "the CoG moves while walking: {:?}",
        c.cog_velocity_m_s
    );
    let still = session().context_at(0.3).unwrap();
    assert!(still.cog_velocity_m_s.norm() < 1e-12 && still.orientation_rad.norm() < 1e-12);
}

#[test]
fn bad_touches_and_corrections_are_clear_errors_and_learn_nothing() {
    let mut s = session();
    let e = s.correct_named(&[("r_knee".into(), 0.1)]).unwrap_err();
    assert!(matches!(e, TeachError::State(_)), "{e}");
    let e = s
        .touch_named(0.5, &[("r_tail/front".into(), 100.0)])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "touch on sensor `r_tail/front` that does not exist"
    );
    assert_eq!(s.touches(), 0);
    s.touch_named(0.5, &[("head/front".into(), 100.0)]).unwrap();
    let e = s.correct_named(&[("r_wing".into(), 0.1)]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "correction of joint `r_wing` that does not exist"
    );
    assert_eq!(s.corrections(), 0);
    assert!(s.interpreter().examples().is_empty());
    assert!(
        s.touch_named(0.5, &[]).is_err(),
        "a touch must push something"
    );
}
