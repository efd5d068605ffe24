//! The discrete-event queue of [`crate::sim::Sim`]: events ordered by time, ties served in the
//! order they were scheduled, so a run is deterministic.
//!
//! A timing wheel over integer nanoseconds with an overflow heap. Simulated time never goes back:
//! every pending event is at or after the last one served (`last`). The wheel has 64 slots of
//! 65.536 µs and covers the 4.19 ms from `last`'s slot on — a skin's traffic (hops of 25–75 µs, the
//! next sampling instant at most one 4 ms period ahead) lands there; later events (faults, slow
//! timers) wait in a binary heap and move into the wheel when it reaches them. A slot holds its
//! events in (time, push order) order (a push goes to the back, or by binary search when it is
//! earlier than the last one there), so its front is its earliest; an occupancy bitmap finds the
//! next non-empty slot with a bit scan. Equal times pop first in, first out.
//!
//! History, measured on `torso_1355_events` (1,355 cells): slots scanned for their minimum at
//! every pop cost O(n²) when many cells act at one instant (booting at t = 0): 1.0 G of the 2.29 G
//! instructions of a 1 s run. Sorted slots fixed that; then fewer, fuller slots instead of 4,096
//! of 1 µs (each a separate heap buffer, most nearly empty) cut the cache misses — 256 of 16 µs:
//! median 4.3 → 4.9–5.1× real time per CPU second; 64 of 66 µs: 4.9–5.5× (hrp2_touch 45 → 47×)
//! — the same order of events, so the same bytes.
//!
//! Payloads (packets with their traces, tens of bytes) travel inside the entries: a slot is a
//! `Vec` read from a head cursor (popping the front is one increment; the vector is cleared when
//! the cursor reaches its end), so an event is written once when pushed and read once when served
//! — no payload slab, free list or ring-buffer index arithmetic. Wheel entries need no sequence
//! number: a push is placed after every entry of its slot at the same or an earlier time, which is
//! push order for equal times, and events come over from the far heap (which does order by
//! sequence) in key order into slots that nothing was pushed to directly yet. (The slab with
//! 24-byte keys in `VecDeque` slots it replaced cost 113 instructions per pop and 130 per push on
//! hrp2_touch; it had replaced a radix heap, which redistributed a bucket on almost every pop once
//! a hop was one event: 260 instructions per pop.)

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// 2^16 ns = 65.536 µs per slot (about one hop).
const SLOT_BITS: u32 = 16;
const WHEEL: usize = 64;
/// Entries a slot keeps once it is served. A slot's next turn may be many turns away (a burst
/// at boot, then nothing in that slot for a while), so room kept for the last burst is never
/// reused and adds up over every slot of every part: at 10,000 cells (157 parts × 64 slots) a
/// rule that shrank a slot only when its next turn needed a quarter of its room held 580,000
/// entries of capacity (37 MB) for 44,000 live ones. Keeping at most twice this many and
/// shrinking to it after each burst costs a few reallocations per busy turn and holds about
/// 93,000 (6 MB).
const SPARE_ENTRIES: usize = 4;
// one occupancy word: bit k is slot k
const _: () = assert!(WHEEL == 64);

/// An event in a wheel slot.
#[derive(Debug, Clone, Copy)]
struct Entry<E> {
    t: u64,
    ev: E,
}

/// One wheel slot: its entries in key order from `head` on (those before it were served).
#[derive(Debug, Clone)]
struct Slot<E> {
    entries: Vec<Entry<E>>,
    head: usize,
}

/// An event beyond the wheel, ordered by `(t, seq)` in the far heap.
#[derive(Debug, Clone, Copy)]
struct Far<E> {
    t: u64,
    seq: u64,
    ev: E,
}

impl<E> PartialEq for Far<E> {
    fn eq(&self, other: &Self) -> bool {
        (self.t, self.seq) == (other.t, other.seq)
    }
}
impl<E> Eq for Far<E> {}
impl<E> PartialOrd for Far<E> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<E> Ord for Far<E> {
    fn cmp(&self, other: &Self) -> Ordering {
        (self.t, self.seq).cmp(&(other.t, other.seq))
    }
}

/// A time-ordered event queue with FIFO ties, for monotone time. Events are small `Copy` values.
#[derive(Debug, Clone)]
pub struct EventQueue<E> {
    /// Time of the last event served: nothing may be scheduled before it.
    last: u64,
    /// Slot number (`t >> SLOT_BITS`) of `last`: the wheel holds slots `base .. base + WHEEL`.
    base: u64,
    /// Each slot in key order.
    wheel: Vec<Slot<E>>,
    /// Bit `k`: `wheel[k]` is not empty.
    occupied: u64,
    in_wheel: usize,
    far: BinaryHeap<Reverse<Far<E>>>,
    /// Pushes so far: the tie-break among equal times in the far heap.
    seq: u64,
}

impl<E: Copy> Default for EventQueue<E> {
    fn default() -> Self {
        Self::new()
    }
}

impl<E: Copy> EventQueue<E> {
    pub fn new() -> Self {
        Self {
            last: 0,
            base: 0,
            wheel: (0..WHEEL)
                .map(|_| Slot {
                    entries: Vec::new(),
                    head: 0,
                })
                .collect(),
            occupied: 0,
            in_wheel: 0,
            far: BinaryHeap::new(),
            seq: 0,
        }
    }

    /// Put an event whose slot is within the wheel after every entry of the slot at the same or an
    /// earlier time.
    #[inline]
    fn place_in_wheel(&mut self, e: Entry<E>) {
        let k = ((e.t >> SLOT_BITS) % WHEEL as u64) as usize;
        let slot = &mut self.wheel[k];
        if slot.entries.last().is_none_or(|b| b.t <= e.t) {
            slot.entries.push(e);
        } else {
            let at = slot.head + slot.entries[slot.head..].partition_point(|x| x.t <= e.t);
            slot.entries.insert(at, e);
        }
        self.occupied |= 1 << k;
        self.in_wheel += 1;
    }

    /// Schedule `ev` at `t_ns`; among events at the same time, earlier pushes pop first. Time
    /// never goes back: an event before the last one served is served at that time (debug builds
    /// assert that this does not happen).
    #[inline]
    pub fn push(&mut self, t_ns: u64, ev: E) {
        debug_assert!(
            t_ns >= self.last,
            "event at {t_ns} ns scheduled after {} ns was served",
            self.last
        );
        let t = t_ns.max(self.last);
        if (t >> SLOT_BITS) < self.base + WHEEL as u64 {
            self.place_in_wheel(Entry { t, ev });
        } else {
            self.far.push(Reverse(Far {
                t,
                seq: self.seq,
                ev,
            }));
        }
        self.seq += 1;
    }

    /// The first non-empty wheel slot from `base` on (wheel order is time order).
    #[inline]
    fn first_slot(&self) -> Option<usize> {
        if self.in_wheel == 0 {
            return None;
        }
        // the slots from `base`'s on, in wheel order: rotate them to bit 0
        let start = (self.base % WHEEL as u64) as u32;
        let bits = self.occupied.rotate_right(start);
        (bits != 0).then(|| ((bits.trailing_zeros() + start) % 64) as usize)
    }

    /// Time of the earliest event. Does not commit anything: a driver may peek past its horizon
    /// and still schedule events before the peeked one.
    pub fn peek_t(&self) -> Option<u64> {
        match self.first_slot() {
            Some(k) => {
                let slot = &self.wheel[k];
                slot.entries.get(slot.head).map(|e| e.t)
            }
            None => self.far.peek().map(|Reverse(f)| f.t),
        }
    }

    /// Take the earliest event.
    pub fn pop(&mut self) -> Option<(u64, E)> {
        self.pop_at_most(u64::MAX)
    }

    /// Take the earliest event if it is at or before `limit_ns`.
    #[inline]
    pub fn pop_at_most(&mut self, limit_ns: u64) -> Option<(u64, E)> {
        let (t, ev) = match self.first_slot() {
            Some(k) => {
                let slot = &mut self.wheel[k];
                let e = *slot.entries.get(slot.head)?;
                if e.t > limit_ns {
                    return None;
                }
                slot.head += 1;
                if slot.head == slot.entries.len() {
                    slot.entries.clear();
                    // A burst (every cell of a patch booting or answering at once) leaves a slot
                    // with room for it; give that back as soon as it is served (see
                    // `SPARE_ENTRIES`).
                    if slot.entries.capacity() > 2 * SPARE_ENTRIES {
                        slot.entries.shrink_to(SPARE_ENTRIES);
                    }
                    slot.head = 0;
                    self.occupied &= !(1 << k);
                }
                self.in_wheel -= 1;
                (e.t, e.ev)
            }
            None => {
                if self.far.peek()?.0.t > limit_ns {
                    return None;
                }
                let Reverse(f) = self.far.pop()?;
                (f.t, f.ev)
            }
        };
        self.last = t;
        let base = t >> SLOT_BITS;
        if base != self.base {
            self.advance(base);
        }
        Some((t, ev))
    }

    /// The wheel now starts at slot `base` and reaches further: bring in what it covers (in key
    /// order, into slots that nothing was pushed to yet).
    fn advance(&mut self, base: u64) {
        self.base = base;
        while let Some(Reverse(next)) = self.far.peek() {
            if next.t >> SLOT_BITS >= self.base + WHEEL as u64 {
                break;
            }
            let Some(Reverse(f)) = self.far.pop() else {
                break;
            };
            self.place_in_wheel(Entry { t: f.t, ev: f.ev });
        }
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

    /// Room a burst needed is given back once the burst is served, even if that slot is not used
    /// again: bursts in many slots must not add up.
    #[test]
    fn a_served_burst_gives_its_room_back() {
        let mut q = EventQueue::new();
        let slot_ns = 1u64 << SLOT_BITS;
        for k in 0..WHEEL as u64 {
            for i in 0..1_000 {
                q.push(k * slot_ns + i, (k, i));
            }
        }
        let held: usize = q.wheel.iter().map(|s| s.entries.capacity()).sum();
        assert!(held >= 64_000);
        let mut n = 0;
        while let Some((t, (k, i))) = q.pop() {
            assert_eq!(t, k * slot_ns + i);
            n += 1;
        }
        assert_eq!(n, 64_000);
        let kept: usize = q.wheel.iter().map(|s| s.entries.capacity()).sum();
        assert!(
            kept <= WHEEL * 2 * SPARE_ENTRIES,
            "{kept} entries of room kept"
        );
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
