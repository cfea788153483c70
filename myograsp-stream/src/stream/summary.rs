//! What a session is held to and what it reports: the latency budget, the fixed capacities
//! of its channels and messages, and the [`Summary`] at its end.

use std::collections::BTreeMap;

use serde::Serialize;

use super::hand_sink::HandReport;
use super::latency::LatencySummary;
use super::source::SourceStats;

/// The decision budget: a grasp decision must reach the hand within 250 ms.
pub const BUDGET_US: f64 = 250_000.0;
/// Capacity of every channel between stages.
pub const CHANNEL_CAPACITY: usize = 64;
/// Windows in flight in `--speed max`. Measured on 2 cores (female_1, `myograsp bench`,
/// 4 runs each): with 2 the stages mostly wait on each other's wake-ups (2 300–3 900 × real
/// time); 4 gives 5 100–6 200 × with p99 latency 310–390 µs; 8 adds queueing latency (p99
/// 420–660 µs) for little more throughput.
pub const MAX_SPEED_IN_FLIGHT: usize = 4;
/// Most classes a model may have in the stream (votes travel in a fixed array).
pub const MAX_CLASSES: usize = 32;

/// What a stream reports at its end.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Decisions made (one per window).
    pub decisions: u64,
    /// Decision latency: last sample of the window in → hand command written.
    pub latency_us: LatencySummary,
    /// Decisions over the 250 ms budget.
    pub over_budget: u64,
    /// Seconds of signal per second of wall time.
    pub realtime_factor: f64,
    /// Times a stage was behind in real-time mode (the source found the pipeline full).
    pub overruns: u64,
    /// Seconds of signal streamed.
    pub stream_seconds: f64,
    /// Wall time.
    pub wall_seconds: f64,
    /// Windows rejected because they held unusable samples.
    pub invalid_windows: u64,
    /// Windows decided although they held samples interpolated across a short gap.
    pub bridged_windows: u64,
    /// Share of windows labelled with a model class whose raw decision equals the label.
    pub accuracy_raw: Option<f64>,
    /// Share of labelled windows whose grasp sent to the hand is the label's grasp (`rest` for
    /// windows labelled `rest`): the raw decision after smoothing.
    pub accuracy_decided: Option<f64>,
    /// Decisions per grasp sent to the hand.
    pub grasps: BTreeMap<String, u64>,
    /// What the source reported.
    pub source: SourceStats,
    /// What the hand did (`--hand sim` or `serial:`).
    pub hand: HandReport,
    /// Why the stream ended: the source's end, or the failure that stopped it.
    pub ended: String,
    /// The safe-state command the hand was sent when the stream ended (`None` without a
    /// hand).
    pub safe_state: Option<String>,
    /// Whose calibration conditioned the input and where it came from, e.g.
    /// ``s03: model (`s03`)``.
    pub calibration: String,
}
