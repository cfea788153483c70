//! The paper's feature matrix: seven features of the DWT approximation per wavelet and
//! channel, laid out wavelet-major, then channel, then feature (a wavelets × (7 · channels)
//! matrix in row-major order: 5 × 14 for the defaults).

use ndarray::ArrayView2;

use super::{stats, FeatureExtractor};
use crate::error::{Error, Result};
use crate::math::{Precision, Real};
use crate::prelude::*;
use crate::wavelet::{DwtPlan, Wavelet};

/// Names of the seven approximation features, in output order.
pub const A3_FEATURES: [&str; 7] = ["energy", "zc", "tp", "mav", "rms", "var", "sum"];

/// The paper's extractor: one planned DWT per wavelet, shared by all channels.
#[derive(Clone, Debug)]
pub struct WaveletFeatures {
    plans: Plans,
    window_len: usize,
    channels: usize,
}

/// The DWT plans in the precision the features are computed in.
#[derive(Clone, Debug)]
enum Plans {
    Double(Vec<DwtPlan<f64>>),
    /// With the channel's samples rounded to `f32` once per window.
    Single(Vec<DwtPlan<f32>>, Vec<f32>),
}

impl WaveletFeatures {
    /// Plans the DWTs for `window_len`-sample windows of `channels` channels.
    pub fn new(
        wavelets: &[String],
        level: usize,
        window_len: usize,
        channels: usize,
    ) -> Result<Self> {
        Self::in_precision(wavelets, level, window_len, channels, Precision::Double)
    }

    /// [`Self::new`], computing in `precision`.
    pub fn in_precision(
        wavelets: &[String],
        level: usize,
        window_len: usize,
        channels: usize,
        precision: Precision,
    ) -> Result<Self> {
        fn plans<T: Real>(wavelets: &[String], level: usize, n: usize) -> Result<Vec<DwtPlan<T>>> {
            wavelets
                .iter()
                .map(|name| DwtPlan::new(n, Wavelet::by_name(name)?, level))
                .collect()
        }
        let plans = match precision {
            Precision::Double => Plans::Double(plans(wavelets, level, window_len)?),
            Precision::Single => {
                Plans::Single(plans(wavelets, level, window_len)?, vec![0.0; window_len])
            }
        };
        Ok(WaveletFeatures {
            plans,
            window_len,
            channels,
        })
    }
}

/// Writes the seven features of `a` into `out[..7]`.
fn describe<T: Real>(a: &[T], out: &mut [f64]) {
    let n = T::from_f64(a.len() as f64);
    let mut energy = T::default();
    let mut abs_sum = T::default();
    let mut total = T::default();
    let mut peak = T::default();
    for &v in a {
        energy += v * v;
        abs_sum += v.magnitude();
        total += v;
        if v.magnitude() > peak {
            peak = v.magnitude();
        }
    }
    let tol = T::COUNT_TOLERANCE * peak;
    out[0] = energy.to_f64();
    out[1] = stats::zero_crossings_above(a, tol) as f64;
    out[2] = stats::turning_points_above(a, tol) as f64;
    out[3] = (abs_sum / n).to_f64();
    out[4] = (energy / n).sqrt().to_f64();
    out[5] = stats::variance(a).to_f64();
    out[6] = total.to_f64();
}

impl FeatureExtractor for WaveletFeatures {
    fn len(&self) -> usize {
        let wavelets = match &self.plans {
            Plans::Double(p) => p.len(),
            Plans::Single(p, _) => p.len(),
        };
        wavelets * self.channels * A3_FEATURES.len()
    }

    fn names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.len());
        let wavelets: Vec<Wavelet> = match &self.plans {
            Plans::Double(p) => p.iter().map(|p| p.wavelet()).collect(),
            Plans::Single(p, _) => p.iter().map(|p| p.wavelet()).collect(),
        };
        for wavelet in wavelets {
            for ch in 1..=self.channels {
                for f in A3_FEATURES {
                    names.push(format!("{}.ch{ch}.{f}", wavelet.name()));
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
        let k = A3_FEATURES.len();
        match &mut self.plans {
            Plans::Double(plans) => {
                for (w, plan) in plans.iter_mut().enumerate() {
                    for (c, row) in window.rows().into_iter().enumerate() {
                        let x = row.as_slice().ok_or_else(not_contiguous)?;
                        let at = w * per_wavelet + c * k;
                        describe(plan.approximation(x)?, &mut out[at..at + k]);
                    }
                }
            }
            // Channel by channel, so each is rounded to `f32` once for every wavelet.
            Plans::Single(plans, x32) => {
                for (c, row) in window.rows().into_iter().enumerate() {
                    for (s, &v) in x32.iter_mut().zip(row) {
                        *s = v as f32;
                    }
                    for (w, plan) in plans.iter_mut().enumerate() {
                        let at = w * per_wavelet + c * k;
                        describe(plan.approximation(x32)?, &mut out[at..at + k]);
                    }
                }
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
