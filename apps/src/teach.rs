//! Teaching by touching as a service (002, 003, 004): one session logic behind every front end —
//! JSON lines on stdin (`hexskin teach --script`), zenoh (`--serve`) and the browser page
//! (`--web`).
//!
//! [`Teaching`] is one robot's example set and the sessions teaching it. It is sans-IO: a command
//! goes in as JSON text, the answers come out as JSON values, and a [`Reply`] says what the caller
//! must store — the line to append to the session log and whether the example set changed. The
//! caller appends the line first, then writes the example set atomically; replaying the log
//! ([`Teaching::replay`]) gives the same example set byte for byte, which is how a restarted
//! server continues and how a person's session is checked.
//!
//! # Sessions
//! A session is one teacher's view: the motion being edited on the timeline (003 Fig. 5) and the
//! touch awaiting an answer. Sessions never share that state — a correction applies to its own
//! session's last touch — but they teach the same robot: an example learned in one session is
//! learned by all of them and stored in the one example set. Session names are short ASCII words;
//! at most [`MAX_SESSIONS`] exist, so a client cannot grow the server without bound.
//!
//! # The protocol of 003/004
//! Pick an instant on the timeline, touch one or several faces (push times in ms), see the guess
//! applied there as a keyframe; then `accept` it (nothing learned), touch again, or `correct` it by
//! setting joints — the correction is the new example (003 §2.1).

use std::collections::BTreeMap;

use body::Shape;
use body::humanoid::{Humanoid, Placement};
use control::teach::{
    Example, ExampleSet, InterpreterConfig, Motion, Session, TeachError, targets,
};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// Messages (and log lines) larger than this are refused.
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;
/// Sessions one server keeps at most.
pub const MAX_SESSIONS: usize = 64;
/// The session of the single-session front ends (`--script`, `--serve`).
pub const MAIN_SESSION: &str = "main";

/// The motion a session starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StartMotion {
    /// The straight posture held from 0 s to 2 s.
    Still,
    /// The simulated teachers' target walk.
    Walk,
    /// The simulated teachers' target kick.
    Kick,
}

impl StartMotion {
    pub fn name(self) -> &'static str {
        match self {
            StartMotion::Still => "still",
            StartMotion::Walk => "walk",
            StartMotion::Kick => "kick",
        }
    }
}

/// One command of the interaction API (one JSON object with one key).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// Touch faces at an instant of the motion.
    Touch(TouchCmd),
    /// Correct the last guess (becomes an example).
    Correct(CorrectCmd),
    /// Keep the last guess; nothing is learned.
    Accept(Empty),
    /// The motion as it now is.
    Motion(Empty),
    /// The context (posture, orientation, CoG velocity) at an instant.
    Context(TimeCmd),
    /// Where the links are for a posture (an instant of the motion, or joint angles): drawing only.
    Pose(PoseCmd),
    /// The robot's geometry, the session's state and the motion (what a page needs to start).
    State(Empty),
}

impl Command {
    /// Whether the command changes a session (and so belongs in the log).
    fn changes_state(&self) -> bool {
        matches!(
            self,
            Command::Touch(_) | Command::Correct(_) | Command::Accept(_)
        )
    }
}

/// A touch: push durations (ms) by sensor name, at `time_s` on the motion's timeline.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchCmd {
    pub time_s: f64,
    pub push_ms: BTreeMap<String, f64>,
}

/// A correction of the last guess: joint angles (rad) by joint name; the others keep the guess.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectCmd {
    pub joints_rad: BTreeMap<String, f64>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Empty {}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeCmd {
    pub time_s: f64,
}

/// A posture to draw: an instant of the session's motion, or joint angles by name (the others at
/// the motion's posture at `time_s`, or 0 s).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseCmd {
    #[serde(default)]
    pub time_s: Option<f64>,
    #[serde(default)]
    pub joints_rad: Option<BTreeMap<String, f64>>,
}

/// One line of a session log.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum LogLine {
    /// The first line: what every session starts from.
    Start {
        motion: StartMotion,
        examples: ExampleSet,
    },
    /// A command that changed a session.
    Step { session: String, command: Command },
}

/// What the caller must do after a command.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Reply {
    /// The answers, in order, to send back.
    pub answers: Vec<Value>,
    /// The line to append to the session log (no newline), if the command changed a session.
    pub log: Option<String>,
    /// The example set changed: write it (after the log line).
    pub examples_changed: bool,
}

impl Reply {
    fn error(msg: String) -> Self {
        Self {
            answers: vec![json!({ "error": msg })],
            ..Self::default()
        }
    }

    /// The first error answer, if any.
    pub fn error_text(&self) -> Option<&str> {
        self.answers
            .iter()
            .find_map(|a| a.get("error").and_then(Value::as_str))
    }
}

/// One robot's example set and the sessions teaching it.
#[derive(Debug)]
pub struct Teaching {
    humanoid: Humanoid,
    names: Vec<String>,
    start: StartMotion,
    set: ExampleSet,
    start_set: ExampleSet,
    sessions: BTreeMap<String, Session>,
    opened: u64,
}

fn err(e: TeachError) -> String {
    one_line(&e.to_string())
}

/// Collapse a message to one line.
pub fn one_line(msg: &str) -> String {
    msg.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn named(names: &[String], values: &[f64]) -> Value {
    Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(n, v)| (n.clone(), json!(v)))
            .collect(),
    )
}

/// A session name: 1–64 of `A-Z a-z 0-9 _ -`.
pub fn valid_session_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

impl Teaching {
    /// Teaching `vision4g`, every session starting from `start`, with the examples of `set` (an
    /// empty set when `None`; a set of another robot is an error).
    pub fn new(start: StartMotion, set: Option<ExampleSet>) -> Result<Self, TeachError> {
        let humanoid = Humanoid::vision4g()?;
        let names: Vec<String> = humanoid
            .robot
            .dof_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let set = match set {
            Some(s) => {
                s.validate()?;
                s.check_matches(&humanoid.robot.name, &humanoid.sensor_names(), &names)?;
                s
            }
            None => ExampleSet::empty(&humanoid.robot.name, humanoid.sensor_names(), names.clone()),
        };
        Ok(Self {
            humanoid,
            names,
            start,
            start_set: set.clone(),
            set,
            sessions: BTreeMap::new(),
            opened: 0,
        })
    }

    /// The motion every session starts from.
    pub fn start(&self) -> StartMotion {
        self.start
    }

    /// The example set as it now is.
    pub fn examples(&self) -> &ExampleSet {
        &self.set
    }

    /// The example set's file text (what `--examples` holds).
    pub fn examples_json(&self) -> String {
        self.set.to_json()
    }

    /// The log's first line: the start motion and the examples every session started from.
    pub fn start_line(&self) -> String {
        serde_json::to_string(&LogLine::Start {
            motion: self.start,
            examples: self.start_set.clone(),
        })
        .expect("a log line is plain data")
    }

    /// Names of the sessions that exist.
    pub fn session_names(&self) -> Vec<String> {
        self.sessions.keys().cloned().collect()
    }

    /// Open (or continue) a session. `requested` names one to continue or create; `None` makes a
    /// new one (`s1`, `s2`, … the first unused). Returns its name.
    pub fn open(&mut self, requested: Option<&str>) -> Result<String, String> {
        let name = match requested {
            Some(n) if !valid_session_name(n) => {
                return Err(format!(
                    "session name `{}` is not 1-64 letters, digits, `_` or `-`",
                    n.chars().take(80).collect::<String>()
                ));
            }
            Some(n) => n.to_string(),
            None => loop {
                self.opened += 1;
                let n = format!("s{}", self.opened);
                if !self.sessions.contains_key(&n) {
                    break n;
                }
            },
        };
        self.session_mut(&name)?;
        Ok(name)
    }

    fn start_motion(&self) -> Result<Motion, TeachError> {
        let refs: Vec<&str> = self.names.iter().map(String::as_str).collect();
        match self.start {
            StartMotion::Still => Motion::hold(&vec![0.0; self.names.len()], &[0.0, 2.0]),
            StartMotion::Walk => targets::walk(&refs),
            StartMotion::Kick => targets::kick(&refs),
        }
    }

    fn session_mut(&mut self, name: &str) -> Result<&mut Session, String> {
        if !self.sessions.contains_key(name) {
            if self.sessions.len() >= MAX_SESSIONS {
                return Err(format!(
                    "{MAX_SESSIONS} sessions exist already; continue one of them"
                ));
            }
            let interp = self
                .set
                .interpreter(InterpreterConfig::default())
                .map_err(err)?;
            let motion = self.start_motion().map_err(err)?;
            let session = Session::new(self.humanoid.clone(), motion, interp, self.start.name())
                .map_err(err)?;
            self.sessions.insert(name.to_string(), session);
        }
        Ok(self.sessions.get_mut(name).expect("inserted above"))
    }

    /// Answer one message of session `session`: JSON text of a [`Command`]. Bad input (not JSON,
    /// an unknown field, sensor or joint, a negative or non-finite value, a correction without a
    /// touch, a message over [`MAX_MESSAGE_BYTES`]) is one `{"error": …}` answer, and nothing
    /// changes. Never panics on any input.
    pub fn handle(&mut self, session: &str, text: &str) -> Reply {
        if text.len() > MAX_MESSAGE_BYTES {
            return Reply::error(format!(
                "message of {} bytes is larger than {MAX_MESSAGE_BYTES}",
                text.len()
            ));
        }
        match serde_json::from_str::<Command>(text) {
            Ok(cmd) => self.command(session, cmd),
            Err(e) => Reply::error(format!("not a valid message: {}", one_line(&e.to_string()))),
        }
    }

    /// Answer one parsed command of session `session`.
    pub fn command(&mut self, session: &str, cmd: Command) -> Reply {
        let log = cmd.changes_state().then(|| {
            serde_json::to_string(&LogLine::Step {
                session: session.to_string(),
                command: cmd.clone(),
            })
            .expect("a log line is plain data")
        });
        let before = self.set.examples.len();
        match self.apply(session, cmd) {
            Ok(answers) => Reply {
                answers,
                log,
                examples_changed: self.set.examples.len() != before,
            },
            Err(msg) => Reply::error(msg),
        }
    }

    fn apply(&mut self, name: &str, cmd: Command) -> Result<Vec<Value>, String> {
        match cmd {
            Command::Touch(t) => self.touch(name, t),
            Command::Correct(c) => self.correct(name, c),
            Command::Accept(_) => {
                let time_s = self.session_mut(name)?.accept().map_err(err)?;
                Ok(vec![json!({"accepted": {"time_s": time_s}})])
            }
            Command::Motion(_) => Ok(vec![self.motion_json(name)?]),
            Command::Context(t) => Ok(vec![self.context(name, t.time_s)?]),
            Command::Pose(p) => Ok(vec![self.pose(name, p)?]),
            Command::State(_) => Ok(vec![
                self.robot_json(),
                self.state_json(name)?,
                self.motion_json(name)?,
            ]),
        }
    }

    fn touch(&mut self, name: &str, t: TouchCmd) -> Result<Vec<Value>, String> {
        if !t.time_s.is_finite() {
            return Err(format!("touch time {} s is not finite", t.time_s));
        }
        if let Some((face, ms)) = t
            .push_ms
            .iter()
            .find(|(_, ms)| !(ms.is_finite() && **ms >= 0.0))
        {
            return Err(format!(
                "push time of `{face}` is {ms} ms (must be finite and ≥ 0)"
            ));
        }
        let names = self.names.clone();
        let s = self.session_mut(name)?;
        let before = s.motion().posture_at(t.time_s);
        let pushes: Vec<(String, f64)> = t.push_ms.into_iter().collect();
        let g = s.touch_named(t.time_s, &pushes).map_err(err)?;
        Ok(vec![
            json!({"guess": {
                "time_s": g.time_s,
                "push_ms": Value::Object(pushes.iter().map(|(k, v)| (k.clone(), json!(v))).collect()),
                "before_rad": named(&names, &before),
                "modification_rad": named(&names, &g.modification_rad),
                "posture_rad": named(&names, &g.posture_rad),
                "considered": g.considered,
            }}),
            self.motion_json(name)?,
        ])
    }

    fn correct(&mut self, name: &str, c: CorrectCmd) -> Result<Vec<Value>, String> {
        let joints: Vec<(String, f64)> = c.joints_rad.into_iter().collect();
        let example: Example = self
            .session_mut(name)?
            .correct_named(&joints)
            .map_err(err)?;
        for (other, s) in self.sessions.iter_mut() {
            if other != name {
                s.learn(example.clone()).map_err(err)?;
            }
        }
        self.set.examples.push(example);
        Ok(vec![
            json!({"learned": {"examples": self.set.examples.len()}}),
            self.motion_json(name)?,
        ])
    }

    fn context(&mut self, name: &str, time_s: f64) -> Result<Value, String> {
        let c = self.session_mut(name)?.context_at(time_s).map_err(err)?;
        Ok(json!({"context": {
            "time_s": time_s,
            "joints_rad": named(&self.names, &c.joints_rad),
            "orientation_rad": c.orientation_rad.as_slice(),
            "cog_velocity_m_s": c.cog_velocity_m_s.as_slice(),
        }}))
    }

    fn pose(&mut self, name: &str, p: PoseCmd) -> Result<Value, String> {
        let time_s = p.time_s.unwrap_or(0.0);
        if !time_s.is_finite() {
            return Err(format!("pose time {time_s} s is not finite"));
        }
        let mut q = self.session_mut(name)?.motion().posture_at(time_s);
        for (joint, v) in p.joints_rad.unwrap_or_default() {
            let d = self
                .names
                .iter()
                .position(|n| *n == joint)
                .ok_or_else(|| format!("pose of joint `{joint}` that does not exist"))?;
            if !v.is_finite() {
                return Err(format!("pose of joint `{joint}`: angle {v} is not finite"));
            }
            q[d] = v;
        }
        self.humanoid.robot.clamp_to_limits(&mut q);
        let st = self
            .humanoid
            .place(&q, Placement::SupportFoot)
            .map_err(|e| one_line(&e.to_string()))?;
        let links: Vec<Value> = st
            .link_poses
            .iter()
            .map(|iso| {
                let r = iso.rotation.coords;
                json!({"p": iso.translation.vector.as_slice(), "q": [r.x, r.y, r.z, r.w]})
            })
            .collect();
        Ok(json!({"pose": {
            "time_s": p.time_s,
            "joints_rad": named(&self.names, &q),
            "links": links,
            "cog_m": st.cog_m.coords.as_slice(),
            "class": format!("{:?}", st.class).to_lowercase(),
        }}))
    }

    /// `{"robot": {name, links: [{name, boxes: [{p, q, half}]}], sensors, joints: [{name,
    /// lower_rad, upper_rad}]}}`: what a page draws; box poses are in their link's frame.
    pub fn robot_json(&self) -> Value {
        let r = &self.humanoid.robot;
        let links: Vec<Value> = r
            .links
            .iter()
            .map(|l| {
                let boxes: Vec<Value> = l
                    .collision
                    .iter()
                    .filter_map(|g| match g.shape {
                        Shape::Box { half_extents_m: h } => {
                            let q = g.origin.rotation.coords;
                            Some(json!({
                                "p": g.origin.translation.vector.as_slice(),
                                "q": [q.x, q.y, q.z, q.w],
                                "half": h.as_slice(),
                            }))
                        }
                        _ => None,
                    })
                    .collect();
                json!({"name": l.name, "boxes": boxes})
            })
            .collect();
        let joints: Vec<Value> = (0..r.dof())
            .map(|d| {
                let l = r.limits(d);
                json!({"name": self.names[d], "lower_rad": l.lower_rad, "upper_rad": l.upper_rad})
            })
            .collect();
        json!({"robot": {
            "name": r.name,
            "links": links,
            "sensors": self.humanoid.sensor_names(),
            "joints": joints,
        }})
    }

    fn state_json(&mut self, name: &str) -> Result<Value, String> {
        let examples = self.set.examples.len();
        let s = self.session_mut(name)?;
        let (start_s, end_s) = (s.motion().start_s(), s.motion().end_s());
        Ok(json!({"state": {
            "session": name,
            "touches": s.touches(),
            "corrections": s.corrections(),
            "examples": examples,
            "start_s": start_s,
            "end_s": end_s,
        }}))
    }

    /// `{"motion": {"keyframes": [{time_s, joints_rad: {name: rad}}, …]}}` of a session.
    pub fn motion_json(&mut self, name: &str) -> Result<Value, String> {
        let names = self.names.clone();
        let m = self.session_mut(name)?.motion();
        let frames: Vec<Value> = m
            .keyframes()
            .iter()
            .map(|k| json!({"time_s": k.time_s, "joints_rad": named(&names, &k.joints_rad)}))
            .collect();
        Ok(json!({ "motion": { "keyframes": frames } }))
    }

    /// `{"done": {touches, corrections, examples}}` of a session (all sessions' touches and
    /// corrections when `None`).
    pub fn summary(&self, name: Option<&str>) -> Value {
        let (touches, corrections) = self
            .sessions
            .iter()
            .filter(|(n, _)| name.is_none_or(|want| want == n.as_str()))
            .fold((0, 0), |(t, c), (_, s)| {
                (t + s.touches(), c + s.corrections())
            });
        json!({"done": {
            "touches": touches,
            "corrections": corrections,
            "examples": self.set.examples.len(),
        }})
    }

    /// Rebuild the teaching a log describes: its start line, then every step in order. A last
    /// line without its newline (a write cut short) is left out and reported in the second value;
    /// any other bad line is an error naming its line number.
    pub fn replay(log: &str) -> Result<(Self, Option<usize>), String> {
        let mut lines = log.split_inclusive('\n').enumerate().peekable();
        let mut torn = None;
        let mut teaching: Option<Teaching> = None;
        while let Some((i, raw)) = lines.next() {
            let lineno = i + 1;
            let complete = raw.ends_with('\n');
            let text = raw.trim_end_matches(['\n', '\r']);
            if text.trim().is_empty() {
                continue;
            }
            let parsed = serde_json::from_str::<LogLine>(text);
            let line = match parsed {
                Ok(l) => l,
                Err(_) if !complete && lines.peek().is_none() => {
                    torn = Some(lineno);
                    break;
                }
                Err(e) => return Err(format!("line {lineno}: {}", one_line(&e.to_string()))),
            };
            match (line, teaching.as_mut()) {
                (LogLine::Start { motion, examples }, None) => {
                    teaching = Some(
                        Teaching::new(motion, Some(examples))
                            .map_err(|e| format!("line {lineno}: {}", err(e)))?,
                    );
                }
                (LogLine::Start { .. }, Some(_)) => {
                    return Err(format!("line {lineno}: a second start line"));
                }
                (LogLine::Step { .. }, None) => {
                    return Err(format!("line {lineno}: a step before the start line"));
                }
                (LogLine::Step { session, command }, Some(t)) => {
                    if !valid_session_name(&session) {
                        return Err(format!("line {lineno}: bad session name"));
                    }
                    let reply = t.command(&session, command);
                    if let Some(e) = reply.error_text() {
                        return Err(format!("line {lineno}: session {session}: {e}"));
                    }
                }
            }
        }
        let t = teaching.ok_or_else(|| "the log has no start line".to_string())?;
        Ok((t, torn))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn teaching() -> Teaching {
        Teaching::new(StartMotion::Still, None).unwrap()
    }

    fn one(t: &mut Teaching, s: &str, text: &str) -> Reply {
        t.handle(s, text)
    }

    const TOUCH: &str = r#"{"touch": {"time_s": 1.0, "push_ms": {"r_shin/back": 300}}}"#;
    const CORRECT: &str = r#"{"correct": {"joints_rad": {"r_knee": 0.5}}}"#;

    #[test]
    fn a_correction_is_learned_logged_and_shared_but_pending_touches_are_not() {
        let mut t = teaching();
        let a = t.open(None).unwrap();
        let b = t.open(None).unwrap();
        assert_ne!(a, b);
        let r = one(&mut t, &a, TOUCH);
        assert!(r.error_text().is_none(), "{r:?}");
        assert!(r.log.is_some() && !r.examples_changed);
        // b has no touch of its own: a's pending touch is not b's to correct.
        let r = one(&mut t, &b, CORRECT);
        assert_eq!(r.error_text(), Some("no touch to correct"));
        assert!(r.log.is_none());
        let r = one(&mut t, &a, CORRECT);
        assert!(r.examples_changed && r.log.is_some(), "{r:?}");
        assert_eq!(t.examples().examples.len(), 1);
        // b now knows the example: the same touch in b guesses the corrected knee.
        let r = one(&mut t, &b, TOUCH);
        let knee = r.answers[0]["guess"]["modification_rad"]["r_knee"]
            .as_f64()
            .unwrap();
        assert!((knee - 0.5).abs() < 1e-9, "{knee}");
        // ...and b's motion is its own: a's keyframe is not in it.
        let m = |t: &mut Teaching, s: &str| t.motion_json(s).unwrap();
        assert_ne!(m(&mut t, &a), teaching().motion_json("x").unwrap());
        let mut fresh = teaching();
        let c = fresh.open(None).unwrap();
        assert_eq!(m(&mut t, "new-one"), m(&mut fresh, &c));
    }

    #[test]
    fn accept_ends_the_touch_without_learning() {
        let mut t = teaching();
        let s = t.open(Some("p")).unwrap();
        assert_eq!(
            one(&mut t, &s, r#"{"accept": {}}"#).error_text(),
            Some("no touch to accept")
        );
        one(&mut t, &s, TOUCH);
        let r = one(&mut t, &s, r#"{"accept": {}}"#);
        assert_eq!(r.answers[0]["accepted"]["time_s"], 1.0);
        assert!(!r.examples_changed && r.log.is_some());
        assert_eq!(
            one(&mut t, &s, CORRECT).error_text(),
            Some("no touch to correct")
        );
    }

    #[test]
    fn bad_messages_are_one_error_and_change_nothing() {
        let mut t = teaching();
        let s = t.open(None).unwrap();
        for bad in [
            "not json",
            "{}",
            r#"{"touch": {"time_s": 0.4, "push_ms": {"nose/front": 200}}}"#,
            r#"{"touch": {"time_s": 0.4, "push_ms": {"r_shin/back": -5}}}"#,
            r#"{"touch": {"time_s": 0.4, "push_ms": {"r_shin/back": NaN}}}"#,
            r#"{"touch": {"time_s": 0.4, "push_ms": {"r_shin/back": null}}}"#,
            r#"{"touch": {"time_s": 0.4, "push_ms": {}}}"#,
            r#"{"pose": {"joints_rad": {"tail": 1}}}"#,
            r#"{"jump": {}}"#,
        ] {
            let r = one(&mut t, &s, bad);
            assert_eq!(r.answers.len(), 1, "{bad}: {r:?}");
            let e = r.error_text().unwrap_or_else(|| panic!("{bad}: {r:?}"));
            assert!(!e.contains('\n'), "{e}");
            assert!(r.log.is_none() && !r.examples_changed, "{bad}");
        }
        assert_eq!(t.summary(None)["done"]["touches"], 0);
        assert!(t.open(Some("../etc")).is_err());
        assert!(t.open(Some("")).is_err());
    }

    #[test]
    fn the_log_replays_to_the_same_examples_and_motions() {
        let mut t = teaching();
        let mut log = vec![t.start_line()];
        let (a, b) = (t.open(None).unwrap(), t.open(Some("bob")).unwrap());
        for (s, msg) in [
            (&a, TOUCH),
            (
                &b,
                r#"{"touch": {"time_s": 0.5, "push_ms": {"l_forearm/front": 120, "l_upper_arm/front": 80.5}}}"#,
            ),
            (&a, CORRECT),
            (&b, r#"{"correct": {"joints_rad": {"l_elbow": -0.25}}}"#),
            (
                &a,
                r#"{"touch": {"time_s": 1.5, "push_ms": {"r_shin/back": 150}}}"#,
            ),
            (&a, r#"{"accept": {}}"#),
            (&b, "garbage"),
        ] {
            if let Some(l) = t.handle(s, msg).log {
                log.push(l);
            }
        }
        let text = log.join("\n") + "\n";
        let (r, torn) = Teaching::replay(&text).unwrap();
        assert_eq!(torn, None);
        assert_eq!(r.examples_json(), t.examples_json());
        assert_eq!(t.examples().examples.len(), 2);
        let mut r = r;
        assert_eq!(r.motion_json(&a).unwrap(), t.motion_json(&a).unwrap());
        assert_eq!(r.motion_json(&b).unwrap(), t.motion_json(&b).unwrap());
        // A torn last line is left out and reported; a bad middle line is an error.
        let cut = &text[..text.len() - 10];
        let (_, torn) = Teaching::replay(cut).unwrap();
        assert_eq!(torn, Some(log.len()));
        let broken = text.replacen("{\"step\"", "{\"stp\"", 1);
        assert!(
            Teaching::replay(&broken)
                .unwrap_err()
                .starts_with("line 2:")
        );
    }

    proptest::proptest! {
        #[test]
        fn any_text_never_panics(text in ".{0,200}", bytes in proptest::collection::vec(0u8..128, 0..100)) {
            let mut t = teaching();
            let s = t.open(None).unwrap();
            let r = t.handle(&s, &text);
            proptest::prop_assert!(!r.answers.is_empty());
            let ascii = String::from_utf8(bytes).unwrap();
            let r = t.handle(&s, &ascii);
            proptest::prop_assert!(!r.answers.is_empty());
        }
    }
}
