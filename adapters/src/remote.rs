//! The robot/world line over zenoh: a controller in one process, the world in another.
//!
//! The world side (`hexskin run FILE --serve-robot --listen EP`) answers queries on
//! `hexskin/<robot>/robot/<verb>` with an [`engine::link::EngineWorld`] (or the live runtime's `LiveLink`) of the scenario; the robot side
//! ([`ZenohLink`], e.g. `hexskin grasp --object NAME --world EP`) is a [`RobotLink`] whose every
//! call is one query. A query is a request and its reply the answer, so the two sides run in
//! lockstep by construction: the world runs a tick only when its command has arrived, and the
//! controller computes the next command only from the input of the last one. Same seed, same
//! scenario ⇒ the same outcome as in one process.
//!
//! | verb | payload (query) | reply |
//! |---|---|---|
//! | `start` | [`Stage`] | [`RobotInfo`] |
//! | `exchange` | [`RobotCommand`] | [`RobotInput`] |
//! | `publish` | [`RobotOutput`] | `"ok"` |
//! | `end` | nothing | the server's counts (JSON) |
//!
//! Payloads are JSON or bincode (`--encoding`), declared as the query's zenoh encoding; the reply
//! uses the query's. A payload that does not decode is answered with an error reply and counted
//! (`garbage`), never applied; bytes from the network never panic the server. Each input is also
//! put on `hexskin/<robot>/robot/input` for watchers.
//!
//! Pacing: by default ([`Pacing::Lockstep`]) the world runs one tick per command. Paced to the
//! wall clock ([`Pacing::Realtime`], `--realtime`) it runs one tick per control period whether
//! or not a command came: a late controller's last command is held for the tick (counted as
//! `late`), and its next `exchange` is answered at the next tick boundary with everything sensed
//! since its last answer ([`RobotInput::absorb`]). The world numbers the ticks then; the
//! controller's tick numbers are not checked. Realtime runs are not reproducible.
//!
//! Handshake: the robot side repeats `start` until a world answers (or its timeout passes, a
//! clear error), so either side may start first; the world side waits for its first query up to
//! its timeout, and for each next one up to the same timeout (a controller that stops answering
//! ends the run with an error; the recording up to then is kept).

use std::time::{Duration, Instant};

use robot::link::check_command;
use robot::{LinkError, RobotCommand, RobotInfo, RobotInput, RobotLink, RobotOutput, Stage};
use serde::Serialize;
use serde::de::DeserializeOwned;
use zenoh::Wait;

use crate::bus::{self, Encoding};
use engine::link::ServedWorld;
use files::CliError;

/// The keys of the robot/world line of one robot.
#[derive(Debug, Clone)]
pub struct RobotKeys {
    prefix: String,
}

impl RobotKeys {
    pub fn new(robot: &str) -> Result<Self, CliError> {
        let name = bus::sanitize_segment(robot);
        bus::validate_segment("robot", &name)?;
        Ok(Self {
            prefix: format!("hexskin/{name}/robot"),
        })
    }

    pub fn verb(&self, verb: &str) -> String {
        format!("{}/{verb}", self.prefix)
    }

    /// Every verb (the server's queryable).
    pub fn all(&self) -> String {
        format!("{}/*", self.prefix)
    }

    pub fn input(&self) -> String {
        self.verb("input")
    }
}

/// What the world side counted.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ServeReport {
    pub starts: u64,
    pub commands: u64,
    pub outputs: u64,
    /// Queries whose payload did not decode, or named no verb (answered with an error).
    pub garbage: u64,
    /// Commands refused (wrong tick or length, not finite), answered with an error.
    pub refused: u64,
    /// `end` (the controller said so).
    pub ended: bool,
    /// Realtime: ticks the world ran without a new command (the last one held).
    pub late: u64,
    /// Realtime: ticks that began more than a control period after their time (the simulation
    /// slower than the wall clock); the pace restarts from then.
    pub overruns: u64,
}

/// How a served world keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// One tick per command: the world waits for its controller (reproducible).
    Lockstep,
    /// One tick per control period of the wall clock (see the module doc).
    Realtime,
}

fn query_encoding(q: &zenoh::query::Query) -> Encoding {
    q.encoding()
        .and_then(Encoding::from_zenoh)
        .unwrap_or(Encoding::Json)
}

fn decode_query<T: DeserializeOwned>(q: &zenoh::query::Query, enc: Encoding) -> Result<T, String> {
    let bytes = q
        .payload()
        .map(|p| p.to_bytes().to_vec())
        .unwrap_or_default();
    bus::decode(&bytes, enc).map_err(|e| e.msg)
}

fn reply<T: Serialize>(q: &zenoh::query::Query, enc: Encoding, value: &T) -> Result<(), CliError> {
    let bytes = bus::encode(value, enc)?;
    q.reply(q.key_expr().clone(), bytes)
        .encoding(enc.to_zenoh())
        .express(true)
        .wait()
        .map_err(|e| CliError::runtime(format!("zenoh reply failed: {e}")))
}

fn reply_err(q: &zenoh::query::Query, msg: &str) -> Result<(), CliError> {
    q.reply_err(msg.to_string())
        .wait()
        .map_err(|e| CliError::runtime(format!("zenoh reply failed: {e}")))
}

/// Serve `world` to one controller until it says `end`. `timeout`: how long to wait for each
/// query (the first included).
pub fn serve(
    world: &mut dyn ServedWorld,
    session: &zenoh::Session,
    keys: &RobotKeys,
    timeout: Duration,
    pacing: Pacing,
) -> Result<ServeReport, CliError> {
    if pacing == Pacing::Realtime {
        return serve_realtime(world, session, keys, timeout);
    }
    let all = keys.all();
    let (queryable, publisher) = declare(session, keys)?;
    let mut r = ServeReport::default();
    let mut waited = Instant::now();
    loop {
        files::interrupt::check(0.0)?;
        let q = match queryable.recv_timeout(timeout.min(Duration::from_millis(200))) {
            Ok(Some(q)) => q,
            Ok(None) if waited.elapsed() < timeout => continue,
            Ok(None) => {
                return Err(CliError::runtime(format!(
                    "no controller request on {all} within {:.1} s (after {} commands)",
                    timeout.as_secs_f64(),
                    r.commands
                )));
            }
            Err(e) => return Err(CliError::runtime(format!("zenoh queryable {all}: {e}"))),
        };
        let verb = q
            .key_expr()
            .as_str()
            .rsplit('/')
            .next()
            .unwrap_or("")
            .to_string();
        waited = Instant::now();
        tracing::debug!(target: "hexskin::serve", "{verb}, {} commands so far", r.commands);
        if handle(world, &q, &verb, &mut r, &publisher)? {
            return Ok(r);
        }
    }
}

/// Answer one query; `true` when the controller said `end`. A payload that does not decode is
/// garbage (answered with an error, counted); an engine failure is answered and ends the serve.
fn handle(
    world: &mut dyn ServedWorld,
    q: &zenoh::query::Query,
    verb: &str,
    r: &mut ServeReport,
    inputs: &zenoh::pubsub::Publisher<'_>,
) -> Result<bool, CliError> {
    let enc = query_encoding(q);
    // the engine's own error (with its exit code) once the controller has been told
    let fail = |world: &mut dyn ServedWorld, e: LinkError| -> CliError {
        let _ = reply_err(q, &e.to_string());
        world
            .take_error()
            .unwrap_or(CliError::runtime(e.to_string()))
    };
    let garbage = |r: &mut ServeReport, e: String| -> Result<bool, CliError> {
        r.garbage += 1;
        reply_err(q, &format!("{verb}: {e}"))?;
        Ok(false)
    };
    match verb {
        "start" => match decode_query::<Stage>(q, enc) {
            Ok(stage) => {
                let info = world.start(stage).map_err(|e| fail(world, e))?;
                r.starts += 1;
                reply(q, enc, &info)?;
            }
            Err(e) => return garbage(r, e),
        },
        "exchange" => match decode_query::<RobotCommand>(q, enc) {
            Ok(cmd) => match world.exchange(&cmd) {
                Ok(input) => {
                    r.commands += 1;
                    let bytes = bus::encode(&input, enc)?;
                    let _ = inputs.put(bytes.clone()).encoding(enc.to_zenoh()).wait();
                    reply(q, enc, &input)?;
                }
                Err(LinkError::BadCommand(m)) => {
                    r.refused += 1;
                    reply_err(q, &format!("bad command: {m}"))?;
                }
                Err(e) => return Err(fail(world, e)),
            },
            Err(e) => return garbage(r, e),
        },
        "publish" => match decode_query::<RobotOutput>(q, enc) {
            Ok(o) => {
                world.publish(&o).map_err(|e| fail(world, e))?;
                r.outputs += 1;
                reply(q, enc, &"ok")?;
            }
            Err(e) => return garbage(r, e),
        },
        "end" => {
            r.ended = true;
            reply(q, Encoding::Json, &*r)?;
            return Ok(true);
        }
        other => {
            return garbage(
                r,
                format!("unknown verb {other:?} (start, exchange, publish, end)"),
            );
        }
    }
    Ok(false)
}

/// Connect the robot side to a world served at `endpoint` (loopback only): a zenoh peer that
/// connects and does not listen. `timeout_s` bounds the handshake and every reply.
pub fn connect(
    endpoint: &str,
    robot: &str,
    encoding: Encoding,
    timeout_s: f64,
) -> Result<ZenohLink, CliError> {
    if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 3600.0) {
        return Err(CliError::input(format!(
            "--world-timeout: seconds in (0, 3600], got {timeout_s}"
        )));
    }
    let opts = bus::ZenohOptions {
        listen: vec![],
        connect: vec![endpoint.to_string()],
        config_file: None,
        default_listen: false,
        default_connect: false,
        peer_wait: Duration::ZERO,
    };
    let session = bus::open_session(&opts)?;
    let t = Duration::from_secs_f64(timeout_s);
    Ok(ZenohLink::new(
        session,
        RobotKeys::new(robot)?,
        encoding,
        t,
        t,
    ))
}

/// The robot side of the line over zenoh.
pub struct ZenohLink {
    session: zenoh::Session,
    keys: RobotKeys,
    encoding: Encoding,
    /// How long `start` keeps trying to reach a world (the handshake).
    connect_timeout: Duration,
    /// How long one exchange waits for its reply.
    reply_timeout: Duration,
}

impl ZenohLink {
    pub fn new(
        session: zenoh::Session,
        keys: RobotKeys,
        encoding: Encoding,
        connect_timeout: Duration,
        reply_timeout: Duration,
    ) -> Self {
        Self {
            session,
            keys,
            encoding,
            connect_timeout,
            reply_timeout,
        }
    }

    /// One query; `Ok(None)` when no reply came within `timeout`.
    fn ask<T: Serialize, R: DeserializeOwned>(
        &self,
        verb: &str,
        value: Option<&T>,
        timeout: Duration,
    ) -> Result<Option<R>, LinkError> {
        let key = self.keys.verb(verb);
        // no consolidation: the one reply is handed over as it arrives, not at the query's end;
        // express: sent at once, not batched (a round trip per tick is the whole protocol)
        let mut get = self
            .session
            .get(key.clone())
            .timeout(timeout)
            .consolidation(zenoh::query::ConsolidationMode::None)
            .express(true);
        if let Some(v) = value {
            let bytes = bus::encode(v, self.encoding).map_err(|e| LinkError::World(e.msg))?;
            get = get.payload(bytes).encoding(self.encoding.to_zenoh());
        }
        let replies = get
            .wait()
            .map_err(|e| LinkError::World(format!("zenoh query {key}: {e}")))?;
        match replies.recv() {
            Ok(reply) => match reply.result() {
                Ok(sample) => {
                    let enc = Encoding::from_zenoh(sample.encoding()).unwrap_or(self.encoding);
                    let bytes = sample.payload().to_bytes();
                    bus::decode(&bytes, enc)
                        .map(Some)
                        .map_err(|e| LinkError::World(format!("reply on {key}: {}", e.msg)))
                }
                Err(e) => {
                    let msg = String::from_utf8_lossy(&e.payload().to_bytes()).to_string();
                    Err(if let Some(m) = msg.strip_prefix("bad command: ") {
                        LinkError::BadCommand(m.to_string())
                    } else {
                        LinkError::World(format!("the world answered {key} with: {msg}"))
                    })
                }
            },
            // the reply channel closes without a reply at the timeout
            Err(_) => Ok(None),
        }
    }

    /// Tell the world the controller is done; its counts back.
    pub fn end(&mut self) -> Result<serde_json::Value, LinkError> {
        self.ask::<(), serde_json::Value>("end", None, self.reply_timeout)?
            .ok_or_else(|| LinkError::World("the world did not answer `end`".into()))
    }
}

impl RobotLink for ZenohLink {
    fn start(&mut self, stage: Stage) -> Result<RobotInfo, LinkError> {
        let deadline = Instant::now() + self.connect_timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let wait = left
                .min(Duration::from_millis(500))
                .max(Duration::from_millis(50));
            if let Some(info) = self.ask("start", Some(&stage), wait)? {
                return Ok(info);
            }
            if Instant::now() >= deadline {
                return Err(LinkError::World(format!(
                    "no world answered on {} within {:.1} s",
                    self.keys.verb("start"),
                    self.connect_timeout.as_secs_f64()
                )));
            }
        }
    }

    fn exchange(&mut self, cmd: &RobotCommand) -> Result<RobotInput, LinkError> {
        self.ask("exchange", Some(cmd), self.reply_timeout)?
            .ok_or_else(|| {
                LinkError::World(format!(
                    "the world did not answer tick {} within {:.1} s",
                    cmd.tick,
                    self.reply_timeout.as_secs_f64()
                ))
            })
    }

    fn publish(&mut self, output: &RobotOutput) -> Result<(), LinkError> {
        let answer: Option<String> = self.ask("publish", Some(output), self.reply_timeout)?;
        answer.map(|_| ()).ok_or_else(|| {
            LinkError::World(format!(
                "the world did not answer a publish within {:.1} s",
                self.reply_timeout.as_secs_f64()
            ))
        })
    }
}

/// The clock of a served world paced to the wall clock, for one stage.
struct Paced {
    info: Option<RobotInfo>,
    period: Duration,
    /// When the next tick is due; `None` until the stage's first command.
    next: Option<Instant>,
    /// The command the world runs (the latest received), its tick restamped.
    held: Option<RobotCommand>,
    /// A command came since the last tick.
    fresh: bool,
    world_tick: u64,
    /// The controller's `exchange` waiting for the next tick, with its encoding.
    waiting: Option<(zenoh::query::Query, Encoding)>,
    /// Everything sensed since the controller's last answer.
    sensed: Option<RobotInput>,
}

impl Paced {
    fn new(info: RobotInfo) -> Self {
        Self {
            period: Duration::from_nanos(info.tick_ns.max(1)),
            info: Some(info),
            next: None,
            held: None,
            fresh: false,
            world_tick: 0,
            waiting: None,
            sensed: None,
        }
    }
}

type Queries = zenoh::query::Queryable<zenoh::handlers::FifoChannelHandler<zenoh::query::Query>>;

/// The server's queryable on every verb and its publisher of the inputs.
fn declare(
    session: &zenoh::Session,
    keys: &RobotKeys,
) -> Result<(Queries, zenoh::pubsub::Publisher<'static>), CliError> {
    let all = keys.all();
    let queryable = session
        .declare_queryable(all.clone())
        .wait()
        .map_err(|e| CliError::runtime(format!("cannot serve {all}: {e}")))?;
    let input_key = keys.input();
    let publisher = session
        .declare_publisher(input_key.clone())
        .wait()
        .map_err(|e| CliError::runtime(format!("cannot publish on {input_key}: {e}")))?;
    Ok((queryable, publisher))
}

/// [`serve`] paced to the wall clock ([`Pacing::Realtime`]).
fn serve_realtime(
    world: &mut dyn ServedWorld,
    session: &zenoh::Session,
    keys: &RobotKeys,
    timeout: Duration,
) -> Result<ServeReport, CliError> {
    let (queryable, publisher) = declare(session, keys)?;
    let all = keys.all();
    let mut r = ServeReport::default();
    let mut paced: Option<Paced> = None;
    let mut last_query = Instant::now();
    loop {
        files::interrupt::check(0.0)?;
        let due = paced.as_ref().and_then(|p| p.next);
        let wait = due
            .map(|d| d.saturating_duration_since(Instant::now()))
            .unwrap_or(timeout)
            .min(timeout)
            .min(Duration::from_millis(200));
        let q = queryable
            .recv_timeout(wait)
            .map_err(|e| CliError::runtime(format!("zenoh queryable {all}: {e}")))?;
        if let Some(q) = q {
            last_query = Instant::now();
            let verb = q
                .key_expr()
                .as_str()
                .rsplit('/')
                .next()
                .unwrap_or("")
                .to_string();
            match verb.as_str() {
                "start" => {
                    let enc = query_encoding(&q);
                    match decode_query::<Stage>(&q, enc) {
                        Ok(stage) => {
                            let info = world.start(stage).map_err(|e| {
                                world
                                    .take_error()
                                    .unwrap_or(CliError::runtime(e.to_string()))
                            })?;
                            r.starts += 1;
                            reply(&q, enc, &info)?;
                            paced = Some(Paced::new(info));
                        }
                        Err(e) => {
                            r.garbage += 1;
                            reply_err(&q, &format!("start: {e}"))?;
                        }
                    }
                }
                "exchange" => match paced.as_mut() {
                    Some(p) => take_command(world, p, q, &mut r, &publisher)?,
                    None => {
                        r.refused += 1;
                        reply_err(&q, "bad command: no stage started")?;
                    }
                },
                _ => {
                    if handle(world, &q, &verb, &mut r, &publisher)? {
                        return Ok(r);
                    }
                }
            }
        } else if due.is_none_or(|d| Instant::now() < d) && last_query.elapsed() >= timeout {
            return Err(CliError::runtime(format!(
                "no controller request on {all} within {:.1} s (after {} commands)",
                timeout.as_secs_f64(),
                r.commands
            )));
        }
        if let Some(p) = paced.as_mut()
            && p.next.is_some_and(|d| Instant::now() >= d)
        {
            if last_query.elapsed() >= timeout {
                return Err(CliError::runtime(format!(
                    "the controller fell silent on {all} for {:.1} s (after {} commands)",
                    timeout.as_secs_f64(),
                    r.commands
                )));
            }
            paced_tick(world, p, &mut r, &publisher)?;
        }
    }
}

/// A command for a paced world: checked (length, finite; not its tick), held for the next tick;
/// the stage's first one starts the clock and is answered at once.
fn take_command(
    world: &mut dyn ServedWorld,
    p: &mut Paced,
    q: zenoh::query::Query,
    r: &mut ServeReport,
    inputs: &zenoh::pubsub::Publisher<'_>,
) -> Result<(), CliError> {
    let enc = query_encoding(&q);
    let cmd = match decode_query::<RobotCommand>(&q, enc) {
        Ok(c) => c,
        Err(e) => {
            r.garbage += 1;
            return reply_err(&q, &format!("exchange: {e}"));
        }
    };
    let info = p.info.as_ref().expect("set at start");
    if let Err(LinkError::BadCommand(m)) = check_command(info, cmd.tick, &cmd) {
        r.refused += 1;
        return reply_err(&q, &format!("bad command: {m}"));
    }
    r.commands += 1;
    p.held = Some(cmd);
    p.fresh = true;
    if let Some((old, _)) = p.waiting.take() {
        // a controller that did not wait for its answer: the newer command wins
        reply_err(&old, "superseded by a newer command before the tick")?;
    }
    p.waiting = Some((q, enc));
    if p.next.is_none() {
        paced_tick(world, p, r, inputs)?;
    }
    Ok(())
}

/// One tick of a paced world with the held command; answers a waiting controller with what was
/// sensed since its last answer.
fn paced_tick(
    world: &mut dyn ServedWorld,
    p: &mut Paced,
    r: &mut ServeReport,
    inputs: &zenoh::pubsub::Publisher<'_>,
) -> Result<(), CliError> {
    let Some(mut cmd) = p.held.clone() else {
        return Ok(());
    };
    if !std::mem::take(&mut p.fresh) {
        r.late += 1;
    }
    cmd.tick = p.world_tick;
    // an operator request is carried out once, with the tick it came with
    if let Some(h) = p.held.as_mut() {
        h.operator = None;
    }
    let input = world.exchange(&cmd).map_err(|e| {
        world
            .take_error()
            .unwrap_or(CliError::runtime(e.to_string()))
    })?;
    p.world_tick += 1;
    match p.sensed.as_mut() {
        Some(s) => s.absorb(input),
        None => p.sensed = Some(input),
    }
    let now = Instant::now();
    let next = p.next.map_or(now, |d| d) + p.period;
    p.next = Some(if now > next + p.period {
        r.overruns += 1;
        now + p.period
    } else {
        next
    });
    if let Some((q, enc)) = p.waiting.take() {
        let sensed = p.sensed.take().expect("this tick's input");
        let bytes = bus::encode(&sensed, enc)?;
        let _ = inputs.put(bytes).encoding(enc.to_zenoh()).wait();
        reply(&q, enc, &sensed)?;
    }
    Ok(())
}
