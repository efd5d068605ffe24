//! Seeded experiments: the figures issue 6 asks for ("must show"). The numbers they measure
//! are written up in docs/LOCALIZATION.md; rerun with
//! `cargo test -p estimator intrinsic::tests -- --nocapture`.

use body::builtin::sara::{FtSensorFrames, sara};
use body::skin::default_skin;

use super::IntrinsicError;
use super::experiment::*;

/// The experiment with 000's SARA layout (16 measurements).
fn run(touches: &[Touch], motion: &Motion, seed: u64) -> ExperimentResult {
    run_with(touches, motion, seed, "sara")
}

/// The experiment with the torque sensors of `layout`.
fn run_with(touches: &[Touch], motion: &Motion, seed: u64, layout: &str) -> ExperimentResult {
    let cfg = ExperimentConfig {
        joint_sensors: layout.into(),
        ..ExperimentConfig::default()
    };
    run_config(touches, motion, seed, &cfg)
}

fn run_config(
    touches: &[Touch],
    motion: &Motion,
    seed: u64,
    cfg: &ExperimentConfig,
) -> ExperimentResult {
    let robot = sara().unwrap();
    let skin = default_skin(&robot).unwrap();
    run_experiment(
        &robot,
        &FtSensorFrames::sara(),
        &skin,
        touches,
        motion,
        cfg,
        seed,
    )
    .unwrap()
}

fn random(n: usize, contacts: usize, range: [f64; 2], motion: &Motion, seed: u64) -> Vec<Touch> {
    let robot = sara().unwrap();
    let plan = RandomTouches {
        force_range_n: range,
        ..RandomTouches::new(n, contacts)
    };
    random_touches(&robot, &FtSensorFrames::sara(), motion, &plan, seed).unwrap()
}

fn structure_only(touches: Vec<Touch>) -> Vec<Touch> {
    touches
        .into_iter()
        .filter(|t| t.link != "sara/ee")
        .collect()
}

fn p95(values: impl Iterator<Item = f64>) -> f64 {
    Percentiles::of(&values.collect::<Vec<_>>())
        .p95
        .expect("values to rank")
}

/// Single contacts ≥ 3 N on the structure at rest, default noise: p95 localization error ≤ 10 mm
/// in the 3–10 N and > 10 N bins, p95 force error ≤ 0.3 N, every touch detected.
#[test]
fn static_single_contacts_of_three_newtons_and_more_meet_the_spec() {
    let m = Motion::sara_rest();
    let touches = structure_only(random(60, 1, [3.0, 30.0], &m, 11));
    let r = run(&touches, &m, 11);
    let intrinsic = &r.report.methods.intrinsic;
    for bin in &intrinsic.by_force[2..] {
        assert!(
            bin.touches >= 10,
            "bin {:?} has only {} touches",
            bin.lo_n,
            bin.touches
        );
        assert_eq!(bin.detection_rate, Some(1.0), "bin from {} N", bin.lo_n);
        let p = bin.loc_err_mm.p95.unwrap();
        eprintln!(
            "static bin {}..{:?} N: {} touches, loc p50 {:.2} mm p95 {p:.2} mm",
            bin.lo_n,
            bin.hi_n,
            bin.touches,
            bin.loc_err_mm.p50.unwrap()
        );
        assert!(p <= 10.0, "p95 {p} mm in the bin from {} N", bin.lo_n);
    }
    let f95 = intrinsic.force_err_n.p95.unwrap();
    eprintln!(
        "static force error p50 {:.3} N p95 {f95:.3} N, latency {:?} ms",
        intrinsic.force_err_n.p50.unwrap(),
        intrinsic.latency_ms
    );
    assert!(f95 <= 0.3, "force error p95 {f95} N");
    let wrong: Vec<_> = r
        .outcomes
        .iter()
        .filter(|o| o.intrinsic.right_link < 0.5)
        .collect();
    eprintln!("touches attributed to another link: {wrong:?}");
    assert!(
        wrong.len() * 10 <= r.outcomes.len(),
        "at least 90 % on the right link"
    );
}

/// Two simultaneous contacts on different links (structure + beyond the wrist): both localized.
#[test]
fn two_simultaneous_contacts_on_different_links_are_both_localized() {
    let m = Motion::sara_rest();
    let touches = random(16, 2, [3.0, 30.0], &m, 5);
    assert!(
        touches
            .chunks(2)
            .all(|c| c[0].t0 == c[1].t0 && c[0].link != c[1].link)
    );
    let r = run(&touches, &m, 5);
    let bin = &r.report.methods.intrinsic.by_contacts;
    assert_eq!(bin.len(), 1);
    assert_eq!(bin[0].contacts, 2);
    assert_eq!(bin[0].detection_rate, Some(1.0));
    let p = bin[0].loc_err_mm.p95.unwrap();
    eprintln!(
        "two contacts: loc p50 {:.2} mm p95 {p:.2} mm",
        bin[0].loc_err_mm.p50.unwrap()
    );
    assert!(p <= 10.0, "p95 {p} mm");
    assert!(
        r.outcomes
            .iter()
            .filter(|o| o.intrinsic.right_link < 0.5)
            .count()
            * 10
            <= r.outcomes.len()
    );
}

fn touch_on_cell_centre(link: &str, force_n: f64) -> Touch {
    use nalgebra::Point3;
    let robot = sara().unwrap();
    let skin = default_skin(&robot).unwrap();
    let li = robot.link_index(link).unwrap();
    let q = body::builtin::sara::HOME_Q_RAD;
    let poses = robot.link_poses(&q);
    let cells: Vec<_> = skin.cells().filter(|c| c.link == li).collect();
    let cell = cells[cells.len() / 2];
    let frame = poses[li] * cell.pose_in_link;
    let p = super::skin::project_on_link(
        &robot,
        li,
        &poses[li],
        &(frame * Point3::new(0.001, 0.002, 0.0)),
    );
    let f = -(frame.rotation * nalgebra::Vector3::z()) * force_n;
    Touch {
        link: link.into(),
        p: [p.x, p.y, p.z],
        f: [f.x, f.y, f.z],
        t0: 0.4,
        duration_s: 0.5,
    }
}

/// A 0.5 N touch: the skin detects it, the intrinsic method reports nothing (below its 2 N
/// threshold). A 40 N touch: the skin saturates (three 10 N sensors), the intrinsic force is right.
#[test]
fn light_touches_belong_to_the_skin_and_heavy_ones_to_the_intrinsic_sense() {
    let m = Motion::sara_rest();
    let light = run(&[touch_on_cell_centre("sara/link4", 0.5)], &m, 2);
    let o = &light.outcomes[0];
    assert!(o.skin.detected, "{o:?}");
    assert!(o.skin.loc_err_m.unwrap() < 0.005);
    assert!(!o.intrinsic.detected, "{o:?}");
    assert_eq!(light.intrinsic_false_reports, 0);
    let heavy = run(&[touch_on_cell_centre("sara/link4", 40.0)], &m, 2);
    let o = &heavy.outcomes[0];
    eprintln!(
        "40 N touch: skin force error {:?} N, intrinsic {:?} N",
        o.skin.force_err_n, o.intrinsic.force_err_n
    );
    assert!(o.skin.force_err_n.unwrap() > 8.0, "{o:?}");
    assert!(o.intrinsic.force_err_n.unwrap() < 0.3, "{o:?}");
    assert!(o.intrinsic.loc_err_m.unwrap() < 0.005, "{o:?}");
}

/// The robot moving (joint sines): intrinsic p95 at most 2× the static figure on the same touches.
#[test]
fn moving_robot_localizes_within_twice_the_static_error() {
    let moving = Motion::sara_sines();
    let touches = structure_only(random(40, 1, [3.0, 30.0], &moving, 21));
    let rm = run(&touches, &moving, 21);
    // The same touches, given at the pose of their start, on the resting robot.
    let rest = Motion::sara_rest();
    let robot = sara().unwrap();
    let relocated: Vec<Touch> = touches
        .iter()
        .map(|t| {
            let (q, _, _) = moving.state(t.t0);
            let li = robot.link_index(&t.link).unwrap();
            let from = robot.link_poses(&q)[li];
            let to = robot.link_poses(&body::builtin::sara::HOME_Q_RAD)[li];
            let p = to * from.inverse_transform_point(&nalgebra::Point3::from(t.p));
            let f = to.rotation * from.inverse_transform_vector(&nalgebra::Vector3::from(t.f));
            Touch {
                p: [p.x, p.y, p.z],
                f: [f.x, f.y, f.z],
                ..t.clone()
            }
        })
        .collect();
    let rs = run(&relocated, &rest, 21);
    let err = |r: &ExperimentResult| {
        p95(r
            .outcomes
            .iter()
            .filter_map(|o| o.intrinsic.loc_err_m)
            .map(|e| e * 1000.0))
    };
    let (moving_p95, static_p95) = (err(&rm), err(&rs));
    eprintln!(
        "moving p95 {moving_p95:.2} mm, static p95 {static_p95:.2} mm, detection moving {:?} static {:?}",
        rm.report.methods.intrinsic.detection_rate, rs.report.methods.intrinsic.detection_rate
    );
    assert!(
        moving_p95 <= 2.0 * static_p95,
        "moving {moving_p95} mm vs static {static_p95} mm"
    );
    // The structure threshold rises with speed (2 → 4 N, 000): touches above 4 N are all found.
    let strong: Vec<_> = rm.outcomes.iter().filter(|o| o.force_n >= 4.0).collect();
    assert!(strong.len() >= 20);
    assert!(strong.iter().all(|o| o.intrinsic.detected), "{strong:?}");
}

#[test]
fn same_seed_same_report() {
    let m = Motion::sara_sines();
    let t = random(6, 1, [0.3, 30.0], &m, 3);
    let a = serde_json::to_string(&run(&t, &m, 3).report).unwrap();
    let b = serde_json::to_string(&run(&t, &m, 3).report).unwrap();
    assert_eq!(a, b);
    let c = serde_json::to_string(&run(&t, &m, 4).report).unwrap();
    assert_ne!(a, c, "another seed draws other noise");
}

#[test]
fn bad_touches_and_robots_without_ft_frames_are_errors() {
    let robot = sara().unwrap();
    let skin = default_skin(&robot).unwrap();
    let cfg = ExperimentConfig::default();
    let m = Motion::sara_rest();
    let bad = Touch {
        link: "sara/link8".into(),
        p: [0.0; 3],
        f: [1.0, 0.0, 0.0],
        t0: 0.4,
        duration_s: 0.5,
    };
    let err =
        run_experiment(&robot, &FtSensorFrames::sara(), &skin, &[bad], &m, &cfg, 1).unwrap_err();
    assert_eq!(
        err,
        IntrinsicError::UnknownLink {
            robot: "sara".into(),
            link: "sara/link8".into()
        }
    );
    assert_eq!(
        err.to_string(),
        "link `sara/link8` does not exist on robot `sara`"
    );
    let other = body::builtin::builtin("vision4g").unwrap();
    let err = run_experiment(
        &other,
        &FtSensorFrames::sara(),
        &skin,
        &[],
        &Motion::Rest {
            q_rad: vec![0.0; other.dof()],
        },
        &cfg,
        1,
    )
    .unwrap_err();
    assert!(
        matches!(err, IntrinsicError::MissingFtFrame { sensor: "base", .. }),
        "{err}"
    );
    let early = Touch {
        link: "sara/link4".into(),
        p: [0.0; 3],
        f: [1.0, 0.0, 0.0],
        t0: 0.1,
        duration_s: 0.5,
    };
    assert!(
        run_experiment(
            &robot,
            &FtSensorFrames::sara(),
            &skin,
            &[early],
            &m,
            &cfg,
            1
        )
        .is_err()
    );
}

/// Pairs of structure touches pressed at once, one on a link in `near`, one on a link in `far`.
fn structure_pairs(near: &[&str], far: &[&str], seed: u64) -> Vec<Touch> {
    let m = Motion::sara_rest();
    let all = structure_only(random(160, 1, [4.0, 20.0], &m, seed));
    let a: Vec<&Touch> = all
        .iter()
        .filter(|t| near.contains(&t.link.as_str()))
        .collect();
    let b: Vec<&Touch> = all
        .iter()
        .filter(|t| far.contains(&t.link.as_str()))
        .collect();
    a.iter()
        .zip(&b)
        .enumerate()
        .flat_map(|(i, (x, y))| {
            let t0 = FIRST_TOUCH_S + 0.05 + 0.65 * i as f64;
            [
                Touch {
                    t0,
                    duration_s: 0.5,
                    ..(*x).clone()
                },
                Touch {
                    t0,
                    duration_s: 0.5,
                    ..(*y).clone()
                },
            ]
        })
        .collect()
}

/// Two contacts both on the structure with at least four joints between their links (base or
/// link 1 with link 5, 6 or 7), a torque sensor in every joint: the joints between feel only the
/// distal contact, which splits the structure wrench (see `Localizer::two_on_structure`); both
/// are localized.
#[test]
fn two_contacts_on_the_structure_four_joints_apart_are_separated() {
    let touches = structure_pairs(
        &["sara/base", "sara/link1"],
        &["sara/link5", "sara/link6", "sara/link7"],
        21,
    );
    assert!(touches.len() >= 12, "{} touches", touches.len());
    let r = run_with(&touches, &Motion::sara_rest(), 21, "all-joints");
    let bin = &r.report.methods.intrinsic.by_contacts[0];
    assert_eq!(bin.contacts, 2);
    let p = bin.loc_err_mm.p95.unwrap();
    eprintln!(
        "two on the structure, ≥ 4 joints apart ({} touches): detected {:?}, loc p50 {:.2} mm p95 {p:.2} mm, force p95 {:?} N",
        bin.touches,
        bin.detection_rate,
        bin.loc_err_mm.p50.unwrap(),
        r.report.methods.intrinsic.force_err_n.p95
    );
    // 65 of 66 within the 30 mm gate (the scoring without a gate counted all 66)
    assert!(
        bin.detection_rate.unwrap() >= 0.95,
        "{:?}",
        bin.detection_rate
    );
    assert!(p <= 10.0, "p95 {p} mm");
}

/// Closer pairs (one to three joints between the touched links) are not separated reliably: the
/// split needs four joints that feel only the distal contact. What happens instead (printed for
/// docs/LOCALIZATION.md): a merged line (one estimate or none), or, when a point lies near a joint
/// so that a pair four joints apart also fits, a split that may be right or wrong.
#[test]
fn two_contacts_on_the_structure_close_together_are_not_reliably_separated() {
    let touches = structure_pairs(
        &["sara/link2", "sara/link3"],
        &["sara/link4", "sara/link5"],
        22,
    );
    let r = run(&touches, &Motion::sara_rest(), 22);
    let bin = &r.report.methods.intrinsic.by_contacts[0];
    let right = |o: &TouchOutcome| o.intrinsic.loc_err_m.is_some_and(|e| e <= 0.01);
    let both = r
        .outcomes
        .chunks(2)
        .filter(|c| right(&c[0]) && right(&c[1]))
        .count();
    eprintln!(
        "two on the structure, < 4 joints apart ({} touches): matched {:?}, loc p50 {:?} mm p95 {:?} mm, pairs with both within 10 mm: {both} of {}",
        bin.touches,
        bin.detection_rate,
        bin.loc_err_mm.p50,
        bin.loc_err_mm.p95,
        r.outcomes.len() / 2
    );
    assert!(bin.loc_err_mm.p95.is_none_or(|p| p > 10.0));
    assert!(both < r.outcomes.len() / 2);
}

/// 000: "currently only two contacts can be properly detected". With SARA's 16 measurements (four
/// joint torques) the derivation allows a second contact on the structure only across all four
/// sensed joints (base or link 1 with link 6 or 7 for joints 2, 3, 5, 6): one beyond the wrist
/// and one on the structure in general. Measured on the same pairs as the all-joints test: the
/// pairs on link 5, which all seven sensors separate, are no longer both found.
#[test]
fn the_sara_layout_separates_two_on_the_structure_only_across_its_four_sensed_joints() {
    let robot = sara().unwrap();
    let layout = |spec: &str| {
        super::sensors::SensorLayout::new(&robot, &FtSensorFrames::sara())
            .unwrap()
            .with_joint_sensors(spec)
            .unwrap()
    };
    let (s, all) = (layout("sara").separable(), layout("all-joints").separable());
    assert_eq!(
        (
            layout("sara").measurements(),
            layout("all-joints").measurements()
        ),
        (16, 19)
    );
    assert_eq!((s.on_structure, s.at_once), (2, 3));
    assert!(s.separable_pairs.len() < all.separable_pairs.len());
    for [a, b] in &s.separable_pairs {
        assert!(["sara/base", "sara/link1"].contains(&a.as_str()), "{a}");
        assert!(["sara/link6", "sara/link7"].contains(&b.as_str()), "{b}");
    }
    let only_two = layout("2,3,4").separable();
    assert_eq!((only_two.on_structure, only_two.at_once), (1, 2));
    let touches = structure_pairs(&["sara/base", "sara/link1"], &["sara/link5"], 21);
    let both = |r: &ExperimentResult| {
        r.outcomes
            .chunks(2)
            .filter(|c| c[0].intrinsic.detected && c[1].intrinsic.detected)
            .count()
    };
    let m = Motion::sara_rest();
    let (with_all, with_sara) = (
        both(&run_with(&touches, &m, 21, "all-joints")),
        both(&run(&touches, &m, 21)),
    );
    eprintln!(
        "pairs (base or link 1, link 5), both detected: all-joints {with_all}, sara {with_sara} of {}",
        touches.len() / 2
    );
    assert!(with_all > with_sara, "{with_all} vs {with_sara}");
}

/// Bad layouts are one-line errors: an unknown name, a joint listed twice, a joint out of range.
#[test]
fn bad_sensor_layouts_are_errors() {
    let robot = sara().unwrap();
    let l = super::sensors::SensorLayout::new(&robot, &FtSensorFrames::sara()).unwrap();
    for (spec, want) in [
        ("sarah", "is not a sensor layout"),
        ("2,4,2", "listed twice"),
        ("0,3", "joint 0"),
        ("9", "joint 9"),
        ("sara/joint2,sara/joint2", "listed twice"),
    ] {
        let e = l.clone().with_joint_sensors(spec).unwrap_err().to_string();
        assert!(e.contains(want), "{spec}: {e}");
        assert_eq!(e.lines().count(), 1);
    }
    assert_eq!(
        l.with_joint_sensors("sara/joint2,4")
            .unwrap()
            .sensed_joints(),
        vec![1, 3]
    );
}

/// The experiment with the SARA layout and a model-error profile.
fn run_imperfect(touches: &[Touch], motion: &Motion, seed: u64, profile: &str) -> ExperimentResult {
    let cfg = ExperimentConfig {
        model_error: profile.into(),
        ..ExperimentConfig::default()
    };
    run_config(touches, motion, seed, &cfg)
}

/// Static touches of 3–30 N anywhere on the tared arm, SARA's 16 measurements, `typical` model
/// error (seed 31, decided before the run; the drift tracking and the layout were chosen on
/// seeds 101 and 102): p95 localization error ≤ 10 mm with a miss rate ≤ 5 % (within the 30 mm
/// gate, on the right link).
#[test]
fn typical_model_error_static_touches_of_three_newtons_and_more() {
    let m = Motion::sara_rest();
    let touches = random(60, 1, [3.0, 30.0], &m, 31);
    let r = run_imperfect(&touches, &m, 31, "typical");
    let i = &r.report.methods.intrinsic;
    eprintln!(
        "typical, static ≥ 3 N ({} touches): miss {:?} (misplaced {:?}), loc p50 {:?} p95 {:?} mm, force p50 {:?} N",
        r.report.touches,
        i.miss_rate,
        i.false_localization_rate,
        i.loc_err_mm.p50,
        i.loc_err_mm.p95,
        i.force_err_n.p50
    );
    assert_eq!(r.report.model_error, "typical");
    assert!(i.miss_rate.unwrap() <= 0.05, "{:?}", i.miss_rate);
    assert!(i.loc_err_mm.p95.unwrap() <= 10.0, "{:?}", i.loc_err_mm);
}

/// Nobody touches the arm for 20 s after one touch, `typical` drift: no false alarm (the
/// 10-minute figure is in docs/LOCALIZATION.md).
#[test]
fn an_untouched_arm_with_drift_raises_no_false_alarm() {
    let robot = sara().unwrap();
    let skin = default_skin(&robot).unwrap();
    let m = Motion::sara_rest();
    let touches = random(1, 1, [5.0, 6.0], &m, 32);
    let cfg = ExperimentConfig {
        model_error: "typical".into(),
        idle_s: 20.0,
        ..ExperimentConfig::default()
    };
    let r = run_experiment(
        &robot,
        &FtSensorFrames::sara(),
        &skin,
        &touches,
        &m,
        &cfg,
        32,
    )
    .unwrap();
    let i = &r.report.methods.intrinsic;
    assert!(i.untouched_s >= 20.0, "{}", i.untouched_s);
    assert_eq!(i.false_alarms_per_min, Some(0.0), "{i:?}");
}
