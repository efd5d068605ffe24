//! A skin larger than one process: shards over zenoh (`network::sim::shard` without I/O).
//!
//! The coordinator (`hexskin run FILE --shards N --listen EP`, or `hexskin topology FILE
//! --shards N`) keeps the host, the world and the controller; each shard (`hexskin shard
//! --scenario FILE --shard K/N --connect EP`) runs the K-th of N shares of the patches. Keys,
//! under `hexskin/<scenario>/shards`:
//!
//! | key | who | what |
//! |---|---|---|
//! | `coordinator` | coordinator | liveliness token: one coordinator per scenario name |
//! | `alive/<K>` | shard K | liveliness token: its loss ends the run at once |
//! | `up/<K>` | shard K → coordinator | [`Up`]: hello, stimulus requests, window replies, its final state |
//! | `down/<K>` | coordinator → shard K | [`Down`]: welcome or refusal, windows, stimuli, finish |
//!
//! Payloads are bincode 2 (standard config, at most [`MAX_MESSAGE`] bytes); a payload that does
//! not decode, or comes on a key that names no shard of the run, is dropped and counted
//! (`garbage`), never applied. Publications block rather than drop when zenoh's queues are
//! full, so that lockstep never loses a window.
//!
//! Handshake: a shard repeats `Hello` (its K, N and the run's hash: topology, network settings,
//! seed and N, [`run_hash`]) until the coordinator answers `Welcome` or `Refused` (wrong N, K out
//! of range, a different hash). The coordinator waits for all N, then runs.
//!
//! Several hosts: the coordinator listens on an endpoint every shard machine can reach (e.g.
//! `--listen tcp/0.0.0.0:7450` with `--zenoh-config`, since this build refuses non-loopback
//! endpoints without one), and each shard connects to it (`--connect tcp/<coordinator>:7450`);
//! zenoh routes the rest. Only the coordinator's port must be reachable; scouting stays off.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use cells::Stimulus;
use network::sim::shard::{ShardFinal, ShardLink, ShardLost, ShardSide, WindowDone, WindowMsg};
use network::stimulus::SharedStimulus;
use network::{NetworkConfig, Topology};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use zenoh::Wait;
use zenoh::sample::SampleKind;

use crate::bus::{self, ZenohOptions};
use files::CliError;

/// The largest message either side decodes (a shard's final state of 30,000 cells fits).
pub const MAX_MESSAGE: usize = 256 << 20;

/// Shard → coordinator.
#[derive(Debug, Serialize, Deserialize)]
pub enum Up {
    Hello {
        shard: u32,
        of: u32,
        hash: String,
    },
    Need {
        step: u64,
        cells: Vec<u32>,
    },
    Done(WindowDone),
    Final(Box<ShardFinal>),
    /// The shard cannot go on (a window it could not have been sent, say).
    Failed(String),
}

/// Coordinator → shard.
#[derive(Debug, Serialize, Deserialize)]
pub enum Down {
    Welcome,
    Refused(String),
    Window(WindowMsg),
    Stimuli {
        step: u64,
        values: Vec<Stimulus>,
    },
    Finish,
    /// The final state arrived: the shard may close its session (before this, its liveliness
    /// token could vanish ahead of a large final message still in flight).
    Bye,
}

fn encode<T: Serialize>(v: &T) -> Result<Vec<u8>, String> {
    bincode::serde::encode_to_vec(v, bincode::config::standard()).map_err(|e| e.to_string())
}

fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Option<T> {
    let cfg = bincode::config::standard().with_limit::<MAX_MESSAGE>();
    match bincode::serde::decode_from_slice(bytes, cfg) {
        Ok((v, n)) if n == bytes.len() => Some(v),
        _ => None,
    }
}

/// The keys of one scenario's shards.
#[derive(Debug, Clone)]
pub struct ShardKeys {
    prefix: String,
}

impl ShardKeys {
    pub fn new(scenario: &str) -> Result<Self, CliError> {
        let name = bus::sanitize_segment(scenario);
        bus::validate_segment("scenario", &name)?;
        Ok(Self {
            prefix: format!("hexskin/{name}/shards"),
        })
    }
    pub fn coordinator(&self) -> String {
        format!("{}/coordinator", self.prefix)
    }
    /// `k` counts from 1, as on the command line.
    pub fn alive(&self, k: usize) -> String {
        format!("{}/alive/{k}", self.prefix)
    }
    pub fn up(&self, k: usize) -> String {
        format!("{}/up/{k}", self.prefix)
    }
    pub fn down(&self, k: usize) -> String {
        format!("{}/down/{k}", self.prefix)
    }
    fn shard_of(&self, key: &str, what: &str, n: usize) -> Option<usize> {
        let rest = key.strip_prefix(&self.prefix)?.strip_prefix('/')?;
        let k: usize = rest.strip_prefix(what)?.strip_prefix('/')?.parse().ok()?;
        (1..=n).contains(&k).then_some(k)
    }
}

/// What identifies a run to its shards: the topology, the network settings (the streaming
/// duration aside: only the coordinator decides when to stop), the seed and the shard count.
pub fn run_hash(topo: &Topology, net: &NetworkConfig, seed: u64, shards: usize) -> String {
    let mut net = net.clone();
    net.stream.duration_s = 0.0;
    let mut h = Sha256::new();
    h.update(concat!("hexskin shards ", env!("CARGO_PKG_VERSION"), "\n"));
    h.update(serde_json::to_string(&net).unwrap_or_default());
    h.update(format!(
        "\n{seed} {shards}\n{:?}\n{:?}\n{:?}\n{:?}",
        topo.patch_names, topo.sites, topo.peers, topo.interfaces
    ));
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Counters of the shard traffic, for the report.
#[derive(Debug, Default)]
pub struct ShardStats {
    pub garbage: AtomicU64,
    pub refused: AtomicU64,
    pub windows_sent: AtomicU64,
    pub stimuli_sent: AtomicU64,
    pub bytes_down: AtomicU64,
    pub bytes_up: AtomicU64,
}

impl ShardStats {
    pub fn to_json(&self) -> serde_json::Value {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        serde_json::json!({
            "garbage": g(&self.garbage),
            "refused": g(&self.refused),
            "windows_sent": g(&self.windows_sent),
            "stimuli_sent": g(&self.stimuli_sent),
            "bytes_down": g(&self.bytes_down),
            "bytes_up": g(&self.bytes_up),
        })
    }
}

/// What a side's subscriptions hand its thread.
enum Incoming<T> {
    Msg(usize, T),
    /// The liveliness token of shard `k` (or, on a shard, of the coordinator) went away.
    Gone(usize),
}

/// Decode a subscription's samples into `tx`; garbage is counted, not passed on.
fn subscribe<T: serde::de::DeserializeOwned + Send + 'static>(
    session: &zenoh::Session,
    key: String,
    keys: ShardKeys,
    what: &'static str,
    n: usize,
    tx: Sender<Incoming<T>>,
    stats: Arc<ShardStats>,
) -> Result<zenoh::pubsub::Subscriber<()>, CliError> {
    session
        .declare_subscriber(key)
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            stats
                .bytes_up
                .fetch_add(bytes.len() as u64, Ordering::Relaxed);
            let k = keys.shard_of(sample.key_expr().as_str(), what, n);
            match (k, decode::<T>(&bytes)) {
                (Some(k), Some(m)) => {
                    let _ = tx.send(Incoming::Msg(k, m));
                }
                _ => {
                    stats.garbage.fetch_add(1, Ordering::Relaxed);
                }
            }
        })
        .wait()
        .map_err(|e| CliError::runtime(format!("zenoh subscriber: {e}")))
}

fn publisher(
    session: &zenoh::Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>, CliError> {
    session
        .declare_publisher(key)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .map_err(|e| CliError::runtime(format!("zenoh publisher: {e}")))
}

fn put(p: &zenoh::pubsub::Publisher<'static>, bytes: Vec<u8>) -> Result<(), String> {
    p.put(bytes).wait().map_err(|e| e.to_string())
}

/// Wait (up to `wait`) until the session has a peer, when it was told to connect to one.
fn wait_for_peer(session: &zenoh::Session, opts: &ZenohOptions) {
    if opts.connect.is_empty() {
        return;
    }
    let t0 = Instant::now();
    while bus::connected_peers(session) == 0 && t0.elapsed() < opts.peer_wait {
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The coordinator's side: a [`ShardLink`] over zenoh.
pub struct ZenohShards {
    _session: zenoh::Session,
    _token: zenoh::liveliness::LivelinessToken,
    _subs: (zenoh::pubsub::Subscriber<()>, zenoh::pubsub::Subscriber<()>),
    down: Vec<zenoh::pubsub::Publisher<'static>>,
    rx: Receiver<Incoming<Up>>,
    /// The cells of each shard's share (0-based), to check its stimulus requests.
    cells: Vec<std::ops::Range<u32>>,
    timeout: Duration,
    stats: Arc<ShardStats>,
}

impl ZenohShards {
    /// Open the coordinator's session, refuse to run beside another coordinator of the same
    /// keys, and wait up to `timeout` for all `n` shards of `hash` (`cells`: each one's share).
    pub fn open(
        opts: &ZenohOptions,
        keys: &ShardKeys,
        hash: &str,
        cells: Vec<std::ops::Range<u32>>,
        timeout: Duration,
    ) -> Result<Self, CliError> {
        let n = cells.len();
        let session = bus::open_session(opts)?;
        wait_for_peer(&session, opts);
        let others = session
            .liveliness()
            .get(keys.coordinator())
            .timeout(Duration::from_millis(300))
            .wait()
            .map_err(|e| CliError::runtime(format!("zenoh liveliness: {e}")))?;
        if others.recv().is_ok_and(|r| r.result().is_ok()) {
            return Err(CliError::input(format!(
                "another coordinator already serves {} on this zenoh network: stop it, or run \
                 under another scenario name",
                keys.coordinator()
            )));
        }
        let token = session
            .liveliness()
            .declare_token(keys.coordinator())
            .wait()
            .map_err(|e| CliError::runtime(format!("zenoh liveliness: {e}")))?;
        let stats = Arc::new(ShardStats::default());
        let (tx, rx) = channel();
        let up = subscribe(
            &session,
            format!("{}/up/*", keys.prefix),
            keys.clone(),
            "up",
            n,
            tx.clone(),
            stats.clone(),
        )?;
        let live_keys = keys.clone();
        let live = session
            .liveliness()
            .declare_subscriber(format!("{}/alive/*", keys.prefix))
            .callback(move |s| {
                if s.kind() == SampleKind::Delete
                    && let Some(k) = live_keys.shard_of(s.key_expr().as_str(), "alive", n)
                {
                    let _ = tx.send(Incoming::Gone(k));
                }
            })
            .wait()
            .map_err(|e| CliError::runtime(format!("zenoh liveliness: {e}")))?;
        let down = (1..=n)
            .map(|k| publisher(&session, keys.down(k)))
            .collect::<Result<_, _>>()?;
        let mut me = Self {
            _session: session,
            _token: token,
            _subs: (up, live),
            down,
            rx,
            cells,
            timeout,
            stats,
        };
        me.welcome(n, hash)?;
        Ok(me)
    }

    pub fn stats(&self) -> Arc<ShardStats> {
        self.stats.clone()
    }

    fn send_to(&self, k: usize, m: &Down) -> Result<(), ShardLost> {
        let lost = |why: String| ShardLost { shard: k, why };
        let bytes = encode(m).map_err(lost)?;
        self.stats
            .bytes_down
            .fetch_add(bytes.len() as u64, Ordering::Relaxed);
        put(&self.down[k], bytes).map_err(lost)
    }

    /// Wait for every shard's hello; refuse those of another run.
    fn welcome(&mut self, n: usize, hash: &str) -> Result<(), CliError> {
        let t0 = Instant::now();
        let mut joined = vec![false; n];
        while joined.iter().any(|j| !j) {
            let left = self.timeout.saturating_sub(t0.elapsed());
            let msg = match self.rx.recv_timeout(left) {
                Ok(m) => m,
                Err(_) => {
                    let missing: Vec<String> = (1..=n)
                        .filter(|&k| !joined[k - 1])
                        .map(|k| format!("{k}/{n}"))
                        .collect();
                    return Err(CliError::runtime(format!(
                        "waited {:.0} s for shards; missing {} (start them with `hexskin shard \
                         --scenario FILE --shard K/{n} --connect ENDPOINT`)",
                        self.timeout.as_secs_f64(),
                        missing.join(", ")
                    )));
                }
            };
            let Incoming::Msg(k, Up::Hello { shard, of, hash: h }) = msg else {
                continue;
            };
            let refusal = if of as usize != n || shard as usize != k {
                Some(format!(
                    "this run has {n} shards; shard {shard}/{of} on key up/{k} does not fit"
                ))
            } else if h != hash {
                Some(format!(
                    "its run differs (hash {} here, {} there): same scenario file, seed and \
                     shard count on both sides",
                    &hash[..12],
                    &h[..h.len().min(12)]
                ))
            } else {
                None
            };
            let reply = match refusal {
                Some(why) => {
                    self.stats.refused.fetch_add(1, Ordering::Relaxed);
                    Down::Refused(why)
                }
                None => {
                    joined[k - 1] = true;
                    Down::Welcome
                }
            };
            self.send_to(k - 1, &reply)
                .map_err(|e| CliError::runtime(format!("shard {k}/{n}: {}", e.why)))?;
        }
        Ok(())
    }

    /// The next message, or the shard that is lost because of its absence.
    fn next(&self, waiting_for: usize) -> Result<Incoming<Up>, ShardLost> {
        match self.rx.recv_timeout(self.timeout) {
            Ok(m) => Ok(m),
            Err(RecvTimeoutError::Timeout) => Err(ShardLost {
                shard: waiting_for,
                why: format!("no answer for {:.0} s", self.timeout.as_secs_f64()),
            }),
            Err(RecvTimeoutError::Disconnected) => Err(ShardLost {
                shard: waiting_for,
                why: "the coordinator's zenoh session closed".into(),
            }),
        }
    }

    fn answer_need(
        &self,
        k: usize,
        step: u64,
        cells: &[u32],
        src: &dyn SharedStimulus,
    ) -> Result<(), ShardLost> {
        let share = &self.cells[k];
        if cells.iter().any(|c| !share.contains(c)) {
            return Err(ShardLost {
                shard: k,
                why: "it asked for stimuli of cells that are not its own".into(),
            });
        }
        let values = cells.iter().map(|&c| src.stimulus_at(c, 0)).collect();
        self.stats
            .stimuli_sent
            .fetch_add(cells.len() as u64, Ordering::Relaxed);
        self.send_to(k, &Down::Stimuli { step, values })
    }
}

impl ShardLink for ZenohShards {
    fn send(&mut self, msgs: Vec<(usize, WindowMsg)>) -> Result<(), ShardLost> {
        for (k, w) in msgs {
            self.stats.windows_sent.fetch_add(1, Ordering::Relaxed);
            self.send_to(k, &Down::Window(w))?;
        }
        Ok(())
    }

    fn collect(
        &mut self,
        shards: &[usize],
        src: &dyn SharedStimulus,
    ) -> Result<Vec<WindowDone>, ShardLost> {
        let mut got: HashMap<usize, WindowDone> = HashMap::new();
        while got.len() < shards.len() {
            let first_missing = shards
                .iter()
                .copied()
                .find(|k| !got.contains_key(k))
                .unwrap_or(0);
            match self.next(first_missing)? {
                Incoming::Gone(k) => {
                    return Err(ShardLost {
                        shard: k - 1,
                        why: "its zenoh session closed".into(),
                    });
                }
                Incoming::Msg(k, Up::Need { step, cells }) => {
                    self.answer_need(k - 1, step, &cells, src)?
                }
                Incoming::Msg(k, Up::Done(d)) if shards.contains(&(k - 1)) => {
                    got.insert(k - 1, d);
                }
                Incoming::Msg(k, Up::Failed(why)) => return Err(ShardLost { shard: k - 1, why }),
                Incoming::Msg(..) => {
                    self.stats.garbage.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        Ok(shards.iter().filter_map(|k| got.remove(k)).collect())
    }

    fn finish(&mut self) -> Result<Vec<ShardFinal>, ShardLost> {
        let n = self.down.len();
        for k in 0..n {
            self.send_to(k, &Down::Finish)?;
        }
        let mut finals: Vec<Option<ShardFinal>> = (0..n).map(|_| None).collect();
        while let Some(missing) = finals.iter().position(Option::is_none) {
            match self.next(missing)? {
                Incoming::Msg(k, Up::Final(f)) => finals[k - 1] = Some(*f),
                Incoming::Msg(k, Up::Failed(why)) => return Err(ShardLost { shard: k - 1, why }),
                // a shard that handed over its state may leave before the others did
                Incoming::Gone(k) if finals[k - 1].is_some() => {}
                Incoming::Gone(k) => {
                    return Err(ShardLost {
                        shard: k - 1,
                        why: "its zenoh session closed before it handed over its state".into(),
                    });
                }
                Incoming::Msg(..) => {
                    self.stats.garbage.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        for k in 0..n {
            // a shard that does not hear this leaves after its own timeout anyway
            let _ = self.send_to(k, &Down::Bye);
        }
        Ok(finals.into_iter().flatten().collect())
    }
}

/// What a shard did, for its report.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ShardReport {
    pub shard: usize,
    pub of: usize,
    pub cells: u32,
    pub parts: u32,
    pub windows: u64,
    pub stimuli_fetched: u64,
    pub stimulus_misses: u64,
    pub garbage: u64,
    pub wall_time_s: f64,
}

/// The shard's side: its session and the coordinator's messages.
struct ShardEnd {
    up: zenoh::pubsub::Publisher<'static>,
    rx: Mutex<Receiver<Incoming<Down>>>,
    timeout: Duration,
    fetched: AtomicU64,
}

impl ShardEnd {
    fn send(&self, m: &Up) -> Result<(), CliError> {
        let bytes = encode(m).map_err(CliError::runtime)?;
        put(&self.up, bytes).map_err(|e| CliError::runtime(format!("zenoh put: {e}")))
    }

    fn recv(&self) -> Result<Down, CliError> {
        let rx = self.rx.lock().unwrap_or_else(|e| e.into_inner());
        match rx.recv_timeout(self.timeout) {
            Ok(Incoming::Msg(_, m)) => Ok(m),
            Ok(Incoming::Gone(_)) => Err(CliError::runtime(
                "the coordinator went away (its zenoh session closed)",
            )),
            Err(_) => Err(CliError::runtime(format!(
                "no word from the coordinator for {:.0} s",
                self.timeout.as_secs_f64()
            ))),
        }
    }

    /// Ask for the stimuli of `cells` at `step` and wait for them.
    fn fetch(&self, step: u64, cells: &[u32]) -> Result<Vec<Stimulus>, CliError> {
        self.send(&Up::Need {
            step,
            cells: cells.to_vec(),
        })?;
        loop {
            match self.recv()? {
                Down::Stimuli { step: s, values } if s == step && values.len() == cells.len() => {
                    self.fetched
                        .fetch_add(cells.len() as u64, Ordering::Relaxed);
                    return Ok(values);
                }
                Down::Stimuli { .. } | Down::Welcome | Down::Bye => {}
                other => {
                    return Err(CliError::runtime(format!(
                        "the coordinator sent {} while stimuli were due",
                        down_name(&other)
                    )));
                }
            }
        }
    }
}

fn down_name(m: &Down) -> &'static str {
    match m {
        Down::Welcome => "a welcome",
        Down::Refused(_) => "a refusal",
        Down::Window(_) => "a window",
        Down::Stimuli { .. } => "stimuli",
        Down::Finish => "finish",
        Down::Bye => "bye",
    }
}

/// Which shard a process runs, and how patiently.
#[derive(Debug, Clone)]
pub struct ShardJob {
    pub keys: ShardKeys,
    /// [`run_hash`] of the run this shard belongs to.
    pub hash: String,
    /// 0-based.
    pub k: usize,
    pub n: usize,
    pub timeout: Duration,
    /// For tests: exit abruptly (code 3) after this many windows.
    pub crash_after_windows: Option<u64>,
}

/// Run `job`'s shard until the coordinator says finish: the handshake, then one window per
/// message. `topo` rebuilds scripted stimuli.
pub fn serve_shard(
    opts: &ZenohOptions,
    job: &ShardJob,
    mut side: ShardSide,
    topo: &Topology,
) -> Result<ShardReport, CliError> {
    let ShardJob {
        keys,
        hash,
        k,
        n,
        timeout,
        crash_after_windows,
    } = job.clone();
    let t0 = Instant::now();
    let session = bus::open_session(opts)?;
    wait_for_peer(&session, opts);
    let stats = Arc::new(ShardStats::default());
    let (tx, rx) = channel();
    let _sub = subscribe(
        &session,
        keys.down(k + 1),
        keys.clone(),
        "down",
        n,
        tx.clone(),
        stats.clone(),
    )?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(k + 1))
        .wait()
        .map_err(|e| CliError::runtime(format!("zenoh liveliness: {e}")))?;
    let _gone = session
        .liveliness()
        .declare_subscriber(keys.coordinator())
        .callback(move |s| {
            if s.kind() == SampleKind::Delete {
                let _ = tx.send(Incoming::Gone(0));
            }
        })
        .wait()
        .map_err(|e| CliError::runtime(format!("zenoh liveliness: {e}")))?;
    let end = ShardEnd {
        up: publisher(&session, keys.up(k + 1))?,
        rx: Mutex::new(rx),
        timeout,
        fetched: AtomicU64::new(0),
    };
    hello(&end, (k, n), &hash, timeout)?;
    let mut report = ShardReport {
        shard: k + 1,
        of: n,
        cells: side.share().cells.end - side.share().cells.start,
        parts: side.share().parts.end - side.share().parts.start,
        ..Default::default()
    };
    let share = side.share().clone();
    let fetch = |step: u64, cells: &[u32]| end.fetch(step, cells).ok();
    let table = network::sim::shard::StimulusTable::new(&share, &fetch);
    let mut stimuli = network::sim::shard::ShardStimuli::default();
    loop {
        match end.recv()? {
            Down::Window(w) => {
                if let Err(why) = side.check(&w) {
                    let _ = end.send(&Up::Failed(format!("shard {}/{n}: {why}", k + 1)));
                    return Err(CliError::runtime(format!(
                        "the coordinator sent a window this shard cannot run: {why}"
                    )));
                }
                report.windows += 1;
                if crash_after_windows.is_some_and(|n| report.windows > n) {
                    std::process::exit(3);
                }
                if let Some(cells) = side.wanted(&w) {
                    let values = end.fetch(w.step, &cells)?;
                    table.fill(w.step, &cells, &values);
                }
                let src = stimuli.source(w.stimulus, topo, &table);
                let done = side.run(w, src);
                end.send(&Up::Done(done))?;
            }
            Down::Finish => {
                end.send(&Up::Final(Box::new(side.finish())))?;
                // the session stays open until the coordinator has the final state
                while !matches!(end.recv(), Ok(Down::Bye) | Err(_)) {}
                let _ = session.close().wait();
                report.stimuli_fetched = end.fetched.load(Ordering::Relaxed);
                report.stimulus_misses = table.misses();
                report.garbage = stats.garbage.load(Ordering::Relaxed);
                report.wall_time_s = t0.elapsed().as_secs_f64();
                return Ok(report);
            }
            Down::Welcome | Down::Stimuli { .. } | Down::Bye => {}
            Down::Refused(why) => {
                return Err(CliError::input(format!(
                    "shard {}/{n} refused by the coordinator: {why}",
                    k + 1
                )));
            }
        }
    }
}

/// Repeat hello until the coordinator welcomes or refuses this shard.
fn hello(
    end: &ShardEnd,
    (k, n): (usize, usize),
    hash: &str,
    timeout: Duration,
) -> Result<(), CliError> {
    let t0 = Instant::now();
    let hi = Up::Hello {
        shard: (k + 1) as u32,
        of: n as u32,
        hash: hash.to_string(),
    };
    loop {
        end.send(&hi)?;
        let rx = end.rx.lock().unwrap_or_else(|e| e.into_inner());
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(Incoming::Msg(_, Down::Welcome)) => return Ok(()),
            Ok(Incoming::Msg(_, Down::Refused(why))) => {
                return Err(CliError::input(format!(
                    "shard {}/{n} refused by the coordinator: {why}",
                    k + 1
                )));
            }
            _ if t0.elapsed() > timeout => {
                return Err(CliError::runtime(format!(
                    "no coordinator answered shard {}/{n} within {:.0} s",
                    k + 1,
                    timeout.as_secs_f64()
                )));
            }
            _ => {}
        }
    }
}
