//! Virtual buttons and sliders on the skin over the co-simulation (issue 5, seed 000 "Virtual
//! buttons and applications", Fig. 4, 5, 8): a scripted finger (the scenario's `[[world.touches]]`)
//! teaches shapes by tapping feature points (circle: centre, then circumference; polygon: the
//! corners), presses function buttons F1–F4, sweeps a slider, holds direction arrows that move the
//! end effector, and drags a button to a new place.
//!
//! Contacts come through [`control::buttons::ContactSource`]: here [`SkinContacts`], built from the
//! cell samples the host decoded (by cell ID) and the skin calibration (each cell's link and pose
//! as the robot knows them, `robot::SkinCalibration`); the intrinsic estimator can be another
//! source later. The robot side runs over a `RobotLink`, in-process or `--world`.

use std::collections::BTreeMap;

use control::buttons::{
    ButtonEvent as PanelEvent, ButtonKind, ButtonPanel, ButtonSpec, ContactSource, DragConfig,
    Shape, ShapeTeacher, SurfaceContact, TeachTarget,
};
use nalgebra::{DVector, Point3, Vector3};
use serde::{Deserialize, Serialize};

use files::{CliError, Source};
use robot::output::ButtonEvent;
use robot::{RobotLink, RobotOutput, SkinCalibration, Stage};

use crate::host::{HostView, Ticker, publish_knowledge, wait_for_network};

fn contact_threshold() -> f64 {
    0.5
}
fn tap_threshold() -> f64 {
    1.0
}
fn arrow_speed() -> f64 {
    0.05
}
fn rate() -> f64 {
    100.0
}

/// How a button's shape is taught: tap its feature points between `from_s` and `to_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeachConfig {
    /// `circle` (centre, then a point on the circumference) or `polygon` (the corners in order).
    pub target: String,
    #[serde(default)]
    pub corners: Option<usize>,
    pub from_s: f64,
    pub to_s: f64,
}

/// One button: a template (`link` + `shape`, or for a slider `width_m`) or a taught shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ButtonConfig {
    pub name: String,
    #[serde(default)]
    pub link: Option<String>,
    pub kind: ButtonKind,
    #[serde(default)]
    pub shape: Option<Shape>,
    /// Slider template: strip width along its path (m).
    #[serde(default)]
    pub width_m: Option<f64>,
    /// Slider template: the surface normal (link frame).
    #[serde(default)]
    pub normal: Option<Vector3<f64>>,
    #[serde(default)]
    pub teach: Option<TeachConfig>,
}

/// A check of the scripted sequence: was `button` pressed between `from_s` and `to_s`?
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeConfig {
    pub name: String,
    pub button: String,
    pub from_s: f64,
    pub to_s: f64,
    pub pressed: bool,
}

/// `[buttons]` of a scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ButtonsSection {
    /// A cell takes part in a skin contact above this total force (N).
    #[serde(default = "contact_threshold")]
    pub contact_threshold_n: f64,
    /// A feature-point tap counts above this force (N).
    #[serde(default = "tap_threshold")]
    pub tap_threshold_n: f64,
    #[serde(default)]
    pub drag: DragConfig,
    /// The link whose origin the arrows move, and how fast (m/s).
    #[serde(default)]
    pub end_effector: Option<String>,
    #[serde(default = "arrow_speed")]
    pub arrow_speed_mps: f64,
    #[serde(default = "rate")]
    pub rate_hz: f64,
    pub buttons: Vec<ButtonConfig>,
    #[serde(default)]
    pub probes: Vec<ProbeConfig>,
}

/// Contacts from the skin: per link, the force-weighted centroid of the cells pressed above the
/// threshold (cell centres and normals in the link frame, from the skin calibration).
pub struct SkinContacts {
    pub contacts: Vec<SurfaceContact>,
}

impl ContactSource for SkinContacts {
    fn contacts(&self) -> Vec<SurfaceContact> {
        self.contacts.clone()
    }
}

impl SkinContacts {
    /// Build from the host's latest samples, each cell placed by the skin calibration (cells it
    /// does not list are left out).
    pub fn from_view(view: &HostView, cal: &SkinCalibration, threshold_n: f64) -> Self {
        let mut per_link: BTreeMap<&str, (Vector3<f64>, Vector3<f64>, f64)> = BTreeMap::new();
        for (id, f) in &view.force_n {
            let total: f64 = f.iter().sum();
            if total < threshold_n {
                continue;
            }
            let Some(c) = cal.get(*id) else { continue };
            let e = per_link.entry(c.link.as_str()).or_insert((
                Vector3::zeros(),
                Vector3::zeros(),
                0.0,
            ));
            e.0 += c.pose_in_link.translation.vector * total;
            e.1 += (c.pose_in_link.rotation * Vector3::z()) * total;
            e.2 += total;
        }
        Self {
            contacts: per_link
                .into_iter()
                .map(|(link, (p, n, w))| SurfaceContact {
                    point_m: Point3::from(p / w),
                    normal: n.normalize(),
                    force_n: w,
                    link: link.to_string(),
                })
                .collect(),
        }
    }
}

/// One reported activation.
#[derive(Debug, Clone, Serialize)]
pub struct Activation {
    pub t: f64,
    pub name: String,
    pub event: String,
    pub value: f64,
    /// Where the contact was (link frame), for presses.
    pub point_m: Option<[f64; 3]>,
}

/// What a buttons run did.
#[derive(Debug, Clone, Serialize)]
pub struct ButtonsReport {
    pub activations: Vec<Activation>,
    /// Taught buttons: name, time, shape.
    pub taught: Vec<serde_json::Value>,
    /// Per button: presses, last slider level, moved offset.
    pub buttons: BTreeMap<String, serde_json::Value>,
    pub probes: Vec<serde_json::Value>,
    pub probes_ok: bool,
    /// End-effector displacement while arrows were held (m, base frame, by the robot's own model
    /// from its encoders).
    pub arrow_displacement_m: Vec<serde_json::Value>,
    pub sim_time_s: f64,
}

fn kind_name(k: &ButtonKind) -> &'static str {
    match k {
        ButtonKind::Discrete { .. } => "function",
        ButtonKind::Continuous { .. } => "continuous",
        ButtonKind::Slider { .. } => "slider",
        ButtonKind::Arrow { .. } => "arrow",
    }
}

pub fn validate(src: Source<'_>, b: &ButtonsSection) -> Result<(), CliError> {
    let positive = |v: f64| v.is_finite() && v > 0.0;
    for (what, v) in [
        ("buttons.contact_threshold_n", b.contact_threshold_n),
        ("buttons.tap_threshold_n", b.tap_threshold_n),
        ("buttons.arrow_speed_mps", b.arrow_speed_mps),
        ("buttons.rate_hz", b.rate_hz),
    ] {
        if !positive(v) {
            return Err(src.field_error(what, &format!("must be > 0, got {v}")));
        }
    }
    for (i, c) in b.buttons.iter().enumerate() {
        let at = format!("buttons.buttons[{i}]");
        match (&c.shape, &c.teach, c.width_m) {
            (Some(_), None, None) | (None, Some(_), None) => {}
            (None, None, Some(_)) if matches!(c.kind, ButtonKind::Slider { .. }) => {}
            _ => {
                return Err(src.field_error(
                    &at,
                    &format!(
                        "button \"{}\": give exactly one of `shape`, `teach` or (sliders) `width_m`",
                        c.name
                    ),
                ));
            }
        }
        if c.teach.is_none() && c.link.is_none() {
            return Err(src.field_error(
                &at,
                &format!("button \"{}\": a template needs `link`", c.name),
            ));
        }
        if let Some(t) = &c.teach {
            if t.target != "circle" && t.target != "polygon" {
                return Err(src.field_error(
                    &format!("{at}.teach.target"),
                    &format!("`circle` or `polygon`, got \"{}\"", t.target),
                ));
            }
            if !(t.from_s.is_finite() && t.to_s > t.from_s) {
                return Err(src.field_error(&format!("{at}.teach"), "need finite from_s < to_s"));
            }
        }
    }
    for (i, p) in b.probes.iter().enumerate() {
        if !b.buttons.iter().any(|c| c.name == p.button) {
            return Err(src.field_error(
                &format!("buttons.probes[{i}].button"),
                &format!("no button named \"{}\"", p.button),
            ));
        }
    }
    Ok(())
}

/// The robot side of the buttons scenario over any [`RobotLink`], for `duration_s` of the robot's
/// clock.
pub fn buttons_robot(
    link: &mut dyn RobotLink,
    src: Source<'_>,
    b: &ButtonsSection,
    robot: &body::Robot,
    cal: &SkinCalibration,
    duration_s: f64,
) -> Result<ButtonsReport, CliError> {
    // templates first
    let mut specs = Vec::new();
    for (i, c) in b.buttons.iter().enumerate() {
        let at = format!("buttons.buttons[{i}]");
        if let Some(link) = &c.link
            && robot.link_index(link).is_none()
        {
            return Err(src.field_error(
                &format!("{at}.link"),
                &format!("link \"{link}\" does not exist on robot `{}`", robot.name),
            ));
        }
        let spec = match (&c.shape, c.width_m, &c.kind) {
            (Some(shape), _, _) => Some(ButtonSpec {
                name: c.name.clone(),
                link: c.link.clone().unwrap_or_default(),
                shape: shape.clone(),
                kind: c.kind.clone(),
            }),
            (
                None,
                Some(w),
                ButtonKind::Slider {
                    threshold_n,
                    start_m,
                    end_m,
                    min,
                    max,
                },
            ) => {
                let normal = c.normal.unwrap_or_else(Vector3::x);
                Some(
                    ButtonSpec::slider(
                        &c.name,
                        c.link.as_deref().unwrap_or_default(),
                        *start_m,
                        *end_m,
                        normal,
                        w,
                        (*min, *max),
                        *threshold_n,
                    )
                    .map_err(|e| src.field_error(&at, &e.to_string()))?,
                )
            }
            _ => None,
        };
        specs.extend(spec);
    }
    let mut panel = ButtonPanel::new(specs.clone(), b.drag)
        .map_err(|e| src.field_error("buttons.buttons", &e.to_string()))?;
    let mut teachers: Vec<(usize, ShapeTeacher)> = b
        .buttons
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            c.teach.as_ref().map(|t| {
                let target = if t.target == "circle" {
                    TeachTarget::Circle
                } else {
                    TeachTarget::Polygon {
                        corners: t.corners.unwrap_or(4),
                    }
                };
                (i, ShapeTeacher::new(target, b.tap_threshold_n))
            })
        })
        .collect();
    let ee = match &b.end_effector {
        Some(n) => Some(robot.link_index(n).ok_or_else(|| {
            src.field_error(
                "buttons.end_effector",
                &format!("link \"{n}\" does not exist on robot `{}`", robot.name),
            )
        })?),
        None => None,
    };

    let mut tk = Ticker::start(link, Stage::Scene)?;
    publish_knowledge(&mut tk, cal, None)?;
    let mut view = HostView::default();
    let mut input = wait_for_network(&mut tk, &mut view, cal)?;
    let total = (duration_s / tk.period_s()).round() as u64;
    let dof = robot.dof();
    let mut cmd = vec![0.0; dof];
    let mut activations = Vec::new();
    let mut taught = Vec::new();
    let mut presses: BTreeMap<String, Vec<(f64, [f64; 3])>> = BTreeMap::new();
    let mut moved: BTreeMap<String, [f64; 3]> = BTreeMap::new();
    let mut arrow_runs: Vec<serde_json::Value> = Vec::new();
    let mut arrow_start: Option<(String, f64, Vector3<f64>)> = None;
    let kinds: BTreeMap<String, &'static str> = b
        .buttons
        .iter()
        .map(|c| (c.name.clone(), kind_name(&c.kind)))
        .collect();
    // the end effector where the robot's own model puts it, from its encoders
    let ee_pos = |q: &[f64]| ee.map(|li| robot.link_poses(q)[li].translation.vector);
    for _ in 0..total {
        {
            let t = input.time_s();
            let t_ns = input.t_ns;
            let q = input.encoders.q_rad.clone();
            let source = SkinContacts::from_view(&view, cal, b.contact_threshold_n);
            // teaching
            let mut new_specs = Vec::new();
            for (i, teacher) in teachers.iter_mut() {
                let tc = b.buttons[*i].teach.as_ref().expect("teach");
                if t < tc.from_s || t >= tc.to_s {
                    continue;
                }
                let done = teacher.update(&source).map_err(|e| {
                    CliError::runtime(format!("teaching \"{}\": {e}", b.buttons[*i].name))
                })?;
                if let Some((link, shape)) = done {
                    taught.push(serde_json::json!({"name": b.buttons[*i].name, "t": t, "link": link, "shape": shape}));
                    new_specs.push(ButtonSpec {
                        name: b.buttons[*i].name.clone(),
                        link,
                        shape,
                        kind: b.buttons[*i].kind.clone(),
                    });
                }
            }
            if !new_specs.is_empty() {
                // keep every button where it is now (drag and drop may have moved some)
                let mut all: Vec<ButtonSpec> = specs
                    .iter()
                    .map(|s| panel.button(&s.name).cloned().unwrap_or_else(|| s.clone()))
                    .collect();
                all.extend(new_specs);
                specs = all;
                panel = ButtonPanel::new(specs.clone(), b.drag)
                    .map_err(|e| CliError::runtime(e.to_string()))?;
            }
            let teaching = teachers.iter().any(|(i, _)| {
                let tc = b.buttons[*i].teach.as_ref().expect("teach");
                t >= tc.from_s && t < tc.to_s
            });
            let events = if teaching {
                Vec::new()
            } else {
                panel.update(t, &source)
            };
            let mut arrow: Option<Vector3<f64>> = None;
            for ev in events {
                let (name, event, value, active) = match &ev {
                    PanelEvent::Pressed { name } => (name.clone(), "pressed", 1.0, true),
                    PanelEvent::Released { name, .. } => (name.clone(), "released", 0.0, false),
                    PanelEvent::Force { name, force_n } => (name.clone(), "force", *force_n, true),
                    PanelEvent::Level { name, value, .. } => (name.clone(), "level", *value, true),
                    PanelEvent::Direction { name, direction } => {
                        arrow = Some(*direction);
                        (name.clone(), "direction", 1.0, true)
                    }
                    PanelEvent::DragStarted { name } => (name.clone(), "drag_started", 1.0, true),
                    PanelEvent::Moved { name, offset_m } => {
                        moved.insert(name.clone(), [offset_m.x, offset_m.y, offset_m.z]);
                        (name.clone(), "moved", offset_m.norm(), false)
                    }
                };
                let point = source
                    .contacts
                    .iter()
                    .find(|c| panel.button(&name).is_some_and(|s| s.link == c.link))
                    .map(|c| [c.point_m.x, c.point_m.y, c.point_m.z]);
                if event == "pressed" {
                    presses
                        .entry(name.clone())
                        .or_default()
                        .push((t, point.unwrap_or([f64::NAN; 3])));
                }
                if matches!(event, "direction") {
                    // reported once per press, not every update
                    if arrow_start.as_ref().is_none_or(|a| a.0 != name)
                        && let Some(p) = ee_pos(&q)
                    {
                        arrow_start = Some((name.clone(), t, p));
                    }
                }
                if event == "level" || event == "force" || event == "direction" {
                    // continuous values: keep them in the stream, not in the activation list
                    // (except slider levels, which the report needs)
                    if event != "level" {
                        continue;
                    }
                }
                activations.push(Activation {
                    t,
                    name: name.clone(),
                    event: event.into(),
                    value,
                    point_m: if event == "pressed" { point } else { None },
                });
                tk.publish(RobotOutput::Button(ButtonEvent {
                    t_ns,
                    name: name.clone(),
                    kind: kinds.get(&name).copied().unwrap_or("function").into(),
                    active,
                    value,
                }))?;
            }
            // arrows: move the end effector along the direction while pressed (the robot's own
            // kinematic model, damped least squares)
            cmd.iter_mut().for_each(|c| *c = 0.0);
            match (arrow, ee) {
                (Some(dir), Some(li)) => {
                    let p = Point3::from(robot.link_poses(&q)[li].translation.vector);
                    let j = robot.point_jacobian(&q, li, &p);
                    let v = DVector::from_column_slice((dir * b.arrow_speed_mps).as_slice());
                    let jjt = &j * j.transpose() + nalgebra::DMatrix::identity(3, 3) * 1e-4;
                    if let Some(inv) = jjt.try_inverse() {
                        let qd = j.transpose() * inv * v;
                        cmd = qd.iter().copied().collect();
                    }
                }
                _ => {
                    if let (Some((name, t0, p0)), Some(p)) = (arrow_start.take(), ee_pos(&q)) {
                        let d = p - p0;
                        arrow_runs.push(serde_json::json!({
                            "button": name, "from_s": t0, "to_s": t,
                            "displacement_m": [d.x, d.y, d.z],
                        }));
                    }
                }
            }
        }
        input = tk.velocity(&cmd)?;
        view.take(&input);
    }
    let end_s = input.time_s();
    let mut buttons = BTreeMap::new();
    for c in &b.buttons {
        let p = presses.get(&c.name).cloned().unwrap_or_default();
        buttons.insert(
            c.name.clone(),
            serde_json::json!({
                "kind": kind_name(&c.kind),
                "presses": p.iter().map(|(t, pt)| serde_json::json!({"t": t, "point_m": pt})).collect::<Vec<_>>(),
                "level": panel.level(&c.name),
                "moved_m": moved.get(&c.name),
                "shape": panel.button(&c.name).map(|s| serde_json::to_value(&s.shape).unwrap_or_default()),
            }),
        );
    }
    let mut probes_ok = true;
    let probes = b
        .probes
        .iter()
        .map(|p| {
            let seen = presses
                .get(&p.button)
                .is_some_and(|v| v.iter().any(|(t, _)| *t >= p.from_s && *t < p.to_s));
            probes_ok &= seen == p.pressed;
            serde_json::json!({"name": p.name, "button": p.button, "expect_pressed": p.pressed, "pressed": seen, "ok": seen == p.pressed})
        })
        .collect();
    Ok(ButtonsReport {
        activations,
        taught,
        buttons,
        probes,
        probes_ok,
        arrow_displacement_m: arrow_runs,
        sim_time_s: end_s,
    })
}
