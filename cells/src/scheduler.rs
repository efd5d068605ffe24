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

/// Round-robin arbiter over five bounded FIFO queues.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RoundRobin {
    queues: [VecDeque<Queued>; SOURCES],
    /// Bit `s` set: `queues[s]` is not empty (the engine looks only at those).
    nonempty: u8,
    /// The earliest `eligible_ns` of the queues' fronts (`u64::MAX` when all are empty): the
    /// driver asks for it after every packet, and a pop before it finds nothing.
    earliest_ns: u64,
    capacity: usize,
    next: usize,
    dropped: [u64; SOURCES],
}

impl RoundRobin {
    pub fn new(capacity: usize) -> Self {
        Self {
            queues: Default::default(),
            nonempty: 0,
            earliest_ns: u64::MAX,
            capacity: capacity.max(1),
            next: 0,
            dropped: [0; SOURCES],
        }
    }

    /// Queue a packet from `source`; a full queue drops it (counted) and returns false.
    #[inline]
    pub fn push(&mut self, source: usize, q: Queued) -> bool {
        let queue = &mut self.queues[source];
        if queue.len() >= self.capacity {
            self.dropped[source] += 1;
            return false;
        }
        if queue.is_empty() {
            // a new front
            self.earliest_ns = self.earliest_ns.min(q.eligible_ns);
        }
        queue.push_back(q);
        self.nonempty |= 1 << source;
        true
    }

    /// The earliest `eligible_ns` of the queues' fronts, recomputed (after the fronts changed).
    fn front_minimum(&self) -> u64 {
        let mut mask = self.nonempty;
        let mut best = u64::MAX;
        while mask != 0 {
            let s = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if let Some(h) = self.queues[s].front() {
                best = best.min(h.eligible_ns);
            }
        }
        best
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
        let s = if self.nonempty.is_power_of_two() {
            // one source (a relaying cell, mostly): its front is the earliest, so it is eligible
            self.nonempty.trailing_zeros() as usize
        } else {
            self.first_eligible_source(now_ns)?
        };
        let queue = &mut self.queues[s];
        let q = queue.pop_front()?;
        if queue.is_empty() {
            self.nonempty &= !(1 << s);
        }
        self.next = if s + 1 == SOURCES { 0 } else { s + 1 };
        self.earliest_ns = self.front_minimum();
        Some((s, q))
    }

    /// The first source in round-robin order from `next` whose front is eligible by `now_ns`.
    fn first_eligible_source(&self, now_ns: u64) -> Option<usize> {
        // the non-empty sources in round-robin order from `next`: the mask turned by `next`
        let n = self.next as u32;
        let m = u32::from(self.nonempty);
        let mut turned = ((m >> n) | (m << (SOURCES as u32 - n))) & ((1 << SOURCES) - 1);
        while turned != 0 {
            let k = turned.trailing_zeros();
            turned &= turned - 1;
            let s = ((k + n) as usize) % SOURCES;
            if self.queues[s]
                .front()
                .is_some_and(|q| q.eligible_ns <= now_ns)
            {
                return Some(s);
            }
        }
        None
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
        self.queues[source].len()
    }

    /// Packets dropped per source because its queue was full.
    pub fn dropped(&self) -> [u64; SOURCES] {
        self.dropped
    }

    /// Remove every queued packet (a reset); returns how many were lost.
    pub fn clear(&mut self) -> usize {
        let n = self.queues.iter().map(|q| q.len()).sum();
        for q in &mut self.queues {
            q.clear();
        }
        self.nonempty = 0;
        self.earliest_ns = u64::MAX;
        n
    }

    /// Drop queued packets that were to go out on `port` only (the port's link is gone).
    pub fn purge_port(&mut self, port: u8) -> usize {
        let mut n = 0;
        for q in &mut self.queues {
            for item in q.iter_mut() {
                item.ports &= !(1 << port);
            }
            let before = q.len();
            q.retain(|item| item.ports != 0);
            n += before - q.len();
        }
        self.nonempty = 0;
        for (s, q) in self.queues.iter().enumerate() {
            if !q.is_empty() {
                self.nonempty |= 1 << s;
            }
        }
        self.earliest_ns = self.front_minimum();
        n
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
    /// The occupancy mask never disagrees with the queues: against a plain scan of all five
    /// queues (the arbiter without the mask), random pushes, pops, purges and clears give the
    /// same packets in the same order and the same next eligible time.
    #[test]
    fn mask_matches_a_plain_scan() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut rr = RoundRobin::new(3);
        let mut model: [VecDeque<Queued>; SOURCES] = Default::default();
        let mut next = 0usize;
        let mut now = 0u64;
        for _ in 0..20_000 {
            match rng.random_range(0..10) {
                0..=4 => {
                    let s = rng.random_range(0..SOURCES);
                    let mut p = q(now + rng.random_range(0..100));
                    p.ports = rng.random_range(1..16);
                    let ok = rr.push(s, p);
                    assert_eq!(ok, model[s].len() < 3);
                    if ok {
                        model[s].push_back(p);
                    }
                }
                5..=7 => {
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
                }
                8 => {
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
                }
                _ => {
                    if rng.random_range(0..50) == 0 {
                        let n: usize = model.iter().map(|m| m.len()).sum();
                        assert_eq!(rr.clear(), n);
                        model = Default::default();
                    }
                    now += rng.random_range(0..60);
                }
            }
            let want_next = model
                .iter()
                .filter_map(|m| m.front().map(|p| p.eligible_ns))
                .min();
            assert_eq!(rr.next_eligible_ns(), want_next);
            assert_eq!(rr.is_empty(), model.iter().all(|m| m.is_empty()));
        }
    }
}
