//! The thesis's PD-type fuzzy position controller: normalised error and error rate, five
//! sets on the error and three on the rate, min/max inference over the 5 × 3 rule table
//! k = clamp(8 − (i + j), 1, 5), Sugeno weighted average of five duty singletons, and
//! integral action once a segment has not reached its set point for a while.
//!
//! Sign convention (the thesis leaves it open): error e = set point − position, so e > 0
//! asks for flexion and positive duty flexes. Error sets i = 1..5 are PB, PS, Z, NS, NB (i = 1
//! a large positive error); rate sets j = 1..3 are P, Z, N (Δe > 0: the error is growing).
//! Output k = 1..5 are the singletons NB, NM, Z, PM, PB. Row i = 1 therefore drives hard
//! towards the set point and the table is odd-symmetric about (3, 2) → Z, which is what
//! makes the loop stable (shown in the control tests under load).

use serde::{Deserialize, Serialize};

/// Membership break points and scaling (the thesis leaves them open).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FuzzyParams {
    /// Error (position units) that maps to ±1.
    pub error_scale: f64,
    /// Error rate (position units per tick) that maps to ±1.
    pub rate_scale: f64,
    /// Centre of the PS / NS error sets on the normalised axis (PB / NB peak at ±1).
    pub small_error: f64,
    /// Duty of the PM / NM singletons (PB / NB are ±1).
    pub medium_duty: f64,
    /// Integral action starts after this long without reaching the set point, s.
    pub integral_after_s: f64,
    /// Integral gain: duty per (position unit · s).
    pub integral_gain: f64,
    /// Set point reached: |error| within this many position units (2 % of 1023).
    pub tolerance: f64,
}

impl Default for FuzzyParams {
    fn default() -> Self {
        FuzzyParams {
            error_scale: 150.0,
            rate_scale: 6.0,
            small_error: 0.25,
            medium_duty: 0.45,
            integral_after_s: 0.1,
            integral_gain: 0.02,
            tolerance: 20.0,
        }
    }
}

/// The rule table: output set (1..5) for error set i and rate set j (1-based).
pub fn rule(i: usize, j: usize) -> usize {
    (8i64 - (i + j) as i64).clamp(1, 5) as usize
}

/// Triangular membership with peak `c` and feet `l`, `r`; shoulders when `l` or `r` is
/// infinite.
fn tri(x: f64, l: f64, c: f64, r: f64) -> f64 {
    if x <= c {
        if l.is_infinite() {
            1.0
        } else if x <= l {
            0.0
        } else {
            (x - l) / (c - l)
        }
    } else if r.is_infinite() {
        1.0
    } else if x >= r {
        0.0
    } else {
        (r - x) / (r - c)
    }
}

/// Degrees of the five error sets (PB, PS, Z, NS, NB) for a normalised error.
pub fn error_sets(e: f64, p: &FuzzyParams) -> [f64; 5] {
    let s = p.small_error;
    let inf = f64::INFINITY;
    [
        tri(e, s, 1.0, inf),
        tri(e, 0.0, s, 1.0),
        tri(e, -s, 0.0, s),
        tri(e, -1.0, -s, 0.0),
        tri(e, -inf, -1.0, -s),
    ]
}

/// Degrees of the three rate sets (P, Z, N).
pub fn rate_sets(d: f64) -> [f64; 3] {
    let inf = f64::INFINITY;
    [
        tri(d, 0.0, 1.0, inf),
        tri(d, -1.0, 0.0, 1.0),
        tri(d, -inf, -1.0, 0.0),
    ]
}

/// One segment's controller state.
#[derive(Clone, Debug, Default)]
pub struct FuzzySegment {
    last_error: Option<f64>,
    unreached_s: f64,
    integrating: bool,
    integral: f64,
}

impl FuzzySegment {
    /// Forgets the history (a new set point).
    pub fn reset(&mut self) {
        *self = FuzzySegment::default();
    }

    /// Inference alone: duty in [−1, 1] for a normalised error and rate.
    pub fn infer(e: f64, d: f64, p: &FuzzyParams) -> f64 {
        let es = error_sets(e.clamp(-1.0, 1.0), p);
        let ds = rate_sets(d.clamp(-1.0, 1.0));
        let m = p.medium_duty;
        let singleton = [-1.0, -m, 0.0, m, 1.0];
        // OR = max over rules firing the same output set, AND = min.
        let mut strength = [0.0f64; 5];
        for i in 0..5 {
            for j in 0..3 {
                let w = es[i].min(ds[j]);
                let k = rule(i + 1, j + 1) - 1;
                strength[k] = strength[k].max(w);
            }
        }
        let total: f64 = strength.iter().sum();
        if total <= 0.0 {
            return 0.0;
        }
        strength
            .iter()
            .zip(singleton)
            .map(|(w, y)| w * y)
            .sum::<f64>()
            / total
    }

    /// One tick: duty in [−1, 1] for `setpoint` and `position` (position units).
    pub fn step(&mut self, setpoint: f64, position: f64, dt: f64, p: &FuzzyParams) -> f64 {
        let e = setpoint - position;
        let de = e - self.last_error.unwrap_or(e);
        self.last_error = Some(e);
        let mut u = Self::infer(e / p.error_scale, de / p.rate_scale, p);
        // "Reached" for the integral's purpose is a quarter of the tolerance, so a load that
        // holds a segment just inside the tolerance is still corrected.
        if e.abs() <= 0.25 * p.tolerance {
            self.unreached_s = 0.0;
        } else {
            self.unreached_s += dt;
        }
        if self.unreached_s >= p.integral_after_s {
            self.integrating = true;
        }
        if self.integrating {
            // Once started, the integral runs until the next set point, so the segment
            // settles on it rather than at the edge of the tolerance; clamped so that it
            // alone can at most saturate the motor.
            let limit = 1.0 / p.integral_gain.max(1e-12);
            self.integral = (self.integral + e * dt).clamp(-limit, limit);
            u += p.integral_gain * self.integral;
        }
        u.clamp(-1.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rule_table_is_the_thesis_table() {
        let want = [[5, 5, 4], [5, 4, 3], [4, 3, 2], [3, 2, 1], [2, 1, 1]];
        for i in 0..5 {
            for j in 0..3 {
                assert_eq!(rule(i + 1, j + 1), want[i][j], "({}, {})", i + 1, j + 1);
            }
        }
    }

    #[test]
    fn memberships_partition_the_axis() {
        let p = FuzzyParams::default();
        for k in -20..=20 {
            let x = k as f64 / 20.0;
            let s: f64 = error_sets(x, &p).iter().sum();
            assert!((s - 1.0).abs() < 1e-12, "error {x}: {s}");
            let s: f64 = rate_sets(x).iter().sum();
            assert!((s - 1.0).abs() < 1e-12, "rate {x}: {s}");
        }
    }

    #[test]
    fn inference_is_odd_and_monotone_in_the_error() {
        let p = FuzzyParams::default();
        assert_eq!(FuzzySegment::infer(0.0, 0.0, &p), 0.0);
        let mut last = -2.0;
        for k in -20..=20 {
            let e = k as f64 / 20.0;
            let u = FuzzySegment::infer(e, 0.0, &p);
            assert!((u + FuzzySegment::infer(-e, 0.0, &p)).abs() < 1e-12);
            assert!(u >= last - 1e-12, "not monotone at {e}");
            last = u;
        }
        assert_eq!(FuzzySegment::infer(1.0, 1.0, &p), 1.0);
        // Approaching fast (error shrinking) brakes: less duty than at rest.
        assert!(FuzzySegment::infer(0.2, -1.0, &p) < FuzzySegment::infer(0.2, 0.0, &p));
    }
}
