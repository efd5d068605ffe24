//! One intrinsic-touch step (extended momentum observer, 000 eq. 9, plus localization of two
//! contacts, eq. 10–11) for the 7-DoF `sara`. Target: ≥ 80 kHz on one core (10× the 8 kHz
//! sensor rate). Run: `cargo bench -p estimator --bench intrinsic`.

use body::builtin::sara::{FtSensorFrames, HOME_Q_RAD, sara};
use body::dynamics::PointForce;
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use estimator::intrinsic::{
    IntrinsicConfig, IntrinsicSensors, IntrinsicTouch, SensorConfig, SensorLayout,
};
use nalgebra::{Point3, Vector3};

fn two_contact_measurement(qd: &[f64]) -> estimator::intrinsic::Measurement {
    let robot = sara().unwrap();
    let layout = SensorLayout::new(&robot, &FtSensorFrames::sara()).unwrap();
    // Default noise, no offsets (nothing tares them here).
    let config = SensorConfig {
        offsets: SensorConfig::noiseless().offsets,
        ..SensorConfig::default()
    };
    let mut sensors = IntrinsicSensors::new(layout, config, 1).unwrap();
    let poses = robot.link_poses(&HOME_Q_RAD);
    let l4 = robot.link_index("sara/link4").unwrap();
    let ee = robot.link_index("sara/ee").unwrap();
    let p4 = poses[l4] * Point3::new(0.065, 0.0, 0.09);
    let pe = poses[ee] * Point3::new(0.0, 0.04, 0.03);
    let contacts = [
        PointForce {
            link: l4,
            point_m: p4.coords,
            force_n: poses[l4].rotation * Vector3::new(-6.0, 0.5, 0.0),
        },
        PointForce {
            link: ee,
            point_m: pe.coords,
            force_n: poses[ee].rotation * Vector3::new(0.0, -3.0, 0.2),
        },
    ];
    sensors
        .sample(0.0, &HOME_Q_RAD, qd, &[0.0; 7], &contacts)
        .unwrap()
}

/// Two contacts on the structure, link 1 and link 6 (five joints between them): the split of
/// `Localizer::two_on_structure` runs every step (warm-started from the last one).
fn two_on_structure_measurement() -> estimator::intrinsic::Measurement {
    let robot = sara().unwrap();
    let layout = SensorLayout::new(&robot, &FtSensorFrames::sara()).unwrap();
    let config = SensorConfig {
        offsets: SensorConfig::noiseless().offsets,
        ..SensorConfig::default()
    };
    let mut sensors = IntrinsicSensors::new(layout, config, 1).unwrap();
    let poses = robot.link_poses(&HOME_Q_RAD);
    let contacts: Vec<PointForce> = [("sara/link1", 0.2, 7.0), ("sara/link6", 0.1, 5.0)]
        .iter()
        .map(|&(name, lift, force)| {
            let li = robot.link_index(name).unwrap();
            let centre = poses[li] * Point3::new(0.0, 0.0, 0.05);
            let guess = centre + Vector3::new(0.0, 0.0, lift) + Vector3::new(0.3, 0.2, 0.0);
            let p = estimator::intrinsic::skin::project_on_link(&robot, li, &poses[li], &guess);
            PointForce {
                link: li,
                point_m: p.coords,
                force_n: (centre - p).normalize() * force,
            }
        })
        .collect();
    sensors
        .sample(0.0, &HOME_Q_RAD, &[0.0; 7], &[0.0; 7], &contacts)
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let robot = sara().unwrap();
    for (name, qd) in [
        ("rest", [0.0; 7]),
        ("moving", [0.3, -0.2, 0.25, 0.2, -0.3, 0.2, 0.4]),
    ] {
        let m = two_contact_measurement(&qd);
        let mut touch = IntrinsicTouch::new(
            &robot,
            &FtSensorFrames::sara(),
            IntrinsicConfig::default(),
            8000.0,
        )
        .unwrap();
        // Converge the residual so that both contacts are localized in every measured step.
        for _ in 0..2000 {
            touch.step(&m);
        }
        let found = touch.step(&m);
        assert_eq!(found.len(), 2, "both contacts localized: {found:?}");
        c.bench_function(&format!("intrinsic_step_7dof_two_contacts_{name}"), |b| {
            b.iter(|| black_box(touch.step(black_box(&m))))
        });
    }
}

fn bench_two_on_structure(c: &mut Criterion) {
    let robot = sara().unwrap();
    let m = two_on_structure_measurement();
    let mut touch = IntrinsicTouch::new(
        &robot,
        &FtSensorFrames::sara(),
        IntrinsicConfig::default(),
        8000.0,
    )
    .unwrap();
    for _ in 0..2000 {
        touch.step(&m);
    }
    let found = touch.step(&m);
    eprintln!("two on the structure: {found:?}");
    c.bench_function("intrinsic_step_7dof_two_on_structure_rest", |b| {
        b.iter(|| black_box(touch.step(black_box(&m))))
    });
}

/// 000's SARA layout (16 measurements: base and wrist F/T, four joint torques), one contact on
/// link 4 and one beyond the wrist, at rest: the step the issue asks ≥ 400 kHz of.
fn bench_sara_layout(c: &mut Criterion) {
    let robot = sara().unwrap();
    let m = two_contact_measurement(&[0.0; 7]);
    let layout = SensorLayout::new(&robot, &FtSensorFrames::sara())
        .unwrap()
        .with_joint_sensors("sara")
        .unwrap();
    let mut touch =
        IntrinsicTouch::with_layout(&layout, IntrinsicConfig::default(), 8000.0).unwrap();
    for _ in 0..2000 {
        touch.step(&m);
    }
    let found = touch.step(&m);
    assert_eq!(found.len(), 2, "both contacts localized: {found:?}");
    c.bench_function("intrinsic_step_sara16_two_contacts_rest", |b| {
        b.iter(|| black_box(touch.step(black_box(&m))))
    });
}

criterion_group!(benches, bench, bench_two_on_structure, bench_sara_layout);
criterion_main!(benches);
