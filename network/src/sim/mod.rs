//! `sim` — a deterministic discrete-event runtime in simulated nanoseconds.
//!
//! It drives the sans-IO cells and host: every packet occupies its sender's engine for one airtime
//! (serialization per port, 20 bytes × framing bits / bit rate), arrives at the neighbour when its
//! last bit does, and waits in the neighbour's queues for the round-robin engine. Latency and
//! capacity are therefore measured, not assumed.
//!
//! # Parts, windows and threads
//!
//! The cells are split into *parts* ([`part`]): the finest runs of consecutively numbered cells
//! that no wire leaves — a patch, usually. A part meets the rest only through the host behind
//! its interfaces, and every crossing takes at least one airtime (a packet's last bit arrives
//! one airtime after its first left). So the sim advances in *windows* `[T, T + airtime − 1]`,
//! `T` the earliest pending event: nothing sent in a window arrives in it, every part serves its
//! own queue up to the window's end without looking at the others, and the host serves its own.
//! At the end, what reached an interface goes to the host's queue (in part order) and what the
//! host sent goes to the parts' queues (in the host's order) — a conservative parallel
//! discrete-event simulation with the airtime as lookahead. The parts of a window can run on
//! several threads ([`crew`], [`Sim::set_threads`]); how they are grouped onto threads never
//! changes what happens, so a run is the same, event for event, with any number of threads.
//!
//! Faults and power cycles touch every part at once: they are applied between windows, alone.
//! Until the host has started streaming it serves its window before the parts do, so that the
//! parts know the instant it started (the counters split self-organization from streaming by it).
//!
//! Events at equal times are served in the order they were scheduled within a part and within
//! the host; between the two, an arrival takes its place in the queue when its window ends (not
//! when it was sent). The same seed and configuration always give the same run.

mod crew;
mod part;
pub mod shard;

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
use crate::stimulus::{SharedStimulus, StimulusSource};
use crate::topology::{Peer, PortAt, Topology};
pub(crate) use crew::min_opt;
use crew::{Crew, Group, Inbound, Window};
pub(crate) use part::is_data;
use part::{CellEv, Context, HostView, Lane, Part, Run, Stimuli, ToHost};

/// Events the host side serves.
#[derive(Debug, Clone, Copy)]
enum HostEv {
    Arrive {
        iface: u16,
        wire: Wire,
        trace: Trace,
        link_gen: u32,
    },
    InterfaceTxDone(u16),
    Wake,
    InterfaceDown(u16),
}

/// Events that touch every part: applied between windows.
#[derive(Debug, Clone, Copy)]
enum GlobalEv {
    Fault(usize),
    /// The killed cells of fault `usize` are switched on again.
    PowerOn(usize),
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
    /// Per power-cycled cell, as `rejoins`: its first sample or event at the host after that.
    pub rejoins_streaming: Vec<(u16, u64, Option<u64>)>,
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

/// Cells per thread below which `set_threads(0)` (automatic) uses fewer threads: a window's
/// work for a few hundred cells is a few microseconds, no more than synchronizing costs.
const MIN_CELLS_PER_THREAD: usize = 1_000;

/// The simulated network. A clone of a sharded one panics (its parts are in other processes).
#[derive(Clone)]
pub struct Sim {
    pub topo: Topology,
    pub cells: Vec<Cell>,
    pub host: Host,
    cfg: NetworkConfig,
    parts: Vec<Part>,
    /// Per cell: the index of its part.
    part_of: Vec<u32>,
    hq: EventQueue<HostEv>,
    gq: EventQueue<GlobalEv>,
    /// What the host sent during the current window, handed to the parts when it ends.
    to_parts: Vec<Inbound>,
    /// One per thread that may run parts (only the first when serial).
    lanes: Vec<Lane>,
    threads: usize,
    now_ns: u64,
    host_wake_at: u64,
    iface_queue: Vec<VecDeque<(Wire, Trace)>>,
    iface_busy: Vec<bool>,
    iface_link_gen: Vec<u32>,
    /// Per interface: (up, generation) of the cell port it is wired to, as of the last fault
    /// (only faults and power cycles change links, between windows).
    iface_port: Vec<(bool, u32)>,
    airtime_ns: u64,
    udp_ns: u64,
    break_detect_ns: u64,
    streaming_since: Option<u64>,
    /// The instant of the event that started the host.
    streaming_from_ns: Option<u64>,
    faults_scheduled: bool,
    affected_first_delivery: Vec<HashMap<u32, Option<u64>>>,
    fault_times: Vec<u64>,
    /// The host side's measurements (the parts keep theirs; [`Sim::measurements`] sums).
    m: Measurements,
    /// Events served by the host and between windows.
    host_events: u64,
    windows: u64,
    /// The parts run in other processes ([`shard`]); this process's copies of them are stale
    /// until [`Sim::finish_shards`].
    remote: shard::RemoteSlot,
}

impl Sim {
    /// Build cells (serials, oscillator drift and sensor offsets drawn from `seed`, factory tare
    /// done) and the host for a topology.
    pub fn new(topo: Topology, cfg: &NetworkConfig, seed: u64) -> Self {
        let link = cfg.link;
        let cells = build_cells(topo.cell_count(), cfg, seed);
        let k = topo.interfaces.len();
        let parts = part::split_parts(&topo.peers);
        let mut part_of = vec![0u32; topo.cell_count()];
        for (i, p) in parts.iter().enumerate() {
            part_of[p.cells()].fill(i as u32);
        }
        Sim {
            host: Host::new(host_config(cfg), k),
            cells,
            cfg: cfg.clone(),
            parts,
            part_of,
            hq: EventQueue::new(),
            gq: EventQueue::new(),
            to_parts: Vec::new(),
            lanes: vec![Lane::default()],
            threads: 1,
            now_ns: 0,
            host_wake_at: u64::MAX,
            iface_queue: vec![VecDeque::new(); k],
            iface_busy: vec![false; k],
            iface_link_gen: vec![0; k],
            iface_port: vec![(true, 0); k],
            airtime_ns: link.airtime_ns(),
            udp_ns: link.interface_udp_ns.round() as u64,
            break_detect_ns: (link.break_detect_us * 1000.0).round() as u64,
            streaming_since: None,
            streaming_from_ns: None,
            faults_scheduled: false,
            affected_first_delivery: Vec::new(),
            fault_times: Vec::new(),
            m: Measurements {
                interface_busy_ns: vec![0; k],
                ..Default::default()
            },
            host_events: 0,
            windows: 0,
            remote: shard::RemoteSlot(None),
            topo,
        }
    }

    /// Run the parts on up to `n` threads (1, the default: all on the caller's; 0: every core,
    /// fewer for a small skin). The run is the same with any number. No more threads than parts
    /// are used, and none beyond the caller's when the stimulus source cannot be shared
    /// ([`StimulusSource::shared`]).
    pub fn set_threads(&mut self, n: usize) {
        self.threads = if n == 0 {
            let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
            cores.min(self.cells.len() / MIN_CELLS_PER_THREAD).max(1)
        } else {
            n
        };
    }

    /// The threads a window runs on.
    fn workers(&self) -> usize {
        self.threads.min(self.parts.len()).max(1)
    }

    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }
    pub fn streaming_since(&self) -> Option<u64> {
        self.streaming_since
    }
    /// Events scheduled and not yet served.
    /// Sharded, the shards' queues count only once they finished ([`Sim::finish_shards`]).
    pub fn pending_events(&self) -> usize {
        let parts: usize = match &self.remote.0 {
            Some(r) => r.pending as usize + r.inbox.iter().map(Vec::len).sum::<usize>(),
            None => self.parts.iter().map(Part::pending_events).sum(),
        };
        parts + self.hq.len() + self.gq.len() + self.to_parts.len()
    }
    pub fn events_processed(&self) -> u64 {
        self.host_events + self.parts.iter().map(|p| p.c.events).sum::<u64>()
    }
    /// Synchronization windows run so far.
    pub fn windows(&self) -> u64 {
        self.windows
    }
    /// Parts the cells are split into (the unit of parallel work).
    pub fn part_count(&self) -> usize {
        self.parts.len()
    }
    /// The network settings the simulation was built with.
    pub fn config(&self) -> &NetworkConfig {
        &self.cfg
    }
    pub fn airtime_ns(&self) -> u64 {
        self.airtime_ns
    }
    pub fn udp_ns(&self) -> u64 {
        self.udp_ns
    }
    pub fn is_link_up(&self, at: PortAt) -> bool {
        self.parts[self.part_of[at.cell as usize] as usize].link_up(at.cell, at.port)
    }
    pub fn fault_times(&self) -> &[u64] {
        &self.fault_times
    }

    /// The measurements so far: the host's, and the parts' summed.
    pub fn measurements(&self) -> Measurements {
        let mut m = self.m.clone();
        for p in &self.parts {
            m.transmissions += p.c.transmissions;
            m.selforg_transmissions += p.c.selforg_transmissions;
            m.lost_in_flight += p.c.lost_in_flight;
            m.data_created += p.c.data_created;
            m.stale_wakes += p.c.stale_wakes;
        }
        if self.streaming_since.is_some() {
            m.queue_drops_before_stream = self
                .parts
                .iter()
                .map(|p| p.drops_at_stream.unwrap_or(0))
                .sum();
        }
        for l in &self.lanes {
            m.per_hop.merge(&l.per_hop);
        }
        m.cell_busy_ns = (0..self.cells.len() as u32)
            .map(|c| self.parts[self.part_of[c as usize] as usize].busy_ns(c))
            .collect();
        m
    }

    fn host_view(&self) -> HostView {
        HostView {
            streaming_since: self.streaming_since,
            streaming_from_ns: self.streaming_from_ns,
            faults_possible: !self.topo.faults.is_empty(),
        }
    }

    /// Let cell `c`'s part act on it between windows (booting, faults): `f` gets the part at
    /// work; what it sends to an interface goes to the host's queue.
    fn with_cell_run(&mut self, c: u32, f: impl FnOnce(&mut Run)) {
        let cx = Context {
            peers: &self.topo.peers,
            airtime_ns: self.airtime_ns,
            host: self.host_view(),
        };
        let part = &mut self.parts[self.part_of[c as usize] as usize];
        let cells = &mut self.cells[part.cells()];
        let lane = &mut self.lanes[0];
        f(&mut Run {
            part,
            cells,
            cx: &cx,
            lane,
        });
        part.refresh_next();
        let mut out = std::mem::take(&mut self.lanes[0].outbox);
        self.hand_to_host(&mut out);
        self.lanes[0].outbox = out;
    }

    /// Packets that reached an interface, into the host's queue (in the order given).
    fn hand_to_host(&mut self, arrivals: &mut Vec<ToHost>) {
        for a in arrivals.drain(..) {
            if a.streaming {
                self.m.interface_busy_ns[a.iface as usize] += self.airtime_ns;
            }
            let ev = HostEv::Arrive {
                iface: a.iface,
                wire: a.wire,
                trace: a.trace,
                link_gen: a.link_gen,
            };
            self.hq.push(a.t_ns, ev);
        }
    }

    /// Power everything up at t = 0.
    pub fn boot(&mut self) {
        for c in 0..self.cells.len() as u32 {
            self.with_cell_run(c, |run| {
                run.cells[(c - run.part.lo) as usize].boot(0);
                run.schedule_cell(c, 0);
            });
        }
        self.host.boot(0);
        self.schedule_host();
    }

    fn schedule_host(&mut self) {
        if let Some(t) = self.host.poll_timeout() {
            let t = t.max(self.now_ns);
            if t < self.host_wake_at || self.host_wake_at < self.now_ns {
                self.host_wake_at = t;
                self.hq.push(t, HostEv::Wake);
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
        let (up, link_gen) = self.iface_port[ki];
        if up {
            let trace = Trace {
                hop_start_ns: self.now_ns,
                ..trace
            };
            let ev = CellEv::Arrive {
                cell: at.cell,
                port: at.port,
                wire,
                trace,
                link_gen,
            };
            let part = self.part_of[at.cell as usize];
            self.to_parts.push(Inbound { part, t_ns: t, ev });
        }
        self.hq.push(t, HostEv::InterfaceTxDone(k));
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

    /// The earliest pending event of the parts (host arrivals handed over already).
    fn parts_next_ns(&self) -> Option<u64> {
        match &self.remote.0 {
            Some(r) => r.next_ns(),
            None => self.parts.iter().filter_map(Part::next_event_ns).min(),
        }
    }

    /// Process events until simulated time `until_ns` (inclusive) or until nothing is left.
    pub fn run_until(&mut self, until_ns: u64, src: &mut dyn StimulusSource) {
        if let Some(r) = self.remote.as_mut() {
            if r.lost.is_some() || r.finished {
                return;
            }
            r.step += 1;
        }
        self.prime_shards();
        self.flush_to_parts();
        loop {
            let next = [self.parts_next_ns(), self.hq.peek_t(), self.gq.peek_t()]
                .into_iter()
                .flatten()
                .min();
            let Some(next) = next.filter(|&t| t <= until_ns) else {
                break;
            };
            if let Some((t, ev)) = self.gq.pop_at_most(next) {
                self.now_ns = self.now_ns.max(t);
                self.host_events += 1;
                match ev {
                    GlobalEv::Fault(i) => self.apply_fault(i),
                    GlobalEv::PowerOn(i) => self.power_on(i),
                }
                self.flush_to_parts();
                continue;
            }
            let segment_end = until_ns.min(self.gq.peek_t().map_or(u64::MAX, |g| g - 1));
            if self.remote.is_some() {
                if !self.run_sharded(segment_end, src, until_ns) {
                    return;
                }
                continue;
            }
            match (self.workers(), src.shared()) {
                (w, Some(shared)) if w > 1 => self.run_parallel(segment_end, shared, w),
                _ => self.run_serial(segment_end, &mut Stimuli::Exclusive(src)),
            }
        }
        let next = [self.parts_next_ns(), self.hq.peek_t(), self.gq.peek_t()]
            .into_iter()
            .flatten()
            .min();
        self.now_ns = self.now_ns.max(until_ns.min(next.unwrap_or(until_ns)));
    }

    /// The next window from `next_ns` on, at most up to `segment_end`; None when the segment is
    /// done (nothing left in it, or a global event before the window could start).
    fn plan_window(&self, next_ns: Option<u64>, segment_end: u64) -> Option<Window> {
        let end = segment_end.min(self.gq.peek_t().map_or(u64::MAX, |g| g.saturating_sub(1)));
        let t = [next_ns, self.hq.peek_t()].into_iter().flatten().min()?;
        (t <= end).then(|| Window {
            end_ns: end.min(t + self.airtime_ns - 1),
            host: self.host_view(),
        })
    }

    /// Windows on the caller's thread.
    fn run_serial(&mut self, segment_end: u64, src: &mut Stimuli) {
        let mut next = self.parts_next_ns();
        while let Some(mut w) = self.plan_window(next, segment_end) {
            self.windows += 1;
            self.serve_host(&mut w);
            let mut parts = std::mem::take(&mut self.parts);
            let mut g = Group {
                first_part: 0,
                parts: &mut parts,
                cells: &mut self.cells,
                lane: &mut self.lanes[0],
            };
            let mut none = Vec::new();
            next = g.run_window(&mut none, &self.topo.peers, self.airtime_ns, &w, src);
            self.parts = parts;
            let mut out = std::mem::take(&mut self.lanes[0].outbox);
            self.hand_to_host(&mut out);
            self.lanes[0].outbox = out;
            if !self.to_parts.is_empty() {
                self.flush_to_parts();
                next = self.parts_next_ns();
            }
        }
    }

    /// One segment with the parts in shards; false when a shard is lost (the run stops).
    fn run_sharded(&mut self, segment_end: u64, src: &dyn StimulusSource, until_ns: u64) -> bool {
        match (src.shared(), src.describe()) {
            (Some(shared), Some(spec)) => self.run_remote(segment_end, shared, spec, until_ns),
            _ => {
                if let Some(r) = self.remote.as_mut() {
                    r.lost = Some(shard::ShardLost {
                        shard: 0,
                        why: "this run's stimulus source cannot cross to a shard".into(),
                    });
                }
            }
        }
        self.remote.as_ref().is_some_and(|r| r.lost.is_none())
    }

    /// Hand what the host sent to the parts' queues (the shards' inboxes), in the order it was
    /// sent.
    fn flush_to_parts(&mut self) {
        if let Some(r) = self.remote.as_mut() {
            for a in self.to_parts.drain(..) {
                let k = r.shard_of(a.part);
                r.next_ns[k] = min_opt(r.next_ns[k], Some(a.t_ns));
                r.inbox[k].push(a);
            }
            return;
        }
        for a in self.to_parts.drain(..) {
            self.parts[a.part as usize].push(a.t_ns, a.ev);
        }
    }

    /// Windows with the parts spread over `workers` threads: the caller runs the host and the
    /// first group, scoped threads the others.
    fn run_parallel(&mut self, segment_end: u64, src: &dyn SharedStimulus, workers: usize) {
        let next = self.parts_next_ns();
        let mut parts = std::mem::take(&mut self.parts);
        let mut cells = std::mem::take(&mut self.cells);
        let mut lanes = std::mem::take(&mut self.lanes);
        lanes.resize_with(workers.max(lanes.len()), Lane::default);
        let groups = split_groups(&mut parts, &mut cells, &mut lanes[..workers]);
        let firsts: Vec<u32> = groups.iter().map(|g| g.first_part).collect();
        let crew = Crew::new(workers - 1);
        // the workers read the wiring while the coordinator has the sim
        let peers = self.topo.peers.clone();
        let peers = &peers[..];
        let airtime_ns = self.airtime_ns;
        std::thread::scope(|scope| {
            let mut groups = groups.into_iter();
            let mut mine = groups.next().expect("one group at least");
            for (i, g) in groups.enumerate() {
                let crew = &crew;
                scope.spawn(move || crew.work(i, g, peers, airtime_ns, src));
            }
            let _finish = crew::FinishOnDrop(&crew);
            self.coordinate(&crew, &mut mine, &firsts, next, segment_end, src);
        });
        self.parts = parts;
        self.cells = cells;
        self.lanes = lanes;
        self.flush_to_parts();
    }

    /// The coordinator's loop of [`Sim::run_parallel`].
    fn coordinate(
        &mut self,
        crew: &Crew,
        mine: &mut Group,
        firsts: &[u32],
        mut next: Option<u64>,
        segment_end: u64,
        src: &dyn SharedStimulus,
    ) {
        let mut inbox = Vec::new();
        while let Some(mut w) = self.plan_window(next, segment_end) {
            self.windows += 1;
            let host_first = self.streaming_from_ns.is_none();
            if host_first {
                self.serve_host(&mut w);
            }
            crew.start(&w);
            if !host_first {
                self.serve_host(&mut w);
            }
            let mine_next = mine.run_window(
                &mut inbox,
                &self.topo.peers,
                self.airtime_ns,
                &w,
                &mut Stimuli::Shared(src),
            );
            crew.wait();
            let mut out = std::mem::take(&mut mine.lane.outbox);
            self.hand_to_host(&mut out);
            mine.lane.outbox = out;
            next = mine_next;
            for m in &crew.mail {
                let mut m = m.lock().unwrap_or_else(|e| e.into_inner());
                self.hand_to_host(&mut m.outbox);
                next = min_opt(next, m.next_ns);
            }
            for a in self.to_parts.drain(..) {
                next = min_opt(next, Some(a.t_ns));
                match firsts.partition_point(|&f| f <= a.part) - 1 {
                    0 => inbox.push(a),
                    g => crew.mail[g - 1]
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .inbox
                        .push(a),
                }
            }
        }
        // arrivals not yet handed over stay with the sim
        self.to_parts.append(&mut inbox);
        for m in &crew.mail {
            let mut m = m.lock().unwrap_or_else(|e| e.into_inner());
            self.to_parts.append(&mut m.inbox);
        }
    }

    /// Serve the host's events of window `w`. When the host starts streaming, the window learns
    /// it, and ends before the first fault the start scheduled (never before the host's now).
    fn serve_host(&mut self, w: &mut Window) {
        while let Some((t, ev)) = self.hq.pop_at_most(w.end_ns) {
            self.now_ns = t;
            self.host_events += 1;
            let was_started = self.host.started_ns();
            match ev {
                HostEv::Arrive {
                    iface,
                    wire,
                    trace,
                    link_gen,
                } => {
                    if self.iface_link_gen[iface as usize] != link_gen {
                        self.m.lost_in_flight += 1;
                        continue;
                    }
                    self.arrive_at_host(t, iface, &wire, &trace);
                }
                HostEv::InterfaceTxDone(k) => {
                    self.iface_busy[k as usize] = false;
                    self.kick_interface(k);
                }
                HostEv::Wake => {
                    if self.host_wake_at == t {
                        self.host_wake_at = u64::MAX;
                        self.host.handle_timer(t);
                        self.schedule_host();
                    }
                }
                HostEv::InterfaceDown(k) => {
                    self.host.handle_interface_link(t, k, false);
                    self.schedule_host();
                }
            }
            if was_started.is_none() && self.host.started_ns().is_some() {
                self.on_host_start(t);
                w.host = self.host_view();
                if let Some(g) = self.gq.peek_t() {
                    w.end_ns = w.end_ns.min(g.saturating_sub(1).max(t));
                }
            }
        }
    }

    /// A packet's last bit reached interface `iface` at `t`: the host gets it after the
    /// interface's UDP time.
    fn arrive_at_host(&mut self, t: u64, iface: u16, wire: &Wire, trace: &Trace) {
        let born_streaming = self.streaming_since.is_some_and(|s| trace.born_ns >= s);
        if born_streaming && part::is_data(wire) {
            self.m.per_hop.record(t - trace.hop_start_ns);
        }
        self.m.delivered_total += 1;
        let host_t = t + self.udp_ns;
        if born_streaming && part::is_data(wire) {
            self.m.delivered_data += 1;
            self.m.e2e.record(host_t - trace.born_ns);
        }
        self.note_recovery(wire, trace, host_t);
        self.host.handle_packet(host_t, iface, wire);
        self.host.handle_timer(host_t);
        self.schedule_host();
    }

    /// The host started streaming while serving an event at `t_ns`: faults count from its start.
    fn on_host_start(&mut self, t_ns: u64) {
        let Some(s) = self.host.started_ns() else {
            return;
        };
        self.streaming_since = Some(s);
        self.streaming_from_ns = Some(t_ns);
        if !self.faults_scheduled {
            self.faults_scheduled = true;
            for i in 0..self.topo.faults.len() {
                let at = s + self.topo.faults[i].at_ns;
                self.gq.push(at, GlobalEv::Fault(i));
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
        if part::is_data(wire) {
            for r in self.m.rejoins_streaming.iter_mut() {
                if r.0 == id && r.2.is_none() && trace.born_ns >= r.1 {
                    r.2 = Some(host_t - r.1);
                }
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

    fn set_link(&mut self, cell: u32, port: u8, up: bool) {
        self.parts[self.part_of[cell as usize] as usize].set_link(cell, port, up);
    }

    /// The interfaces' view of their cell ports, after links changed.
    fn refresh_interface_ports(&mut self) {
        for k in 0..self.topo.interfaces.len() {
            let at = self.topo.interfaces[k];
            let part = &self.parts[self.part_of[at.cell as usize] as usize];
            self.iface_port[k] = (
                part.link_up(at.cell, at.port),
                part.link_gen(at.cell, at.port),
            );
        }
    }

    /// Take down the far side of the link at (`cell`, `port`): the neighbour's port (to be
    /// told), or the interface (the host is told after the break-detection time).
    fn cut_far_end(&mut self, cell: u32, port: u8, notices: &mut Vec<(u32, u8)>) {
        match self.topo.peers[cell as usize][port as usize] {
            Peer::Cell { cell, port } => {
                self.set_link(cell, port, false);
                notices.push((cell, port));
            }
            Peer::Interface(k) => {
                self.iface_link_gen[k as usize] += 1;
                let t = self.now_ns + self.break_detect_ns;
                self.hq.push(t, HostEv::InterfaceDown(k));
            }
            Peer::None => {}
        }
    }

    fn apply_fault(&mut self, i: usize) {
        let now = self.now_ns;
        let fault = self.topo.faults[i].clone();
        let affected = self.affected_by(&fault.cut_links, &fault.kill_cells);
        if self.m.queue_drops_at_first_fault.is_none() {
            let drops = self
                .cells
                .iter()
                .map(|c| c.stats().queue_drops.iter().sum::<u64>());
            self.m.queue_drops_at_first_fault = Some(drops.sum());
        }
        self.fault_times.push(now);
        let mut notices = Vec::new();
        for &at in &fault.cut_links {
            self.set_link(at.cell, at.port, false);
            notices.push((at.cell, at.port));
            self.cut_far_end(at.cell, at.port, &mut notices);
        }
        for &dc in &fault.kill_cells {
            self.cells[dc as usize].power_off();
            for port in 0..4u8 {
                if self.is_link_up(PortAt { cell: dc, port }) {
                    self.set_link(dc, port, false);
                    self.cut_far_end(dc, port, &mut notices);
                }
            }
        }
        for (cell, port) in notices {
            if self.cells[cell as usize].is_powered() {
                let part = &mut self.parts[self.part_of[cell as usize] as usize];
                part.push(
                    now + self.break_detect_ns,
                    CellEv::LinkDownNotice { cell, port },
                );
            }
        }
        self.refresh_interface_ports();
        // affected cells that still have a way out are the ones recovery waits for
        let reach = self.reachable();
        let map: HashMap<u32, Option<u64>> = affected
            .iter()
            .filter(|&&c| reach[c as usize])
            .map(|&c| (self.cells[c as usize].id() as u32, None))
            .collect();
        self.m.affected_cells.push(map.len());
        if let Some(after) = fault.power_on_after_ns {
            self.gq.push(now + after, GlobalEv::PowerOn(i));
        }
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
            self.m
                .rejoins_streaming
                .push((self.cells[ci].id(), now, None));
            for p in 0..4u8 {
                let Peer::Cell { cell, port } = self.topo.peers[ci][p as usize] else {
                    continue;
                };
                if cut.contains(&(dc, p)) || !self.cells[cell as usize].is_powered() {
                    continue;
                }
                self.set_link(dc, p, true);
                self.set_link(cell, port, true);
                self.with_cell_run(cell, |run| {
                    run.cell_mut(cell).handle(now, Input::LinkUp { port });
                    run.drain_cell(cell, now);
                    run.schedule_cell(cell, now);
                });
            }
            self.with_cell_run(dc, |run| {
                run.drain_cell(dc, now);
                run.schedule_cell(dc, now);
            });
        }
        self.refresh_interface_ports();
    }

    /// Which cells can still reach an interface over intact links (ground truth).
    pub fn reachable(&self) -> Vec<bool> {
        self.depths().iter().map(|x| x.is_some()).collect()
    }

    /// Ground-truth depth per cell over intact links.
    pub fn depths(&self) -> Vec<Option<u32>> {
        self.topo.depths(
            |at| self.is_link_up(at),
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

/// Split parts (and their cells) into `lanes.len()` contiguous groups of about equal cell
/// counts, one part at least each.
fn split_groups<'a>(
    mut parts: &'a mut [Part],
    mut cells: &'a mut [Cell],
    lanes: &'a mut [Lane],
) -> Vec<Group<'a>> {
    let n = cells.len();
    let w = lanes.len();
    let mut groups = Vec::with_capacity(w);
    let mut first = 0u32;
    for (g, lane) in lanes.iter_mut().enumerate() {
        let others = w - g - 1;
        let take = if others == 0 {
            parts.len()
        } else {
            let goal = n * (g + 1) / w;
            let k = parts.iter().take_while(|p| p.hi as usize <= goal).count();
            k.max(1).min(parts.len() - others)
        };
        let (gp, rest) = std::mem::take(&mut parts).split_at_mut(take);
        let span = gp.last().map_or(0, |p| p.hi) - gp.first().map_or(0, |p| p.lo);
        let (gc, crest) = std::mem::take(&mut cells).split_at_mut(span as usize);
        groups.push(Group {
            first_part: first,
            parts: gp,
            cells: gc,
            lane,
        });
        first += take as u32;
        parts = rest;
        cells = crest;
    }
    groups
}

/// Packets a cell sends towards the host (ID requests, neighbour reports, samples, events): the
/// ones that show a cell is heard from.
pub(crate) fn is_upward(wire: &Wire) -> bool {
    Kind::from_wire_is_upward(wire)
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
