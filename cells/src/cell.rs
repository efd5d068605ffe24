//! One skin cell as a sans-IO state machine.
//!
//! The cell owns no clock, channel or thread. A driver (the discrete-event `network::sim`, or the
//! tokio `network::actors`) calls [`Cell::handle`] with the current time and an [`Input`], then drains
//! [`Cell::poll_transmit`] and asks [`Cell::poll_timeout`] when to come back. Sensor values enter
//! through [`Input::Sense`] when [`Cell::next_sample_ns`] is due.
//!
//! # Ports
//! Four ports sit on four of the hexagon's six edges: with edge k facing 60°·k in the patch frame,
//! port 0 = edge 0, port 1 = edge 1, port 2 = edge 3, port 3 = edge 4 (edges 2 and 5 have none).
//! The port facing port p of a neighbour is (p + 2) mod 4.
//!
//! # Self-organization (001 §2.2.2), four phases, all distributed
//! 1. *Active ports*: at boot (and when a link comes up) the cell sends `Probe` on all ports; any
//!    packet received on a port marks it active; an interface answers with `ProbeAck{interface}`.
//! 2. *Trees*: interfaces advertise `Tree{hops 0, epoch}`; a cell adopts the port with the fewest hops
//!    to a sink as its master port (a breadth-first tree rooted at each interface port) and advertises
//!    its own distance on its other ports. A newer `epoch` replaces the old tree outright.
//! 3. *IDs*: once its tree has been quiet for a settle time, the cell sends `IdRequest` up the tree;
//!    every cell on the way prepends the port it came in on, so the host's `IdAssign` can travel back
//!    down that source route. A stored ID (non-volatile) is proposed and kept.
//! 4. *Neighbours*: with an ID the cell says `Hello` on all active ports, learns its neighbours' IDs
//!    per port and sends a `NeighborReport` up; any later change sends a new one.
//!
//! On a broken link the cell drops that port; if it was the master port the cell is detached until
//! the host, told by the neighbour report of the cell on the other side, starts a new tree epoch.
//! IDs stay in non-volatile memory, so re-organization keeps them.

use serde::{Deserialize, Serialize};

use crate::events::{FORCE_THRESHOLDS, LevelTracker, PROXIMITY_THRESHOLDS};
use crate::nvm::Nvm;
use crate::packet::{Body, ID_INTERFACE, ID_NONE, Kind, Mode, Packet, Route, SampleBody, Wire};
use crate::scheduler::{OWN, Queued, RoundRobin, Trace};
use crate::sensors::{
    AccelRange, Adc, Codes, NoiseConfig, Stimulus, force_from_code, force_normalized,
    proximity_from_code,
};

/// Number of ports per cell (001 Table 2).
pub const PORTS: usize = 4;
/// Hop count meaning "no way to an interface".
pub const HOPS_NONE: u16 = u16::MAX;

/// The port on a neighbour that faces port `p` of this cell.
pub const fn opposite_port(p: u8) -> u8 {
    (p + 2) % 4
}

/// Hexagon edge (0..6, edge k faces 60°·k) that carries port `p`.
pub const fn port_edge(p: u8) -> u8 {
    [0, 1, 3, 4][p as usize & 3]
}

/// Port on hexagon edge `e`, if that edge has one.
pub const fn edge_port(e: u8) -> Option<u8> {
    match e % 6 {
        0 => Some(0),
        1 => Some(1),
        3 => Some(2),
        4 => Some(3),
        _ => None,
    }
}

/// Firmware settings and timing of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CellConfig {
    /// Time to send one packet on a port (from the link model: 20 bytes × framing / bit rate).
    pub airtime_ns: u64,
    /// Time from full reception (or creation) of a packet to its being ready to send.
    pub processing_ns: u64,
    /// Capacity of each of the five input queues, in packets.
    pub queue_capacity: usize,
    /// Oscillator error of this cell, parts per million (stretches its sampling period).
    pub drift_ppm: f64,
    /// Probes sent at boot, and the time between them.
    pub probes: u8,
    pub probe_interval_ns: u64,
    /// Quiet time of the tree before asking for an ID.
    pub id_settle_ns: u64,
    /// Spread of ID requests after the settle time (a serial-derived delay in [0, jitter)), so the
    /// requests of a whole patch do not arrive at the interface cell at once.
    pub id_jitter_ns: u64,
    /// Until streaming starts, repeat the neighbour report this often (a lost report would
    /// otherwise leave the host's map incomplete for ever).
    pub report_refresh_ns: u64,
    /// Time before an unanswered ID request is repeated.
    pub id_retry_ns: u64,
    /// Longest wait for neighbours' IDs before reporting the neighbour list anyway.
    pub report_wait_ns: u64,
    /// Debounce of follow-up neighbour reports.
    pub report_debounce_ns: u64,
    pub noise: NoiseConfig,
    pub accel_range: AccelRange,
}

impl Default for CellConfig {
    fn default() -> Self {
        Self {
            airtime_ns: 50_000,
            processing_ns: 25_000,
            queue_capacity: 32,
            drift_ppm: 0.0,
            probes: 3,
            probe_interval_ns: 200_000,
            id_settle_ns: 1_000_000,
            id_jitter_ns: 4_000_000,
            report_refresh_ns: 50_000_000,
            id_retry_ns: 10_000_000,
            report_wait_ns: 5_000_000,
            report_debounce_ns: 300_000,
            noise: NoiseConfig::default(),
            accel_range: AccelRange::G2,
        }
    }
}

/// State of one port as the cell sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PortState {
    /// Nothing heard yet.
    Unknown,
    /// A cell answers on it.
    Active,
    /// An interface answers on it.
    Interface,
    /// The link broke (physical layer reported it).
    Down,
}

/// Something that happens to a cell.
#[derive(Debug, Clone, Copy)]
pub enum Input<'a> {
    /// A packet fully received on a port.
    Packet {
        port: u8,
        wire: &'a Wire,
        trace: Trace,
    },
    /// The physical layer sees a line on this port (power-up of a neighbour, reconnection).
    LinkUp { port: u8 },
    /// The physical layer lost the line on this port (break detected).
    LinkDown { port: u8 },
    /// Sensor values at the sampling instant announced by [`Cell::next_sample_ns`].
    Sense(&'a Stimulus),
    /// A timer announced by [`Cell::poll_timeout`] is due.
    Timer,
}

/// A packet the cell sends now, on every port of `ports` (bit mask); the engine is busy until
/// `now + airtime`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transmit {
    pub wire: Wire,
    pub ports: u8,
    pub trace: Trace,
}

/// Counters of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CellStats {
    /// Packets dropped because an input queue was full, per source (ports 0–3, own).
    pub queue_drops: [u64; 5],
    /// Upward packets dropped for lack of a master port.
    pub no_route_drops: u64,
    /// Received packets that failed to decode.
    pub decode_errors: u64,
    /// Packets lost in queues when a link broke or the cell reset.
    pub purged: u64,
    pub forwarded: u64,
    pub originated: u64,
    pub samples: u64,
    pub events: u64,
    pub tree_changes: u64,
}

/// One skin cell.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Cell {
    cfg: CellConfig,
    nvm: Nvm,
    adc: Adc,
    ports: [PortState; PORTS],
    neighbor_ids: [u16; PORTS],
    master: Option<u8>,
    hops: u16,
    sink: u16,
    epoch: u16,
    tree_changed_ns: Option<u64>,
    id_confirmed: bool,
    id_request_due_ns: Option<u64>,
    report_due_ns: Option<u64>,
    report_deadline_ns: Option<u64>,
    refresh_due_ns: Option<u64>,
    link_lost_pending: bool,
    lost_retry_due_ns: Option<u64>,
    reported: Option<([u16; PORTS], u16, Option<u8>)>,
    probes_left: u8,
    probe_due_ns: Option<u64>,
    mode: Option<Mode>,
    sample_period_ns: u64,
    accel_period_ns: u64,
    temp_period_ns: u64,
    next_sample_ns: Option<u64>,
    next_fp_ns: u64,
    next_accel_ns: u64,
    next_temp_ns: u64,
    ticks_origin_ns: u64,
    last_broadcast: Option<u16>,
    seq: u8,
    sched: RoundRobin,
    busy_until_ns: u64,
    force_level: LevelTracker,
    proximity_level: LevelTracker,
    last_codes: Codes,
    stats: CellStats,
    powered: bool,
}

impl Cell {
    /// A cell with the given non-volatile memory, powered off until [`Cell::boot`].
    pub fn new(cfg: CellConfig, nvm: Nvm, adc_seed: u64) -> Self {
        Self {
            adc: Adc::new(cfg.noise, cfg.accel_range, adc_seed),
            sched: RoundRobin::new(cfg.queue_capacity),
            cfg,
            nvm,
            ports: [PortState::Unknown; PORTS],
            neighbor_ids: [ID_NONE; PORTS],
            master: None,
            hops: HOPS_NONE,
            sink: 0,
            epoch: 0,
            tree_changed_ns: None,
            id_confirmed: false,
            id_request_due_ns: None,
            report_due_ns: None,
            report_deadline_ns: None,
            refresh_due_ns: None,
            link_lost_pending: false,
            lost_retry_due_ns: None,
            reported: None,
            probes_left: 0,
            probe_due_ns: None,
            mode: None,
            sample_period_ns: 4_000_000,
            accel_period_ns: 4_000_000,
            temp_period_ns: 1_000_000_000 / 7,
            next_sample_ns: None,
            next_fp_ns: 0,
            next_accel_ns: 0,
            next_temp_ns: 0,
            ticks_origin_ns: 0,
            last_broadcast: None,
            seq: 0,
            busy_until_ns: 0,
            force_level: LevelTracker::new(FORCE_THRESHOLDS),
            proximity_level: LevelTracker::new(PROXIMITY_THRESHOLDS),
            last_codes: Codes::default(),
            stats: CellStats::default(),
            powered: false,
        }
    }

    /// Power on: clear RAM state (non-volatile memory survives) and start probing the ports.
    pub fn boot(&mut self, now_ns: u64) {
        let purged = self.sched.clear() as u64;
        let (cfg, nvm, adc, stats) = (self.cfg, self.nvm, self.adc.clone(), self.stats);
        *self = Cell::new(cfg, nvm, 0);
        self.adc = adc;
        self.stats = stats;
        self.stats.purged += purged;
        self.powered = true;
        self.ticks_origin_ns = now_ns;
        self.probes_left = self.cfg.probes;
        self.probe_due_ns = Some(now_ns);
    }

    /// Power off (a dead cell): it stops doing anything until booted again.
    pub fn power_off(&mut self) {
        self.stats.purged += self.sched.clear() as u64;
        self.powered = false;
        self.next_sample_ns = None;
    }

    #[inline]
    pub fn is_powered(&self) -> bool {
        self.powered
    }
    pub fn nvm(&self) -> &Nvm {
        &self.nvm
    }
    pub fn id(&self) -> u16 {
        self.nvm.id
    }
    /// Store `id` in non-volatile memory, as an earlier self-organization did (a skin that was
    /// organized and calibrated before keeps its IDs): the cell asks the host for it at boot, and
    /// a host that has not given it to another cell confirms it.
    pub fn remember_id(&mut self, id: u16) {
        self.nvm.id = id;
    }
    pub fn master(&self) -> Option<u8> {
        self.master
    }
    pub fn hops(&self) -> u16 {
        self.hops
    }
    pub fn epoch(&self) -> u16 {
        self.epoch
    }
    pub fn ports(&self) -> [PortState; PORTS] {
        self.ports
    }
    pub fn neighbor_ids(&self) -> [u16; PORTS] {
        self.neighbor_ids
    }
    pub fn mode(&self) -> Option<Mode> {
        self.mode
    }
    pub fn config(&self) -> &CellConfig {
        &self.cfg
    }
    pub fn last_codes(&self) -> Codes {
        self.last_codes
    }
    #[inline]
    pub fn stats(&self) -> CellStats {
        let mut s = self.stats;
        s.queue_drops = self.sched.dropped();
        s
    }
    /// Store a calibration in non-volatile memory (measured by [`Cell::tare`]).
    pub fn set_calibration(&mut self, cal: crate::sensors::Calibration) {
        self.nvm.calibration = cal;
    }
    /// Tare the sensors at rest and store the offsets.
    pub fn tare(&mut self, samples: usize) {
        self.nvm.calibration = self.adc.tare(samples);
    }

    /// When the next sensor sample is due (the driver then passes [`Input::Sense`]).
    #[inline]
    pub fn next_sample_ns(&self) -> Option<u64> {
        if self.powered {
            self.next_sample_ns
        } else {
            None
        }
    }

    /// When the cell wants to be called again (timers, or a packet becoming ready to send).
    #[inline]
    pub fn poll_timeout(&self) -> Option<u64> {
        if !self.powered {
            return None;
        }
        let engine = self
            .sched
            .next_eligible_ns()
            .map(|t| t.max(self.busy_until_ns));
        let due = |t: Option<u64>| t.unwrap_or(u64::MAX);
        let next = due(engine)
            .min(due(self.probe_due_ns))
            .min(due(self.id_request_due_ns))
            .min(due(self.report_due_ns))
            .min(due(self.report_deadline_ns))
            .min(due(self.refresh_due_ns))
            .min(due(self.lost_retry_due_ns));
        // u64::MAX is never a wanted instant (it is 584 years of simulated time)
        (next != u64::MAX).then_some(next)
    }

    /// The next packet to put on the wire now, if the engine is free and one is ready.
    #[inline]
    pub fn poll_transmit(&mut self, now_ns: u64) -> Option<Transmit> {
        if !self.powered || now_ns < self.busy_until_ns {
            return None;
        }
        let (_, q) = self.sched.pop_eligible(now_ns)?;
        self.busy_until_ns = now_ns + self.cfg.airtime_ns;
        Some(Transmit {
            wire: q.wire,
            ports: q.ports,
            trace: q.trace,
        })
    }

    /// The engine's next transmission, decided now although it starts later at `t`, when nothing
    /// that can still happen before `t` could change the choice. The engine serves at
    /// `t = max(earliest eligible, busy until)`, and a packet that enters a queue after `now_ns`
    /// (a reception, a sample, a timer's message) is eligible only a processing delay later, i.e.
    /// after `now_ns + processing`. So for `t ≤ now_ns + processing` the round-robin choice at `t`
    /// is already the one made now — up to a packet entering in this same nanosecond, which then
    /// waits for the committed one (the cell serves in order of reception). A driver may put the
    /// result on the wire at `t` and skip waking the cell for it; it must not when links or cells
    /// can fail before `t` (a failure purges queues, and the packet would already be out).
    #[inline]
    pub fn commit_transmit(&mut self, now_ns: u64) -> Option<(u64, Transmit)> {
        if !self.powered {
            return None;
        }
        let t = self.sched.next_eligible_ns()?.max(self.busy_until_ns);
        if t <= now_ns || t > now_ns + self.cfg.processing_ns {
            return None;
        }
        self.poll_transmit(t).map(|tx| (t, tx))
    }

    /// Feed one input.
    pub fn handle(&mut self, now_ns: u64, input: Input<'_>) {
        if !self.powered {
            return;
        }
        match input {
            Input::Packet { port, wire, trace } => self.on_packet(now_ns, port & 3, wire, trace),
            Input::LinkUp { port } => {
                let p = (port & 3) as usize;
                if self.ports[p] == PortState::Down || self.ports[p] == PortState::Unknown {
                    self.ports[p] = PortState::Unknown;
                    let serial = self.nvm.serial;
                    self.send_own(now_ns, 1 << p, ID_NONE, Body::Probe { serial });
                }
            }
            Input::LinkDown { port } => self.on_link_down(now_ns, port & 3),
            Input::Sense(s) => self.on_sense(now_ns, s),
            Input::Timer => {}
        }
        self.run_timers(now_ns);
    }

    fn active_mask(&self) -> u8 {
        let mut m = 0;
        for (p, s) in self.ports.iter().enumerate() {
            if matches!(s, PortState::Active | PortState::Interface) {
                m |= 1 << p;
            }
        }
        m
    }

    fn next_seq(&mut self) -> u8 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    fn send_own(&mut self, now_ns: u64, ports: u8, addr: u16, body: Body) {
        if ports == 0 {
            return;
        }
        let seq = self.next_seq();
        let wire = Packet::new(addr, seq, body).encode();
        let trace = Trace {
            born_ns: now_ns,
            hop_start_ns: now_ns,
            hops: 0,
        };
        let q = Queued {
            wire,
            ports,
            eligible_ns: now_ns + self.cfg.processing_ns,
            trace,
        };
        if self.sched.push(OWN, q) {
            self.stats.originated += 1;
        }
    }

    fn forward(&mut self, now_ns: u64, from_port: u8, ports: u8, wire: Wire, trace: Trace) {
        if ports == 0 {
            return;
        }
        let trace = Trace {
            hop_start_ns: now_ns,
            hops: trace.hops + 1,
            ..trace
        };
        let q = Queued {
            wire,
            ports,
            eligible_ns: now_ns + self.cfg.processing_ns,
            trace,
        };
        if self.sched.push(from_port as usize, q) {
            self.stats.forwarded += 1;
        }
    }

    fn mark_active(&mut self, port: u8, interface: bool) {
        let p = port as usize;
        if interface {
            self.ports[p] = PortState::Interface;
            self.neighbor_ids[p] = ID_INTERFACE;
        } else if self.ports[p] != PortState::Interface {
            self.ports[p] = PortState::Active;
        }
    }

    fn on_packet(&mut self, now_ns: u64, port: u8, wire: &Wire, trace: Trace) {
        // Relayed kinds (the bulk of the traffic) go up without unpacking their bodies.
        match Packet::check_relayed(wire) {
            Ok(Some(_)) => {
                let was_unknown = matches!(
                    self.ports[port as usize],
                    PortState::Unknown | PortState::Down
                );
                self.mark_active(port, false);
                if was_unknown {
                    self.on_port_discovered(now_ns, port);
                }
                self.route_up(now_ns, port, *wire, trace);
                return;
            }
            Ok(None) => {}
            Err(_) => {
                self.stats.decode_errors += 1;
                return;
            }
        }
        let pkt = match Packet::decode(wire) {
            Ok(p) => p,
            Err(_) => {
                self.stats.decode_errors += 1;
                return;
            }
        };
        let was_unknown = matches!(
            self.ports[port as usize],
            PortState::Unknown | PortState::Down
        );
        match pkt.body {
            Body::ProbeAck {
                interface: true, ..
            } => self.mark_active(port, true),
            _ => self.mark_active(port, false),
        }
        if was_unknown {
            self.on_port_discovered(now_ns, port);
        }
        match pkt.body {
            Body::Probe { .. } => {
                let serial = self.nvm.serial;
                self.send_own(
                    now_ns,
                    1 << port,
                    ID_NONE,
                    Body::ProbeAck {
                        serial,
                        interface: false,
                    },
                );
            }
            Body::ProbeAck { .. } => {}
            Body::Tree { hops, sink, epoch } => self.on_tree(now_ns, port, hops, sink, epoch),
            Body::Poison => {}
            Body::TreeQuery => self.advertise(now_ns, 1 << port),
            Body::Hello => {
                let p = port as usize;
                if self.neighbor_ids[p] != pkt.addr {
                    self.neighbor_ids[p] = pkt.addr;
                    self.neighbors_changed(now_ns);
                }
            }
            Body::IdAssign { serial, mut route } => {
                if route.len == 0 {
                    if serial == self.nvm.serial {
                        self.on_id(now_ns, pkt.addr);
                    }
                } else if let Some(out) = route.pop_front() {
                    let fwd =
                        Packet::new(pkt.addr, pkt.seq, Body::IdAssign { serial, route }).encode();
                    self.forward(now_ns, port, 1 << out, fwd, trace);
                }
            }
            Body::IdRequest { serial, mut route } => {
                // record the port the request came in on, nearest-to-interface hop first
                if self.master.is_some() && route.prepend(port) {
                    let fwd =
                        Packet::new(pkt.addr, pkt.seq, Body::IdRequest { serial, route }).encode();
                    self.route_up(now_ns, port, fwd, trace);
                } else {
                    self.stats.no_route_drops += 1;
                }
            }
            Body::NeighborReport { .. } | Body::Sample(_) | Body::Event { .. } => {
                self.route_up(now_ns, port, *wire, trace);
            }
            Body::Start {
                mode,
                rate_hz,
                temp_rate_hz,
                accel_rate_hz,
            } => {
                if self.accept_broadcast(port, pkt.addr) {
                    self.start(now_ns, mode, rate_hz, temp_rate_hz, accel_rate_hz);
                    let down = self.active_mask() & !(1 << port) & !self.interface_mask();
                    self.forward(now_ns, port, down, *wire, trace);
                }
            }
            Body::Sync { .. } => {
                if self.accept_broadcast(port, pkt.addr) {
                    let down = self.active_mask() & !(1 << port) & !self.interface_mask();
                    self.forward(now_ns, port, down, *wire, trace);
                }
            }
        }
    }

    fn interface_mask(&self) -> u8 {
        let mut m = 0;
        for (p, s) in self.ports.iter().enumerate() {
            if *s == PortState::Interface {
                m |= 1 << p;
            }
        }
        m
    }

    /// Broadcasts flow down the trees: taken only from the master port, once per number.
    fn accept_broadcast(&mut self, port: u8, number: u16) -> bool {
        if self.master != Some(port) {
            return false;
        }
        let newer = match self.last_broadcast {
            None => true,
            Some(last) => (number.wrapping_sub(last) as i16) > 0,
        };
        if newer {
            self.last_broadcast = Some(number);
        }
        newer
    }

    fn route_up(&mut self, now_ns: u64, from_port: u8, wire: Wire, trace: Trace) {
        match self.master {
            Some(m) if m != from_port => self.forward(now_ns, from_port, 1 << m, wire, trace),
            _ => self.stats.no_route_drops += 1,
        }
    }

    fn on_port_discovered(&mut self, now_ns: u64, port: u8) {
        // tell the newcomer what we know: our distance and our ID
        if self.master.is_some() {
            self.advertise(now_ns, 1 << port);
        }
        if self.id_confirmed {
            let id = self.nvm.id;
            self.send_own(now_ns, 1 << port, id, Body::Hello);
        }
        self.neighbors_changed(now_ns);
    }

    fn advertise(&mut self, now_ns: u64, ports: u8) {
        if self.master.is_none() {
            return;
        }
        let body = Body::Tree {
            hops: self.hops,
            sink: self.sink,
            epoch: self.epoch,
        };
        let ports = ports & !self.interface_mask();
        self.send_own(now_ns, ports, self.nvm.id, body);
    }

    /// Phase 2: adopt the port nearest to a sink (001 §2.2.2, Figure 7 "set master ports").
    fn on_tree(&mut self, now_ns: u64, port: u8, hops: u16, sink: u16, epoch: u16) {
        let offered = hops.saturating_add(1);
        let newer = (epoch.wrapping_sub(self.epoch) as i16) > 0
            || self.master.is_none() && epoch == self.epoch;
        let same_epoch = epoch == self.epoch;
        let better = same_epoch && self.master.is_some() && offered < self.hops;
        let master_moved = same_epoch && self.master == Some(port) && offered != self.hops;
        if !(newer || better || master_moved) {
            return;
        }
        if (epoch.wrapping_sub(self.epoch) as i16) < 0 {
            return; // an advertisement from an older tree
        }
        let changed = self.master != Some(port) || self.hops != offered;
        let new_epoch = epoch != self.epoch;
        self.master = Some(port);
        self.hops = offered;
        self.sink = sink;
        self.epoch = epoch;
        if changed || new_epoch {
            // a new epoch floods the whole network even where the tree stays the same
            let others = self.active_mask() & !(1 << port);
            self.advertise(now_ns, others);
        }
        if new_epoch {
            // the host has re-organized: our link-lost flag has been heard
            self.link_lost_pending = false;
            self.lost_retry_due_ns = None;
        }
        if new_epoch && self.id_confirmed {
            // a re-organization: reports sent while the old trees were broken may have been lost,
            // so every cell tells the host its neighbours again
            self.reported = None;
            // spread over 10 ms: every cell of the network reports at once otherwise
            let due = now_ns + self.cfg.report_debounce_ns + self.jitter_ns(10_000_000);
            self.report_due_ns = Some(self.report_due_ns.map_or(due, |d| d.min(due)));
        }
        if changed {
            self.stats.tree_changes += 1;
            self.tree_changed_ns = Some(now_ns);
            if !self.id_confirmed {
                // settle, plus a jitter fixed by the serial so that requests do not all arrive at once
                let due = now_ns + self.cfg.id_settle_ns + self.jitter_ns(self.cfg.id_jitter_ns);
                self.id_request_due_ns = Some(due);
            } else {
                self.neighbors_changed(now_ns);
            }
        }
    }

    /// Phase 3 result: the host gave (or confirmed) our ID.
    fn on_id(&mut self, now_ns: u64, id: u16) {
        if id == ID_NONE || id == ID_INTERFACE || id == u16::MAX {
            return;
        }
        self.nvm.id = id;
        self.id_confirmed = true;
        self.id_request_due_ns = None;
        let all = self.active_mask() & !self.interface_mask();
        self.send_own(now_ns, all, id, Body::Hello);
        self.report_deadline_ns = Some(now_ns + self.cfg.report_wait_ns);
        self.neighbors_changed(now_ns);
    }

    /// A delay in [0, span) fixed by the serial number (and varied by the sequence counter).
    fn jitter_ns(&self, span_ns: u64) -> u64 {
        let h = (u64::from(self.nvm.serial) ^ (u64::from(self.seq) << 32))
            .wrapping_mul(0x9E37_79B9_7F4A_7C15);
        (h >> 17) % span_ns.max(1)
    }

    fn neighbors_changed(&mut self, now_ns: u64) {
        if self.id_confirmed {
            let due =
                now_ns + self.cfg.report_debounce_ns + self.jitter_ns(self.cfg.report_debounce_ns);
            self.report_due_ns = Some(self.report_due_ns.map_or(due, |d| d.min(due)));
        }
    }

    fn neighbor_list_complete(&self) -> bool {
        self.ports
            .iter()
            .zip(self.neighbor_ids.iter())
            .all(|(s, &id)| match s {
                PortState::Active => id != ID_NONE,
                _ => true,
            })
    }

    fn send_report(&mut self, now_ns: u64) {
        let Some(m) = self.master else { return };
        let mut neighbors = [ID_NONE; PORTS];
        for (p, n) in neighbors.iter_mut().enumerate() {
            *n = match self.ports[p] {
                PortState::Interface => ID_INTERFACE,
                PortState::Active => self.neighbor_ids[p],
                _ => ID_NONE,
            };
        }
        let key = (neighbors, self.hops, self.master);
        let refresh = self.mode.is_none() && self.refresh_due_ns.is_some_and(|t| now_ns >= t);
        let lost_retry =
            self.link_lost_pending && self.lost_retry_due_ns.is_some_and(|t| now_ns >= t);
        if self.reported == Some(key) && !refresh && !lost_retry {
            return;
        }
        if self.link_lost_pending {
            // repeat until the host answers with a new epoch
            self.lost_retry_due_ns = Some(now_ns + 20_000_000 + self.jitter_ns(5_000_000));
        }
        self.reported = Some(key);
        self.refresh_due_ns = self.mode.is_none().then(|| {
            now_ns + self.cfg.report_refresh_ns + self.jitter_ns(self.cfg.report_refresh_ns / 4)
        });
        let link_lost = self.link_lost_pending;
        let body = Body::NeighborReport {
            neighbors,
            hops: self.hops,
            master: m,
            serial: self.nvm.serial,
            link_lost,
        };
        let id = self.nvm.id;
        self.send_own(now_ns, 1 << m, id, body);
    }

    fn on_link_down(&mut self, now_ns: u64, port: u8) {
        let p = port as usize;
        if self.ports[p] == PortState::Down {
            return;
        }
        self.ports[p] = PortState::Down;
        self.neighbor_ids[p] = ID_NONE;
        if self.id_confirmed {
            self.link_lost_pending = true;
        }
        self.stats.purged += self.sched.purge_port(port) as u64;
        if self.master == Some(port) {
            // detached: wait for a new tree epoch from the host (the cell on the other side reports)
            self.master = None;
            self.hops = HOPS_NONE;
            self.stats.tree_changes += 1;
            self.reported = None;
        }
        self.neighbors_changed(now_ns);
    }

    fn start(
        &mut self,
        now_ns: u64,
        mode: Mode,
        rate_hz: u16,
        temp_rate_hz: u8,
        accel_rate_hz: u16,
    ) {
        // the host repeats its start after a reorganization, for cells that booted again; a
        // cell already streaming keeps its sampling phase
        if self.mode == Some(mode) && self.next_sample_ns.is_some() {
            return;
        }
        self.mode = Some(mode);
        self.refresh_due_ns = None;
        let drift = 1.0 + self.cfg.drift_ppm * 1e-6;
        let period = |hz: f64| ((1e9 / hz.max(1.0)) * drift).round() as u64;
        self.sample_period_ns = period(f64::from(rate_hz));
        self.accel_period_ns = if accel_rate_hz == 0 {
            self.sample_period_ns
        } else {
            period(f64::from(accel_rate_hz))
        };
        self.temp_period_ns = period(f64::from(temp_rate_hz));
        // a phase within one period, fixed by the serial number, spreads the cells' samples
        let shortest = self.sample_period_ns.min(self.accel_period_ns);
        let phase =
            (u64::from(self.nvm.serial).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) % shortest;
        self.next_fp_ns = now_ns + phase;
        self.next_accel_ns = now_ns + phase;
        self.next_temp_ns = now_ns + phase;
        self.next_sample_ns = Some(now_ns + phase);
    }

    fn ticks(&self, now_ns: u64) -> u16 {
        ((now_ns - self.ticks_origin_ns) / 64_000) as u16
    }

    fn on_sense(&mut self, now_ns: u64, s: &Stimulus) {
        let Some(due) = self.next_sample_ns else {
            return;
        };
        if now_ns < due {
            return;
        }
        // which modalities are due (each has its own rate)
        let fp_fresh = now_ns >= self.next_fp_ns;
        let accel_fresh = now_ns >= self.next_accel_ns;
        let temp_fresh = now_ns >= self.next_temp_ns;
        if fp_fresh {
            self.next_fp_ns += self.sample_period_ns;
        }
        if accel_fresh {
            self.next_accel_ns += self.accel_period_ns;
        }
        if temp_fresh {
            self.next_temp_ns += self.temp_period_ns;
        }
        // packets go out at the instants of the fast modalities; temperature rides along in the first
        // packet after it is due rather than causing packets of its own
        self.next_sample_ns = Some(self.next_fp_ns.min(self.next_accel_ns));
        let codes = self.adc.convert(s, &self.nvm.calibration);
        self.last_codes = codes;
        self.stats.samples += 1;
        if !self.id_confirmed || self.master.is_none() {
            return;
        }
        let id = self.nvm.id;
        let ticks = self.ticks(now_ns);
        let (periodic, events) = match self.mode {
            Some(Mode::Periodic) => (true, false),
            Some(Mode::Events) => (false, true),
            Some(Mode::Both) => (true, true),
            None => (false, false),
        };
        {
            if periodic {
                let fresh = if fp_fresh { 0b0011 } else { 0 }
                    | if accel_fresh { 0b0100 } else { 0 }
                    | if temp_fresh { 0b1000 } else { 0 };
                let body = Body::Sample(SampleBody {
                    ticks,
                    fresh,
                    force: codes.force,
                    proximity: codes.proximity,
                    accel: codes.accel,
                    temperature: codes.temperature,
                });
                let m = self.master.map_or(0, |m| 1 << m);
                self.send_own(now_ns, m, id, body);
            }
            if events && fp_fresh {
                let force_rho = codes
                    .force
                    .iter()
                    .map(|&c| force_normalized(force_from_code(c)))
                    .fold(0.0, f64::max);
                let prox_rho = proximity_from_code(codes.proximity);
                let m = self.master.map_or(0, |m| 1 << m);
                if let Some(level) = self.force_level.update(force_rho) {
                    let value = (force_rho * 65535.0).round() as u16;
                    self.stats.events += 1;
                    self.send_own(
                        now_ns,
                        m,
                        id,
                        Body::Event {
                            modality: 0,
                            level,
                            value,
                            ticks,
                        },
                    );
                }
                if let Some(level) = self.proximity_level.update(prox_rho) {
                    let value = codes.proximity;
                    self.stats.events += 1;
                    self.send_own(
                        now_ns,
                        m,
                        id,
                        Body::Event {
                            modality: 1,
                            level,
                            value,
                            ticks,
                        },
                    );
                }
            }
        }
    }

    fn run_timers(&mut self, now_ns: u64) {
        if let Some(t) = self.probe_due_ns
            && now_ns >= t
        {
            if self.probes_left > 0 {
                self.probes_left -= 1;
                let serial = self.nvm.serial;
                let ports = (0..PORTS as u8)
                    .filter(|&p| self.ports[p as usize] != PortState::Down)
                    .fold(0u8, |m, p| m | 1 << p);
                self.send_own(now_ns, ports, ID_NONE, Body::Probe { serial });
            }
            self.probe_due_ns =
                (self.probes_left > 0).then_some(now_ns + self.cfg.probe_interval_ns);
        }
        if let Some(t) = self.id_request_due_ns
            && now_ns >= t
        {
            if let (Some(m), false) = (self.master, self.id_confirmed) {
                let serial = self.nvm.serial;
                let stored = self.nvm.id;
                self.send_own(
                    now_ns,
                    1 << m,
                    stored,
                    Body::IdRequest {
                        serial,
                        route: Route::default(),
                    },
                );
                self.id_request_due_ns =
                    Some(now_ns + self.cfg.id_retry_ns + self.jitter_ns(self.cfg.id_retry_ns));
            } else {
                self.id_request_due_ns = None;
            }
        }
        let report_now = self.report_due_ns.is_some_and(|t| now_ns >= t)
            && (self.neighbor_list_complete()
                || self.report_deadline_ns.is_none_or(|d| now_ns >= d));
        let deadline_now = self.report_deadline_ns.is_some_and(|t| now_ns >= t);
        if report_now || deadline_now {
            self.report_due_ns = None;
            self.report_deadline_ns = None;
            self.send_report(now_ns);
        }
        if let Some(t) = self.report_due_ns
            && now_ns >= t
        {
            // waiting for neighbours' IDs: look again at the deadline
            self.report_due_ns = self.report_deadline_ns;
        }
        if self.refresh_due_ns.is_some_and(|t| now_ns >= t)
            || self.lost_retry_due_ns.is_some_and(|t| now_ns >= t)
        {
            self.send_report(now_ns);
        }
    }

    /// The packet kind of raw bytes, if they decode (used by drivers for statistics).
    pub fn kind_of(wire: &Wire) -> Option<Kind> {
        Packet::decode(wire).ok().map(|p| p.kind())
    }
}
