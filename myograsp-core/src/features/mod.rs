//! Window features: the paper's seven features of the DWT approximation (the 5 × 14
//! matrix) and the Hudgins time-domain set, behind one [`FeatureExtractor`] interface.
//!
//! An extractor is built once for a window length and channel count and then fills a
//! caller-owned slice per window without allocating. Input windows are *conditioned*
//! (MVC-normalised) and laid out channel-major: one contiguous row per channel.

mod hudgins;
mod stats;
mod wavelet_features;

pub use hudgins::TimeDomain;
pub use stats::{
    mav, sum, turning_points, variance, waveform_length, zero_crossings, COUNT_TOLERANCE,
};
pub use wavelet_features::{check_shape, WaveletFeatures, A3_FEATURES};

use ndarray::ArrayView2;

use crate::error::Result;
use crate::prelude::*;

/// Computes a fixed-length feature vector from one conditioned window.
pub trait FeatureExtractor: Send {
    /// Number of values `extract` writes.
    fn len(&self) -> usize;
    /// Whether the extractor produces no values (never true for the built-in sets).
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Column names, one per value, in output order (e.g. `sym4.ch1.energy`).
    fn names(&self) -> Vec<String>;
    /// Fills `out` (length [`Self::len`]) from `window` (channels × samples, rows contiguous).
    fn extract(&mut self, window: ArrayView2<'_, f64>, out: &mut [f64]) -> Result<()>;
}
