//! `hexskin localize --buttons`: virtual buttons and a slider on `sara` driven by the intrinsic
//! contact estimates (000 "Virtual buttons and applications", Fig. 4: its own setting — no skin).
//!
//! Four function buttons F1–F4 (circles of 20 mm radius) on link 4 and a slider along link 2,
//! in [`control::buttons::ButtonPanel`], the same panel the skin's buttons demo drives. The
//! presses are decided before the run from the seed: three per button at random points within
//! 12 mm of its centre, five along the slider at levels 0.1–0.9, and three where no button is
//! (between the buttons, and on link 5); 3–10 N, within 20° of the inward normal, 0.5 s each, the
//! arm at rest. The panel sees only the estimates: each one's link and point (carried into the
//! link frame by the robot's own model at its encoders' reading) and force. Scored per press: the
//! button that reported `Pressed` against the one pressed, the slider's level against the true
//! one, and presses where no button is that pressed one anyway.

use body::builtin::sara::HOME_Q_RAD;
use control::buttons::{ButtonEvent, ButtonKind, ButtonPanel, ButtonSpec, DragConfig, Shape};
use estimator::intrinsic::experiment::Touch;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::CliError;

const BUTTON_LINK: &str = "sara/link4";
const SLIDER_LINK: &str = "sara/link2";
const BUTTON_RADIUS_M: f64 = 0.020;
const THRESHOLD_N: f64 = 2.0;
/// Link 4's and link 2's capsule radii (body/src/builtin/sara.rs).
const LINK4_RADIUS_M: f64 = 0.065;
const LINK2_RADIUS_M: f64 = 0.075;
const SLIDER_Z_M: [f64; 2] = [0.03, 0.17];

/// A point on a capsule's side in its link frame: height `z`, angle `phi` about the link's z.
fn side(radius_m: f64, z: f64, phi: f64) -> (Point3<f64>, Vector3<f64>) {
    let n = Vector3::new(phi.cos(), phi.sin(), 0.0);
    (Point3::new(0.0, 0.0, z) + n * radius_m, n)
}

/// F1–F4 on link 4 and the slider on link 2.
pub fn panel() -> Result<ButtonPanel, CliError> {
    let bad = |e: control::buttons::ButtonError| CliError::runtime(format!("buttons: {e}"));
    let mut specs = Vec::new();
    for (i, (z, phi)) in button_places().into_iter().enumerate() {
        let (c, n) = side(LINK4_RADIUS_M, z, phi);
        specs.push(ButtonSpec {
            name: format!("F{}", i + 1),
            link: BUTTON_LINK.into(),
            shape: Shape::circle(c, n, BUTTON_RADIUS_M).map_err(bad)?,
            kind: ButtonKind::Discrete {
                threshold_n: THRESHOLD_N,
            },
        });
    }
    let phi = std::f64::consts::PI;
    let (a, n) = side(LINK2_RADIUS_M, SLIDER_Z_M[0], phi);
    let (b, _) = side(LINK2_RADIUS_M, SLIDER_Z_M[1], phi);
    specs.push(
        ButtonSpec::slider(
            "slider",
            SLIDER_LINK,
            a,
            b,
            n,
            0.03,
            (0.0, 1.0),
            THRESHOLD_N,
        )
        .map_err(bad)?,
    );
    ButtonPanel::new(specs, DragConfig::default()).map_err(bad)
}

/// Heights and angles of F1–F4 on link 4.
fn button_places() -> [(f64, f64); 4] {
    let q = std::f64::consts::FRAC_PI_2;
    [(0.05, 0.0), (0.05, q), (0.135, 0.0), (0.135, q)]
}

/// What one press was meant to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    Button(String),
    Slider(f64),
    Nothing,
}

/// The presses, decided from `seed` (see the module doc), with their touches.
pub fn presses(robot: &body::Robot, seed: u64) -> Result<Vec<(Target, Touch)>, CliError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0b07_70a5);
    let poses = robot.link_poses(&HOME_Q_RAD);
    let mut plan: Vec<(Target, &str, f64, f64, f64)> = Vec::new();
    for (i, (z, phi)) in button_places().into_iter().enumerate() {
        for _ in 0..3 {
            let (r, a) = (
                0.012 * rng.random::<f64>().sqrt(),
                rng.random::<f64>() * std::f64::consts::TAU,
            );
            // the offset in the tangent plane: along the link and around it
            let (dz, dphi) = (r * a.cos(), r * a.sin() / LINK4_RADIUS_M);
            let t = Target::Button(format!("F{}", i + 1));
            plan.push((t, BUTTON_LINK, LINK4_RADIUS_M, z + dz, phi + dphi));
        }
    }
    for level in [0.1, 0.3, 0.5, 0.7, 0.9] {
        let z = SLIDER_Z_M[0] + level * (SLIDER_Z_M[1] - SLIDER_Z_M[0]);
        let t = Target::Slider(level);
        plan.push((t, SLIDER_LINK, LINK2_RADIUS_M, z, std::f64::consts::PI));
    }
    let q = std::f64::consts::FRAC_PI_4;
    plan.push((Target::Nothing, BUTTON_LINK, LINK4_RADIUS_M, 0.0925, q));
    plan.push((
        Target::Nothing,
        BUTTON_LINK,
        LINK4_RADIUS_M,
        0.0925,
        4.0 * q,
    ));
    plan.push((Target::Nothing, "sara/link5", 0.055, 0.1, 0.0));
    let mut out = Vec::new();
    for (i, (target, link, radius, z, phi)) in plan.into_iter().enumerate() {
        let li = robot
            .link_index(link)
            .ok_or_else(|| CliError::runtime(format!("sara has no link {link}")))?;
        let (p, n) = side(radius, z, phi);
        let force = 3.0 * (10.0f64 / 3.0).powf(rng.random::<f64>());
        let tilt = 20f64.to_radians() * rng.random::<f64>();
        let turn = rng.random::<f64>() * std::f64::consts::TAU;
        let tangent = Vector3::z().cross(&n).normalize();
        let sideways = tangent * turn.cos() + Vector3::z() * turn.sin();
        let f_link = -(n * tilt.cos() + sideways * tilt.sin()) * force;
        let pose = poses[li];
        out.push((
            target,
            Touch {
                link: link.into(),
                p: (pose * p).coords.into(),
                f: (pose.rotation * f_link).into(),
                t0: estimator::intrinsic::experiment::FIRST_TOUCH_S + 0.05 + 0.65 * i as f64,
                duration_s: 0.5,
            },
        ));
    }
    Ok(out)
}

/// What the presses did.
#[derive(Debug, Clone, Serialize)]
pub struct ButtonsReport {
    pub button_presses: usize,
    pub correct: usize,
    pub wrong_button: usize,
    pub missed: usize,
    pub press_accuracy: f64,
    pub slider_presses: usize,
    /// |reported − true| level, per slider press (none when the slider did not report).
    pub slider_level_errors: Vec<Option<f64>>,
    pub presses_where_no_button_is: usize,
    pub false_presses: usize,
}

/// Score the events against the presses.
pub fn score(presses: &[(Target, Touch)], events: &[(f64, ButtonEvent)]) -> ButtonsReport {
    let during = |t: &Touch| -> Vec<(f64, &ButtonEvent)> {
        events
            .iter()
            .filter(|(at, _)| *at >= t.t0 && *at <= t.t0 + t.duration_s + 0.1)
            .map(|(at, e)| (*at, e))
            .collect()
    };
    let mut r = ButtonsReport {
        button_presses: 0,
        correct: 0,
        wrong_button: 0,
        missed: 0,
        press_accuracy: 0.0,
        slider_presses: 0,
        slider_level_errors: Vec::new(),
        presses_where_no_button_is: 0,
        false_presses: 0,
    };
    for (target, t) in presses {
        let pressed: Vec<&str> = during(t)
            .into_iter()
            .filter_map(|(_, e)| match e {
                ButtonEvent::Pressed { name } => Some(name.as_str()),
                _ => None,
            })
            .collect();
        match target {
            Target::Button(name) => {
                r.button_presses += 1;
                match pressed.first() {
                    None => r.missed += 1,
                    Some(first) if first == name && pressed.iter().all(|p| p == name) => {
                        r.correct += 1
                    }
                    Some(_) => r.wrong_button += 1,
                }
            }
            Target::Slider(level) => {
                r.slider_presses += 1;
                // the level the slider reported last in the press's steady part
                let reported = during(t)
                    .into_iter()
                    .filter(|(at, _)| *at <= t.t0 + t.duration_s - 0.05)
                    .filter_map(|(_, e)| match e {
                        ButtonEvent::Level { level, .. } => Some(*level),
                        _ => None,
                    })
                    .next_back();
                r.slider_level_errors
                    .push(reported.map(|l| (l - level).abs()));
            }
            Target::Nothing => {
                r.presses_where_no_button_is += 1;
                r.false_presses += usize::from(!pressed.is_empty());
            }
        }
    }
    r.press_accuracy = r.correct as f64 / r.button_presses.max(1) as f64;
    r
}
