//! Every transition of the default hug-grasp machine (001 Table 4, Figure 15), one by one, and a
//! check that the tests below fired each configured transition at least once.

use std::collections::BTreeSet;

use cells::events::Modality;
use control::areas::{AreaKind, AreaSpec, TouchAreas};
use control::grasp::{
    APPROACH_TIMEOUT_S, COLLISION_TORQUE_NM, CONTACT_CA_PROXIMITY_GAIN, CONTACT_TIMEOUT_S,
    GraspConfig, GraspError, GraspMachine, LevelEvent, Outcome, PULL_TIMEOUT_S,
    UNFELT_CONTACT_TORQUE_NM, states::*,
};

const PAT: u16 = 1;
const CA: u16 = 10;
const CHEST: u16 = 20;
const WRIST: u16 = 30;
const OTHER: u16 = 40;

fn areas() -> TouchAreas {
    let a = |name: &str, kind, c: u16| AreaSpec {
        name: name.into(),
        kind,
        cells: vec![c],
    };
    TouchAreas::new(
        vec![
            a("shoulder", AreaKind::Pat, PAT),
            a("left_arm", AreaKind::Contact, CA),
            a("chest", AreaKind::Chest, CHEST),
            a("wrist", AreaKind::NonContact, WRIST),
        ],
        [PAT, CA, CHEST, WRIST, OTHER],
    )
    .unwrap()
}

/// A machine plus a clock and the list of (from, to) pairs it took.
struct Rig {
    m: GraspMachine,
    areas: TouchAreas,
    t_s: f64,
    taken: BTreeSet<(String, String, String)>,
}

impl Rig {
    fn new() -> Self {
        Self {
            m: GraspMachine::new(GraspConfig::default()).unwrap(),
            areas: areas(),
            t_s: 0.0,
            taken: BTreeSet::new(),
        }
    }
    fn ev(&mut self, cell_id: u16, modality: Modality, level: u8) -> &mut Self {
        self.m.handle_event(LevelEvent {
            cell_id,
            modality,
            level,
        });
        self
    }
    fn force(&mut self, c: u16, l: u8) -> &mut Self {
        self.ev(c, Modality::Force, l)
    }
    fn prox(&mut self, c: u16, l: u8) -> &mut Self {
        self.ev(c, Modality::Proximity, l)
    }
    fn reached(&mut self, pose: &str) -> &mut Self {
        self.m.handle_pose_reached(pose);
        self
    }
    /// Poll after `dt_s` and return the state.
    fn poll_after(&mut self, dt_s: f64) -> String {
        self.t_s += dt_s;
        if let Some(r) = self.m.poll(self.t_s, &self.areas) {
            self.taken.insert((r.from, r.to, r.trigger));
        }
        self.m.state().to_string()
    }
    fn poll(&mut self) -> String {
        self.poll_after(0.005)
    }
    fn pat(&mut self) -> String {
        self.force(PAT, 1);
        let s = self.poll();
        self.force(PAT, 0);
        self.poll();
        s
    }
    /// Drive along the happy path to `target`.
    fn to(&mut self, target: &str) -> &mut Self {
        let path = [F_GUIDE, OPEN, APPROACH, CONTACT, LOAD, PULL, HOLD, RELEASE];
        assert_eq!(self.m.state(), F_GUIDE);
        for &s in path.iter().take_while(|&&s| s != target) {
            match s {
                F_GUIDE => assert_eq!(self.pat(), OPEN),
                OPEN => assert_eq!(self.reached("open").poll(), APPROACH),
                APPROACH => assert_eq!(self.prox(CA, 3).poll(), CONTACT),
                CONTACT => assert_eq!(self.force(CA, 1).poll(), LOAD),
                LOAD => assert_eq!(self.force(CA, 2).poll(), PULL),
                PULL => assert_eq!(self.prox(CHEST, 4).poll(), HOLD),
                HOLD => assert_eq!(self.pat(), RELEASE),
                _ => unreachable!(),
            }
        }
        assert_eq!(self.m.state(), target);
        self
    }
}

#[test]
fn control_grasp_happy_path_reaches_held_and_releases() {
    let mut r = Rig::new();
    r.to(HOLD);
    assert_eq!(r.m.outcome(), Some(Outcome::Held));
    assert_eq!(r.pat(), RELEASE);
    // still close to the object: stays in release
    assert_eq!(r.poll(), RELEASE);
    r.prox(CHEST, 0).prox(CA, 1);
    assert_eq!(
        r.poll(),
        F_GUIDE,
        "proximity in CA below medium ends the release"
    );
    assert_eq!(r.m.log().len(), 8);
}

#[test]
fn control_grasp_nothing_happens_without_events() {
    let mut r = Rig::new();
    for _ in 0..1000 {
        assert_eq!(r.poll(), F_GUIDE);
    }
    // a force on the pat area that is already there does not re-trigger
    r.force(PAT, 1);
    assert_eq!(r.poll(), OPEN);
    assert_eq!(r.poll(), OPEN, "a held pat is not a second pat");
    // pose event for another pose does not count
    r.reached("closed");
    assert_eq!(r.poll(), OPEN);
}

fn every_transition() -> BTreeSet<(String, String, String)> {
    let mut all = BTreeSet::new();

    // F-guide: pat → open (above); pain → safe.
    let mut r = Rig::new();
    assert_eq!(r.force(OTHER, 4).poll(), SAFE);
    assert_eq!(r.m.outcome(), Some(Outcome::Safe));
    // safe stays while in pain (no self-loop), pat → f_guide once pain is gone
    assert_eq!(r.poll(), SAFE);
    r.force(OTHER, 0);
    assert_eq!(r.pat(), F_GUIDE);
    all.append(&mut r.taken);

    // Pain from every grasp state.
    for s in [
        OPEN, APPROACH, CONTACT, LOAD, PULL, HOLD, RELEASE, CANCELLED, FAILED,
    ] {
        let mut r = Rig::new();
        if s == CANCELLED {
            r.to(OPEN).pat();
        } else if s == FAILED {
            r.to(CONTACT).reached("closed").poll();
        } else {
            r.to(s);
        }
        assert_eq!(r.m.state(), s);
        assert_eq!(r.force(CA, 4).poll(), SAFE, "pain in {s}");
        all.append(&mut r.taken);
    }

    // Pat and wrist force cancel every active grasp state.
    for s in [OPEN, APPROACH, CONTACT, LOAD, PULL] {
        let mut r = Rig::new();
        r.to(s);
        assert_eq!(r.pat(), CANCELLED, "pat in {s}");
        assert_eq!(r.m.outcome(), Some(Outcome::Cancelled));
        assert_eq!(r.pat(), F_GUIDE, "pat acknowledges the cancel");
        all.append(&mut r.taken);
        let mut r = Rig::new();
        r.to(s);
        assert_eq!(r.force(WRIST, 1).poll(), CANCELLED, "wrist force in {s}");
        all.append(&mut r.taken);
    }
    let mut r = Rig::new();
    r.to(HOLD);
    assert_eq!(r.force(OTHER, 1).poll(), CANCELLED, "NCA force in hold");
    all.append(&mut r.taken);

    // External joint torque: a contact the skin does not feel cancels Open and Approach; a
    // collision torque leads to safe from every state; below the thresholds nothing happens.
    for s in [OPEN, APPROACH] {
        let mut r = Rig::new();
        r.to(s);
        r.m.handle_external_torque(&[0.0, -(UNFELT_CONTACT_TORQUE_NM - 0.05), 0.3]);
        assert_eq!(r.poll(), s, "below the unfelt-contact torque in {s}");
        r.m.handle_external_torque(&[0.0, -UNFELT_CONTACT_TORQUE_NM, 0.3]);
        assert_eq!(r.poll(), CANCELLED, "unfelt contact in {s}");
        assert_eq!(
            r.m.log().last().unwrap().reason,
            "contact on a non-contact area (external joint torque)"
        );
        all.append(&mut r.taken);
    }
    for s in [
        F_GUIDE, OPEN, APPROACH, CONTACT, LOAD, PULL, HOLD, RELEASE, CANCELLED, FAILED,
    ] {
        let mut r = Rig::new();
        if s == CANCELLED {
            r.to(OPEN).pat();
        } else if s == FAILED {
            r.to(CONTACT).reached("closed").poll();
        } else {
            r.to(s);
        }
        assert_eq!(r.m.state(), s);
        if ![OPEN, APPROACH].contains(&s) {
            // contact states expect contact forces: the unfelt-contact torque is no event there
            r.m.handle_external_torque(&[UNFELT_CONTACT_TORQUE_NM + 1.0]);
            assert_eq!(r.poll(), s, "{s}");
        }
        r.m.handle_external_torque(&[0.0, COLLISION_TORQUE_NM]);
        assert_eq!(r.poll(), SAFE, "collision torque in {s}");
        assert_eq!(
            r.m.log().last().unwrap().reason,
            "collision (external joint torque)"
        );
        all.append(&mut r.taken);
    }

    // Approach: closed reached with no object → cancelled.
    let mut r = Rig::new();
    r.to(APPROACH);
    assert_eq!(
        r.prox(CA, 2).poll(),
        APPROACH,
        "medium proximity is not near"
    );
    assert_eq!(r.reached("closed").poll(), CANCELLED);
    assert_eq!(
        r.m.log().last().unwrap().reason,
        "no object between the arms"
    );
    all.append(&mut r.taken);
    // Approach: held off (neither near contact nor the pose) → cancelled after the timeout.
    let mut r = Rig::new();
    r.to(APPROACH);
    assert_eq!(r.prox(CA, 2).poll_after(APPROACH_TIMEOUT_S - 1.0), APPROACH);
    assert_eq!(r.poll_after(1.0), CANCELLED);
    assert_eq!(r.m.log().last().unwrap().reason, "arms kept from closing");
    all.append(&mut r.taken);

    // Contact and load: closed reached before the tactile interaction → failed.
    for s in [CONTACT, LOAD] {
        let mut r = Rig::new();
        r.to(s);
        assert_eq!(r.reached("closed").poll(), FAILED, "{s}");
        assert_eq!(r.m.outcome(), Some(Outcome::Failed));
        assert_eq!(r.pat(), F_GUIDE);
        all.append(&mut r.taken);
    }
    // Contact: a hover with neither contact nor pose → failed after the timeout.
    let mut r = Rig::new();
    r.to(CONTACT);
    assert_eq!(r.poll_after(CONTACT_TIMEOUT_S - 1.0), CONTACT);
    assert_eq!(r.poll_after(1.0), FAILED);
    all.append(&mut r.taken);
    // Load needs medium force: low is not enough.
    let mut r = Rig::new();
    r.to(LOAD);
    assert_eq!(r.force(CA, 1).poll(), LOAD);

    // Pull: pulled before chest contact → failed; object lost → cancelled; timeout → cancelled.
    let mut r = Rig::new();
    r.to(PULL);
    assert_eq!(r.reached("pulled").poll(), FAILED);
    all.append(&mut r.taken);
    let mut r = Rig::new();
    r.to(PULL);
    assert_eq!(r.force(CA, 0).poll(), CANCELLED);
    assert_eq!(r.m.log().last().unwrap().reason, "object lost");
    all.append(&mut r.taken);
    let mut r = Rig::new();
    r.to(PULL);
    assert_eq!(r.poll_after(PULL_TIMEOUT_S - 1.0), PULL);
    assert_eq!(r.poll_after(1.0), CANCELLED);
    assert_eq!(r.m.log().last().unwrap().reason, "object cannot be pulled");
    all.append(&mut r.taken);
    // The chest needs close contact.
    let mut r = Rig::new();
    r.to(PULL);
    assert_eq!(r.prox(CHEST, 3).poll(), PULL);

    // Happy path and release.
    let mut r = Rig::new();
    r.to(RELEASE);
    r.prox(CHEST, 0).prox(CA, 0);
    assert_eq!(r.poll(), F_GUIDE);
    all.append(&mut r.taken);
    all
}

#[test]
fn control_grasp_every_configured_transition_fires() {
    let taken = every_transition();
    let cfg = GraspConfig::default();
    let mut want = BTreeSet::new();
    for (name, s) in &cfg.states {
        for t in cfg.any_state.iter().filter(|t| &t.to != name) {
            want.insert((name.clone(), t.to.clone(), t.on.describe()));
        }
        for t in &s.transitions {
            want.insert((name.clone(), t.to.clone(), t.on.describe()));
        }
    }
    let missing: Vec<_> = want.difference(&taken).collect();
    assert!(missing.is_empty(), "untested transitions: {missing:?}");
    assert!(want.len() >= 35, "{}", want.len());
}

#[test]
fn control_grasp_config_round_trips_toml_and_rejects_unknown_names() {
    let cfg = GraspConfig::default();
    let text = toml::to_string(&cfg).unwrap();
    let back: GraspConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, cfg);

    let bad = text.replace("to = \"approach\"", "to = \"aproach\"");
    let cfg: GraspConfig = toml::from_str(&bad).unwrap();
    let e = GraspMachine::new(cfg).unwrap_err();
    assert_eq!(
        e.to_string(),
        "grasp config: state \"open\" has a transition to unknown state \"aproach\""
    );
    assert!(matches!(e, GraspError::UnknownState { .. }));

    let cfg = GraspConfig {
        initial: "idle".into(),
        ..GraspConfig::default()
    };
    assert!(matches!(
        GraspMachine::new(cfg),
        Err(GraspError::UnknownInitial { .. })
    ));

    let unknown_field = text.replacen("initial = ", "initail = ", 1);
    assert!(toml::from_str::<GraspConfig>(&unknown_field).is_err());

    let bad_level = text.replacen("level = 3", "level = 7", 1);
    let cfg: GraspConfig = toml::from_str(&bad_level).unwrap();
    assert!(matches!(
        GraspMachine::new(cfg),
        Err(GraspError::BadLevel { level: 7, .. })
    ));

    let bad_torque = text.replacen("torque_nm = 8.0", "torque_nm = -8.0", 1);
    assert_ne!(bad_torque, text);
    let cfg: GraspConfig = toml::from_str(&bad_torque).unwrap();
    assert_eq!(
        GraspMachine::new(cfg).unwrap_err().to_string(),
        "grasp config: state \"any_state\": external torque -8 N·m, expected a finite value > 0"
    );
    let bad_gain = text.replacen("gain_rad_s_per_nm = 0.05", "gain_rad_s_per_nm = -1.0", 1);
    assert_ne!(bad_gain, text);
    let cfg: GraspConfig = toml::from_str(&bad_gain).unwrap();
    assert!(matches!(
        GraspMachine::new(cfg),
        Err(GraspError::JointTorque(_))
    ));
}

#[test]
fn control_grasp_defaults_are_table_4() {
    let cfg = GraspConfig::default();
    let s = |n: &str| &cfg.states[n];
    let fg = s(F_GUIDE).directives.contact;
    assert_eq!((fg.force.threshold, fg.force.gain), (0.05, 1.0));
    assert_eq!(fg.proximity.gain, 0.0);
    for (n, pose, w) in [
        (OPEN, "open", 0.4),
        (APPROACH, "closed", 0.4),
        (CONTACT, "closed", 0.1),
        (LOAD, "closed", 0.05),
        (PULL, "pulled", 0.05),
    ] {
        let m = s(n).pose.as_ref().unwrap();
        assert_eq!(
            (m.pose.as_str(), m.omega_max_rad_s, m.accuracy_rad),
            (pose, w, 0.01)
        );
    }
    let c = s(CONTACT).directives;
    assert_eq!(
        (c.contact.proximity.threshold, c.contact.proximity.gain),
        (0.01, CONTACT_CA_PROXIMITY_GAIN),
        "Table 4 says 0.4; see CONTACT_CA_PROXIMITY_GAIN"
    );
    assert_eq!(c.non_contact.proximity.gain, 0.0);
    let p = s(PULL).directives;
    assert_eq!(
        (p.contact.force.threshold, p.contact.force.gain),
        (0.10, 0.80)
    );
    assert_eq!(p.non_contact.force.gain, 0.0);
    assert_eq!(
        (
            p.non_contact.proximity.threshold,
            p.non_contact.proximity.gain
        ),
        (0.01, 0.01)
    );
    assert_eq!(s(HOLD).directives, p);
    assert!(s(HOLD).pose.is_none());
    let r = s(RELEASE).directives.contact;
    assert_eq!((r.proximity.threshold, r.proximity.gain), (0.01, 0.2));
    assert!(s(SAFE).pose.is_none(), "safe never moves to a pose");
    assert!(
        s(SAFE).directives.contact.force.gain > 0.0,
        "safe evades contacts"
    );
}
