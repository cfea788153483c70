//! The decision record: one JSON object per decision (`--decisions`), written by
//! `serde_json` so every string is escaped and no number is `inf` or `NaN`.

use std::io::Write;

use serde::Serialize;

/// One decision as `--decisions` writes it (see `docs/streaming.md`).
#[derive(Debug, Serialize)]
pub struct DecisionRecord<'a> {
    /// Window sequence number, from 0.
    pub seq: u64,
    /// Global index of the window's last sample.
    pub window_end_sample: u64,
    /// First sample of the window within its segment.
    pub start_sample: usize,
    /// The segment's label, when the source knows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<&'a str>,
    /// The segment's trial, when the source knows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trial: Option<usize>,
    /// The class decided (empty for a flawed window).
    pub class: &'a str,
    /// The grasp the hand holds after this decision.
    pub grasp: &'a str,
    /// `class`, `rest`, `rejected` or `invalid`.
    pub smoothing: &'static str,
    /// Why a window was invalid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flaw: Option<&'static str>,
    /// Mean absolute conditioned value.
    pub mav: f64,
    /// One-vs-one votes per class.
    pub scores: &'a [u32],
    /// Confidence of the decided class (to 1e-6).
    pub confidence: f64,
    /// Last sample in → hand command written, µs (to 0.1).
    pub latency_us: f64,
}

impl DecisionRecord<'_> {
    /// Writes the record as one JSON line.
    pub fn write_line(&self, w: &mut impl Write) -> std::io::Result<()> {
        serde_json::to_writer(&mut *w, self).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    }
}

/// `v` rounded to `decimals` decimal places, as the record shows it.
pub fn rounded(v: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    (v * scale).round() / scale
}
