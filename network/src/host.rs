//! The host behind the interfaces, sans-IO: answers probes and advertises trees at each interface,
//! hands out unique IDs, assembles the neighbour map, starts streaming once the network is
//! organized, re-organizes after a failure, and decodes what the cells send.

use std::collections::{BTreeMap, HashMap, VecDeque};

use cells::packet::{Body, ID_INTERFACE, ID_MAX, ID_NONE, Mode, Packet, Route, SampleBody, Wire};
use cells::scheduler::Trace;
use serde::Serialize;

/// Host settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostConfig {
    pub mode: Mode,
    pub rate_hz: u16,
    pub temp_rate_hz: u8,
    /// Accelerometer rate (0 = the same as `rate_hz`).
    pub accel_rate_hz: u16,
    /// Start streaming when the neighbour map has been complete for this long.
    pub start_quiet_ns: u64,
    /// Give up waiting for a complete map (start anyway) after this time.
    pub organize_timeout_ns: u64,
    /// Gather failure reports this long before starting a new tree epoch.
    pub reorg_hold_ns: u64,
    /// Host `Sync` broadcasts per second once streaming (0 = none).
    pub sync_rate_hz: f64,
    /// Keep decoded samples and events for the caller ([`Host::take_outputs`]).
    pub collect_outputs: bool,
    /// Delay of the completeness check after a neighbour report.
    pub check_debounce_ns: u64,
}

impl Default for HostConfig {
    fn default() -> Self {
        Self {
            mode: Mode::Periodic,
            rate_hz: 250,
            temp_rate_hz: 7,
            accel_rate_hz: 0,
            start_quiet_ns: 2_000_000,
            organize_timeout_ns: 1_000_000_000,
            reorg_hold_ns: 1_000_000,
            sync_rate_hz: 0.0,
            collect_outputs: false,
            check_debounce_ns: 200_000,
        }
    }
}

/// A cell's neighbour report as the host keeps it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Report {
    pub neighbors: [u16; 4],
    pub hops: u16,
    pub master: u8,
    pub serial: u32,
    pub interface: u16,
    /// The host's tree epoch when this report arrived.
    pub epoch: u16,
}

/// What the host decoded, for the layers above.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum HostOutput {
    /// A packet as it arrived from interface `iface`, before decoding.
    Raw {
        t_ns: u64,
        iface: u16,
        wire: Wire,
    },
    Sample {
        id: u16,
        t_ns: u64,
        sample: SampleBody,
    },
    Event {
        id: u16,
        t_ns: u64,
        modality: u8,
        level: u8,
        value: u16,
    },
    Topology {
        t_ns: u64,
        epoch: u16,
    },
}

/// Counters of the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct HostStats {
    pub received: u64,
    pub decode_errors: u64,
    pub samples: u64,
    pub events: u64,
    pub id_requests: u64,
    pub reports: u64,
    pub ids_assigned: u64,
}

/// The host.
#[derive(Debug, Clone)]
pub struct Host {
    cfg: HostConfig,
    interface_up: Vec<bool>,
    epoch: u16,
    serial_to_id: HashMap<u32, u16>,
    id_to_serial: HashMap<u16, u32>,
    next_id: u16,
    reports: BTreeMap<u16, Report>,
    outbox: VecDeque<(u16, Wire, Trace)>,
    broadcast_number: u16,
    seq: u8,
    started_ns: Option<u64>,
    complete_since_ns: Option<u64>,
    organized_ns: Option<u64>,
    last_view_change_ns: u64,
    check_due_ns: Option<u64>,
    reorg_due_ns: Option<u64>,
    next_sync_ns: Option<u64>,
    reorganizations: u32,
    /// Start broadcasts repeated after a reorganization (see [`Host::restarts`]).
    restarts: u32,
    reorg_holdoff_until_ns: u64,
    last_repair_ns: u64,
    outputs: Vec<HostOutput>,
    stats: HostStats,
    gave_up: bool,
    /// Bumped whenever what [`Host::view_complete`] reads changes (an ID handed out, a report
    /// stored, a new epoch): the check is O(cells), and robot links ask for it every step.
    view_version: u64,
    complete_cache: std::cell::Cell<Option<(u64, bool)>>,
}

impl Host {
    pub fn new(cfg: HostConfig, interfaces: usize) -> Self {
        Self {
            cfg,
            interface_up: vec![true; interfaces],
            epoch: 1,
            serial_to_id: HashMap::new(),
            id_to_serial: HashMap::new(),
            next_id: 1,
            reports: BTreeMap::new(),
            outbox: VecDeque::new(),
            broadcast_number: 0,
            seq: 0,
            started_ns: None,
            complete_since_ns: None,
            organized_ns: None,
            last_view_change_ns: 0,
            check_due_ns: None,
            reorg_due_ns: None,
            next_sync_ns: None,
            reorganizations: 0,
            restarts: 0,
            reorg_holdoff_until_ns: 0,
            last_repair_ns: 0,
            outputs: Vec::new(),
            stats: HostStats::default(),
            gave_up: false,
            view_version: 0,
            complete_cache: std::cell::Cell::new(None),
        }
    }

    pub fn epoch(&self) -> u16 {
        self.epoch
    }
    /// Start broadcasts repeated when the map was whole again after a reorganization, so that
    /// cells that booted again (a power cycle) stream too.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    pub fn started_ns(&self) -> Option<u64> {
        self.started_ns
    }
    /// When the neighbour map first became complete (the last missing piece arrived).
    pub fn organized_ns(&self) -> Option<u64> {
        self.organized_ns
    }
    /// True if streaming started without a complete map (organize timeout).
    pub fn gave_up(&self) -> bool {
        self.gave_up
    }
    pub fn reorganizations(&self) -> u32 {
        self.reorganizations
    }
    pub fn reports(&self) -> &BTreeMap<u16, Report> {
        &self.reports
    }
    pub fn stats(&self) -> HostStats {
        self.stats
    }
    pub fn last_view_change_ns(&self) -> u64 {
        self.last_view_change_ns
    }
    /// The IDs handed out, by cell serial number.
    pub fn ids(&self) -> &HashMap<u32, u16> {
        &self.serial_to_id
    }
    pub fn take_outputs(&mut self) -> Vec<HostOutput> {
        std::mem::take(&mut self.outputs)
    }

    /// Move the decoded outputs into `out` (keeps this buffer's allocation).
    pub fn drain_outputs_into(&mut self, out: &mut Vec<HostOutput>) {
        out.append(&mut self.outputs);
    }

    /// Ask the host to keep decoded outputs for the caller.
    pub fn set_collect_outputs(&mut self, on: bool) {
        self.cfg.collect_outputs = on;
    }

    /// Next packet to send into interface k.
    pub fn poll_send(&mut self) -> Option<(u16, Wire, Trace)> {
        self.outbox.pop_front()
    }

    pub fn poll_timeout(&self) -> Option<u64> {
        [self.check_due_ns, self.reorg_due_ns, self.next_sync_ns]
            .into_iter()
            .flatten()
            .min()
    }

    fn next_seq(&mut self) -> u8 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    fn send(&mut self, now_ns: u64, iface: u16, addr: u16, body: Body) {
        let seq = self.next_seq();
        let wire = Packet::new(addr, seq, body).encode();
        self.outbox.push_back((
            iface,
            wire,
            Trace {
                born_ns: now_ns,
                hop_start_ns: now_ns,
                hops: 0,
            },
        ));
    }

    fn broadcast(&mut self, now_ns: u64, body: Body) {
        self.broadcast_number = self.broadcast_number.wrapping_add(1);
        let n = self.broadcast_number;
        for k in 0..self.interface_up.len() {
            if self.interface_up[k] {
                self.send(now_ns, k as u16, n, body);
            }
        }
    }

    fn advertise_all(&mut self, now_ns: u64) {
        for k in 0..self.interface_up.len() {
            if self.interface_up[k] {
                let epoch = self.epoch;
                self.send(
                    now_ns,
                    k as u16,
                    ID_NONE,
                    Body::Tree {
                        hops: 0,
                        sink: k as u16 + 1,
                        epoch,
                    },
                );
            }
        }
    }

    /// The link of interface k broke or came back.
    pub fn handle_interface_link(&mut self, now_ns: u64, iface: u16, up: bool) {
        if let Some(u) = self.interface_up.get_mut(iface as usize) {
            *u = up;
            if !up {
                self.reorg_due_ns
                    .get_or_insert(now_ns + self.cfg.reorg_hold_ns);
            }
        }
    }

    /// A packet arrived from interface k. Bad bytes are counted, never trusted.
    pub fn handle_packet(&mut self, now_ns: u64, iface: u16, wire: &Wire) {
        self.stats.received += 1;
        if self.cfg.collect_outputs {
            self.outputs.push(HostOutput::Raw {
                t_ns: now_ns,
                iface,
                wire: *wire,
            });
        }
        let Ok(pkt) = Packet::decode(wire) else {
            self.stats.decode_errors += 1;
            return;
        };
        match pkt.body {
            Body::Probe { .. } => {
                self.send(
                    now_ns,
                    iface,
                    ID_NONE,
                    Body::ProbeAck {
                        serial: 0,
                        interface: true,
                    },
                );
                let epoch = self.epoch;
                self.send(
                    now_ns,
                    iface,
                    ID_NONE,
                    Body::Tree {
                        hops: 0,
                        sink: iface + 1,
                        epoch,
                    },
                );
            }
            Body::IdRequest { serial, route } => {
                self.stats.id_requests += 1;
                if let Some(id) = self.allocate(serial, pkt.addr) {
                    self.send(
                        now_ns,
                        iface,
                        id,
                        Body::IdAssign {
                            serial,
                            route: Route { ..route },
                        },
                    );
                }
            }
            Body::NeighborReport {
                neighbors,
                hops,
                master,
                serial,
                link_lost,
            } => {
                self.stats.reports += 1;
                self.on_report(
                    now_ns,
                    pkt.addr,
                    Report {
                        neighbors,
                        hops,
                        master,
                        serial,
                        interface: iface,
                        epoch: self.epoch,
                    },
                );
                // a broken link: re-organize, unless an epoch has just started (the flag is repeated
                // until the cell sees a newer epoch, so nothing is missed by holding off)
                if link_lost && now_ns >= self.reorg_holdoff_until_ns {
                    self.reorg_due_ns
                        .get_or_insert(now_ns + self.cfg.reorg_hold_ns);
                }
            }
            Body::Sample(s) => {
                self.stats.samples += 1;
                if self.cfg.collect_outputs {
                    self.outputs.push(HostOutput::Sample {
                        id: pkt.addr,
                        t_ns: now_ns,
                        sample: s,
                    });
                }
            }
            Body::Event {
                modality,
                level,
                value,
                ..
            } => {
                self.stats.events += 1;
                if self.cfg.collect_outputs {
                    self.outputs.push(HostOutput::Event {
                        id: pkt.addr,
                        t_ns: now_ns,
                        modality,
                        level,
                        value,
                    });
                }
            }
            // cells do not send these to the host; ignore
            _ => {}
        }
    }

    /// Phase 3 at the host: a stored ID is kept if no other cell has it; otherwise the lowest
    /// free ID. The same serial always gets the same answer.
    fn allocate(&mut self, serial: u32, stored: u16) -> Option<u16> {
        if let Some(&id) = self.serial_to_id.get(&serial) {
            return Some(id);
        }
        let id =
            if stored != ID_NONE && stored <= ID_MAX && !self.id_to_serial.contains_key(&stored) {
                stored
            } else {
                while self.id_to_serial.contains_key(&self.next_id) {
                    if self.next_id >= ID_MAX {
                        return None;
                    }
                    self.next_id += 1;
                }
                self.next_id
            };
        self.serial_to_id.insert(serial, id);
        self.id_to_serial.insert(id, serial);
        self.view_version += 1;
        self.stats.ids_assigned += 1;
        Some(id)
    }

    fn on_report(&mut self, now_ns: u64, id: u16, r: Report) {
        let old = self.reports.insert(id, r);
        self.view_version += 1;
        if old.map(|o| o.neighbors) != Some(r.neighbors) {
            self.last_view_change_ns = now_ns;
            self.complete_since_ns = None;
            if self.cfg.collect_outputs {
                self.outputs.push(HostOutput::Topology {
                    t_ns: now_ns,
                    epoch: self.epoch,
                });
            }
        }
        // checking the whole map is O(cells): debounce it (the organize time is taken from the
        // report that completed the map, not from the check)
        let due = now_ns + self.cfg.check_debounce_ns;
        self.check_due_ns = Some(self.check_due_ns.map_or(due, |d| d.min(due)));
    }

    /// Is the neighbour map complete: every ID handed out has reported, and every reported cell
    /// neighbour reports back?
    pub fn view_complete(&self) -> bool {
        if let Some((v, complete)) = self.complete_cache.get()
            && v == self.view_version
        {
            return complete;
        }
        let complete = self.check_view();
        self.complete_cache.set(Some((self.view_version, complete)));
        complete
    }

    fn check_view(&self) -> bool {
        if self.reports.is_empty() {
            return false;
        }
        if self.reorganizations == 0 {
            // first organization: every ID handed out must have reported
            if self.serial_to_id.len() != self.reports.len() {
                return false;
            }
        }
        // after a re-organization every reachable cell reports again; cells that did not (dead or
        // cut off) are no longer part of the map
        let current = |id: &u16| {
            self.reports
                .get(id)
                .filter(|r| self.reorganizations == 0 || r.epoch == self.epoch)
        };
        let live: Vec<(&u16, &Report)> = self
            .reports
            .iter()
            .filter(|(id, _)| current(id).is_some())
            .collect();
        !live.is_empty()
            && live.iter().all(|&(&id, r)| {
                r.neighbors.iter().all(|&n| match n {
                    ID_NONE | ID_INTERFACE => true,
                    n => current(&n).is_some_and(|o| o.neighbors.contains(&id)),
                })
            })
    }

    /// The reports that make up the current map (see [`Host::view_complete`]).
    pub fn current_reports(&self) -> impl Iterator<Item = (&u16, &Report)> {
        self.reports
            .iter()
            .filter(move |(_, r)| self.reorganizations == 0 || r.epoch == self.epoch)
    }

    pub fn handle_timer(&mut self, now_ns: u64) {
        if self.check_due_ns.is_some_and(|t| now_ns >= t) {
            self.check_due_ns = None;
            if self.view_complete() {
                if self.complete_since_ns.is_none() {
                    self.complete_since_ns = Some(self.last_view_change_ns);
                    if self.organized_ns.is_none() {
                        self.organized_ns = Some(self.last_view_change_ns);
                    }
                    // whole again after a reorganization: a cell that booted again (power
                    // cycled) has no mode until it hears a start; the others ignore it
                    if self.started_ns.is_some() {
                        self.restart(now_ns);
                    }
                }
                if self.started_ns.is_none() {
                    self.check_due_ns = Some(self.last_view_change_ns + self.cfg.start_quiet_ns);
                    if now_ns >= self.last_view_change_ns + self.cfg.start_quiet_ns {
                        self.start(now_ns);
                    }
                }
            } else if self.started_ns.is_some() {
                // re-organized but still incomplete (a report lost in the burst): after a quiet
                // 50 ms, start one more epoch, which makes every cell report again
                let quiet_until = self.last_view_change_ns + 50_000_000;
                if now_ns >= quiet_until
                    && now_ns
                        >= self
                            .reorg_holdoff_until_ns
                            .max(self.last_repair_ns + 100_000_000)
                {
                    self.last_repair_ns = now_ns;
                    self.reorg_due_ns.get_or_insert(now_ns);
                } else {
                    self.check_due_ns = Some(
                        quiet_until
                            .max(self.last_repair_ns + 100_000_000)
                            .max(now_ns + 1),
                    );
                }
            } else if self.started_ns.is_none() {
                if now_ns >= self.cfg.organize_timeout_ns {
                    self.gave_up = true;
                    self.start(now_ns);
                } else {
                    self.check_due_ns = Some(self.cfg.organize_timeout_ns.max(now_ns + 1));
                }
            }
        }
        if self.reorg_due_ns.is_some_and(|t| now_ns >= t) {
            self.reorg_due_ns = None;
            self.epoch = self.epoch.wrapping_add(1);
            self.reorganizations += 1;
            self.view_version += 1;
            self.reorg_holdoff_until_ns = now_ns + 5_000_000;
            self.advertise_all(now_ns);
        }
        if self.next_sync_ns.is_some_and(|t| now_ns >= t) {
            let period = (1e9 / self.cfg.sync_rate_hz) as u64;
            self.next_sync_ns = self.next_sync_ns.map(|t| t + period.max(1));
            self.broadcast(
                now_ns,
                Body::Sync {
                    host_time_us: (now_ns / 1000) as u32,
                },
            );
        }
    }

    /// Boot: make sure the organization check runs even if no cell ever reports.
    pub fn boot(&mut self, now_ns: u64) {
        self.check_due_ns = Some(now_ns + self.cfg.organize_timeout_ns);
    }

    /// Broadcast the start again (streaming cells ignore it).
    fn restart(&mut self, now_ns: u64) {
        let (started, sync) = (self.started_ns, self.next_sync_ns);
        self.start(now_ns);
        (self.started_ns, self.next_sync_ns) = (started, sync);
        self.restarts += 1;
    }

    fn start(&mut self, now_ns: u64) {
        self.started_ns = Some(now_ns);
        let (mode, rate_hz, temp_rate_hz, accel_rate_hz) = (
            self.cfg.mode,
            self.cfg.rate_hz,
            self.cfg.temp_rate_hz,
            self.cfg.accel_rate_hz,
        );
        self.broadcast(
            now_ns,
            Body::Start {
                mode,
                rate_hz,
                temp_rate_hz,
                accel_rate_hz,
            },
        );
        if self.cfg.sync_rate_hz > 0.0 {
            self.next_sync_ns = Some(now_ns + (1e9 / self.cfg.sync_rate_hz) as u64);
        }
    }
}
