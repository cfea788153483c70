//! A fixed-size latency histogram: 1 µs buckets up to 1 ms, 1 ms buckets up to 1 s, then
//! one overflow bucket. Memory does not grow with the stream; the maximum is exact.

use serde::Serialize;

const FINE: usize = 1000;
const COARSE: usize = 1000;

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
    /// Median (bucket upper edge: at most 1 µs high below 1 ms).
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Exact maximum.
    pub max: f64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram {
            buckets: vec![0; FINE + COARSE + 1],
            count: 0,
            max_us: 0.0,
        }
    }
}

impl LatencyHistogram {
    /// Records one latency.
    pub fn record(&mut self, us: f64) {
        let b = if us < FINE as f64 {
            us.max(0.0) as usize
        } else if us < (FINE * 1000) as f64 {
            FINE + (us / 1000.0) as usize - 1
        } else {
            FINE + COARSE
        };
        self.buckets[b.min(FINE + COARSE)] += 1;
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.count
    }

    fn upper_edge(b: usize) -> f64 {
        if b < FINE {
            (b + 1) as f64
        } else {
            ((b - FINE + 2) * 1000) as f64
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
}
