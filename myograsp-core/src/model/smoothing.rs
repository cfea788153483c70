//! Decision post-processing (LibEMG's vocabulary): majority vote over the last N decisions,
//! rejection below a confidence threshold, and a rest gate on the window's amplitude.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::prelude::*;

/// Smoothing settings (TOML `[stream]`). Every stage is off by default: each trades latency
/// or sensitivity for stability, and that trade belongs to the person fitting the hand.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmoothingConfig {
    /// Majority vote over this many latest decisions (1 = off).
    pub majority_vote: usize,
    /// Reject a decision whose confidence (the decided class's calibrated probability, see
    /// `model::probability`; the share of one-vs-one votes for models without sigmoids) is
    /// below this (0 = off).
    pub reject_below: f64,
    /// Output `rest` when the window's mean absolute value (conditioned, i.e. in MVC units,
    /// averaged over channels) is below this (0 = off).
    pub rest_mav: f64,
}

impl Default for SmoothingConfig {
    fn default() -> Self {
        SmoothingConfig {
            majority_vote: 1,
            reject_below: 0.0,
            rest_mav: 0.0,
        }
    }
}

impl SmoothingConfig {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> crate::error::Result<()> {
        use crate::error::check_range as range;
        range(
            "stream.majority_vote",
            self.majority_vote as f64,
            1.0,
            1000.0,
        )?;
        range("stream.reject_below", self.reject_below, 0.0, 1.0)?;
        range("stream.rest_mav", self.rest_mav, 0.0, 1e12)
    }
}

/// What smoothing did to one decision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The (possibly voted) class stands.
    Class(usize),
    /// Rejected for low confidence: the hand keeps its current grasp.
    Rejected,
    /// Below the rest threshold: the hand opens / rests.
    Rest,
}

/// Stateful smoother; fixed memory whatever the stream length.
#[derive(Clone, Debug)]
pub struct Smoother {
    cfg: SmoothingConfig,
    history: Vec<usize>,
    next: usize,
    filled: usize,
    counts: Vec<usize>,
}

impl Smoother {
    /// A smoother for `classes` classes.
    pub fn new(cfg: &SmoothingConfig, classes: usize) -> Result<Self> {
        if cfg.majority_vote == 0 {
            return Err(Error::config(
                "stream.majority_vote",
                "must be at least 1 (1 = off)",
            ));
        }
        if !(0.0..=1.0).contains(&cfg.reject_below) {
            return Err(Error::config("stream.reject_below", "must be within 0..=1"));
        }
        if cfg.rest_mav.is_nan() || cfg.rest_mav < 0.0 {
            return Err(Error::config("stream.rest_mav", "must be ≥ 0"));
        }
        Ok(Smoother {
            cfg: cfg.clone(),
            history: vec![0; cfg.majority_vote],
            next: 0,
            filled: 0,
            counts: vec![0; classes],
        })
    }

    /// Smooths one raw decision: `class` with its `confidence`, window amplitude `mav`.
    pub fn push(&mut self, class: usize, confidence: f64, mav: f64) -> Outcome {
        if self.cfg.rest_mav > 0.0 && mav < self.cfg.rest_mav {
            return Outcome::Rest;
        }
        if self.cfg.reject_below > 0.0 && confidence < self.cfg.reject_below {
            return Outcome::Rejected;
        }
        let n = self.history.len();
        if n == 1 {
            return Outcome::Class(class);
        }
        if self.filled == n {
            self.counts[self.history[self.next]] -= 1;
        } else {
            self.filled += 1;
        }
        self.history[self.next] = class;
        self.counts[class] += 1;
        self.next = (self.next + 1) % n;
        // Ties go to the newest of the tied classes, so a fresh change wins a draw.
        let top = self.counts.iter().copied().max().unwrap_or(0);
        let mut best = class;
        for k in 0..self.filled {
            let c = self.history[(self.next + n - 1 - k) % n];
            if self.counts[c] == top {
                best = c;
                break;
            }
        }
        Outcome::Class(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;

    #[test]
    fn vote_reject_rest() {
        let cfg = SmoothingConfig {
            majority_vote: 3,
            reject_below: 0.5,
            rest_mav: 0.05,
        };
        let mut s = Smoother::new(&cfg, 3).unwrap();
        assert_eq!(s.push(0, 1.0, 1.0), Outcome::Class(0));
        assert_eq!(s.push(1, 1.0, 1.0), Outcome::Class(1), "tie → newest");
        assert_eq!(s.push(0, 1.0, 1.0), Outcome::Class(0));
        assert_eq!(s.push(1, 1.0, 1.0), Outcome::Class(1), "window [1, 0, 1]");
        assert_eq!(s.push(2, 0.49, 1.0), Outcome::Rejected);
        assert_eq!(s.push(2, 1.0, 0.01), Outcome::Rest);
        let mut off = Smoother::new(&SmoothingConfig::default(), 3).unwrap();
        assert_eq!(off.push(2, 0.0, 0.0), Outcome::Class(2));
    }
}
