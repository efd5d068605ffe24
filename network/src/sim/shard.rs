//! A skin split over processes, without the I/O: the shard's side ([`ShardSide`]), the
//! coordinator's ([`Sim::attach_shards`] with a [`ShardLink`]) and the messages between them.
//!
//! # Why a shard can run in another process
//!
//! The windows of [`super`] already isolate the parts: during a window `[T, T + airtime − 1]` a
//! part reads only its own queue, the arrivals handed to it at the window's start and what the
//! window says of the host ([`WindowMsg`]); what it sends to an interface reaches the host after
//! the window. So a contiguous run of parts (a [`Share`]) can serve its windows anywhere, as long
//! as it gets the same messages in the same order. The coordinator keeps the host (and, in a
//! co-simulation, the world and the controller) and runs every window in lockstep:
//!
//! 1. to every shard with work in the window (an event at or before its end, an arrival, or a
//!    new host view), a [`WindowMsg`] with the host's arrivals for it, in the host's order;
//! 2. it serves the host's own events of the window meanwhile;
//! 3. it takes each shard's [`WindowDone`] in shard order (= part order) and hands the packets
//!    to the host's queue, as the threads' lanes do.
//!
//! That is the same sequence of queue operations as one process with any number of threads,
//! hence the same run: the report, the host's outputs and a recording are identical.
//!
//! # Stimuli
//!
//! A window message says which stimulus source the coordinator runs with
//! ([`StimulusSpec`]). A scripted one is rebuilt in the shard from its parameters. The
//! co-simulation's world is not: it stays in the coordinator, and its stimuli are a function of
//! the cell alone during one world step (sample-and-hold, `engine::cosim`). At the first window
//! of a step the shard asks for every cell of its share whose next sample falls in the step
//! ([`ShardSide::wanted`]); a cell that samples unannounced within the step (one that boots,
//! say) is asked for alone ([`StimulusTable`]). Either way the cell gets the value it would get in
//! one process.
//!
//! # What is not sharded
//!
//! Faults and power cycles touch every part between windows; a run with faults is refused
//! ([`Sim::attach_shards`]). At the end, [`Sim::finish_shards`] brings the shards' cells and
//! counters back, so that the reports read one whole simulation.

use std::ops::Range;
use std::sync::Mutex;

use cells::{Cell, Stimulus};
use serde::{Deserialize, Serialize};

use super::crew::{Group, Inbound, Window};
use super::part::{CellEv, Counters, HostView, Lane, Part, Stimuli, ToHost};
use super::{Sim, min_opt};
use crate::stats::Histogram;
use crate::stimulus::{AtRest, PressPlan, ScriptedPresses, SharedStimulus, StimulusSpec};
use crate::topology::{Peer, Topology};

/// One shard's share of a skin: parts `parts` with cells `cells`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Share {
    pub parts: Range<u32>,
    pub cells: Range<u32>,
}

/// The `n` shares of a simulation's parts, contiguous and of about equal cell counts (the
/// threads' grouping); an error when there are fewer parts than shares.
pub fn shares(sim: &Sim, n: usize) -> Result<Vec<Share>, String> {
    let parts = &sim.parts;
    if n == 0 || n > parts.len() {
        return Err(format!(
            "{n} shards for a skin of {} part(s) (runs of patches that no wire joins): give 1 to {}",
            parts.len(),
            parts.len()
        ));
    }
    let cells = sim.cells.len();
    let mut out = Vec::with_capacity(n);
    let mut first = 0usize;
    for k in 0..n {
        let others = n - k - 1;
        let end = if others == 0 {
            parts.len()
        } else {
            let goal = cells * (k + 1) / n;
            let upto = parts.iter().take_while(|p| p.hi as usize <= goal).count();
            upto.max(first + 1).min(parts.len() - others)
        };
        out.push(Share {
            parts: first as u32..end as u32,
            cells: parts[first].lo..parts[end - 1].hi,
        });
        first = end;
    }
    Ok(out)
}

/// Coordinator → shard: one window.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WindowMsg {
    /// Windows sent to this shard so far, this one included (1, 2, …).
    pub seq: u64,
    /// The coordinator's `run_until` calls so far: a new value is a new world step.
    pub step: u64,
    /// The end of the current `run_until` (the world step's instant).
    pub step_end_ns: u64,
    pub stimulus: StimulusSpec,
    pub(crate) end_ns: u64,
    pub(crate) host: HostView,
    pub(crate) inbox: Vec<Inbound>,
}

/// Shard → coordinator: what its share sent to the interfaces in a window, and its next event.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WindowDone {
    pub seq: u64,
    pub(crate) outbox: Vec<ToHost>,
    pub(crate) next_ns: Option<u64>,
}

/// Shard → coordinator at the end: its cells and its parts' counters.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShardFinal {
    pub(crate) parts: Vec<PartFinal>,
    pub(crate) cells: Vec<Cell>,
    pub(crate) per_hop: Histogram,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct PartFinal {
    c: Counters,
    drops_at_stream: Option<u64>,
    busy_ns: Vec<u64>,
    pending: u64,
}

/// A shard that stopped answering, or answered what it cannot have computed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShardLost {
    pub shard: usize,
    pub why: String,
}

/// The coordinator's transport to its shards (zenoh in `adapters::shards`; a test may pass
/// them in memory).
pub trait ShardLink: Send {
    /// Hand each shard named its window.
    fn send(&mut self, msgs: Vec<(usize, WindowMsg)>) -> Result<(), ShardLost>;
    /// The replies of the shards sent to last, in the order of `shards`; stimulus requests that
    /// come meanwhile are answered from `src`.
    fn collect(
        &mut self,
        shards: &[usize],
        src: &dyn SharedStimulus,
    ) -> Result<Vec<WindowDone>, ShardLost>;
    /// Tell every shard to end, and take what it hands back, in shard order.
    fn finish(&mut self) -> Result<Vec<ShardFinal>, ShardLost>;
}

/// The coordinator's state of a sharded run.
pub(crate) struct Remote {
    pub link: Box<dyn ShardLink>,
    pub shares: Vec<Share>,
    pub next_ns: Vec<Option<u64>>,
    pub primed: bool,
    pub inbox: Vec<Vec<Inbound>>,
    pub sent_view: Vec<Option<HostView>>,
    pub seq: Vec<u64>,
    pub step: u64,
    pub lost: Option<ShardLost>,
    pub finished: bool,
    pub pending: u64,
}

impl Remote {
    pub fn shard_of(&self, part: u32) -> usize {
        self.shares.partition_point(|s| s.parts.end <= part)
    }
    pub fn next_ns(&self) -> Option<u64> {
        self.next_ns.iter().copied().fold(None, min_opt)
    }
}

/// [`Remote`] in a [`Sim`], which stays `Clone` for the unsharded case.
pub(crate) struct RemoteSlot(pub Option<Remote>);

impl Clone for RemoteSlot {
    fn clone(&self) -> Self {
        assert!(
            self.0.is_none(),
            "a sharded simulation cannot be cloned: its parts run in other processes"
        );
        RemoteSlot(None)
    }
}

impl std::ops::Deref for RemoteSlot {
    type Target = Option<Remote>;
    fn deref(&self) -> &Option<Remote> {
        &self.0
    }
}

impl std::ops::DerefMut for RemoteSlot {
    fn deref_mut(&mut self) -> &mut Option<Remote> {
        &mut self.0
    }
}

/// Asks the coordinator for the stimuli of cells at a world step (blocking; `None`: it is
/// gone).
pub type FetchStimuli<'a> = &'a (dyn Fn(u64, &[u32]) -> Option<Vec<Stimulus>> + Sync);

/// The stimuli a shard fetched for the current world step (for [`StimulusSpec::PerStep`]).
pub struct StimulusTable<'a> {
    lo: u32,
    step: Mutex<(u64, Vec<Option<Stimulus>>)>,
    /// Asks the coordinator for cells the prefetch missed (blocking; `None`: it is gone).
    fetch: FetchStimuli<'a>,
    misses: Mutex<u64>,
}

impl<'a> StimulusTable<'a> {
    pub fn new(share: &Share, fetch: FetchStimuli<'a>) -> Self {
        let n = (share.cells.end - share.cells.start) as usize;
        Self {
            lo: share.cells.start,
            step: Mutex::new((0, vec![None; n])),
            fetch,
            misses: Mutex::new(0),
        }
    }

    /// Forget the last step's values and keep these for `step`.
    pub fn fill(&self, step: u64, cells: &[u32], values: &[Stimulus]) {
        let mut g = self.step.lock().unwrap_or_else(|e| e.into_inner());
        if g.0 != step {
            g.0 = step;
            g.1.iter_mut().for_each(|v| *v = None);
        }
        for (&c, v) in cells.iter().zip(values) {
            if let Some(slot) = g.1.get_mut((c - self.lo) as usize) {
                *slot = Some(*v);
            }
        }
    }

    pub fn step(&self) -> u64 {
        self.step.lock().unwrap_or_else(|e| e.into_inner()).0
    }

    /// Cells the prefetch did not cover and were asked for alone.
    pub fn misses(&self) -> u64 {
        *self.misses.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl SharedStimulus for StimulusTable<'_> {
    fn stimulus_at(&self, cell: u32, _now_ns: u64) -> Stimulus {
        let i = cell.wrapping_sub(self.lo) as usize;
        let step = {
            let g = self.step.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(Some(s)) = g.1.get(i) {
                return *s;
            }
            g.0
        };
        *self.misses.lock().unwrap_or_else(|e| e.into_inner()) += 1;
        match (self.fetch)(step, &[cell]).and_then(|v| v.first().copied()) {
            Some(s) => {
                self.fill(step, &[cell], &[s]);
                s
            }
            None => Stimulus::at_rest(),
        }
    }
}

/// The stimulus source a window names, as the shard has it: a scripted one rebuilt from its
/// parameters (and kept while they stay the same), the world's from `per_step`.
#[derive(Default)]
pub struct ShardStimuli {
    presses: Option<(PressPlan, ScriptedPresses)>,
}

impl ShardStimuli {
    pub fn source<'a>(
        &'a mut self,
        spec: StimulusSpec,
        topo: &Topology,
        per_step: &'a dyn SharedStimulus,
    ) -> &'a dyn SharedStimulus {
        match spec {
            StimulusSpec::AtRest => &AtRest,
            StimulusSpec::PerStep => per_step,
            StimulusSpec::Presses(p) => {
                if self.presses.as_ref().is_none_or(|(q, _)| *q != p) {
                    self.presses = Some((p, ScriptedPresses::from_plan(topo, &p)));
                }
                match &self.presses {
                    Some((_, s)) => s,
                    None => &AtRest,
                }
            }
        }
    }
}

/// A shard's share of a simulation at work.
pub struct ShardSide {
    pub index: usize,
    share: Share,
    parts: Vec<Part>,
    cells: Vec<Cell>,
    lane: Lane,
    peers: Vec<[Peer; 4]>,
    airtime_ns: u64,
    seq: u64,
    /// The last window's end: arrivals must come after it.
    last_end_ns: Option<u64>,
    wanted_step: u64,
}

impl ShardSide {
    /// Share `k` of `shares`, cut from a booted simulation built from the same scenario and seed
    /// as the coordinator's (its host side is dropped: the coordinator's host is the one).
    pub fn new(mut sim: Sim, shares: &[Share], k: usize) -> Result<Self, String> {
        let share = shares
            .get(k)
            .cloned()
            .ok_or_else(|| format!("shard {} of {}", k + 1, shares.len()))?;
        if !sim.topo.faults.is_empty() {
            return Err(NO_FAULTS.into());
        }
        let range = share.parts.start as usize..share.parts.end as usize;
        let parts: Vec<Part> = sim.parts.drain(range).collect();
        let cells: Vec<Cell> = sim
            .cells
            .drain(share.cells.start as usize..share.cells.end as usize)
            .collect();
        Ok(Self {
            index: k,
            share,
            parts,
            cells,
            lane: Lane::default(),
            peers: std::mem::take(&mut sim.topo.peers),
            airtime_ns: sim.airtime_ns,
            seq: 0,
            last_end_ns: None,
            wanted_step: 0,
        })
    }

    pub fn share(&self) -> &Share {
        &self.share
    }

    /// Whether a window could have come from a coordinator of this share: its number follows
    /// the last, it ends after the last, and every arrival is for a cell port of the share, after
    /// the last window.
    pub fn check(&self, w: &WindowMsg) -> Result<(), String> {
        if w.seq != self.seq + 1 {
            return Err(format!("window {} after {}", w.seq, self.seq));
        }
        if self.last_end_ns.is_some_and(|e| w.end_ns <= e) {
            return Err(format!("a window ending at {} ns goes back", w.end_ns));
        }
        let after = self.last_end_ns.map_or(0, |e| e + 1);
        for a in &w.inbox {
            let Some(p) = a
                .part
                .checked_sub(self.share.parts.start)
                .and_then(|i| self.parts.get(i as usize))
            else {
                return Err(format!("an arrival for part {} (not ours)", a.part));
            };
            let (cell, port) = match a.ev {
                CellEv::Arrive { cell, port, .. } | CellEv::LinkDownNotice { cell, port } => {
                    (cell, port)
                }
                CellEv::Wake(cell) => (cell, 0),
            };
            if !(p.lo..p.hi).contains(&cell) || port >= 4 || a.t_ns < after {
                return Err(format!(
                    "an arrival for cell {cell} port {port} at {} ns",
                    a.t_ns
                ));
            }
        }
        Ok(())
    }

    /// At a window that starts a new world step under [`StimulusSpec::PerStep`]: the cells of
    /// the share whose next sample falls in the step (to fetch before the window runs).
    pub fn wanted(&mut self, w: &WindowMsg) -> Option<Vec<u32>> {
        if w.stimulus != StimulusSpec::PerStep || w.step == self.wanted_step {
            return None;
        }
        self.wanted_step = w.step;
        let lo = self.share.cells.start;
        Some(
            self.cells
                .iter()
                .enumerate()
                .filter(|(_, c)| c.next_sample_ns().is_some_and(|t| t <= w.step_end_ns))
                .map(|(i, _)| lo + i as u32)
                .collect(),
        )
    }

    /// Serve the share's parts through window `w` (checked with [`Self::check`]).
    pub fn run(&mut self, mut w: WindowMsg, src: &dyn SharedStimulus) -> WindowDone {
        self.seq = w.seq;
        self.last_end_ns = Some(w.end_ns);
        let window = Window {
            end_ns: w.end_ns,
            host: w.host,
        };
        let mut g = Group {
            first_part: self.share.parts.start,
            parts: &mut self.parts,
            cells: &mut self.cells,
            lane: &mut self.lane,
        };
        let next = g.run_window(
            &mut w.inbox,
            &self.peers,
            self.airtime_ns,
            &window,
            &mut Stimuli::Shared(src),
        );
        WindowDone {
            seq: w.seq,
            outbox: std::mem::take(&mut self.lane.outbox),
            next_ns: next,
        }
    }

    /// What the coordinator needs for its reports: the cells and the parts' counters.
    pub fn finish(self) -> ShardFinal {
        let parts = self
            .parts
            .iter()
            .map(|p| PartFinal {
                c: p.c,
                drops_at_stream: p.drops_at_stream,
                busy_ns: (p.lo..p.hi).map(|c| p.busy_ns(c)).collect(),
                pending: p.pending_events() as u64,
            })
            .collect();
        ShardFinal {
            parts,
            cells: self.cells,
            per_hop: self.lane.per_hop,
        }
    }
}

pub(crate) const NO_FAULTS: &str =
    "a run with faults or power cycles cannot be split into shards (they touch every part at once)";

impl Sim {
    /// Run this simulation's parts in shards behind `link` from now on: `shares` as
    /// [`shares`] made them, the shards built from the same scenario and seed and booted. Call
    /// before the first [`Sim::run_until`] (before or after [`Sim::boot`]): until then this
    /// process's copies of the parts are the shards' state.
    pub fn attach_shards(
        &mut self,
        shares: Vec<Share>,
        link: Box<dyn ShardLink>,
    ) -> Result<(), String> {
        if !self.topo.faults.is_empty() {
            return Err(NO_FAULTS.into());
        }
        if self.windows > 0 || self.now_ns > 0 {
            return Err("shards are attached before the simulation runs".into());
        }
        let n = shares.len();
        *self.remote = Some(Remote {
            link,
            shares,
            next_ns: vec![None; n],
            primed: false,
            inbox: vec![Vec::new(); n],
            sent_view: vec![None; n],
            seq: vec![0; n],
            step: 0,
            lost: None,
            finished: false,
            pending: 0,
        });
        Ok(())
    }

    /// At the first run: the shards' next events are those of this process's copies (booted
    /// the same way, nothing run yet).
    pub(super) fn prime_shards(&mut self) {
        let parts = &self.parts;
        if let Some(r) = self.remote.as_mut().filter(|r| !r.primed) {
            r.primed = true;
            for (k, s) in r.shares.iter().enumerate() {
                r.next_ns[k] = parts[s.parts.start as usize..s.parts.end as usize]
                    .iter()
                    .filter_map(Part::next_event_ns)
                    .min();
            }
        }
    }

    /// The shard that was lost, if one was: the run stopped there.
    pub fn shard_lost(&self) -> Option<&ShardLost> {
        self.remote.as_ref().and_then(|r| r.lost.as_ref())
    }

    /// Patch names of shard `k`'s cells.
    pub fn shard_patches(&self, k: usize) -> Vec<String> {
        let Some(share) = self.remote.as_ref().and_then(|r| r.shares.get(k)) else {
            return Vec::new();
        };
        let mut names: Vec<String> = Vec::new();
        for c in share.cells.clone() {
            let p = self.topo.sites[c as usize].patch as usize;
            let name = self.topo.patch_names.get(p).cloned().unwrap_or_default();
            if names.last() != Some(&name) && !names.contains(&name) {
                names.push(name);
            }
        }
        names
    }

    /// End a sharded run: the shards hand back their cells and counters, which replace this
    /// process's stale copies, so that [`Sim::measurements`] and the reports read the whole
    /// run. Nothing to do when not sharded or done already; after a lost shard, nothing comes
    /// back from any.
    pub fn finish_shards(&mut self) -> Result<(), ShardLost> {
        let Some(r) = self.remote.as_mut() else {
            return Ok(());
        };
        if r.finished {
            return r.lost.clone().map_or(Ok(()), Err);
        }
        r.finished = true;
        if let Some(l) = &r.lost {
            return Err(l.clone());
        }
        let finals = r.link.finish().inspect_err(|e| r.lost = Some(e.clone()))?;
        let shares = r.shares.clone();
        for (k, (f, share)) in finals.into_iter().zip(&shares).enumerate() {
            self.absorb(share, f)
                .map_err(|why| ShardLost { shard: k, why })?;
        }
        Ok(())
    }

    fn absorb(&mut self, share: &Share, f: ShardFinal) -> Result<(), String> {
        let bad = |what: &str| Err(format!("its final state does not fit its share: {what}"));
        let (lo, hi) = (share.cells.start as usize, share.cells.end as usize);
        if f.cells.len() != hi - lo {
            return bad("cell count");
        }
        if f.parts.len() != (share.parts.end - share.parts.start) as usize {
            return bad("part count");
        }
        if !f.per_hop.well_formed() {
            return bad("histogram");
        }
        let parts = &mut self.parts[share.parts.start as usize..share.parts.end as usize];
        for (p, pf) in parts.iter().zip(&f.parts) {
            if pf.busy_ns.len() != (p.hi - p.lo) as usize {
                return bad("busy times");
            }
        }
        let mut pending = 0u64;
        for (p, pf) in parts.iter_mut().zip(f.parts) {
            p.c = pf.c;
            p.drops_at_stream = pf.drops_at_stream;
            p.set_busy_ns(&pf.busy_ns);
            pending = pending.saturating_add(pf.pending);
        }
        for (slot, c) in self.cells[lo..hi].iter_mut().zip(f.cells) {
            *slot = c;
        }
        let lane = Lane {
            per_hop: f.per_hop,
            ..Lane::default()
        };
        self.lanes.push(lane);
        if let Some(r) = self.remote.as_mut() {
            r.pending = r.pending.saturating_add(pending);
        }
        Ok(())
    }

    /// [`Sim::run_until`]'s windows with the parts in shards.
    pub(super) fn run_remote(
        &mut self,
        segment_end: u64,
        src: &dyn SharedStimulus,
        spec: StimulusSpec,
        until_ns: u64,
    ) {
        let Some(mut next) = self.remote.as_ref().map(Remote::next_ns) else {
            return;
        };
        while let Some(mut w) = self.plan_window(next, segment_end) {
            self.windows += 1;
            let host_first = self.streaming_from_ns.is_none();
            if host_first {
                self.serve_host(&mut w);
            }
            let Some(asked) = self.send_window(&w, spec, until_ns) else {
                return;
            };
            if !host_first {
                self.serve_host(&mut w);
            }
            match self.collect_window(&asked, &w, src) {
                Some(n) => next = n,
                None => return,
            }
        }
    }

    /// Step 1 of a window: the shards with work get it. `None` when a shard is lost.
    fn send_window(&mut self, w: &Window, spec: StimulusSpec, until_ns: u64) -> Option<Vec<usize>> {
        let r = self.remote.as_mut()?;
        let mut msgs = Vec::new();
        for k in 0..r.shares.len() {
            let busy = r.next_ns[k].is_some_and(|t| t <= w.end_ns) || !r.inbox[k].is_empty();
            if !busy && r.sent_view[k] == Some(w.host) {
                continue;
            }
            r.sent_view[k] = Some(w.host);
            r.seq[k] += 1;
            msgs.push((
                k,
                WindowMsg {
                    seq: r.seq[k],
                    step: r.step,
                    step_end_ns: until_ns,
                    stimulus: spec,
                    end_ns: w.end_ns,
                    host: w.host,
                    inbox: std::mem::take(&mut r.inbox[k]),
                },
            ));
        }
        let asked: Vec<usize> = msgs.iter().map(|(k, _)| *k).collect();
        if let Err(e) = r.link.send(msgs) {
            r.lost = Some(e);
            return None;
        }
        Some(asked)
    }

    /// Step 3 of a window: the replies into the host's queue, the host's sends into the
    /// shards' inboxes. Returns the next event time, `None` when a shard is lost.
    fn collect_window(
        &mut self,
        asked: &[usize],
        w: &Window,
        src: &dyn SharedStimulus,
    ) -> Option<Option<u64>> {
        let r = self.remote.as_mut()?;
        let replies = match r.link.collect(asked, src) {
            Ok(v) => v,
            Err(e) => {
                r.lost = Some(e);
                return None;
            }
        };
        let interfaces = self.topo.interfaces.len();
        for (&k, done) in asked.iter().zip(&replies) {
            let bad = done.seq != r.seq[k]
                || done.next_ns.is_some_and(|t| t <= w.end_ns)
                || done
                    .outbox
                    .iter()
                    .any(|a| a.t_ns <= w.end_ns || a.iface as usize >= interfaces);
            if bad {
                r.lost = Some(ShardLost {
                    shard: k,
                    why: "it answered a window with packets it cannot have sent".into(),
                });
                return None;
            }
            r.next_ns[k] = done.next_ns;
        }
        for mut done in replies {
            self.hand_to_host(&mut done.outbox);
        }
        let r = self.remote.as_mut()?;
        for a in self.to_parts.drain(..) {
            let k = r.shard_of(a.part);
            r.next_ns[k] = min_opt(r.next_ns[k], Some(a.t_ns));
            r.inbox[k].push(a);
        }
        Some(r.next_ns())
    }
}
