//! The paper's feature matrix: seven features of the DWT approximation per wavelet and
//! channel, laid out wavelet-major, then channel, then feature (a wavelets × (7 · channels)
//! matrix in row-major order: 5 × 14 for the defaults).

use ndarray::ArrayView2;

use super::{stats, FeatureExtractor};
use crate::error::{Error, Result};
use crate::prelude::*;
use crate::wavelet::{DwtPlan, Wavelet};

/// Names of the seven approximation features, in output order.
pub const A3_FEATURES: [&str; 7] = ["energy", "zc", "tp", "mav", "rms", "var", "sum"];

/// The paper's extractor: one planned DWT per wavelet, shared by all channels.
#[derive(Clone, Debug)]
pub struct WaveletFeatures {
    plans: Vec<DwtPlan>,
    window_len: usize,
    channels: usize,
}

impl WaveletFeatures {
    /// Plans the DWTs for `window_len`-sample windows of `channels` channels.
    pub fn new(
        wavelets: &[String],
        level: usize,
        window_len: usize,
        channels: usize,
    ) -> Result<Self> {
        let plans = wavelets
            .iter()
            .map(|name| DwtPlan::new(window_len, Wavelet::by_name(name)?, level))
            .collect::<Result<Vec<_>>>()?;
        Ok(WaveletFeatures {
            plans,
            window_len,
            channels,
        })
    }
}

/// Writes the seven features of `a` into `out[..7]`.
fn describe(a: &[f64], out: &mut [f64]) {
    let n = a.len() as f64;
    let mut energy = 0.0;
    let mut abs_sum = 0.0;
    let mut total = 0.0;
    let mut peak = 0.0f64;
    for &v in a {
        energy += v * v;
        abs_sum += v.abs();
        total += v;
        peak = peak.max(v.abs());
    }
    let tol = stats::COUNT_TOLERANCE * peak;
    out[0] = energy;
    out[1] = stats::zero_crossings_above(a, tol) as f64;
    out[2] = stats::turning_points_above(a, tol) as f64;
    out[3] = abs_sum / n;
    out[4] = (energy / n).sqrt();
    out[5] = stats::variance(a);
    out[6] = total;
}

impl FeatureExtractor for WaveletFeatures {
    fn len(&self) -> usize {
        self.plans.len() * self.channels * A3_FEATURES.len()
    }

    fn names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.len());
        for plan in &self.plans {
            for ch in 1..=self.channels {
                for f in A3_FEATURES {
                    names.push(format!("{}.ch{ch}.{f}", plan.wavelet().name()));
                }
            }
        }
        names
    }

    fn extract(&mut self, window: ArrayView2<'_, f64>, out: &mut [f64]) -> Result<()> {
        check_shape(
            window,
            self.channels,
            self.window_len,
            out.len(),
            self.len(),
        )?;
        let per_wavelet = self.channels * A3_FEATURES.len();
        for (w, plan) in self.plans.iter_mut().enumerate() {
            for (c, row) in window.rows().into_iter().enumerate() {
                let x = row.as_slice().ok_or_else(not_contiguous)?;
                let a = plan.approximation(x)?;
                let at = w * per_wavelet + c * A3_FEATURES.len();
                describe(a, &mut out[at..at + A3_FEATURES.len()]);
            }
        }
        Ok(())
    }
}

fn not_contiguous() -> Error {
    Error::data("feature extraction", "window rows must be contiguous")
}

/// Shared argument check of the built-in extractors.
pub fn check_shape(
    window: ArrayView2<'_, f64>,
    channels: usize,
    window_len: usize,
    out_len: usize,
    want_out: usize,
) -> Result<()> {
    if window.nrows() != channels || window.ncols() != window_len {
        return Err(Error::data(
            "feature extraction",
            format!(
                "window is {} channels × {} samples, extractor planned for {channels} × {window_len}",
                window.nrows(),
                window.ncols()
            ),
        ));
    }
    if out_len != want_out {
        return Err(Error::data(
            "feature extraction",
            format!("output has {out_len} slots, {want_out} needed"),
        ));
    }
    Ok(())
}
