//! Virtual buttons and sliders (000 "Virtual buttons and applications", Fig. 4, 5, 8).
//!
//! Buttons live on a link's surface, in that link's frame: discrete function buttons (F1–F4, a
//! Boolean at a force threshold), continuous buttons (the force magnitude), sliders (the
//! normalized position of the touch along a path, mapped to a parameter range such as an
//! end-effector stiffness) and direction arrows (a Cartesian direction while pressed). Shapes
//! are taught by touching feature points ([`ShapeTeacher`]) or come from templates ([`Shape`]).
//! Press and hold a button still for [`DragConfig::hold_s`], move, release: the button moves
//! (drag and drop, 000 Fig. 5E).
//!
//! Contacts come from a [`ContactSource`]: the skin now, the intrinsic estimator later.

pub mod shape;

pub use shape::{SURFACE_TOLERANCE_M, Shape};

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One contact on the robot surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceContact {
    /// Contact point in the frame of `link` (m).
    pub point_m: Point3<f64>,
    /// Outward surface normal at the point, link frame.
    pub normal: Vector3<f64>,
    /// Contact force magnitude (N).
    pub force_n: f64,
    pub link: String,
}

/// Where contacts come from.
pub trait ContactSource {
    fn contacts(&self) -> Vec<SurfaceContact>;
}

impl ContactSource for [SurfaceContact] {
    fn contacts(&self) -> Vec<SurfaceContact> {
        self.to_vec()
    }
}

impl ContactSource for Vec<SurfaceContact> {
    fn contacts(&self) -> Vec<SurfaceContact> {
        self.clone()
    }
}

/// Errors of buttons and their teaching.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ButtonError {
    #[error("button shape: {what}")]
    Degenerate { what: String },
    #[error("button shape: a polygon needs at least 3 corners, got {found}")]
    TooFewCorners { found: usize },
    #[error("button \"{name}\" is defined twice")]
    DuplicateName { name: String },
    #[error("button \"{name}\": {what}")]
    BadParameter { name: String, what: String },
    #[error("button teaching: feature points on links \"{first}\" and \"{second}\"")]
    MixedLinks { first: String, second: String },
}

/// What a button reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ButtonKind {
    /// Boolean at a force threshold (F1–F4).
    Discrete { threshold_n: f64 },
    /// The force magnitude while above the threshold.
    Continuous { threshold_n: f64 },
    /// Normalized position along `start_m → end_m`, mapped linearly to `[min, max]`.
    Slider {
        threshold_n: f64,
        start_m: Point3<f64>,
        end_m: Point3<f64>,
        min: f64,
        max: f64,
    },
    /// A Cartesian direction (unit, base frame) while pressed.
    Arrow {
        threshold_n: f64,
        direction: Vector3<f64>,
    },
}

impl ButtonKind {
    pub fn threshold_n(&self) -> f64 {
        match *self {
            ButtonKind::Discrete { threshold_n }
            | ButtonKind::Continuous { threshold_n }
            | ButtonKind::Slider { threshold_n, .. }
            | ButtonKind::Arrow { threshold_n, .. } => threshold_n,
        }
    }

    fn translated(&self, offset: &Vector3<f64>) -> ButtonKind {
        match self {
            ButtonKind::Slider {
                threshold_n,
                start_m,
                end_m,
                min,
                max,
            } => ButtonKind::Slider {
                threshold_n: *threshold_n,
                start_m: start_m + offset,
                end_m: end_m + offset,
                min: *min,
                max: *max,
            },
            k => k.clone(),
        }
    }
}

/// One button.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ButtonSpec {
    pub name: String,
    pub link: String,
    pub shape: Shape,
    pub kind: ButtonKind,
}

impl ButtonSpec {
    /// A slider from a template: a `width_m` wide strip from `start_m` to `end_m` on a surface
    /// with normal `normal`.
    #[allow(clippy::too_many_arguments)]
    pub fn slider(
        name: &str,
        link: &str,
        start_m: Point3<f64>,
        end_m: Point3<f64>,
        normal: Vector3<f64>,
        width_m: f64,
        range: (f64, f64),
        threshold_n: f64,
    ) -> Result<Self, ButtonError> {
        let along = end_m - start_m;
        let shape = Shape::rectangle(
            nalgebra::center(&start_m, &end_m),
            normal,
            along,
            along.norm(),
            width_m,
        )?;
        Ok(Self {
            name: name.into(),
            link: link.into(),
            shape,
            kind: ButtonKind::Slider {
                threshold_n,
                start_m,
                end_m,
                min: range.0,
                max: range.1,
            },
        })
    }

    fn validate(&self) -> Result<(), ButtonError> {
        let bad = |what: String| ButtonError::BadParameter {
            name: self.name.clone(),
            what,
        };
        let t = self.kind.threshold_n();
        if !(t.is_finite() && t > 0.0) {
            return Err(bad(format!("threshold {t} N, expected a finite value > 0")));
        }
        match &self.kind {
            ButtonKind::Slider {
                start_m,
                end_m,
                min,
                max,
                ..
            } => {
                let length = (end_m - start_m).norm();
                if length.is_nan() || length <= 1e-6 {
                    return Err(bad("slider path has no length".into()));
                }
                if !(min.is_finite() && max.is_finite()) {
                    return Err(bad("slider range is not finite".into()));
                }
            }
            ButtonKind::Arrow { direction, .. }
                if !(direction.iter().all(|v| v.is_finite()) && direction.norm() > 1e-9) =>
            {
                return Err(bad("arrow direction has no length".into()));
            }
            _ => {}
        }
        Ok(())
    }
}

/// Drag and drop (000 Fig. 5E): hold still for `hold_s` (moving less than `still_m`), then move.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DragConfig {
    pub hold_s: f64,
    pub still_m: f64,
}

impl Default for DragConfig {
    fn default() -> Self {
        Self {
            hold_s: 1.5,
            still_m: 0.005,
        }
    }
}

/// A button event, by button name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum ButtonEvent {
    /// Force rose above the threshold inside the shape.
    Pressed { name: String },
    /// Force fell below the threshold; `dragged` when the press moved the button.
    Released { name: String, dragged: bool },
    /// Continuous button: the force magnitude (N), every update while pressed.
    Force { name: String, force_n: f64 },
    /// Slider: normalized level in [0, 1] and the mapped value, every update while pressed.
    Level {
        name: String,
        level: f64,
        value: f64,
    },
    /// Arrow: the unit direction, every update while pressed.
    Direction {
        name: String,
        direction: Vector3<f64>,
    },
    /// The press became a drag.
    DragStarted { name: String },
    /// Dropped: the button moved by `offset_m` (link frame).
    Moved {
        name: String,
        offset_m: Vector3<f64>,
    },
}

#[derive(Debug, Clone, PartialEq)]
struct Press {
    since_s: f64,
    at_m: Point3<f64>,
    last_m: Point3<f64>,
    moved_m: f64,
    dragging: bool,
}

#[derive(Debug, Clone, PartialEq)]
struct Button {
    spec: ButtonSpec,
    press: Option<Press>,
    level: f64,
}

/// A set of buttons and their press state.
#[derive(Debug, Clone, PartialEq)]
pub struct ButtonPanel {
    buttons: Vec<Button>,
    drag: DragConfig,
}

impl ButtonPanel {
    pub fn new(specs: Vec<ButtonSpec>, drag: DragConfig) -> Result<Self, ButtonError> {
        for (i, s) in specs.iter().enumerate() {
            if specs[..i].iter().any(|o| o.name == s.name) {
                return Err(ButtonError::DuplicateName {
                    name: s.name.clone(),
                });
            }
            s.validate()?;
        }
        Ok(Self {
            buttons: specs
                .into_iter()
                .map(|spec| Button {
                    spec,
                    press: None,
                    level: 0.0,
                })
                .collect(),
            drag,
        })
    }

    /// The four function buttons F1–F4 of 000 Fig. 4B as circles of `radius_m` at `centres_m`
    /// on one link.
    pub fn function_buttons(
        link: &str,
        centres_m: [Point3<f64>; 4],
        normal: Vector3<f64>,
        radius_m: f64,
        threshold_n: f64,
    ) -> Result<Vec<ButtonSpec>, ButtonError> {
        centres_m
            .iter()
            .enumerate()
            .map(|(i, c)| {
                Ok(ButtonSpec {
                    name: format!("F{}", i + 1),
                    link: link.into(),
                    shape: Shape::circle(*c, normal, radius_m)?,
                    kind: ButtonKind::Discrete { threshold_n },
                })
            })
            .collect()
    }

    /// A button's spec (its current place).
    pub fn button(&self, name: &str) -> Option<&ButtonSpec> {
        self.buttons
            .iter()
            .find(|b| b.spec.name == name)
            .map(|b| &b.spec)
    }

    /// Is a button pressed now.
    pub fn is_pressed(&self, name: &str) -> bool {
        self.buttons
            .iter()
            .any(|b| b.spec.name == name && b.press.is_some())
    }

    /// A slider's last level in [0, 1].
    pub fn level(&self, name: &str) -> Option<f64> {
        self.buttons
            .iter()
            .find(|b| b.spec.name == name)
            .map(|b| b.level)
    }

    /// Evaluate every button against the source's contacts at simulated time `t_s`.
    pub fn update(&mut self, t_s: f64, source: &dyn ContactSource) -> Vec<ButtonEvent> {
        let contacts = source.contacts();
        let mut events = Vec::new();
        for b in &mut self.buttons {
            let threshold = b.spec.kind.threshold_n();
            let on_link = contacts
                .iter()
                .filter(|c| c.link == b.spec.link && c.force_n >= threshold);
            // A new press must be inside the shape; a held press follows its contact (the one
            // nearest to where it was), so a slider can be swept and a drag can leave the shape.
            let hit = match &b.press {
                None => on_link
                    .filter(|c| b.spec.shape.contains(&c.point_m))
                    .max_by(|x, y| x.force_n.total_cmp(&y.force_n)),
                Some(p) => on_link
                    .filter(|c| p.dragging || b.spec.shape.contains(&c.point_m))
                    .min_by(|x, y| {
                        (x.point_m - p.last_m)
                            .norm()
                            .total_cmp(&(y.point_m - p.last_m).norm())
                    }),
            };
            let name = || b.spec.name.clone();
            match (hit, b.press.as_mut()) {
                (Some(c), None) => {
                    b.press = Some(Press {
                        since_s: t_s,
                        at_m: c.point_m,
                        last_m: c.point_m,
                        moved_m: 0.0,
                        dragging: false,
                    });
                    events.push(ButtonEvent::Pressed { name: name() });
                    Self::report(b, c, &mut events);
                }
                (Some(c), Some(p)) => {
                    p.last_m = c.point_m;
                    p.moved_m = p.moved_m.max((c.point_m - p.at_m).norm());
                    if !p.dragging {
                        if p.moved_m <= self.drag.still_m && t_s - p.since_s >= self.drag.hold_s {
                            p.dragging = true;
                            events.push(ButtonEvent::DragStarted { name: name() });
                        } else {
                            Self::report(b, c, &mut events);
                        }
                    }
                }
                (None, Some(p)) => {
                    let dragged = p.dragging;
                    if dragged {
                        let offset = p.last_m - p.at_m;
                        b.spec.shape = b.spec.shape.translated(&offset);
                        b.spec.kind = b.spec.kind.translated(&offset);
                        events.push(ButtonEvent::Moved {
                            name: name(),
                            offset_m: offset,
                        });
                    }
                    b.press = None;
                    events.push(ButtonEvent::Released {
                        name: name(),
                        dragged,
                    });
                }
                (None, None) => {}
            }
        }
        events
    }

    fn report(b: &mut Button, c: &SurfaceContact, events: &mut Vec<ButtonEvent>) {
        let name = b.spec.name.clone();
        match &b.spec.kind {
            ButtonKind::Discrete { .. } => {}
            ButtonKind::Continuous { .. } => events.push(ButtonEvent::Force {
                name,
                force_n: c.force_n,
            }),
            ButtonKind::Slider {
                start_m,
                end_m,
                min,
                max,
                ..
            } => {
                let along = end_m - start_m;
                let level =
                    ((c.point_m - start_m).dot(&along) / along.norm_squared()).clamp(0.0, 1.0);
                b.level = level;
                events.push(ButtonEvent::Level {
                    name,
                    level,
                    value: min + level * (max - min),
                });
            }
            ButtonKind::Arrow { direction, .. } => events.push(ButtonEvent::Direction {
                name,
                direction: direction.normalize(),
            }),
        }
    }
}

/// Collects taps: a tap is a contact above `threshold_n` that ends; it is reported at the point
/// of its largest force.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureTapper {
    threshold_n: f64,
    peak: Option<SurfaceContact>,
}

impl FeatureTapper {
    pub fn new(threshold_n: f64) -> Self {
        Self {
            threshold_n,
            peak: None,
        }
    }

    /// Feed the current contacts; returns a finished tap.
    pub fn update(&mut self, source: &dyn ContactSource) -> Option<SurfaceContact> {
        let strongest = source
            .contacts()
            .into_iter()
            .filter(|c| c.force_n >= self.threshold_n)
            .max_by(|a, b| a.force_n.total_cmp(&b.force_n));
        match strongest {
            Some(c) => {
                if self.peak.as_ref().is_none_or(|p| c.force_n > p.force_n) {
                    self.peak = Some(c);
                }
                None
            }
            None => self.peak.take(),
        }
    }
}

/// Teaching a shape by touching its feature points (000 Fig. 8B).
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeTeacher {
    want: TeachTarget,
    tapper: FeatureTapper,
    points: Vec<SurfaceContact>,
}

/// What is being taught.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TeachTarget {
    /// Centre, then a point on the circumference.
    Circle,
    /// This many corners, in order.
    Polygon { corners: usize },
}

impl ShapeTeacher {
    pub fn new(want: TeachTarget, tap_threshold_n: f64) -> Self {
        Self {
            want,
            tapper: FeatureTapper::new(tap_threshold_n),
            points: Vec::new(),
        }
    }

    /// Feature points collected so far.
    pub fn points(&self) -> &[SurfaceContact] {
        &self.points
    }

    /// Feed the current contacts; once every feature point is tapped, the shape and its link.
    pub fn update(
        &mut self,
        source: &dyn ContactSource,
    ) -> Result<Option<(String, Shape)>, ButtonError> {
        if let Some(tap) = self.tapper.update(source) {
            if let Some(first) = self.points.first()
                && first.link != tap.link
            {
                return Err(ButtonError::MixedLinks {
                    first: first.link.clone(),
                    second: tap.link,
                });
            }
            self.points.push(tap);
        }
        let need = match self.want {
            TeachTarget::Circle => 2,
            TeachTarget::Polygon { corners } => corners.max(3),
        };
        if self.points.len() < need {
            return Ok(None);
        }
        let link = self.points[0].link.clone();
        let shape = match self.want {
            TeachTarget::Circle => Shape::circle_from_points(
                self.points[0].point_m,
                self.points[1].point_m,
                self.points[0].normal,
            )?,
            TeachTarget::Polygon { .. } => {
                let n: Vector3<f64> = self.points.iter().map(|p| p.normal).sum();
                Shape::polygon(self.points.iter().map(|p| p.point_m).collect(), Some(n))?
            }
        };
        self.points.clear();
        Ok(Some((link, shape)))
    }
}
