//! The discrete-event queue of [`crate::sim::Sim`]: events ordered by time, ties served in the
//! order they were scheduled, so a run is deterministic.
//!
//! A timing wheel over integer nanoseconds with an overflow heap. Simulated time never goes back:
//! every pending event is at or after the last one served (`last`). The wheel has 64 slots of
//! 65.536 µs and covers the 4.19 ms from `last`'s slot on — a skin's traffic (hops of 25–75 µs, the
//! next sampling instant at most one 4 ms period ahead) lands there; later events (faults, slow
//! timers) wait in a binary heap and move into the wheel when it reaches them. A slot holds its
//! events in key order (a push goes to the back, or by binary search when it is earlier than the
//! last one there), so its front is its earliest; an occupancy bitmap finds the next non-empty
//! slot with a bit scan. Keys are `(time, sequence)`, so equal times pop first in, first out.
//!
//! History, measured on `torso_1355_events` (1,355 cells): slots scanned for their minimum at
//! every pop cost O(n²) when many cells act at one instant (booting at t = 0): 1.0 G of the 2.29 G
//! instructions of a 1 s run. Sorted slots fixed that; then fewer, fuller slots instead of 4,096
//! of 1 µs (each a separate heap buffer, most nearly empty) cut the cache misses — 256 of 16 µs:
//! median 4.3 → 4.9–5.1× real time per CPU second; 64 of 66 µs: 4.9–5.5× (hrp2_touch 45 → 47×)
//! — the same order of events, so the same bytes.
//!
//! Payloads (packets with their traces, tens of bytes) stay in a slab whose slots are reused; the
//! wheel and the heap move 24-byte keys. (It replaced a radix heap, which redistributed a bucket
//! on almost every pop once a hop was one event: hrp2_touch 260 instructions per pop.)

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

/// 2^16 ns = 65.536 µs per slot (about one hop).
const SLOT_BITS: u32 = 16;
const WHEEL: usize = 64;
// one occupancy word: bit k is slot k
const _: () = assert!(WHEEL == 64);

type Key = (u64, u64, u32);

/// A time-ordered event queue with FIFO ties, for monotone time.
#[derive(Debug, Clone)]
pub struct EventQueue<E> {
    /// Time of the last event served: nothing may be scheduled before it.
    last: u64,
    /// Slot number (`t >> SLOT_BITS`) of `last`: the wheel holds slots `base .. base + WHEEL`.
    base: u64,
    /// Each slot in key order.
    wheel: Vec<VecDeque<Key>>,
    /// Bit `k`: `wheel[k]` is not empty.
    occupied: u64,
    in_wheel: usize,
    far: BinaryHeap<Reverse<Key>>,
    seq: u64,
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
            base: 0,
            wheel: (0..WHEEL).map(|_| VecDeque::new()).collect(),
            occupied: 0,
            in_wheel: 0,
            far: BinaryHeap::new(),
            seq: 0,
            slots: Vec::new(),
            free: Vec::new(),
        }
    }

    fn place(&mut self, key: Key) {
        let s = key.0 >> SLOT_BITS;
        if s < self.base + WHEEL as u64 {
            let k = (s % WHEEL as u64) as usize;
            let slot = &mut self.wheel[k];
            let order = |k: &Key| (k.0, k.1);
            if slot.back().is_none_or(|b| order(b) < order(&key)) {
                slot.push_back(key);
            } else {
                let at = slot.partition_point(|k| order(k) < order(&key));
                slot.insert(at, key);
            }
            self.occupied |= 1 << k;
            self.in_wheel += 1;
        } else {
            self.far.push(Reverse(key));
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
        self.place((t, self.seq, slot));
        self.seq += 1;
    }

    /// The first non-empty wheel slot from `base` on (wheel order is time order).
    fn first_slot(&self) -> Option<usize> {
        if self.in_wheel == 0 {
            return None;
        }
        // the slots from `base`'s on, in wheel order: rotate them to bit 0
        let start = (self.base % WHEEL as u64) as u32;
        let bits = self.occupied.rotate_right(start);
        (bits != 0).then(|| ((bits.trailing_zeros() + start) % 64) as usize)
    }

    /// Where the earliest event is: the front of a wheel slot, or the far heap.
    fn earliest(&self) -> Option<(Key, Option<usize>)> {
        if let Some(k) = self.first_slot() {
            return self.wheel[k].front().map(|key| (*key, Some(k)));
        }
        self.far.peek().map(|Reverse(key)| (*key, None))
    }

    /// Time of the earliest event. Does not commit anything: a driver may peek past its horizon
    /// and still schedule events before the peeked one.
    pub fn peek_t(&self) -> Option<u64> {
        self.earliest().map(|(key, _)| key.0)
    }

    /// Take the earliest event.
    pub fn pop(&mut self) -> Option<(u64, E)> {
        self.pop_at_most(u64::MAX)
    }

    /// Take the earliest event if it is at or before `limit_ns`.
    pub fn pop_at_most(&mut self, limit_ns: u64) -> Option<(u64, E)> {
        let (key, at) = self.earliest()?;
        if key.0 > limit_ns {
            return None;
        }
        match at {
            Some(k) => {
                self.wheel[k].pop_front();
                if self.wheel[k].is_empty() {
                    self.occupied &= !(1 << k);
                }
                self.in_wheel -= 1;
            }
            None => {
                self.far.pop();
            }
        }
        self.last = key.0;
        let base = key.0 >> SLOT_BITS;
        if base != self.base {
            self.base = base;
            // the wheel now reaches further: bring in what it covers
            while let Some(Reverse(next)) = self.far.peek().copied() {
                if next.0 >> SLOT_BITS >= self.base + WHEEL as u64 {
                    break;
                }
                self.far.pop();
                self.place(next);
            }
        }
        let ev = self.slots[key.2 as usize]
            .take()
            .expect("a queued slot holds its event");
        self.free.push(key.2);
        Some((key.0, ev))
    }

    pub fn len(&self) -> usize {
        self.in_wheel + self.far.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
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
