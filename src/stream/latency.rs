//! A fixed-size, log-linear latency histogram: 1 µs buckets below 128 µs, then 128 buckets
//! per octave (each at most 1/128 ≈ 0.8 % wide) up to 2³⁷ µs (38 hours), then one overflow
//! bucket. Memory does not grow with the stream; the maximum is exact.

use serde::Serialize;

/// Buckets of 1 µs below this, and sub-buckets per octave above it.
const SUB: usize = 128;
/// log2 of [`SUB`].
const SUB_BITS: u32 = 7;
/// Octaves above [`SUB`] µs with buckets of their own (up to 2^(7 + 30) µs).
const OCTAVES: usize = 30;
/// Index of the overflow bucket.
const OVERFLOW: usize = SUB + OCTAVES * SUB;

/// Latency distribution in microseconds.
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    buckets: Vec<u64>,
    count: u64,
    max_us: f64,
}

/// Percentiles of a [`LatencyHistogram`], µs.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LatencySummary {
    /// Median (its bucket's upper edge: at most 1 µs or 0.8 % high).
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Exact maximum.
    pub max: f64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram {
            buckets: vec![0; OVERFLOW + 1],
            count: 0,
            max_us: 0.0,
        }
    }
}

impl LatencyHistogram {
    /// Records one latency (negative or NaN counts as 0).
    pub fn record(&mut self, us: f64) {
        self.buckets[Self::bucket(us)] += 1;
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    fn bucket(us: f64) -> usize {
        // `as` saturates: NaN and negatives give 0, huge values u64::MAX.
        let n = us as u64;
        if n < SUB as u64 {
            return n as usize;
        }
        let octave = (63 - n.leading_zeros() - SUB_BITS) as usize; // n ≥ 2^7 · 2^octave
        if octave >= OCTAVES {
            return OVERFLOW;
        }
        let sub = (n >> octave) as usize - SUB; // 0 ≤ sub < SUB
        SUB + octave * SUB + sub
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.count
    }

    fn upper_edge(b: usize) -> f64 {
        if b < SUB {
            (b + 1) as f64
        } else if b < OVERFLOW {
            let (octave, sub) = ((b - SUB) / SUB, (b - SUB) % SUB);
            ((SUB + sub + 1) << octave) as f64
        } else {
            f64::INFINITY
        }
    }

    /// The `q`-quantile (0..=1), as the upper edge of its bucket, capped at the maximum.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (b, &n) in self.buckets.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return Self::upper_edge(b).min(self.max_us);
            }
        }
        self.max_us
    }

    /// p50, p99, max.
    pub fn summary(&self) -> LatencySummary {
        LatencySummary {
            p50: self.quantile(0.5),
            p99: self.quantile(0.99),
            max: self.max_us,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_within_a_bucket() {
        let mut h = LatencyHistogram::default();
        for i in 0..1000 {
            h.record(10.0 + (i % 100) as f64 * 0.5); // 10 … 59.5 µs
        }
        h.record(2500.0);
        let s = h.summary();
        assert!((s.p50 - 35.0).abs() <= 1.0, "{s:?}");
        assert!((s.p99 - 60.0).abs() <= 1.0, "{s:?}");
        assert_eq!(s.max, 2500.0);
    }

    #[test]
    fn quantiles_are_within_a_bucket_width_over_the_whole_range() {
        // Values spread over 1 µs … 10 s: every quantile is at most 1 µs or 1/128 high, and
        // never low.
        let mut values: Vec<f64> = (0..20_000)
            .map(|i| 10f64.powf(i as f64 / 2_857.0))
            .collect();
        let mut h = LatencyHistogram::default();
        for &v in &values {
            h.record(v);
        }
        values.sort_by(f64::total_cmp);
        for q in [0.01, 0.1, 0.5, 0.9, 0.99, 0.999] {
            let exact = values[((q * values.len() as f64).ceil() as usize).max(1) - 1];
            let got = h.quantile(q);
            assert!(got >= exact, "q {q}: {got} below {exact}");
            assert!(
                got <= (exact + 1.0).max(exact * (1.0 + 1.0 / 128.0)),
                "q {q}: {got} too far above {exact}"
            );
        }
        assert_eq!(
            h.quantile(1.0),
            values[values.len() - 1],
            "capped at the exact maximum"
        );
    }

    #[test]
    fn bucket_edges_are_contiguous_and_odd_values_are_counted() {
        for b in 1..OVERFLOW {
            let lower = LatencyHistogram::upper_edge(b - 1);
            assert_eq!(
                LatencyHistogram::bucket(lower),
                b,
                "the edge {lower} opens bucket {b}"
            );
            assert_eq!(
                LatencyHistogram::bucket(lower - 1e-6_f64.max(lower * 1e-12)),
                b - 1
            );
        }
        let mut h = LatencyHistogram::default();
        for v in [f64::NAN, -5.0, 0.0, 1e30, f64::INFINITY] {
            h.record(v);
        }
        assert_eq!(h.count(), 5);
        assert_eq!(h.buckets[0], 3);
        assert_eq!(h.buckets[OVERFLOW], 2);
    }
}
