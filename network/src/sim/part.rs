//! A part of the skin: a run of cells, numbered contiguously, that no wire leaves. Its cells meet
//! the rest of the network only through the host behind its interfaces, so a part runs on its own
//! between synchronization points: it serves its own event queue up to the window's end and hands
//! what reached an interface to the coordinator.
//!
//! Why a window can run without looking at anyone else: every packet occupies its sender for one
//! airtime before its last bit arrives. Whatever a part sends at `t ≥ T` reaches the host at
//! `t + airtime`, and whatever the host sends reaches a cell at `t + airtime` too, so a window
//! `[T, T + airtime − 1]` receives nothing that was sent in it (the lookahead is the airtime).

use cells::packet::{Kind, Wire};
use cells::scheduler::Trace;
use cells::{Cell, Input};

use cells::Stimulus;
use serde::{Deserialize, Serialize};

use crate::queue::EventQueue;
use crate::stats::Histogram;
use crate::topology::Peer;

/// Events a part serves. Cells are named by their global index.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub(crate) enum CellEv {
    Wake(u32),
    Arrive {
        cell: u32,
        port: u8,
        wire: Wire,
        trace: Trace,
        link_gen: u32,
    },
    LinkDownNotice {
        cell: u32,
        port: u8,
    },
}

/// A packet whose last bit reaches interface `iface` at `t_ns`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub(crate) struct ToHost {
    pub t_ns: u64,
    pub iface: u16,
    pub wire: Wire,
    pub trace: Trace,
    pub link_gen: u32,
    /// Sent while streaming (it counts towards the interface link's busy time).
    pub streaming: bool,
}

/// Where the stimuli of sampling cells come from during a window.
pub(crate) enum Stimuli<'a> {
    Exclusive(&'a mut dyn crate::stimulus::StimulusSource),
    Shared(&'a dyn crate::stimulus::SharedStimulus),
}

impl Stimuli<'_> {
    fn get(&mut self, cell: u32, now_ns: u64) -> Stimulus {
        match self {
            Stimuli::Exclusive(s) => s.stimulus(cell, now_ns),
            Stimuli::Shared(s) => s.stimulus_at(cell, now_ns),
        }
    }
}

/// What the parts know of the host during a window (it changes only between windows).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct HostView {
    /// The host's start of streaming: packets born from then on are data the run measures.
    pub streaming_since: Option<u64>,
    /// The instant the host started (the event that started it, which may be a little before
    /// `streaming_since`): from then on the counters count streaming traffic.
    pub streaming_from_ns: Option<u64>,
    /// Faults are scheduled: cells must not commit transmissions ahead (a failure before the
    /// start would purge the packet).
    pub faults_possible: bool,
}

/// What every part reads and nobody writes during a window.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Context<'a> {
    pub peers: &'a [[Peer; 4]],
    pub airtime_ns: u64,
    pub host: HostView,
}

impl Context<'_> {
    fn streaming(&self, now_ns: u64) -> bool {
        self.host.streaming_from_ns.is_some_and(|f| now_ns >= f)
    }
    /// Whether a cell may commit its next transmission ahead (`Cell::commit_transmit`): not
    /// while faults may strike nor before streaming (the counters split self-organization from
    /// streaming by send time).
    fn commit_ahead(&self, now_ns: u64) -> bool {
        !self.host.faults_possible && self.streaming(now_ns)
    }
}

/// What a worker collects while it runs its parts: the coordinator merges these, and a merge
/// does not depend on which worker ran which part (sums, and a histogram).
#[derive(Debug, Clone, Default)]
pub(crate) struct Lane {
    pub per_hop: Histogram,
    pub outbox: Vec<ToHost>,
}

/// Counters a part keeps (summed over parts for the measurements).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct Counters {
    pub transmissions: u64,
    pub selforg_transmissions: u64,
    pub lost_in_flight: u64,
    pub data_created: u64,
    pub stale_wakes: u64,
    pub events: u64,
}

/// Wake-up times of one cell already in the queue (a handful at most), so that a wake-up already
/// queued is reused instead of scheduled again. Inline up to four, as most cells need.
#[derive(Debug, Clone, Default)]
struct Wakes {
    inline: [u64; 4],
    len: u8,
    more: Vec<u64>,
}

impl Wakes {
    fn contains(&self, t: u64) -> bool {
        self.inline[..self.len as usize].contains(&t) || self.more.contains(&t)
    }
    fn insert(&mut self, t: u64) {
        if (self.len as usize) < self.inline.len() {
            self.inline[self.len as usize] = t;
            self.len += 1;
        } else {
            self.more.push(t);
        }
    }
    fn remove(&mut self, t: u64) {
        let n = self.len as usize;
        if let Some(i) = self.inline[..n].iter().position(|&w| w == t) {
            self.inline[i] = self.inline[n - 1];
            self.len -= 1;
            if let Some(m) = self.more.pop() {
                self.inline[self.len as usize] = m;
                self.len += 1;
            }
        } else if let Some(i) = self.more.iter().position(|&w| w == t) {
            self.more.swap_remove(i);
        }
    }
}

/// The per-cell state the simulator keeps beside the firmware.
#[derive(Debug, Clone)]
struct Slot {
    /// When the cell next needs to run (u64::MAX: nothing requested).
    wake_at: u64,
    wakes: Wakes,
    link_gen: [u32; 4],
    link_up: [bool; 4],
    busy_ns: u64,
}

/// Cells `lo..hi` and their events.
#[derive(Debug, Clone)]
pub(crate) struct Part {
    /// The time of the earliest event in `queue` (u64::MAX: none), kept beside it so that a
    /// window passes over idle parts without looking into their queues.
    next_ns: u64,
    pub lo: u32,
    pub hi: u32,
    queue: EventQueue<CellEv>,
    slots: Vec<Slot>,
    pub c: Counters,
    /// Queue drops of its cells when the host started streaming (self-organization bursts).
    pub drops_at_stream: Option<u64>,
}

impl Part {
    pub fn new(lo: u32, hi: u32) -> Self {
        let slot = Slot {
            wake_at: u64::MAX,
            wakes: Wakes::default(),
            link_gen: [0; 4],
            link_up: [true; 4],
            busy_ns: 0,
        };
        Part {
            next_ns: u64::MAX,
            lo,
            hi,
            queue: EventQueue::new(),
            slots: vec![slot; (hi - lo) as usize],
            c: Counters::default(),
            drops_at_stream: None,
        }
    }

    pub fn cells(&self) -> std::ops::Range<usize> {
        self.lo as usize..self.hi as usize
    }

    pub fn next_event_ns(&self) -> Option<u64> {
        (self.next_ns != u64::MAX).then_some(self.next_ns)
    }

    /// Whether the part has something to do in a window ending at `end_ns` with the host's
    /// start `streaming_from_ns`: an event, or its count of drops at the start.
    pub fn due(&self, end_ns: u64, streaming_from_ns: Option<u64>) -> bool {
        self.next_ns <= end_ns
            || (self.drops_at_stream.is_none() && streaming_from_ns.is_some_and(|f| f <= end_ns))
    }

    /// Re-read the earliest event after the queue was served or pushed to from a [`Run`].
    pub fn refresh_next(&mut self) {
        self.next_ns = self.queue.peek_t().unwrap_or(u64::MAX);
    }

    pub fn pending_events(&self) -> usize {
        self.queue.len()
    }

    pub fn push(&mut self, t_ns: u64, ev: CellEv) {
        self.queue.push(t_ns, ev);
        self.next_ns = self.next_ns.min(t_ns);
    }

    fn slot(&self, cell: u32) -> &Slot {
        &self.slots[(cell - self.lo) as usize]
    }
    fn slot_mut(&mut self, cell: u32) -> &mut Slot {
        &mut self.slots[(cell - self.lo) as usize]
    }

    pub fn link_up(&self, cell: u32, port: u8) -> bool {
        self.slot(cell).link_up[port as usize]
    }
    pub fn link_gen(&self, cell: u32, port: u8) -> u32 {
        self.slot(cell).link_gen[port as usize]
    }
    /// Take the link at (`cell`, `port`) up or down; packets in flight on it are lost.
    pub fn set_link(&mut self, cell: u32, port: u8, up: bool) {
        let s = self.slot_mut(cell);
        s.link_up[port as usize] = up;
        s.link_gen[port as usize] += 1;
    }
    pub fn busy_ns(&self, cell: u32) -> u64 {
        self.slot(cell).busy_ns
    }
    /// Busy times of the part's cells, in order (as a shard measured them).
    pub fn set_busy_ns(&mut self, busy: &[u64]) {
        for (s, &b) in self.slots.iter_mut().zip(busy) {
            s.busy_ns = b;
        }
    }
}

/// A part at work: its cells (`cells[0]` is cell `part.lo`), the shared context and the lane it
/// reports to.
pub(crate) struct Run<'a> {
    pub part: &'a mut Part,
    pub cells: &'a mut [Cell],
    pub cx: &'a Context<'a>,
    pub lane: &'a mut Lane,
}

impl Run<'_> {
    pub fn cell_mut(&mut self, c: u32) -> &mut Cell {
        &mut self.cells[(c - self.part.lo) as usize]
    }

    /// Serve the part's events up to `until_ns` (inclusive).
    pub fn serve(&mut self, until_ns: u64, src: &mut Stimuli) {
        while let Some((t, ev)) = self.part.queue.pop_at_most(until_ns) {
            if self.cx.host.streaming_from_ns.is_some_and(|f| t > f) {
                self.note_stream_start();
            }
            self.part.c.events += 1;
            match ev {
                CellEv::Wake(c) => {
                    let s = self.part.slot_mut(c);
                    s.wakes.remove(t);
                    if s.wake_at == t {
                        s.wake_at = u64::MAX;
                        self.run_cell(c, t, src);
                    } else {
                        self.part.c.stale_wakes += 1;
                    }
                }
                CellEv::Arrive {
                    cell,
                    port,
                    wire,
                    trace,
                    link_gen,
                } => {
                    let s = self.part.slot(cell);
                    if !s.link_up[port as usize] || s.link_gen[port as usize] != link_gen {
                        self.part.c.lost_in_flight += 1;
                        continue;
                    }
                    record_hop(&mut self.lane.per_hop, self.cx, t, &wire, &trace);
                    let input = Input::Packet {
                        port,
                        wire: &wire,
                        trace,
                    };
                    self.cell_mut(cell).handle(t, input);
                    self.drain_cell(cell, t);
                }
                CellEv::LinkDownNotice { cell, port } => {
                    self.cell_mut(cell).handle(t, Input::LinkDown { port });
                    self.drain_cell(cell, t);
                }
            }
        }
        if self
            .cx
            .host
            .streaming_from_ns
            .is_some_and(|f| f <= until_ns)
        {
            self.note_stream_start();
        }
        self.part.refresh_next();
    }

    /// Count the queue drops so far, once, when the part passes the host's start.
    fn note_stream_start(&mut self) {
        if self.part.drops_at_stream.is_none() {
            let drops = self
                .cells
                .iter()
                .map(|c| c.stats().queue_drops.iter().sum::<u64>());
            self.part.drops_at_stream = Some(drops.sum());
        }
    }

    fn run_cell(&mut self, c: u32, now: u64, src: &mut Stimuli) {
        if self.cell_mut(c).next_sample_ns().is_some_and(|t| t <= now) {
            let s = src.get(c, now);
            let before = self.cell_mut(c).stats().originated;
            self.cell_mut(c).handle(now, Input::Sense(&s));
            if self.cx.streaming(now) {
                self.part.c.data_created += self.cell_mut(c).stats().originated - before;
            }
        }
        self.cell_mut(c).handle(now, Input::Timer);
        self.drain_cell(c, now);
    }

    /// Put on the wire what cell `c` sends now (and, if it can tell already, its next
    /// transmission: one event per hop instead of a reception and a wake-up for the end of
    /// processing), then schedule its next wake-up.
    pub fn drain_cell(&mut self, c: u32, now: u64) {
        while let Some(tx) = self.cell_mut(c).poll_transmit(now) {
            self.put_on_wire(c, now, now, &tx);
        }
        if self.cx.commit_ahead(now)
            && let Some((t, tx)) = self.cell_mut(c).commit_transmit(now)
        {
            self.put_on_wire(c, now, t, &tx);
        }
        self.schedule_cell(c, now);
    }

    pub fn schedule_cell(&mut self, c: u32, now: u64) {
        let cell = self.cell_mut(c);
        let next = match (cell.poll_timeout(), cell.next_sample_ns()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let Some(t) = next else { return };
        let t = t.max(now);
        let s = self.part.slot_mut(c);
        if t < s.wake_at || s.wake_at < now {
            s.wake_at = t;
            // A cell typically has its next sampling instant queued when a packet makes it
            // wake earlier; once the packet is out it wants that instant again — reuse it.
            if !s.wakes.contains(t) {
                s.wakes.insert(t);
                self.part.queue.push(t, CellEv::Wake(c));
            }
        }
    }

    /// Cell `c` starts sending `tx` at `start_ns`: arrivals one airtime later on its ports.
    fn put_on_wire(&mut self, c: u32, now_ns: u64, start_ns: u64, tx: &cells::Transmit) {
        let airtime = self.cx.airtime_ns;
        let streaming = self.cx.streaming(now_ns);
        self.part.c.transmissions += 1;
        if streaming {
            self.part.slot_mut(c).busy_ns += airtime;
        } else {
            self.part.c.selforg_transmissions += 1;
        }
        let t = start_ns + airtime;
        let ci = c as usize;
        // the ports of the mask in ascending order
        let mut ports = tx.ports & 0x0F;
        while ports != 0 {
            let p = ports.trailing_zeros() as u8;
            ports &= ports - 1;
            let s = self.part.slot(c);
            if !s.link_up[p as usize] {
                continue;
            }
            let link_gen = s.link_gen[p as usize];
            match self.cx.peers[ci][p as usize] {
                Peer::Cell { cell, port } => self.part.queue.push(
                    t,
                    CellEv::Arrive {
                        cell,
                        port,
                        wire: tx.wire,
                        trace: tx.trace,
                        link_gen,
                    },
                ),
                Peer::Interface(iface) => self.lane.outbox.push(ToHost {
                    t_ns: t,
                    iface,
                    wire: tx.wire,
                    trace: tx.trace,
                    link_gen,
                    streaming,
                }),
                Peer::None => {}
            }
        }
    }
}

pub(crate) fn is_data(wire: &Wire) -> bool {
    wire[0] == Kind::Sample as u8 || wire[0] == Kind::Event as u8
}

/// Per-hop delay of a data packet born while streaming.
pub(crate) fn record_hop(h: &mut Histogram, cx: &Context, now: u64, wire: &Wire, trace: &Trace) {
    if cx.host.streaming_since.is_some_and(|s| trace.born_ns >= s) && is_data(wire) {
        h.record(now - trace.hop_start_ns);
    }
}

/// The finest split of cells `0..n` into runs that no wire leaves: a cut before cell `b` is
/// allowed when no cell before it is wired to `b` or beyond.
pub(crate) fn split_parts(peers: &[[Peer; 4]]) -> Vec<Part> {
    let mut parts = Vec::new();
    let mut lo = 0u32;
    let mut reach = 0u32;
    for (i, ports) in peers.iter().enumerate() {
        for p in ports {
            if let Peer::Cell { cell, .. } = *p {
                reach = reach.max(cell);
            }
        }
        let i = i as u32;
        reach = reach.max(i);
        if reach == i {
            parts.push(Part::new(lo, i + 1));
            lo = i + 1;
        }
    }
    parts
}
