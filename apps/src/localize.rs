//! `hexskin localize`, the robot's side: the arm's intrinsic sense of touch (000) and its skin,
//! from what crosses the line each tick — joint torques, the base and wrist wrenches and the
//! link-side encoders at 8 kHz, the cells' force readings — and nothing else.
//!
//! Each sensor step of a tick becomes one [`Measurement`] for the estimator
//! ([`TouchSensing`]); its contacts are published as [`ContactEstimates`] (`intrinsic`) stamped
//! with the step's time, every step. On the skin's sampling steps (every `skin_every`-th, counted
//! from the first step) the cells' readings of that instant (a cell that sent nothing reads zero)
//! give the skin's contacts (`skin`), placed by the robot's own model at its encoders. With a
//! button panel, the intrinsic contacts of each tick's last step go into it (1 kHz), carried into
//! link frames by the same model.

use control::buttons::{ButtonEvent as PanelEvent, ButtonPanel, SurfaceContact};
use estimator::intrinsic::localize::ContactEstimate as Estimate;
use estimator::intrinsic::{Measurement, SkinEstimate, TouchSensing, Wrench};
use estimator::touch::TouchFile;
use nalgebra::{Point3, Vector3};
use robot::output::{ButtonEvent, ContactEstimate, ContactEstimates};
use robot::{LinkError, RobotCommand, RobotInput, RobotLink, RobotOutput, Stage};

/// What the robot side brings: its estimator, the skin's sampling period in sensor steps, and
/// optionally a button panel.
pub struct LocalizePlan {
    pub sensing: TouchSensing,
    pub skin_every: usize,
    pub panel: Option<ButtonPanel>,
    /// Ticks to run (the experiment's length, as its plan says).
    pub ticks: u64,
}

/// What the robot side made of the run.
#[derive(Debug, Default)]
pub struct LocalizeRun {
    /// The intrinsic estimates as touch trajectories (when the estimator records them).
    pub trajectories: Vec<TouchFile>,
    /// (time, event) of every event of the button panel.
    pub button_events: Vec<(f64, PanelEvent)>,
    /// Sensor steps estimated, and steps skipped because a reading was missing.
    pub steps: u64,
    pub incomplete_steps: u64,
}

/// Run the plan against `link` (the touch experiment, in-process or not).
pub fn run(link: &mut dyn RobotLink, mut plan: LocalizePlan) -> Result<LocalizeRun, LinkError> {
    let info = link.start(Stage::Scene)?;
    let mut run = LocalizeRun::default();
    let mut readings = vec![[0.0; 3]; plan.sensing.cell_count()];
    // the encoders once a tick: where each trajectory's link stood, for its surface
    let mut postures: Vec<(f64, Vec<f64>)> = Vec::new();
    for tick in 0..plan.ticks {
        let input = link.exchange(&RobotCommand::hold(tick, info.dof))?;
        let mut last: Option<(f64, Vec<Estimate>, Vec<f64>)> = None;
        let (steps, incomplete) = measurements(&input, info.dof);
        run.incomplete_steps += incomplete;
        for m in steps {
            let t_ns = (m.t_s * 1e9).round() as u64;
            let est = plan.sensing.intrinsic(&m);
            link.publish(&contacts(t_ns, "intrinsic", est.iter().map(intrinsic)))?;
            if run.steps % plan.skin_every.max(1) as u64 == 0 {
                readings.iter_mut().for_each(|r| *r = [0.0; 3]);
                for s in input.skin.samples.iter().filter(|s| s.t_ns == t_ns) {
                    if let Some(r) = readings.get_mut(usize::from(s.cell_id).wrapping_sub(1)) {
                        *r = s.force_n;
                    }
                }
                let skin = plan.sensing.skin(&m.q_rad, &readings);
                link.publish(&contacts(t_ns, "skin", skin.iter().map(of_skin)))?;
            }
            run.steps += 1;
            last = Some((m.t_s, est, m.q_rad));
        }
        if let Some((t_s, _, q)) = &last {
            postures.push((*t_s, q.clone()));
        }
        if let (Some(panel), Some((t_s, est, q))) = (plan.panel.as_mut(), last) {
            for ev in press(panel, plan.sensing.model(), t_s, &q, &est) {
                link.publish(&RobotOutput::Button(button_output(t_s, &ev)))?;
                run.button_events.push((t_s, ev));
            }
        }
    }
    let model = plan.sensing.model().clone();
    run.trajectories = plan.sensing.finish();
    for file in &mut run.trajectories {
        with_link_surface(file, &model, &postures);
    }
    Ok(run)
}

/// Give a trajectory the surface of the link it names, as the robot's own model has it at the
/// encoders' posture nearest its first sample (`link_surface::surface_around`), so that `hexskin
/// recognize` can unfold it from the file alone. A link that is not a cylinder or capsule, or
/// no posture, leaves the file without one (recognize then names the link).
fn with_link_surface(file: &mut TouchFile, model: &body::Robot, postures: &[(f64, Vec<f64>)]) {
    let (Some(link), Some(first)) = (file.link.clone(), file.samples.first()) else {
        return;
    };
    let Some((_, q)) = postures
        .iter()
        .min_by(|a, b| (a.0 - first.t).abs().total_cmp(&(b.0 - first.t).abs()))
    else {
        return;
    };
    let points: Vec<[f64; 3]> = file.samples.iter().map(|s| s.p).collect();
    if let Ok(surface) = crate::link_surface::surface_around(model, q, &link, &points) {
        file.surface = Some(surface);
    }
}

/// The tick's sensor steps in time order: each encoder sample with the torque and wrench
/// readings of the same instant. A step missing one of them is counted and left out.
pub(crate) fn measurements(input: &RobotInput, dof: usize) -> (Vec<Measurement>, u64) {
    let mut out = Vec::with_capacity(input.encoder_samples.len());
    let mut incomplete = 0;
    for e in &input.encoder_samples {
        let torque = input.joint_torques.iter().find(|s| s.t_ns == e.t_ns);
        let wrench = |name: &str| {
            input
                .wrenches
                .iter()
                .find(|w| w.t_ns == e.t_ns && w.sensor == name)
                .map(|w| Wrench {
                    force_n: w.force_n.into(),
                    torque_nm: w.torque_nm.into(),
                })
        };
        let (Some(torque), Some(base), Some(wrist)) = (torque, wrench("base"), wrench("wrist"))
        else {
            incomplete += 1;
            continue;
        };
        let mut tau_nm = vec![0.0; dof];
        for (&d, &tau) in torque.joints.iter().zip(&torque.tau_nm) {
            if let Some(slot) = tau_nm.get_mut(usize::from(d)) {
                *slot = tau;
            }
        }
        if e.q_rad.len() != dof || e.qd_rad_s.len() != dof {
            incomplete += 1;
            continue;
        }
        out.push(Measurement {
            t_s: e.t_ns as f64 * 1e-9,
            q_rad: e.q_rad.clone(),
            qd_rad_s: e.qd_rad_s.clone(),
            tau_nm,
            base,
            wrist,
        });
    }
    (out, incomplete)
}

fn contacts(t_ns: u64, method: &str, c: impl Iterator<Item = ContactEstimate>) -> RobotOutput {
    RobotOutput::Contacts(ContactEstimates {
        t_ns,
        method: method.into(),
        contacts: c.collect(),
    })
}

fn intrinsic(e: &Estimate) -> ContactEstimate {
    ContactEstimate {
        link: e.link.clone(),
        point_m: e.point_m.into(),
        force_n: e.force_n.into(),
    }
}

fn of_skin(e: &SkinEstimate) -> ContactEstimate {
    ContactEstimate {
        link: e.link.clone(),
        point_m: e.point_m.into(),
        force_n: e.force_n.into(),
    }
}

/// The intrinsic contacts as surface contacts of the panel: each point carried into its link's
/// frame by the model at the encoders `q_rad`, the normal radial to the link's axis.
fn press(
    panel: &mut ButtonPanel,
    model: &body::Robot,
    t_s: f64,
    q_rad: &[f64],
    est: &[Estimate],
) -> Vec<PanelEvent> {
    let poses = model.link_poses(q_rad);
    let contacts: Vec<SurfaceContact> = est
        .iter()
        .filter_map(|e| {
            let li = model.link_index(&e.link)?;
            let p = poses[li].inverse_transform_point(&Point3::from(e.point_m));
            let radial = Vector3::new(p.x, p.y, 0.0);
            Some(SurfaceContact {
                point_m: p,
                normal: radial.try_normalize(1e-9).unwrap_or(Vector3::x()),
                force_n: e.force_n.norm(),
                link: e.link.clone(),
            })
        })
        .collect();
    panel.update(t_s, &contacts)
}

/// A panel event as the robot publishes it.
fn button_output(t_s: f64, ev: &PanelEvent) -> ButtonEvent {
    let t_ns = (t_s * 1e9).round() as u64;
    let (name, kind, active, value) = match ev {
        PanelEvent::Pressed { name } => (name, "function", true, 1.0),
        PanelEvent::Released { name, .. } => (name, "function", false, 0.0),
        PanelEvent::Force { name, force_n } => (name, "continuous", true, *force_n),
        PanelEvent::Level { name, level, .. } => (name, "slider", true, *level),
        PanelEvent::Direction { name, .. } => (name, "arrow", true, 1.0),
        PanelEvent::DragStarted { name } | PanelEvent::Moved { name, .. } => {
            (name, "function", true, 1.0)
        }
    };
    ButtonEvent {
        t_ns,
        name: name.clone(),
        kind: kind.into(),
        active,
        value,
    }
}
