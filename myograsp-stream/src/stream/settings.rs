//! The `[stream]` section: decision smoothing, and how a live session guards the wearer
//! (how long a silent source is waited for, how long a gap is bridged, and the hand's safe
//! state when the stream ends or fails).

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::model::smoothing::SmoothingConfig;

/// What the hand is told when a stream ends or fails (`[stream] on_fault`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultAction {
    /// Every finger stops where it is (`>>HCOF`): no finger moves on towards the last
    /// grasp, and a held object is not squeezed harder.
    #[default]
    Stop,
    /// The hand opens (`>>HGrestZ`, then `>>HCOF` if the hand refuses it): for hands that
    /// must not stay closed on an object, at the risk of dropping it.
    Open,
}

impl FaultAction {
    /// The name in the configuration and the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            FaultAction::Stop => "stop",
            FaultAction::Open => "open",
        }
    }
}

/// `[stream]`: smoothing and the live session's guards. See `docs/streaming.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StreamConfig {
    /// Majority vote over this many latest decisions (1 = off).
    pub majority_vote: usize,
    /// Reject a decision whose confidence is below this (0 = off).
    pub reject_below: f64,
    /// Output `rest` when the window's mean absolute value (MVC units) is below this
    /// (0 = off).
    pub rest_mav: f64,
    /// A live source (serial, standard input) that delivers no sample for this long, once
    /// samples have started, has stalled: the stream ends and the hand gets its safe state.
    pub source_timeout_ms: u64,
    /// Gaps in a serial source of at most this many frames are bridged (interpolated, and
    /// the windows holding them flagged `bridged`); longer gaps start a new segment.
    pub bridge_gap_samples: u64,
    /// The hand's safe state when the stream ends, for whatever reason.
    pub on_fault: FaultAction,
}

/// The default source timeout: four 250 ms windows.
pub const DEFAULT_SOURCE_TIMEOUT_MS: u64 = 1000;

impl Default for StreamConfig {
    fn default() -> Self {
        let s = SmoothingConfig::default();
        StreamConfig {
            majority_vote: s.majority_vote,
            reject_below: s.reject_below,
            rest_mav: s.rest_mav,
            source_timeout_ms: DEFAULT_SOURCE_TIMEOUT_MS,
            bridge_gap_samples: 8,
            on_fault: FaultAction::Stop,
        }
    }
}

impl StreamConfig {
    /// The smoothing settings.
    pub fn smoothing(&self) -> SmoothingConfig {
        SmoothingConfig {
            majority_vote: self.majority_vote,
            reject_below: self.reject_below,
            rest_mav: self.rest_mav,
        }
    }

    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        use crate::error::check_range as range;
        self.smoothing().check()?;
        range(
            "stream.source_timeout_ms",
            self.source_timeout_ms as f64,
            20.0,
            600_000.0,
        )?;
        range(
            "stream.bridge_gap_samples",
            self.bridge_gap_samples as f64,
            0.0,
            1000.0,
        )
    }

    /// The source timeout.
    pub fn source_timeout(&self) -> std::time::Duration {
        std::time::Duration::from_millis(self.source_timeout_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_guards_name_their_field() {
        let c = StreamConfig {
            source_timeout_ms: 5,
            ..StreamConfig::default()
        };
        assert!(c
            .check()
            .unwrap_err()
            .to_string()
            .contains("stream.source_timeout_ms"));
        let c = StreamConfig {
            bridge_gap_samples: 5000,
            ..StreamConfig::default()
        };
        assert!(c
            .check()
            .unwrap_err()
            .to_string()
            .contains("stream.bridge_gap_samples"));
        let t: StreamConfig = toml::from_str("on_fault = \"open\"").unwrap();
        assert_eq!(t.on_fault, FaultAction::Open);
        assert!(toml::from_str::<StreamConfig>("on_fault = \"hold\"").is_err());
    }
}
