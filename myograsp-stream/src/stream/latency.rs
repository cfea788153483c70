//! The latency histogram of a stream: `hdrhistogram` with 1 µs resolution below 256 µs and
//! at most 1/128 (0.8 %) relative error above, up to 2³⁷ µs (38 hours; larger values are
//! counted at the top). Memory does not grow with the stream; the maximum is kept exactly.

use hdrhistogram::Histogram;
use serde::Serialize;

/// Largest latency with its own bucket, µs.
const HIGHEST_US: u64 = 1 << 37;

/// Latency distribution in microseconds.
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    hist: Histogram<u64>,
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
            // Two significant digits: 256 sub-buckets per power of two.
            hist: Histogram::new_with_bounds(1, HIGHEST_US, 2)
                .expect("constant bounds 1 ..= 2^37 with 2 digits are valid"),
            max_us: 0.0,
        }
    }
}

impl LatencyHistogram {
    /// Records one latency (negative or NaN counts as 0), rounded up to a whole µs so that
    /// no quantile reads low.
    pub fn record(&mut self, us: f64) {
        // `as` saturates: NaN and negatives give 0, huge values u64::MAX.
        self.hist.saturating_record(us.ceil() as u64);
        self.max_us = self.max_us.max(us);
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    /// The `q`-quantile (0..=1): the value of rank ⌈q·n⌉, as the upper edge of its bucket,
    /// capped at the maximum.
    pub fn quantile(&self, q: f64) -> f64 {
        let count = self.hist.len();
        if count == 0 {
            return 0.0;
        }
        let rank = ((q * count as f64).ceil() as u64).clamp(1, count);
        let mut seen = 0;
        for v in self.hist.iter_recorded() {
            seen += v.count_since_last_iteration();
            if seen >= rank {
                return (v.value_iterated_to() as f64).min(self.max_us);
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
    fn odd_values_are_counted() {
        let mut h = LatencyHistogram::default();
        for v in [f64::NAN, -5.0, 0.0, 1e30, f64::INFINITY] {
            h.record(v);
        }
        assert_eq!(h.count(), 5);
        assert_eq!(h.quantile(0.5), 0.0, "NaN, negative and zero count as 0");
        assert!(h.summary().max.is_infinite(), "the exact maximum");
        for q in [0.9, 1.0] {
            assert!(
                h.quantile(q) >= (1u64 << 36) as f64,
                "huge values saturate high"
            );
        }
    }
}
