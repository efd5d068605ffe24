//! Virtual buttons and sliders (000): a taught circle fires only inside its shape, a slider's
//! level follows the touch, a dragged button fires at its new place only.

use control::buttons::{
    ButtonEvent, ButtonKind, ButtonPanel, ButtonSpec, DragConfig, Shape, ShapeTeacher,
    SurfaceContact, TeachTarget,
};
use nalgebra::{Point3, Vector3};

const LINK: &str = "sara/link4";

fn touch(x: f64, y: f64, force_n: f64) -> SurfaceContact {
    SurfaceContact {
        point_m: Point3::new(x, y, 0.0),
        normal: Vector3::z(),
        force_n,
        link: LINK.into(),
    }
}

fn pressed(events: &[ButtonEvent], name: &str) -> bool {
    events
        .iter()
        .any(|e| matches!(e, ButtonEvent::Pressed { name: n } if n == name))
}

/// Tap (press then release) at a point, feeding `steps` samples.
fn tap(teacher: &mut ShapeTeacher, x: f64, y: f64) -> Option<(String, Shape)> {
    for f in [1.0, 5.0, 3.0] {
        assert!(teacher.update(&vec![touch(x, y, f)]).unwrap().is_none());
    }
    teacher.update(&Vec::<SurfaceContact>::new()).unwrap()
}

#[test]
fn control_buttons_taught_circle_fires_only_inside() {
    let mut teacher = ShapeTeacher::new(TeachTarget::Circle, 2.0);
    assert!(tap(&mut teacher, 0.10, 0.05).is_none());
    let (link, shape) = tap(&mut teacher, 0.13, 0.05).expect("two taps teach a circle");
    assert_eq!(link, LINK);
    let mut panel = ButtonPanel::new(
        vec![ButtonSpec {
            name: "F1".into(),
            link,
            shape,
            kind: ButtonKind::Discrete { threshold_n: 3.0 },
        }],
        DragConfig::default(),
    )
    .unwrap();
    let mut t = 0.0;
    let mut fires = |x: f64, y: f64, f: f64| {
        t += 0.01;
        let e = panel.update(t, &vec![touch(x, y, f)]);
        t += 0.01;
        panel.update(t, &Vec::<SurfaceContact>::new());
        pressed(&e, "F1")
    };
    assert!(fires(0.10, 0.05, 5.0), "centre");
    assert!(fires(0.10, 0.078, 5.0), "inside near the rim");
    assert!(
        fires(0.10, 0.083, 5.0),
        "3 mm outside the rim: within the outline tolerance"
    );
    assert!(!fires(0.10, 0.087, 5.0), "7 mm outside the radius of 3 cm");
    assert!(!fires(0.14, 0.05, 5.0), "outside");
    assert!(!fires(0.10, 0.05, 2.0), "below the force threshold");
    // another link at the same coordinates does not press it
    let mut other = touch(0.10, 0.05, 5.0);
    other.link = "sara/link3".into();
    assert!(!pressed(&panel.update(9.0, &vec![other]), "F1"));
}

#[test]
fn control_buttons_slider_level_follows_touch() {
    let spec = ButtonSpec::slider(
        "stiffness",
        LINK,
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(0.10, 0.0, 0.0),
        Vector3::z(),
        0.02,
        (100.0, 20_000.0),
        2.0,
    )
    .unwrap();
    let mut panel = ButtonPanel::new(vec![spec], DragConfig::default()).unwrap();
    let mut levels = Vec::new();
    // sweep along the strip, pressing throughout
    for i in 0..20 {
        let x = 0.0025 + 0.005 * i as f64;
        for e in panel.update(i as f64 * 0.02, &vec![touch(x, 0.004, 4.0)]) {
            if let ButtonEvent::Level { level, value, .. } = e {
                levels.push((x, level, value));
            }
        }
    }
    assert_eq!(levels.len(), 20);
    for &(x, level, value) in &levels {
        assert!((level - x / 0.10).abs() < 1e-9, "x {x} level {level}");
        assert!((value - (100.0 + level * 19_900.0)).abs() < 1e-6);
    }
    panel.update(1.0, &Vec::<SurfaceContact>::new());
    assert!(
        (panel.level("stiffness").unwrap() - 0.975).abs() < 1e-9,
        "level is kept"
    );
}

#[test]
fn control_buttons_moved_button_fires_at_new_place_only() {
    let shape = Shape::circle(Point3::new(0.0, 0.0, 0.0), Vector3::z(), 0.02).unwrap();
    let mut panel = ButtonPanel::new(
        vec![ButtonSpec {
            name: "F2".into(),
            link: LINK.into(),
            shape,
            kind: ButtonKind::Discrete { threshold_n: 3.0 },
        }],
        DragConfig {
            hold_s: 1.0,
            still_m: 0.005,
        },
    )
    .unwrap();
    let (dt, mut t) = (0.01, 0.0);
    let mut all = Vec::new();
    // press and hold still for 1.2 s
    while t < 1.2 {
        all.extend(panel.update(t, &vec![touch(0.0, 0.0, 5.0)]));
        t += dt;
    }
    assert!(
        all.iter()
            .any(|e| matches!(e, ButtonEvent::DragStarted { .. }))
    );
    // move 10 cm along x, then release
    for i in 1..=100 {
        all.extend(panel.update(t, &vec![touch(0.001 * i as f64, 0.0, 5.0)]));
        t += dt;
    }
    let release = panel.update(t, &Vec::<SurfaceContact>::new());
    let moved = release
        .iter()
        .find_map(|e| match e {
            ButtonEvent::Moved { offset_m, .. } => Some(*offset_m),
            _ => None,
        })
        .expect("dropped");
    assert!((moved - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-9);
    assert!(release.contains(&ButtonEvent::Released {
        name: "F2".into(),
        dragged: true
    }));
    let mut press_at = |x: f64| {
        t += dt;
        let e = panel.update(t, &vec![touch(x, 0.0, 5.0)]);
        t += dt;
        panel.update(t, &Vec::<SurfaceContact>::new());
        pressed(&e, "F2")
    };
    assert!(!press_at(0.0), "old place");
    assert!(press_at(0.1), "new place");
    assert!(press_at(0.115));
}

#[test]
fn control_buttons_continuous_arrow_and_function_set() {
    let z = Vector3::z();
    let mut specs = ButtonPanel::function_buttons(
        LINK,
        [0.0, 0.05, 0.10, 0.15].map(|x| Point3::new(x, 0.0, 0.0)),
        z,
        0.015,
        3.0,
    )
    .unwrap();
    specs.push(ButtonSpec {
        name: "grip".into(),
        link: LINK.into(),
        shape: Shape::circle(Point3::new(0.0, 0.1, 0.0), z, 0.02).unwrap(),
        kind: ButtonKind::Continuous { threshold_n: 1.0 },
    });
    specs.push(ButtonSpec {
        name: "up".into(),
        link: LINK.into(),
        shape: Shape::rectangle(Point3::new(0.1, 0.1, 0.0), z, Vector3::x(), 0.03, 0.03).unwrap(),
        kind: ButtonKind::Arrow {
            threshold_n: 2.0,
            direction: Vector3::new(0.0, 0.0, 2.0),
        },
    });
    let mut panel = ButtonPanel::new(specs, DragConfig::default()).unwrap();
    let e = panel.update(0.0, &vec![touch(0.10, 0.0, 4.0)]);
    assert!(pressed(&e, "F3") && !pressed(&e, "F1") && !pressed(&e, "F2"));
    let e = panel.update(0.1, &vec![touch(0.0, 0.1, 2.5), touch(0.1, 0.1, 3.0)]);
    assert!(e.contains(&ButtonEvent::Force {
        name: "grip".into(),
        force_n: 2.5
    }));
    assert!(e.contains(&ButtonEvent::Direction {
        name: "up".into(),
        direction: Vector3::z()
    }));
    assert!(e.contains(&ButtonEvent::Released {
        name: "F3".into(),
        dragged: false
    }));
    // duplicate names are an error naming the button
    let dup = ButtonPanel::function_buttons(LINK, [Point3::origin(); 4], z, 0.01, 3.0).unwrap();
    let mut two = dup.clone();
    two.push(dup[0].clone());
    let err = ButtonPanel::new(two, DragConfig::default()).unwrap_err();
    assert_eq!(err.to_string(), "button \"F1\" is defined twice");
}

#[test]
fn control_buttons_taught_polygon() {
    let mut teacher = ShapeTeacher::new(TeachTarget::Polygon { corners: 3 }, 2.0);
    assert!(tap(&mut teacher, 0.0, 0.0).is_none());
    assert!(tap(&mut teacher, 0.06, 0.0).is_none());
    let (_, shape) = tap(&mut teacher, 0.0, 0.06).unwrap();
    assert!(shape.contains(&Point3::new(0.01, 0.01, 0.0)));
    assert!(!shape.contains(&Point3::new(0.04, 0.04, 0.0)));
}
