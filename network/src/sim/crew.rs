//! The parts of a skin at work on one or more threads, window by window.
//!
//! A [`Group`] is a contiguous run of parts and their cells; it serves them one after the other
//! up to a window's end, in part order. The coordinator (the thread that owns the host) runs the
//! first group itself and hands the others to worker threads through a [`Crew`]: it publishes
//! the window (its end and what the parts must know of the host), bumps an epoch, and waits
//! until every worker has reported. Between two windows the coordinator alone touches the
//! mailboxes, so a worker's lock is never contended.
//!
//! Why the result does not depend on the number of threads: a part's window depends only on its
//! own queue, the arrivals handed to it at the window's start (in the host's order) and the
//! window itself; what it sends to the host is merged in part order; counters and histograms
//! are sums. The grouping only decides who computes what.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

use cells::Cell;

use super::part::{CellEv, Context, HostView, Lane, Part, Run, Stimuli, ToHost};
use crate::stimulus::SharedStimulus;
use crate::topology::Peer;

/// An arrival for a part's cell, scheduled by the host (`part` is the part's index).
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub(crate) struct Inbound {
    pub part: u32,
    pub t_ns: u64,
    pub ev: CellEv,
}

/// What a window tells the parts: its last instant and the host's start, if known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Window {
    pub end_ns: u64,
    pub host: HostView,
}

/// Parts `first_part..` with their cells (`cells[0]` is cell `parts[0].lo`) and the lane they
/// report to.
pub(crate) struct Group<'a> {
    pub first_part: u32,
    pub parts: &'a mut [Part],
    pub cells: &'a mut [Cell],
    pub lane: &'a mut Lane,
}

impl Group<'_> {
    /// Take the arrivals the host scheduled (each into its part, in order), serve every part up
    /// to the window's end, and return the group's next event time.
    pub fn run_window(
        &mut self,
        inbox: &mut Vec<Inbound>,
        peers: &[[Peer; 4]],
        airtime_ns: u64,
        w: &Window,
        src: &mut Stimuli,
    ) -> Option<u64> {
        for a in inbox.drain(..) {
            self.parts[(a.part - self.first_part) as usize].push(a.t_ns, a.ev);
        }
        let cx = Context {
            peers,
            airtime_ns,
            host: w.host,
        };
        let lo = self.parts.first().map_or(0, |p| p.lo);
        let mut next: Option<u64> = None;
        for part in self.parts.iter_mut() {
            if !part.due(w.end_ns, w.host.streaming_from_ns) {
                next = min_opt(next, part.next_event_ns());
                continue;
            }
            let cells = &mut self.cells[(part.lo - lo) as usize..(part.hi - lo) as usize];
            let mut run = Run {
                part,
                cells,
                cx: &cx,
                lane: &mut *self.lane,
            };
            run.serve(w.end_ns, src);
            next = min_opt(next, part.next_event_ns());
        }
        next
    }
}

pub(crate) fn min_opt(a: Option<u64>, b: Option<u64>) -> Option<u64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    }
}

/// A worker's mailbox: what the coordinator hands it and what it hands back, per window.
#[derive(Debug, Default)]
pub(crate) struct Mail {
    pub inbox: Vec<Inbound>,
    pub outbox: Vec<ToHost>,
    pub next_ns: Option<u64>,
}

/// The coordinator's side of the worker threads.
pub(crate) struct Crew {
    epoch: AtomicU64,
    done: AtomicUsize,
    stop: AtomicBool,
    end_ns: AtomicU64,
    since_ns: AtomicU64,
    from_ns: AtomicU64,
    faults_possible: AtomicBool,
    /// A worker thread panicked: the coordinator stops waiting and panics too.
    failed: AtomicBool,
    /// One per worker thread (the coordinator's own group has none).
    pub mail: Vec<Mutex<Mail>>,
}

const NONE: u64 = u64::MAX;

impl Crew {
    pub fn new(workers: usize) -> Self {
        Crew {
            epoch: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            end_ns: AtomicU64::new(0),
            since_ns: AtomicU64::new(NONE),
            from_ns: AtomicU64::new(NONE),
            faults_possible: AtomicBool::new(false),
            failed: AtomicBool::new(false),
            mail: (0..workers).map(|_| Mutex::new(Mail::default())).collect(),
        }
    }

    /// Start a window on every worker.
    pub fn start(&self, w: &Window) {
        self.end_ns.store(w.end_ns, Ordering::Relaxed);
        self.since_ns
            .store(w.host.streaming_since.unwrap_or(NONE), Ordering::Relaxed);
        self.from_ns
            .store(w.host.streaming_from_ns.unwrap_or(NONE), Ordering::Relaxed);
        self.faults_possible
            .store(w.host.faults_possible, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
        self.epoch.fetch_add(1, Ordering::Release);
    }

    /// Wait until every worker has finished the window started last. Panics when a worker did
    /// (its thread is gone; waiting would never end).
    pub fn wait(&self) {
        let n = self.mail.len();
        spin_until(|| {
            self.done.load(Ordering::Acquire) == n || self.failed.load(Ordering::Acquire)
        });
        assert!(
            !self.failed.load(Ordering::Acquire),
            "a sim worker thread panicked"
        );
    }

    /// Tell the workers to return (after the current window).
    pub fn finish(&self) {
        self.stop.store(true, Ordering::Relaxed);
        self.epoch.fetch_add(1, Ordering::Release);
    }

    fn window(&self) -> Window {
        let opt = |v: u64| (v != NONE).then_some(v);
        Window {
            end_ns: self.end_ns.load(Ordering::Relaxed),
            host: HostView {
                streaming_since: opt(self.since_ns.load(Ordering::Relaxed)),
                streaming_from_ns: opt(self.from_ns.load(Ordering::Relaxed)),
                faults_possible: self.faults_possible.load(Ordering::Relaxed),
            },
        }
    }

    /// A worker thread's loop: one window per epoch until told to finish.
    pub fn work(
        &self,
        me: usize,
        mut g: Group,
        peers: &[[Peer; 4]],
        airtime_ns: u64,
        src: &dyn SharedStimulus,
    ) {
        let _report = ReportPanic(self);
        let mut seen = 0;
        loop {
            spin_until(|| self.epoch.load(Ordering::Acquire) != seen);
            seen = self.epoch.load(Ordering::Acquire);
            if self.stop.load(Ordering::Relaxed) {
                return;
            }
            let w = self.window();
            let mut mail = self.mail[me].lock().unwrap_or_else(|e| e.into_inner());
            let mut inbox = std::mem::take(&mut mail.inbox);
            mail.next_ns =
                g.run_window(&mut inbox, peers, airtime_ns, &w, &mut Stimuli::Shared(src));
            mail.inbox = inbox;
            std::mem::swap(&mut mail.outbox, &mut g.lane.outbox);
            drop(mail);
            self.done.fetch_add(1, Ordering::Release);
        }
    }
}

/// Marks the crew failed if its worker thread unwinds, so that the coordinator does not wait for
/// a window that will never be reported.
struct ReportPanic<'a>(&'a Crew);

impl Drop for ReportPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.failed.store(true, Ordering::Release);
        }
    }
}

/// Tells the workers to return when the coordinator leaves its loop, also by a panic (the scope
/// that joins them would otherwise wait forever).
pub(crate) struct FinishOnDrop<'a>(pub &'a Crew);

impl Drop for FinishOnDrop<'_> {
    fn drop(&mut self) {
        self.0.finish();
    }
}

/// Pause instructions a waiting thread spins through before it starts yielding its core. A
/// handshake between two running cores completes within a few of them; when the other thread is
/// not running — the scheduler put both on one core, or the machine is loaded — spinning only
/// delays it, so the budget stays short (a few microseconds), and yielding does the rest.
/// Measured on the 2-core VM (docs/BENCHMARKS.md): 4,000 made hrp2_touch on two threads 4–8× slower
/// than 200, and 200 left the 10,000-cell topology run and the 5,119-cell skin unchanged.
const SPINS: u32 = 200;

/// Busy-wait briefly, then yield the core so that the other thread, if it shares the core, runs.
fn spin_until(mut ready: impl FnMut() -> bool) {
    let mut i = 0u32;
    while !ready() {
        if i < SPINS {
            std::hint::spin_loop();
            i += 1;
        } else {
            std::thread::yield_now();
        }
    }
}
