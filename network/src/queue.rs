//! The discrete-event queue of [`crate::sim::Sim`]: events ordered by time, ties served in the
//! order they were scheduled, so a run is deterministic.
//!
//! A radix heap (Ahuja, Mehlhorn, Orlin & Tarjan, 1990) over integer nanoseconds: simulated time
//! never goes back, so every pending event is at or after the last one served (`last`). An event
//! at `t` lives in bucket `b(t)` = the position of the highest bit in which `t` differs from `last`
//! (bucket 0: `t == last`). Serving from bucket 0 is a pop from its front; when it runs dry, the
//! lowest non-empty bucket is emptied into lower buckets around its smallest time, the new `last`.
//! An event moves down at most 64 times in its life and each move is a bit scan and a push — far
//! cheaper than sifting a binary heap. Ties stay first-in first-out: events with equal times are
//! always in the same bucket, buckets are appended to and emptied in order.
//!
//! Payloads (packets with their traces, tens of bytes) stay in a slab whose slots are reused; the
//! buckets move 16-byte `(time, slot)` pairs.

use std::collections::VecDeque;

/// A time-ordered event queue with FIFO ties, for monotone time.
#[derive(Debug, Clone)]
pub struct EventQueue<E> {
    last: u64,
    /// Events at exactly `last`, in scheduling order.
    now: VecDeque<(u64, u32)>,
    /// `buckets[b - 1]` holds events whose highest bit differing from `last` is bit `b - 1`.
    buckets: Vec<Vec<(u64, u32)>>,
    /// Bit `i` set: `buckets[i]` is not empty.
    occupied: u64,
    scratch: Vec<(u64, u32)>,
    len: usize,
    slots: Vec<Option<E>>,
    free: Vec<u32>,
}

impl<E> Default for EventQueue<E> {
    fn default() -> Self {
        Self::new()
    }
}

impl<E> EventQueue<E> {
    pub fn new() -> Self {
        Self {
            last: 0,
            now: VecDeque::new(),
            buckets: (0..64).map(|_| Vec::new()).collect(),
            occupied: 0,
            scratch: Vec::new(),
            len: 0,
            slots: Vec::new(),
            free: Vec::new(),
        }
    }

    fn place(&mut self, t: u64, slot: u32) {
        let x = t ^ self.last;
        if x == 0 {
            self.now.push_back((t, slot));
        } else {
            let b = 63 - x.leading_zeros() as usize;
            self.buckets[b].push((t, slot));
            self.occupied |= 1 << b;
        }
    }

    /// Schedule `ev` at `t_ns`; among events at the same time, earlier pushes pop first. Time
    /// never goes back: an event before the last one served is served at that time (debug builds
    /// assert that this does not happen).
    pub fn push(&mut self, t_ns: u64, ev: E) {
        debug_assert!(
            t_ns >= self.last,
            "event at {t_ns} ns scheduled after {} ns was served",
            self.last
        );
        let t = t_ns.max(self.last);
        let slot = match self.free.pop() {
            Some(s) => {
                self.slots[s as usize] = Some(ev);
                s
            }
            None => {
                let s = u32::try_from(self.slots.len()).expect("fewer than 2^32 pending events");
                self.slots.push(Some(ev));
                s
            }
        };
        self.place(t, slot);
        self.len += 1;
    }

    /// The lowest non-empty bucket and its earliest time (when `now` is empty).
    fn lowest(&self) -> Option<(usize, u64)> {
        if self.occupied == 0 {
            return None;
        }
        let i = self.occupied.trailing_zeros() as usize;
        let min = self.buckets[i].iter().map(|e| e.0).min()?;
        Some((i, min))
    }

    /// Make `now` non-empty if anything is pending at or before `limit`; never moves `last`
    /// past `limit`.
    fn refill(&mut self, limit: u64) {
        if !self.now.is_empty() {
            return;
        }
        let Some((i, min)) = self.lowest() else {
            return;
        };
        if min > limit {
            return;
        }
        std::mem::swap(&mut self.scratch, &mut self.buckets[i]);
        self.occupied &= !(1 << i);
        self.last = min;
        let mut moved = std::mem::take(&mut self.scratch);
        for &(t, slot) in &moved {
            self.place(t, slot);
        }
        moved.clear();
        self.scratch = moved;
    }

    /// Time of the earliest event. Does not move `last`: a driver may peek past its horizon and
    /// still schedule events before the peeked one.
    pub fn peek_t(&self) -> Option<u64> {
        if let Some(e) = self.now.front() {
            return Some(e.0);
        }
        self.lowest().map(|(_, t)| t)
    }

    /// Take the earliest event.
    pub fn pop(&mut self) -> Option<(u64, E)> {
        self.pop_at_most(u64::MAX)
    }

    /// Take the earliest event if it is at or before `limit_ns`.
    pub fn pop_at_most(&mut self, limit_ns: u64) -> Option<(u64, E)> {
        self.refill(limit_ns);
        if self.now.front().is_none_or(|e| e.0 > limit_ns) {
            return None;
        }
        let (t, slot) = self.now.pop_front()?;
        self.len -= 1;
        let ev = self.slots[slot as usize]
            .take()
            .expect("a queued slot holds its event");
        self.free.push(slot);
        Some((t, ev))
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Whatever the (monotone) pushes, pops come out in (time, push order) order — what a
        /// sort by (time, sequence) gives — with slots reused in between. Delays span from 0 to
        /// far beyond the current time so events cross many buckets.
        #[test]
        fn pops_in_time_then_push_order(
            ops in proptest::collection::vec((0u32..6, 0u64..40, any::<bool>()), 1..400)
        ) {
            let mut q = EventQueue::new();
            let mut model: Vec<(u64, usize)> = Vec::new();
            let mut last = 0u64;
            for (i, (scale, d, pop)) in ops.into_iter().enumerate() {
                if pop && !model.is_empty() {
                    model.sort();
                    prop_assert_eq!(q.peek_t(), Some(model[0].0));
                    // Peeking does not commit: an event before the peeked one can still come.
                    if d % 2 == 0 && model[0].0 > last {
                        let t = last + (model[0].0 - last) / 2;
                        q.push(t, i + 100_000);
                        model.push((t, i + 100_000));
                        model.sort();
                    }
                    // A horizon just before the earliest event serves nothing and commits nothing.
                    if model[0].0 > 0 {
                        prop_assert_eq!(q.pop_at_most(model[0].0 - 1), None);
                    }
                    let want = model.remove(0);
                    prop_assert_eq!(q.pop_at_most(want.0), Some(want));
                    last = want.0;
                } else {
                    let t = last + d * 10u64.pow(scale * 2);
                    q.push(t, i);
                    model.push((t, i));
                }
                prop_assert_eq!(q.len(), model.len());
            }
            model.sort();
            for want in model {
                prop_assert_eq!(q.pop(), Some(want));
            }
            prop_assert!(q.is_empty());
            prop_assert_eq!(q.pop(), None);
        }
    }

    #[test]
    fn equal_times_are_first_in_first_out_across_refills() {
        let mut q = EventQueue::new();
        q.push(1_000, 'a');
        q.push(5, 'x');
        q.push(1_000, 'b');
        assert_eq!(q.pop(), Some((5, 'x')));
        q.push(1_000, 'c'); // scheduled after the others, at the same time
        q.push(999, 'y');
        assert_eq!(q.pop(), Some((999, 'y')));
        q.push(1_000, 'd');
        let rest: Vec<char> = std::iter::from_fn(|| q.pop()).map(|(_, e)| e).collect();
        assert_eq!(rest, ['a', 'b', 'c', 'd']);
    }
}
