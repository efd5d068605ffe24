//! Latency histograms and counters.

use serde::{Deserialize, Serialize};

/// A histogram of durations with 1 µs buckets up to 65.5 ms (exact maximum kept aside).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Histogram {
    buckets: Vec<u64>,
    count: u64,
    max_ns: u64,
    min_ns: u64,
    sum_ns: u128,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            buckets: vec![0; 65_536],
            count: 0,
            max_ns: 0,
            min_ns: u64::MAX,
            sum_ns: 0,
        }
    }
}

/// Percentiles in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl Histogram {
    pub fn record(&mut self, ns: u64) {
        let b = ((ns / 1000) as usize).min(self.buckets.len() - 1);
        self.buckets[b] += 1;
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
        self.min_ns = self.min_ns.min(ns);
        self.sum_ns += ns as u128;
    }

    /// Add every duration `other` holds.
    /// Whether a histogram that came over the network can be merged and read: the bucket count
    /// of ours, and buckets that add up to its count.
    pub fn well_formed(&self) -> bool {
        let sum = self
            .buckets
            .iter()
            .try_fold(0u64, |acc, &b| acc.checked_add(b));
        self.buckets.len() == Histogram::default().buckets.len()
            && sum == Some(self.count)
            && (self.count == 0 || self.min_ns <= self.max_ns)
    }

    pub fn merge(&mut self, other: &Histogram) {
        if other.count == 0 {
            return;
        }
        for (a, b) in self.buckets.iter_mut().zip(&other.buckets) {
            *a += b;
        }
        self.count += other.count;
        self.max_ns = self.max_ns.max(other.max_ns);
        self.min_ns = self.min_ns.min(other.min_ns);
        self.sum_ns += other.sum_ns;
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    pub fn max_us(&self) -> f64 {
        self.max_ns as f64 / 1000.0
    }

    pub fn min_us(&self) -> Option<f64> {
        (self.count > 0).then_some(self.min_ns as f64 / 1000.0)
    }

    pub fn mean_us(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_ns as f64 / self.count as f64 / 1000.0
        }
    }

    /// Quantile q ∈ [0, 1], as the upper edge of its 1 µs bucket (µs), capped by the maximum.
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let target = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut acc = 0;
        for (i, &n) in self.buckets.iter().enumerate() {
            acc += n;
            if acc >= target {
                return ((i + 1) as f64).min(self.max_us());
            }
        }
        self.max_us()
    }

    pub fn percentiles(&self) -> Percentiles {
        Percentiles {
            p50: self.quantile_us(0.5),
            p99: self.quantile_us(0.99),
            max: self.max_us(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_known_data() {
        let mut h = Histogram::default();
        for us in 1..=100u64 {
            h.record(us * 1000 - 500);
        }
        assert_eq!(h.quantile_us(0.5), 50.0);
        assert_eq!(h.quantile_us(0.99), 99.0);
        assert_eq!(h.max_us(), 99.5);
    }

    #[test]
    fn merged_halves_equal_the_whole() {
        let (mut whole, mut a, mut b) = (
            Histogram::default(),
            Histogram::default(),
            Histogram::default(),
        );
        for ns in (0..5_000u64).map(|i| i * 7_919 % 90_000) {
            whole.record(ns);
            if ns % 3 == 0 {
                a.record(ns)
            } else {
                b.record(ns)
            }
        }
        a.merge(&b);
        assert_eq!(a.percentiles(), whole.percentiles());
        assert_eq!(
            (a.count(), a.min_us(), a.mean_us()),
            (whole.count(), whole.min_us(), whole.mean_us())
        );
    }
}
