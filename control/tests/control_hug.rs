//! The hug grasp closed-loop in a toy world: two DoFs (0 closes the arms, 1 pulls them to the
//! chest), one cell per area, an object that is compliant and follows the arms when squeezed.
//! Tactile events come from `cells::events::LevelTracker` (001 Table 3) on the readings, the
//! proximity signal is the body model's (ρ = (h/(h+d))², h = 2 cm). Simulated time, 200 Hz.

use std::collections::BTreeMap;

use cells::events::{FORCE_THRESHOLDS, LevelTracker, Modality, PROXIMITY_THRESHOLDS};
use control::areas::{AreaKind, AreaSpec, TouchAreas};
use control::grasp::{GraspConfig, GraspController, LevelEvent, Outcome, states::*};
use control::reaction::{CellReading, ModalityGain};
use control::trajectory::KeyPoses;
use selforg::{SensoryMotorMap, Tile};

const PAT: u16 = 1;
const CA: u16 = 10;
const CHEST: u16 = 20;
const WRIST: u16 = 30;
const OTHER: u16 = 40;
const DT_S: f64 = 0.005;
/// Metres of CA travel per radian of DoF 0 (and of object travel per radian of DoF 1).
const LEVER_M: f64 = 0.3;

fn proximity(d_m: f64) -> f64 {
    let h = 0.02;
    (h / (h + d_m.max(0.0))).powi(2)
}

#[derive(Clone, Copy)]
struct Object {
    /// DoF-0 angle where the CA touches it.
    q_contact: f64,
    /// ρ_F per radian of squeeze.
    stiffness: f64,
    /// Object travel (in DoF-1 radians) until it touches the chest.
    chest_at: f64,
}

struct World {
    q: [f64; 2],
    object: Option<Object>,
    object_pos: f64,
    /// External pushes: (cell, from_s, to_s, ρ_F).
    pushes: Vec<(u16, f64, f64, f64)>,
    trackers: BTreeMap<(u16, u8), LevelTracker>,
    max_ca_force: f64,
}

impl World {
    fn new(object: Option<Object>) -> Self {
        Self {
            q: [0.0, 0.0],
            object,
            object_pos: 0.0,
            pushes: vec![(PAT, 0.5, 0.7, 0.2)],
            trackers: BTreeMap::new(),
            max_ca_force: 0.0,
        }
    }

    fn readings(&mut self, t_s: f64) -> Vec<CellReading> {
        let mut r: BTreeMap<u16, (f64, f64)> = [PAT, CA, CHEST, WRIST, OTHER]
            .iter()
            .map(|&c| (c, (0.0, 0.0)))
            .collect();
        if let Some(o) = self.object {
            let squeeze = self.q[0] - o.q_contact;
            r.insert(
                CA,
                (
                    (squeeze * o.stiffness).max(0.0),
                    proximity(-squeeze * LEVER_M),
                ),
            );
            r.get_mut(&CHEST).unwrap().1 = proximity((o.chest_at - self.object_pos) * LEVER_M);
        }
        for &(c, from, to, f) in &self.pushes {
            if t_s >= from && t_s < to {
                r.get_mut(&c).unwrap().0 += f;
            }
        }
        self.max_ca_force = self.max_ca_force.max(r[&CA].0);
        r.into_iter()
            .map(|(cell_id, (force_rho, proximity_rho))| CellReading {
                cell_id,
                force_rho,
                proximity_rho,
            })
            .collect()
    }

    fn events(&mut self, readings: &[CellReading]) -> Vec<LevelEvent> {
        let mut out = Vec::new();
        for r in readings {
            for (m, rho, th) in [
                (Modality::Force, r.force_rho, FORCE_THRESHOLDS),
                (Modality::Proximity, r.proximity_rho, PROXIMITY_THRESHOLDS),
            ] {
                let t = self
                    .trackers
                    .entry((r.cell_id, m as u8))
                    .or_insert_with(|| LevelTracker::new(th));
                if let Some(level) = t.update(rho) {
                    out.push(LevelEvent {
                        cell_id: r.cell_id,
                        modality: m,
                        level,
                    });
                }
            }
        }
        out
    }

    fn apply(&mut self, omega: &[f64], ca_force: f64) {
        let dq1 = omega[1] * DT_S;
        self.q[0] += omega[0] * DT_S;
        self.q[1] += dq1;
        if let Some(o) = self.object {
            // a squeezed object follows the pull until it lies against the chest
            if ca_force > 0.04 {
                self.object_pos = (self.object_pos + dq1).min(o.chest_at);
            }
        }
    }
}

fn controller(config: GraspConfig) -> GraspController {
    let weights = |c: u16| match c {
        // positive weight = a positive DoF velocity moves the cell against its normal
        CA => vec![-1.0, 0.0],
        WRIST => vec![-0.6, 0.0],
        OTHER => vec![0.0, -1.0],
        _ => vec![0.0, 0.0],
    };
    let cells = vec![PAT, CA, CHEST, WRIST, OTHER];
    let map = SensoryMotorMap::new(
        2,
        cells.clone(),
        vec![Tile {
            name: "home".into(),
            pose_rad: vec![0.0, 0.0],
            weights: cells.iter().map(|&c| weights(c)).collect(),
        }],
    )
    .unwrap();
    let a = |name: &str, kind, c: u16| AreaSpec {
        name: name.into(),
        kind,
        cells: vec![c],
    };
    let areas = TouchAreas::new(
        vec![
            a("shoulder", AreaKind::Pat, PAT),
            a("arms", AreaKind::Contact, CA),
            a("chest", AreaKind::Chest, CHEST),
            a("wrist", AreaKind::NonContact, WRIST),
        ],
        cells,
    )
    .unwrap();
    let poses = KeyPoses::new(
        2,
        BTreeMap::from([
            ("home".to_string(), vec![0.0, 0.0]),
            ("open".to_string(), vec![-0.3, 0.0]),
            ("closed".to_string(), vec![1.0, 0.0]),
            ("pulled".to_string(), vec![1.0, 0.8]),
        ]),
    )
    .unwrap();
    GraspController::new(config, areas, poses, map).unwrap()
}

struct Run {
    states: Vec<String>,
    world: World,
    ctrl: GraspController,
    min_ca_gap_m: f64,
}

/// Run until `stop` holds or `max_s` passes.
fn run(
    config: GraspConfig,
    mut world: World,
    max_s: f64,
    stop: impl Fn(&GraspController) -> bool,
) -> Run {
    let mut ctrl = controller(config);
    let mut states = vec![ctrl.state().to_string()];
    let mut min_gap = f64::INFINITY;
    let mut t = 0.0;
    while t < max_s && !stop(&ctrl) {
        let readings = world.readings(t);
        for e in world.events(&readings) {
            ctrl.handle_event(e);
        }
        let step = ctrl.step(t, &world.q, &readings).unwrap();
        if let Some(tr) = &step.transition {
            states.push(tr.to.clone());
        }
        let ca = readings.iter().find(|r| r.cell_id == CA).unwrap();
        if let Some(o) = world.object {
            min_gap = min_gap.min((o.q_contact - world.q[0]) * LEVER_M);
        }
        world.apply(step.omega_rad_s.as_slice(), ca.force_rho);
        t += DT_S;
    }
    Run {
        states,
        world,
        ctrl,
        min_ca_gap_m: min_gap,
    }
}

const BOX: Object = Object {
    q_contact: 0.45,
    stiffness: 1.5,
    chest_at: 0.6,
};

#[test]
fn control_hug_grasps_an_object_and_holds_it() {
    let r = run(GraspConfig::default(), World::new(Some(BOX)), 200.0, |c| {
        c.outcome().is_some()
    });
    assert_eq!(
        r.states,
        [F_GUIDE, OPEN, APPROACH, CONTACT, LOAD, PULL, HOLD],
        "{:?}",
        r.ctrl.machine().log()
    );
    assert_eq!(r.ctrl.outcome(), Some(Outcome::Held));
    assert!(
        r.world.max_ca_force < 0.45,
        "no pain: the object is not damaged ({})",
        r.world.max_ca_force
    );
    assert!(r.world.max_ca_force >= 0.10, "load force was applied");
    let held_at = r.ctrl.machine().log().last().unwrap().t_s;
    eprintln!(
        "hug: held at t = {held_at:.2} s, max CA ρ_F = {:.3}, q = {:?}",
        r.world.max_ca_force, r.world.q
    );
}

#[test]
fn control_hug_without_object_cancels() {
    let r = run(GraspConfig::default(), World::new(None), 100.0, |c| {
        c.outcome().is_some()
    });
    assert_eq!(r.states, [F_GUIDE, OPEN, APPROACH, CANCELLED]);
    assert_eq!(
        r.ctrl.machine().log().last().unwrap().reason,
        "no object between the arms"
    );
    assert!((r.world.q[0] - 1.0).abs() <= 0.011, "closed pose reached");
}

#[test]
fn control_hug_wrist_force_cancels() {
    let mut w = World::new(Some(BOX));
    w.pushes.push((WRIST, 3.0, 3.5, 0.15));
    let r = run(GraspConfig::default(), w, 100.0, |c| c.outcome().is_some());
    assert_eq!(r.ctrl.outcome(), Some(Outcome::Cancelled));
    let last = r.ctrl.machine().log().last().unwrap();
    assert!(last.reason.contains("non-contact"), "{last:?}");
    assert!(last.t_s >= 3.0 && last.t_s < 3.1, "{last:?}");
}

#[test]
fn control_hug_pain_evades_slowly_never_stops_hard() {
    let mut w = World::new(Some(BOX));
    // someone leans hard on the arm during the approach
    w.pushes.push((CA, 4.0, 6.0, 0.6));
    let mut ctrl = controller(GraspConfig::default());
    let mut t = 0.0;
    let mut safe_omegas = Vec::new();
    while t < 6.0 {
        let readings = w.readings(t);
        for e in w.events(&readings) {
            ctrl.handle_event(e);
        }
        let s = ctrl.step(t, &w.q, &readings).unwrap();
        if ctrl.state() == SAFE {
            assert!(
                ctrl.trajectory().active().is_none(),
                "pain cancels the trajectory"
            );
            assert_eq!(s.trajectory_rad_s.amax(), 0.0);
            safe_omegas.push(s.omega_rad_s[0]);
        }
        let f = readings.iter().find(|r| r.cell_id == CA).unwrap().force_rho;
        w.apply(s.omega_rad_s.as_slice(), f);
        t += DT_S;
    }
    assert_eq!(ctrl.outcome(), Some(Outcome::Safe));
    assert!(!safe_omegas.is_empty());
    // evading: DoF 0 opens the arm (the CA cell moves away from the push), slowly, never zero
    assert!(
        safe_omegas.iter().all(|&w| w < 0.0 && w > -0.2),
        "{safe_omegas:?}"
    );
}

#[test]
fn control_hug_force_guidance_in_f_guide() {
    let mut ctrl = controller(GraspConfig::default());
    let r = [CellReading {
        cell_id: CA,
        force_rho: 0.14,
        proximity_rho: 0.0,
    }];
    let s = ctrl.step(0.0, &[0.0, 0.0], &r).unwrap();
    assert_eq!(ctrl.state(), F_GUIDE);
    assert!(
        (s.omega_rad_s[0] + 0.09).abs() < 1e-12,
        "001 §5.3: 0.09 rad/s"
    );
    assert_eq!(s.omega_rad_s[1], 0.0);
}

/// Table 4's literal Contact row (CA proximity P = 0.4 against ω_max = 0.1) makes the arm hover
/// short of the object; measured here, it is why the default uses 0.04.
#[test]
fn control_hug_literal_table_4_contact_row_hovers() {
    let mut cfg = GraspConfig::default();
    cfg.states
        .get_mut(CONTACT)
        .unwrap()
        .directives
        .contact
        .proximity = ModalityGain::new(0.01, 0.4);
    let r = run(cfg, World::new(Some(BOX)), 100.0, |c| c.outcome().is_some());
    assert_eq!(r.states, [F_GUIDE, OPEN, APPROACH, CONTACT, FAILED]);
    assert_eq!(r.world.max_ca_force, 0.0, "never touched");
    // predicted hover: (ρ − 0.01)·0.4 = 0.1/2 → ρ = 0.135 → d = h/√ρ − h
    let predicted = 0.02 / 0.135f64.sqrt() - 0.02;
    assert!(
        (r.min_ca_gap_m - predicted).abs() < 0.002,
        "hover gap {} m, predicted {predicted} m",
        r.min_ca_gap_m
    );
    eprintln!(
        "literal Table 4 contact row: hovers {:.4} m from the object",
        r.min_ca_gap_m
    );
}
