//! Hudgins' time-domain feature set (MAV, ZC, SSC, WL) of the conditioned window.

use ndarray::ArrayView2;

use super::wavelet_features::check_shape;
use super::{stats, FeatureExtractor};
use crate::error::{Error, Result};

/// Names of the Hudgins features per channel, in output order.
pub const HUDGINS_FEATURES: [&str; 4] = ["mav", "zc", "ssc", "wl"];

/// Hudgins' set, channel-major: `hudgins.ch<k>.<mav|zc|ssc|wl>`. ZC and SSC use no
/// amplitude threshold (the same definitions as the paper's `zc` and `tp`).
#[derive(Clone, Debug)]
pub struct Hudgins {
    window_len: usize,
    channels: usize,
}

impl Hudgins {
    /// An extractor for `window_len`-sample windows of `channels` channels.
    pub fn new(window_len: usize, channels: usize) -> Self {
        Hudgins {
            window_len,
            channels,
        }
    }
}

impl FeatureExtractor for Hudgins {
    fn len(&self) -> usize {
        self.channels * HUDGINS_FEATURES.len()
    }

    fn names(&self) -> Vec<String> {
        (1..=self.channels)
            .flat_map(|ch| HUDGINS_FEATURES.map(|f| format!("hudgins.ch{ch}.{f}")))
            .collect()
    }

    fn window_len(&self) -> usize {
        self.window_len
    }

    fn channels(&self) -> usize {
        self.channels
    }

    fn extract(&mut self, window: ArrayView2<'_, f64>, out: &mut [f64]) -> Result<()> {
        check_shape(
            window,
            self.channels,
            self.window_len,
            out.len(),
            self.len(),
        )?;
        for (c, row) in window.rows().into_iter().enumerate() {
            let x = row.as_slice().ok_or_else(|| {
                Error::data("feature extraction", "window rows must be contiguous")
            })?;
            let o = &mut out[c * 4..c * 4 + 4];
            o[0] = stats::mav(x);
            o[1] = stats::zero_crossings(x) as f64;
            o[2] = stats::turning_points(x) as f64;
            o[3] = stats::waveform_length(x);
        }
        Ok(())
    }
}
