//! `sim` — a deterministic discrete-event runtime in simulated nanoseconds.
//!
//! It drives the sans-IO cells and host: every packet occupies its sender's engine for one airtime
//! (serialization per port, 20 bytes × framing bits / bit rate), arrives at the neighbour when its
//! last bit does, and waits in the neighbour's queues for the round-robin engine. Latency and
//! capacity are therefore measured, not assumed. Events at equal times are ordered by insertion, so
//! the same seed and configuration always give the same run.

use std::collections::{HashMap, VecDeque};

use cells::packet::{Body, ID_NONE, Kind, Mode, Packet, Wire};
use cells::scheduler::Trace;
use cells::{Cell, CellConfig, Input, Nvm};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::NetworkConfig;
use crate::host::{Host, HostConfig, HostOutput};
use crate::queue::EventQueue;
use crate::stats::Histogram;
use crate::stimulus::StimulusSource;
use crate::topology::{Peer, PortAt, Topology};

#[derive(Debug, Clone, Copy)]
enum Ev {
    Wake(u32),
    ArriveCell {
        cell: u32,
        port: u8,
        wire: Wire,
        trace: Trace,
        link_gen: u32,
    },
    ArriveInterface {
        iface: u16,
        wire: Wire,
        trace: Trace,
        link_gen: u32,
    },
    InterfaceTxDone(u16),
    HostWake,
    Fault(usize),
    /// The killed cells of fault `usize` are switched on again.
    PowerOn(usize),
    LinkDownNotice {
        cell: u32,
        port: u8,
    },
    InterfaceDown(u16),
}

/// Measurements of one run.
#[derive(Debug, Clone, Default)]
pub struct Measurements {
    /// Per-hop delay of data packets (reception at one node to reception at the next).
    pub per_hop: Histogram,
    /// Sample/event creation to arrival at the host (including the interface's UDP time).
    pub e2e: Histogram,
    /// Data packets delivered to the host while streaming.
    pub delivered_data: u64,
    /// All packets delivered to the host.
    pub delivered_total: u64,
    /// Packets lost on links that broke while they were in flight.
    pub lost_in_flight: u64,
    /// Data packets created by cells while streaming.
    pub data_created: u64,
    /// Busy time of each interface link towards the host while streaming.
    pub interface_busy_ns: Vec<u64>,
    /// Engine busy time of each cell while streaming.
    pub cell_busy_ns: Vec<u64>,
    /// Queue drops in all cells before streaming started (self-organization bursts).
    pub queue_drops_before_stream: u64,
    /// Queue drops in all cells when the first fault struck (None: no fault).
    pub queue_drops_at_first_fault: Option<u64>,
    /// Packets on the wire, all kinds, from boot to the end.
    pub transmissions: u64,
    /// Self-organization packets sent (before streaming).
    pub selforg_transmissions: u64,
    /// Per fault: time from the fault to the first delivery from every affected, still reachable
    /// cell of a packet it created after the fault (None: not all recovered).
    pub recovery_ns: Vec<Option<u64>>,
    /// Per fault: cells whose way to the interface went through a failure.
    pub affected_cells: Vec<usize>,
    /// Per power-cycled cell: (ID, switched on at, first data from it at the host after that).
    pub rejoins: Vec<(u16, u64, Option<u64>)>,
    /// Wake-ups served after a newer one replaced them (the queue's overhead, for profiling).
    pub stale_wakes: u64,
}

/// The cells of a network: serial numbers, oscillator drift and sensor offsets drawn from `seed`,
/// factory tare done. Both runtimes build their cells here, so they run the same firmware.
pub fn build_cells(n: usize, cfg: &NetworkConfig, seed: u64) -> Vec<Cell> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let link = cfg.link;
    let airtime_ns = link.airtime_ns();
    let mut serials = std::collections::HashSet::new();
    (0..n)
        .map(|_| {
            let mut serial: u32 = rng.random();
            while serial == 0 || !serials.insert(serial) {
                serial = rng.random();
            }
            let drift = if link.drift_ppm > 0.0 {
                rng.random_range(-link.drift_ppm..=link.drift_ppm)
            } else {
                0.0
            };
            let cc = CellConfig {
                airtime_ns,
                processing_ns: (link.processing_us * 1000.0).round() as u64,
                queue_capacity: link.queue_capacity.max(1) as usize,
                drift_ppm: drift,
                ..CellConfig::default()
            };
            let mut c = Cell::new(cc, Nvm::blank(serial), rng.random());
            c.tare(8);
            c
        })
        .collect()
}

/// The host settings a network configuration implies.
pub fn host_config(cfg: &NetworkConfig) -> HostConfig {
    HostConfig {
        mode: cfg.stream.mode,
        rate_hz: cfg.stream.rate_hz.round().clamp(1.0, 65_535.0) as u16,
        temp_rate_hz: cfg.stream.temp_rate_hz.round().clamp(1.0, 255.0) as u8,
        accel_rate_hz: cfg
            .stream
            .accel_rate_hz
            .map_or(0, |r| r.round().clamp(1.0, 65_535.0) as u16),
        organize_timeout_ns: (cfg.stream.organize_timeout_s * 1e9) as u64,
        sync_rate_hz: cfg.load.sync_rate_hz,
        ..HostConfig::default()
    }
}

/// The simulated network.
#[derive(Clone)]
pub struct Sim {
    pub topo: Topology,
    pub cells: Vec<Cell>,
    pub host: Host,
    cfg: NetworkConfig,
    queue: EventQueue<Ev>,
    now_ns: u64,
    /// Per cell: when it next needs to run (u64::MAX: nothing requested).
    wake_at: Vec<u64>,
    /// Per cell: the times of its `Wake` events in the queue (a handful at most), so that a
    /// wake-up already queued is reused instead of scheduled again.
    wakes_queued: Vec<Vec<u64>>,
    host_wake_at: u64,
    link_gen: Vec<[u32; 4]>,
    link_up: Vec<[bool; 4]>,
    iface_queue: Vec<VecDeque<(Wire, Trace)>>,
    iface_busy: Vec<bool>,
    iface_link_gen: Vec<u32>,
    airtime_ns: u64,
    udp_ns: u64,
    break_detect_ns: u64,
    streaming_since: Option<u64>,
    faults_scheduled: bool,
    pending_faults: Vec<(usize, Vec<u32>)>,
    affected_first_delivery: Vec<HashMap<u32, Option<u64>>>,
    fault_times: Vec<u64>,
    pub m: Measurements,
    events_processed: u64,
}

impl Sim {
    /// Build cells (serials, oscillator drift and sensor offsets drawn from `seed`, factory tare
    /// done) and the host for a topology.
    pub fn new(topo: Topology, cfg: &NetworkConfig, seed: u64) -> Self {
        let link = cfg.link;
        let airtime_ns = link.airtime_ns();
        let cells = build_cells(topo.cell_count(), cfg, seed);
        let host_cfg = host_config(cfg);
        let n = topo.cell_count();
        let k = topo.interfaces.len();
        Sim {
            host: Host::new(host_cfg, k),
            cells,
            cfg: cfg.clone(),
            queue: EventQueue::new(),
            now_ns: 0,
            wake_at: vec![u64::MAX; n],
            wakes_queued: vec![Vec::new(); n],
            host_wake_at: u64::MAX,
            link_gen: vec![[0; 4]; n],
            link_up: vec![[true; 4]; n],
            iface_queue: vec![VecDeque::new(); k],
            iface_busy: vec![false; k],
            iface_link_gen: vec![0; k],
            airtime_ns,
            udp_ns: link.interface_udp_ns.round() as u64,
            break_detect_ns: (link.break_detect_us * 1000.0).round() as u64,
            streaming_since: None,
            faults_scheduled: false,
            pending_faults: Vec::new(),
            affected_first_delivery: Vec::new(),
            fault_times: Vec::new(),
            m: Measurements {
                interface_busy_ns: vec![0; k],
                cell_busy_ns: vec![0; n],
                ..Default::default()
            },
            events_processed: 0,
            topo,
        }
    }

    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }
    pub fn streaming_since(&self) -> Option<u64> {
        self.streaming_since
    }
    /// Events scheduled and not yet served.
    pub fn pending_events(&self) -> usize {
        self.queue.len()
    }
    pub fn events_processed(&self) -> u64 {
        self.events_processed
    }
    pub fn airtime_ns(&self) -> u64 {
        self.airtime_ns
    }
    pub fn udp_ns(&self) -> u64 {
        self.udp_ns
    }
    pub fn is_link_up(&self, at: PortAt) -> bool {
        self.link_up[at.cell as usize][at.port as usize]
    }
    pub fn fault_times(&self) -> &[u64] {
        &self.fault_times
    }

    #[inline]
    fn push(&mut self, t: u64, ev: Ev) {
        self.queue.push(t, ev);
    }

    /// Power everything up at t = 0.
    pub fn boot(&mut self) {
        for c in 0..self.cells.len() {
            self.cells[c].boot(0);
            self.schedule_cell(c as u32);
        }
        self.host.boot(0);
        self.schedule_host();
    }

    fn schedule_cell(&mut self, c: u32) {
        let cell = &self.cells[c as usize];
        let next = match (cell.poll_timeout(), cell.next_sample_ns()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        if let Some(t) = next {
            let t = t.max(self.now_ns);
            let ci = c as usize;
            if t < self.wake_at[ci] || self.wake_at[ci] < self.now_ns {
                self.wake_at[ci] = t;
                // A cell typically has its next sampling instant queued when a packet makes it
                // wake earlier; once the packet is out it wants that instant again — reuse it.
                if !self.wakes_queued[ci].contains(&t) {
                    self.wakes_queued[ci].push(t);
                    self.push(t, Ev::Wake(c));
                }
            }
        }
    }

    fn schedule_host(&mut self) {
        if let Some(t) = self.host.poll_timeout() {
            let t = t.max(self.now_ns);
            if t < self.host_wake_at || self.host_wake_at < self.now_ns {
                self.host_wake_at = t;
                self.push(t, Ev::HostWake);
            }
        }
        while let Some((k, wire, trace)) = self.host.poll_send() {
            if let Some(q) = self.iface_queue.get_mut(k as usize) {
                q.push_back((wire, trace));
            }
            self.kick_interface(k);
        }
    }

    fn kick_interface(&mut self, k: u16) {
        let ki = k as usize;
        if self.iface_busy[ki] {
            return;
        }
        let Some((wire, trace)) = self.iface_queue[ki].pop_front() else {
            return;
        };
        let at = self.topo.interfaces[ki];
        self.iface_busy[ki] = true;
        let t = self.now_ns + self.airtime_ns;
        self.m.transmissions += 1;
        if self.link_up[at.cell as usize][at.port as usize] {
            let trace = Trace {
                hop_start_ns: self.now_ns,
                ..trace
            };
            let link_gen = self.link_gen[at.cell as usize][at.port as usize];
            self.push(
                t,
                Ev::ArriveCell {
                    cell: at.cell,
                    port: at.port,
                    wire,
                    trace,
                    link_gen,
                },
            );
        }
        self.push(t, Ev::InterfaceTxDone(k));
    }

    fn run_cell(&mut self, c: u32, src: &mut dyn StimulusSource) {
        let now = self.now_ns;
        let ci = c as usize;
        if self.cells[ci].next_sample_ns().is_some_and(|t| t <= now) {
            let s = src.stimulus(c, now);
            let before = self.cells[ci].stats().originated;
            self.cells[ci].handle(now, Input::Sense(&s));
            if self.streaming_since.is_some() {
                self.m.data_created += self.cells[ci].stats().originated - before;
            }
        }
        self.cells[ci].handle(now, Input::Timer);
        self.drain_cell(c);
    }

    fn drain_cell(&mut self, c: u32) {
        let now = self.now_ns;
        let ci = c as usize;
        while let Some(tx) = self.cells[ci].poll_transmit(now) {
            self.put_on_wire(ci, now, &tx);
        }
        // The next transmission, if the cell can decide it already (`Cell::commit_transmit`):
        // one event per hop instead of a reception and a wake-up for the end of processing.
        // Not while faults may strike (a failure before the start would purge the packet) nor
        // before streaming (the counters split self-organization from streaming by send time).
        if self.topo.faults.is_empty()
            && self.streaming_since.is_some()
            && let Some((t, tx)) = self.cells[ci].commit_transmit(now)
        {
            self.put_on_wire(ci, t, &tx);
        }
        self.schedule_cell(c);
    }

    /// Cell `ci` starts sending `tx` at `start_ns`: arrivals one airtime later on its ports.
    fn put_on_wire(&mut self, ci: usize, start_ns: u64, tx: &cells::Transmit) {
        self.m.transmissions += 1;
        if self.streaming_since.is_none() {
            self.m.selforg_transmissions += 1;
        } else {
            self.m.cell_busy_ns[ci] += self.airtime_ns;
        }
        let t = start_ns + self.airtime_ns;
        // the ports of the mask in ascending order
        let mut ports = tx.ports & 0x0F;
        while ports != 0 {
            let p = ports.trailing_zeros() as usize;
            ports &= ports - 1;
            if !self.link_up[ci][p] {
                continue;
            }
            let link_gen = self.link_gen[ci][p];
            match self.topo.peers[ci][p] {
                Peer::Cell { cell, port } => self.push(
                    t,
                    Ev::ArriveCell {
                        cell,
                        port,
                        wire: tx.wire,
                        trace: tx.trace,
                        link_gen,
                    },
                ),
                Peer::Interface(k) => {
                    if self.streaming_since.is_some() {
                        self.m.interface_busy_ns[k as usize] += self.airtime_ns;
                    }
                    self.push(
                        t,
                        Ev::ArriveInterface {
                            iface: k,
                            wire: tx.wire,
                            trace: tx.trace,
                            link_gen,
                        },
                    )
                }
                Peer::None => {}
            }
        }
    }

    fn is_data(wire: &Wire) -> bool {
        wire[0] == Kind::Sample as u8 || wire[0] == Kind::Event as u8
    }

    fn record_hop(&mut self, wire: &Wire, trace: &Trace) {
        if self.streaming_since.is_some_and(|s| trace.born_ns >= s) && Self::is_data(wire) {
            self.m.per_hop.record(self.now_ns - trace.hop_start_ns);
        }
    }

    /// Run until the host starts streaming (the network is organized) or `timeout_ns` passes.
    pub fn organize(&mut self, timeout_ns: u64) -> Option<u64> {
        let mut t = self.now_ns;
        while self.streaming_since.is_none() && t < timeout_ns {
            t += 1_000_000;
            self.run_until(t, &mut crate::stimulus::AtRest);
        }
        self.streaming_since
    }

    /// Process events until simulated time `until_ns` (inclusive) or until nothing is left.
    pub fn run_until(&mut self, until_ns: u64, src: &mut dyn StimulusSource) {
        while let Some((t, ev)) = self.queue.pop_at_most(until_ns) {
            self.now_ns = t;
            self.events_processed += 1;
            match ev {
                Ev::Wake(c) => {
                    let q = &mut self.wakes_queued[c as usize];
                    if let Some(i) = q.iter().position(|&w| w == t) {
                        q.swap_remove(i);
                    }
                    if self.wake_at[c as usize] == t {
                        self.wake_at[c as usize] = u64::MAX;
                        self.run_cell(c, src);
                    } else {
                        self.m.stale_wakes += 1;
                    }
                }
                Ev::ArriveCell {
                    cell,
                    port,
                    wire,
                    trace,
                    link_gen,
                } => {
                    let ci = cell as usize;
                    if !self.link_up[ci][port as usize]
                        || self.link_gen[ci][port as usize] != link_gen
                    {
                        self.m.lost_in_flight += 1;
                        continue;
                    }
                    self.record_hop(&wire, &trace);
                    self.cells[ci].handle(
                        t,
                        Input::Packet {
                            port,
                            wire: &wire,
                            trace,
                        },
                    );
                    self.drain_cell(cell);
                }
                Ev::ArriveInterface {
                    iface,
                    wire,
                    trace,
                    link_gen,
                } => {
                    if self.iface_link_gen[iface as usize] != link_gen {
                        self.m.lost_in_flight += 1;
                        continue;
                    }
                    self.record_hop(&wire, &trace);
                    self.m.delivered_total += 1;
                    let host_t = t + self.udp_ns;
                    if Self::is_data(&wire)
                        && self.streaming_since.is_some_and(|s| trace.born_ns >= s)
                    {
                        self.m.delivered_data += 1;
                        self.m.e2e.record(host_t - trace.born_ns);
                    }
                    self.note_recovery(&wire, &trace, host_t);
                    self.host.handle_packet(host_t, iface, &wire);
                    let was_started = self.host.started_ns();
                    self.host.handle_timer(host_t);
                    self.after_host(was_started);
                    self.schedule_host();
                }
                Ev::InterfaceTxDone(k) => {
                    self.iface_busy[k as usize] = false;
                    self.kick_interface(k);
                }
                Ev::HostWake => {
                    if self.host_wake_at == t {
                        self.host_wake_at = u64::MAX;
                        let was_started = self.host.started_ns();
                        self.host.handle_timer(t);
                        self.after_host(was_started);
                        self.schedule_host();
                    }
                }
                Ev::Fault(i) => self.apply_fault(i),
                Ev::PowerOn(i) => self.power_on(i),
                Ev::LinkDownNotice { cell, port } => {
                    self.cells[cell as usize].handle(t, Input::LinkDown { port });
                    self.drain_cell(cell);
                }
                Ev::InterfaceDown(k) => {
                    self.host.handle_interface_link(t, k, false);
                    self.schedule_host();
                }
            }
        }
        self.now_ns = self
            .now_ns
            .max(until_ns.min(self.queue.peek_t().unwrap_or(until_ns)));
    }

    fn after_host(&mut self, was_started: Option<u64>) {
        if was_started.is_none()
            && let Some(s) = self.host.started_ns()
        {
            self.streaming_since = Some(s);
            self.m.queue_drops_before_stream = self
                .cells
                .iter()
                .map(|c| c.stats().queue_drops.iter().sum::<u64>())
                .sum();
            if !self.faults_scheduled {
                self.faults_scheduled = true;
                for i in 0..self.topo.faults.len() {
                    let at = s + self.topo.faults[i].at_ns;
                    self.push(at, Ev::Fault(i));
                }
            }
        }
    }

    fn note_recovery(&mut self, wire: &Wire, trace: &Trace, host_t: u64) {
        if self.affected_first_delivery.is_empty() {
            return;
        }
        let id = u16::from_le_bytes([wire[1], wire[2]]);
        if id == ID_NONE || !Kind::from_wire_is_upward(wire) {
            return;
        }
        for r in self.m.rejoins.iter_mut() {
            if r.0 == id && r.2.is_none() && trace.born_ns >= r.1 {
                r.2 = Some(host_t - r.1);
            }
        }
        for (fi, map) in self.affected_first_delivery.iter_mut().enumerate() {
            let tf = self.fault_times[fi];
            if trace.born_ns < tf {
                continue;
            }
            if let Some(slot) = map.get_mut(&(id as u32))
                && slot.is_none()
            {
                *slot = Some(host_t - tf);
            }
        }
    }

    /// Cells whose master-port chain towards an interface crosses a broken link or a dead cell.
    fn affected_by(&self, cut: &[PortAt], dead: &[u32]) -> Vec<u32> {
        let mut broken: std::collections::HashSet<(u32, u8)> = std::collections::HashSet::new();
        for &at in cut {
            broken.insert((at.cell, at.port));
            if let Peer::Cell { cell, port } = self.topo.peers[at.cell as usize][at.port as usize] {
                broken.insert((cell, port));
            }
        }
        let dead: std::collections::HashSet<u32> = dead.iter().copied().collect();
        let n = self.cells.len();
        let mut state = vec![0u8; n]; // 0 unknown, 1 fine, 2 affected
        let mut out = Vec::new();
        for start in 0..n as u32 {
            let mut path = Vec::new();
            let mut c = start;
            let verdict = loop {
                if state[c as usize] != 0 {
                    break state[c as usize];
                }
                path.push(c);
                if dead.contains(&c) || path.len() > n {
                    break 2;
                }
                let Some(m) = self.cells[c as usize].master() else {
                    break 2;
                };
                if broken.contains(&(c, m)) {
                    break 2;
                }
                match self.topo.peers[c as usize][m as usize] {
                    Peer::Cell { cell, .. } => {
                        if dead.contains(&cell) {
                            break 2;
                        }
                        c = cell
                    }
                    Peer::Interface(_) => break 1,
                    Peer::None => break 2,
                }
            };
            for &p in &path {
                state[p as usize] = verdict;
            }
            if state[start as usize] == 2 && !dead.contains(&start) {
                out.push(start);
            }
        }
        out
    }

    fn apply_fault(&mut self, i: usize) {
        let now = self.now_ns;
        let fault = self.topo.faults[i].clone();
        let affected = self.affected_by(&fault.cut_links, &fault.kill_cells);
        if self.m.queue_drops_at_first_fault.is_none() {
            self.m.queue_drops_at_first_fault = Some(
                self.cells
                    .iter()
                    .map(|c| c.stats().queue_drops.iter().sum::<u64>())
                    .sum(),
            );
        }
        self.fault_times.push(now);
        let mut notices = Vec::new();
        for &at in &fault.cut_links {
            let (c, p) = (at.cell as usize, at.port as usize);
            self.link_up[c][p] = false;
            self.link_gen[c][p] += 1;
            notices.push((at.cell, at.port));
            match self.topo.peers[c][p] {
                Peer::Cell { cell, port } => {
                    self.link_up[cell as usize][port as usize] = false;
                    self.link_gen[cell as usize][port as usize] += 1;
                    notices.push((cell, port));
                }
                Peer::Interface(k) => {
                    self.iface_link_gen[k as usize] += 1;
                    self.push(now + self.break_detect_ns, Ev::InterfaceDown(k));
                }
                Peer::None => {}
            }
        }
        for &dc in &fault.kill_cells {
            self.cells[dc as usize].power_off();
            for p in 0..4 {
                if !self.link_up[dc as usize][p] {
                    continue;
                }
                self.link_up[dc as usize][p] = false;
                self.link_gen[dc as usize][p] += 1;
                match self.topo.peers[dc as usize][p] {
                    Peer::Cell { cell, port } => {
                        self.link_up[cell as usize][port as usize] = false;
                        self.link_gen[cell as usize][port as usize] += 1;
                        notices.push((cell, port));
                    }
                    Peer::Interface(k) => {
                        self.iface_link_gen[k as usize] += 1;
                        self.push(now + self.break_detect_ns, Ev::InterfaceDown(k));
                    }
                    Peer::None => {}
                }
            }
        }
        for (cell, port) in notices {
            if self.cells[cell as usize].is_powered() {
                self.push(
                    now + self.break_detect_ns,
                    Ev::LinkDownNotice { cell, port },
                );
            }
        }
        // affected cells that still have a way out are the ones recovery waits for
        let reach = self.reachable();
        let map: HashMap<u32, Option<u64>> = affected
            .iter()
            .filter(|&&c| reach[c as usize])
            .map(|&c| (self.cells[c as usize].id() as u32, None))
            .collect();
        self.m.affected_cells.push(map.len());
        if let Some(after) = fault.power_on_after_ns {
            self.push(now + after, Ev::PowerOn(i));
        }
        self.pending_faults.push((i, affected));
        self.affected_first_delivery.push(map);
    }

    /// Switch the killed cells of fault `i` on again: each boots with the ID its NVM kept, and
    /// its links to powered neighbours come up (both ends told, so both probe). Links that a
    /// fault cut stay cut; a link to an interface stays down (the host does not re-open an
    /// interface).
    fn power_on(&mut self, i: usize) {
        let now = self.now_ns;
        let fault = self.topo.faults[i].clone();
        let cut: std::collections::HashSet<(u32, u8)> = self
            .topo
            .faults
            .iter()
            .take(i + 1)
            .flat_map(|f| f.cut_links.iter())
            .flat_map(|at| {
                let mut ends = vec![(at.cell, at.port)];
                if let Peer::Cell { cell, port } =
                    self.topo.peers[at.cell as usize][at.port as usize]
                {
                    ends.push((cell, port));
                }
                ends
            })
            .collect();
        for &dc in &fault.kill_cells {
            let ci = dc as usize;
            if self.cells[ci].is_powered() {
                continue;
            }
            self.cells[ci].boot(now);
            self.m.rejoins.push((self.cells[ci].id(), now, None));
            for p in 0..4u8 {
                let Peer::Cell { cell, port } = self.topo.peers[ci][p as usize] else {
                    continue;
                };
                if cut.contains(&(dc, p)) || !self.cells[cell as usize].is_powered() {
                    continue;
                }
                self.link_up[ci][p as usize] = true;
                self.link_gen[ci][p as usize] += 1;
                self.link_up[cell as usize][port as usize] = true;
                self.link_gen[cell as usize][port as usize] += 1;
                self.cells[cell as usize].handle(now, Input::LinkUp { port });
                self.drain_cell(cell);
                self.schedule_cell(cell);
            }
            self.drain_cell(dc);
            self.schedule_cell(dc);
        }
    }

    /// Which cells can still reach an interface over intact links (ground truth).
    pub fn reachable(&self) -> Vec<bool> {
        let d = self.topo.depths(
            |at| self.link_up[at.cell as usize][at.port as usize],
            |c| self.cells[c as usize].is_powered(),
        );
        d.iter().map(|x| x.is_some()).collect()
    }

    /// Ground-truth depth per cell over intact links.
    pub fn depths(&self) -> Vec<Option<u32>> {
        self.topo.depths(
            |at| self.link_up[at.cell as usize][at.port as usize],
            |c| self.cells[c as usize].is_powered(),
        )
    }

    /// Fill in recovery times once the run is over.
    pub fn finish_recovery(&mut self) {
        self.m.recovery_ns = self
            .affected_first_delivery
            .iter()
            .map(|m| m.values().try_fold(0u64, |acc, v| v.map(|x| acc.max(x))))
            .collect();
    }

    /// Decoded host outputs (if the host was told to collect them).
    pub fn take_host_outputs(&mut self) -> Vec<HostOutput> {
        self.host.take_outputs()
    }

    /// Streaming mode of the run.
    pub fn mode(&self) -> Mode {
        self.cfg.stream.mode
    }

    /// Decode the packet kind on a wire, for callers.
    pub fn kind(wire: &Wire) -> Option<Kind> {
        Packet::decode(wire).ok().map(|p| p.kind())
    }

    /// Is `body` a self-organization packet?
    pub fn is_selforg(body: &Body) -> bool {
        !matches!(
            body,
            Body::Sample(_) | Body::Event { .. } | Body::Sync { .. } | Body::Start { .. }
        )
    }
}

/// Small extension so the sim can classify raw bytes cheaply.
trait UpwardWire {
    fn from_wire_is_upward(wire: &Wire) -> bool;
}

impl UpwardWire for Kind {
    fn from_wire_is_upward(wire: &Wire) -> bool {
        matches!(wire[0], 0x06 | 0x09 | 0x10 | 0x11)
    }
}
