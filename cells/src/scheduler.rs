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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Trace {
    /// When the packet was created by its originating cell or the host.
    pub born_ns: u64,
    /// When the current hop started (reception complete at this cell, or creation).
    pub hop_start_ns: u64,
    /// Hops travelled so far.
    pub hops: u16,
}

/// A packet waiting in a queue.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Queued {
    pub wire: Wire,
    /// Bit mask of the ports to send it on.
    pub ports: u8,
    pub eligible_ns: u64,
    pub trace: Trace,
}

/// Round-robin arbiter over five bounded FIFO queues.
#[derive(Debug, Clone)]
pub struct RoundRobin {
    queues: [VecDeque<Queued>; SOURCES],
    capacity: usize,
    next: usize,
    dropped: [u64; SOURCES],
}

impl RoundRobin {
    pub fn new(capacity: usize) -> Self {
        Self {
            queues: Default::default(),
            capacity: capacity.max(1),
            next: 0,
            dropped: [0; SOURCES],
        }
    }

    /// Queue a packet from `source`; a full queue drops it (counted) and returns false.
    pub fn push(&mut self, source: usize, q: Queued) -> bool {
        if self.queues[source].len() >= self.capacity {
            self.dropped[source] += 1;
            return false;
        }
        self.queues[source].push_back(q);
        true
    }

    /// The next packet in round-robin order whose processing is done by `now_ns`.
    pub fn pop_eligible(&mut self, now_ns: u64) -> Option<(usize, Queued)> {
        for k in 0..SOURCES {
            let s = (self.next + k) % SOURCES;
            if self.queues[s]
                .front()
                .is_some_and(|q| q.eligible_ns <= now_ns)
            {
                self.next = (s + 1) % SOURCES;
                return self.queues[s].pop_front().map(|q| (s, q));
            }
        }
        None
    }

    /// Earliest time a queued packet becomes eligible.
    pub fn next_eligible_ns(&self) -> Option<u64> {
        self.queues
            .iter()
            .filter_map(|q| q.front().map(|h| h.eligible_ns))
            .min()
    }

    pub fn is_empty(&self) -> bool {
        self.queues.iter().all(|q| q.is_empty())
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
}
