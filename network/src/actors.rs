//! `actors` — the live runtime: one tokio task per cell, channels as wires, the wall clock as the
//! clock. The cells and the host are the same sans-IO state machines that `sim` drives; only the
//! driver differs.
//!
//! **Time.** The run's simulated time is the wall time since its start times `time_scale`
//! (0.1: the skin runs ten times slower than real time, so the wire timing holds on a loaded
//! machine). A transmission that starts at a cell's simulated instant t reaches the peer at
//! t + airtime; the receiver keeps early arrivals and serves every event of its own — arrivals,
//! its timers, its sampling instants — at its own simulated time, in time order, as soon as the
//! clock has reached it. A task that wakes late still hands the cell the event's own instant, so
//! the firmware sees the timing of the wire. What it cannot undo: a packet sent by a cell that
//! woke more than one airtime late reaches a receiver whose clock is already past its arrival;
//! it is served at the receiver's clock and counted (`late_arrivals`). At a time scale the
//! machine keeps up with, there are none, and the latencies agree with `sim`'s.
//!
//! Wires are unbounded channels: the cells' own input queues (their firmware's) are where
//! packets wait and are dropped, as on the hardware; a channel never refuses a packet.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use cells::packet::{ID_INTERFACE, ID_NONE, Wire};
use cells::scheduler::Trace;
use cells::{Cell, Input, Stimulus};
use serde::Serialize;
use tokio::sync::mpsc;
use tokio::time::Instant;

use crate::config::NetworkConfig;
use crate::host::Host;
use crate::sim::{build_cells, host_config, min_opt};
use crate::stats::Histogram;
use crate::stimulus::SharedStimulus;
use crate::topology::{Peer, Topology};

/// How a live run keeps time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActorsOptions {
    /// Simulated seconds per wall second (1: real time; 0.1: ten times slower).
    pub time_scale: f64,
}

impl Default for ActorsOptions {
    fn default() -> Self {
        Self { time_scale: 1.0 }
    }
}

/// What a live run takes from outside the network (a co-simulation's world, `engine::live`),
/// and where its host's decoded output goes.
#[derive(Clone, Default)]
pub struct Live {
    /// The cells' stimuli; at rest when `None`.
    pub stimuli: Option<Arc<dyn SharedStimulus + Send + Sync>>,
    /// Every output of the host, as it decodes it.
    pub outputs: Option<std::sync::mpsc::Sender<crate::host::HostOutput>>,
    /// The wall instant simulated time 0 is (so that a world stepping beside the run shares its
    /// clock); default: shortly after the tasks are spawned.
    pub start: Option<std::time::Instant>,
    /// IDs the cells keep in non-volatile memory from an earlier organization, by cell index
    /// (`Cell::remember_id`); default: blank, the host hands IDs out as requests arrive.
    pub ids: Option<Vec<u16>>,
    /// Run until this is set (at most the configured streaming duration, without the
    /// [`MAX_STREAM_WALL_S`] cap), instead of organizing and then streaming for the duration.
    pub stop: Option<Arc<AtomicBool>>,
    /// Kept up to date with what the host knows of the skin, for a robot side reading it live.
    pub host_view: Option<Arc<std::sync::Mutex<HostSnapshot>>>,
}

/// What the live host knows of its skin: its map and its state.
#[derive(Debug, Clone, Default)]
pub struct HostSnapshot {
    /// The host has started streaming.
    pub started: bool,
    pub view_complete: bool,
    pub epoch: u16,
    /// Raised at every change of the map (or of `started`, `view_complete`, `epoch`).
    pub version: u64,
    /// The simulated instant of the last change.
    pub changed_ns: u64,
    pub reports: std::collections::BTreeMap<u16, crate::host::Report>,
}

/// Longest wall time a live run streams (the configured duration over the time scale, capped).
const MAX_STREAM_WALL_S: f64 = 10.0;
/// Streaming has not started (the host's start, shared with the cells for their statistics).
const NOT_STREAMING: u64 = u64::MAX;

/// A packet on a wire, with the simulated instant its last bit arrives; or the cell's physical
/// layer noticing, at `at_ns`, that the line on a port is gone.
enum ToCell {
    Packet {
        port: u8,
        wire: Wire,
        trace: Trace,
        arrive_ns: u64,
    },
    /// What the cell's physical layer or its power supply does at `at_ns`.
    Notice {
        what: Notice,
        at_ns: u64,
    },
    Stop,
}

/// A change a fault makes to one cell, at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Notice {
    LinkDown(u8),
    LinkUp(u8),
    PowerOff,
    PowerOn,
}

enum ToHost {
    Packet {
        iface: u16,
        wire: Wire,
        arrive_ns: u64,
        /// When the packet was created (its trace's), for recovery and rejoin times.
        born_ns: u64,
    },
    InterfaceDown {
        iface: u16,
        at_ns: u64,
    },
    Stop,
}

/// Which ports' lines are up and which cells have power, shared by every task: a fault cuts a
/// line at its instant, and a packet on a cut line is lost.
struct Lines {
    up: Vec<[AtomicBool; 4]>,
    powered: Vec<AtomicBool>,
}

impl Lines {
    fn new(n: usize) -> Self {
        Self {
            up: (0..n)
                .map(|_| std::array::from_fn(|_| AtomicBool::new(true)))
                .collect(),
            powered: (0..n).map(|_| AtomicBool::new(true)).collect(),
        }
    }

    fn is_up(&self, cell: usize, port: usize) -> bool {
        self.up[cell][port].load(Ordering::Relaxed)
    }

    fn set(&self, cell: usize, port: usize, up: bool) {
        self.up[cell][port].store(up, Ordering::Relaxed);
    }

    fn cut(&self, cell: usize, port: usize) {
        self.set(cell, port, false);
    }

    fn is_powered(&self, cell: usize) -> bool {
        self.powered[cell].load(Ordering::Relaxed)
    }
}

/// What the live run found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActorsReport {
    pub runtime: &'static str,
    pub cells: usize,
    pub interfaces: usize,
    pub time_scale: f64,
    pub organized: bool,
    pub ids_unique: bool,
    pub adjacency_correct: bool,
    pub max_depth: u32,
    /// Simulated time until the host's neighbour map was complete.
    pub organize_time_us: Option<f64>,
    pub delivered_samples: u64,
    /// Packets the cells' input queues dropped (their firmware's count; self-organization
    /// floods fill them as they do in `sim`).
    pub dropped: u64,
    /// Arrivals served after their instant, because the receiver's clock had passed it.
    pub late_arrivals: u64,
    /// Packets on a line a fault cut while they were on it.
    pub lost_in_flight: u64,
    /// Times the host found the skin changed and organized it again.
    pub reorganizations: u32,
    /// Faults: the longest time from a fault until every cell still powered and reachable had
    /// been heard from with a packet created after it (µs). `sim` counts only the cells whose
    /// way to an interface went through the failure, so this is at least `sim`'s figure (the
    /// others report within a sampling period); `None` without faults or when a cell never was.
    pub recovery_time_us: Option<f64>,
    /// Power cycles: cells switched off and on again that the host heard from again (any
    /// upward packet, as `sim` counts them).
    pub rejoined_cells: usize,
    /// Power cycles: cells switched off and on again whose samples or events reached the host
    /// again.
    pub rejoined_streaming: usize,
    /// Power cycles: the longest time from switching a cell on to its first packet at the host
    /// (µs), as `sim` measures it; `None` when a cycled cell was never heard from.
    pub rejoin_time_us: Option<f64>,
    /// Powered cells no intact path joins to an interface (after faults).
    pub unreachable_cells: usize,
    /// Cells a fault switched off (and no power-on brought back).
    pub dead_cells: usize,
    /// Hop latency of data packets while streaming (arrival − start of the hop), as `sim`
    /// reports it.
    pub per_hop_min_us: Option<f64>,
    pub per_hop_p50_us: Option<f64>,
    pub per_hop_worst_us: Option<f64>,
    /// Creation to the host of data packets created while streaming (µs), as `sim`'s
    /// `e2e_latency_us`.
    pub e2e_latency_us: crate::stats::Percentiles,
    /// Simulated time the run covered, and the wall time it took.
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// The ID each cell ended with, by cell index.
    pub ids: Vec<u16>,
    /// Neighbour IDs per port each cell reported to the host, by cell index.
    pub reported_neighbors: Vec<[u16; 4]>,
    /// Each cell's hop count to its interface in its tree, and the port towards it (its
    /// master), by cell index.
    pub trees: Vec<(u16, Option<u8>)>,
}

/// The run's clock: simulated nanoseconds from the wall clock and back.
#[derive(Debug, Clone, Copy)]
struct Clock {
    start: Instant,
    scale: f64,
}

impl Clock {
    fn now_ns(&self) -> u64 {
        let since = Instant::now().saturating_duration_since(self.start);
        (since.as_nanos() as f64 * self.scale) as u64
    }

    fn wall_at(&self, sim_ns: u64) -> Instant {
        self.start + Duration::from_nanos((sim_ns as f64 / self.scale).min(1e18) as u64)
    }
}

/// A pending arrival: (instant, order it came, port, packet, trace's born, hop start, hops).
type Arrival = (u64, u64, u8, Wire, u64, u64, u16);

/// Arrivals not yet due, earliest first (ties in the order they came).
#[derive(Default)]
struct Pending {
    heap: BinaryHeap<Reverse<Arrival>>,
    seq: u64,
}

impl Pending {
    fn push(&mut self, arrive_ns: u64, port: u8, wire: Wire, trace: Trace) {
        self.seq += 1;
        self.heap.push(Reverse((
            arrive_ns,
            self.seq,
            port,
            wire,
            trace.born_ns,
            trace.hop_start_ns,
            trace.hops,
        )));
    }

    fn next_ns(&self) -> Option<u64> {
        self.heap.peek().map(|Reverse(e)| e.0)
    }

    fn pop(&mut self) -> Option<(u64, u8, Wire, Trace)> {
        self.heap
            .pop()
            .map(|Reverse((t, _, port, w, born_ns, hop_start_ns, hops))| {
                (
                    t,
                    port,
                    w,
                    Trace {
                        born_ns,
                        hop_start_ns,
                        hops,
                    },
                )
            })
    }
}

/// What a cell task hands back.
struct CellDone {
    cell: Cell,
    late: u64,
    lost_in_flight: u64,
    per_hop: Histogram,
}

/// Where a cell's ports lead.
struct Wiring {
    cells: [Option<(mpsc::UnboundedSender<ToCell>, u8)>; 4],
    host: [Option<(mpsc::UnboundedSender<ToHost>, u16)>; 4],
}

/// Put what the cell `me` sends at `t` on its wires: it arrives one airtime later.
fn send(cell: &mut Cell, me: usize, t: u64, sh: &CellShared, w: &Wiring) {
    while let Some(tx) = cell.poll_transmit(t) {
        for p in 0..4 {
            if tx.ports & (1 << p) == 0 || !sh.lines.is_up(me, p) {
                continue;
            }
            let arrive_ns = t + sh.airtime_ns;
            if let Some((s, port)) = &w.cells[p] {
                let _ = s.send(ToCell::Packet {
                    port: *port,
                    wire: tx.wire,
                    trace: tx.trace,
                    arrive_ns,
                });
            } else if let Some((s, iface)) = &w.host[p] {
                let _ = s.send(ToHost::Packet {
                    iface: *iface,
                    wire: tx.wire,
                    arrive_ns,
                    born_ns: tx.trace.born_ns,
                });
            }
        }
    }
}

/// What every cell task shares.
struct CellShared {
    clock: Clock,
    airtime_ns: u64,
    streaming_since: Arc<AtomicU64>,
    lines: Arc<Lines>,
    stimuli: Option<Arc<dyn SharedStimulus + Send + Sync>>,
}

/// A cell's next event of its own (a timer, a sampling instant, a fault's notice).
fn own_next(cell: &Cell, notices: &[(u64, Notice)]) -> Option<u64> {
    let notice = notices.iter().map(|n| n.0).min();
    min_opt(min_opt(cell.poll_timeout(), cell.next_sample_ns()), notice)
}

async fn cell_task(
    me: usize,
    mut cell: Cell,
    mut rx: mpsc::UnboundedReceiver<ToCell>,
    wiring: Wiring,
    sh: Arc<CellShared>,
) -> CellDone {
    let rest = Stimulus::at_rest();
    let mut pending = Pending::default();
    let mut notices: Vec<(u64, Notice)> = Vec::new();
    let (mut late, mut lost_in_flight, mut per_hop) = (0, 0, Histogram::default());
    // the cell's own simulated time: it never goes back
    let mut t_cell = 0;
    tokio::time::sleep_until(sh.clock.start).await;
    cell.boot(0);
    send(&mut cell, me, 0, &sh, &wiring);
    loop {
        // serve every event of this cell up to the clock, each at its own instant
        let now = sh.clock.now_ns();
        loop {
            let own = own_next(&cell, &notices);
            let Some(t) = min_opt(own, pending.next_ns()).filter(|&t| t <= now) else {
                break;
            };
            let t = t.max(t_cell);
            let notice = notices.iter().position(|n| n.0 <= t);
            if let Some(i) = notice.filter(|_| pending.next_ns().is_none_or(|a| a > t)) {
                let (_, what) = notices.swap_remove(i);
                match what {
                    Notice::LinkDown(port) => cell.handle(t, Input::LinkDown { port }),
                    Notice::LinkUp(port) => cell.handle(t, Input::LinkUp { port }),
                    Notice::PowerOff => cell.power_off(),
                    Notice::PowerOn => cell.boot(t),
                }
            } else if pending
                .next_ns()
                .is_some_and(|a| a <= own.unwrap_or(u64::MAX))
            {
                let (arrive, port, wire, trace) = pending.pop().expect("peeked");
                if !sh.lines.is_up(me, port as usize) {
                    lost_in_flight += 1;
                    continue;
                }
                late += u64::from(arrive < t_cell);
                let since = sh.streaming_since.load(Ordering::Relaxed);
                if since != NOT_STREAMING && trace.born_ns >= since && crate::sim::is_data(&wire) {
                    per_hop.record(t.saturating_sub(trace.hop_start_ns));
                }
                let input = Input::Packet {
                    port,
                    wire: &wire,
                    trace,
                };
                cell.handle(t, input);
            } else {
                if cell.next_sample_ns().is_some_and(|s| s <= t) {
                    let s = sh
                        .stimuli
                        .as_ref()
                        .map_or(rest, |w| w.stimulus_at(me as u32, t));
                    cell.handle(t, Input::Sense(&s));
                }
                cell.handle(t, Input::Timer);
            }
            t_cell = t;
            send(&mut cell, me, t, &sh, &wiring);
        }
        let next = min_opt(own_next(&cell, &notices), pending.next_ns());
        let deadline = sh.clock.wall_at(next.unwrap_or(now + 1_000_000_000));
        tokio::select! {
            msg = rx.recv() => match msg {
                Some(ToCell::Packet { port, wire, trace, arrive_ns }) => {
                    pending.push(arrive_ns, port, wire, trace);
                }
                Some(ToCell::Notice { what, at_ns }) => notices.push((at_ns, what)),
                Some(ToCell::Stop) | None => break,
            },
            _ = tokio::time::sleep_until(deadline) => {}
        }
    }
    CellDone {
        cell,
        late,
        lost_in_flight,
        per_hop,
    }
}

/// The host's side of its interface links, as `sim` has them: what the host sends waits in the
/// link's queue and goes out one packet per airtime.
struct InterfaceLinks {
    queues: Vec<std::collections::VecDeque<(Wire, Trace)>>,
    free_at_ns: Vec<u64>,
    airtime_ns: u64,
}

impl InterfaceLinks {
    /// Start what can start at `t` on every free link.
    fn kick(&mut self, t: u64, to: &[(mpsc::UnboundedSender<ToCell>, u8)]) {
        for (k, q) in self.queues.iter_mut().enumerate() {
            if self.free_at_ns[k] > t {
                continue;
            }
            let Some((wire, trace)) = q.pop_front() else {
                continue;
            };
            self.free_at_ns[k] = t + self.airtime_ns;
            if let Some((s, port)) = to.get(k) {
                let _ = s.send(ToCell::Packet {
                    port: *port,
                    wire,
                    trace: Trace {
                        hop_start_ns: t,
                        ..trace
                    },
                    arrive_ns: t + self.airtime_ns,
                });
            }
        }
    }

    /// When a busy link with more to send frees.
    fn next_ns(&self) -> Option<u64> {
        self.queues
            .iter()
            .zip(&self.free_at_ns)
            .filter(|(q, _)| !q.is_empty())
            .map(|(_, &f)| f)
            .min()
    }
}

struct HostTask {
    view: Option<Arc<std::sync::Mutex<HostSnapshot>>>,
    /// Fault instants, then power-on instants (see [`fault_instants`]), relative to the start.
    instants: Vec<u64>,
    outputs: Option<std::sync::mpsc::Sender<crate::host::HostOutput>>,
    started: tokio::sync::watch::Sender<bool>,
    streaming_since: Arc<AtomicU64>,
    clock: Clock,
    airtime_ns: u64,
    udp_ns: u64,
}

async fn host_task(
    mut host: Host,
    mut rx: mpsc::UnboundedReceiver<ToHost>,
    interfaces: Vec<(mpsc::UnboundedSender<ToCell>, u8)>,
    h: HostTask,
) -> (Host, u64, FirstData) {
    let mut late = 0;
    // arrivals by the instant the host handles them (last bit + the interface's UDP time)
    let mut pending: BinaryHeap<Reverse<HostArrival>> = BinaryHeap::new();
    let mut firsts = FirstData::new(&h.instants);
    let mut seq = 0u64;
    let mut t_host = 0;
    let mut downs: Vec<(u64, u16)> = Vec::new();
    let mut links = InterfaceLinks {
        queues: vec![Default::default(); interfaces.len()],
        free_at_ns: vec![0; interfaces.len()],
        airtime_ns: h.airtime_ns,
    };
    let mut out = Vec::new();
    host.set_collect_outputs(h.outputs.is_some());
    tokio::time::sleep_until(h.clock.start).await;
    host.boot(0);
    loop {
        let now = h.clock.now_ns();
        loop {
            let arrival = pending.peek().map(|Reverse(e)| e.0);
            let down = downs.iter().map(|d| d.0).min();
            let next = min_opt(
                min_opt(host.poll_timeout(), arrival),
                min_opt(links.next_ns(), down),
            );
            let Some(t) = next.filter(|&t| t <= now) else {
                break;
            };
            let t = t.max(t_host);
            if let Some(i) = downs.iter().position(|d| d.0 <= t) {
                let (_, k) = downs.swap_remove(i);
                host.handle_interface_link(t, k, false);
            } else if arrival.is_some_and(|a| a <= t) {
                let Reverse((a, _, iface, w, born)) = pending.pop().expect("peeked");
                late += u64::from(a < t_host);
                firsts.note(host.started_ns(), &w, born, t);
                if host.started_ns().is_some_and(|s| born >= s) && crate::sim::is_data(&w) {
                    // creation to the host, the interface's UDP time included, as `sim` has it
                    firsts.e2e.record(t.saturating_sub(born));
                }
                host.handle_packet(t, iface, &w);
                host.handle_timer(t);
            } else if host.poll_timeout().is_some_and(|p| p <= t) {
                host.handle_timer(t);
            }
            t_host = t;
            if let Some(s) = host.started_ns()
                && !*h.started.borrow()
            {
                h.streaming_since.store(s, Ordering::Relaxed);
                let _ = h.started.send(true);
            }
            while let Some((k, wire, trace)) = host.poll_send() {
                if let Some(q) = links.queues.get_mut(k as usize) {
                    q.push_back((wire, trace));
                }
            }
            links.kick(t, &interfaces);
        }
        if let Some(tx) = &h.outputs {
            host.drain_outputs_into(&mut out);
            for o in out.drain(..) {
                let _ = tx.send(o);
            }
        }
        if let Some(v) = &h.view {
            share_view(&host, v);
        }
        let next = min_opt(
            min_opt(host.poll_timeout(), pending.peek().map(|Reverse(e)| e.0)),
            min_opt(links.next_ns(), downs.iter().map(|d| d.0).min()),
        );
        let deadline = h.clock.wall_at(next.unwrap_or(now + 1_000_000_000));
        tokio::select! {
            msg = rx.recv() => match msg {
                Some(ToHost::Packet { iface, wire, arrive_ns, born_ns }) => {
                    seq += 1;
                    pending.push(Reverse((arrive_ns + h.udp_ns, seq, iface, wire, born_ns)));
                }
                Some(ToHost::InterfaceDown { iface, at_ns }) => downs.push((at_ns, iface)),
                Some(ToHost::Stop) | None => break,
            },
            _ = tokio::time::sleep_until(deadline) => {}
        }
    }
    (host, late, firsts)
}

/// Update `view` when the host's map or state changed.
fn share_view(host: &Host, view: &std::sync::Mutex<HostSnapshot>) {
    let mut v = view.lock().unwrap_or_else(|e| e.into_inner());
    let (started, complete, epoch) = (
        host.started_ns().is_some(),
        host.view_complete(),
        host.epoch(),
    );
    let changed = host.last_view_change_ns();
    if (v.started, v.view_complete, v.epoch) == (started, complete, epoch)
        && v.changed_ns == changed
        && v.version > 0
    {
        return;
    }
    v.started = started;
    v.view_complete = complete;
    v.epoch = epoch;
    v.changed_ns = changed;
    v.reports = host.reports().clone();
    v.version += 1;
}

/// A packet for the host: (instant it handles it, order it came, interface, packet, created at).
type HostArrival = (u64, u64, u16, Wire, u64);

/// Per fault and power-on instant (relative to the host's start), for every cell ID: when the
/// first packet it created at or after the instant reached the host — any upward packet (what
/// `sim` measures recovery and rejoins by), and a data packet (sample or event).
struct FirstData {
    /// Creation to the host of every data packet created while streaming.
    e2e: Histogram,
    instants_rel: Vec<u64>,
    upward: Vec<std::collections::HashMap<u16, u64>>,
    data: Vec<std::collections::HashMap<u16, u64>>,
}

impl FirstData {
    fn new(instants_rel: &[u64]) -> Self {
        Self {
            e2e: Histogram::default(),
            instants_rel: instants_rel.to_vec(),
            upward: vec![Default::default(); instants_rel.len()],
            data: vec![Default::default(); instants_rel.len()],
        }
    }

    fn note(&mut self, started: Option<u64>, wire: &Wire, born_ns: u64, t: u64) {
        let Some(s) = started else {
            return;
        };
        let id = u16::from_le_bytes([wire[1], wire[2]]);
        if id == ID_NONE || !crate::sim::is_upward(wire) {
            return;
        }
        let data = crate::sim::is_data(wire);
        for (k, rel) in self.instants_rel.iter().enumerate() {
            if born_ns >= s + rel {
                self.upward[k].entry(id).or_insert(t);
                if data {
                    self.data[k].entry(id).or_insert(t);
                }
            }
        }
    }

    /// The longest wait from instant `k` until each of `ids` was heard from (`data`: sent data);
    /// `None` if one was not.
    fn longest(&self, started: Option<u64>, k: usize, ids: &[u16], data: bool) -> Option<u64> {
        let at = started? + self.instants_rel[k];
        let map = if data { &self.data[k] } else { &self.upward[k] };
        ids.iter().try_fold(0, |acc, id| {
            map.get(id).map(|&t| acc.max(t.saturating_sub(at)))
        })
    }
}

/// Where the fault task sends its notices.
struct FaultTask {
    topo: Arc<Topology>,
    cells: Vec<mpsc::UnboundedSender<ToCell>>,
    host: mpsc::UnboundedSender<ToHost>,
    lines: Arc<Lines>,
    streaming_since: Arc<AtomicU64>,
    clock: Clock,
    break_detect_ns: u64,
}

/// What the fault task does at an instant: apply fault `i`, or power its killed cells on again.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FaultStep {
    Apply(usize),
    PowerOn(usize),
}

impl FaultTask {
    fn tell(&self, cell: usize, what: Notice, at_ns: u64) {
        let _ = self.cells[cell].send(ToCell::Notice { what, at_ns });
    }

    /// Take the line at (`cell`, `port`) down at `at`, both ends; the far end (a powered cell,
    /// or the host) notices a break-detection time later.
    fn cut(&self, cell: usize, port: u8, at: u64, also_near: bool) {
        let notice = at + self.break_detect_ns;
        self.lines.cut(cell, port as usize);
        if also_near && self.lines.is_powered(cell) {
            self.tell(cell, Notice::LinkDown(port), notice);
        }
        match self.topo.peers[cell][port as usize] {
            Peer::Cell {
                cell: far,
                port: fp,
            } => {
                self.lines.cut(far as usize, fp as usize);
                if self.lines.is_powered(far as usize) {
                    self.tell(far as usize, Notice::LinkDown(fp), notice);
                }
            }
            Peer::Interface(k) => {
                let _ = self.host.send(ToHost::InterfaceDown {
                    iface: k,
                    at_ns: notice,
                });
            }
            Peer::None => {}
        }
    }

    fn apply(&self, i: usize, at: u64) {
        let f = &self.topo.faults[i];
        for end in &f.cut_links {
            self.cut(end.cell as usize, end.port, at, true);
        }
        for &dc in &f.kill_cells {
            let dc = dc as usize;
            for p in 0..4u8 {
                if self.lines.is_up(dc, p as usize) {
                    self.cut(dc, p, at, false);
                }
            }
            self.lines.powered[dc].store(false, Ordering::Relaxed);
            self.tell(dc, Notice::PowerOff, at);
        }
    }

    /// Fault `i`'s killed cells boot again at `at` (IDs kept in their NVM); their links to
    /// powered neighbours come up, both ends told; links a fault cut stay cut, and a link to an
    /// interface stays down (the host does not re-open an interface), as in `sim`.
    fn power_on(&self, i: usize, at: u64) {
        let cut: std::collections::HashSet<(usize, usize)> = self.topo.faults[..=i]
            .iter()
            .flat_map(|f| f.cut_links.iter())
            .flat_map(|e| {
                let mut ends = vec![(e.cell as usize, e.port as usize)];
                if let Peer::Cell { cell, port } = self.topo.peers[e.cell as usize][e.port as usize]
                {
                    ends.push((cell as usize, port as usize));
                }
                ends
            })
            .collect();
        for &dc in &self.topo.faults[i].kill_cells {
            let dc = dc as usize;
            if self.lines.is_powered(dc) {
                continue;
            }
            self.lines.powered[dc].store(true, Ordering::Relaxed);
            self.tell(dc, Notice::PowerOn, at);
            for p in 0..4 {
                let Peer::Cell { cell, port } = self.topo.peers[dc][p] else {
                    continue;
                };
                let far = cell as usize;
                if cut.contains(&(dc, p)) || !self.lines.is_powered(far) {
                    continue;
                }
                self.lines.set(dc, p, true);
                self.lines.set(far, port as usize, true);
                self.tell(far, Notice::LinkUp(port), at);
            }
        }
    }
}

/// The topology's faults, each at its instant after the host started streaming (`sim`'s
/// schedule), and their power-ons.
async fn fault_task(f: FaultTask, mut started: tokio::sync::watch::Receiver<bool>) {
    if started.wait_for(|s| *s).await.is_err() {
        return;
    }
    let since = f.streaming_since.load(Ordering::Relaxed);
    let mut steps: Vec<(u64, FaultStep)> = Vec::new();
    for (i, fault) in f.topo.faults.iter().enumerate() {
        let at = since + fault.at_ns;
        steps.push((at, FaultStep::Apply(i)));
        if let Some(after) = fault.power_on_after_ns {
            steps.push((at + after, FaultStep::PowerOn(i)));
        }
    }
    steps.sort_by_key(|s| s.0);
    for (at, step) in steps {
        tokio::time::sleep_until(f.clock.wall_at(at)).await;
        match step {
            FaultStep::Apply(i) => f.apply(i, at),
            FaultStep::PowerOn(i) => f.power_on(i, at),
        }
    }
}

/// Run the network live until it is organized (or the organize timeout passes), stream for the
/// configured duration (at most [`MAX_STREAM_WALL_S`] of wall time), then stop every task and
/// report.
pub async fn run(
    topo: Topology,
    cfg: &NetworkConfig,
    seed: u64,
    opts: ActorsOptions,
) -> ActorsReport {
    run_live(topo, cfg, seed, opts, Live::default()).await
}

/// [`run`] with stimuli from outside and the host's output handed on ([`Live`]).
pub async fn run_live(
    topo: Topology,
    cfg: &NetworkConfig,
    seed: u64,
    opts: ActorsOptions,
    live: Live,
) -> ActorsReport {
    let n = topo.cell_count();
    let k = topo.interfaces.len();
    let mut cells = build_cells(n, cfg, seed);
    if let Some(ids) = &live.ids {
        for (c, &id) in cells.iter_mut().zip(ids) {
            c.remember_id(id);
        }
    }
    let host = Host::new(host_config(cfg), k);
    let airtime_ns = cfg.link.airtime_ns();
    let (cell_tx, cell_rx): (Vec<_>, Vec<_>) =
        (0..n).map(|_| mpsc::unbounded_channel::<ToCell>()).unzip();
    let (host_tx, host_rx) = mpsc::unbounded_channel::<ToHost>();
    let streaming_since = Arc::new(AtomicU64::new(NOT_STREAMING));
    let lines = Arc::new(Lines::new(n));
    // every task is spawned and waiting before the clock starts: none boots late
    let clock = Clock {
        start: live.start.map(Instant::from_std).unwrap_or_else(|| {
            Instant::now() + Duration::from_millis(20) + Duration::from_micros(50 * n as u64)
        }),
        scale: opts.time_scale,
    };
    let shared = Arc::new(CellShared {
        clock,
        airtime_ns,
        streaming_since: streaming_since.clone(),
        lines: lines.clone(),
        stimuli: live.stimuli.clone(),
    });
    let mut handles = Vec::with_capacity(n);
    for (i, (cell, rx)) in cells.into_iter().zip(cell_rx).enumerate() {
        let mut w = Wiring {
            cells: Default::default(),
            host: Default::default(),
        };
        for p in 0..4 {
            match topo.peers[i][p] {
                Peer::Cell { cell, port } => {
                    w.cells[p] = Some((cell_tx[cell as usize].clone(), port))
                }
                Peer::Interface(iface) => w.host[p] = Some((host_tx.clone(), iface)),
                Peer::None => {}
            }
        }
        handles.push(tokio::spawn(cell_task(i, cell, rx, w, shared.clone())));
    }
    let ifaces: Vec<(mpsc::UnboundedSender<ToCell>, u8)> = topo
        .interfaces
        .iter()
        .map(|at| (cell_tx[at.cell as usize].clone(), at.port))
        .collect();
    let (started_tx, mut started_rx) = tokio::sync::watch::channel(false);
    let host_handle = tokio::spawn(host_task(
        host,
        host_rx,
        ifaces,
        HostTask {
            view: live.host_view.clone(),
            instants: fault_instants(&topo).concat(),
            outputs: live.outputs.clone(),
            started: started_tx,
            streaming_since: streaming_since.clone(),
            clock,
            airtime_ns,
            udp_ns: cfg.link.interface_udp_ns.round() as u64,
        },
    ));
    let topo = Arc::new(topo);
    let faults = tokio::spawn(fault_task(
        FaultTask {
            topo: topo.clone(),
            cells: cell_tx.clone(),
            host: host_tx.clone(),
            lines: lines.clone(),
            streaming_since: streaming_since.clone(),
            clock,
            break_detect_ns: (cfg.link.break_detect_us * 1000.0).round() as u64,
        },
        started_rx.clone(),
    ));
    // wait until the host starts streaming (organized, or its organize timeout), then stream
    let wall = |sim_s: f64| Duration::from_secs_f64((sim_s / opts.time_scale).min(3600.0));
    let timeout = wall(cfg.stream.organize_timeout_s.clamp(0.001, 30.0)) + Duration::from_secs(1);
    match &live.stop {
        Some(stop) => {
            let until = Instant::now() + wall(cfg.stream.duration_s.max(0.0)) + timeout;
            while !stop.load(Ordering::Relaxed) && Instant::now() < until {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        }
        None => {
            let _ = tokio::time::timeout(timeout, started_rx.wait_for(|s| *s)).await;
            tokio::time::sleep(
                wall(cfg.stream.duration_s.max(0.0))
                    .min(Duration::from_secs_f64(MAX_STREAM_WALL_S)),
            )
            .await;
        }
    }
    for tx in &cell_tx {
        let _ = tx.send(ToCell::Stop);
    }
    let _ = host_tx.send(ToHost::Stop);
    faults.abort();
    let mut cells = Vec::with_capacity(n);
    let (mut late, mut lost, mut per_hop) = (0, 0, Histogram::default());
    for h in handles {
        if let Ok(d) = h.await {
            cells.push(d.cell);
            late += d.late;
            lost += d.lost_in_flight;
            per_hop.merge(&d.per_hop);
        }
    }
    let (host, host_late, firsts) = match host_handle.await {
        Ok(x) => x,
        Err(_) => (Host::new(host_config(cfg), k), 0, FirstData::new(&[])),
    };
    let wall_time_s = Instant::now()
        .saturating_duration_since(clock.start)
        .as_secs_f64();
    let measured = Measured {
        time_scale: opts.time_scale,
        wall_time_s,
        late_arrivals: late + host_late,
        lost_in_flight: lost,
        per_hop,
        firsts,
    };
    report(&topo, &cells, &host, &lines, &measured)
}

/// The faults' instants and the power-on instants of those that switch cells on again,
/// relative to the host's start.
fn fault_instants(topo: &Topology) -> [Vec<u64>; 2] {
    let faults = topo.faults.iter().map(|f| f.at_ns).collect();
    let power_ons = topo
        .faults
        .iter()
        .filter_map(|f| f.power_on_after_ns.map(|a| f.at_ns + a))
        .collect();
    [faults, power_ons]
}

/// What the tasks measured while the run went on.
struct Measured {
    time_scale: f64,
    wall_time_s: f64,
    late_arrivals: u64,
    lost_in_flight: u64,
    per_hop: Histogram,
    firsts: FirstData,
}

/// `recovery_time_us`, `rejoined_cells`, `rejoin_time_us` (see [`ActorsReport`]).
fn recovery_figures(
    topo: &Topology,
    ids: &[u16],
    alive: &[bool],
    host: &Host,
    firsts: &FirstData,
) -> RecoveryFigures {
    let started = host.started_ns();
    let us = |ns: u64| ns as f64 / 1000.0;
    let faults = topo.faults.len();
    // the cells a fault switched off are not waited for (`sim` neither): they rejoin instead
    let alive_ids = |k: usize| -> Vec<u16> {
        let killed = &topo.faults[k].kill_cells;
        (0..ids.len())
            .filter(|&i| alive[i] && !killed.contains(&(i as u32)))
            .map(|i| ids[i])
            .collect()
    };
    let recovery = (0..faults)
        .map(|k| firsts.longest(started, k, &alive_ids(k), false))
        .try_fold(None::<u64>, |acc, r| {
            r.map(|t| Some(acc.map_or(t, |a| a.max(t))))
        })
        .flatten();
    let (mut rejoined, mut streaming) = (0, 0);
    let mut rejoin: Option<Option<u64>> = None;
    let cycled = topo.faults.iter().filter(|f| f.power_on_after_ns.is_some());
    for (j, f) in cycled.enumerate() {
        for &c in &f.kill_cells {
            let id = [ids[c as usize]];
            let w = firsts.longest(started, faults + j, &id, false);
            rejoined += usize::from(w.is_some());
            streaming += usize::from(firsts.longest(started, faults + j, &id, true).is_some());
            rejoin = Some(match (rejoin, w) {
                (Some(None), _) | (_, None) => None,
                (Some(Some(a)), Some(b)) => Some(a.max(b)),
                (None, Some(b)) => Some(b),
            });
        }
    }
    RecoveryFigures {
        recovery_time_us: recovery.map(us),
        rejoined_cells: rejoined,
        rejoined_streaming: streaming,
        rejoin_time_us: rejoin.flatten().map(us),
    }
}

struct RecoveryFigures {
    recovery_time_us: Option<f64>,
    rejoined_cells: usize,
    rejoined_streaming: usize,
    rejoin_time_us: Option<f64>,
}

fn report(
    topo: &Topology,
    cells: &[Cell],
    host: &Host,
    lines: &Lines,
    m: &Measured,
) -> ActorsReport {
    let hops = (m.per_hop.count() > 0).then_some(&m.per_hop);
    let n = cells.len();
    let reach = reachable(topo, lines);
    let dead_cells = (0..topo.cell_count())
        .filter(|&i| !lines.is_powered(i))
        .count();
    let unreachable_cells = (0..topo.cell_count())
        .filter(|&i| lines.is_powered(i) && !reach[i])
        .count();
    let ids: Vec<u16> = cells.iter().map(|c| c.id()).collect();
    let mut sorted = ids.clone();
    sorted.sort_unstable();
    let ids_unique = n == topo.cell_count()
        && sorted.iter().all(|&i| i != ID_NONE)
        && sorted.windows(2).all(|w| w[0] != w[1]);
    let reports = host.reports();
    let mut adjacency_correct = ids_unique;
    let mut reported_neighbors = Vec::with_capacity(n);
    for i in 0..n {
        let r = reports
            .get(&ids[i])
            .map(|r| r.neighbors)
            .unwrap_or([ID_NONE; 4]);
        reported_neighbors.push(r);
        if !reach[i] {
            // cut off: the host cannot hear it, and what it last reported is stale
            continue;
        }
        for (p, &got) in r.iter().enumerate() {
            let expect = match topo.peers[i][p] {
                _ if !lines.is_up(i, p) => ID_NONE,
                Peer::Cell { cell, .. } if !lines.is_powered(cell as usize) => ID_NONE,
                Peer::Cell { cell, .. } => ids[cell as usize],
                Peer::Interface(_) => ID_INTERFACE,
                Peer::None => ID_NONE,
            };
            if got != expect {
                adjacency_correct = false;
            }
        }
    }
    let dropped = cells
        .iter()
        .map(|c| c.stats().queue_drops.iter().sum::<u64>())
        .sum();
    let alive: Vec<bool> = (0..n).map(|i| lines.is_powered(i) && reach[i]).collect();
    let rec = recovery_figures(topo, &ids, &alive, host, &m.firsts);
    ActorsReport {
        runtime: "actors",
        cells: n,
        interfaces: topo.interfaces.len(),
        time_scale: m.time_scale,
        organized: ids_unique
            && adjacency_correct
            && host.view_complete()
            && unreachable_cells == 0,
        unreachable_cells,
        dead_cells,
        ids_unique,
        adjacency_correct,
        max_depth: cells
            .iter()
            .map(|c| c.hops() as u32)
            .filter(|&h| h != u16::MAX as u32)
            .max()
            .unwrap_or(0),
        organize_time_us: host.organized_ns().map(|t| t as f64 / 1000.0),
        delivered_samples: host.stats().samples,
        dropped,
        late_arrivals: m.late_arrivals,
        lost_in_flight: m.lost_in_flight,
        reorganizations: host.reorganizations(),
        recovery_time_us: rec.recovery_time_us,
        rejoined_cells: rec.rejoined_cells,
        rejoined_streaming: rec.rejoined_streaming,
        rejoin_time_us: rec.rejoin_time_us,
        per_hop_min_us: hops.and_then(Histogram::min_us),
        per_hop_p50_us: hops.map(|h| h.quantile_us(0.5)),
        per_hop_worst_us: hops.map(Histogram::max_us),
        e2e_latency_us: m.firsts.e2e.percentiles(),
        sim_time_s: m.wall_time_s * m.time_scale,
        wall_time_s: m.wall_time_s,
        trees: cells.iter().map(|c| (c.hops(), c.master())).collect(),
        ids,
        reported_neighbors,
    }
}

/// Run [`run`] on a fresh multi-thread tokio runtime.
pub fn run_blocking(
    topo: Topology,
    cfg: &NetworkConfig,
    seed: u64,
    opts: ActorsOptions,
) -> Result<ActorsReport, String> {
    run_live_blocking(topo, cfg, seed, opts, Live::default())
}

/// [`run_live`] on a fresh multi-thread tokio runtime.
pub fn run_live_blocking(
    topo: Topology,
    cfg: &NetworkConfig,
    seed: u64,
    opts: ActorsOptions,
    live: Live,
) -> Result<ActorsReport, String> {
    if !(opts.time_scale.is_finite() && opts.time_scale > 0.0 && opts.time_scale <= 1.0) {
        return Err(format!(
            "time scale {}: simulated seconds per wall second in (0, 1]",
            opts.time_scale
        ));
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_time()
        .build()
        .map_err(|e| format!("cannot start the tokio runtime: {e}"))?;
    Ok(rt.block_on(run_live(topo, cfg, seed, opts, live)))
}

/// The cells an intact path of lines joins to an interface.
fn reachable(topo: &Topology, lines: &Lines) -> Vec<bool> {
    let n = topo.cell_count();
    let mut reach = vec![false; n];
    let mut stack: Vec<usize> = (0..n)
        .filter(|&i| {
            lines.is_powered(i)
                && (0..4)
                    .any(|p| matches!(topo.peers[i][p], Peer::Interface(_)) && lines.is_up(i, p))
        })
        .collect();
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut reach[i], true) {
            continue;
        }
        for p in 0..4 {
            if let Peer::Cell { cell, .. } = topo.peers[i][p]
                && lines.is_up(i, p)
                && lines.is_powered(cell as usize)
                && !reach[cell as usize]
            {
                stack.push(cell as usize);
            }
        }
    }
    reach
}
