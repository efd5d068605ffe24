//! The forwarding engine of a cell: five bounded input queues (four ports and the cell's own data)
//! served round robin (001 Table 2), one packet at a time.
//!
//! Model: the cell's processor handles one packet per slot and transmits it on one or several ports
//! at once (a broadcast goes out on all its ports in the same slot). A packet becomes eligible a
//! processing delay after it was fully received (or created); the engine then serves the sources in
//! round-robin order, skipping empty ones. With all five sources busy a packet waits for at most four
//! others before its own slot, which is what makes the worst-case forwarding delay
//! processing + 5 × packet airtime (25 µs + 5 × 50 µs = 275 µs with the defaults).

use std::collections::VecDeque;

use crate::packet::Wire;

/// Number of sources: four ports plus the cell's own data.
pub const SOURCES: usize = 5;
/// Source index of the cell's own packets.
pub const OWN: usize = 4;

/// Instrumentation carried beside a packet through the emulation (not on the wire): lets the
/// runtime measure per-hop and end-to-end delays without changing the cell's behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Trace {
    /// When the packet was created by its originating cell or the host.
    pub born_ns: u64,
    /// When the current hop started (reception complete at this cell, or creation).
    pub hop_start_ns: u64,
    /// Hops travelled so far.
    pub hops: u16,
}

/// A packet waiting in a queue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Queued {
    pub wire: Wire,
    /// Bit mask of the ports to send it on.
    pub ports: u8,
    pub eligible_ns: u64,
    pub trace: Trace,
}

/// A queued packet with the source it came from (the source fits in `Queued`'s padding, so an
/// entry is no larger than a packet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
struct Entry {
    wire: Wire,
    ports: u8,
    source: u8,
    eligible_ns: u64,
    trace: Trace,
}

impl Entry {
    fn new(source: usize, q: Queued) -> Self {
        Self {
            wire: q.wire,
            ports: q.ports,
            source: source as u8,
            eligible_ns: q.eligible_ns,
            trace: q.trace,
        }
    }
    fn queued(self) -> Queued {
        Queued {
            wire: self.wire,
            ports: self.ports,
            eligible_ns: self.eligible_ns,
            trace: self.trace,
        }
    }
}

/// Room one cell's buffer keeps once it is empty (see [`RoundRobin`]).
const SPARE_ENTRIES: usize = 4;

/// Round-robin arbiter over five bounded FIFO queues.
///
/// The five queues share one buffer: every packet in arrival order, tagged with its source, so a
/// source's packets keep their order and its front is its first entry there. A cell seldom holds
/// more than a few packets, and five buffers each kept their room once used (about 600 bytes per
/// cell of a 10,000-cell skin); one buffer keeps one, and gives a burst's room back once it is
/// empty. Finding the fronts is a scan of the few entries a cell holds.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RoundRobin {
    entries: VecDeque<Entry>,
    /// Packets per source.
    lens: [u32; SOURCES],
    /// Bit `s` set: source `s` has packets (the engine looks only at those).
    nonempty: u8,
    /// The earliest `eligible_ns` of the sources' fronts (`u64::MAX` when all are empty): the
    /// driver asks for it after every packet, and a pop before it finds nothing.
    earliest_ns: u64,
    capacity: u32,
    next: u8,
    dropped: [u64; SOURCES],
}

impl RoundRobin {
    pub fn new(capacity: usize) -> Self {
        Self {
            entries: VecDeque::new(),
            lens: [0; SOURCES],
            nonempty: 0,
            earliest_ns: u64::MAX,
            // more than 2^32 packets would not fit in memory anyway
            capacity: capacity.clamp(1, u32::MAX as usize) as u32,
            next: 0,
            dropped: [0; SOURCES],
        }
    }

    /// Queue a packet from `source`; a full queue drops it (counted) and returns false.
    #[inline]
    pub fn push(&mut self, source: usize, q: Queued) -> bool {
        if self.lens[source] >= self.capacity {
            self.dropped[source] += 1;
            return false;
        }
        if self.lens[source] == 0 {
            // a new front
            self.earliest_ns = self.earliest_ns.min(q.eligible_ns);
        }
        self.entries.push_back(Entry::new(source, q));
        self.lens[source] += 1;
        self.nonempty |= 1 << source;
        true
    }

    /// Where each source's front is in `entries` (`usize::MAX`: the source is empty).
    fn fronts(&self) -> [usize; SOURCES] {
        let mut at = [usize::MAX; SOURCES];
        let mut missing = self.nonempty;
        for (i, e) in self.entries.iter().enumerate() {
            if missing == 0 {
                break;
            }
            let bit = 1 << e.source;
            if missing & bit != 0 {
                missing &= !bit;
                at[e.source as usize] = i;
            }
        }
        at
    }

    /// The earliest `eligible_ns` of the fronts, recomputed (after the fronts changed).
    fn front_minimum(&self) -> u64 {
        self.fronts()
            .iter()
            .filter(|&&i| i != usize::MAX)
            .map(|&i| self.entries[i].eligible_ns)
            .min()
            .unwrap_or(u64::MAX)
    }

    /// The next packet in round-robin order whose processing is done by `now_ns`.
    #[inline]
    pub fn pop_eligible(&mut self, now_ns: u64) -> Option<(usize, Queued)> {
        // the engine polls mostly while the packets it has are still in processing: answer that
        // without a call
        if self.nonempty == 0 || self.earliest_ns > now_ns {
            return None;
        }
        self.pop_first_eligible(now_ns)
    }

    /// [`Self::pop_eligible`] once some front is eligible by `now_ns` (`earliest_ns <= now_ns`).
    fn pop_first_eligible(&mut self, now_ns: u64) -> Option<(usize, Queued)> {
        debug_assert!(self.nonempty != 0 && self.earliest_ns <= now_ns);
        let e = if self.nonempty.is_power_of_two() {
            // one source (a relaying cell, mostly): every entry is its own, the first is its
            // front and eligible, and the next one is the new front
            let e = self.entries.pop_front()?;
            self.earliest_ns = self.entries.front().map_or(u64::MAX, |n| n.eligible_ns);
            e
        } else {
            let fronts = self.fronts();
            let s = (0..SOURCES)
                .map(|k| (self.next as usize + k) % SOURCES)
                .find(|&s| {
                    fronts[s] != usize::MAX && self.entries[fronts[s]].eligible_ns <= now_ns
                })?;
            let at = fronts[s];
            let e = self.entries.remove(at)?;
            // the other fronts keep their times; this source's new front is its next entry
            let others = (0..SOURCES)
                .filter(|&k| k != s && fronts[k] != usize::MAX)
                .map(|k| self.entries[fronts[k] - usize::from(fronts[k] > at)].eligible_ns);
            let own = self
                .entries
                .range(at..)
                .find(|n| n.source as usize == s)
                .map(|n| n.eligible_ns);
            self.earliest_ns = others.chain(own).min().unwrap_or(u64::MAX);
            e
        };
        let s = e.source as usize;
        self.lens[s] -= 1;
        if self.lens[s] == 0 {
            self.nonempty &= !(1 << s);
        }
        if self.entries.is_empty() && self.entries.capacity() > 2 * SPARE_ENTRIES {
            self.entries.shrink_to(SPARE_ENTRIES);
        }
        self.next = if s + 1 == SOURCES { 0 } else { s as u8 + 1 };
        Some((s, e.queued()))
    }

    /// Earliest time a queued packet becomes eligible.
    #[inline]
    pub fn next_eligible_ns(&self) -> Option<u64> {
        (self.nonempty != 0).then_some(self.earliest_ns)
    }

    pub fn is_empty(&self) -> bool {
        self.nonempty == 0
    }

    pub fn len(&self, source: usize) -> usize {
        self.lens[source] as usize
    }

    /// Packets dropped per source because its queue was full.
    pub fn dropped(&self) -> [u64; SOURCES] {
        self.dropped
    }

    /// Remove every queued packet (a reset); returns how many were lost.
    pub fn clear(&mut self) -> usize {
        let n = self.entries.len();
        self.entries.clear();
        self.entries.shrink_to(SPARE_ENTRIES);
        self.lens = [0; SOURCES];
        self.nonempty = 0;
        self.earliest_ns = u64::MAX;
        n
    }

    /// Drop queued packets that were to go out on `port` only (the port's link is gone).
    pub fn purge_port(&mut self, port: u8) -> usize {
        let before = self.entries.len();
        for e in self.entries.iter_mut() {
            e.ports &= !(1 << port);
        }
        self.entries.retain(|e| e.ports != 0);
        self.lens = [0; SOURCES];
        for e in &self.entries {
            self.lens[e.source as usize] += 1;
        }
        self.nonempty = 0;
        for (s, &n) in self.lens.iter().enumerate() {
            if n > 0 {
                self.nonempty |= 1 << s;
            }
        }
        self.earliest_ns = self.front_minimum();
        before - self.entries.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(t: u64) -> Queued {
        Queued {
            wire: [0; 20],
            ports: 1,
            eligible_ns: t,
            trace: Trace::default(),
        }
    }

    #[test]
    fn serves_sources_in_turn() {
        let mut rr = RoundRobin::new(4);
        for s in 0..SOURCES {
            rr.push(s, q(0));
            rr.push(s, q(0));
        }
        let order: Vec<usize> = (0..10).map(|_| rr.pop_eligible(0).unwrap().0).collect();
        assert_eq!(order, vec![0, 1, 2, 3, 4, 0, 1, 2, 3, 4]);
        assert!(rr.pop_eligible(0).is_none());
    }

    #[test]
    fn skips_packets_still_in_processing() {
        let mut rr = RoundRobin::new(4);
        rr.push(0, q(100));
        rr.push(3, q(10));
        assert_eq!(rr.pop_eligible(10).unwrap().0, 3);
        assert!(rr.pop_eligible(50).is_none());
        assert_eq!(rr.next_eligible_ns(), Some(100));
    }

    #[test]
    fn full_queue_drops_and_counts() {
        let mut rr = RoundRobin::new(2);
        assert!(rr.push(1, q(0)));
        assert!(rr.push(1, q(0)));
        assert!(!rr.push(1, q(0)));
        assert_eq!(rr.dropped()[1], 1);
    }
    /// The one shared buffer never disagrees with five plain queues (the arbiter as first
    /// written): random pushes, pops, purges and clears give the same packets in the same order,
    /// the same next eligible time, lengths and drop counts. Phases alternate between mostly
    /// pushing (full queues, drops, many sources) and mostly popping (one source left, the buffer
    /// emptied and shrunk), with queues short (3) and long (12, past the buffer's kept room).
    #[test]
    fn shared_buffer_matches_five_plain_queues() {
        for (capacity, seed) in [(3usize, 7u64), (12, 8)] {
            check_against_five_queues(capacity, seed);
        }
    }

    fn check_against_five_queues(capacity: usize, seed: u64) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut rr = RoundRobin::new(capacity);
        let mut model: [VecDeque<Queued>; SOURCES] = Default::default();
        let mut dropped = [0u64; SOURCES];
        let mut next = 0usize;
        let mut now = 0u64;
        for step in 0..40_000 {
            let popping = (step / 700) % 2 == 1;
            let op = rng.random_range(0..10);
            let push = if popping { op < 2 } else { op < 5 };
            let pop = if popping {
                (2..8).contains(&op)
            } else {
                (5..8).contains(&op)
            };
            if push {
                let s = rng.random_range(0..SOURCES);
                let mut p = q(now + rng.random_range(0..100));
                p.ports = rng.random_range(1..16);
                let ok = rr.push(s, p);
                assert_eq!(ok, model[s].len() < capacity);
                if ok {
                    model[s].push_back(p);
                } else {
                    dropped[s] += 1;
                }
            } else if pop {
                let want = (0..SOURCES)
                    .map(|k| (next + k) % SOURCES)
                    .find(|&s| model[s].front().is_some_and(|p| p.eligible_ns <= now));
                let got = rr.pop_eligible(now);
                match want {
                    Some(s) => {
                        next = (s + 1) % SOURCES;
                        assert_eq!(got, model[s].pop_front().map(|p| (s, p)));
                    }
                    None => assert_eq!(got, None),
                }
            } else if op == 8 {
                let port = rng.random_range(0..4u8);
                let mut n = 0;
                for m in &mut model {
                    for p in m.iter_mut() {
                        p.ports &= !(1 << port);
                    }
                    let before = m.len();
                    m.retain(|p| p.ports != 0);
                    n += before - m.len();
                }
                assert_eq!(rr.purge_port(port), n);
            } else {
                if rng.random_range(0..50) == 0 {
                    let n: usize = model.iter().map(|m| m.len()).sum();
                    assert_eq!(rr.clear(), n);
                    model = Default::default();
                }
                now += rng.random_range(0..60);
            }
            let want_next = model
                .iter()
                .filter_map(|m| m.front().map(|p| p.eligible_ns))
                .min();
            assert_eq!(rr.next_eligible_ns(), want_next);
            assert_eq!(rr.is_empty(), model.iter().all(|m| m.is_empty()));
            for (s, m) in model.iter().enumerate() {
                assert_eq!(rr.len(s), m.len());
            }
            assert_eq!(rr.dropped(), dropped);
        }
    }
}
