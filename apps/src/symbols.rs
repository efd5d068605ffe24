//! Reading symbols written on the arm (000 "Touch gestures"), the robot's side: the intrinsic
//! sense of touch turns a finger's writing into a touch trajectory, the robot decides by itself
//! where a symbol ends, reads it on the surface its own model gives, and — with key poses — moves
//! to the pose the symbol names.
//!
//! What it sees is what crosses the line: joint torques, the base and wrist wrenches and the
//! link-side encoders at 8 kHz ([`crate::localize`]'s reading of a tick). Every eighth sensor
//! step (1 kHz) the estimate on the structure becomes a touch sample; a symbol starts with the
//! first one and ends when none has come for [`SYMBOL_END_S`] — longer than the recognizer's own
//! 0.8 s end-of-symbol pause, so a pen lift inside a symbol does not end it. The link it is read
//! on is the one the estimates named most often; its surface is that link's capsule in the robot's
//! model around the estimated points, at the encoders' reading. Which set of characters was
//! written the robot knows only from its plan's charset.

use std::collections::BTreeMap;

use control::trajectory::{KeyPoses, MoveSpec, TrajectoryEvent, TrajectoryGenerator};
use estimator::intrinsic::localize::ContactEstimate as Estimate;
use estimator::intrinsic::{
    ContactRegion, IntrinsicConfig, IntrinsicTouch, SensorLayout, TareCalendar,
};
use estimator::recognize::{Charset, Recognizer};
use estimator::touch::{NoBuiltinLinks, TouchFile, TouchSample};

use crate::link_surface::surface_around;
pub use crate::link_surface::writing_frame;
use robot::output::{ContactEstimate, ContactEstimates, LabelScore, RecognizedSymbol};
use robot::{LinkError, RobotCommand, RobotLink, RobotOutput, Stage, StateChange};

/// No estimate on the structure for this long ends a symbol (s).
pub const SYMBOL_END_S: f64 = 0.85;
/// Sensor steps per touch sample (8 kHz → 1 kHz, as the contact tracker thins).
const THIN: u64 = 8;
/// Samples kept after the last contact of a symbol (s).
const TAIL_S: f64 = 0.05;
/// A move to a key pose gives up after this long (s).
pub const MOVE_TIMEOUT_S: f64 = 15.0;
/// After a move the robot waits this long before it takes a touch for writing again (s): its own
/// accelerations show in the residual, and nobody writes on an arm in motion.
pub const SETTLE_S: f64 = 0.3;

/// Key poses and how to move between them.
pub struct KeyPoseMoves {
    pub poses: KeyPoses,
    pub omega_max_rad_s: f64,
    pub accuracy_rad: f64,
}

/// What the robot side brings.
pub struct SymbolsPlan<'a> {
    /// The robot as its model describes it, and the sensors it has.
    pub model: SensorLayout,
    pub rate_hz: f64,
    pub recognizer: &'a Recognizer,
    pub charset: Charset,
    pub keyposes: Option<KeyPoseMoves>,
}

/// One symbol as the robot read it.
#[derive(Debug, Clone, PartialEq)]
pub struct SymbolRead {
    /// The first and the last touch sample of the symbol, and when it was read (s).
    pub t_first_s: f64,
    pub t_last_contact_s: f64,
    pub t_read_s: f64,
    /// `None` when the pipeline refused the trajectory (`error` says why).
    pub read: Option<String>,
    pub confidence: f64,
    pub top3: Vec<LabelScore>,
    pub error: Option<String>,
    /// The link the estimates named most often.
    pub read_link: Option<String>,
    /// Samples of the trajectory, and how many carried an estimate.
    pub samples: usize,
    pub estimated: usize,
    /// With key poses: the pose it moved to, and whether it arrived within the timeout.
    pub moved_to: Option<String>,
    pub arrived: Option<bool>,
}

/// What the robot made of the run.
#[derive(Debug, Clone, Default)]
pub struct SymbolsRun {
    pub reads: Vec<SymbolRead>,
    /// The encoders at the end.
    pub final_q_rad: Vec<f64>,
    pub incomplete_steps: u64,
}

/// A symbol being written.
struct Open {
    samples: Vec<TouchSample>,
    named: BTreeMap<String, usize>,
    last_p: [f64; 3],
    last_contact_s: f64,
    estimated: usize,
}

/// A move under way.
struct Moving {
    label: String,
    until_s: f64,
}

/// Run against `link` until the stage ends.
pub fn run(link: &mut dyn RobotLink, plan: SymbolsPlan<'_>) -> Result<SymbolsRun, LinkError> {
    let info = link.start(Stage::Scene)?;
    let mut intrinsic =
        IntrinsicTouch::with_layout(&plan.model, IntrinsicConfig::default(), plan.rate_hz)
            .map_err(|e| LinkError::World(e.to_string()))?;
    let mut tare = TareCalendar::new(1.0 / plan.rate_hz);
    let mut traj = plan
        .keyposes
        .as_ref()
        .map(|k| TrajectoryGenerator::new(k.poses.clone()));
    let mut run = SymbolsRun::default();
    let (mut open, mut moving): (Option<Open>, Option<Moving>) = (None, None);
    let mut k: u64 = 0;
    let mut listening_from_s = 0.0;
    let mut cmd = RobotCommand::hold(0, info.dof);
    loop {
        let input = match link.exchange(&cmd) {
            Ok(i) => i,
            Err(LinkError::Ended) => break,
            Err(e) => return Err(e),
        };
        let (steps, incomplete) = crate::localize::measurements(&input, info.dof);
        run.incomplete_steps += incomplete;
        for m in steps {
            tare.apply(&mut intrinsic, m.t_s);
            let est = intrinsic.step(&m);
            let listening = moving.is_none() && m.t_s >= listening_from_s;
            if k.is_multiple_of(THIN) && (listening || open.is_some()) {
                let on = est.iter().find(|e| e.region == ContactRegion::Structure);
                sample(link, &mut open, m.t_s, on)?;
            }
            k += 1;
        }
        let t = input.time_s();
        let q = input.encoders.q_rad.clone();
        if open
            .as_ref()
            .is_some_and(|o| t - o.last_contact_s >= SYMBOL_END_S)
        {
            let o = open.take().expect("open");
            let mut r = read(&plan, &q, o, t);
            publish_read(link, &r, plan.charset)?;
            if let (Some(g), Some(kp), Some(label)) = (traj.as_mut(), &plan.keyposes, &r.read)
                && kp.poses.poses.contains_key(label)
            {
                g.start(MoveSpec::new(label, kp.omega_max_rad_s, kp.accuracy_rad))
                    .map_err(|e| LinkError::World(e.to_string()))?;
                moving = Some(Moving {
                    label: label.clone(),
                    until_s: t + MOVE_TIMEOUT_S,
                });
                r.moved_to = Some(label.clone());
            }
            run.reads.push(r);
        }
        cmd = RobotCommand::hold(input.tick + 1, info.dof);
        if let (Some(mv), Some(g)) = (moving.as_ref(), traj.as_mut()) {
            let st = g.step(&q).map_err(|e| LinkError::World(e.to_string()))?;
            let reached = matches!(st.event, Some(TrajectoryEvent::Reached { .. }));
            if reached || t >= mv.until_s {
                g.cancel();
                if let Some(r) = run.reads.iter_mut().rev().find(|r| r.moved_to.is_some()) {
                    r.arrived = Some(reached);
                }
                link.publish(&state(t, "moved", &mv.label, reached))?;
                moving = None;
                listening_from_s = t + SETTLE_S;
            } else {
                cmd = RobotCommand::velocity(
                    input.tick + 1,
                    st.omega_rad_s.iter().copied().collect(),
                );
            }
        }
        run.final_q_rad = q;
    }
    Ok(run)
}

/// One touch sample (1 kHz): the estimate on the structure, or the pen up.
fn sample(
    link: &mut dyn RobotLink,
    open: &mut Option<Open>,
    t: f64,
    on: Option<&Estimate>,
) -> Result<(), LinkError> {
    let Some(e) = on else {
        if let Some(o) = open.as_mut() {
            o.samples.push(TouchSample {
                t,
                p: o.last_p,
                f: [0.0; 3],
            });
        }
        return Ok(());
    };
    let o = open.get_or_insert_with(|| Open {
        samples: Vec::new(),
        named: BTreeMap::new(),
        last_p: [0.0; 3],
        last_contact_s: t,
        estimated: 0,
    });
    o.last_p = e.point_m.into();
    o.last_contact_s = t;
    o.estimated += 1;
    *o.named.entry(e.link.clone()).or_default() += 1;
    o.samples.push(TouchSample {
        t,
        p: o.last_p,
        f: e.force_n.into(),
    });
    link.publish(&RobotOutput::Contacts(ContactEstimates {
        t_ns: (t * 1e9).round() as u64,
        method: "intrinsic".into(),
        contacts: vec![ContactEstimate {
            link: e.link.clone(),
            point_m: o.last_p,
            force_n: e.force_n.into(),
        }],
    }))
}

/// Read a finished symbol on the robot's own model of the link its estimates named.
fn read(plan: &SymbolsPlan<'_>, q: &[f64], mut o: Open, t_read: f64) -> SymbolRead {
    o.samples.retain(|s| s.t <= o.last_contact_s + TAIL_S);
    let read_link = o
        .named
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(l, _)| l.clone());
    let points: Vec<[f64; 3]> = o
        .samples
        .iter()
        .filter(|s| s.f != [0.0; 3])
        .map(|s| s.p)
        .collect();
    let mut r = SymbolRead {
        t_first_s: o.samples.first().map_or(t_read, |s| s.t),
        t_last_contact_s: o.last_contact_s,
        t_read_s: t_read,
        read: None,
        confidence: 0.0,
        top3: Vec::new(),
        error: None,
        read_link: read_link.clone(),
        samples: o.samples.len(),
        estimated: o.estimated,
        moved_to: None,
        arrived: None,
    };
    let Some(l) = read_link else {
        r.error = Some("no contact was located on the structure".into());
        return r;
    };
    let found = surface_around(&plan.model.robot, q, &l, &points).and_then(|surface| {
        let file = TouchFile {
            frame: "base".into(),
            samples: o.samples,
            surface: Some(surface),
            link: Some(l.clone()),
        };
        plan.recognizer
            .recognize(&file, &NoBuiltinLinks, plan.charset)
            .map_err(|e| e.to_string())
    });
    match found {
        // a symbol split by a long pause: the longest part is the symbol
        Ok(found) if !found.is_empty() => {
            let best = &found[0];
            r.read = Some(best.label.clone());
            r.confidence = best.confidence as f64;
            r.top3 = best
                .top3
                .iter()
                .map(|c| LabelScore {
                    label: c.label.clone(),
                    confidence: c.confidence as f64,
                })
                .collect();
        }
        Ok(_) => r.error = Some("no symbol found".into()),
        Err(e) => r.error = Some(e),
    }
    r
}

fn publish_read(
    link: &mut dyn RobotLink,
    r: &SymbolRead,
    charset: Charset,
) -> Result<(), LinkError> {
    let t_ns = (r.t_read_s * 1e9).round() as u64;
    match &r.read {
        Some(label) => link.publish(&RobotOutput::Symbol(RecognizedSymbol {
            t_ns,
            label: label.clone(),
            confidence: r.confidence,
            top3: r.top3.clone(),
            charset: format!("{charset:?}").to_lowercase(),
        })),
        None => link.publish(&RobotOutput::State(StateChange {
            t_ns,
            source: "recognizer".into(),
            state: "refused".into(),
            detail: r.error.clone().unwrap_or_default(),
        })),
    }
}

fn state(t: f64, what: &str, label: &str, reached: bool) -> RobotOutput {
    RobotOutput::State(StateChange {
        t_ns: (t * 1e9).round() as u64,
        source: "keyposes".into(),
        state: what.into(),
        detail: format!("{label}: {}", if reached { "arrived" } else { "timed out" }),
    })
}
